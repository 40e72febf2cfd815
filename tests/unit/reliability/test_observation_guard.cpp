// SPDX-License-Identifier: MIT
// Tests of ObservationGuard, GuardVerifier and HoldingFallback: detection and the safe behaviour.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>

#include "gridshield/concepts/policy.hpp"
#include "gridshield/concepts/verifier.hpp"
#include "gridshield/telemetry/faulty_plant.hpp"
#include "gridshield/telemetry/holding_fallback.hpp"
#include "gridshield/telemetry/observation_guard.hpp"
#include "toy_plants.hpp"

using namespace gridshield;
using namespace gridshield::telemetry;
using gridshield::test::ToyAreaPlant;
using gridshield::test::ToyIntegralFallback;

static_assert(VerifierFor<GuardVerifier<ToyAreaPlant>, ToyAreaPlant>);
static_assert(FallbackFor<HoldingFallback<ToyAreaPlant, ToyIntegralFallback>, ToyAreaPlant>);
static_assert(FallbackFor<HoldingFallback<ToyAreaPlant, ToyIntegralFallback&>, ToyAreaPlant>);

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
VecX vec3(double a, double b, double c) {
  VecX v(3);
  v << a, b, c;
  return v;
}
}  // namespace

TEST_CASE("telemetry::ObservationGuard flags non-finite entries at once, naming the channel") {
  ObservationGuard g(3, {});
  CHECK(g.update(vec3(1, 2, 3)).ok());
  auto st = g.update(vec3(1, kNaN, 3));
  CHECK(st.reason == Reason::non_finite);
  CHECK(st.element == 1);
  CHECK(st.fault_steps == 1);
  st = g.update(
      vec3(std::numeric_limits<double>::infinity(), 2, -std::numeric_limits<double>::infinity()));
  CHECK(st.reason == Reason::non_finite);
  CHECK(st.element == 0);
  CHECK(st.fault_steps == 2);
  st = g.update(vec3(1.5, 2, 3));
  CHECK(st.ok());
  CHECK(st.fault_steps == 0);
}

TEST_CASE("telemetry::ObservationGuard declares a frozen feed stale after exactly N updates") {
  GuardConfig cfg;
  cfg.frozen_steps = 4;
  ObservationGuard g(3, cfg);
  const VecX v = vec3(1, 2, 3);
  CHECK(g.update(v).ok());  // first sight: nothing to compare with
  for (int i = 1; i < 4; ++i) {
    const auto st = g.update(v);
    CHECK(st.ok());
    CHECK(st.stale_headroom == 4 - i);
  }
  auto st = g.update(v);  // 4th repeat
  CHECK(st.reason == Reason::stale_input);
  CHECK(st.fault_steps == 1);
  CHECK(g.update(v).fault_steps == 2);
  CHECK(g.update(vec3(1, 2, 3.001)).ok());  // one channel moved: the feed is alive again

  SUBCASE("a NaN in the middle neither resets nor extends the frozen count") {
    ObservationGuard h(3, cfg);
    for (int i = 0; i < 3; ++i) CHECK(h.update(v).ok());
    CHECK(h.update(vec3(kNaN, 2, 3)).reason == Reason::non_finite);
    CHECK(h.update(v).ok());  // channels 1 and 2 were frozen 3 times; channel 0 restarts
    g.reset();
  }
  SUBCASE("reset() forgets the history") {
    for (int i = 0; i < 10; ++i) (void)g.update(v);
    g.reset();
    CHECK(g.update(v).ok());
  }
}

TEST_CASE("telemetry::ObservationGuard rules: any_channel, watched range and tolerance") {
  GuardConfig cfg;
  cfg.frozen_steps = 3;
  cfg.rule = StaleRule::any_channel;
  ObservationGuard any(3, cfg);
  for (int k = 0; k < 3; ++k) CHECK(any.update(vec3(k, 7.0, -k)).ok());
  const auto st = any.update(vec3(3, 7.0, -3));
  CHECK(st.reason == Reason::stale_input);
  CHECK(st.element == 1);  // the one hung channel

  GuardConfig all = cfg;
  all.rule = StaleRule::all_channels;
  ObservationGuard whole(3, all);
  for (int k = 0; k < 10; ++k) CHECK(whole.update(vec3(k, 7.0, -k)).ok());

  GuardConfig watched = cfg;
  watched.stale_channels = {0, 1};  // channel 1 is not watched
  ObservationGuard w(3, watched);
  for (int k = 0; k < 10; ++k) CHECK(w.update(vec3(k, 7.0, 7.0)).ok());

  GuardConfig tol = all;
  tol.tolerance = 1e-3;
  ObservationGuard t(3, tol);
  for (int k = 0; k < 3; ++k) CHECK(t.update(vec3(1e-4 * k, 0, 0)).ok());
  CHECK(t.update(vec3(3e-4, 0, 0)).reason == Reason::stale_input);

  CHECK_THROWS_AS(ObservationGuard(3, GuardConfig{0}), ConfigError);
  GuardConfig bad_tol;
  bad_tol.tolerance = kNaN;
  CHECK_THROWS_AS(ObservationGuard(3, bad_tol), ConfigError);
  GuardConfig bad_range;
  bad_range.stale_channels = {2, 5};
  CHECK_THROWS_AS(ObservationGuard(3, bad_range), ConfigError);
}

TEST_CASE("telemetry::GuardVerifier rejects proposals made from stale or non-finite input") {
  GuardConfig cfg;
  cfg.frozen_steps = 2;
  GuardVerifier<ToyAreaPlant> v(3, cfg);
  ToyAreaPlant plant;
  VecX a = VecX::Constant(2, 50.0);
  const VecX a0 = a;
  auto d = v.check(plant, vec3(0.1, 100, -10), a);
  CHECK(d.kind == VerdictKind::pass);
  CHECK(d.margin == 2.0);
  d = v.check(plant, vec3(0.1, kNaN, -10), a);
  CHECK(d.kind == VerdictKind::reject);
  CHECK(d.reason == Reason::non_finite);
  CHECK(d.element == 1);
  CHECK(d.margin == -1.0);
  CHECK(a == a0);  // a rejecting verifier leaves the action as it found it
  (void)v.check(plant, vec3(0.1, 100, -10), a);
  d = v.check(plant, vec3(0.1, 100, -10), a);
  CHECK(d.reason == Reason::stale_input);
  CHECK(d.kind == VerdictKind::reject);
}

namespace {
// The shield's order of calls, written out (ShieldedController does the same): the guard
// verifier screens a (deliberately bad) proposal, the fallback acts every step, the action
// is clipped by the plant and applied, and the fallback is told what was applied.
template <class FP, class Fb>
VecX shield_step(FP& plant, GuardVerifier<FP>& guard, Fb& fb, const VecX& proposal,
                 bool& fallback_acted) {
  VecX obs(plant.observation_dim());
  plant.observe(obs);
  VecX a = proposal;
  const Verdict d = guard.check(plant, obs, a);
  VecX fa(plant.action_dim());
  const ActStatus fs = fb.act(obs, fa);
  fallback_acted = !d.accepted() || !a.allFinite();
  CHECK(fs == ActStatus::ok);  // the wrapped fallback never sees the NaN it would refuse
  VecX exec = fallback_acted ? fa : a;
  plant.clamp_action(exec);
  (void)plant.step(exec);
  fb.on_applied(exec);
  return exec;
}
}  // namespace

TEST_CASE("telemetry::HoldingFallback holds the dispatch for M faulty steps, then falls back") {
  using FP = FaultyPlant<ToyAreaPlant, NanBurst>;
  FP plant(ToyAreaPlant{}, NanBurst(20, 30, 0, {2, 1}));  // ACE reads NaN on steps 20..49
  HoldingConfig cfg;
  cfg.hold_steps = 10;
  cfg.guard.frozen_steps = 1000;  // this test is about NaN
  GuardVerifier<FP> guard(3, cfg.guard);
  HoldingFallback<FP, ToyIntegralFallback> fb(ToyIntegralFallback{}, 3, 2, cfg);
  const VecX nan_policy = VecX::Constant(2, kNaN);  // worst case: the learned policy is broken
  VecX last = VecX::Constant(2, 50.0);
  for (int k = 0; k < 70; ++k) {
    CAPTURE(k);
    bool fb_acted = false;
    const std::int64_t calls_before = fb.inner().calls;
    const VecX exec = shield_step(plant, guard, fb, nan_policy, fb_acted);
    CHECK(fb_acted);
    CHECK(exec.allFinite());
    CHECK((exec - last).cwiseAbs().maxCoeff() <= ToyAreaPlant::kRampMw + 1e-12);
    CHECK(exec.minCoeff() >= 0.0);
    CHECK(exec.maxCoeff() <= ToyAreaPlant::kPmaxMw);
    const bool burst = k >= 20 && k < 50;
    if (!burst) {
      CHECK(fb.mode() == HoldMode::normal);
    } else if (k < 30) {  // fault steps 1..10
      CHECK(fb.mode() == HoldMode::holding);
      CHECK(exec == last);                      // dispatch frozen
      CHECK(fb.inner().calls == calls_before);  // integrator untouched
    } else {
      CHECK(fb.mode() == HoldMode::sanitised);
      CHECK(fb.inner().calls == calls_before + 1);  // PID on the last finite ACE
    }
    last = exec;
  }
  CHECK(std::isfinite(fb.inner().integral_));

  SUBCASE("keep_holding freezes the dispatch for as long as the fault lasts") {
    HoldingConfig keep = cfg;
    keep.after_hold = AfterHold::keep_holding;
    FP p2(ToyAreaPlant{}, NanBurst(5, 40, 0, {2, 1}));
    GuardVerifier<FP> g2(3, keep.guard);
    HoldingFallback<FP, ToyIntegralFallback> f2(ToyIntegralFallback{}, 3, 2, keep);
    VecX held;
    for (int k = 0; k < 45; ++k) {
      bool acted = false;
      const VecX e = shield_step(p2, g2, f2, nan_policy, acted);
      if (k == 4) held = e;
      if (k >= 5) {
        CHECK(f2.mode() == HoldMode::holding);
        CHECK(e == held);
      }
    }
  }
  SUBCASE("a fault on the very first step has nothing to hold: the fallback acts sanitised") {
    FP p3(ToyAreaPlant{}, NanBurst(0, 3, 0, {2, 1}));
    GuardVerifier<FP> g3(3, cfg.guard);
    HoldingFallback<FP, ToyIntegralFallback> f3(ToyIntegralFallback{}, 3, 2, cfg);
    bool acted = false;
    const VecX e = shield_step(p3, g3, f3, nan_policy, acted);
    CHECK(f3.mode() == HoldMode::sanitised);
    CHECK(e.allFinite());
    (void)shield_step(p3, g3, f3, nan_policy, acted);
    CHECK(f3.mode() == HoldMode::holding);
  }
}

TEST_CASE("telemetry::HoldingFallback on a hung feed: stale detected after N, held, recovers") {
  using FP = FaultyPlant<ToyAreaPlant, GaussianNoise, Stale>;
  // Noise makes the live feed move every step, as real telemetry does.
  FP plant(ToyAreaPlant{}, GaussianNoise(1e-4, 11), Stale(10, 15));
  HoldingConfig cfg;
  cfg.guard.frozen_steps = 3;
  cfg.hold_steps = 100;
  GuardVerifier<FP> guard(3, cfg.guard);
  HoldingFallback<FP, ToyIntegralFallback> fb(ToyIntegralFallback{}, 3, 2, cfg);
  const VecX good_policy = VecX::Constant(2, 55.0);
  for (int k = 0; k < 40; ++k) {
    CAPTURE(k);
    bool fb_acted = false;
    (void)shield_step(plant, guard, fb, good_policy, fb_acted);
    // Frozen from step 10 (first frozen value at 10, repeats from 11): stale at 13..24.
    const bool stale = k >= 13 && k < 25;
    CHECK(fb_acted == stale);
    CHECK((fb.mode() == HoldMode::holding) == stale);
    if (stale) CHECK(fb.last_status().reason == Reason::stale_input);
  }
}
