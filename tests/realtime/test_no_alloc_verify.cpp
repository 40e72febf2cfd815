// SPDX-License-Identifier: MIT
// The CVU, the swing twin, the PID/AGC fallback and the LQR controller allocate nothing per call.
#include <doctest/doctest.h>

#include <random>

#include "gridshield/control/lqr.hpp"
#include "gridshield/control/pid_agc.hpp"
#include "gridshield/core/no_alloc.hpp"
#include "gridshield/verify/cvu.hpp"
#include "gridshield/verify/swing_twin.hpp"

GRIDSHIELD_DEFINE_COUNTING_NEW

using namespace gridshield;

namespace {
constexpr Index kU = 48, kL = 233, kB = 140, kA = 6, kObs = 708;
constexpr Index kPg = 2 * kB + 1 + kL, kAce = kPg + kU + kB;
struct MockPlant {
  using Observation = VecX;
  using Action = VecX;
  VecX sp = VecX::Constant(kU, 500.0);
  VecX speed = VecX::Constant(kU, 1.0);
  const VecX& setpoints() const noexcept { return sp; }
  const VecX& unit_speed_pu() const noexcept { return speed; }
  void observe(Observation&) const noexcept {}
  StepStatus step(const Action&) noexcept { return StepStatus::ok; }
  Index action_dim() const noexcept { return kU; }
  Index observation_dim() const noexcept { return kObs; }
  void clamp_action(Action&) const noexcept {}
};
}  // namespace

TEST_CASE("verify::Cvu, verify::SwingTwin, control::PidAgc and LqrController do not allocate") {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  verify::CvuModel cm;
  cm.ha = MatX::NullaryExpr(kL, kU, [&] { return 0.2 * u(rng); });
  cm.rating_mw = VecX::Constant(kL, 1e5);
  cm.p_min_mw = VecX::Zero(kU);
  cm.p_max_mw = VecX::Constant(kU, 1000.0);
  cm.dv_dp = MatX::NullaryExpr(kB, kU, [&] { return 1e-5 * u(rng); });
  cm.p_branch_offset = 2 * kB + 1;
  cm.p_gen_offset = kPg;
  verify::Cvu cvu(cm);
  verify::SwingModel sm;
  sm.s_sys_mva = 30000.0;
  sm.f_offset = 2 * kB;
  verify::SwingTwin twin(sm);
  control::PidAgcModel pm;
  for (Index i = 0; i < kU; ++i) pm.unit_area.push_back(i % kA);
  pm.rating_mva = VecX::Constant(kU, 600.0);
  pm.p_min_mw = cm.p_min_mw;
  pm.p_max_mw = cm.p_max_mw;
  pm.n_areas = kA;
  pm.ace_offset = kAce;
  pm.p_gen_offset = kPg;
  control::PidAgc pid(pm);
  control::LqrController<MockPlant> lqr(
      MatX::Constant(kU, kU + 2, 0.01), control::LqrObservationMap{2 * kB, kAce, kA, kPg},
      control::LqrLimits{cm.p_min_mw, cm.p_max_mw, 300.0}, 0.1, nullptr);
  MockPlant plant;
  control::LqrController<MockPlant> lqr_speeds(
      MatX::Constant(kU, kU + 2, 0.01), control::LqrObservationMap{2 * kB, kAce, kA, kPg},
      control::LqrLimits{cm.p_min_mw, cm.p_max_mw, 300.0}, 0.1, &plant);
  VecX obs = VecX::Constant(kObs, 1.0);
  obs[2 * kB] = 60.0;
  obs.segment(kPg, kU).setConstant(500.0);
  VecX a(kU), out(kU);
  long long verdicts = 0;
  {
    NoAllocGuard guard;
    for (int k = 0; k < 200; ++k) {
      obs[2 * kB] = 60.0 - 1e-4 * k;
      obs.segment(kAce, kA).setConstant(0.1 * k);
      for (Index i = 0; i < kU; ++i) a[i] = 500.0 + (k % 7) * 10.0 - 30.0 + i;
      verdicts += static_cast<long long>(cvu.check(plant, obs, a).kind);
      verdicts += static_cast<long long>(twin.check(plant, obs, a).kind);
      (void)pid.act(obs, out);
      pid.on_applied(out);
      (void)lqr.act(obs, out);
      (void)lqr_speeds.act(obs, out);
    }
    CHECK(guard.count() == 0);
  }
  CHECK(verdicts >= 0);
}
