#!/bin/bash
# shellcheck source-path=SCRIPTDIR
# Collects the simple shear study: lists the runs that are missing or incomplete and tabulates
# and plots the critical state of the completed ones.
#
#   jobs/shear_study/collect.sh            (or as a SLURM job: submit.sh queues it last)
#
# For every row of $TABLE it looks at $STUDY_DIR/<run_dir>/<summary> and classifies the run:
#   complete    the summary says "completed": true
#   incomplete  the summary says "completed": false (the run ended before gamma was reached)
#   partial     output but no summary (interrupted or failed attempt)
#   missing     no output at all
# and writes $STUDY_DIR/collect.csv (task,status,run_dir) and $STUDY_DIR/missing_tasks.txt
# (the task ids not complete, as an sbatch --array list). Then it runs
#   $PYTHON jobs/shear_study/collect_plot.py --table $TABLE --dir $STUDY_DIR -o $STUDY_DIR
# which writes $STUDY_DIR/critical_state.csv (one row per completed run: mu_s, mu_r, mu_wall,
# mu_wall_error, mu_star, mu_star_error, nu, nu_error, I) and $STUDY_DIR/mu_star_map.png.
# Environment: STUDY_DIR, TABLE, SCENE, SUMMARY_NAME, WORKDIR as for task.sh; PYTHON
# (/usr/bin/python3, which needs matplotlib).
# Exit status: 0 all runs complete and tabulated, 1 some runs not complete (the others are
# still tabulated) or collect_plot.py failed, 2 bad table or study folder.
#SBATCH --job-name=shear-collect
#SBATCH --ntasks=1
#SBATCH --time=00:30:00
#SBATCH --output=out/shear_study/logs/%x_%j.out
set -euo pipefail

# sbatch runs a copy of this script: find the study folder from the working folder then.
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
[[ -f $HERE/common.sh ]] || HERE=$PWD/jobs/shear_study
if [[ ! -f $HERE/common.sh ]]; then
  echo "collect.sh: error: $HERE/common.sh not found: run from the repository root (or sbatch --chdir=<root>)" >&2
  exit 2
fi
# shellcheck source=common.sh disable=SC1091  # (shellcheck -x follows it)
source "$HERE/common.sh"
set_log_tag "[collect]"
cd "${WORKDIR:-$HERE/../..}"

SCENE=${SCENE:-input/shear.toml}
STUDY_DIR=${STUDY_DIR:-out/shear_study}
TABLE=${TABLE:-jobs/shear_study/table.csv}
PYTHON=${PYTHON:-/usr/bin/python3}

[[ -f $TABLE ]] || die 2 "table $TABLE not found in $PWD"
[[ -d $STUDY_DIR ]] || die 2 "study folder $STUDY_DIR not found in $PWD"
expected="task,friction,rolling_friction,run_dir"
header=$(head -n 1 "$TABLE" | tr -d '\r')
[[ $header == "$expected" ]] || die 2 "table $TABLE: header is '$header', expected '$expected'"
if [[ -n ${SUMMARY_NAME:-} ]]; then
  summary_name=$SUMMARY_NAME
elif [[ -f $SCENE ]]; then
  summary_name=$(scene_summary_name "$SCENE")
else
  summary_name=shear.summary.json
fi

declare -A count=([complete]=0 [incomplete]=0 [partial]=0 [missing]=0)
not_complete=()
report="$STUDY_DIR/collect.csv"
echo "task,status,run_dir" >"$report"
total=0
while IFS=, read -r task _ _ run_dir; do
  [[ $task == task || -z $task ]] && continue
  run_dir=${run_dir%$'\r'}
  dir="$STUDY_DIR/$run_dir"
  summary="$dir/$summary_name"
  if summary_completed "$summary"; then
    status=complete
  elif [[ -f $summary ]]; then
    status=incomplete
  elif [[ -d $dir && -n $(ls -A "$dir") ]]; then
    status=partial
  else
    status=missing
  fi
  count[$status]=$((count[$status] + 1))
  total=$((total + 1))
  echo "$task,$status,$run_dir" >>"$report"
  if [[ $status != complete ]]; then
    not_complete+=("$task")
    [[ $status == missing ]] || log "$status: task $task, $dir"
  fi
done <"$TABLE"

# The ids as an sbatch --array list: 3,5-9,17
ranges=""
if ((${#not_complete[@]} > 0)); then
  ranges=$(printf '%s\n' "${not_complete[@]}" | awk '
    function flush() { out = out (out == "" ? "" : ",") (a == b ? a : a "-" b) }
    NR == 1 { a = b = $1; next }
    $1 == b + 1 { b = $1; next }
    { flush(); a = b = $1 }
    END { flush(); print out }')
fi
printf '%s\n' "$ranges" >"$STUDY_DIR/missing_tasks.txt"
log "$total runs: ${count[complete]} complete, ${count[incomplete]} incomplete, ${count[partial]} partial, ${count[missing]} missing (per run: $report)"
if [[ -n $ranges ]]; then
  log "not complete: tasks $ranges (also in $STUDY_DIR/missing_tasks.txt); to run them again: jobs/shear_study/submit.sh --array '$ranges' (completed runs are skipped in any case)"
fi

status=0
((${#not_complete[@]} == 0)) || status=1
if ((count[complete] == 0)); then
  log "no completed run: no critical_state.csv, no plot"
  exit 1
fi
plot=("$HERE/collect_plot.py" --table "$TABLE" --dir "$STUDY_DIR"
  --summary-name "$summary_name" -o "$STUDY_DIR")
log "tabulating and plotting: $PYTHON $(shell_join "${plot[@]}")"
"$PYTHON" "${plot[@]}" || {
  log "error: collect_plot.py failed (exit status $?)"
  status=1
}
exit "$status"
