#!/bin/bash
# shellcheck source-path=SCRIPTDIR
# Submits the simple shear study: prepare -> array (168 runs) -> collect.
#
#   jobs/shear_study/submit.sh [--dry-run] [--array SPEC] [-- SBATCH_OPTION ...]
#
#   1. prepare.sbatch                                        (skips if the sample exists)
#   2. array.sbatch  --dependency=afterok:<prepare job>      --kill-on-invalid-dep=yes
#   3. collect.sh    --dependency=afterany:<array job>       (runs whatever the array's fate)
# Job ids are read from `sbatch --parsable`. Every job runs in the repository root
# (--chdir) and logs to $STUDY_DIR/logs/ (made here).
#   --dry-run     print the sbatch commands on stdout and submit nothing (the job ids
#                 show as PREPARE_JOBID, ARRAY_JOBID)
#   --array SPEC  the array's tasks and throttle instead of array.sbatch's 0-167%20, e.g.
#                 --array '0-167%50' or, to rerun what collect.sh lists, --array '3,17-20'
#   -- OPTIONS    further sbatch options for the array job, e.g. -- --time=48:00:00 --ntasks=8
# The environment (SCENE, STUDY_DIR, TALUS, TABLE, MPIRUN; see task.sh) is passed on to the
# jobs by sbatch. Resubmitting is safe: completed runs are skipped, others resume from their checkpoints.
set -euo pipefail

# shellcheck source=common.sh disable=SC1091  # (shellcheck -x follows it)
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/common.sh"
study_submit "$@"
