#!/bin/bash
# shellcheck source-path=SCRIPTDIR
# One run of the simple shear study: row N of the table, passed to `talus run` as --set overrides.
#
#   jobs/shear_study/task.sh [--task N] [--dry-run]
#
# N is --task, else $SLURM_ARRAY_TASK_ID. Runs, from the working folder $WORKDIR (default: the
# repository root; every relative path below is relative to it):
#
#   $MPIRUN $TALUS run $SCENE --set laws.0.friction=<mu_s> --set laws.0.rolling_friction=<mu_r>
#           -o $STUDY_DIR/<run_dir>
#
# Environment (defaults):
#   SCENE      input/shear.toml              scene file; its [sample] file must exist
#   STUDY_DIR  out/shear_study               run folders go to $STUDY_DIR/<run_dir>
#   TALUS      build/rel/talus               the talus executable
#   TABLE      jobs/shear_study/table.csv    the parameter table (make_table.py)
#   MPIRUN     srun                          launcher, split on spaces: "mpirun -n 2", or
#                                            empty (MPIRUN=) for a serial run
#   WORKDIR    the repository root
#   SUMMARY_NAME  the summary's file name (default: from the scene, shear.summary.json)
#
# Requeue-safe and idempotent:
#   - <run_dir>/<summary> exists with "completed": true  -> "skip", exit 0, nothing run;
#   - <run_dir> holds anything else (output of an interrupted or failed attempt, or a summary
#     with "completed": false) -> the run is restarted FROM SCRATCH with --overwrite: talus has
#     no checkpoint/restart yet, so an interrupted run loses its progress.
# SIGTERM/SIGINT are forwarded to the launcher (srun passes them on to the ranks): talus stops
# after the current step, writes what it has and exits 1.
#
# Exit status: 0 done or skipped, 2 bad task id / table / scene / sample / executable (nothing
# run), else the launcher's status (talus: 1 run failure or stopped by a signal, 2 bad input).
# Log lines (time stamp, task id, parameters, start, end, exit status) go to stderr; --dry-run
# prints the command on stdout (shell-quoted) and runs nothing.
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
# shellcheck source=common.sh disable=SC1091  # (shellcheck -x follows it)
source "$HERE/common.sh"

usage() {
  sed -n '3,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "${BASH_SOURCE[0]}"
}

task=${SLURM_ARRAY_TASK_ID:-}
dry_run=0
while (($# > 0)); do
  case $1 in
    --task)
      (($# >= 2)) || die 2 "--task needs a value"
      task=$2
      shift 2
      ;;
    --task=*) task=${1#*=}; shift ;;
    --dry-run) dry_run=1; shift ;;
    -h | --help) usage; exit 0 ;;
    *) die 2 "unknown argument '$1' (see --help)" ;;
  esac
done
set_log_tag "[task ${task:-?}]"

cd "${WORKDIR:-$ROOT}"
SCENE=${SCENE:-input/shear.toml}
STUDY_DIR=${STUDY_DIR:-out/shear_study}
TALUS=${TALUS:-build/rel/talus}
TABLE=${TABLE:-jobs/shear_study/table.csv}
MPIRUN=${MPIRUN-srun}

# ---- the row ---------------------------------------------------------------------------
[[ -n $task ]] || die 2 "no task id: pass --task N or set SLURM_ARRAY_TASK_ID (table $TABLE)"
[[ $task =~ ^[0-9]+$ ]] || die 2 "task id '$task' is not a non-negative integer (table $TABLE)"
task=$((10#$task))
set_log_tag "[task $task]"
[[ -f $TABLE ]] || die 2 "task $task: table $TABLE not found in $PWD (make it with jobs/shear_study/make_table.py)"
expected="task,friction,rolling_friction,run_dir"
header=$(head -n 1 "$TABLE" | tr -d '\r')
[[ $header == "$expected" ]] || die 2 "task $task: table $TABLE: header is '$header', expected '$expected'"
n_rows=$(awk 'NR > 1 && NF > 0 { n++ } END { print n + 0 }' "$TABLE")
row=$(awk -F, -v t="$task" 'NR > 1 && $1 == t { print; exit }' "$TABLE" | tr -d '\r')
[[ -n $row ]] || die 2 "task $task: out of range: table $TABLE has no row for it ($n_rows rows, tasks 0..$((n_rows - 1)))"
IFS=, read -r _ friction rolling run_dir extra <<<"$row"
[[ -n $friction && -n $rolling && -n $run_dir && -z ${extra:-} ]] ||
  die 2 "task $task: table $TABLE: malformed row '$row'"
[[ $run_dir =~ ^[A-Za-z0-9._/-]+$ && $run_dir != /* && $run_dir != *..* ]] ||
  die 2 "task $task: table $TABLE: run_dir '$run_dir' is not a plain relative path"
params="mu_s=$friction mu_r=$rolling"

# ---- scene, sample, previous output ----------------------------------------------------
[[ -f $SCENE ]] || die 2 "task $task: scene $SCENE not found in $PWD"
sample=$(scene_sample "$SCENE")
if [[ -n $sample && ! -f $sample ]]; then
  msg="task $task: prepared sample $sample (the [sample] file of $SCENE) not found in $PWD: make it first (jobs/shear_study/prepare.sbatch, or $TALUS prepare $SCENE)"
  if ((dry_run)); then
    log "warning: $msg"
  else
    die 2 "$msg"
  fi
fi
summary_name=${SUMMARY_NAME:-$(scene_summary_name "$SCENE")}
out_dir="$STUDY_DIR/$run_dir"
summary="$out_dir/$summary_name"

if summary_completed "$summary"; then
  log "skip: $summary says \"completed\": true ($params)"
  exit 0
fi
overwrite=()
if [[ -d $out_dir && -n $(ls -A "$out_dir") ]]; then
  overwrite=(--overwrite)
  if [[ -f $summary ]]; then
    why="$summary says \"completed\": false"
  else
    why="$out_dir holds the output of an earlier, unfinished attempt"
  fi
  log "$why: restarting the run from scratch with --overwrite (talus has no checkpoint/restart yet)"
fi

# ---- the command -----------------------------------------------------------------------
launcher=()
read -r -a launcher <<<"$MPIRUN"
cmd=(${launcher[@]+"${launcher[@]}"} "$TALUS" run "$SCENE"
  --set "laws.0.friction=$friction"
  --set "laws.0.rolling_friction=$rolling"
  -o "$out_dir" ${overwrite[@]+"${overwrite[@]}"})
cmd_line=$(shell_join "${cmd[@]}")

if ((dry_run)); then
  log "dry run ($params): not running"
  printf '%s\n' "$cmd_line"
  exit 0
fi

if ((${#launcher[@]} > 0)) && ! command -v "${launcher[0]}" >/dev/null; then
  die 2 "task $task: launcher '${launcher[0]}' (MPIRUN='$MPIRUN') not found: set MPIRUN= for a serial run or MPIRUN='mpirun -n 2'"
fi
[[ -x $TALUS ]] || command -v "$TALUS" >/dev/null ||
  die 2 "task $task: talus executable $TALUS not found in $PWD (build it, or set TALUS)"

mkdir -p "$out_dir"
log "start: $params run_dir=$out_dir host=$(hostname) job=${SLURM_JOB_ID:-none} array_job=${SLURM_ARRAY_JOB_ID:-none} restart_count=${SLURM_RESTART_COUNT:-0}"
log "command: $cmd_line"
start=$(date +%s)

# Run in the background and wait, so that a SIGTERM (e.g. sbatch --signal=B:TERM@120, or a
# preemption) is handled at once and passed on to talus instead of waiting for it to end.
child=""
pending=""
# shellcheck disable=SC2317  # called from the traps
forward() {
  log "received SIG$1: passing it on to talus (it stops after the current step and writes what it has; a new attempt restarts from scratch)"
  if [[ -n $child ]]; then
    kill -s "$1" "$child" 2>/dev/null || true
  else
    pending=$1
  fi
}
trap 'forward TERM' TERM
trap 'forward INT' INT
"${cmd[@]}" &
child=$!
if [[ -n $pending ]]; then kill -s "$pending" "$child" 2>/dev/null || true; fi
while :; do
  status=0
  wait "$child" || status=$?
  kill -0 "$child" 2>/dev/null || break # else wait was interrupted by a signal: wait again
done
trap - TERM INT
elapsed=$(($(date +%s) - start))

if ((status == 0)); then
  if summary_completed "$summary"; then
    log "end: exit status 0 after ${elapsed} s: completed ($params)"
  else
    log "end: exit status 0 after ${elapsed} s, but $summary is missing or says \"completed\": false ($params)"
  fi
else
  log "end: exit status $status after ${elapsed} s: FAILED or stopped ($params); the next attempt restarts it from scratch"
fi
exit "$status"
