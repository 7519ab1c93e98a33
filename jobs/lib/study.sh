# shellcheck shell=bash
# The machinery the parameter studies share (jobs/biaxial_study/, jobs/shear_study/): logging,
# the scene reader, one task (task.sh), tasks in a row without SLURM (run_local.sh), the
# prepare -> array -> collect chain (submit.sh) and the census of the runs (collect.sh). Not a
# program: a study's common.sh sets what is its own and sources this file:
#
#   STUDY           the study's folder name under jobs/ and its default output folder under
#                   out/ (biaxial_study)
#   STUDY_PROTOCOL  the scene table whose `summary` key names the run summary (biaxial)
#   STUDY_SCENE     the default scene (input/biaxial.toml)
#   STUDY_TASKS     all its tasks, as --array takes them (0-629)
#   STUDY_COLUMNS   the table's parameter columns, each "column:scene key:label", in the
#                   table's order between `task` and `run_dir`
#                   (friction:laws.0.friction:mu_s ...)
#   STUDY_ANALYSE   optional: the options of the `talus analyse` that a completed run gets
#                   before its task ends (shear: --frames all); unset or empty: no analysis
#
# The scripts of a study keep their own header (their --help) and call study_task,
# study_run_local, study_submit or study_census from here.

STUDY_LIB=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
STUDY_ROOT=$(cd "$STUDY_LIB/../.." && pwd)
STUDY_HOME="$STUDY_ROOT/jobs/$STUDY"

# log MESSAGE...: one time-stamped line on stderr, prefixed with $LOG_TAG.
log() {
  printf '%s %s %s\n' "$(date '+%Y-%m-%dT%H:%M:%S%z')" "${LOG_TAG:-[$STUDY]}" "$*" >&2
}

# set_log_tag TAG: the prefix of the following log lines.
set_log_tag() {
  LOG_TAG=$1
}

# die STATUS MESSAGE...: log an error and exit with STATUS.
die() {
  local status=$1
  shift
  log "error: $*"
  exit "$status"
}

# usage: the calling script's header comment (from line 3 to `set -euo pipefail`).
usage() {
  sed -n '3,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0"
}

# toml_string FILE SECTION KEY: prints the string value of KEY in the table [SECTION] of the
# TOML file FILE (basic "..." or literal '...' string on one line), or nothing if absent.
# Enough for the scene keys read here (sample.file, output.file, <protocol>.summary); talus
# itself remains the reference reader.
toml_string() {
  awk -v want="[$2]" -v key="$3" '
    /^[[:space:]]*\[/ {
      sec = $0; sub(/#.*/, "", sec); gsub(/[[:space:]]/, "", sec)
      in_sec = (sec == want); next
    }
    in_sec {
      line = $0; sub(/^[[:space:]]*/, "", line)
      if (index(line, key) != 1) next
      rest = substr(line, length(key) + 1)
      if (rest !~ /^[[:space:]]*=/) next
      sub(/^[[:space:]]*=[[:space:]]*/, "", rest)
      q = substr(rest, 1, 1)
      if (q != "\"" && q != "\047") next
      rest = substr(rest, 2); i = index(rest, q)
      if (i > 0) { print substr(rest, 1, i - 1); exit }
    }' "$1"
}

# scene_sample FILE: the prepared sample named by the scene ([sample] file).
scene_sample() {
  toml_string "$1" sample file
}

# scene_output_name FILE: the file name of the run's HDF5 output ([output] file, default
# talus.h5, without its folder).
scene_output_name() {
  local out
  out=$(toml_string "$1" output file)
  out=${out:-talus.h5}
  printf '%s\n' "${out##*/}"
}

# scene_summary_name FILE: the file name of the run summary talus writes for the scene:
# [$STUDY_PROTOCOL] summary if set, else <stem of [output] file (default talus.h5)>.summary.json.
scene_summary_name() {
  local name out
  name=$(toml_string "$1" "$STUDY_PROTOCOL" summary)
  if [[ -n "$name" ]]; then
    printf '%s\n' "$name"
    return
  fi
  out=$(scene_output_name "$1")
  printf '%s.summary.json\n' "${out%.*}"
}

# summary_completed FILE: true (status 0) if the summary JSON FILE says "completed": true.
summary_completed() {
  [[ -f "$1" ]] && grep -Eq '"completed"[[:space:]]*:[[:space:]]*true' "$1"
}

# summary_failure FILE: prints the "failure" text of the summary JSON FILE (a run that talus
# stopped because its test became invalid, e.g. a biaxial sample leaking through its
# membranes); status 1 and nothing printed when there is none.
summary_failure() {
  [[ -f "$1" ]] || return 1
  local text
  text=$(sed -n 's/^[[:space:]]*"failure":[[:space:]]*"\(.*\)",\{0,1\}[[:space:]]*$/\1/p' "$1" | head -n 1)
  [[ -n $text ]] || return 1
  printf '%s\n' "$text"
}

# shell_join WORD...: the words as one command line that a shell reads back as the same
# words (quoted with printf %q only where needed).
shell_join() {
  local w q out=""
  for w in "$@"; do
    if [[ $w =~ ^[A-Za-z0-9_./=:%@,+-]+$ ]]; then
      q=$w
    else
      printf -v q '%q' "$w"
    fi
    out+="${out:+ }$q"
  done
  printf '%s\n' "$out"
}

# table_header: the header the study's table must have.
table_header() {
  local spec out=task
  for spec in "${STUDY_COLUMNS[@]}"; do out+=",${spec%%:*}"; done
  printf '%s,run_dir\n' "$out"
}

# check_table_header TABLE CONTEXT: dies (status 2) unless TABLE starts with table_header.
check_table_header() {
  local expected header
  expected=$(table_header)
  header=$(head -n 1 "$1" | tr -d '\r')
  [[ $header == "$expected" ]] || die 2 "${2}table $1: header is '$header', expected '$expected'"
}

# study_task [--task N] [--dry-run]: task.sh (its header says what it does).
study_task() {
  local task=${SLURM_ARRAY_TASK_ID:-} dry_run=0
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

  cd "${WORKDIR:-$STUDY_ROOT}" || die 2 "working folder ${WORKDIR:-$STUDY_ROOT} not found"
  SCENE=${SCENE:-$STUDY_SCENE}
  STUDY_DIR=${STUDY_DIR:-out/$STUDY}
  TALUS=${TALUS:-build/release/talus}
  TABLE=${TABLE:-jobs/$STUDY/table.csv}
  MPIRUN=${MPIRUN-srun}

  # ---- the row ---------------------------------------------------------------------------
  [[ -n $task ]] || die 2 "no task id: pass --task N or set SLURM_ARRAY_TASK_ID (table $TABLE)"
  [[ $task =~ ^[0-9]+$ ]] || die 2 "task id '$task' is not a non-negative integer (table $TABLE)"
  task=$((10#$task))
  set_log_tag "[task $task]"
  [[ -f $TABLE ]] || die 2 "task $task: table $TABLE not found in $PWD (make it with jobs/$STUDY/make_table.py)"
  check_table_header "$TABLE" "task $task: "
  local n_rows row
  n_rows=$(awk 'NR > 1 && NF > 0 { n++ } END { print n + 0 }' "$TABLE")
  row=$(awk -F, -v t="$task" 'NR > 1 && $1 == t { print; exit }' "$TABLE" | tr -d '\r')
  [[ -n $row ]] || die 2 "task $task: out of range: table $TABLE has no row for it ($n_rows rows, tasks 0..$((n_rows - 1)))"
  local fields=() n_cols=${#STUDY_COLUMNS[@]} f
  IFS=, read -r -a fields <<<"$row"
  ((${#fields[@]} == n_cols + 2)) || die 2 "task $task: table $TABLE: malformed row '$row'"
  for f in "${fields[@]}"; do [[ -n $f ]] || die 2 "task $task: table $TABLE: malformed row '$row'"; done
  local run_dir=${fields[n_cols + 1]}
  [[ $run_dir =~ ^[A-Za-z0-9._/-]+$ && $run_dir != /* && $run_dir != *..* ]] ||
    die 2 "task $task: table $TABLE: run_dir '$run_dir' is not a plain relative path"
  # The --set overrides and the parameters' labels, column by column.
  local sets=() params="" k spec key label
  for ((k = 0; k < n_cols; k++)); do
    spec=${STUDY_COLUMNS[k]#*:}
    key=${spec%%:*}
    label=${spec#*:}
    sets+=(--set "$key=${fields[k + 1]}")
    params+="${params:+ }$label=${fields[k + 1]}"
  done
  # EXTRA_SETS: overrides for every run of the study, after the table's (a smoke test:
  # EXTRA_SETS="biaxial.axial_strain=0.001", with its own STUDY_DIR).
  local extra_items=() item
  read -r -a extra_items <<<"${EXTRA_SETS:-}"
  for item in ${extra_items[@]+"${extra_items[@]}"}; do
    [[ $item =~ ^[A-Za-z_][A-Za-z0-9_.]*=[^[:space:]]+$ ]] ||
      die 2 "task $task: EXTRA_SETS item '$item' is not key=value (EXTRA_SETS='$EXTRA_SETS')"
    sets+=(--set "$item")
    params+=" $item"
  done

  # ---- scene, sample, previous output ----------------------------------------------------
  [[ -f $SCENE ]] || die 2 "task $task: scene $SCENE not found in $PWD"
  local sample msg
  sample=$(scene_sample "$SCENE")
  if [[ -n $sample && ! -f $sample ]]; then
    msg="task $task: prepared sample $sample (the [sample] file of $SCENE) not found in $PWD: make it first (jobs/$STUDY/prepare.sbatch, or $TALUS prepare $SCENE)"
    if ((dry_run)); then
      log "warning: $msg"
    else
      die 2 "$msg"
    fi
  fi
  local summary_name out_dir summary
  summary_name=${SUMMARY_NAME:-$(scene_summary_name "$SCENE")}
  out_dir="$STUDY_DIR/$run_dir"
  summary="$out_dir/$summary_name"
  # The study's analysis of a completed run (STUDY_ANALYSE): <output stem>.analysis.h5.
  local output analysis="" analyse_cmd=()
  output="$out_dir/$(scene_output_name "$SCENE")"
  if [[ -n ${STUDY_ANALYSE[*]:-} ]]; then
    analysis="${output%.*}.analysis.h5"
    analyse_cmd=("$TALUS" analyse "$output" -o "$analysis" --overwrite "${STUDY_ANALYSE[@]}")
  fi

  # One attempt per task at a time: a lock next to the run folder (<run_dir>.lock), held
  # from here to the end of talus (which inherits it), so that a resubmission while an
  # earlier attempt still runs is refused instead of writing into the same folder.
  if ((!dry_run)); then
    local lock="$out_dir.lock"
    mkdir -p "$(dirname "$out_dir")" || die 2 "task $task: cannot create $(dirname "$out_dir")"
    command -v flock >/dev/null || die 2 "task $task: flock (util-linux) not found: it guards a run folder against two attempts"
    exec {task_lock_fd}>>"$lock" || die 2 "task $task: cannot open the lock $lock"
    # A requeued attempt can start while SLURM is still tearing the previous one down: wait
    # a little (STUDY_LOCK_WAIT seconds) before calling it a second attempt.
    local wait_s=${STUDY_LOCK_WAIT:-30}
    [[ $wait_s =~ ^[0-9]+$ ]] || die 2 "task $task: STUDY_LOCK_WAIT='$wait_s' is not a whole number of seconds"
    flock -w "$wait_s" "$task_lock_fd" ||
      die 2 "task $task: another attempt is running in $out_dir (it holds $lock; waited ${wait_s} s): not starting a second one; wait for it or scancel it"
  fi
  if summary_completed "$summary"; then
    if [[ -n $analysis && ! -f $analysis ]]; then
      log "$summary says \"completed\": true but $analysis is missing: analysing only ($params)"
      ((dry_run)) && exit 0
      task_analyse
      exit $?
    fi
    log "skip: $summary says \"completed\": true ($params)"
    exit 0
  fi
  local failure
  if failure=$(summary_failure "$summary"); then
    log "not rerun: the run failed ($params): $failure. It would fail the same way again; to run it anyway, remove $out_dir"
    exit 1
  fi
  # Every attempt passes --restart: talus continues from the newest valid checkpoint in the
  # run folder (<output stem>.checkpoint/, written every CHECKPOINT_MINUTES and on SIGTERM),
  # or starts from step 0 when there is none; --overwrite lets it replace what an unfinished
  # attempt left.
  local overwrite=() why checkpoint=""
  if [[ -d $out_dir && -n $(ls -A "$out_dir") ]]; then
    overwrite=(--overwrite)
    if [[ -f $summary ]]; then
      why="$summary says \"completed\": false"
    else
      why="$out_dir holds the output of an earlier, unfinished attempt"
    fi
    checkpoint=$(find "$out_dir" -mindepth 2 -maxdepth 2 -path '*.checkpoint/step-*' ! -name '*.tmp' 2>/dev/null | sort | tail -n 1)
    if [[ -n $checkpoint ]]; then
      log "$why: resuming from the newest valid checkpoint (${checkpoint#"$out_dir"/} or an older one)"
    else
      log "$why: no checkpoint: restarting the run from scratch"
    fi
  fi

  # ---- the command -----------------------------------------------------------------------
  local launcher=() cmd cmd_line
  read -r -a launcher <<<"$MPIRUN"
  cmd=(${launcher[@]+"${launcher[@]}"} "$TALUS" run "$SCENE" "${sets[@]}"
    -o "$out_dir" --restart --checkpoint-minutes "${CHECKPOINT_MINUTES:-30}"
    ${overwrite[@]+"${overwrite[@]}"})
  cmd_line=$(shell_join "${cmd[@]}")

  if ((dry_run)); then
    log "dry run ($params): not running"
    [[ -z $analysis ]] || log "a completed run is then analysed: $(shell_join "${analyse_cmd[@]}")"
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
  local start status elapsed
  start=$(date +%s)

  # Run in the background and wait, so that a SIGTERM (e.g. sbatch --signal=B:TERM@120, or a
  # preemption) is handled at once and passed on to talus instead of waiting for it to end.
  task_child=""
  task_pending=""
  task_signalled=""
  task_launcher=""
  ((${#launcher[@]} == 0)) || task_launcher=$(basename "${launcher[0]}")
  trap 'task_forward TERM' TERM
  trap 'task_forward INT' INT
  "${cmd[@]}" &
  task_child=$!
  if [[ -n $task_pending ]]; then task_forward "$task_pending"; fi
  while :; do
    status=0
    wait "$task_child" || status=$?
    kill -0 "$task_child" 2>/dev/null || break # else wait was interrupted by a signal: wait again
  done
  trap - TERM INT
  elapsed=$(($(date +%s) - start))

  if ((status == 0)); then
    if summary_completed "$summary"; then
      log "end: exit status 0 after ${elapsed} s: completed ($params)"
      [[ -z $analysis ]] || task_analyse || status=$?
    else
      log "end: exit status 0 after ${elapsed} s, but $summary is missing or says \"completed\": false ($params)"
    fi
  elif failure=$(summary_failure "$summary"); then
    log "end: exit status $status after ${elapsed} s: the run FAILED ($params): $failure; not to be rerun (it would fail the same way)"
  else
    log "end: exit status $status after ${elapsed} s: FAILED or stopped ($params); the next attempt resumes it from its last checkpoint"
    # talus has ended and nothing more is written here: let the lock go before the requeue, so
    # that the next attempt (which may start as soon as SLURM accepts it, while this script is
    # still being ended) finds it free.
    exec {task_lock_fd}>&-
    task_requeue
  fi
  exit "$status"
}

# task_analyse: study_task's `talus analyse` of the completed run (analyse_cmd, serial: it
# reads one file); its output is written through a temporary file, so a missing
# $analysis means not done. A failure is the task's (exit 1): the next attempt skips the
# run and analyses it again.
task_analyse() {
  local start status=0
  start=$(date +%s)
  log "analysis: $(shell_join "${analyse_cmd[@]}")"
  "${analyse_cmd[@]}" || status=$?
  if ((status == 0)) && [[ -f $analysis ]]; then
    log "analysis done after $(($(date +%s) - start)) s: $analysis"
    return 0
  fi
  log "error: the analysis of $output failed (exit status $status): the next attempt of this task analyses it again"
  return 1
}

# task_requeue: after a stop by SIGTERM (the time limit's --signal, a preemption) under SLURM,
# requeues this task so that it resumes from the checkpoint talus wrote on the signal. Off with
# STUDY_REQUEUE=0; at most STUDY_MAX_REQUEUES (default 20) times, so that a run that makes no
# progress does not cycle for ever.
task_requeue() {
  [[ -n ${task_signalled:-} && -n ${SLURM_JOB_ID:-} && ${STUDY_REQUEUE:-1} != 0 ]] || return 0
  local count=${SLURM_RESTART_COUNT:-0} limit=${STUDY_MAX_REQUEUES:-20}
  if ((count >= limit)); then
    log "not requeued: already requeued $count times (STUDY_MAX_REQUEUES=$limit)"
    return 0
  fi
  if ! command -v scontrol >/dev/null; then
    log "not requeued: scontrol not found"
    return 0
  fi
  # This task only: an array task by <array job>_<task> (the bare job id of an array's task
  # can be the array's own id, and requeueing that requeues every task of the array).
  local id=$SLURM_JOB_ID
  if [[ -n ${SLURM_ARRAY_JOB_ID:-} && -n ${SLURM_ARRAY_TASK_ID:-} ]]; then
    id=${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}
  fi
  # Logged first: SLURM ends this job as soon as the requeue is accepted.
  log "requeueing job $id (attempt $((count + 1)) of at most $limit): it resumes from its checkpoint"
  if ! scontrol requeue "$id"; then
    log "warning: scontrol requeue $id failed (the partition or job may not allow --requeue); resubmit the task to resume it"
  fi
}

# task_forward SIGNAL: study_task's trap: the signal passed on to the running talus.
# Under SLURM with srun as the launcher the signal goes to the job's steps through scancel:
# srun itself takes a SIGTERM as an order to cancel the step and kills talus (exit 137,
# nothing written), whereas `scancel --signal` delivers it to the tasks and leaves the step
# alone (measured with slurm-wlm 22.05).
# shellcheck disable=SC2317  # called from the traps
task_forward() {
  log "received SIG$1: passing it on to talus (it writes a checkpoint and what it has, and stops after the current step)"
  task_signalled=$1
  if [[ -z $task_child ]]; then
    task_pending=$1
  elif [[ ${task_launcher:-} == srun && -n ${SLURM_JOB_ID:-} ]] && command -v scancel >/dev/null; then
    scancel --signal="$1" "$SLURM_JOB_ID" || kill -s "$1" "$task_child" 2>/dev/null || true
  else
    kill -s "$1" "$task_child" 2>/dev/null || true
  fi
}

# expand_tasks SPEC WHAT: the task ids of an sbatch --array list (N, A-B, comma-separated, an
# optional %N throttle) into the array `tasks`; WHAT names the option in error messages.
expand_tasks() {
  local spec=${1%\%*} what=$2 parts=() part a b t
  [[ $1 == "$spec" || ${1##*%} =~ ^[0-9]+$ ]] || die 2 "$what: bad throttle in '$1'"
  IFS=, read -r -a parts <<<"$spec"
  for part in ${parts[@]+"${parts[@]}"}; do
    if [[ $part =~ ^([0-9]+)-([0-9]+)$ ]]; then
      a=$((10#${BASH_REMATCH[1]}))
      b=$((10#${BASH_REMATCH[2]}))
      ((a <= b)) || die 2 "$what: empty range '$part'"
      for ((t = a; t <= b; t++)); do tasks+=("$t"); done
    elif [[ $part =~ ^[0-9]+$ ]]; then
      tasks+=("$((10#$part))")
    else
      die 2 "$what: '$part' is not N or A-B (in '$1')"
    fi
  done
}

# study_run_local [--tasks SPEC] [--dry-run]: run_local.sh (its header says what it does).
study_run_local() {
  set_log_tag "[run_local]"
  local spec=$STUDY_TASKS task_args=()
  while (($# > 0)); do
    case $1 in
      --tasks)
        (($# >= 2)) || die 2 "--tasks needs a value"
        spec=$2
        shift 2
        ;;
      --tasks=*) spec=${1#*=}; shift ;;
      --dry-run) task_args+=(--dry-run); shift ;;
      -h | --help) usage; exit 0 ;;
      *) die 2 "unknown argument '$1' (see --help)" ;;
    esac
  done
  export MPIRUN=${MPIRUN-}

  local tasks=()
  expand_tasks "$spec" --tasks
  ((${#tasks[@]} > 0)) || die 2 "--tasks: no task in '$spec'"

  local_child=""
  local_stop=0
  trap 'local_on_signal 130' INT
  trap 'local_on_signal 143' TERM

  local failed=() done_count=0 status
  log "${#tasks[@]} task(s): $spec; MPIRUN='$MPIRUN'"
  for t in "${tasks[@]}"; do
    "$STUDY_HOME/task.sh" --task "$t" ${task_args[@]+"${task_args[@]}"} &
    local_child=$!
    while :; do
      status=0
      wait "$local_child" || status=$?
      kill -0 "$local_child" 2>/dev/null || break
    done
    local_child=""
    if ((local_stop)); then
      log "interrupted at task $t"
      exit "$local_stop"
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
}

# local_on_signal STATUS: study_run_local's trap: stop after the current task.
# shellcheck disable=SC2317  # called from the traps
local_on_signal() {
  local_stop=$1
  log "received signal $1: stopping after the current task"
  # TERM, not INT: a background task.sh ignores SIGINT (bash), it passes TERM on to talus.
  if [[ -n $local_child ]]; then kill -TERM "$local_child" 2>/dev/null || true; fi
}

# study_submit [--dry-run] [--array SPEC] [-- SBATCH_OPTION ...]: submit.sh (its header says
# what it does).
study_submit() {
  set_log_tag "[submit]"
  submit_dry_run=0
  local array_spec="" extra=()
  while (($# > 0)); do
    case $1 in
      --dry-run) submit_dry_run=1; shift ;;
      --array)
        (($# >= 2)) || die 2 "--array needs a value"
        array_spec=$2
        shift 2
        ;;
      --array=*) array_spec=${1#*=}; shift ;;
      --) shift; extra=("$@"); break ;;
      -h | --help) usage; exit 0 ;;
      *) die 2 "unknown argument '$1' (see --help)" ;;
    esac
  done

  cd "$STUDY_ROOT" || die 2 "repository root $STUDY_ROOT not found"
  export STUDY_DIR=${STUDY_DIR:-out/$STUDY}
  local logs="$STUDY_DIR/logs"
  SBATCH=${SBATCH:-sbatch}
  exec 3>&1

  if ((submit_dry_run)); then
    log "dry run: these sbatch commands would be run (nothing is submitted):"
  else
    command -v "$SBATCH" >/dev/null || die 2 "$SBATCH not found: is this a SLURM login node? (--dry-run shows the commands)"
    mkdir -p "$logs"
  fi

  local array_opts=() prepare_id array_id collect_id
  [[ -z $array_spec ]] || array_opts=(--array="$array_spec")
  prepare_id=$(submit_job prepare --output="$logs/%x_%j.out" "jobs/$STUDY/prepare.sbatch")
  array_id=$(submit_job array --dependency=afterok:"$prepare_id" --kill-on-invalid-dep=yes \
    --output="$logs/%x_%A_%a.out" ${array_opts[@]+"${array_opts[@]}"} \
    ${extra[@]+"${extra[@]}"} "jobs/$STUDY/array.sbatch")
  local collect_args=()  # an argument of the script, not --export (which splits on commas)
  [[ -z $array_spec ]] || collect_args=(--tasks "$array_spec")
  collect_id=$(submit_job collect --dependency=afterany:"$array_id" --output="$logs/%x_%j.out" \
    "jobs/$STUDY/collect.sh" ${collect_args[@]+"${collect_args[@]}"})

  if ((submit_dry_run)); then
    log "dependency chain: prepare $prepare_id -> (afterok) array $array_id -> (afterany) collect $collect_id"
  else
    log "dependency chain: prepare $prepare_id -> (afterok) array $array_id -> (afterany) collect $collect_id; logs in $logs, results in $STUDY_DIR (squeue -u \$USER; sacct -j $array_id)"
  fi
}

# submit_job NAME ARGS...: prints the job id (a dry run prints the command on the script's
# stdout, fd 3, and a placeholder id NAME_JOBID).
submit_job() {
  local name=$1 out id
  shift
  local cmd=("$SBATCH" --parsable --chdir="$STUDY_ROOT" "$@")
  if ((submit_dry_run)); then
    shell_join "${cmd[@]}" >&3
    echo "${name^^}_JOBID"
    return
  fi
  out=$("${cmd[@]}") || die 1 "sbatch failed for the $name job: ${cmd[*]}"
  id=${out%%;*}
  [[ $id =~ ^[0-9]+$ ]] || die 1 "could not read a job id from sbatch --parsable output '$out' ($name job)"
  log "submitted the $name job: $id"
  echo "$id"
}

# study_census [--tasks SPEC]: collect.sh's census of the runs. From the working folder
# (WORKDIR, else the repository root), for every row of $TABLE (only the tasks of SPEC, else
# of $TASKS, when given), classifies $STUDY_DIR/<run_dir>/<summary> as
# complete, failed (a "failure" in the summary: not listed for a rerun), incomplete, partial
# or missing; writes $STUDY_DIR/collect.csv and
# $STUDY_DIR/missing_tasks.txt. Sets SCENE, STUDY_DIR, TABLE, PYTHON (defaults),
# summary_name, census_total, census_complete and census_not_complete (the ids, as an
# sbatch --array list; empty when all are complete).
study_census() {
  set_log_tag "[collect]"
  local task_spec=${TASKS:-}
  while (($# > 0)); do
    case $1 in
      --tasks)
        (($# >= 2)) || die 2 "--tasks needs a value"
        task_spec=$2
        shift 2
        ;;
      --tasks=*) task_spec=${1#*=}; shift ;;
      -h | --help) usage; exit 0 ;;
      *) die 2 "unknown argument '$1' (see --help)" ;;
    esac
  done
  cd "${WORKDIR:-$STUDY_ROOT}" || die 2 "working folder ${WORKDIR:-$STUDY_ROOT} not found"
  SCENE=${SCENE:-$STUDY_SCENE}
  STUDY_DIR=${STUDY_DIR:-out/$STUDY}
  TABLE=${TABLE:-jobs/$STUDY/table.csv}
  PYTHON=${PYTHON:-/usr/bin/python3}

  [[ -f $TABLE ]] || die 2 "table $TABLE not found in $PWD"
  [[ -d $STUDY_DIR ]] || die 2 "study folder $STUDY_DIR not found in $PWD"
  check_table_header "$TABLE" ""
  if [[ -n ${SUMMARY_NAME:-} ]]; then
    summary_name=$SUMMARY_NAME
  elif [[ -f $SCENE ]]; then
    summary_name=$(scene_summary_name "$SCENE")
  else
    summary_name=$STUDY_PROTOCOL.summary.json
  fi

  # --tasks SPEC or TASKS (an sbatch --array list; submit.sh passes its --array): only these
  # rows count.
  local -A wanted=()
  if [[ -n $task_spec ]]; then
    local tasks=() t
    expand_tasks "$task_spec" "--tasks (TASKS)"
    ((${#tasks[@]} > 0)) || die 2 "--tasks (TASKS): no task in '$task_spec'"
    for t in "${tasks[@]}"; do wanted[$t]=1; done
  fi
  local -A count=([complete]=0 [failed]=0 [incomplete]=0 [partial]=0 [missing]=0)
  local not_complete=() report="$STUDY_DIR/collect.csv" task run_dir dir summary status line
  echo "task,status,run_dir" >"$report"
  census_total=0
  while IFS= read -r line; do
    line=${line%$'\r'}
    task=${line%%,*}
    [[ $task == task || -z $task ]] && continue
    if ((${#wanted[@]} > 0)) && [[ -z ${wanted[$task]:-} ]]; then continue; fi
    run_dir=${line##*,}
    dir="$STUDY_DIR/$run_dir"
    summary="$dir/$summary_name"
    if summary_completed "$summary"; then
      status=complete
    elif summary_failure "$summary" >/dev/null; then
      status=failed
    elif [[ -f $summary ]]; then
      status=incomplete
    elif [[ -d $dir && -n $(ls -A "$dir") ]]; then
      status=partial
    else
      status=missing
    fi
    count[$status]=$((count[$status] + 1))
    census_total=$((census_total + 1))
    echo "$task,$status,$run_dir" >>"$report"
    if [[ $status == failed ]]; then
      log "failed: task $task, $dir: $(summary_failure "$summary") (not to be rerun: it would fail the same way)"
    elif [[ $status != complete ]]; then
      not_complete+=("$task")
      [[ $status == missing ]] || log "$status: task $task, $dir"
    fi
  done <"$TABLE"

  # The ids as an sbatch --array list: 3,5-9,17
  census_not_complete=""
  if ((${#not_complete[@]} > 0)); then
    census_not_complete=$(printf '%s\n' "${not_complete[@]}" | awk '
      function flush() { out = out (out == "" ? "" : ",") (a == b ? a : a "-" b) }
      NR == 1 { a = b = $1; next }
      $1 == b + 1 { b = $1; next }
      { flush(); a = b = $1 }
      END { flush(); print out }')
  fi
  # shellcheck disable=SC2034  # read by the study's collect.sh
  census_complete=${count[complete]}
  printf '%s\n' "$census_not_complete" >"$STUDY_DIR/missing_tasks.txt"
  log "$census_total runs: ${count[complete]} complete, ${count[failed]} failed, ${count[incomplete]} incomplete, ${count[partial]} partial, ${count[missing]} missing (per run: $report)"
  if [[ -n $census_not_complete ]]; then
    log "not complete: tasks $census_not_complete (also in $STUDY_DIR/missing_tasks.txt); to run them again: jobs/$STUDY/submit.sh --array '$census_not_complete' (completed runs are skipped in any case)"
  fi
}

# study_collect NOTHING [--tasks SPEC]: the start of a collect.sh: study_census, then exit 1
# when no run is complete (logging "no completed run: NOTHING"). Sets collect_status: 0, or 1
# when some runs are not complete.
study_collect() {
  local nothing=$1
  shift
  study_census "$@"
  # shellcheck disable=SC2034  # read by the study's collect.sh
  collect_status=$([[ -z $census_not_complete ]] && echo 0 || echo 1)
  if ((census_complete == 0)); then
    log "no completed run: $nothing"
    exit 1
  fi
}

# study_figures KIND [OPTION...]: collect.sh's study-level results: tools/study_figures.py
# KIND (biaxial or shear) on $STUDY_DIR/runs with the options, written to
# $STUDY_DIR/figures/KIND.* (fits, tables, figures). Too few runs for some fit or figure is
# logged, not an error (a partial study); a failure to read the runs is: status 1.
study_figures() {
  local cmd=("$STUDY_ROOT/tools/study_figures.py" "$1" --dir "$STUDY_DIR/runs" -o "$STUDY_DIR/figures/$1" "${@:2}")
  local status=0
  log "study-level results: $PYTHON $(shell_join "${cmd[@]}")"
  "$PYTHON" "${cmd[@]}" || status=$?
  case $status in
    0) return 0 ;;
    1) log "warning: too few runs for some of the study-level fits or figures (see above)"; return 0 ;;
    *) log "error: tools/study_figures.py failed (exit status $status)"; return 1 ;;
  esac
}
