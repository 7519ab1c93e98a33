#!/usr/bin/python3
"""Issue 14, part 5: the windowed measures of tools/shear_dt_study.py's kept runs
(runs/seedN_dtDT, gamma in [0.2, 0.5]) at every time step present, per seed, and the ratios of
each time step's value to the finest one's, mean +- standard error over the seeds that have
both (the measures are those of ../2026-12-24-shear-force-windows/paired.py).

    dt_ratios.py [runs] [--json out.json]
"""
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..",
                                "2026-12-24-shear-force-windows"))
import paired  # noqa: E402

KEYS = ("Z_win", "floating", "nu_skel", "Z_step", "dF_5ms", "dF_step", "mu_star")


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    runs = args[0] if args else "runs"
    out_json = sys.argv[sys.argv.index("--json") + 1] if "--json" in sys.argv else None
    rows = paired.read_runs(runs)
    dts = sorted({dt for _, dt in rows})
    fine = dts[0]
    print("| seed | dt | " + " | ".join(KEYS) + " |")
    print("|---|---|" + "---|" * len(KEYS))
    for (seed, dt), r in sorted(rows.items(), key=lambda kv: (int(kv[0][0][4:]), kv[0][1])):
        print(f"| {seed} | {dt:g} | " + " | ".join(f"{r[k]:.3f}" for k in KEYS) + " |")
    summary = {}
    for dt in dts[1:]:
        seeds = sorted({s for s, d in rows if d == dt and (s, fine) in rows})
        print(f"\nratio dt {dt:g} / {fine:g}, mean +- standard error over {len(seeds)} seeds:")
        summary[f"{dt:g}/{fine:g}"] = {}
        for k in KEYS:
            x = np.array([rows[(s, dt)][k] / rows[(s, fine)][k] for s in seeds])
            se = x.std(ddof=1) / np.sqrt(len(x)) if len(x) > 1 else float("nan")
            summary[f"{dt:g}/{fine:g}"][k] = {"mean": float(x.mean()), "se": float(se),
                                              "values": x.round(4).tolist()}
            print(f"  {k:9s} {x.mean():.3f} +- {se:.3f}  ({', '.join(f'{v:.3f}' for v in x)})")
    if out_json:
        with open(out_json, "w") as f:
            json.dump({"rows": [{"seed": s, "dt": d, **r} for (s, d), r in sorted(rows.items())],
                       "ratios": summary}, f, indent=1)


if __name__ == "__main__":
    main()
