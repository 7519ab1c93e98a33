#!/bin/bash
# shellcheck source-path=SCRIPTDIR
# Makes the prepared sample of the biaxial study (one sample serves all 630 runs).
#
#   sbatch --chdir=<repository root> jobs/biaxial_study/prepare.sbatch   (submit.sh does it)
#   bash jobs/biaxial_study/prepare.sbatch                               (without SLURM)
#
# Runs `$MPIRUN $TALUS prepare $SCENE --restart --overwrite` in the job's working folder (the
# repository root; a stopped attempt resumes from its checkpoint), unless
# the scene's [sample] file (prepared/biaxial.sample.h5 for input/biaxial.toml) already
# exists: then it only says "skip". To remake it, delete the file first. Environment as for
# task.sh: SCENE (input/biaxial.toml), TALUS (build/release/talus), PREPARE_MPIRUN (default:
# $MPIRUN, default srun; empty for serial).
#
# Resources: one rank by default. Measured on a 2-core machine (2026-12-23): the thesis
# sample's preparation takes 3 min 21 s on 2 ranks and 9 min 26 s on one (another seed,
# other jobs running); the 4 h below is a wide margin. SLURM does not create the folder of
# --output: mkdir -p out/biaxial_study/logs
# first when submitting by hand (submit.sh does it and passes its own --output).
#SBATCH --job-name=biaxial-prepare
#SBATCH --ntasks=1
#SBATCH --time=04:00:00
#SBATCH --output=out/biaxial_study/logs/%x_%j.out
set -euo pipefail

# sbatch runs a copy of this script: find the study folder from the working folder then.
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
[[ -f $HERE/common.sh ]] || HERE=$PWD/jobs/biaxial_study
if [[ ! -f $HERE/common.sh ]]; then
  echo "prepare.sbatch: error: $HERE/common.sh not found: submit from the repository root (or sbatch --chdir=<root>)" >&2
  exit 2
fi
# shellcheck source=common.sh disable=SC1091  # (shellcheck -x follows it)
source "$HERE/common.sh"
set_log_tag "[prepare]"
cd "${WORKDIR:-$HERE/../..}"

SCENE=${SCENE:-$STUDY_SCENE}
TALUS=${TALUS:-build/release/talus}
MPIRUN=${PREPARE_MPIRUN-${MPIRUN-srun}}

[[ -f $SCENE ]] || die 2 "scene $SCENE not found in $PWD"
sample=$(scene_sample "$SCENE")
[[ -n $sample ]] || die 2 "scene $SCENE has no [sample] file: nothing to prepare"
if [[ -f $sample ]]; then
  log "skip: the prepared sample $sample exists (delete it to remake it)"
  exit 0
fi
[[ -x $TALUS ]] || command -v "$TALUS" >/dev/null ||
  die 2 "talus executable $TALUS not found in $PWD (build it, or set TALUS)"
launcher=()
read -r -a launcher <<<"$MPIRUN"
# --restart: a preparation stopped by its time limit or a requeue resumes from its checkpoint
# (next to the relaxation's output, <sample>.relax.checkpoint/); --overwrite replaces what an
# attempt without a checkpoint left (the sample itself is only written at the end).
cmd=(${launcher[@]+"${launcher[@]}"} "$TALUS" prepare "$SCENE" --restart --overwrite)
mkdir -p "$(dirname "$sample")"
log "start: making $sample from $SCENE on $(hostname) (job ${SLURM_JOB_ID:-none}): ${cmd[*]}"
start=$(date +%s)
status=0
"${cmd[@]}" || status=$?
log "end: exit status $status after $(($(date +%s) - start)) s"
if ((status == 0)) && [[ ! -f $sample ]]; then
  die 1 "talus prepare exited 0 but $sample is missing"
fi
exit "$status"
