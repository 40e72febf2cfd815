// SPDX-License-Identifier: MIT
// Training op: the loss of docs/dt.md#training on normalised action deltas (MSE or Huber + ramp
// penalty), fwd and bwd.
#pragma once

#include <cmath>

#include "gridshield/core/types.hpp"

namespace gridshield::dt::train {

/// The two parts of the loss and their sum (all already divided by the element count).
struct LossParts {
  double mse = 0;    ///< mean (Δâ − Δa)², also when the loss is Huber (for comparisons)
  double ramp = 0;   ///< λ_ramp · mean Δâ²
  double huber = 0;  ///< mean h_δ(Δâ − Δa) when huber_delta > 0, else 0
  double total = 0;  ///< (huber_delta > 0 ? huber : mse) + ramp
};

/// @brief h_δ(d) = d² for |d| ≤ δ, 2δ|d| − δ² beyond: 2 × torch.nn.HuberLoss(delta), so it
///        equals the squared error wherever |d| ≤ δ and grows linearly (slope 2δ) outside,
///        which keeps the rare large targets from dominating the gradient (docs/dt.md#training).
inline double huber_value(double d, double delta) noexcept {
  const double a = std::abs(d);
  return a <= delta ? d * d : 2.0 * delta * a - delta * delta;
}
/// dh_δ/dd = 2 clamp(d, −δ, δ).
inline double huber_slope(double d, double delta) noexcept {
  return 2.0 * (d > delta ? delta : (d < -delta ? -delta : d));
}

/// @brief L = (1/M) Σ (Δâ − Δa)² + λ_ramp (1/M) Σ Δâ², over the n values given here.
///
/// The ramp penalty applies to the PREDICTED normalised delta Δâ (the head output after the
/// optional tanh), i.e. the step the policy would take; the target Δa is data and has no
/// gradient. Both terms are means over all M = B·K·act_dim predicted values (torch MSELoss
/// 'mean' reduction), so λ_ramp weighs a mean square against a mean square.
/// @param[in] pred (n) Δâ; @param[in] target (n) Δa.
/// @param count M, the element count of the WHOLE batch: a thread working on part of the batch
///        passes the global count so the parts add up to the full-batch loss.
/// @param huber_delta δ > 0: the data term is (1/M) Σ h_δ(Δâ − Δa) (huber_value) instead of the
///        MSE; 0 = MSE (the paper's loss).
template <class S>
LossParts delta_loss_forward(const S* pred, const S* target, Index n, Index count,
                             double lambda_ramp, double huber_delta = 0.0) noexcept {
  double se = 0;
  double sq = 0;
  double hu = 0;
  for (Index i = 0; i < n; ++i) {
    const double d = static_cast<double>(pred[i]) - static_cast<double>(target[i]);
    se += d * d;
    if (huber_delta > 0) hu += huber_value(d, huber_delta);
    sq += static_cast<double>(pred[i]) * static_cast<double>(pred[i]);
  }
  LossParts r;
  r.mse = se / static_cast<double>(count);
  r.huber = hu / static_cast<double>(count);
  r.ramp = lambda_ramp * sq / static_cast<double>(count);
  r.total = (huber_delta > 0 ? r.huber : r.mse) + r.ramp;
  return r;
}

/// @brief Backward of delta_loss_forward scaled by dloss:
///        dpred += dloss · (2/M) ((Δâ − Δa) + λ_ramp Δâ) (ACCUMULATES); with huber_delta > 0 the
///        data part is dloss · (1/M) huber_slope(Δâ − Δa).
template <class S>
void delta_loss_backward(S* dpred, const S* pred, const S* target, Index n, Index count,
                         double lambda_ramp, double dloss = 1.0,
                         double huber_delta = 0.0) noexcept {
  const S k = static_cast<S>(2.0 * dloss / static_cast<double>(count));
  const S lam = static_cast<S>(lambda_ramp);
  if (huber_delta > 0) {
    const S h = static_cast<S>(dloss / static_cast<double>(count));
    const S dl = static_cast<S>(huber_delta);
    for (Index i = 0; i < n; ++i) {
      const S d = pred[i] - target[i];
      const S c = d > dl ? dl : (d < -dl ? -dl : d);
      dpred[i] += h * S(2) * c + k * lam * pred[i];
    }
    return;
  }
  for (Index i = 0; i < n; ++i) dpred[i] += k * ((pred[i] - target[i]) + lam * pred[i]);
}

}  // namespace gridshield::dt::train
