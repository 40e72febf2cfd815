// SPDX-License-Identifier: MIT
// Time-domain speed of the NPCC 140-bus plant on one core: the 10 s line-trip scenario at
// h = 1/120 s and a 40 s evaluation episode (400 control steps, load step at 1 s) at the default
// step. Counter "x_real_time" = simulated seconds / wall seconds.
#include <benchmark/benchmark.h>

#include <thread>

#include "gridshield/npcc/plant.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace {

void BM_dynamics_line_trip_10s(benchmark::State& state) {
  Npcc140PlantConfig cfg;
  cfg.h_s = 1.0 / 120.0;
  long iters = 0;
  for (auto _ : state) {
    state.PauseTiming();
    Npcc140Plant p(cfg);
    const Index br = p.network().find_branch(1, 2);
    p.schedule({1.0, dynamics::EventKind::branch_trip, br});
    p.schedule({3.0, dynamics::EventKind::branch_close, br});
    VecX a = p.setpoints();
    state.ResumeTiming();
    for (int k = 0; k < 100; ++k) benchmark::DoNotOptimize(p.step(a));
    iters = p.solver_stats().iterations;
  }
  state.counters["x_real_time"] = benchmark::Counter(10.0 * static_cast<double>(state.iterations()),
                                                     benchmark::Counter::kIsRate);
  state.counters["newton_iters"] = static_cast<double>(iters);
}
BENCHMARK(BM_dynamics_line_trip_10s)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_dynamics_episode_40s(benchmark::State& state) {
  Npcc140PlantConfig cfg;  // default step
  long iters = 0;
  for (auto _ : state) {
    state.PauseTiming();
    Npcc140Plant p(cfg);
    p.schedule({1.0, dynamics::EventKind::load_step, p.network().bus_index(29), 260.0, 0.0});
    VecX a = p.setpoints();
    state.ResumeTiming();
    for (int k = 0; k < 400; ++k) {
      // a slow ramp on a few units keeps the governors and lags moving
      a[0] = p.setpoints()[0] + 1.0;
      a[5] = p.setpoints()[5] + 1.0;
      benchmark::DoNotOptimize(p.step(a));
    }
    iters = p.solver_stats().iterations;
  }
  state.counters["x_real_time"] = benchmark::Counter(40.0 * static_cast<double>(state.iterations()),
                                                     benchmark::Counter::kIsRate);
  state.counters["newton_iters"] = static_cast<double>(iters);
}
BENCHMARK(BM_dynamics_episode_40s)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_dynamics_plant_construct(benchmark::State& state) {
  for (auto _ : state) {
    Npcc140Plant p;
    benchmark::DoNotOptimize(p.f_coi_hz());
  }
}
BENCHMARK(BM_dynamics_plant_construct)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  benchmark::AddCustomContext("build", "Release, -O3 -march=native, one thread");
  benchmark::AddCustomContext("hardware_concurrency",
                              std::to_string(std::thread::hardware_concurrency()));
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
