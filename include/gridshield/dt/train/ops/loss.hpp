// SPDX-License-Identifier: MIT
// Training op: the loss of docs/dt.md#training on normalised action deltas (MSE or Huber + ramp
// penalty + churn penalty), fwd and bwd.
#pragma once

#include <cmath>

#include "gridshield/core/types.hpp"

namespace gridshield::dt::train {

/// The two parts of the loss and their sum (all already divided by the element count).
struct LossParts {
  double mse = 0;    ///< mean (Δâ − Δa)², also when the loss is Huber (for comparisons)
  double ramp = 0;   ///< λ_ramp · mean Δâ²
  double huber = 0;  ///< mean h_δ(Δâ − Δa) when huber_delta > 0, else 0
  double churn = 0;  ///< λ_churn · mean squared change over adjacent tokens (churn_loss_forward)
  double total = 0;  ///< (huber_delta > 0 ? huber : mse) + ramp + churn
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

/// @brief Churn penalty λ_churn (1/M') Σ_b Σ_{t≥1} Σ_j (e_{b,t,j} − e_{b,t−1,j})² over adjacent
///        tokens of each window (docs/dt.md#churn), e = Δâ (target == nullptr: the change of the
///        prediction) or e = Δâ − Δa (target given: the change of the prediction's error, so
///        the changes the data make are free and only those the data do not make cost).
///
/// A closed-loop decision reads the last token of a window that slid by one step since the
/// previous decision, so the difference of the predictions at tokens t and t−1 of one training
/// window stands for the step-to-step change of the policy's output; a level residual
/// (docs/dt.md#level-residual) whose prediction error changes from step to step moves the
/// dispatch by that much on every step, which the shield's materiality test refuses.
/// @param[in] pred (windows, K, A) Δâ, window-major; @param[in] target the same layout, or null.
/// @param pair_count M', the adjacent-pair element count of the WHOLE batch (B_total·(K−1)·A), so
///        slices add up to the full-batch value; K = 1 or pair_count = 0 gives 0.
template <class S>
double churn_loss_forward(const S* pred, const S* target, Index windows, Index K, Index A,
                          Index pair_count, double lambda_churn) noexcept {
  if (lambda_churn == 0.0 || K < 2 || pair_count < 1) return 0.0;
  double sq = 0;
  for (Index b = 0; b < windows; ++b) {
    const S* w = pred + b * K * A;
    const S* y = target != nullptr ? target + b * K * A : nullptr;
    for (Index t = 1; t < K; ++t)
      for (Index j = 0; j < A; ++j) {
        double d = static_cast<double>(w[t * A + j]) - static_cast<double>(w[(t - 1) * A + j]);
        if (y != nullptr)
          d -= static_cast<double>(y[t * A + j]) - static_cast<double>(y[(t - 1) * A + j]);
        sq += d * d;
      }
  }
  return lambda_churn * sq / static_cast<double>(pair_count);
}

/// @brief Backward of churn_loss_forward scaled by dloss (ACCUMULATES into dpred):
///        d = e_t − e_{t−1} (e as in churn_loss_forward) adds k·d to token t and −k·d to token
///        t−1, k = 2 dloss λ / M'.
template <class S>
void churn_loss_backward(S* dpred, const S* pred, const S* target, Index windows, Index K, Index A,
                         Index pair_count, double lambda_churn, double dloss = 1.0) noexcept {
  if (lambda_churn == 0.0 || K < 2 || pair_count < 1) return;
  const S k = static_cast<S>(2.0 * dloss * lambda_churn / static_cast<double>(pair_count));
  for (Index b = 0; b < windows; ++b) {
    const S* w = pred + b * K * A;
    const S* y = target != nullptr ? target + b * K * A : nullptr;
    S* g = dpred + b * K * A;
    for (Index t = 1; t < K; ++t)
      for (Index j = 0; j < A; ++j) {
        S d = w[t * A + j] - w[(t - 1) * A + j];
        if (y != nullptr) d -= y[t * A + j] - y[(t - 1) * A + j];
        g[t * A + j] += k * d;
        g[(t - 1) * A + j] -= k * d;
      }
  }
}

/// M' of churn_loss_forward from M = B_total·K·A, the element count of the data term.
inline Index churn_pair_count(Index loss_count, Index K) noexcept {
  return K < 2 ? 0 : loss_count / K * (K - 1);
}

}  // namespace gridshield::dt::train
