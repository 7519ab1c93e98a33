#!/usr/bin/python3
"""Tests of tools/study_figures.py on synthetic studies with known answers.

    /usr/bin/python3 tests/tools/test_study_figures.py [-v]

biaxial: summaries of 30 Mohr-Coulomb groups (5 mu_s x 2 mu_r x 3 sigma_a, 3 pressures each)
made from exact envelopes: phi*_R = 7 + (phi_inf - 7)(1 - exp(-0.1 phi_s)) with phi_inf 20
and 28 degrees, phi*_P = phi*_R + 0.5 phi_s, psi = 7 + 0.5 phi_s (+-0.3 degrees between the
pressures), A*_P = 1.4 sigma_a, A*_R = 0.5 sigma_a. The fits must give back phi*_0, alpha, k,
psi_0, the slope 1 of psi against delta phi*, beta, and a zero eq. 3.14 gap; two groups are
too few (exit 1, what was not fitted said); no summary is bad input (exit 2); --bands gives
each group the orientation and thickness of the band drawn into its runs' rotations.
shear: 4 runs on a 2 x 2 (mu_s, mu_r) grid, each with a run file (gamma = step / 3000), a
summary (critical window gamma in [0.8, 2]) and an analysis file of 6 snapshots, the 2 outside
the window carrying outlier values; one run has no analysis file and is left out with a
warning. The means are over the 4 snapshots in the window only, with the shear's sign; the
pooled f_n PDF is the sum of their counts and its fits give back the power law and the
exponential the counts were made from, and so are the strong and weak networks' P(theta); an analysis without bin edges is refused (exit 2).
throughput: task logs with start and end lines give the runs, their median and the runs per
core-hour.
Everything is written in a temporary folder. Exit status non-zero on failure.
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
TOOL = os.path.join(TOOLS, "study_figures.py")

sys.dont_write_bytecode = True
sys.path.insert(0, TOOLS)
sys.path.insert(0, HERE)  # test_shear_bands: its synthetic runs
import study_figures  # noqa: E402

PHI0, ALPHA, K, BETA_P, BETA_R = 7.0, 0.1, 0.5, 1.4, 0.5
PHI_INF = {0.0: 20.0, 0.25: 28.0}


def run_tool(*args):
    return subprocess.run([PYTHON, "-B", TOOL] + list(args), capture_output=True, text=True,
                          timeout=300)


def sigma1(phi_deg, a_star, s2):
    """Major stress on the envelope tau = c + sigma tan(phi), c = A* tan(phi)."""
    s = math.sin(math.radians(phi_deg))
    c = a_star * math.tan(math.radians(phi_deg))
    return s2 * (1 + s) / (1 - s) + 2 * c * math.cos(math.radians(phi_deg)) / (1 - s)


def write_biaxial(folder, mus_s=(0.01, 0.1, 0.2, 0.3, 0.6), mus_r=(0.0, 0.25),
                  sigmas_a=(0.0, 2e6, 4e6)):
    for mu_s in mus_s:
        phi_s = math.degrees(math.atan(mu_s))
        for mu_r in mus_r:
            phi_r = PHI0 + (PHI_INF[mu_r] - PHI0) * (1 - math.exp(-ALPHA * phi_s))
            phi_p = phi_r + K * phi_s
            for sa in sigmas_a:
                for k, p in enumerate((1e6, 4e6, 16e6)):
                    d = os.path.join(folder, "mu%g_mur%g_sa%g_p%g" % (mu_s, mu_r, sa, p))
                    os.makedirs(d)
                    s = {"completed": True,
                         "parameters": {"pressure": p, "friction": mu_s,
                                        "rolling_friction": mu_r, "bond_strength": sa},
                         "peak_search": {"status": "found"},
                         "peak": {"sigma1": sigma1(phi_p, BETA_P * sa, p), "sigma2": p},
                         "residual": {"sigma1": sigma1(phi_r, BETA_R * sa, p), "sigma2": p},
                         "dilatancy": {"psi_deg": PHI0 + K * phi_s + 0.3 * (k - 1)}}
                    with open(os.path.join(d, "biaxial.summary.json"), "w") as f:
                        json.dump(s, f)


class Biaxial(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def test_fits_give_back_the_laws(self):
        runs = os.path.join(self.dir, "runs")
        write_biaxial(runs)
        prefix = os.path.join(self.dir, "fig", "biaxial")
        r = run_tool("biaxial", "--dir", runs, "-o", prefix)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(prefix + ".json") as f:
            out = json.load(f)
        self.assertEqual(len(out["groups"]), 30)
        fits = out["fits"]
        e = fits["exponential_phi_R"]
        self.assertAlmostEqual(e["phi0_deg"], PHI0, places=6)
        self.assertAlmostEqual(e["alpha_per_deg"], ALPHA, places=8)
        for mu_r, inf in PHI_INF.items():
            self.assertAlmostEqual(e["phi_inf_deg"][str(mu_r)][0], inf, places=6)
        self.assertAlmostEqual(fits["psi_vs_phi_s"]["a"], PHI0, places=9)
        self.assertAlmostEqual(fits["psi_vs_phi_s"]["b"], K, places=9)
        self.assertAlmostEqual(fits["delta_phi_vs_phi_s"]["b"], K, places=9)
        self.assertAlmostEqual(fits["delta_phi_vs_phi_s"]["a"], 0.0, places=9)
        self.assertAlmostEqual(fits["psi_vs_delta_phi"]["b"], 1.0, places=9)
        self.assertAlmostEqual(fits["psi_vs_delta_phi"]["a"], PHI0, places=9)
        self.assertAlmostEqual(fits["A_star_P_vs_sigma_a"]["b"], BETA_P, places=9)
        self.assertAlmostEqual(fits["A_star_R_vs_sigma_a"]["b"], BETA_R, places=9)
        self.assertLess(fits["taylor_gap_mean_abs_deg"], 1e-6)
        g = [g for g in out["groups"] if g["mu_s"] == 0.3 and g["mu_r"] == 0.25
             and g["sigma_a"] == 4e6][0]
        self.assertAlmostEqual(g["psi_min"], g["psi"] - 0.3, places=9)
        self.assertAlmostEqual(g["psi_max"], g["psi"] + 0.3, places=9)
        for suffix in (".csv", ".md", "_phi.png", "_dilatancy.png", "_decomposition.png",
                       "_adhesion.png"):
            self.assertGreater(os.path.getsize(prefix + suffix), 0, suffix)
        with open(prefix + ".md") as f:
            md = f.read()
        self.assertIn("| β in A* = β σ_a (peak envelope) | 1.4", md)

    def test_shear_bands_of_the_runs(self):
        import test_shear_bands

        runs = os.path.join(self.dir, "runs")
        write_biaxial(runs, mus_s=(0.1, 0.3), mus_r=(0.0,), sigmas_a=(0.0,))
        for d in sorted(os.listdir(runs)):
            test_shear_bands.write_run(os.path.join(runs, d, "biaxial.h5"), [(60, 8, 0)])
        prefix = os.path.join(self.dir, "b")
        r = run_tool("biaxial", "--dir", runs, "-o", prefix, "--bands")
        self.assertIn(r.returncode, (0, 1), r.stderr)  # 2 groups: eq. 3.10 is not fitted
        with open(prefix + ".json") as f:
            groups = json.load(f)["groups"]
        self.assertEqual(len(groups), 2)
        for g in groups:
            self.assertLessEqual(abs(g["band_orientation"] - 60), 1)
            self.assertLessEqual(abs(g["band_thickness_d"] - 8), 1)
        with open(prefix + ".md") as f:
            self.assertIn("shear band orientation", f.read())

    def test_too_few_groups_and_no_summary(self):
        runs = os.path.join(self.dir, "runs")
        write_biaxial(runs, mus_s=(0.3,), mus_r=(0.0,), sigmas_a=(0.0, 2e6))
        r = run_tool("biaxial", "--dir", runs, "-o", os.path.join(self.dir, "b"))
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("exponential_phi_R", r.stderr)
        empty = os.path.join(self.dir, "empty")
        os.makedirs(empty)
        r = run_tool("biaxial", "--dir", empty, "-o", os.path.join(self.dir, "c"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("no *.summary.json under " + empty, r.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.dir, "c.csv")))


# A hybrid binning like talus's (log-spaced below 1, linear above) with counts made from
# P ~ xi^A_TRUE below 1 and P ~ exp(-B_TRUE xi) above: the fits of pdf.hpp give them back.
A_TRUE, B_TRUE = -0.4, 1.3
EDGES = np.concatenate([np.exp(np.linspace(math.log(0.01), 0.0, 21)),
                        np.linspace(1.0, 6.0, 21)[1:]])


def exact_counts(scale):
    lo, hi = EDGES[:-1], EDGES[1:]
    below = (hi ** (A_TRUE + 1) - lo ** (A_TRUE + 1)) / (A_TRUE + 1)
    above = math.exp(B_TRUE) * (np.exp(-B_TRUE * lo) - np.exp(-B_TRUE * hi)) / B_TRUE
    return scale * np.where(hi <= 1, below, above)


STEPS = [1000, 2000, 3000, 4000, 5000, 6000]  # gamma = step / 3000; window [0.8, 2]
INSIDE = [s for s in STEPS if 0.8 <= s / 3000 <= 2.0]


def write_shear_run(folder, mu_s, mu_r, with_analysis=True, with_edges=True):
    os.makedirs(folder)
    stem = os.path.join(folder, "shear")
    with h5py.File(stem + ".h5", "w") as f:
        steps = np.arange(0, 6001, 10)
        f["observables/shear/gamma/step"] = steps
        f["observables/shear/gamma/value"] = steps / 3000.0
    summary = {"completed": True, "parameters": {"friction": mu_s, "rolling_friction": mu_r},
               "critical_state": {"gamma_window": [0.8, 2.0], "mu_star": 0.2 + mu_s + mu_r,
                                  "mu_star_error": 0.01, "packing_fraction": 0.8 - 0.1 * mu_s,
                                  "packing_fraction_error": 0.001, "inertial_number": 5e-3}}
    with open(stem + ".summary.json", "w") as f:
        json.dump(summary, f)
    if not with_analysis:
        return
    with h5py.File(stem + ".analysis.h5", "w") as f:
        for k, step in enumerate(STEPS):
            g = f.create_group("frames/%06d" % k)
            g.attrs["step"] = step
            inside = step in INSIDE
            # negative mu* (the analysis's sign for this shear direction); outliers outside
            mu = -(0.2 + mu_s + mu_r + 0.01 * k) if inside else 5.0
            g.create_group("stress").attrs["mu_star"] = mu
            p = g.create_group("populations")
            p["names"] = np.array([b"s-nr", b"ns-r", b"s-r", b"ns-nr"])
            p["mu_star"] = np.array([0.5, 0.2, 0.2, 0.1]) * mu
            p.attrs["k"] = 0.1 * k if inside else 99.0
            s = g.create_group("skeleton")
            s.attrs["nu_skeleton"] = 0.7 if inside else 0.0
            s.attrs["z"] = 3.0 + 0.1 * k if inside else 0.0
            fa = g.create_group("fabric")
            fa.attrs["a"] = 0.2
            fa.attrs["xi0"] = 0.5 + 0.1 * mu_r if inside else 9.0
            if with_edges:
                fa["orientation_edges"] = np.linspace(0, math.pi, 37)
                for w, n_w in (("strong", 10 * (k + 1)), ("weak", 30)):
                    net = fa.create_group(w)
                    net.attrs["count"] = n_w
                    net.attrs["a"] = 0.6 if w == "strong" else 0.1
                    o = np.zeros(36)
                    # strong: all in bin 18 inside the window, in bin 0 outside; weak: bins 5, 6
                    if w == "strong":
                        o[18 if inside else 0] = 1.0
                    else:
                        o[5] = o[6] = 0.5
                    net["orientation"] = o / (math.pi / 36)
            for q in ("fn", "ft", "moment"):
                d = g.create_group("pdf/" + q)
                counts = np.rint(exact_counts(1000.0 * (k + 1)) * 1e6).astype(np.int64)
                if not inside:
                    counts = counts[::-1].copy()  # another shape: would spoil the fit
                d["counts"] = counts
                if with_edges:
                    d["edges"] = EDGES
                d.attrs["total"] = int(counts.sum())


class Shear(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.runs = os.path.join(self.tmp.name, "runs")
        for mu_s in (0.0, 0.4):
            for mu_r in (0.0, 0.2):
                write_shear_run(os.path.join(self.runs, "mu%g_mur%g" % (mu_s, mu_r)), mu_s,
                                mu_r, with_analysis=(mu_s, mu_r) != (0.4, 0.2))
        self.prefix = os.path.join(self.tmp.name, "fig", "shear")

    def tearDown(self):
        self.tmp.cleanup()

    def test_critical_snapshots_and_pooled_pdf(self):
        r = run_tool("shear", "--dir", self.runs, "-o", self.prefix)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("shear.analysis.h5", r.stderr)  # the run without one, left out
        with open(self.prefix + ".json") as f:
            runs = json.load(f)["runs"]
        self.assertEqual([(x["mu_s"], x["mu_r"]) for x in runs],
                         [(0.0, 0.0), (0.0, 0.2), (0.4, 0.0)])
        ks = [k for k, s in enumerate(STEPS) if s in INSIDE]
        for x in runs:
            self.assertEqual(x["frames"], len(INSIDE))
            self.assertAlmostEqual(x["k"], np.mean([0.1 * k for k in ks]), places=12)
            want = np.mean([0.2 + x["mu_s"] + x["mu_r"] + 0.01 * k for k in ks])
            self.assertAlmostEqual(x["mu_frames"], want, places=12)  # positive: the shear's
            self.assertAlmostEqual(x["mu_s-nr"], 0.5 * want, places=12)
            self.assertAlmostEqual(x["xi0"], 0.5 + 0.1 * x["mu_r"], places=12)
            self.assertAlmostEqual(x["mu_star"], 0.2 + x["mu_s"] + x["mu_r"], places=12)
            fn = x["pdf"]["fn"]
            pooled = sum(np.rint(exact_counts(1000.0 * (k + 1)) * 1e6) for k in ks)
            self.assertTrue(np.array_equal(np.array(fn["counts"]), pooled))
            self.assertAlmostEqual(x["alpha"], A_TRUE, places=5)
            self.assertAlmostEqual(x["beta"], B_TRUE, places=5)
            self.assertLess(x["alpha_err"], 1e-5)
            strong = np.array(x["orientation"]["strong"]) * math.pi / 36
            self.assertAlmostEqual(strong[18], 1.0, places=12)  # the outside frames left out
            self.assertAlmostEqual(strong.sum(), 1.0, places=12)
            weak = np.array(x["orientation"]["weak"]) * math.pi / 36
            self.assertAlmostEqual(weak[5], 0.5, places=12)
            self.assertAlmostEqual(x["a_strong"], 0.6, places=12)
        for suffix in (".csv", ".md", "_maps.png", "_pdf_maps.png", "_partial.png", "_pdf.png",
                       "_networks.png"):
            self.assertGreater(os.path.getsize(self.prefix + suffix), 0, suffix)

    def test_analysis_without_edges_is_refused(self):
        write_shear_run(os.path.join(self.runs, "old"), 0.1, 0.1, with_edges=False)
        r = run_tool("shear", "--dir", self.runs, "-o", self.prefix)
        self.assertEqual(r.returncode, 2)
        self.assertIn("run talus analyse again", r.stderr)
        self.assertFalse(os.path.exists(self.prefix + ".csv"))


class Fits(unittest.TestCase):
    def test_linear_fit_through_origin(self):
        f = study_figures.linear_fit([1, 2, 3], [1.5, 2.9, 4.6], through_origin=True)
        b = (1.5 + 2 * 2.9 + 3 * 4.6) / 14
        self.assertAlmostEqual(f["b"], b, places=14)
        res = np.array([1.5, 2.9, 4.6]) - b * np.array([1, 2, 3])
        self.assertAlmostEqual(f["b_err"], math.sqrt(res @ res / 2 / 14), places=14)
        self.assertIsNone(study_figures.linear_fit([1, 1], [2, 3]))


class Throughput(unittest.TestCase):
    def test_runs_per_core_hour(self):
        with tempfile.TemporaryDirectory() as tmp:
            os.makedirs(os.path.join(tmp, "logs"))
            with open(os.path.join(tmp, "logs", "biaxial.log"), "w") as f:
                f.write("2026-12-24T02:00:00+0000 [task 0] start: mu_s=0.1\n"
                        "2026-12-24T02:01:00+0000 [task 0] end: exit status 0 after 60 s: "
                        "completed (mu_s=0.1)\n"
                        "2026-12-24T02:01:00+0000 [task 1] start: mu_s=0.2\n"
                        "2026-12-24T02:04:00+0000 [task 1] end: exit status 0 after 180 s: "
                        "completed (mu_s=0.2)\n"
                        "2026-12-24T02:04:00+0000 [task 2] start: mu_s=0.3\n"
                        "2026-12-24T02:05:00+0000 [task 2] end: exit status 1 after 60 s: "
                        "FAILED\n"
                        "2026-12-24T02:05:00+0000 [task 3] start: mu_s=0.4\n"
                        "2026-12-24T02:05:30+0000 [task 3] end: exit status 1 after 30 s: "
                        "the run FAILED (mu_s=0.4): biaxial: 1 disk(s) left the sample\n")
            out = os.path.join(tmp, "t.json")
            r = run_tool("throughput", "--dir", tmp, "-o", out)
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(out) as f:
                b = json.load(f)["studies"]["biaxial"]
            self.assertEqual(b["runs"], 2)
            self.assertEqual(b["run_seconds_median"], 120)
            self.assertAlmostEqual(b["runs_per_core_hour"], 30.0)
            self.assertEqual(b["elapsed_seconds"], 240)
            self.assertEqual((b["failed_runs"], b["failed_seconds_total"]), (1, 30))


if __name__ == "__main__":
    unittest.main()
