#!/usr/bin/env bash
# The README's main command: installs the dependencies, builds talus, runs the small default
# scene (input/small.toml) on 2 MPI ranks (TALUS_RANKS=N for another count) and writes
# out/small/{small.h5, small.xdmf, small.png}.
set -euo pipefail
cd "$(dirname "$0")/.."

bash tools/setup.sh
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)" --target talus

ranks=${TALUS_RANKS:-2}
mpiexec -n "$ranks" build/release/talus run input/small.toml -o out/small --overwrite
/usr/bin/python3 tools/plot_run.py out/small/small.h5 -o out/small/small.png
echo "demo: wrote out/small/small.h5, out/small/small.xdmf and out/small/small.png"
