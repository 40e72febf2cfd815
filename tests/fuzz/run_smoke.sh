#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Bounded libFuzzer smoke run of every tests/fuzz/fuzz_<target>.cpp.
#
# usage: tests/fuzz/run_smoke.sh [-t SECONDS] [TARGET...]
#   -t SECONDS   fuzzing time per target (default $FUZZ_SECONDS or 30)
#   TARGET       e.g. raw dyr safetensors json (default: every fuzz_*.cpp present)
# env: FUZZ_BUILD_DIR (default build-fuzz), FUZZ_CXX (default clang++-14),
#      FUZZ_RSS_MB (default 2048), FUZZ_JOBS (parallel compiles, default 2)
# exit: 0 all clean, 1 a target failed or did not compile, 2 no compiler, 77 no libFuzzer runtime
#
# Each target is compiled with -fsanitize=fuzzer,address,undefined (recompiled only when a
# source or header it includes changed), then run on a scratch corpus seeded from
# tests/fuzz/corpus/<target>/ with -max_total_time, -timeout=5 (a hang is an input that runs
# over 5 s) and -rss_limit_mb. Crash, leak, sanitizer report, timeout or OOM: the script
# prints the reproducer path and exits 1. The seed corpora also hold every input that once
# crashed a reader, so each smoke run replays them first.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
seconds="${FUZZ_SECONDS:-30}"
if [[ "${1:-}" == "-t" ]]; then seconds="$2"; shift 2; fi
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then sed -n 3,17p "$0"; exit 0; fi
cxx="${FUZZ_CXX:-clang++-14}"
build="${FUZZ_BUILD_DIR:-$root/build-fuzz}"
rss="${FUZZ_RSS_MB:-2048}"
jobs="${FUZZ_JOBS:-2}"
command -v "$cxx" >/dev/null || { echo "run_smoke: $cxx not found" >&2; exit 2; }
mkdir -p "$build"
# libFuzzer's runtime (libclang-rt-14-dev) may be missing where clang is installed: skip.
printf 'extern "C" int LLVMFuzzerTestOneInput(const char*, unsigned long) { return 0; }\n' \
  >"$build/probe.cpp"
if ! "$cxx" -fsanitize=fuzzer "$build/probe.cpp" -o "$build/probe" 2>/dev/null; then
  echo "run_smoke: $cxx cannot link -fsanitize=fuzzer (libclang-rt missing?): skipped" >&2
  exit 77
fi

targets=("$@")
if ((${#targets[@]} == 0)); then
  for src in "$here"/fuzz_*.cpp; do t="$(basename "$src" .cpp)"; targets+=("${t#fuzz_}"); done
fi
# A target may list the headers it needs on a "// fuzz-requires: path..." line (paths relative
# to the repository root); while one is missing (a reader not yet in the tree) it is skipped.
kept=()
for t in "${targets[@]}"; do
  missing=""
  for req in $(sed -n 's|^// fuzz-requires:||p' "$here/fuzz_$t.cpp"); do
    [[ -f "$root/$req" ]] || missing+=" $req"
  done
  if [[ -n "$missing" ]]; then echo "== fuzz_$t skipped, missing:$missing"; else kept+=("$t"); fi
done
targets=("${kept[@]}")

flags=(-std=c++20 -g -O1 -fno-omit-frame-pointer -fsanitize=fuzzer,address,undefined
       -fno-sanitize-recover=undefined -DGRIDSHIELD_ENABLE_ASSERTS=1
       -I"$root/include" -isystem /usr/include/eigen3)

# Recompile only when the binary is older than the source or any header it depends on.
needs_build() {
  local bin="$1" dep="$1.d"
  [[ -x "$bin" && -f "$dep" ]] || return 0
  local f
  for f in $(sed -e 's/\\$//' -e 's/^[^:]*://' "$dep"); do
    [[ "$f" -nt "$bin" ]] && return 0
  done
  return 1
}

build_one() {
  local t="$1" bin="$build/fuzz_$1"
  if needs_build "$bin"; then
    echo "== compile fuzz_$t"
    "$cxx" "${flags[@]}" -MMD -MF "$bin.d" "$here/fuzz_$t.cpp" -o "$bin" 2>"$build/fuzz_$t.log" ||
      { cat "$build/fuzz_$t.log" >&2; echo "run_smoke: fuzz_$t does not compile" >&2; return 1; }
  fi
}

# Compile in parallel (bounded), then fuzz one target at a time.
pids=()
for t in "${targets[@]}"; do
  build_one "$t" & pids+=($!)
  if ((${#pids[@]} >= jobs)); then wait "${pids[0]}" || exit 1; pids=("${pids[@]:1}"); fi
done
for p in "${pids[@]}"; do wait "$p" || exit 1; done

status=0
summary=()
for t in "${targets[@]}"; do
  bin="$build/fuzz_$t"
  seeds="$here/corpus/$t"
  work="$build/corpus/$t"
  art="$build/artifacts/$t"
  mkdir -p "$work" "$art" "$seeds"
  dict=()
  [[ -f "$here/$t.dict" ]] && dict=(-dict="$here/$t.dict")
  log="$build/fuzz_$t.run.log"
  echo "== fuzz_$t for ${seconds}s (seeds: $(ls "$seeds" | wc -l))"
  set +e
  # -max_len caps mutated inputs (seeds up to 64 KiB are still read whole).
  "$bin" -max_total_time="$seconds" -timeout=5 -rss_limit_mb="$rss" -max_len=65536 \
    -print_final_stats=1 -artifact_prefix="$art/" "${dict[@]}" "$work" "$seeds" >"$log" 2>&1
  rc=$?
  set -e
  execs="$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)"
  cov="$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*')"
  if ((rc != 0)); then
    status=1
    echo "!! fuzz_$t FAILED (exit $rc); reproducer(s):" >&2
    ls -1 "$art" >&2 || true
    grep -m1 -B2 -A30 'ERROR: \|runtime error\|==ERROR\|deadly signal\|timeout' "$log" >&2 || tail -40 "$log" >&2
    summary+=("fuzz_$t FAIL execs=${execs:-?} cov=${cov:-?}")
  else
    summary+=("fuzz_$t ok   execs=${execs:-?} cov=${cov:-?} time=${seconds}s")
  fi
done
echo "== fuzz smoke summary"
printf '   %s\n' "${summary[@]}"
exit $status
