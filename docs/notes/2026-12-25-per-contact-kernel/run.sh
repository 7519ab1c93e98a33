#!/bin/bash
# Old (851fa58) vs new (per-contact dispatch) kernel on shear_small, two samples, gamma to 1.
set -e
cd /work/kval
R=/work/main
for s in 1 2; do
  for b in review disp1; do
    /usr/bin/python3 $R/tools/shear_dt_study.py ${b}_s$s 5e-4 --bin /work/base/talus-$b --gamma 1.0 --from 0.4 --sample prepared/shear_small.seed$s.sample.h5 --set sample.seed=$s
  done
done
echo done
