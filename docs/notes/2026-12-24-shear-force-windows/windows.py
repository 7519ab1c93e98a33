#!/usr/bin/python3
"""Coordination of force-carrying contacts from forces averaged over windows of fixed length.

    windows.py RUN.h5 [--from GAMMA] [--to GAMMA] [--windows T1 T2 ...] [--json OUT]

Reads a run with contact snapshots at every step. For each window length T (seconds), the
steps with gamma in [from, to] are cut into consecutive windows of round(T/dt) steps; each
contact's normal impulse is summed over the window and divided by its duration (its mean
force). A contact is force-carrying in the window when its mean force is > alpha times the
mean of the positive ones. Reported per T and alpha: Z = (2 N_dd + N_w)/N and the floating
fraction (disks outside the 2-core of the force-carrying graph, walls never removed), means
over the windows. T = dt is the single-step count that `talus analyse` makes.
"""
import argparse
import json
import sys

import h5py
import numpy as np

ALPHAS = (0.0, 0.01, 0.05)


def two_core_floating(n, i, j, wall):
    """Fraction of disks not in the 2-core (walls fixed, never pruned)."""
    deg = np.zeros(n, int)
    np.add.at(deg, i, 1)
    np.add.at(deg, j[~wall], 1)
    nbr = [[] for _ in range(n)]
    for a, b, w in zip(i.tolist(), j.tolist(), wall.tolist()):
        if not w:
            nbr[a].append(b)
            nbr[b].append(a)
    alive = np.ones(n, bool)
    stack = [k for k in range(n) if deg[k] < 2]
    while stack:
        k = stack.pop()
        if not alive[k]:
            continue
        alive[k] = False
        for m in nbr[k]:
            if alive[m]:
                deg[m] -= 1
                if deg[m] < 2:
                    stack.append(m)
    return 1.0 - alive.mean()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("h5")
    ap.add_argument("--from", dest="gfrom", type=float, default=0.2)
    ap.add_argument("--to", dest="gto", type=float, default=10.0)
    ap.add_argument("--windows", type=float, nargs="*",
                    default=[5e-5, 1e-4, 5e-4, 1e-3, 2.5e-3, 5e-3, 1e-2, 2.5e-2])
    ap.add_argument("--json")
    a = ap.parse_args()
    with h5py.File(a.h5, "r") as f:
        n = f["particles/disks/radius"].shape[-1]
        ob = f["observables"]
        gstep = ob["shear/gamma/step"][()]
        gval = ob["shear/gamma/value"][()]
        tval = ob["shear/gamma/time"][()]
        dt = float((tval[-1] - tval[0]) / (gstep[-1] - gstep[0]))
        gam = dict(zip(gstep.tolist(), gval.tolist()))
        frames = sorted((int(g.attrs["step"]), k) for k, g in f["contacts/frames"].items())
        frames = [(s, k) for s, k in frames if a.gfrom <= gam.get(s, -1) <= a.gto]
        wins = [T for T in a.windows if T >= dt * 0.999]
        wsteps = {T: max(1, int(round(T / dt))) for T in wins}
        acc = {T: {} for T in wins}
        cnt = {T: 0 for T in wins}
        res = {T: {al: {"Z": [], "floating": []} for al in ALPHAS} for T in wins}
        base = n + 16
        for s, k in frames:
            g = f["contacts/frames/" + k]
            bi = g["body_i"][()]
            bj = g["body_j"][()]
            N = g["impulse"][()][:, 0]
            jj = np.where(bj >= 0, bj, n - 1 - bj)
            keys = (bi * base + jj).tolist()
            for T in wins:
                d = acc[T]
                for kk, v in zip(keys, N.tolist()):
                    d[kk] = d.get(kk, 0.0) + v
                cnt[T] += 1
                if cnt[T] == wsteps[T]:
                    kk = np.fromiter(d.keys(), np.int64, len(d))
                    vv = np.fromiter(d.values(), float, len(d)) / (wsteps[T] * dt)
                    ii = kk // base
                    jv = kk % base
                    wall = jv >= n
                    pos = vv > 0
                    m = vv[pos].mean() if pos.any() else 0.0
                    for al in ALPHAS:
                        c = vv > al * m
                        res[T][al]["Z"].append((2 * np.sum(c & ~wall) + np.sum(c & wall)) / n)
                        res[T][al]["floating"].append(
                            two_core_floating(n, ii[c], jv[c], wall[c]))
                    acc[T] = {}
                    cnt[T] = 0
    out = {"file": a.h5, "dt": dt, "gamma": [a.gfrom, a.gto], "snapshots": len(frames),
           "windows": {}}
    for T in wins:
        row = {"steps": wsteps[T], "count": len(res[T][0.0]["Z"])}
        for al in ALPHAS:
            z = np.array(res[T][al]["Z"])
            fl = np.array(res[T][al]["floating"])
            nb = 10
            se = (z[: len(z) // nb * nb].reshape(nb, -1).mean(1).std(ddof=1) / np.sqrt(nb)
                  if len(z) >= 2 * nb else float("nan"))
            row[f"Z_a{al:g}"] = float(z.mean()) if len(z) else None
            row[f"Z_a{al:g}_se"] = float(se)
            row[f"floating_a{al:g}"] = float(fl.mean()) if len(fl) else None
        out["windows"][f"{T:g}"] = row
    js = json.dumps(out, indent=1)
    print(js)
    if a.json:
        open(a.json, "w").write(js)


if __name__ == "__main__":
    sys.exit(main())
