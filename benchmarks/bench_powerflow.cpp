// SPDX-License-Identifier: MIT
// Benchmarks of the NPCC power flow (flat and warm start), the PTDF builds and one CVU screening.
//
// Run: build/bin/bench/bench_powerflow --benchmark_repetitions=5
// --benchmark_report_aggregates_only=true Targets (one core): warm-start power flow <= 0.5 ms
// median, PTDF build <= 2 ms, one screening of a 48-unit proposal against 233 lines <= 5 us.
#include <benchmark/benchmark.h>

#include <fstream>
#include <string>

#include "gridshield/npcc/case.hpp"
#include "gridshield/power/powerflow.hpp"
#include "gridshield/power/ptdf.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace {
const Network& net() {
  static const Network n = npcc140_network();
  return n;
}
std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown";
}
const bool kContext = [] {
  benchmark::AddCustomContext("cpu_model", cpu_model());
#ifdef NDEBUG
  benchmark::AddCustomContext("build", "Release (NDEBUG, -O3)");
#else
  benchmark::AddCustomContext("build", "asserts on");
#endif
  return true;
}();
}  // namespace

/// Newton-Raphson from a flat start (V = 1 or setpoint, theta = slack angle).
static void BM_powerflow_flat_start(benchmark::State& st) {
  PowerFlowData d(net());
  PowerFlowOptions o;
  o.flat_start = true;
  int iters = 0;
  for (auto _ : st) {
    const PowerFlowResult& r = solve_power_flow(net(), d, o);
    iters = r.iterations;
    benchmark::DoNotOptimize(d.vm_pu.data());
  }
  st.counters["newton_iters"] = iters;
}
BENCHMARK(BM_powerflow_flat_start)->Unit(benchmark::kMicrosecond);

/// Warm start after a 20 MW redispatch between two units (alternating sign, so every solve works).
static void BM_powerflow_warm_start(benchmark::State& st) {
  PowerFlowData d(net());
  (void)solve_power_flow(net(), d);
  double sign = 1.0;
  int iters = 0;
  for (auto _ : st) {
    d.gen_p_set_mw[0] += sign * 20.0;
    d.gen_p_set_mw[30] -= sign * 20.0;
    sign = -sign;
    const PowerFlowResult& r = solve_power_flow(net(), d);
    iters = r.iterations;
    benchmark::DoNotOptimize(d.vm_pu.data());
  }
  st.counters["newton_iters"] = iters;
}
BENCHMARK(BM_powerflow_warm_start)->Unit(benchmark::kMicrosecond);

/// DC PTDF (233 x 140), distributed slack, plus A and H·A.
static void BM_ptdf_build_dc(benchmark::State& st) {
  PowerFlowData d(net());
  (void)solve_power_flow(net(), d);
  PtdfData p(net());
  for (auto _ : st) {
    benchmark::DoNotOptimize(compute_dc_ptdf(net(), d.branch_in_service, d.gen_in_service, p));
    benchmark::DoNotOptimize(p.ha_dc.data());
  }
}
BENCHMARK(BM_ptdf_build_dc)->Unit(benchmark::kMicrosecond);

/// AC PTDF from the Jacobian at the solved point (refactorisation included), H·A and dV/dP.
static void BM_ptdf_build_ac(benchmark::State& st) {
  PowerFlowData d(net());
  (void)solve_power_flow(net(), d);
  PtdfData p(net());
  for (auto _ : st) {
    benchmark::DoNotOptimize(compute_ac_ptdf(net(), d, p));
    benchmark::DoNotOptimize(p.ha_ac.data());
  }
}
BENCHMARK(BM_ptdf_build_ac)->Unit(benchmark::kMicrosecond);

/// The CVU kernel: predicted = measured + (H·A) delta, then compare |predicted| with
/// rating - margin and keep the binding line. 233 x 48, preallocated, no allocation.
static void BM_cvu_screening(benchmark::State& st) {
  PowerFlowData d(net());
  (void)solve_power_flow(net(), d);
  PtdfData p(net());
  (void)compute_ptdf(net(), d, p);
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> ha = p.ha_ac;
  const VecX meas = d.p_from_mw;
  VecX limit = p.rating_mw.array() - 10.0;
  VecX delta = VecX::LinSpaced(net().n_gen(), -50.0, 50.0);
  VecX pred(net().n_branch());
  for (auto _ : st) {
    pred.noalias() = ha * delta;
    pred += meas;
    Index binding = -1;
    double min_margin = 1e300;
    for (Index k = 0; k < pred.size(); ++k) {
      const double m = limit[k] - std::abs(pred[k]);
      if (m < min_margin) {
        min_margin = m;
        binding = k;
      }
    }
    benchmark::DoNotOptimize(binding);
    benchmark::DoNotOptimize(min_margin);
    delta[0] = -delta[0];
  }
}
BENCHMARK(BM_cvu_screening)->Unit(benchmark::kNanosecond);

BENCHMARK_MAIN();
