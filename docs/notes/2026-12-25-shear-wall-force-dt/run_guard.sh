#!/bin/bash
# Issue 14, part 5: the wall's excess at dt 5e-4 with the residual guard at 1e-4 (10x tighter
# than the scene's 1e-3), seeds given as arguments.
set -e
T=/work/base/talus-fuse3
R=/work/main
cd /work/s5b
for s in "$@"; do
  /usr/bin/python3 $R/tools/shear_dt_study.py seed$s 5e-4 --bin $T --gamma 0.5 --from 0.2 --sample prepared/shear_small.seed$s.sample.h5 --set sample.seed=$s --set solver.residual_guard=1e-4 --runs runsguard --csv results_guard.csv --keep
done
echo done
