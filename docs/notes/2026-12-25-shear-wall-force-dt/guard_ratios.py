#!/usr/bin/python3
"""The 5e-4 runs with the residual guard at 1e-4 (runsguard/) against the same seeds at 5e-5
with the scene's guard (runs/): the ratios of dt_ratios.py's measures, mean +- standard error.

    guard_ratios.py [runsguard] [runs] [--json out.json]
"""
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..",
                                "2026-12-24-shear-force-windows"))
import paired  # noqa: E402

KEYS = ("Z_win", "floating", "nu_skel", "dF_5ms", "dF_step", "mu_star")


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    guarded = args[0] if args else "runsguard"
    ref = args[1] if len(args) > 1 else "runs"
    out = {}
    for name in sorted(os.listdir(guarded)):
        seed = name.split("_dt")[0]
        a = os.path.join(guarded, name)
        b = os.path.join(ref, f"{seed}_dt5e-05")
        c = os.path.join(ref, f"{seed}_dt0.0005")
        if not all(os.path.exists(os.path.join(p, "shear_small.analysis.h5")) for p in (a, b, c)):
            continue
        out[seed] = {"guard_1e-4": paired.measures(a), "dt5e-5": paired.measures(b),
                     "default_5e-4": paired.measures(c)}
    for label, key in (("5e-4 guard 1e-4 / 5e-5", "guard_1e-4"), ("5e-4 default / 5e-5", "default_5e-4")):
        print(f"{label}, mean +- standard error over {len(out)} seeds:")
        for k in KEYS:
            x = np.array([v[key][k] / v["dt5e-5"][k] for v in out.values()])
            se = x.std(ddof=1) / np.sqrt(len(x)) if len(x) > 1 else float("nan")
            print(f"  {k:9s} {x.mean():.3f} +- {se:.3f}  ({', '.join(f'{v:.3f}' for v in x)})")
    if "--json" in sys.argv:
        with open(sys.argv[sys.argv.index("--json") + 1], "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
