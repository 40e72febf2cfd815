// SPDX-License-Identifier: MIT
// Telemetry faults: delay, Gaussian noise, dropped, stale and NaN measurements on an observation.
#pragma once

#include <concepts>
#include <cstdint>
#include <limits>
#include <string>

#include <Eigen/Core>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/telemetry/detail/rng.hpp"

namespace gridshield::telemetry {

/// @brief A contiguous block of observation channels, `[first, first + count)`.
/// `count < 0` means "to the end of the observation". The default is every channel.
/// For the NPCC plant the channel order is docs/observation.md#layout (V 0..139, θ 140..279, f_coi
/// 280, P_branch 281..513, P_gen 514..561, P_load 562..701, ACE 702..707).
struct ChannelRange {
  Index first = 0;
  Index count = -1;

  /// Number of channels covered in an observation of `dim` values.
  constexpr Index size(Index dim) const noexcept { return count < 0 ? dim - first : count; }
};

namespace detail {
/// Validates `r` against an observation of `dim` values; throws ConfigError naming `who`.
inline void check_range(const ChannelRange& r, Index dim, const char* who) {
  if (r.first < 0 || r.first > dim || r.size(dim) < 0 || r.first + r.size(dim) > dim) {
    throw ConfigError(std::string("telemetry::") + who + ": channel range [" +
                      std::to_string(r.first) + ", +" + std::to_string(r.count) +
                      ") does not fit an observation of " + std::to_string(dim) + " values");
  }
}
}  // namespace detail

/// @brief An observation fault: a stateful transform of the measurement vector, applied once
/// per control step.
///
/// A type `F` satisfies `ObservationFault` if:
///  1. `f.prepare(dim)` validates the fault against an observation of `dim` values and sizes
///     every buffer (construction time: may throw ConfigError, may allocate);
///  2. `f.reset()` returns it to its initial state (same seed, empty history), `noexcept`;
///  3. `f.apply(obs, k)` transforms `obs` (a VecX of all `dim` values) in place for step `k`
///     (k = 0 is the observation before the first step, then 1, 2, ...), `noexcept`,
///     allocation-free, deterministic given the reset state and the input sequence;
///  4. `F::name` names the fault in logs and CSV columns.
template <class F>
concept ObservationFault = requires(F& f, Index dim, VecX& obs, std::int64_t k) {
  f.prepare(dim);
  { f.reset() }
  noexcept;
  { f.apply(obs, k) }
  noexcept;
  { F::name } -> std::convertible_to<const char*>;
};

/// @brief Transport delay: the observation seen at step k is the one measured at step k − n.
/// Before n steps have passed, the first observation (k = 0) is repeated.
class Delay {
 public:
  static constexpr const char* name = "delay";

  /// @param[in] steps delay n in control steps (n ≥ 0; 0 is the identity)
  /// @param[in] channels the delayed channels (default all)
  explicit Delay(Index steps, ChannelRange channels = {}) : steps_(steps), range_(channels) {
    if (steps < 0)
      throw ConfigError("telemetry::Delay: steps must be >= 0, got " + std::to_string(steps));
  }

  void prepare(Index dim) {
    detail::check_range(range_, dim, name);
    history_.resize(range_.size(dim), steps_ + 1);  // ring of the last n + 1 measurements
    reset();
  }
  void reset() noexcept {
    head_ = 0;
    filled_ = false;
  }
  void apply(VecX& obs, std::int64_t /*k*/) noexcept {
    auto seg = obs.segment(range_.first, history_.rows());
    if (!filled_) {
      for (Index c = 0; c < history_.cols(); ++c) history_.col(c) = seg;
      filled_ = true;
    }
    history_.col(head_) = seg;
    const Index oldest = (head_ + 1) % history_.cols();
    seg = history_.col(oldest);
    head_ = oldest;
  }

  Index steps() const noexcept { return steps_; }

 private:
  Index steps_;
  ChannelRange range_;
  MatX history_;  // (channels, n + 1)
  Index head_ = 0;
  bool filled_ = false;
};

/// @brief Additive white Gaussian noise, `obs_i += sigma · N(0, 1)`, from a seeded stream.
class GaussianNoise {
 public:
  static constexpr const char* name = "noise";

  /// @param[in] sigma standard deviation, in the unit of the noisy channels (σ ≥ 0, finite)
  /// @param[in] seed the stream's seed; reset() restarts the same stream
  /// @param[in] channels the noisy channels (default all)
  GaussianNoise(double sigma, std::uint64_t seed, ChannelRange channels = {})
      : sigma_(sigma), seed_(seed), range_(channels), rng_(seed) {
    if (!(sigma >= 0.0) || sigma == std::numeric_limits<double>::infinity()) {
      throw ConfigError("telemetry::GaussianNoise: sigma must be finite and >= 0, got " +
                        std::to_string(sigma));
    }
  }

  void prepare(Index dim) {
    detail::check_range(range_, dim, name);
    n_ = range_.size(dim);
    reset();
  }
  void reset() noexcept { rng_.reseed(seed_); }
  /// Change the seed (e.g. one per episode); takes effect now and at every reset().
  void reseed(std::uint64_t seed) noexcept {
    seed_ = seed;
    rng_.reseed(seed);
  }
  void apply(VecX& obs, std::int64_t /*k*/) noexcept {
    for (Index i = 0; i < n_; ++i) obs[range_.first + i] += sigma_ * rng_.normal();
  }

  double sigma() const noexcept { return sigma_; }

 private:
  double sigma_;
  std::uint64_t seed_;
  ChannelRange range_;
  Index n_ = 0;
  detail::Rng rng_;
};

/// @brief What a dropped measurement looks like to the controller.
enum class DropMode : std::uint8_t {
  hold_last,  ///< the channel repeats its last delivered value (an RTU that did not report)
  mark_nan,   ///< the channel reads NaN (a SCADA "bad quality" flag mapped to NaN)
};

/// @brief Dropped measurements: each channel, each step, is lost with probability p,
/// independently (seeded Bernoulli draws).
class Dropout {
 public:
  static constexpr const char* name = "dropout";

  /// @param[in] probability p ∈ [0, 1] that a channel is lost at a step
  /// @param[in] seed the draw stream's seed; reset() restarts it
  /// @param[in] mode hold the last delivered value, or read NaN
  /// @param[in] channels the channels that may drop (default all)
  Dropout(double probability, std::uint64_t seed, DropMode mode = DropMode::hold_last,
          ChannelRange channels = {})
      : p_(probability), seed_(seed), mode_(mode), range_(channels), rng_(seed) {
    if (!(probability >= 0.0 && probability <= 1.0)) {
      throw ConfigError("telemetry::Dropout: probability must be in [0, 1], got " +
                        std::to_string(probability));
    }
  }

  void prepare(Index dim) {
    detail::check_range(range_, dim, name);
    last_.resize(range_.size(dim));
    reset();
  }
  void reset() noexcept {
    rng_.reseed(seed_);
    has_last_ = false;
    dropped_total_ = 0;
  }
  void apply(VecX& obs, std::int64_t /*k*/) noexcept {
    auto seg = obs.segment(range_.first, last_.size());
    for (Index i = 0; i < last_.size(); ++i) {
      // One draw per channel and step whatever the outcome, so the stream does not depend on
      // the data and runs with different p stay comparable.
      const bool drop = rng_.uniform() < p_;
      // Nothing delivered yet (k = 0): there is no value to hold, the true one goes through.
      if (drop && (has_last_ || mode_ == DropMode::mark_nan)) {
        seg[i] = mode_ == DropMode::hold_last ? last_[i] : std::numeric_limits<double>::quiet_NaN();
        ++dropped_total_;
      }
    }
    if (mode_ == DropMode::hold_last) {
      last_ = seg;
      has_last_ = true;
    }
  }

  /// Channel-steps dropped since the last reset (for reporting the realised rate).
  std::int64_t dropped_total() const noexcept { return dropped_total_; }

 private:
  double p_;
  std::uint64_t seed_;
  DropMode mode_;
  ChannelRange range_;
  VecX last_;
  detail::Rng rng_;
  bool has_last_ = false;
  std::int64_t dropped_total_ = 0;
};

/// @brief Stale measurements: from step `start`, the channels are frozen at the value they had
/// at `start`, for `duration` steps (a hung RTU or a stuck state-estimator output).
class Stale {
 public:
  static constexpr const char* name = "stale";
  /// `duration` value meaning "until reset".
  static constexpr std::int64_t forever = -1;

  /// @param[in] start first frozen step (≥ 0)
  /// @param[in] duration frozen steps (≥ 1), or Stale::forever
  /// @param[in] channels the frozen channels (default all: the whole feed hangs)
  Stale(std::int64_t start, std::int64_t duration, ChannelRange channels = {})
      : start_(start), duration_(duration), range_(channels) {
    if (start < 0 || (duration < 1 && duration != forever)) {
      throw ConfigError(
          "telemetry::Stale: need start >= 0 and duration >= 1 (or forever), got "
          "start " +
          std::to_string(start) + ", duration " + std::to_string(duration));
    }
  }

  void prepare(Index dim) {
    detail::check_range(range_, dim, name);
    frozen_.resize(range_.size(dim));
    reset();
  }
  void reset() noexcept {}
  void apply(VecX& obs, std::int64_t k) noexcept {
    if (k < start_ || (duration_ != forever && k >= start_ + duration_)) return;
    auto seg = obs.segment(range_.first, frozen_.size());
    if (k == start_) {
      frozen_ = seg;
    } else {
      seg = frozen_;
    }
  }

 private:
  std::int64_t start_;
  std::int64_t duration_;
  ChannelRange range_;
  VecX frozen_;
};

/// @brief NaN (or ±Inf) bursts: during `[start, start + length)`, and again every `period`
/// steps when period > 0, the channels read `value`.
class NanBurst {
 public:
  static constexpr const char* name = "nan_burst";

  /// @param[in] start first corrupted step (≥ 0)
  /// @param[in] length corrupted steps per burst (≥ 1)
  /// @param[in] period steps between burst starts (0: a single burst; else ≥ length)
  /// @param[in] channels the corrupted channels (default all)
  /// @param[in] value what they read (NaN by default; ±Inf models an overflowed transducer)
  NanBurst(std::int64_t start, std::int64_t length, std::int64_t period = 0,
           ChannelRange channels = {}, double value = std::numeric_limits<double>::quiet_NaN())
      : start_(start), length_(length), period_(period), range_(channels), value_(value) {
    if (start < 0 || length < 1 || period < 0 || (period > 0 && period < length)) {
      throw ConfigError(
          "telemetry::NanBurst: need start >= 0, length >= 1, period 0 or >= "
          "length, got start " +
          std::to_string(start) + ", length " + std::to_string(length) + ", period " +
          std::to_string(period));
    }
  }

  void prepare(Index dim) {
    detail::check_range(range_, dim, name);
    n_ = range_.size(dim);
  }
  void reset() noexcept {}
  void apply(VecX& obs, std::int64_t k) noexcept {
    if (active(k)) obs.segment(range_.first, n_).setConstant(value_);
  }
  /// Whether step `k` is inside a burst.
  bool active(std::int64_t k) const noexcept {
    if (k < start_) return false;
    const std::int64_t since = k - start_;
    return period_ > 0 ? (since % period_) < length_ : since < length_;
  }

 private:
  std::int64_t start_;
  std::int64_t length_;
  std::int64_t period_;
  ChannelRange range_;
  double value_;
  Index n_ = 0;
};

static_assert(ObservationFault<Delay>);
static_assert(ObservationFault<GaussianNoise>);
static_assert(ObservationFault<Dropout>);
static_assert(ObservationFault<Stale>);
static_assert(ObservationFault<NanBurst>);

}  // namespace gridshield::telemetry
