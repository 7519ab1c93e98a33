#!/usr/bin/python3
"""Tests of tools/plot_landslide.py (histories and morphology of a landslide run).

    /usr/bin/python3 tests/tools/test_plot_landslide.py [-v]

A small run file in the layout of `talus run` of a [landslide] (observables/landslide/*,
summary/landslide, particles/disks, parameters/walls) is drawn to both PNGs, the frame at the
failure among the morphology frames; files that are not landslide runs are refused with
exit 2 and a message naming the file.
"""
import os
import subprocess
import tempfile
import unittest

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
TOOL = os.path.join(REPO, "tools", "plot_landslide.py")
PYTHON = "/usr/bin/python3"


def write_run(path):
    n, steps = 50, 40
    t = np.arange(steps) * 0.5
    x0 = np.column_stack([np.linspace(1, 40, n), 20 - 0.27 * np.linspace(1, 40, n) + 1])
    slide = np.clip(t - 12, 0, None) ** 2  # moves after t = 12 s
    with h5py.File(path, "w") as f:
        o = f.create_group("observables/landslide")
        cols = {"water_level": 0.2 * t, "N_eff_SR": 3e6 - 1e5 * t, "T_SR": np.full(steps, 1e6),
                "U_SR": 1e5 * t, "N_eff_BF": np.zeros(steps), "v_max": 2 * np.clip(t - 12, 0, None),
                "v_mean": np.clip(t - 12, 0, None), "v_front": np.clip(t - 12, 0, None)}
        for k, v in cols.items():
            g = o.create_group(k)
            g["value"] = v
            g["time"] = t
        s = f.create_group("summary/landslide")
        s.attrs["failure_time"] = 12.0
        s.attrs["failure_water_level"] = 2.4
        d = f.create_group("particles/disks")
        d["position/value"] = np.array([x0 + np.array([1.0, -0.27]) * u for u in slide])
        d["position/time"] = t
        d["radius"] = np.full(n, 0.4)
        d["material"] = (np.arange(n) % 2).astype(np.int32)
        f["parameters/walls/SR/points"] = np.array([[0.0, 20.0], [80.0, -1.6]])


class PlotLandslide(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def test_draws_histories_and_morphology(self):
        run = os.path.join(self.dir, "ls.h5")
        write_run(run)
        r = subprocess.run([PYTHON, TOOL, run, "--dc", "5"], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        for part in ("histories", "morphology"):
            png = os.path.join(self.dir, "ls." + part + ".png")
            self.assertTrue(os.path.exists(png), part)
            self.assertGreater(os.path.getsize(png), 20000, part)
        # Three frames by default (first, failure, last): the morphology is three panels tall.
        import matplotlib.image as mpimg
        self.assertEqual(mpimg.imread(os.path.join(self.dir, "ls.morphology.png")).shape[0],
                         round(3 * 3.2 * 110))

    def test_refuses_what_is_not_a_landslide_run(self):
        other = os.path.join(self.dir, "other.h5")
        with h5py.File(other, "w") as f:
            f.create_group("observables/biaxial")
        r = subprocess.run([PYTHON, TOOL, other], capture_output=True, text=True)
        self.assertEqual(r.returncode, 2)
        self.assertIn("not a landslide run", r.stderr)
        self.assertIn(other, r.stderr)
        r = subprocess.run([PYTHON, TOOL, os.path.join(self.dir, "none.h5")],
                           capture_output=True, text=True)
        self.assertEqual(r.returncode, 2)
        self.assertIn("no such file", r.stderr)


if __name__ == "__main__":
    unittest.main()
