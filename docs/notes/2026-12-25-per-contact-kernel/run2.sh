#!/bin/bash
set -e
cd /work/kval
R=/work/main
while pgrep -f "kval/run.sh" >/dev/null; do sleep 5; done
for s in 3 4; do
  [ -e /work/s433/prepared/shear_small.seed$s.sample.h5 ] || /work/base/talus-review prepare $R/input/shear_small.toml -q --set sample.seed=$s --set sample.file=/work/s433/prepared/shear_small.seed$s.sample.h5
  for b in review disp1; do
    /usr/bin/python3 $R/tools/shear_dt_study.py ${b}_s$s 5e-4 --bin /work/base/talus-$b --gamma 1.0 --from 0.4 --sample prepared/shear_small.seed$s.sample.h5 --set sample.seed=$s
  done
done
echo done2
