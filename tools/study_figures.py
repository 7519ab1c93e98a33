#!/usr/bin/python3
"""The study-level results of the thesis's two parameter studies, from their collected runs.

    /usr/bin/python3 tools/study_figures.py biaxial --dir RUNS [-o PREFIX] [--bands]
    /usr/bin/python3 tools/study_figures.py shear --dir RUNS [-o PREFIX]
    /usr/bin/python3 tools/study_figures.py throughput --dir STUDIES [-o FILE.json]

biaxial (thesis chapter 3): reads every <stem>.summary.json under RUNS (a biaxial study's runs
folder, e.g. out/biaxial_study/runs), fits the Mohr-Coulomb envelope of each group
(mu_s, mu_r, sigma_a) over its pressures (tools/mohr_coulomb.py: peak phi*_P, residual phi*_R,
A* = c / tan phi*), takes the group's dilatancy angle psi as the mean of its runs' (the
summary's "dilatancy"), and writes
  PREFIX.csv         one row per group: mu_s, phi_s (deg), mu_r, sigma_a, pressures, phi_P,
                     phi_R (+- errors of the fits), delta_phi = phi_P - phi_R, psi (mean, min,
                     max over the pressures), A_star_P, A_star_R, c_P, c_R; with --bands the
                     orientation and thickness of the shear band (tools/shear_bands.py on each
                     run's <stem>.h5, means over the pressures; Fig. 3.5b);
  PREFIX.json        the same and the fits below;
  PREFIX.md          the fits next to the thesis's values;
  PREFIX_phi.png     Fig. 3.9: phi*_P and phi*_R against phi_s per mu_r (mean and extremes
                     over sigma_a) with eq. 3.10 fitted to phi*_R:
                     phi*_R = phi*_0 + (phi*_inf(mu_r) - phi*_0)(1 - exp(-alpha phi_s)),
                     phi*_0 and alpha shared by all mu_r, phi*_inf one per mu_r (least
                     squares over the groups; errors from the covariance);
  PREFIX_dilatancy.png  Fig. 3.10: (a) delta_phi* and psi against phi_s, the lines
                     psi = psi_0 + k phi_s and delta_phi* = d_0 + k' phi_s; (b) psi against
                     delta_phi* with its line (thesis: slope 1, psi ~ phi*_0 + delta_phi*);
  PREFIX_decomposition.png  Fig. 3.11: phi*_P = phi*_0 + phi*_mu + delta_phi* (eq. 3.14,
                     phi*_mu = phi*_R - phi*_0) against phi_s per mu_r, and the check
                     phi*_P ~ phi*_mu + psi;
  PREFIX_adhesion.png  Fig. 3.12: A* of the peak and residual envelopes against sigma_a (mean
                     and extremes over mu_s and mu_r), A* = beta sigma_a fitted through 0.

shear (thesis chapter 4): reads every <stem>.summary.json under RUNS (a shear study's runs)
with its run file <stem>.h5 and analysis <stem>.analysis.h5 (`talus analyse RUN.h5 --frames
all`, which the shear study's tasks run). The contact snapshots of the critical state are the
analysed frames whose shear strain gamma (observables/shear/gamma at the frame's step) lies in
the summary's critical_state.gamma_window. Per run: mu* and nu of the summary (means over the
window +- block standard errors), and over the critical frames the means +- standard errors
(frames taken as independent) of the partial mu* of the populations s-nr, ns-r, s-r, ns-nr,
k, nu' (skeleton), Z, the fabric anisotropy a (total, strong and weak networks) and xi0; the
strong and weak networks' P(theta) pooled over the frames; the force PDFs pooled over the critical
frames (the counts of the analysis's fixed bins added, the fits of
include/talus/analysis/pdf.hpp on the pooled density: alpha below 1, beta above). Writes
  PREFIX.csv         one row per run;
  PREFIX.json        the same, with the pooled PDFs;
  PREFIX.md          the table and the thesis's reference values;
  PREFIX_maps.png    isovalue maps over (mu_s, mu_r) of mu*, k, nu, nu', alpha, beta, xi0
                     (Figs. 4.7, 4.9, 4.10, 4.12, 4.18, 4.19, 4.23; linear interpolation
                     between the runs, which are marked);
  PREFIX_pdf_maps.png  Figs. 4.18-4.19 whole: alpha and beta of the f_n, f_t and M PDFs
                     (P ~ xi^alpha below the mean: the thesis's alpha is minus this one; at
                     mu_s = 0 the f_t PDF, at mu_r = 0 the M PDF hold the walls' contacts
                     only, the walls being rough);
  PREFIX_partial.png Fig. 4.8: mu* and its four partial coefficients against mu_s at the
                     mu_r closest to 0.3, and against mu_r at the mu_s closest to 0.4;
  PREFIX_pdf.png     the pooled PDFs of f_n (log-log below the mean, semi-log above) of the
                     runs at the corners of the (mu_s, mu_r) grid;
  PREFIX_networks.png  Fig. 4.20: the distributions P(theta) of the contact directions of the
                     strong (f_n >= <f_n>) and weak networks, pooled over the critical frames,
                     of the same runs (polar; the isotropic 1/pi in grey); their anisotropies
                     a_strong, a_weak (means over the frames) are in PREFIX.csv.
  The sign of mu* and of the partial coefficients is that of the shear (positive).

throughput: reads the task logs STUDIES/logs/*.log (jobs/lib/study.sh's "end: exit status 0
after N s: completed" lines, and the "the run FAILED" ones) and writes FILE.json (default
STUDIES/throughput.json): per study the completed runs, their total and median wall time, the
elapsed time from the first start to the last end, runs per hour and per core-hour, and the
failed runs with their total wall time.

Exit status: 0 done; 1 too few runs for a figure or a fit, or none usable (what is missing is
said), 2 bad input (no summary found, unreadable files, bad option).
"""
import argparse
import csv
import json
import math
import os
import re
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mohr_coulomb  # noqa: E402
import talus_h5  # noqa: E402

MN = 1e-6
# Thesis chapter 3 (section 3.3) and chapter 4 (docs/model.md, "Scenes of the thesis").
THESIS_BIAXIAL = {"phi0_deg": 7.0, "alpha_per_deg": 0.1, "k": 0.5, "psi0_deg": 7.0,
                  "psi_vs_delta_slope": 1.0, "beta": 1.4}
POPULATIONS = ("s-nr", "ns-r", "s-r", "ns-nr")


class InputError(Exception):
    pass


def warn(msg):
    print("study_figures: warning: " + msg, file=sys.stderr)


def finite(x):
    return x is not None and isinstance(x, (int, float)) and math.isfinite(x)


def mean_se(values):
    v = [x for x in values if finite(x)]
    if not v:
        return None, None
    m = statistics.fmean(v)
    se = statistics.stdev(v) / math.sqrt(len(v)) if len(v) > 1 else None
    return m, se


def linear_fit(x, y, through_origin=False):
    """Least squares y = a + b x (or y = b x): dict a, a_err, b, b_err, n, r2."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = len(x)
    if through_origin:
        if n < 1 or float(x @ x) == 0:
            return None
        b = float(x @ y / (x @ x))
        res = y - b * x
        dof = n - 1
        b_err = math.sqrt(float(res @ res) / dof / float(x @ x)) if dof > 0 else None
        return {"a": 0.0, "a_err": None, "b": b, "b_err": b_err, "n": n}
    if n < 2 or np.ptp(x) == 0:
        return None
    X = np.column_stack([np.ones(n), x])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    res = y - X @ coef
    ssr = float(res @ res)
    sst = float(((y - y.mean()) ** 2).sum())
    out = {"a": float(coef[0]), "b": float(coef[1]), "a_err": None, "b_err": None, "n": n,
           "r2": 1 - ssr / sst if sst > 0 else None}
    if n > 2:
        cov = ssr / (n - 2) * np.linalg.inv(X.T @ X)
        out["a_err"], out["b_err"] = math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1])
    return out


def pm(v, e, spec=".3g"):
    if v is None:
        return "—"
    return format(v, spec) + ("" if e is None else " ± " + format(e, spec))


# ---- chapter 3 -------------------------------------------------------------------------
def run_bands(summary_path):
    """tools/shear_bands.py on the run next to a summary: (orientation, thickness) or None."""
    import shear_bands

    try:
        b = shear_bands.measure(talus_h5.run_of_summary(summary_path))["band"]
    except shear_bands.InputError as e:
        warn("no shear band for %s: %s" % (summary_path, e))
        return None
    return b["orientation_deg"], b["thickness_d"]


def biaxial_groups(folder, bands=False):
    paths = mohr_coulomb.find_summaries(folder)
    if not paths:
        raise InputError("no *.summary.json under %s" % folder)
    runs, psi, band = [], {}, {}
    for path in paths:
        r = mohr_coulomb.read_run(path, include_incomplete=False)
        if r is None:
            continue
        runs.append(r)
        band[path] = run_bands(path) if bands else None
        d = talus_h5.read_summary(path).get("dilatancy")
        psi[path] = d.get("psi_deg") if isinstance(d, dict) else None
    if not runs:
        raise InputError("no usable biaxial summary under %s" % folder)
    groups = []
    for g in mohr_coulomb.group_runs(runs):
        e = mohr_coulomb.analyse_group(g)
        mu_s, mu_r, sigma_a = g[0]["key"]
        psis = [psi[r["path"]] for r in g if finite(psi[r["path"]])]
        row = {"mu_s": mu_s, "phi_s": math.degrees(math.atan(mu_s)), "mu_r": mu_r,
               "sigma_a": sigma_a, "pressures": e["pressures"], "runs": len(g),
               "psi": statistics.fmean(psis) if psis else None,
               "psi_min": min(psis) if psis else None, "psi_max": max(psis) if psis else None}
        bs = [band[r["path"]] for r in g if band[r["path"]] is not None]
        row["band_orientation"] = statistics.fmean(b[0] for b in bs) if bs else None
        row["band_thickness_d"] = statistics.fmean(b[1] for b in bs) if bs else None
        for state, tag in (("peak", "P"), ("residual", "R")):
            fit = e[state]
            row["phi_" + tag] = fit["phi_deg"]
            row["phi_%s_err" % tag] = fit["phi_err_deg"]
            row["A_star_" + tag] = fit["A_star"]
            row["c_" + tag] = fit["c"]
        row["delta_phi"] = (row["phi_P"] - row["phi_R"]
                            if finite(row["phi_P"]) and finite(row["phi_R"]) else None)
        groups.append(row)
    return groups


def fit_exponential(groups):
    """Eq. 3.10 on phi*_R: phi0 and alpha shared, phi_inf per mu_r."""
    from scipy.optimize import curve_fit

    use = [g for g in groups if finite(g["phi_R"])]
    mus_r = sorted({g["mu_r"] for g in use})
    if len(use) < len(mus_r) + 3:
        return None
    idx = np.array([mus_r.index(g["mu_r"]) for g in use])
    x = np.array([g["phi_s"] for g in use])
    y = np.array([g["phi_R"] for g in use])

    def model(xx, phi0, alpha, *inf):
        inf = np.asarray(inf)
        return phi0 + (inf[idx] - phi0) * (1 - np.exp(-alpha * xx))

    p0 = [float(y.min()), 0.1] + [float(y[idx == k].max()) for k in range(len(mus_r))]
    try:
        p, cov = curve_fit(model, x, y, p0=p0, maxfev=20000)
    except (RuntimeError, ValueError) as exc:
        warn("eq. 3.10 fit failed: %s" % exc)
        return None
    err = np.sqrt(np.maximum(np.diag(cov), 0)) if np.all(np.isfinite(cov)) else [None] * len(p)
    res = y - model(x, *p)
    return {"phi0_deg": float(p[0]), "phi0_err": float(err[0]), "alpha_per_deg": float(p[1]),
            "alpha_err": float(err[1]),
            "phi_inf_deg": {str(m): [float(p[2 + k]), float(err[2 + k])]
                            for k, m in enumerate(mus_r)},
            "rms_deg": float(math.sqrt(np.mean(res ** 2))), "n": len(use)}


def spread(groups, key, by="mu_r", x="phi_s"):
    """{by value: (xs, mean, min, max)} over the groups sharing (by, x)."""
    out = {}
    for b in sorted({g[by] for g in groups}):
        xs, mean, lo, hi = [], [], [], []
        for xv in sorted({g[x] for g in groups if g[by] == b}):
            v = [g[key] for g in groups if g[by] == b and g[x] == xv and finite(g[key])]
            if v:
                xs.append(xv)
                mean.append(statistics.fmean(v))
                lo.append(min(v))
                hi.append(max(v))
        out[b] = (np.array(xs), np.array(mean), np.array(lo), np.array(hi))
    return out


def errorbar_spread(ax, xs, mean, lo, hi, **kw):
    ax.errorbar(xs, mean, yerr=[mean - lo, hi - mean], capsize=3, **kw)


def biaxial(args):
    groups = biaxial_groups(args.dir, args.bands)
    fits = {"exponential_phi_R": fit_exponential(groups)}
    ok = [g for g in groups if finite(g["psi"]) and finite(g["delta_phi"])]
    fits["psi_vs_phi_s"] = linear_fit([g["phi_s"] for g in ok], [g["psi"] for g in ok])
    fits["delta_phi_vs_phi_s"] = linear_fit([g["phi_s"] for g in ok],
                                            [g["delta_phi"] for g in ok])
    fits["psi_vs_delta_phi"] = linear_fit([g["delta_phi"] for g in ok], [g["psi"] for g in ok])
    ad = [g for g in groups if finite(g["A_star_P"])]
    fits["A_star_P_vs_sigma_a"] = linear_fit([g["sigma_a"] for g in ad],
                                             [g["A_star_P"] for g in ad], through_origin=True)
    ad_r = [g for g in groups if finite(g["A_star_R"])]
    fits["A_star_R_vs_sigma_a"] = linear_fit([g["sigma_a"] for g in ad_r],
                                             [g["A_star_R"] for g in ad_r], through_origin=True)
    exp_fit = fits["exponential_phi_R"]
    phi0 = exp_fit["phi0_deg"] if exp_fit else None
    for g in groups:
        g["phi_mu"] = g["phi_R"] - phi0 if phi0 is not None and finite(g["phi_R"]) else None
        g["taylor_gap"] = (g["phi_P"] - g["phi_mu"] - g["psi"]
                           if finite(g["phi_mu"]) and finite(g["phi_P"]) and finite(g["psi"])
                           else None)
    gaps = [abs(g["taylor_gap"]) for g in groups if finite(g["taylor_gap"])]
    fits["taylor_gap_mean_abs_deg"] = statistics.fmean(gaps) if gaps else None

    prefix = args.output
    os.makedirs(os.path.dirname(os.path.abspath(prefix)), exist_ok=True)
    cols = ["mu_s", "phi_s", "mu_r", "sigma_a", "runs", "phi_P", "phi_P_err", "phi_R",
            "phi_R_err", "delta_phi", "psi", "psi_min", "psi_max", "phi_mu", "taylor_gap",
            "A_star_P", "A_star_R", "c_P", "c_R", "band_orientation", "band_thickness_d"]
    with open(prefix + ".csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols + ["pressures"])
        for g in groups:
            w.writerow([("" if g[c] is None else "%.6g" % g[c]) for c in cols]
                       + [" ".join("%g" % p for p in g["pressures"])])
    with open(prefix + ".json", "w") as f:
        json.dump({"groups": groups, "fits": fits, "thesis": THESIS_BIAXIAL}, f, indent=1)
    write_biaxial_md(prefix + ".md", groups, fits, args.dir)
    plot_biaxial(prefix, groups, fits)
    print("study_figures: %d groups of %d runs; wrote %s.{csv,json,md} and 4 figures"
          % (len(groups), sum(g["runs"] for g in groups), prefix))
    missing = [k for k, v in fits.items() if v is None]
    if missing:
        warn("not fitted (too few groups): " + ", ".join(missing))
        return 1
    return 0


def write_biaxial_md(path, groups, fits, folder):
    e = fits["exponential_phi_R"] or {}
    lines = ["# Biaxial study: study-level fits (thesis chapter 3)", "",
             "From %d groups (μ_s, μ_r, σ_a) of `%s`; Mohr–Coulomb envelopes of "
             "`tools/mohr_coulomb.py`, fits of `tools/study_figures.py biaxial`." %
             (len(groups), folder), "",
             "| quantity | measured | thesis |", "| --- | --- | --- |"]

    def row(name, v, err, thesis, spec=".3g"):
        lines.append("| %s | %s | %s |" % (name, pm(v, err, spec),
                                           "—" if thesis is None else "≈ %g" % thesis))

    row("φ*_0 (eq. 3.10, °)", e.get("phi0_deg"), e.get("phi0_err"), THESIS_BIAXIAL["phi0_deg"])
    row("α (eq. 3.10, 1/°)", e.get("alpha_per_deg"), e.get("alpha_err"),
        THESIS_BIAXIAL["alpha_per_deg"])
    for m, (v, err) in (e.get("phi_inf_deg") or {}).items():
        row("φ*_∞ at μ_r = %s (°)" % m, v, err, None)
    f = fits["psi_vs_phi_s"] or {}
    row("ψ_0 in ψ = ψ_0 + k φ_s (°)", f.get("a"), f.get("a_err"), THESIS_BIAXIAL["psi0_deg"])
    row("k in ψ = ψ_0 + k φ_s", f.get("b"), f.get("b_err"), THESIS_BIAXIAL["k"])
    f = fits["delta_phi_vs_phi_s"] or {}
    row("slope of Δφ* against φ_s", f.get("b"), f.get("b_err"), None)
    f = fits["psi_vs_delta_phi"] or {}
    row("slope of ψ against Δφ* (Fig. 3.10b)", f.get("b"), f.get("b_err"),
        THESIS_BIAXIAL["psi_vs_delta_slope"])
    row("intercept of ψ against Δφ* (°)", f.get("a"), f.get("a_err"), THESIS_BIAXIAL["phi0_deg"])
    f = fits["A_star_P_vs_sigma_a"] or {}
    row("β in A* = β σ_a (peak envelope)", f.get("b"), f.get("b_err"), THESIS_BIAXIAL["beta"])
    f = fits["A_star_R_vs_sigma_a"] or {}
    row("β of the residual envelope", f.get("b"), f.get("b_err"), None)
    row("mean |φ*_P − (φ*_μ + ψ)| (eq. 3.14, °)", fits["taylor_gap_mean_abs_deg"], None, 0)
    for key, name, thesis in (("band_orientation", "shear band orientation (Fig. 3.5b, °)", 60),
                              ("band_thickness_d", "shear band thickness (⟨d⟩)", 10)):
        m, se = mean_se([g[key] for g in groups])
        if m is not None:
            row(name + ", mean over the groups", m, se, thesis)
    lines += ["", "Errors: one standard error from the fits' covariance (the groups taken as "
              "independent points).", "", "| μ_s | μ_r | σ_a (MN/m) | p (MN/m) | φ*_P (°) | "
              "φ*_R (°) | Δφ* (°) | ψ (°) | A*_P (MN/m) |", "| --- | --- | --- | --- | --- | "
              "--- | --- | --- | --- |"]
    for g in groups:
        lines.append("| %g | %g | %g | %s | %s | %s | %s | %s | %s |" % (
            g["mu_s"], g["mu_r"], g["sigma_a"] * MN,
            " ".join("%g" % (p * MN) for p in g["pressures"]),
            pm(g["phi_P"], g["phi_P_err"]), pm(g["phi_R"], g["phi_R_err"]),
            pm(g["delta_phi"], None), pm(g["psi"], None),
            pm(g["A_star_P"] * MN if finite(g["A_star_P"]) else None, None)))
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


def plot_biaxial(prefix, groups, fits):
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    e = fits["exponential_phi_R"]
    xs_line = np.linspace(0, max(g["phi_s"] for g in groups) * 1.05, 100)

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for k, (mu_r, data) in enumerate(spread(groups, "phi_P").items()):
        errorbar_spread(ax, *data, fmt="o-", color=colors[k % 10], label="φ*_P, μ_r = %g" % mu_r)
    for k, (mu_r, data) in enumerate(spread(groups, "phi_R").items()):
        errorbar_spread(ax, *data, fmt="s--", mfc="none", color=colors[k % 10],
                        label="φ*_R, μ_r = %g" % mu_r)
        if e and str(mu_r) in e["phi_inf_deg"]:
            inf = e["phi_inf_deg"][str(mu_r)][0]
            ax.plot(xs_line, e["phi0_deg"] + (inf - e["phi0_deg"])
                    * (1 - np.exp(-e["alpha_per_deg"] * xs_line)), "k-", lw=0.8)
    ax.set_xlabel("φ_s = atan μ_s (°)")
    ax.set_ylabel("internal friction angle (°)")
    title = "Fig. 3.9: mean and extremes over σ_a"
    if e:
        title += "; eq. 3.10: φ*_0 = %.1f°, α = %.3f/°" % (e["phi0_deg"], e["alpha_per_deg"])
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(prefix + "_phi.png", dpi=120)
    plt.close(fig)

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4.2))
    for k, (mu_r, data) in enumerate(spread(groups, "psi").items()):
        errorbar_spread(a, *data, fmt="o-", color=colors[k % 10], label="ψ, μ_r = %g" % mu_r)
    for k, (mu_r, data) in enumerate(spread(groups, "delta_phi").items()):
        errorbar_spread(a, *data, fmt="s--", mfc="none", color=colors[k % 10],
                        label="Δφ*, μ_r = %g" % mu_r)
    for key, style in (("psi_vs_phi_s", "k-"), ("delta_phi_vs_phi_s", "k--")):
        f = fits[key]
        if f:
            a.plot(xs_line, f["a"] + f["b"] * xs_line, style, lw=0.8,
                   label="%.2f + %.2f φ_s" % (f["a"], f["b"]))
    a.set_xlabel("φ_s (°)")
    a.set_ylabel("angle (°)")
    a.set_title("Fig. 3.10a: dilatancy ψ and Δφ* = φ*_P − φ*_R", fontsize=9)
    a.legend(fontsize=7)
    for k, mu_r in enumerate(sorted({g["mu_r"] for g in groups})):
        pts = [(g["delta_phi"], g["psi"]) for g in groups
               if g["mu_r"] == mu_r and finite(g["delta_phi"]) and finite(g["psi"])]
        if pts:
            b.plot(*zip(*pts), "o", color=colors[k % 10], label="μ_r = %g" % mu_r)
    f = fits["psi_vs_delta_phi"]
    if f:
        dx = np.array(b.get_xlim())
        b.plot(dx, f["a"] + f["b"] * dx, "k-", lw=0.8,
               label="ψ = %.2f + %.2f Δφ*" % (f["a"], f["b"]))
    b.set_xlabel("Δφ* (°)")
    b.set_ylabel("ψ (°)")
    b.set_title("Fig. 3.10b (thesis: slope 1)", fontsize=9)
    b.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(prefix + "_dilatancy.png", dpi=120)
    plt.close(fig)

    mus_r = sorted({g["mu_r"] for g in groups})
    fig, axes = plt.subplots(1, len(mus_r), figsize=(4 * len(mus_r), 3.8), squeeze=False)
    for ax, mu_r in zip(axes[0], mus_r):
        mean = {key: spread([g for g in groups if g["mu_r"] == mu_r], key)[mu_r]
                for key in ("phi_mu", "delta_phi", "phi_P")}
        xs = mean["phi_mu"][0]
        if e and len(xs) and len(mean["delta_phi"][0]) == len(xs):
            phi0 = np.full(len(xs), e["phi0_deg"])
            ax.bar(xs, phi0, width=1.5, label="φ*_0")
            ax.bar(xs, mean["phi_mu"][1], bottom=phi0, width=1.5, label="φ*_μ")
            ax.bar(xs, mean["delta_phi"][1], bottom=phi0 + mean["phi_mu"][1], width=1.5,
                   label="Δφ*")
        ax.plot(mean["phi_P"][0], mean["phi_P"][1], "ko-", label="φ*_P")
        ax.set_title("Fig. 3.11: μ_r = %g" % mu_r, fontsize=9)
        ax.set_xlabel("φ_s (°)")
        ax.set_ylabel("angle (°)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(prefix + "_decomposition.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    for key, fit_key, style, name in (("A_star_P", "A_star_P_vs_sigma_a", "o", "peak"),
                                      ("A_star_R", "A_star_R_vs_sigma_a", "s", "residual")):
        xs, mean, lo, hi = spread([dict(g, one=0) for g in groups], key, by="one",
                                  x="sigma_a")[0]
        errorbar_spread(ax, xs * MN, mean * MN, lo * MN, hi * MN, fmt=style, label=name)
        f = fits[fit_key]
        if f and len(xs):
            sx = np.linspace(0, xs.max() * MN, 10)
            ax.plot(sx, f["b"] * sx, "--", lw=0.8, label="A* = %.2f σ_a (%s)" % (f["b"], name))
    ax.set_xlabel("σ_a (MN/m)")
    ax.set_ylabel("A* = c / tan φ* (MN/m)")
    ax.set_title("Fig. 3.12b: mean and extremes over μ_s, μ_r (thesis β ≈ 1.4)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(prefix + "_adhesion.png", dpi=120)
    plt.close(fig)


# ---- chapter 4 -------------------------------------------------------------------------
def pooled_pdf(frames_counts, totals, edges):
    """The PDF of the summed counts of frames sharing `edges`, with pdf.hpp's fits.

    Density P_k = count_k / (total width_k); alpha: slope of ln P vs ln of the geometric
    centre over the non-empty bins with e_k > 0 and e_k+1 <= 1; beta: minus the slope of ln P
    vs the arithmetic centre over the non-empty bins with e_k >= 1 (ordinary least squares,
    standard errors sqrt(RSS / (n - 2) / Sxx)).
    """
    e = np.asarray(edges, float)
    counts = np.sum(np.asarray(frames_counts, float), axis=0)
    total = float(np.sum(totals))
    density = counts / (total * np.diff(e)) if total > 0 else np.zeros(len(counts))
    out = {"edges": e.tolist(), "counts": counts.tolist(), "density": density.tolist(),
           "total": total}
    lo, hi = e[:-1], e[1:]
    for name, sel, x, sign in (
            ("alpha", (lo > 0) & (hi <= 1) & (counts > 0), np.log(np.sqrt(lo * hi)), 1.0),
            ("beta", (lo >= 1) & (counts > 0), 0.5 * (lo + hi), -1.0)):
        xs, ys = x[sel], np.log(density[sel])
        n = len(xs)
        slope = err = None
        if n >= 2:
            mx, my = xs.mean(), ys.mean()
            sxx = float(((xs - mx) ** 2).sum())
            slope = float(((xs - mx) * (ys - my)).sum() / sxx)
            if n >= 3:
                rss = float(((ys - my - slope * (xs - mx)) ** 2).sum())
                err = math.sqrt(rss / (n - 2) / sxx)
        out[name] = None if slope is None else sign * slope
        out[name + "_err"] = err
        out[name + "_points"] = n
    return out


def find_shear_runs(folder):
    paths = mohr_coulomb.find_summaries(folder)
    if not paths:
        raise InputError("no *.summary.json under %s" % folder)
    return paths


def shear_run(summary_path):
    """One completed run's record, or None (with a warning)."""
    s = talus_h5.read_summary(summary_path)
    if s.get("completed") is not True:
        warn("%s: not completed: left out" % summary_path)
        return None
    cs, p = s.get("critical_state"), s.get("parameters") or {}
    if not isinstance(cs, dict) or not cs.get("gamma_window"):
        warn("%s: no critical_state: left out" % summary_path)
        return None
    run_h5 = talus_h5.run_of_summary(summary_path)
    ana_h5 = talus_h5.analysis_path(run_h5)
    if not os.path.isfile(run_h5):
        warn("%s: no run file %s: left out" % (summary_path, run_h5))
        return None
    if not os.path.isfile(ana_h5):
        warn("%s: no %s (talus analyse %s --frames all): left out" % (summary_path, ana_h5, run_h5))
        return None
    g0, g1 = cs["gamma_window"]
    with talus_h5.open_file(run_h5) as r:
        steps = r[talus_h5.observable_path("gamma", "shear", "step")][()]
        gamma = r[talus_h5.observable_path("gamma", "shear")][()]
    rec = {"mu_s": p.get("friction"), "mu_r": p.get("rolling_friction"),
           "mu_star": cs.get("mu_star"), "mu_star_err": cs.get("mu_star_error"),
           "nu": cs.get("packing_fraction"), "nu_err": cs.get("packing_fraction_error"),
           "I": cs.get("inertial_number"), "path": summary_path}
    per = {k: [] for k in ("mu_frames", "k", "nu_skeleton", "z", "a", "xi0", "a_strong",
                           "a_weak") + tuple("mu_" + q for q in POPULATIONS)}
    pdf_counts, pdf_totals, edges = {}, {}, {}
    orient = {"strong": None, "weak": None}
    orient_n = {"strong": 0, "weak": 0}
    orient_edges = None
    with talus_h5.open_file(ana_h5) as a:
        frames = a[talus_h5.ANALYSIS_FRAMES]
        for name in sorted(frames):
            fr = frames[name]
            gam = float(np.interp(fr.attrs["step"], steps, gamma))
            if not g0 <= gam <= g1:
                continue
            per["mu_frames"].append(float(fr["stress"].attrs["mu_star"]))
            names = [x.decode() if isinstance(x, bytes) else str(x)
                     for x in fr["populations/names"][()]]
            mus = fr["populations/mu_star"][()]
            for q in POPULATIONS:
                per["mu_" + q].append(float(mus[names.index(q)]))
            per["k"].append(float(fr["populations"].attrs["k"]))
            per["nu_skeleton"].append(float(fr["skeleton"].attrs["nu_skeleton"]))
            per["z"].append(float(fr["skeleton"].attrs["z"]))
            per["a"].append(float(fr["fabric"].attrs["a"]))
            per["xi0"].append(float(fr["fabric"].attrs["xi0"]))
            fa = fr["fabric"]
            if "strong" not in fa or "orientation_edges" not in fa:
                raise InputError("%s: fabric has no strong/weak networks (an analysis of a "
                                 "talus before 2026-12-24): run talus analyse again" % ana_h5)
            orient_edges = fa["orientation_edges"][()]
            for w in talus_h5.ANALYSIS_NETWORKS:
                n_w = int(fa[w].attrs["count"])
                per["a_" + w].append(float(fa[w].attrs["a"]))
                if n_w > 0:  # back to counts: P_k n width_k
                    c = fa[w + "/orientation"][()] * n_w * np.diff(orient_edges)
                    orient[w] = c if orient[w] is None else orient[w] + c
                    orient_n[w] += n_w
            for q in talus_h5.ANALYSIS_PDFS:
                g = fr["pdf/" + q]
                if "edges" not in g:
                    raise InputError("%s: pdf/%s has no edges (an analysis of a talus before "
                                     "2026-12-24): run talus analyse again" % (ana_h5, q))
                pdf_counts.setdefault(q, []).append(g["counts"][()])
                pdf_totals.setdefault(q, []).append(int(g.attrs["total"]))
                edges[q] = g["edges"][()]
    n = len(per["mu_frames"])
    rec["frames"] = n
    if n == 0:
        warn("%s: no analysed frame in gamma [%g, %g]: left out" % (ana_h5, g0, g1))
        return None
    # the shear's sign: that of the frames' mean mu* (the summary's is positive)
    sign = 1.0 if statistics.fmean(per["mu_frames"]) >= 0 else -1.0
    for key, values in per.items():
        if key == "mu_frames" or key.startswith("mu_"):
            values = [sign * v for v in values]
        rec[key], rec[key + "_err"] = mean_se(values)
    rec["pdf"] = {q: pooled_pdf(pdf_counts[q], pdf_totals[q], edges[q]) for q in pdf_counts}
    rec["orientation"] = {"edges": orient_edges.tolist()}
    for w in ("strong", "weak"):
        rec["orientation"][w] = (None if orient[w] is None else
                                 (orient[w] / (orient_n[w] * np.diff(orient_edges))).tolist())
    for q, tag in (("fn", ""), ("ft", "_t"), ("moment", "_M")):
        for key in ("alpha", "alpha_err", "beta", "beta_err"):
            name = key.replace("alpha", "alpha" + tag).replace("beta", "beta" + tag)
            rec[name] = rec["pdf"][q][key] if q in rec["pdf"] else None
    return rec


SHEAR_COLUMNS = ["mu_s", "mu_r", "frames", "mu_star", "mu_star_err", "mu_frames",
                 "mu_frames_err", "mu_s-nr", "mu_ns-r", "mu_s-r", "mu_ns-nr", "k", "k_err",
                 "nu", "nu_err", "nu_skeleton", "nu_skeleton_err", "z", "a", "a_strong",
                 "a_weak", "xi0", "xi0_err",
                 "alpha", "alpha_err", "beta", "beta_err", "alpha_t", "beta_t", "alpha_M",
                 "beta_M", "I"]
MAPS = [("mu_star", "μ* (Fig. 4.7)"), ("k", "k (Fig. 4.9)"), ("nu", "ν (Fig. 4.10)"),
        ("nu_skeleton", "ν′ (Fig. 4.12)"), ("alpha", "α of P(f_n) below ⟨f_n⟩ (Fig. 4.18)"),
        ("beta", "β of P(f_n) above ⟨f_n⟩ (Fig. 4.19)"), ("xi0", "ξ0 (Fig. 4.23)")]
# Figs. 4.18 and 4.19 whole: the exponents of the three PDFs (P ~ xi^alpha below the mean,
# exp(-beta xi) above; the thesis writes xi^-alpha: its alpha is minus this one)
PDF_MAPS = [("alpha", "α_n"), ("alpha_t", "α_t"), ("alpha_M", "α_M"), ("beta", "β_n"),
            ("beta_t", "β_t"), ("beta_M", "β_M")]


def shear(args):
    recs = []
    for path in find_shear_runs(args.dir):
        try:
            r = shear_run(path)
        except (OSError, KeyError, ValueError) as e:
            raise InputError("%s: cannot read its run or analysis: %s" % (path, e))
        if r is not None:
            recs.append(r)
    if not recs:
        warn("no completed, analysed shear run under %s: nothing written" % args.dir)
        return 1
    recs.sort(key=lambda r: (r["mu_s"], r["mu_r"]))
    prefix = args.output
    os.makedirs(os.path.dirname(os.path.abspath(prefix)), exist_ok=True)
    with open(prefix + ".csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(SHEAR_COLUMNS)
        for r in recs:
            w.writerow(["" if not finite(r.get(c)) else "%.6g" % r[c] for c in SHEAR_COLUMNS])
    with open(prefix + ".json", "w") as f:
        json.dump({"runs": recs}, f, indent=1)
    write_shear_md(prefix + ".md", recs, args.dir)
    status = plot_shear(prefix, recs)
    print("study_figures: %d shear runs; wrote %s.{csv,json,md} and figures" % (len(recs), prefix))
    return status


def write_shear_md(path, recs, folder):
    lines = ["# Shear study: critical state over (μ_s, μ_r) (thesis chapter 4)", "",
             "From %d runs of `%s` (`tools/study_figures.py shear`). μ*, ν: the summaries' "
             "means over the critical window ± block errors; the others: means over the "
             "analysed snapshots of that window ± standard errors; α, β: fits of the f_n PDF "
             "pooled over those snapshots." % (len(recs), folder), "",
             "Thesis (docs/model.md): μ* ≤ 0.3 at μ_r = 0; μ*(μ_s = 0) ≈ 0.15; μ* saturates "
             "with μ_s at a level rising with μ_r. Its force PDFs (eq. 4.12, P ∝ ξ^−α_n below "
             "the mean: its α_n is minus the α here): medium S1 (μ_s 0.4, μ_r 0) α = +0.17, "
             "β = 1.64; S2 (μ_s 0.7, μ_r 0.5) α = −0.36, β = 0.78, in this table's "
             "convention.", "",
             "| μ_s | μ_r | frames | μ* | k | ν | ν′ | Z | α | β | ξ0 |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in recs:
        lines.append("| %g | %g | %d | %s | %s | %s | %s | %s | %s | %s | %s |" % (
            r["mu_s"], r["mu_r"], r["frames"], pm(r["mu_star"], r["mu_star_err"]),
            pm(r["k"], r["k_err"]), pm(r["nu"], r["nu_err"], ".4g"),
            pm(r["nu_skeleton"], r["nu_skeleton_err"], ".4g"), pm(r["z"], r["z_err"]),
            pm(r["alpha"], r["alpha_err"]), pm(r["beta"], r["beta_err"]),
            pm(r["xi0"], r["xi0_err"])))
    at0 = [r for r in recs if r["mu_r"] == 0 and finite(r["mu_star"])]
    s0 = [r for r in recs if r["mu_s"] == 0 and finite(r["mu_star"])]
    lines.append("")
    if at0:
        lines.append("- μ_r = 0: largest μ* %.3f (thesis: ≤ 0.3)."
                     % max(r["mu_star"] for r in at0))
    if s0:
        lines.append("- μ_s = 0: μ* %s over μ_r %s (thesis: ≈ 0.15)." % (
            ", ".join("%.3f" % r["mu_star"] for r in s0),
            ", ".join("%g" % r["mu_r"] for r in s0)))
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


def plot_shear(prefix, recs):
    status = 0
    x = np.array([r["mu_s"] for r in recs], float)
    y = np.array([r["mu_r"] for r in recs], float)
    status = max(status, draw_maps(prefix + "_maps.png", x, y, recs, MAPS, (2, 4)))
    status = max(status, draw_maps(prefix + "_pdf_maps.png", x, y, recs, PDF_MAPS, (2, 3),
                                   "Figs. 4.18-4.19: P ~ ξ^α below the mean, e^(-βξ) above "
                                   "(the thesis's α is −α)"))
    plot_partial_pdf_networks(prefix, recs)
    return status


def draw_maps(path, x, y, recs, maps, shape, suptitle=None):
    """Isovalue maps over (mu_s, mu_r) of `maps` [(key, title)]; 1 if too few runs."""
    status = 0
    fig, axes = plt.subplots(*shape, figsize=(4 * shape[1], 3.75 * shape[0]))
    axes = axes.ravel()
    for ax, (key, title) in zip(axes, maps):
        z = np.array([r[key] if finite(r.get(key)) else np.nan for r in recs], float)
        ok = np.isfinite(z)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("μ_s")
        ax.set_ylabel("μ_r")
        if ok.sum() >= 3 and np.ptp(x[ok]) > 0 and np.ptp(y[ok]) > 0:
            if np.ptp(z[ok]) > 1e-9 * np.abs(z[ok]).max():
                cs = ax.tricontourf(x[ok], y[ok], z[ok], levels=10, cmap="viridis")
                ax.tricontour(x[ok], y[ok], z[ok], levels=10, colors="k", linewidths=0.4)
                fig.colorbar(cs, ax=ax)
            else:
                ax.set_title(title + ": %.4g everywhere" % z[ok][0], fontsize=9)
            for xi, yi, zi in zip(x[ok], y[ok], z[ok]):
                ax.annotate("%.3g" % zi, (xi, yi), fontsize=6, xytext=(2, 2),
                            textcoords="offset points")
        else:
            ax.text(0.5, 0.5, "fewer than 3 runs\nspanning μ_s and μ_r", ha="center",
                    transform=ax.transAxes)
            status = 1
        ax.plot(x, y, "k.", ms=3)
    for ax in axes[len(maps):]:
        ax.axis("off")
    if suptitle:
        fig.suptitle(suptitle, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return status


def plot_partial_pdf_networks(prefix, recs):
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    mus_r = sorted({r["mu_r"] for r in recs})
    mus_s = sorted({r["mu_s"] for r in recs})
    at_r = min(mus_r, key=lambda m: abs(m - 0.3))
    at_s = min(mus_s, key=lambda m: abs(m - 0.4))
    for ax, sel, xkey, title in ((a, [r for r in recs if r["mu_r"] == at_r], "mu_s",
                                  "Fig. 4.8a: μ_r = %g" % at_r),
                                 (b, [r for r in recs if r["mu_s"] == at_s], "mu_r",
                                  "Fig. 4.8b: μ_s = %g" % at_s)):
        xs = [r[xkey] for r in sel]
        ax.errorbar(xs, [r["mu_frames"] for r in sel], yerr=[r["mu_frames_err"] or 0
                                                             for r in sel],
                    fmt="ko-", label="μ* (snapshots)")
        for q in POPULATIONS:
            ax.errorbar(xs, [r["mu_" + q] for r in sel],
                        yerr=[r["mu_%s_err" % q] or 0 for r in sel], fmt="o--", ms=4,
                        label="μ*_" + q)
        ax.set_xlabel({"mu_s": "μ_s", "mu_r": "μ_r"}[xkey])
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(prefix + "_partial.png", dpi=120)
    plt.close(fig)

    corners = {(min(mus_s), min(mus_r)), (min(mus_s), max(mus_r)), (max(mus_s), min(mus_r)),
               (max(mus_s), max(mus_r))}
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for r in recs:
        if (r["mu_s"], r["mu_r"]) not in corners or "fn" not in r["pdf"]:
            continue
        p = r["pdf"]["fn"]
        e = np.array(p["edges"])
        d = np.array(p["density"])
        lo, hi = e[:-1], e[1:]
        label = "μ_s %g, μ_r %g (α %.2f, β %.2f)" % (r["mu_s"], r["mu_r"], r["alpha"] or
                                                   np.nan, r["beta"] or np.nan)
        m = (hi <= 1) & (d > 0)
        a.loglog(np.sqrt(lo[m] * hi[m]), d[m], "o-", ms=3, label=label)
        m = (lo >= 1) & (d > 0)
        b.semilogy(0.5 * (lo[m] + hi[m]), d[m], "o-", ms=3, label=label)
    a.set_xlabel("f_n / ⟨f_n⟩ (< 1)")
    b.set_xlabel("f_n / ⟨f_n⟩ (> 1)")
    for ax in (a, b):
        ax.set_ylabel("P (pooled over the critical snapshots)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(prefix + "_pdf.png", dpi=120)
    plt.close(fig)

    # Fig. 4.20: P(theta) of the strong and weak networks, the corner runs
    sel = [r for r in recs if (r["mu_s"], r["mu_r"]) in corners]
    fig, axes = plt.subplots(1, len(sel), figsize=(3.6 * len(sel), 3.8), squeeze=False,
                             subplot_kw={"projection": "polar"})
    for ax, r in zip(axes[0], sel):
        e = np.array(r["orientation"]["edges"])
        th = 0.5 * (e[:-1] + e[1:])
        th = np.concatenate([th, th + math.pi, th[:1]])
        for w, color in (("strong", "k"), ("weak", "r")):
            p = r["orientation"][w]
            if p is not None:
                p = np.concatenate([p, p, p[:1]])
                ax.plot(th, p, color=color, label="%s (a %.2f)" % (w, r["a_" + w] or np.nan))
        ax.plot(np.linspace(0, 2 * math.pi, 100), np.full(100, 1 / math.pi), color="0.6",
                lw=0.8)
        ax.set_title("μ_s %g, μ_r %g" % (r["mu_s"], r["mu_r"]), fontsize=9)
        ax.set_yticklabels([])
        ax.legend(fontsize=6, loc="lower left", bbox_to_anchor=(-0.1, -0.15))
    fig.suptitle("Fig. 4.20: P(θ) of the strong (ξ ≥ 1) and weak networks; grey: isotropic",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(prefix + "_networks.png", dpi=120)
    plt.close(fig)


# ---- throughput ------------------------------------------------------------------------
END = re.compile(r"^(\S+) \[task (\d+)\] end: exit status 0 after (\d+) s: completed")
FAILED = re.compile(r"^(\S+) \[task (\d+)\] end: exit status \d+ after (\d+) s: the run FAILED")
START = re.compile(r"^(\S+) \[task (\d+)\] start: ")


def stamp(text):
    from datetime import datetime
    return datetime.strptime(text, "%Y-%m-%dT%H:%M:%S%z").timestamp()


def throughput(args):
    logs = os.path.join(args.dir, "logs")
    if not os.path.isdir(logs):
        raise InputError("no logs folder %s" % logs)
    out = {"studies": {}}
    for name in sorted(os.listdir(logs)):
        if not name.endswith(".log") or name.startswith("prepare"):
            continue
        ends, starts, failed = [], [], []
        with open(os.path.join(logs, name), errors="replace") as f:
            for line in f:
                m = END.match(line)
                if m:
                    ends.append((stamp(m.group(1)), int(m.group(2)), int(m.group(3))))
                m = FAILED.match(line)
                if m:
                    failed.append(int(m.group(3)))
                m = START.match(line)
                if m:
                    starts.append(stamp(m.group(1)))
        if not ends:
            continue
        walls = [e[2] for e in ends]
        span = max(e[0] for e in ends) - min(starts)
        out["studies"][name[:-4]] = {
            "runs": len(ends), "run_seconds_total": sum(walls),
            "run_seconds_median": statistics.median(walls), "run_seconds_max": max(walls),
            "elapsed_seconds": span, "runs_per_hour": len(ends) * 3600 / span if span > 0 else None,
            "runs_per_core_hour": len(ends) * 3600 / sum(walls) if sum(walls) else None,
            "failed_runs": len(failed), "failed_seconds_total": sum(failed)}
    if not out["studies"]:
        raise InputError("no completed task in %s/*.log" % logs)
    path = args.output or os.path.join(args.dir, "throughput.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
    for k, v in out["studies"].items():
        print("%s: %d runs, median %.0f s, %.1f runs per core-hour" % (
            k, v["runs"], v["run_seconds_median"], v["runs_per_core_hour"] or 0))
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="what", required=True)
    for name, default in (("biaxial", "biaxial_study"), ("shear", "shear_study"),
                          ("throughput", None)):
        p = sub.add_parser(name)
        p.add_argument("--dir", required=True)
        p.add_argument("-o", "--output", default=default)
        if name == "biaxial":
            p.add_argument("--bands", action="store_true",
                           help="also the shear bands of each run (tools/shear_bands.py)")
    args = ap.parse_args(argv)
    try:
        return {"biaxial": biaxial, "shear": shear, "throughput": throughput}[args.what](args)
    except InputError as e:
        print("study_figures: error: %s" % e, file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
