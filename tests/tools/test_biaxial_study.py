#!/usr/bin/python3
"""Tests of the biaxial-study job scripts (jobs/biaxial_study), without SLURM and without talus.

    /usr/bin/python3 tests/tools/test_biaxial_study.py [-v]

Checks the parameter table (make_table.py reproduces the checked-in table.csv; 630 rows, task
ids 0..629 in the documented nested order, exactly the thesis's value sets, unique parameter
tuples and filesystem-safe unique run folders); task.sh --dry-run (the --set values, -o folder
and launcher for several tasks), its errors (task out of range, bad id, missing table, missing
sample) and its skip / restart logic (summary "completed": true -> skip; "completed": false or
partial output -> --overwrite); task.sh, array.sbatch, prepare.sbatch and run_local.sh for real
with a stand-in talus (a shell script), including SIGTERM being passed on to it; collect.sh on a
fake study folder (classification, missing list, Mohr-Coulomb fit); submit.sh --dry-run and
submit.sh with a stand-in sbatch (the dependency chain prepare -afterok-> array -afterany->
collect); the #SBATCH headers; shellcheck on the scripts when shellcheck is installed.
Everything is written in temporary folders, removed at the end. Exit status non-zero on failure.
"""
import csv
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
STUDY = os.path.join(ROOT, "jobs", "biaxial_study")
TABLE = os.path.join(STUDY, "table.csv")
TASK_SH = os.path.join(STUDY, "task.sh")
PYTHON = "/usr/bin/python3"

FRICTION = [0.01, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
ROLLING = [0.0, 0.1, 0.25]
BOND = [0.0, 1e6, 2e6, 4e6, 10e6, 20e6]
PRESSURE = [1e6, 2e6, 4e6, 8e6, 16e6]
COLUMNS = ["task", "friction", "rolling_friction", "bond_strength", "pressure", "run_dir"]
SCRIPTS = ["common.sh", "task.sh", "run_local.sh", "submit.sh", "collect.sh", "prepare.sbatch",
           "array.sbatch"]
OUR_ENV = ("SCENE", "STUDY_DIR", "TALUS", "TABLE", "MPIRUN", "PREPARE_MPIRUN", "WORKDIR",
           "SUMMARY_NAME", "TASK_SH", "SBATCH", "PYTHON", "EXTRA_SETS", "TASKS",
           "SLURM_JOB_ID", "STUDY_REQUEUE", "STUDY_MAX_REQUEUES", "CHECKPOINT_MINUTES")

# A stand-in for talus: `run ... -o DIR [--overwrite]` records its arguments in DIR/args.txt
# and, by FAKE_MODE: ok -> writes DIR/biaxial.summary.json with "completed": true, exit 0;
# fail -> exit 1; wait -> waits for SIGTERM, then writes DIR/term and exits 1 (as talus does).
# `prepare SCENE` creates $FAKE_SAMPLE.
FAKE_TALUS = r"""#!/bin/bash
set -euo pipefail
if [[ $1 == prepare ]]; then echo sample > "$FAKE_SAMPLE"; exit 0; fi
out=""
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
  if [[ ${args[i]} == -o ]]; then out=${args[i+1]}; fi
done
mkdir -p "$out"
printf '%s\n' "$@" > "$out/args.txt"
case ${FAKE_MODE:-ok} in
  ok) printf '{\n  "completed": true,\n  "parameters": {}\n}\n' > "$out/biaxial.summary.json" ;;
  fail) echo "fake talus: failing" >&2; exit 1 ;;
  invalid) printf '{\n  "completed": false,\n  "failure": "biaxial: 1 disk(s) left the sample",\n  "parameters": {}\n}\n' > "$out/biaxial.summary.json"; exit 1 ;;
  wait)
    trap 'echo term > "$out/term"; exit 1' TERM
    touch "$out/started"
    for ((i = 0; i < 600; i++)); do sleep 0.1; done
    exit 3 ;;
esac
"""

# A stand-in for sbatch: logs its arguments (one line per call) and prints a job id the way
# `sbatch --parsable` does (the first one with a ";cluster" suffix).
FAKE_SBATCH = r"""#!/bin/bash
set -euo pipefail
n=$(($(cat "$FAKE_SBATCH_DIR/count" 2>/dev/null || echo 0) + 1))
echo "$n" > "$FAKE_SBATCH_DIR/count"
printf '%s\n' "$*" >> "$FAKE_SBATCH_DIR/calls.txt"
if ((n == 1)); then echo "$((1000 + n));clusterA"; else echo "$((1000 + n))"; fi
"""


def read_table(path=TABLE):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def write_exec(path, text):
    with open(path, "w") as f:
        f.write(text)
    os.chmod(path, 0o755)


def major_stress(p, phi_deg, c):
    s = math.sin(math.radians(phi_deg))
    return p * (1 + s) / (1 - s) + 2 * c * math.cos(math.radians(phi_deg)) / (1 - s)


class StudyCase(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="talus_biaxial_study_")
        self.study_dir = os.path.join(self.tmp, "study")
        self.sample = os.path.join(self.tmp, "sample.h5")
        self.scene = os.path.join(self.tmp, "scene.toml")
        with open(os.path.join(ROOT, "input", "biaxial.toml")) as f:
            text = f.read()
        old = 'file = "prepared/biaxial.sample.h5"'
        self.assertIn(old, text)
        with open(self.scene, "w") as f:
            f.write(text.replace(old, 'file = "%s"' % self.sample))
        self.talus = os.path.join(self.tmp, "fake_talus")
        write_exec(self.talus, FAKE_TALUS)
        _, self.rows = read_table()

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def env(self, **kw):
        env = {k: v for k, v in os.environ.items()
               if not k.startswith("SLURM_") and k not in OUR_ENV}
        env.update({"SCENE": self.scene, "STUDY_DIR": self.study_dir, "TALUS": self.talus,
                    "FAKE_SAMPLE": self.sample})
        env.update(kw)
        return env

    def run_cmd(self, cmd, timeout=120, **env):
        return subprocess.run(cmd, cwd=ROOT, env=self.env(**env), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, universal_newlines=True,
                              timeout=timeout)

    def task(self, *args, **env):
        return self.run_cmd([TASK_SH] + list(args), **env)

    def make_sample(self):
        with open(self.sample, "w") as f:
            f.write("sample")

    def run_dir(self, n):
        return os.path.join(self.study_dir, self.rows[n][5])

    def write_summary(self, n, completed, extra=None):
        d = self.run_dir(n)
        os.makedirs(d, exist_ok=True)
        s = {"completed": completed}
        s.update(extra or {})
        with open(os.path.join(d, "biaxial.summary.json"), "w") as f:
            json.dump(s, f, indent=2)


class Table(unittest.TestCase):
    def test_make_table_reproduces_checked_in_table(self):
        with tempfile.TemporaryDirectory(prefix="talus_biaxial_table_") as tmp:
            out = os.path.join(tmp, "table.csv")
            subprocess.run([PYTHON, "-B", os.path.join(STUDY, "make_table.py"), "-o", out],
                           check=True, stderr=subprocess.PIPE, timeout=60)
            with open(out) as a, open(TABLE) as b:
                self.assertEqual(a.read(), b.read(), "table.csv is not make_table.py's output")

    def test_table_content(self):
        header, rows = read_table()
        self.assertEqual(header, COLUMNS)
        self.assertEqual(len(rows), 630)
        self.assertEqual([int(r[0]) for r in rows], list(range(630)))
        self.assertEqual({float(r[1]) for r in rows}, set(FRICTION))
        self.assertEqual({float(r[2]) for r in rows}, set(ROLLING))
        self.assertEqual({float(r[3]) for r in rows}, set(BOND))
        self.assertEqual({float(r[4]) for r in rows}, set(PRESSURE))
        tuples = [tuple(float(x) for x in r[1:5]) for r in rows]
        self.assertEqual(len(set(tuples)), 630)
        dirs = [r[5] for r in rows]
        self.assertEqual(len(set(dirs)), 630)
        for d in dirs:
            self.assertRegex(d, r"^runs/[A-Za-z0-9._-]+$")
            self.assertNotIn("..", d)
        self.assertEqual(len({d.lower() for d in dirs}), 630)  # case-insensitive filesystems
        # the documented order: task = ((i_mu * 3 + i_mur) * 6 + i_sa) * 5 + i_p
        for r in rows:
            t = int(r[0])
            i = [FRICTION.index(float(r[1])), ROLLING.index(float(r[2])),
                 BOND.index(float(r[3])), PRESSURE.index(float(r[4]))]
            self.assertEqual(((i[0] * 3 + i[1]) * 6 + i[2]) * 5 + i[3], t)
        self.assertEqual(rows[0][5], "runs/mu0.01_mur0_sa0_p1e6")
        self.assertEqual(rows[629][5], "runs/mu0.6_mur0.25_sa20e6_p16e6")
        # the values are TOML numbers as talus reads them
        for r in rows:
            for v in r[1:5]:
                self.assertRegex(v, r"^(0|[1-9][0-9]*)(\.[0-9]+)?(e[0-9]+)?$")


class TaskDryRun(StudyCase):
    def expected(self, n):
        i_p = n % 5
        i_sa = n // 5 % 6
        i_mur = n // 30 % 3
        i_mu = n // 90
        return FRICTION[i_mu], ROLLING[i_mur], BOND[i_sa], PRESSURE[i_p]

    def sets(self, line):
        words = line.split()
        out = {}
        for i, w in enumerate(words):
            if w == "--set":
                k, v = words[i + 1].split("=", 1)
                out[k] = float(v)
        return out

    def test_set_values(self):
        self.make_sample()
        for n in (0, 1, 17, 123, 314, 500, 629):
            r = self.task("--dry-run", "--task", str(n))
            self.assertEqual(r.returncode, 0, r.stderr)
            lines = r.stdout.strip().splitlines()
            self.assertEqual(len(lines), 1, r.stdout)
            line = lines[0]
            mu, mur, sa, p = self.expected(n)
            self.assertEqual(self.sets(line), {"laws.0.friction": mu,
                                               "laws.0.rolling_friction": mur,
                                               "laws.0.bond_strength": sa,
                                               "biaxial.pressure": p}, line)
            words = line.split()
            self.assertEqual(words[:4], ["srun", self.talus, "run", self.scene])
            self.assertEqual(words[words.index("-o") + 1], self.run_dir(n))
            self.assertNotIn("--overwrite", words)
            self.assertIn("task %d" % n, r.stderr)
            self.assertFalse(os.path.exists(self.study_dir), "a dry run created files")

    def test_slurm_task_id_and_launcher(self):
        self.make_sample()
        r = self.task("--dry-run", SLURM_ARRAY_TASK_ID="42", MPIRUN="mpirun -n 2")
        self.assertEqual(r.returncode, 0, r.stderr)
        words = r.stdout.split()
        self.assertEqual(words[:4], ["mpirun", "-n", "2", self.talus])
        self.assertEqual(self.sets(r.stdout)["laws.0.friction"], self.expected(42)[0])
        self.assertIn(self.rows[42][5], r.stdout)
        r = self.task("--dry-run", "--task", "7", SLURM_ARRAY_TASK_ID="42", MPIRUN="")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.split()[:2], [self.talus, "run"])  # --task wins; serial
        self.assertIn(self.rows[7][5], r.stdout)

    def test_extra_sets(self):
        # EXTRA_SETS: every run gets them after the table's (a shortened smoke test)
        self.make_sample()
        r = self.task("--dry-run", "--task", "17",
                      EXTRA_SETS="biaxial.axial_strain=0.001  solver.dt=2e-4")
        self.assertEqual(r.returncode, 0, r.stderr)
        mu, mur, sa, p = self.expected(17)
        self.assertEqual(self.sets(r.stdout), {"laws.0.friction": mu,
                                               "laws.0.rolling_friction": mur,
                                               "laws.0.bond_strength": sa,
                                               "biaxial.pressure": p,
                                               "biaxial.axial_strain": 0.001,
                                               "solver.dt": 2e-4}, r.stdout)
        words = r.stdout.split()
        self.assertEqual(words[words.index("-o") - 1], "solver.dt=2e-4")  # after the table's
        for bad in ("oops", "=3", "a b=1", "k="):
            r = self.task("--dry-run", "--task", "17", EXTRA_SETS=bad)
            self.assertEqual(r.returncode, 2, bad)
            self.assertIn("EXTRA_SETS", r.stderr)
            self.assertIn("task 17", r.stderr)
            self.assertEqual(r.stdout, "")
            self.assertFalse(os.path.exists(self.study_dir), "a refused task created files")

    def test_errors(self):
        self.make_sample()
        for bad in ("630", "1000"):
            r = self.task("--dry-run", "--task", bad)
            self.assertNotEqual(r.returncode, 0)
            self.assertIn("task " + bad, r.stderr)
            self.assertIn("table.csv", r.stderr)
            self.assertIn("out of range", r.stderr)
            self.assertEqual(r.stdout, "")
        for bad in ("-1", "abc", ""):
            r = self.task("--dry-run", "--task", bad)
            self.assertNotEqual(r.returncode, 0, bad)
            self.assertIn("table", r.stderr)
        r = self.task("--dry-run")  # no id at all
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("SLURM_ARRAY_TASK_ID", r.stderr)
        missing = os.path.join(self.tmp, "nope.csv")
        r = self.task("--dry-run", "--task", "3", TABLE=missing)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn(missing, r.stderr)
        self.assertIn("task 3", r.stderr)
        r = self.task("--bogus")
        self.assertNotEqual(r.returncode, 0)

    def test_missing_sample(self):
        # dry run: a warning only; real run: an error before anything is run or written
        r = self.task("--dry-run", "--task", "5")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("warning", r.stderr)
        self.assertIn(self.sample, r.stderr)
        r = self.task("--task", "5", MPIRUN="")
        self.assertEqual(r.returncode, 2)
        self.assertIn(self.sample, r.stderr)
        self.assertIn("task 5", r.stderr)
        self.assertFalse(os.path.exists(self.study_dir))

    def test_skip_and_overwrite(self):
        self.make_sample()
        self.write_summary(10, True)
        r = self.task("--dry-run", "--task", "10")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("skip", r.stderr)
        self.assertEqual(r.stdout, "")
        r = self.task("--task", "10", MPIRUN="", TALUS="/nonexistent/talus")  # skip, not run
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("skip", r.stderr)

        self.write_summary(11, False)
        r = self.task("--dry-run", "--task", "11")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("--overwrite", r.stdout.split())
        self.assertIn("from scratch", r.stderr)

        os.makedirs(self.run_dir(12))
        with open(os.path.join(self.run_dir(12), "biaxial.h5"), "w") as f:
            f.write("partial")
        r = self.task("--dry-run", "--task", "12")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("--overwrite", r.stdout.split())

        os.makedirs(self.run_dir(13))  # an empty folder: a fresh run
        r = self.task("--dry-run", "--task", "13")
        self.assertNotIn("--overwrite", r.stdout.split())
        self.assertIn("--restart", r.stdout.split())  # every attempt: talus resumes or starts

        # an unfinished attempt that left a checkpoint: resumed from it (talus --restart)
        os.makedirs(os.path.join(self.run_dir(14), "biaxial.checkpoint", "step-000000004000"))
        os.makedirs(os.path.join(self.run_dir(14), "biaxial.checkpoint", "step-000000008000.tmp"))
        r = self.task("--dry-run", "--task", "14", CHECKPOINT_MINUTES="7")
        self.assertEqual(r.returncode, 0, r.stderr)
        words = r.stdout.split()
        self.assertIn("--restart", words)
        self.assertEqual(words[words.index("--checkpoint-minutes") + 1], "7")
        self.assertIn("resuming from the newest valid checkpoint", r.stderr)
        self.assertIn("step-000000004000", r.stderr)
        self.assertNotIn("from scratch", r.stderr)


class TaskRun(StudyCase):
    """Real runs of the scripts with the stand-in talus."""

    def test_run_then_skip(self):
        self.make_sample()
        r = self.task("--task", "3", MPIRUN="")
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(self.run_dir(3), "args.txt")) as f:
            args = f.read().split("\n")
        self.assertIn("laws.0.bond_strength=0", args)
        self.assertIn("biaxial.pressure=8e6", args)
        self.assertNotIn("--overwrite", args)
        for word in ("start", "mu_s=0.01", "p=8e6", "end: exit status 0", "completed"):
            self.assertIn(word, r.stderr)
        r = self.task("--task", "3", MPIRUN="")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("skip", r.stderr)

    def test_second_attempt_is_refused_while_the_first_runs(self):
        # the lock <run_dir>.lock is held by the running attempt: a second one exits 2 and
        # runs nothing; once it is released the task runs
        import fcntl
        self.make_sample()
        os.makedirs(os.path.dirname(self.run_dir(8)), exist_ok=True)
        with open(self.run_dir(8) + ".lock", "a") as held:
            fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
            r = self.task("--task", "8", MPIRUN="")
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("another attempt is running", r.stderr)
            self.assertIn("task 8", r.stderr)
            self.assertFalse(os.path.exists(self.run_dir(8)), "the refused attempt wrote output")
        r = self.task("--task", "8", MPIRUN="")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.exists(os.path.join(self.run_dir(8), "args.txt")))
        with open(os.path.join(self.run_dir(8), "args.txt")) as f:
            self.assertNotIn("--overwrite", f.read())

    def test_failure_then_restart(self):
        self.make_sample()
        r = self.task("--task", "4", MPIRUN="", FAKE_MODE="fail")
        self.assertEqual(r.returncode, 1)
        self.assertIn("end: exit status 1", r.stderr)
        r = self.task("--task", "4", MPIRUN="")  # the folder holds args.txt: a restart
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(self.run_dir(4), "args.txt")) as f:
            self.assertIn("--overwrite", f.read().split("\n"))

    def test_missing_launcher_or_talus(self):
        self.make_sample()
        r = self.task("--task", "4", MPIRUN="no_such_launcher_xyz -n 2")
        self.assertEqual(r.returncode, 2)
        self.assertIn("no_such_launcher_xyz", r.stderr)
        r = self.task("--task", "4", MPIRUN="", TALUS=os.path.join(self.tmp, "none"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("talus executable", r.stderr)

    def term_while_running(self, n, **env):
        """task.sh --task n with the waiting fake talus; SIGTERM once it has started.
        Returns task.sh's exit status and stderr."""
        p = subprocess.Popen([TASK_SH, "--task", str(n)], cwd=ROOT, env=self.env(**env),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             universal_newlines=True)
        started = os.path.join(self.run_dir(n), "started")
        try:
            t0 = time.time()
            while not os.path.exists(started) and time.time() - t0 < 30:
                time.sleep(0.05)
            self.assertTrue(os.path.exists(started), "the fake talus did not start")
            p.send_signal(signal.SIGTERM)
            out, err = p.communicate(timeout=30)
        finally:
            if p.poll() is None:
                p.kill()
                p.communicate()
        return p.returncode, err

    def test_sigterm_is_passed_on(self):
        self.make_sample()
        status, err = self.term_while_running(8, MPIRUN="", FAKE_MODE="wait")
        self.assertEqual(status, 1, err)
        self.assertTrue(os.path.exists(os.path.join(self.run_dir(8), "term")),
                        "talus did not get the SIGTERM")
        self.assertIn("SIGTERM", err)
        self.assertIn("end: exit status 1", err)
        self.assertNotIn("requeue", err)  # not a SLURM job: nothing to requeue

    def test_sigterm_under_srun_goes_through_scancel(self):
        # srun would cancel the step on a SIGTERM and kill talus: with srun as the launcher in
        # a SLURM job the signal goes to the step's tasks through `scancel --signal`
        bindir = os.path.join(self.tmp, "bin")
        os.makedirs(bindir)
        write_exec(os.path.join(bindir, "srun"), "#!/bin/bash\n"
                   "\"$@\" & echo $! > \"$FAKE_DIR/task.pid\"\n"
                   "trap 'echo srun-got-term > \"$FAKE_DIR/srun_term\"; kill -KILL $(cat \"$FAKE_DIR/task.pid\"); exit 137' TERM\n"
                   "wait $!; st=$?; wait $! 2>/dev/null; exit $st\n")
        write_exec(os.path.join(bindir, "scancel"), "#!/bin/bash\n"
                   "echo \"$*\" > \"$FAKE_DIR/scancel_args\"\n"
                   "kill -TERM $(cat \"$FAKE_DIR/task.pid\")\n")
        write_exec(os.path.join(bindir, "scontrol"), "#!/bin/bash\n"
                   "echo \"$*\" >> \"$FAKE_DIR/scontrol_args\"\n")
        self.make_sample()
        status, err = self.term_while_running(
            9, MPIRUN="srun", FAKE_MODE="wait", FAKE_DIR=self.tmp, SLURM_JOB_ID="4242",
            PATH=bindir + os.pathsep + os.environ["PATH"])
        self.assertEqual(status, 1, err)
        with open(os.path.join(self.tmp, "scancel_args")) as f:
            self.assertEqual(f.read().split(), ["--signal=TERM", "4242"])
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "srun_term")),
                         "srun got the SIGTERM (it would kill talus)")
        self.assertTrue(os.path.exists(os.path.join(self.run_dir(9), "term")),
                        "talus did not get the SIGTERM")
        # stopped by the signal in a SLURM job: the task requeues itself to resume
        with open(os.path.join(self.tmp, "scontrol_args")) as f:
            self.assertEqual(f.read().split(), ["requeue", "4242"])
        self.assertIn("requeueing job 4242", err)
        # an array task requeues itself, not its array
        os.remove(os.path.join(self.tmp, "scontrol_args"))
        os.remove(os.path.join(self.run_dir(9), "started"))
        status, err = self.term_while_running(
            9, MPIRUN="srun", FAKE_MODE="wait", FAKE_DIR=self.tmp, SLURM_JOB_ID="4243",
            SLURM_ARRAY_JOB_ID="4242", SLURM_ARRAY_TASK_ID="9",
            PATH=bindir + os.pathsep + os.environ["PATH"])
        self.assertEqual(status, 1, err)
        with open(os.path.join(self.tmp, "scontrol_args")) as f:
            self.assertEqual(f.read().split(), ["requeue", "4242_9"])
        # ... but not beyond STUDY_MAX_REQUEUES
        os.remove(os.path.join(self.tmp, "scontrol_args"))
        os.remove(os.path.join(self.run_dir(9), "started"))
        status, err = self.term_while_running(
            9, MPIRUN="srun", FAKE_MODE="wait", FAKE_DIR=self.tmp, SLURM_JOB_ID="4242",
            SLURM_RESTART_COUNT="3", STUDY_MAX_REQUEUES="3",
            PATH=bindir + os.pathsep + os.environ["PATH"])
        self.assertEqual(status, 1, err)
        self.assertIn("not requeued: already requeued 3 times", err)
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "scontrol_args")))

    def test_array_sbatch_without_slurm(self):
        self.make_sample()
        r = self.run_cmd(["bash", os.path.join(STUDY, "array.sbatch")],
                         SLURM_ARRAY_TASK_ID="9", MPIRUN="")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.exists(os.path.join(self.run_dir(9), "biaxial.summary.json")))

    def test_prepare(self):
        r = self.run_cmd(["bash", os.path.join(STUDY, "prepare.sbatch")], PREPARE_MPIRUN="")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.exists(self.sample))
        r = self.run_cmd(["bash", os.path.join(STUDY, "prepare.sbatch")], PREPARE_MPIRUN="",
                         TALUS="/nonexistent/talus")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("skip", r.stderr)

    def test_run_local(self):
        self.make_sample()
        script = os.path.join(STUDY, "run_local.sh")
        r = self.run_cmd([script, "--tasks", "0-2,5", "--dry-run"])
        self.assertEqual(r.returncode, 0, r.stderr)
        lines = r.stdout.strip().splitlines()
        self.assertEqual(len(lines), 4)
        self.assertTrue(all(line.startswith(self.talus + " run ") for line in lines), lines)
        self.assertIn(self.rows[5][5], lines[3])
        r = self.run_cmd([script, "--tasks", "0-2,5"])
        self.assertEqual(r.returncode, 0, r.stderr)
        for n in (0, 1, 2, 5):
            self.assertTrue(os.path.exists(os.path.join(self.run_dir(n), "biaxial.summary.json")))
        self.assertFalse(os.path.exists(self.run_dir(3)))
        r = self.run_cmd([script, "--tasks", "6", ], FAKE_MODE="fail")
        self.assertEqual(r.returncode, 1)
        self.assertIn("failed", r.stderr)
        r = self.run_cmd([script, "--tasks", "628-631"])
        self.assertEqual(r.returncode, 2)
        self.assertIn("out of range", r.stderr)
        r = self.run_cmd([script, "--tasks", "x"])
        self.assertNotEqual(r.returncode, 0)


class Collect(StudyCase):
    def test_collect(self):
        for n in range(5):  # a complete group: mu_s 0.01, mu_r 0, sigma_a 0
            mu, mur, sa, p = (float(x) for x in self.rows[n][1:5])
            params = {"pressure": p, "friction": mu, "rolling_friction": mur,
                      "bond_strength": sa}
            states = {"peak": {"sigma1": major_stress(p, 30.0, 1e5), "sigma2": p},
                      "peak_search": {"status": "found"},
                      "residual": {"sigma1": major_stress(p, 20.0, 0.0), "sigma2": p}}
            self.write_summary(n, True, dict(parameters=params, **states))
        self.write_summary(5, False)
        os.makedirs(self.run_dir(6))
        with open(os.path.join(self.run_dir(6), "biaxial.h5"), "w") as f:
            f.write("partial")
        self.write_summary(8, False, {"failure": "biaxial: 1 disk(s) left the sample"})
        r = self.run_cmd([os.path.join(STUDY, "collect.sh")], timeout=240)
        self.assertEqual(r.returncode, 1, r.stderr)  # runs missing
        self.assertIn("630 runs: 5 complete, 1 failed, 1 incomplete, 1 partial, 622 missing",
                      r.stderr)
        self.assertIn("failed: task 8", r.stderr)
        self.assertIn("1 disk(s) left the sample (not to be rerun", r.stderr)
        with open(os.path.join(self.study_dir, "missing_tasks.txt")) as f:
            self.assertEqual(f.read().strip(), "5-7,9-629")  # not the failed one
        with open(os.path.join(self.study_dir, "collect.csv"), newline="") as f:
            status = {int(row["task"]): row["status"] for row in csv.DictReader(f)}
        self.assertEqual(len(status), 630)
        self.assertEqual([status[n] for n in range(9)], ["complete"] * 5 +
                         ["incomplete", "partial", "missing", "failed"])
        # a run that fails so is said to have failed, and is not requeued
        self.make_sample()
        r = self.task("--task", "9", MPIRUN="", FAKE_MODE="invalid")
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("the run FAILED", r.stderr)
        self.assertIn("not to be rerun", r.stderr)
        self.assertNotIn("resumes it", r.stderr)
        # its task is not run again (it would fail the same way)
        r = self.task("--task", "8", MPIRUN="")
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("not rerun: the run failed", r.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.run_dir(8), "args.txt")))
        with open(os.path.join(self.study_dir, "mohr_coulomb.json")) as f:
            fit = json.load(f)
        self.assertEqual(len(fit["groups"]), 1)
        self.assertAlmostEqual(fit["groups"][0]["peak"]["phi_deg"], 30.0, places=6)
        # TASKS (submit.sh --array passes it): only those rows are counted
        r = self.run_cmd([os.path.join(STUDY, "collect.sh")], timeout=240, TASKS="0-6")
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("7 runs: 5 complete, 0 failed, 1 incomplete, 1 partial, 0 missing", r.stderr)
        with open(os.path.join(self.study_dir, "missing_tasks.txt")) as f:
            self.assertEqual(f.read().strip(), "5-6")
        r = self.run_cmd([os.path.join(STUDY, "collect.sh"), "--tasks", "0-2,4%2"], timeout=240)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("4 runs: 4 complete, 0 failed, 0 incomplete, 0 partial, 0 missing", r.stderr)
        for bad in ("x", "5-3", "1%a"):
            r = self.run_cmd([os.path.join(STUDY, "collect.sh")], TASKS=bad)
            self.assertEqual(r.returncode, 2, bad)
            self.assertIn("TASKS", r.stderr)

    def test_collect_nothing(self):
        os.makedirs(self.study_dir)
        r = self.run_cmd([os.path.join(STUDY, "collect.sh")])
        self.assertEqual(r.returncode, 1)
        self.assertIn("0 complete", r.stderr)
        with open(os.path.join(self.study_dir, "missing_tasks.txt")) as f:
            self.assertEqual(f.read().strip(), "0-629")


class Submit(StudyCase):
    def test_dry_run(self):
        r = self.run_cmd([os.path.join(STUDY, "submit.sh"), "--dry-run"], PATH="/usr/bin:/bin")
        self.assertEqual(r.returncode, 0, r.stderr)
        lines = r.stdout.strip().splitlines()
        self.assertEqual(len(lines), 3, r.stdout)
        self.assertTrue(all(line.startswith("sbatch --parsable") for line in lines))
        self.assertTrue(lines[0].endswith("jobs/biaxial_study/prepare.sbatch"))
        self.assertTrue(lines[1].endswith("jobs/biaxial_study/array.sbatch"))
        self.assertTrue(lines[2].endswith("jobs/biaxial_study/collect.sh"))
        self.assertIn("--dependency=afterok:PREPARE_JOBID", lines[1])
        self.assertIn("--dependency=afterany:ARRAY_JOBID", lines[2])
        self.assertNotIn("--dependency", lines[0])
        for line in lines:
            self.assertIn("--chdir=" + ROOT, line)
        self.assertFalse(os.path.exists(self.study_dir), "a dry run created files")
        r = self.run_cmd([os.path.join(STUDY, "submit.sh"), "--dry-run", "--array", "3,17-20",
                          "--", "--time=1:00:00"])
        self.assertEqual(r.returncode, 0, r.stderr)
        array_line = r.stdout.strip().splitlines()[1]
        self.assertIn("--array=3,17-20", array_line)
        self.assertIn("--time=1:00:00", array_line)
        collect_line = r.stdout.strip().splitlines()[2]
        self.assertTrue(collect_line.endswith("collect.sh --tasks 3,17-20"), collect_line)
        self.assertTrue(lines[2].endswith("collect.sh"))  # the whole table without --array

    def test_with_fake_sbatch(self):
        bindir = os.path.join(self.tmp, "bin")
        os.makedirs(bindir)
        write_exec(os.path.join(bindir, "sbatch"), FAKE_SBATCH)
        r = self.run_cmd([os.path.join(STUDY, "submit.sh")], FAKE_SBATCH_DIR=self.tmp,
                         PATH=bindir + os.pathsep + os.environ.get("PATH", "/usr/bin:/bin"))
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(self.tmp, "calls.txt")) as f:
            calls = f.read().strip().splitlines()
        self.assertEqual(len(calls), 3)
        self.assertTrue(calls[0].endswith("prepare.sbatch"))
        self.assertIn("--dependency=afterok:1001 ", calls[1])  # ";clusterA" stripped
        self.assertTrue(calls[1].endswith("array.sbatch"))
        self.assertIn("--dependency=afterany:1002 ", calls[2])
        self.assertTrue(calls[2].endswith("collect.sh"))
        self.assertIn("--output=" + os.path.join(self.study_dir, "logs"), calls[1])
        self.assertTrue(os.path.isdir(os.path.join(self.study_dir, "logs")))
        self.assertIn("1003", r.stderr)

    def test_no_sbatch(self):
        r = self.run_cmd([os.path.join(STUDY, "submit.sh")], SBATCH="no_such_sbatch_xyz")
        self.assertEqual(r.returncode, 2)
        self.assertIn("no_such_sbatch_xyz", r.stderr)


class Scripts(unittest.TestCase):
    def sbatch_options(self, name):
        with open(os.path.join(STUDY, name)) as f:
            return [line.split(None, 1)[1].strip() for line in f
                    if line.startswith("#SBATCH ")]

    def test_array_header(self):
        opts = self.sbatch_options("array.sbatch")
        self.assertTrue(any(re.fullmatch(r"--array=0-629%[0-9]+", o) for o in opts), opts)
        self.assertIn("--requeue", opts)
        self.assertTrue(any(re.fullmatch(r"--signal=B:TERM@[0-9]+", o) for o in opts), opts)
        self.assertTrue(any(o.startswith("--time=") for o in opts), opts)
        self.assertTrue(any(o.startswith("--ntasks=") for o in opts), opts)
        with open(os.path.join(STUDY, "array.sbatch")) as f:
            self.assertIn("docs/performance.md", f.read())
        for name in ("prepare.sbatch", "collect.sh"):
            self.assertTrue(any(o.startswith("--time=") for o in self.sbatch_options(name)))

    def test_executable_and_strict(self):
        for name in SCRIPTS + ["make_table.py"]:
            path = os.path.join(STUDY, name)
            if name != "common.sh":
                self.assertTrue(os.access(path, os.X_OK), name + " is not executable")
            if name.endswith((".sh", ".sbatch")) and name != "common.sh":
                with open(path) as f:
                    self.assertIn("\nset -euo pipefail\n", f.read(), name)

    def test_shellcheck(self):
        shellcheck = shutil.which("shellcheck")
        if not shellcheck:
            self.skipTest("shellcheck not installed")
        r = subprocess.run([shellcheck, "-x"] + [os.path.join(STUDY, s) for s in SCRIPTS],
                           cwd=STUDY, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           universal_newlines=True, timeout=120)
        self.assertEqual(r.returncode, 0, r.stdout)


if __name__ == "__main__":
    unittest.main()
