// SPDX-License-Identifier: MIT
// Cost of the shield machinery itself: ShieldedController::step with trivial components.
//
// BM_shield_step reports Google Benchmark's mean per step. BM_shield_step_latency times every
// step on its own (two steady-clock reads around it, into a preallocated array) and reports the
// median and p99 as counters, because a real-time budget is about the tail, not the mean; the
// clock-read overhead, measured the same way around nothing, is reported beside them.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fixtures.hpp"
#include "gridshield/shield.hpp"

namespace {
using gridshield::ActStatus;
using gridshield::Index;
using gridshield::StepStatus;
using gridshield::Verdict;
using Vec = Eigen::VectorXd;

struct TrivialPlant {
  using Observation = Vec;
  using Action = Vec;
  Index n = 48;  // the NPCC case's action dimension (48 units)
  void observe(Observation&) const noexcept {}
  StepStatus step(const Action&) noexcept { return StepStatus::ok; }
  Index action_dim() const noexcept { return n; }
  Index observation_dim() const noexcept { return n; }
  void clamp_action(Action&) const noexcept {}
};
struct TrivialPolicy {
  ActStatus act(const Vec& obs, Vec& out) noexcept {
    out[0] = obs[0];  // touch the data so nothing is optimised away
    return ActStatus::ok;
  }
  void reset() noexcept {}
};
struct TrivialFallback : TrivialPolicy {
  static constexpr bool is_fallback = true;
};
template <int Id>
struct PassVerifier {
  static constexpr const char* name = "pass";
  Verdict check(const TrivialPlant&, const Vec&, Vec& a) noexcept {
    return Verdict::pass_with(a[0]);
  }
};

template <class... Vs>
using Shield = gridshield::ShieldedController<TrivialPlant, TrivialPolicy, TrivialFallback, Vs...>;

template <class... Vs>
void BM_shield_step(benchmark::State& state) {
  TrivialPlant plant;
  plant.n = state.range(0);
  Shield<Vs...> shield(plant, TrivialPolicy{}, TrivialFallback{}, Vs{}...);
  Vec obs = Vec::Ones(plant.n), out = Vec::Zero(plant.n);
  for (auto _ : state) {
    const auto& r = shield.step(obs, out);
    benchmark::DoNotOptimize(&r);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["verifiers"] = static_cast<double>(sizeof...(Vs));
}

template <class... Vs>
void BM_shield_step_latency(benchmark::State& state) {
  TrivialPlant plant;
  plant.n = state.range(0);
  Shield<Vs...> shield(plant, TrivialPolicy{}, TrivialFallback{}, Vs{}...);
  Vec obs = Vec::Ones(plant.n), out = Vec::Zero(plant.n);
  constexpr std::size_t kCap = 1 << 20;
  gridshield::bench::LatencySamples step(kCap), clock(kCap);  // preallocated
  for (auto _ : state) {
    const std::int64_t t0 = gridshield::now_ns();
    const auto& r = shield.step(obs, out);
    const std::int64_t t1 = gridshield::now_ns();
    benchmark::DoNotOptimize(&r);
    const std::int64_t t2 = gridshield::now_ns();
    const std::int64_t t3 = gridshield::now_ns();
    step.add(t1 - t0);
    clock.add(t3 - t2);
  }
  step.report(state);
  const auto c = clock.summary();
  if (c.n > 0) state.counters["clock_median_ns"] = c.median;
  state.counters["verifiers"] = static_cast<double>(sizeof...(Vs));
}

void BM_audit_log_push(benchmark::State& state) {
  TrivialPlant plant;
  Shield<PassVerifier<0>, PassVerifier<1>> shield(plant, TrivialPolicy{}, TrivialFallback{},
                                                  PassVerifier<0>{}, PassVerifier<1>{});
  Vec obs = Vec::Ones(plant.n), out = Vec::Zero(plant.n);
  (void)shield.step(obs, out);
  gridshield::AuditLog<decltype(shield)::Record> log(1024, plant.n);
  std::int64_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(log.push(shield.record()));
    if (++i == 1024) {  // keep the ring from filling: a drop is cheaper than a copy
      state.PauseTiming();
      std::ofstream null_sink("/dev/null");
      (void)log.drain(null_sink);
      i = 0;
      state.ResumeTiming();
    }
  }
}
}  // namespace

BENCHMARK(BM_shield_step<>)
    ->Name("BM_shield_step/verifiers:0")
    ->ArgName("action_dim")
    ->Arg(1)
    ->Arg(48);
BENCHMARK(BM_shield_step<PassVerifier<0>>)
    ->Name("BM_shield_step/verifiers:1")
    ->ArgName("action_dim")
    ->Arg(1)
    ->Arg(48);
BENCHMARK(BM_shield_step<PassVerifier<0>, PassVerifier<1>, PassVerifier<2>, PassVerifier<3>>)
    ->Name("BM_shield_step/verifiers:4")
    ->ArgName("action_dim")
    ->Arg(1)
    ->Arg(48);
BENCHMARK(BM_shield_step_latency<>)
    ->Name("BM_shield_step_latency/verifiers:0")
    ->ArgName("action_dim")
    ->Arg(48);
BENCHMARK(BM_shield_step_latency<PassVerifier<0>>)
    ->Name("BM_shield_step_latency/verifiers:1")
    ->ArgName("action_dim")
    ->Arg(48);
BENCHMARK(
    BM_shield_step_latency<PassVerifier<0>, PassVerifier<1>, PassVerifier<2>, PassVerifier<3>>)
    ->Name("BM_shield_step_latency/verifiers:4")
    ->ArgName("action_dim")
    ->Arg(48);
BENCHMARK(BM_audit_log_push);

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::AddCustomContext("cpu_model", gridshield::bench::cpu_model());
  benchmark::AddCustomContext("load_average", gridshield::bench::load_average());
#ifdef NDEBUG
  benchmark::AddCustomContext("build", "release (NDEBUG, -O3)");
#else
  benchmark::AddCustomContext("build", "assertions on");
#endif
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
