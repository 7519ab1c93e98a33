#!/usr/bin/python3
"""Tests of tools/plot_slope.py (pictures of a prepared slope).

    /usr/bin/python3 tests/tools/test_plot_slope.py [-v]

A small slope file in the documented layout (docs/output.md "Prepared slope files") is drawn
to a PNG of the expected size with each layer's colour present; a file that is not a prepared
slope, and a missing file, are refused with exit 2 and a message naming the file.
"""
import os
import subprocess
import tempfile
import unittest

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
TOOL = os.path.join(REPO, "tools", "plot_slope.py")
PYTHON = "/usr/bin/python3"


def write_slope(path):
    # Two layers of disks on an inclined line with a buttress: rows along the slope.
    xs, ys, layer = [], [], []
    for row in range(6):
        for k in range(40):
            x = 2.0 + 2.0 * k + (row % 2)
            xs.append(x)
            ys.append(-0.4 * x + 1.0 + 1.8 * row + 40)
            layer.append(0 if row < 3 else 1)
    n = len(xs)
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "talus prepared slope"
        f.attrs["format_version"] = 1
        f.attrs["layer_names"] = "A\nB"
        f.attrs["wall_names"] = "SR\nBF"
        f.attrs["wall_roles"] = "rupture_surface\nfrontal_buttress"
        f.attrs["packing_fraction"] = 0.81
        f.attrs["coordination"] = 3.5
        f["position"] = np.column_stack([xs, ys])
        f["radius"] = np.full(n, 0.9)
        f["layer"] = np.array(layer, dtype=np.int64)
        f["layer_bonds"] = np.array([100, 90], dtype=np.int64)
        f["wall_points"] = np.array([[0.0, 40.0], [84.0, 6.4], [84.0, 6.4], [95.0, 20.0]])
        f["wall_offset"] = np.array([0, 2, 4], dtype=np.int64)


class PlotSlope(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def test_draws_every_layer(self):
        import matplotlib.image as mpimg
        slope = os.path.join(self.dir, "s.slope.h5")
        write_slope(slope)
        r = subprocess.run([PYTHON, TOOL, slope], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        png = os.path.join(self.dir, "s.slope.png")
        self.assertTrue(os.path.exists(png))
        img = mpimg.imread(png)
        self.assertEqual(img.shape[:2], (1105, 1690))
        # tab10's first two colours (the layers) are both in the picture.
        rgb = (img[:, :, :3] * 255).round().astype(int).reshape(-1, 3)
        for c in [(31, 119, 180), (255, 127, 14)]:
            self.assertTrue((np.abs(rgb - np.array(c)).sum(axis=1) < 6).sum() > 200, c)

    def test_refuses_what_is_not_a_slope(self):
        other = os.path.join(self.dir, "other.h5")
        with h5py.File(other, "w") as f:
            f.attrs["format"] = "talus prepared sample"
        r = subprocess.run([PYTHON, TOOL, other], capture_output=True, text=True)
        self.assertEqual(r.returncode, 2)
        self.assertIn("not a talus prepared slope", r.stderr)
        self.assertIn(other, r.stderr)
        r = subprocess.run([PYTHON, TOOL, os.path.join(self.dir, "none.h5")], capture_output=True,
                           text=True)
        self.assertEqual(r.returncode, 2)
        self.assertIn("no such file", r.stderr)


if __name__ == "__main__":
    unittest.main()
