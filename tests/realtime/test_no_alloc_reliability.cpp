// SPDX-License-Identifier: MIT
// No heap allocation in the telemetry fault pipeline, the observation guard and HoldingFallback.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>

#include "../unit/reliability/shield_fixture.hpp"
#include "../unit/reliability/toy_plants.hpp"
#include "gridshield/core/no_alloc.hpp"
#include "gridshield/shield/shielded_controller.hpp"
#include "gridshield/telemetry/faulty_plant.hpp"
#include "gridshield/telemetry/holding_fallback.hpp"
#include "gridshield/telemetry/observation_guard.hpp"

GRIDSHIELD_DEFINE_COUNTING_NEW

using namespace gridshield;
using namespace gridshield::telemetry;

TEST_CASE(
    "telemetry: FaultyPlant step/observe, GuardVerifier and HoldingFallback do not allocate") {
  using FP = FaultyPlant<test::ToyAreaPlant, Delay, GaussianNoise, Dropout, Stale, NanBurst>;
  FP plant(test::ToyAreaPlant{}, Delay(3), GaussianNoise(0.01, 1), Dropout(0.2, 2), Stale(200, 50),
           NanBurst(400, 20, 100));
  HoldingConfig cfg;
  cfg.guard.frozen_steps = 5;
  cfg.hold_steps = 10;
  GuardVerifier<FP> verifier(3, cfg.guard);
  HoldingFallback<FP, test::ToyIntegralFallback> fb(test::ToyIntegralFallback{}, 3, 2, cfg);
  ObservationGuard guard(3, cfg.guard);
  VecX obs(3), proposal(2), fa(2);
  int faulty = 0, held = 0;
  // Sanity check that the counter works in this binary, so a zero below means something.
  {
    NoAllocGuard probe;
    VecX* leak = new VecX(4);
    delete leak;
    REQUIRE(probe.count() >= 1);
  }
  {
    NoAllocGuard g;
    for (int k = 0; k < 1000; ++k) {
      plant.observe(obs);
      proposal.setConstant(k % 7 == 0 ? std::numeric_limits<double>::quiet_NaN() : 52.0);
      const Verdict d = verifier.check(plant, obs, proposal);
      const ActStatus s = fb.act(obs, fa);
      faulty += guard.update(obs).ok() ? 0 : 1;
      held += fb.mode() == HoldMode::holding ? 1 : 0;
      VecX& exec = (d.accepted() && proposal.allFinite() && s == ActStatus::ok) ? proposal : fa;
      plant.clamp_action(exec);
      (void)plant.step(exec);
      fb.on_applied(exec);
    }
    CHECK(g.count() == 0);
  }
  CHECK(faulty > 0);  // the faults were live during the measured loop
  CHECK(held > 0);
}

TEST_CASE("ShieldedController properties over 10^6 random and adversarial proposals") {
  // Issue 9 item 3. Each step the adversarial policy picks one of 14 attacks (NaN, ±Inf,
  // ±1e9, wild, oscillating, stuck, all-max ramp, just over the ramp, 1e308, denormal,
  // a failed status, ordinary moves). Checked on every step, counted (no doctest macro in the
  // loop, so the allocation count covers the checks too):
  //  P1 the executed action is finite, within [Pmin, Pmax] and within the ramp of the last one;
  //  P2 when the policy's (possibly repaired) action was executed, the predicted = actual line
  //     flows are within ratings;
  //  P3 a reject by any stage means the fallback acted, with that stage's reason;
  //     a policy failure or non-finite proposal means the fallback acted;
  //  P4 the controller's counters equal our own tallies from the records;
  //  P5 no heap allocation in the million steps.
  using namespace gridshield::test;
  constexpr std::int64_t kSteps = 1'000'000;
  constexpr double kTol = 1e-9;
  GridToy grid;
  using Shield = ShieldedController<GridToy, AdversarialPolicy, ToBaseFallback, RampCapacityClip,
                                    FlowScreen, ChaosStage>;
  Shield shield(grid, AdversarialPolicy(grid, 2024), ToBaseFallback(grid), RampCapacityClip{},
                FlowScreen{}, ChaosStage(7));
  Eigen::VectorXd obs(grid.observation_dim()), out(grid.action_dim()), prev(grid.action_dim());
  std::array<std::int64_t, 8> violations{};
  std::array<std::int64_t, static_cast<int>(Attack::count)> attacks{};
  std::array<std::uint64_t, kReasonCount> by_reason{};
  std::uint64_t n_policy = 0, n_repaired = 0, n_fallback = 0, n_held = 0;
  std::array<StageCounters, 3> stages{};
  long long allocations = -1;
  {
    NoAllocGuard guard;
    for (std::int64_t k = 0; k < kSteps; ++k) {
      grid.observe(obs);
      prev = grid.p;
      const auto& r = shield.step(obs, out);
      ++attacks[static_cast<int>(shield.policy().last)];
      // P1
      bool p1 = out.size() == GridToy::kUnits;
      for (Index i = 0; p1 && i < GridToy::kUnits; ++i) {
        p1 = std::isfinite(out[i]) && out[i] >= grid.pmin[i] - kTol &&
             out[i] <= grid.pmax[i] + kTol && std::abs(out[i] - prev[i]) <= grid.ramp[i] + kTol;
      }
      violations[0] += p1 ? 0 : 1;
      if (grid.step(out) != StepStatus::ok) ++violations[1];
      // P2
      if (r.actor != Actor::fallback) {
        for (Index l = 0; l < GridToy::kLines; ++l)
          if (std::abs(grid.flows[l]) > grid.rating[l] + kTol) ++violations[2];
      }
      // P3
      for (std::uint32_t i = 0; i < r.stages_run; ++i) {
        if (r.verdicts[i].kind == VerdictKind::reject &&
            (r.actor != Actor::fallback || r.fallback_reason != r.verdicts[i].reason ||
             r.rejecting_stage != static_cast<std::int32_t>(i)))
          ++violations[3];
      }
      if ((r.policy_status != ActStatus::ok) && r.actor != Actor::fallback) ++violations[4];
      if (!r.proposal.allFinite() && r.actor != Actor::fallback) ++violations[4];
      if ((r.actor == Actor::fallback) != (r.fallback_reason != Reason::none)) ++violations[5];
      // The fallback's action as executed is its output (p0) clipped to the limits around prev.
      if (r.actor == Actor::fallback && !r.held_last_action) {
        for (Index i = 0; i < GridToy::kUnits; ++i) {
          const double e =
              std::clamp(std::clamp(grid.p0[i], prev[i] - grid.ramp[i], prev[i] + grid.ramp[i]),
                         grid.pmin[i], grid.pmax[i]);
          if (out[i] != e) ++violations[6];
        }
      }
      if (shield.fallback().calls != k + 1) ++violations[7];  // it runs every step
      // tallies for P4
      for (std::uint32_t i = 0; i < r.stages_run; ++i) {
        auto& c = stages[i];
        switch (r.verdicts[i].kind) {
          case VerdictKind::pass:
            ++c.pass;
            break;
          case VerdictKind::repair:
            ++c.repair;
            break;
          case VerdictKind::reject:
            ++c.reject;
            break;
        }
      }
      switch (r.actor) {
        case Actor::policy:
          ++n_policy;
          break;
        case Actor::policy_repaired:
          ++n_repaired;
          break;
        case Actor::fallback:
          ++n_fallback;
          ++by_reason[static_cast<std::size_t>(r.fallback_reason)];
          n_held += r.held_last_action ? 1 : 0;
          break;
      }
    }
    allocations = guard.count();
  }
  MESSAGE(kSteps << " adversarial shield steps; fallback share " << shield.intervention_rate());
  CHECK(allocations == 0);  // P5
  for (std::size_t v = 0; v < violations.size(); ++v) {
    CAPTURE(v);
    CHECK(violations[v] == 0);
  }
  for (int a = 0; a < static_cast<int>(Attack::count); ++a) {
    CAPTURE(a);
    CHECK(attacks[static_cast<std::size_t>(a)] > kSteps / 20);  // every attack well exercised
  }
  // P4
  const auto& c = shield.counters();
  CHECK(c.steps == static_cast<std::uint64_t>(kSteps));
  CHECK(c.steps == c.policy_steps + c.repaired_steps + c.fallback_steps);
  CHECK(c.policy_steps == n_policy);
  CHECK(c.repaired_steps == n_repaired);
  CHECK(c.fallback_steps == n_fallback);
  CHECK(c.held_steps == n_held);
  std::uint64_t sum = 0;
  for (std::size_t i = 0; i < kReasonCount; ++i) {
    CHECK(c.fallback_by_reason[i] == by_reason[i]);
    sum += c.fallback_by_reason[i];
  }
  CHECK(sum == c.fallback_steps);
  for (std::size_t i = 0; i < 3; ++i) {
    CAPTURE(i);
    CHECK(c.stages[i].pass == stages[i].pass);
    CHECK(c.stages[i].repair == stages[i].repair);
    CHECK(c.stages[i].reject == stages[i].reject);
    if (i + 1 < 3) CHECK(c.stages[i + 1].total() == c.stages[i].pass + c.stages[i].repair);
  }
  // Each kind of intervention really happened (a property over no events proves nothing).
  CHECK(c.fallbacks(Reason::non_finite) > 0);
  CHECK(c.fallbacks(Reason::policy_failure) > 0);
  CHECK(c.fallbacks(Reason::line_overload) > 0);
  CHECK(c.fallbacks(ChaosStage::kReason) > 0);
  CHECK(c.repairs(Reason::ramp_limit) > 0);
  CHECK(c.repairs(Reason::capacity_limit) > 0);
  CHECK(c.policy_steps > 0);
}
