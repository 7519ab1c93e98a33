#!/usr/bin/python3
"""Plots simple shear runs against the shear strain gamma into one PNG with four panels:
(a) the wall friction mu_wall = tau/sigma and the contact friction coefficient mu* (from the
on-the-fly analysis), with the critical-state window shaded and the critical means +- their
standard errors from the summary; (b) the partial mu* of the four contact populations s-nr,
ns-r, s-r, ns-nr and their sum; (c) the packing fraction nu (left axis) and the coordination
number Z (right axis); (d) the inertial number I (log scale).

    /usr/bin/python3 tools/plot_shear.py RUN.h5 [RUN2.h5 ...] -o out.png [--label KEY]

Input: talus output files with the group observables/shear/<name> (datasets step, time,
value; docs/output.md): gamma and mu_wall (or tau and sigma) are required; mu_star,
mu_star_s_nr, mu_star_ns_r, mu_star_s_r, mu_star_ns_nr, packing_fraction, coordination and
inertial_number are drawn when present (rows before the first on-the-fly analysis, NaN, are
left out). When <dir>/<stem>.summary.json sits next to <dir>/<stem>.h5, its "critical_state"
(gamma_window, mu_wall +- mu_wall_error, mu_star +- mu_star_error, packing_fraction +-
packing_fraction_error, inertial_number) is drawn over the window.

Runs overlay with a legend: one colour per run, labelled by the summary's friction mu_s and
rolling friction mu_r (plus any other parameter that differs between the runs; the file stem
when a run has no summary or two labels coincide); --label KEY[,KEY...] picks the summary
parameters, --label stem uses the file stems. A single run's label goes to the title and its
second quantities (mu*, Z) get their own colours. In (b) the populations have their own
colours and the runs their own line styles. Long series are thinned to about 20000 points per
curve for drawing.

Output: the PNG (default: the first run's name with .shear.png). Exit status 0 on success,
2 on bad input (missing file, not HDF5, no observables/shear, missing gamma or mu_wall).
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
from matplotlib import patheffects  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import talus_h5  # noqa: E402
import talus_plot  # noqa: E402
from talus_plot import number, parameters  # noqa: E402

GROUP = talus_h5.protocol_path("shear")
POPULATIONS = (("mu_star_s_nr", "s-nr (sliding, not rolling)", "tab:red"),
               ("mu_star_ns_r", "ns-r (rolling, not sliding)", "tab:blue"),
               ("mu_star_s_r", "s-r (sliding and rolling)", "tab:purple"),
               ("mu_star_ns_nr", "ns-nr (neither)", "tab:green"))
OPTIONAL = ("mu_star", "packing_fraction", "coordination", "inertial_number") + tuple(
    p[0] for p in POPULATIONS)
RUN_STYLES = ("-", "--", ":", "-.")
MAX_POINTS = 20000

# Summary parameter -> (symbol, scale, unit) for labels and titles.
PARAMETERS = {
    "friction": ("μs", 1.0, ""),
    "rolling_friction": ("μr", 1.0, ""),
    "pressure": ("σ", 1e-6, "MN/m"),
    "velocity": ("v", 1.0, "m/s"),
    "wall_friction": ("μ_wall,s", 1.0, ""),
    "wall_rolling_friction": ("μ_wall,r", 1.0, ""),
    "n_disks": ("N", 1.0, ""),
    "mean_diameter": ("⟨d⟩", 1.0, "m"),
    "dt": ("Δt", 1.0, "s"),
}
DEFAULT_LABEL_KEYS = ("friction", "rolling_friction")


class InputError(Exception):
    """Bad input: printed as 'plot_shear: <message>', exit status 2."""


def warn(message):
    print("plot_shear: warning: " + message, file=sys.stderr)


def has_series(group, name):
    return name in group and isinstance(group[name], h5py.Group) and "value" in group[name]


def load_run(path):
    """Series of one run: dict path, stem, gamma, mu_wall and the optional names, summary."""
    if not os.path.exists(path):
        raise InputError("%s: no such file" % path)
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise InputError("%s: cannot open as HDF5: %s" % (path, e))
    run = {"path": path, "stem": os.path.splitext(os.path.basename(path))[0]}
    with f:
        if GROUP not in f or not isinstance(f[GROUP], h5py.Group):
            raise InputError("%s: no %s group (not a shear run?)" % (path, GROUP))
        g = f[GROUP]
        if not has_series(g, "gamma"):
            raise InputError("%s: no %s/gamma" % (path, GROUP))
        steps = g["gamma/step"][...] if "step" in g["gamma"] else np.arange(
            g["gamma/value"].shape[0])
        try:
            run["gamma"] = talus_plot.at_steps(g, "gamma", steps)
            if has_series(g, "mu_wall"):
                run["mu_wall"] = talus_plot.at_steps(g, "mu_wall", steps)
            elif has_series(g, "tau") and has_series(g, "sigma"):
                tau, sigma = talus_plot.at_steps(g, "tau", steps), talus_plot.at_steps(g, "sigma", steps)
                with np.errstate(divide="ignore", invalid="ignore"):
                    run["mu_wall"] = tau / sigma
            else:
                raise InputError("%s: no %s/mu_wall (nor tau and sigma)" % (path, GROUP))
            missing = []
            for name in OPTIONAL:
                if has_series(g, name):
                    run[name] = talus_plot.at_steps(g, name, steps)
                else:
                    missing.append(name)
        except (KeyError, ValueError) as e:
            raise InputError("%s: bad %s data: %s" % (path, GROUP, e))
    if missing:
        warn("%s: no %s/%s (not drawn)" % (path, GROUP, ", ".join(missing)))
    if not len(run["gamma"]):
        warn("%s: %s has no rows" % (path, GROUP))
    run["summary"] = talus_plot.read_run_summary(path, "plot_shear")
    return run


def critical(run):
    s = run["summary"]
    c = s.get("critical_state") if isinstance(s, dict) else None
    return c if isinstance(c, dict) else None


def gamma_window(run):
    w = (critical(run) or {}).get("gamma_window")
    if isinstance(w, (list, tuple)) and len(w) == 2 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            for x in w):
        return float(w[0]), float(w[1])
    return None


def title(runs, labels):
    names = [os.path.basename(r["path"]) for r in runs]
    head = ", ".join(names) if len(names) <= 3 else "%s … (%d runs)" % (names[0], len(names))
    params = [p for p in map(parameters, runs) if p is not None]
    common = []
    if params and len(params) == len(runs):
        for k in ("pressure", "velocity", "n_disks"):
            values = {json.dumps(p.get(k)) for p in params}
            if len(values) == 1 and k in params[0]:
                common.append(talus_plot.format_parameter(PARAMETERS, k, params[0][k]))
    if len(runs) == 1 and labels[0] != runs[0]["stem"]:
        common.insert(0, labels[0])
    return "simple shear: " + head + ("\n" + ", ".join(common) if common else "")


def thinned(x, *ys):
    """Every k-th row so that at most MAX_POINTS remain."""
    step = max(1, int(math.ceil(len(x) / MAX_POINTS)))
    return (x[::step],) + tuple(y[::step] for y in ys)


def finite_rows(x, y):
    ok = np.isfinite(x) & np.isfinite(y)
    return x[ok], y[ok]


def curve(ax, x, y, **kw):
    """Plots the finite rows of y(x); False when there are none."""
    x, y = finite_rows(x, y)
    if not len(x):
        return False
    x, y = thinned(x, y)
    ax.plot(x, y, **kw)
    return True


def shade_windows(ax, runs, colors):
    shaded = False
    for run, color in zip(runs, colors):
        w = gamma_window(run)
        if w is not None:
            ax.axvspan(w[0], w[1], color=color, alpha=0.08 if len(runs) > 1 else 0.12, lw=0)
            shaded = True
    return shaded


def mean_band(ax, run, key, color, ls="-"):
    """The summary's critical mean +- error of `key` as a segment and band over the window."""
    c, w = critical(run), gamma_window(run)
    mean = number(c, key)
    if mean is None or w is None:
        return False
    ax.plot(w, [mean, mean], ls=ls, color=color, lw=2.4, zorder=6, solid_capstyle="butt",
            path_effects=[patheffects.Stroke(linewidth=4.2, foreground="k"),
                          patheffects.Normal()])
    err = number(c, key + "_error")
    if err is not None and err > 0:
        ax.fill_between(w, [mean - err] * 2, [mean + err] * 2, color=color, alpha=0.3, lw=0,
                        zorder=4)
    return True


def no_data(ax, text="no data"):
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", color="0.5")


def second_color(runs, color, single):
    """The colour of a run's second quantity: its own colour, or `single` for one run."""
    return single if len(runs) == 1 else color


def plot_friction(ax, runs, colors, labels):
    shaded = shade_windows(ax, runs, colors)
    drawn = {"mu_star": False, "mean": False}
    for run, color, label in zip(runs, colors, labels):
        curve(ax, run["gamma"], run["mu_wall"], color=color, lw=0.9, label=label)
        other = second_color(runs, color, "tab:red")
        if "mu_star" in run:
            drawn["mu_star"] |= curve(ax, run["gamma"], run["mu_star"], color=other, lw=1.3,
                                      ls="--")
        drawn["mean"] |= mean_band(ax, run, "mu_wall", color)
        if "mu_star" in run:
            mean_band(ax, run, "mu_star", other, ls="--")
    handles, names = ax.get_legend_handles_labels()
    handles.append(Line2D([], [], color=second_color(runs, "0.3", colors[0]), lw=0.9))
    names.append("μ_wall = τ/σ (top wall)")
    if drawn["mu_star"]:
        handles.append(Line2D([], [], color=second_color(runs, "0.3", "tab:red"), lw=1.3,
                              ls="--"))
        names.append("μ* = (σxy + σyx)/(σxx + σyy) (contacts)")
    if shaded:
        handles.append(Patch(color="0.5", alpha=0.2, lw=0))
        names.append("critical-state window")
    if drawn["mean"]:
        handles.append(Line2D([], [], color="0.5", lw=2.4, path_effects=[
            patheffects.Stroke(linewidth=4.2, foreground="k"), patheffects.Normal()]))
        names.append("critical mean ± standard error")
    ax.legend(handles, names, fontsize=8, loc="best")
    ax.set_xlabel("shear strain γ")
    ax.set_ylabel("friction coefficient")
    ax.set_title("(a) macroscopic friction")
    ax.grid(alpha=0.3)


def plot_populations(ax, runs, colors, labels):
    shade_windows(ax, runs, colors)
    drawn = False
    present = set()
    for i, run in enumerate(runs):
        ls = RUN_STYLES[i % len(RUN_STYLES)]
        total = None
        for name, _, color in POPULATIONS:
            if name not in run:
                continue
            if curve(ax, run["gamma"], run[name], color=color, lw=1.1, ls=ls):
                present.add(name)
                drawn = True
            total = run[name] if total is None else total + run[name]
        if total is not None:
            curve(ax, run["gamma"], total, color="k", lw=1.5, ls=ls)
    if not drawn:
        no_data(ax, "no partial μ* (observables/shear/mu_star_*)")
    else:
        ax.axhline(0.0, color="0.6", lw=0.8)
        handles = [Line2D([], [], color=c, lw=1.5) for n, _, c in POPULATIONS if n in present]
        names = ["μ*  " + text for n, text, _ in POPULATIONS if n in present]
        handles.append(Line2D([], [], color="k", lw=1.5))
        names.append("sum of the populations")
        if len(runs) > 1:
            for i, label in enumerate(labels):
                handles.append(Line2D([], [], color="0.3", lw=1.2,
                                      ls=RUN_STYLES[i % len(RUN_STYLES)]))
                names.append(label)
        ax.legend(handles, names, fontsize=7.5, loc="best", ncol=2 if len(runs) > 1 else 1)
    ax.set_xlabel("shear strain γ")
    ax.set_ylabel("partial friction coefficient μ*_P")
    ax.set_title("(b) partial μ* of the contact populations")
    ax.grid(alpha=0.3)


def plot_packing(ax, runs, colors, labels):
    shade_windows(ax, runs, colors)
    right = ax.twinx()
    nu = z = False
    for run, color, label in zip(runs, colors, labels):
        if "packing_fraction" in run:
            nu |= curve(ax, run["gamma"], run["packing_fraction"], color=color, lw=1.1,
                        label=label)
            mean_band(ax, run, "packing_fraction", color)
        if "coordination" in run:
            z |= curve(right, run["gamma"], run["coordination"],
                       color=second_color(runs, color, "tab:green"), lw=1.1, ls="--")
    if not nu and not z:
        no_data(ax, "no packing_fraction nor coordination")
    handles, names = ax.get_legend_handles_labels()
    if nu:
        handles.append(Line2D([], [], color=second_color(runs, "0.3", colors[0]), lw=1.1))
        names.append("packing fraction ν (left)")
    if z:
        handles.append(Line2D([], [], color=second_color(runs, "0.3", "tab:green"), lw=1.1,
                              ls="--"))
        names.append("coordination Z (right)")
    if handles:
        ax.legend(handles, names, fontsize=8, loc="best")
    ax.set_xlabel("shear strain γ")
    ax.set_ylabel("packing fraction ν")
    right.set_ylabel("coordination number Z")
    ax.set_title("(c) packing fraction and coordination")
    ax.grid(alpha=0.3)


def plot_inertial(ax, runs, colors, labels):
    shade_windows(ax, runs, colors)
    drawn = False
    positive = True
    for run, color, label in zip(runs, colors, labels):
        if "inertial_number" not in run:
            continue
        _, y = finite_rows(run["gamma"], run["inertial_number"])
        if len(y):
            positive &= bool(np.all(y > 0))
        drawn |= curve(ax, run["gamma"], run["inertial_number"], color=color, lw=1.0,
                       label=label)
        mean_band(ax, run, "inertial_number", color)
    if not drawn:
        no_data(ax, "no inertial_number")
    else:
        if positive:
            ax.set_yscale("log")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="best")
    ax.set_xlabel("shear strain γ")
    ax.set_ylabel("inertial number I = |γ̇| ⟨d⟩ / √(σ/ρ)")
    ax.set_title("(d) inertial number")
    ax.grid(alpha=0.3)
    ax.grid(alpha=0.1, which="minor")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", metavar="RUN.h5")
    ap.add_argument("-o", "--output", help="PNG to write (default: RUN.shear.png)")
    ap.add_argument("--label", metavar="KEY",
                    help="legend label: summary parameter name(s), comma-separated, or 'stem'")
    args = ap.parse_args()
    try:
        runs = [load_run(p) for p in args.files]
    except InputError as e:
        print("plot_shear: %s" % e, file=sys.stderr)
        return 2
    out = args.output or os.path.splitext(args.files[0])[0] + ".shear.png"
    labels = talus_plot.run_labels(
        runs, talus_plot.label_keys(runs, args.label, PARAMETERS, DEFAULT_LABEL_KEYS), PARAMETERS)
    legend = labels if len(runs) > 1 else [None]  # one run: its label goes to the title
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colors = [cycle[i % len(cycle)] for i in range(len(runs))]

    fig, axes = plt.subplots(2, 2, figsize=(14, 10))
    plot_friction(axes[0, 0], runs, colors, legend)
    plot_populations(axes[0, 1], runs, colors, legend)
    plot_packing(axes[1, 0], runs, colors, legend)
    plot_inertial(axes[1, 1], runs, colors, legend)
    fig.suptitle(title(runs, labels))
    fig.tight_layout()
    try:
        fig.savefig(out, dpi=100)
    except OSError as e:
        print("plot_shear: cannot write %s: %s" % (out, e), file=sys.stderr)
        return 2
    finally:
        plt.close(fig)
    print("wrote " + out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
