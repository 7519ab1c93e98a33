#!/usr/bin/python3
"""Tests of the two SLURM-array studies' job scripts (jobs/biaxial_study, jobs/shear_study, both
thin wrappers over jobs/lib/study.sh), without SLURM and without talus.

    /usr/bin/python3 tests/tools/test_study.py [biaxial] [shear] [-v] [unittest options]

With no study named, both are tested (ctest runs one study per test: tools.biaxial_study,
tools.shear_study). The checks shared by the studies are written once (the *Checks classes) and
run for each study from its description (Study: the folder, scene, table columns and values,
task order, the collect outputs, ...); what only one study has is in its own classes
(Biaxial*, Shear*).

For each study it checks the parameter table (make_table.py reproduces the checked-in
table.csv; the row count, task ids in the documented order, exactly the thesis's value sets,
unique parameter tuples and filesystem-safe unique run folders); task.sh --dry-run (the --set
values, EXTRA_SETS, -o folder and launcher for several tasks), its errors (task out of range,
bad id, missing or wrong table, missing sample) and its skip / restart logic (summary
"completed": true -> skip; "completed": false or partial output -> --overwrite; resuming from a
checkpoint; the scene's summary name); task.sh, array.sbatch, prepare.sbatch and run_local.sh
for real with a stand-in talus (a shell script), including the run-folder lock and SIGTERM
being passed on to it (through scancel under srun, then a requeue); collect.sh on a fake study
folder (classification, missing list, TASKS / --tasks); submit.sh --dry-run and submit.sh with
a stand-in sbatch (the dependency chain prepare -afterok-> array -afterany-> collect); the
#SBATCH headers; shellcheck on the scripts when shellcheck is installed.
Biaxial only: the Mohr-Coulomb fit of collect.sh and failed (invalid) runs. Shear only: the
`talus analyse` of a completed run, collect_plot.py (critical_state.csv values,
mu_star_map.png, runs left out) and the documented --time of array.sbatch.
Everything is written in temporary folders, removed at the end. Exit status non-zero on failure.
"""
import csv
import dataclasses
import json
import math
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
import unittest
from typing import Callable

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
PYTHON = "/usr/bin/python3"
SCRIPTS = ["common.sh", "task.sh", "run_local.sh", "submit.sh", "collect.sh", "prepare.sbatch",
           "array.sbatch"]
OUR_ENV = ("SCENE", "STUDY_DIR", "TALUS", "TABLE", "MPIRUN", "PREPARE_MPIRUN", "WORKDIR",
           "SUMMARY_NAME", "TASK_SH", "SBATCH", "PYTHON", "EXTRA_SETS", "TASKS",
           "SLURM_JOB_ID", "STUDY_REQUEUE", "STUDY_MAX_REQUEUES", "CHECKPOINT_MINUTES")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@dataclasses.dataclass
class Study:
    """What the shared checks need to know of a study."""
    name: str                   # the protocol: input/<name>.toml, <name>.summary.json, ...
    other: str                  # the other study's name (its paths must not leak in)
    n_runs: int
    columns: list               # table.csv's header
    values: list                # the thesis's values of each parameter column, in order
    set_keys: list              # the scene key of each parameter column
    order: Callable             # the documented task id of the value indices
    expected: Callable          # task id -> the parameter values
    dirs_at: dict               # task id -> its run_dir in the table
    number_re: str              # how the table writes the values (TOML numbers)
    dry_tasks: tuple            # tasks checked by task.sh --dry-run
    extra_sets: str             # an EXTRA_SETS value ...
    extra_values: dict          # ... and the --set it gives
    run_task: int               # the task run for real, then skipped ...
    run_args: list              # ... with these talus arguments ...
    run_words: tuple            # ... and these words in its log
    local_spec: str             # run_local.sh --tasks ...
    local_tasks: tuple          # ... these tasks
    analyses: bool              # a completed run is analysed (<name>.analysis.h5)
    collect_outputs: list       # what collect.sh writes besides collect.csv and missing_tasks
    python_scripts: list        # the study folder's Python scripts

    @property
    def folder(self):
        return self.name + "_study"

    @property
    def dir(self):
        return os.path.join(ROOT, "jobs", self.folder)

    @property
    def table(self):
        return os.path.join(self.dir, "table.csv")

    @property
    def task_sh(self):
        return os.path.join(self.dir, "task.sh")

    @property
    def summary(self):
        return self.name + ".summary.json"

    def script(self, name):
        return os.path.join(self.dir, name)

    def sets_of(self, n):
        return dict(zip(self.set_keys, self.expected(n)))


# The biaxial study (chapter 3): task = ((i_mu * 3 + i_mur) * 6 + i_sa) * 5 + i_p
B_FRICTION = [0.01, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
B_ROLLING = [0.0, 0.1, 0.25]
B_BOND = [0.0, 1e6, 2e6, 4e6, 10e6, 20e6]
B_PRESSURE = [1e6, 2e6, 4e6, 8e6, 16e6]


def biaxial_expected(n):
    i_p = n % 5
    i_sa = n // 5 % 6
    i_mur = n // 30 % 3
    i_mu = n // 90
    return B_FRICTION[i_mu], B_ROLLING[i_mur], B_BOND[i_sa], B_PRESSURE[i_p]


BIAXIAL = Study(
    name="biaxial", other="shear", n_runs=630,
    columns=["task", "friction", "rolling_friction", "bond_strength", "pressure", "run_dir"],
    values=[B_FRICTION, B_ROLLING, B_BOND, B_PRESSURE],
    set_keys=["laws.0.friction", "laws.0.rolling_friction", "laws.0.bond_strength",
              "biaxial.pressure"],
    order=lambda i: ((i[0] * 3 + i[1]) * 6 + i[2]) * 5 + i[3],
    expected=biaxial_expected,
    dirs_at={0: "runs/mu0.01_mur0_sa0_p1e6", 629: "runs/mu0.6_mur0.25_sa20e6_p16e6"},
    number_re=r"^(0|[1-9][0-9]*)(\.[0-9]+)?(e[0-9]+)?$",
    dry_tasks=(0, 1, 17, 123, 314, 500, 629),
    extra_sets="biaxial.axial_strain=0.001  solver.dt=2e-4",
    extra_values={"biaxial.axial_strain": 0.001, "solver.dt": 2e-4},
    run_task=3, run_args=["laws.0.bond_strength=0", "biaxial.pressure=8e6"],
    run_words=("start", "mu_s=0.01", "p=8e6", "end: exit status 0", "completed"),
    local_spec="0-2,5", local_tasks=(0, 1, 2, 5),
    analyses=False,
    collect_outputs=["mohr_coulomb.json", "mohr_coulomb.csv"],
    python_scripts=["make_table.py"])

# The simple shear study (chapter 4): task = i_mu_s * 12 + i_mu_r
S_FRICTION = [0.0, 0.01, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6, 0.7, 0.8]
S_ROLLING = [0.0, 0.01, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6]
S_CSV_COLUMNS = ["mu_s", "mu_r", "mu_wall", "mu_wall_error", "mu_star", "mu_star_error", "nu",
                 "nu_error", "I"]


def shear_expected(n):
    """(mu_s, mu_r) of task n by the documented order task = i_mu_s * 12 + i_mu_r."""
    return S_FRICTION[n // 12], S_ROLLING[n % 12]


SHEAR = Study(
    name="shear", other="biaxial", n_runs=168,
    columns=["task", "friction", "rolling_friction", "run_dir"],
    values=[S_FRICTION, S_ROLLING],
    set_keys=["laws.0.friction", "laws.0.rolling_friction"],
    order=lambda i: i[0] * 12 + i[1],
    expected=shear_expected,
    dirs_at={0: "runs/mu0_mur0", 13: "runs/mu0.01_mur0.01", 167: "runs/mu0.8_mur0.6"},
    number_re=r"^(0|[1-9][0-9]*)(\.[0-9]+)?$",
    dry_tasks=(0, 1, 11, 12, 13, 50, 100, 155, 167),
    extra_sets="shear.gamma=0.01  solver.dt=2e-4",
    extra_values={"shear.gamma": 0.01, "solver.dt": 2e-4},
    run_task=15, run_args=["laws.0.friction=0.01", "laws.0.rolling_friction=0.1"],
    run_words=("start", "mu_s=0.01", "mu_r=0.1", "end: exit status 0", "completed"),
    local_spec="0-2,14", local_tasks=(0, 1, 2, 14),
    analyses=True,
    collect_outputs=["critical_state.csv", "mu_star_map.png"],
    python_scripts=["make_table.py", "collect_plot.py"])

STUDIES = {s.name: s for s in (BIAXIAL, SHEAR)}

# A stand-in for talus (PROTOCOL: the study's): `analyse RUN -o OUT ...` records its arguments
# next to RUN (analyse_args.txt) and writes OUT (FAKE_ANALYSE=fail: exit 1, nothing written);
# `run ... -o DIR [--overwrite]` records its arguments in DIR/args.txt
# and, by FAKE_MODE: ok -> writes DIR/PROTOCOL.summary.json with "completed": true, exit 0;
# fail -> exit 1; invalid -> a summary "completed": false with a "failure", exit 1 (a test
# that became invalid); wait -> waits for SIGTERM, then writes DIR/term and exits 1 (as talus
# does). `prepare SCENE` creates $FAKE_SAMPLE.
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
  ok) printf '{\n  "completed": true,\n  "parameters": {}\n}\n' > "$out/PROTOCOL.summary.json" ;;
  fail) echo "fake talus: failing" >&2; exit 1 ;;
  invalid) printf '{\n  "completed": false,\n  "failure": "PROTOCOL: 1 disk(s) left the sample",\n  "parameters": {}\n}\n' > "$out/PROTOCOL.summary.json"; exit 1 ;;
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


def read_table(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def read_csv(path):
    return read_table(path)


def write_exec(path, text):
    with open(path, "w") as f:
        f.write(text)
    os.chmod(path, 0o755)


def major_stress(p, phi_deg, c):
    s = math.sin(math.radians(phi_deg))
    return p * (1 + s) / (1 - s) + 2 * c * math.cos(math.radians(phi_deg)) / (1 - s)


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


def sets(line):
    """The --set key=value pairs of a command line, values as floats."""
    words = line.split()
    out = {}
    for i, w in enumerate(words):
        if w == "--set":
            k, v = words[i + 1].split("=", 1)
            out[k] = float(v)
    return out


class StudyCase(unittest.TestCase):
    """A temporary study folder, scene, sample path and stand-in talus for study S."""
    S = None

    def setUp(self):
        S = self.S
        self.tmp = tempfile.mkdtemp(prefix="talus_%s_study_" % S.name)
        self.study_dir = os.path.join(self.tmp, "study")
        self.sample = os.path.join(self.tmp, "sample.h5")
        self.scene = os.path.join(self.tmp, "scene.toml")
        with open(os.path.join(ROOT, "input", S.name + ".toml")) as f:
            text = f.read()
        old = 'file = "prepared/%s.sample.h5"' % S.name
        self.assertIn(old, text)
        self.scene_text = text.replace(old, 'file = "%s"' % self.sample)
        with open(self.scene, "w") as f:
            f.write(self.scene_text)
        self.talus = os.path.join(self.tmp, "fake_talus")
        write_exec(self.talus, FAKE_TALUS.replace("PROTOCOL", S.name))
        _, self.rows = read_table(S.table)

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
        return self.run_cmd([self.S.task_sh] + list(args), **env)

    def collect(self, *args, timeout=120, **env):
        return self.run_cmd([self.S.script("collect.sh")] + list(args), timeout=timeout, **env)

    def make_sample(self):
        with open(self.sample, "w") as f:
            f.write("sample")

    def run_dir(self, n):
        return os.path.join(self.study_dir, self.rows[n][-1])

    def write_summary(self, n, completed, extra=None, name=None, analysed=True):
        """A summary; a completed run of a study that analyses its runs also gets its
        analysis file unless not `analysed`."""
        d = self.run_dir(n)
        os.makedirs(d, exist_ok=True)
        s = {"completed": completed}
        s.update(extra or {})
        with open(os.path.join(d, name or self.S.summary), "w") as f:
            json.dump(s, f, indent=2)
        if completed and analysed and self.S.analyses:
            with open(os.path.join(d, self.S.name + ".analysis.h5"), "w") as f:
                f.write("analysis")

    def write_partial(self, n):
        """An unfinished attempt's output: no summary."""
        os.makedirs(self.run_dir(n))
        with open(os.path.join(self.run_dir(n), self.S.name + ".h5"), "w") as f:
            f.write("partial")

    def write_complete(self, n):
        """A completed run with the results collect.sh uses."""
        raise NotImplementedError


class BiaxialCase(StudyCase):
    S = BIAXIAL

    def write_complete(self, n):
        mu, mur, sa, p = (float(x) for x in self.rows[n][1:5])
        params = {"pressure": p, "friction": mu, "rolling_friction": mur, "bond_strength": sa}
        states = {"peak": {"sigma1": major_stress(p, 30.0, 1e5), "sigma2": p},
                  "peak_search": {"status": "found"},
                  "residual": {"sigma1": major_stress(p, 20.0, 0.0), "sigma2": p}}
        self.write_summary(n, True, dict(parameters=params, **states))


class ShearCase(StudyCase):
    S = SHEAR

    def write_full_summary(self, n, **override):
        mu_s, mu_r = shear_expected(n)
        state = critical_state(mu_s, mu_r)
        state.update(override)
        self.write_summary(n, True, {
            "parameters": {"pressure": 1e6, "velocity": 0.2, "friction": mu_s,
                           "rolling_friction": mu_r, "gamma": 5.0},
            "critical_state": state})

    write_complete = write_full_summary


# ---------------------------------------------------------------------------------------------
# The checks shared by the studies (mixins: each study's classes below run them)

class TableChecks:
    def test_make_table_reproduces_checked_in_table(self):
        S = self.S
        with tempfile.TemporaryDirectory(prefix="talus_%s_table_" % S.name) as tmp:
            out = os.path.join(tmp, "table.csv")
            subprocess.run([PYTHON, "-B", S.script("make_table.py"), "-o", out],
                           check=True, stderr=subprocess.PIPE, timeout=60)
            with open(out) as a, open(S.table) as b:
                self.assertEqual(a.read(), b.read(), "table.csv is not make_table.py's output")

    def test_table_content(self):
        S = self.S
        n_runs = S.n_runs
        header, rows = read_table(S.table)
        self.assertEqual(header, S.columns)
        self.assertEqual(len(rows), n_runs)
        self.assertEqual(math.prod(len(v) for v in S.values), n_runs)
        self.assertEqual([int(r[0]) for r in rows], list(range(n_runs)))
        for k, values in enumerate(S.values):
            self.assertEqual({float(r[1 + k]) for r in rows}, set(values))
            self.assertEqual(sorted({float(r[1 + k]) for r in rows}), values)
        tuples = [tuple(float(x) for x in r[1:-1]) for r in rows]
        self.assertEqual(len(set(tuples)), n_runs)  # the full grid, each tuple once
        dirs = [r[-1] for r in rows]
        self.assertEqual(len(set(dirs)), n_runs)
        for d in dirs:
            self.assertRegex(d, r"^runs/[A-Za-z0-9._-]+$")
            self.assertNotIn("..", d)
        self.assertEqual(len({d.lower() for d in dirs}), n_runs)  # case-insensitive filesystems
        # the documented order (Study.order)
        for r in rows:
            t = int(r[0])
            i = [values.index(float(x)) for values, x in zip(S.values, r[1:-1])]
            self.assertEqual(S.order(i), t)
            self.assertEqual(tuple(float(x) for x in r[1:-1]), S.expected(t))
        for t, d in S.dirs_at.items():
            self.assertEqual(rows[t][-1], d)
        # the values are TOML numbers as talus reads them
        for r in rows:
            for v in r[1:-1]:
                self.assertRegex(v, S.number_re)


class TaskDryRunChecks:
    def test_set_values(self):
        self.make_sample()
        for n in self.S.dry_tasks:
            r = self.task("--dry-run", "--task", str(n))
            self.assertEqual(r.returncode, 0, r.stderr)
            lines = r.stdout.strip().splitlines()
            self.assertEqual(len(lines), 1, r.stdout)
            line = lines[0]
            self.assertEqual(sets(line), self.S.sets_of(n), line)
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
        self.assertEqual(sets(r.stdout)["laws.0.friction"], self.S.expected(42)[0])
        self.assertEqual(sets(r.stdout), self.S.sets_of(42))
        self.assertIn(self.rows[42][-1], r.stdout)
        r = self.task("--dry-run", "--task", "7", SLURM_ARRAY_TASK_ID="42", MPIRUN="")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.split()[:2], [self.talus, "run"])  # --task wins; serial
        self.assertIn(self.rows[7][-1], r.stdout)

    def test_extra_sets(self):
        # EXTRA_SETS: every run gets them after the table's (a shortened smoke test)
        self.make_sample()
        r = self.task("--dry-run", "--task", "17", EXTRA_SETS=self.S.extra_sets)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(sets(r.stdout), dict(self.S.sets_of(17), **self.S.extra_values),
                         r.stdout)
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
        n_runs = self.S.n_runs
        for bad in (str(n_runs), str(n_runs + 1), "1000"):
            r = self.task("--dry-run", "--task", bad)
            self.assertEqual(r.returncode, 2)
            self.assertIn("task " + bad, r.stderr)
            self.assertIn("table.csv", r.stderr)
            self.assertIn("out of range", r.stderr)
            self.assertIn("0..%d" % (n_runs - 1), r.stderr)
            self.assertEqual(r.stdout, "")
        r = self.task("--dry-run", SLURM_ARRAY_TASK_ID=str(n_runs))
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
        other_table = STUDIES[self.S.other].table
        r = self.task("--dry-run", "--task", "3", TABLE=other_table)  # the wrong table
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

        self.write_summary(11, False)
        r = self.task("--dry-run", "--task", "11")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("--overwrite", r.stdout.split())
        self.assertIn("from scratch", r.stderr)
        self.assertIn("\"completed\": false", r.stderr)

        self.write_partial(12)
        r = self.task("--dry-run", "--task", "12")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("--overwrite", r.stdout.split())
        self.assertIn("unfinished attempt", r.stderr)

        os.makedirs(self.run_dir(13))  # an empty folder: a fresh run
        r = self.task("--dry-run", "--task", "13")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertNotIn("--overwrite", r.stdout.split())
        self.assertIn("--restart", r.stdout.split())  # every attempt: talus resumes or starts

    def test_resume_from_checkpoint(self):
        # an unfinished attempt that left a checkpoint: resumed from it (talus --restart)
        self.make_sample()
        checkpoints = os.path.join(self.run_dir(14), self.S.name + ".checkpoint")
        os.makedirs(os.path.join(checkpoints, "step-000000004000"))
        os.makedirs(os.path.join(checkpoints, "step-000000008000.tmp"))
        r = self.task("--dry-run", "--task", "14", CHECKPOINT_MINUTES="7")
        self.assertEqual(r.returncode, 0, r.stderr)
        words = r.stdout.split()
        self.assertIn("--restart", words)
        self.assertEqual(words[words.index("--checkpoint-minutes") + 1], "7")
        self.assertIn("resuming from the newest valid checkpoint", r.stderr)
        self.assertIn("step-000000004000", r.stderr)
        self.assertNotIn("from scratch", r.stderr)

    def test_other_summary_name_does_not_count(self):
        # the other study's summary name does not count: this study's summary is looked for
        self.make_sample()
        self.write_summary(14, True, name=self.S.other + ".summary.json")
        r = self.task("--dry-run", "--task", "14")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertNotIn("skip", r.stderr)
        self.assertIn("--overwrite", r.stdout.split())

    def test_scene_summary_name(self):
        # [<protocol>] summary = "..." names the summary (as talus does); SUMMARY_NAME overrides
        self.make_sample()
        section = "[%s]\n" % self.S.name
        text = self.scene_text.replace(section, section + 'summary = "custom.json"\n', 1)
        self.assertNotEqual(text, self.scene_text)
        with open(self.scene, "w") as f:
            f.write(text)
        self.write_summary(20, True, name="custom.json")
        r = self.task("--dry-run", "--task", "20")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("skip", r.stderr)
        self.write_summary(21, True)  # <protocol>.summary.json is not the name now
        r = self.task("--dry-run", "--task", "21")
        self.assertIn("--overwrite", r.stdout.split())
        r = self.task("--dry-run", "--task", "21", SUMMARY_NAME=self.S.summary)
        self.assertIn("skip", r.stderr)


class TaskRunChecks:
    """Real runs of the scripts with the stand-in talus."""

    def check_analysis(self, n, r):
        """What a completed run's task did about the analysis (the study's own)."""
        raise NotImplementedError

    def test_run_then_skip(self):
        self.make_sample()
        n = self.S.run_task
        r = self.task("--task", str(n), MPIRUN="")
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(self.run_dir(n), "args.txt")) as f:
            args = f.read().split("\n")
        self.assertEqual(args[:2], ["run", self.scene])
        for arg in self.S.run_args:
            self.assertIn(arg, args)
        self.assertNotIn("--overwrite", args)
        for word in self.S.run_words:
            self.assertIn(word, r.stderr)
        self.check_analysis(n, r)
        r = self.task("--task", str(n), MPIRUN="")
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
            r = self.task("--task", "8", MPIRUN="", STUDY_LOCK_WAIT="1")
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("another attempt is running", r.stderr)
            self.assertIn("waited 1 s", r.stderr)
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
        p = subprocess.Popen([self.S.task_sh, "--task", str(n)], cwd=ROOT, env=self.env(**env),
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
        r = self.run_cmd(["bash", self.S.script("array.sbatch")],
                         SLURM_ARRAY_TASK_ID="9", MPIRUN="")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.exists(os.path.join(self.run_dir(9), self.S.summary)))

    def test_prepare(self):
        r = self.run_cmd(["bash", self.S.script("prepare.sbatch")], PREPARE_MPIRUN="")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(os.path.exists(self.sample))
        r = self.run_cmd(["bash", self.S.script("prepare.sbatch")], PREPARE_MPIRUN="",
                         TALUS="/nonexistent/talus")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("skip", r.stderr)

    def test_run_local(self):
        self.make_sample()
        S = self.S
        script = S.script("run_local.sh")
        r = self.run_cmd([script, "--tasks", S.local_spec, "--dry-run"])
        self.assertEqual(r.returncode, 0, r.stderr)
        lines = r.stdout.strip().splitlines()
        self.assertEqual(len(lines), 4)
        self.assertTrue(all(line.startswith(self.talus + " run ") for line in lines), lines)
        self.assertIn(self.rows[S.local_tasks[3]][-1], lines[3])
        r = self.run_cmd([script, "--tasks", S.local_spec])
        self.assertEqual(r.returncode, 0, r.stderr)
        for n in S.local_tasks:
            self.assertTrue(os.path.exists(os.path.join(self.run_dir(n), S.summary)))
        self.assertFalse(os.path.exists(self.run_dir(3)))
        r = self.run_cmd([script, "--tasks", "6"], FAKE_MODE="fail")
        self.assertEqual(r.returncode, 1)
        self.assertIn("failed", r.stderr)
        r = self.run_cmd([script, "--tasks", "%d-%d" % (S.n_runs - 2, S.n_runs + 1)])
        self.assertEqual(r.returncode, 2)
        self.assertIn("out of range", r.stderr)
        r = self.run_cmd([script, "--tasks", "x"])
        self.assertNotEqual(r.returncode, 0)


class CollectChecks:
    def census(self, r, line, missing):
        """collect.sh's census line on stderr and its missing_tasks.txt."""
        self.assertIn(line, r.stderr)
        with open(os.path.join(self.study_dir, "missing_tasks.txt")) as f:
            self.assertEqual(f.read().strip(), missing)

    def statuses(self):
        with open(os.path.join(self.study_dir, "collect.csv"), newline="") as f:
            return {int(row["task"]): row["status"] for row in csv.DictReader(f)}

    def test_collect_tasks(self):
        # TASKS (submit.sh --array passes it) or --tasks: only those rows are counted
        for n in range(5):
            self.write_complete(n)
        self.write_summary(5, False)
        self.write_partial(6)
        self.write_summary(8, False, {"failure": "%s: 1 disk(s) left the sample" % self.S.name})
        r = self.collect(timeout=240, TASKS="0-6")
        self.assertEqual(r.returncode, 1, r.stderr)
        self.census(r, "7 runs: 5 complete, 0 failed, 1 incomplete, 1 partial, 0 missing", "5-6")
        r = self.collect("--tasks", "0-2,4%2", timeout=240)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("4 runs: 4 complete, 0 failed, 0 incomplete, 0 partial, 0 missing", r.stderr)
        for bad in ("x", "5-3", "1%a"):
            r = self.collect(TASKS=bad)
            self.assertEqual(r.returncode, 2, bad)
            self.assertIn("TASKS", r.stderr)

    def test_collect_nothing(self):
        os.makedirs(self.study_dir)
        r = self.collect()
        self.assertEqual(r.returncode, 1)
        self.census(r, "0 complete", "0-%d" % (self.S.n_runs - 1))
        for name in self.S.collect_outputs:
            self.assertFalse(os.path.exists(os.path.join(self.study_dir, name)), name)
        r = self.collect(STUDY_DIR=os.path.join(self.tmp, "none"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("not found", r.stderr)


class SubmitChecks:
    def test_dry_run(self):
        S = self.S
        submit = S.script("submit.sh")
        r = self.run_cmd([submit, "--dry-run"], PATH="/usr/bin:/bin")
        self.assertEqual(r.returncode, 0, r.stderr)
        lines = r.stdout.strip().splitlines()
        self.assertEqual(len(lines), 3, r.stdout)
        self.assertTrue(all(line.startswith("sbatch --parsable") for line in lines))
        self.assertTrue(lines[0].endswith("jobs/%s/prepare.sbatch" % S.folder))
        self.assertTrue(lines[1].endswith("jobs/%s/array.sbatch" % S.folder))
        self.assertTrue(lines[2].endswith("jobs/%s/collect.sh" % S.folder))
        self.assertIn("--dependency=afterok:PREPARE_JOBID", lines[1])
        self.assertIn("--dependency=afterany:ARRAY_JOBID", lines[2])
        self.assertNotIn("--dependency", lines[0])
        for line in lines:
            self.assertIn("--chdir=" + ROOT, line)
            self.assertIn("--output=" + os.path.join(self.study_dir, "logs"), line)
            self.assertNotIn(S.other, line)
        self.assertIn("dependency chain", r.stderr)
        self.assertFalse(os.path.exists(self.study_dir), "a dry run created files")
        r = self.run_cmd([submit, "--dry-run", "--array", "3,17-20", "--", "--time=1:00:00"])
        self.assertEqual(r.returncode, 0, r.stderr)
        array_line = r.stdout.strip().splitlines()[1]
        self.assertIn("--array=3,17-20", array_line)
        self.assertIn("--time=1:00:00", array_line)
        collect_line = r.stdout.strip().splitlines()[2]
        self.assertTrue(collect_line.endswith("collect.sh --tasks 3,17-20"), collect_line)
        self.assertTrue(lines[2].endswith("collect.sh"))  # the whole table without --array
        r = self.run_cmd([submit, "--dry-run", "--bogus"])
        self.assertEqual(r.returncode, 2)

    def test_with_fake_sbatch(self):
        S = self.S
        bindir = os.path.join(self.tmp, "bin")
        os.makedirs(bindir)
        write_exec(os.path.join(bindir, "sbatch"), FAKE_SBATCH)
        r = self.run_cmd([S.script("submit.sh")], FAKE_SBATCH_DIR=self.tmp,
                         PATH=bindir + os.pathsep + os.environ.get("PATH", "/usr/bin:/bin"))
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(self.tmp, "calls.txt")) as f:
            calls = f.read().strip().splitlines()
        self.assertEqual(len(calls), 3)
        self.assertTrue(calls[0].endswith("jobs/%s/prepare.sbatch" % S.folder))
        self.assertIn("--dependency=afterok:1001 ", calls[1])  # ";clusterA" stripped
        self.assertTrue(calls[1].endswith("jobs/%s/array.sbatch" % S.folder))
        self.assertIn("--dependency=afterany:1002 ", calls[2])
        self.assertTrue(calls[2].endswith("jobs/%s/collect.sh" % S.folder))
        self.assertIn("--output=" + os.path.join(self.study_dir, "logs"), calls[1])
        self.assertTrue(os.path.isdir(os.path.join(self.study_dir, "logs")))
        self.assertIn("1003", r.stderr)

    def test_no_sbatch(self):
        r = self.run_cmd([self.S.script("submit.sh")], SBATCH="no_such_sbatch_xyz")
        self.assertEqual(r.returncode, 2)
        self.assertIn("no_such_sbatch_xyz", r.stderr)


class ScriptChecks:
    def sbatch_options(self, name):
        with open(self.S.script(name)) as f:
            return [line.split(None, 1)[1].strip() for line in f
                    if line.startswith("#SBATCH ")]

    def test_array_header(self):
        S = self.S
        opts = self.sbatch_options("array.sbatch")
        self.assertTrue(any(re.fullmatch(r"--array=0-%d%%[0-9]+" % (S.n_runs - 1), o)
                            for o in opts), opts)
        self.assertIn("--ntasks=1", opts)
        self.assertTrue(any(o.startswith("--ntasks=") for o in opts), opts)
        self.assertIn("--requeue", opts)
        self.assertTrue(any(re.fullmatch(r"--signal=B:TERM@[0-9]+", o) for o in opts), opts)
        self.assertTrue(any(o.startswith("--time=") for o in opts), opts)
        with open(S.script("array.sbatch")) as f:
            self.assertIn("docs/performance.md", f.read())
        for name in ("prepare.sbatch", "collect.sh"):
            self.assertTrue(any(o.startswith("--time=") for o in self.sbatch_options(name)))
        for name in ("array.sbatch", "prepare.sbatch", "collect.sh"):
            for o in self.sbatch_options(name):
                self.assertNotIn(S.other, o, name)

    def test_executable_and_strict(self):
        S = self.S
        for name in SCRIPTS + S.python_scripts:
            path = S.script(name)
            if name != "common.sh":
                self.assertTrue(os.access(path, os.X_OK), name + " is not executable")
            if name.endswith((".sh", ".sbatch")) and name != "common.sh":
                with open(path) as f:
                    self.assertIn("\nset -euo pipefail\n", f.read(), name)
        other = STUDIES[S.other].folder
        for name in SCRIPTS:  # no path into the other study
            with open(S.script(name)) as f:
                text = f.read()
            self.assertNotIn(other + "/", text.replace("jobs/%s/common.sh" % other, ""), name)

    def test_shellcheck(self):
        shellcheck = shutil.which("shellcheck")
        if not shellcheck:
            self.skipTest("shellcheck not installed")
        r = subprocess.run([shellcheck, "-x"] + [self.S.script(s) for s in SCRIPTS],
                           cwd=self.S.dir, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           universal_newlines=True, timeout=120)
        self.assertEqual(r.returncode, 0, r.stdout)


# ---------------------------------------------------------------------------------------------
# The biaxial study: the shared checks, and its own (the Mohr-Coulomb fit, failed runs)

class BiaxialTable(TableChecks, unittest.TestCase):
    S = BIAXIAL


class BiaxialTaskDryRun(TaskDryRunChecks, BiaxialCase):
    pass


class BiaxialTaskRun(TaskRunChecks, BiaxialCase):
    def check_analysis(self, n, r):
        # no STUDY_ANALYSE: a completed biaxial run is not analysed
        self.assertFalse(os.path.exists(os.path.join(self.run_dir(n), "analyse_args.txt")))


class BiaxialCollect(CollectChecks, BiaxialCase):
    def test_collect(self):
        for n in range(5):  # a complete group: mu_s 0.01, mu_r 0, sigma_a 0
            self.write_complete(n)
        self.write_summary(5, False)
        self.write_partial(6)
        self.write_summary(8, False, {"failure": "biaxial: 1 disk(s) left the sample"})
        r = self.collect(timeout=240)
        self.assertEqual(r.returncode, 1, r.stderr)  # runs missing
        self.census(r, "630 runs: 5 complete, 1 failed, 1 incomplete, 1 partial, 622 missing",
                    "5-7,9-629")  # not the failed one
        self.assertIn("failed: task 8", r.stderr)
        self.assertIn("1 disk(s) left the sample (not to be rerun", r.stderr)
        status = self.statuses()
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
        # (TASKS and --tasks: CollectChecks.test_collect_tasks, on the same runs 0-6)


class BiaxialSubmit(SubmitChecks, BiaxialCase):
    pass


class BiaxialScripts(ScriptChecks, unittest.TestCase):
    S = BIAXIAL


# ---------------------------------------------------------------------------------------------
# The simple shear study: the shared checks, and its own (the analysis of a completed run,
# collect_plot.py, the documented --time)

class ShearTable(TableChecks, unittest.TestCase):
    S = SHEAR

    def test_order_documented(self):
        for name in ("make_table.py", os.path.join("..", "README.md")):
            with open(SHEAR.script(name)) as f:
                self.assertIn("i_mu_s * 12 + i_mu_r", f.read().replace("·", " * "), name)


class ShearTaskDryRun(TaskDryRunChecks, ShearCase):
    def test_table_strings_verbatim(self):
        # the strings of the table are passed on verbatim
        self.make_sample()
        r = self.task("--dry-run", "--task", "25")
        self.assertIn("--set laws.0.friction=0.05 --set laws.0.rolling_friction=0.01 ",
                      r.stdout)

    def test_completed_not_analysed(self):
        self.make_sample()
        self.write_summary(9, True, analysed=False)  # completed, not analysed: analysis only
        r = self.task("--dry-run", "--task", "9")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("analysing only", r.stderr)
        self.assertEqual(r.stdout, "")


class ShearTaskRun(TaskRunChecks, ShearCase):
    def check_analysis(self, n, r):
        with open(os.path.join(self.run_dir(n), "analyse_args.txt")) as f:
            self.assertEqual(f.read().split("\n")[:6],
                             ["analyse", os.path.join(self.run_dir(n), "shear.h5"), "-o",
                              os.path.join(self.run_dir(n), "shear.analysis.h5"), "--overwrite",
                              "--frames"])
        self.assertIn("analysis done", r.stderr)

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


class ShearCollect(CollectChecks, ShearCase):
    COLLECT_PLOT = SHEAR.script("collect_plot.py")

    def test_collect(self):
        complete = list(range(12)) + [24, 30, 167]  # mu_s = 0 for every mu_r, and a few more
        for n in complete:
            self.write_full_summary(n)
        self.write_summary(12, False)
        self.write_partial(13)
        r = self.collect(timeout=240)
        self.assertEqual(r.returncode, 1, r.stderr)  # runs missing
        self.census(r, "168 runs: 15 complete, 0 failed, 1 incomplete, 1 partial, 151 missing",
                    "12-23,25-29,31-166")
        status = self.statuses()
        self.assertEqual(len(status), SHEAR.n_runs)
        self.assertEqual([status[n] for n in range(15)], ["complete"] * 12 +
                         ["incomplete", "partial", "missing"])

        header, rows = read_csv(os.path.join(self.study_dir, "critical_state.csv"))
        self.assertEqual(header, S_CSV_COLUMNS)
        self.assertEqual(len(rows), len(complete))
        for n, row in zip(complete, rows):  # task order
            mu_s, mu_r = shear_expected(n)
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
        for n in range(SHEAR.n_runs):
            self.write_full_summary(n)
        r = self.collect(timeout=240)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.census(r, "168 runs: 168 complete, 0 failed, 0 incomplete, 0 partial, 0 missing", "")
        _, rows = read_csv(os.path.join(self.study_dir, "critical_state.csv"))
        self.assertEqual(len(rows), SHEAR.n_runs)
        self.assertEqual({(float(r[0]), float(r[1])) for r in rows},
                         {(a, b) for a in S_FRICTION for b in S_ROLLING})
        self.assertIsNotNone(png_size(os.path.join(self.study_dir, "mu_star_map.png")))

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
        r = self.run_cmd([PYTHON, "-B", self.COLLECT_PLOT, "--dir", self.study_dir, "-o", out])
        self.assertEqual(r.returncode, 1, r.stderr)  # runs left out
        self.assertIn("task 2", r.stderr)
        self.assertIn("parameters differ", r.stderr)
        self.assertIn("task 3", r.stderr)
        self.assertIn("task 4", r.stderr)
        self.assertIn("2 completed run(s) of 168, 3 left out", r.stderr)
        _, rows = read_csv(os.path.join(out, "critical_state.csv"))
        self.assertEqual([r[:2] for r in rows], [["0", "0"], ["0", "0.01"]])
        self.assertEqual(rows[1][4:6], ["", ""])  # null -> empty cells
        self.assertNotEqual(rows[1][2], "")
        self.assertIsNotNone(png_size(os.path.join(out, "mu_star_map.png")))
        self.assertFalse(os.path.exists(os.path.join(self.study_dir, "critical_state.csv")))

    def test_collect_plot_bad_input(self):
        os.makedirs(self.study_dir)
        r = self.run_cmd([PYTHON, "-B", self.COLLECT_PLOT, "--dir", self.study_dir,
                          "--table", BIAXIAL.table])
        self.assertEqual(r.returncode, 2)
        self.assertIn("header", r.stderr)
        r = self.run_cmd([PYTHON, "-B", self.COLLECT_PLOT, "--dir",
                          os.path.join(self.tmp, "none")])
        self.assertEqual(r.returncode, 2)
        r = self.run_cmd([PYTHON, "-B", self.COLLECT_PLOT, "--dir", self.study_dir,
                          "--mu-s-lines", "a,b"])
        self.assertEqual(r.returncode, 2)
        r = self.run_cmd([PYTHON, "-B", self.COLLECT_PLOT, "--dir", self.study_dir])
        self.assertEqual(r.returncode, 1)  # nothing completed
        self.assertEqual(os.listdir(self.study_dir), [])


class ShearSubmit(SubmitChecks, ShearCase):
    pass


class ShearScripts(ScriptChecks, unittest.TestCase):
    S = SHEAR

    def test_time_documented(self):
        with open(SHEAR.script("array.sbatch")) as f:
            lines = f.read().splitlines()
        self.assertIn('"Simple shear test"', "\n".join(lines))
        # the --time line says where its value comes from, right above it
        i = next(k for k, line in enumerate(lines) if line.startswith("#SBATCH --time="))
        self.assertIn("performance.md", lines[i - 1])
        self.assertIn("Simple shear test", lines[i - 1])


def study_cases(names):
    """The test classes of the studies `names`, by name."""
    return [name for name, obj in sorted(globals().items())
            if isinstance(obj, type) and issubclass(obj, unittest.TestCase)
            and obj.S is not None and obj.S.name in names]


if __name__ == "__main__":
    chosen = [a for a in sys.argv[1:] if a in STUDIES]
    rest = [a for a in sys.argv[1:] if a not in STUDIES]
    unittest.main(argv=sys.argv[:1] + rest, defaultTest=study_cases(chosen or list(STUDIES)))
