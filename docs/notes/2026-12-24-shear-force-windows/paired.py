#!/usr/bin/python3
"""Paired seeds (issue 14, part 5): windowed and one-step measures of the runs that
tools/shear_dt_study.py kept under ./runs (seedN_dtDT), over gamma in [0.2, 0.5].

    paired.py [runs]     prints a Markdown table and the ratios 1e-4 / 5e-4 per seed
"""
import os
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..",
                                "tools"))
import talus_h5  # noqa: E402

G0, G1 = 0.2, 0.5


def measures(folder):
    h5 = os.path.join(folder, "shear_small.h5")
    an = os.path.join(folder, "shear_small.analysis.h5")
    out = {}
    with h5py.File(h5, "r") as f:
        n = f["particles/disks/radius"].shape[-1]
        o = f["observables"]
        step = o["shear/gamma/step"][()]
        gam = o["shear/gamma/value"][()]
        t = o["shear/gamma/time"][()]
        dt = float((t[-1] - t[0]) / (step[-1] - step[0]))
        g_of = dict(zip(step.tolist(), gam.tolist()))
        z1 = []
        for g in f["contacts/frames"].values():
            if not G0 <= g_of.get(int(g.attrs["step"]), -1) <= G1:
                continue
            N = g["impulse"][()][:, 0]
            w = g["body_j"][()] < 0
            on = N > 0
            z1.append((2 * np.sum(on & ~w) + np.sum(on & w)) / n)
        out["Z_step"] = float(np.mean(z1))
        sel = (gam >= G0) & (gam <= G1)
        fy = np.abs(o["walls/top/force/value"][()][:, 1])[sel]
        k = int(round(5e-3 / dt))
        m = fy[: len(fy) // k * k].reshape(-1, k).mean(1)
        out["dF_5ms"] = float(np.sqrt(np.mean(np.diff(m) ** 2)) / m.mean())
        out["dF_step"] = float(np.sqrt(np.mean(np.diff(fy) ** 2)) / fy.mean())
        mu = o["shear/mu_star/value"][()]
        ms = o["shear/mu_star/step"][()]
        gm = np.array([g_of.get(s, -1) for s in ms.tolist()])
        out["mu_star"] = float(np.mean(mu[(gm >= G0) & (gm <= G1)]))
    z, fl, nu = [], [], []
    with h5py.File(an, "r") as f:
        for g in f["frames"].values():
            if not G0 <= g_of.get(int(g.attrs["step"]), -1) <= G1:
                continue
            s = g["skeleton"].attrs
            z.append(s["z"])
            fl.append(s["floating_fraction"])
            nu.append(s["nu_skeleton"])
    out.update(Z_win=float(np.mean(z)), floating=float(np.mean(fl)), nu_skel=float(np.mean(nu)),
               snapshots=len(z))
    return out


def read_runs(runs):
    """measures() of every analysed run under `runs` (seedN_dtDT), keyed (seed, dt)."""
    rows = {}
    for name in sorted(os.listdir(runs)):
        if not name.startswith("seed") or not os.path.exists(
                os.path.join(runs, name, "shear_small.analysis.h5")):
            continue
        seed, dt = name.split("_dt")
        rows[(seed, float(dt))] = measures(os.path.join(runs, name))
    return rows


def main():
    runs = sys.argv[1] if len(sys.argv) > 1 else "runs"
    rows = read_runs(runs)
    keys = ("Z_win", "floating", "nu_skel", "Z_step", "dF_5ms", "dF_step", "mu_star")
    print("| seed | dt | " + " | ".join(keys) + " |")
    print("|---|---|" + "---|" * len(keys))
    for (seed, dt), r in sorted(rows.items()):
        print(f"| {seed} | {dt:g} | " + " | ".join(f"{r[k]:.3f}" for k in keys) + " |")
    ratios = {k: [] for k in keys}
    for (seed, dt), r in rows.items():
        other = rows.get((seed, 5e-4))
        if dt == 1e-4 and other:
            for k in keys:
                ratios[k].append(r[k] / other[k])
    if ratios["Z_win"]:
        print("\nratio 1e-4 / 5e-4, mean +- standard error over %d seeds:" % len(ratios["Z_win"]))
        for k in keys:
            x = np.array(ratios[k])
            se = x.std(ddof=1) / np.sqrt(len(x)) if len(x) > 1 else float("nan")
            print(f"  {k:9s} {x.mean():.3f} +- {se:.3f}  ({', '.join(f'{v:.3f}' for v in x)})")


if __name__ == "__main__":
    main()
