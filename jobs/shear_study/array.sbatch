#!/bin/bash
# The 168 runs of the simple shear study as a SLURM job array: task i runs row i of
# jobs/shear_study/table.csv through jobs/shear_study/task.sh.
#
#   jobs/shear_study/submit.sh                       (prepare, this array, collect)
#   sbatch --chdir=<repository root> jobs/shear_study/array.sbatch   (the array alone)
#
# Edit here (or override on the command line: submit.sh -- --time=... --ntasks=..., or
# sbatch --time=... which takes precedence over these lines):
#   --array=0-167%20  all tasks, at most 20 running at once (the throttle after %)
#   --ntasks          MPI ranks per run, launched by `srun` (MPIRUN). 1 rank per run and many
#                     runs at once is the cheapest in core-hours (as measured for the biaxial
#                     test, docs/performance.md); check the "Simple shear test" section.
#   --time            time limit per run. Measured (docs/performance.md, "Simple shear
#                     test"): a thesis run, gamma = 5 in 4.8 M steps of 7000 disks, takes about
#                     14 h on one core of a 2-core Debian machine (2.8 h per unit gamma, at one
#                     sweep per step); 24 h leaves a margin, the cost varies with mu_s and mu_r.
#                     A run that hits the limit is not lost: see --signal.
#   --signal=B:TERM@120  SIGTERM to this script 120 s before the limit (SLURM may send it up
#                     to a minute early); task.sh passes it on to talus, which writes a
#                     checkpoint and what it has after the current step (exit 1); task.sh
#                     then requeues the task (scontrol requeue, at most STUDY_MAX_REQUEUES =
#                     20 times; STUDY_REQUEUE=0: never), and the next attempt resumes from
#                     the checkpoint (talus run --restart). talus also checkpoints every
#                     CHECKPOINT_MINUTES (default 30) of wall time.
#   --requeue         lets SLURM (and task.sh) requeue a task after a node failure, a
#                     preemption or the time limit; the requeued task resumes from its newest
#                     checkpoint (from scratch if it has none) and skips runs whose summary
#                     says "completed": true.
#   --open-mode=append  the attempts of a requeued task share one log.
# Environment (SCENE, STUDY_DIR, TALUS, TABLE, MPIRUN): see task.sh; sbatch passes the
# submitting shell's environment on. SLURM does not create the folder of --output: mkdir -p
# out/shear_study/logs when submitting by hand (submit.sh does it and passes its own).
#SBATCH --job-name=shear
#SBATCH --array=0-167%20
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
# --time: measured cost plus a margin (see above and docs/performance.md, "Simple shear test"):
#SBATCH --time=24:00:00
#SBATCH --signal=B:TERM@120
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=out/shear_study/logs/%x_%A_%a.out
set -euo pipefail

# sbatch runs a copy of this script: task.sh is found from the working folder.
TASK_SH=${TASK_SH:-$PWD/jobs/shear_study/task.sh}
if [[ ! -x $TASK_SH ]]; then
  echo "array.sbatch: error: $TASK_SH not found: submit from the repository root (or sbatch --chdir=<root>)" >&2
  exit 2
fi
# exec: task.sh becomes the batch shell, so it receives the --signal=B:TERM itself.
exec "$TASK_SH" "$@"
