#!/bin/bash
# Section 4.3.3 check: floating fraction of S1 (mu_s 0.4, mu_r 0) and S2 (mu_s 0.7, mu_r 0.5)
# with the scene's 5 ms force windows, two deposition seeds, dt 5e-4, gamma to 1.
set -e
T=/work/base/talus-s33
R=/work/main
cd /work/s433
for s in 1 2; do
  [ -e prepared/shear_small.seed$s.sample.h5 ] || $T prepare $R/input/shear_small.toml -q --set sample.seed=$s --set sample.file=prepared/shear_small.seed$s.sample.h5
done
for s in 1 2; do
  /usr/bin/python3 $R/tools/shear_dt_study.py S1_s$s 5e-4 --bin $T --gamma 1.0 --from 0.4 --sample prepared/shear_small.seed$s.sample.h5 --set sample.seed=$s --set laws.0.friction=0.4 --set laws.0.rolling_friction=0
  /usr/bin/python3 $R/tools/shear_dt_study.py S2_s$s 5e-4 --bin $T --gamma 1.0 --from 0.4 --sample prepared/shear_small.seed$s.sample.h5 --set sample.seed=$s --set laws.0.friction=0.7 --set laws.0.rolling_friction=0.5
done
echo done
