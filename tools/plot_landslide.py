#!/usr/bin/python3
"""Pictures of a landslide run (`talus run` of a [landslide]; docs/model.md "Landslide").

    tools/plot_landslide.py RUN.h5 [OUT_PREFIX] [--frames K ...] [--dc 5.0]

Writes OUT_PREFIX.histories.png, the thesis's Fig. 5.11 measures against time: the water
level, the forces on the rupture surface (N'_SR, T_SR, U_SR) and on the frontal buttress
(N'_BF), the mobilised ratio T_SR / N'_SR, and the mass's largest, mean and front speeds, with
the failure (summary/landslide failure_time) marked; and OUT_PREFIX.morphology.png, frames of
the slope (first, at failure, and the last by default; --frames picks frame indices) like the
thesis's Fig. 5.10: disks coloured by layer (their material), darkened where the disk has
moved more than D_c (--dc, the weakening distance) from where it started, the wall lines
drawn. OUT_PREFIX defaults to RUN without .h5. Exit 2 with a message for a file that is not a
landslide run.
"""
import argparse
import os
import sys


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run")
    ap.add_argument("prefix", nargs="?")
    ap.add_argument("--frames", nargs="+", type=int)
    ap.add_argument("--dc", type=float, default=5.0)
    a = ap.parse_args(argv)
    if not os.path.exists(a.run):
        print(f"plot_landslide: {a.run}: no such file", file=sys.stderr)
        return 2
    import h5py
    import numpy as np
    try:
        f = h5py.File(a.run, "r")
    except OSError as e:
        print(f"plot_landslide: {a.run}: cannot open as HDF5 ({e})", file=sys.stderr)
        return 2
    if "observables/landslide" not in f:
        print(f"plot_landslide: {a.run}: not a landslide run (no observables/landslide)",
              file=sys.stderr)
        return 2
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection
    o = f["observables/landslide"]
    t = o["v_max/time"][:]

    def col(name):
        return o[name + "/value"][:]
    attrs = f["summary/landslide"].attrs if "summary/landslide" in f else {}
    t_fail = float(attrs["failure_time"]) if "failure_time" in attrs else -1.0
    prefix = a.prefix or os.path.splitext(a.run)[0]

    fig, ax = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    ax[0].plot(t, col("water_level"), color="tab:blue")
    ax[0].set_ylabel("water level h_w (m)")
    for name, label in [("N_eff_SR", "N'_SR"), ("T_SR", "T_SR"), ("U_SR", "U_SR"),
                        ("N_eff_BF", "N'_BF")]:
        ax[1].plot(t, col(name) / 1e6, label=label)
    # Rigid contacts: a step's force is impulsive in the avalanche; the axis shows the bulk of
    # the values (up to 1.5 x their 99th percentile), not the single-step spikes.
    allf = np.concatenate([np.abs(col(k)) for k in ("N_eff_SR", "T_SR", "U_SR", "N_eff_BF")])
    top = 1.5 * np.percentile(allf, 99) / 1e6
    if top > 0:
        ax[1].set_ylim(-0.05 * top, top)
    ax[1].set_ylabel("force (MN/m; spikes above clipped)")
    ax[1].legend(loc="best", fontsize=8)
    n_eff = col("N_eff_SR")
    ratio = np.where(n_eff > 0, col("T_SR") / np.where(n_eff > 0, n_eff, 1), np.nan)
    ax[2].plot(t, ratio, color="tab:red")
    ax[2].set_ylabel("T_SR / N'_SR")
    for name, label in [("v_max", "largest"), ("v_mean", "mean"), ("v_front", "front")]:
        ax[3].plot(t, col(name), label=label)
    ax[3].set_ylabel("speed (m/s)")
    ax[3].set_xlabel("time (s)")
    ax[3].legend(loc="best", fontsize=8)
    for x in ax:
        if t_fail >= 0:
            x.axvline(t_fail, color="k", ls="--", lw=0.8)
    title = os.path.basename(a.run)
    if t_fail >= 0:
        title += f": failure at t = {t_fail:.1f} s, h_w = {float(attrs['failure_water_level']):.2f} m"
    ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(prefix + ".histories.png", dpi=110)
    plt.close(fig)

    pos = f["particles/disks/position/value"]
    times = f["particles/disks/position/time"][:]
    r = f["particles/disks/radius"][:]
    mat = f["particles/disks/material"][:]
    frames = a.frames
    if not frames:
        k_fail = int(np.searchsorted(times, t_fail)) if t_fail >= 0 else len(times) // 2
        frames = sorted({0, min(k_fail, len(times) - 1), len(times) - 1})
    x0 = pos[0]
    walls = [f["parameters/walls/" + w + "/points"][:] for w in f["parameters/walls"]]
    cmap = plt.get_cmap("tab10")
    fig, axes = plt.subplots(len(frames), 1, figsize=(13, 3.2 * len(frames)), squeeze=False)
    for ax, k in zip(axes[:, 0], frames):
        x = pos[k]
        moved = np.linalg.norm(x - x0, axis=1) > a.dc
        colors = np.array([cmap(int(m) % 10) for m in mat])
        colors[moved, :3] *= 0.45
        ax.add_collection(EllipseCollection(2 * r, 2 * r, 0, units="xy", offsets=x,
                                            transOffset=ax.transData, facecolors=colors,
                                            edgecolors="none"))
        for p in walls:
            ax.plot(p[:, 0], p[:, 1], color="0.3", lw=1.2)
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_title(f"t = {times[k]:.1f} s: {int(moved.sum())} disks moved more than "
                     f"{a.dc:g} m (dark)")
    fig.tight_layout()
    fig.savefig(prefix + ".morphology.png", dpi=110)
    print(f"plot_landslide: wrote {prefix}.histories.png and {prefix}.morphology.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
