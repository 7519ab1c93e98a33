#!/usr/bin/python3
"""The thesis-size biaxial test against the thesis (issue 14, part 4).

    talus prepare input/biaxial.toml            # once: prepared/biaxial.sample.h5
    /usr/bin/python3 tools/biaxial_thesis.py run [--jobs 2] [--only CASE ...] [--bin talus]
    /usr/bin/python3 tools/biaxial_thesis.py collect [--out docs/bench/biaxial_thesis] [--suffix S]

Run from the folder that holds prepared/ (the repository's root, or a scratch folder with a
link to it). `run` starts every case below that has no finished run under ./runs/CASE (one
process of one rank per case, --jobs at a time; a case whose summary says "completed" is
skipped, so the command resumes an interrupted study). Each run's command line is written to
runs/CASE/command.txt. `collect` reads the summaries and writes

  OUT.csv   one row per case: its settings, the peak, residual and dilatancy, the inertial
            number, steps, sweeps and wall time
  OUT.md    the same as a table, with the Mohr-Coulomb fits of the three cemented runs
            (tools/mohr_coulomb.py) next to the thesis's Table 5.1
  OUT.png   phi(eps_q) and eps_p(eps_q) of every case

The material is the one of thesis chapter 5 (Table 5.1): mu_s 0.3, mu_r 0.1, sigma_a 100 kN/m,
residual adhesion 25 kN/m; the thesis's biaxial tests at p = 4, 8, 16 MN/m give phi*_P 38.5,
phi*_R 26.2 degrees, c_P 88 kN/m, c_R 13 kN/m. The cohesionless sample is the same material
without cement and adhesion. Everything else is input/biaxial.toml (5000 disks, the thesis's
sample), except the wall speed and the time step: the top wall goes at 1.25 m/s after a 1 s
ramp (5 times the thesis's 0.25 m/s; inertial number below 3e-4 at p >= 4 MN/m) with
dt = 2e-4 s (the thesis: 5e-5). Check cases repeat the first 2 % of eps1 of the p = 4 MN/m
runs at the thesis's wall speed, at half the time step and with a 5 times tighter stopping
tolerance, to show that none changes the answer; one at 5 m/s with a 0.2 s ramp shows what
a too fast start does (the inertia of the ramp raises the peak).
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import time

HERE = os.getcwd()
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(REPO, "tools"))
import talus_h5  # noqa: E402
SCENE = os.path.join(REPO, "input", "biaxial.toml")

COMMON = {
    "biaxial.v_max": 1.25,
    "biaxial.ramp_time": 1.0,
    "biaxial.axial_strain": 0.15,
    "biaxial.average_steps": 1000,  # sigma1 over 0.2 s: 0.25 m of wall travel, 0.1 % of eps1
    "solver.dt": 2e-4,
    "output.frame_every": 20000,
    "output.observables_every": 100,
    "output.progress_seconds": 120.0,
}
CH5 = {"laws.0.friction": 0.3, "laws.0.rolling_friction": 0.1, "laws.0.bond_strength": 1e5,
       "laws.0.residual_adhesion": 2.5e4}
NOCEM = {"laws.0.friction": 0.3, "laws.0.rolling_friction": 0.1, "laws.0.bond_strength": 0.0,
         "laws.0.residual_adhesion": 0.0}
# The start of a test at the thesis's wall speed (0.25 m/s, ramp 1 s), to eps1 = 0.02.
THESIS_SPEED = {"biaxial.v_max": 0.25, "biaxial.axial_strain": 0.02,
                "biaxial.average_steps": 5000}
EARLY = {"biaxial.axial_strain": 0.02}

CASES = {
    "ch5_p4": {**CH5, "biaxial.pressure": 4e6},
    "ch5_p8": {**CH5, "biaxial.pressure": 8e6},
    "ch5_p16": {**CH5, "biaxial.pressure": 16e6},
    "nocem_p4": {**NOCEM, "biaxial.pressure": 4e6},
    "nocem_p8": {**NOCEM, "biaxial.pressure": 8e6},
    "nocem_p16": {**NOCEM, "biaxial.pressure": 16e6},
    # checks on the first 2 % of eps1: the thesis's wall speed, half the time step, a
    # tighter stopping rule; and a 4 times faster wall with a short ramp, which does change
    # the peak (inertia of the ramp)
    "ch5_p4_v0.25": {**CH5, "biaxial.pressure": 4e6, **THESIS_SPEED},
    "nocem_p4_v0.25": {**NOCEM, "biaxial.pressure": 4e6, **THESIS_SPEED},
    "ch5_p4_dt1e-4": {**CH5, "biaxial.pressure": 4e6, **EARLY, "solver.dt": 1e-4,
                      "biaxial.average_steps": 2000},
    "ch5_p4_tol1e-4": {**CH5, "biaxial.pressure": 4e6, **EARLY, "solver.tolerance": 1e-4},
    "ch5_p4_v5": {**CH5, "biaxial.pressure": 4e6, **EARLY, "biaxial.v_max": 5.0,
                  "biaxial.ramp_time": 0.2, "biaxial.average_steps": 250},
}
# The full tests again at 2.5 m/s (ramp 1 s): the wall speed of the thesis's own
# quasi-staticity estimate (section 3.2.3: v_wall = 1.5 <d>/s, gamma-dot 0.17/s, I between
# 3.5e-3 and 1.5e-2), which its text and Fig. 3.5 otherwise give as 0.25 m/s (0.15 <d>/s).
# `collect --suffix _v2.5` fits these six.
FAST = {"biaxial.v_max": 2.5, "biaxial.average_steps": 500}
# The six full tests, the ones the Mohr-Coulomb fits take (with a suffix: one of their sets).
FULL = ("ch5_p4", "ch5_p8", "ch5_p16", "nocem_p4", "nocem_p8", "nocem_p16")
for _name in FULL:
    CASES[_name + "_v2.5"] = {**CASES[_name], **FAST}
# The thesis's time step (5e-5 s) at 2.5 m/s over the peak (eps1 to 0.03), against the
# first 3 % of ch5_p4_v2.5.
CASES["ch5_p4_v2.5_dt5e-5"] = {**CASES["ch5_p4"], **FAST, "solver.dt": 5e-5,
                               "biaxial.axial_strain": 0.03, "biaxial.average_steps": 2000}
# A second sample (deposition seed 2, prepared like the first:
# talus prepare input/biaxial.toml --set sample.seed=2
#                                  --set sample.file=prepared/biaxial.seed2.sample.h5)
# for the sample-to-sample scatter of the peak at p = 4 MN/m.
SEED2 = {"sample.seed": 2, "sample.file": "prepared/biaxial.seed2.sample.h5"}
for _name in FULL:
    CASES[_name + "_v2.5_s2"] = {**CASES[_name], **FAST, **SEED2}
# Checks of the residual state of the anchored membranes at p = 16 MN/m (the cheapest
# pressure): half the time step (sigma1 still averaged over 0.1 s) and a 5 times tighter
# stopping tolerance, against ch5_p16_v2.5; the second sample's three pressures
# (`collect --suffix _v2.5_s2`) for a second Mohr-Coulomb fit.
CASES["ch5_p16_v2.5_dt1e-4"] = {**CASES["ch5_p16"], **FAST, "solver.dt": 1e-4,
                                "biaxial.average_steps": 1000}
CASES["ch5_p16_v2.5_tol1e-4"] = {**CASES["ch5_p16"], **FAST, "solver.tolerance": 1e-4}
THESIS = {"phi_P": 38.5, "phi_R": 26.2, "c_P": 88e3, "c_R": 13e3, "psi": 15.0}


def settings(case):
    s = dict(COMMON)
    s.update(CASES[case])
    return s


def command(case, binary):
    out = os.path.join("runs", case)
    cmd = [binary, "run", SCENE, "-o", out]
    for k, v in settings(case).items():
        cmd += ["--set", f"{k}={v}"]
    return cmd


def run_file(case):
    """The case's run file (input/biaxial.toml's output, under runs/CASE)."""
    return os.path.join(HERE, "runs", case, "biaxial.h5")


def summary_of(case):
    path = talus_h5.summary_path(run_file(case))
    if not os.path.exists(path):
        return None
    return talus_h5.read_summary(path)


def run(args):
    pending = [c for c in (args.only or CASES) if not (summary_of(c) or {}).get("completed")]
    running = []
    while pending or running:
        while pending and len(running) < args.jobs:
            case = pending.pop(0)
            os.makedirs(os.path.join("runs", case), exist_ok=True)
            cmd = command(case, args.bin)
            with open(os.path.join("runs", case, "command.txt"), "w") as f:
                f.write(" ".join(cmd) + "\n")
            log = open(os.path.join("runs", case + ".log"), "w")
            env = dict(os.environ, OMP_NUM_THREADS="1")
            print(f"{time.strftime('%H:%M:%S')} start {case}", flush=True)
            running.append((case, subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                                   env=env), time.time()))
        time.sleep(5)
        for item in list(running):
            case, p, t0 = item
            if p.poll() is None:
                continue
            running.remove(item)
            print(f"{time.strftime('%H:%M:%S')} {case}: exit {p.returncode} after "
                  f"{(time.time() - t0) / 60:.1f} min", flush=True)
    return 0


def state(s, key, field):
    st = s.get(key)
    return st.get(field) if isinstance(st, dict) else None


def collect(args):
    rows = []
    for case in CASES:
        if args.suffix and not case.endswith(args.suffix):
            continue
        s = summary_of(case)
        if s is None:
            continue
        steps = sweeps = wall = None
        try:
            import numpy as np
            with talus_h5.open_file(run_file(case)) as f:
                steps = int(f[talus_h5.observable_path("sweeps", part="step")][-1])
                sw = f[talus_h5.observable_path("sweeps")][:]
                sweeps = float(np.mean(sw))
                wall = float(f[talus_h5.observable_path("wall_seconds")][-1])
        except Exception as e:  # a run still going: no summary yet anyway
            print(f"{case}: {e}", file=sys.stderr)
        st = settings(case)
        p = s.get("parameters", {})
        rows.append({
            "case": case,
            "pressure_MN": st["biaxial.pressure"] / 1e6,
            "bond_strength_kN": st["laws.0.bond_strength"] / 1e3,
            "residual_adhesion_kN": st["laws.0.residual_adhesion"] / 1e3,
            "v_max": st["biaxial.v_max"],
            "dt": st["solver.dt"],
            "axial_strain": st["biaxial.axial_strain"],
            "completed": s.get("completed"),
            "peak_phi_deg": state(s, "peak", "phi_deg"),
            "peak_eps_q": state(s, "peak", "eps_q"),
            "peak_sigma1_MN": (state(s, "peak", "sigma1") or float("nan")) / 1e6,
            "peak_status": (s.get("peak_search") or {}).get("status"),
            "max_phi_deg": state(s, "max_phi", "phi_deg"),
            "residual_phi_deg": state(s, "residual", "phi_deg"),
            "psi_deg": state(s, "dilatancy", "psi_deg"),
            "inertial_max": s.get("inertial_number_max", p.get("inertial_number_max")),
            "steps": steps,
            "sweeps_mean": sweeps,
            "wall_hours": wall / 3600 if wall else None,
            "talus_version": s.get("talus_version"),
            "anchor_membranes": p.get("anchor_membranes", False),
        })
    if not rows:
        print("no summaries under ./runs", file=sys.stderr)
        return 2
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out + ".csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    # Mohr-Coulomb fits of the cemented and the cohesionless runs at 4, 8, 16 MN/m.
    sums = [talus_h5.summary_path(run_file(c))
            for c in (b + args.suffix for b in FULL)
            if (summary_of(c) or {}).get("completed")]
    fits = {}
    if sums:
        subprocess.run([sys.executable, os.path.join(REPO, "tools", "mohr_coulomb.py"), *sums,
                        "-o", args.out + "_mohr"], check=False)
        try:
            with open(args.out + "_mohr.json") as f:
                for g in json.load(f)["groups"]:
                    sa = g.get("parameters", {}).get("bond_strength", g.get("bond_strength"))
                    fits["cemented" if sa else "cohesionless"] = g
        except (OSError, KeyError, ValueError):
            pass
    fmt = lambda v, d=1: "–" if v is None or v != v else f"{v:.{d}f}"
    with open(args.out + ".md", "w") as f:
        f.write("| case | p (MN/m) | sigma_a (kN/m) | v (m/s) | dt (s) | eps1 | peak phi | "
                "peak eps_q | residual phi | psi | I max | steps | sweeps/step | hours |\n")
        f.write("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n")
        for r in rows:
            f.write(f"| {r['case']} | {r['pressure_MN']:g} | {r['bond_strength_kN']:g} | "
                    f"{r['v_max']:g} | {r['dt']:g} | {r['axial_strain']:g} | "
                    f"{fmt(r['peak_phi_deg'])} | {fmt(r['peak_eps_q'], 4)} | "
                    f"{fmt(r['residual_phi_deg'])} | {fmt(r['psi_deg'])} | "
                    f"{fmt(r['inertial_max'] and r['inertial_max'] * 1e3, 2)}e-3 | "
                    f"{r['steps']} | {fmt(r['sweeps_mean'])} | {fmt(r['wall_hours'], 2)} |\n")
        if fits:
            cols = [k for k in ("cemented", "cohesionless") if k in fits]
            f.write("\n| Mohr-Coulomb, p = 4, 8, 16 MN/m | " + " | ".join(f"talus, {k}" for k in cols)
                    + " | thesis (Table 5.1, cemented) |\n")
            f.write("|---|" + "---|" * len(cols) + "---|\n")
            for label, which, key, scale, ref in (
                    ("phi*_P (deg)", "peak", "phi_deg", 1, THESIS["phi_P"]),
                    ("c_P (kN/m)", "peak", "c", 1e3, THESIS["c_P"] / 1e3),
                    ("phi*_R (deg)", "residual", "phi_deg", 1, THESIS["phi_R"]),
                    ("c_R (kN/m)", "residual", "c", 1e3, THESIS["c_R"] / 1e3)):
                vals = []
                for k in cols:
                    st = fits[k].get(which) or {}
                    v, e = st.get(key), st.get(key.replace("_deg", "") + "_err_deg"
                                               if key == "phi_deg" else "c_err")
                    v = None if v is None else v / scale
                    e = None if e is None else e / scale
                    vals.append(f"{fmt(v)} ± {fmt(e)}" if e is not None else fmt(v))
                f.write(f"| {label} | " + " | ".join(vals) + f" | {ref:g} |\n")
        versions = sorted({str(r["talus_version"]) for r in rows})
        anchored = sorted({"anchored" if r["anchor_membranes"] else "free" for r in rows})
        f.write(f"\nRuns by talus {', '.join(versions)}; membrane ends {', '.join(anchored)} "
                "(`biaxial.anchor_membranes`).\n")
    plot(rows, args.out + ".png")
    print(open(args.out + ".md").read())
    return 0


def plot(rows, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 8), sharex=True)
    for r in rows:
        try:
            with talus_h5.open_file(run_file(r["case"])) as f:
                def ob(name):
                    return f[talus_h5.observable_path(name, "biaxial")][:]
                stage = ob("stage")
                sel = stage >= 1
                eq = ob("eps_q")[sel]
                a1.plot(eq, ob("phi_deg")[sel], lw=0.8, label=r["case"])
                a2.plot(eq, ob("eps_p")[sel], lw=0.8, label=r["case"])
        except (OSError, KeyError):
            continue
    a1.axhline(THESIS["phi_R"], color="k", ls=":", lw=0.8)
    a1.set_ylabel("phi (deg)")
    a2.set_ylabel("eps_p")
    a2.set_xlabel("eps_q")
    a1.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=90)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="what", required=True)
    r = sub.add_parser("run")
    r.add_argument("--jobs", type=int, default=2)
    r.add_argument("--only", nargs="*")
    r.add_argument("--bin", default=os.path.join(REPO, "build", "release", "talus"))
    c = sub.add_parser("collect")
    c.add_argument("--out", default=os.path.join(REPO, "docs", "bench", "biaxial_thesis"))
    c.add_argument("--suffix", default="",
                   help="only the cases whose name ends with this (e.g. _v2.5); the fits "
                   "take ch5_pP+SUFFIX and nocem_pP+SUFFIX")
    a = ap.parse_args()
    if a.what == "run":
        unknown = [c for c in (a.only or []) if c not in CASES]
        if unknown:
            ap.error(f"unknown case(s) {unknown}; cases: {', '.join(CASES)}")
        return run(a)
    return collect(a)


if __name__ == "__main__":
    sys.exit(main())
