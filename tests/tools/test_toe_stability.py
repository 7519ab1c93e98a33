#!/usr/bin/python3
"""Tests of tools/toe_stability.py and tools/slope_hold.py (the full slope's toe, issue 18).

    /usr/bin/python3 tests/tools/test_toe_stability.py [-v]

toe_stability: its closed-form self-test (infinite slope, the slab's demand, buoyancy,
Rankine), and properties of its estimates on tools/cross_section.py monoclines: the
compression capacity does not depend on the buttress, grows with the layers' strength and
as H^2 with the thickness; a stronger layer material raises the ramp's F; the water lowers
every factor. slope_hold: on a synthetic prepared slope and settling run (the documented
layouts), the displacements in SR's frame, the bonds and forces of the lines and the axial
force across a cut are those put in.
"""
import json
import math
import os
import subprocess
import sys
import tempfile
import unittest

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
TOOLS = os.path.join(REPO, "tools")
PYTHON = "/usr/bin/python3"
sys.path.insert(0, TOOLS)
import cross_section  # noqa: E402
import toe_stability as ts  # noqa: E402


def monocline(**kw):
    args = dict(length=1500, dip=21, layers=5, thickness=10, buttress=30, runout=1000,
                runout_dip=5, headroom=50, scale=1, name="t")
    args.update(kw)
    return cross_section.monocline(**args)


GAMMA = 0.835 * 2600 * 9.81
LAYER, SR, BF = ts.Strength(38.5, 88e3), ts.Strength(16.7, 30e3), ts.Strength(35, 70e3)


class ToeStability(unittest.TestCase):
    def test_self_test(self):
        r = subprocess.run([PYTHON, os.path.join(TOOLS, "toe_stability.py"), "--self-test"],
                           capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)

    def test_compression_is_the_slabs(self):
        caps = {}
        for b in (30, 60, 69):
            sec = ts.Section(monocline(buttress=b))
            caps[b] = ts.compression_capacity(sec, GAMMA, 0.835, 0.0, LAYER)
        self.assertAlmostEqual(caps[30] / caps[69], 1.0, places=6)
        thick = ts.Section(monocline(thickness=20))
        thin = ts.Section(monocline(thickness=10))
        kp = (1 + math.sin(math.radians(38.5))) / (1 - math.sin(math.radians(38.5)))
        no_c = ts.Strength(38.5, 0.0)
        ratio = (ts.compression_capacity(thick, GAMMA, 0.835, 0.0, no_c) /
                 ts.compression_capacity(thin, GAMMA, 0.835, 0.0, no_c))
        self.assertAlmostEqual(ratio, 4.0, places=3)
        self.assertGreater(ts.compression_capacity(thin, GAMMA, 0.835, 0.0, LAYER),
                           ts.compression_capacity(thin, GAMMA, 0.835, 0.0, no_c) +
                           2 * 88e3 * math.sqrt(kp) * 50 - 1.0)

    def test_wedges_follow_strength_and_water(self):
        doc = monocline()
        weak = ts.analyse(doc, [0.0], GAMMA, 0.835, ts.Strength(30, 44e3), SR, BF)
        table = ts.analyse(doc, [0.0, 22.5], GAMMA, 0.835, LAYER, SR, BF)
        self.assertLess(weak["levels"][0]["fs_ramp"], table["levels"][0]["fs_ramp"])
        dry, wet = table["levels"]
        for key in ("fs_infinite", "fs_compression_brittle", "fs_bf", "fs_ramp"):
            self.assertLess(wet[key], dry[key], key)
        self.assertGreater(wet["demand_brittle"], dry["demand_brittle"])
        # The mechanisms found are on the slab (a ramp) or up BF, with finite F.
        self.assertEqual(dry["mech_ramp"]["kind"], "ramp")
        self.assertTrue(0 < dry["fs_ramp"] < 10 and 0 < dry["fs_bf"] < 10)


def write_synthetic(dirname):
    """A 2-layer slab of 100 disks on SR (dip 21 deg) with a BF, its settling run: bonds at
    step 10; at step 20 the disks upslope of s = -50 m have moved 0.1 m down SR, the others
    not; two disk-disk contacts across the cut s = -50 m carry 1 MN/m of compression each
    along the slope; SR carries N = 5, T = -2 MN/m on its 3 bonds (one broken in sliding)."""
    th = math.radians(21)
    t = np.array([math.cos(th), -math.sin(th)])
    n = np.array([math.sin(th), math.cos(th)])
    toe = np.array([200 * math.cos(th), 0.0])
    head = toe - 200 * t
    s = np.repeat(np.arange(50) * -4.0 - 1.0, 2)
    h = np.tile([1.0, 3.0], 50)
    x0 = toe + s[:, None] * t + h[:, None] * n
    layer = np.tile([0, 1], 50)
    u = np.where(s < -50, 0.1, 0.0)[:, None] * t
    slope = os.path.join(dirname, "s.slope.h5")
    with h5py.File(slope, "w") as f:
        f.attrs["format"] = "talus prepared slope"
        f.attrs["format_version"] = 1
        f.attrs["wall_names"] = "SR\nBF"
        f.attrs["settling_steps"] = 10
        f["position"] = x0
        f["radius"] = np.full(100, 1.0)
        f["layer"] = layer.astype(np.int64)
        f["wall_points"] = np.array([head, toe, toe, toe + 20 * np.array([0.866, 0.5])])
        f["wall_offset"] = np.array([0, 2, 4], dtype=np.int64)
    run = os.path.join(dirname, "s.slope.settle.h5")
    with h5py.File(run, "w") as f:
        for name, val in (("position", np.stack([x0, x0 + u])),
                          ("velocity", np.zeros((2, 100, 2))), ("angle", np.zeros((2, 100))),
                          ("omega", np.zeros((2, 100)))):
            g = f.create_group("particles/disks/" + name)
            g["step"] = np.array([10, 20])
            g["time"] = np.array([0.02, 0.04])
            g["value"] = val
        # the cut at s = -50: disks 24 and 26 (s = -49, -53) in layer 0, 25 and 27 in layer 1
        i_up, j_dn = np.array([26, 27]), np.array([24, 25])
        f_on_up = np.tile(-1e6 * t, (2, 1))       # the lower disk pushes the upper one upslope
        sr_force = 5e6 / 3 * n - 2e6 / 3 * t
        for k, step in enumerate((10, 20)):
            g = f.create_group(f"contacts/frames/{k:06d}")
            g.attrs["step"], g.attrs["time"] = step, 0.02 * (k + 1)
            body_i = np.concatenate([i_up, [1, 3, 5]])
            body_j = np.concatenate([j_dn, [-1, -1, -1]])
            g["body_i"], g["body_j"] = body_i, body_j
            g["force"] = np.vstack([f_on_up, np.tile(sr_force, (3, 1))])
            g["bond"] = np.array([1, 1, 1, 1, 3 if k else 1], dtype=np.uint8)
            for name, shape in (("point", (5, 2)), ("normal", (5, 2)), ("impulse", (5, 3))):
                g[name] = np.zeros(shape)
            g["gap"], g["moment"] = np.zeros(5), np.zeros(5)
    return slope


class SlopeHold(unittest.TestCase):
    def test_synthetic_hold(self):
        with tempfile.TemporaryDirectory() as d:
            slope = write_synthetic(d)
            out = os.path.join(d, "h.json")
            r = subprocess.run([PYTHON, os.path.join(TOOLS, "slope_hold.py"), slope,
                                "--bins", "-1000", "-50", "0", "--json", out,
                                "--png", os.path.join(d, "h.png")],
                               capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(out) as f:
                res = json.load(f)
            up, low = res["bands"]
            self.assertAlmostEqual(up["u_s"], 0.1, places=9)
            self.assertAlmostEqual(low["u_s"], 0.0, places=9)
            self.assertAlmostEqual(up["u_n"], 0.0, places=9)
            last = res["last_snapshot"]["SR"]
            self.assertAlmostEqual(last["N"] / 1e6, 5.0, places=6)
            self.assertAlmostEqual(last["T"] / 1e6, -2.0, places=6)
            self.assertEqual(last["bonds"], {"intact": 2, "broken_sliding": 1})
            self.assertEqual(res["first_hold_snapshot"]["SR"]["bonds"], {"intact": 3})
            ax = res["first_hold_snapshot_axial"]
            self.assertAlmostEqual(ax["-50"][0] / 1e6, 2.0, places=6)
            self.assertAlmostEqual(ax["-20"][0], 0.0, places=6)
            self.assertTrue(os.path.getsize(os.path.join(d, "h.png")) > 1000)


if __name__ == "__main__":
    unittest.main()
