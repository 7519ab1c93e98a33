#!/usr/bin/python3
"""Tests of tools/plot_landslide.py (phases, histories, morphology and animation of a landslide
run).

    /usr/bin/python3 tests/tools/test_plot_landslide.py [-v]

A synthetic run file in the layout of `talus run` of a [landslide] (observables/landslide/*,
summary/landslide, parameters/scene and walls, particles/disks) whose mean-speed history has
its phases by construction: at rest until t = 10 s, a creep from 0.05 to 1 m/s until 15 s (the
peak is 10 m/s, so 0.1 x peak is reached at 15 s), the acceleration to the peak at 20 s, a
plateau to 22 s, with spikes of 3 steps in each of these phases that no boundary may follow, the decay to rest at 30 s (0.9 x peak left at 22.8 s), at rest after (the
deposit 200 steps after the first below the failure limit, 31.97 s). Checked: the boundaries
found within two steps of these, also without a summary (the failure recomputed) and with the
weakened-disk count passing half first; a run that never fails is static; a creep that stops
has no avalanche, a run cut while accelerating no propagation; the per-disk datasets slip,
submerged, weakened used when present (their counts, not the positions'), the positions when
absent; one panel per frame; the GIF's frame count; the water table parallel to SR from the
wall named SR (or the one with role rupture_surface); bad input refused with exit 2 naming the
file.
"""
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import unittest

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
TOOL = os.path.join(REPO, "tools", "plot_landslide.py")
PYTHON = "/usr/bin/python3"

DT = 0.01            # one observables row per step
FRAME_EVERY = 50     # a frame each 0.5 s
T_END = 35.0
N_DISKS = 60
PEAK = 10.0
T_FAIL, T_AVALANCHE, T_PEAK, T_PLATEAU, T_STOP = 10.0, 15.0, 20.0, 22.0, 30.0
T_PROPAGATION = T_PLATEAU + 0.1 * (T_STOP - T_PLATEAU)   # v_mean back to 0.9 x peak
V_LIM = 0.01 * np.sqrt(9.81 * 0.8)   # failure_velocity sqrt(|g| <d>), disks of radius 0.4 m
# The first step of the decay below V_LIM, and the 200th quiet step from it: the deposit.
T_QUIET = np.ceil((T_STOP - V_LIM * (T_STOP - T_PLATEAU) / PEAK) / DT) * DT
T_DEPOSIT = T_QUIET + 199 * DT
SCENE = """title = "synthetic landslide"
gravity = [0.0, -9.81]
[landslide]
water_time = [0.0, 40.0]
water_level = [0.0, 12.0]
weakening_distance = 5.0
failure_velocity = 0.01
rest_steps = 200
"""


# Spikes a few steps long (rigid contacts are impulsive), which no boundary may follow: in the
# static phase above the failure limit, in the creep above 0.1 x peak, on the plateau below
# 0.9 x peak.
SPIKES = [(5.0, 1.0), (12.0, 5.0), (21.0, 5.0)]   # (start, v_mean), each 3 steps


def mean_speed(t):
    """The constructed v_mean (m/s): creep, acceleration, plateau, decay, rest, and SPIKES."""
    v = np.select(
        [t < T_FAIL, t < T_AVALANCHE, t < T_PEAK, t < T_PLATEAU, t < T_STOP],
        [0.0,
         0.05 + (0.1 * PEAK - 0.05) * (t - T_FAIL) / (T_AVALANCHE - T_FAIL),
         0.1 * PEAK + 0.9 * PEAK * (t - T_AVALANCHE) / (T_PEAK - T_AVALANCHE),
         PEAK,
         PEAK * (T_STOP - t) / (T_STOP - T_PLATEAU)],
        0.0)
    for start, value in SPIKES:
        v[(t > start - 1e-9) & (t < start + 3 * DT - 1e-9)] = value
    return v


def write_run(path, summary=True, per_disk=True, half_weakened_at=18.0, fails=True):
    steps = int(round(T_END / DT))
    t = np.arange(1, steps + 1) * DT
    v = mean_speed(t) if fails else np.full(steps, 1e-4)
    # Positions: every disk slides along the slope by the mass's mean travel.
    travel = np.concatenate([[0.0], np.cumsum(v) * DT])
    frame_steps = np.arange(0, steps + 1, FRAME_EVERY)
    ft = frame_steps * DT
    n = N_DISKS
    s = np.linspace(1, 40, n)
    x0 = np.column_stack([s, 20 - 0.27 * s + 1])
    u = np.array([1.0, -0.27]) / np.hypot(1.0, 0.27)
    slide = travel[frame_steps]
    weak_count = np.where(t >= half_weakened_at, n, 0).astype(float) if fails else np.zeros(steps)
    with h5py.File(path, "w") as f:
        o = f.create_group("observables/landslide")
        cols = {"water_level": 12.0 * t / 40.0, "N_eff_SR": 3e6 - 1e5 * t,
                "T_SR": np.full(steps, 1e6), "U_SR": 1e5 * t, "N_eff_BF": np.zeros(steps),
                "v_max": 2 * v, "v_mean": v, "v_front": 1.5 * v, "front_x": 41 + travel[1:],
                "weakened_disks": weak_count}
        for k, val in cols.items():
            g = o.create_group(k)
            g["value"] = val
            g["time"] = t
        if summary:
            a = f.create_group("summary/landslide").attrs
            a["failure_time"] = T_FAIL if fails else -1.0
            a["failure_water_level"] = 12.0 * T_FAIL / 40.0 if fails else 0.0
        f["parameters/scene"] = SCENE
        f["parameters"].attrs["materials"] = np.array([b"L1", b"L2", b"SR", b"L1~weakened",
                                                       b"L2~weakened"])
        d = f.create_group("particles/disks")
        d["position/value"] = np.array([x0 + u * k for k in slide])
        d["position/time"] = ft
        d["position/step"] = frame_steps
        d["radius"] = np.full(n, 0.4)
        d["material"] = (np.arange(n) % 2).astype(np.int32)
        if per_disk:
            # Unlike the positions (all disks alike), only the even disks weaken, and a known
            # number of the first disks is submerged (k at frame k, capped at n).
            weakened = np.array([(np.arange(n) % 2 == 0) & (sl > 5.0) for sl in slide], float)
            submerged = np.array([(np.arange(n) < min(k, n)).astype(float) * 0.5
                                  for k in range(len(ft))])
            for name, val in (("slip", np.array([np.full(n, sl) for sl in slide])),
                              ("submerged", submerged), ("weakened", weakened)):
                d[name + "/value"] = val
                d[name + "/time"] = ft
                d[name + "/step"] = frame_steps
        f["parameters/walls/SR/points"] = np.array([[0.0, 20.0], [80.0, -1.6]])
        f["parameters/walls/end/points"] = np.array([[80.0, -1.6], [80.0, 30.0]])
    return {"t": t, "frame_time": ft, "slide": slide}


def load_tool():
    sys.dont_write_bytecode = True  # no tools/__pycache__ in the tree
    spec = importlib.util.spec_from_file_location("plot_landslide", TOOL)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class PlotLandslide(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def run_tool(self, run, *args):
        r = subprocess.run([PYTHON, TOOL, run, *args], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.splitext(run)[0] + ".phases.json") as f:
            return r, json.load(f)

    def assert_phases(self, phases, expected, steps=2):
        self.assertEqual([p["name"] for p in phases],
                         ["static", "destabilisation", "avalanche", "propagation"])
        for p, (start, end) in zip(phases, expected):
            self.assertAlmostEqual(p["start"], start, delta=steps * DT + 1e-9, msg=p["name"])
            self.assertAlmostEqual(p["end"], end, delta=steps * DT + 1e-9, msg=p["name"])
        for a, b in zip(phases, phases[1:]):
            self.assertEqual(a["end"], b["start"])

    def test_phases_found_where_they_were_built(self):
        run = os.path.join(self.dir, "ls.h5")
        write_run(run)
        r, js = self.run_tool(run)
        self.assert_phases(js["phases"], [(0.0, T_FAIL), (T_FAIL, T_AVALANCHE),
                                          (T_AVALANCHE, T_PROPAGATION),
                                          (T_PROPAGATION, T_DEPOSIT)])
        self.assertTrue(js["at_rest"])
        self.assertAlmostEqual(js["peak_mean_speed"], PEAK, places=9)
        av = js["phases"][2]
        self.assertAlmostEqual(av["v_mean_peak"], PEAK, places=9)
        self.assertAlmostEqual(av["v_max_peak"], 2 * PEAK, places=9)
        self.assertAlmostEqual(av["h_w_start"], 12.0 * T_AVALANCHE / 40.0, delta=0.01)
        # The static phase's peak is its spike's.
        self.assertEqual(js["phases"][0]["v_mean_peak"], SPIKES[0][1])
        # v_lim = 0.01 sqrt(9.81 x 0.8), from the scene and the radii.
        self.assertAlmostEqual(js["v_lim"], V_LIM, places=12)
        # Printed: each boundary with its time and water level.
        self.assertRegex(r.stdout, r"avalanche +1[45]\.\d+ s to +22\.\d+ s +h_w at start +4\.5")
        for part in ("histories", "morphology"):
            png = os.path.join(self.dir, "ls." + part + ".png")
            self.assertGreater(os.path.getsize(png), 20000, part)

    def test_failure_recomputed_without_a_summary(self):
        run = os.path.join(self.dir, "ls.h5")
        write_run(run, summary=False)
        _, js = self.run_tool(run)
        self.assert_phases(js["phases"], [(0.0, T_FAIL), (T_FAIL, T_AVALANCHE),
                                          (T_AVALANCHE, T_PROPAGATION),
                                          (T_PROPAGATION, T_DEPOSIT)])

    def test_half_the_disks_weakened_starts_the_avalanche(self):
        run = os.path.join(self.dir, "ls.h5")
        write_run(run, half_weakened_at=12.5)
        _, js = self.run_tool(run)
        self.assert_phases(js["phases"], [(0.0, T_FAIL), (T_FAIL, 12.5), (12.5, T_PROPAGATION),
                                          (T_PROPAGATION, T_DEPOSIT)])

    def test_a_run_that_does_not_fail_is_static(self):
        run = os.path.join(self.dir, "ls.h5")
        write_run(run, fails=False)
        _, js = self.run_tool(run)
        self.assertEqual(js["phases"][0]["start"], 0.0)
        self.assertAlmostEqual(js["phases"][0]["end"], T_END, places=9)
        for p in js["phases"][1:]:
            self.assertIsNone(p["start"], p["name"])
            self.assertIsNone(p["end"], p["name"])

    def test_detect_phases_creep_that_stops_and_a_run_cut_before_the_decay(self):
        tool = load_tool()
        t = np.arange(1, 3001) * DT
        # Creeps at 0.1 m/s from 5 s to 8 s, then rests: no avalanche, no propagation.
        v = np.where((t >= 5) & (t < 8), 0.1, 0.0)
        got = tool.detect_phases(t, v, None, 10, 0.05)
        names = [p[0] for p in got["phases"]]
        self.assertEqual(names, list(tool.PHASES))
        self.assertAlmostEqual(got["phases"][1][1], 5.0, delta=DT)
        self.assertAlmostEqual(got["phases"][1][2], 8.0 + 199 * DT, delta=DT)
        self.assertEqual(got["phases"][2][1:], (None, None))
        self.assertTrue(got["at_rest"])
        # Accelerating to the end of the run: the avalanche lasts to the end, not at rest.
        v = np.where(t >= 5, t - 5, 0.0)
        got = tool.detect_phases(t, v, None, 10, 0.05)
        self.assertAlmostEqual(got["phases"][2][1], 5 + 0.1 * 25, delta=2 * DT)
        self.assertAlmostEqual(got["phases"][2][2], 30.0, places=9)
        self.assertEqual(got["phases"][3][1:], (None, None))
        self.assertFalse(got["at_rest"])

    def test_failure_needs_the_mean_displacement_within_the_streak(self):
        tool = load_tool()
        t = np.arange(1, 3001) * DT
        # A burst at 2-2.2 s that moves the mass 2 cm, then a slide from 10 s on.
        v = np.where(((t >= 2) & (t < 2.2 - DT / 2)) | (t >= 10), 0.1, 0.0)
        slip = np.cumsum(v) * DT
        self.assertAlmostEqual(tool.failure_index(v, 0.05), int(round(2 / DT)) - 1)
        i = tool.failure_index(v, 0.05, slip=slip, slip_limit=0.05)
        self.assertAlmostEqual(t[i], 10.0, delta=DT)
        got = tool.detect_phases(t, v, None, 10, 0.05, slip=slip, slip_limit=0.05)
        self.assertAlmostEqual(got["phases"][0][2], 10.0, delta=DT)
        # A limit the burst passes: the burst is the failure.
        i = tool.failure_index(v, 0.05, slip=slip, slip_limit=0.005)
        self.assertAlmostEqual(t[i], 2.0, delta=DT)
        self.assertIsNone(tool.failure_index(v, 0.05, slip=slip, slip_limit=1e9))

    def test_per_disk_datasets_used_when_present(self):
        run = os.path.join(self.dir, "ls.h5")
        built = write_run(run)
        r, js = self.run_tool(run)
        frames = js["frames"]
        # Default frames: the first, each phase's first frame, the last.
        ft = built["frame_time"]
        want = sorted({0, len(ft) - 1} | {int(np.searchsorted(ft, p["start"] - 1e-9))
                                          for p in js["phases"][1:]})
        self.assertEqual([fr["index"] for fr in frames], want)
        for fr in frames:
            k = fr["index"]
            self.assertEqual(fr["state"], "datasets")
            self.assertEqual(fr["submerged"], min(k, N_DISKS))
            # Only the even disks are weakened in the datasets: half, where the positions
            # would give all of them.
            self.assertEqual(fr["beyond_dc"], N_DISKS // 2 if built["slide"][k] > 5 else 0)
            self.assertEqual(fr["phase"], [p["name"] for p in js["phases"]
                                           if p["start"] is not None
                                           and p["start"] <= fr["time"] + 1e-9][-1])
        self.assertEqual(frames[-1]["beyond_dc"], N_DISKS // 2)
        self.assertIn(f"submerged {N_DISKS} (datasets)", r.stdout)

    def test_slip_used_without_weakened(self):
        run = os.path.join(self.dir, "ls.h5")
        built = write_run(run)
        with h5py.File(run, "a") as f:
            del f["particles/disks/weakened"]
            # Only the first 7 disks have slipped, whatever the positions say.
            slip = f["particles/disks/slip/value"]
            slip[-1] = np.where(np.arange(N_DISKS) < 7, 2 * built["slide"][-1], 0.0)
        _, js = self.run_tool(run, "--frames", "-1")
        self.assertEqual(js["frames"][0]["beyond_dc"], 7)
        self.assertEqual(js["frames"][0]["state"], "datasets")

    def test_positions_used_when_the_datasets_are_absent(self):
        run = os.path.join(self.dir, "ls.h5")
        built = write_run(run, per_disk=False)
        r, js = self.run_tool(run, "--frames", "0", "-1")
        frames = js["frames"]
        self.assertEqual([fr["index"] for fr in frames], [0, len(built["frame_time"]) - 1])
        self.assertEqual([fr["state"] for fr in frames], ["positions", "positions"])
        self.assertEqual([fr["submerged"] for fr in frames], [None, None])
        self.assertEqual([fr["beyond_dc"] for fr in frames], [0, N_DISKS])
        self.assertIn("submerged - (positions)", r.stdout)
        # --dc beyond the whole travel: none of them.
        _, js = self.run_tool(run, "--frames", "-1", "--dc", str(built["slide"][-1] + 1))
        self.assertEqual(js["frames"][0]["beyond_dc"], 0)

    def test_panels_one_per_frame(self):
        import matplotlib.image as mpimg
        run = os.path.join(self.dir, "ls.h5")
        write_run(run)
        png = os.path.join(self.dir, "ls.morphology.png")
        self.run_tool(run, "--frames", "0")
        one = mpimg.imread(png).shape[0]
        _, js = self.run_tool(run)
        self.assertEqual(len(js["frames"]), 5)
        self.assertAlmostEqual(mpimg.imread(png).shape[0], 5 * one, delta=10)

    def test_animation(self):
        from PIL import Image
        run = os.path.join(self.dir, "ls.h5")
        built = write_run(run)
        gif = os.path.join(self.dir, "ls.morphology.gif")
        r, _ = self.run_tool(run, "--animate", "--max-frames", "12")
        with Image.open(gif) as im:
            self.assertEqual(im.n_frames, 12)
        self.assertIn(f"animation of 12 of {len(built['frame_time'])} frames", r.stdout)
        # Fewer frames than the cap: every frame.
        r, _ = self.run_tool(run, "--animate", "--max-frames", "1000")
        with Image.open(gif) as im:
            self.assertEqual(im.n_frames, len(built["frame_time"]))

    def test_water_table_parallel_to_sr(self):
        tool = load_tool()
        with h5py.File(os.path.join(self.dir, "ls.h5"), "w") as f:
            f["parameters/walls/SR/points"] = np.array([[0.0, 20.0], [80.0, -1.6]])
            f["parameters/walls/BF/points"] = np.array([[80.0, -1.6], [90.0, 5.0]])
            name, pts = tool.rupture_surface(f)
            self.assertEqual(name, "SR")
            f["parameters/walls/BF"].attrs["role"] = "rupture_surface"
            self.assertEqual(tool.rupture_surface(f)[0], "BF")
        xs, ys = tool.water_line(pts, np.array([40.0, 30.0]), 3.0, (0.0, 80.0))
        tvec = (pts[1] - pts[0]) / np.linalg.norm(pts[1] - pts[0])
        nvec = np.array([-tvec[1], tvec[0]])
        for x, y in zip(xs, ys):
            self.assertAlmostEqual(np.dot(np.array([x, y]) - pts[0], nvec), 3.0, places=9)
        # The mass below the line: the water table is on its side.
        xs, ys = tool.water_line(pts, np.array([40.0, -30.0]), 3.0, (0.0, 80.0))
        self.assertAlmostEqual(np.dot(np.array([xs[0], ys[0]]) - pts[0], nvec), -3.0, places=9)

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
        text = os.path.join(self.dir, "text.h5")
        with open(text, "w") as f:
            f.write("not hdf5\n")
        r = subprocess.run([PYTHON, TOOL, text], capture_output=True, text=True)
        self.assertEqual(r.returncode, 2)
        self.assertIn(text, r.stderr)
        run = os.path.join(self.dir, "ls.h5")
        write_run(run)
        r = subprocess.run([PYTHON, TOOL, run, "--frames", "500"], capture_output=True,
                           text=True)
        self.assertEqual(r.returncode, 2)
        self.assertIn(run, r.stderr)
        self.assertIn("out of range", r.stderr)


if __name__ == "__main__":
    unittest.main()
