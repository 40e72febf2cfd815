// SPDX-License-Identifier: MIT
// ShieldedController: a policy proposes, a compile-time chain of verifiers screens, a fallback
// acts.
#pragma once

#include <array>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>

#include <Eigen/Core>

#include "gridshield/concepts/plant.hpp"
#include "gridshield/concepts/policy.hpp"
#include "gridshield/concepts/verifier.hpp"
#include "gridshield/core/clock.hpp"
#include "gridshield/core/config.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/shield/decision_record.hpp"

namespace gridshield {

/// @brief How often one verifier stage passed, repaired or rejected.
struct StageCounters {
  std::uint64_t pass = 0;
  std::uint64_t repair = 0;
  std::uint64_t reject = 0;
  /// Steps on which this stage was evaluated.
  constexpr std::uint64_t total() const noexcept { return pass + repair + reject; }
};

/// @brief Running counters of a `ShieldedController` (since construction or `reset_counters()`).
///
/// Invariants (tested): `steps == policy_steps + repaired_steps + fallback_steps`;
/// the sum of `fallback_by_reason` is `fallback_steps`; `held_steps <= fallback_steps`;
/// stage `i + 1` is evaluated only on steps where stage `i` accepted, so
/// `stages[i + 1].total() == stages[i].pass + stages[i].repair`.
template <std::size_t NumVerifiers>
struct ShieldCounters {
  std::uint64_t steps = 0;           ///< calls to `step()`
  std::uint64_t policy_steps = 0;    ///< steps where the proposal was applied unchanged
  std::uint64_t repaired_steps = 0;  ///< steps where a repaired proposal was applied
  std::uint64_t fallback_steps = 0;  ///< steps where the fallback (or a hold) acted
  std::uint64_t held_steps = 0;      ///< fallback steps that held the last applied action
  std::array<StageCounters, NumVerifiers> stages{};  ///< per verifier stage, chain order
  /// Fallback steps by `DecisionRecord::fallback_reason`, indexed by the reason's value.
  std::array<std::uint64_t, kReasonCount> fallback_by_reason{};
  /// Repair verdicts by reason, over all stages.
  std::array<std::uint64_t, kReasonCount> repairs_by_reason{};

  /// Share of steps in which the fallback acted, in [0, 1]; 0 before the first step.
  constexpr double intervention_rate() const noexcept {
    return steps == 0 ? 0.0 : static_cast<double>(fallback_steps) / static_cast<double>(steps);
  }
  /// Fallback steps with reason `r`.
  constexpr std::uint64_t fallbacks(Reason r) const noexcept {
    return fallback_by_reason[index_of(r)];
  }
  /// Repairs with reason `r`.
  constexpr std::uint64_t repairs(Reason r) const noexcept {
    return repairs_by_reason[index_of(r)];
  }
  /// Counter slot of a reason; codes at or above `Reason::count` share the last slot.
  static constexpr std::size_t index_of(Reason r) noexcept {
    const auto i = static_cast<std::size_t>(r);
    return i < kReasonCount ? i : kReasonCount - 1;
  }
};

namespace detail {

/// True when every entry of an Eigen vector is finite (an explicit loop, so it does not depend
/// on how Eigen implements allFinite and never allocates).
template <class Derived>
bool all_finite(const Eigen::DenseBase<Derived>& x) noexcept {
  for (Index i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x.derived().coeff(i))) return false;
  }
  return true;
}

template <class T>
concept EigenColumnVector = requires {
  T::SizeAtCompileTime;
  T::ColsAtCompileTime;
  typename T::Scalar;
}
&&(T::ColsAtCompileTime == 1);

// Optional hooks and dimensions a component may publish.
template <class C, class Action>
concept HasOnApplied = requires(C& c, const Action& a) {
  c.on_applied(a);
};
template <class C, class Action>
concept HasNoexceptOnApplied = requires(C& c, const Action& a) {
  { c.on_applied(a) }
  noexcept;
};
template <class C>
concept HasActionDimFn = requires(const C& c) {
  { c.action_dim() } -> std::convertible_to<Index>;
};
template <class C>
concept HasObservationDimFn = requires(const C& c) {
  { c.observation_dim() } -> std::convertible_to<Index>;
};
template <class C>
concept HasStaticActionDim = requires {
  { C::action_dim } -> std::convertible_to<Index>;
};
template <class C>
concept HasStaticObservationDim = requires {
  { C::observation_dim } -> std::convertible_to<Index>;
};
/// A verifier that judges a proposal against the counterfactual (the fallback's action).
template <class V, class P>
concept TakesCounterfactual = requires(V& v, const P& p, const typename P::Observation& o,
                                       typename P::Action& a, const typename P::Action& cf) {
  { v.check(p, o, a, cf) }
  noexcept;
};
/// A verifier that learns from every proposal, also those an earlier stage rejected (it is
/// not asked for a verdict then): `sample(plant, obs, proposal, counterfactual)`, noexcept.
template <class V, class P>
concept SamplesUnreached = requires(V& v, const P& p, const typename P::Observation& o,
                                    const typename P::Action& a, const typename P::Action& cf) {
  { v.sample(p, o, a, cf) }
  noexcept;
};
template <class C>
concept HasName = requires {
  { C::name } -> std::convertible_to<const char*>;
};

/// A component's static dimension agrees with the plant's fixed size (or one of them is
/// dynamic, then the constructor checks at run time).
template <class C, Index Fixed>
constexpr bool static_action_dim_ok() {
  using T = std::remove_cvref_t<C>;
  if constexpr (HasStaticActionDim<T>) {
    return Fixed == Dynamic || static_cast<Index>(T::action_dim) == Dynamic ||
           static_cast<Index>(T::action_dim) == Fixed;
  } else {
    return true;
  }
}
template <class C, Index Fixed>
constexpr bool static_observation_dim_ok() {
  using T = std::remove_cvref_t<C>;
  if constexpr (HasStaticObservationDim<T>) {
    return Fixed == Dynamic || static_cast<Index>(T::observation_dim) == Dynamic ||
           static_cast<Index>(T::observation_dim) == Fixed;
  } else {
    return true;
  }
}

// One concept per numbered requirement, so a failed composition can say which one failed.
template <class P>
concept PlantNamesTypes = requires {
  typename P::Observation;
  typename P::Action;
};
template <class P>
concept PlantObserveOk = requires(const P& cp, typename P::Observation& obs) {
  { cp.observe(obs) }
  noexcept;
};
template <class P>
concept PlantStepOk = requires(P& p, const typename P::Action& a) {
  { p.step(a) }
  noexcept->std::same_as<StepStatus>;
};
template <class P>
concept PlantDimsOk = requires(const P& cp) {
  { cp.action_dim() }
  noexcept->std::convertible_to<Index>;
  { cp.observation_dim() }
  noexcept->std::convertible_to<Index>;
};
template <class P>
concept PlantClampOk = requires(const P& cp, typename P::Action& a) {
  { cp.clamp_action(a) }
  noexcept;
};

template <class Pi, class P>
concept ActCallable = requires(Pi& pi, const typename P::Observation& obs,
                               typename P::Action& out) {
  pi.act(obs, out);
};
template <class Pi, class P>
concept ActNoexcept = requires(Pi& pi, const typename P::Observation& obs,
                               typename P::Action& out) {
  { pi.act(obs, out) }
  noexcept;
};
template <class Pi, class P>
concept ActReturnsStatus = requires(Pi& pi, const typename P::Observation& obs,
                                    typename P::Action& out) {
  { pi.act(obs, out) } -> std::same_as<ActStatus>;
};
template <class Pi>
concept ResetCallable = requires(Pi& pi) {
  pi.reset();
};
template <class Pi>
concept ResetNoexcept = requires(Pi& pi) {
  { pi.reset() }
  noexcept;
};

template <class V, class P>
concept CheckCallable = requires(V& v, const P& plant, const typename P::Observation& obs,
                                 typename P::Action& a) {
  v.check(plant, obs, a);
};
template <class V, class P>
concept CheckNoexcept = requires(V& v, const P& plant, const typename P::Observation& obs,
                                 typename P::Action& a) {
  { v.check(plant, obs, a) }
  noexcept;
};
template <class V, class P>
concept CheckReturnsVerdict = requires(V& v, const P& plant, const typename P::Observation& obs,
                                       typename P::Action& a) {
  { v.check(plant, obs, a) } -> std::same_as<Verdict>;
};

/// Instantiated once per verifier type by a failed composition: one message per requirement.
template <class V, class P>
struct VerifierDiagnostics {
  static_assert(!PlantNamesTypes<P> || CheckCallable<V, P>,
                "gridshield: each Verifier must provide `Verdict check(const Plant&, const "
                "Observation&, Action&) noexcept` (VerifierFor requirement 2: v.check(plant, obs, "
                "action) is not callable)");
  static_assert(!CheckCallable<V, P> || CheckNoexcept<V, P>,
                "gridshield: Verifier::check must be noexcept (VerifierFor requirement 2): the "
                "shield's hot path never throws");
  static_assert(!CheckCallable<V, P> || CheckReturnsVerdict<V, P>,
                "gridshield: Verifier::check must return gridshield::Verdict (VerifierFor "
                "requirement 2), not bool or another type");
  static_assert(HasName<V>,
                "gridshield: each Verifier must name itself with `static constexpr const char* "
                "name = \"...\"` (VerifierFor requirement 3), used in records and logs");
  static constexpr bool value = true;
};

}  // namespace detail

/// @brief True when `P`, `Pi`, `F` and `Vs...` compose into a `ShieldedController`.
template <class P, class Pi, class F, class... Vs>
concept ShieldComposable = Plant<P> && PolicyFor<Pi, P> && FallbackFor<F, P> &&
    (VerifierFor<Vs, P>&&...);

/// @brief The shield: screens a learned policy's proposals through verifiers, in order, and
/// hands over to a deterministic fallback when one rejects.
///
/// This primary template is selected only when the arguments do NOT satisfy the concepts; it
/// exists to turn a failed composition into one readable `static_assert` per unmet numbered
/// requirement (the concept check alone gives a long, nested constraint trace). The working
/// controller is the constrained partial specialisation below.
template <class P, class Policy, class Fallback, class... Verifiers>
class ShieldedController {
  static_assert(detail::PlantNamesTypes<P>,
                "gridshield: the Plant (template argument 1) must name P::Observation and "
                "P::Action, Eigen column vectors (Plant requirement 1)");
  static_assert(!detail::PlantNamesTypes<P> || detail::PlantObserveOk<P>,
                "gridshield: the Plant must provide `void observe(Observation&) const noexcept` "
                "(Plant requirement 2)");
  static_assert(!detail::PlantNamesTypes<P> || detail::PlantStepOk<P>,
                "gridshield: the Plant must provide `StepStatus step(const Action&) noexcept` "
                "(Plant requirement 3: noexcept, returning gridshield::StepStatus)");
  static_assert(detail::PlantDimsOk<P>,
                "gridshield: the Plant must provide `Index action_dim() const noexcept` and "
                "`Index observation_dim() const noexcept` (Plant requirement 4)");
  static_assert(!detail::PlantNamesTypes<P> || detail::PlantClampOk<P>,
                "gridshield: the Plant must provide `void clamp_action(Action&) const noexcept` "
                "(Plant requirement 5), applied to every fallback action");

  static_assert(!detail::PlantNamesTypes<P> || detail::ActCallable<Policy, P>,
                "gridshield: the Policy (template argument 2) must provide `ActStatus act(const "
                "Observation&, Action&) noexcept` (PolicyFor requirement 2: pi.act(obs, out) is "
                "not callable)");
  static_assert(!detail::ActCallable<Policy, P> || detail::ActNoexcept<Policy, P>,
                "gridshield: Policy::act must be noexcept (PolicyFor requirement 2): the shield's "
                "hot path never throws; report failure with a non-OK ActStatus");
  static_assert(!detail::ActCallable<Policy, P> || detail::ActReturnsStatus<Policy, P>,
                "gridshield: Policy::act must return gridshield::ActStatus (PolicyFor "
                "requirement 2), not bool or void");
  static_assert(detail::ResetCallable<Policy>,
                "gridshield: the Policy must provide `void reset() noexcept` (PolicyFor "
                "requirement 3: pi.reset() is not callable)");
  static_assert(!detail::ResetCallable<Policy> || detail::ResetNoexcept<Policy>,
                "gridshield: Policy::reset must be noexcept (PolicyFor requirement 3)");

  static_assert(!detail::PlantNamesTypes<P> || detail::ActCallable<Fallback, P>,
                "gridshield: the Fallback (template argument 3) must provide `ActStatus act(const "
                "Observation&, Action&) noexcept` (FallbackFor requirement 1 via PolicyFor "
                "requirement 2)");
  static_assert(!detail::ActCallable<Fallback, P> || detail::ActNoexcept<Fallback, P>,
                "gridshield: Fallback::act must be noexcept (FallbackFor requirement 1)");
  static_assert(!detail::ActCallable<Fallback, P> || detail::ActReturnsStatus<Fallback, P>,
                "gridshield: Fallback::act must return gridshield::ActStatus (FallbackFor "
                "requirement 1)");
  static_assert(detail::ResetCallable<Fallback> && detail::ResetNoexcept<Fallback>,
                "gridshield: the Fallback must provide `void reset() noexcept` (FallbackFor "
                "requirement 1 via PolicyFor requirement 3)");
  static_assert(detail::DeclaresFallback<std::remove_cvref_t<Fallback>>,
                "gridshield: the Fallback must opt in with `static constexpr bool is_fallback = "
                "true` (FallbackFor requirement 2), promising that its act() is deterministic "
                "and needs no verification; a learned policy cannot be a fallback");
  static_assert((detail::VerifierDiagnostics<Verifiers, P>::value && ... && true));
  static_assert(ShieldComposable<P, Policy, Fallback, Verifiers...>,
                "gridshield: ShieldedController<Plant, Policy, Fallback, Verifiers...> requires "
                "Plant<P>, PolicyFor<Policy, P>, FallbackFor<Fallback, P> and VerifierFor<V, P> "
                "for every verifier; see the messages above for the requirement that failed");
};

/// @brief The shield for plant `P`: `Policy` proposes, `Verifiers...` screen in order,
/// `Fallback` acts on a rejection or failure. All dispatch is static (no virtual calls).
///
/// @tparam P         the plant (held by const reference; it must outlive the controller)
/// @tparam Policy    the proposing policy, held by value; pass `T&` as the template argument
///                   to hold a non-movable policy by reference
/// @tparam Fallback  the deterministic fallback (`is_fallback = true`), held by value
/// @tparam Verifiers the screening stages, evaluated in this order, held by value
///
/// One `step(obs, out)`:
///  1. **Observation check.** A wrong-size or non-finite observation is not shown to the
///     policy or to the fallback (either would fold it into its state: a PID integrator, a DT
///     history). The controller holds the last applied action, clipped with
///     `plant.clamp_action()`; the record says `actor = fallback`, `held_last_action = true`,
///     `fallback_reason = wrong_size` or `non_finite`, `fallback_status = invalid_observation`.
///  2. **Propose.** `policy.act(obs, proposal)` is timed. It fails (the fallback acts) when it
///     returns a non-OK status (`Reason::policy_failure`), overruns the per-step deadline set
///     with `set_deadline_ns` (`Reason::deadline`, `policy_status = deadline_exceeded`; the
///     call is not pre-empted, its late result is discarded), resizes the proposal
///     (`Reason::wrong_size`), or writes NaN/Inf (`Reason::non_finite`).
///  3. **Screen.** The proposal is copied into the final action and each verifier's
///     `check(plant, obs, action)` runs in template order — or `check(plant, obs, action,
///     counterfactual)` when the verifier has it, with the action the fallback would apply this
///     step (clipped by `clamp_action`; the last applied action when the fallback's output is
///     unusable), for verifiers that judge a proposal against what would happen without it
///     (docs/verifiers.md#counterfactual); `pass` goes on, `repair` goes on with
///     the modified action, `reject` stops the chain (`fallback_reason` = the verdict's reason,
///     `rejecting_stage` = its index). A chain that leaves NaN/Inf behind (a faulty repair) is
///     treated as a rejection with `Reason::non_finite`. A stage the chain did not reach that
///     has `sample(plant, obs, proposal, counterfactual)` is shown the policy's proposal
///     without a verdict (a verifier that estimates the policy's law from its proposals, e.g.
///     the modal screen, docs/verifiers.md#modal).
///  4. **Fallback.** `fallback.act(obs, ...)` runs on **every** step with a usable
///     observation (after the policy, before the verifiers, which may compare against it),
///     whether or not its output is used, so its state (integrators, filters)
///     tracks the plant and a hand-over is bumpless. When it must act, its output is clipped
///     with `plant.clamp_action()`; if its status is not OK or its output is non-finite, the
///     last applied action is held (clipped) instead.
///  5. **Hooks.** `policy.on_applied(final)` is called when present and the policy's `act` was
///     called this step; `fallback.on_applied(final)` likewise, every step it was called. The
///     final action is copied to `out`, to `last_applied()`, and counters are updated.
///
/// Policy and verifier actions are not passed through `clamp_action` (the verifiers decide
/// about them, and a silent clip would hide a repair from the record); fallback actions are.
///
/// @note `step` is noexcept and allocation-free after construction (tested with a counting
///       `operator new` and `EIGEN_RUNTIME_NO_MALLOC`) provided the components' `act`/`check`
///       are. The one exception is a policy that resizes its output vector: the proposal
///       buffer is resized back at the start of the next step.
/// @note Not thread-safe: one thread steps one controller.
///
/// The controller is itself a `PolicyFor<P>` (`act` = `step`), so shields can be nested.
template <Plant P, PolicyFor<P> Policy, FallbackFor<P> Fallback, VerifierFor<P>... Verifiers>
class ShieldedController<P, Policy, Fallback, Verifiers...> {
 public:
  using PlantType = P;
  using Observation = typename P::Observation;
  using Action = typename P::Action;
  static constexpr std::size_t num_verifiers = sizeof...(Verifiers);
  using Record = DecisionRecord<Action, num_verifiers>;
  using Counters = ShieldCounters<num_verifiers>;

  static_assert(detail::EigenColumnVector<Action>,
                "gridshield: Plant::Action must be an Eigen column vector "
                "(Eigen::Matrix<Scalar, N, 1> or Eigen::VectorXd)");
  static_assert(detail::EigenColumnVector<Observation>,
                "gridshield: Plant::Observation must be an Eigen column vector "
                "(Eigen::Matrix<Scalar, N, 1> or Eigen::VectorXd)");
  static_assert(!detail::HasOnApplied<Policy, Action> ||
                    detail::HasNoexceptOnApplied<Policy, Action>,
                "gridshield: Policy::on_applied(const Action&) is optional, but when present it "
                "must be noexcept (PolicyFor hook 4)");
  static_assert(!detail::HasOnApplied<Fallback, Action> ||
                    detail::HasNoexceptOnApplied<Fallback, Action>,
                "gridshield: Fallback::on_applied(const Action&) is optional, but when present it "
                "must be noexcept (PolicyFor hook 4)");
  static_assert(detail::static_action_dim_ok<Policy, Action::SizeAtCompileTime>(),
                "gridshield: Policy::action_dim does not match the size of Plant::Action");
  static_assert(detail::static_action_dim_ok<Fallback, Action::SizeAtCompileTime>(),
                "gridshield: Fallback::action_dim does not match the size of Plant::Action");
  static_assert((detail::static_action_dim_ok<Verifiers, Action::SizeAtCompileTime>() && ... &&
                 true),
                "gridshield: a Verifier's action_dim does not match the size of Plant::Action");
  static_assert(
      detail::static_observation_dim_ok<Policy, Observation::SizeAtCompileTime>() &&
          detail::static_observation_dim_ok<Fallback, Observation::SizeAtCompileTime>() &&
          (detail::static_observation_dim_ok<Verifiers, Observation::SizeAtCompileTime>() && ... &&
           true),
      "gridshield: a component's observation_dim does not match the size of "
      "Plant::Observation");

  /// @brief Composes the shield and checks every dimension once.
  /// @param[in] plant     the plant; only its const interface is used (`clamp_action`, dims,
  ///                      and by the verifiers); must outlive the controller
  /// @param[in] policy    the proposing policy
  /// @param[in] fallback  the deterministic fallback
  /// @param[in] verifiers the stages, in chain order
  /// @throws ConfigError if the plant reports `action_dim() < 1` or `observation_dim() < 0`, if
  ///         a fixed-size Action/Observation disagrees with the plant's dims, or if a component
  ///         that publishes `action_dim()` / `observation_dim()` (member function or static
  ///         constant) disagrees with the plant; the message names the component.
  ShieldedController(const P& plant, Policy policy, Fallback fallback, Verifiers... verifiers)
      : plant_(&plant),
        policy_(std::forward<Policy>(policy)),
        fallback_(std::move(fallback)),
        verifiers_(std::move(verifiers)...) {
    action_dim_ = static_cast<Index>(plant.action_dim());
    observation_dim_ = static_cast<Index>(plant.observation_dim());
    if (action_dim_ < 1) {
      throw ConfigError("ShieldedController: plant action_dim() = " + std::to_string(action_dim_) +
                        ", expected at least 1");
    }
    if (observation_dim_ < 0) {
      throw ConfigError("ShieldedController: plant observation_dim() = " +
                        std::to_string(observation_dim_) + ", expected at least 0");
    }
    if constexpr (Action::SizeAtCompileTime != Eigen::Dynamic) {
      check_dim("plant", "action_dim()", action_dim_, Action::SizeAtCompileTime,
                "the size of its fixed-size Action type");
    }
    if constexpr (Observation::SizeAtCompileTime != Eigen::Dynamic) {
      check_dim("plant", "observation_dim()", observation_dim_, Observation::SizeAtCompileTime,
                "the size of its fixed-size Observation type");
    }
    check_component_dims(policy_, std::string("policy") + name_suffix<Policy>());
    check_component_dims(fallback_, std::string("fallback") + name_suffix<Fallback>());
    check_verifier_dims(std::index_sequence_for<Verifiers...>{});

    record_.resize(action_dim_);
    record_.verifier_names = verifier_names();
    if constexpr (Action::SizeAtCompileTime == Eigen::Dynamic) {
      fallback_action_.setZero(action_dim_);
      counterfactual_.setZero(action_dim_);
      last_applied_.setZero(action_dim_);
    } else {
      fallback_action_.setZero();
      counterfactual_.setZero();
      last_applied_.setZero();
    }
  }

  /// @brief One control step: propose, screen, fall back if needed (see the class comment).
  /// @param[in]  obs observation, dim `observation_dim()`; may be wrong-size or non-finite
  ///                 (then the last applied action is held)
  /// @param[out] out the action to apply to the plant, dim `action_dim()`; resized if it has
  ///                 another size (an allocation: size it once before the real-time loop)
  /// @return the record of this step (owned by the controller, overwritten by the next step)
  /// @note noexcept; allocation-free once `out` is sized; always leaves `out` finite as long
  ///       as `clamp_action` maps finite actions to finite actions.
  GRIDSHIELD_REALTIME const Record& step(const Observation& obs, Action& out) noexcept {
    Record& r = record_;
    const std::int64_t t_start = now_ns();
    r.start_ns = t_start;
    r.step = step_index_++;
    r.verdicts.fill(Verdict{});
    r.verifier_ns.fill(0);
    r.stages_run = 0;
    r.rejecting_stage = kNoStage;
    r.held_last_action = false;
    r.policy_ns = 0;
    if constexpr (Action::SizeAtCompileTime == Eigen::Dynamic) {
      // Only a policy that resized its output last step makes this allocate.
      if (r.proposal.size() != action_dim_) r.proposal.setZero(action_dim_);
    }

    Reason why = Reason::none;
    bool intervene = false;
    bool repaired = false;
    bool policy_called = false;
    bool fallback_called = false;
    bool fallback_usable = false;
    std::int64_t fallback_ns = 0;

    // 1. The observation must be usable before anyone sees it.
    if (obs.size() != observation_dim_) {
      why = Reason::wrong_size;
      intervene = true;
    } else if (!detail::all_finite(obs)) {
      why = Reason::non_finite;
      intervene = true;
    }

    const bool observation_ok = !intervene;
    if (!observation_ok) {
      r.policy_status = ActStatus::invalid_observation;
    } else {
      // 2. Propose.
      const std::int64_t t_policy = now_ns();
      ActStatus status = policy_.act(obs, r.proposal);
      r.policy_ns = now_ns() - t_policy;
      policy_called = true;
      if (status != ActStatus::ok) {
        why = Reason::policy_failure;
      } else if (deadline_ns_ > 0 && r.policy_ns > deadline_ns_) {
        status = ActStatus::deadline_exceeded;
        why = Reason::deadline;
      } else if (r.proposal.size() != action_dim_) {
        why = Reason::wrong_size;
      } else if (!detail::all_finite(r.proposal)) {
        why = Reason::non_finite;
      }
      r.policy_status = status;
      intervene = why != Reason::none;

      // 4a. The fallback's action (every step: bumpless transfer), and what the plant would
      // receive from it: the counterfactual verifiers may compare against.
      const std::int64_t t_fb = now_ns();
      r.fallback_status = fallback_.act(obs, fallback_action_);
      fallback_called = true;
      fallback_usable = r.fallback_status == ActStatus::ok &&
                        fallback_action_.size() == action_dim_ &&
                        detail::all_finite(fallback_action_);
      if constexpr ((detail::TakesCounterfactual<Verifiers, P> || ...)) {
        counterfactual_ = fallback_usable ? fallback_action_ : last_applied_;
        plant_->clamp_action(counterfactual_);
      }
      fallback_ns = now_ns() - t_fb;

      // 3. Screen, in template order, stopping at the first reject.
      if (!intervene) {
        r.final_action = r.proposal;
        run_chain(std::index_sequence_for<Verifiers...>{}, obs, why, intervene, repaired);
        if (!intervene && !detail::all_finite(r.final_action)) {
          why = Reason::non_finite;
          intervene = true;
        }
      }
    }

    // 4b. The fallback acts when needed (its output was computed in 4a).
    const std::int64_t t_fallback = now_ns();
    if (!observation_ok) r.fallback_status = ActStatus::invalid_observation;
    if (intervene) {
      if (fallback_called && fallback_usable) {
        r.final_action = fallback_action_;
      } else {
        r.final_action = last_applied_;
        r.held_last_action = true;
      }
      plant_->clamp_action(r.final_action);
      if (!detail::all_finite(r.final_action)) {  // a clamp that broke a finite action
        r.final_action = last_applied_;
        r.held_last_action = true;
      }
      r.actor = Actor::fallback;
    } else {
      r.actor = repaired ? Actor::policy_repaired : Actor::policy;
    }
    r.fallback_ns = fallback_ns + (now_ns() - t_fallback);
    r.fallback_reason = intervene ? why : Reason::none;
    if constexpr (Action::SizeAtCompileTime == Eigen::Dynamic) {
      if (fallback_called && fallback_action_.size() != action_dim_) {
        fallback_action_.setZero(action_dim_);  // a fallback that resized its output (a bug)
      }
    }

    // 5. Tell the components what was applied.
    if constexpr (detail::HasOnApplied<Policy, Action>) {
      if (policy_called) policy_.on_applied(r.final_action);
    }
    if constexpr (detail::HasOnApplied<Fallback, Action>) {
      if (fallback_called) fallback_.on_applied(r.final_action);
    }
    last_applied_ = r.final_action;
    if (out.size() != action_dim_) out.resize(action_dim_);
    out = r.final_action;

    ++counters_.steps;
    switch (r.actor) {
      case Actor::policy:
        ++counters_.policy_steps;
        break;
      case Actor::policy_repaired:
        ++counters_.repaired_steps;
        break;
      case Actor::fallback:
        ++counters_.fallback_steps;
        ++counters_.fallback_by_reason[Counters::index_of(r.fallback_reason)];
        if (r.held_last_action) ++counters_.held_steps;
        break;
    }
    r.total_ns = now_ns() - t_start;
    return r;
  }

  /// `PolicyFor` conformance: `step(obs, out)`; always `ActStatus::ok` (the action is safe).
  ActStatus act(const Observation& obs, Action& out) noexcept {
    (void)step(obs, out);
    return ActStatus::ok;
  }

  /// Start of an episode: resets the policy and the fallback, zeroes the held action and the
  /// step index. Counters are kept (see `reset_counters`).
  void reset() noexcept {
    policy_.reset();
    fallback_.reset();
    last_applied_.setZero();
    step_index_ = 0;
  }

  /// Zeroes every counter.
  void reset_counters() noexcept { counters_ = Counters{}; }

  /// @brief Per-step time budget for the policy's `act`, ns; 0 (the default) disables it.
  /// A policy whose `act` takes longer is replaced by the fallback for that step.
  /// @throws ConfigError if `budget_ns < 0`.
  void set_deadline_ns(std::int64_t budget_ns) {
    if (budget_ns < 0) {
      throw ConfigError("ShieldedController: deadline_ns = " + std::to_string(budget_ns) +
                        ", expected >= 0 (0 disables the deadline)");
    }
    deadline_ns_ = budget_ns;
  }
  std::int64_t deadline_ns() const noexcept { return deadline_ns_; }

  /// @brief Sets the action held when the observation is unusable and the fallback cannot act
  /// (default: zeros, i.e. "no change" for incremental actions).
  /// @throws ConfigError on a wrong size or a non-finite entry.
  void set_last_applied(const Action& a) {
    if (a.size() != action_dim_) {
      throw ConfigError("ShieldedController::set_last_applied: action has " +
                        std::to_string(a.size()) + " entries, expected action_dim " +
                        std::to_string(action_dim_));
    }
    if (!detail::all_finite(a)) {
      throw ConfigError("ShieldedController::set_last_applied: action has a non-finite entry");
    }
    last_applied_ = a;
  }

  /// The record of the last step (valid after the first `step`).
  const Record& record() const noexcept { return record_; }
  /// Counters since construction or `reset_counters()`.
  const Counters& counters() const noexcept { return counters_; }
  /// Fallback steps / steps, in [0, 1].
  double intervention_rate() const noexcept { return counters_.intervention_rate(); }
  /// The last action handed out by `step` (or set with `set_last_applied`).
  const Action& last_applied() const noexcept { return last_applied_; }

  Index action_dim() const noexcept { return action_dim_; }
  Index observation_dim() const noexcept { return observation_dim_; }
  const P& plant() const noexcept { return *plant_; }
  std::remove_reference_t<Policy>& policy() noexcept { return policy_; }
  const std::remove_reference_t<Policy>& policy() const noexcept { return policy_; }
  Fallback& fallback() noexcept { return fallback_; }
  const Fallback& fallback() const noexcept { return fallback_; }
  /// Verifier stage `I` (chain order).
  template <std::size_t I>
  auto& verifier() noexcept {
    return std::get<I>(verifiers_);
  }
  template <std::size_t I>
  const auto& verifier() const noexcept {
    return std::get<I>(verifiers_);
  }
  /// Every stage's `V::name`, in chain order.
  static constexpr std::array<const char*, num_verifiers> verifier_names() noexcept {
    return {static_cast<const char*>(Verifiers::name)...};
  }

 private:
  template <std::size_t... I>
  void run_chain(std::index_sequence<I...>, const Observation& obs, Reason& why, bool& intervene,
                 bool& repaired) noexcept {
    // `&&` short-circuits: stages after the first reject are not evaluated. One clock read per
    // stage: a stage's end is the next stage's start (the bookkeeping between is a few ns).
    [[maybe_unused]] std::int64_t t = now_ns();  // unused when the chain is empty
    (void)(run_stage<I>(obs, why, intervene, repaired, t) && ... && true);
    (sample_unreached<I>(obs), ...);
  }

  template <std::size_t I>
  void sample_unreached(const Observation& obs) noexcept {
    using V = std::tuple_element_t<I, std::tuple<Verifiers...>>;
    if constexpr (detail::SamplesUnreached<V, P> &&
                  (detail::TakesCounterfactual<Verifiers, P> || ...)) {
      if (record_.stages_run <= I)
        std::get<I>(verifiers_).sample(*plant_, obs, record_.proposal, counterfactual_);
    }
  }

  template <std::size_t I>
  bool run_stage(const Observation& obs, Reason& why, bool& intervene, bool& repaired,
                 std::int64_t& t) noexcept {
    Record& r = record_;
    auto& ver = std::get<I>(verifiers_);
    Verdict v;
    if constexpr (detail::TakesCounterfactual<std::remove_cvref_t<decltype(ver)>, P>)
      v = ver.check(*plant_, obs, r.final_action, counterfactual_);
    else
      v = ver.check(*plant_, obs, r.final_action);
    const std::int64_t t_end = now_ns();
    r.verifier_ns[I] = t_end - t;
    t = t_end;
    r.verdicts[I] = v;
    r.stages_run = static_cast<std::uint32_t>(I + 1);
    StageCounters& c = counters_.stages[I];
    switch (v.kind) {
      case VerdictKind::pass:
        ++c.pass;
        return true;
      case VerdictKind::repair:
        ++c.repair;
        ++counters_.repairs_by_reason[Counters::index_of(v.reason)];
        repaired = true;
        return true;
      case VerdictKind::reject:
        break;
    }
    ++c.reject;
    why = v.reason;
    intervene = true;
    r.rejecting_stage = static_cast<std::int32_t>(I);
    return false;
  }

  template <class C>
  static std::string name_suffix() {
    using T = std::remove_cvref_t<C>;
    if constexpr (detail::HasName<T>) {
      return std::string(" '") + static_cast<const char*>(T::name) + "'";
    } else {
      return {};
    }
  }

  static void check_dim(const std::string& who, const char* what, Index got, Index expected,
                        const char* against) {
    if (got != expected) {
      throw ConfigError("ShieldedController: " + who + " has " + what + " " + std::to_string(got) +
                        ", but " + against + " is " + std::to_string(expected));
    }
  }

  template <class C>
  void check_component_dims(const C& c, const std::string& who) const {
    using T = std::remove_cvref_t<C>;
    if constexpr (detail::HasActionDimFn<T>) {
      check_dim(who, "action_dim()", static_cast<Index>(c.action_dim()), action_dim_,
                "the plant's action_dim()");
    } else if constexpr (detail::HasStaticActionDim<T>) {
      if (static_cast<Index>(T::action_dim) != Dynamic) {
        check_dim(who, "action_dim", static_cast<Index>(T::action_dim), action_dim_,
                  "the plant's action_dim()");
      }
    }
    if constexpr (detail::HasObservationDimFn<T>) {
      check_dim(who, "observation_dim()", static_cast<Index>(c.observation_dim()), observation_dim_,
                "the plant's observation_dim()");
    } else if constexpr (detail::HasStaticObservationDim<T>) {
      if (static_cast<Index>(T::observation_dim) != Dynamic) {
        check_dim(who, "observation_dim", static_cast<Index>(T::observation_dim), observation_dim_,
                  "the plant's observation_dim()");
      }
    }
  }

  template <std::size_t... I>
  void check_verifier_dims(std::index_sequence<I...>) const {
    (check_component_dims(std::get<I>(verifiers_),
                          "verifier '" +
                              std::string(static_cast<const char*>(
                                  std::tuple_element_t<I, std::tuple<Verifiers...>>::name)) +
                              "' (stage " + std::to_string(I) + ")"),
     ...);
  }

  const P* plant_;
  Policy policy_;
  Fallback fallback_;
  std::tuple<Verifiers...> verifiers_;
  Index action_dim_ = 0;
  Index observation_dim_ = 0;
  std::int64_t deadline_ns_ = 0;
  std::int64_t step_index_ = 0;
  Record record_;
  Action fallback_action_;
  Action counterfactual_;  ///< the fallback's action clipped (or the hold), for the verifiers
  Action last_applied_;
  Counters counters_;
};

/// Deduces `ShieldedController<P, Pi, F, Vs...>` from `ShieldedController(plant, pi, f, vs...)`
/// (components are taken by value; spell the template arguments to hold a policy by reference).
template <class P, class Pi, class F, class... Vs>
ShieldedController(const P&, Pi, F, Vs...) -> ShieldedController<P, Pi, F, Vs...>;

}  // namespace gridshield
