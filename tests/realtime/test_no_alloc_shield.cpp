// SPDX-License-Identifier: MIT
// ShieldedController::step and AuditLog::push perform zero heap allocations after warm-up.
#include <doctest/doctest.h>

#include <limits>
#include <sstream>

#include <Eigen/Core>

#include "gridshield/core/no_alloc.hpp"
#include "gridshield/shield.hpp"
#include "unit/shield/shield_fixtures.hpp"

GRIDSHIELD_DEFINE_COUNTING_NEW

using namespace gs_test;
using gridshield::NoAllocGuard;
using gridshield::ShieldedController;

TEST_CASE("NoAllocGuard counts an allocation made while it lives (the harness can fail)") {
  NoAllocGuard guard;
  int* p = new int(3);
  CHECK(guard.count() >= 1);
  delete p;
}

TEST_CASE("ShieldedController::step allocates nothing on any path after warm-up") {
  ToyPlant plant;
  ShieldedController shield(plant, ScriptedPolicy{}, ScriptedFallback{}, ClipVerifier{0.5},
                            RejectAbove{0.45}, Probe<3>{});
  auto log = gridshield::make_audit_log(shield, 64);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Eigen::VectorXd obs = Eigen::VectorXd::Zero(3);
  Eigen::VectorXd bad_obs = Eigen::VectorXd::Zero(3);
  bad_obs[1] = nan;
  Eigen::VectorXd out = Eigen::VectorXd::Zero(2);
  // Values cycling through pass, repair-then-reject, NaN, failure, slow (deadline), bad obs.
  auto script = [&](int i) noexcept {
    ScriptedPolicy& pi = shield.policy();
    pi.status = ActStatus::ok;
    pi.spin_ns = 0;
    pi.value[0] = 0.1 * (i % 7);  // 0 .. 0.6: passes, is rejected, or clipped and rejected
    pi.value[1] = -0.05 * (i % 5);
    if (i % 11 == 0) pi.value[1] = nan;
    if (i % 13 == 0) pi.status = ActStatus::failed;
    if (i % 17 == 0) pi.spin_ns = 300'000;
    shield.fallback().status = (i % 19 == 0) ? ActStatus::failed : ActStatus::ok;
  };
  shield.set_deadline_ns(100'000);
  for (int i = 0; i < 50; ++i) {  // warm-up: every path once
    script(i);
    (void)shield.step(i % 23 == 0 ? bad_obs : obs, out);
    (void)log.push(shield.record());
  }
  std::ostringstream sink;
  (void)log.drain(sink);

  long long allocations = -1;
  {
    NoAllocGuard guard;
    for (int i = 0; i < 2000; ++i) {
      script(i);
      (void)shield.step(i % 23 == 0 ? bad_obs : obs, out);
      (void)log.push(shield.record());  // fills the ring, then counts drops: no allocation
    }
    allocations = guard.count();
  }
  CHECK(allocations == 0);
  const auto& c = shield.counters();
  // Every path was exercised inside the guarded loop.
  CHECK(c.policy_steps > 0);
  CHECK(c.fallbacks(Reason::line_overload) > 0);
  CHECK(c.fallbacks(Reason::non_finite) > 0);
  CHECK(c.fallbacks(Reason::policy_failure) > 0);
  CHECK(c.fallbacks(Reason::deadline) > 0);
  CHECK(c.held_steps > 0);
  CHECK(c.stages[0].repair > 0);
  CHECK(log.dropped() > 0);
}

TEST_CASE(
    "ShieldedController::step with fixed-size vectors allocates nothing, even on the first step") {
  BasicPlant<Eigen::Vector2d, Eigen::Vector3d> plant;
  ShieldedController shield(plant, ScriptedPolicy{}, ScriptedFallback{}, ClipVerifier{0.5});
  const Eigen::Vector3d obs = Eigen::Vector3d::Zero();
  Eigen::Vector2d out;
  NoAllocGuard guard;
  for (int i = 0; i < 1000; ++i) {
    shield.policy().value[0] = 0.001 * i;
    (void)shield.step(obs, out);
  }
  CHECK(guard.count() == 0);
  CHECK(shield.counters().repaired_steps == 499);
}
