#!/usr/bin/python3
"""Plots a talus run into one PNG: (a) the last frame's disks and the walls, (b) kinetic
energy, (c) sweeps per step and the convergence measures, (d) wall forces, against time.

    /usr/bin/python3 tools/plot_run.py RUN.h5 -o out.png [--color speed|material]
"""
import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import talus_h5  # noqa: E402


def wall_segments(walls, wall_obs, extent):
    """Line pieces [(x0, y0), (x1, y1)] of each wall at its last observed position."""
    (xmin, xmax), (ymin, ymax) = extent
    size = max(xmax - xmin, ymax - ymin, 1e-12)
    out = {}
    for name, w in walls.items():
        d = np.zeros(2)
        if name in wall_obs and "position" in wall_obs[name] and len(wall_obs[name]["position"].value):
            d = wall_obs[name]["position"].value[-1]
        pts = w["points"] + d
        if w["shape"] == "line":
            n = w.get("normal", np.array([0.0, 1.0]))
            t = np.array([n[1], -n[0]])
            c = pts[0]
            pts = np.array([c - 2 * size * t, c + 2 * size * t])
        out[name] = pts
    return out


def plot_frame(ax, run, color):
    if run.n_frames == 0:
        ax.text(0.5, 0.5, "no frames", ha="center", va="center", transform=ax.transAxes)
        return
    fr = run.frame(-1)
    st = run.static()
    pos = fr["position"]
    n = pos.shape[0]
    radius = st.get("radius", np.full(n, 1.0))
    if color == "material" and "material" in st:
        values, label = st["material"].astype(float), "material"
    else:
        values, label = np.linalg.norm(fr["velocity"], axis=1), "speed (m/s)"
    if n > 0:
        coll = EllipseCollection(2 * radius, 2 * radius, np.zeros(n), units="xy", offsets=pos,
                                 offset_transform=ax.transData, cmap="viridis",
                                 edgecolors="k", linewidths=0.2)
        coll.set_array(values)
        ax.add_collection(coll)
        plt.colorbar(coll, ax=ax, label=label, shrink=0.8)
        lo, hi = (pos - radius[:, None]).min(axis=0), (pos + radius[:, None]).max(axis=0)
    else:
        lo, hi = np.zeros(2), np.ones(2)
    extent = ((lo[0], hi[0]), (lo[1], hi[1]))
    segs = wall_segments(run.walls(), run.wall_observables(), extent)
    for name, pts in segs.items():
        ax.plot(pts[:, 0], pts[:, 1], "-", color="tab:red", lw=1.5)
        if run.walls()[name]["shape"] != "line":
            lo, hi = np.minimum(lo, pts.min(axis=0)), np.maximum(hi, pts.max(axis=0))
    margin = 0.05 * max(hi[0] - lo[0], hi[1] - lo[1], 1e-12)
    ax.set_xlim(lo[0] - margin, hi[0] + margin)
    ax.set_ylim(lo[1] - margin, hi[1] + margin)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("(a) step %d, t = %.4g s, %d disks" % (fr["step"], fr["time"], n))


def positive(v):
    v = np.asarray(v, dtype=float)
    return np.where(v > 0, v, np.nan)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("-o", "--output", help="PNG to write (default: RUN.png)")
    ap.add_argument("--color", choices=("speed", "material"), default="speed")
    args = ap.parse_args()
    out = args.output or os.path.splitext(args.file)[0] + ".png"
    with talus_h5.Run(args.file) as run:
        obs = run.observables()
        wobs = run.wall_observables()
        fig, axes = plt.subplots(2, 2, figsize=(12, 9))
        plot_frame(axes[0, 0], run, args.color)

        ax = axes[0, 1]
        if "kinetic_energy" in obs:
            s = obs["kinetic_energy"]
            ax.plot(s.time, s.value, "-", color="tab:blue")
            if np.any(s.value > 0):
                ax.set_yscale("log")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("kinetic energy (J/m)")
        ax.set_title("(b) kinetic energy")

        ax = axes[1, 0]
        if "sweeps" in obs:
            s = obs["sweeps"]
            ax.plot(s.time, s.value, "-", color="tab:gray", lw=0.8, label="sweeps")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("sweeps per step")
        ax2 = ax.twinx()
        for name, c in (("crit_sum_n", "tab:blue"), ("crit_quad", "tab:orange"),
                        ("residual", "tab:green")):
            if name in obs and np.any(obs[name].value > 0):
                ax2.plot(obs[name].time, positive(obs[name].value), "-", color=c, lw=0.8,
                         label=name)
        if any(name in obs and np.any(obs[name].value > 0)
               for name in ("crit_sum_n", "crit_quad", "residual")):
            ax2.set_yscale("log")
        ax2.set_ylabel("convergence measures")
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        if h1 or h2:
            ax.legend(h1 + h2, l1 + l2, loc="upper right", fontsize=8)
        ax.set_title("(c) solver")

        ax = axes[1, 1]
        for name, q in sorted(wobs.items()):
            if "force" in q:
                s = q["force"]
                ax.plot(s.time, s.value[:, 0], "--", lw=0.8, label=name + " Fx")
                ax.plot(s.time, s.value[:, 1], "-", lw=0.8, label=name + " Fy")
        if wobs:
            ax.legend(fontsize=8)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("wall reaction (N/m)")
        ax.set_title("(d) wall forces")

        fig.suptitle(os.path.basename(args.file))
        fig.tight_layout()
        fig.savefig(out, dpi=110)
    print("wrote " + out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
