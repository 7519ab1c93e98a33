#!/usr/bin/python3
"""Tests of tools/plot_shear.py and tools/plot_microstructure.py on synthetic data.

    /usr/bin/python3 tests/tools/test_shear_plots.py [-v]

Writes, with h5py, a synthetic simple shear run RUN.h5 (observables/shear/*, two contact
snapshots of a small periodic triangular packing of 48 disks between two walls, the particle
frames and the periodic box), its RUN.summary.json and an offline analysis file
RUN.analysis.h5 (frames/NNNNNN with stress, populations, skeleton, pdf/{fn,ft,moment},
fabric and profile), then checks: plot_shear.py on one run and on two overlaid runs (one
without a summary) exits 0 with a PNG; plot_microstructure.py writes the four PNGs without
--run (and no network), the five with --run, also for --frame 0; bad input exits 2 naming the
file (missing run file, file without observables/shear, missing analysis file, missing --run
file, a frame that does not exist) and writes no PNG; and the periodic splitting of the
network segments (network_segments: pieces inside the box, a crossing contact split in two,
the total length equal to the minimum-image distance). Everything is written in a temporary
folder, removed at the end. Exit status non-zero on failure.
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
TOOLS = os.path.normpath(os.path.join(HERE, "..", "..", "tools"))
PYTHON = "/usr/bin/python3"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

sys.dont_write_bytecode = True  # no __pycache__ left in tools/
sys.path.insert(0, TOOLS)
import plot_microstructure  # noqa: E402

NX, NY, D = 8, 6, 1.0  # triangular packing: NX disks per row, NY rows, diameter D (m)
L = NX * D             # periodic length along x (m)
STEPS = (1000, 2000)   # steps of the two snapshots
POPULATIONS = ("s-nr", "ns-r", "s-r", "ns-nr")


def run_tool(name, *args):
    return subprocess.run([PYTHON, "-B", os.path.join(TOOLS, name)] + list(args),
                          capture_output=True, text=True, timeout=120)


def packing(rng):
    """Centres [N,2], radii [N] of a triangular packing periodic along x on [0, L)."""
    pos = []
    for j in range(NY):
        for i in range(NX):
            pos.append(((i + 0.5 * (j % 2) + 0.25) * D, (0.5 + j * math.sqrt(3) / 2) * D))
    pos = np.array(pos)
    pos[:, 0] = np.mod(pos[:, 0], L)
    return pos, np.full(len(pos), 0.5 * D)


def contacts(pos, radius, rng, shift=0.0):
    """Disk-disk contacts (periodic minimum image) and wall contacts (-1 floor, -2 top)."""
    bi, bj, point, normal = [], [], [], []
    n = len(radius)
    ytop = pos[:, 1].max() + 0.5 * D
    for i in range(n):
        for j in range(i + 1, n):
            d = pos[i] - pos[j]
            d[0] -= L * round(d[0] / L)
            dist = math.hypot(*d)
            if dist < radius[i] + radius[j] + 1e-9:
                nn = d / dist
                bi.append(i)
                bj.append(j)
                normal.append(nn)
                p = pos[i] - nn * radius[i]
                point.append([p[0] % L, p[1]])
        if pos[i, 1] < 0.6 * D:
            bi.append(i), bj.append(-1), normal.append([0.0, 1.0])
            point.append([pos[i, 0], 0.0])
        if pos[i, 1] > ytop - 0.6 * D:
            bi.append(i), bj.append(-2), normal.append([0.0, -1.0])
            point.append([pos[i, 0], ytop])
    normal = np.array(normal)
    m = len(bi)
    fn = rng.exponential(1e4, m)
    fn[rng.random(m) < 0.15] = 0.0  # some contacts carry no force
    ft = rng.uniform(-0.3, 0.3, m) * fn
    tangent = np.column_stack([normal[:, 1], -normal[:, 0]])
    force = fn[:, None] * normal + ft[:, None] * tangent
    return {"body_i": np.array(bi, np.int64), "body_j": np.array(bj, np.int64),
            "point": np.array(point), "normal": normal, "force": force,
            "moment": rng.uniform(-0.05, 0.05, m) * fn * 0.5 * D}


def write_run(folder, stem, rng, friction=0.3, rolling=0.1, with_summary=True):
    """RUN.h5 (+ RUN.summary.json); returns the path of RUN.h5."""
    path = os.path.join(folder, stem + ".h5")
    rows = 400
    step = np.arange(1, rows + 1, dtype=np.int64) * 10
    gamma = np.linspace(0.0, 2.0, rows)
    rise = 1 - np.exp(-gamma / 0.05)
    mu_wall = (0.25 + 0.15 * friction) * rise + 0.03 * rng.standard_normal(rows)
    mu_star = mu_wall + 0.01 * rng.standard_normal(rows)
    mu_star[:20] = np.nan  # before the first on-the-fly analysis
    split = np.array([0.45, 0.35, 0.15, 0.05])
    series = {"gamma": gamma, "sigma": np.full(rows, 1e6), "tau": mu_wall * 1e6,
              "mu_wall": mu_wall, "height": 5.2 - 0.1 * rise, "volume": L * (5.2 - 0.1 * rise),
              "packing_fraction": 0.84 - 0.02 * rise + 0.002 * rng.standard_normal(rows),
              "shear_rate": np.full(rows, 0.5),
              "inertial_number": 1e-3 * (1 + 0.1 * rng.standard_normal(rows)) * rise + 1e-6,
              "mu_star": mu_star, "fabric_anisotropy": 0.2 * rise,
              "coordination": 3.9 - 0.4 * rise + 0.05 * rng.standard_normal(rows)}
    for name, frac in zip(("mu_star_s_nr", "mu_star_ns_r", "mu_star_s_r", "mu_star_ns_nr"),
                          split):
        series[name] = frac * mu_star
    pos, radius = packing(rng)
    with h5py.File(path, "w") as f:
        for name, value in series.items():
            g = f.create_group("observables/shear/" + name)
            g["value"] = value
            g["step"] = step
            g["time"] = step * 1e-4
        d = f.create_group("particles/disks")
        box = d.create_group("box")
        box.attrs["dimension"] = np.int32(2)
        box.attrs["boundary"] = np.array([b"periodic", b"none"], dtype="S8")
        box.attrs["x_range"] = np.array([0.0, L])
        frames = np.stack([pos, pos + [[0.3 * D, 0.0]]])  # second frame moved by 0.3 D
        frames[1, :, 0] = np.mod(frames[1, :, 0], L)
        d["position/value"] = frames
        d["position/step"] = np.array(STEPS, np.int64)
        d["position/time"] = np.array(STEPS) * 1e-4
        d["radius"] = radius
        for k, s in enumerate(STEPS):
            g = f.create_group("contacts/frames/%06d" % k)
            g.attrs["step"] = np.int64(s)
            g.attrs["time"] = s * 1e-4
            for name, value in contacts(frames[k], radius, rng).items():
                g[name] = value
    if with_summary:
        summary = {"talus_version": "0.1.0+test", "completed": True,
                   "parameters": {"pressure": 1e6, "velocity": 0.5, "friction": friction,
                                  "rolling_friction": rolling, "n_disks": NX * NY,
                                  "mean_diameter": D},
                   "critical_state": {"gamma_window": [0.8, 2.0], "rows": 240,
                                      "mu_wall": float(np.mean(mu_wall[gamma >= 0.8])),
                                      "mu_wall_error": 0.004,
                                      "mu_star": float(np.mean(mu_star[gamma >= 0.8])),
                                      "mu_star_error": 0.005, "packing_fraction": 0.82,
                                      "packing_fraction_error": 0.001,
                                      "inertial_number": 1e-3}}
        with open(os.path.join(folder, stem + ".summary.json"), "w") as f:
            json.dump(summary, f)
    return path


def write_pdf(g, rng, mean):
    xi = rng.exponential(1.0, 2000)
    edges = np.concatenate([np.geomspace(1e-2, 1, 21), np.linspace(1, 6, 21)[1:]])
    counts, _ = np.histogram(xi, bins=edges)
    g["centers"] = 0.5 * (edges[:-1] + edges[1:])
    g["density"] = counts / (len(xi) * np.diff(edges))
    g["counts"] = counts.astype(np.int64)
    for name, value in (("mean", mean), ("alpha", 0.05), ("alpha_err", 0.02), ("beta", 1.0),
                        ("beta_err", 0.05)):
        g.attrs[name] = value


def write_analysis(folder, stem, rng, with_mask=True):
    path = os.path.join(folder, stem + ".analysis.h5")
    n = NX * NY
    with h5py.File(path, "w") as f:
        for k, s in enumerate(STEPS):
            g = f.create_group("frames/%06d" % k)
            g.attrs["step"] = np.int64(s)
            g.attrs["time"] = s * 1e-4
            g.attrs["volume"] = L * 5.2
            st = g.create_group("stress")
            st["sigma"] = np.array([[1.1e6, 0.35e6], [0.33e6, 0.9e6]])
            st.attrs["p"], st.attrs["q"], st.attrs["mu_star"] = 1e6, 0.36e6, 0.34
            pop = g.create_group("populations")
            pop["names"] = np.array([x.encode() for x in POPULATIONS], dtype="S5")
            pop["count"] = np.array([20, 40, 8, 60], np.int64)
            pop["fraction"] = pop["count"][...] / 128.0
            pop["mu_star"] = np.array([0.15, 0.12, 0.05, 0.02])
            pop.attrs["mu_star_other"], pop.attrs["k"] = 0.0, (0.15 - 0.12) / 0.27
            sk = g.create_group("skeleton")
            if with_mask:
                sk["mask"] = (rng.random(n) > 0.2).astype(np.uint8)
            for name, value in (("z", 3.8), ("z_skeleton", 4.1), ("floating_fraction", 0.2),
                                ("nu", 0.83), ("nu_skeleton", 0.7)):
                sk.attrs[name] = value
            for q, mean in (("fn", 1e4), ("ft", 1.5e3), ("moment", 50.0)):
                write_pdf(g.create_group("pdf/" + q), rng, mean)
            fab = g.create_group("fabric")
            lower = np.arange(0, 3.25, 0.25)
            upper = np.append(lower[1:], np.inf)
            fab["class_lower"], fab["class_upper"] = lower, upper
            fab["class_xi"] = lower + 0.12
            fab["class_fraction"] = np.exp(-lower) / np.exp(-lower).sum()
            fab["a_prime"] = 0.4 * np.tanh(lower - 0.9)
            fab["mu_star"] = 0.05 * np.exp(-0.5 * lower)
            for name, value in (("a", 0.25), ("theta", 0.8), ("xi0", 0.9),
                                ("stress_angle", 0.75), ("mean_fn", 1e4)):
                fab.attrs[name] = value
            prof = g.create_group("profile")
            y = np.linspace(0.25, 5.0, 12)
            prof["y"] = y
            prof["vx_mean"] = 0.5 * y / 5.2
            prof["dx_mean"] = 0.3 * y / 5.2
            prof["count"] = np.full(12, 4, np.int64)
    return path


class ShearPlotsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="talus_shear_plots_")
        cls.dir = cls.tmp.name
        rng = np.random.default_rng(7)
        cls.run1 = write_run(cls.dir, "shear_mu03", rng)
        cls.run2 = write_run(cls.dir, "shear_mu05", rng, friction=0.5, rolling=0.0,
                             with_summary=False)
        cls.analysis = write_analysis(cls.dir, "shear_mu03", rng)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def out(self, name):
        return os.path.join(self.dir, name)

    def assert_png(self, path):
        self.assertTrue(os.path.isfile(path), path)
        self.assertGreater(os.path.getsize(path), 1000, path)
        with open(path, "rb") as f:
            self.assertEqual(f.read(8), PNG_MAGIC, path)

    def assert_bad_input(self, proc, name, png):
        self.assertEqual(proc.returncode, 2, proc.stdout + proc.stderr)
        self.assertIn(name, proc.stderr)
        self.assertNotIn("Traceback", proc.stderr)
        self.assertFalse(os.path.exists(png), png)

    # ---- plot_shear ----------------------------------------------------------------
    def test_shear_one_run(self):
        out = self.out("one.png")
        proc = run_tool("plot_shear.py", self.run1, "-o", out)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assert_png(out)

    def test_shear_overlay(self):
        out = self.out("overlay.png")
        proc = run_tool("plot_shear.py", self.run1, self.run2, "-o", out)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assert_png(out)

    def test_shear_missing_file(self):
        out = self.out("missing.png")
        proc = run_tool("plot_shear.py", self.out("no_such_run.h5"), "-o", out)
        self.assert_bad_input(proc, "no_such_run.h5", out)

    def test_shear_without_group(self):
        path = self.out("settle.h5")
        with h5py.File(path, "w") as f:
            f["observables/kinetic_energy/value"] = np.zeros(3)
        out = self.out("settle.png")
        proc = run_tool("plot_shear.py", path, "-o", out)
        self.assert_bad_input(proc, "settle.h5", out)
        self.assertIn("observables/shear", proc.stderr)

    # ---- plot_microstructure -------------------------------------------------------
    def test_micro_without_run(self):
        prefix = self.out("norun")
        proc = run_tool("plot_microstructure.py", self.analysis, "-o", prefix)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        for suffix in ("pdf", "fabric", "populations", "profile"):
            self.assert_png("%s_%s.png" % (prefix, suffix))
        self.assertFalse(os.path.exists(prefix + "_network.png"))

    def test_micro_with_run(self):
        for frame in ("-1", "0"):
            prefix = self.out("withrun%s" % frame)
            proc = run_tool("plot_microstructure.py", self.analysis, "--frame", frame, "-o",
                            prefix, "--run", self.run1)
            self.assertEqual(proc.returncode, 0, proc.stderr)
            self.assertNotIn("warning", proc.stderr)  # steps match, mask matches
            for suffix in ("pdf", "fabric", "populations", "profile", "network"):
                self.assert_png("%s_%s.png" % (prefix, suffix))

    def test_micro_missing_analysis(self):
        prefix = self.out("nofile")
        proc = run_tool("plot_microstructure.py", self.out("gone.analysis.h5"), "-o", prefix)
        self.assert_bad_input(proc, "gone.analysis.h5", prefix + "_pdf.png")

    def test_micro_missing_run(self):
        prefix = self.out("norunfile")
        proc = run_tool("plot_microstructure.py", self.analysis, "-o", prefix, "--run",
                        self.out("gone.h5"))
        self.assert_bad_input(proc, "gone.h5", prefix + "_pdf.png")

    def test_micro_no_such_frame(self):
        prefix = self.out("noframe")
        proc = run_tool("plot_microstructure.py", self.analysis, "--frame", "7", "-o", prefix)
        self.assert_bad_input(proc, "000007", prefix + "_pdf.png")
        self.assertIn(os.path.basename(self.analysis), proc.stderr)

    # ---- periodic segments ---------------------------------------------------------
    def test_network_segments_periodic(self):
        x_range = (0.0, 8.0)
        p = np.array([[7.8, 1.0], [4.0, 2.0], [0.1, 3.0], [9.0, 1.0]])
        q = np.array([[0.2, 1.4], [5.0, 2.0], [7.7, 3.0], [9.5, 1.0]])
        seg, owner = plot_microstructure.network_segments(p, q, x_range)
        self.assertEqual(sorted(owner.tolist()), [0, 0, 1, 2, 2, 3])
        self.assertTrue(np.all(seg[:, :, 0] >= 0.0) and np.all(seg[:, :, 0] <= 8.0))
        self.assertTrue(np.all(np.abs(seg[:, 1, 0] - seg[:, 0, 0]) <= 4.0))
        lengths = np.hypot(*(seg[:, 1] - seg[:, 0]).T)
        total = np.bincount(owner, weights=lengths)
        np.testing.assert_allclose(total, [math.hypot(0.4, 0.4), 1.0, 0.4, 0.5])
        # Crossing at x = 8 -> 0 at mid-way height for contact 0.
        ends = seg[owner == 0].reshape(-1, 2)
        self.assertTrue(np.any(np.isclose(ends[:, 0], 8.0) & np.isclose(ends[:, 1], 1.2)))
        self.assertTrue(np.any(np.isclose(ends[:, 0], 0.0) & np.isclose(ends[:, 1], 1.2)))
        # Without a periodic box: one piece per contact, unchanged.
        seg, owner = plot_microstructure.network_segments(p, q, None)
        self.assertEqual(owner.tolist(), [0, 1, 2, 3])
        np.testing.assert_array_equal(seg[:, 0], p)


if __name__ == "__main__":
    unittest.main()
