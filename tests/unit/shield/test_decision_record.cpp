// SPDX-License-Identifier: MIT
// DecisionRecord: buffers sized at construction, copies of equal size, actor names.
#include <doctest/doctest.h>

#include <Eigen/Core>

#include "gridshield/shield/decision_record.hpp"

using gridshield::Actor;
using gridshield::DecisionRecord;

TEST_CASE("DecisionRecord sizes its action buffers at construction") {
  DecisionRecord<Eigen::VectorXd, 3> r(48);
  CHECK(r.proposal.size() == 48);
  CHECK(r.final_action.size() == 48);
  CHECK(r.action_dim() == 48);
  CHECK(r.proposal.isZero());
  CHECK(r.verdicts.size() == 3);
  CHECK(r.stages_run == 0);
  CHECK(r.rejecting_stage == gridshield::kNoStage);
  CHECK(!r.intervened());
  DecisionRecord<Eigen::Vector2d, 0> f(2);
  CHECK(f.final_action.size() == 2);
  static_assert(DecisionRecord<Eigen::Vector2d, 0>::num_verifiers == 0);
}

TEST_CASE("DecisionRecord copies keep every field") {
  DecisionRecord<Eigen::VectorXd, 2> a(3), b(3);
  a.step = 7;
  a.proposal << 1, 2, 3;
  a.final_action << 0.5, 0.5, 0.5;
  a.verdicts[1] = gridshield::Verdict::rejected(gridshield::Reason::rocof, -0.1, 4);
  a.actor = Actor::fallback;
  a.fallback_reason = gridshield::Reason::rocof;
  a.rejecting_stage = 1;
  b = a;
  CHECK(b.step == 7);
  CHECK(b.proposal == a.proposal);
  CHECK(b.verdicts[1].element == 4);
  CHECK(b.intervened());
}

TEST_CASE("to_string(Actor) names are stable") {
  CHECK(gridshield::to_string(Actor::policy) == "policy");
  CHECK(gridshield::to_string(Actor::policy_repaired) == "policy_repaired");
  CHECK(gridshield::to_string(Actor::fallback) == "fallback");
}
