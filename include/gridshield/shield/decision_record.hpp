// SPDX-License-Identifier: MIT
// DecisionRecord: what the shield decided in one step, why, and how long each stage took.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include <Eigen/Core>

#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"

namespace gridshield {

/// @brief Who produced the action the plant received in one step.
enum class Actor : std::uint8_t {
  policy = 0,       ///< the policy's proposal passed every verifier unchanged
  policy_repaired,  ///< the policy's proposal, modified by at least one verifier (e.g. clipped)
  fallback,         ///< the fallback's action (clipped by `Plant::clamp_action`), or a hold
};

/// The library's name of an actor, stable for logs ("policy_repaired").
constexpr std::string_view to_string(Actor a) noexcept {
  switch (a) {
    case Actor::policy:
      return "policy";
    case Actor::policy_repaired:
      return "policy_repaired";
    case Actor::fallback:
      return "fallback";
  }
  return "unknown";
}

/// Sentinel for `DecisionRecord::rejecting_stage` when no verifier rejected.
inline constexpr std::int32_t kNoStage = -1;

/// @brief One step of a `ShieldedController`, filled in place by `step()`.
///
/// @tparam Action       the plant's action type (an Eigen column vector, fixed or dynamic)
/// @tparam NumVerifiers number of verifier stages in the chain (may be 0)
///
/// Build one with `DecisionRecord(action_dim)` (or let the controller own it): every buffer is
/// sized there, so copying one record into another of the same dimension never allocates,
/// which is what the audit log's ring buffer relies on.
///
/// Reading a record:
///  * `stages_run` verifiers were evaluated, in chain order; stage `i < stages_run` has
///    `verdicts[i]` and `verifier_ns[i]`; later stages were skipped (the chain stops at the
///    first reject, or was never entered) and hold a default `Verdict` and 0 ns.
///  * `actor == fallback` exactly when `fallback_reason != Reason::none` (provided verifiers
///    give a reason when they reject, as they should). The reason is the rejecting stage's
///    reason, or `non_finite` / `wrong_size` for a bad observation or proposal,
///    `policy_failure` for a non-OK `ActStatus`, `deadline` for an overrun.
///  * `fallback_status` and `fallback_ns` are filled every step, because the fallback runs
///    every step with a usable observation (bumpless transfer), whether or not its action is
///    used.
template <class Action, std::size_t NumVerifiers>
struct DecisionRecord {
  static constexpr std::size_t num_verifiers = NumVerifiers;

  /// Index of this step since construction or the last `reset()` of the controller (0-based).
  std::int64_t step = -1;
  /// `now_ns()` (steady clock, ns) when the step began; for ordering and gaps, not wall time.
  std::int64_t start_ns = 0;

  /// The policy's proposal exactly as it wrote it (before any repair), dim `action_dim`.
  /// Unchanged from the previous step when the policy was not called (bad observation).
  Action proposal;
  /// The action handed to the plant this step, dim `action_dim`.
  Action final_action;

  /// Per verifier stage, in chain order: its verdict (kind, reason, margin, element).
  std::array<Verdict, NumVerifiers> verdicts{};
  /// Per verifier stage: wall time of its `check`, ns (0 for a skipped stage).
  std::array<std::int64_t, NumVerifiers> verifier_ns{};
  /// Per verifier stage: its `V::name`, pointing at static storage (set by the controller).
  std::array<const char*, NumVerifiers> verifier_names{};
  /// How many stages were evaluated this step (0 .. NumVerifiers).
  std::uint32_t stages_run = 0;

  /// Who produced `final_action`.
  Actor actor = Actor::policy;
  /// What the policy's `act` returned; `deadline_exceeded` when it overran the time budget
  /// (set by the controller); `invalid_observation` when it was not called because the
  /// observation was non-finite or of the wrong size.
  ActStatus policy_status = ActStatus::ok;
  /// Why the fallback acted (`Reason::none` when it did not).
  Reason fallback_reason = Reason::none;
  /// Index of the stage that rejected, or `kNoStage` (policy failure, bad input, no reject).
  std::int32_t rejecting_stage = kNoStage;
  /// What the fallback's `act` returned this step (it is called on every step with a usable
  /// observation); `invalid_observation` when it was not called because the observation was
  /// non-finite or of the wrong size.
  ActStatus fallback_status = ActStatus::ok;
  /// True when the fallback was needed but its own output was unusable (non-OK status or
  /// non-finite), so the controller held the last applied action (clamped) instead.
  bool held_last_action = false;

  /// Wall time of the policy's `act`, ns (0 when it was not called).
  std::int64_t policy_ns = 0;
  /// Wall time of the fallback's `act` plus, when used, `clamp_action`, ns.
  std::int64_t fallback_ns = 0;
  /// Wall time of the whole `step()`, ns, including bookkeeping and the `on_applied` hooks.
  std::int64_t total_ns = 0;

  DecisionRecord() = default;

  /// Preallocates both action buffers to `action_dim` entries (zeroed).
  explicit DecisionRecord(Index action_dim) { resize(action_dim); }

  /// Sizes both action buffers (zeroed). Allocates for dynamic-size actions: call at set-up.
  void resize(Index action_dim) {
    if constexpr (Action::SizeAtCompileTime == Eigen::Dynamic) {
      proposal.setZero(action_dim);
      final_action.setZero(action_dim);
    } else {
      proposal.setZero();
      final_action.setZero();
    }
  }

  /// The action dimension the buffers were sized for.
  Index action_dim() const noexcept { return final_action.size(); }

  /// True when the fallback (or a hold) produced the final action.
  bool intervened() const noexcept { return actor == Actor::fallback; }
};

}  // namespace gridshield
