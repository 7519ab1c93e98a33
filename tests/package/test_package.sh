#!/usr/bin/env bash
# The installable package (README.md "Installing"), in a temporary folder:
#   install    `cmake --install` of this build into a prefix; the installed files are there, the
#              installed talus runs --version, and tests/package/consumer (find_package(talus),
#              talus::talus) configures, builds and runs against the prefix alone.
#   subdir     tests/package/subdir includes the source tree with add_subdirectory and builds a
#              program on talus::core.
# Usage: test_package.sh install|subdir SOURCE_DIR BUILD_DIR CMAKE GENERATOR
set -euo pipefail
mode=$1 src=$2 build=$3 cmake=$4 generator=$5
tmp=$(mktemp -d "${TMPDIR:-/tmp}/talus-package.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

case "$mode" in
install)
  prefix=$tmp/prefix
  "$cmake" --install "$build" --prefix "$prefix" >"$tmp/install.log" 2>&1 ||
    { cat "$tmp/install.log"; fail "cmake --install"; }
  for f in bin/talus lib/libtalus_core.a lib/libtalus_io.a include/talus/core/error.hpp \
           include/talus/io/scene_reader.hpp lib/cmake/talus/talusConfig.cmake \
           lib/cmake/talus/talusConfigVersion.cmake lib/cmake/talus/talusTargets.cmake \
           share/talus/tools/talus_h5.py share/talus/tools/check_output.py \
           share/talus/input/small.toml share/doc/talus/README.md share/doc/talus/input.md \
           share/man/man1/talus.1 share/bash-completion/completions/talus; do
    [ -e "$prefix/$f" ] || fail "not installed: $f"
  done
  [ -x "$prefix/share/talus/tools/check_output.py" ] || fail "the Python tools are not executable"
  grep -q "complete" "$prefix/share/bash-completion/completions/talus" ||
    fail "the bash completion is empty"
  # The package names nothing of the source or build tree: it works once they are gone.
  if grep -l -e "$src" -e "$build" "$prefix"/lib/cmake/talus/*.cmake; then
    fail "the CMake package names the source or build tree"
  fi
  version=$("$prefix/bin/talus" --version) || fail "installed talus --version"
  echo "installed: $version"
  case "$version" in *talus*) ;; *) fail "unexpected --version output: $version" ;; esac

  "$cmake" -S "$src/tests/package/consumer" -B "$tmp/consumer" -G "$generator" \
    -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release >"$tmp/configure.log" 2>&1 ||
    { cat "$tmp/configure.log"; fail "consumer configure (find_package(talus))"; }
  grep -q "talus_DIR:PATH=$prefix/lib/cmake/talus" "$tmp/consumer/CMakeCache.txt" ||
    fail "the consumer did not find the installed package: $(grep talus_DIR "$tmp/consumer/CMakeCache.txt")"
  "$cmake" --build "$tmp/consumer" >"$tmp/build.log" 2>&1 ||
    { cat "$tmp/build.log"; fail "consumer build"; }
  out=$("$tmp/consumer/consumer") || { echo "$out"; fail "consumer run"; }
  echo "$out"
  grep -q "scene 'consumer': 2 disks" <<<"$out" || fail "consumer: the scene was not read"
  grep -q "bad scene refused: bad.toml:.*solver.dt" <<<"$out" || fail "consumer: no InputError"
  # The consumer names the same build (git hash) as the installed program.
  hash=$(sed -n 's/^talus [^+]*+\(.*\)$/\1/p' <<<"$out" | head -1)
  [ -n "$hash" ] || fail "consumer printed no version"
  grep -qF "git $hash," <<<"$version" || fail "consumer's talus $hash is not the installed $version"
  ;;
subdir)
  "$cmake" -S "$src/tests/package/subdir" -B "$tmp/subdir" -G "$generator" \
    -DTALUS_SOURCE="$src" -DCMAKE_BUILD_TYPE=Release >"$tmp/configure.log" 2>&1 ||
    { cat "$tmp/configure.log"; fail "add_subdirectory configure"; }
  "$cmake" --build "$tmp/subdir" --target version >"$tmp/build.log" 2>&1 ||
    { cat "$tmp/build.log"; fail "add_subdirectory build"; }
  out=$("$tmp/subdir/version") || fail "add_subdirectory program run"
  echo "$out"
  grep -q "^talus [0-9]" <<<"$out" || fail "unexpected output: $out"
  ;;
*)
  fail "unknown mode $mode"
  ;;
esac
echo "package $mode: ok"
