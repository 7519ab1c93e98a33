#!/usr/bin/env bash
# The README's test command: installs the dependencies (Debian packages), builds talus with
# warnings as errors, and runs every test suite with CTest.
# Usage: tools/check.sh [--asan]     (--asan: AddressSanitizer + UBSan build in build/asan)
set -euo pipefail
cd "$(dirname "$0")/.."

bash tools/setup.sh

preset=release
if [ "${1:-}" = "--asan" ]; then preset=asan; fi

# Open MPI refuses root without these; CI and the dev machines run as root.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1
if [ "$preset" = asan ]; then
  # MPI's own allocations are not ours to report.
  export ASAN_OPTIONS=detect_leaks=0:abort_on_error=1
  export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
fi

jobs=$(nproc)
cmake --preset "$preset" >/dev/null
cmake --build --preset "$preset" -j "$jobs"
ctest --preset "$preset" -j "$jobs"
