#!/usr/bin/env bash
# Sweep-kernel benchmark: builds bench_kernel (Release) if needed, runs it with 5 repetitions,
# writes docs/bench/kernel.json, prints the medians and the specialised/full ratios, and
# plots docs/bench/kernel.png (median contact updates per second per kernel).
# Usage: tools/bench_kernel.sh [build-dir]   (default: build/unit)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build/unit}"
python=/usr/bin/python3  # Debian's python3: numpy and matplotlib are installed there

if [[ ! -x "$build/tests/bench/bench_kernel" ]] || [[ -n "$(find "$root/src" "$root/include" \
    "$root/tests/bench/bench_kernel.cpp" -newer "$build/tests/bench/bench_kernel" -print -quit)" ]]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$build" -j"$(nproc)" --target bench_kernel
fi

mkdir -p "$root/docs/bench"
json="$root/docs/bench/kernel.json"
"$build/tests/bench/bench_kernel" --benchmark_repetitions=5 \
  --benchmark_report_aggregates_only=true --benchmark_out="$json" --benchmark_out_format=json

"$python" - "$json" "$root/docs/bench/kernel.png" <<'PY'
import json, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

data = json.load(open(sys.argv[1]))
med = {}
for b in data["benchmarks"]:
    if b.get("aggregate_name") == "median":
        name = b["run_name"].replace("BM_Sweep_", "")
        med[name] = (b["real_time"], b["time_unit"], b["updates_per_s"], int(b["contacts"]))
print()
print("| kernel | scene | median time per sweep | median contact updates/s |")
print("|---|---|---|---|")
for name, (t, unit, ups, n) in med.items():
    kind, scene = name.split("_", 1)
    print(f"| {kind.lower()} | {scene.lower()} ({n} contacts) | {t:.1f} {unit} | {ups / 1e6:.1f} M/s |")
print()
for scene in ("Frictional", "Rolling", "Cohesion"):
    s, f = med.get("Specialised_" + scene), med.get("Full_" + scene)
    if s and f:
        print(f"{scene.lower()}: specialised / full = {s[2] / f[2]:.2f} (updates/s ratio)")

names = list(med)
vals = [med[n][2] / 1e6 for n in names]
colors = ["tab:blue" if n.startswith("Specialised") else "tab:gray" for n in names]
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
