// SPDX-License-Identifier: MIT
// Tests of verify::Cvu: repairs, line and voltage screening, refresh, bad input.
#include <doctest/doctest.h>

#include <cmath>

#include "gridshield/concepts/verifier.hpp"
#include "gridshield/verify/cvu.hpp"

using gridshield::ConfigError;
using gridshield::MatX;
using gridshield::Reason;
using gridshield::VecX;
using gridshield::VerdictKind;
using namespace gridshield::verify;

namespace {
struct MockPlant {
  using Observation = VecX;
  using Action = VecX;
  VecX sp = VecX::Constant(3, 500.0);
  const VecX& setpoints() const noexcept { return sp; }
  void observe(Observation&) const noexcept {}
  gridshield::StepStatus step(const Action&) noexcept { return gridshield::StepStatus::ok; }
  gridshield::Index action_dim() const noexcept { return 3; }
  gridshield::Index observation_dim() const noexcept { return 9; }
  void clamp_action(Action&) const noexcept {}
};
// 3 units, 2 branches, 2 buses. Observation: [V0, V1, P_br0, P_br1, P_gen0..2, pad, pad].
CvuModel toy() {
  CvuModel m;
  m.ha = MatX(2, 3);
  m.ha << 0.5, -0.2, 0.1, 0.1, 0.3, -0.4;
  m.rating_mw = VecX(2);
  m.rating_mw << 400.0, 300.0;
  m.margin_mw = 10.0;
  m.p_min_mw = VecX::Constant(3, 100.0);
  m.p_max_mw = VecX::Constant(3, 900.0);
  m.dv_dp = MatX(2, 3);
  m.dv_dp << 1e-4, 0, 0, 0, -1e-4, 0;
  m.v_offset = 0;
  m.p_branch_offset = 2;
  m.p_gen_offset = 4;
  return m;
}
VecX toy_obs() {
  VecX o(9);
  o << 1.0, 1.0, 200.0, -100.0, 500, 500, 500, 0, 0;
  return o;
}
}  // namespace

static_assert(gridshield::VerifierFor<Cvu, MockPlant>);

TEST_CASE("verify::Cvu passes a safe proposal and reports the binding branch") {
  Cvu cvu(toy());
  MockPlant plant;
  VecX obs = toy_obs(), a = plant.sp;
  a[0] += 100.0;  // flows: 200 + 50 = 250 (headroom 140), −100 + 10 = −90 (headroom 200)
  const auto v = cvu.check(plant, obs, a);
  CHECK(v.kind == VerdictKind::pass);
  CHECK(v.element == 0);
  CHECK(v.margin == doctest::Approx(400.0 - 10.0 - 250.0));
  CHECK(cvu.data().flow_mw[1] == doctest::Approx(-90.0));
  CHECK(cvu.data().v_pu[0] == doctest::Approx(1.01));
}

TEST_CASE("verify::Cvu repairs ramp and capacity, then screens the repaired action") {
  Cvu cvu(toy());
  MockPlant plant;
  VecX obs = toy_obs(), a = plant.sp;
  a[1] += 350.0;  // 850 is within capacity (900); the ramp clips it to 500 + 300
  auto v = cvu.check(plant, obs, a);
  CHECK(v.kind == VerdictKind::repair);
  CHECK(v.reason == Reason::ramp_limit);
  CHECK(v.element == 1);
  CHECK(v.margin == doctest::Approx(50.0));
  CHECK(a[1] == doctest::Approx(800.0));
  // the repaired action passes unchanged on a second look
  CHECK(cvu.check(plant, obs, a).kind == VerdictKind::pass);
  a = plant.sp;
  a[2] = 50.0;  // below Pmin 100: capacity clip (−400 within ramp? 500 → 100 is −400: ramp too)
  v = cvu.check(plant, obs, a);
  CHECK(v.kind == VerdictKind::repair);
  CHECK(v.reason == Reason::capacity_limit);
  CHECK(a[2] == doctest::Approx(200.0));  // capacity to 100, then ramp to 500 − 300
}

TEST_CASE("verify::Cvu rejects a line overload with the binding branch and its margin") {
  Cvu cvu(toy());
  MockPlant plant;
  VecX obs = toy_obs(), a = plant.sp;
  a[1] += 200.0;
  a[2] -= 250.0;  // branch 1: −100 + 60 + 100 = 60; branch 0: 200 − 40 − 25 = 135
  CHECK(cvu.check(plant, obs, a).kind == VerdictKind::pass);
  a = plant.sp;
  a[0] += 300.0;  // branch 0: 200 + 150 = 350 > 390? no: headroom 40
  a[2] += 300.0;  // branch 0: +30 → 380, headroom 10; branch 1: −100 + 30 − 120 = −190
  CHECK(cvu.check(plant, obs, a).kind == VerdictKind::pass);
  obs[2] = 250.0;  // measured flow higher: 430 > 390
  auto v = cvu.check(plant, obs, a);
  CHECK(v.kind == VerdictKind::reject);
  CHECK(v.reason == Reason::line_overload);
  CHECK(v.element == 0);
  CHECK(v.margin == doctest::Approx(390.0 - 430.0));
  // a branch already overloaded in the measurement may not get worse, but may stay
  obs[2] = 395.0;
  a = plant.sp;
  CHECK(cvu.check(plant, obs, a).kind == VerdictKind::pass);
  a[0] += 10.0;  // +5 MW on branch 0
  v = cvu.check(plant, obs, a);
  CHECK(v.reason == Reason::line_overload);
  CHECK(v.margin == doctest::Approx(-5.0));
  CvuModel strict = toy();
  strict.tolerate_existing_violations = false;
  Cvu cvu_strict(strict);
  a = plant.sp;
  CHECK(cvu_strict.check(plant, obs, a).reason == Reason::line_overload);
}

TEST_CASE("verify::Cvu rejects predicted voltages outside 0.95-1.05 p.u.") {
  Cvu cvu(toy());
  MockPlant plant;
  VecX obs = toy_obs(), a = plant.sp;
  obs[1] = 0.97;
  a[1] += 250.0;  // bus 1: 0.97 − 0.025 = 0.945 < 0.95
  obs[3] = 0.0;
  auto v = cvu.check(plant, obs, a);
  CHECK(v.reason == Reason::voltage_low);
  CHECK(v.element == 1);
  CHECK(v.margin == doctest::Approx(0.945 - 0.95));
  a = plant.sp;
  obs[1] = 1.0;
  obs[0] = 1.03;
  a[0] += 300.0;  // bus 0: 1.03 + 0.03 = 1.06 > 1.05; branch 0: 350 OK
  v = cvu.check(plant, obs, a);
  CHECK(v.reason == Reason::voltage_high);
  CHECK(v.element == 0);
  CHECK(v.margin == doctest::Approx(1.05 - 1.06));
  // measured 1.07: no change passes, a further rise is rejected
  obs[0] = 1.07;
  a = plant.sp;
  CHECK(cvu.check(plant, obs, a).accepted());
  a[0] += 100.0;
  CHECK(cvu.check(plant, obs, a).reason == Reason::voltage_high);
}

TEST_CASE("verify::Cvu refresh, bad input and configuration errors") {
  Cvu cvu(toy());
  MockPlant plant;
  VecX obs = toy_obs(), a = plant.sp;
  a[0] += 100.0;
  MatX ha2 = toy().ha * 2.0;
  cvu.refresh_sensitivities(ha2, toy().dv_dp, toy().rating_mw);
  CHECK(cvu.check(plant, obs, a).margin == doctest::Approx(390.0 - 300.0));
  CHECK_THROWS_AS(cvu.refresh_sensitivities(MatX::Zero(3, 3), toy().dv_dp, toy().rating_mw),
                  ConfigError);
  a[1] = std::nan("");
  CHECK(cvu.check(plant, obs, a).reason == Reason::non_finite);
  VecX shortv(2);
  shortv.setZero();
  CHECK(cvu.check(plant, obs, shortv).reason == Reason::wrong_size);
  CvuModel bad = toy();
  bad.rating_mw.resize(3);
  CHECK_THROWS_WITH_AS(Cvu{bad}, doctest::Contains("CvuModel.rating_mw has 3 entries"),
                       ConfigError);
  bad = toy();
  bad.ha(0, 0) = INFINITY;
  CHECK_THROWS_WITH_AS(Cvu{bad}, doctest::Contains("non-finite"), ConfigError);
}
