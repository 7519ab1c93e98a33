# shellcheck shell=bash disable=SC2034  # the STUDY_* settings are read by ../lib/study.sh
# What is the simple shear study's own, sourced by its scripts (task.sh, run_local.sh,
# submit.sh, prepare.sbatch, array.sbatch, collect.sh); the helpers and the task, run_local,
# submit and census machinery are jobs/lib/study.sh, shared with the biaxial study. Not a
# program: `source jobs/shear_study/common.sh`.
STUDY=shear_study
STUDY_PROTOCOL=shear
STUDY_SCENE=input/shear.toml
STUDY_TASKS=0-167
# column:scene key:label, in the table's order (make_table.py)
STUDY_COLUMNS=(friction:laws.0.friction:mu_s rolling_friction:laws.0.rolling_friction:mu_r)
# every contact snapshot analysed (<stem>.analysis.h5): tools/study_figures.py pools those of
# the critical state
STUDY_ANALYSE=(--frames all)
# shellcheck source=../lib/study.sh disable=SC1091  # (shellcheck -x follows it)
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/../lib/study.sh"
