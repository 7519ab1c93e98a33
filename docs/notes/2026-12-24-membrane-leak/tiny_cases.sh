#!/bin/bash
# The 10 leak cases of docs/notes/2026-12-24-membrane-leak.md, anchored (default) and free.
# Paths are those of the machine it ran on: /tmp/tiny holds tiny.toml (tests/scenes/tiny_biaxial.hpp,
# axial_strain 0.3) and its prepared sample; T is the talus binary. ANCHOR_CASES="true false" (default)
# runs each case anchored and free; TINY_OUT is the output folder.
cd /tmp/tiny
T=/work/rbin/talus-anchor
while read p v dt st; do
  for a in ${ANCHOR_CASES:-true false}; do
    o=${TINY_OUT:-/work/leak/tiny}/p${p}_v${v}_dt${dt}_st${st}_a$a
    $T run tiny.toml -q --overwrite -o $o --set laws.0.friction=0.01 --set laws.0.bond_strength=0 \
      --set biaxial.pressure=$p --set biaxial.v_max=$v --set solver.dt=$dt --set biaxial.membrane_stretch=$st \
      --set biaxial.anchor_membranes=$a --set biaxial.axial_strain=0.2 --set output.frame_every=2000 > $o.log 2>&1
    echo "$p $v $dt $st $a rc=$?" $(grep -o '"failure": "[^"]*"' $o/tiny.summary.json | cut -c1-120)
  done
done <<CASES
16e6 2 2e-4 0.1
16e6 0.5 2e-4 0.1
16e6 0.5 5e-5 0.1
16e6 2 5e-5 0.1
16e6 2 2e-4 0.3
16e6 2 2e-4 1.0
4e6 2 2e-4 0.1
1e6 2 2e-4 0.1
1e6 0.5 2e-4 0.1
1e6 0.125 2e-4 0.1
CASES
