#!/usr/bin/python3
"""Tests of tools/mohr_coulomb.py and tools/plot_biaxial.py on synthetic data.

    /usr/bin/python3 tests/tools/test_mohr_coulomb.py [-v]

Builds run summaries from known Mohr-Coulomb parameters at the thesis pressures
p = 1, 2, 4, 8, 16 MN/m and checks that the fit recovers them (exactly without noise, within
~3 standard errors with noise), that parameter sets are kept apart, that a group with one
pressure is skipped, and that the plots are written. Writes a synthetic biaxial HDF5 file and
summary and checks plot_biaxial.py's PNG and its errors on bad input. Everything is written in
temporary folders, removed at the end. Exit status non-zero on failure.
"""
import csv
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
PRESSURES = [1e6, 2e6, 4e6, 8e6, 16e6]

sys.dont_write_bytecode = True  # no __pycache__ left in tools/
sys.path.insert(0, TOOLS)
import mohr_coulomb  # noqa: E402


def major_stress(p, phi_deg, c):
    """sigma1 of a circle through minor stress p tangent to tau = c + sigma tan(phi)."""
    s = math.sin(math.radians(phi_deg))
    return p * (1 + s) / (1 - s) + 2 * c * math.cos(math.radians(phi_deg)) / (1 - s)


def summary(p, friction, rolling, bond, peak, residual, completed=True):
    """A run summary; peak/residual are (sigma1, sigma2) in N/m."""
    def state(s1, s2):
        return {"phi_deg": math.degrees(math.asin((s1 - s2) / (s1 + s2))), "sigma1": s1,
                "sigma2": s2}
    out = {"talus_version": "0.1.0+test", "scene": "input/biaxial_small.toml",
           "completed": completed,
           "parameters": {"pressure": p, "friction": friction, "rolling_friction": rolling,
                          "bond_strength": bond, "v_max": 0.25, "ramp_time": 1.0,
                          "n_disks": 5000, "mean_diameter": 1.67},
           "peak": dict(state(*peak), eps_q=0.02, eps_q_window=[0.019, 0.021]),
           "peak_search": {"status": "found", "smoothing": 0.002, "drop_deg": 2.0},
           "residual": dict(state(*residual), eps_q_window=[0.14, 0.2]),
           "dilatancy": {"psi_deg": 12.0, "eps_q_window": [0.005, 0.03]},
           "inertial_number_max": 0.01}
    return out


def write_json(path, data):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        json.dump(data, f)


def run_tool(name, *args, cwd=None):
    return subprocess.run([PYTHON, os.path.join(TOOLS, name)] + list(args), cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def find_group(result, friction, rolling, bond):
    for g in result["groups"]:
        p = g["parameters"]
        if (math.isclose(p["friction"], friction) and math.isclose(p["rolling_friction"], rolling)
                and math.isclose(p["bond_strength"], bond)):
            return g
    raise AssertionError("no group mu=%g mur=%g sa=%g in %s" % (
        friction, rolling, bond, [g["parameters"] for g in result["groups"]]))


# Synthetic sets, each (friction, rolling, bond, peak (phi, c), residual (phi, c), pressures).
EXACT = (0.3, 0.1, 4e6, (30.0, 2e6), (24.0, 0.0), PRESSURES)
OTHER = (0.5, 0.0, 0.0, (35.0, 0.5e6), (27.0, 0.0), [1e6, 4e6, 16e6])
TWO_POINTS = (0.2, 0.1, 1e6, (28.0, 1e6), (22.0, 0.0), [2e6, 8e6])
SINGLE = (0.1, 0.1, 1e6, (25.0, 1e6), (20.0, 0.0), [4e6])


def write_set(folder, spec, noise=0.0, rng=None):
    friction, rolling, bond, (phi_p, c_p), (phi_r, c_r), pressures = spec
    for p in pressures:
        peak = [major_stress(p, phi_p, c_p), p]
        res = [major_stress(p, phi_r, c_r), p]
        if noise:  # absolute scatter (N/m): noise on sigma1, noise / 4 on sigma2
            peak = [v + noise * w * rng.standard_normal() for v, w in zip(peak, (1, 0.25))]
            res = [v + noise * w * rng.standard_normal() for v, w in zip(res, (1, 0.25))]
        name = "mu%g_mur%g_sa%g_p%g" % (friction, rolling, bond / 1e6, p / 1e6)
        write_json(os.path.join(folder, name, "biaxial.summary.json"),
                   summary(p, friction, rolling, bond, peak, res))


class MohrCoulombTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="talus_mc_")
        cls.dir = os.path.join(cls.tmp.name, "runs")
        for spec in (EXACT, OTHER, TWO_POINTS, SINGLE):
            write_set(cls.dir, spec)
        # A run that did not complete, at a new pressure, with nonsense stresses: left out.
        write_json(os.path.join(cls.dir, "incomplete", "biaxial.summary.json"),
                   summary(32e6, 0.3, 0.1, 4e6, (1e9, 32e6), (1e9, 32e6), completed=False))
        cls.prefix = os.path.join(cls.tmp.name, "out", "mc")
        cls.proc = run_tool("mohr_coulomb.py", "--dir", cls.dir, "-o", cls.prefix)
        with open(cls.prefix + ".json") as f:
            cls.result = json.load(f)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_exit_status_and_table(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)
        self.assertIn("phi*", self.proc.stdout)
        self.assertIn("skipped", self.proc.stdout)

    def test_a_exact_peak_recovered(self):
        g = find_group(self.result, *EXACT[:3])
        fit = g["peak"]
        phi, c = EXACT[3]
        self.assertEqual(fit["n"], 5)  # the incomplete run is not used
        self.assertEqual(fit["pressures"], PRESSURES)
        self.assertAlmostEqual(fit["phi_deg"], phi, delta=1e-9)
        self.assertLess(abs(fit["c"] / c - 1), 1e-6)
        a_star = c / math.tan(math.radians(phi))
        self.assertLess(abs(fit["A_star"] / a_star - 1), 1e-6)
        self.assertGreater(fit["r2"], 1 - 1e-12)
        for k in ("phi_err_deg", "c_err", "A_star_err"):
            self.assertIsNotNone(fit[k])
            self.assertLess(fit[k], 1e-6 * max(1.0, abs(fit[k.replace("_err_deg", "_deg")
                                                          .replace("_err", "")])))

    def test_c_residual_without_cohesion(self):
        for spec in (EXACT, OTHER):
            fit = find_group(self.result, *spec[:3])["residual"]
            self.assertAlmostEqual(fit["phi_deg"], spec[4][0], delta=1e-9)
            self.assertLess(abs(fit["c"]), 1e-6 * 1e6)  # 1e-6 of 1 MN/m
            self.assertLess(abs(fit["A_star"]), 1.0)

    def test_d_groups_kept_apart(self):
        self.assertEqual(len(self.result["groups"]), 3)  # EXACT, OTHER, TWO_POINTS
        g = find_group(self.result, *OTHER[:3])
        self.assertEqual(g["peak"]["n"], 3)
        self.assertAlmostEqual(g["peak"]["phi_deg"], OTHER[3][0], delta=1e-9)
        self.assertLess(abs(g["peak"]["c"] / OTHER[3][1] - 1), 1e-6)
        self.assertTrue(all("mu0.5_" in r for r in g["runs"]))

    def test_two_points_have_no_uncertainty(self):
        fit = find_group(self.result, *TWO_POINTS[:3])["peak"]
        self.assertEqual(fit["n"], 2)
        self.assertAlmostEqual(fit["phi_deg"], TWO_POINTS[3][0], delta=1e-9)
        for k in ("phi_err_deg", "c_err", "A_star_err"):
            self.assertIsNone(fit[k])
        self.assertIn("undefined", self.proc.stderr)

    def test_e_single_pressure_skipped(self):
        skipped = self.result["skipped"]
        self.assertEqual(len(skipped), 1)
        self.assertAlmostEqual(skipped[0]["parameters"]["friction"], SINGLE[0])
        self.assertEqual(skipped[0]["pressures"], SINGLE[5])

    def test_csv(self):
        with open(self.prefix + ".csv") as f:
            rows = list(csv.DictReader(f))
        self.assertEqual(len(rows), 2 * len(self.result["groups"]))
        self.assertEqual({r["state"] for r in rows}, {"peak", "residual"})
        peak = [r for r in rows if r["state"] == "peak" and float(r["friction"]) == 0.3][0]
        self.assertAlmostEqual(float(peak["phi_deg"]), 30.0, delta=1e-9)
        two = [r for r in rows if r["state"] == "peak" and float(r["friction"]) == 0.2][0]
        self.assertEqual(two["phi_err_deg"], "")

    def test_f_plots_written(self):
        names = ["mc_mu0.3_mur0.1_sa4.png", "mc_mu0.5_mur0_sa0.png", "mc_mu0.2_mur0.1_sa1.png"]
        for name in names:
            path = os.path.join(os.path.dirname(self.prefix), name)
            self.assertTrue(os.path.isfile(path), path)
            self.assertGreater(os.path.getsize(path), 1000, path)
            with open(path, "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
        self.assertFalse(os.path.exists(os.path.join(os.path.dirname(self.prefix),
                                                     "mc_mu0.1_mur0.1_sa1.png")))

    def test_b_noise_within_standard_errors(self):
        # End to end, one noisy data set (0.2 MN/m scatter on sigma1, 0.05 MN/m on sigma2).
        with tempfile.TemporaryDirectory(prefix="talus_mc_noise_") as tmp:
            write_set(os.path.join(tmp, "runs"), EXACT, noise=0.2e6,
                      rng=np.random.default_rng(12345))
            proc = run_tool("mohr_coulomb.py", "--dir", os.path.join(tmp, "runs"), "-o",
                            os.path.join(tmp, "mc"))
            self.assertEqual(proc.returncode, 0, proc.stderr)
            with open(os.path.join(tmp, "mc.json")) as f:
                fit = json.load(f)["groups"][0]["peak"]
        phi, c = EXACT[3]
        a_star = c / math.tan(math.radians(phi))
        for key, err, true in (("phi_deg", "phi_err_deg", phi), ("c", "c_err", c),
                               ("A_star", "A_star_err", a_star)):
            self.assertGreater(fit[err], 0.0)
            self.assertLess(abs(fit[key] - true), 3 * fit[err], key)
            self.assertLess(fit[err], 0.5 * abs(true), key)  # and the errors are not huge
        self.assertLess(fit["r2"], 1.0)

    def test_b_noise_coverage(self):
        # Many noisy data sets through the fit itself: the true values fall within
        # 3 standard errors about as often as a t distribution with 3 dof says (94 %).
        # (Ordinary least squares: the scatter is the same at every pressure.)
        rng = np.random.default_rng(2024)
        phi, c = EXACT[3]
        truth = {"phi_deg": phi, "c": c, "A_star": c / math.tan(math.radians(phi))}
        errs = {"phi_deg": "phi_err_deg", "c": "c_err", "A_star": "A_star_err"}
        hits = dict.fromkeys(truth, 0)
        trials = 400
        s1 = np.array([major_stress(p, phi, c) for p in PRESSURES])
        s2 = np.array(PRESSURES)
        for _ in range(trials):
            fit = mohr_coulomb.fit_envelope(s1 + 0.2e6 * rng.standard_normal(5),
                                            s2 + 0.05e6 * rng.standard_normal(5))
            for k in truth:
                self.assertGreater(fit[errs[k]], 0.0)
                hits[k] += abs(fit[k] - truth[k]) <= 3 * fit[errs[k]]
        for k, h in hits.items():
            self.assertGreater(h / trials, 0.85, "%s covered %d/%d" % (k, h, trials))

    def test_bad_input(self):
        proc = run_tool("mohr_coulomb.py", os.path.join(self.tmp.name, "nope.summary.json"),
                        "-o", os.path.join(self.tmp.name, "bad"))
        self.assertEqual(proc.returncode, 2)
        self.assertIn("nope.summary.json", proc.stderr)
        proc = run_tool("mohr_coulomb.py", "-o", os.path.join(self.tmp.name, "bad"))
        self.assertEqual(proc.returncode, 2)


class PeakRuleTest(unittest.TestCase):
    """--peak: the summary's thesis peak by default, the largest phi of a row with max."""
    THESIS, MAX = (30.0, 1e6), (35.0, 0.5e6)

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="talus_mc_peak_")
        self.addCleanup(self.tmp.cleanup)
        self.dir = os.path.join(self.tmp.name, "runs")
        for p in (1e6, 2e6, 4e6):
            s = summary(p, 0.3, 0.1, 1e6, [major_stress(p, *self.THESIS), p],
                        [major_stress(p, 24.0, 0.0), p])
            s["max_phi"] = {"sigma1": major_stress(p, *self.MAX), "sigma2": p, "eps_q": 0.3}
            write_json(os.path.join(self.dir, "p%g" % p, "biaxial.summary.json"), s)
        # No softening at 8 MN/m: "peak": null, no peak circle (its max_phi still exists).
        s = summary(8e6, 0.3, 0.1, 1e6, [1.0, 1.0], [major_stress(8e6, 24.0, 0.0), 8e6])
        s["peak"] = None
        s["peak_search"] = {"status": "no_softening"}
        s["max_phi"] = {"sigma1": major_stress(8e6, *self.MAX), "sigma2": 8e6}
        write_json(os.path.join(self.dir, "soft", "biaxial.summary.json"), s)
        # An older summary (no peak_search): its "peak" is the largest phi of a row.
        s = summary(16e6, 0.3, 0.1, 1e6, [major_stress(16e6, *self.MAX), 16e6],
                    [major_stress(16e6, 24.0, 0.0), 16e6])
        del s["peak_search"]
        write_json(os.path.join(self.dir, "old", "biaxial.summary.json"), s)

    def fit(self, *args):
        prefix = os.path.join(self.tmp.name, "out", "mc")
        proc = run_tool("mohr_coulomb.py", "--dir", self.dir, "-o", prefix, *args)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        with open(prefix + ".json") as f:
            return json.load(f), proc.stderr

    def test_thesis_peak_by_default(self):
        result, err = self.fit()
        self.assertEqual(result["peak_rule"], "thesis")
        peak = result["groups"][0]["peak"]
        self.assertEqual(peak["n"], 3)  # neither the unsoftened run nor the older summary
        self.assertEqual(peak["pressures"], [1e6, 2e6, 4e6])
        self.assertAlmostEqual(peak["phi_deg"], self.THESIS[0], places=6)
        self.assertLess(abs(peak["c"] / self.THESIS[1] - 1), 1e-6)
        self.assertIn("no peak (no_softening)", err)
        self.assertIn("no \"peak_search\"", err)
        self.assertEqual(result["groups"][0]["residual"]["n"], 5)

    def test_largest_phi_on_request(self):
        result, _ = self.fit("--peak", "max")
        self.assertEqual(result["peak_rule"], "max")
        peak = result["groups"][0]["peak"]
        self.assertEqual(peak["n"], 5)
        self.assertAlmostEqual(peak["phi_deg"], self.MAX[0], places=6)
        self.assertLess(abs(peak["c"] / self.MAX[1] - 1), 1e-6)


# ---- plot_biaxial.py ---------------------------------------------------------------------
def write_biaxial_run(folder, stem, p=1e6, bond=4e6, with_summary=True, eq_end=0.2):
    """A fake biaxial run: confinement, then a peak-then-softening shear curve to eq_end."""
    n0, n1 = 40, 600
    eps_q = np.concatenate([np.linspace(0.0, 1e-4, n0), np.linspace(1e-4, eq_end, n1)])
    stage = np.concatenate([np.zeros(n0), np.ones(n1)])
    e = np.maximum(eps_q - 1e-4, 0.0)
    level = math.log2(p / 1e6)  # cohesion matters less at a higher pressure
    r_peak, r_res, e_peak = 0.6 - 0.03 * level, 0.41, 0.015 + 0.003 * level
    hump = (e / e_peak) * np.exp(1.0 - e / e_peak)
    ratio = r_res * (1 - np.exp(-e / 0.004)) + (r_peak - r_res) * hump ** 2
    sigma2 = np.full_like(e, p)
    sigma1 = p * (1 + ratio) / (1 - ratio)
    sin_psi, e_dil = math.sin(math.radians(14.0 - 2.0 * level)), 0.06
    eps_p = 0.002 * (1 - np.exp(-e / 0.002)) - sin_psi * e_dil * (1 - np.exp(-e / e_dil))
    eps1, eps2 = 0.5 * (eps_p + eps_q), 0.5 * (eps_p - eps_q)
    height, width = 100.0 * (1 - eps1), 50.0 * (1 - eps2)
    phi_deg = np.degrees(np.arcsin(ratio))
    steps = np.arange(len(e), dtype=np.int64) * 10
    time = steps * 1e-4
    series = {"stage": stage, "sigma1": sigma1, "sigma2": sigma2, "eps1": eps1, "eps2": eps2,
              "eps_q": eps_q, "eps_p": eps_p, "height": height, "width": width,
              "phi_deg": phi_deg, "inertial_number": np.full_like(e, 1e-3)}
    path = os.path.join(folder, stem + ".h5")
    with h5py.File(path, "w") as f:
        for name, v in series.items():
            g = f.create_group("observables/biaxial/" + name)
            g["step"], g["time"], g["value"] = steps, time, v.astype(float)
    if with_summary:
        shear = stage == 1
        k = int(np.argmax(np.where(shear, ratio, -1)))
        res = shear & (eps_q >= 0.14) & (eps_q <= 0.2)
        dil = shear & (eps_q >= 0.005) & (eps_q <= 0.03)
        slope = np.polyfit(eps_q[dil], eps_p[dil], 1)[0]
        s1_res = float(np.mean(sigma1[res]))
        data = {"talus_version": "0.1.0+test", "scene": "input/biaxial_small.toml",
                "completed": True,
                "parameters": {"pressure": p, "friction": 0.3, "rolling_friction": 0.1,
                               "bond_strength": bond, "v_max": 0.25, "ramp_time": 1.0,
                               "n_disks": 5000, "mean_diameter": 1.67},
                "peak": {"phi_deg": float(phi_deg[k]), "eps_q": float(eps_q[k]),
                         "sigma1": float(sigma1[k]), "sigma2": p,
                         "eps_q_window": [float(eps_q[k]) - 0.001, float(eps_q[k]) + 0.001],
                         "softening_eps_q": float(eps_q[k]) + 0.01},
                "peak_search": {"status": "found", "smoothing": 0.002, "drop_deg": 2.0},
                "max_phi": {"phi_deg": float(phi_deg[k]), "eps_q": float(eps_q[k]),
                            "sigma1": float(sigma1[k]), "sigma2": p},
                "residual": {"phi_deg": math.degrees(math.asin((s1_res - p) / (s1_res + p))),
                             "sigma1": s1_res, "sigma2": p, "eps_q_window": [0.14, 0.2]},
                "dilatancy": {"psi_deg": math.degrees(math.asin(-slope)),
                              "eps_q_window": [0.005, 0.03]},
                "inertial_number_max": 1e-3}
        write_json(os.path.join(folder, stem + ".summary.json"), data)
    return path


class ResidualWindowTest(unittest.TestCase):
    """--residual-window FROM TO: the residual from the run files' observables."""

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="talus_mcw_")
        self.addCleanup(self.tmp.cleanup)
        self.runs = []
        for p in (4e6, 8e6, 16e6):
            folder = os.path.join(self.tmp.name, "p%g" % (p / 1e6))
            os.makedirs(folder)
            h5 = write_biaxial_run(folder, "biaxial", p=p, bond=1e5)
            self.runs.append((p, h5, os.path.join(folder, "biaxial.summary.json")))

    def expected(self, h5, lo, hi):
        with h5py.File(h5, "r") as f:
            eq = f["observables/biaxial/eps_q/value"][:]
            st = f["observables/biaxial/stage/value"][:]
            s1 = f["observables/biaxial/sigma1/value"][:]
            s2 = f["observables/biaxial/sigma2/value"][:]
        sel = (st >= 1) & (eq >= lo) & (eq <= hi)
        self.assertGreater(sel.sum(), 10)
        return s1[sel].mean(), s2[sel].mean()

    def test_the_summary_window_gives_the_summary_residual(self):
        for p, h5, js in self.runs:
            with open(js) as f:
                res = json.load(f)["residual"]
            s1, s2, n = mohr_coulomb.residual_in_window(js, *res["eps_q_window"])
            self.assertAlmostEqual(s1 / res["sigma1"], 1.0, places=12)
            self.assertEqual(s2, p)
            self.assertGreater(n, 10)

    def test_fit_uses_the_given_window(self):
        lo, hi = 0.05, 0.1  # still softening: above the summaries' residual (0.14-0.2)
        prefix = os.path.join(self.tmp.name, "out", "mc")
        proc = run_tool("mohr_coulomb.py", *[js for _, _, js in self.runs],
                        "--residual-window", str(lo), str(hi), "-o", prefix)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        with open(prefix + ".json") as f:
            out = json.load(f)
        self.assertEqual(out["residual_window"], [lo, hi])
        circles = out["groups"][0]["residual"]["circles"]
        self.assertEqual(len(circles), 3)
        for c in circles:
            h5 = [h for p, h, _ in self.runs if p == c["pressure"]][0]
            s1, s2 = self.expected(h5, lo, hi)
            self.assertAlmostEqual(c["sigma1"] / s1, 1.0, places=12)
        default = run_tool("mohr_coulomb.py", *[js for _, _, js in self.runs],
                           "-o", prefix + "_default")
        self.assertEqual(default.returncode, 0, default.stderr)
        with open(prefix + "_default.json") as f:
            phi_default = json.load(f)["groups"][0]["residual"]["phi_deg"]
        self.assertGreater(out["groups"][0]["residual"]["phi_deg"], phi_default + 0.5)

    def test_a_window_past_the_end_leaves_the_run_out(self):
        prefix = os.path.join(self.tmp.name, "out", "late")
        proc = run_tool("mohr_coulomb.py", *[js for _, _, js in self.runs],
                        "--residual-window", "0.15", "0.5", "-o", prefix)
        self.assertIn("before the window's end", proc.stderr)
        with open(prefix + ".json") as f:
            self.assertEqual(json.load(f)["groups"][0]["residual"]["n"], 0)

    def test_bad_window_is_an_error(self):
        proc = run_tool("mohr_coulomb.py", self.runs[0][2], "--residual-window", "0.2", "0.1")
        self.assertEqual(proc.returncode, 2)
        self.assertIn("FROM < TO", proc.stderr)


class BiaxialThesisEnsembleTest(unittest.TestCase):
    """tools/biaxial_thesis.py ensemble on synthetic runs of two samples at 4, 8, 16 MN/m."""

    def test_per_sample_and_pooled_fits(self):
        with tempfile.TemporaryDirectory(prefix="talus_ens_") as tmp:
            for suffix in ("_v2.5", "_v2.5_s2"):
                for p in (4, 8, 16):
                    folder = os.path.join(tmp, "runs", "ch5_p%d%s" % (p, suffix))
                    os.makedirs(folder)
                    write_biaxial_run(folder, "biaxial", p=p * 1e6, bond=1e5, eq_end=0.35)
            # sample 3 lacks a pressure: left out
            folder = os.path.join(tmp, "runs", "ch5_p4_v2.5_s3")
            os.makedirs(folder)
            write_biaxial_run(folder, "biaxial", p=4e6, bond=1e5, eq_end=0.35)
            out = os.path.join(tmp, "ens")
            proc = subprocess.run([PYTHON, os.path.join(TOOLS, "biaxial_thesis.py"), "ensemble",
                                   "--out", out], cwd=tmp, capture_output=True, text=True,
                                  timeout=120)
            self.assertEqual(proc.returncode, 0, proc.stderr)
            with open(out + ".json") as f:
                res = json.load(f)
            m = res["materials"]["cemented"]
            self.assertEqual([e["seed"] for e in m["samples"]], [1, 2])
            self.assertEqual(m["pooled"]["peak"]["n"], 6)
            lo, hi = res["residual_window_fixed"]
            # The fixed-window residual of each run is the mean of its own rows in the window.
            for e in m["samples"]:
                for p, r in e["runs"].items():
                    h5 = os.path.join(tmp, "runs", r["case"], "biaxial.h5")
                    with h5py.File(h5, "r") as f:
                        eq = f["observables/biaxial/eps_q/value"][:]
                        s1 = f["observables/biaxial/sigma1/value"][:]
                        st = f["observables/biaxial/stage/value"][:]
                    sel = (st >= 1) & (eq >= lo) & (eq <= hi)
                    m1, m2 = s1[sel].mean(), float(p) * 1e6
                    phi = math.degrees(math.asin((m1 - m2) / (m1 + m2)))
                    self.assertAlmostEqual(r["fixed_residual_phi_deg"], phi, places=9)
            # identical samples: no spread, pooled = per-sample
            sp = m["spread"]["peak_phi_deg"]
            self.assertAlmostEqual(sp["sd"], 0.0, places=9)
            self.assertAlmostEqual(m["pooled"]["peak"]["phi_deg"], sp["mean"], places=9)
            self.assertTrue(os.path.getsize(out + ".png") > 1000)
            with open(out + ".md") as f:
                self.assertIn("residual (eps_q 0.15-0.25)", f.read())


class PlotBiaxialTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory(prefix="talus_biax_")
        self.addCleanup(self.tmp.cleanup)

    def assert_png(self, path):
        self.assertTrue(os.path.isfile(path), path)
        self.assertGreater(os.path.getsize(path), 1000)
        with open(path, "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")

    def test_one_run(self):
        h5 = write_biaxial_run(self.tmp.name, "biaxial_p1")
        out = os.path.join(self.tmp.name, "one.png")
        proc = run_tool("plot_biaxial.py", h5, "-o", out)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assert_png(out)

    def test_overlay_with_and_without_summary(self):
        runs = [write_biaxial_run(self.tmp.name, "biaxial_p%d" % p, p=p * 1e6)
                for p in (1, 4)]
        runs.append(write_biaxial_run(self.tmp.name, "nosummary", with_summary=False))
        out = os.path.join(self.tmp.name, "overlay.png")
        proc = run_tool("plot_biaxial.py", *runs, "-o", out, "--label", "pressure")
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assert_png(out)

    def test_peak_marks(self):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import plot_biaxial
        run = {"eps_q": np.linspace(0, 0.4, 50), "ratio": np.zeros(50),
               "summary": {"peak": {"phi_deg": 36.9, "eps_q": 0.002,
                                    "eps_q_window": [0.001, 0.003], "softening_eps_q": 0.004},
                           "max_phi": {"phi_deg": 38.1, "eps_q": 0.34}}}
        fig, ax = plt.subplots()
        self.assertEqual(plot_biaxial.mark_peak(ax, run, "k"), {"peak", "max"})
        spans = [p for p in ax.patches]
        self.assertEqual(len(spans), 1)
        xs = spans[0].get_xy()[:, 0]
        self.assertAlmostEqual(float(xs.min()), 0.001)
        self.assertAlmostEqual(float(xs.max()), 0.003)
        plt.close(fig)
        # The peak at small strain gets an inset over [0, 2.5 x (softening point)].
        self.assertEqual(plot_biaxial.peak_zoom([run]), (0.0, 0.01))
        run["summary"]["peak"]["eps_q"] = 0.2  # not in the first 10 %: no inset
        run["summary"]["peak"]["softening_eps_q"] = 0.25
        self.assertIsNone(plot_biaxial.peak_zoom([run]))
        # No peak: the status is shown, the plot is still written.
        h5 = write_biaxial_run(self.tmp.name, "nopeak")
        path = os.path.join(self.tmp.name, "nopeak.summary.json")
        with open(path) as f:
            s = json.load(f)
        s["peak"] = None
        s["peak_search"]["status"] = "no_softening"
        write_json(path, s)
        out = os.path.join(self.tmp.name, "nopeak.png")
        proc = run_tool("plot_biaxial.py", h5, "-o", out)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assert_png(out)

    def test_missing_file(self):
        missing = os.path.join(self.tmp.name, "no_such_run.h5")
        proc = run_tool("plot_biaxial.py", missing, "-o", os.path.join(self.tmp.name, "x.png"))
        self.assertEqual(proc.returncode, 2)
        self.assertIn("no_such_run.h5", proc.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.tmp.name, "x.png")))

    def test_file_without_biaxial_group(self):
        path = os.path.join(self.tmp.name, "settle.h5")
        with h5py.File(path, "w") as f:
            f["observables/kinetic_energy/value"] = np.zeros(3)
        proc = run_tool("plot_biaxial.py", path, "-o", os.path.join(self.tmp.name, "x.png"))
        self.assertEqual(proc.returncode, 2)
        self.assertIn("settle.h5", proc.stderr)
        self.assertIn("observables/biaxial", proc.stderr)


if __name__ == "__main__":
    unittest.main()
