#!/bin/bash
# shellcheck source-path=SCRIPTDIR
# Runs tasks of the biaxial study one after the other, without SLURM (a workstation, a test).
#
#   jobs/biaxial_study/run_local.sh [--tasks SPEC] [--dry-run]
#
#   --tasks SPEC  task ids: N, A-B or a comma list of these (e.g. 0-4,17); default 0-629
#   --dry-run     print each task's command (task.sh --dry-run), run nothing
# Each task goes through task.sh exactly as on the cluster (same table, skip of completed runs,
# resumption of unfinished ones from their checkpoints, same environment: SCENE, STUDY_DIR, TALUS, TABLE),
# except that MPIRUN defaults to empty (serial). For 2 ranks: MPIRUN="mpirun -n 2" (as root,
# also OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1). The prepared sample must
# exist: bash jobs/biaxial_study/prepare.sbatch (with PREPARE_MPIRUN= for serial) makes it.
# A failed run is reported and the next task started; a bad-input error (task.sh exit 2: table,
# scene, sample, executable, task id) stops the loop, as do SIGINT/SIGTERM (passed on to the
# running task). Exit status: 0 all tasks done or skipped, 1 some failed, 2 stopped on bad input,
# 130/143 interrupted.
set -euo pipefail

# shellcheck source=common.sh disable=SC1091  # (shellcheck -x follows it)
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/common.sh"
study_run_local "$@"
