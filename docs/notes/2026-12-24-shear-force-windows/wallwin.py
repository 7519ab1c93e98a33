#!/usr/bin/python3
"""The top wall's force fluctuation over windows of several lengths, paired runs at two time
steps (section 5 of ../2026-12-24-shear-force-windows.md).

    wallwin.py RUNS_DIR [--json OUT.json]

RUNS_DIR holds seedN_dt0.0001/ and seedN_dt0.0005/ (tools/shear_dt_study.py --keep, with
observables at every step). For each run, over gamma in [0.2, 0.5]: dF(T) = rms change of the
top wall's vertical force between consecutive means over T, over its mean (T = one step, 5, 10,
25, 50, 100 ms); and the ratio dt 1e-4 / dt 5e-4 per seed, with its mean and standard error.
"""
import glob
import json
import os
import sys

import h5py
import numpy as np

G0, G1 = 0.2, 0.5
WINDOWS = (None, 5e-3, 10e-3, 25e-3, 50e-3, 100e-3)


def fluctuation(run):
    with h5py.File(os.path.join(run, "shear_small.h5"), "r") as f:
        o = f["observables"]
        step, gam, t = (o["shear/gamma/" + k][()] for k in ("step", "value", "time"))
        dt = float((t[-1] - t[0]) / (step[-1] - step[0]))
        fy = np.abs(o["walls/top/force/value"][()][:, 1])[(gam >= G0) & (gam <= G1)]
    out = []
    for T in WINDOWS:
        k = 1 if T is None else int(round(T / dt))
        m = fy[: len(fy) // k * k].reshape(-1, k).mean(1)
        out.append(float(np.sqrt(np.mean(np.diff(m) ** 2)) / m.mean()))
    return out


def main():
    root = sys.argv[1]
    res = {os.path.basename(d): fluctuation(d) for d in sorted(glob.glob(os.path.join(root, "seed*_dt*")))}
    seeds = sorted({k.split("_")[0] for k in res})
    ratios = np.array([[a / b for a, b in zip(res[s + "_dt0.0001"], res[s + "_dt0.0005"])]
                       for s in seeds])
    names = ["step"] + ["%g ms" % (1e3 * T) for T in WINDOWS[1:]]
    print("run " + " ".join("%8s" % n for n in names))
    for k, v in res.items():
        print(k, " ".join("%8.4f" % x for x in v))
    mean, se = ratios.mean(0), ratios.std(0, ddof=1) / np.sqrt(len(seeds))
    print("ratio 1e-4/5e-4 mean +- se: " + ", ".join(
        "%s %.3f +- %.3f" % (n, m, e) for n, m, e in zip(names, mean, se)))
    if "--json" in sys.argv:
        with open(sys.argv[sys.argv.index("--json") + 1], "w") as f:
            json.dump({"windows_s": [T for T in WINDOWS], "runs": res,
                       "ratio_mean": mean.tolist(), "ratio_se": se.tolist()}, f, indent=1)


if __name__ == "__main__":
    main()
