#!/usr/bin/env bash
# Sweep-kernel benchmark: builds bench_kernel (Release) if needed, runs it with 5 repetitions
# (interleaved at random across the benchmarks, so that a change of the machine's load hits
# every row alike), writes docs/bench/kernel.json, prints the medians, the specialised/full and
# after/before ratios, the bytes and flops per update with the bandwidth- and compute-bound
# limits measured in the same run and the ratios to them (docs/performance.md, "Sweep
# kernel"), the cost of the sweep schedule, and plots docs/bench/kernel.png (median contact
# updates per second per kernel).
# Usage: tools/bench_kernel.sh [--report-only] [build-dir]   (default: build/unit)
#   --report-only: no run; the tables and the plot from the existing docs/bench/kernel.json
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
report_only=0
if [[ "${1:-}" == "--report-only" ]]; then report_only=1; shift; fi
build="${1:-$root/build/unit}"
python=/usr/bin/python3  # Debian's python3: numpy and matplotlib are installed there

if [[ $report_only -eq 0 ]] && { [[ ! -x "$build/tests/bench/bench_kernel" ]] || [[ -n "$(find "$root/src" "$root/include" \
    "$root/tests/bench/bench_kernel.cpp" -newer "$build/tests/bench/bench_kernel" -print -quit)" ]]; }; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$build" -j"$(nproc)" --target bench_kernel
fi

mkdir -p "$root/docs/bench"
json="$root/docs/bench/kernel.json"
if [[ $report_only -eq 0 ]]; then
  echo "load before: $(uptime)"
  "$build/tests/bench/bench_kernel" --benchmark_repetitions=5 --benchmark_enable_random_interleaving=true \
    --benchmark_report_aggregates_only=true --benchmark_out="$json" --benchmark_out_format=json
  echo "load after: $(uptime)"
fi

"$python" - "$json" "$root/docs/bench/kernel.png" <<'PY'
import json, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

data = json.load(open(sys.argv[1]))
med, other = {}, {}
for b in data["benchmarks"]:
    if b.get("aggregate_name") != "median":
        continue
    name = b["run_name"]
    if name.startswith("BM_Sweep_"):
        med[name.replace("BM_Sweep_", "")] = b
    else:
        other[name.replace("BM_", "")] = b
# Rows in a fixed order (the JSON follows the random interleaving): per scene, specialised,
# list order, full, before, and the experiments (packed bodies, SSE2 pairs).
rank = {"Specialised": 0, "ListOrder": 1, "Full": 2, "Before": 3, "Packed": 4, "Simd": 5}
scenes = {"Frictional": 0, "Rolling": 1, "Cohesion": 2}
med = dict(sorted(med.items(), key=lambda kv: (scenes.get(kv[0].split("_", 1)[1], 9),
                                               rank.get(kv[0].split("_", 1)[0], 9))))

bw = {k.split("/", 1)[1]: v["bandwidth_GBps"] for k, v in other.items() if k.startswith("Stream_Triad/")}
cp = {k.split("/", 1)[1]: v["bandwidth_GBps"] for k, v in other.items() if k.startswith("Stream_Copy/")}
flops_s = other.get("Peak_ScalarFlops", {}).get("flops_per_s", float("nan"))
divs_s = other.get("Peak_ScalarDivisions", {}).get("divisions_per_s", float("nan"))
print()
print("machine (medians): triad " + ", ".join(f"{k} {v:.1f} GB/s" for k, v in bw.items())
      + "; copy " + ", ".join(f"{k} {v:.1f} GB/s" for k, v in cp.items())
      + f"; scalar add+mul {flops_s / 1e9:.2f} Gflop/s; divisions {divs_s / 1e9:.3f} G/s")
print()
print("| kernel | scene (contacts) | median time per sweep | median updates/s | B/update | flops/update | "
      "div/update | limit: triad at working set | limit: triad 2 GB | limit: flops | limit: divisions | "
      "measured / working-set limit | measured / 2 GB limit |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for name, b in med.items():
    kind, scene = name.split("_", 1)
    ups = b["updates_per_s"]
    bpu, fpu, dpu = b["bytes_per_update"], b["flops_per_update"], b["divisions_per_update"]
    lim_ws = bw.get("working_set", float("nan")) * 1e9 / bpu
    lim_mem = bw.get("2GB", float("nan")) * 1e9 / bpu
    lim_f = flops_s / fpu
    lim_d = divs_s / dpu if dpu > 0 else float("inf")
    print(f"| {kind.lower()} ({b.get('label', '')}) | {scene.lower()} ({int(b['contacts'])}) | "
          f"{b['real_time']:.1f} {b['time_unit']} | {ups / 1e6:.1f} M/s | {bpu:.0f} | {fpu:.0f} | {dpu:.1f} | "
          f"{lim_ws / 1e6:.0f} M/s | {lim_mem / 1e6:.0f} M/s | {lim_f / 1e6:.0f} M/s | "
          f"{'none' if lim_d == float('inf') else f'{lim_d / 1e6:.0f} M/s'} | "
          f"{ups / lim_ws:.2f} | {ups / lim_mem:.2f} |")
print()
for scene in ("Frictional", "Rolling", "Cohesion"):
    s, f, o = med.get("Specialised_" + scene), med.get("Full_" + scene), med.get("Before_" + scene)
    lo = med.get("ListOrder_" + scene)
    if s and f:
        print(f"{scene.lower()}: specialised / full = {s['updates_per_s'] / f['updates_per_s']:.2f} (updates/s ratio)")
    if s and o:
        print(f"{scene.lower()}: specialised / Before_ (the benchmark's copy of the old kernel) = "
              f"{s['updates_per_s'] / o['updates_per_s']:.2f}; residual after 200 sweeps from zero "
              f"{s.get('residual_200_cold', float('nan')):.3e} against {o.get('residual_200_cold', float('nan')):.3e}")
    if s and lo:
        print(f"{scene.lower()}: schedule / list order (same kernel) = "
              f"{s['updates_per_s'] / lo['updates_per_s']:.2f}"
              f" (same iterates: {'yes' if s.get('same_as_list_order', 0) == 1 else 'NO'})")
    for exp, what in (("Packed", "bodies packed one cache line each"),
                      ("Simd", "SSE2 pairs of independent neighbours, packed bodies")):
        e = med.get(exp + "_" + scene)
        if s and e:
            print(f"{scene.lower()}: experiment {exp} ({what}) / specialised = "
                  f"{e['updates_per_s'] / s['updates_per_s']:.2f}"
                  f" (same iterates: {'yes' if e.get('agrees_with_specialised', 0) == 1 else 'NO'};"
                  f" independent neighbours {e.get('independent_neighbours', float('nan')):.3f})")
sch = other.get("Schedule")
if sch:
    print(f"schedule: {sch['real_time']:.1f} {sch['time_unit']} per list of {int(sch['contacts'])} contacts; "
          f"consecutive contacts sharing a moving body: {sch['chained_in_list_order']:.3f} in list order, "
          f"{sch['chained_in_schedule']:.3f} in the schedule")
orders = {k.replace("Order_", ""): v for k, v in other.items() if k.startswith("Order_")}
if orders:
    print()
    print("| order | kernel | median updates/s | / key order |")
    print("|---|---|---|---|")
    for k, v in sorted(orders.items(), key=lambda kv: (kv[0].split("_")[1], kv[0])):
        kind, scene = k.split("_", 1)
        key = med.get("Specialised_" + scene)
        ratio = v["updates_per_s"] / key["updates_per_s"] if key else float("nan")
        print(f"| {kind.lower()} | {v.get('label', '')} | {v['updates_per_s'] / 1e6:.1f} M/s | {ratio:.2f} |")
med = {k: (v["real_time"], v["time_unit"], v["updates_per_s"], int(v["contacts"])) for k, v in med.items()}

names = list(med)
vals = [med[n][2] / 1e6 for n in names]
colors = ["tab:blue" if n.startswith("Specialised") else "tab:orange" if n.startswith("Before")
          else "tab:green" if n.startswith("ListOrder")
          else "tab:purple" if n.startswith(("Packed", "Simd")) else "tab:gray" for n in names]
fig, ax = plt.subplots(figsize=(8, 4))
ax.bar(range(len(names)), vals, color=colors)
ax.set_xticks(range(len(names)))
ax.set_xticklabels([n.replace("_", "\n") for n in names], fontsize=8)
ax.set_ylabel("median contact updates / s (millions)")
ctx = data.get("context", {})
ax.set_title(f"NLGS sweep kernel, {med[names[0]][3]} contacts "
             f"({ctx.get('num_cpus', '?')} CPUs @ {ctx.get('mhz_per_cpu', '?')} MHz)")
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=120)
print("wrote", sys.argv[2])
PY
