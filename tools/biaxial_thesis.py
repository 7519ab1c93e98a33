#!/usr/bin/python3
"""The thesis-size biaxial test against the thesis (issue 14, part 4).

    talus prepare input/biaxial.toml            # once: prepared/biaxial.sample.h5
    /usr/bin/python3 tools/biaxial_thesis.py run [--jobs 2] [--only CASE ...] [--bin talus]
    /usr/bin/python3 tools/biaxial_thesis.py collect [--out docs/bench/biaxial_thesis] [--suffix S]
    /usr/bin/python3 tools/biaxial_thesis.py ensemble [--out docs/bench/biaxial_thesis_ensemble]
    /usr/bin/python3 tools/biaxial_thesis.py pairs [--out docs/bench/biaxial_thesis_pairs]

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

`ensemble` fits several samples together (every sample with its three pressures done);
`pairs` measures the cement's share of the peak from the `_peak` cases, the cemented and the
cohesionless material on the same sample at the same pressure (p = 1, 2, 4 MN/m, to
eps1 = 0.1), c = (sigma1_cem - sigma1_nocem) / (2 sqrt K_p), and pairs the ensemble's runs
the same way.
"""
import argparse
import csv
import json
import math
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
# Further samples (deposition seeds 2, 3, 4, each prepared like the first:
# talus prepare input/biaxial.toml --set sample.seed=N
#                                  --set sample.file=prepared/biaxial.seedN.sample.h5)
# for the sample-to-sample scatter (`collect --suffix _v2.5_sN` fits one sample; `ensemble`
# fits them together).
SEEDS = (2, 3, 4)


def seed_settings(seed):
    return {"sample.seed": seed, "sample.file": f"prepared/biaxial.seed{seed}.sample.h5"}


for _seed in SEEDS:
    for _name in FULL:
        CASES[f"{_name}_v2.5_s{_seed}"] = {**CASES[_name], **FAST, **seed_settings(_seed)}
# Checks of the residual state of the anchored membranes at p = 16 MN/m (the cheapest
# pressure): half the time step (sigma1 still averaged over 0.1 s) and a 5 times tighter
# stopping tolerance, against ch5_p16_v2.5; the second sample's three pressures
# (`collect --suffix _v2.5_s2`) for a second Mohr-Coulomb fit.
CASES["ch5_p16_v2.5_dt1e-4"] = {**CASES["ch5_p16"], **FAST, "solver.dt": 1e-4,
                                "biaxial.average_steps": 1000}
CASES["ch5_p16_v2.5_tol1e-4"] = {**CASES["ch5_p16"], **FAST, "solver.tolerance": 1e-4}
# The cement's share of the peak, paired: the cemented and the cohesionless material on the
# same sample at the same pressure, to eps1 = 0.1 (past the peak and its softening), at
# p = 1, 2, 4 MN/m (the thesis's chapter-3 pressures below its chapter-5 ones, where
# 2 c sqrt(K_p) is a larger share of sigma1). `pairs` reads them; _sN: on sample N.
PEAK = {"biaxial.axial_strain": 0.1}
for _p in (1, 2, 4):
    for _name, _mat in (("ch5", CH5), ("nocem", NOCEM)):
        CASES[f"{_name}_p{_p}_v2.5_peak"] = {**_mat, **FAST, **PEAK, "biaxial.pressure": _p * 1e6}
        for _seed in SEEDS:
            CASES[f"{_name}_p{_p}_v2.5_peak_s{_seed}"] = {
                **CASES[f"{_name}_p{_p}_v2.5_peak"], **seed_settings(_seed)}
# The thesis's own solve: the sum_n rule at 5e-4 without the residual guard (talus's default
# guard 1e-3 keeps sweeping a step whose law residual is above it), at this study's time step
# and at the thesis's (5e-5 s), against ch5_p4_v2.5_peak.
CASES["ch5_p4_v2.5_peak_noguard"] = {**CASES["ch5_p4_v2.5_peak"], "solver.residual_guard": 0.0}
CASES["ch5_p4_v2.5_peak_noguard_dt5e-5"] = {**CASES["ch5_p4_v2.5_peak_noguard"],
                                            "solver.dt": 5e-5, "biaxial.average_steps": 2000}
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


# ---- ensemble: several samples together --------------------------------------------------
# The fixed residual window in eps_q: after the softening (the mean phi of sample 1 changes by
# about 1 degree between eps_q 0.1-0.15 and 0.15-0.2) and before sample 2's upper block slid
# far along its band (after eps_q 0.25). Chosen on samples 1 and 2, before samples 3 and 4
# were run.
RESIDUAL_WINDOW = (0.15, 0.25)
EQ_BINS = (0.0, 0.02, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35)
MATERIALS = {"ch5": "cemented", "nocem": "cohesionless"}
PRESSURES = (4, 8, 16)


def sample_suffix(seed):
    return "_v2.5" if seed == 1 else f"_v2.5_s{seed}"


def fit_states(mc, runs_by_window, fields):
    """Mohr-Coulomb fits of mohr_coulomb.read_run results: the peak (default window) and the
    residual of each window, keyed "peak", "residual_<window>"; a state with fewer than two
    distinct pressures is left out."""
    fits = {}
    for w, runs in runs_by_window.items():
        for state_name in ("peak", "residual"):
            if state_name == "peak" and w != "default":
                continue
            used = [r for r in runs if r and state_name in r["states"]]
            if len({r["pressure"] for r in used}) < 2:
                continue
            fit = mc.fit_envelope([r["states"][state_name][0] for r in used],
                                  [r["states"][state_name][1] for r in used])
            key = state_name if state_name == "peak" else f"residual_{w}"
            fits[key] = {k: fit[k] for k in fields}
    return fits


def ensemble(args):
    """Per-sample and pooled Mohr-Coulomb fits of every sample with all three pressures."""
    import numpy as np
    import mohr_coulomb as mc
    samples = (1,) + SEEDS
    windows = {"default": None, "fixed": RESIDUAL_WINDOW}
    out = {"residual_window_fixed": list(RESIDUAL_WINDOW), "thesis": THESIS, "materials": {}}
    curves = []
    for mat, label in MATERIALS.items():
        per_sample, runs_by_window = [], {w: [] for w in windows}
        for seed in samples:
            cases = [f"{mat}_p{p}{sample_suffix(seed)}" for p in PRESSURES]
            sums = [summary_of(c) for c in cases]
            if not all(s and s.get("completed") for s in sums):
                continue
            entry = {"seed": seed, "runs": {}}
            # Each run's peak and residual states, the residual over each window (the fixed
            # window's from the observables; a run that ended before it has none).
            rr = {w: [mc.read_run(talus_h5.summary_path(run_file(c)), False, "thesis", window)
                      for c in cases] for w, window in windows.items()}
            for p, c, s, fixed_run in zip(PRESSURES, cases, sums, rr["fixed"]):
                eq = phi = None
                with talus_h5.open_file(run_file(c)) as f:
                    def ob(name):
                        return np.asarray(f[talus_h5.observable_path(name, "biaxial")][:])
                    shear = ob("stage") >= 1
                    eq, phi = ob("eps_q")[shear], ob("phi_deg")[shear]
                    path = talus_h5.observable_path("anchor_pull", "biaxial")
                    pull = np.asarray(f[path][:])[shear] if path in f else None  # newer runs
                bins = []
                for lo, hi in zip(EQ_BINS[:-1], EQ_BINS[1:]):
                    sel = (eq >= lo) & (eq < hi)
                    bins.append(float(phi[sel].mean()) if sel.any() else None)
                fixed = (fixed_run or {"states": {}})["states"].get("residual")
                entry["runs"][p] = {
                    "case": c, "peak_phi_deg": state(s, "peak", "phi_deg"),
                    "peak_eps_q": state(s, "peak", "eps_q"),
                    "residual_phi_deg": state(s, "residual", "phi_deg"),
                    "residual_eps_q_window": state(s, "residual", "eps_q_window"),
                    "fixed_residual_phi_deg": None if fixed is None else math.degrees(
                        math.asin((fixed[0] - fixed[1]) / (fixed[0] + fixed[1]))),
                    "psi_deg": state(s, "dilatancy", "psi_deg"),
                    "phi_bins_deg": bins, "eps_q_end": float(eq[-1]),
                    "anchor_pull_end_over_sigma1": None if pull is None else
                    float(pull[-1] / s["residual"]["sigma1"])}
                curves.append((mat, seed, p, eq, phi))
            for w in windows:
                runs_by_window[w] += rr[w]
            entry.update(fit_states(mc, rr, ("phi_deg", "c", "n")))
            per_sample.append(entry)
        if not per_sample:
            continue
        pooled = fit_states(mc, runs_by_window, ("phi_deg", "phi_err_deg", "c", "c_err", "n"))
        spread = {}
        for key in ("peak", "residual_default", "residual_fixed"):
            for field in ("phi_deg", "c"):
                v = [e[key][field] for e in per_sample if key in e and e[key][field] is not None]
                if v:
                    spread[f"{key}_{field}"] = {
                        "mean": float(np.mean(v)), "sd": float(np.std(v, ddof=1)) if len(v) > 1
                        else None, "min": float(min(v)), "max": float(max(v)), "n": len(v)}
        psi = [r["psi_deg"] for e in per_sample for r in e["runs"].values()
               if r["psi_deg"] is not None]
        spread["psi_deg"] = {"mean": float(np.mean(psi)), "sd": float(np.std(psi, ddof=1))
                             if len(psi) > 1 else None, "n": len(psi)}
        out["materials"][label] = {"samples": per_sample, "pooled": pooled, "spread": spread}
    if not out["materials"]:
        print("no sample with all three pressures completed under ./runs", file=sys.stderr)
        return 2
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out + ".json", "w") as f:
        json.dump(out, f, indent=1)
    write_ensemble_md(out, args.out + ".md")
    plot_ensemble(curves, args.out + ".png")
    print(open(args.out + ".md").read())
    return 0


def write_ensemble_md(out, path):
    fmt = lambda v, d=1: "–" if v is None or v != v else f"{v:.{d}f}"
    lo, hi = out["residual_window_fixed"]
    with open(path, "w") as f:
        f.write("Generated by `tools/biaxial_thesis.py ensemble` from the runs' summaries and "
                f"observables. Residual: `default` = the summary's (last 30 % of each test), "
                f"`fixed` = eps_q in [{lo}, {hi}].\n")
        for label, m in out["materials"].items():
            f.write(f"\n### {label}\n\n| sample | p (MN/m) | peak phi (eps_q) | residual phi "
                    "default / fixed | psi | phi over eps_q bins | anchors' pull / sigma1 at "
                    "the end |\n|---|---|---|---|---|---|---|\n")
            for e in m["samples"]:
                for p, r in e["runs"].items():
                    bins = " / ".join(fmt(b) for b in r["phi_bins_deg"])
                    pull = r["anchor_pull_end_over_sigma1"]
                    f.write(f"| {e['seed']} | {p} | {fmt(r['peak_phi_deg'])} "
                            f"({fmt(r['peak_eps_q'], 3)}) | {fmt(r['residual_phi_deg'])} / "
                            f"{fmt(r['fixed_residual_phi_deg'])} | {fmt(r['psi_deg'])} | {bins} "
                            f"| {fmt(pull and 100 * pull)} % |\n")
            f.write("\nBins: " + ", ".join(f"{a}-{b}" for a, b in zip(EQ_BINS[:-1], EQ_BINS[1:]))
                    + ".\n\n| fit | " + " | ".join(f"sample {e['seed']}" for e in m["samples"])
                    + " | mean ± sd over samples | pooled fit (all runs) | thesis |\n|---|"
                    + "---|" * (len(m["samples"]) + 3) + "\n")
            for key, field, scale, unit, ref in (
                    ("peak", "phi_deg", 1, "deg", THESIS["phi_P"]),
                    ("peak", "c", 1e3, "kN/m", THESIS["c_P"] / 1e3),
                    ("residual_default", "phi_deg", 1, "deg", THESIS["phi_R"]),
                    ("residual_default", "c", 1e3, "kN/m", THESIS["c_R"] / 1e3),
                    ("residual_fixed", "phi_deg", 1, "deg", THESIS["phi_R"]),
                    ("residual_fixed", "c", 1e3, "kN/m", THESIS["c_R"] / 1e3)):
                cells = []
                for e in m["samples"]:
                    v = (e.get(key) or {}).get(field)
                    cells.append(fmt(None if v is None else v / scale, 1 if field != "c" else 0))
                sp = m["spread"].get(f"{key}_{field}") or {}
                d = 1 if field != "c" else 0
                mean = sp.get("mean")
                sd = sp.get("sd")
                ms = ("–" if mean is None else f"{mean / scale:.{d}f} ± "
                      f"{fmt(None if sd is None else sd / scale, d)}")
                pl = m["pooled"].get(key) or {}
                err = pl.get("phi_err_deg" if field == "phi_deg" else "c_err")
                pv = pl.get(field)
                ps = ("–" if pv is None else f"{pv / scale:.{d}f} ± "
                      f"{fmt(None if err is None else err / scale, d)}")
                name = {"peak": "peak", "residual_default": "residual (default)",
                        "residual_fixed": f"residual (eps_q {lo}-{hi})"}[key]
                sym = "phi*" if field == "phi_deg" else "c"
                f.write(f"| {name} {sym} ({unit}) | " + " | ".join(cells)
                        + f" | {ms} | {ps} | {ref:g} |\n")
            psi = m["spread"]["psi_deg"]
            f.write(f"| psi (deg), all runs | | | | | {psi['mean']:.1f} ± "
                    f"{fmt(psi['sd'])} (n {psi['n']}) | | {THESIS['psi']:g} |\n"
                    if len(m["samples"]) == 4 else
                    f"\npsi over all runs: {psi['mean']:.1f} ± {fmt(psi['sd'])} deg "
                    f"(n {psi['n']}); thesis {THESIS['psi']:g}.\n")


def plot_ensemble(curves, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    mats = [m for m in MATERIALS if any(c[0] == m for c in curves)]
    fig, axes = plt.subplots(len(mats), len(PRESSURES), figsize=(13, 4 * len(mats)),
                             sharex=True, sharey=True, squeeze=False)
    colors = {1: "tab:blue", 2: "tab:orange", 3: "tab:green", 4: "tab:red"}
    for i, mat in enumerate(mats):
        for j, p in enumerate(PRESSURES):
            ax = axes[i][j]
            for m, seed, pp, eq, phi in curves:
                if m == mat and pp == p:
                    ax.plot(eq, phi, lw=0.7, color=colors.get(seed, "k"), label=f"sample {seed}")
            ax.axhline(THESIS["phi_R"], color="k", ls=":", lw=0.8)
            ax.axhline(THESIS["phi_P"], color="k", ls="--", lw=0.8)
            ax.axvspan(*RESIDUAL_WINDOW, color="0.9", zorder=0)
            ax.set_title(f"{MATERIALS[mat]}, p = {p} MN/m", fontsize=10)
            if i == len(mats) - 1:
                ax.set_xlabel("eps_q")
            if j == 0:
                ax.set_ylabel("phi (deg)")
            ax.set_ylim(0, 50)
            ax.legend(fontsize=7, loc="lower right")
    fig.suptitle("thesis-size biaxial, several samples: thesis phi*_P (dashed), phi*_R "
                 "(dotted); grey: fixed residual window", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=90)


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


# ---- pairs: the cement's share of the peak ------------------------------------------------
PAIR_PRESSURES = (1, 2, 4)


def pairs(args):
    """The cemented and the cohesionless material on the same samples (the _peak cases): per
    pressure, the cement's share of the peak, c = (sigma1_cem - sigma1_nocem) / (2 sqrt K_p)
    with K_p = (1 + sin phi) / (1 - sin phi) of the cohesionless peak (the cement taken not to
    change phi); per sample, the Mohr-Coulomb envelopes of both over p = 1, 2, 4 MN/m and the
    difference of their intercepts, which cancels the envelope's curvature common to both."""
    import numpy as np
    import mohr_coulomb as mc
    K = lambda phi: (1 + math.sin(math.radians(phi))) / (1 - math.sin(math.radians(phi)))  # noqa
    # the cement's cohesion from the peak sigma1 it adds at the cohesionless peak's K_p
    c_of = lambda dsigma1, phi_nocem: dsigma1 / (2 * math.sqrt(K(phi_nocem)))  # noqa
    samples = []
    for seed in (1,) + SEEDS:
        suffix = "_v2.5_peak" + ("" if seed == 1 else f"_s{seed}")
        rows = []
        for p in PAIR_PRESSURES:
            sc, sn = summary_of(f"ch5_p{p}{suffix}"), summary_of(f"nocem_p{p}{suffix}")
            if not (sc and sn and sc.get("completed") and sn.get("completed")):
                continue
            pc, pn = sc.get("peak"), sn.get("peak")
            if not (pc and pn):
                continue
            d = pc["sigma1"] - pn["sigma1"]
            rows.append({"p": p * 1e6, "phi_cem": pc["phi_deg"], "phi_nocem": pn["phi_deg"],
                         "sigma1_cem": pc["sigma1"], "sigma1_nocem": pn["sigma1"],
                         "sigma2": pc["sigma2"], "dsigma1": d, "c_pair": c_of(d, pn["phi_deg"]),
                         "eps_q_cem": pc["eps_q"], "eps_q_nocem": pn["eps_q"],
                         "psi_cem": (sc.get("dilatancy") or {}).get("psi_deg"),
                         "psi_nocem": (sn.get("dilatancy") or {}).get("psi_deg")})
        if not rows:
            continue
        entry = {"sample": seed, "rows": rows}
        if len(rows) >= 2:
            fits = {}
            for mat in ("cem", "nocem"):
                f = mc.fit_envelope([r[f"sigma1_{mat}"] for r in rows], [r["sigma2"] for r in rows])
                fits[mat] = {"phi_deg": f["phi_deg"], "c": f["c"]}
            fits["c_difference"] = fits["cem"]["c"] - fits["nocem"]["c"]
            entry["fits"] = fits
        samples.append(entry)
    if not samples:
        print("pairs: no finished pair of _peak runs under ./runs")
        return 1
    # The ensemble's samples (p = 4, 8, 16 MN/m, to eps1 = 0.15; peak angles only, sigma1 = K p)
    earlier = []
    if args.ensemble and os.path.exists(args.ensemble):
        ens = json.load(open(args.ensemble))["materials"]
        for sc, sn in zip(ens["cemented"]["samples"], ens["cohesionless"]["samples"]):
            for p_key in sorted(sc["runs"], key=float):
                rc, rn = sc["runs"][p_key], sn["runs"].get(p_key)
                if not rn:
                    continue
                p = float(p_key) * 1e6
                d = p * (K(rc["peak_phi_deg"]) - K(rn["peak_phi_deg"]))
                earlier.append({"sample": sc["seed"], "p": p, "phi_cem": rc["peak_phi_deg"],
                                "phi_nocem": rn["peak_phi_deg"], "dsigma1": d,
                                "c_pair": c_of(d, rn["peak_phi_deg"])})
    c_all = [r["c_pair"] for e in samples for r in e["rows"]]
    c_by_p = {p: [r["c_pair"] for e in samples for r in e["rows"] if r["p"] == p * 1e6]
              for p in PAIR_PRESSURES}
    diff = [e["fits"]["c_difference"] for e in samples if "fits" in e]

    def stats(x):
        x = np.asarray(x, float)
        if len(x) == 0:
            return None
        sd = float(x.std(ddof=1)) if len(x) > 1 else None
        return {"n": len(x), "mean": float(x.mean()), "sd": sd,
                "se": sd / math.sqrt(len(x)) if sd is not None else None}
    out = {"thesis": THESIS, "samples": samples, "ensemble_pairs": earlier,
           "c_pair_ensemble": stats([r["c_pair"] for r in earlier]),
           "c_pair_all": stats(c_all + [r["c_pair"] for r in earlier]), "c_pair": stats(c_all),
           "c_pair_by_pressure": {str(p): stats(v) for p, v in c_by_p.items()},
           "c_envelope_difference": stats(diff)}
    with open(args.out + ".json", "w") as f:
        json.dump(out, f, indent=1)
    with open(args.out + ".md", "w") as f:
        f.write("Generated by `tools/biaxial_thesis.py pairs` from the `_peak` runs (eps1 to 0.1, "
                "2.5 m/s, dt 2e-4): the cemented material of Table 5.1 and the same material "
                "without cement on the same sample at the same pressure. c per pair = "
                "(sigma1 cemented - sigma1 cohesionless) / (2 sqrt K_p), K_p of the cohesionless "
                "peak.\n\n")
        f.write("| sample | p (MN/m) | peak phi cemented (eps_q) | cohesionless (eps_q) | "
                "sigma1 cemented / cohesionless (MN/m) | difference (kN/m) | c (kN/m) | psi "
                "cemented / cohesionless |\n|---|---|---|---|---|---|---|---|\n")
        for e in samples:
            for r in e["rows"]:
                psi = (f"{r['psi_cem']:.1f} / {r['psi_nocem']:.1f}"
                       if r["psi_cem"] is not None and r["psi_nocem"] is not None else "")
                f.write(f"| {e['sample']} | {r['p'] / 1e6:g} | {r['phi_cem']:.2f} "
                        f"({r['eps_q_cem']:.3f}) | {r['phi_nocem']:.2f} ({r['eps_q_nocem']:.3f}) | "
                        f"{r['sigma1_cem'] / 1e6:.3f} / {r['sigma1_nocem'] / 1e6:.3f} | "
                        f"{r['dsigma1'] / 1e3:.0f} | {r['c_pair'] / 1e3:.0f} | {psi} |\n")
        f.write("\n| sample | envelope cemented: phi, c | cohesionless: phi, c | c difference "
                "(kN/m) |\n|---|---|---|---|\n")
        for e in samples:
            if "fits" not in e:
                continue
            ft = e["fits"]
            f.write(f"| {e['sample']} | {ft['cem']['phi_deg']:.2f}, {ft['cem']['c'] / 1e3:.0f} | "
                    f"{ft['nocem']['phi_deg']:.2f}, {ft['nocem']['c'] / 1e3:.0f} | "
                    f"{ft['c_difference'] / 1e3:.0f} |\n")
        f.write("\n")

        def line(label, st):
            if not st:
                return ""
            sd = f", sd {st['sd'] / 1e3:.0f}, se {st['se'] / 1e3:.0f}" if st["sd"] is not None else ""
            return f"- {label}: {st['mean'] / 1e3:.0f} kN/m (n {st['n']}{sd})\n"
        f.write(line("c per pair, all pressures", out["c_pair"]))
        for p in PAIR_PRESSURES:
            f.write(line(f"c per pair at p = {p} MN/m", out["c_pair_by_pressure"][str(p)]))
        f.write(line("c from the envelopes' difference, per sample", out["c_envelope_difference"]))
        if earlier:
            f.write("\nThe same pairs in the four-sample ensemble (`biaxial_thesis_ensemble.json`, "
                    "p = 4, 8, 16 MN/m, sigma1 = K_p p from its peak angles):\n\n| sample | p "
                    "(MN/m) | peak phi cemented / cohesionless | c (kN/m) |\n|---|---|---|---|\n")
            for r in earlier:
                f.write(f"| {r['sample']} | {r['p'] / 1e6:g} | {r['phi_cem']:.2f} / "
                        f"{r['phi_nocem']:.2f} | {r['c_pair'] / 1e3:.0f} |\n")
            f.write("\n")
            f.write(line("c per pair, the ensemble", out["c_pair_ensemble"]))
            f.write(line("c per pair, every pair above", out["c_pair_all"]))
        f.write(f"- thesis (Table 5.1, envelope over 4, 8, 16 MN/m): c_P = {THESIS['c_P'] / 1e3:g} "
                "kN/m\n")
    print(open(args.out + ".md").read())
    return 0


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
    e = sub.add_parser("ensemble", help="every sample with all three pressures: per-sample "
                       "and pooled Mohr-Coulomb fits, a fixed residual window, the spread")
    e.add_argument("--out", default=os.path.join(REPO, "docs", "bench",
                                                 "biaxial_thesis_ensemble"))
    q = sub.add_parser("pairs", help="the cement's share of the peak: cemented against "
                       "cohesionless on the same samples (the _peak cases)")
    q.add_argument("--out", default=os.path.join(REPO, "docs", "bench", "biaxial_thesis_pairs"))
    q.add_argument("--ensemble", default=os.path.join(REPO, "docs", "bench",
                                                      "biaxial_thesis_ensemble.json"),
                   help="also pair the cemented and cohesionless runs of this ensemble")
    a = ap.parse_args()
    if a.what == "pairs":
        return pairs(a)
    if a.what == "ensemble":
        return ensemble(a)
    if a.what == "run":
        unknown = [c for c in (a.only or []) if c not in CASES]
        if unknown:
            ap.error(f"unknown case(s) {unknown}; cases: {', '.join(CASES)}")
        return run(a)
    return collect(a)


if __name__ == "__main__":
    sys.exit(main())
