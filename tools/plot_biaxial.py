#!/usr/bin/python3
"""Plots biaxial compression runs into one PNG with two panels side by side:
(a) the stress ratio (s1 - s2)/(s1 + s2) = sin(phi) against eps_q, with a degree scale on the
right; (b) the volumetric strain eps_p against eps_q (dilation, eps_p < 0, is downward).

    /usr/bin/python3 tools/plot_biaxial.py RUN.h5 [RUN2.h5 ...] -o out.png [--label KEY]

Input: talus output files with the group observables/biaxial/<name> (datasets step, time,
value) for stage, sigma1, sigma2, eps_q, eps_p (phi_deg is used when sigma1/sigma2 are
missing). Only the shear-stage rows (stage == 1) are drawn. When <dir>/<stem>.summary.json
sits next to <dir>/<stem>.h5, its peak (a marker at the smoothed maximum before the softening,
docs/model.md, with a band over its eps_q smoothing window, and an inset magnifying the start
of the test when the peak lies in its first 10 %), the largest phi of a single row (a cross),
"no peak (<status>)" when the test did not soften, the residual (dashed segment over its
eps_q window) and the dilatancy angle (slope -sin(psi) = d eps_p / d eps_q over its window)
are drawn.

Runs overlay with a legend. The label of a run is built from its summary parameters: by
default the pressure p and the bond strength sigma_a plus any parameter that differs between
the runs; --label KEY[,KEY...] picks the parameters (names as in the summary's "parameters"),
--label stem uses the file stem, which is also the fallback for a run without a summary.

Output: the PNG (default: the first run's name with .biaxial.png). Exit status 0 on success,
2 on bad input (missing file, not HDF5, no observables/biaxial, missing observables).
"""
import argparse
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import talus_h5  # noqa: E402
import talus_plot  # noqa: E402
from talus_plot import number, parameters  # noqa: E402

GROUP = talus_h5.protocol_path("biaxial")

# Summary parameter -> (symbol, scale, unit) for labels and titles.
PARAMETERS = {
    "pressure": ("p", 1e-6, "MN/m"),
    "bond_strength": ("σa", 1e-6, "MN/m"),
    "friction": ("μ", 1.0, ""),
    "rolling_friction": ("μr", 1.0, ""),
    "v_max": ("v_max", 1.0, "m/s"),
    "ramp_time": ("t_ramp", 1.0, "s"),
    "n_disks": ("N", 1.0, ""),
    "mean_diameter": ("⟨d⟩", 1.0, "m"),
}
DEFAULT_LABEL_KEYS = ("pressure", "bond_strength")


class InputError(Exception):
    """Bad input: printed as 'plot_biaxial: <message>', exit status 2."""


def aligned(group, name, steps, path):
    """observables/biaxial/<name>/value at the rows whose step is in `steps`."""
    if name not in group or "value" not in group[name]:
        raise InputError("%s: no %s/%s" % (path, GROUP, name))
    try:
        return talus_plot.at_steps(group, name, steps)
    except ValueError as e:
        raise InputError("%s: %s/%s: %s" % (path, GROUP, name, e))


def load_run(path):
    """Shear-stage series of one run: dict path, stem, eps_q, eps_p, ratio, summary."""
    if not os.path.exists(path):
        raise InputError("%s: no such file" % path)
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise InputError("%s: cannot open as HDF5: %s" % (path, e))
    with f:
        if GROUP not in f or not isinstance(f[GROUP], h5py.Group):
            raise InputError("%s: no %s group (not a biaxial run?)" % (path, GROUP))
        g = f[GROUP]
        if "stage" not in g or "step" not in g["stage"]:
            raise InputError("%s: no %s/stage" % (path, GROUP))
        steps = g["stage/step"][...]
        stage = aligned(g, "stage", steps, path)
        eps_q = aligned(g, "eps_q", steps, path)
        eps_p = aligned(g, "eps_p", steps, path)
        if "sigma1" in g and "sigma2" in g:
            s1, s2 = aligned(g, "sigma1", steps, path), aligned(g, "sigma2", steps, path)
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = (s1 - s2) / (s1 + s2)
        elif "phi_deg" in g:
            ratio = np.sin(np.radians(aligned(g, "phi_deg", steps, path)))
        else:
            raise InputError("%s: no %s/sigma1 and sigma2 (nor phi_deg)" % (path, GROUP))
    shear = stage == 1
    if not np.any(shear):
        print("plot_biaxial: warning: %s has no shear-stage rows (stage == 1)" % path,
              file=sys.stderr)
    return {"path": path, "stem": os.path.splitext(os.path.basename(path))[0],
            "eps_q": eps_q[shear], "eps_p": eps_p[shear], "ratio": ratio[shear],
            "summary": talus_plot.read_run_summary(path, "plot_biaxial")}


def title(runs, keys):
    names = [os.path.basename(r["path"]) for r in runs]
    head = ", ".join(names) if len(names) <= 3 else "%s … (%d runs)" % (names[0], len(names))
    params = [p for p in map(parameters, runs) if p is not None]
    if not params:
        return "biaxial test: " + head
    shown = [k for k in PARAMETERS if k in ("friction", "rolling_friction", "pressure",
                                            "bond_strength", "n_disks")]
    common = []
    for k in shown:
        values = {json.dumps(p.get(k)) for p in params}
        if len(values) == 1 and k in params[0] and (len(runs) == 1 or k not in (keys or [])):
            common.append(talus_plot.format_parameter(PARAMETERS, k, params[0][k]))
    return "biaxial test: " + head + ("\n" + ", ".join(common) if common else "")


def window(d):
    w = d.get("eps_q_window") if isinstance(d, dict) else None
    if isinstance(w, (list, tuple)) and len(w) == 2 and all(
            isinstance(x, (int, float)) for x in w):
        return float(w[0]), float(w[1])
    return None


def state_ratio(d):
    """sin(phi) of a summary state (peak or residual), or None."""
    phi = number(d, "phi_deg")
    if phi is not None:
        return math.sin(math.radians(phi))
    s1, s2 = number(d, "sigma1"), number(d, "sigma2")
    if s1 is not None and s2 is not None and s1 + s2 != 0:
        return (s1 - s2) / (s1 + s2)
    return None


def mark_peak(ax, run, color, annotate=True):
    """The summary's peak: a marker at the smoothed maximum and a band over its smoothing
    window; the largest phi of a single row as a cross. Returns the marks drawn."""
    s = run["summary"] or {}
    drawn = set()
    peak = s.get("peak")
    r, x, w = state_ratio(peak), number(peak, "eps_q"), window(peak)
    if r is not None and x is not None:
        if w is not None:
            ax.axvspan(w[0], w[1], color=color, alpha=0.18, lw=0, zorder=1)
        ax.plot([x], [r], "o", ms=7, mfc=color, mec="k", zorder=5)
        if annotate:
            ax.annotate("%.1f°" % math.degrees(math.asin(max(-1.0, min(1.0, r)))), (x, r),
                        textcoords="offset points", xytext=(4, 6), fontsize=8, color=color)
        drawn.add("peak")
    top = s.get("max_phi")
    r, x = state_ratio(top), number(top, "eps_q")
    if r is not None and x is not None:
        ax.plot([x], [r], "x", ms=7, mew=1.5, color=color, zorder=5)
        drawn.add("max")
    return drawn


def peak_zoom(runs):
    """eps_q range of an inset around the peaks when they sit in the first 10 % of the axis
    (the thesis's peak is at small strain), else None."""
    ends, right = [], 0.0
    for run in runs:
        if len(run["eps_q"]):
            right = max(right, float(np.nanmax(run["eps_q"])))
        peak = (run["summary"] or {}).get("peak")
        x, w = number(peak, "eps_q"), window(peak)
        soft = number(peak, "softening_eps_q")
        if x is not None:
            ends.append(max(x, w[1] if w else x, soft if soft is not None else x))
    if not ends or right <= 0 or max(ends) > 0.1 * right:
        return None
    return 0.0, min(right, 2.5 * max(ends))


def plot_stress(ax, runs, colors, labels):
    marks = {"peak": False, "residual": False, "max": False, "none": False}
    for run, color, label in zip(runs, colors, labels):
        ax.plot(run["eps_q"], run["ratio"], "-", color=color, lw=1.2, label=label)
        s = run["summary"] or {}
        drawn = mark_peak(ax, run, color)
        marks["peak"] |= "peak" in drawn
        marks["max"] |= "max" in drawn
        search = s.get("peak_search")
        if s.get("peak") is None and isinstance(search, dict) and search.get("status"):
            ax.annotate("no peak (%s)" % str(search["status"]).replace("_", " "),
                        (0.02, 0.96 - 0.05 * len(labels[:labels.index(label)])),
                        xycoords="axes fraction", fontsize=8, color=color, va="top")
            marks["none"] = True
        res = s.get("residual")
        r, w = state_ratio(res), window(res)
        if r is not None and w is not None:
            ax.plot(w, [r, r], "--", color="k", lw=1.6, zorder=4)
            ax.plot(w, [r, r], "|", color="k", ms=10, mew=1.6, zorder=4)
            ax.annotate("%.1f°" % math.degrees(math.asin(max(-1.0, min(1.0, r)))), (w[1], r),
                        textcoords="offset points", xytext=(4, -3), fontsize=8, color=color)
            marks["residual"] = True
    handles, names = ax.get_legend_handles_labels()
    if marks["peak"]:
        handles.append(Line2D([], [], ls="", marker="o", mfc="w", mec="k", ms=7))
        names.append("peak: smoothed maximum before softening (band: its ε_q window)")
    if marks["max"]:
        handles.append(Line2D([], [], ls="", marker="x", color="k", ms=7, mew=1.5))
        names.append("largest φ of a single row")
    if marks["residual"]:
        handles.append(Line2D([], [], ls="--", color="k", lw=1.6, marker="|", ms=10, mew=1.6))
        names.append("residual: mean over its ε_q window")
    zoom = peak_zoom(runs)
    if handles:  # the inset, when there is one, takes the lower right corner
        ax.legend(handles, names, fontsize=7 if zoom else 8,
                  loc="lower left" if zoom else "lower right")
    ax.set_xlabel("ε_q = ε1 − ε2")
    ax.set_ylabel("(σ1 − σ2)/(σ1 + σ2) = sin φ")
    ax.set_title("(a) stress ratio")
    ax.grid(alpha=0.3)
    ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
    deg = ax.secondary_yaxis(
        "right", functions=(lambda s: np.degrees(np.arcsin(np.clip(s, -1.0, 1.0))),
                            lambda d: np.sin(np.radians(np.clip(d, -90.0, 90.0)))))
    deg.set_ylabel("mobilised friction angle φ (°)")
    if zoom is not None:  # the peak at small strain, magnified
        inset = ax.inset_axes([0.66, 0.07, 0.3, 0.3])
        for run, color in zip(runs, colors):
            x = run["eps_q"]
            keep = (x >= zoom[0]) & (x <= zoom[1])
            inset.plot(x[keep], run["ratio"][keep], "-", color=color, lw=1.0)
            mark_peak(inset, run, color, annotate=False)
        inset.set_xlim(*zoom)
        inset.tick_params(labelsize=7)
        inset.grid(alpha=0.3)
        inset.set_title("start of the test", fontsize=7)


def plot_volume(ax, runs, colors, labels):
    marked = False
    for run, color, label in zip(runs, colors, labels):
        ax.plot(run["eps_q"], run["eps_p"], "-", color=color, lw=1.2, label=label)
        s = run["summary"] or {}
        dil = s.get("dilatancy")
        psi, w = number(dil, "psi_deg"), window(dil)
        if psi is None or w is None or not len(run["eps_q"]):
            continue
        slope = -math.sin(math.radians(psi))
        x, y = run["eps_q"], run["eps_p"]
        inside = (x >= w[0]) & (x <= w[1]) & np.isfinite(y)
        if np.any(inside):  # through the mean point of the curve in the window
            x0, y0 = float(np.mean(x[inside])), float(np.mean(y[inside]))
        else:
            order = np.argsort(x)
            x0 = w[0]
            y0 = float(np.interp(x0, x[order], y[order]))
        xs = np.array(w)
        ax.plot(xs, y0 + slope * (xs - x0), ":", color="k", lw=2.0, zorder=4)
        ax.annotate("ψ = %.1f°" % psi, (xs[1], y0 + slope * (xs[1] - x0)),
                    textcoords="offset points", xytext=(5, 0), fontsize=8, color=color)
        marked = True
    handles, names = ax.get_legend_handles_labels()
    if marked:
        handles.append(Line2D([], [], ls=":", color="k", lw=2.0))
        names.append("dilatancy: slope −sin ψ over its window")
    if handles:
        ax.legend(handles, names, fontsize=8, loc="lower left")
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel("ε_q = ε1 − ε2")
    ax.set_ylabel("ε_p = ε1 + ε2   (dilation < 0, downward)")
    ax.set_title("(b) volumetric strain")
    ax.grid(alpha=0.3)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", metavar="RUN.h5")
    ap.add_argument("-o", "--output", help="PNG to write (default: RUN.biaxial.png)")
    ap.add_argument("--label", metavar="KEY",
                    help="legend label: summary parameter name(s), comma-separated, or 'stem'")
    args = ap.parse_args()
    try:
        runs = [load_run(p) for p in args.files]
    except InputError as e:
        print("plot_biaxial: %s" % e, file=sys.stderr)
        return 2
    out = args.output or os.path.splitext(args.files[0])[0] + ".biaxial.png"
    keys = talus_plot.label_keys(runs, args.label, PARAMETERS, DEFAULT_LABEL_KEYS)
    labels = talus_plot.run_labels(runs, keys, PARAMETERS)
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colors = [cycle[i % len(cycle)] for i in range(len(runs))]

    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5))
    plot_stress(axes[0], runs, colors, labels)
    plot_volume(axes[1], runs, colors, labels)
    fig.suptitle(title(runs, keys))
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    print("wrote " + out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
