// SPDX-License-Identifier: MIT
// Training op: the loss of docs/dt.md#training on normalised action deltas (MSE + ramp penalty),
// fwd and bwd.
#pragma once

#include "gridshield/core/types.hpp"

namespace gridshield::dt::train {

/// The two parts of the loss and their sum (all already divided by the element count).
struct LossParts {
  double mse = 0;    ///< mean (Δâ − Δa)²
  double ramp = 0;   ///< λ_ramp · mean Δâ²
  double total = 0;  ///< mse + ramp
};

/// @brief L = (1/M) Σ (Δâ − Δa)² + λ_ramp (1/M) Σ Δâ², over the n values given here.
///
/// The ramp penalty applies to the PREDICTED normalised delta Δâ (the head output after the
/// optional tanh), i.e. the step the policy would take; the target Δa is data and has no
/// gradient. Both terms are means over all M = B·K·act_dim predicted values (torch MSELoss
/// 'mean' reduction), so λ_ramp weighs a mean square against a mean square.
/// @param[in] pred (n) Δâ; @param[in] target (n) Δa.
/// @param count M, the element count of the WHOLE batch: a thread working on part of the batch
///        passes the global count so the parts add up to the full-batch loss.
template <class S>
LossParts delta_loss_forward(const S* pred, const S* target, Index n, Index count,
                             double lambda_ramp) noexcept {
  double se = 0;
  double sq = 0;
  for (Index i = 0; i < n; ++i) {
    const double d = static_cast<double>(pred[i]) - static_cast<double>(target[i]);
    se += d * d;
    sq += static_cast<double>(pred[i]) * static_cast<double>(pred[i]);
  }
  LossParts r;
  r.mse = se / static_cast<double>(count);
  r.ramp = lambda_ramp * sq / static_cast<double>(count);
  r.total = r.mse + r.ramp;
  return r;
}

/// @brief Backward of delta_loss_forward scaled by dloss:
///        dpred += dloss · (2/M) ((Δâ − Δa) + λ_ramp Δâ) (ACCUMULATES).
template <class S>
void delta_loss_backward(S* dpred, const S* pred, const S* target, Index n, Index count,
                         double lambda_ramp, double dloss = 1.0) noexcept {
  const S k = static_cast<S>(2.0 * dloss / static_cast<double>(count));
  const S lam = static_cast<S>(lambda_ramp);
  for (Index i = 0; i < n; ++i) dpred[i] += k * ((pred[i] - target[i]) + lam * pred[i]);
}

}  // namespace gridshield::dt::train
