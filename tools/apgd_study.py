#!/usr/bin/python3
"""APGD against NLGS on the saved one-step problems (issue 19, item 4), side by side.

For every problem OUT_PROBLEMS/<name>.problem.h5 (tools/make_problems.sh makes them):
  1. a reference: fixed-order NLGS to a contact-law residual of 1e-10 or --ref-budget seconds;
  2. --reps alternated pairs of traces (talus solve --trace): NLGS (fixed order) then APGD,
     each for --budget seconds, against that reference;
  3. the frictionless version solved by both (a unique velocity field: APGD against NLGS);
then writes OUT/<name>/*.csv, docs/bench/apgd.json, docs/bench/apgd.md and docs/bench/apgd.png:
solver seconds to reach residual 1e-3, 1e-4, 1e-6 (and 1e-8), velocity error 1e-3 and 1e-6,
the iterations there, medians over the repetitions and the per-pair ratios NLGS / APGD.
With --runs DIR it also tabulates whole runs made by tools/apgd_runs.sh (their logs).

Usage: /usr/bin/python3 tools/apgd_study.py [--problems DIR] [--out DIR] [--build DIR]
          [--budget S] [--ref-budget S] [--reps N] [--only NAME,...] [--runs DIR]
          [--tables-only]
"""
import argparse
import glob
import json
import os
import re
import statistics
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import talus_h5  # noqa: E402

START = {"column": "cold"}  # the settled column's warm start is its solution (work_precision.py)
RES_LEVELS = [1e-3, 1e-4, 1e-6, 1e-8]
VEL_LEVELS = [1e-3, 1e-6]
METHODS = ("nlgs", "apgd")


def run(cmd):
    print("+", " ".join(cmd), flush=True)
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if r.returncode != 0:
        sys.stdout.write(r.stdout)
        raise SystemExit(f"apgd_study: command failed ({r.returncode}): {' '.join(cmd)}")
    return r.stdout


def first(trace, key, level, field="seconds"):
    hit = np.nonzero(trace[key] <= level)[0]
    return float(trace[field][hit[0]]) if hit.size else None


def med(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def study(talus, name, problem, out, budget, ref_budget, reps):
    d = os.path.join(out, name)
    os.makedirs(d, exist_ok=True)
    start = ["--start", START.get(name, "warm")]
    ref = os.path.join(d, "reference.h5")
    run([talus, "solve", problem, "--method", "nlgs", "--tolerance", "1e-10", "--max-seconds",
         str(ref_budget), "--max-iterations", "500000000", "--save-solution", ref, "--trace",
         os.path.join(d, "reference.csv"), "--label", "reference", "--overwrite", "-q"] + start)
    rt = talus_h5.read_trace(os.path.join(d, "reference.csv"))
    res = {"problem": name, "start": START.get(name, "warm"),
           "reference": {"method": "nlgs fixed order", "sweeps": int(rt["iteration"][-1]),
                         "seconds": float(rt["seconds"][-1]),
                         "residual": float(rt["residual"][-1])},
           "budget_seconds": budget, "reps": reps, "methods": {m: {"runs": []} for m in METHODS}}
    common = ["--tolerance", "1e-12", "--max-seconds", str(budget), "--max-iterations",
              "500000000", "--reference", ref, "--overwrite", "-q"] + start
    for rep in range(reps):
        for m in METHODS:  # alternated: NLGS, APGD, NLGS, APGD, ...
            csvp = os.path.join(d, f"{m}_{rep}.csv")
            run([talus, "solve", problem, "--method", m, "--trace", csvp, "--label", m] + common)
            t = talus_h5.read_trace(csvp)
            res["methods"][m]["runs"].append({
                "iterations": int(t["iteration"][-1]), "seconds": float(t["seconds"][-1]),
                "final": {k: float(t[k][-1]) for k in ("residual", "velocity_error")},
                "residual": {str(l): {"seconds": first(t, "residual", l),
                                      "iterations": first(t, "residual", l, "iteration")}
                             for l in RES_LEVELS},
                "velocity_error": {str(l): {"seconds": first(t, "velocity_error", l),
                                            "iterations": first(t, "velocity_error", l,
                                                                "iteration")}
                                   for l in VEL_LEVELS}})
    for m in METHODS:
        runs = res["methods"][m]["runs"]
        res["methods"][m]["median"] = {
            kind: {str(l): {"seconds": med([r[kind][str(l)]["seconds"] for r in runs]),
                            "iterations": runs[0][kind][str(l)]["iterations"]}
                   for l in levels}
            for kind, levels in (("residual", RES_LEVELS), ("velocity_error", VEL_LEVELS))}
        res["methods"][m]["seconds_per_iteration"] = med(
            [r["seconds"] / r["iterations"] for r in runs])
    ratios = {}
    for kind, levels in (("residual", RES_LEVELS), ("velocity_error", VEL_LEVELS)):
        for l in levels:
            rs = []
            for a, b in zip(res["methods"]["nlgs"]["runs"], res["methods"]["apgd"]["runs"]):
                ta, tb = a[kind][str(l)]["seconds"], b[kind][str(l)]["seconds"]
                if ta is not None and tb is not None and tb > 0:
                    rs.append(ta / tb)
            ratios[f"{kind} {l:g}"] = med(rs)
    res["nlgs_over_apgd"] = ratios
    # Frictionless: one velocity field; APGD's against NLGS's.
    fref = os.path.join(d, "frictionless_ref.h5")
    run([talus, "solve", problem, "--frictionless", "--method", "nlgs", "--tolerance", "1e-10",
         "--max-seconds", str(ref_budget), "--max-iterations", "500000000", "--save-solution",
         fref, "--trace", os.path.join(d, "frictionless_nlgs.csv"), "--overwrite", "-q"] + start)
    run([talus, "solve", problem, "--frictionless", "--method", "apgd", "--tolerance", "1e-10",
         "--max-seconds", str(budget), "--max-iterations", "500000000", "--reference", fref,
         "--trace", os.path.join(d, "frictionless_apgd.csv"), "--overwrite", "-q"] + start)
    fl = {}
    for m in METHODS:
        t = talus_h5.read_trace(os.path.join(d, f"frictionless_{m}.csv"))
        fl[m] = {"iterations": int(t["iteration"][-1]), "seconds": float(t["seconds"][-1]),
                 "residual": float(t["residual"][-1])}
        if m == "apgd":
            fl[m]["velocity_error_to_nlgs"] = float(t["velocity_error"][-1])
    res["frictionless"] = fl
    return res


RUN_RE = re.compile(r"(\d+(?:\.\d+)?) s wall")


def whole_runs(runs_dir):
    """Whole runs of tools/apgd_runs.sh: <scene>_<method>_<rep>.log with the run's last lines."""
    out = []
    for log in sorted(glob.glob(os.path.join(runs_dir, "*.log"))):
        stem = os.path.basename(log)[:-4]
        parts = stem.split("_")
        if len(parts) < 2 or parts[1] not in METHODS:
            continue
        text = open(log).read()
        wall = RUN_RE.findall(text)
        sweeps = re.findall(r"(\d+) sweeps", text)
        nc = re.findall(r"(\d+) non-converged step\(s\), ", text) or re.findall(r"non-converged (\d+)", text)
        steps = re.findall(r"step (\d+)(?:/\d+)? ", text)
        row = {"scene": parts[0], "method": parts[1], "rep": parts[2] if len(parts) > 2 else "1",
               "wall_seconds": float(wall[-1]) if wall else None,
               "sweeps": int(sweeps[-1]) if sweeps else None,
               "non_converged": int(nc[-1]) if nc else 0, "log": os.path.relpath(log, ROOT),
               "finished": "done:" in text, "last_step": int(steps[-1]) if steps else None}
        summ = glob.glob(os.path.join(runs_dir, stem, "*.summary.json"))
        if summ:
            s = json.load(open(summ[0]))
            b = s.get("biaxial", s)
            row["summary"] = {"peak_phi_deg": (b.get("peak") or {}).get("phi_deg"),
                              "residual_phi_deg": (b.get("residual") or {}).get("phi_deg")}
        out.append(row)
    return out


def fmt(x, unit=""):
    return "—" if x is None else f"{x:.3g}{unit}"


def tables(results, runs):
    lines = ["# APGD against NLGS (issue 19, item 4)", "",
             "Written by `tools/apgd_study.py` (commands and discussion: "
             "`docs/notes/2026-12-25-apgd.md`). Solver seconds (the solver's own work, "
             "`talus solve --trace`) to the first sample below each level, medians of the "
             "alternated repetitions; the ratio is the median over the pairs of NLGS / APGD "
             "(> 1: APGD faster); iterations are sweeps (NLGS) or APGD iterations.", ""]
    for r in results:
        n, a = r["methods"]["nlgs"], r["methods"]["apgd"]
        lines += [f"## {r['problem']} ({r['start']} start; reference {r['reference']['residual']:.2e}"
                  f" after {r['reference']['sweeps']} sweeps; {r['reps']} pairs of "
                  f"{r['budget_seconds']} s)", "",
                  "| measure | NLGS s (sweeps) | APGD s (iterations) | NLGS / APGD |",
                  "|---|---|---|---|"]
        for kind, levels in (("residual", RES_LEVELS), ("velocity_error", VEL_LEVELS)):
            for l in levels:
                mn, ma = n["median"][kind][str(l)], a["median"][kind][str(l)]
                it_n = "" if mn["iterations"] is None else f" ({int(mn['iterations'])})"
                it_a = "" if ma["iterations"] is None else f" ({int(ma['iterations'])})"
                lines.append(f"| {kind.replace('_', ' ')} {l:g} | {fmt(mn['seconds'])}{it_n} | "
                             f"{fmt(ma['seconds'])}{it_a} | "
                             f"{fmt(r['nlgs_over_apgd'][f'{kind} {l:g}'])} |")
        fin_n = med([x["final"]["residual"] for x in n["runs"]])
        fin_a = med([x["final"]["residual"] for x in a["runs"]])
        fl = r["frictionless"]
        lines += ["", f"Final residual after the budget: NLGS {fin_n:.2e}, APGD {fin_a:.2e}. "
                  f"Cost per iteration: NLGS {n['seconds_per_iteration'] * 1e6:.3g} µs per sweep,"
                  f" APGD {a['seconds_per_iteration'] * 1e6:.3g} µs per iteration. "
                  f"Frictionless: NLGS {fl['nlgs']['iterations']} sweeps, "
                  f"{fl['nlgs']['seconds']:.3g} s to {fl['nlgs']['residual']:.1e}; APGD "
                  f"{fl['apgd']['iterations']} iterations, {fl['apgd']['seconds']:.3g} s to "
                  f"{fl['apgd']['residual']:.1e}, velocity {fl['apgd']['velocity_error_to_nlgs']:.1e}"
                  " from NLGS's.", ""]
    if runs:
        lines += ["## Whole runs", "", "| scene | method | rep | wall s | last step | sweeps or "
                  "iterations | non-converged steps | peak / residual φ (°) |",
                  "|---|---|---|---|---|---|---|---|"]
        for w in runs:
            sm = w.get("summary") or {}
            phi = (f"{fmt(sm.get('peak_phi_deg'))} / {fmt(sm.get('residual_phi_deg'))}"
                   if sm else "")
            done = "" if w.get("finished", True) else " (stopped)"
            lines.append(f"| {w['scene']} | {w['method']} | {w['rep']} | "
                         f"{fmt(w['wall_seconds'])}{done} | {w.get('last_step')} | {w['sweeps']} | "
                         f"{w['non_converged']} | {phi} |")
        lines.append("")
    return "\n".join(lines)


def plot(results, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(results), figsize=(5 * len(results), 4), squeeze=False)
    for ax, r in zip(axes[0], results):
        d = r["dir"]
        for m, colour in (("nlgs", "C0"), ("apgd", "C3")):
            t = talus_h5.read_trace(os.path.join(d, f"{m}_0.csv"))
            ax.loglog(np.maximum(t["seconds"], 1e-6), t["residual"], colour, label=f"{m} residual")
            ax.loglog(np.maximum(t["seconds"], 1e-6), t["velocity_error"], colour + "--",
                      label=f"{m} velocity error")
        ax.set_title(f"{r['problem']} ({r['start']} start)")
        ax.set_xlabel("solver time (s)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("relative error")
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--problems", default=os.path.join(ROOT, "out", "problems"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "apgd_study"))
    ap.add_argument("--build", default=os.path.join(ROOT, "build", "release"))
    ap.add_argument("--budget", type=float, default=4.0)
    ap.add_argument("--ref-budget", type=float, default=30.0)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--only", default="")
    ap.add_argument("--runs", default="")
    ap.add_argument("--tables-only", action="store_true",
                    help="no solves: the tables and the plot again from the JSON (and --runs)")
    ap.add_argument("--bench", default=os.path.join(ROOT, "docs", "bench"))
    a = ap.parse_args()
    talus = os.path.join(a.build, "talus")
    names = [n for n in ("biaxial", "shear", "column")
             if not a.tables_only and (not a.only or n in a.only.split(","))]
    jpath = os.path.join(a.bench, "apgd.json")
    old = json.load(open(jpath)) if os.path.exists(jpath) else {}
    results = {r["problem"]: r for r in old.get("problems", [])}
    t0 = time.time()
    for n in names:
        p = os.path.join(a.problems, f"{n}.problem.h5")
        if not os.path.exists(p):
            raise SystemExit(f"apgd_study: {p} is missing (run tools/make_problems.sh)")
        r = study(talus, n, p, a.out, a.budget, a.ref_budget, a.reps)
        r["dir"] = os.path.relpath(os.path.join(a.out, n), ROOT)
        results[n] = r
    ordered = [results[n] for n in ("biaxial", "shear", "column") if n in results]
    runs = whole_runs(a.runs) if a.runs else old.get("whole_runs", [])
    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"],
                            stdout=subprocess.PIPE, text=True).stdout.strip()
    doc = {"written": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "commit": commit,
           "load_at_start": os.getloadavg()[0], "problems": ordered, "whole_runs": runs}
    if a.tables_only:  # the solves' own date, commit and load stay
        doc.update({k: old[k] for k in ("written", "commit", "load_at_start") if k in old})
    os.makedirs(a.bench, exist_ok=True)
    with open(jpath, "w") as f:
        json.dump(doc, f, indent=1)
    with open(os.path.join(a.bench, "apgd.md"), "w") as f:
        f.write(tables(ordered, runs))
    for r in ordered:
        r["dir"] = os.path.join(ROOT, r["dir"])
    plot(ordered, os.path.join(a.bench, "apgd.png"))
    print(f"apgd_study: {len(names)} problem(s) in {time.time() - t0:.0f} s; {jpath}")


if __name__ == "__main__":
    main()
