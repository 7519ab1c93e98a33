#!/usr/bin/python3
"""Tests of tools/cross_section.py (the landslide scenes' cross-sections).

    /usr/bin/python3 tests/tools/test_cross_section.py [-v]

`monocline` must rebuild the shipped input/landslide/*.geojson exactly from its documented
arguments (so the files and the script that explains them cannot drift apart), give the
thesis's geometry (dip of SR, layer thickness across the bedding, slope length, BF on SR's
lower end), refuse impossible arguments, and `plot` must draw a PNG.
"""
import json
import math
import os
import subprocess
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
TOOL = os.path.join(REPO, "tools", "cross_section.py")
PYTHON = "/usr/bin/python3"


def run(*args):
    return subprocess.run([PYTHON, TOOL, *args], capture_output=True, text=True)


class CrossSectionTool(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.tmp.cleanup()

    def make(self, name, *args):
        out = os.path.join(self.tmp.name, name)
        r = run("monocline", out, *args)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(out) as f:
            return json.load(f)

    def test_shipped_files_are_the_tools_output(self):
        for name, args in (("monocline.geojson", []),
                           ("monocline_small.geojson",
                            ["--scale", "0.3", "--name",
                             "Jiufengershan-like monocline, reduced (lengths x 0.3)"])):
            made = self.make(name, *args)
            with open(os.path.join(REPO, "input", "landslide", name)) as f:
                self.assertEqual(made, json.load(f), name)

    def test_geometry_is_the_thesis_monocline(self):
        doc = self.make("m.geojson")
        feats = {f["properties"]["name"]: f for f in doc["features"]}
        (x0, y0), (x1, y1) = feats["SR"]["geometry"]["coordinates"]
        self.assertAlmostEqual(math.degrees(math.atan2(y0 - y1, x1 - x0)), 21.0, places=4)
        self.assertAlmostEqual(math.hypot(x1 - x0, y1 - y0), 1500.0, places=3)
        self.assertEqual(feats["BF"]["geometry"]["coordinates"][0], [x1, y1])
        layers = [f for f in doc["features"] if f["properties"]["role"] == "layer"]
        self.assertEqual(len(layers), 5)
        # Thickness across the bedding: the distance between the bottom lines of two layers.
        ring0 = layers[0]["geometry"]["coordinates"][0]
        ring1 = layers[1]["geometry"]["coordinates"][0]
        dy = ring1[0][1] - ring0[0][1]  # vertical offset at x = 0
        self.assertAlmostEqual(dy * math.cos(math.radians(21.0)), 10.0, places=4)
        for layer in layers:
            ring = layer["geometry"]["coordinates"][0]
            self.assertEqual(ring[0], ring[-1])  # closed GeoJSON rings

    def test_bad_arguments_and_plot(self):
        r = run("monocline", os.path.join(self.tmp.name, "x.geojson"), "--dip", "95")
        self.assertNotEqual(r.returncode, 0)
        self.assertFalse(os.path.exists(os.path.join(self.tmp.name, "x.geojson")))
        self.make("p.geojson", "--layers", "3")
        png = os.path.join(self.tmp.name, "p.png")
        r = run("plot", os.path.join(self.tmp.name, "p.geojson"))
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(png, "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")


if __name__ == "__main__":
    unittest.main()
