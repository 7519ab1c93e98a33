#!/bin/bash
# Issue 14, part 5: the top wall's windowed force fluctuation against dt on more samples
# (seeds 5-10 of input/shear_small.toml), paired 5e-4 / 1e-4, gamma to 0.5, as the 12-24
# force-windows note's seeds 1-4.
set -e
T=/work/base/talus-mi
R=/work/main
cd /work/s5b
for s in 5 6 7 8 9 10; do
  [ -e prepared/shear_small.seed$s.sample.h5 ] || $T prepare $R/input/shear_small.toml -q --set sample.seed=$s --set sample.file=prepared/shear_small.seed$s.sample.h5
  for dt in 5e-4 1e-4; do
    [ -e runs/seed${s}_dt$dt/shear_small.analysis.h5 ] || /usr/bin/python3 $R/tools/shear_dt_study.py seed$s $dt --bin $T --gamma 0.5 --from 0.2 --sample prepared/shear_small.seed$s.sample.h5 --set sample.seed=$s --keep
  done
done
echo done
