#!/usr/bin/env bash
# Cost of a time step on the thesis-size scenes, short form of
# tools/bench_protocol.sh shear|biaxial for comparing builds side by side: the shear scene
# (input/shear.toml, 7000 disks) for SHEAR steps and the biaxial scene (input/biaxial.toml,
# 5000 disks) for BIAXIAL steps, on 1 and 2 ranks, for every talus binary given, the binaries
# taking turns within each repetition (so a change in the machine's load hits them alike).
# Time per step from observables/wall_seconds, medians over REPS repetitions, in two windows
# per scene: steps 2-20 (the matched window of the bench scripts) and steps LATE-end (shear:
# one sweep per step, so the step is nearly all work outside the sweeps). Prints a table and
# writes out/bench/step/step.json. Needs the prepared samples (tools/bench_protocol.sh shear
# and tools/bench_protocol.sh biaxial make them).
#
# Usage: tools/bench_step.sh [-r REPS] [-s SHEAR] [-b BIAXIAL] [-l LATE] [-B BIAXIAL_SAMPLE]
#                            [-S SHEAR_SAMPLE] [-A "SHEAR_ARGS"] TALUS [TALUS ...]
#   defaults: REPS=3, SHEAR=300, BIAXIAL=100, LATE=100, the scene's sample file
#   The biaxial scene is skipped (with a note) when its sample file does not exist. -S runs the
#   shear scene on another sample file, -A adds arguments to its runs (e.g. the --set lines of
#   the [sample] settings that sample was prepared with).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
python=/usr/bin/python3
reps=3
shear=300
biaxial=100
late=100
biaxial_sample=()
biaxial_file=prepared/biaxial.sample.h5
shear_args=()
while getopts "r:s:b:l:B:S:A:h" opt; do
  case "$opt" in
    r) reps="$OPTARG" ;;
    s) shear="$OPTARG" ;;
    b) biaxial="$OPTARG" ;;
    l) late="$OPTARG" ;;
    B) biaxial_sample=(--set sample.file="$OPTARG") biaxial_file="$OPTARG" ;;
    S) shear_args+=(--set sample.file="$OPTARG") ;;
    A) read -r -a extra <<< "$OPTARG"; shear_args+=("${extra[@]}") ;;
    *) sed -n '2,20p' "$0"; exit 2 ;;
  esac
done
shift $((OPTIND - 1))
[[ $# -ge 1 ]] || { sed -n '2,20p' "$0"; exit 2; }
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
cd "$root"
out="$root/out/bench/step"
mkdir -p "$out"
rows="$out/runs.csv"
echo "binary,scene,ranks,rep,h5" > "$rows"
run_biaxial=1
if [[ ! -e "$biaxial_file" ]]; then
  echo "bench_step: no biaxial sample $biaxial_file (tools/bench_protocol.sh biaxial or -B): shear only"
  run_biaxial=0
fi
echo "bench_step: load before: $(uptime)"
for rep in $(seq 1 "$reps"); do
  for ranks in 1 2; do
    b=0
    for talus in "$@"; do
      b=$((b + 1))
      dir="$out/b${b}_shear_r${ranks}_${rep}"
      mpiexec -n "$ranks" "$talus" run input/shear.toml -q --overwrite -o "$dir" \
        --set solver.steps="$shear" --set output.frame_every=0 --set output.contacts_every=0 \
        --set output.observables_every=1 "${shear_args[@]}"
      echo "$talus,shear,$ranks,$rep,$dir/shear.h5" >> "$rows"
      [[ $run_biaxial == 1 ]] || continue
      dir="$out/b${b}_biaxial_r${ranks}_${rep}"
      mpiexec -n "$ranks" "$talus" run input/biaxial.toml -q --overwrite -o "$dir" \
        --set solver.steps="$biaxial" --set biaxial.confine_max_steps=200 \
        --set biaxial.confine_min_steps=0 --set output.frame_every=0 \
        --set output.observables_every=1 "${biaxial_sample[@]}"
      echo "$talus,biaxial,$ranks,$rep,$dir/biaxial.h5" >> "$rows"
    done
  done
  echo "bench_step: rep $rep done ($(uptime))"
done
"$python" - "$rows" "$late" "$out/step.json" "$root/tools" <<'PY'
import csv, json, sys
import numpy as np

rows, late, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
sys.path.insert(0, sys.argv[4])
import talus_h5  # noqa: E402
obs = talus_h5.observable_path

def window(f, a, b):
    steps = f[obs("n_contacts", part="step")][:]
    ws = f[obs("wall_seconds")][:]
    b = min(b, int(steps[-1]))
    ia, ib = int(np.searchsorted(steps, a)), int(np.searchsorted(steps, b))
    sel = slice(ia + 1, ib + 1)
    return ((ws[ib] - ws[ia]) / (steps[ib] - steps[ia]),
            float(np.mean(f[obs("sweeps")][sel])),
            float(np.mean(f[obs("n_contacts")][sel])))

res = {}
for r in csv.DictReader(open(rows)):
    with talus_h5.open_file(r["h5"]) as f:
        last = int(f[obs("n_contacts", part="step")][-1])
        wins = {"2-20": window(f, 2, 20)}
        if last > late + 10:
            wins[f"{late}-{last}"] = window(f, late, last)
    for w, v in wins.items():
        res.setdefault((r["binary"], r["scene"], int(r["ranks"]), w), []).append(v)
table = []
print("| binary | scene | ranks | window | time per step (median; runs) | sweeps/step | contacts |")
print("|---|---|---|---|---|---|---|")
for (binary, scene, ranks, w), vals in sorted(res.items(), key=lambda kv: (kv[0][1], kv[0][3], kv[0][2], kv[0][0])):
    t = [v[0] for v in vals]
    med = float(np.median(t))
    table.append(dict(binary=binary, scene=scene, ranks=ranks, window=w, times=t, median=med,
                      sweeps=float(np.median([v[1] for v in vals])),
                      contacts=float(np.median([v[2] for v in vals]))))
    print(f"| {binary} | {scene} | {ranks} | {w} | {med * 1e3:.2f} ms ("
          + ", ".join(f"{x * 1e3:.2f}" for x in t) + f") | {table[-1]['sweeps']:.1f} | "
          f"{table[-1]['contacts']:.0f} |")
# Parallel efficiency E2 = t1 / (2 t2) per binary, scene and window.
print()
for e in table:
    if e["ranks"] != 1:
        continue
    two = [x for x in table if x["ranks"] == 2 and x["binary"] == e["binary"]
           and x["scene"] == e["scene"] and x["window"] == e["window"]]
    if two:
        print(f"E2 {e['binary']} {e['scene']} {e['window']}: {e['median'] / (2 * two[0]['median']):.2f}")
json.dump(table, open(out, "w"), indent=1)
print("wrote", out)
PY
