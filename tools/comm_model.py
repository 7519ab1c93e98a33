#!/usr/bin/python3
"""Communication model of talus's parallel runs (issue 19, item 1): messages, bytes and
collectives per rank per sweep and per step, measured on the thesis scenes, and the parallel
efficiency they imply at up to 1024 ranks for 10^6 and 10^7 disks.

    tools/comm_model.py measure [--bin TALUS] [--ranks 2 4] [-S SHEAR_SAMPLE] [-B BIAXIAL_SAMPLE]
                                [--out out/bench/comm]
    tools/comm_model.py project out/bench/comm/traffic.json [--compute docs/bench/step_final.json]
                                [--latency 1.5e-6] [--bandwidth 1e10] [--peers 8]
                                [--out docs/bench/comm_model]

`measure` runs input/shear.toml (steps 300-400: the one-sweep regime) and input/biaxial.toml
(steps 300-700: the shear stage after the confinement, about 25 sweeps per step) on each rank count
with the MPI traffic counter preloaded (build/release/libtalus_mpi_traffic.so,
tools/mpi_traffic.c), each twice: with the scene's solve and with `solver.min_sweeps` raised
(11 for shear, 60 for biaxial), so that the same steps carry different numbers of sweeps.
Each case runs to the window's first and to its last step; the difference of the two runs'
counts is the window's traffic (the runs are bit-identical up to the first step and end
alike). Per rank and per quantity, the two solves give two equations
    count per step = a + S b      (S: the window's mean sweeps per step)
whose solution is the per-step part a (detection, ghosts, migration, the step's reductions)
and the per-sweep part b (interface averaging, the convergence test). Quantities: collective
calls (every MPI collective), point-to-point messages and bytes sent, distinct destinations
(the neighbour count). Writes OUT/traffic.json.

`project` combines them with the one-rank cost of a sweep and of the rest of the step (from
docs/bench/step.md's runs: two windows of one rank solve t = t_step + S t_sweep per scene), and
with network parameters that cannot be measured on this machine (a latency per message and
per stage of a reduction, a bandwidth; defaults of an InfiniBand-class cluster, options to vary
them): for N disks on P ranks (n = N/P each, RCB blocks),

    T_compute = n / N0 (t_step + S t_sweep)                       (N0: the scene's disks)
    T_comm    = (c_step + S c_sweep) ceil(log2 P) latency           (recursive-doubling reductions)
              + (r_step + S r_sweep) (latency + peers overhead)    (exchanges with the neighbours,
                                                                   r: messages per neighbour)
              + (B_step + S B_sweep) / bandwidth                   (bytes)
    E_comm    = T_compute / (T_compute + T_comm)

Messages and bytes per rank are measured per destination at 4 ranks and scaled to `--peers`
destinations (an interior RCB block in 2D: 4 sides and 4 corners) and, for bytes, to the
block's side, sqrt(n / n_4). The collectives per step and per sweep do not depend on P
(measured at 2 and 4). E_comm leaves out the imbalance and the redundant interface work,
which the measured 2-rank efficiency of docs/bench/step.md contains (its E2 is reported beside
it; E = E2 x E_comm(P) / E_comm(2) is the projection that keeps them at their 2-rank size).
Writes OUT.json, OUT.md and OUT.png (E against P).
"""
import argparse
import json
import math
import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PY = "/usr/bin/python3"

SCENES = {
    "shear": {"scene": "input/shear.toml", "file": "shear.h5", "window": (300, 400),
              "min_sweeps": 11, "sets": []},
    "biaxial": {"scene": "input/biaxial.toml", "file": "biaxial.h5", "window": (300, 700),
                "min_sweeps": 60, "sets": ["biaxial.confine_max_steps=200",
                                           "biaxial.confine_min_steps=0"]},
}
COLLECTIVES = ("MPI_Allreduce", "MPI_Iallreduce", "MPI_Reduce", "MPI_Bcast", "MPI_Allgather",
               "MPI_Allgatherv", "MPI_Gather", "MPI_Gatherv", "MPI_Scatter", "MPI_Scatterv",
               "MPI_Alltoall", "MPI_Alltoallv", "MPI_Barrier", "MPI_Scan", "MPI_Exscan")
SENDS = ("MPI_Isend", "MPI_Send", "MPI_Sendrecv")
QUANTITIES = ("collectives", "messages", "bytes")


def quantities(rank_json):
    f = rank_json["functions"]
    get = lambda name, key: f.get(name, {}).get(key, 0)  # noqa: E731
    return {"collectives": sum(get(n, "calls") for n in COLLECTIVES),
            "messages": sum(get(n, "calls") for n in SENDS),
            "bytes": sum(get(n, "bytes") for n in SENDS),
            "peers": {int(k): v for k, v in rank_json.get("peers", {}).items()}}


def run_case(args, name, ranks, steps, min_sweeps, out):
    sc = SCENES[name]
    folder = os.path.join(out, f"{name}_r{ranks}_m{min_sweeps}_s{steps}")
    prefix = os.path.join(folder, "traffic")
    os.makedirs(folder, exist_ok=True)
    env = dict(os.environ, TALUS_MPI_TRAFFIC=prefix, LD_PRELOAD=args.lib, OMP_NUM_THREADS="1",
               OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1")
    cmd = ["mpiexec", "-x", "TALUS_MPI_TRAFFIC", "-x", "LD_PRELOAD", "-n", str(ranks), args.bin,
           "run", os.path.join(REPO, sc["scene"]), "-q", "--overwrite", "-o", folder,
           "--set", f"solver.steps={steps}", "--set", f"solver.min_sweeps={min_sweeps}",
           "--set", "output.frame_every=0", "--set", "output.contacts_every=0",
           "--set", "output.observables_every=1"]
    sample = args.shear_sample if name == "shear" else args.biaxial_sample
    if sample:
        cmd += ["--set", f"sample.file={sample}"]
    for s in sc["sets"]:
        cmd += ["--set", s]
    subprocess.run(cmd, env=env, check=True, cwd=REPO)
    ranks_json = []
    for r in range(ranks):
        with open(f"{prefix}.rank{r}.json") as f:
            ranks_json.append(json.load(f))
    return folder, ranks_json


def window_sweeps(h5path, a, b):
    import h5py
    with h5py.File(h5path, "r") as f:
        o = f["observables"]
        step = o["sweeps/step"][()]
        sw = o["sweeps/value"][()]
        nc = o["n_contacts/value"][()]
    sel = (step > a) & (step <= b)
    return float(sw[sel].mean()), float(nc[sel].mean())


def split_solves(per_solve):
    """Per rank and quantity, the part per step a and per sweep b of two solves' counts per
    step x = a + S b (S: each solve's sweeps per step)."""
    s1, s2 = per_solve[0]["sweeps_per_step"], per_solve[1]["sweeps_per_step"]
    if s1 == s2:
        raise ValueError("the two solves made the same sweeps per step: no split")
    split = []
    for r in range(len(per_solve[0]["ranks"])):
        row = {}
        for q in QUANTITIES:
            x1, x2 = per_solve[0]["ranks"][r][q], per_solve[1]["ranks"][r][q]
            per_sweep = (x2 - x1) / (s2 - s1)
            row[q] = {"per_step": x1 - s1 * per_sweep, "per_sweep": per_sweep}
        row["peers"] = len(per_solve[0]["ranks"][r]["peers"])
        split.append(row)
    return split


def measure(args):
    out = args.out
    result = {"binary": args.bin, "cases": {}}
    for name in args.scenes:
        sc = SCENES[name]
        a, b = sc["window"]
        for ranks in args.ranks:
            per_solve = []
            for ms in (1, sc["min_sweeps"]):
                _, ja = run_case(args, name, ranks, a, ms, out)
                folder, jb = run_case(args, name, ranks, b, ms, out)
                sweeps, contacts = window_sweeps(os.path.join(folder, sc["file"]), a, b)
                ranks_rows = []
                for r in range(ranks):
                    qa, qb = quantities(ja[r]), quantities(jb[r])
                    row = {q: (qb[q] - qa[q]) / (b - a) for q in QUANTITIES}
                    row["peers"] = sorted(d for d, v in qb["peers"].items()
                                          if v["calls"] > qa["peers"].get(d, {"calls": 0})["calls"])
                    ranks_rows.append(row)
                per_solve.append({"min_sweeps": ms, "sweeps_per_step": sweeps,
                                  "contacts": contacts, "ranks": ranks_rows})
                print(f"{name} {ranks} ranks, min_sweeps {ms}: {sweeps:.2f} sweeps/step, rank 0 "
                      + ", ".join(f"{q} {ranks_rows[0][q]:.1f}" for q in QUANTITIES)
                      + f" per step, peers {ranks_rows[0]['peers']}", flush=True)
            split = split_solves(per_solve)
            result["cases"][f"{name}/{ranks}"] = {"scene": name, "ranks": ranks,
                                                  "window": [a, b], "solves": per_solve,
                                                  "split": split}
            # after each case, so that an interrupted measurement keeps what it has
            path = os.path.join(out, "traffic.json")
            with open(path + ".tmp", "w") as f:
                json.dump(result, f, indent=1)
            os.replace(path + ".tmp", path)
            print(f"wrote {path} ({name} on {ranks} ranks)", flush=True)
    return 0


def compute_costs(step_json, binary):
    """One-rank t_step and t_sweep (s) per scene from two windows of docs/bench/step.md's runs
    of `binary` (a file can hold several binaries' runs), and the measured two-rank efficiency
    per window (at the same sweeps)."""
    with open(step_json) as f:
        rows = json.load(f)
    names = sorted({r["binary"] for r in rows})
    if binary not in names:
        matches = [n for n in names if os.path.basename(n) == os.path.basename(binary)]
        if len(matches) != 1:
            sys.exit(f"comm_model: {step_json} has no runs of {binary} (it has {names}); "
                     "--binary names one")
        binary = matches[0]
    rows = [r for r in rows if r["binary"] == binary]
    out = {}
    for scene in ("shear", "biaxial"):
        one = [r for r in rows if r["scene"] == scene and r["ranks"] == 1]
        two = {r["window"]: r for r in rows if r["scene"] == scene and r["ranks"] == 2}
        one.sort(key=lambda r: r["sweeps"])
        if len(one) < 2:
            continue  # not in this file (or one window only: no split)
        lo, hi = one[0], one[-1]
        t_sweep = (hi["median"] - lo["median"]) / (hi["sweeps"] - lo["sweeps"])
        t_step = lo["median"] - lo["sweeps"] * t_sweep
        e2 = {}
        for r in one:
            t = two.get(r["window"])
            if t:
                # at equal work: the 2-rank time per sweep-weighted step
                t2 = t["median"] * (t_step + r["sweeps"] * t_sweep) / (t_step + t["sweeps"] * t_sweep)
                e2[r["window"]] = {"sweeps": r["sweeps"], "e2": r["median"] / (2 * t2)}
        out[scene] = {"t_step": t_step, "t_sweep": t_sweep, "contacts": lo["contacts"], "e2": e2}
    return out


N0 = {"shear": 7000, "biaxial": 5000}


def project(args):
    with open(args.traffic) as f:
        traffic = json.load(f)
    costs = compute_costs(args.compute, args.binary or traffic["binary"])
    sizes = [int(float(x)) for x in args.disks]
    procs = [2 ** k for k in range(1, 11)]
    report = {"traffic": os.path.relpath(args.traffic), "compute_file": os.path.relpath(args.compute),
              "assumed": {"latency_s": args.latency, "overhead_s": args.overhead,
                          "bandwidth_B_per_s": args.bandwidth,
                          "peers": args.peers, "reduction": "ceil(log2 P) latencies"},
              "compute": costs, "scenes": {}}
    for scene in ("shear", "biaxial"):
        cases = {c["ranks"]: c for c in traffic["cases"].values() if c["scene"] == scene}
        if not cases or scene not in costs:
            continue
        big = cases[max(cases)]
        pb = big["ranks"]
        # worst rank of the largest measured count: per-step and per-sweep parts
        def worst(q, part, case=big):
            return max(r[q][part] for r in case["split"])
        peers_meas = max(r["peers"] for r in big["split"])
        coll = {p: worst("collectives", p) for p in ("per_step", "per_sweep")}
        msgs_per_peer = {p: worst("messages", p) / max(peers_meas, 1)
                         for p in ("per_step", "per_sweep")}
        bytes_per_peer = {p: worst("bytes", p) / max(peers_meas, 1)
                          for p in ("per_step", "per_sweep")}
        n_meas = N0[scene] / pb
        c = costs[scene]
        regimes = {}
        for window, e in sorted(c["e2"].items(), key=lambda kv: kv[1]["sweeps"]):
            S = e["sweeps"]
            rows = {}
            for N in sizes:
                es = []
                for P in procs:
                    n = N / P
                    t_comp = n / N0[scene] * (c["t_step"] + S * c["t_sweep"])
                    stages = math.ceil(math.log2(P))
                    t_coll = (coll["per_step"] + S * coll["per_sweep"]) * stages * args.latency
                    peers = min(args.peers, P - 1)
                    # the messages of one exchange go to all neighbours at once: a latency
                    # per exchange, an injection overhead per message
                    rounds = msgs_per_peer["per_step"] + S * msgs_per_peer["per_sweep"]
                    t_msg = rounds * args.latency + rounds * peers * args.overhead
                    scale = math.sqrt(n / n_meas)
                    t_bytes = (bytes_per_peer["per_step"] + S * bytes_per_peer["per_sweep"]) * \
                        peers * scale / args.bandwidth
                    e_comm = t_comp / (t_comp + t_coll + t_msg + t_bytes)
                    es.append({"P": P, "n_per_rank": n, "t_compute": t_comp, "t_collectives": t_coll,
                               "t_messages": t_msg, "t_bytes": t_bytes, "E_comm": e_comm})
                e_comm2 = es[0]["E_comm"]
                for x in es:
                    x["E"] = e["e2"] * x["E_comm"] / e_comm2
                rows[str(N)] = es
            regimes[window] = {"sweeps_per_step": S, "E2_measured": e["e2"], "rows": rows}
        report["scenes"][scene] = {
            "measured_at_ranks": sorted(cases), "peers_measured": peers_meas,
            "collectives": coll, "messages_per_peer": msgs_per_peer,
            "bytes_per_peer": bytes_per_peer,
            "collectives_by_ranks": {P: {p: max(r["collectives"][p] for r in cs["split"])
                                         for p in ("per_step", "per_sweep")}
                                     for P, cs in sorted(cases.items())},
            "regimes": regimes}
    with open(args.out + ".json", "w") as f:
        json.dump(report, f, indent=1)
    write_md(report, args.out + ".md", args)
    plot(report, args.out + ".png")
    print(f"wrote {args.out}.json, .md, .png")
    return 0


def write_md(rep, path, args):
    a = rep["assumed"]
    L = ["Generated by `tools/comm_model.py project` (see its docstring for the model). Measured: "
         "the counts per rank (tools/mpi_traffic.c preloaded, worst rank), the one-rank costs and "
         f"the 2-rank efficiencies ({rep['compute_file']}). Assumed (a cluster, not this "
         f"machine): latency {a['latency_s'] * 1e6:g} µs per exchange and per reduction stage, "
         f"{a['overhead_s'] * 1e6:g} µs to post a message, "
         f"bandwidth {a['bandwidth_B_per_s'] / 1e9:g} GB/s, {a['peers']} neighbours per rank.", ""]
    L.append("| scene | ranks measured | neighbours | collectives / step | collectives / sweep | "
             "messages / neighbour / step | / sweep | bytes / neighbour / step | / sweep |")
    L.append("|---|---|---|---|---|---|---|---|---|")
    for scene, s in rep["scenes"].items():
        L.append(f"| {scene} | {', '.join(map(str, s['measured_at_ranks']))} | "
                 f"{s['peers_measured']} | {s['collectives']['per_step']:.1f} | "
                 f"{s['collectives']['per_sweep']:.2f} | {s['messages_per_peer']['per_step']:.1f} | "
                 f"{s['messages_per_peer']['per_sweep']:.2f} | "
                 f"{s['bytes_per_peer']['per_step']:.0f} | {s['bytes_per_peer']['per_sweep']:.0f} |")
    L.append("")
    L.append("Collectives per rank by rank count (worst rank; per step / per sweep): " + "; ".join(
        f"{scene} " + ", ".join(f"{P} ranks {v['per_step']:.1f} / {v['per_sweep']:.2f}"
                                for P, v in s["collectives_by_ranks"].items())
        for scene, s in rep["scenes"].items()) + ".")
    L.append("")
    show = (2, 16, 128, 1024)
    L.append("| scene | sweeps / step | disks | E2 measured | " +
             " | ".join(f"E_comm at {P}" for P in show) + " | " +
             " | ".join(f"E at {P}" for P in show) + " | at 1024: compute / collectives / "
             "messages / bytes (µs per step) |")
    L.append("|---|---|---|---|" + "---|" * (2 * len(show)) + "---|")
    for scene, s in rep["scenes"].items():
        for window, r in s["regimes"].items():
            for N, es in r["rows"].items():
                by = {x["P"]: x for x in es}
                last = by[1024]
                L.append(f"| {scene} ({window}) | {r['sweeps_per_step']:.1f} | {float(N):.0e} | "
                         f"{r['E2_measured']:.2f} | " +
                         " | ".join(f"{by[P]['E_comm']:.2f}" for P in show) + " | " +
                         " | ".join(f"{by[P]['E']:.2f}" for P in show) + " | " +
                         f"{last['t_compute'] * 1e6:.0f} / {last['t_collectives'] * 1e6:.0f} / "
                         f"{last['t_messages'] * 1e6:.0f} / {last['t_bytes'] * 1e6:.1f} |")
    with open(path, "w") as f:
        f.write("\n".join(L) + "\n")


def plot(rep, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for scene, s in rep["scenes"].items():
        for window, r in s["regimes"].items():
            for N, es in r["rows"].items():
                ax.semilogx([x["P"] for x in es], [x["E"] for x in es], marker="o", ms=3,
                            label=f"{scene} {window} ({r['sweeps_per_step']:.1f} sweeps/step), "
                                  f"N = {float(N):.0e}", base=2)
    ax.axhline(0.9, color="k", lw=0.6, ls=":")
    ax.set_xlabel("ranks P")
    ax.set_ylabel("projected parallel efficiency E")
    ax.set_ylim(0, 1.02)
    ax.legend(fontsize=7)
    ax.set_title("talus: communication model (counts measured, network assumed)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="what", required=True)
    m = sub.add_parser("measure")
    m.add_argument("--bin", default=os.path.join(REPO, "build", "release", "talus"))
    m.add_argument("--lib", default=os.path.join(REPO, "build", "release",
                                                  "libtalus_mpi_traffic.so"))
    m.add_argument("--ranks", type=int, nargs="+", default=[2, 4])
    m.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES))
    m.add_argument("-S", "--shear-sample")
    m.add_argument("-B", "--biaxial-sample")
    m.add_argument("--out", default=os.path.join(REPO, "out", "bench", "comm"))
    p = sub.add_parser("project")
    p.add_argument("traffic")
    p.add_argument("--compute", default=os.path.join(REPO, "docs", "bench", "step_final.json"))
    p.add_argument("--binary", help="whose runs of --compute to take (default: the binary "
                   "the traffic was measured with)")
    p.add_argument("--latency", type=float, default=1.5e-6)
    p.add_argument("--overhead", type=float, default=2e-7,
                   help="CPU time to post one message (s)")
    p.add_argument("--bandwidth", type=float, default=1e10)
    p.add_argument("--peers", type=int, default=8)
    p.add_argument("--disks", nargs="+", default=["1e6", "1e7"])
    p.add_argument("--out", default=os.path.join(REPO, "docs", "bench", "comm_model"))
    a = ap.parse_args()
    if a.what == "measure":
        for path in (a.bin, a.lib):
            if not os.path.exists(path):
                ap.error(f"{path} does not exist (cmake --build --preset release)")
        a.bin, a.lib = os.path.abspath(a.bin), os.path.abspath(a.lib)
        for k in ("shear_sample", "biaxial_sample"):
            if getattr(a, k):
                setattr(a, k, os.path.abspath(getattr(a, k)))
        os.makedirs(a.out, exist_ok=True)
        return measure(a)
    return project(a)


if __name__ == "__main__":
    sys.exit(main())
