#!/usr/bin/env bash
# The README's main command: installs the dependencies, builds talus and runs the reduced
# biaxial test of thesis chapter 3 (input/biaxial_small.toml) on 2 MPI ranks
# (TALUS_RANKS=N for another count):
#   1. talus prepare: deposition, relaxation and membranes of 400 disks, written to
#      prepared/biaxial_small.sample.h5 (kept: a second demo reuses it);
#   2. talus run: confinement at p = 1 MN/m and compression to eps1 = 0.2, written to
#      out/biaxial_small/{biaxial_small.h5, .xdmf, .summary.json};
#   3. out/biaxial_small/biaxial_small.png: stress ratio and volumetric strain against eps_q.
# About a minute on 2 cores after the build.
set -euo pipefail
cd "$(dirname "$0")/.."

bash tools/setup.sh
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)" --target talus

ranks=${TALUS_RANKS:-2}
scene=input/biaxial_small.toml
sample=prepared/biaxial_small.sample.h5
if [ -e "$sample" ]; then
  echo "demo: reusing the prepared sample $sample (delete it to prepare a new one)"
else
  mpiexec -n "$ranks" build/release/talus prepare "$scene"
fi
mpiexec -n "$ranks" build/release/talus run "$scene" -o out/biaxial_small --overwrite
/usr/bin/python3 tools/plot_biaxial.py out/biaxial_small/biaxial_small.h5 \
  -o out/biaxial_small/biaxial_small.png
echo "demo: wrote out/biaxial_small/biaxial_small.{h5,xdmf,summary.json,png}"
