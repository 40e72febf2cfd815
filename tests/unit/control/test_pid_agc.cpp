// SPDX-License-Identifier: MIT
// Tests of control::PidAgc on a two-area swing model written here, and of its limits.
#include <doctest/doctest.h>

#include <cmath>

#include "gridshield/concepts/policy.hpp"
#include "gridshield/control/pid_agc.hpp"
#include "unit/control/two_area_plant.hpp"

using control_test::TwoAreaPlant;
using gridshield::ActStatus;
using gridshield::ConfigError;
using gridshield::Index;
using gridshield::VecX;
using gridshield::control::PidAgc;
using gridshield::control::PidAgcModel;

namespace {

PidAgcModel toy_model() {
  PidAgcModel m;
  m.unit_area = {0, 0, 1, 1};
  m.rating_mva = VecX(4);
  m.rating_mva << 600, 300, 500, 500;
  m.p_min_mw = VecX::Constant(4, 0.0);
  m.p_max_mw = VecX::Constant(4, 1000.0);
  m.n_areas = 2;
  m.ace_offset = 1;
  m.p_gen_offset = 3;
  return m;
}
}  // namespace

static_assert(gridshield::FallbackFor<PidAgc, TwoAreaPlant>);

TEST_CASE("control::PidAgc removes the ACE of a load step and splits by rating") {
  TwoAreaPlant plant;
  PidAgc pid(toy_model());
  VecX obs, act(4);
  plant.observe(obs);
  plant.load[0] = 90.0;  // +90 MW of load in area 0
  double worst_f = 60.0;
  for (int k = 0; k < 6000; ++k) {  // 600 s: ki = 0.1 against a stiff droop is slow
    plant.observe(obs);
    worst_f = std::min(worst_f, obs[0]);
    REQUIRE(pid.act(obs, act) == ActStatus::ok);
    pid.on_applied(act);
    (void)plant.step(act);
  }
  plant.observe(obs);
  INFO("ACE = " << obs[1] << ", " << obs[2] << "; f = " << obs[0] << "; nadir " << worst_f);
  CHECK(worst_f < 59.99);  // the step really disturbed the frequency
  CHECK(std::abs(obs[1]) < 0.05);
  CHECK(std::abs(obs[2]) < 0.05);
  CHECK(std::abs(obs[0] - 60.0) < 1e-4);
  // Area 0 picks up the 90 MW, 2:1 by rating (600 : 300); area 1 returns to its schedule.
  CHECK(act[0] - 400.0 == doctest::Approx(60.0).epsilon(1e-3));
  CHECK(act[1] - 200.0 == doctest::Approx(30.0).epsilon(1e-3));
  CHECK(std::abs(act[2] - 300.0) < 0.05);
  CHECK(std::abs(act[3] - 300.0) < 0.05);
  CHECK(pid.model().participation[0] == doctest::Approx(2.0 / 3.0));
  CHECK(pid.model().participation[2] == doctest::Approx(0.5));
}

TEST_CASE("control::PidAgc output is the documented PID law, deterministic") {
  PidAgc a(toy_model()), b(toy_model());
  VecX obs(7), out_a(4), out_b(4);
  obs << 60.0, 10.0, -4.0, 400, 200, 300, 300;
  REQUIRE(a.act(obs, out_a) == ActStatus::ok);
  // first step: I = ACE dt, no derivative kick
  const double d0 = -(0.5 * 10.0 + 0.1 * 10.0 * 0.1);
  CHECK(out_a[0] == doctest::Approx(400.0 + d0 * 2.0 / 3.0));
  CHECK(out_a[1] == doctest::Approx(200.0 + d0 / 3.0));
  obs[1] = 12.0;
  REQUIRE(a.act(obs, out_a) == ActStatus::ok);
  const double d1 = -(0.5 * 12.0 + 0.1 * (1.0 + 1.2) + 0.05 * (12.0 - 10.0) / 0.1);
  CHECK(out_a[0] == doctest::Approx(400.0 + d1 * 2.0 / 3.0));
  const double d1b = -(0.5 * -4.0 + 0.1 * (-0.8));
  CHECK(out_a[2] == doctest::Approx(300.0 + d1b * 0.5));
  // same inputs, same outputs
  obs[1] = 10.0;
  (void)b.act(obs, out_b);
  obs[1] = 12.0;
  (void)b.act(obs, out_b);
  CHECK(out_a == out_b);
  // reset restarts cleanly
  a.reset();
  obs[1] = 10.0;
  (void)a.act(obs, out_a);
  CHECK(out_a[0] == doctest::Approx(400.0 + d0 * 2.0 / 3.0));
}

TEST_CASE("control::PidAgc respects capacity and ramp limits") {
  PidAgcModel m = toy_model();
  m.p_max_mw[1] = 210.0;  // unit 1 has 10 MW of headroom
  PidAgc pid(m);
  VecX obs(7), out(4);
  obs << 60.0, -2000.0, 3000.0, 400, 200, 300, 300;  // huge ACE: demand ±kp·ACE ≫ ramp
  REQUIRE(pid.act(obs, out) == ActStatus::ok);
  CHECK(out[0] == doctest::Approx(700.0));  // +300 ramp cap
  CHECK(out[1] == doctest::Approx(210.0));  // capacity cap
  CHECK(out[2] == doctest::Approx(0.0));    // −300 ramp cap
  CHECK(out[3] == doctest::Approx(0.0));
  for (int k = 0; k < 20; ++k) {
    VecX prev = out;
    REQUIRE(pid.act(obs, out) == ActStatus::ok);
    for (int i = 0; i < 4; ++i) {
      CHECK(std::abs(out[i] - prev[i]) <= 300.0 + 1e-9);
      CHECK(out[i] >= m.p_min_mw[i] - 1e-9);
      CHECK(out[i] <= m.p_max_mw[i] + 1e-9);
    }
  }
  CHECK(out[0] == doctest::Approx(1000.0));
  // the integrator is bounded (anti-windup): area 0 span is 1000 + 210 MW
  CHECK(std::abs(pid.data().integral_mw_s[0]) <= (1000.0 + 210.0) / 0.1 + 1e-9);
  // NaN observation: invalid, previous output kept
  obs[2] = std::nan("");
  VecX keep = out;
  CHECK(pid.act(obs, out) == ActStatus::invalid_observation);
  CHECK(out == keep);
}

TEST_CASE("control::make_pid_agc_model rejects bad configuration") {
  PidAgcModel m = toy_model();
  m.unit_area[3] = 5;
  CHECK_THROWS_WITH_AS(PidAgc{m}, doctest::Contains("unit_area[3] = 5 is out of range"),
                       ConfigError);
  m = toy_model();
  m.unit_area = {0, 0, 0, 0};
  CHECK_THROWS_WITH_AS(PidAgc{m}, doctest::Contains("area 1 has no units"), ConfigError);
  m = toy_model();
  m.rating_mva.resize(3);
  CHECK_THROWS_WITH_AS(PidAgc{m}, doctest::Contains("must have 4 entries"), ConfigError);
  m = toy_model();
  m.p_min_mw[0] = std::nan("");
  CHECK_THROWS_WITH_AS(PidAgc{m}, doctest::Contains("non-finite"), ConfigError);
  m = toy_model();
  m.kp = -1;
  CHECK_THROWS_AS(PidAgc{m}, ConfigError);
}

namespace {
PidAgcModel incremental_model() {
  PidAgcModel m = toy_model();
  m.law = gridshield::control::AgcLaw::incremental;
  m.kp = 0.2;
  m.ki = 0.3;
  m.kd = 0.0;
  m.filter_s = 2.0;
  return m;
}
}  // namespace

TEST_CASE("control::PidAgc incremental law: the documented velocity form of a filtered PI") {
  PidAgc agc(incremental_model());
  const double alpha = 1.0 - std::exp(-0.1 / 2.0);
  CHECK(agc.model().filter_gain == doctest::Approx(alpha));
  VecX obs(7), out(4);
  obs << 60.0, 10.0, 0.0, 400, 200, 300, 300;
  REQUIRE(agc.act(obs, out) == ActStatus::ok);
  // first act: the filter starts at the ACE, no proportional kick (bumpless): δ = −ki T e
  const double d0 = -(0.3 * 0.1 * 10.0);
  CHECK(out[0] == doctest::Approx(400.0 + d0 * 2.0 / 3.0));
  CHECK(out[1] == doctest::Approx(200.0 + d0 / 3.0));
  CHECK(out[2] == doctest::Approx(300.0));
  agc.on_applied(out);
  const VecX prev = out;
  obs[1] = 20.0;  // the filtered ACE moves by α (20 − 10)
  REQUIRE(agc.act(obs, out) == ActStatus::ok);
  const double e1 = 10.0 + alpha * 10.0;
  const double d1 = -(0.2 * (e1 - 10.0) + 0.3 * 0.1 * e1);
  CHECK(out[0] - prev[0] == doctest::Approx(d1 * 2.0 / 3.0));
  CHECK(out[1] - prev[1] == doctest::Approx(d1 / 3.0));
}

TEST_CASE("control::PidAgc incremental law continues from the applied setpoints (bumpless)") {
  PidAgc agc(incremental_model());
  VecX obs(7), out(4);
  obs << 60.0, 5.0, -5.0, 400, 200, 300, 300;
  REQUIRE(agc.act(obs, out) == ActStatus::ok);
  VecX policy(4);
  policy << 450, 180, 320, 290;  // what another controller made the plant hold
  agc.on_applied(policy);
  REQUIRE(agc.act(obs, out) == ActStatus::ok);
  // a small increment from the policy's action, not a jump back to the AGC's own dispatch
  CHECK((out - policy).cwiseAbs().maxCoeff() < 1.0);
}

TEST_CASE("control::PidAgc incremental law: a unit at its limit passes its share on, no windup") {
  PidAgcModel m = incremental_model();
  m.filter_s = 0.0;
  m.p_max_mw[0] = 400.0;  // unit 0 (2/3 of area 0) has no headroom up
  PidAgc agc(m);
  VecX obs(7), out(4);
  obs << 60.0, -30.0, 0.0, 400, 200, 300, 300;  // area 0 short of 30 MW
  REQUIRE(agc.act(obs, out) == ActStatus::ok);
  CHECK(out[0] == doctest::Approx(400.0));
  CHECK(out[1] == doctest::Approx(200.0 + 0.3 * 0.1 * 30.0));  // the whole δ goes to unit 1
  // the area at its limit in both units: the demand is dropped, nothing accumulates, so the
  // first step with the opposite sign moves the output down at once
  PidAgcModel m2 = incremental_model();
  m2.filter_s = 0.0;
  m2.p_max_mw[0] = 400.0;
  m2.p_max_mw[1] = 200.0;
  PidAgc sat(m2);
  for (int k = 0; k < 50; ++k) REQUIRE(sat.act(obs, out) == ActStatus::ok);
  CHECK(out[0] == doctest::Approx(400.0));
  CHECK(out[1] == doctest::Approx(200.0));
  obs[1] = 30.0;
  REQUIRE(sat.act(obs, out) == ActStatus::ok);
  CHECK(out[0] < 400.0);
  CHECK(out[1] < 200.0);
}

TEST_CASE("control::PidAgc deadband, AGC cycle and re-biased ACE") {
  PidAgcModel m = incremental_model();
  m.filter_s = 0.0;
  m.deadband_mw = 8.0;
  m.cycle_steps = 3;
  // regulate with B = −30 instead of the observation's −10: e = ACE + 10 (−10 + 30) (f − 60)
  m.rebias_mw_per_hz = VecX::Constant(2, 200.0);
  m.f_offset = 0;
  PidAgc agc(m);
  VecX obs(7), out(4);
  obs << 60.0, 5.0, -5.0, 400, 200, 300, 300;  // |ACE| inside the deadband
  for (int k = 0; k < 6; ++k) {
    REQUIRE(agc.act(obs, out) == ActStatus::ok);
    CHECK(out == obs.tail(4));
  }
  agc.reset();
  obs << 59.9, 5.0, 5.0, 400, 200, 300, 300;  // e = 5 − 20 = −15: 7 MW outside the deadband
  REQUIRE(agc.act(obs, out) == ActStatus::ok);
  const double d = -(0.3 * 0.3 * -7.0);  // T = 3 × 0.1 s
  CHECK(out[0] == doctest::Approx(400.0 + d * 2.0 / 3.0));
  const VecX held = out;
  agc.on_applied(out);
  REQUIRE(agc.act(obs, out) == ActStatus::ok);  // steps 2 and 3 of the cycle: held
  CHECK(out == held);
  REQUIRE(agc.act(obs, out) == ActStatus::ok);
  CHECK(out == held);
  REQUIRE(agc.act(obs, out) == ActStatus::ok);  // next cycle acts again
  CHECK(out[0] > held[0]);
  // a non-finite f_coi is an invalid observation when re-biasing
  obs[0] = std::nan("");
  CHECK(agc.act(obs, out) == ActStatus::invalid_observation);
}

TEST_CASE("control::PidAgc incremental law removes a load step's ACE on the two-area plant") {
  TwoAreaPlant plant;
  PidAgc agc(incremental_model());
  VecX obs, act(4);
  plant.load[1] = -60.0;
  for (int k = 0; k < 3000; ++k) {
    plant.observe(obs);
    REQUIRE(agc.act(obs, act) == ActStatus::ok);
    agc.on_applied(act);
    (void)plant.step(act);
  }
  plant.observe(obs);
  CHECK(std::abs(obs[1]) < 0.05);
  CHECK(std::abs(obs[2]) < 0.05);
  CHECK(act[2] + act[3] - 600.0 == doctest::Approx(-60.0).epsilon(1e-3));
}

TEST_CASE("control::AgcConfig presets and make_pid_agc_model checks of the new fields") {
  const auto p = gridshield::control::AgcConfig::paper();
  CHECK(p.kp == 0.5);
  CHECK(p.ki == 0.1);
  CHECK(p.kd == 0.05);
  CHECK(p.filter_s == 0.0);
  CHECK(p.law == gridshield::control::AgcLaw::position);
  CHECK_FALSE(p.certify);
  const gridshield::control::AgcConfig d;
  CHECK(d.law == gridshield::control::AgcLaw::incremental);
  CHECK(d.kd == 0.0);
  CHECK(d.filter_s > 0.0);
  CHECK(d.certify);
  PidAgcModel m = toy_model();
  m.cycle_steps = 0;
  CHECK_THROWS_WITH_AS(PidAgc{m}, doctest::Contains("cycle_steps must be >= 1"), ConfigError);
  m = toy_model();
  m.rebias_mw_per_hz = VecX::Constant(3, 1.0);
  CHECK_THROWS_WITH_AS(PidAgc{m}, doctest::Contains("rebias_mw_per_hz must be empty or have"),
                       ConfigError);
  m.rebias_mw_per_hz = VecX::Constant(2, 1.0);
  CHECK_THROWS_WITH_AS(PidAgc{m}, doctest::Contains("f_offset must be set"), ConfigError);
  m = toy_model();
  m.filter_s = -1.0;
  CHECK_THROWS_WITH_AS(PidAgc{m}, doctest::Contains("filter_s must be finite"), ConfigError);
}
