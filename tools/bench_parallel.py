#!/usr/bin/python3
"""Reduces the runs of tools/bench_parallel.sh to docs/bench/parallel.{json,csv,png}.

usage: /usr/bin/python3 tools/bench_parallel.py MANIFEST.tsv --sample dense5000.txt
           --json OUT.json --csv OUT.csv --png OUT.png [--steps N] [--reps R]

MANIFEST.tsv (written by the shell script): ranks, rep, oversubscribed, wall_cmd_s, h5, log,
loadavg_before, loadavg_after (1-minute load average around each run).
Per run: wall time of the stepping loop (talus's "done:" line), time per step, mean sweeps
per step and contacts per step (observables/sweeps, observables/n_contacts), contact updates
per second (sum over steps of sweeps x contacts / wall time). Per rank count: medians.
Also a geometric estimate of the interface disks per rank: the sample is cut into P parts by
recursive coordinate bisection (equal disk counts, as talus's partition roughly does) and a
disk is an interface disk when it is within the alert distance of a disk of another part.
"""
import argparse
import csv
import json
import os
import platform
import re
import statistics
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import talus_h5  # noqa: E402

DONE = re.compile(r"done: (\d+) steps, (\d+) sweeps, (\d+) non-converged step\(s\), ([0-9hms.]+);")


def parse_seconds(s):
    m = re.fullmatch(r"(\d+)h(\d+)m", s)
    if m:
        return 3600 * int(m[1]) + 60 * int(m[2])
    m = re.fullmatch(r"(\d+)m(\d+)s", s)
    if m:
        return 60 * int(m[1]) + int(m[2])
    return float(s.rstrip("s"))


def read_run(row):
    log = open(row["log"]).read()
    m = DONE.search(log)
    if not m:
        sys.exit(f"bench_parallel: no 'done:' line in {row['log']}")
    steps, total_sweeps, nonconv, t = int(m[1]), int(m[2]), int(m[3]), parse_seconds(m[4])
    wall_cmd = float(row["wall_cmd_s"])
    # the "done:" time is rounded to 0.1 s below a minute and to 1 s above (< 2 % here)
    with talus_h5.Run(row["h5"]) as run:
        obs = run.observables()
        sweeps = np.asarray(obs["sweeps"].value, dtype=np.int64)
        contacts = np.asarray(obs["n_contacts"].value, dtype=np.int64)
        active = np.asarray(obs["n_active"].value, dtype=np.int64)
        kinetic = np.asarray(obs["kinetic_energy"].value, dtype=np.float64)
        build = {k: talus_h5.to_str(v) for k, v in run.file[talus_h5.BUILD].attrs.items()}
    if int(sweeps.sum()) != total_sweeps:
        print(f"warning: {row['h5']}: observables sum to {sweeps.sum()} sweeps, log says "
              f"{total_sweeps}", file=sys.stderr)
    updates = float((sweeps * contacts).sum())
    return {
        "ranks": int(row["ranks"]), "rep": int(row["rep"]),
        "oversubscribed": row["oversubscribed"] == "1",
        "steps": steps, "wall_loop_s": t, "wall_cmd_s": wall_cmd,
        "time_per_step_s": t / steps,
        "sweeps_per_step": float(sweeps.mean()),
        "sweeps_per_step_median": float(np.median(sweeps)),
        "sweeps_total": int(sweeps.sum()),
        "contacts_per_step": float(contacts.mean()),
        "active_per_step": float(active.mean()),
        "non_converged_steps": nonconv,
        "time_per_sweep_s": t / max(1, int(sweeps.sum())),
        "contact_updates_per_s": updates / t,
        "loadavg_before": float(row.get("loadavg_before") or "nan"),
        "loadavg_after": float(row.get("loadavg_after") or "nan"),
        "build": build,
        "_sweeps": sweeps, "_active": active, "_kinetic": kinetic,
    }


# ---- geometry: interface disks of a recursive-bisection partition ------------------------
def rcb(points, idx, parts, out, first):
    if parts == 1:
        out[idx] = first
        return
    p = points[idx]
    span = p.max(axis=0) - p.min(axis=0)
    axis = int(np.argmax(span))
    order = idx[np.argsort(p[:, axis], kind="stable")]
    left = parts // 2
    cut = len(order) * left // parts
    rcb(points, order[:cut], left, out, first)
    rcb(points, order[cut:], parts - left, out, first + left)


def neighbour_pairs(xy, r, reach):
    """Pairs (i, j), i < j, with gap < reach (brute force in blocks; N ~ 1e4 is fine)."""
    n = len(r)
    ii, jj = [], []
    for a in range(0, n, 512):
        b = min(n, a + 512)
        d = np.hypot(xy[a:b, None, 0] - xy[None, :, 0], xy[a:b, None, 1] - xy[None, :, 1])
        gap = d - r[a:b, None] - r[None, :]
        i, j = np.nonzero(gap < reach)
        i += a
        keep = i < j
        ii.append(i[keep]), jj.append(j[keep])
    return np.concatenate(ii), np.concatenate(jj)


def interface_model(sample):
    data = np.loadtxt(sample, usecols=(0, 1, 2), comments="#")
    xy, r = data[:, :2], data[:, 2]
    n = len(r)
    reach = 0.1 * r.min()  # talus's default alert distance
    i, j = neighbour_pairs(xy, r, reach)
    d_mean = float(2 * r.mean())
    # disks within one mean diameter of the first cut (P = 2), per metre of cut
    part = np.zeros(n, dtype=np.int64)
    rcb(xy, np.arange(n), 2, part, 0)
    span = xy.max(axis=0) - xy.min(axis=0)
    axis = int(np.argmax(span))
    x_cut = 0.5 * (xy[part == 0, axis].max() + xy[part == 1, axis].min())
    near_cut = int((np.abs(xy[:, axis] - x_cut) < d_mean).sum())
    cut_length = float(span[1 - axis])
    rows = []
    for p in (2, 4, 8, 16, 32, 64, 128, 256):
        part = np.zeros(n, dtype=np.int64)
        rcb(xy, np.arange(n), p, part, 0)
        cross = part[i] != part[j]
        iface = np.zeros(n, dtype=bool)
        iface[i[cross]] = True
        iface[j[cross]] = True
        per_rank = np.bincount(part[iface], minlength=p)
        # neighbour ranks of each rank (through contacts)
        nb = [set() for _ in range(p)]
        for a, b in zip(part[i[cross]], part[j[cross]]):
            nb[a].add(int(b)), nb[b].add(int(a))
        n_nb = [len(s) for s in nb]
        rows.append({
            "ranks": p, "disks_per_rank": n / p,
            "interface_disks_total": int(iface.sum()),
            "interface_disks_per_rank_mean": float(per_rank.mean()),
            "interface_disks_per_rank_max": int(per_rank.max()),
            "interface_contacts": int(cross.sum()),
            "neighbours_per_rank_mean": float(np.mean(n_nb)),
            "neighbours_per_rank_max": int(max(n_nb)),
            "c_mean": float(per_rank.mean() / np.sqrt(n / p)),
            "c_max": float(per_rank.max() / np.sqrt(n / p)),
        })
    # fit interface disks per rank = c sqrt(N/P) on the partitions with >= ~100 disks a rank
    fit = [row for row in rows if row["disks_per_rank"] >= 100]
    c_fit = float(np.exp(np.mean([np.log(row["c_mean"]) for row in fit])))
    return {
        "n_disks": n, "mean_diameter_m": d_mean, "alert_distance_m": reach,
        "contact_pairs": int(len(i)),
        "first_cut": {"axis": "xy"[axis], "position_m": float(x_cut), "length_m": cut_length,
                      "disks_within_one_diameter": near_cut,
                      "per_metre_of_cut": near_cut / cut_length},
        "partitions": rows,
        "c_fit": c_fit,
        "note": "interface disks per rank ~ c sqrt(N/P); a disk is an interface disk when it "
                "is within the alert distance of a disk of another part of a recursive "
                "bisection with equal disk counts",
    }


def machine():
    cpu = platform.processor()
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if line.startswith("Model name:"):
                cpu = line.split(":", 1)[1].strip()
    except OSError:
        pass
    mpi = ""
    try:
        mpi = subprocess.run(["mpiexec", "--version"], capture_output=True,
                             text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        pass
    return {"nproc": os.cpu_count(), "cpu": cpu, "kernel": platform.release(), "mpi": mpi}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("manifest")
    ap.add_argument("--sample", required=True)
    ap.add_argument("--json", required=True)
    ap.add_argument("--csv", required=True)
    ap.add_argument("--png", required=True)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--prefix", type=int, default=10, help="steps of the sweep comparison")
    a = ap.parse_args()

    with open(a.manifest) as f:
        runs = [read_run(row) for row in csv.DictReader(f, delimiter="\t")]
    ranks = sorted({r["ranks"] for r in runs})
    keys = ("wall_loop_s", "wall_cmd_s", "time_per_step_s", "sweeps_per_step",
            "contacts_per_step", "time_per_sweep_s", "contact_updates_per_s")
    med = {}
    for p in ranks:
        rs = [r for r in runs if r["ranks"] == p]
        med[p] = {k: statistics.median(r[k] for r in rs) for k in keys}
        med[p]["runs"] = len(rs)
        med[p]["oversubscribed"] = rs[0]["oversubscribed"]
        med[p]["time_per_step_min_s"] = min(r["time_per_step_s"] for r in rs)
        med[p]["time_per_step_max_s"] = max(r["time_per_step_s"] for r in rs)
    t1 = med[1]["wall_loop_s"]
    e2 = t1 / (2 * med[2]["wall_loop_s"]) if 2 in med else None
    s1 = med[1]["sweeps_per_step"]
    growth = {p: med[p]["sweeps_per_step"] / s1 - 1 for p in ranks if p > 1}
    # efficiency at equal work: time per sweep (removes the sweep growth)
    e2_sweep = (med[1]["time_per_sweep_s"] / (2 * med[2]["time_per_sweep_s"])) if 2 in med else None
    # The runs of different rank counts follow different trajectories after a few steps
    # (the sample is not at rest; the parallel runs lose kinetic energy against the serial
    # ones from step ~8 on, by more than serial runs differing by round-off do), so the mean
    # sweeps over the whole run mix solver and physics. The fair sweep comparison is over the
    # first K steps, where the trajectories are still close (n_active within 1 %; the
    # kinetic energy within 5 % is the stricter test, also reported).
    ref = next(r for r in runs if r["ranks"] == 1)
    prefix = a.prefix
    same = {}
    for p in ranks:
        r = next(r for r in runs if r["ranks"] == p)
        rel = np.abs(r["_active"] - ref["_active"]) / np.maximum(1, ref["_active"])
        bad = np.nonzero(rel > 0.01)[0]
        same[p] = int(bad[0]) if len(bad) else len(rel)
        med[p]["steps_same_trajectory"] = same[p]
        rel_ke = np.abs(r["_kinetic"] - ref["_kinetic"]) / np.maximum(1e-300, ref["_kinetic"])
        bad = np.nonzero(rel_ke > 0.05)[0]
        med[p]["steps_same_kinetic_energy"] = int(bad[0]) if len(bad) else len(rel_ke)
        med[p]["sweeps_first_steps"] = int(r["_sweeps"][:prefix].sum())
    growth_prefix = {p: med[p]["sweeps_first_steps"] / med[1]["sweeps_first_steps"] - 1
                     for p in ranks if p > 1}
    geo = interface_model(a.sample)

    result = {
        "benchmark": "talus parallel scaling, dense 5000-disk sample (input/bench/dense5000.toml)",
        "command": f"tools/bench_parallel.sh -r {a.reps} -s {a.steps}",
        "steps": a.steps, "repetitions_1_2_ranks": a.reps,
        "criterion": "sum_n", "tolerance": 1e-4, "dt": 2e-3,
        "machine": machine(),
        "build": runs[0]["build"],
        "medians": {str(p): med[p] for p in ranks},
        "E2": e2, "E2_per_sweep": e2_sweep,
        "sweep_growth_whole_run": {str(p): g for p, g in growth.items()},
        "sweep_growth_first_steps": {str(p): g for p, g in growth_prefix.items()},
        "first_steps": prefix,
        "target": {"E2_min": 0.85, "sweep_growth_max": 0.15,
                   # per step and per sweep; neither is a clean test while the serial and
                   # parallel trajectories differ (the serial one needs ~5x more sweeps)
                   "E2_met_per_step": e2 is not None and e2 >= 0.85,
                   "E2_met_per_sweep": e2_sweep is not None and e2_sweep >= 0.85,
                   "sweep_growth_met": all(g <= 0.15 for g in growth_prefix.values())},
        "interface": geo,
        "runs": [{k: v for k, v in r.items() if k != "build" and not k.startswith("_")}
                 for r in runs],
        "note": "runs with more ranks than cores are oversubscribed: only their sweep counts "
                "mean something",
    }
    with open(a.json, "w") as f:
        json.dump(result, f, indent=2)
    cols = ["ranks", "rep", "oversubscribed", "steps", "wall_loop_s", "wall_cmd_s",
            "time_per_step_s", "sweeps_per_step", "sweeps_per_step_median", "sweeps_total",
            "contacts_per_step", "active_per_step", "non_converged_steps", "time_per_sweep_s",
            "contact_updates_per_s", "loadavg_before", "loadavg_after"]
    with open(a.csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in runs:
            w.writerow(r)

    print()
    print("| ranks | runs | time / step (median) | sweeps / step | contacts | time / sweep | "
          f"contact updates / s | sweep growth (whole run) | sweeps, first {prefix} steps | "
          "growth | same trajectory for (n_active / kinetic energy) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for p in ranks:
        m = med[p]
        over = " (oversubscribed)" if m["oversubscribed"] else ""
        g = f"{100 * growth[p]:+.1f} %" if p in growth else "–"
        gp = f"{100 * growth_prefix[p]:+.1f} %" if p in growth_prefix else "–"
        print(f"| {p}{over} | {m['runs']} | {1e3 * m['time_per_step_s']:.1f} ms | "
              f"{m['sweeps_per_step']:.1f} | {m['contacts_per_step']:.0f} | "
              f"{1e6 * m['time_per_sweep_s']:.0f} µs | {m['contact_updates_per_s'] / 1e6:.1f} M | {g} | "
              f"{m['sweeps_first_steps']} | {gp} | {m['steps_same_trajectory']} / "
              f"{m['steps_same_kinetic_energy']} steps |")
    print()
    if e2 is not None:
        print(f"E2 = t1 / (2 t2) = {e2:.3f} (per sweep: {e2_sweep:.3f})")
    print("interface disks per rank (geometry): " + ", ".join(
        f"P={row['ranks']}: {row['interface_disks_per_rank_mean']:.0f} (max "
        f"{row['interface_disks_per_rank_max']}, {row['neighbours_per_rank_mean']:.1f} nb)"
        for row in geo["partitions"]))
    print(f"c = interface / sqrt(N/P) = {geo['c_fit']:.2f}; first cut: "
          f"{geo['first_cut']['disks_within_one_diameter']} disks within one diameter "
          f"({geo['first_cut']['per_metre_of_cut']:.2f} per m)")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    real = [p for p in ranks if not med[p]["oversubscribed"]]
    over = [p for p in ranks if med[p]["oversubscribed"]]
    tps = {p: 1e3 * med[p]["time_per_step_s"] for p in ranks}
    lo = [tps[p] - 1e3 * med[p]["time_per_step_min_s"] for p in real]
    hi = [1e3 * med[p]["time_per_step_max_s"] - tps[p] for p in real]
    ax1.errorbar(real, [tps[p] for p in real], yerr=[lo, hi], fmt="o-", color="tab:blue",
                 capsize=3, label="measured (median, min–max)")
    if over:
        ax1.plot(over, [tps[p] for p in over], "o", mfc="none", color="tab:gray",
                 label="oversubscribed (not a timing)")
    ax1.plot(ranks, [tps[1] / p for p in ranks], "--", color="tab:green", label="ideal t1 / P")
    ax1.set_xscale("log", base=2)
    ax1.set_yscale("log")
    ax1.set_xticks(ranks)
    ax1.set_xticklabels([str(p) for p in ranks])
    ax1.set_xlabel("MPI ranks")
    ax1.set_ylabel("wall time per step (ms)")
    ax1.set_title(f"time per step (E2 = {e2:.2f}, E2 per sweep = {e2_sweep:.2f})" if e2 is not None else "time per step", fontsize=10)
    ax1.legend(fontsize=8)
    sw = [med[p]["sweeps_first_steps"] / prefix for p in ranks]
    ax2.plot(ranks, sw, "o-", color="tab:red", label=f"first {prefix} steps (same trajectory)")
    for p, v in zip(ranks, sw):
        if p > 1:
            ax2.annotate(f"{100 * growth_prefix[p]:+.1f} %", (p, v), textcoords="offset points",
                         xytext=(4, 6), fontsize=8)
    ax2.plot(ranks, [med[p]["sweeps_per_step"] for p in ranks], "s--", color="tab:gray",
             mfc="none", label=f"whole run ({a.steps} steps; trajectories differ)")
    ax2.axhline(1.15 * sw[0], ls=":", color="k", lw=0.8, label="+15 % target")
    ax2.set_yscale("log")
    ax2.set_xscale("log", base=2)
    ax2.set_xticks(ranks)
    ax2.set_xticklabels([str(p) for p in ranks])
    ax2.set_xlabel("MPI ranks (4 and 8 oversubscribed)")
    ax2.set_ylabel("NLGS sweeps per step (mean)")
    ax2.set_title("sweeps per step (sum_n, tol 1e-4)")
    ax2.legend(fontsize=8)
    fig.suptitle(f"talus, dense 5000-disk sample, {a.steps} steps, "
                 f"{result['machine']['nproc']} cores ({result['machine']['cpu']})", fontsize=10)
    fig.tight_layout()
    fig.savefig(a.png, dpi=120)
    print("wrote", a.json, a.csv, a.png)


if __name__ == "__main__":
    main()
