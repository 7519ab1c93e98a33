#!/bin/bash
# The runs of ../2026-12-25-landslide-tolerance.md, from a folder holding a copy of input/
# (one process each; the note's runs were started two to four at a time, niced, beside builds).
# input/landslide_small_srf.toml is input/landslide_small.toml of 8803ea2 with SR's
# bond_strength line removed, file = "prepared/landslide_small_srf.slope.h5" and tolerance 1e-6;
# the shipped small scene is that scene since this note.
set -e
T=${TALUS:-talus}
$T prepare input/landslide_small.toml -o prep
$T prepare input/landslide_small_srf.toml -o prep_srf
S=input/landslide_small.toml
$T run $S -o runs/tol1e-3 --set solver.tolerance=1e-3             # cut at 29 s
$T run $S -o runs/ref                                             # 1e-4, cut at 22 s
$T run $S -o runs/tol3e-5 --set solver.tolerance=3e-5 --set solver.duration=24.0
$T run $S -o runs/tol1e-5 --set solver.tolerance=1e-5 --set solver.duration=24.0
$T run $S -o runs/t5_60 --set solver.tolerance=1e-5 --set solver.duration=60.0   # cut at 26.5 s
$T run $S -o runs/t6_40 --set solver.tolerance=1e-6 --set solver.duration=40.0
$T run $S -o runs/t7_40 --set solver.tolerance=1e-7 --set solver.duration=40.0
$T run $S -o runs/dt1e-3_t5 --set solver.tolerance=1e-5 --set solver.dt=1e-3 --set solver.duration=32.0
R=input/landslide_small_srf.toml
$T run $R -o runs/srf_t4 --set solver.tolerance=1e-4 --set solver.duration=20.0  # binary 8803ea2
$T run $R -o runs/srf_t5n --set solver.tolerance=1e-5 --set solver.duration=16.0
$T run $R -o runs/srf_t6 --set solver.duration=40.0                              # cut at 15.4 s
$T run $R -o runs/srf_t7 --set solver.tolerance=1e-7 --set solver.duration=16.0
$T run $R -o runs/srf_dt1e-3 --set solver.dt=1e-3 --set solver.duration=16.0
$T run $R -o runs/srfA4 --set landslide.avalanche_tolerance=1e-4 --set solver.duration=70.0
$T run $R -o runs/srfA3 --set landslide.avalanche_tolerance=1e-3 --set solver.duration=70.0
$T run $R -o runs/srf_t4n --set solver.tolerance=1e-4 --set solver.duration=30.0
/usr/bin/python3 "$(dirname "$0")/collect.py" runs
