#!/usr/bin/python3
"""Tests of tools/accelerogram.py (synthetic records for [landslide.earthquake]).

    /usr/bin/python3 tests/tools/test_accelerogram.py [-v]

The shipped input/landslide/ricker.csv is the tool's output for the arguments that
input/landslide_small.toml's comments give; a Ricker wavelet peaks at its peak time with the
asked acceleration and integrates to no residual ground velocity; the pulse is Newmark's
rectangle; a tapered sine burst starts and ends at rest; bad arguments exit 2.
"""
import math
import os
import subprocess
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
TOOL = os.path.join(REPO, "tools", "accelerogram.py")
PYTHON = "/usr/bin/python3"


def run(*args):
    return subprocess.run([PYTHON, TOOL, *args], capture_output=True, text=True)


def read(path):
    rows = []
    with open(path) as f:
        next(f)  # header
        for line in f:
            rows.append([float(w) for w in line.split(",")])
    return rows


class Accelerogram(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.tmp.cleanup()

    def out(self, name):
        return os.path.join(self.tmp.name, name)

    def test_shipped_record_is_the_tools_output(self):
        p = self.out("ricker.csv")
        r = run("ricker", "--pga", "4.0", "--frequency", "0.5", "--duration", "12",
                "--direction", "-1", p)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(p) as a, open(os.path.join(REPO, "input", "landslide", "ricker.csv")) as b:
            self.assertEqual(a.read(), b.read())

    def test_ricker_peaks_at_its_time_and_leaves_the_ground_at_rest(self):
        p = self.out("r.csv")
        r = run("ricker", "--pga", "2.5", "--frequency", "1.0", "--peak-time", "3.0",
                "--duration", "8", p)
        self.assertEqual(r.returncode, 0, r.stderr)
        rows = read(p)
        k = max(range(len(rows)), key=lambda i: abs(rows[i][1]))
        self.assertAlmostEqual(rows[k][0], 3.0, places=6)
        self.assertAlmostEqual(rows[k][1], 2.5, places=6)
        vel = sum(0.5 * (rows[i][1] + rows[i + 1][1]) * (rows[i + 1][0] - rows[i][0])
                  for i in range(len(rows) - 1))
        self.assertLess(abs(vel), 1e-6)
        self.assertTrue(all(r[2] == 0 for r in rows))

    def test_pulse_is_newmarks_rectangle(self):
        p = self.out("p.csv")
        r = run("pulse", "--pga", "4.0", "--start", "0.2", "--length", "0.5", "--duration", "2",
                "--direction", "-1", p)
        self.assertEqual(r.returncode, 0, r.stderr)
        rows = read(p)
        self.assertEqual([x[1] for x in rows], [0.0, 0.0, -4.0, -4.0, 0.0, 0.0])
        self.assertAlmostEqual(rows[3][0] - rows[2][0], 0.5 - 1e-4, places=9)

    def test_sine_burst_starts_and_ends_at_rest(self):
        p = self.out("s.csv")
        r = run("sine", "--pga", "3.0", "--frequency", "2.0", "--cycles", "4", "--start", "1.0",
                "--duration", "5", "--vertical", "0.5", p)
        self.assertEqual(r.returncode, 0, r.stderr)
        rows = read(p)
        inside = [x for x in rows if 1.0 <= x[0] <= 3.0]
        self.assertTrue(all(x[1] == 0 for x in rows if x[0] < 1.0 or x[0] > 3.0))
        self.assertLess(max(abs(x[1]) for x in inside), 3.0 + 1e-9)
        self.assertGreater(max(abs(x[1]) for x in inside), 2.0)
        self.assertTrue(all(math.isclose(x[2], 0.5 * x[1], rel_tol=1e-8, abs_tol=1e-12) for x in rows))

    def test_bad_arguments_exit_2(self):
        r = run("ricker", "--pga", "-1", "--duration", "5", self.out("x.csv"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("must be > 0", r.stderr)
        self.assertFalse(os.path.exists(self.out("x.csv")))


if __name__ == "__main__":
    unittest.main()
