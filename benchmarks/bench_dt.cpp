// SPDX-License-Identifier: MIT
// Decision Transformer inference benchmarks: latency per decision at K = 8/16/32/64 (paper size)
// and at K = 32 for the compact residual DT's shape, GFLOP/s, and this machine's fp32 peak
// (register FMA loop) and GEMM rates measured in the same run.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fixtures.hpp"
#include "gridshield/core/clock.hpp"
#include "gridshield/dt/forward.hpp"
#include "gridshield/dt/parallel.hpp"

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace {
namespace dt = gridshield::dt;
using gridshield::Index;

const dt::Weights& paper_weights() {
  static const dt::Weights w = dt::Weights::random(dt::Config{}, 2024);
  return w;
}

/// Random weights of the shipped compact residual DT's shape (models/dt/residual/: 3 layers,
/// 4 heads, d 128, 44 compact features, 6 area residuals; docs/dt.md#formulation).
const dt::Weights& compact_weights() {
  static const dt::Weights w = [] {
    dt::Config c;
    c.n_layer = 3;
    c.n_head = 4;
    c.d_model = 128;
    c.state_dim = 44;
    c.act_dim = 6;
    return dt::Weights::random(c, 2025);
  }();
  return w;
}

/// A random window of K steps for a model with S features and A actions.
struct WindowData {
  std::vector<float> rtg, s, a;
  std::vector<std::int64_t> t;
  explicit WindowData(Index K, Index S = 708, Index A = 48) : rtg(K), s(K * S), a(K * A), t(K) {
    std::mt19937 rng(7);
    std::normal_distribution<float> nd;
    for (auto& v : rtg) v = nd(rng);
    for (auto& v : s) v = nd(rng);
    for (auto& v : a) v = std::tanh(nd(rng));
    for (Index k = 0; k < K; ++k) t[k] = 500 + k;
  }
  dt::Window view() const {
    return {rtg.data(), s.data(), a.data(), t.data(), static_cast<Index>(t.size())};
  }
};

/// Median and p99 of per-iteration wall times as counters (Google Benchmark itself reports
/// means only), and the GFLOP/s at the median.
void latency_counters(benchmark::State& st, const gridshield::bench::LatencySamples& ns,
                      double flops) {
  const auto s = ns.report(st, gridshield::bench::TimeUnit::ms);
  if (s.n == 0) return;
  st.counters["GFLOPs_median"] = flops / s.median;
  st.counters["GFLOP"] = flops * 1e-9;
}

double thread_cpu_s();

template <bool Decision, bool Compact = false>
void BM_dt_forward(benchmark::State& st) {
  const auto& w = Compact ? compact_weights() : paper_weights();
  const Index K = st.range(0);
  const int threads = static_cast<int>(st.range(1));
  dt::Workspace ws(w, K);
  dt::ParallelForward par(threads);
  const WindowData data(K, w.config().state_dim, w.config().act_dim);
  const auto win = data.view();
  gridshield::bench::LatencySamples wall(100000), cpu(100000);  // preallocated
  for (auto _ : st) {
    const double c0 = thread_cpu_s();
    const auto t0 = gridshield::now_ns();
    if constexpr (Decision)
      benchmark::DoNotOptimize(par.forward_decision(w, ws, win).data());
    else
      benchmark::DoNotOptimize(par.forward(w, ws, win).data());
    benchmark::ClobberMemory();
    wall.add(gridshield::now_ns() - t0);
    cpu.add(static_cast<std::int64_t>((thread_cpu_s() - c0) * 1e9));
  }
  latency_counters(st, wall, dt::forward_flops(w.config(), K));
  const auto c = cpu.summary();
  if (c.n > 0) st.counters["cpu_median_ms"] = c.median * 1e-6;
  st.SetItemsProcessed(st.iterations());
}

void BM_dt_decision(benchmark::State& st) {
  BM_dt_forward<true>(st);
}
void BM_dt_forward_full(benchmark::State& st) {
  BM_dt_forward<false>(st);
}
/// The compact residual DT's decision (issue 18's 0.5 ms target on one core).
void BM_dt_decision_compact(benchmark::State& st) {
  BM_dt_forward<true, true>(st);
}

/// The packed kernel alone on the largest DT product shape (96 × 1024 → 256, mlp.c_proj).
void BM_dt_kernel_gemm(benchmark::State& st) {
  const auto& w = paper_weights();
  const Index M = 96;
  const auto& p = w.packs()[2 + 3];  // blocks.0.mlp.c_proj: out 256, in 1024
  dt::RowMatrixXf x = dt::RowMatrixXf::Random(M, p.in), y(M, p.out);
  for (auto _ : st) {
    dt::detail::linear_panels<dt::detail::Epilogue::store>(p, w.packed(), M, x.data(), p.in,
                                                           y.data(), p.out, 0, p.panels());
    benchmark::DoNotOptimize(y.data());
  }
  st.counters["GFLOPs"] =
      benchmark::Counter(2.0 * M * p.in * p.out, benchmark::Counter::kIsIterationInvariantRate,
                         benchmark::Counter::kIs1000);
}

/// Eigen's own GEMM on a large in-cache square product, for comparison.
void BM_eigen_sgemm(benchmark::State& st) {
  const Index n = st.range(0);
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(n, n), b = Eigen::MatrixXf::Random(n, n), c(n, n);
  for (auto _ : st) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
  }
  st.counters["GFLOPs"] = benchmark::Counter(
      2.0 * n * n * n, benchmark::Counter::kIsIterationInvariantRate, benchmark::Counter::kIs1000);
}

double thread_cpu_s() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec) * 1e-9;
}

/// fp32 FMA peak of one core: 12 independent 16-lane FMA chains in registers, no memory
/// traffic; timed in thread CPU time so other processes on a shared machine do not count.
double fma_peak_gflops() {
#if defined(__AVX512F__)
  __m512 a0 = _mm512_set1_ps(0.1f), a1 = a0, a2 = a0, a3 = a0, a4 = a0, a5 = a0, a6 = a0, a7 = a0,
         a8 = a0, a9 = a0, a10 = a0, a11 = a0;
  const __m512 m = _mm512_set1_ps(0.999999f), b = _mm512_set1_ps(1e-7f);
  const long iters = 4'000'000;
  double best = 0;
  for (int rep = 0; rep < 5; ++rep) {
    const double t0 = thread_cpu_s();
    for (long i = 0; i < iters; ++i) {
      a0 = _mm512_fmadd_ps(a0, m, b);
      a1 = _mm512_fmadd_ps(a1, m, b);
      a2 = _mm512_fmadd_ps(a2, m, b);
      a3 = _mm512_fmadd_ps(a3, m, b);
      a4 = _mm512_fmadd_ps(a4, m, b);
      a5 = _mm512_fmadd_ps(a5, m, b);
      a6 = _mm512_fmadd_ps(a6, m, b);
      a7 = _mm512_fmadd_ps(a7, m, b);
      a8 = _mm512_fmadd_ps(a8, m, b);
      a9 = _mm512_fmadd_ps(a9, m, b);
      a10 = _mm512_fmadd_ps(a10, m, b);
      a11 = _mm512_fmadd_ps(a11, m, b);
      __asm__ volatile(""
                       : "+v"(a0), "+v"(a1), "+v"(a2), "+v"(a3), "+v"(a4), "+v"(a5), "+v"(a6),
                         "+v"(a7), "+v"(a8), "+v"(a9), "+v"(a10), "+v"(a11));
    }
    const double s = thread_cpu_s() - t0;
    best = std::max(best, static_cast<double>(iters) * 12 * 16 * 2 / s * 1e-9);
  }
  const float sink = _mm512_reduce_add_ps(_mm512_add_ps(_mm512_add_ps(a0, a5), a11));
  benchmark::DoNotOptimize(sink);
  return best;
#else
  return 0.0;
#endif
}

}  // namespace

BENCHMARK(BM_dt_decision)
    ->ArgNames({"K", "threads"})
    ->Args({8, 1})
    ->Args({16, 1})
    ->Args({32, 1})
    ->Args({64, 1})
    ->Args({32, 2})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(0.5);
BENCHMARK(BM_dt_forward_full)
    ->ArgNames({"K", "threads"})
    ->Args({8, 1})
    ->Args({16, 1})
    ->Args({32, 1})
    ->Args({64, 1})
    ->Args({32, 2})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(0.5);
BENCHMARK(BM_dt_decision_compact)
    ->ArgNames({"K", "threads"})
    ->Args({32, 1})
    ->Args({32, 2})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(0.5);
BENCHMARK(BM_dt_kernel_gemm)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_eigen_sgemm)->Arg(512)->Unit(benchmark::kMillisecond);

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  const double peak = fma_peak_gflops();
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.1f", peak);
  benchmark::AddCustomContext("cpu_model", gridshield::bench::cpu_model());
  benchmark::AddCustomContext("load_average", gridshield::bench::load_average());
  benchmark::AddCustomContext("fp32_fma_peak_gflops_1core", buf);
  benchmark::AddCustomContext("dt_model",
                              "random weights, paper size: 6 layers, 8 heads, d 256, S 708, A 48");
  benchmark::AddCustomContext("build",
                              "Release -O3 -march=native, single-threaded unless threads=2");
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
