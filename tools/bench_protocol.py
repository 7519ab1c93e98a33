#!/usr/bin/python3
"""Tables a protocol benchmark (tools/bench_protocol.sh biaxial|shear) and projects
the thesis's costs.

    bench_protocol.py RUNS.csv --kind biaxial|shear --short S --long L --sample SAMPLE.h5 \
        --scene SCENE.toml -o PREFIX

RUNS.csv lists the runs (ranks, rep, h5). From each run's observables/wall_seconds (the
wall-clock time after every step) the time per step over a window of steps is
(t[b] - t[a]) / (b - a); medians over the repetitions. Two windows:
  matched: steps 2-20, where the 1- and 2-rank runs still do the same number of sweeps
           (checked and printed): the parallel speed-up and efficiency at equal work;
  shear:   steps S-L (shear stage): time per step, sweeps and contacts, the throughput in
           contact updates per second, and the projections below.
Projections, from the scene's wall speed v, ramp_time and dt and the sample's height H0: the
top wall travels D = axial_strain H0 (biaxial) or gamma H0 (shear), so
  steps per unit of strain at full speed = H0 / (v dt) (quoted per 1 % of eps1 for the
  biaxial test, per unit gamma for the shear test);
  steps of one run = ramp_time / dt + (D - v ramp_time / 2) / (v dt)
  (a biaxial confinement is left out); core-hours = steps x time per step x ranks / 3600;
  the study = 630 (biaxial) or 168 (shear) runs. Writes PREFIX.json and PREFIX.csv.
"""
import argparse
import csv
import json
import os
import statistics
import sys
import tomllib

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import talus_h5  # noqa: E402

MATCHED = (2, 20)


def window(f, a, b):
    """Time per step, mean sweeps and contacts over steps (a, b]."""
    steps = f[talus_h5.observable_path("n_contacts", part="step")][:]
    ws = f[talus_h5.observable_path("wall_seconds")][:]
    ia, ib = int(np.searchsorted(steps, a)), int(np.searchsorted(steps, b))
    sel = slice(ia + 1, ib + 1)
    return ((ws[ib] - ws[ia]) / (steps[ib] - steps[ia]),
            float(np.mean(f[talus_h5.observable_path("sweeps")][sel])),
            float(np.mean(f[talus_h5.observable_path("n_contacts")][sel])))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs")
    ap.add_argument("--kind", choices=["biaxial", "shear"], default="biaxial")
    ap.add_argument("--short", type=int, required=True)
    ap.add_argument("--long", type=int, required=True)
    ap.add_argument("--sample", required=True)
    ap.add_argument("--scene", required=True)
    ap.add_argument("-o", "--output", required=True)
    a = ap.parse_args()

    with open(a.scene, "rb") as f:
        scene = tomllib.load(f)
    solver = scene["solver"]
    dt = solver["dt"]
    if a.kind == "biaxial":
        bx = scene["biaxial"]
        v, ramp, strain = bx.get("v_max", 0.25), bx.get("ramp_time", 1.0), bx.get("axial_strain", 0.2)
        per, per_name, n_study = 0.01, "per 1 % of eps1", 630
    else:
        sh = scene["shear"]
        v, ramp, strain = sh.get("velocity", 0.2), sh.get("ramp_time", 0.1), sh.get("gamma", 5.0)
        per, per_name, n_study = 1.0, "per unit gamma", 168
    with talus_h5.open_file(a.sample) as s:
        h0 = float(s.attrs["y_top"] - s.attrs["y_floor"])
        n_disks = int(s.attrs["n_disks"])
    runs = {}
    with open(a.runs) as f:
        for r in csv.DictReader(f):
            runs.setdefault(int(r["ranks"]), []).append(r["h5"])

    steps_per_percent = per * h0 / (v * dt)
    steps_run = ramp / dt + (strain * h0 - 0.5 * v * ramp) / (v * dt)
    result = {"kind": a.kind, "per": per_name, "runs_in_study": n_study, "scene": a.scene, "n_disks": n_disks, "H0": h0, "dt": dt, "v_max": v,
              "ramp_time": ramp, "strain": strain, "steps_per_unit": steps_per_percent,
              "steps_per_run": steps_run, "matched_window": MATCHED,
              "shear_window": [a.short, a.long], "ranks": {}}
    for p, files in sorted(runs.items()):
        m, s = [], []
        for path in files:
            with talus_h5.open_file(path) as f:
                m.append(window(f, *MATCHED))
                s.append(window(f, a.short, a.long))
        t_m = statistics.median(x[0] for x in m)
        t_s = statistics.median(x[0] for x in s)
        sweeps = statistics.median(x[1] for x in s)
        contacts = statistics.median(x[2] for x in s)
        result["ranks"][str(p)] = {
            "matched_seconds_per_step": t_m, "matched_sweeps": statistics.median(x[1] for x in m),
            "shear_seconds_per_step": t_s, "shear_seconds_per_step_all": [x[0] for x in s],
            "shear_sweeps_per_step": sweeps, "contacts": contacts,
            "contact_updates_per_second": sweeps * contacts / t_s,
            "seconds_per_unit": t_s * steps_per_percent,
            "hours_per_run": t_s * steps_run / 3600, "core_hours_per_run": t_s * steps_run * p / 3600,
            "core_hours_study": n_study * t_s * steps_run * p / 3600,
        }
    r = result["ranks"]
    if "1" in r and "2" in r:
        result["matched_speedup_2"] = r["1"]["matched_seconds_per_step"] / r["2"]["matched_seconds_per_step"]
        result["matched_efficiency_2"] = result["matched_speedup_2"] / 2
    with open(a.output + ".json", "w") as f:
        json.dump(result, f, indent=2)
    with open(a.output + ".csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["ranks", "matched_s_per_step", "matched_sweeps", "shear_s_per_step", "shear_sweeps",
                    "contacts", "updates_per_s", "s_per_unit", "hours_per_run", "core_hours_per_run",
                    "core_hours_study"])
        for p, x in r.items():
            w.writerow([p, x["matched_seconds_per_step"], x["matched_sweeps"], x["shear_seconds_per_step"],
                        x["shear_sweeps_per_step"], x["contacts"], x["contact_updates_per_second"],
                        x["seconds_per_unit"], x["hours_per_run"], x["core_hours_per_run"],
                        x["core_hours_study"]])
    print(f"H0 = {h0:.1f} m, {steps_per_percent:.0f} steps {per_name}, {steps_run:.0f} steps per run")
    for p, x in r.items():
        print(f"{p} rank(s): matched steps {MATCHED}: {x['matched_seconds_per_step']*1e3:.1f} ms/step "
              f"({x['matched_sweeps']:.0f} sweeps); shear: {x['shear_seconds_per_step']*1e3:.1f} ms/step "
              f"({x['shear_sweeps_per_step']:.0f} sweeps, {x['contacts']:.0f} contacts, "
              f"{x['contact_updates_per_second']/1e6:.1f} M updates/s), {x['seconds_per_unit']/3600:.2f} h "
              f"{per_name}, {x['core_hours_per_run']:.0f} core-h per run, {x['core_hours_study']:.0f} core-h "
              f"for {n_study} runs")
    if "matched_efficiency_2" in result:
        print(f"matched window: speed-up on 2 ranks {result['matched_speedup_2']:.2f}, "
              f"efficiency {result['matched_efficiency_2']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
