#!/bin/bash
# Issue 14, part 5: the six seeds at the thesis's dt 5e-4 with the law residual solved to 1e-5
# (criterion "residual"), seeds given as arguments; compared with the same seeds at 5e-5 with
# the scene's solve by guard_ratios.py.
set -e
T=${TALUS:-/work/base/talus-3d66}
R=/work/main
cd /work/s5b
for s in "$@"; do
  /usr/bin/python3 $R/tools/shear_dt_study.py seed$s 5e-4 --bin $T --gamma 0.5 --from 0.2 \
    --sample prepared/shear_small.seed$s.sample.h5 --set sample.seed=$s \
    --set solver.criterion='"residual"' --set solver.tolerance=1e-5 \
    --runs runstight6 --csv results_tight6.csv --keep
done
echo done
