#!/bin/bash
# shellcheck source-path=SCRIPTDIR
# Collects the biaxial study: lists the runs that are missing or incomplete and fits the
# Mohr-Coulomb envelopes of the completed ones.
#
#   jobs/biaxial_study/collect.sh [--tasks SPEC]   (or as a SLURM job: submit.sh queues it last)
#
# For every row of $TABLE (only the tasks of SPEC, an sbatch --array list such as 0-3,17, else
# of $TASKS, when given: submit.sh --array passes its list) it looks at
# $STUDY_DIR/<run_dir>/<summary> and classifies the run:
#   complete    the summary says "completed": true
#   failed      the summary records a "failure" (talus stopped the test: it became invalid);
#               not listed for a rerun, which would fail the same way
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

study_collect "no Mohr-Coulomb fit" "$@"
status=$collect_status
log "fitting: $PYTHON tools/mohr_coulomb.py --dir $STUDY_DIR/runs -o $STUDY_DIR/mohr_coulomb"
"$PYTHON" tools/mohr_coulomb.py --dir "$STUDY_DIR/runs" -o "$STUDY_DIR/mohr_coulomb" || {
  log "error: tools/mohr_coulomb.py failed (exit status $?)"
  status=1
}
study_figures biaxial --bands || status=1
exit "$status"
