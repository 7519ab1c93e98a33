#!/bin/bash
# pair2.sh BIN TAG SEED : prepares its own 300-disk sample with BIN, then the pair
B=$1; T=$2; seed=$3
S=/work/main/input/shear_small.toml
D=/tmp/pair/$T; mkdir -p $D
SM="--set sample.count=300 --set sample.width=15 --set sample.seed=$seed --set sample.file=$D/s300.sample.h5 --set output.progress_seconds=0"
$B prepare $S $SM -q >/dev/null
for dt in 5e-4 1e-4; do
  ev=50; [ $dt = 1e-4 ] && ev=250
  $B run $S $SM -q --set solver.dt=$dt --set shear.gamma=0.04 --set output.frame_every=$ev --set output.contacts_every=$ev -o $D/dt$dt >/dev/null
  $B analyse $D/dt$dt/shear_small.h5 --frames all -q >/dev/null
done
echo $T $(/usr/bin/python3 /work/main/tests/scenes/shear_dt_pair.py $D/dt5e-4/shear_small.h5 $D/dt1e-4/shear_small.h5)
