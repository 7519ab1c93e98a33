#!/bin/bash
cd /work/ls
T=/work/base/talus-s35
for m in nlgs apgd nlgs apgd; do
  /usr/bin/time -f "%e s wall" nice -n 5 $T run input/landslide_small.toml -o runs/m_$m --overwrite --set solver.tolerance=1e-6 --set solver.duration=4.0 --set "solver.method=\"$m\"" > m_$m.log 2>&1
  tail -n 2 m_$m.log >> apgd_ls.out
done
