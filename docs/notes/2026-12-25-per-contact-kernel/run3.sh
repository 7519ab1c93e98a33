#!/bin/bash
set -e
cd /work/kval
R=/work/main
while pgrep -f "kval/run2.sh" >/dev/null; do sleep 5; done
for s in 1 2; do
  /usr/bin/python3 $R/tools/shear_dt_study.py pert_s$s 5e-4 --bin /work/base/talus-review --gamma 1.0 --from 0.4 --sample prepared/shear_small.seed$s.sample.h5 --set sample.seed=$s --set solver.residual_guard=1.0001e-3
done
echo done3
