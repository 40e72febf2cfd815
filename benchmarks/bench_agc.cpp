// SPDX-License-Identifier: MIT
// The AGC fallback and the MPC on the NPCC plant (docs/controllers.md#agc, #mpc): per-step latency
// (median, p99) of the paper's PID, the tuned AGC and the MPC (act + on_applied) on observations
// recorded from a protocol-like episode, the time to build the MPC (linearisation, step responses,
// condensed QP), the
// cost of a certificate (npcc::certify_fallback, linear part alone and with the 60 s recovery
// run), and of a capped tuning search (npcc::tune_agc with 12 evaluations; the full search of
// bin/paper/tune_agc runs ~100 per variant).
#include <benchmark/benchmark.h>

#include <vector>

#include "fixtures.hpp"
#include "gridshield/core/clock.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/npcc/certify_fallback.hpp"
#include "gridshield/npcc/mpc.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/npcc/tune_agc.hpp"

using namespace gridshield;

namespace {

constexpr std::size_t kCap = 1 << 20;

/// 400 observations of the plant under the tuned AGC after a 200 MW step at 1 s.
const std::vector<VecX>& recorded_observations() {
  static const std::vector<VecX> obs = [] {
    power::Npcc140Plant plant;
    power::dynamics::Event e{1.0, power::dynamics::EventKind::load_step,
                             npcc::detail::reference_step_bus(plant.network())};
    e.p_mw = 200.0;
    e.q_mvar = eval::load_step_q_mvar(plant.network(), 200.0);
    plant.schedule(e);
    auto agc = npcc::make_fallback(plant);
    std::vector<VecX> out;
    VecX o(plant.observation_dim()), a(plant.action_dim());
    for (int k = 0; k < 400; ++k) {
      plant.observe(o);
      out.push_back(o);
      (void)agc.act(o, a);
      (void)plant.step(a);
    }
    return out;
  }();
  return obs;
}

void agc_act(benchmark::State& st, bool tuned) {
  const auto& obs = recorded_observations();
  const power::Npcc140Plant plant;
  npcc::ShieldSettings s;
  if (!tuned) s.agc = control::AgcConfig::paper();
  auto agc = npcc::make_fallback(plant, s);
  VecX out(plant.action_dim());
  bench::LatencySamples t(kCap);
  std::size_t c = 0;
  for (auto _ : st) {
    if (c % obs.size() == 0) agc.reset();
    const auto t0 = now_ns();
    const ActStatus r = agc.act(obs[c % obs.size()], out);
    const auto t1 = now_ns();
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(out.data());
    t.add(t1 - t0);
    ++c;
  }
  t.report(st);
}
void BM_agc_act_paper(benchmark::State& st) {
  agc_act(st, false);
}
void BM_agc_act_tuned(benchmark::State& st) {
  agc_act(st, true);
}
BENCHMARK(BM_agc_act_paper)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_agc_act_tuned)->Unit(benchmark::kMicrosecond);

void BM_mpc_act(benchmark::State& st) {
  const auto& obs = recorded_observations();
  const power::Npcc140Plant plant;
  npcc::MpcController mpc(plant, npcc::make_fallback(plant).model());
  VecX out(plant.action_dim());
  bench::LatencySamples t(kCap);
  std::size_t c = 0;
  int iters = 0;
  for (auto _ : st) {
    if (c % obs.size() == 0) mpc.reset();
    const auto t0 = now_ns();
    const ActStatus r = mpc.act(obs[c % obs.size()], out);
    mpc.on_applied(out);
    const auto t1 = now_ns();
    benchmark::DoNotOptimize(r);
    iters += mpc.last_qp().iterations;
    t.add(t1 - t0);
    ++c;
  }
  t.report(st, bench::TimeUnit::us);
  st.counters["qp_iterations_mean"] = c ? static_cast<double>(iters) / static_cast<double>(c) : 0;
}
BENCHMARK(BM_mpc_act)->Unit(benchmark::kMicrosecond);

void BM_mpc_build(benchmark::State& st) {
  const power::Npcc140Plant plant;
  const auto agc = npcc::make_fallback(plant).model();
  for (auto _ : st) {
    npcc::MpcController mpc(plant, agc);
    benchmark::DoNotOptimize(mpc.model().h.data());
  }
}
BENCHMARK(BM_mpc_build)->Unit(benchmark::kMillisecond);

void BM_certify_fallback(benchmark::State& st) {
  const power::Npcc140Plant plant;
  const auto agc = npcc::make_fallback(plant);
  npcc::CertifyOptions o;
  o.recovery = st.range(0) != 0;
  bench::LatencySamples t(1024);
  for (auto _ : st) {
    const auto t0 = now_ns();
    auto c = npcc::certify_fallback(plant, agc, o);
    const auto t1 = now_ns();
    benchmark::DoNotOptimize(c.passed);
    t.add(t1 - t0);
  }
  t.report(st, bench::TimeUnit::ms);
}
BENCHMARK(BM_certify_fallback)->Arg(0)->Arg(1)->ArgName("recovery")->Unit(benchmark::kMillisecond);

void BM_tune_agc_12_evaluations(benchmark::State& st) {
  npcc::AgcTuningOptions o;
  o.search.max_evaluations = 12;
  for (auto _ : st) {
    auto r = npcc::tune_agc(power::Npcc140PlantConfig{}, o);
    benchmark::DoNotOptimize(r.objective_mw_s);
    st.counters["evaluations"] = r.evaluations;
  }
}
BENCHMARK(BM_tune_agc_12_evaluations)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace

int main(int argc, char** argv) {
  return gridshield::bench::run_benchmarks(argc, argv);
}
