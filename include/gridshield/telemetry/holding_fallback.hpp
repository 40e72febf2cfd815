// SPDX-License-Identifier: MIT
// HoldingFallback: the documented safe behaviour on stale or non-finite telemetry (hold, then fall
// back).
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>

#include <Eigen/Core>

#include "gridshield/concepts/plant.hpp"
#include "gridshield/concepts/policy.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/telemetry/observation_guard.hpp"

namespace gridshield::telemetry {

/// @brief What HoldingFallback does once the hold budget is spent and the fault persists.
enum class AfterHold : std::uint8_t {
  run_fallback,  ///< run the wrapped fallback on the sanitised observation (default)
  keep_holding,  ///< keep the dispatch frozen until the telemetry recovers
};

/// @brief Parameters of a HoldingFallback.
struct HoldingConfig {
  GuardConfig guard{};
  /// M: consecutive faulty steps during which the last applied dispatch is held (10 = 1 s
  /// at 0.1 s per step). 0 disables holding.
  Index hold_steps = 10;
  AfterHold after_hold = AfterHold::run_fallback;
};

/// @brief How HoldingFallback produced its last action.
enum class HoldMode : std::uint8_t {
  normal,     ///< clean observation: the wrapped fallback acted on it
  holding,    ///< faulty observation: the last applied dispatch was repeated
  sanitised,  ///< faulty beyond the hold budget: the fallback acted on a sanitised observation
};

/// @brief Wraps a fallback `F` for plant `P` with the safe behaviour on bad telemetry.
///
/// Documented behaviour, step by step (the guard is an ObservationGuard of its own, updated
/// once per `act`, with the same configuration as the GuardVerifier it is paired with):
///  1. clean observation: the wrapped fallback acts on it as usual;
///  2. non-finite or stale observation, for the first M = hold_steps consecutive steps:
///     the action is the last dispatch the plant actually received (told by `on_applied`):
///     setpoints do not move on data that cannot be trusted, and primary (governor) response
///     keeps acting locally. The wrapped fallback is not called, so its integrators do not
///     absorb NaN or a frozen error, and the hand-back is bumpless;
///  3. fault lasting longer than M steps: with AfterHold::run_fallback the wrapped fallback
///     acts on a sanitised copy of the observation in which every non-finite entry is
///     replaced by its last finite value (0 if none was ever seen); with
///     AfterHold::keep_holding the dispatch stays frozen until the telemetry recovers;
///  4. before any action was applied (first step of an episode), there is nothing to hold and
///     step 3 applies at once.
/// The shield clips every fallback action with Plant::clamp_action, so ramp and capacity
/// limits hold in every mode.
/// @note act(), on_applied(), reset() are noexcept and allocation-free.
template <Plant P, class F>
requires FallbackFor<std::remove_cvref_t<F>, P>
class HoldingFallback {
 public:
  using Inner = std::remove_cvref_t<F>;
  using Observation = typename P::Observation;
  using Action = typename P::Action;
  static constexpr bool is_fallback = true;

  /// @param[in] fallback the wrapped fallback (moved in, or bound by reference when F is X&)
  /// @param[in] observation_dim, action_dim the plant's sizes
  /// @throws ConfigError for hold_steps < 0 or a bad guard configuration
  HoldingFallback(F fallback, Index observation_dim, Index action_dim, HoldingConfig config)
      : inner_(std::forward<F>(fallback)), cfg_(config), guard_(observation_dim, config.guard) {
    if (config.hold_steps < 0) {
      throw ConfigError("telemetry::HoldingFallback: hold_steps must be >= 0, got " +
                        std::to_string(config.hold_steps));
    }
    if (action_dim < 1) {
      throw ConfigError("telemetry::HoldingFallback: action_dim must be >= 1, got " +
                        std::to_string(action_dim));
    }
    if constexpr (Observation::SizeAtCompileTime == Eigen::Dynamic)
      sanitised_.resize(observation_dim);
    if constexpr (Action::SizeAtCompileTime == Eigen::Dynamic) last_applied_.resize(action_dim);
    last_good_.setZero(observation_dim);
    last_applied_.setZero();
  }

  ActStatus act(const Observation& obs, Action& out) noexcept {
    last_status_ = guard_.update(obs);
    if (last_status_.ok()) {
      last_good_ = obs.template cast<double>();
      mode_ = HoldMode::normal;
      return inner_.act(obs, out);
    }
    const bool can_hold = has_applied_ && (last_status_.fault_steps <= cfg_.hold_steps ||
                                           cfg_.after_hold == AfterHold::keep_holding);
    if (can_hold) {
      out = last_applied_;
      mode_ = HoldMode::holding;
      return ActStatus::ok;
    }
    for (Index i = 0; i < sanitised_.size(); ++i) {
      const double v = static_cast<double>(obs[i]);
      sanitised_[i] =
          static_cast<typename Observation::Scalar>(std::isfinite(v) ? v : last_good_[i]);
    }
    mode_ = HoldMode::sanitised;
    return inner_.act(sanitised_, out);
  }

  /// The dispatch the plant received this step (the shield calls this after its decision).
  void on_applied(const Action& applied) noexcept {
    last_applied_ = applied;
    has_applied_ = true;
    if constexpr (requires(Inner & f) { f.on_applied(applied); }) inner_.on_applied(applied);
  }

  void reset() noexcept {
    inner_.reset();
    guard_.reset();
    last_good_.setZero();
    has_applied_ = false;
    mode_ = HoldMode::normal;
    last_status_ = {};
  }

  /// How the last action was produced, and what the guard found.
  HoldMode mode() const noexcept { return mode_; }
  const GuardStatus& last_status() const noexcept { return last_status_; }
  Inner& inner() noexcept { return inner_; }

 private:
  F inner_;
  HoldingConfig cfg_;
  ObservationGuard guard_;
  Observation sanitised_;
  VecX last_good_;
  Action last_applied_;
  GuardStatus last_status_{};
  HoldMode mode_ = HoldMode::normal;
  bool has_applied_ = false;
};

}  // namespace gridshield::telemetry
