// SPDX-License-Identifier: MIT
// Compile-time checks that the core concepts accept conforming types and reject others.
#include <doctest/doctest.h>

#include <Eigen/Core>

#include "gridshield/concepts/plant.hpp"
#include "gridshield/concepts/policy.hpp"
#include "gridshield/concepts/verifier.hpp"

namespace {
using gridshield::ActStatus;
using gridshield::StepStatus;
using gridshield::Verdict;

struct GoodPlant {
  using Observation = Eigen::VectorXd;
  using Action = Eigen::VectorXd;
  void observe(Observation&) const noexcept {}
  StepStatus step(const Action&) noexcept { return StepStatus::ok; }
  gridshield::Index action_dim() const noexcept { return 1; }
  gridshield::Index observation_dim() const noexcept { return 1; }
  void clamp_action(Action&) const noexcept {}
};
struct ThrowingStepPlant : GoodPlant {
  StepStatus step(const Action&) { return StepStatus::ok; }  // not noexcept
};
struct BoolStepPlant : GoodPlant {
  bool step(const Action&) noexcept { return true; }  // wrong return type
};
struct GoodPolicy {
  ActStatus act(const Eigen::VectorXd&, Eigen::VectorXd&) noexcept { return ActStatus::ok; }
  void reset() noexcept {}
};
struct GoodFallback : GoodPolicy {
  static constexpr bool is_fallback = true;
};
struct GoodVerifier {
  static constexpr const char* name = "good";
  Verdict check(const GoodPlant&, const Eigen::VectorXd&, Eigen::VectorXd&) noexcept { return {}; }
};
struct NamelessVerifier {
  Verdict check(const GoodPlant&, const Eigen::VectorXd&, Eigen::VectorXd&) noexcept { return {}; }
};
}  // namespace

static_assert(gridshield::Plant<GoodPlant>);
static_assert(!gridshield::Plant<ThrowingStepPlant>, "a step that may throw is rejected");
static_assert(!gridshield::Plant<BoolStepPlant>, "a step returning bool is rejected");
static_assert(gridshield::PolicyFor<GoodPolicy, GoodPlant>);
static_assert(!gridshield::FallbackFor<GoodPolicy, GoodPlant>, "fallbacks must opt in");
static_assert(gridshield::FallbackFor<GoodFallback, GoodPlant>);
static_assert(gridshield::VerifierFor<GoodVerifier, GoodPlant>);
static_assert(!gridshield::VerifierFor<NamelessVerifier, GoodPlant>, "a verifier needs a name");

TEST_CASE("core concepts: conformance is decided at compile time") {
  CHECK(true);
}
