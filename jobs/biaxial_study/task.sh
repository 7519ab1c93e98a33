#!/bin/bash
# shellcheck source-path=SCRIPTDIR
# One run of the biaxial study: row N of the table, passed to `talus run` as --set overrides.
#
#   jobs/biaxial_study/task.sh [--task N] [--dry-run]
#
# N is --task, else $SLURM_ARRAY_TASK_ID. Runs, from the working folder $WORKDIR (default: the
# repository root; every relative path below is relative to it):
#
#   $MPIRUN $TALUS run $SCENE --set laws.0.friction=.. --set laws.0.rolling_friction=..
#           --set laws.0.bond_strength=.. --set biaxial.pressure=.. -o $STUDY_DIR/<run_dir>
#
# Environment (defaults):
#   SCENE      input/biaxial.toml            scene file; its [sample] file must exist
#   STUDY_DIR  out/biaxial_study             run folders go to $STUDY_DIR/<run_dir>
#   TALUS      build/release/talus               the talus executable
#   TABLE      jobs/biaxial_study/table.csv  the parameter table (make_table.py)
#   MPIRUN     srun                          launcher, split on spaces: "mpirun -n 2", or
#                                            empty (MPIRUN=) for a serial run
#   EXTRA_SETS  (none)                     "key=value ..." passed to every run as --set after
#                                            the table's (a smoke test: shorten the runs, with
#                                            their own STUDY_DIR)
#   WORKDIR    the repository root
#   SUMMARY_NAME  the summary's file name (default: from the scene, biaxial.summary.json)
#
# Requeue-safe and idempotent:
#   - another attempt of the task still running (it holds <run_dir>.lock, next to the run
#     folder, still after STUDY_LOCK_WAIT seconds, default 30) -> exit 2, nothing run or
#     written (a resubmission cannot mix two runs' output); an attempt that ends to be
#     requeued lets the lock go first;
#   - <run_dir>/<summary> exists with "completed": true  -> "skip", exit 0, nothing run;
#   - anything else -> talus run --restart: it resumes from the newest valid checkpoint in
#     <run_dir> (<output stem>.checkpoint/), or starts from step 0 when there is none; with
#     --overwrite when <run_dir> holds what an unfinished attempt left.
# SIGTERM/SIGINT reach talus: through `scancel --signal` in a SLURM job launched with srun
# (srun would cancel the step and kill talus), else through the launcher. talus writes a
# checkpoint after the current step, then what it has, and exits 1; in a SLURM job the task
# then requeues itself (scontrol requeue; STUDY_REQUEUE=0 never, at most STUDY_MAX_REQUEUES,
# default 20). CHECKPOINT_MINUTES (default 30): talus's periodic checkpoints.
#
# Exit status: 0 done or skipped, 2 bad task id / table / scene / sample / executable (nothing
# run), else the launcher's status (talus: 1 run failure or stopped by a signal, 2 bad input).
# Log lines (time stamp, task id, parameters, start, end, exit status) go to stderr; --dry-run
# prints the command on stdout (shell-quoted) and runs nothing.
set -euo pipefail

# shellcheck source=common.sh disable=SC1091  # (shellcheck -x follows it)
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/common.sh"
study_task "$@"
