#!/bin/bash
# shellcheck source-path=SCRIPTDIR
# The reduced study: a subset of both thesis studies on the small scenes, run end to end on
# one machine (prepare, tasks, collect, figures), with its throughput.
#
#   jobs/reduced_study/run.sh [run|collect|all] [--jobs N]
#
# run      prepares the small samples if missing (prepared/biaxial_small.sample.h5,
#          prepared/shear_small.sample.h5), then runs the tasks below through the studies'
#          own run_local.sh (task.sh: skip, restart, lock), the biaxial and the shear subset
#          side by side (--jobs 2, default: one serial run per core; --jobs 1: one after the
#          other), each run on one rank;
# collect  the studies' collect.sh on those tasks (the census, the Mohr-Coulomb fits, the
#          critical-state table and tools/study_figures.py: $OUT/biaxial/figures/biaxial.* and
#          $OUT/shear/figures/shear.*), then the throughput ($OUT/throughput.json: runs, their
#          wall times, runs per core-hour, failed runs);
# all      (default) run then collect.
#
# The tasks (rows of jobs/biaxial_study/table.csv and jobs/shear_study/table.csv):
#   biaxial  mu_s in {0.01, 0.1, 0.3, 0.6} x mu_r in {0, 0.25} x sigma_a in {0, 4} MN/m x
#            p in {1, 4, 16} MN/m = 48 runs of input/biaxial_small.toml (400 disks)
#   shear    mu_s in {0, 0.1, 0.3, 0.8} x mu_r in {0, 0.05, 0.2, 0.6} = 16 runs of
#            input/shear_small.toml (600 disks, gamma = 2)
# BIAXIAL_TASKS and SHEAR_TASKS (sbatch --array lists) change them.
#
# Environment (defaults): OUT (out/reduced_study: runs in $OUT/biaxial and $OUT/shear, logs in
# $OUT/logs), TALUS (build/release/talus), WORKDIR (the repository root), PYTHON
# (/usr/bin/python3), CHECKPOINT_MINUTES (30). Interrupted, it resumes: completed runs are
# skipped, the others continue from their checkpoints.
# Exit status: 0 every run complete and the figures written, 1 otherwise, 2 bad arguments.
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
cd "${WORKDIR:-$ROOT}"
OUT=${OUT:-out/reduced_study}
TALUS=${TALUS:-build/release/talus}
PYTHON=${PYTHON:-/usr/bin/python3}
BIAXIAL_TASKS=${BIAXIAL_TASKS:-0,2,4,15,17,19,60,62,64,75,77,79,90,92,94,105,107,109,150,152,154,165,167,169,270,272,274,285,287,289,330,332,334,345,347,349,540,542,544,555,557,559,600,602,604,615,617,619}
SHEAR_TASKS=${SHEAR_TASKS:-0,2,5,11,36,38,41,47,84,86,89,95,156,158,161,167}
BIAXIAL_SCENE=input/biaxial_small.toml
SHEAR_SCENE=input/shear_small.toml

STUDY=reduced_study
# shellcheck source=../lib/study.sh disable=SC1091  # log, die, toml_string
source "$ROOT/jobs/lib/study.sh"

stage=all jobs=2
while (($# > 0)); do
  case $1 in
    run | collect | all) stage=$1; shift ;;
    --jobs)
      (($# >= 2)) || die 2 "--jobs needs a value"
      jobs=$2
      shift 2
      ;;
    -h | --help) sed -n '3,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0"; exit 0 ;;
    *) die 2 "unknown argument '$1' (see --help)" ;;
  esac
done
[[ $jobs == 1 || $jobs == 2 ]] || die 2 "--jobs is 1 or 2, not '$jobs'"
[[ -x $TALUS ]] || die 2 "talus executable $TALUS not found in $PWD (cmake --preset release && cmake --build build/release, or set TALUS)"
mkdir -p "$OUT/logs"

run_stage() {
  local scene sample
  for scene in "$BIAXIAL_SCENE" "$SHEAR_SCENE"; do
    sample=$(scene_sample "$scene")
    if [[ ! -f $sample ]]; then
      log "preparing $sample: $TALUS prepare $scene"
      "$TALUS" prepare "$scene" --restart >"$OUT/logs/prepare_$(basename "$scene" .toml).log" 2>&1 ||
        die 1 "talus prepare $scene failed (see $OUT/logs/)"
    fi
  done
  local start status=0 pids=()
  start=$(date +%s)
  log "running the biaxial tasks $BIAXIAL_TASKS and the shear tasks $SHEAR_TASKS, $jobs at a time (logs in $OUT/logs)"
  run_one() { # NAME SCENE DIR TASKS
    env STUDY_DIR="$OUT/$3" SCENE="$2" TALUS="$TALUS" MPIRUN= WORKDIR="$PWD" \
      CHECKPOINT_MINUTES="${CHECKPOINT_MINUTES:-30}" \
      "jobs/$1/run_local.sh" --tasks "$4" >>"$OUT/logs/$3.log" 2>&1
  }
  if ((jobs == 2)); then
    run_one biaxial_study "$BIAXIAL_SCENE" biaxial "$BIAXIAL_TASKS" &
    pids+=($!)
    run_one shear_study "$SHEAR_SCENE" shear "$SHEAR_TASKS" &
    pids+=($!)
    for p in "${pids[@]}"; do wait "$p" || status=1; done
  else
    run_one biaxial_study "$BIAXIAL_SCENE" biaxial "$BIAXIAL_TASKS" || status=1
    run_one shear_study "$SHEAR_SCENE" shear "$SHEAR_TASKS" || status=1
  fi
  log "runs ended after $(($(date +%s) - start)) s (status $status)"
  return "$status"
}

collect_stage() {
  local status=0
  env STUDY_DIR="$OUT/biaxial" SCENE="$BIAXIAL_SCENE" TASKS="$BIAXIAL_TASKS" WORKDIR="$PWD" \
    PYTHON="$PYTHON" jobs/biaxial_study/collect.sh || status=1
  env STUDY_DIR="$OUT/shear" SCENE="$SHEAR_SCENE" TASKS="$SHEAR_TASKS" WORKDIR="$PWD" \
    PYTHON="$PYTHON" jobs/shear_study/collect.sh || status=1
  "$PYTHON" tools/study_figures.py throughput --dir "$OUT" -o "$OUT/throughput.json" || status=1
  return "$status"
}

case $stage in
  run) run_stage ;;
  collect) collect_stage ;;
  all)
    s=0
    run_stage || s=1
    collect_stage || s=1
    exit "$s"
    ;;
esac
