// SPDX-License-Identifier: MIT
// Small deterministic plants, policies and fallbacks for the reliability tests.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <Eigen/Core>

#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"

namespace gridshield::test {

/// Observation channel i at step k reads `k + 1000 i`: every value names its step, so a test
/// can tell exactly which step's measurement it is looking at. Action: 2 values in [-1, 1].
struct CounterPlant {
  using Observation = Eigen::VectorXd;
  using Action = Eigen::VectorXd;
  explicit CounterPlant(Index dim = 4) : dim_(dim) {}
  void observe(Observation& obs) const noexcept {
    for (Index i = 0; i < dim_; ++i)
      obs[i] = static_cast<double>(k_) + 1000.0 * static_cast<double>(i);
  }
  StepStatus step(const Action&) noexcept {
    ++k_;
    return StepStatus::ok;
  }
  Index action_dim() const noexcept { return 2; }
  Index observation_dim() const noexcept { return dim_; }
  void clamp_action(Action& a) const noexcept { a = a.cwiseMax(-1.0).cwiseMin(1.0); }
  void reset() noexcept { k_ = 0; }
  Index dim_;
  std::int64_t k_ = 0;
};

/// A one-area frequency toy: f_{k+1} = f_k + dt/M · (Σ a − load_k) − dt·D/M · f_k.
/// Observation: [f deviation (Hz), Σ a (MW), ACE = −10·B·f (MW)]; action: 2 unit setpoints
/// in [0, 100] MW with a ramp of ±5 MW per step (clamp_action enforces both).
struct ToyAreaPlant {
  using Observation = Eigen::VectorXd;
  using Action = Eigen::VectorXd;
  static constexpr double kRampMw = 5.0, kPmaxMw = 100.0;
  ToyAreaPlant() : last_(Action::Constant(2, 50.0)) {}
  void observe(Observation& obs) const noexcept {
    obs[0] = f_;
    obs[1] = last_.sum();
    obs[2] = -100.0 * f_;
  }
  StepStatus step(const Action& a) noexcept {
    if (!a.allFinite()) return StepStatus::invalid_action;
    last_ = a;
    f_ += 0.1 / 10.0 * (a.sum() - load_mw) * 0.01 - 0.1 * 0.1 * f_;
    return StepStatus::ok;
  }
  Index action_dim() const noexcept { return 2; }
  Index observation_dim() const noexcept { return 3; }
  void clamp_action(Action& a) const noexcept {
    for (Index i = 0; i < 2; ++i) {
      double v = std::isfinite(a[i]) ? a[i] : last_[i];
      v = std::clamp(v, last_[i] - kRampMw, last_[i] + kRampMw);
      a[i] = std::clamp(v, 0.0, kPmaxMw);
    }
  }
  double load_mw = 110.0;
  double f_ = 0.0;
  Action last_;
};

/// Integral AGC on ACE (obs[2]): both setpoints move by ki · ACE per step. Deterministic.
struct ToyIntegralFallback {
  static constexpr bool is_fallback = true;
  ActStatus act(const Eigen::VectorXd& obs, Eigen::VectorXd& out) noexcept {
    if (!std::isfinite(obs[2])) return ActStatus::invalid_observation;
    integral_ += 0.05 * obs[2];
    out.setConstant(50.0 + integral_);
    ++calls;
    return ActStatus::ok;
  }
  void reset() noexcept {
    integral_ = 0.0;
    calls = 0;
  }
  double integral_ = 0.0;
  std::int64_t calls = 0;
};

}  // namespace gridshield::test
