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
# jobs by sbatch. Resubmitting is safe: completed runs are skipped, others start from scratch.
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
# shellcheck source=common.sh disable=SC1091  # (shellcheck -x follows it)
source "$HERE/common.sh"
set_log_tag "[submit]"

dry_run=0
array_spec=""
extra=()
while (($# > 0)); do
  case $1 in
    --dry-run) dry_run=1; shift ;;
    --array)
      (($# >= 2)) || die 2 "--array needs a value"
      array_spec=$2
      shift 2
      ;;
    --array=*) array_spec=${1#*=}; shift ;;
    --) shift; extra=("$@"); break ;;
    -h | --help) sed -n '3,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "${BASH_SOURCE[0]}"; exit 0 ;;
    *) die 2 "unknown argument '$1' (see --help)" ;;
  esac
done

cd "$ROOT"
export STUDY_DIR=${STUDY_DIR:-out/shear_study}
logs="$STUDY_DIR/logs"
SBATCH=${SBATCH:-sbatch}

# submit NAME ARGS...: prints the job id (a dry run prints the command on the script's
# stdout, fd 3, and a placeholder id NAME_JOBID).
exec 3>&1
submit() {
  local name=$1 out id
  shift
  local cmd=("$SBATCH" --parsable --chdir="$ROOT" "$@")
  if ((dry_run)); then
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

if ((dry_run)); then
  log "dry run: these sbatch commands would be run (nothing is submitted):"
else
  command -v "$SBATCH" >/dev/null || die 2 "$SBATCH not found: is this a SLURM login node? (--dry-run shows the commands)"
  mkdir -p "$logs"
fi

array_opts=()
[[ -z $array_spec ]] || array_opts=(--array="$array_spec")
prepare_id=$(submit prepare --output="$logs/%x_%j.out" jobs/shear_study/prepare.sbatch)
array_id=$(submit array --dependency=afterok:"$prepare_id" --kill-on-invalid-dep=yes \
  --output="$logs/%x_%A_%a.out" ${array_opts[@]+"${array_opts[@]}"} \
  ${extra[@]+"${extra[@]}"} jobs/shear_study/array.sbatch)
collect_id=$(submit collect --dependency=afterany:"$array_id" --output="$logs/%x_%j.out" \
  jobs/shear_study/collect.sh)

if ((dry_run)); then
  log "dependency chain: prepare $prepare_id -> (afterok) array $array_id -> (afterany) collect $collect_id"
else
  log "dependency chain: prepare $prepare_id -> (afterok) array $array_id -> (afterany) collect $collect_id; logs in $logs, results in $STUDY_DIR (squeue -u \$USER; sacct -j $array_id)"
fi
