#!/usr/bin/python3
"""Where a prepared slope moves during its hold (talus prepare of a [slope]; issue 18).

    tools/slope_hold.py PREPARED.slope.h5 [--run PREPARED.slope.settle.h5] [--frame -1]
                        [--bins 0 ...] [--series] [--png OUT.png] [--json OUT.json]

The prepared file holds the disks where the bonds were made (the hold's start); the settling
run (default: PREPARED with .settle.h5) has the frames of the hold. For the chosen frame
(default the last) the script prints the displacement since the bonds in SR's frame
(s down the slope from SR's lower end, the toe, s < 0 upslope; n across the bedding, up):
per band of s the median u_s and u_n per layer, the bonds with each wall line by state, and
each line's contact force on the mass in the line's frame (N normal, T along it from its
first point to its last) and the axial force of the slab (what the mass upslope of a cut
across the bedding pushes on the mass below it, along the slope) at a few cuts, at the first
contact snapshot of the hold and at the chosen frame; `--series` adds their history over the
hold (every contact snapshot with a frame), with SR's T/N and intact bonds and the median
speed down the slope. `--png` draws
u_s and u_n along s (median per 10 m band, per layer) and the disks coloured by |u|.
Needs h5py, numpy (matplotlib for --png).
"""
import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import talus_h5  # noqa: E402

BOND_STATES = ("none", "intact", "broken_tension", "broken_sliding", "broken_rolling")
DEFAULT_BINS = (-1e9, -1400, -1000, -700, -500, -300, -200, -100, -50, -20, 0, 20, 1e9)


def lines(slope):
    names = slope.attrs["wall_names"]
    names = (names.decode() if isinstance(names, bytes) else names).split("\n")
    pts, off = slope["wall_points"][:], slope["wall_offset"][:]
    return {n: pts[off[k]:off[k + 1]] for k, n in enumerate(names)}, names


def line_forces(contacts, names, walls):
    """Per wall line: bond states and the force of the line on the mass (N/m) in its frame."""
    out = {}
    bj, bond, force = contacts["body_j"], contacts["bond"], contacts["force"]
    for w, name in enumerate(names):
        m = bj == -1 - w
        p = walls[name]
        t = (p[-1] - p[0]) / np.linalg.norm(p[-1] - p[0])
        n = np.array([-t[1], t[0]])
        f = force[m].sum(axis=0) if m.any() else np.zeros(2)
        if f @ n < 0:                    # the normal on the mass's side: N > 0 in compression
            n = -n
        states = np.bincount(bond[m], minlength=len(BOND_STATES))[:len(BOND_STATES)]
        out[name] = {"contacts": int(m.sum()), "N": float(f @ n), "T": float(f @ t),
                     "bonds": {s: int(c) for s, c in zip(BOND_STATES, states) if c}}
    return out


def axial_force(contacts, position, toe, t, cuts):
    """Force (N/m) that the mass upslope of each cut (a line across the bedding at s = cut)
    exerts on the mass below it, along the slope (P > 0: compression) and across it: the sum
    over the disk-disk contacts whose two disks are on either side of the cut. `force` of a
    contact is the force on body_i from body_j."""
    bi, bj, f = contacts["body_i"], contacts["body_j"], contacts["force"]
    m = bj >= 0
    bi, bj, f = bi[m], bj[m], f[m]
    si, sj = (position[bi] - toe) @ t, (position[bj] - toe) @ t
    n = np.array([-t[1], t[0]])
    out = []
    for c in cuts:
        down = (si < c) & (sj >= c)      # i upslope: the force on j (below) is -f
        up = (sj < c) & (si >= c)        # j upslope: the force on i (below) is f
        g = -f[down].sum(axis=0) + f[up].sum(axis=0)
        out.append((float(g @ t), float(g @ n)))
    return out


def series(run_path, x0, names, walls, toe, t, bonds_step, cuts, bins):
    """Per contact snapshot from the bonds on (with a frame at its step): the hold's steps,
    the axial force at the cuts, BF's N and T, SR's T/N and intact bonds, the median speed
    down the slope, the median displacement since the bonds, and SR's bonds no longer intact
    per band of s (of the disks' s where the bonds were made); printed and returned."""
    rows = []
    with talus_h5.Run(run_path) as run:
        steps = list(run.frame_steps()[0])
        for k in range(len(run.contact_frames())):
            c = run.contacts(k)
            if c["step"] < bonds_step or c["step"] not in steps:
                continue
            fr = run.frame(steps.index(c["step"]))
            ax_f = axial_force(c, fr["position"], toe, t, cuts)
            lf = line_forces(c, names, walls)
            row = {"hold_step": c["step"] - bonds_step, "time": c["time"],
                   "axial": [v[0] for v in ax_f], "BF_N": lf["BF"]["N"], "BF_T": lf["BF"]["T"],
                   "SR_T_over_N": -lf["SR"]["T"] / lf["SR"]["N"],
                   "SR_intact": lf["SR"]["bonds"].get("intact", 0),
                   "v_s_median": float(np.median(fr["velocity"] @ t)),
                   "u_median": float(np.median(np.linalg.norm(fr["position"] - x0, axis=1)))}
            on_sr = c["body_j"] == -1 - names.index("SR")
            s_sr = (x0[c["body_i"][on_sr]] - toe) @ t
            lost = c["bond"][on_sr] != 1
            row["SR_lost_by_band"] = [int(v) for v in np.histogram(s_sr[lost], bins=bins)[0]]
            row["SR_contacts_by_band"] = [int(v) for v in np.histogram(s_sr, bins=bins)[0]]
            rows.append(row)
    print("  hold series: step, axial force (MN/m) at s = " + " ".join(f"{c:.0f}" for c in cuts) +
          ", BF N T (MN/m), SR T/N, SR intact bonds, median v_s (m/s), median |u| (m)")
    for r in rows:
        print(f"    {r['hold_step']:5d}  " + " ".join(f"{v / 1e6:6.1f}" for v in r["axial"]) +
              f"  BF {r['BF_N'] / 1e6:6.1f} {r['BF_T'] / 1e6:6.1f}  SR {r['SR_T_over_N']:.3f}"
              f" {r['SR_intact']:4d}  v {r['v_s_median']:.3f}  u {r['u_median']:.3f}")
    print("  SR bonds lost per band of s (" +
          ", ".join(f"[{lo:.0f}, {hi:.0f})" for lo, hi in zip(bins[:-1], bins[1:])) + "):")
    for r in rows:
        print(f"    {r['hold_step']:5d}  " +
              " ".join(f"{a}/{b}" for a, b in zip(r["SR_lost_by_band"],
                                                   r["SR_contacts_by_band"])))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("prepared")
    ap.add_argument("--run")
    ap.add_argument("--frame", type=int, default=-1)
    ap.add_argument("--bins", type=float, nargs="+", default=list(DEFAULT_BINS))
    ap.add_argument("--series", action="store_true",
                    help="also the hold's history at every contact snapshot")
    ap.add_argument("--png")
    ap.add_argument("--json")
    a = ap.parse_args()
    run_path = a.run or os.path.splitext(a.prepared)[0] + ".settle.h5"
    import h5py
    with h5py.File(a.prepared, "r") as slope:
        x0, layer = slope["position"][:], slope["layer"][:]
        walls, names = lines(slope)
        settling_steps = int(slope.attrs["settling_steps"])
    sr = walls["SR"]
    toe = sr[-1]
    t = (sr[-1] - sr[0]) / np.linalg.norm(sr[-1] - sr[0])
    n = np.array([-t[1], t[0]])
    if n[1] < 0:
        n = -n
    with talus_h5.Run(run_path) as run:
        fr = run.frame(a.frame)
        c_last = run.contacts(a.frame)
        c_first = None      # the first snapshot at or after the bonds
        for k in range(len(run.contact_frames())):
            c = run.contacts(k)
            if c["step"] >= settling_steps:
                c_first = c
                break
    u = fr["position"] - x0
    us, un = u @ t, u @ n
    s = (x0 - toe) @ t
    res = {"step": int(fr["step"]), "time": float(fr["time"]), "bonds_step": settling_steps,
           "median_u": float(np.median(np.linalg.norm(u, axis=1))),
           "p99_u": float(np.percentile(np.linalg.norm(u, axis=1), 99)), "bands": []}
    print(f"{a.prepared}: frame at step {res['step']} (t {res['time']:.3f} s; bonds at step "
          f"{settling_steps}): |u| median {res['median_u']:.4f} m, 99th percentile "
          f"{res['p99_u']:.4f} m")
    n_layers = int(layer.max()) + 1
    for lo, hi in zip(a.bins[:-1], a.bins[1:]):
        m = (s >= lo) & (s < hi)
        if not m.any():
            continue
        row = {"s_from": lo, "s_to": hi, "disks": int(m.sum()), "u_s": float(np.median(us[m])),
               "u_n": float(np.median(un[m])),
               "layers_u_s": [float(np.median(us[m & (layer == k)])) if (m & (layer == k)).any()
                              else None for k in range(n_layers)],
               "layers_u_n": [float(np.median(un[m & (layer == k)])) if (m & (layer == k)).any()
                              else None for k in range(n_layers)]}
        res["bands"].append(row)
        per = " ".join(f"{v:+.3f}" if v is not None else "  -   " for v in row["layers_u_s"])
        pn = " ".join(f"{v:+.4f}" if v is not None else "   -   " for v in row["layers_u_n"])
        print(f"  s in [{lo:7.0f}, {hi:7.0f}) m: {row['disks']:5d} disks, u_s {row['u_s']:+.3f} "
              f"m (layers {per}), u_n {row['u_n']:+.4f} m (layers {pn})")
    cuts = [c for c in (-1200, -900, -700, -500, -400, -300, -200, -100, -50, -20, 0)
            if c > s.min()]
    for tag, c in (("first hold snapshot", c_first), ("last snapshot", c_last)):
        if c is None:
            continue
        lf = line_forces(c, names, walls)
        res[tag.replace(" ", "_")] = lf
        pos = fr["position"] if c is c_last else x0
        ax_f = axial_force(c, pos, toe, t, cuts)
        res[tag.replace(" ", "_") + "_axial"] = {str(k): v for k, v in zip(cuts, ax_f)}
        print(f"  {tag} (step {c['step']}): axial force along the slope (MN/m) at s = " +
              ", ".join(f"{k:.0f}: {v[0] / 1e6:.1f}" for k, v in zip(cuts, ax_f)))
        for name, v in lf.items():
            if v["contacts"]:
                print(f"    {name}: {v['contacts']} contacts, N {v['N'] / 1e6:.1f} MN/m, T "
                      f"{v['T'] / 1e6:.1f} MN/m, bonds {v['bonds']}")
    if a.series:
        res["series"] = series(run_path, x0, names, walls, toe, t, settling_steps, cuts,
                               a.bins)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=1)
    if a.png:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(3, 1, figsize=(11, 9))
        edges = np.arange(np.floor(s.min() / 10) * 10, s.max() + 10, 10)
        mid = 0.5 * (edges[1:] + edges[:-1])
        for k in range(n_layers):
            ms, mn = [], []
            for lo, hi in zip(edges[:-1], edges[1:]):
                m = (s >= lo) & (s < hi) & (layer == k)
                ms.append(np.median(us[m]) if m.sum() > 3 else np.nan)
                mn.append(np.median(un[m]) if m.sum() > 3 else np.nan)
            ax[0].plot(mid, ms, label=f"layer {k + 1}")
            ax[1].plot(mid, mn, label=f"layer {k + 1}")
        ax[0].set_ylabel("u_s, down the slope (m)")
        ax[1].set_ylabel("u_n, across the bedding (m)")
        for x in ax[:2]:
            x.axvline(0, color="k", lw=0.6)
            x.set_xlabel("s from SR's lower end (m)")
            x.legend(fontsize=7, ncol=5)
        sc = ax[2].scatter(fr["position"][:, 0], fr["position"][:, 1], s=0.3,
                           c=np.linalg.norm(u, axis=1), cmap="viridis")
        ax[2].set_aspect("equal")
        fig.colorbar(sc, ax=ax[2], label="|u| (m)")
        ax[0].set_title(f"{os.path.basename(a.prepared)}: the hold, step {res['step']} "
                        f"({res['step'] - settling_steps} steps after the bonds)")
        fig.tight_layout()
        fig.savefig(a.png, dpi=120)
        print(f"slope_hold: wrote {a.png}")


if __name__ == "__main__":
    main()
