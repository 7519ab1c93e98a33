#!/usr/bin/env bash
# Cost of the thesis-size biaxial test (input/biaxial.toml: 5000 disks, dt = 5e-5 s,
# eps = 5e-4) on 1 and 2 ranks, and the projected cost of one thesis run and of the 630-run
# study.
#
# Makes the prepared sample once (talus prepare on 2 ranks) when it is missing. Each run goes
# LONG steps (confinement capped at CONFINE steps) and records the wall-clock time of every
# step (observables/wall_seconds). REPS repetitions; tools/bench_protocol.py then takes, per
# rank count, the median time per step over two windows: steps 2-20, where the 1- and
# 2-rank runs still do the same sweeps (the parallel efficiency), and steps SHORT-LONG of
# the shear stage (the cost projections); it writes docs/bench/biaxial.{json,csv}.
#
# Usage: tools/bench_biaxial.sh [-r REPS] [-c CONFINE] [-s SHORT] [-l LONG] [-b BUILD_DIR]
#   defaults: REPS=3, CONFINE=200, SHORT=400, LONG=1400, BUILD_DIR=build/bench
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
python=/usr/bin/python3
reps=3
confine=200
short=400
long=1400
build="$root/build/bench"
while getopts "r:c:s:l:b:h" opt; do
  case "$opt" in
    r) reps="$OPTARG" ;;
    c) confine="$OPTARG" ;;
    s) short="$OPTARG" ;;
    l) long="$OPTARG" ;;
    b) build="$OPTARG" ;;
    *) sed -n '2,15p' "$0"; exit 2 ;;
  esac
done
talus="$build/talus"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
cd "$root"

if [[ ! -x "$talus" ]] || [[ -n "$(find "$root/src" "$root/include" "$root/CMakeLists.txt" \
    -newer "$talus" -print -quit)" ]]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DTALUS_BUILD_TESTS=OFF >/dev/null
  cmake --build "$build" -j"$(nproc)" --target talus
fi

scene=input/biaxial.toml
if [[ ! -e prepared/biaxial.sample.h5 ]]; then
  echo "bench_biaxial: preparing the thesis-size sample (once)"
  mpiexec -n 2 "$talus" prepare "$scene"
fi

out="$root/out/bench/biaxial"
mkdir -p "$out"
rows="$out/runs.csv"
echo "ranks,rep,h5" > "$rows"
for rep in $(seq 1 "$reps"); do
  for ranks in 1 2; do
    dir="$out/r${ranks}_${rep}"
    mpiexec -n "$ranks" "$talus" run "$scene" -q --overwrite -o "$dir" \
      --set solver.steps="$long" --set biaxial.confine_max_steps="$confine" \
      --set biaxial.confine_min_steps=0 --set output.frame_every=0 \
      --set output.observables_every=1
    echo "$ranks,$rep,$dir/biaxial.h5" >> "$rows"
    echo "bench_biaxial: ranks $ranks rep $rep done"
  done
done
"$python" tools/bench_protocol.py "$rows" --kind biaxial --short "$short" --long "$long" \
  --sample prepared/biaxial.sample.h5 --scene "$scene" -o docs/bench/biaxial
