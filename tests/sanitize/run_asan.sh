#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Builds the whole test suite with AddressSanitizer + UndefinedBehaviorSanitizer
# (-DGRIDSHIELD_SANITIZE=ON, see tests/CMakeLists.txt) in its own build folder and runs ctest.
#
# usage: tests/sanitize/run_asan.sh [-S SOURCE_DIR] [-B BUILD_DIR] [-j JOBS] [-- CTEST_ARGS...]
#   SOURCE_DIR  default: this repository
#   BUILD_DIR   default: $GRIDSHIELD_ASAN_BUILD_DIR or <source>/build-asan
#   JOBS        default: $GRIDSHIELD_JOBS or nproc
#   CTEST_ARGS  extra ctest arguments (default: -LE 'fuzz|cmake': the fuzz smoke run carries its
#               own sanitizers, and the CMake consumer tests build nothing of ours)
# Exit status: ctest's. Prints the wall time of configure+build and of the test run.
# Any sanitizer report fails the test that produced it (halt_on_error / abort_on_error).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
src="$(cd "$here/../.." && pwd)"
build=""
jobs="${GRIDSHIELD_JOBS:-$(nproc)}"
while (($#)); do
  case "$1" in
    -S) src="$(cd "$2" && pwd)"; shift 2 ;;
    -B) build="$2"; shift 2 ;;
    -j) jobs="$2"; shift 2 ;;
    -h|--help) sed -n 3,14p "$0"; exit 0 ;;
    --) shift; break ;;
    *) echo "run_asan: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
build="${build:-${GRIDSHIELD_ASAN_BUILD_DIR:-$src/build-asan}}"
ctest_args=("$@")
((${#ctest_args[@]})) || ctest_args=(-LE 'fuzz|cmake')

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"

t0=$(date +%s)
cmake -S "$src" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS=-g1 -DGRIDSHIELD_SANITIZE=ON \
  -DGRIDSHIELD_BUILD_TESTS=ON -DGRIDSHIELD_BUILD_BENCHMARKS=OFF -DGRIDSHIELD_BUILD_EXAMPLES=OFF \
  >/dev/null
cmake --build "$build" -j "$jobs"
t1=$(date +%s)
set +e
(cd "$build" && ctest --output-on-failure -j "$jobs" --timeout 1500 "${ctest_args[@]}")
rc=$?
set -e
t2=$(date +%s)
echo "== run_asan: build $((t1 - t0)) s, tests $((t2 - t1)) s, total $((t2 - t0)) s (jobs $jobs), ctest exit $rc"
exit $rc
