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

# Debian packages the build needs (SPEC: Eigen, nlohmann-json, doctest, Google Benchmark,
# HDF5 for the dataset tools, gnuplot for the figures).
packages=(build-essential cmake git libeigen3-dev nlohmann-json3-dev doctest-dev
          libbenchmark-dev libhdf5-dev gnuplot-nox)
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
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release \
  -DGRIDSHIELD_BUILD_TESTS="$([[ $mode == test ]] && echo ON || echo OFF)" \
  -DGRIDSHIELD_BUILD_BENCHMARKS=OFF -DGRIDSHIELD_BUILD_EXAMPLES=ON >/dev/null

if [[ $mode == main ]]; then
  # The main job: the SPEC 7.1 results table on the built-in NPCC plant (both data variants).
  cmake --build "$build" -j "$jobs" --target paper_results_table
  exec "$build/bin/paper/results_table" --out results/results_table "${@:2}"
else
  cmake --build "$build" -j "$jobs"
  cd "$build"
  exec ctest --output-on-failure -j "$jobs" --timeout 1500
fi
