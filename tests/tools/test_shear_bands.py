#!/usr/bin/python3
"""Tests of tools/shear_bands.py on synthetic biaxial runs with known bands.

    /usr/bin/python3 tests/tools/test_shear_bands.py [-v]

A run file holds disks of diameter 1 on a jittered 50 x 125 grid, two particle frames (the
first at the start of the shear stage of observables/biaxial/stage) and rotations that are
1 rad inside a band of known direction and width and 0.05 rad elsewhere, plus a few disks
ejected far away and spinning fast (which must not matter). The tool must find the band's
direction within 1 degree and its width within one bin, the conjugate band of a run with two,
and refuse a file without frames or without the biaxial stage (exit 2, nothing written).
"""
import json
import math
import os
import subprocess
import tempfile
import unittest

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TOOL = os.path.normpath(os.path.join(HERE, "..", "..", "tools", "shear_bands.py"))
PYTHON = "/usr/bin/python3"


def write_run(path, bands, frames=2, stage=True):
    """bands: list of (beta_deg, width, offset of the centre line from the sample's centre)."""
    rng = np.random.default_rng(3)
    gx, gy = np.meshgrid(np.arange(50) + 0.5, np.arange(125) + 0.5)
    pos = np.column_stack([gx.ravel(), gy.ravel()]) + rng.uniform(-0.1, 0.1, (50 * 125, 2))
    rot = np.full(len(pos), 0.05)
    centre = pos.mean(axis=0)
    for beta, width, offset in bands:
        b = math.radians(beta)
        s = (pos - centre) @ np.array([-math.sin(b), math.cos(b)]) - offset
        rot[np.abs(s) < width / 2] = 1.0
    pos = np.vstack([pos, [[200, 300], [210, 320]]])  # two ejected disks
    rot = np.concatenate([rot, [50.0, 80.0]])
    with h5py.File(path, "w") as f:
        g = f.create_group("particles/disks")
        g["radius"] = np.full(len(pos), 0.5)
        g["position/step"] = np.arange(frames) * 1000 + 500
        g["position/value"] = np.repeat(pos[None], frames, axis=0)
        ang = np.zeros((frames, len(pos)))
        if frames > 1:
            ang[-1] = -rot
        g["angle/value"] = ang
        if stage:
            f["observables/biaxial/stage/step"] = np.array([0, 400, 500, 600])
            f["observables/biaxial/stage/value"] = np.array([0, 0, 1, 1])


def run(*args):
    return subprocess.run([PYTHON, "-B", TOOL] + list(args), capture_output=True, text=True,
                          timeout=300)


class ShearBands(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def measure(self, bands, **kw):
        path = os.path.join(self.dir, "biaxial.h5")
        write_run(path, bands, **kw)
        r = run(path, "-o", os.path.join(self.dir, "b"))
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(self.dir, "b.json")) as f:
            return json.load(f)

    def test_one_band(self):
        out = self.measure([(60, 8, 0)])
        band = out["band"]
        self.assertLessEqual(abs(band["beta_deg"] - 60), 1)
        self.assertLessEqual(abs(band["orientation_deg"] - 60), 1)
        self.assertLessEqual(abs(band["thickness_d"] - 8), 1)
        self.assertAlmostEqual(out["mean_diameter"], 1.0)
        self.assertEqual((out["from_step"], out["to_step"]), (500, 1500))
        self.assertTrue(os.path.getsize(os.path.join(self.dir, "b.png")) > 0)

    def test_conjugate_bands(self):
        out = self.measure([(120, 6, 10), (58, 10, -10)])
        got = sorted([(out["band"]["beta_deg"], out["band"]["thickness_d"]),
                      (out["conjugate"]["beta_deg"], out["conjugate"]["thickness_d"])])
        self.assertLessEqual(abs(got[0][0] - 58), 1)
        self.assertLessEqual(abs(got[0][1] - 10), 1)
        self.assertLessEqual(abs(got[1][0] - 120), 1)
        self.assertLessEqual(abs(got[1][1] - 6), 1)
        self.assertLessEqual(abs(out["conjugate"]["orientation_deg"] - 60), 3)

    def test_bad_input(self):
        path = os.path.join(self.dir, "one.h5")
        write_run(path, [(60, 8, 0)], frames=1)
        r = run(path, "-o", os.path.join(self.dir, "x"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("two are needed", r.stderr)
        path = os.path.join(self.dir, "nostage.h5")
        write_run(path, [(60, 8, 0)], stage=False)
        r = run(path, "-o", os.path.join(self.dir, "x"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("not a biaxial run", r.stderr)
        r = run(os.path.join(self.dir, "missing.h5"), "-o", os.path.join(self.dir, "x"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("no such file", r.stderr)
        self.assertFalse(any(n.startswith("x.") for n in os.listdir(self.dir)))


if __name__ == "__main__":
    unittest.main()
