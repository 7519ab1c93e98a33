#!/usr/bin/python3
"""Work-precision study of the contact solvers on saved one-step problems (issue 6).

For every problem OUT_PROBLEMS/<name>.problem.h5 (tools/make_problems.sh makes them):
  1. a reference: fixed-order NLGS run to a contact-law residual of 1e-10 or the reference
     time budget, saved as <name>.ref.h5;
  2. traces of error against solver time and iterations, against that reference, for the
     serial NLGS (fixed order, shuffled order, over-relaxed), the parallel DDM-NLGS on 2 and
     4 ranks and the PETSc/Tao solver (talus solve --trace);
  3. the frictionless version of the problem solved by NLGS and by Tao (bound-constrained
     QP) at 1 and 2 ranks: the two independent solutions must agree;
then writes OUT/<name>/*.csv, OUT/work_precision.json, the plots OUT/work_precision_<name>.png
and the tables OUT/work_precision.md (time to reach 1e-3, 1e-4, 1e-6; what each stopping
criterion guarantees).

Usage: /usr/bin/python3 tools/work_precision.py [--problems DIR] [--out DIR] [--build DIR]
          [--budget S] [--ref-budget S] [--only NAME,...] [--plots-only] [--add-tresca]
          [--sweep-timing]
--only reruns some problems and keeps the others' results in the JSON.
"""
import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import talus_h5  # noqa: E402
# Where the solve starts: the saved warm start for the problems of a running test; the
# settled column is at rest, its warm start is already the solution, so it starts cold.
START = {"column": "cold"}
LEVELS = [1e-3, 1e-4, 1e-6]


def env():
    e = dict(os.environ)
    e.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
             OMPI_MCA_rmaps_base_oversubscribe="1")
    return e


def run(cmd):
    print("+", " ".join(cmd), flush=True)
    r = subprocess.run(cmd, env=env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    sys.stdout.write(r.stdout)
    if r.returncode != 0:
        raise SystemExit(f"work_precision: command failed ({r.returncode}): {' '.join(cmd)}")
    return r.stdout


def solve(talus, ranks, problem, args):
    cmd = ([talus] if ranks == 1 else
           ["mpiexec", "-n", str(ranks), "--bind-to", "none", talus]) + ["solve", problem] + args
    return run(cmd)


def read_trace(path):
    return talus_h5.read_trace(path)


def time_to(trace, key, level):
    """Solver time at the first point where trace[key] <= level (None if never)."""
    hit = np.nonzero(trace[key] <= level)[0]
    return float(trace["seconds"][hit[0]]) if hit.size else None


def methods(budget):
    common = ["--tolerance", "1e-10", "--max-seconds", str(budget), "--max-iterations", "50000000"]
    return [
        ("nlgs", 1, ["--method", "nlgs"] + common),
        ("shuffled", 1, ["--method", "shuffled", "--seed", "1"] + common),
        ("relaxed-1.3", 1, ["--method", "relaxed", "--omega", "1.3"] + common),
        ("ddm-2", 2, ["--method", "nlgs", "--label", "ddm-2"] + common),
        ("ddm-4", 4, ["--method", "nlgs", "--label", "ddm-4"] + common),
        ("tao-tron", 1, ["--method", "tao", "--tao-type", "tron"] + common),
    ]


def study(talus, name, problem, out, budget, ref_budget):
    d = os.path.join(out, name)
    os.makedirs(d, exist_ok=True)
    start = ["--start", START.get(name, "warm")]
    ref = os.path.join(d, "reference.h5")
    t0 = time.time()
    solve(talus, 1, problem, ["--method", "nlgs", "--tolerance", "1e-10", "--max-seconds",
                              str(ref_budget), "--max-iterations", "500000000", "--save-solution",
                              ref, "--trace", os.path.join(d, "reference.csv"), "--label",
                              "reference", "--overwrite", "-q"] + start)
    ref_trace = read_trace(os.path.join(d, "reference.csv"))
    res = {"problem": name, "start": START.get(name, "warm"),
           "reference": {"method": "nlgs fixed order",
                         "sweeps": int(ref_trace["iteration"][-1]),
                         "seconds": float(ref_trace["seconds"][-1]),
                         "residual": float(ref_trace["residual"][-1])},
           "methods": {}}
    for label, ranks, args in methods(budget):
        csvp = os.path.join(d, f"{label}.csv")
        solve(talus, ranks, problem, args + ["--reference", ref, "--trace", csvp, "--label", label,
                                             "--overwrite", "-q"] + start)
        t = read_trace(csvp)
        res["methods"][label] = {
            "ranks": ranks,
            "iterations": int(t["iteration"][-1]),
            "seconds": float(t["seconds"][-1]),
            "final": {k: float(t[k][-1]) for k in ("impulse_error", "velocity_error", "residual")},
            "time_to_velocity_error": {str(l): time_to(t, "velocity_error", l) for l in LEVELS},
            "time_to_impulse_error": {str(l): time_to(t, "impulse_error", l) for l in LEVELS},
            "time_to_residual": {str(l): time_to(t, "residual", l) for l in LEVELS},
        }
    # What the stopping criteria guarantee: on the fixed-order trace, the errors at the first
    # sweep where each criterion falls below its threshold.
    t = read_trace(os.path.join(d, "nlgs.csv"))
    crit = []
    for key, level in (("sum_n", 5e-3), ("sum_n", 1e-4), ("sum_n", 1e-5), ("quad", 1e-4),
                       ("quad", 1e-6), ("residual", 1e-4), ("residual", 1e-6)):
        hit = np.nonzero(t[key] <= level)[0]
        if hit.size == 0:
            crit.append({"criterion": key, "threshold": level, "reached": False})
            continue
        k = hit[0]
        crit.append({"criterion": key, "threshold": level, "reached": True,
                     "sweeps": int(t["iteration"][k]), "seconds": float(t["seconds"][k]),
                     "impulse_error": float(t["impulse_error"][k]),
                     "velocity_error": float(t["velocity_error"][k]),
                     "residual": float(t["residual"][k])})
    res["criteria"] = crit
    # Frictionless version: NLGS and Tao, two independent solutions of one BQP.
    fl = {}
    fref = os.path.join(d, "frictionless_ref.h5")
    solve(talus, 1, problem, ["--frictionless", "--method", "nlgs", "--tolerance", "1e-10",
                              "--max-seconds", str(ref_budget), "--max-iterations", "500000000",
                              "--save-solution", fref, "--trace",
                              os.path.join(d, "frictionless_nlgs.csv"), "--overwrite", "-q"] + start)
    ft = read_trace(os.path.join(d, "frictionless_nlgs.csv"))
    fl["nlgs"] = {"sweeps": int(ft["iteration"][-1]), "seconds": float(ft["seconds"][-1]),
                  "residual": float(ft["residual"][-1])}
    for ranks in (1, 2):
        csvp = os.path.join(d, f"frictionless_tao_{ranks}.csv")
        solve(talus, ranks, problem, ["--frictionless", "--method", "tao", "--tolerance", "1e-12",
                                      "--max-seconds", str(budget), "--reference", fref,
                                      "--trace", csvp, "--overwrite", "-q"] + start)
        tt = read_trace(csvp)
        fl[f"tao_{ranks}"] = {"iterations": int(tt["iteration"][-1]),
                              "seconds": float(tt["seconds"][-1]),
                              "residual": float(tt["residual"][-1]),
                              "impulse_difference": float(tt["impulse_error"][-1]),
                              "velocity_difference": float(tt["velocity_error"][-1])}
    res["frictionless"] = fl
    res["tresca_check"] = tresca_check(talus, name, problem, out, budget)
    res["wall_seconds"] = time.time() - t0
    return res


# The Tresca check's Tao types and their tolerances on the QP's natural-map residual: BLMVM
# (first order) and BQPIP (interior point with exact Newton solves, which reaches round-off).
TRESCA_TYPES = (("blmvm", "1e-12"), ("bqpip", "1e-13"))


def tresca_check(talus, name, problem, out, budget):
    """Tao on the one Tresca QP whose bounds come from the NLGS reference's normal impulses:
    if the reference solves the Coulomb problem, this QP has the same velocities (it is
    strictly convex in them). BLMVM and BQPIP, at 1 and 2 ranks."""
    d = os.path.join(out, name)
    ref = os.path.join(d, "reference.h5")
    start = ["--start", START.get(name, "warm")]
    chk = {}
    for tao_type, tol in TRESCA_TYPES:
        for ranks in (1, 2):
            csvp = os.path.join(d, f"tresca_check_{tao_type}_{ranks}.csv")
            solve(talus, ranks, problem, ["--method", "tao", "--tao-type", tao_type,
                                          "--tresca-bounds", ref, "--reference", ref,
                                          "--tolerance", tol, "--max-seconds", str(2 * budget),
                                          "--trace", csvp, "--overwrite", "-q"] + start)
            t = read_trace(csvp)
            chk[f"{tao_type}_{ranks}"] = {"iterations": int(t["iteration"][-1]),
                                          "seconds": float(t["seconds"][-1]),
                                          "velocity_difference": float(t["velocity_error"][-1]),
                                          "impulse_difference": float(t["impulse_error"][-1])}
    return chk


def plot(out, name):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    d = os.path.join(out, name)
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    for label in [m[0] for m in methods(1)]:
        p = os.path.join(d, f"{label}.csv")
        if not os.path.exists(p):
            continue
        t = read_trace(p)
        ok = t["seconds"] > 0
        ax[0, 0].loglog(t["seconds"][ok], t["velocity_error"][ok], label=label)
        ax[0, 1].loglog(t["seconds"][ok], t["impulse_error"][ok], label=label)
        ax[1, 0].loglog(t["seconds"][ok], t["residual"][ok], label=label)
        ax[1, 1].loglog(t["iteration"], t["velocity_error"], label=label)
    titles = [("solver time (s)", "velocity error |v - v*|_M / |v* - v_free|_M"),
              ("solver time (s)", "impulse error |r - r*| / |r*|"),
              ("solver time (s)", "contact-law residual"),
              ("sweeps (Tao: inner iterations)", "velocity error")]
    for a, (xl, yl) in zip(ax.flat, titles):
        a.set_xlabel(xl)
        a.set_ylabel(yl)
        a.grid(True, which="both", alpha=0.3)
    ax[0, 0].legend(fontsize=8)
    fig.suptitle(f"work-precision: {name} problem (reference: fixed-order NLGS)")
    fig.tight_layout()
    path = os.path.join(out, f"work_precision_{name}.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def fmt(x):
    return "—" if x is None else (f"{x:.3g}")


def tables(results):
    lines = []
    for r in results:
        ref = r["reference"]
        lines.append(f"### {r['problem']} ({r['start']} start)\n")
        lines.append(f"Reference: fixed-order NLGS, {ref['sweeps']} sweeps in {ref['seconds']:.1f} s, "
                     f"residual {ref['residual']:.2e}. Errors below about ten times the reference's "
                     "own error are not resolved.\n")
        lines.append("| method | ranks | velocity error 1e-3 / 1e-4 / 1e-6 (s) | "
                     "impulse error 1e-3 / 1e-4 / 1e-6 (s) | residual 1e-3 / 1e-4 / 1e-6 (s) | "
                     "final velocity error | final residual |")
        lines.append("|---|---|---|---|---|---|---|")
        for label, m in r["methods"].items():
            tv = " / ".join(fmt(m["time_to_velocity_error"][str(l)]) for l in LEVELS)
            ti = " / ".join(fmt(m["time_to_impulse_error"][str(l)]) for l in LEVELS)
            tr = " / ".join(fmt(m["time_to_residual"][str(l)]) for l in LEVELS)
            lines.append(f"| {label} | {m['ranks']} | {tv} | {ti} | {tr} | "
                         f"{m['final']['velocity_error']:.2e} | {m['final']['residual']:.2e} |")
        lines.append("")
        lines.append("What the stopping criteria guarantee (fixed-order NLGS, first sweep below "
                     "the threshold):\n")
        lines.append("| criterion | threshold | sweeps | velocity error | impulse error | residual |")
        lines.append("|---|---|---|---|---|---|")
        for c in r["criteria"]:
            if not c["reached"]:
                lines.append(f"| {c['criterion']} | {c['threshold']:g} | not reached | | | |")
            else:
                lines.append(f"| {c['criterion']} | {c['threshold']:g} | {c['sweeps']} | "
                             f"{c['velocity_error']:.2e} | {c['impulse_error']:.2e} | "
                             f"{c['residual']:.2e} |")
        fl = r["frictionless"]
        lines.append("")
        lines.append(f"Frictionless version: NLGS {fl['nlgs']['sweeps']} sweeps, "
                     f"{fl['nlgs']['seconds']:.3g} s, residual {fl['nlgs']['residual']:.1e}; "
                     + "; ".join(f"Tao TRON on {k[-1]} rank(s): {v['iterations']} iterations, "
                                 f"{v['seconds']:.3g} s, residual {v['residual']:.1e}, differs from "
                                 f"NLGS by {v['impulse_difference']:.1e} (impulses) and "
                                 f"{v['velocity_difference']:.1e} (velocities)"
                                 for k, v in fl.items() if k.startswith("tao")) + ".\n")
        if "tresca_check" in r:
            # Keys "<type>_<ranks>"; "tao_<ranks>" in results written before BQPIP was added.
            lines.append("Tresca check (Tao on the QP with the reference's normal impulses as "
                         "bounds; same velocities if the reference is a Coulomb solution): "
                         + "; ".join(f"{k.rsplit('_', 1)[0].replace('tao', 'blmvm').upper()} on "
                                     f"{k[-1]} rank(s): velocities differ by "
                                     f"{v['velocity_difference']:.1e}, impulses by "
                                     f"{v['impulse_difference']:.1e} ({v['iterations']} iterations, "
                                     f"{v['seconds']:.3g} s)"
                                     for k, v in r["tresca_check"].items()) + ".\n")
    return "\n".join(lines)


def sweep_timing(talus, problems, out, reps=3):
    """Time per sweep of the serial NLGS and of the DDM-NLGS on 2 ranks, alternated, a fixed
    number of sweeps each (no convergence stop): medians over `reps` and the per-sweep
    parallel efficiency t1 / (2 t2)."""
    rows = []
    for name in ("biaxial", "shear", "column"):
        p = os.path.join(problems, f"{name}.problem.h5")
        if not os.path.exists(p):
            continue
        n = 20000
        times = {1: [], 2: []}
        for _ in range(reps):
            for ranks in (1, 2):
                csvp = os.path.join(out, f"timing_{name}_{ranks}.csv")
                solve(talus, ranks, p, ["--tolerance", "1e-30", "--max-iterations", str(n),
                                        "--sample-growth", "1000", "--trace", csvp, "--overwrite",
                                        "-q", "--start", START.get(name, "warm")])
                t = read_trace(csvp)
                times[ranks].append(float(t["seconds"][-1]) / float(t["iteration"][-1]))
                os.remove(csvp)
        m1, m2 = float(np.median(times[1])), float(np.median(times[2]))
        rows.append({"problem": name, "sweeps": n, "us_per_sweep_1": 1e6 * m1,
                     "us_per_sweep_2": 1e6 * m2, "runs_1": times[1], "runs_2": times[2],
                     "efficiency_per_sweep": m1 / (2 * m2)})
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--problems", default=os.path.join(ROOT, "out", "problems"))
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "bench"))
    ap.add_argument("--build", default=os.path.join(ROOT, "build", "release"))
    ap.add_argument("--budget", type=float, default=20.0, help="solver seconds per traced run")
    ap.add_argument("--ref-budget", type=float, default=240.0,
                    help="solver seconds of a reference (the biaxial one needs about 160 s here)")
    ap.add_argument("--only", default="", help="comma list of problem names")
    ap.add_argument("--plots-only", action="store_true")
    ap.add_argument("--sweep-timing", action="store_true",
                    help="only time the serial and 2-rank sweeps (docs/bench/problem_sweeps.json)")
    ap.add_argument("--add-tresca", action="store_true",
                    help="run only the Tresca checks and add them to the existing JSON")
    a = ap.parse_args()
    talus = os.path.join(a.build, "talus")
    names = [n for n in ("biaxial", "shear", "column")
             if not a.only or n in a.only.split(",")]
    out = os.path.join(a.out, "work_precision")
    os.makedirs(out, exist_ok=True)
    jpath = os.path.join(a.out, "work_precision.json")
    results = []
    if a.sweep_timing:
        rows = sweep_timing(talus, a.problems, out)
        meta = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                "loadavg_start": os.getloadavg()[0]}
        json.dump({"meta": meta, "rows": rows}, open(os.path.join(a.out, "problem_sweeps.json"), "w"),
                  indent=1)
        print("| problem | serial µs/sweep | 2 ranks µs/sweep | efficiency per sweep |")
        print("|---|---|---|---|")
        for r in rows:
            print(f"| {r['problem']} | {r['us_per_sweep_1']:.1f} | {r['us_per_sweep_2']:.1f} | "
                  f"{r['efficiency_per_sweep']:.2f} |")
        return
    if a.plots_only:
        results = json.load(open(jpath))["results"]
    elif a.add_tresca:
        data = json.load(open(jpath))
        results = data["results"]
        for r in results:
            p = os.path.join(a.problems, f"{r['problem']}.problem.h5")
            r["tresca_check"] = tresca_check(talus, r["problem"], p, out, a.budget)
        json.dump(data, open(jpath, "w"), indent=1)
    else:
        if not os.path.exists(talus):
            raise SystemExit(f"work_precision: {talus} not found; build first (cmake --preset release)")
        for n in names:
            p = os.path.join(a.problems, f"{n}.problem.h5")
            if not os.path.exists(p):
                raise SystemExit(f"work_precision: {p} not found; run tools/make_problems.sh first")
            results.append(study(talus, n, p, out, a.budget, a.ref_budget))
        git = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"],
                             stdout=subprocess.PIPE, text=True).stdout.strip()
        meta = {"git": git, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                "loadavg_start": os.getloadavg()[0], "nproc": os.cpu_count(),
                "budget_s": a.budget, "ref_budget_s": a.ref_budget}
        if a.only and os.path.exists(jpath):
            # A partial rerun keeps the other problems' results (and says so in the metadata).
            old = json.load(open(jpath))
            kept = [r for r in old["results"] if r["problem"] not in names]
            meta["kept_from"] = {r["problem"]: old["meta"] for r in kept}
            results = sorted(kept + results, key=lambda r: ("biaxial", "shear", "column").index(r["problem"]))
        json.dump({"meta": meta, "results": results}, open(jpath, "w"), indent=1)
    for r in results:
        print("plot:", plot(out, r["problem"]))
    md = tables(results)
    open(os.path.join(a.out, "work_precision.md"), "w").write(md + "\n")
    print(md)


if __name__ == "__main__":
    main()
