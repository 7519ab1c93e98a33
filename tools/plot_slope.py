#!/usr/bin/python3
"""Pictures of a prepared slope (`talus prepare` of a [slope]; docs/output.md "Prepared slope
files").

    tools/plot_slope.py SLOPE.h5 [OUT.png] [--zoom X0 X1] [--title TEXT]

Draws every disk at its place and size, coloured by its layer, with the wall lines coloured by
role (SR red, BF orange, SS blue, boundaries grey) and named: the whole slope on top, and below
a zoom on the part x in [X0, X1] (default: the toe, from 110 m before to 40 m past BF's lowest point) where the
individual disks show. OUT.png defaults to SLOPE with .png. Exit 2 with a message for a file
that is not a prepared slope.
"""
import argparse
import os
import sys

ROLE_STYLE = {"rupture_surface": ("tab:red", 2.0), "frontal_buttress": ("tab:orange", 2.0),
              "separation_surface": ("tab:blue", 2.0), "boundary": ("0.35", 1.2)}


def read_slope(path):
    import h5py
    import numpy as np
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise SystemExit(f"plot_slope: {path}: cannot open as HDF5 ({e})")
    with f:
        fmt = f.attrs.get("format", b"")
        fmt = fmt.decode() if isinstance(fmt, bytes) else str(fmt)
        if fmt != "talus prepared slope":
            raise SystemExit(f"plot_slope: {path}: not a talus prepared slope "
                             f"(attribute format is '{fmt}')")

        def names(key):
            v = f.attrs[key]
            v = v.decode() if isinstance(v, bytes) else str(v)
            return v.split("\n")
        pts, off = f["wall_points"][:], f["wall_offset"][:]
        walls = [(n, r, pts[off[k]:off[k + 1]]) for k, (n, r) in
                 enumerate(zip(names("wall_names"), names("wall_roles")))]
        return {"x": np.asarray(f["position"][:]), "r": np.asarray(f["radius"][:]),
                "layer": np.asarray(f["layer"][:]), "layers": names("layer_names"),
                "walls": walls, "nu": float(f.attrs["packing_fraction"]),
                "z": float(f.attrs["coordination"]),
                "bonds": [int(b) for b in f["layer_bonds"][:]]}


def draw(ax, s, cmap, xlim=None):
    from matplotlib.collections import EllipseCollection
    x, r = s["x"], s["r"]
    keep = slice(None)
    if xlim is not None:
        keep = (x[:, 0] + r > xlim[0]) & (x[:, 0] - r < xlim[1])
    colors = [cmap(int(l) % 10) for l in s["layer"][keep]]
    d = 2 * r[keep]
    ax.add_collection(EllipseCollection(d, d, 0, units="xy", offsets=x[keep],
                                        transOffset=ax.transData, facecolors=colors,
                                        edgecolors="k" if xlim is not None else "none",
                                        linewidths=0.2))
    for name, role, p in s["walls"]:
        color, lw = ROLE_STYLE.get(role, ("k", 1.0))
        ax.plot(p[:, 0], p[:, 1], color=color, lw=lw)
        if role != "boundary":
            k = len(p) // 2
            ax.annotate(name, ((p[k - 1, 0] + p[k, 0]) / 2, (p[k - 1, 1] + p[k, 1]) / 2),
                        color=color, weight="bold", xytext=(0, -14), textcoords="offset points")
    ax.set_aspect("equal")
    ax.set_xlabel("x along the section (m)")
    ax.set_ylabel("y (m)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("slope")
    ap.add_argument("out", nargs="?")
    ap.add_argument("--zoom", nargs=2, type=float, metavar=("X0", "X1"))
    ap.add_argument("--title")
    a = ap.parse_args(argv)
    if not os.path.exists(a.slope):
        print(f"plot_slope: {a.slope}: no such file", file=sys.stderr)
        return 2
    try:
        s = read_slope(a.slope)
    except SystemExit as e:
        print(e, file=sys.stderr)
        return 2
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch
    cmap = plt.get_cmap("tab10")
    x, r = s["x"], s["r"]
    zoom = a.zoom
    if zoom is None:
        bf = [p for n, role, p in s["walls"] if role == "frontal_buttress"]
        x0 = bf[0][0, 0] if bf else float(x[:, 0].mean())
        zoom = (x0 - 110.0, x0 + 40.0)
    fig, (top, low) = plt.subplots(2, 1, figsize=(13, 8.5),
                                   gridspec_kw={"height_ratios": [1.0, 1.3]})
    draw(top, s, cmap)
    top.set_xlim(min(x[:, 0] - r).min() - 5, max(p[:, 0].max() for _, _, p in s["walls"]) + 5)
    ys = [p[:, 1] for _, _, p in s["walls"]]
    top.set_ylim(min(y.min() for y in ys) - 5, (x[:, 1] + r).max() + 10)
    top.axvspan(zoom[0], zoom[1], color="0.85", zorder=0)
    handles = [Patch(color=cmap(k % 10), label=f"{name}: {int((s['layer'] == k).sum())} disks, "
                     f"{s['bonds'][k]} bonds") for k, name in enumerate(s["layers"])]
    top.legend(handles=handles, loc="upper right", fontsize=8)
    top.set_title(a.title or f"{os.path.basename(a.slope)}: {len(r)} disks, "
                  f"packing fraction {s['nu']:.3f} (bulk), Z {s['z']:.2f}")
    draw(low, s, cmap, zoom)
    inside = (x[:, 0] > zoom[0]) & (x[:, 0] < zoom[1])
    low.set_xlim(*zoom)
    lo = min(min(p[:, 1][(p[:, 0] >= zoom[0]) & (p[:, 0] <= zoom[1])].min(initial=1e30)
                 for _, _, p in s["walls"]), (x[inside, 1] - r[inside]).min(initial=1e30))
    hi = (x[inside, 1] + r[inside]).max(initial=lo + 10)
    low.set_ylim(lo - 2, hi + 2)
    low.set_title(f"x in [{zoom[0]:.0f}, {zoom[1]:.0f}] m")
    fig.tight_layout()
    out = a.out or os.path.splitext(a.slope)[0] + ".png"
    fig.savefig(out, dpi=130)
    print(f"plot_slope: wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
