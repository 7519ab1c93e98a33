#!/usr/bin/python3
"""The small slope's water trigger against the solve's tolerance and the time step (the note
beside this folder). Reads the runs under RUNS (one folder per case, talus.h5 and
talus.summary.json) and writes cases.json, cases.md and creep.png here.

    collect.py RUNS
"""
import json
import math
import os
import sys

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

# case folder: (scene, tolerance, avalanche tolerance, dt)
CASES = {
    "tol1e-3": ("cemented SR", 1e-3, None, 2e-3),
    "ref": ("cemented SR", 1e-4, None, 2e-3),
    "tol3e-5": ("cemented SR", 3e-5, None, 2e-3),
    "tol1e-5": ("cemented SR", 1e-5, None, 2e-3),
    "t5_60": ("cemented SR", 1e-5, None, 2e-3),
    "t6_40": ("cemented SR", 1e-6, None, 2e-3),
    "t7_40": ("cemented SR", 1e-7, None, 2e-3),
    "dt1e-3_t5": ("cemented SR", 1e-5, None, 1e-3),
    "srf_t4": ("SR residual", 1e-4, None, 2e-3),
    "srf_t4n": ("SR residual", 1e-4, None, 2e-3),
    "srf_t5": ("SR residual", 1e-5, None, 2e-3),
    "srf_t5n": ("SR residual", 1e-5, None, 2e-3),
    "srf_t6": ("SR residual", 1e-6, None, 2e-3),
    "srf_t7": ("SR residual", 1e-7, None, 2e-3),
    "srf_dt1e-3": ("SR residual", 1e-6, None, 1e-3),
    "srfA4": ("SR residual", 1e-6, 1e-4, 2e-3),
    "srfA3": ("SR residual", 1e-6, 1e-3, 2e-3),
}


def series(f, name):
    g = f["observables"]
    for part in name.split("/"):
        g = g[part]
    return g["time"][()], g["value"][()]


def row(runs, case):
    d = os.path.join(runs, case)
    scene, tol, tol_av, dt = CASES[case]
    with open(os.path.join(d, "talus.summary.json")) as fh:
        s = json.load(fh)
    with h5py.File(os.path.join(d, "talus.h5"), "r") as f:
        t, vm = series(f, "landslide/v_mean")
        _, hw = series(f, "landslide/water_level")
        _, intact = series(f, "bonds_intact")
        _, sweeps = series(f, "sweeps")
        _, conv = series(f, "converged")
        _, wall = series(f, "wall_seconds")
        tf = s.get("failure_time")
        i_f = int(np.searchsorted(t, tf)) if tf is not None else len(t) - 1
        r = {
            "case": case, "scene": scene, "tolerance": tol, "avalanche_tolerance": tol_av,
            "dt": dt, "t_end": float(t[-1]), "completed": bool(s.get("completed")),
            "command": s.get("command_line"), "version": s.get("talus_version"),
            "failure_time": tf, "failure_water_level": s.get("failure_water_level"),
            "h_w_end": float(hw[-1]),
            "bonds_broken_before_failure": int(intact[0] - intact[i_f]),
            "v_mean_at": {f"{h:g}": float(vm[min(int(np.searchsorted(hw, h)), len(vm) - 1)])
                          for h in (2, 4, 6, 8, 10, 12) if hw[-1] >= h},
            "sweeps_per_step_static": float(np.mean(sweeps[:i_f + 1])),
            "sweeps_per_step_after": float(np.mean(sweeps[i_f + 1:])) if i_f + 1 < len(t)
            else None,
            "non_converged_steps": int(np.sum(conv == 0)),
            "wall_seconds": float(np.sum(wall)),
            "peak_max_speed": s.get("peak_max_speed"), "run_out": s.get("run_out"),
            "deposit_time": s.get("deposit_time"),
        }
        r["_curve"] = (hw, vm)
    return r


def fmt(x, spec="{:.3g}"):
    return "–" if x is None else spec.format(x)


def main():
    runs = sys.argv[1]
    rows = [row(runs, c) for c in CASES if os.path.exists(os.path.join(runs, c,
                                                                       "talus.summary.json"))]
    with open(os.path.join(HERE, "cases.json"), "w") as fh:
        json.dump([{k: v for k, v in r.items() if not k.startswith("_")} for r in rows], fh,
                  indent=1)
    lines = ["| case | SR | tolerance (after failure) | Δt | failure h_w (m) | t_f (s) | "
             "bonds broken by t_f (or the end) | v_mean at h_w 6 m (m/s) | sweeps/step before, after | "
             "non-conv. | ran to (s) | run-out (m) |", "|" + "---|" * 12]
    for r in rows:
        tol = f"{r['tolerance']:g}" + (f" ({r['avalanche_tolerance']:g})"
                                       if r["avalanche_tolerance"] else "")
        lines.append(
            f"| {r['case']} | {r['scene']} | {tol} | {r['dt']:g} | "
            f"{fmt(r['failure_water_level'], '{:.3f}')} | {fmt(r['failure_time'], '{:.3f}')} | "
            f"{r['bonds_broken_before_failure']} | {fmt(r['v_mean_at'].get('6'), '{:.2e}')} | "
            f"{r['sweeps_per_step_static']:.0f}, {fmt(r['sweeps_per_step_after'], '{:.0f}')} | "
            f"{r['non_converged_steps']} | {r['t_end']:.1f} | {fmt(r['run_out'], '{:.3g}')} |")
    with open(os.path.join(HERE, "cases.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for ax, scene in zip(axes, ("cemented SR", "SR residual")):
        for r in rows:
            if r["scene"] != scene or r["case"] in ("t5_60", "srf_t4", "srf_t5"):
                continue
            hw, vm = r["_curve"]
            ax.semilogy(hw, np.maximum(vm, 1e-9), lw=0.8,
                        label=f"tol {r['tolerance']:g}" +
                        (f" then {r['avalanche_tolerance']:g}" if r["avalanche_tolerance"] else "")
                        + f", Δt {r['dt']:g}")
        ax.axhline(0.0428, color="k", ls=":", lw=0.8)
        ax.set_xlabel("water level h_w (m above SR)")
        ax.set_title(f"small slope, {scene}")
        ax.set_ylim(1e-7, 30)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("mass-weighted mean speed (m/s)")
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "creep.png"), dpi=110)


if __name__ == "__main__":
    main()
