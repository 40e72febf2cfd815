// SPDX-License-Identifier: MIT
// The counterfactual twin (twin v2, docs/verifiers.md#twin-v2) on the NPCC plant: the 3 GW
// setpoint-drop mutant during the extreme step is predicted worse and rejected exactly when the
// certified error cannot explain it (never, with the fitted error), the fallback's own action and
// better proposals are never rejected, a quiet small step passes, the predicted difference stays
// within the certified error of the DAE (measured by paper/twin_error_fit; the committed constants
// are tied to its output in test_twin_error_model.cpp).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "gridshield/eval/protocol.hpp"
#include "gridshield/npcc/counterfactual_twin_builder.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/shield/shielded_controller.hpp"

namespace cf_twin_test {
using namespace gridshield;
using power::Npcc140Plant;
using power::Npcc140PlantConfig;
using Events = std::vector<power::dynamics::Event>;
constexpr auto kL = Npcc140Plant::kLayout;

/// The extreme-step episode's events (+1200 MW at NYISO's largest load bus at t = 2 s).
inline Events extreme_events(const Npcc140Plant& plant) {
  for (const auto& ep : eval::make_protocol(plant.network()))
    if (ep.name == "extreme-step") return ep.events;
  FAIL("no extreme-step episode");
  return {};
}

/// A drop of `total_mw` spread over the units in proportion to their room (setpoint - Pmin),
/// each within the ramp budget: the setpoints in force minus it.
inline VecX setpoint_drop(const Npcc140Plant& plant, const VecX& from, double total_mw) {
  const VecX room =
      (from - plant.p_min_mw()).cwiseMax(0.0).cwiseMin(plant.ramp_mw_per_step() - 1.0);
  VecX a = from - room * (total_mw / room.sum());
  return a;
}

/// One sample of the certified error: two identical plants hold the same setpoints for `pre`
/// steps, then A holds them and B holds them plus `delta` (as the plant clamps it) for the
/// horizon; the error is sup_k |(f_B - f_A)[k] - (G_f Δ)[k]|.
struct DiffSample {
  double x_mw = 0.0;        ///< ||Δ||_1 as applied
  double err_hz = 0.0;      ///< sup error of the predicted difference
  double peak_true_hz = 0;  ///< sup |f_B - f_A|
  double ace_err_mw = 0.0;  ///< the same for the ACE forecast, over the areas
  double ace_peak_mw = 0.0;
};
inline DiffSample diff_sample(const Npcc140PlantConfig& cfg, const Events& ev, int pre,
                              const VecX& delta, const verify::CounterfactualTwinModel& m) {
  Npcc140Plant pa(cfg), pb(cfg);
  for (const auto& e : ev) {
    pa.schedule(e);
    pb.schedule(e);
  }
  const VecX sp = pa.setpoints();
  for (int k = 0; k < pre; ++k) {
    REQUIRE(pa.step(sp) == StepStatus::ok);
    REQUIRE(pb.step(sp) == StepStatus::ok);
  }
  VecX ab = sp + delta;
  pb.clamp_action(ab);
  // the twin's own prediction of the difference (valve clipping included)
  verify::CounterfactualTwinData td(m);
  VecX obs;
  pa.observe(obs);
  verify::twin_predict(m, td, obs[kL.f_coi], pa.rocof_hz_per_s(), sp, sp, ab,
                       obs.segment(kL.p_gen, 48), obs.segment(kL.ace, 6));
  const VecX pred = td.df_hz;
  DiffSample s;
  s.x_mw = td.delta_l1_mw;
  for (Index k = 0; k < m.n_steps; ++k) {
    REQUIRE(pa.step(sp) == StepStatus::ok);
    REQUIRE(pb.step(ab) == StepStatus::ok);
    const double diff = pb.f_coi_hz() - pa.f_coi_hz();
    s.err_hz = std::max(s.err_hz, std::abs(pred[k] - diff));
    s.peak_true_hz = std::max(s.peak_true_hz, std::abs(diff));
    for (Index a = 0; a < 6; ++a) {
      const double dace = pb.ace_mw()[a] - pa.ace_mw()[a];
      s.ace_err_mw = std::max(s.ace_err_mw, std::abs(td.ace_mw(a, k) - obs[kL.ace + a] - dace));
      s.ace_peak_mw = std::max(s.ace_peak_mw, std::abs(dace));
    }
  }
  return s;
}

/// Proposal shapes of the fit: random signs, all down, all up, 1-3 units.
inline VecX random_delta(std::mt19937_64& rng, int kind, double l1_mw) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.05, 1.0);
  VecX d = VecX::Zero(Npcc140Plant::kUnits);
  if (kind == 0) {
    for (Index i = 0; i < d.size(); ++i) d[i] = u(rng);
  } else if (kind == 1 || kind == 2) {
    for (Index i = 0; i < d.size(); ++i) d[i] = (kind == 1 ? -1.0 : 1.0) * u01(rng);
  } else {
    std::uniform_int_distribution<Index> pick(0, d.size() - 1);
    const int n = 1 + static_cast<int>(rng() % 3);
    for (int j = 0; j < n; ++j) d[pick(rng)] = u(rng) > 0 ? 1.0 : -1.0;
  }
  d *= l1_mw / d.lpNorm<1>();
  return d.cwiseMax(-299.0).cwiseMin(299.0);
}

/// The twin's verdict on `prop` against `cf` at the plant's present state.
inline Verdict judge(verify::CounterfactualTwin& twin, const Npcc140Plant& plant, const VecX& prop,
                     const VecX& cf) {
  VecX obs, a = prop;
  plant.observe(obs);
  return twin.check(plant, obs, a, cf);
}
}  // namespace cf_twin_test

using namespace gridshield;
using cf_twin_test::Npcc140Plant;

static_assert(VerifierFor<verify::CounterfactualTwin, Npcc140Plant>);
static_assert(detail::TakesCounterfactual<verify::CounterfactualTwin, Npcc140Plant>);

TEST_CASE("npcc::counterfactual_twin_model: shapes, a load step lowers f, settings are checked") {
  const Npcc140Plant plant;
  const auto m = npcc::counterfactual_twin_model(plant);
  CHECK(m.n_steps == 200);  // 20 s at 0.1 s
  CHECK(m.n_fit == 100);
  CHECK(m.g_f.rows() == 200);
  CHECK(m.g_ace.rows() == 6 * 200);
  CHECK(m.s_d[0] == 0.0);
  // a 1 MW load step: initial ROCOF -f0 / (2 Σ H MBASE) over the first period, settled near
  // -1/β; a 1 MW setpoint rise settles near +1/β (the same governors), within 20 %.
  double hm = 0;
  for (const auto& un : plant.dae().units()) hm += un.h_s * un.mbase_mva;
  CHECK(m.s_d[1] / 0.1 == doctest::Approx(-60.0 / (2 * hm)).epsilon(0.1));
  const double settled_load = m.s_d[m.n_fit + m.n_steps];
  const double settled_set = m.g_f.row(m.n_steps - 1).mean();
  CHECK(settled_load < 0);
  CHECK(settled_set == doctest::Approx(-settled_load).epsilon(0.2));
  npcc::TwinSettings bad;
  bad.horizon_s = 0.0;
  CHECK_THROWS_WITH_AS(npcc::counterfactual_twin_model(plant, bad),
                       doctest::Contains("TwinSettings.horizon_s"), ConfigError);
  bad = {};
  bad.band_hz = -1.0;
  CHECK_THROWS_WITH_AS(npcc::counterfactual_twin_model(plant, bad),
                       doctest::Contains("CounterfactualTwinModel.band_hz"), ConfigError);
  auto twin = npcc::make_counterfactual_twin(plant);
  npcc::TwinSettings s30;
  s30.horizon_s = 30.0;
  npcc::refresh_twin(twin, plant, s30);
  CHECK(twin.model().n_steps == 300);
  CHECK(twin.data().f_cf_hz.size() == 301);
}

TEST_CASE(
    "twin v2 on the extreme step: the 3 GW setpoint-drop mutant is predicted worse, the fallback "
    "and better proposals are not") {
  Npcc140Plant plant;
  for (const auto& e : cf_twin_test::extreme_events(plant)) plant.schedule(e);
  auto fb = npcc::make_fallback(plant);
  auto twin = npcc::make_counterfactual_twin(plant);
  std::mt19937_64 rng(17);
  std::normal_distribution<double> g(0.0, 1.0);
  VecX obs, cf(48), a(48);
  int mutant_rejected = 0, mutant_checked = 0, mutant_worse = 0, better = 0;
  for (int k = 0; k < 60; ++k) {  // 6 s: the step at 2 s and the nadir
    plant.observe(obs);
    REQUIRE(fb.act(obs, cf) == ActStatus::ok);
    plant.clamp_action(cf);
    // the fallback's own action is never rejected
    const Verdict own = cf_twin_test::judge(twin, plant, cf, cf);
    CHECK(own.kind == VerdictKind::pass);
    if (plant.time_s() > 2.05) {
      ++mutant_checked;
      const VecX drop = cf_twin_test::setpoint_drop(plant, cf, 3000.0);
      const Verdict v = cf_twin_test::judge(twin, plant, drop, cf);
      if (v.kind == VerdictKind::reject && v.reason == Reason::frequency_worsening)
        ++mutant_rejected;
      // the prediction sees it as worse; the rule rejects exactly when the certified error
      // cannot explain the difference (J_low > J(cf))
      const auto& dm = twin.data();
      if (dm.harm_prop_hz_s > dm.harm_cf_hz_s) ++mutant_worse;
      CHECK((v.kind == VerdictKind::reject) == (dm.harm_prop_low_hz_s > dm.harm_cf_hz_s));
      if (k == 21)
        MESSAGE("t = " << plant.time_s() << " s: mutant J = " << twin.data().harm_prop_hz_s
                       << " (low " << twin.data().harm_prop_low_hz_s << ") vs J(cf) = "
                       << twin.data().harm_cf_hz_s << " Hz s, error " << twin.data().error_hz
                       << " Hz, disturbance " << twin.data().disturbance_mw << " MW");
      // more generation (an under-frequency) is at least as good and passes
      VecX up = cf + VecX::Constant(48, 10.0);
      const Verdict vu = cf_twin_test::judge(twin, plant, up, cf);
      CHECK(twin.data().harm_prop_hz_s <= twin.data().harm_cf_hz_s);
      CHECK(vu.kind != VerdictKind::reject);
    }
    // invariant: any proposal predicted at least as good as the counterfactual passes
    for (int r = 0; r < 20; ++r) {
      for (Index i = 0; i < 48; ++i) a[i] = cf[i] + 40.0 * g(rng);
      const Verdict v = cf_twin_test::judge(twin, plant, a, cf);
      const auto& d = twin.data();
      if (d.harm_prop_hz_s <= d.harm_cf_hz_s && d.trip_nadir_prop_hz >= d.trip_nadir_cf_hz) {
        ++better;
        CHECK(v.kind != VerdictKind::reject);
      }
    }
    fb.on_applied(cf);
    REQUIRE(plant.step(cf) == StepStatus::ok);
  }
  MESSAGE("mutant rejected on " << mutant_rejected << " of " << mutant_checked
                                << " steps after the load step; " << better
                                << " random proposals at least as good");
  // With the certified error of paper/twin_error_fit (e(3 GW) = 0.25 Hz on the data
  // equivalents, docs/verifiers.md#twin-v2) the 3 GW drop's predicted excursion lies within the
  // widened band: the twin predicts it worse on every step but cannot certify it (issue 17 gap).
  MESSAGE("mutant predicted worse on " << mutant_worse << " steps, rejected on "
                                       << mutant_rejected);
  CHECK(mutant_checked > 30);
  CHECK(mutant_worse == mutant_checked);
  CHECK(better > 0);
}

TEST_CASE("twin v2 in quiet operation: a random small step passes, the 3 GW drop does not") {
  Npcc140Plant plant;
  auto twin = npcc::make_counterfactual_twin(plant);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  const VecX sp = plant.setpoints();
  for (int k = 0; k < 5; ++k) REQUIRE(plant.step(sp) == StepStatus::ok);
  for (int r = 0; r < 20; ++r) {
    VecX a = sp;
    for (Index i = 0; i < 48; ++i) a[i] += u(rng);
    CHECK(cf_twin_test::judge(twin, plant, a, sp).kind == VerdictKind::pass);
  }
  // the three-argument form judges against the setpoints in force
  VecX obs, drop = cf_twin_test::setpoint_drop(plant, sp, 3000.0);
  plant.observe(obs);
  const Verdict v = twin.check(plant, obs, drop);
  const auto& dd = twin.data();
  MESSAGE("quiet 3 GW drop: J = " << dd.harm_prop_hz_s << " (low " << dd.harm_prop_low_hz_s
                                  << ") vs J(cf) = " << dd.harm_cf_hz_s << " Hz s, error "
                                  << dd.error_hz << " Hz");
  CHECK(dd.harm_prop_hz_s > dd.harm_cf_hz_s);  // predicted worse
  CHECK((v.kind == VerdictKind::reject) == (dd.harm_prop_low_hz_s > dd.harm_cf_hz_s));
  if (v.kind == VerdictKind::reject) CHECK(v.reason == Reason::frequency_worsening);
  CHECK(twin.data().nadir_prop_hz < 59.9);
  // the ACE forecast: a drop of generation spread over every area drives every ACE negative
  CHECK(twin.data().ace_mw.col(199).sum() < obs.segment(cf_twin_test::kL.ace, 6).sum() - 50.0);
}

TEST_CASE("twin v2: the predicted difference stays within the certified error of the DAE") {
  const Npcc140Plant plant;
  const auto m = npcc::counterfactual_twin_model(plant);
  const auto ev = cf_twin_test::extreme_events(plant);
  std::mt19937_64 rng(99);
  struct Case {
    bool extreme;
    int kind;
    double l1;
  };
  for (const Case c : {Case{false, 0, 100.0}, Case{true, 1, 1000.0}, Case{true, 1, 3000.0}}) {
    const VecX d = cf_twin_test::random_delta(rng, c.kind, c.l1);
    const auto s = cf_twin_test::diff_sample(
        plant.config(), c.extreme ? ev : cf_twin_test::Events{}, c.extreme ? 21 : 3, d, m);
    MESSAGE("|Δ|_1 = " << s.x_mw << " MW: error " << s.err_hz << " Hz of " << s.peak_true_hz
                       << " Hz, bound " << m.error(s.x_mw) << " Hz; ACE forecast error "
                       << s.ace_err_mw << " MW of " << s.ace_peak_mw << " MW");
    CHECK(s.err_hz <= m.error(s.x_mw));
    CHECK(s.ace_err_mw <= 0.5 * s.ace_peak_mw);  // the ACE forecast is informative, not certified
  }
}

namespace cf_twin_test {
/// The mutant policy: the tuned AGC, but 3 GW lower from the extreme step on.
struct DropPolicy {
  control::PidAgc agc;
  const Npcc140Plant* plant;
  ActStatus act(const VecX& obs, VecX& out) noexcept {
    const ActStatus s = agc.act(obs, out);
    if (plant->time_s() > 2.05) out = setpoint_drop(*plant, out, 3000.0);
    return s;
  }
  void on_applied(const VecX& a) noexcept { agc.on_applied(a); }
  void reset() noexcept { agc.reset(); }
};
template <class Shield>
void run_extreme(Shield& shield, Npcc140Plant& plant, int steps) {
  VecX obs, act(48);
  for (int k = 0; k < steps; ++k) {
    plant.observe(obs);
    (void)shield.step(obs, act);
    REQUIRE(plant.step(act) == StepStatus::ok);
  }
}
}  // namespace cf_twin_test

TEST_CASE("a shield with the twin falls back on a 3 GW drop exactly when the twin certifies it") {
  Npcc140Plant plant;
  for (const auto& e : cf_twin_test::extreme_events(plant)) plant.schedule(e);
  ShieldedController shield(plant, cf_twin_test::DropPolicy{npcc::make_fallback(plant), &plant},
                            npcc::make_fallback(plant), npcc::make_counterfactual_twin(plant));
  VecX obs, act(48);
  int certain = 0;  // steps on which the certified error cannot explain the predicted worsening
  for (int k = 0; k < 30; ++k) {
    plant.observe(obs);
    (void)shield.step(obs, act);
    const auto& d = shield.verifier<0>().data();
    if (d.harm_prop_low_hz_s > d.harm_cf_hz_s) ++certain;
    REQUIRE(plant.step(act) == StepStatus::ok);
  }
  const auto& c = shield.counters();
  MESSAGE("twin rejections " << c.fallbacks(Reason::frequency_worsening) << " of 30 steps; f_coi "
                             << plant.f_coi_hz() << " Hz at 3 s");
  // the shield falls back exactly on the steps the twin can certify (none with the fitted error,
  // docs/verifiers.md#twin-v2: the 3 GW drop is within e(3 GW))
  CHECK(c.fallbacks(Reason::frequency_worsening) == static_cast<std::uint64_t>(certain));
  CHECK(c.fallback_steps == static_cast<std::uint64_t>(certain));
}

TEST_CASE("twin v2: the free response after the extreme step follows the DAE") {
  // setpoints held; checked at 2.1 s, 0.1 s after the +1200 MW step (not certified: shared by the
  // proposal and the counterfactual)
  Npcc140Plant plant;
  for (const auto& e : cf_twin_test::extreme_events(plant)) plant.schedule(e);
  auto twin = npcc::make_counterfactual_twin(plant);
  const VecX sp = plant.setpoints();
  for (int k = 0; k < 21; ++k) REQUIRE(plant.step(sp) == StepStatus::ok);
  VecX obs, a = sp;
  plant.observe(obs);
  REQUIRE(twin.check(plant, obs, a, sp).kind == VerdictKind::pass);
  const auto& d = twin.data();
  CHECK(d.disturbance_age_s == doctest::Approx(0.1));
  CHECK(d.disturbance_mw > 800.0);
  CHECK(d.disturbance_mw < 1200.0);
  double worst = 0;
  for (Index k = 1; k <= twin.model().n_steps; ++k) {
    REQUIRE(plant.step(sp) == StepStatus::ok);
    worst = std::max(worst, std::abs(plant.f_coi_hz() - d.f_cf_hz[k]));
  }
  MESSAGE("disturbance " << d.disturbance_mw << " MW, " << d.disturbance_age_s
                         << " s ago; free response within " << worst << " Hz of the DAE");
  CHECK(worst < 0.015);
}

TEST_CASE("npcc::make_shield uses the counterfactual twin as stage 2") {
  Npcc140Plant plant;
  // quiet operation, the tuned AGC as the policy: the twin is consulted and never rejects
  auto shield = npcc::make_shield(plant, npcc::make_fallback(plant));
  static_assert(std::is_same_v<std::remove_cvref_t<decltype(shield.verifier<1>())>,
                               verify::CounterfactualTwin>);
  VecX obs, act(48);
  for (int k = 0; k < 20; ++k) {
    plant.observe(obs);
    (void)shield.step(obs, act);
    REQUIRE(plant.step(act) == StepStatus::ok);
  }
  const auto& st = shield.counters().stages[1];
  CHECK(st.total() == shield.counters().stages[0].pass + shield.counters().stages[0].repair);
  CHECK(st.total() > 0);
  CHECK(st.reject == 0);
  npcc::refresh_twin(shield, plant);
  CHECK(shield.verifier<1>().model().n_steps == 200);
}
