// SPDX-License-Identifier: MIT
// AdamW with PyTorch's semantics and gradient clipping by global norm, over the flat layout.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "gridshield/core/types.hpp"
#include "gridshield/dt/train/params.hpp"

namespace gridshield::dt::train {

/// @brief torch.optim.AdamW hyper-parameters (defaults of docs/dt.md#training: lr 3e-4, weight
///        decay 0.01).
struct AdamWConfig {
  double lr = 3e-4;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  double weight_decay = 0.01;  ///< applied only to slots with TensorSlot::decay (Linear weights)
};

/// @brief AdamW state: first and second moments in the parameter layout, and the step count.
///
/// One step, per element (torch.optim.AdamW, amsgrad off, maximize off):
///   p ← p·(1 − lr·wd)                       (decoupled decay, decayed slots only)
///   m ← β1·m + (1 − β1)·g,  v ← β2·v + (1 − β2)·g²
///   p ← p − (lr / (1 − β1ᵗ)) · m / (√v / √(1 − β2ᵗ) + eps)
template <class S>
class AdamW {
 public:
  AdamW() = default;
  AdamW(const ParamLayout& layout, AdamWConfig cfg)
      : layout_(&layout), cfg_(cfg), m_(layout.size(), S(0)), v_(layout.size(), S(0)) {}

  /// Applies one update to params from grads (both layout.size()). @note allocation-free.
  void step(S* params, const S* grads, double lr) noexcept {
    begin_step();
    update_range(params, grads, lr, 0, layout_->size());
  }
  void step(S* params, const S* grads) noexcept { step(params, grads, cfg_.lr); }

  /// Split form of step() for several threads: begin_step() once, then update_range() over
  /// disjoint element ranges [begin, end) (elementwise, so the result does not depend on
  /// the split).
  void begin_step() noexcept { ++t_; }
  void update_range(S* params, const S* grads, double lr, Index begin, Index end) noexcept {
    const double bc1 = 1.0 - std::pow(cfg_.beta1, static_cast<double>(t_));
    const double bc2 = 1.0 - std::pow(cfg_.beta2, static_cast<double>(t_));
    const S step_size = static_cast<S>(lr / bc1);
    const S bc2_sqrt = static_cast<S>(std::sqrt(bc2));
    const S b1 = static_cast<S>(cfg_.beta1), b2 = static_cast<S>(cfg_.beta2);
    const S eps = static_cast<S>(cfg_.eps);
    for (const auto& slot : layout_->slots()) {
      const Index lo = std::max(begin, slot.offset), hi = std::min(end, slot.offset + slot.numel);
      if (lo >= hi) continue;
      const S decay = slot.decay ? static_cast<S>(1.0 - lr * cfg_.weight_decay) : S(1);
      for (Index i = lo; i < hi; ++i) {
        S p = params[i] * decay;
        const S g = grads[i];
        const S m = b1 * m_[i] + (S(1) - b1) * g;
        const S v = b2 * v_[i] + (S(1) - b2) * g * g;
        m_[i] = m;
        v_[i] = v;
        params[i] = p - step_size * m / (std::sqrt(v) / bc2_sqrt + eps);
      }
    }
  }

  long steps() const noexcept { return t_; }
  const AdamWConfig& config() const noexcept { return cfg_; }
  const AlignedVector<S>& m() const noexcept { return m_; }
  const AlignedVector<S>& v() const noexcept { return v_; }

 private:
  const ParamLayout* layout_ = nullptr;
  AdamWConfig cfg_;
  AlignedVector<S> m_, v_;
  long t_ = 0;
};

/// @brief torch.nn.utils.clip_grad_norm_: scales g by min(1, max_norm / (‖g‖₂ + 1e-6)).
/// @return the global norm before clipping. max_norm ≤ 0 disables clipping (norm still returned).
template <class S>
double clip_grad_norm(S* g, Index n, double max_norm) noexcept {
  double s = 0;
  for (Index i = 0; i < n; ++i) s += static_cast<double>(g[i]) * static_cast<double>(g[i]);
  const double norm = std::sqrt(s);
  if (max_norm > 0) {
    const double coef = max_norm / (norm + 1e-6);
    if (coef < 1.0) {
      const S c = static_cast<S>(coef);
      for (Index i = 0; i < n; ++i) g[i] *= c;
    }
  }
  return norm;
}

}  // namespace gridshield::dt::train
