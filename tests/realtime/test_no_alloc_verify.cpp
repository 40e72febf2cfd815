// SPDX-License-Identifier: MIT
// The CVU, the swing twin, the PID/AGC fallback and the LQR controller allocate nothing per call.
#include <doctest/doctest.h>

#include <array>
#include <limits>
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
  // Proposals cycle through every path of both verifiers (scenario = k % 7):
  //  0 small moves: both pass;  1 one unit +400 MW: the CVU repairs it (ramp_limit) to +300;
  //  2 one unit to -50 MW: the CVU repairs it (capacity_limit, then the ramp) to 200;
  //  3 branch 0 at its rating, moves along the sign of H·A row 0: line_overload reject;
  //  4 bus 3 at 1.049 p.u., moves along the sign of dV/dP row 3: voltage_high reject;
  //  5 every unit -300 MW (inside the CVU's limits): the twin rejects (nadir or ROCOF);
  //  6 a NaN proposal: both reject non_finite.
  std::array<std::array<long long, 3>, 2> kinds{};               // [verifier][VerdictKind]
  std::array<std::array<long long, kReasonCount>, 2> reasons{};  // [verifier][Reason]
  long long wrong_repairs = 0;
  const Index f = 2 * kB, br0 = cm.p_branch_offset, bus3 = 3;
  auto tally = [&](int v, Verdict r) noexcept {
    ++kinds[static_cast<std::size_t>(v)][static_cast<std::size_t>(r.kind)];
    ++reasons[static_cast<std::size_t>(v)][static_cast<std::size_t>(r.reason)];
  };
  long long allocations = -1;
  {
    NoAllocGuard guard;
    for (int k = 0; k < 280; ++k) {
      const int scenario = k % 7;
      const Index unit = k % kU;
      obs[f] = 60.0 - 1e-4 * k;
      obs.segment(kAce, kA).setConstant(0.1 * k);
      obs[br0] = scenario == 3 ? cm.rating_mw[0] - 1.0 : 1.0;
      obs[bus3] = scenario == 4 ? 1.049 : 1.0;
      for (Index i = 0; i < kU; ++i) {
        double d = (i % 2 == 0 ? 5.0 : -5.0) + (k % 5);
        if (scenario == 3) d = cm.ha(0, i) >= 0 ? 100.0 : -100.0;
        if (scenario == 4) d = cm.dv_dp(bus3, i) >= 0 ? 100.0 : -100.0;
        if (scenario == 5) d = -300.0;
        a[i] = plant.sp[i] + d;
      }
      if (scenario == 1) a[unit] = plant.sp[unit] + 400.0;
      if (scenario == 2) a[unit] = -50.0;
      if (scenario == 6) a[unit] = std::numeric_limits<double>::quiet_NaN();
      const Verdict vc = cvu.check(plant, obs, a);
      tally(0, vc);
      if (scenario == 1 && a[unit] != plant.sp[unit] + 300.0) ++wrong_repairs;
      if (scenario == 2 && a[unit] != plant.sp[unit] - 300.0) ++wrong_repairs;
      tally(1, twin.check(plant, obs, a));
      (void)pid.act(obs, out);
      pid.on_applied(out);
      (void)lqr.act(obs, out);
      (void)lqr_speeds.act(obs, out);
    }
    allocations = guard.count();
  }
  CHECK(allocations == 0);
  CHECK(wrong_repairs == 0);
  constexpr auto pass = static_cast<std::size_t>(VerdictKind::pass);
  constexpr auto repair = static_cast<std::size_t>(VerdictKind::repair);
  constexpr auto reject = static_cast<std::size_t>(VerdictKind::reject);
  auto why = [](Reason r) { return static_cast<std::size_t>(r); };
  // Every path ran inside the guard, as many times as the script says.
  CHECK(kinds[0][pass] == 80);     // scenarios 0 and 5
  CHECK(kinds[0][repair] == 80);   // 1 and 2
  CHECK(kinds[0][reject] == 120);  // 3, 4 and 6
  CHECK(reasons[0][why(Reason::ramp_limit)] == 40);
  CHECK(reasons[0][why(Reason::capacity_limit)] == 40);
  CHECK(reasons[0][why(Reason::line_overload)] == 40);
  CHECK(reasons[0][why(Reason::voltage_high)] == 40);
  CHECK(reasons[0][why(Reason::non_finite)] == 40);
  CHECK(kinds[1][pass] > 0);
  CHECK(kinds[1][repair] == 0);  // the twin never repairs
  CHECK(reasons[1][why(Reason::frequency_nadir)] + reasons[1][why(Reason::rocof)] >= 40);
  CHECK(reasons[1][why(Reason::non_finite)] == 40);
}
