#!/usr/bin/env bash
# Fuzzes talus's input readers with libFuzzer (docs/development.md, "Fuzzing"): builds the
# `fuzz` preset (clang, ASan + UBSan, build/fuzz) and runs each target for RUNS inputs, from
# its seed corpus (the shipped scenes, disk files, cross-sections, accelerograms) and what
# earlier runs kept in build/fuzz/corpus/<target>/, and the inputs of past findings
# (tests/fuzz/regressions/<target>/). A crash, a sanitizer report, an exception
# other than talus::InputError, a hang (-timeout) or an excess of memory stops that target; the
# input is written to build/fuzz/findings/<target>/ and the script ends with status 1.
# Usage: tools/fuzz.sh [RUNS [TARGET...]]   RUNS: default 20000 per target (-1: no bound)
#        targets: scene disk_file cross_section number_table (default: all)
#        FUZZ_ARGS="-max_total_time=600": more libFuzzer options; FUZZ_JOBS=2: build jobs;
#        FUZZ_TIMEOUT=60: seconds of wall time an input may take (a loaded machine needs more)
set -euo pipefail
cd "$(dirname "$0")/.."

runs=${1:-20000}
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then targets=(scene disk_file cross_section number_table); fi

command -v clang++ >/dev/null || { echo "fuzz: clang++ not found (bash tools/setup.sh)" >&2; exit 2; }
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz -j "${FUZZ_JOBS:-$(nproc)}"

build=$PWD/build/fuzz
# The targets run in an empty folder: a relative data-file path of a mutated scene names no file
# of the repository (a scene reading docs/bench/dense5000.txt five times is slow, not wrong).
mkdir -p "$build/work"
status=0
export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
for t in "${targets[@]}"; do
  exe=$build/tests/fuzz/talus_fuzz_$t
  [ -x "$exe" ] || { echo "fuzz: no target '$t'" >&2; exit 2; }
  mkdir -p "$build/corpus/$t" "$build/findings/$t"
  log=$build/findings/$t.log
  # Inputs up to 16 KB (the largest scene seeds are 6 KB); the line-based readers' inputs up to
  # 4 KB (a few hundred lines: the checks per line are the same, and the runs 10x faster).
  # The inputs of past findings too: some (a signed overflow) show only under the sanitizers.
  regressions=()
  if [ -d "tests/fuzz/regressions/$t" ]; then regressions=("$PWD/tests/fuzz/regressions/$t"); fi
  case "$t" in disk_file | number_table) max_len=4096 ;; *) max_len=16384 ;; esac
  echo "fuzz: $t, $runs runs (log $log)"
  # shellcheck disable=SC2086  # FUZZ_ARGS is a list of options
  if ! (cd "$build/work" && "$exe" -runs="$runs" -max_len="$max_len" -timeout="${FUZZ_TIMEOUT:-60}" \
      -rss_limit_mb=4096 -print_final_stats=1 -artifact_prefix="$build/findings/$t/" ${FUZZ_ARGS:-} \
      "$build/corpus/$t" "$build/tests/fuzz/seeds/$t" "${regressions[@]}") >"$log" 2>&1; then
    status=1
    echo "fuzz: $t: FINDING (see $log and $build/findings/$t/)"
    grep -m 5 -E "ERROR|runtime error|terminate|Timeout|out-of-memory" "$log" || true
  fi
  grep -E "^Done [0-9]+ runs|stat::number_of_executed_units" "$log" | tail -n 2 || true
done
exit $status
