#!/bin/bash
# shellcheck source-path=SCRIPTDIR
# Collects the simple shear study: lists the runs that are missing or incomplete and tabulates
# and plots the critical state of the completed ones.
#
#   jobs/shear_study/collect.sh [--tasks SPEC]   (or as a SLURM job: submit.sh queues it last)
#
# For every row of $TABLE (only the tasks of SPEC, an sbatch --array list such as 0-3,17, else
# of $TASKS, when given: submit.sh --array passes its list) it looks at
# $STUDY_DIR/<run_dir>/<summary> and classifies the run:
#   complete    the summary says "completed": true
#   failed      the summary records a "failure" (talus stopped the test: it became invalid);
#               not listed for a rerun, which would fail the same way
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

study_collect "no critical_state.csv, no plot" "$@"
status=$collect_status
plot=("$HERE/collect_plot.py" --table "$TABLE" --dir "$STUDY_DIR"
  --summary-name "$summary_name" -o "$STUDY_DIR")
log "tabulating and plotting: $PYTHON $(shell_join "${plot[@]}")"
"$PYTHON" "${plot[@]}" || {
  log "error: collect_plot.py failed (exit status $?)"
  status=1
}
study_figures shear || status=1
exit "$status"
