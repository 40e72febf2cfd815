// SPDX-License-Identifier: MIT
// Compile-time checks of ShieldedController: which compositions are accepted, and what step() is.
#include <doctest/doctest.h>

#include <type_traits>
#include <utility>

#include <Eigen/Core>

#include "gridshield/shield.hpp"

namespace {
using gridshield::ActStatus;
using gridshield::ShieldComposable;
using gridshield::ShieldedController;
using gridshield::StepStatus;
using gridshield::Verdict;
using Vec = Eigen::VectorXd;

struct Plant {
  using Observation = Vec;
  using Action = Vec;
  void observe(Observation&) const noexcept {}
  StepStatus step(const Action&) noexcept { return StepStatus::ok; }
  gridshield::Index action_dim() const noexcept { return 1; }
  gridshield::Index observation_dim() const noexcept { return 1; }
  void clamp_action(Action&) const noexcept {}
};
struct ShieldThrowingStepPlant : Plant {
  StepStatus step(const Action&) { return StepStatus::ok; }  // not noexcept
};
struct ShieldBoolStepPlant : Plant {
  bool step(const Action&) noexcept { return true; }  // wrong return type
};
struct NoClampPlant {
  using Observation = Vec;
  using Action = Vec;
  void observe(Observation&) const noexcept {}
  StepStatus step(const Action&) noexcept { return StepStatus::ok; }
  gridshield::Index action_dim() const noexcept { return 1; }
  gridshield::Index observation_dim() const noexcept { return 1; }
};

struct Policy {
  ActStatus act(const Vec&, Vec&) noexcept { return ActStatus::ok; }
  void reset() noexcept {}
};
struct ThrowingPolicy {
  ActStatus act(const Vec&, Vec&) { return ActStatus::ok; }  // not noexcept
  void reset() noexcept {}
};
struct BoolPolicy {
  bool act(const Vec&, Vec&) noexcept { return true; }  // wrong return type
  void reset() noexcept {}
};
struct NoResetPolicy {
  ActStatus act(const Vec&, Vec&) noexcept { return ActStatus::ok; }
};
struct Fallback : Policy {
  static constexpr bool is_fallback = true;
};
struct FalseFallback : Policy {
  static constexpr bool is_fallback = false;
};

struct Verifier {
  static constexpr const char* name = "v";
  Verdict check(const Plant&, const Vec&, Vec&) noexcept { return {}; }
};
struct Verifier2 {
  static constexpr const char* name = "w";
  template <class P>
  Verdict check(const P&, const Vec&, Vec&) noexcept {
    return {};
  }
};
struct ThrowingVerifier {
  static constexpr const char* name = "t";
  Verdict check(const Plant&, const Vec&, Vec&) { return {}; }  // not noexcept
};
struct BoolVerifier {
  static constexpr const char* name = "b";
  bool check(const Plant&, const Vec&, Vec&) noexcept { return true; }  // wrong return type
};
struct ShieldNamelessVerifier {
  Verdict check(const Plant&, const Vec&, Vec&) noexcept { return {}; }
};
}  // namespace

// Accepted compositions: zero, one and several verifiers.
static_assert(ShieldComposable<Plant, Policy, Fallback>);
static_assert(ShieldComposable<Plant, Policy, Fallback, Verifier>);
static_assert(ShieldComposable<Plant, Policy, Fallback, Verifier, Verifier2, Verifier>);
static_assert(ShieldComposable<Plant, Policy&, Fallback, Verifier>, "a policy held by reference");
static_assert(ShieldComposable<Plant, Fallback, Fallback>, "a fallback may also propose");

// Rejected: every hot-path call must be noexcept and return the exact status type.
static_assert(!ShieldComposable<ShieldThrowingStepPlant, Policy, Fallback>, "plant step may throw");
static_assert(!ShieldComposable<ShieldBoolStepPlant, Policy, Fallback>, "plant step returns bool");
static_assert(!ShieldComposable<NoClampPlant, Policy, Fallback>, "plant cannot clamp");
static_assert(!ShieldComposable<Plant, ThrowingPolicy, Fallback>, "policy act may throw");
static_assert(!ShieldComposable<Plant, BoolPolicy, Fallback>, "policy act returns bool");
static_assert(!ShieldComposable<Plant, NoResetPolicy, Fallback>, "policy without reset");
static_assert(!ShieldComposable<Plant, Policy, Policy>, "a fallback must opt in");
static_assert(!ShieldComposable<Plant, Policy, FalseFallback>, "is_fallback = false");
static_assert(!ShieldComposable<Plant, Policy, Fallback, ThrowingVerifier>, "check may throw");
static_assert(!ShieldComposable<Plant, Policy, Fallback, BoolVerifier>, "check returns bool");
static_assert(!ShieldComposable<Plant, Policy, Fallback, Verifier, ShieldNamelessVerifier>,
              "one bad verifier anywhere in the chain rejects the composition");

// What the controller promises.
using Shield = ShieldedController<Plant, Policy, Fallback, Verifier, Verifier2>;
static_assert(Shield::num_verifiers == 2);
static_assert(std::is_same_v<Shield::Record, gridshield::DecisionRecord<Vec, 2>>);
static_assert(std::is_same_v<decltype(std::declval<Shield&>().step(std::declval<const Vec&>(),
                                                                   std::declval<Vec&>())),
                             const Shield::Record&>,
              "step returns a reference to the controller's record");
static_assert(noexcept(std::declval<Shield&>().step(std::declval<const Vec&>(),
                                                    std::declval<Vec&>())),
              "step is noexcept");
static_assert(gridshield::PolicyFor<Shield, Plant>, "a shield is itself a policy (nesting)");
static_assert(!gridshield::FallbackFor<Shield, Plant>, "but not a fallback");
static_assert(Shield::verifier_names()[1][0] == 'w', "stage names are compile-time constants");
static_assert(std::is_same_v<decltype(ShieldedController(std::declval<const Plant&>(), Policy{},
                                                         Fallback{}, Verifier{})),
                             ShieldedController<Plant, Policy, Fallback, Verifier>>,
              "class template argument deduction from the components");

TEST_CASE("ShieldedController: composition is decided at compile time") {
  CHECK(true);
}
