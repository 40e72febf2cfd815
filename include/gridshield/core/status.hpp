// SPDX-License-Identifier: MIT
// Status values of the hot path: StepStatus (plants), ActStatus (policies), Verdict (verifiers).
#pragma once

#include <cstdint>
#include <string_view>

namespace gridshield {

/// @brief Outcome of `Plant::step`. A failed solve is a status, never an exception.
enum class [[nodiscard]] StepStatus : std::uint8_t{
    ok = 0,
    not_converged,   ///< the plant's solver did not converge this step; state held at last good
    invalid_action,  ///< the action had the wrong size or a non-finite entry; nothing applied
    islanded,        ///< the step succeeded but the network split into islands
    failed,          ///< any other failure; the plant must be reset before further use
};

/// @brief Outcome of `Policy::act`.
enum class [[nodiscard]] ActStatus : std::uint8_t{
    ok = 0,
    invalid_observation,  ///< NaN/Inf or out-of-range values in the observation
    non_finite_output,    ///< the policy produced NaN/Inf
    not_ready,            ///< e.g. a history buffer that is not yet filled and no default
    deadline_exceeded,    ///< the policy overran its time budget (set by the controller)
    failed,
};

/// @brief What a verifier decided about a proposal.
enum class VerdictKind : std::uint8_t {
  pass = 0,  ///< the proposal is acceptable as it is
  repair,    ///< the verifier modified the proposal in place (e.g. clipped it) and accepts it
  reject,    ///< the proposal is unsafe; the fallback must act
};

/// @brief Why a verifier repaired or rejected. Codes below `user_first` are the library's;
/// user verifiers may use `user_first` .. `count - 1` (cast from an integer).
enum class Reason : std::uint8_t {
  none = 0,
  non_finite,         ///< NaN/Inf in the proposal or the observation
  wrong_size,         ///< proposal of the wrong dimension
  ramp_limit,         ///< a unit's change exceeded its ramp budget
  capacity_limit,     ///< a unit's setpoint left [Pmin, Pmax]
  line_overload,      ///< a predicted branch flow exceeds rating minus margin
  voltage_low,        ///< a predicted bus voltage below its lower limit
  voltage_high,       ///< a predicted bus voltage above its upper limit
  frequency_nadir,    ///< the predicted frequency nadir is below the UFLS threshold
  rocof,              ///< the predicted |ROCOF| exceeds its limit
  damping,            ///< a predicted mode is damped below the floor
  stale_input,        ///< the observation is stale (telemetry fault)
  deadline,           ///< the policy overran its deadline
  policy_failure,     ///< the policy returned a non-OK status
  line_worsening,     ///< a branch outside its normal band would worsen beyond materiality/budget
  voltage_worsening,  ///< a bus outside its normal band would worsen beyond materiality/budget
  /// the predicted frequency is worse than the counterfactual's beyond the certified error
  frequency_worsening,
  user_first = 32,
  count = 64,
};

/// Number of distinct reason codes, the size of per-reason counter arrays.
inline constexpr std::size_t kReasonCount = static_cast<std::size_t>(Reason::count);

/// @brief The library's name of a reason code, stable for logs ("line_overload").
constexpr std::string_view to_string(Reason r) noexcept {
  switch (r) {
    case Reason::none:
      return "none";
    case Reason::non_finite:
      return "non_finite";
    case Reason::wrong_size:
      return "wrong_size";
    case Reason::ramp_limit:
      return "ramp_limit";
    case Reason::capacity_limit:
      return "capacity_limit";
    case Reason::line_overload:
      return "line_overload";
    case Reason::voltage_low:
      return "voltage_low";
    case Reason::voltage_high:
      return "voltage_high";
    case Reason::frequency_nadir:
      return "frequency_nadir";
    case Reason::rocof:
      return "rocof";
    case Reason::damping:
      return "damping";
    case Reason::stale_input:
      return "stale_input";
    case Reason::deadline:
      return "deadline";
    case Reason::policy_failure:
      return "policy_failure";
    case Reason::line_worsening:
      return "line_worsening";
    case Reason::voltage_worsening:
      return "voltage_worsening";
    case Reason::frequency_worsening:
      return "frequency_worsening";

    default:
      return static_cast<std::uint8_t>(r) >= static_cast<std::uint8_t>(Reason::user_first)
                 ? "user"
                 : "unknown";
  }
}

constexpr std::string_view to_string(VerdictKind k) noexcept {
  switch (k) {
    case VerdictKind::pass:
      return "pass";
    case VerdictKind::repair:
      return "repair";
    case VerdictKind::reject:
      return "reject";
  }
  return "unknown";
}

constexpr std::string_view to_string(StepStatus s) noexcept {
  switch (s) {
    case StepStatus::ok:
      return "ok";
    case StepStatus::not_converged:
      return "not_converged";
    case StepStatus::invalid_action:
      return "invalid_action";
    case StepStatus::islanded:
      return "islanded";
    case StepStatus::failed:
      return "failed";
  }
  return "unknown";
}

constexpr std::string_view to_string(ActStatus s) noexcept {
  switch (s) {
    case ActStatus::ok:
      return "ok";
    case ActStatus::invalid_observation:
      return "invalid_observation";
    case ActStatus::non_finite_output:
      return "non_finite_output";
    case ActStatus::not_ready:
      return "not_ready";
    case ActStatus::deadline_exceeded:
      return "deadline_exceeded";
    case ActStatus::failed:
      return "failed";
  }
  return "unknown";
}

/// @brief A verifier's decision: kind, reason, and where it binds.
///
/// `margin` is in the verifier's natural unit (MW of headroom on the binding line, Hz above
/// the UFLS threshold...); negative means violated. `element` is the index of the binding
/// line, bus or unit (-1 when none).
struct Verdict {
  VerdictKind kind = VerdictKind::pass;
  Reason reason = Reason::none;
  double margin = 0.0;
  std::int32_t element = -1;

  static constexpr Verdict pass_with(double margin, std::int32_t element = -1) noexcept {
    return {VerdictKind::pass, Reason::none, margin, element};
  }
  static constexpr Verdict repaired(Reason why, double margin = 0.0,
                                    std::int32_t element = -1) noexcept {
    return {VerdictKind::repair, why, margin, element};
  }
  static constexpr Verdict rejected(Reason why, double margin = 0.0,
                                    std::int32_t element = -1) noexcept {
    return {VerdictKind::reject, why, margin, element};
  }
  constexpr bool accepted() const noexcept { return kind != VerdictKind::reject; }
};

}  // namespace gridshield
