#!/usr/bin/env bash
# Cost of a thesis-size protocol test on 1 and 2 ranks, and the projected cost of one thesis
# run and of its study:
#   biaxial  input/biaxial.toml (5000 disks, dt = 5e-5 s, eps = 5e-4), the 630-run study;
#   shear    input/shear.toml (7000 disks, dt = 5e-4 s, eps = 5e-3), the 168-run study.
#
# Makes the prepared sample once (talus prepare on 2 ranks) when it is missing. Each run goes
# LONG steps (biaxial: confinement capped at CONFINE steps) and records the wall-clock time of
# every step (observables/wall_seconds). REPS repetitions; tools/bench_protocol.py then takes,
# per rank count, the median time per step over two windows: steps 2-20, where the 1- and
# 2-rank runs still do the same sweeps (the parallel efficiency), and steps SHORT-LONG (of the
# shear stage for biaxial: the cost projections); it writes docs/bench/KIND.{json,csv}
# (the runs themselves go to out/bench/KIND).
#
# Usage: tools/bench_protocol.sh biaxial [-r REPS] [-c CONFINE] [-s SHORT] [-l LONG]
#                                        [-b BUILD_DIR] [-n]
#        tools/bench_protocol.sh shear [-r REPS] [-s SHORT] [-l LONG] [-b BUILD_DIR] [-n]
#   defaults: REPS=3, CONFINE=200 (biaxial only), SHORT=400, LONG=1400, BUILD_DIR=build/bench
#   -n (or --dry-run): print the commands (shell-quoted), run, build and write nothing
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
python=/usr/bin/python3
usage() { sed -n '2,19p' "$0"; }

kind=${1:-}
case $kind in
  biaxial) optstring="r:c:s:l:b:nh" ;;
  shear) optstring="r:s:l:b:nh" ;;
  -h | --help) usage; exit 0 ;;
  *) echo "bench_protocol.sh: the first argument is the protocol, biaxial or shear" >&2
     usage >&2; exit 2 ;;
esac
shift
args=()
for a in "$@"; do
  case $a in
    --dry-run) args+=(-n) ;;
    --help) args+=(-h) ;;
    *) args+=("$a") ;;
  esac
done
set -- "${args[@]+"${args[@]}"}"

reps=3
confine=200
short=400
long=1400
build="$root/build/bench"
dry=0
while getopts "$optstring" opt; do
  case "$opt" in
    r) reps="$OPTARG" ;;
    c) confine="$OPTARG" ;;
    s) short="$OPTARG" ;;
    l) long="$OPTARG" ;;
    b) build="$OPTARG" ;;
    n) dry=1 ;;
    h) usage; exit 0 ;;
    *) usage >&2; exit 2 ;;
  esac
done
((OPTIND > $#)) || { echo "bench_protocol.sh: unexpected argument: ${!OPTIND}" >&2; exit 2; }
talus="$build/talus"
jobs=$(nproc)  # before OMP_NUM_THREADS=1, which nproc honours
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
cd "$root"

# run CMD...: runs it, or prints it with --dry-run
run() {
  if ((dry)); then
    printf '%q' "$1"; shift
    (($# == 0)) || printf ' %q' "$@"
    printf '\n'
  else
    "$@"
  fi
}
say() { echo "bench_protocol.sh $kind: $*"; }

if [[ ! -x "$talus" ]] || [[ -n "$(find "$root/src" "$root/include" "$root/CMakeLists.txt" \
    -newer "$talus" -print -quit)" ]]; then
  if ((dry)); then
    run cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DTALUS_BUILD_TESTS=OFF
  else
    cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DTALUS_BUILD_TESTS=OFF >/dev/null
  fi
  run cmake --build "$build" -j"$jobs" --target talus
fi

scene=input/$kind.toml
sample=prepared/$kind.sample.h5
if [[ ! -e $sample ]]; then
  ((dry)) || say "preparing the thesis-size sample (once)"
  run mpiexec -n 2 "$talus" prepare "$scene"
fi

# the protocol's own --set of every run
case $kind in
  biaxial) sets=(--set solver.steps="$long" --set biaxial.confine_max_steps="$confine"
                 --set biaxial.confine_min_steps=0 --set output.frame_every=0
                 --set output.observables_every=1) ;;
  shear) sets=(--set solver.steps="$long" --set output.frame_every=0
               --set output.contacts_every=0 --set output.observables_every=1) ;;
esac

out="$root/out/bench/$kind"
rows="$out/runs.csv"
if ((!dry)); then
  mkdir -p "$out"
  echo "ranks,rep,h5" > "$rows"
fi
for rep in $(seq 1 "$reps"); do
  for ranks in 1 2; do
    dir="$out/r${ranks}_${rep}"
    run mpiexec -n "$ranks" "$talus" run "$scene" -q --overwrite -o "$dir" "${sets[@]}"
    if ((!dry)); then
      echo "$ranks,$rep,$dir/$kind.h5" >> "$rows"
      say "ranks $ranks rep $rep done"
    fi
  done
done
run "$python" tools/bench_protocol.py "$rows" --kind "$kind" --short "$short" --long "$long" \
  --sample "$sample" --scene "$scene" -o "docs/bench/$kind"
