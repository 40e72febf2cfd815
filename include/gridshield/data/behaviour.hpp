// SPDX-License-Identifier: MIT
// data::OuPidBehaviour: the behaviour policy (docs/dataset.md#behaviour): the PID/AGC plus
// Ornstein–Uhlenbeck noise on its actions (seeded, deterministic, allocation-free act()).
//
// Normalised action units. Unit i's action is measured in units of s_i = kappa * S_i MW, S_i
// the unit's rating (MBASE; S_eq for equivalents in the physical variant), kappa = 0.05 by
// default: one normalised unit = 5 % of the unit's rating. The noise is
//   x_{k+1} = (1 - theta) x_k + sigma eps_k,   eps_k ~ N(0, 1) independent per unit and step,
//   a_i = a_i^PID + s_i x_i,
// the Euler form of dx = -theta x dt + sigma dW with dt = 1 control step. Its stationary
// variance solves v = (1 - theta)^2 v + sigma^2, so v = sigma^2 / (2 theta - theta^2): with
// theta = 0.15, sigma = 0.2 the stationary std is 0.2 / sqrt(0.2775) = 0.380 normalised units
// (1.9 % of rating; a 1000 MVA unit wanders with about 19 MW std) and the correlation time is
// 1 / theta ~ 6.7 steps (0.67 s). x starts at 0 after reset(). The normal draws come from our
// own Marsaglia polar method on std::mt19937_64 (not std::normal_distribution), so a seed gives
// the same stream with every standard library.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <utility>

#include <Eigen/Core>

#include "gridshield/control/pid_agc.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"

namespace gridshield::data {

/// @brief Standard normal draws, Marsaglia polar method on mt19937_64 (portable stream).
class NormalStream {
 public:
  explicit NormalStream(std::uint64_t seed = 0) noexcept : rng_(seed) {}
  void seed(std::uint64_t s) noexcept {
    rng_.seed(s);
    has_spare_ = false;
  }
  /// One N(0, 1) draw. noexcept, allocation-free.
  double next() noexcept {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      u = 2.0 * uniform() - 1.0;
      v = 2.0 * uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double m = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * m;
    has_spare_ = true;
    return u * m;
  }

 private:
  double uniform() noexcept {  // 53 random bits -> [0, 1)
    return static_cast<double>(rng_() >> 11) * (1.0 / 9007199254740992.0);
  }
  std::mt19937_64 rng_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

/// OU noise settings (defaults of docs/dataset.md#behaviour).
struct OuConfig {
  double theta = 0.15;  ///< mean reversion per control step, in (0, 2)
  double sigma = 0.2;   ///< increment std per step, normalised action units
  double kappa = 0.05;  ///< normalised action unit = kappa * rating, MW per MVA
  std::uint64_t seed = 0;
};

/// @brief Stationary std of the discrete OU process above: sigma / sqrt(2 theta - theta^2).
inline double ou_stationary_std(double theta, double sigma) noexcept {
  return sigma / std::sqrt(2.0 * theta - theta * theta);
}

/// @brief Vector OU process in normalised units (dim n).
class OuNoise {
 public:
  /// @throws ConfigError on theta outside (0, 2), sigma < 0 or n < 1.
  OuNoise(Index n, double theta, double sigma, std::uint64_t seed)
      : x_(VecX::Zero(n)), theta_(theta), sigma_(sigma), normal_(seed) {
    if (n < 1) throw ConfigError("data::OuNoise: dimension must be >= 1");
    if (!(theta > 0.0 && theta < 2.0)) throw ConfigError("data::OuConfig.theta must lie in (0, 2)");
    if (!(sigma >= 0.0 && std::isfinite(sigma)))
      throw ConfigError("data::OuConfig.sigma must be >= 0");
  }
  /// Advances one step and returns the new state x (normalised units). noexcept, no allocation.
  const VecX& step() noexcept {
    for (Index i = 0; i < x_.size(); ++i) x_[i] = (1.0 - theta_) * x_[i] + sigma_ * normal_.next();
    return x_;
  }
  void reset() noexcept { x_.setZero(); }
  void reseed(std::uint64_t s) noexcept {
    normal_.seed(s);
    x_.setZero();
  }
  [[nodiscard]] const VecX& state() const noexcept { return x_; }

 private:
  VecX x_;
  double theta_, sigma_;
  NormalStream normal_;
};

/// @brief PID/AGC + OU noise (docs/dataset.md#behaviour). Satisfies
///        gridshield::PolicyFor<Npcc140Plant>.
///
/// act(): a = pid(obs) + s ⊙ x_{k+1} (MW). The output is not clamped here: the plant's
/// clamp_action (capacity, ramp) does that, and the generator records the clamped (applied)
/// setpoints and hands them back with on_applied() as the PID's ramp reference.
class OuPidBehaviour {
 public:
  using Observation = VecX;
  using Action = VecX;
  static constexpr const char* name = "pid_ou";

  /// @param rating_mva unit ratings S_i (n), > 0; the action scale is kappa * S_i.
  /// @throws ConfigError from the PID model or the OU settings.
  OuPidBehaviour(control::PidAgcModel pid, const VecX& rating_mva, const OuConfig& ou = {})
      : pid_(std::move(pid)),
        noise_(rating_mva.size(), ou.theta, ou.sigma, ou.seed),
        scale_mw_(ou.kappa * rating_mva) {
    if (rating_mva.size() != pid_.model().p_min_mw.size())
      throw ConfigError("data::OuPidBehaviour: rating_mva has " +
                        std::to_string(rating_mva.size()) + " entries, the PID " +
                        std::to_string(pid_.model().p_min_mw.size()));
    if (!(ou.kappa > 0.0) || !scale_mw_.allFinite() || (scale_mw_.array() <= 0.0).any())
      throw ConfigError("data::OuConfig.kappa and the ratings must be positive and finite");
  }

  /// @brief PID setpoints plus the OU offset, MW. noexcept, allocation-free.
  ActStatus act(const VecX& obs, VecX& out) noexcept {
    const ActStatus st = pid_.act(obs, out);
    if (st != ActStatus::ok) return st;
    const VecX& x = noise_.step();
    out.noalias() += scale_mw_.cwiseProduct(x);
    return ActStatus::ok;
  }
  /// PID integrators cleared, OU state to 0 (the random stream continues).
  void reset() noexcept {
    pid_.reset();
    noise_.reset();
  }
  /// New noise stream (and x = 0).
  void reseed(std::uint64_t s) noexcept { noise_.reseed(s); }
  /// The setpoints the plant applied become the PID's ramp reference.
  void on_applied(const VecX& applied) noexcept { pid_.on_applied(applied); }

  [[nodiscard]] const control::PidAgc& pid() const noexcept { return pid_; }
  [[nodiscard]] const OuNoise& noise() const noexcept { return noise_; }
  /// Normalised action unit per generator, MW (n).
  [[nodiscard]] const VecX& action_scale_mw() const noexcept { return scale_mw_; }

 private:
  control::PidAgc pid_;
  OuNoise noise_;
  VecX scale_mw_;
};

}  // namespace gridshield::data
