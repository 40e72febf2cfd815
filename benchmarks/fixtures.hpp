// SPDX-License-Identifier: MIT
// Shared per-call timing harness of the benchmarks: steady-clock samples, median/p99 counters.
//
// Google Benchmark reports means; a real-time budget is about the tail. Each benchmark that
// wants the tail times every call on its own (two `gridshield::now_ns()` reads around it) into
// a `LatencySamples` buffer sized before the loop, so the timed loop never allocates, and
// `report` turns the samples into counters. Quantiles are eval::quantile_sorted's (linear
// interpolation between order statistics, numpy's default), the same definition the paper
// programs use for their latency tables.
#pragma once

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <span>
#include <string>
#include <vector>

#include "gridshield/eval/host.hpp"
#include "gridshield/eval/statistics.hpp"

namespace gridshield::bench {

/// Unit of the reported counters (the samples are always ns).
enum class TimeUnit { ns, us, ms };

/// @brief Per-call durations (ns) in a buffer preallocated to `capacity`; calls beyond it are
/// counted in `dropped()` but not stored.
class LatencySamples {
 public:
  explicit LatencySamples(std::size_t capacity) : ns_(capacity) {}

  /// Records one duration, ns. noexcept, no allocation.
  void add(std::int64_t ns) noexcept {
    if (n_ < ns_.size())
      ns_[n_++] = ns;
    else
      ++dropped_;
  }
  [[nodiscard]] std::size_t size() const noexcept { return n_; }
  [[nodiscard]] std::size_t dropped() const noexcept { return dropped_; }

  /// Median, p99, min, max and mean of the recorded samples, ns (n = 0 when none).
  [[nodiscard]] eval::QuantileSummary summary() const {
    return eval::summarize(std::span<const std::int64_t>(ns_.data(), n_));
  }

  /// @brief Sets `<prefix>median_<u>`, `<prefix>p99_<u>`, `<prefix>min_<u>`,
  /// `<prefix>max_<u>` and `<prefix>calls` on `st` (u = ns, us or ms); nothing when empty.
  /// @return the summary in ns, for derived counters (e.g. GFLOP/s at the median).
  eval::QuantileSummary report(benchmark::State& st, TimeUnit unit = TimeUnit::ns,
                               const std::string& prefix = "") const {
    const auto s = summary();
    if (s.n == 0) return s;
    const char* u = unit == TimeUnit::ns ? "ns" : unit == TimeUnit::us ? "us" : "ms";
    const double k = unit == TimeUnit::ns ? 1.0 : unit == TimeUnit::us ? 1e-3 : 1e-6;
    st.counters[prefix + "median_" + u] = s.median * k;
    st.counters[prefix + "p99_" + u] = s.p99 * k;
    st.counters[prefix + "min_" + u] = s.min * k;
    st.counters[prefix + "max_" + u] = s.max * k;
    st.counters[prefix + "calls"] = static_cast<double>(s.n);
    return s;
  }

 private:
  std::vector<std::int64_t> ns_;
  std::size_t n_ = 0;
  std::size_t dropped_ = 0;
};

// Host context printed beside the numbers (timings on a loaded machine are inflated).
using eval::cpu_model;
using eval::load_average;

/// @brief The main of a benchmark executable: Google Benchmark with the CPU model and load
/// average in its context. @return 0
inline int run_benchmarks(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::AddCustomContext("cpu_model", cpu_model());
  benchmark::AddCustomContext("load_average", load_average());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

}  // namespace gridshield::bench
