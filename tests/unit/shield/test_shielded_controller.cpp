// SPDX-License-Identifier: MIT
// ShieldedController: verifier order, repair vs reject, failures, deadline, counters, dimensions.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <random>

#include "gridshield/shield/shielded_controller.hpp"
#include "unit/shield/shield_fixtures.hpp"

using namespace gs_test;
using gridshield::Actor;
using gridshield::ConfigError;
using gridshield::kNoStage;
using gridshield::ShieldedController;

namespace {
const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

Eigen::VectorXd vec(std::initializer_list<double> v) {
  Eigen::VectorXd x(static_cast<Index>(v.size()));
  Index i = 0;
  for (double d : v) x[i++] = d;
  return x;
}

ScriptedPolicy policy_with(std::initializer_list<double> v) {
  ScriptedPolicy p;
  p.value = vec(v);
  return p;
}
}  // namespace

TEST_CASE("ShieldedController passes a safe proposal through every stage unchanged") {
  ToyPlant plant;
  ShieldedController shield(plant, policy_with({0.1, -0.2}), ScriptedFallback{}, ClipVerifier{},
                            RejectAbove{});
  const Eigen::VectorXd obs = Eigen::VectorXd::Zero(3);
  Eigen::VectorXd out(2);
  const auto& r = shield.step(obs, out);
  CHECK(r.actor == Actor::policy);
  CHECK(r.fallback_reason == Reason::none);
  CHECK(r.rejecting_stage == kNoStage);
  CHECK(r.stages_run == 2);
  CHECK(r.verdicts[0].kind == VerdictKind::pass);
  CHECK(r.verdicts[0].margin == doctest::Approx(0.3));
  CHECK(r.verdicts[0].element == 1);
  CHECK(r.verdicts[1].kind == VerdictKind::pass);
  CHECK(out.isApprox(vec({0.1, -0.2})));
  CHECK(r.final_action.isApprox(out));
  CHECK(r.proposal.isApprox(out));
  CHECK(plant.clamp_calls == 0);  // policy actions are judged by verifiers, not clipped silently
  CHECK(std::string(r.verifier_names[0]) == "clip");
  CHECK(std::string(r.verifier_names[1]) == "reject_above");
  CHECK(r.step == 0);
  CHECK(r.total_ns >= r.policy_ns + r.verifier_ns[0] + r.verifier_ns[1]);
  CHECK(r.total_ns > 0);
}

TEST_CASE("ShieldedController applies a repair and keeps the original proposal in the record") {
  ToyPlant plant;
  ShieldedController shield(plant, policy_with({0.7, -0.1}), ScriptedFallback{}, ClipVerifier{},
                            RejectAbove{});
  Eigen::VectorXd out(2);
  const auto& r = shield.step(Eigen::VectorXd::Zero(3), out);
  CHECK(r.actor == Actor::policy_repaired);
  CHECK(r.verdicts[0].kind == VerdictKind::repair);
  CHECK(r.verdicts[0].reason == Reason::capacity_limit);
  CHECK(r.verdicts[0].element == 0);
  CHECK(r.verdicts[0].margin == doctest::Approx(-0.2));
  CHECK(r.verdicts[1].kind == VerdictKind::pass);  // stage 2 saw the repaired action
  CHECK(out.isApprox(vec({0.5, -0.1})));
  CHECK(r.proposal.isApprox(vec({0.7, -0.1})));
  CHECK(shield.counters().repairs(Reason::capacity_limit) == 1);
  CHECK(shield.counters().repaired_steps == 1);
  CHECK(shield.intervention_rate() == 0.0);
}

TEST_CASE("ShieldedController stops at the first reject and clips the fallback's action") {
  ToyPlant plant;
  ScriptedFallback fb;
  fb.value = vec({3.0, -3.0});  // beyond the plant's +-1 limit: must be clamped
  // Reject first, clip second: the order of template arguments is the order of evaluation.
  ShieldedController shield(plant, policy_with({0.9, 0.0}), fb, RejectAbove{}, ClipVerifier{});
  Eigen::VectorXd out(2);
  const auto& r = shield.step(Eigen::VectorXd::Zero(3), out);
  CHECK(r.actor == Actor::fallback);
  CHECK(r.fallback_reason == Reason::line_overload);
  CHECK(r.rejecting_stage == 0);
  CHECK(r.stages_run == 1);
  CHECK(r.verdicts[0].kind == VerdictKind::reject);
  CHECK(r.verdicts[0].margin == doctest::Approx(-0.1));
  CHECK(r.verifier_ns[1] == 0);
  CHECK(shield.verifier<1>().calls == 0);  // never evaluated
  CHECK(out.isApprox(vec({1.0, -1.0})));
  CHECK(plant.clamp_calls == 1);
  CHECK(r.held_last_action == false);
  CHECK(r.fallback_status == ActStatus::ok);
  CHECK(shield.counters().stages[0].reject == 1);
  CHECK(shield.counters().stages[1].total() == 0);
  CHECK(shield.counters().fallbacks(Reason::line_overload) == 1);
  CHECK(shield.intervention_rate() == 1.0);
}

TEST_CASE(
    "ShieldedController evaluates verifiers in template order and skips those after a reject") {
  ToyPlant plant;
  CallLog log;
  SUBCASE("all pass: 1, 2, 3") {
    ShieldedController shield(plant, policy_with({0.0, 0.0}), ScriptedFallback{}, Probe<1>{&log},
                              Probe<2>{&log}, Probe<3>{&log});
    Eigen::VectorXd out(2);
    const auto& r = shield.step(Eigen::VectorXd::Zero(3), out);
    REQUIRE(log.n == 3);
    CHECK(log.ids[0] == 1);
    CHECK(log.ids[1] == 2);
    CHECK(log.ids[2] == 3);
    CHECK(r.verdicts[2].element == 3);
  }
  SUBCASE("stage 2 rejects: 3 never runs") {
    ShieldedController shield(plant, policy_with({0.0, 0.0}), ScriptedFallback{}, Probe<1>{&log},
                              Probe<2>{&log, VerdictKind::reject}, Probe<3>{&log});
    Eigen::VectorXd out(2);
    const auto& r = shield.step(Eigen::VectorXd::Zero(3), out);
    REQUIRE(log.n == 2);
    CHECK(log.ids[0] == 1);
    CHECK(log.ids[1] == 2);
    CHECK(r.rejecting_stage == 1);
    CHECK(r.stages_run == 2);
    CHECK(r.fallback_reason == Reason::rocof);
    CHECK(r.verdicts[2].kind == VerdictKind::pass);  // untouched default
    CHECK(r.verdicts[2].element == -1);
  }
  SUBCASE("a repair in stage 1 does not stop the chain") {
    ShieldedController shield(plant, policy_with({0.0, 0.0}), ScriptedFallback{},
                              Probe<1>{&log, VerdictKind::repair}, Probe<2>{&log});
    Eigen::VectorXd out(2);
    const auto& r = shield.step(Eigen::VectorXd::Zero(3), out);
    CHECK(log.n == 2);
    CHECK(r.actor == Actor::policy_repaired);
    CHECK(shield.counters().repairs(Reason::ramp_limit) == 1);
  }
}

TEST_CASE("ShieldedController replaces a NaN or Inf proposal before any verifier sees it") {
  ToyPlant plant;
  for (double bad : {kNaN, kInf, -kInf}) {
    CAPTURE(bad);
    ShieldedController shield(plant, policy_with({0.1, bad}), ScriptedFallback{}, ClipVerifier{},
                              RejectAbove{});
    Eigen::VectorXd out(2);
    const auto& r = shield.step(Eigen::VectorXd::Zero(3), out);
    CHECK(r.actor == Actor::fallback);
    CHECK(r.fallback_reason == Reason::non_finite);
    CHECK(r.policy_status == ActStatus::ok);  // the policy claimed success
    CHECK(r.stages_run == 0);
    CHECK(shield.verifier<0>().calls == 0);
    CHECK(shield.verifier<1>().calls == 0);
    CHECK(out.isApprox(vec({-0.25, -0.25})));
    CHECK(!std::isfinite(r.proposal[1]));  // the record keeps what the policy wrote
  }
}

TEST_CASE("ShieldedController treats a wrong-size proposal as a failure and recovers next step") {
  ToyPlant plant;
  ShieldedController shield(plant, policy_with({0.1, 0.1}), ScriptedFallback{}, ClipVerifier{});
  Eigen::VectorXd out(2);
  shield.policy().resize_output = true;
  const auto& r = shield.step(Eigen::VectorXd::Zero(3), out);
  CHECK(r.actor == Actor::fallback);
  CHECK(r.fallback_reason == Reason::wrong_size);
  CHECK(r.proposal.size() == 3);
  CHECK(out.size() == 2);
  CHECK(shield.verifier<0>().calls == 0);
  shield.policy().resize_output = false;
  const auto& r2 = shield.step(Eigen::VectorXd::Zero(3), out);
  CHECK(r2.actor == Actor::policy);
  CHECK(r2.proposal.size() == 2);
  CHECK(out.isApprox(vec({0.1, 0.1})));
}

TEST_CASE("ShieldedController falls back when the policy returns a non-OK status") {
  ToyPlant plant;
  for (ActStatus st : {ActStatus::failed, ActStatus::not_ready, ActStatus::non_finite_output,
                       ActStatus::invalid_observation}) {
    CAPTURE(gridshield::to_string(st));
    ScriptedPolicy pi = policy_with({0.1, 0.1});
    pi.status = st;
    ShieldedController shield(plant, pi, ScriptedFallback{}, RejectAbove{});
    Eigen::VectorXd out(2);
    const auto& r = shield.step(Eigen::VectorXd::Zero(3), out);
    CHECK(r.actor == Actor::fallback);
    CHECK(r.fallback_reason == Reason::policy_failure);
    CHECK(r.policy_status == st);
    CHECK(r.stages_run == 0);
    CHECK(out.isApprox(vec({-0.25, -0.25})));
    CHECK(shield.counters().fallbacks(Reason::policy_failure) == 1);
  }
}

TEST_CASE("ShieldedController replaces a policy that overran its deadline") {
  ToyPlant plant;
  ScriptedPolicy slow = policy_with({0.1, 0.1});
  slow.spin_ns = 2'000'000;  // 2 ms of busy waiting
  ShieldedController shield(plant, slow, ScriptedFallback{}, ClipVerifier{});
  Eigen::VectorXd out(2);
  const Eigen::VectorXd obs = Eigen::VectorXd::Zero(3);

  SUBCASE("no deadline: the slow policy acts") {
    const auto& r = shield.step(obs, out);
    CHECK(r.actor == Actor::policy);
    CHECK(r.policy_ns >= 2'000'000);
  }
  SUBCASE("a 500 us deadline: the fallback acts and the record says why") {
    shield.set_deadline_ns(500'000);
    const auto& r = shield.step(obs, out);
    CHECK(r.actor == Actor::fallback);
    CHECK(r.fallback_reason == Reason::deadline);
    CHECK(r.policy_status == ActStatus::deadline_exceeded);
    CHECK(r.policy_ns >= 2'000'000);
    CHECK(r.stages_run == 0);
    CHECK(out.isApprox(vec({-0.25, -0.25})));
    CHECK(shield.counters().fallbacks(Reason::deadline) == 1);
    // The same policy made fast again meets the same deadline (a missed deadline is not
    // sticky). Only the slow direction is a guarantee: a descheduled test can overrun 500 us
    // now and then, so of ten fast steps at least one must be the policy's.
    shield.policy().spin_ns = 0;
    int on_time = 0;
    for (int i = 0; i < 10; ++i) on_time += shield.step(obs, out).actor == Actor::policy ? 1 : 0;
    CHECK(on_time > 0);
  }
  SUBCASE("a negative deadline is a configuration error") {
    CHECK_THROWS_WITH_AS(shield.set_deadline_ns(-1),
                         "[gridshield.config_error] ShieldedController: deadline_ns = -1, "
                         "expected >= 0 (0 disables the deadline)",
                         ConfigError);
  }
}

TEST_CASE("ShieldedController holds the last action on a non-finite or wrong-size observation") {
  ToyPlant plant;
  ShieldedController shield(plant, policy_with({0.3, 0.4}), ScriptedFallback{}, ClipVerifier{});
  Eigen::VectorXd out(2);
  CHECK(shield.step(Eigen::VectorXd::Zero(3), out).actor == Actor::policy);
  REQUIRE(shield.policy().acts == 1);
  REQUIRE(shield.fallback().acts == 1);

  SUBCASE("NaN in the observation") {
    const Eigen::VectorXd obs = vec({0.0, kNaN, 0.0});
    const auto& r = shield.step(obs, out);
    CHECK(r.actor == Actor::fallback);
    CHECK(r.fallback_reason == Reason::non_finite);
    CHECK(r.held_last_action);
    CHECK(r.policy_status == ActStatus::invalid_observation);
    CHECK(r.fallback_status == ActStatus::invalid_observation);
    CHECK(r.policy_ns == 0);
    CHECK(out.isApprox(vec({0.3, 0.4})));  // the last applied action, held
    CHECK(plant.clamp_calls == 1);
  }
  SUBCASE("Inf in the observation") {
    CHECK(shield.step(vec({kInf, 0.0, 0.0}), out).fallback_reason == Reason::non_finite);
  }
  SUBCASE("an observation of the wrong size") {
    const auto& r = shield.step(Eigen::VectorXd::Zero(5), out);
    CHECK(r.fallback_reason == Reason::wrong_size);
    CHECK(r.held_last_action);
  }
  // Neither component saw the bad observation, and neither was told about the held action.
  CHECK(shield.policy().acts == 1);
  CHECK(shield.fallback().acts == 1);
  CHECK(shield.policy().applied_calls == 1);
  CHECK(shield.counters().held_steps == 1);
}

TEST_CASE("ShieldedController holds the last action when the fallback itself fails") {
  ToyPlant plant;
  ScriptedFallback fb;
  SUBCASE("non-OK status") {
    fb.status = ActStatus::failed;
  }
  SUBCASE("non-finite output") {
    fb.value = vec({kNaN, 0.0});
  }
  ShieldedController shield(plant, policy_with({0.9, 0.0}), fb, RejectAbove{});
  Eigen::Vector2d start(0.6, -0.7);
  shield.set_last_applied(start);
  Eigen::VectorXd out(2);
  const auto& r = shield.step(Eigen::VectorXd::Zero(3), out);
  CHECK(r.actor == Actor::fallback);
  CHECK(r.fallback_reason == Reason::line_overload);
  CHECK(r.held_last_action);
  CHECK(out.isApprox(start));
  CHECK(shield.counters().held_steps == 1);
}

TEST_CASE("ShieldedController calls the fallback every step and tells both components the action") {
  ToyPlant plant;
  ShieldedController shield(plant, policy_with({0.6, 0.0}), ScriptedFallback{}, ClipVerifier{},
                            RejectAbove{});
  Eigen::VectorXd out(2);
  const Eigen::VectorXd obs = Eigen::VectorXd::Zero(3);
  (void)shield.step(obs, out);  // repaired to 0.5
  CHECK(shield.fallback().acts == 1);
  CHECK(shield.policy().last_applied.isApprox(vec({0.5, 0.0})));
  CHECK(shield.fallback().last_applied.isApprox(vec({0.5, 0.0})));
  shield.policy().status = ActStatus::failed;  // now the fallback acts
  (void)shield.step(obs, out);
  CHECK(shield.fallback().acts == 2);
  CHECK(shield.policy().applied_calls == 2);
  CHECK(shield.policy().last_applied.isApprox(vec({-0.25, -0.25})));  // the executed action
  CHECK(shield.fallback().last_applied.isApprox(vec({-0.25, -0.25})));
  CHECK(shield.last_applied().isApprox(vec({-0.25, -0.25})));
}

TEST_CASE("ShieldedController counters add up over random and adversarial proposals") {
  ToyPlant plant;
  ShieldedController shield(plant, policy_with({0.0, 0.0}), ScriptedFallback{}, ClipVerifier{0.5},
                            RejectAbove{0.4});
  // Clip to 0.5 then reject above 0.4: a proposal with max|a| in (0.4, 0.5] is rejected by
  // stage 1 unchanged; above 0.5 it is clipped to 0.5 by stage 0 and then rejected.
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> kind(0, 9);
  std::uint64_t expect_policy = 0, expect_fallback = 0, expect_nonfinite = 0, expect_failure = 0,
                expect_reject = 0, expect_clip = 0;
  Eigen::VectorXd out(2);
  const Eigen::VectorXd obs = Eigen::VectorXd::Zero(3);
  const int n = 5000;
  for (int i = 0; i < n; ++i) {
    ScriptedPolicy& pi = shield.policy();
    pi.status = ActStatus::ok;
    const int k = kind(rng);
    pi.value = vec({0.6 * u(rng), 0.6 * u(rng)});
    if (k == 0) pi.value[1] = kNaN;
    if (k == 1) pi.status = ActStatus::failed;
    const auto& r = shield.step(obs, out);
    // The test's own classification of what must happen.
    if (k == 0) {
      ++expect_fallback, ++expect_nonfinite;
      CHECK(r.fallback_reason == Reason::non_finite);
    } else if (k == 1) {
      ++expect_fallback, ++expect_failure;
    } else {
      const double m = pi.value.cwiseAbs().maxCoeff();
      if (m > 0.5) ++expect_clip;
      if (m > 0.4) {
        ++expect_fallback, ++expect_reject;
        CHECK(r.rejecting_stage == 1);
      } else {
        ++expect_policy;
        CHECK(out.isApprox(pi.value));
      }
    }
    CHECK(out.cwiseAbs().maxCoeff() <= plant.limit);
  }
  const auto& c = shield.counters();
  CHECK(c.steps == static_cast<std::uint64_t>(n));
  CHECK(c.policy_steps == expect_policy);
  CHECK(c.repaired_steps == 0);  // every clipped proposal is then rejected
  CHECK(c.fallback_steps == expect_fallback);
  CHECK(c.steps == c.policy_steps + c.repaired_steps + c.fallback_steps);
  CHECK(c.fallbacks(Reason::non_finite) == expect_nonfinite);
  CHECK(c.fallbacks(Reason::policy_failure) == expect_failure);
  CHECK(c.fallbacks(Reason::line_overload) == expect_reject);
  std::uint64_t by_reason = 0;
  for (auto v : c.fallback_by_reason) by_reason += v;
  CHECK(by_reason == c.fallback_steps);
  CHECK(c.stages[0].total() == expect_policy + expect_reject);
  CHECK(c.stages[0].repair == expect_clip);
  CHECK(c.stages[1].total() == c.stages[0].pass + c.stages[0].repair);
  CHECK(c.stages[1].reject == expect_reject);
  CHECK(shield.intervention_rate() == doctest::Approx(static_cast<double>(expect_fallback) / n));
  CHECK(shield.fallback().acts == n);  // bumpless: every step
  shield.reset_counters();
  CHECK(shield.counters().steps == 0);
  CHECK(shield.intervention_rate() == 0.0);
}

TEST_CASE("ShieldedController counts user reason codes separately") {
  ToyPlant plant;
  const auto custom = static_cast<Reason>(static_cast<int>(Reason::user_first) + 3);
  RejectAbove v{0.1, custom};
  ShieldedController shield(plant, policy_with({0.5, 0.0}), ScriptedFallback{}, v);
  Eigen::VectorXd out(2);
  CHECK(shield.step(Eigen::VectorXd::Zero(3), out).fallback_reason == custom);
  CHECK(shield.counters().fallbacks(custom) == 1);
  CHECK(gridshield::to_string(custom) == "user");
}

TEST_CASE("ShieldedController reset() resets the components and the step index") {
  ToyPlant plant;
  ShieldedController shield(plant, policy_with({0.1, 0.1}), ScriptedFallback{});
  Eigen::VectorXd out(2);
  for (int i = 0; i < 3; ++i) (void)shield.step(Eigen::VectorXd::Zero(3), out);
  CHECK(shield.record().step == 2);
  shield.reset();
  CHECK(shield.policy().resets == 1);
  CHECK(shield.fallback().resets == 1);
  CHECK(shield.last_applied().isZero());
  CHECK(shield.step(Eigen::VectorXd::Zero(3), out).step == 0);
  CHECK(shield.counters().steps == 4);  // counters survive an episode reset
}

TEST_CASE(
    "ShieldedController works with no verifiers, fixed-size vectors and a referenced policy") {
  SUBCASE("zero verifiers: the policy acts unless it fails") {
    ToyPlant plant;
    ShieldedController shield(plant, policy_with({0.9, 0.9}), ScriptedFallback{});
    static_assert(decltype(shield)::num_verifiers == 0);
    Eigen::VectorXd out(2);
    CHECK(shield.step(Eigen::VectorXd::Zero(3), out).actor == Actor::policy);
  }
  SUBCASE("fixed-size Action and Observation") {
    BasicPlant<Eigen::Vector2d, Eigen::Vector3d> plant;
    ShieldedController shield(plant, policy_with({0.7, 0.0}), ScriptedFallback{}, ClipVerifier{},
                              RejectAbove{});
    Eigen::Vector2d out;
    const auto& r = shield.step(Eigen::Vector3d::Zero(), out);
    CHECK(r.actor == Actor::policy_repaired);
    CHECK(out.isApprox(Eigen::Vector2d(0.5, 0.0)));
  }
  SUBCASE("policy held by reference") {
    ToyPlant plant;
    ScriptedPolicy pi = policy_with({0.2, 0.2});
    ShieldedController<ToyPlant, ScriptedPolicy&, ScriptedFallback, ClipVerifier> shield(
        plant, pi, ScriptedFallback{}, ClipVerifier{});
    Eigen::VectorXd out(2);
    (void)shield.step(Eigen::VectorXd::Zero(3), out);
    CHECK(pi.acts == 1);  // the caller's object was used
    CHECK(&shield.policy() == &pi);
  }
  SUBCASE("an unsized output vector is sized on the first step") {
    ToyPlant plant;
    ShieldedController shield(plant, policy_with({0.2, 0.2}), ScriptedFallback{});
    Eigen::VectorXd out;
    (void)shield.step(Eigen::VectorXd::Zero(3), out);
    CHECK(out.size() == 2);
  }
}

TEST_CASE("ShieldedController is itself a policy, so shields nest") {
  ToyPlant plant;
  using Inner = ShieldedController<ToyPlant, ScriptedPolicy, ScriptedFallback, ClipVerifier>;
  static_assert(gridshield::PolicyFor<Inner, ToyPlant>);
  Inner inner(plant, policy_with({0.7, 0.0}), ScriptedFallback{}, ClipVerifier{});
  ShieldedController outer(plant, std::move(inner), ScriptedFallback{}, RejectAbove{0.6});
  Eigen::VectorXd out(2);
  const auto& r = outer.step(Eigen::VectorXd::Zero(3), out);
  CHECK(r.actor == Actor::policy);  // inner clipped to 0.5, outer passes it
  CHECK(out.isApprox(vec({0.5, 0.0})));
  CHECK(outer.policy().record().actor == Actor::policy_repaired);
}

namespace {
struct DimPolicy : ScriptedPolicy {
  Index action_dim() const noexcept { return 3; }
};
struct StaticDimFallback : ScriptedFallback {
  static constexpr Index observation_dim = 4;
};
struct DimVerifier : ClipVerifier {
  static constexpr const char* name = "dimmed";
  Index observation_dim() const noexcept { return 7; }
};
}  // namespace

TEST_CASE("ShieldedController checks dimensions once and names the component that disagrees") {
  ToyPlant plant;  // action 2, observation 3
  CHECK_THROWS_WITH_AS(ShieldedController(plant, DimPolicy{}, ScriptedFallback{}),
                       "[gridshield.config_error] ShieldedController: policy has action_dim() 3, "
                       "but the plant's action_dim() is 2",
                       ConfigError);
  CHECK_THROWS_WITH_AS(ShieldedController(plant, ScriptedPolicy{}, StaticDimFallback{}),
                       "[gridshield.config_error] ShieldedController: fallback has "
                       "observation_dim 4, but the plant's observation_dim() is 3",
                       ConfigError);
  CHECK_THROWS_WITH_AS(
      ShieldedController(plant, ScriptedPolicy{}, ScriptedFallback{}, ClipVerifier{},
                         DimVerifier{}),
      "[gridshield.config_error] ShieldedController: verifier 'dimmed' (stage 1) has "
      "observation_dim() 7, but the plant's observation_dim() is 3",
      ConfigError);
  BasicPlant<Eigen::Vector2d, Eigen::Vector3d> fixed;
  fixed.n_action = 4;
  CHECK_THROWS_WITH_AS(ShieldedController(fixed, ScriptedPolicy{}, ScriptedFallback{}),
                       "[gridshield.config_error] ShieldedController: plant has action_dim() 4, "
                       "but the size of its fixed-size Action type is 2",
                       ConfigError);
  ToyPlant empty;
  empty.n_action = 0;
  CHECK_THROWS_WITH_AS(ShieldedController(empty, ScriptedPolicy{}, ScriptedFallback{}),
                       "[gridshield.config_error] ShieldedController: plant action_dim() = 0, "
                       "expected at least 1",
                       ConfigError);
  ShieldedController ok(plant, ScriptedPolicy{}, ScriptedFallback{});
  CHECK_THROWS_AS(ok.set_last_applied(Eigen::VectorXd::Zero(3)), ConfigError);
  CHECK_THROWS_AS(ok.set_last_applied(vec({kNaN, 0.0})), ConfigError);
}

namespace counterfactual_test {
/// A stage that records the counterfactual it is handed and rejects when the proposal's first
/// entry is above it (a verifier that judges a proposal against the fallback's action).
struct CompareWithFallback {
  static constexpr const char* name = "compare";
  Eigen::VectorXd seen = Eigen::VectorXd::Zero(2);
  int calls = 0;
  template <class P, class Obs, class Act>
  Verdict check(const P& p, const Obs& o, Act& a) noexcept {
    return check(p, o, a, a);  // without a counterfactual: compare with itself
  }
  template <class P, class Obs, class Act>
  Verdict check(const P&, const Obs&, Act& a, const Act& cf) noexcept {
    ++calls;
    seen = cf;
    if (a[0] > cf[0]) return Verdict::rejected(Reason::rocof, cf[0] - a[0], 0);
    return Verdict::pass_with(cf[0] - a[0], 0);
  }
};
}  // namespace counterfactual_test

TEST_CASE("ShieldedController hands a verifier the fallback's clipped action as counterfactual") {
  ToyPlant plant;  // clamps to [-1, 1]
  ScriptedFallback fb;
  fb.value = vec({-3.0, 0.5});
  ShieldedController shield(plant, policy_with({-2.0, 0.0}), fb,
                            counterfactual_test::CompareWithFallback{});
  Eigen::VectorXd out(2);
  const auto& r = shield.step(Eigen::VectorXd::Zero(3), out);
  // the counterfactual is what the plant would receive from the fallback: clipped to -1
  CHECK(shield.verifier<0>().seen.isApprox(vec({-1.0, 0.5})));
  CHECK(r.actor == Actor::policy);  // -2 <= -1
  CHECK(shield.fallback().acts == 1);
  ShieldedController worse(plant, policy_with({0.0, 0.0}), fb,
                           counterfactual_test::CompareWithFallback{});
  const auto& r2 = worse.step(Eigen::VectorXd::Zero(3), out);
  CHECK(r2.actor == Actor::fallback);
  CHECK(out.isApprox(vec({-1.0, 0.5})));
  // an unusable fallback: the counterfactual is the last applied action (a hold)
  ScriptedFallback bad = fb;
  bad.status = ActStatus::failed;
  ShieldedController holding(plant, policy_with({0.2, 0.0}), bad,
                             counterfactual_test::CompareWithFallback{});
  holding.step(Eigen::VectorXd::Zero(3), out);
  CHECK(holding.verifier<0>().seen.isApprox(vec({0.0, 0.0})));
}
