#!/usr/bin/env bash
# Installs talus's build and run dependencies from Debian 12's archive.
# Usage: tools/setup.sh        (as root, or with sudo available)
# Idempotent: a machine that already has everything is left as it is.
# ParaView (pvpython, in python3-paraview) with Xvfb, xauth (for xvfb-run) and Mesa's software
# GL: the test tools.paraview opens the XDMF files in ParaView's readers and renders a PNG
# without a display (Debian's ParaView renders through GLX only, hence Xvfb).
# python3-pil: matplotlib's PillowWriter, for tools/plot_landslide.py --animate (a GIF).
# clang with libclang-rt-14-dev (libFuzzer and the sanitizers' runtimes, only recommended by
# clang, so named here): the fuzz preset and tools/fuzz.sh (docs/development.md, "Fuzzing").
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  openmpi-bin libopenmpi-dev
  libeigen3-dev
  libhdf5-openmpi-dev hdf5-tools
  petsc-dev
  libtomlplusplus-dev nlohmann-json3-dev libboost-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  clang-format clang libclang-rt-14-dev
  python3-h5py python3-numpy python3-scipy python3-matplotlib python3-pil
  slurm-wlm munge shellcheck
  paraview python3-paraview xvfb xauth libgl1-mesa-dri
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all dependencies present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
