// SPDX-License-Identifier: MIT
// Per-call latency (median, p99) of the CVU checks (first and certified), the swing-twin and
// counterfactual-twin checks, the modal screen's check, the PID/AGC act, and the cost of
// re-linearising the certified CVU at the live NPCC plant.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "fixtures.hpp"
#include "gridshield/control/pid_agc.hpp"
#include "gridshield/core/clock.hpp"
#include "gridshield/npcc/certified_cvu_builder.hpp"
#include "gridshield/npcc/counterfactual_twin_builder.hpp"
#include "gridshield/npcc/modal_screen_builder.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/verify/cvu.hpp"
#include "gridshield/verify/swing_twin.hpp"

using namespace gridshield;

namespace {
constexpr Index kU = 48, kL = 233, kB = 140, kA = 6, kObs = 708;
constexpr Index kPg = 2 * kB + 1 + kL, kAce = kPg + kU + kB;

struct BenchPlant {
  using Observation = VecX;
  using Action = VecX;
  VecX sp;
  const VecX& setpoints() const noexcept { return sp; }
  void observe(Observation&) const noexcept {}
  StepStatus step(const Action&) noexcept { return StepStatus::ok; }
  Index action_dim() const noexcept { return kU; }
  Index observation_dim() const noexcept { return kObs; }
  void clamp_action(Action&) const noexcept {}
};

/// Realistic random data: PTDF-like H·A entries in ±0.3, flows ±600 MW against ratings of
/// 600–1400 MW, voltages 0.97–1.03 p.u. with ∂V/∂P ~ 1e-5 p.u./MW, proposals within ±150 MW.
struct Scenario {
  verify::CvuModel cvu;
  BenchPlant plant;
  std::vector<VecX> obs, prop;
  explicit Scenario(int n_cases) {
    std::mt19937_64 rng(2026);
    std::uniform_real_distribution<double> u(-1.0, 1.0), r01(0.0, 1.0);
    cvu.ha = MatX::NullaryExpr(kL, kU, [&] { return 0.3 * u(rng) * (r01(rng) < 0.5 ? 1 : 0.1); });
    cvu.rating_mw = VecX::NullaryExpr(kL, [&] { return 600.0 + 800.0 * r01(rng); });
    cvu.margin_mw = 10.24;
    cvu.p_min_mw = VecX::Constant(kU, 50.0);
    cvu.p_max_mw = VecX::Constant(kU, 1500.0);
    cvu.dv_dp = MatX::NullaryExpr(kB, kU, [&] { return 1e-5 * u(rng); });
    cvu.p_branch_offset = 2 * kB + 1;
    cvu.p_gen_offset = kPg;
    plant.sp = VecX::NullaryExpr(kU, [&] { return 300.0 + 700.0 * r01(rng); });
    for (int c = 0; c < n_cases; ++c) {
      VecX o(kObs);
      o.head(kB) = VecX::NullaryExpr(kB, [&] { return 1.0 + 0.03 * u(rng); });
      o.segment(kB, kB) = VecX::NullaryExpr(kB, [&] { return 0.5 * u(rng); });
      o[2 * kB] = 60.0 + 0.05 * u(rng);
      o.segment(2 * kB + 1, kL) =
          cvu.rating_mw.cwiseProduct(VecX::NullaryExpr(kL, [&] { return 0.5 * u(rng); }));
      o.segment(kPg, kU) = plant.sp;
      o.segment(kPg + kU, kB) = VecX::NullaryExpr(kB, [&] { return 200.0 * r01(rng); });
      o.segment(kAce, kA) = VecX::NullaryExpr(kA, [&] { return 20.0 * u(rng); });
      obs.push_back(o);
      prop.push_back(plant.sp + VecX::NullaryExpr(kU, [&] { return 150.0 * u(rng); }));
    }
  }
};

constexpr int kCases = 256;
constexpr std::size_t kCap = 1u << 21;

/// Times `check(case, action)` over the cases, one latency sample per iteration; `prepare(case,
/// action)` sets the action up outside the timed region (a verifier may repair it in place).
template <class Prepare, class Check>
void time_checks(benchmark::State& st, Prepare&& prepare, Check&& check) {
  VecX a(kU);
  bench::LatencySamples t(kCap);
  std::size_t c = 0, rejected = 0, repaired = 0;
  for (auto _ : st) {
    prepare(c % kCases, a);
    const auto t0 = now_ns();
    Verdict v = check(c % kCases, a);
    const auto t1 = now_ns();
    benchmark::DoNotOptimize(v);
    t.add(t1 - t0);
    rejected += v.kind == VerdictKind::reject ? 1 : 0;
    repaired += v.kind == VerdictKind::repair ? 1 : 0;
    ++c;
  }
  t.report(st);
  // which path was timed: the share of checks that ended in a rejection
  st.counters["rejected"] = c ? static_cast<double>(rejected) / static_cast<double>(c) : 0.0;
  st.counters["repaired"] = c ? static_cast<double>(repaired) / static_cast<double>(c) : 0.0;
}

void BM_cvu_check(benchmark::State& st) {
  Scenario sc(kCases);
  verify::Cvu cvu(sc.cvu);
  time_checks(
      st, [&](std::size_t c, VecX& a) { a = sc.prop[c]; },
      [&](std::size_t c, VecX& a) { return cvu.check(sc.plant, sc.obs[c], a); });
}
BENCHMARK(BM_cvu_check)->Unit(benchmark::kMicrosecond);

/// The certified CVU built with `s` on random redispatches of `sd_mw` per unit (normal) around
/// the live setpoints, judged against the setpoints in force.
void certified_cvu_random(benchmark::State& st, const npcc::CvuSettings& s, double sd_mw = 5.0) {
  const power::Npcc140Plant plant;
  verify::CertifiedCvu cvu = npcc::make_certified_cvu(plant, s);
  VecX obs;
  plant.observe(obs);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> nd(0.0, sd_mw);
  std::vector<VecX> prop;
  for (int c = 0; c < kCases; ++c)
    prop.push_back(plant.setpoints() + VecX::NullaryExpr(kU, [&] { return nd(rng); }));
  time_checks(
      st, [&](std::size_t c, VecX& a) { a = prop[c]; },
      [&](std::size_t c, VecX& a) { return cvu.check(plant, obs, a); });
}

/// The certified CVU of the real NPCC plant (docs/verifiers.md#certified-cvu) on random
/// redispatches of ±5 MW per unit around the live setpoints (the AGC's and the DT's step sizes).
/// Every one is refused (`voltage_worsening`: a 5 MW-per-unit redispatch moves a bus already
/// outside 0.95-1.05 p.u. by more than the 1 mp.u. materiality), so this times the reject path,
/// after the repair attempts.
void BM_certified_cvu_check(benchmark::State& st) {
  certified_cvu_random(st, {});
}
BENCHMARK(BM_certified_cvu_check)->Unit(benchmark::kMicrosecond);

/// The accept path: ±1 MW per unit, most passing unchanged, the rest repaired (the counters
/// `rejected` and `repaired` give the shares).
void BM_certified_cvu_check_accept(benchmark::State& st) {
  certified_cvu_random(st, {}, 1.0);
}
BENCHMARK(BM_certified_cvu_check_accept)->Unit(benchmark::kMicrosecond);

/// The two above with the repair by shrinking on (docs/verifiers.md#shrink: 4 steps of the
/// proposal towards the setpoints in force, down to a quarter), each step one more screen.
npcc::CvuSettings shrink_settings() {
  npcc::CvuSettings s;
  s.repair_shrink = 4;
  s.repair_shrink_min = 0.25;
  return s;
}
void BM_certified_cvu_check_shrink(benchmark::State& st) {
  certified_cvu_random(st, shrink_settings());
}
BENCHMARK(BM_certified_cvu_check_shrink)->Unit(benchmark::kMicrosecond);
void BM_certified_cvu_check_accept_shrink(benchmark::State& st) {
  certified_cvu_random(st, shrink_settings(), 1.0);
}
BENCHMARK(BM_certified_cvu_check_accept_shrink)->Unit(benchmark::kMicrosecond);

/// The same proposals with the step bounded by the whole prediction's error alone
/// (npcc::CvuSettings::separate_step_error = false, docs/verifiers.md#step-error): the cost of
/// the step's own model.
void BM_certified_cvu_check_whole_error(benchmark::State& st) {
  npcc::CvuSettings s;
  s.separate_step_error = false;
  certified_cvu_random(st, s);
}
BENCHMARK(BM_certified_cvu_check_whole_error)->Unit(benchmark::kMicrosecond);

/// The same CVU judging proposals against a counterfactual (docs/verifiers.md#counterfactual):
/// counterfactuals of ±5 MW per unit around the live setpoints, proposals ±5 MW around them.
void BM_certified_cvu_check_counterfactual(benchmark::State& st) {
  const power::Npcc140Plant plant;
  verify::CertifiedCvu cvu = npcc::make_certified_cvu(plant);
  VecX obs;
  plant.observe(obs);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> nd(0.0, 5.0);
  std::vector<VecX> prop, cf;
  for (int c = 0; c < kCases; ++c) {
    cf.push_back(plant.setpoints() + VecX::NullaryExpr(kU, [&] { return nd(rng); }));
    prop.push_back(cf.back() + VecX::NullaryExpr(kU, [&] { return nd(rng); }));
  }
  time_checks(
      st, [&](std::size_t c, VecX& a) { a = prop[c]; },
      [&](std::size_t c, VecX& a) { return cvu.check(plant, obs, a, cf[c]); });
}
BENCHMARK(BM_certified_cvu_check_counterfactual)->Unit(benchmark::kMicrosecond);

/// DT-like random proposals: ±20 MW per unit around the live setpoints, with the certified
/// error scaled by `st.range(0)` / 100 (100: the committed model; 1: a hundredth of it). Both
/// refuse every proposal (the proposals' own predicted changes break materiality and line
/// limits, whatever the error), so both time the reject path; with the smaller error more
/// repairs are tried before the refusal, which is what makes /1 slower.
void BM_certified_cvu_check_dt(benchmark::State& st) {
  const power::Npcc140Plant plant;
  verify::CertifiedCvuModel m = npcc::certified_cvu_model(plant);
  const double k = static_cast<double>(st.range(0)) / 100.0;
  m.error.flow_c1 *= k;
  m.error.flow_c2 *= k;
  m.error.voltage_c1 *= k;
  m.error.voltage_c2 *= k;
  verify::CertifiedCvu cvu(m);
  VecX obs;
  plant.observe(obs);
  std::mt19937_64 rng(12);
  std::normal_distribution<double> nd(0.0, 20.0);
  std::vector<VecX> prop;
  for (int c = 0; c < kCases; ++c)
    prop.push_back(plant.setpoints() + VecX::NullaryExpr(kU, [&] { return nd(rng); }));
  time_checks(
      st, [&](std::size_t c, VecX& a) { a = prop[c]; },
      [&](std::size_t c, VecX& a) { return cvu.check(plant, obs, a); });
}
BENCHMARK(BM_certified_cvu_check_dt)->Arg(100)->Arg(1)->Unit(benchmark::kMicrosecond);

/// A refresh: the quasi-static model of the live plant, its sensitivities, the CVU model.
void BM_certified_cvu_refresh(benchmark::State& st) {
  const power::Npcc140Plant plant;
  for (auto _ : st) benchmark::DoNotOptimize(npcc::certified_cvu_model(plant));
}
BENCHMARK(BM_certified_cvu_refresh)->Unit(benchmark::kMillisecond);

void BM_twin_check(benchmark::State& st) {
  Scenario sc(kCases);
  verify::SwingModel m;
  m.h_sys_s = 4.0;
  m.d_sys_pu = 1.0;
  m.gov_gain_pu = 15.0;
  m.s_sys_mva = 40000.0;
  m.f_offset = 2 * kB;
  verify::SwingTwin twin(m);
  time_checks(
      st, [&](std::size_t c, VecX& a) { a = sc.prop[c]; },
      [&](std::size_t c, VecX& a) { return twin.check(sc.plant, sc.obs[c], a); });
}
BENCHMARK(BM_twin_check)->Unit(benchmark::kMicrosecond);

/// The counterfactual twin of the real NPCC plant (docs/verifiers.md#twin-v2, 20 s horizon),
/// 0.5 s after a 600 MW load step (the disturbance fit has work to do), on proposals of ±5 MW per
/// unit around a counterfactual of ±5 MW per unit around the live setpoints.
void BM_counterfactual_twin_check(benchmark::State& st) {
  power::Npcc140Plant plant;
  power::dynamics::Event e{0.1, power::dynamics::EventKind::load_step, 20};
  e.p_mw = 600.0;
  plant.schedule(e);
  verify::CounterfactualTwin twin = npcc::make_counterfactual_twin(plant);
  for (int k = 0; k < 6; ++k) (void)plant.step(plant.setpoints());
  VecX obs;
  plant.observe(obs);
  std::mt19937_64 rng(8);
  std::normal_distribution<double> nd(0.0, 5.0);
  std::vector<VecX> prop, cf;
  for (int c = 0; c < kCases; ++c) {
    cf.push_back(plant.setpoints() + VecX::NullaryExpr(kU, [&] { return nd(rng); }));
    prop.push_back(cf.back() + VecX::NullaryExpr(kU, [&] { return nd(rng); }));
  }
  time_checks(
      st, [&](std::size_t c, VecX& a) { a = prop[c]; },
      [&](std::size_t c, VecX& a) { return twin.check(plant, obs, a, cf[c]); });
}
BENCHMARK(BM_counterfactual_twin_check)->Unit(benchmark::kMicrosecond);

/// The modal screen of the real NPCC plant and its tuned AGC (docs/verifiers.md#modal), on
/// proposals of the counterfactual plus ±5 MW per unit, with area ACE of ±50 MW.
void BM_modal_screen_check(benchmark::State& st) {
  power::Npcc140Plant plant;
  const control::PidAgc fb = npcc::make_fallback(plant);
  verify::ModalScreen modal = npcc::make_modal_screen(plant, fb);
  VecX obs;
  plant.observe(obs);
  std::mt19937_64 rng(9);
  std::normal_distribution<double> nd(0.0, 5.0);
  std::vector<VecX> obs_c, prop;
  for (int c = 0; c < kCases; ++c) {
    obs_c.push_back(obs);
    for (Index a = 0; a < kA; ++a)
      obs_c.back()[power::Npcc140Plant::kLayout.ace + a] = 10 * nd(rng);
    prop.push_back(plant.setpoints() + VecX::NullaryExpr(kU, [&] { return nd(rng); }));
  }
  const VecX cf = plant.setpoints();
  time_checks(
      st, [&](std::size_t c, VecX& a) { a = prop[c]; },
      [&](std::size_t c, VecX& a) { return modal.check(plant, obs_c[c], a, cf); });
}
BENCHMARK(BM_modal_screen_check)->Unit(benchmark::kMicrosecond);

/// A refresh of the modal screen (npcc::ModalRefresher after a topology event): the fallback's
/// loop at the live plant, its two eigen-decompositions, the sensitivities.
void BM_modal_screen_refresh(benchmark::State& st) {
  const power::Npcc140Plant plant;
  const control::PidAgc fb = npcc::make_fallback(plant);
  for (auto _ : st) benchmark::DoNotOptimize(npcc::modal_screen_model(plant, fb));
}
BENCHMARK(BM_modal_screen_refresh)->Unit(benchmark::kMillisecond);

void BM_pid_agc_act(benchmark::State& st) {
  Scenario sc(kCases);
  control::PidAgcModel pm;
  for (Index i = 0; i < kU; ++i) pm.unit_area.push_back(i % kA);
  pm.rating_mva = VecX::Constant(kU, 600.0);
  pm.p_min_mw = sc.cvu.p_min_mw;
  pm.p_max_mw = sc.cvu.p_max_mw;
  pm.n_areas = kA;
  pm.ace_offset = kAce;
  pm.p_gen_offset = kPg;
  control::PidAgc pid(pm);
  VecX out(kU);
  bench::LatencySamples t(kCap);
  std::size_t c = 0;
  for (auto _ : st) {
    const auto t0 = now_ns();
    ActStatus s = pid.act(sc.obs[c % kCases], out);
    const auto t1 = now_ns();
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(out.data());
    t.add(t1 - t0);
    ++c;
  }
  t.report(st);
}
BENCHMARK(BM_pid_agc_act)->Unit(benchmark::kMicrosecond);
}  // namespace

int main(int argc, char** argv) {
  return gridshield::bench::run_benchmarks(argc, argv);
}
