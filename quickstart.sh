#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The README's two quick-start commands:
#   ./quickstart.sh main   install what is missing, build, run the main job
#   ./quickstart.sh test   install what is missing, build, run the whole test suite
# Works on a fresh Debian 12 as root (or with sudo). Build folder: $GRIDSHIELD_BUILD_DIR
# (default build/). Jobs: $GRIDSHIELD_JOBS (default: number of cores).
set -euo pipefail
cd "$(dirname "$0")"

mode="${1:-}"
case "$mode" in
  main|test) ;;
  *) echo "usage: $0 main|test" >&2; exit 2 ;;
esac

# Debian packages the build needs: Eigen, nlohmann-json, doctest, Google Benchmark, HDF5 for
# the dataset tools, gnuplot for the figures; Ninja and ccache make builds and rebuilds faster.
packages=(build-essential cmake git ninja-build ccache libeigen3-dev nlohmann-json3-dev
          doctest-dev libbenchmark-dev libhdf5-dev gnuplot-nox)
if [[ $mode == test ]]; then
  # The test suite also needs: clang 14 with libFuzzer's runtime (fuzz smoke run, header
  # check), clang-format (layout check), Python with h5py and numpy (independent readers of
  # the files the library writes).
  packages+=(clang-14 libclang-rt-14-dev clang-format-14 python3 python3-h5py python3-numpy)
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "== installing: ${missing[*]}"
  sudo_cmd=()
  [[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends \
    "${missing[@]}"
fi

build="${GRIDSHIELD_BUILD_DIR:-build}"
jobs="${GRIDSHIELD_JOBS:-$(nproc)}"
gen=()
# A new build folder uses Ninja; an existing one keeps the generator it was made with.
[[ -f $build/CMakeCache.txt ]] || ! command -v ninja >/dev/null || gen=(-G Ninja)
# ccache (where installed): paths inside this checkout are hashed relative to it, so another
# clone of the repository on the same machine reuses the objects.
# The test build compiles the programs the tests run at -O1 (they are only tested there; the
# main job and a plain CMake build use -O3) and only compile-checks the others (an object at -O0,
# by clang++ where installed: GRIDSHIELD_EXAMPLES_CHECK_UNTESTED), so `main` after `test` in one
# folder builds them.
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$PWD}" CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-1}"
fi
cmake -S . -B "$build" "${gen[@]}" "${launcher[@]}" -DCMAKE_BUILD_TYPE=Release \
  -DGRIDSHIELD_BUILD_TESTS="$([[ $mode == test ]] && echo ON || echo OFF)" \
  -DGRIDSHIELD_BUILD_BENCHMARKS=OFF -DGRIDSHIELD_BUILD_EXAMPLES=ON \
  -DGRIDSHIELD_EXAMPLES_OPT="$([[ $mode == test ]] && echo -O1 || echo -O3)" \
  -DGRIDSHIELD_EXAMPLES_UNTESTED_OPT="$([[ $mode == test ]] && echo -O0)" \
  -DGRIDSHIELD_EXAMPLES_CHECK_UNTESTED="$([[ $mode == test ]] && echo ON || echo OFF)" >/dev/null

if [[ $mode == main ]]; then
  # The main job: the results table of docs/evaluation.md#performance on the built-in NPCC plant
  # (both data variants).
  cmake --build "$build" -j "$jobs" --target paper_results_table
  exec "$build/bin/paper/results_table" --out results/results_table "${@:2}"
else
  t0=$(date +%s)
  cmake --build "$build" -j "$jobs"
  t1=$(date +%s)
  echo "== quickstart test: build $((t1 - t0)) s (jobs $jobs)"
  cd "$build"
  set +e
  ctest --output-on-failure -j "$jobs" --timeout 1500
  rc=$?
  set -e
  # ctest prints the output of failed tests only; the fuzz smoke run's summary (executions and
  # coverage per target) is worth seeing on a pass too.
  if [[ -f Testing/Temporary/LastTest.log ]]; then
    grep -A8 '^== fuzz smoke summary' Testing/Temporary/LastTest.log | grep -E 'summary|fuzz_' || true
  fi
  echo "== quickstart test: tests $(($(date +%s) - t1)) s, ctest exit $rc"
  exit $rc
fi
