#!/usr/bin/env bash
# Parallel-scaling benchmark of talus on the dense 5000-disk sample.
#
# Builds talus (Release, build/bench) if needed; makes docs/bench/dense5000.txt once (serial
# run of input/bench/settle5000.toml, then tools/export_disks.py) when it is missing; runs
# input/bench/dense5000.toml REPS times on 1 and 2 ranks (real cores) and once on 4 and 8
# ranks (oversubscribed: those runs only count sweeps, their times mean nothing); then
# tools/bench_parallel.py writes docs/bench/parallel.{json,csv,png} and prints the table.
#
# Usage: tools/bench_parallel.sh [-r REPS] [-s STEPS] [-b BUILD_DIR] [-o OUT_DIR]
#   defaults: REPS=3, STEPS=200, BUILD_DIR=build/bench, OUT_DIR=out/bench/parallel
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
python=/usr/bin/python3  # Debian's python3: h5py, numpy and matplotlib are installed there
reps=3
steps=200
build="$root/build/bench"
out="$root/out/bench/parallel"
while getopts "r:s:b:o:h" opt; do
  case "$opt" in
    r) reps="$OPTARG" ;;
    s) steps="$OPTARG" ;;
    b) build="$OPTARG" ;;
    o) out="$OPTARG" ;;
    *) sed -n '2,14p' "$0"; exit 2 ;;
  esac
done
talus="$build/talus"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
cores=$(getconf _NPROCESSORS_ONLN)  # not nproc: it honours OMP_NUM_THREADS
export OMP_NUM_THREADS=1

# 1. Build (Release, no tests) when the binary is missing or older than the sources.
if [[ ! -x "$talus" ]] || [[ -n "$(find "$root/src" "$root/include" "$root/CMakeLists.txt" \
    -newer "$talus" -print -quit)" ]]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DTALUS_BUILD_TESTS=OFF >/dev/null
  cmake --build "$build" -j"$(nproc)" --target talus
fi

# 2. The settled sample (once).
sample="$root/docs/bench/dense5000.txt"
mkdir -p "$root/docs/bench" "$out"
if [[ ! -s "$sample" ]]; then
  echo "== settling the 5000-disk sample (serial; a few minutes)"
  "$talus" run "$root/input/bench/settle5000.toml" -o "$out/settle5000" --overwrite
  "$python" "$root/tools/export_disks.py" "$out/settle5000/settle5000.h5" "$sample"
fi

# 3. The runs. Wall time: talus's own "done:" line (time of the stepping loop, output
#    included) and, as a check, the whole command timed here (start-up and reading included).
manifest="$out/manifest.tsv"
printf 'ranks\trep\toversubscribed\twall_cmd_s\th5\tlog\tloadavg_before\tloadavg_after\n' >"$manifest"
run() {  # run RANKS REP
  local p="$1" k="$2" dir="$out/p$1_r$2" over=0 t0 t1
  local -a launch=()
  if (( p > 1 )); then
    launch=(mpiexec -n "$p")
    if (( p > cores )); then launch+=(--oversubscribe --bind-to none); over=1; fi
  fi
  echo "== $p rank(s), repetition $k  ->  $dir"
  local load
  load=$(cut -d' ' -f1 /proc/loadavg)  # other work on the machine spoils the timings
  t0=$(date +%s.%N)
  "${launch[@]}" "$talus" run "$root/input/bench/dense5000.toml" -o "$dir" --overwrite \
    --set solver.steps="$steps" >"$dir.log" 2>&1 || { cat "$dir.log"; exit 1; }
  t1=$(date +%s.%N)
  grep 'done:' "$dir.log"
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$p" "$k" "$over" "$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }')" \
    "$dir/dense5000.h5" "$dir.log" "$load" "$(cut -d' ' -f1 /proc/loadavg)" >>"$manifest"
}
for p in 1 2; do
  for ((k = 1; k <= reps; ++k)); do run "$p" "$k"; done
done
for p in 4 8; do run "$p" 1; done

# 4. Figures.
"$python" "$root/tools/bench_parallel.py" "$manifest" --sample "$sample" \
  --json "$root/docs/bench/parallel.json" --csv "$root/docs/bench/parallel.csv" \
  --png "$root/docs/bench/parallel.png" --steps "$steps" --reps "$reps"
