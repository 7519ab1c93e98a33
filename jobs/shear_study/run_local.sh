#!/bin/bash
# shellcheck source-path=SCRIPTDIR
# Runs tasks of the shear study one after the other, without SLURM (a workstation, a test).
#
#   jobs/shear_study/run_local.sh [--tasks SPEC] [--dry-run]
#
#   --tasks SPEC  task ids: N, A-B or a comma list of these (e.g. 0-11,17); default 0-167
#   --dry-run     print each task's command (task.sh --dry-run), run nothing
# Each task goes through task.sh exactly as on the cluster (same table, skip of completed runs,
# restart from scratch of unfinished ones, same environment: SCENE, STUDY_DIR, TALUS, TABLE),
# except that MPIRUN defaults to empty (serial). For 2 ranks: MPIRUN="mpirun -n 2" (as root,
# also OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1). The prepared sample must
# exist: bash jobs/shear_study/prepare.sbatch (with PREPARE_MPIRUN= for serial) makes it.
# A failed run is reported and the next task started; a bad-input error (task.sh exit 2: table,
# scene, sample, executable, task id) stops the loop, as do SIGINT/SIGTERM (passed on to the
# running task). Exit status: 0 all tasks done or skipped, 1 some failed, 2 stopped on bad input,
# 130/143 interrupted.
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
# shellcheck source=common.sh disable=SC1091  # (shellcheck -x follows it)
source "$HERE/common.sh"
set_log_tag "[run_local]"

spec="0-167"
task_args=()
while (($# > 0)); do
  case $1 in
    --tasks)
      (($# >= 2)) || die 2 "--tasks needs a value"
      spec=$2
      shift 2
      ;;
    --tasks=*) spec=${1#*=}; shift ;;
    --dry-run) task_args+=(--dry-run); shift ;;
    -h | --help) sed -n '3,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "${BASH_SOURCE[0]}"; exit 0 ;;
    *) die 2 "unknown argument '$1' (see --help)" ;;
  esac
done
export MPIRUN=${MPIRUN-}

tasks=()
IFS=, read -r -a parts <<<"$spec"
for part in "${parts[@]}"; do
  if [[ $part =~ ^([0-9]+)-([0-9]+)$ ]]; then
    a=$((10#${BASH_REMATCH[1]}))
    b=$((10#${BASH_REMATCH[2]}))
    ((a <= b)) || die 2 "--tasks: empty range '$part'"
    for ((t = a; t <= b; t++)); do tasks+=("$t"); done
  elif [[ $part =~ ^[0-9]+$ ]]; then
    tasks+=("$((10#$part))")
  else
    die 2 "--tasks: '$part' is not N or A-B (in '$spec')"
  fi
done
((${#tasks[@]} > 0)) || die 2 "--tasks: no task in '$spec'"

child=""
stop=0
# shellcheck disable=SC2317  # called from the traps
on_signal() {
  stop=$1
  log "received signal $1: stopping after the current task"
  # TERM, not INT: a background task.sh ignores SIGINT (bash), it passes TERM on to talus.
  if [[ -n $child ]]; then kill -TERM "$child" 2>/dev/null || true; fi
}
trap 'on_signal 130' INT
trap 'on_signal 143' TERM

failed=()
done_count=0
log "${#tasks[@]} task(s): $spec; MPIRUN='$MPIRUN'"
for t in "${tasks[@]}"; do
  "$HERE/task.sh" --task "$t" ${task_args[@]+"${task_args[@]}"} &
  child=$!
  while :; do
    status=0
    wait "$child" || status=$?
    kill -0 "$child" 2>/dev/null || break
  done
  child=""
  if ((stop)); then
    log "interrupted at task $t"
    exit "$stop"
  fi
  case $status in
    0) done_count=$((done_count + 1)) ;;
    2) die 2 "task $t: bad input (see above): stopping" ;;
    *) failed+=("$t"); log "task $t failed (exit status $status): going on" ;;
  esac
done
if ((${#failed[@]} > 0)); then
  log "${done_count} task(s) done or skipped, ${#failed[@]} failed: ${failed[*]}"
  exit 1
fi
log "${done_count} task(s) done or skipped"
