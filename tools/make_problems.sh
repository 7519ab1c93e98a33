#!/usr/bin/env bash
# Saves the three one-step contact problems of the solver study (docs/solver_accuracy.md):
#   biaxial  - input/biaxial_small.toml (400 cemented disks with rolling friction, membranes),
#              step 6800: the test counts its 4012 confinement steps, so this is the 2788th
#              shear step, eps_q = 0.027, just past the peak (0.024), bonds breaking
#   shear    - input/shear_small.toml (600 frictional disks with rolling friction, periodic),
#              step 12000 (gamma about 0.54, critical state)
#   column   - input/problems/column.toml (1000 frictional disks settled in a narrow box),
#              its last step (5000)
# into OUT (default out/problems) as <name>.problem.h5. Prepared samples are made first when
# missing (talus prepare). Runs serially (a saved problem is a serial run's).
# Usage: tools/make_problems.sh [-b BUILD_DIR] [-o OUT] [--overwrite]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build/release"
out="$root/out/problems"
overwrite=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    -b) build="$2"; shift 2 ;;
    -o) out="$2"; shift 2 ;;
    --overwrite) overwrite=1; shift ;;
    *) echo "make_problems.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
talus="$build/talus"
if [[ ! -x "$talus" ]]; then
  cmake --preset release >/dev/null
  cmake --build --preset release -j"$(nproc)" --target talus
  talus="$root/build/release/talus"
fi
mkdir -p "$out"
cd "$root"

# name scene step [--set ...]
make_one() {
  local name="$1" scene="$2" step="$3"; shift 3
  local dest="$out/$name.problem.h5"
  if [[ -f "$dest" && $overwrite -eq 0 ]]; then
    echo "make_problems: $dest exists (pass --overwrite to remake it)"; return
  fi
  local tmp="$out/run_$name"
  rm -rf "$tmp"
  "$talus" run "$scene" -o "$tmp" --overwrite --save-problem "$step" -q "$@"
  local saved
  saved=$(ls "$tmp"/*.problem"$step".h5)
  mv "$saved" "$dest"
  rm -rf "$tmp"
  echo "make_problems: $dest"
}

for s in input/biaxial_small.toml input/shear_small.toml; do
  sample=$(sed -n 's/^file *= *"\(prepared\/[^"]*\)".*/\1/p' "$s" | head -1)
  if [[ -n "$sample" && ! -f "$sample" ]]; then "$talus" prepare "$s" -q; fi
done
make_one biaxial input/biaxial_small.toml 6800 --set biaxial.axial_strain=0.03
make_one shear input/shear_small.toml 12000 --set shear.gamma=0.6
make_one column input/problems/column.toml 5000
