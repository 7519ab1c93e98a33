#!/usr/bin/python3
"""Fits Mohr-Coulomb envelopes to the peak and residual states of biaxial runs.

    /usr/bin/python3 tools/mohr_coulomb.py SUMMARY.json [SUMMARY.json ...] [-o PREFIX]
    /usr/bin/python3 tools/mohr_coulomb.py --dir DIR [-o PREFIX]

Input: talus run summaries (<stem>.summary.json, see tools/plot_biaxial.py), given one by one
and/or found under DIR (recursively). Each needs parameters.pressure, friction,
rolling_friction, bond_strength and the states peak/residual with sigma1 (major) and sigma2
(minor principal stress, N/m). Runs whose summary says "completed": false are left out unless
--include-incomplete is given.

The peak state (--peak): "thesis" (default) is the summary's "peak", the thesis's peak
(docs/model.md, "Biaxial test": the maximum of the smoothed phi(eps_q) before the softening,
with sigma1 and sigma2 the means over its smoothing window). A run whose test did not soften
has "peak": null (its "peak_search" says why) and gives no peak circle. A summary written
before that rule (no "peak_search") has as "peak" the largest phi of a single row: its peak is
left out, with a warning. "max" uses the largest phi of a single row instead ("max_phi", or an
older summary's "peak"), for comparison with earlier fits.

Runs are grouped by (friction, rolling_friction, bond_strength). A group with at least two
distinct pressures is fitted, separately for the peak and the residual state: each run gives a
Mohr circle of centre s = (s1 + s2)/2 and radius t = (s1 - s2)/2; the envelope
tau = c + sigma tan(phi*) tangent to all circles is t = s sin(phi*) + c cos(phi*), so a least
squares line t = a s + b gives sin(phi*) = a, c = b / cos(phi*), and the theoretical adhesion
A* = c / tan(phi*) = b / a. Standard errors come from the covariance of (a, b) (residual
variance SSR / (n - 2)) propagated to first order; with exactly 2 points they are undefined
(null, with a warning). R^2 is reported. Ordinary least squares assumes the same scatter of t
at every pressure: if the scatter grows with p, the errors (above all of phi*) are optimistic.

Outputs:
The residual state (--residual-window FROM TO): by default the summary's "residual" (the
run's biaxial.residual_window, by default the last 30 % of the test); with the option, the
means of sigma1 and sigma2 over FROM <= eps_q <= TO of the shear-stage rows of each run file's
observables (every observables_every steps; a run that ended before TO is left out, with a
warning). A fixed strain window compares runs over the same deformation where the default one
follows each run's own end.

  PREFIX.json   {"peak_rule": "thesis" or "max", "residual_window": null or [FROM, TO],
                "groups": [...], "skipped": [...]}: per group
                its parameters, pressures, runs, and for "peak" and "residual": n, pressures, phi_deg, phi_err_deg, c, c_err,
                A_star, A_star_err (N/m), r2, slope, intercept (null when not fitted)
  PREFIX.csv    one row per group and state
  PREFIX_mu<friction>_mur<rolling_friction>_sa<bond_strength in MN/m>.png   per group: the
                Mohr circles (peak solid, residual dashed) and the two envelopes, in MN/m
and a short table on stdout. Default PREFIX: ./mohr_coulomb. Exit status 0, or 2 when no
summary could be read.
"""
import argparse
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import talus_h5  # noqa: E402

GROUP_KEYS = ("friction", "rolling_friction", "bond_strength")
STATES = ("peak", "residual")
MN = 1e-6  # N/m -> MN/m
FIT_FIELDS = ("n", "pressures", "phi_deg", "phi_err_deg", "c", "c_err", "A_star", "A_star_err",
              "r2", "slope", "intercept")


def warn(msg):
    print("mohr_coulomb: warning: " + msg, file=sys.stderr)


def number(d, key):
    if not isinstance(d, dict):
        return None
    v = d.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return None
    return float(v)


def rounded(x):
    """A float key that ignores round-off in the last digits."""
    return float("%.10g" % x)


# ---- reading ---------------------------------------------------------------------------
def find_summaries(folder):
    return talus_h5.find_summaries(folder)


def peak_source(s, rule, path):
    """The summary's dict used as the peak state under `rule` ("thesis" or "max"), or None."""
    thesis = isinstance(s.get("peak_search"), dict)  # written by the smoothed-peak rule
    if rule == "max":
        return s.get("max_phi") if thesis else s.get("peak")
    if not thesis:
        warn("%s: no \"peak_search\": its \"peak\" is the largest phi of a row (an older "
             "talus), not the thesis's peak; its peak is left out (rerun it, or --peak max)"
             % path)
        return None
    if s.get("peak") is None:
        warn("%s: no peak (%s)" % (path, s["peak_search"].get("status", "?")))
    return s.get("peak")


def residual_in_window(summary_file, lo, hi):
    """(sigma1, sigma2, rows) of the residual state over the eps_q window [lo, hi], from the
    observables of the summary's run file (<stem>.h5): the means of sigma1 and sigma2 over the
    shear-stage rows (stage 1) with lo <= eps_q <= hi, the same means the run's summary takes
    over its own window but on the rows written every observables_every steps. Raises
    ValueError when the run file has no such rows or the test ended before hi."""
    run_file = talus_h5.run_of_summary(summary_file)
    with talus_h5.open_file(run_file) as f:
        def ob(name):
            return np.asarray(f[talus_h5.observable_path(name, "biaxial")][:], float)
        stage, eq, s1, s2 = ob("stage"), ob("eps_q"), ob("sigma1"), ob("sigma2")
    shear = stage >= 1
    if not shear.any():
        raise ValueError("%s: no shear-stage rows" % run_file)
    if eq[shear].max() < hi:
        raise ValueError("%s: the test ended at eps_q = %.4g, before the window's end %.4g"
                         % (run_file, eq[shear].max(), hi))
    sel = shear & (eq >= lo) & (eq <= hi)
    if not sel.any():
        raise ValueError("%s: no rows with %.4g <= eps_q <= %.4g" % (run_file, lo, hi))
    return float(s1[sel].mean()), float(s2[sel].mean()), int(sel.sum())


def read_run(path, include_incomplete, peak_rule="thesis", residual_window=None):
    """One run: dict path, key (group), pressure, states {name: (sigma1, sigma2)}; or None.
    With residual_window (lo, hi), the residual state is the one over that eps_q window
    (residual_in_window) instead of the summary's."""
    try:
        s = talus_h5.read_summary(path)
    except (OSError, ValueError) as e:
        warn("ignoring %s: %s" % (path, e))
        return None
    if not isinstance(s, dict) or not isinstance(s.get("parameters"), dict):
        warn("ignoring %s: no \"parameters\"" % path)
        return None
    if s.get("completed") is False and not include_incomplete:
        warn("ignoring %s: the run did not complete" % path)
        return None
    p = s["parameters"]
    values = [number(p, k) for k in GROUP_KEYS + ("pressure",)]
    if None in values:
        missing = [k for k, v in zip(GROUP_KEYS + ("pressure",), values) if v is None]
        warn("ignoring %s: parameters without %s" % (path, ", ".join(missing)))
        return None
    states = {}
    for name in STATES:
        src = peak_source(s, peak_rule, path) if name == "peak" else s.get(name)
        if name == "residual" and residual_window is not None:
            try:
                s1, s2, _ = residual_in_window(path, *residual_window)
            except (OSError, KeyError, ValueError) as e:
                warn("%s: no residual state in eps_q %s: %s" % (path, list(residual_window), e))
                continue
            states[name] = (max(s1, s2), min(s1, s2))
            continue
        s1, s2 = number(src, "sigma1"), number(src, "sigma2")
        if s2 is None and s1 is not None:
            s2 = values[-1]  # the confining pressure
        if s1 is not None:
            states[name] = (max(s1, s2), min(s1, s2))
    return {"path": path, "key": tuple(rounded(v) for v in values[:3]),
            "pressure": values[-1], "states": states}


def group_runs(runs):
    groups = {}
    for r in runs:
        groups.setdefault(r["key"], []).append(r)
    return [groups[k] for k in sorted(groups)]


# ---- fitting ---------------------------------------------------------------------------
def fit_envelope(sigma1, sigma2):
    """Least-squares Mohr-Coulomb envelope through circles (sigma1 major, sigma2 minor).

    Returns a dict: n, phi_deg, phi_err_deg, c, c_err, A_star, A_star_err, r2, slope,
    intercept, slope_err, intercept_err (errors None with fewer than 3 points; phi, c None
    when sin(phi) is outside (-1, 1); A* None when tan(phi) <= 0).
    """
    s1, s2 = np.asarray(sigma1, float), np.asarray(sigma2, float)
    s, t = 0.5 * (s1 + s2), 0.5 * (s1 - s2)
    n = len(s)
    if n < 2 or np.ptp(s) == 0:
        raise ValueError("need at least 2 circles with distinct centres")
    X = np.column_stack([s, np.ones(n)])
    (a, b), *_ = np.linalg.lstsq(X, t, rcond=None)
    res = t - (a * s + b)
    ssr = float(res @ res)
    sst = float(((t - t.mean()) ** 2).sum())
    r2 = 1.0 - ssr / sst if sst > 0 else (1.0 if ssr == 0 else 0.0)
    cov = ssr / (n - 2) * np.linalg.inv(X.T @ X) if n > 2 else None
    out = {"n": n, "slope": float(a), "intercept": float(b), "r2": r2,
           "slope_err": math.sqrt(cov[0, 0]) if cov is not None else None,
           "intercept_err": math.sqrt(cov[1, 1]) if cov is not None else None,
           "phi_deg": None, "phi_err_deg": None, "c": None, "c_err": None,
           "A_star": None, "A_star_err": None}
    if not -1.0 < a < 1.0:
        return out
    cosphi = math.sqrt(1.0 - a * a)
    out["phi_deg"] = math.degrees(math.asin(a))
    out["c"] = b / cosphi
    if a > 0:
        out["A_star"] = b / a
    if cov is None:
        return out

    def propagate(grad):
        g = np.asarray(grad, float)
        return math.sqrt(max(float(g @ cov @ g), 0.0))

    out["phi_err_deg"] = math.degrees(propagate([1.0 / cosphi, 0.0]))
    out["c_err"] = propagate([a * b / cosphi ** 3, 1.0 / cosphi])
    if a > 0:
        out["A_star_err"] = propagate([-b / a ** 2, 1.0 / a])
    return out


def analyse_group(runs):
    """Group entry for the JSON (fits of the peak and residual states)."""
    friction, rolling, bond = runs[0]["key"]
    entry = {"parameters": {"friction": friction, "rolling_friction": rolling,
                            "bond_strength": bond},
             "pressures": sorted({rounded(r["pressure"]) for r in runs}),
             "runs": [r["path"] for r in runs]}
    name = group_name(runs[0]["key"])
    for state in STATES:
        used = [r for r in runs if state in r["states"]]
        pressures = sorted({rounded(r["pressure"]) for r in used})
        fit = dict.fromkeys(FIT_FIELDS)
        fit.update(n=len(used), pressures=pressures)
        if len(pressures) < 2:
            fit["note"] = "fewer than 2 pressures with a %s state" % state
            warn("%s %s: %s, not fitted" % (name, state, fit["note"]))
        else:
            try:
                f = fit_envelope([r["states"][state][0] for r in used],
                                 [r["states"][state][1] for r in used])
            except ValueError as e:
                fit["note"] = str(e)
                warn("%s %s: %s" % (name, state, e))
            else:
                fit.update({k: f[k] for k in FIT_FIELDS if k in f})
                if f["n"] == 2:
                    fit["note"] = "2 points: uncertainties undefined"
                    warn("%s %s: only 2 points, the uncertainties are undefined (null)"
                         % (name, state))
                if f["phi_deg"] is None:
                    fit["note"] = "slope sin(phi*) = %g outside (-1, 1)" % f["slope"]
                    warn("%s %s: %s" % (name, state, fit["note"]))
        fit["circles"] = [{"run": r["path"], "pressure": r["pressure"],
                           "sigma1": r["states"][state][0], "sigma2": r["states"][state][1]}
                          for r in used]
        entry[state] = fit
    return entry


# ---- output ----------------------------------------------------------------------------
def group_name(key):
    friction, rolling, bond = key
    return "mu%g_mur%g_sa%g" % (friction, rolling, bond * MN)


def fmt(v, spec, scale=1.0):
    return "—" if v is None else format(v * scale, spec)


def plus_minus(v, err, spec, scale=1.0):
    if v is None:
        return "n/a"
    return fmt(v, spec, scale) + ("" if err is None else " ± " + fmt(err, spec, scale))


def plot_group(entry, path):
    fig, ax = plt.subplots(figsize=(9, 6))
    circles = entry["peak"]["circles"] + entry["residual"]["circles"]
    pressures = sorted({c["pressure"] for c in circles})
    cmap = plt.get_cmap("viridis")
    colors = {p: cmap(0.85 * i / max(len(pressures) - 1, 1)) for i, p in enumerate(pressures)}
    theta = np.linspace(0.0, math.pi, 181)
    smax, smin = 0.0, 0.0
    for state, ls in (("peak", "-"), ("residual", "--")):
        for c in entry[state]["circles"]:
            centre, radius = 0.5 * (c["sigma1"] + c["sigma2"]) * MN, 0.5 * (
                c["sigma1"] - c["sigma2"]) * MN
            ax.plot(centre + radius * np.cos(theta), radius * np.sin(theta), ls,
                    color=colors[c["pressure"]], lw=1.1)
            smax = max(smax, c["sigma1"] * MN)
    for state, color, ls in (("peak", "tab:red", "-"), ("residual", "tab:blue", "--")):
        f = entry[state]
        if f["phi_deg"] is None:
            continue
        tanphi, c = math.tan(math.radians(f["phi_deg"])), f["c"] * MN
        lo = -f["A_star"] * MN if f["A_star"] is not None and f["A_star"] > 0 else 0.0
        lo = max(lo, -0.5 * smax)
        smin = min(smin, lo)
        xs = np.array([lo, 1.05 * smax])
        ax.plot(xs, c + tanphi * xs, ls, color=color, lw=2.0)
        ax.plot([0.0], [c], "o", color=color, ms=6, zorder=5)
        ax.annotate("c_%s = %.3g MN/m" % (state[0].upper(), c), (0.0, c),
                    textcoords="offset points", xytext=(-6, 6 if state == "peak" else -12),
                    ha="right", fontsize=8, color=color)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlim(smin - 0.02 * smax, 1.08 * smax if smax > 0 else 1.0)
    ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("normal stress σ (MN/m)")
    ax.set_ylabel("shear stress τ (MN/m)")
    ax.grid(alpha=0.3)
    handles = [Line2D([], [], color=colors[p], lw=1.5) for p in pressures]
    names = ["p = %g MN/m" % (p * MN) for p in pressures]
    handles += [Line2D([], [], color="0.3", ls="-"), Line2D([], [], color="0.3", ls="--"),
                Line2D([], [], color="tab:red", lw=2), Line2D([], [], color="tab:blue",
                                                              lw=2, ls="--")]
    names += ["peak circles", "residual circles", "peak envelope", "residual envelope"]
    ax.legend(handles, names, fontsize=8, loc="upper left")
    pa = entry["parameters"]
    peak, resid = entry["peak"], entry["residual"]
    line1 = "μ = %g, μr = %g, σa = %g MN/m" % (pa["friction"], pa["rolling_friction"],
                                              pa["bond_strength"] * MN)
    line2 = "φ*_P = %s°, c_P = %s MN/m;  φ*_R = %s°, c_R = %s MN/m" % (
        plus_minus(peak["phi_deg"], peak["phi_err_deg"], ".2f"),
        plus_minus(peak["c"], peak["c_err"], ".3g", MN),
        plus_minus(resid["phi_deg"], resid["phi_err_deg"], ".2f"),
        plus_minus(resid["c"], resid["c_err"], ".3g", MN))
    text = line1 + "\n" + line2
    if pa["bond_strength"] > 0:
        text += "\nA*_P/σa = %s,  A*_R/σa = %s" % (
            plus_minus(peak["A_star"], peak["A_star_err"], ".3g", 1.0 / pa["bond_strength"]),
            plus_minus(resid["A_star"], resid["A_star_err"], ".3g", 1.0 / pa["bond_strength"]))
    ax.set_title(text, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_csv(path, groups):
    columns = ["friction", "rolling_friction", "bond_strength", "state", "n", "pressures",
               "phi_deg", "phi_err_deg", "c", "c_err", "A_star", "A_star_err", "r2"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for g in groups:
            for state in STATES:
                fit = g[state]
                row = [g["parameters"][k] for k in GROUP_KEYS] + [state, fit["n"], ";".join(
                    "%g" % p for p in fit["pressures"])]
                row += ["" if fit[k] is None else repr(fit[k]) for k in columns[6:]]
                w.writerow(row)


def print_table(groups, skipped):
    head = "%-6s %-6s %-10s %-8s %2s  %-17s %-21s %-9s %s" % (
        "mu", "mu_r", "sa (MN/m)", "state", "n", "phi* (deg)", "c (MN/m)", "A*/sa", "R^2")
    print(head)
    print("-" * len(head))
    for g in groups:
        pa = g["parameters"]
        for state in STATES:
            f = g[state]
            ratio = (fmt(f["A_star"], ".3g", 1.0 / pa["bond_strength"])
                     if pa["bond_strength"] > 0 else "—")
            print("%-6g %-6g %-10g %-8s %2d  %-17s %-21s %-9s %s" % (
                pa["friction"], pa["rolling_friction"], pa["bond_strength"] * MN, state,
                f["n"], plus_minus(f["phi_deg"], f["phi_err_deg"], ".2f"),
                plus_minus(f["c"], f["c_err"], ".4f", MN), ratio, fmt(f["r2"], ".5f")))
    for s in skipped:
        pa = s["parameters"]
        print("skipped: mu = %g, mu_r = %g, sa = %g MN/m: %s" % (
            pa["friction"], pa["rolling_friction"], pa["bond_strength"] * MN, s["reason"]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("summaries", nargs="*", metavar="SUMMARY.json")
    ap.add_argument("--dir", help="read every *.summary.json under DIR (recursively)")
    ap.add_argument("-o", "--prefix", default="mohr_coulomb",
                    help="output prefix (default: ./mohr_coulomb)")
    ap.add_argument("--include-incomplete", action="store_true",
                    help="also use runs whose summary says completed: false")
    ap.add_argument("--peak", choices=("thesis", "max"), default="thesis",
                    help="peak state: the summary's thesis peak (default) or the largest phi "
                         "of a single row")
    ap.add_argument("--residual-window", nargs=2, type=float, metavar=("FROM", "TO"),
                    help="residual state over this eps_q window, from each run file's "
                         "observables, instead of the summary's window (default: the "
                         "summary's, biaxial.residual_window)")
    args = ap.parse_args()
    if args.residual_window and not 0 <= args.residual_window[0] < args.residual_window[1]:
        ap.error("--residual-window FROM TO needs 0 <= FROM < TO")
    paths = list(args.summaries)
    if args.dir:
        if not os.path.isdir(args.dir):
            print("mohr_coulomb: %s: no such folder" % args.dir, file=sys.stderr)
            return 2
        paths += find_summaries(args.dir)
    if not paths:
        print("mohr_coulomb: no summaries given (SUMMARY.json ... or --dir DIR)", file=sys.stderr)
        return 2
    for p in paths:
        if not os.path.isfile(p):
            print("mohr_coulomb: %s: no such file" % p, file=sys.stderr)
            return 2
    runs = [r for r in (read_run(p, args.include_incomplete, args.peak, args.residual_window)
                        for p in paths) if r]
    if not runs:
        print("mohr_coulomb: none of the %d summaries could be used" % len(paths),
              file=sys.stderr)
        return 2

    groups, skipped = [], []
    for members in group_runs(runs):
        pressures = sorted({rounded(r["pressure"]) for r in members})
        if len(pressures) < 2:
            friction, rolling, bond = members[0]["key"]
            skipped.append({"parameters": {"friction": friction, "rolling_friction": rolling,
                                           "bond_strength": bond},
                            "pressures": pressures, "runs": [r["path"] for r in members],
                            "reason": "fewer than 2 distinct pressures"})
            continue
        groups.append(analyse_group(members))

    folder = os.path.dirname(args.prefix)
    if folder:
        os.makedirs(folder, exist_ok=True)
    written = []
    for g in groups:
        png = "%s_%s.png" % (args.prefix, group_name(tuple(g["parameters"][k]
                                                            for k in GROUP_KEYS)))
        plot_group(g, png)
        g["plot"] = png
        written.append(png)
    with open(args.prefix + ".json", "w") as f:
        json.dump({"peak_rule": args.peak, "residual_window": args.residual_window,
                   "groups": groups, "skipped": skipped}, f, indent=2)
    write_csv(args.prefix + ".csv", groups)
    written = [args.prefix + ".json", args.prefix + ".csv"] + written

    print_table(groups, skipped)
    for w in written:
        print("wrote " + w)
    return 0


if __name__ == "__main__":
    sys.exit(main())
