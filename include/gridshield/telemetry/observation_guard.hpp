// SPDX-License-Identifier: MIT
// Detection of stale and non-finite telemetry: ObservationGuard and the verifier built on it.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "gridshield/concepts/plant.hpp"
#include "gridshield/core/config.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/telemetry/faults.hpp"

namespace gridshield::telemetry {

/// @brief When a frozen feed counts as stale.
enum class StaleRule : std::uint8_t {
  all_channels,  ///< every monitored channel unchanged for N updates (the whole feed hung)
  any_channel,   ///< any monitored channel unchanged for N updates (one RTU hung)
};

/// @brief Parameters of an ObservationGuard.
struct GuardConfig {
  /// N: a channel whose value has not changed (|Δ| ≤ tolerance) for this many consecutive
  /// updates is frozen. At 0.1 s per step, the default 5 is half a second.
  Index frozen_steps = 5;
  StaleRule rule = StaleRule::all_channels;
  /// Channels watched for staleness (non-finite values are detected on every channel).
  ChannelRange stale_channels{};
  /// Largest change still counted as "unchanged", in the channels' own units (0: bit-equal).
  double tolerance = 0.0;
};

/// @brief What ObservationGuard::update found.
struct GuardStatus {
  Reason reason = Reason::none;  ///< none, non_finite or stale_input
  std::int32_t element = -1;     ///< first offending channel (-1 when none)
  /// Consecutive faulty updates up to and including this one (0 when this one is clean).
  std::int64_t fault_steps = 0;
  /// Updates left before the watched channels would count as stale (≥ 1 when clean).
  std::int64_t stale_headroom = 0;
  constexpr bool ok() const noexcept { return reason == Reason::none; }
};

/// @brief Detects non-finite entries and frozen channels in a stream of observations.
///
/// Call `update(obs)` once per control step. An observation is faulty if any entry is NaN or
/// ±Inf (Reason::non_finite, the first such channel), else if the watched channels have been
/// frozen for `frozen_steps` consecutive updates under the configured rule
/// (Reason::stale_input). A non-finite value does not enter the staleness history, so a NaN
/// burst neither resets nor extends a frozen count.
///
/// Limitation (documented, by design): a noise-free simulation sitting exactly at an
/// equilibrium produces bit-identical observations, which no detector can tell from a hung
/// feed; with StaleRule::all_channels and tolerance 0 it is flagged after N steps. Real
/// telemetry always carries measurement noise; in simulation, add GaussianNoise or watch
/// only channels that move (e.g. f_coi and ACE).
/// @note update() is noexcept and allocation-free (buffers sized at construction).
class ObservationGuard {
 public:
  /// @param[in] observation_dim size of the observations to come
  /// @throws ConfigError for frozen_steps < 1, a negative or non-finite tolerance, or a
  ///         channel range that does not fit
  ObservationGuard(Index observation_dim, GuardConfig config)
      : cfg_(config), dim_(observation_dim) {
    if (observation_dim < 1) {
      throw ConfigError("telemetry::ObservationGuard: observation_dim must be >= 1, got " +
                        std::to_string(observation_dim));
    }
    if (config.frozen_steps < 1) {
      throw ConfigError("telemetry::ObservationGuard: frozen_steps must be >= 1, got " +
                        std::to_string(config.frozen_steps));
    }
    if (!(config.tolerance >= 0.0) || !std::isfinite(config.tolerance)) {
      throw ConfigError("telemetry::ObservationGuard: tolerance must be finite and >= 0");
    }
    detail::check_range(config.stale_channels, observation_dim, "ObservationGuard");
    const Index n = config.stale_channels.size(observation_dim);
    last_.resize(n);
    unchanged_.assign(static_cast<std::size_t>(n), 0);
    reset();
  }

  /// Forget the history (start of an episode).
  void reset() noexcept {
    has_last_ = false;
    fault_steps_ = 0;
    all_unchanged_ = 0;
    for (auto& c : unchanged_) c = 0;
  }

  /// Screens one observation (`observation_dim()` values) and advances the history.
  template <class Derived>
  GuardStatus update(const Eigen::MatrixBase<Derived>& obs) noexcept {
    GRIDSHIELD_ASSERT(obs.size() == dim_);
    GuardStatus st;
    for (Index i = 0; i < dim_; ++i) {
      if (!std::isfinite(static_cast<double>(obs[i]))) {
        st.reason = Reason::non_finite;
        st.element = static_cast<std::int32_t>(i);
        break;
      }
    }
    const Index first = cfg_.stale_channels.first;
    const Index n = last_.size();
    std::int64_t worst_unchanged = 0;
    std::int32_t worst_element = -1;
    bool all_same = has_last_ && n > 0;
    for (Index i = 0; i < n; ++i) {
      const double v = static_cast<double>(obs[first + i]);
      if (!std::isfinite(v)) {
        all_same = false;  // a NaN is not "the same value again"
        continue;
      }
      auto& count = unchanged_[static_cast<std::size_t>(i)];
      if (has_last_ && std::abs(v - last_[i]) <= cfg_.tolerance) {
        ++count;
      } else {
        count = 0;
        all_same = false;
      }
      last_[i] = v;
      if (count > worst_unchanged) {
        worst_unchanged = count;
        worst_element = static_cast<std::int32_t>(first + i);
      }
    }
    if (n > 0) has_last_ = true;
    all_unchanged_ = all_same ? all_unchanged_ + 1 : 0;

    const std::int64_t frozen_for =
        cfg_.rule == StaleRule::all_channels ? all_unchanged_ : worst_unchanged;
    if (st.reason == Reason::none && frozen_for >= cfg_.frozen_steps) {
      st.reason = Reason::stale_input;
      st.element =
          cfg_.rule == StaleRule::all_channels ? static_cast<std::int32_t>(first) : worst_element;
    }
    st.stale_headroom = cfg_.frozen_steps - frozen_for;
    fault_steps_ = st.ok() ? 0 : fault_steps_ + 1;
    st.fault_steps = fault_steps_;
    return st;
  }

  Index observation_dim() const noexcept { return dim_; }
  const GuardConfig& config() const noexcept { return cfg_; }

 private:
  GuardConfig cfg_;
  Index dim_;
  VecX last_;                            // last finite value of each watched channel
  std::vector<std::int64_t> unchanged_;  // consecutive unchanged updates per watched channel
  std::int64_t all_unchanged_ = 0;
  std::int64_t fault_steps_ = 0;
  bool has_last_ = false;
};

/// @brief A verifier stage that rejects any proposal made from a non-finite or stale
/// observation (Reason::non_finite / Reason::stale_input), so the fallback acts.
///
/// Put it first in the chain: its history advances once per `check`, and the shield calls
/// the first stage on every step. Verdict margin: on a pass, the updates left before the
/// feed would count as stale; on a reject, minus the consecutive faulty steps.
/// Pair it with HoldingFallback, which says what the fallback does with such an observation.
template <Plant P>
class GuardVerifier {
 public:
  static constexpr const char* name = "telemetry_guard";

  GuardVerifier(Index observation_dim, GuardConfig config) : guard_(observation_dim, config) {}

  Verdict check(const P& /*plant*/, const typename P::Observation& obs,
                typename P::Action& /*action*/) noexcept {
    const GuardStatus st = guard_.update(obs);
    if (st.ok()) return Verdict::pass_with(static_cast<double>(st.stale_headroom));
    return Verdict::rejected(st.reason, -static_cast<double>(st.fault_steps), st.element);
  }

  void reset() noexcept { guard_.reset(); }
  const ObservationGuard& guard() const noexcept { return guard_; }

 private:
  ObservationGuard guard_;
};

}  // namespace gridshield::telemetry
