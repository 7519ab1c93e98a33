#!/bin/bash
# shellcheck source-path=SCRIPTDIR
# Collects the biaxial study: lists the runs that are missing or incomplete and fits the
# Mohr-Coulomb envelopes of the completed ones.
#
#   jobs/biaxial_study/collect.sh            (or as a SLURM job: submit.sh queues it last)
#
# For every row of $TABLE it looks at $STUDY_DIR/<run_dir>/<summary> and classifies the run:
#   complete    the summary says "completed": true
#   incomplete  the summary says "completed": false (the run ended before eps1 was reached)
#   partial     output but no summary (interrupted or failed attempt)
#   missing     no output at all
# and writes $STUDY_DIR/collect.csv (task,status,run_dir) and $STUDY_DIR/missing_tasks.txt
# (the task ids not complete, as an sbatch --array list). Then it runs
#   $PYTHON tools/mohr_coulomb.py --dir $STUDY_DIR/runs -o $STUDY_DIR/mohr_coulomb
# (mohr_coulomb.json, .csv and one plot per group; only completed runs are used).
# Environment: STUDY_DIR, TABLE, SCENE, SUMMARY_NAME, WORKDIR as for task.sh; PYTHON
# (/usr/bin/python3, which needs numpy and matplotlib).
# Exit status: 0 all runs complete and the fit done, 1 some runs not complete (the fit is
# still done on the others) or the fit failed, 2 bad table or study folder.
#SBATCH --job-name=biaxial-collect
#SBATCH --ntasks=1
#SBATCH --time=00:30:00
#SBATCH --output=out/biaxial_study/logs/%x_%j.out
set -euo pipefail

# sbatch runs a copy of this script: find the study folder from the working folder then.
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
[[ -f $HERE/common.sh ]] || HERE=$PWD/jobs/biaxial_study
if [[ ! -f $HERE/common.sh ]]; then
  echo "collect.sh: error: $HERE/common.sh not found: run from the repository root (or sbatch --chdir=<root>)" >&2
  exit 2
fi
# shellcheck source=common.sh disable=SC1091  # (shellcheck -x follows it)
source "$HERE/common.sh"
set_log_tag "[collect]"
cd "${WORKDIR:-$HERE/../..}"

SCENE=${SCENE:-input/biaxial.toml}
STUDY_DIR=${STUDY_DIR:-out/biaxial_study}
TABLE=${TABLE:-jobs/biaxial_study/table.csv}
PYTHON=${PYTHON:-/usr/bin/python3}

[[ -f $TABLE ]] || die 2 "table $TABLE not found in $PWD"
[[ -d $STUDY_DIR ]] || die 2 "study folder $STUDY_DIR not found in $PWD"
if [[ -n ${SUMMARY_NAME:-} ]]; then
  summary_name=$SUMMARY_NAME
elif [[ -f $SCENE ]]; then
  summary_name=$(scene_summary_name "$SCENE")
else
  summary_name=biaxial.summary.json
fi

declare -A count=([complete]=0 [incomplete]=0 [partial]=0 [missing]=0)
not_complete=()
report="$STUDY_DIR/collect.csv"
echo "task,status,run_dir" >"$report"
total=0
while IFS=, read -r task _ _ _ _ run_dir; do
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
  log "not complete: tasks $ranges (also in $STUDY_DIR/missing_tasks.txt); to run them again: jobs/biaxial_study/submit.sh --array '$ranges' (completed runs are skipped in any case)"
fi

status=0
((${#not_complete[@]} == 0)) || status=1
if ((count[complete] == 0)); then
  log "no completed run: no Mohr-Coulomb fit"
  exit 1
fi
log "fitting: $PYTHON tools/mohr_coulomb.py --dir $STUDY_DIR/runs -o $STUDY_DIR/mohr_coulomb"
"$PYTHON" tools/mohr_coulomb.py --dir "$STUDY_DIR/runs" -o "$STUDY_DIR/mohr_coulomb" || {
  log "error: tools/mohr_coulomb.py failed (exit status $?)"
  status=1
}
exit "$status"
