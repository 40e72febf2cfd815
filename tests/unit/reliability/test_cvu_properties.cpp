// SPDX-License-Identifier: MIT
// Shield property test with the real CVU (verify::Cvu) on the linear toy grid: 10^6 proposals.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "gridshield/shield/shielded_controller.hpp"
#include "gridshield/verify/cvu.hpp"
#include "shield_fixture.hpp"

using namespace gridshield;
using namespace gridshield::test;

TEST_CASE("ShieldedController + verify::Cvu: 10^6 adversarial proposals keep limits and ratings") {
  // Issue 9 item 3 with the library's CVU as stage 1. The toy grid is exactly linear, so the
  // CVU's prediction P_meas + H·A Δa must equal the flow the plant then shows; with margin 0
  // the executed policy actions keep every |flow| within its rating.
  constexpr std::int64_t kSteps = 1'000'000;
  constexpr double kTol = 1e-9;
  GridToy grid;
  grid.ramp.setConstant(30.0);  // the CVU has one ramp budget for every unit
  verify::CvuModel m;
  m.ha = grid.H;
  m.rating_mw = grid.rating;
  m.margin_mw = 0.0;
  m.p_min_mw = grid.pmin;
  m.p_max_mw = grid.pmax;
  m.ramp_mw_per_step = 30.0;
  m.dv_dp = MatX::Zero(0, GridToy::kUnits);
  m.p_branch_offset = GridToy::kUnits;
  m.p_gen_offset = 0;
  using Shield =
      ShieldedController<GridToy, AdversarialPolicy, ToBaseFallback, verify::Cvu, ChaosStage>;
  Shield shield(grid, AdversarialPolicy(grid, 99), ToBaseFallback(grid), verify::Cvu(m),
                ChaosStage(5));
  Eigen::VectorXd obs(grid.observation_dim()), out(grid.action_dim()), prev(grid.action_dim()),
      predicted(GridToy::kLines);
  std::array<std::int64_t, 5> violations{};
  std::int64_t policy_acted = 0;
  for (std::int64_t k = 0; k < kSteps; ++k) {
    grid.observe(obs);
    prev = grid.p;
    const auto& r = shield.step(obs, out);
    const bool cvu_ran = r.stages_run >= 1;
    if (cvu_ran) predicted = shield.verifier<0>().data().flow_mw;
    (void)grid.step(out);
    for (Index i = 0; i < GridToy::kUnits; ++i) {
      if (!(std::isfinite(out[i]) && out[i] >= grid.pmin[i] - kTol &&
            out[i] <= grid.pmax[i] + kTol && std::abs(out[i] - prev[i]) <= 30.0 + kTol))
        ++violations[0];
    }
    if (r.actor != Actor::fallback) {
      ++policy_acted;
      for (Index l = 0; l < GridToy::kLines; ++l) {
        if (std::abs(predicted[l]) > grid.rating[l] + kTol) ++violations[1];  // CVU-predicted
        if (std::abs(predicted[l] - grid.flows[l]) > 1e-6) ++violations[2];   // prediction = truth
      }
    }
    for (std::uint32_t i = 0; i < r.stages_run; ++i)
      if (r.verdicts[i].kind == VerdictKind::reject && r.actor != Actor::fallback) ++violations[3];
    if ((r.actor == Actor::fallback) != (r.fallback_reason != Reason::none)) ++violations[4];
  }
  MESSAGE(kSteps << " CVU-shielded adversarial steps; policy acted on " << policy_acted
                 << ", fallback share " << shield.intervention_rate());
  for (std::size_t v = 0; v < violations.size(); ++v) {
    CAPTURE(v);
    CHECK(violations[v] == 0);
  }
  const auto& c = shield.counters();
  CHECK(c.steps == c.policy_steps + c.repaired_steps + c.fallback_steps);
  CHECK(c.stages[1].total() == c.stages[0].pass + c.stages[0].repair);
  CHECK(c.fallbacks(Reason::line_overload) > 0);
  CHECK(c.repairs(Reason::ramp_limit) + c.repairs(Reason::capacity_limit) > 0);
  CHECK(policy_acted > kSteps / 10);
}
