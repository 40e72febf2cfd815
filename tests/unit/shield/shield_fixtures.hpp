// SPDX-License-Identifier: MIT
// Small scripted plants, policies, fallbacks and verifiers for the shield tests.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include <Eigen/Core>

#include "gridshield/core/clock.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"

namespace gs_test {

using gridshield::ActStatus;
using gridshield::Index;
using gridshield::Reason;
using gridshield::StepStatus;
using gridshield::Verdict;
using gridshield::VerdictKind;

/// Plant with `Action`/`Observation` of any Eigen vector type; clamp_action clips each entry
/// to [-limit, limit] and counts its calls.
template <class ActionT = Eigen::VectorXd, class ObservationT = Eigen::VectorXd>
struct BasicPlant {
  using Observation = ObservationT;
  using Action = ActionT;
  Index n_action = 2;
  Index n_observation = 3;
  double limit = 1.0;
  mutable int clamp_calls = 0;
  int steps = 0;

  void observe(Observation& obs) const noexcept { obs.setZero(); }
  StepStatus step(const Action&) noexcept {
    ++steps;
    return StepStatus::ok;
  }
  Index action_dim() const noexcept { return n_action; }
  Index observation_dim() const noexcept { return n_observation; }
  void clamp_action(Action& a) const noexcept {
    ++clamp_calls;
    for (Index i = 0; i < a.size(); ++i) a[i] = std::clamp(a[i], -limit, limit);
  }
};
using ToyPlant = BasicPlant<>;

/// Policy that writes `value` (or NaN/a resize/a busy wait, as scripted) and returns `status`.
struct ScriptedPolicy {
  Eigen::VectorXd value = Eigen::VectorXd::Zero(2);
  ActStatus status = ActStatus::ok;
  bool resize_output = false;  // writes a vector one entry too long
  std::int64_t spin_ns = 0;    // busy-waits this long inside act()
  int acts = 0;
  int resets = 0;
  int applied_calls = 0;
  Eigen::VectorXd last_applied = Eigen::VectorXd::Zero(2);

  template <class Obs, class Act>
  ActStatus act(const Obs&, Act& out) noexcept {
    ++acts;
    if (spin_ns > 0) {
      const std::int64_t until = gridshield::now_ns() + spin_ns;
      while (gridshield::now_ns() < until) {
      }
    }
    if (resize_output) {
      out.setZero(out.size() + 1);
    } else {
      for (Index i = 0; i < out.size(); ++i) out[i] = value[i];
    }
    return status;
  }
  void reset() noexcept { ++resets; }
  template <class Act>
  void on_applied(const Act& a) noexcept {
    ++applied_calls;
    for (Index i = 0; i < a.size(); ++i) last_applied[i] = a[i];
  }
};

/// Deterministic fallback that writes `value` and counts its calls.
struct ScriptedFallback {
  static constexpr bool is_fallback = true;
  Eigen::VectorXd value = Eigen::VectorXd::Constant(2, -0.25);
  ActStatus status = ActStatus::ok;
  int acts = 0;
  int resets = 0;
  int applied_calls = 0;
  Eigen::VectorXd last_applied = Eigen::VectorXd::Zero(2);

  template <class Obs, class Act>
  ActStatus act(const Obs&, Act& out) noexcept {
    ++acts;
    for (Index i = 0; i < out.size(); ++i) out[i] = value[i];
    return status;
  }
  void reset() noexcept { ++resets; }
  template <class Act>
  void on_applied(const Act& a) noexcept {
    ++applied_calls;
    for (Index i = 0; i < a.size(); ++i) last_applied[i] = a[i];
  }
};

/// Largest |a_i| and where it is.
template <class Act>
inline double max_abs(const Act& a, std::int32_t& where) {
  double m = -1.0;
  where = -1;
  for (Index i = 0; i < a.size(); ++i) {
    if (std::abs(a[i]) > m) {
      m = std::abs(a[i]);
      where = static_cast<std::int32_t>(i);
    }
  }
  return m;
}

/// Repairs: clips every entry to [-limit, limit] (Reason::capacity_limit).
struct ClipVerifier {
  static constexpr const char* name = "clip";
  double limit = 0.5;
  int calls = 0;
  template <class P, class Obs, class Act>
  Verdict check(const P&, const Obs&, Act& a) noexcept {
    ++calls;
    std::int32_t where = -1;
    const double m = max_abs(a, where);
    if (m <= limit) return Verdict::pass_with(limit - m, where);
    for (Index i = 0; i < a.size(); ++i) a[i] = std::clamp(a[i], -limit, limit);
    return Verdict::repaired(Reason::capacity_limit, limit - m, where);
  }
};

/// Rejects when any |a_i| > limit, with `why` (Reason::line_overload by default).
struct RejectAbove {
  static constexpr const char* name = "reject_above";
  double limit = 0.8;
  Reason why = Reason::line_overload;
  int calls = 0;
  template <class P, class Obs, class Act>
  Verdict check(const P&, const Obs&, Act& a) noexcept {
    ++calls;
    std::int32_t where = -1;
    const double m = max_abs(a, where);
    if (m > limit) return Verdict::rejected(why, limit - m, where);
    return Verdict::pass_with(limit - m, where);
  }
};

/// Call-order log shared by probes.
struct CallLog {
  std::array<int, 16> ids{};
  int n = 0;
  void add(int id) noexcept {
    if (n < static_cast<int>(ids.size())) ids[static_cast<std::size_t>(n)] = id;
    ++n;
  }
};

/// A stage that logs its id and returns a verdict of kind `kind`.
template <int Id>
struct Probe {
  static constexpr const char* name = "probe";
  CallLog* log = nullptr;
  VerdictKind kind = VerdictKind::pass;
  template <class P, class Obs, class Act>
  Verdict check(const P&, const Obs&, Act&) noexcept {
    if (log) log->add(Id);
    switch (kind) {
      case VerdictKind::pass:
        return Verdict::pass_with(static_cast<double>(Id), Id);
      case VerdictKind::repair:
        return Verdict::repaired(Reason::ramp_limit, Id, Id);
      case VerdictKind::reject:
        return Verdict::rejected(Reason::rocof, -Id, Id);
    }
    return {};
  }
};

}  // namespace gs_test
