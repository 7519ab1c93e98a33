#!/usr/bin/python3
"""Tests of the simple-shear-study job scripts (jobs/shear_study), without SLURM and without talus.

    /usr/bin/python3 tests/tools/test_shear_study.py [-v]

Checks the parameter table (make_table.py reproduces the checked-in table.csv; 168 rows, task
ids 0..167 in the documented order task = i_mu_s * 12 + i_mu_r, exactly the thesis's value sets,
unique parameter pairs and filesystem-safe unique run folders); task.sh --dry-run (the --set
values, -o folder and launcher for several tasks), its errors (task out of range, bad id,
missing table, missing sample) and its skip / restart logic (summary "completed": true -> skip;
"completed": false or partial output -> --overwrite; the scene's [shear] summary name);
task.sh, array.sbatch, prepare.sbatch and run_local.sh for real with a stand-in talus (a shell
script), including SIGTERM being passed on to it; collect.sh and collect_plot.py on a fake
study folder (classification, missing list, critical_state.csv values, mu_star_map.png, runs
left out); submit.sh --dry-run and submit.sh with a stand-in sbatch (the dependency chain
prepare -afterok-> array -afterany-> collect); the #SBATCH headers (the --time placeholder);
shellcheck on the scripts when shellcheck is installed.
Everything is written in temporary folders, removed at the end. Exit status non-zero on failure.
"""
import csv
import json
import os
import re
import shutil
import signal
import struct
import subprocess
import tempfile
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
STUDY = os.path.join(ROOT, "jobs", "shear_study")
TABLE = os.path.join(STUDY, "table.csv")
TASK_SH = os.path.join(STUDY, "task.sh")
COLLECT_PLOT = os.path.join(STUDY, "collect_plot.py")
PYTHON = "/usr/bin/python3"

# The thesis's values (chapter 4)
FRICTION = [0.0, 0.01, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6, 0.7, 0.8]
ROLLING = [0.0, 0.01, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6]
N_RUNS = 168
COLUMNS = ["task", "friction", "rolling_friction", "run_dir"]
CSV_COLUMNS = ["mu_s", "mu_r", "mu_wall", "mu_wall_error", "mu_star", "mu_star_error", "nu",
               "nu_error", "I"]
SCRIPTS = ["common.sh", "task.sh", "run_local.sh", "submit.sh", "collect.sh", "prepare.sbatch",
           "array.sbatch"]
OUR_ENV = ("SCENE", "STUDY_DIR", "TALUS", "TABLE", "MPIRUN", "PREPARE_MPIRUN", "WORKDIR",
           "SUMMARY_NAME", "TASK_SH", "SBATCH", "PYTHON", "EXTRA_SETS", "TASKS")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

# A stand-in for talus: `analyse RUN -o OUT ...` records its arguments next to RUN
# (analyse_args.txt) and writes OUT (FAKE_ANALYSE=fail: exit 1, nothing written);
# `run ... -o DIR [--overwrite]` records its arguments in DIR/args.txt
# and, by FAKE_MODE: ok -> writes DIR/shear.summary.json with "completed": true, exit 0;
# fail -> exit 1; wait -> waits for SIGTERM, then writes DIR/term and exits 1 (as talus does).
# `prepare SCENE` creates $FAKE_SAMPLE.
FAKE_TALUS = r"""#!/bin/bash
set -euo pipefail
if [[ $1 == prepare ]]; then echo sample > "$FAKE_SAMPLE"; exit 0; fi
if [[ $1 == analyse ]]; then
  printf '%s\n' "$@" > "$(dirname "$2")/analyse_args.txt"
  [[ ${FAKE_ANALYSE:-ok} == ok ]] || { echo "fake talus: analysis failing" >&2; exit 1; }
  echo analysis > "$4"; exit 0
fi
out=""
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
  if [[ ${args[i]} == -o ]]; then out=${args[i+1]}; fi
done
mkdir -p "$out"
printf '%s\n' "$@" > "$out/args.txt"
case ${FAKE_MODE:-ok} in
  ok) printf '{\n  "completed": true,\n  "parameters": {}\n}\n' > "$out/shear.summary.json" ;;
  fail) echo "fake talus: failing" >&2; exit 1 ;;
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


def expected(n):
    """(mu_s, mu_r) of task n by the documented order task = i_mu_s * 12 + i_mu_r."""
    return FRICTION[n // 12], ROLLING[n % 12]


def critical_state(mu_s, mu_r):
    """A made-up critical state, a smooth function of the parameters."""
    return {"gamma_window": [2.0, 5.0], "rows": 1000,
            "mu_wall": 0.1 + 0.3 * mu_s + 0.2 * mu_r, "mu_wall_error": 0.011,
            "mu_star": 0.05 + 0.4 * mu_s + 0.3 * mu_r, "mu_star_error": 0.007,
            "packing_fraction": 0.82 - 0.05 * mu_s, "packing_fraction_error": 0.0012,
            "inertial_number": 1.5e-3}


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    if head[:8] != PNG_SIGNATURE or head[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", head[16:24])


class StudyCase(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="talus_shear_study_")
        self.study_dir = os.path.join(self.tmp, "study")
        self.sample = os.path.join(self.tmp, "sample.h5")
        self.scene = os.path.join(self.tmp, "scene.toml")
        with open(os.path.join(ROOT, "input", "shear.toml")) as f:
            text = f.read()
        old = 'file = "prepared/shear.sample.h5"'
        self.assertIn(old, text)
        self.scene_text = text.replace(old, 'file = "%s"' % self.sample)
        with open(self.scene, "w") as f:
            f.write(self.scene_text)
        self.talus = os.path.join(self.tmp, "fake_talus")
        write_exec(self.talus, FAKE_TALUS)
        _, self.rows = read_table()

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def env(self, **kw):
        env = {k: v for k, v in os.environ.items()
               if not k.startswith("SLURM_") and k not in OUR_ENV}
        env.update({"SCENE": self.scene, "STUDY_DIR": self.study_dir, "TALUS": self.talus,
                    "FAKE_SAMPLE": self.sample, "MPLBACKEND": "Agg",
                    "MPLCONFIGDIR": os.path.join(self.tmp, "mpl")})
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
        return os.path.join(self.study_dir, self.rows[n][3])

    def write_summary(self, n, completed, extra=None, name="shear.summary.json", analysed=True):
        """A summary; a completed run also gets its analysis file unless not `analysed`."""
        d = self.run_dir(n)
        os.makedirs(d, exist_ok=True)
        s = {"completed": completed}
        s.update(extra or {})
        with open(os.path.join(d, name), "w") as f:
            json.dump(s, f, indent=2)
        if completed and analysed:
            with open(os.path.join(d, "shear.analysis.h5"), "w") as f:
                f.write("analysis")

    def write_full_summary(self, n, **override):
        mu_s, mu_r = expected(n)
        state = critical_state(mu_s, mu_r)
        state.update(override)
        self.write_summary(n, True, {
            "parameters": {"pressure": 1e6, "velocity": 0.2, "friction": mu_s,
                           "rolling_friction": mu_r, "gamma": 5.0},
            "critical_state": state})


class Table(unittest.TestCase):
    def test_make_table_reproduces_checked_in_table(self):
        with tempfile.TemporaryDirectory(prefix="talus_shear_table_") as tmp:
            out = os.path.join(tmp, "table.csv")
            subprocess.run([PYTHON, "-B", os.path.join(STUDY, "make_table.py"), "-o", out],
                           check=True, stderr=subprocess.PIPE, timeout=60)
            with open(out) as a, open(TABLE) as b:
                self.assertEqual(a.read(), b.read(), "table.csv is not make_table.py's output")

    def test_table_content(self):
        header, rows = read_table()
        self.assertEqual(header, COLUMNS)
        self.assertEqual(len(rows), N_RUNS)
        self.assertEqual(len(FRICTION) * len(ROLLING), N_RUNS)
        self.assertEqual([int(r[0]) for r in rows], list(range(N_RUNS)))
        self.assertEqual(sorted({float(r[1]) for r in rows}), FRICTION)
        self.assertEqual(sorted({float(r[2]) for r in rows}), ROLLING)
        pairs = [(float(r[1]), float(r[2])) for r in rows]
        self.assertEqual(len(set(pairs)), N_RUNS)  # the full grid, each pair once
        dirs = [r[3] for r in rows]
        self.assertEqual(len(set(dirs)), N_RUNS)
        for d in dirs:
            self.assertRegex(d, r"^runs/[A-Za-z0-9._-]+$")
            self.assertNotIn("..", d)
        self.assertEqual(len({d.lower() for d in dirs}), N_RUNS)  # case-insensitive filesystems
        # the documented order: task = i_mu_s * 12 + i_mu_r (mu_r fastest)
        for r in rows:
            t = int(r[0])
            self.assertEqual(FRICTION.index(float(r[1])) * 12 + ROLLING.index(float(r[2])), t)
            self.assertEqual((float(r[1]), float(r[2])), expected(t))
        self.assertEqual(rows[0][3], "runs/mu0_mur0")
        self.assertEqual(rows[13][3], "runs/mu0.01_mur0.01")
        self.assertEqual(rows[167][3], "runs/mu0.8_mur0.6")
        # the values are TOML numbers as talus reads them
        for r in rows:
            for v in r[1:3]:
                self.assertRegex(v, r"^(0|[1-9][0-9]*)(\.[0-9]+)?$")

    def test_order_documented(self):
        for name in ("make_table.py", os.path.join("..", "README.md")):
            with open(os.path.join(STUDY, name)) as f:
                self.assertIn("i_mu_s * 12 + i_mu_r", f.read().replace("·", " * "), name)


class TaskDryRun(StudyCase):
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
        for n in (0, 1, 11, 12, 13, 50, 100, 155, 167):
            r = self.task("--dry-run", "--task", str(n))
            self.assertEqual(r.returncode, 0, r.stderr)
            lines = r.stdout.strip().splitlines()
            self.assertEqual(len(lines), 1, r.stdout)
            line = lines[0]
            mu_s, mu_r = expected(n)
            self.assertEqual(self.sets(line), {"laws.0.friction": mu_s,
                                               "laws.0.rolling_friction": mu_r}, line)
            words = line.split()
            self.assertEqual(words[:4], ["srun", self.talus, "run", self.scene])
            self.assertEqual(words[words.index("-o") + 1], self.run_dir(n))
            self.assertNotIn("--overwrite", words)
            self.assertIn("task %d" % n, r.stderr)
            self.assertFalse(os.path.exists(self.study_dir), "a dry run created files")
        # the strings of the table are passed on verbatim
        r = self.task("--dry-run", "--task", "25")
        self.assertIn("--set laws.0.friction=0.05 --set laws.0.rolling_friction=0.01 ",
                      r.stdout)

    def test_slurm_task_id_and_launcher(self):
        self.make_sample()
        r = self.task("--dry-run", SLURM_ARRAY_TASK_ID="42", MPIRUN="mpirun -n 2")
        self.assertEqual(r.returncode, 0, r.stderr)
        words = r.stdout.split()
        self.assertEqual(words[:4], ["mpirun", "-n", "2", self.talus])
        self.assertEqual(self.sets(r.stdout), {"laws.0.friction": expected(42)[0],
                                               "laws.0.rolling_friction": expected(42)[1]})
        self.assertIn(self.rows[42][3], r.stdout)
        r = self.task("--dry-run", "--task", "7", SLURM_ARRAY_TASK_ID="42", MPIRUN="")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.split()[:2], [self.talus, "run"])  # --task wins; serial
        self.assertIn(self.rows[7][3], r.stdout)

    def test_errors(self):
        self.make_sample()
        for bad in ("168", "169", "1000"):
            r = self.task("--dry-run", "--task", bad)
            self.assertEqual(r.returncode, 2)
            self.assertIn("task " + bad, r.stderr)
            self.assertIn("table.csv", r.stderr)
            self.assertIn("out of range", r.stderr)
            self.assertIn("0..167", r.stderr)
            self.assertEqual(r.stdout, "")
        r = self.task("--dry-run", SLURM_ARRAY_TASK_ID="168")
        self.assertEqual(r.returncode, 2)
        self.assertIn("out of range", r.stderr)
        for bad in ("-1", "abc", ""):
            r = self.task("--dry-run", "--task", bad)
            self.assertEqual(r.returncode, 2, bad)
            self.assertIn("table", r.stderr)
        r = self.task("--dry-run")  # no id at all
        self.assertEqual(r.returncode, 2)
        self.assertIn("SLURM_ARRAY_TASK_ID", r.stderr)
        missing = os.path.join(self.tmp, "nope.csv")
        r = self.task("--dry-run", "--task", "3", TABLE=missing)
        self.assertEqual(r.returncode, 2)
        self.assertIn(missing, r.stderr)
        self.assertIn("task 3", r.stderr)
        biaxial_table = os.path.join(ROOT, "jobs", "biaxial_study", "table.csv")
        r = self.task("--dry-run", "--task", "3", TABLE=biaxial_table)  # the wrong table
        self.assertEqual(r.returncode, 2)
        self.assertIn("header", r.stderr)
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

        self.write_summary(9, True, analysed=False)  # completed, not analysed: analysis only
        r = self.task("--dry-run", "--task", "9")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("analysing only", r.stderr)
        self.assertEqual(r.stdout, "")

        self.write_summary(11, False)
        r = self.task("--dry-run", "--task", "11")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("--overwrite", r.stdout.split())
        self.assertIn("from scratch", r.stderr)
        self.assertIn("\"completed\": false", r.stderr)

        os.makedirs(self.run_dir(12))
        with open(os.path.join(self.run_dir(12), "shear.h5"), "w") as f:
            f.write("partial")
        r = self.task("--dry-run", "--task", "12")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("--overwrite", r.stdout.split())
        self.assertIn("unfinished attempt", r.stderr)

        os.makedirs(self.run_dir(13))  # an empty folder: a fresh run
        r = self.task("--dry-run", "--task", "13")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertNotIn("--overwrite", r.stdout.split())

        # a biaxial summary name does not count: the shear summary is looked for
        self.write_summary(14, True, name="biaxial.summary.json")
        r = self.task("--dry-run", "--task", "14")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertNotIn("skip", r.stderr)
        self.assertIn("--overwrite", r.stdout.split())

    def test_scene_summary_name(self):
        # [shear] summary = "..." names the summary (as talus does); SUMMARY_NAME overrides
        self.make_sample()
        text = self.scene_text.replace("[shear]\n", '[shear]\nsummary = "custom.json"\n', 1)
        self.assertNotEqual(text, self.scene_text)
        with open(self.scene, "w") as f:
            f.write(text)
        self.write_summary(20, True, name="custom.json")
        r = self.task("--dry-run", "--task", "20")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("skip", r.stderr)
        self.write_summary(21, True)  # shear.summary.json is not the name now
        r = self.task("--dry-run", "--task", "21")
        self.assertIn("--overwrite", r.stdout.split())
        r = self.task("--dry-run", "--task", "21", SUMMARY_NAME="shear.summary.json")
        self.assertIn("skip", r.stderr)


class TaskRun(StudyCase):
    """Real runs of the scripts with the stand-in talus."""

    def test_run_then_skip(self):
        self.make_sample()
        r = self.task("--task", "15", MPIRUN="")
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(self.run_dir(15), "args.txt")) as f:
            args = f.read().split("\n")
        self.assertEqual(args[:2], ["run", self.scene])
        self.assertIn("laws.0.friction=0.01", args)
        self.assertIn("laws.0.rolling_friction=0.1", args)
        self.assertNotIn("--overwrite", args)
        for word in ("start", "mu_s=0.01", "mu_r=0.1", "end: exit status 0", "completed"):
            self.assertIn(word, r.stderr)
        with open(os.path.join(self.run_dir(15), "analyse_args.txt")) as f:
            self.assertEqual(f.read().split("\n")[:6],
                             ["analyse", os.path.join(self.run_dir(15), "shear.h5"), "-o",
                              os.path.join(self.run_dir(15), "shear.analysis.h5"), "--overwrite",
                              "--frames"])
        self.assertIn("analysis done", r.stderr)
        r = self.task("--task", "15", MPIRUN="")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("skip", r.stderr)

    def test_analysis_failure_then_analysis_only(self):
        self.make_sample()
        r = self.task("--task", "3", MPIRUN="", FAKE_ANALYSE="fail")
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("error: the analysis of", r.stderr)
        analysis = os.path.join(self.run_dir(3), "shear.analysis.h5")
        self.assertFalse(os.path.exists(analysis))
        os.remove(os.path.join(self.run_dir(3), "args.txt"))
        r = self.task("--task", "3", MPIRUN="")  # completed: only the analysis is run again
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("analysing only", r.stderr)
        self.assertTrue(os.path.exists(analysis))
        self.assertFalse(os.path.exists(os.path.join(self.run_dir(3), "args.txt")))
        r = self.task("--task", "3", MPIRUN="")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("skip", r.stderr)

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

    def test_sigterm_is_passed_on(self):
        self.make_sample()
        p = subprocess.Popen([TASK_SH, "--task", "8"], cwd=ROOT,
                             env=self.env(MPIRUN="", FAKE_MODE="wait"),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             universal_newlines=True)
        started = os.path.join(self.run_dir(8), "started")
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
        self.assertEqual(p.returncode, 1, err)
        self.assertTrue(os.path.exists(os.path.join(self.run_dir(8), "term")),
                        "talus did not get the SIGTERM")
        self.assertIn("SIGTERM", err)
        self.assertIn("end: exit status 1", err)

    def test_array_sbatch_without_slurm(self):
        self.make_sample()
        r = self.run_cmd(["bash", os.path.join(STUDY, "array.sbatch")],
                         SLURM_ARRAY_TASK_ID="9", MPIRUN="")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.exists(os.path.join(self.run_dir(9), "shear.summary.json")))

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
        r = self.run_cmd([script, "--tasks", "0-2,14", "--dry-run"])
        self.assertEqual(r.returncode, 0, r.stderr)
        lines = r.stdout.strip().splitlines()
        self.assertEqual(len(lines), 4)
        self.assertTrue(all(line.startswith(self.talus + " run ") for line in lines), lines)
        self.assertIn(self.rows[14][3], lines[3])
        r = self.run_cmd([script, "--tasks", "0-2,14"])
        self.assertEqual(r.returncode, 0, r.stderr)
        for n in (0, 1, 2, 14):
            self.assertTrue(os.path.exists(os.path.join(self.run_dir(n), "shear.summary.json")))
        self.assertFalse(os.path.exists(self.run_dir(3)))
        r = self.run_cmd([script, "--tasks", "6"], FAKE_MODE="fail")
        self.assertEqual(r.returncode, 1)
        self.assertIn("failed", r.stderr)
        r = self.run_cmd([script, "--tasks", "166-169"])
        self.assertEqual(r.returncode, 2)
        self.assertIn("out of range", r.stderr)
        r = self.run_cmd([script, "--tasks", "x"])
        self.assertNotEqual(r.returncode, 0)


class Collect(StudyCase):
    def read_csv(self, path):
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        return rows[0], rows[1:]

    def test_collect(self):
        complete = list(range(12)) + [24, 30, 167]  # mu_s = 0 for every mu_r, and a few more
        for n in complete:
            self.write_full_summary(n)
        self.write_summary(12, False)
        os.makedirs(self.run_dir(13))
        with open(os.path.join(self.run_dir(13), "shear.h5"), "w") as f:
            f.write("partial")
        r = self.run_cmd([os.path.join(STUDY, "collect.sh")], timeout=240)
        self.assertEqual(r.returncode, 1, r.stderr)  # runs missing
        self.assertIn("168 runs: 15 complete, 0 failed, 1 incomplete, 1 partial, 151 missing", r.stderr)
        with open(os.path.join(self.study_dir, "missing_tasks.txt")) as f:
            self.assertEqual(f.read().strip(), "12-23,25-29,31-166")
        with open(os.path.join(self.study_dir, "collect.csv"), newline="") as f:
            status = {int(row["task"]): row["status"] for row in csv.DictReader(f)}
        self.assertEqual(len(status), N_RUNS)
        self.assertEqual([status[n] for n in range(15)], ["complete"] * 12 +
                         ["incomplete", "partial", "missing"])

        header, rows = self.read_csv(os.path.join(self.study_dir, "critical_state.csv"))
        self.assertEqual(header, CSV_COLUMNS)
        self.assertEqual(len(rows), len(complete))
        for n, row in zip(complete, rows):  # task order
            mu_s, mu_r = expected(n)
            self.assertEqual((float(row[0]), float(row[1])), (mu_s, mu_r))
            s = critical_state(mu_s, mu_r)
            want = [s["mu_wall"], s["mu_wall_error"], s["mu_star"], s["mu_star_error"],
                    s["packing_fraction"], s["packing_fraction_error"], s["inertial_number"]]
            self.assertEqual([float(x) for x in row[2:]], want, row)
        self.assertEqual(rows[-1][:2], ["0.8", "0.6"])  # the table's strings

        png = os.path.join(self.study_dir, "mu_star_map.png")
        size = png_size(png)
        self.assertIsNotNone(size, "mu_star_map.png is not a PNG")
        self.assertGreater(size[0], size[1])  # two panels side by side
        self.assertGreater(os.path.getsize(png), 10000)
        leftovers = [f for f in os.listdir(self.study_dir) if ".tmp" in f]
        self.assertEqual(leftovers, [])

    def test_collect_all_complete(self):
        for n in range(N_RUNS):
            self.write_full_summary(n)
        r = self.run_cmd([os.path.join(STUDY, "collect.sh")], timeout=240)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("168 runs: 168 complete, 0 failed, 0 incomplete, 0 partial, 0 missing", r.stderr)
        with open(os.path.join(self.study_dir, "missing_tasks.txt")) as f:
            self.assertEqual(f.read().strip(), "")
        _, rows = self.read_csv(os.path.join(self.study_dir, "critical_state.csv"))
        self.assertEqual(len(rows), N_RUNS)
        self.assertEqual({(float(r[0]), float(r[1])) for r in rows},
                         {(a, b) for a in FRICTION for b in ROLLING})
        self.assertIsNotNone(png_size(os.path.join(self.study_dir, "mu_star_map.png")))

    def test_collect_nothing(self):
        os.makedirs(self.study_dir)
        r = self.run_cmd([os.path.join(STUDY, "collect.sh")])
        self.assertEqual(r.returncode, 1)
        self.assertIn("0 complete", r.stderr)
        with open(os.path.join(self.study_dir, "missing_tasks.txt")) as f:
            self.assertEqual(f.read().strip(), "0-167")
        self.assertFalse(os.path.exists(os.path.join(self.study_dir, "critical_state.csv")))
        r = self.run_cmd([os.path.join(STUDY, "collect.sh")],
                         STUDY_DIR=os.path.join(self.tmp, "none"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("not found", r.stderr)

    def test_collect_plot_left_out_and_null(self):
        self.write_full_summary(0)
        self.write_full_summary(1, mu_star=None, mu_star_error=None)  # talus's null (NaN)
        self.write_full_summary(2)
        with open(os.path.join(self.run_dir(2), "shear.summary.json")) as f:
            s = json.load(f)
        s["parameters"]["friction"] = 0.3  # not the table's mu_s = 0
        with open(os.path.join(self.run_dir(2), "shear.summary.json"), "w") as f:
            json.dump(s, f)
        self.write_summary(3, True)  # no critical_state
        os.makedirs(self.run_dir(4))
        with open(os.path.join(self.run_dir(4), "shear.summary.json"), "w") as f:
            f.write('{"completed": true, "critical_state": {')  # truncated
        out = os.path.join(self.tmp, "plots")
        r = self.run_cmd([PYTHON, "-B", COLLECT_PLOT, "--dir", self.study_dir, "-o", out])
        self.assertEqual(r.returncode, 1, r.stderr)  # runs left out
        self.assertIn("task 2", r.stderr)
        self.assertIn("parameters differ", r.stderr)
        self.assertIn("task 3", r.stderr)
        self.assertIn("task 4", r.stderr)
        self.assertIn("2 completed run(s) of 168, 3 left out", r.stderr)
        _, rows = self.read_csv(os.path.join(out, "critical_state.csv"))
        self.assertEqual([r[:2] for r in rows], [["0", "0"], ["0", "0.01"]])
        self.assertEqual(rows[1][4:6], ["", ""])  # null -> empty cells
        self.assertNotEqual(rows[1][2], "")
        self.assertIsNotNone(png_size(os.path.join(out, "mu_star_map.png")))
        self.assertFalse(os.path.exists(os.path.join(self.study_dir, "critical_state.csv")))

    def test_collect_plot_bad_input(self):
        os.makedirs(self.study_dir)
        biaxial_table = os.path.join(ROOT, "jobs", "biaxial_study", "table.csv")
        r = self.run_cmd([PYTHON, "-B", COLLECT_PLOT, "--dir", self.study_dir,
                          "--table", biaxial_table])
        self.assertEqual(r.returncode, 2)
        self.assertIn("header", r.stderr)
        r = self.run_cmd([PYTHON, "-B", COLLECT_PLOT, "--dir", os.path.join(self.tmp, "none")])
        self.assertEqual(r.returncode, 2)
        r = self.run_cmd([PYTHON, "-B", COLLECT_PLOT, "--dir", self.study_dir,
                          "--mu-s-lines", "a,b"])
        self.assertEqual(r.returncode, 2)
        r = self.run_cmd([PYTHON, "-B", COLLECT_PLOT, "--dir", self.study_dir])
        self.assertEqual(r.returncode, 1)  # nothing completed
        self.assertEqual(os.listdir(self.study_dir), [])


class Submit(StudyCase):
    def test_dry_run(self):
        r = self.run_cmd([os.path.join(STUDY, "submit.sh"), "--dry-run"], PATH="/usr/bin:/bin")
        self.assertEqual(r.returncode, 0, r.stderr)
        lines = r.stdout.strip().splitlines()
        self.assertEqual(len(lines), 3, r.stdout)
        self.assertTrue(all(line.startswith("sbatch --parsable") for line in lines))
        self.assertTrue(lines[0].endswith("jobs/shear_study/prepare.sbatch"))
        self.assertTrue(lines[1].endswith("jobs/shear_study/array.sbatch"))
        self.assertTrue(lines[2].endswith("jobs/shear_study/collect.sh"))
        self.assertIn("--dependency=afterok:PREPARE_JOBID", lines[1])
        self.assertIn("--dependency=afterany:ARRAY_JOBID", lines[2])
        self.assertNotIn("--dependency", lines[0])
        for line in lines:
            self.assertIn("--chdir=" + ROOT, line)
            self.assertIn("--output=" + os.path.join(self.study_dir, "logs"), line)
            self.assertNotIn("biaxial", line)
        self.assertIn("dependency chain", r.stderr)
        self.assertFalse(os.path.exists(self.study_dir), "a dry run created files")
        r = self.run_cmd([os.path.join(STUDY, "submit.sh"), "--dry-run", "--array", "3,17-20",
                          "--", "--time=1:00:00"])
        self.assertEqual(r.returncode, 0, r.stderr)
        array_line = r.stdout.strip().splitlines()[1]
        self.assertIn("--array=3,17-20", array_line)
        self.assertIn("--time=1:00:00", array_line)
        r = self.run_cmd([os.path.join(STUDY, "submit.sh"), "--dry-run", "--bogus"])
        self.assertEqual(r.returncode, 2)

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
        self.assertTrue(calls[0].endswith("jobs/shear_study/prepare.sbatch"))
        self.assertIn("--dependency=afterok:1001 ", calls[1])  # ";clusterA" stripped
        self.assertTrue(calls[1].endswith("jobs/shear_study/array.sbatch"))
        self.assertIn("--dependency=afterany:1002 ", calls[2])
        self.assertTrue(calls[2].endswith("jobs/shear_study/collect.sh"))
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
        self.assertTrue(any(re.fullmatch(r"--array=0-167%[0-9]+", o) for o in opts), opts)
        self.assertIn("--ntasks=1", opts)
        self.assertIn("--requeue", opts)
        self.assertTrue(any(re.fullmatch(r"--signal=B:TERM@[0-9]+", o) for o in opts), opts)
        self.assertTrue(any(o.startswith("--time=") for o in opts), opts)
        with open(os.path.join(STUDY, "array.sbatch")) as f:
            lines = f.read().splitlines()
        text = "\n".join(lines)
        self.assertIn("docs/performance.md", text)
        self.assertIn('"Simple shear test"', text)
        # the --time line says where its value comes from, right above it
        i = next(k for k, line in enumerate(lines) if line.startswith("#SBATCH --time="))
        self.assertIn("performance.md", lines[i - 1])
        self.assertIn("Simple shear test", lines[i - 1])
        for name in ("prepare.sbatch", "collect.sh"):
            self.assertTrue(any(o.startswith("--time=") for o in self.sbatch_options(name)))
        for name in ("array.sbatch", "prepare.sbatch", "collect.sh"):
            for o in self.sbatch_options(name):
                self.assertNotIn("biaxial", o, name)

    def test_executable_and_strict(self):
        for name in SCRIPTS + ["make_table.py", "collect_plot.py"]:
            path = os.path.join(STUDY, name)
            if name != "common.sh":
                self.assertTrue(os.access(path, os.X_OK), name + " is not executable")
            if name.endswith((".sh", ".sbatch")) and name != "common.sh":
                with open(path) as f:
                    self.assertIn("\nset -euo pipefail\n", f.read(), name)
        for name in SCRIPTS:  # no path into the biaxial study
            with open(os.path.join(STUDY, name)) as f:
                text = f.read()
            self.assertNotIn("biaxial_study/", text.replace("jobs/biaxial_study/common.sh", ""),
                             name)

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
