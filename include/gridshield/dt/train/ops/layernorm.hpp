// SPDX-License-Identifier: MIT
// Training op: LayerNorm over the last dimension (torch.nn.LayerNorm), forward and backward.
#pragma once

#include <cmath>

#include "gridshield/core/types.hpp"

namespace gridshield::dt::train {

/// @brief out = (x − mean) · rstd · w + b per row, rstd = 1/√(var + eps) (biased variance).
/// @param[out] out (N, C); @param[out] mean (N); @param[out] rstd (N) caches for backward.
/// @param[in] in (N, C); w, b (C).
template <class S>
void layernorm_forward(S* out, S* mean, S* rstd, const S* in, const S* w, const S* b, Index n,
                       Index c, S eps) noexcept {
  for (Index i = 0; i < n; ++i) {
    const S* x = in + i * c;
    S m = 0;
    for (Index j = 0; j < c; ++j) m += x[j];
    m /= static_cast<S>(c);
    S v = 0;
    for (Index j = 0; j < c; ++j) {
      const S d = x[j] - m;
      v += d * d;
    }
    v /= static_cast<S>(c);
    const S r = S(1) / std::sqrt(v + eps);
    S* o = out + i * c;
    for (Index j = 0; j < c; ++j) o[j] = (x[j] - m) * r * w[j] + b[j];
    mean[i] = m;
    rstd[i] = r;
  }
}

/// @brief Backward of layernorm_forward. ACCUMULATES into din (N, C), dw (C), db (C).
/// @param[in] dout (N, C); in (N, C) the forward input; w (C); mean, rstd (N) from forward.
template <class S>
void layernorm_backward(S* din, S* dw, S* db, const S* dout, const S* in, const S* w, const S* mean,
                        const S* rstd, Index n, Index c) noexcept {
  const S inv_c = S(1) / static_cast<S>(c);
  for (Index i = 0; i < n; ++i) {
    const S* x = in + i * c;
    const S* d = dout + i * c;
    const S m = mean[i];
    const S r = rstd[i];
    // dx = r·(g − mean(g) − x̂·mean(g·x̂)) with g = dout·w, x̂ the normalised input.
    S sum_g = 0;
    S sum_gx = 0;
    for (Index j = 0; j < c; ++j) {
      const S xh = (x[j] - m) * r;
      const S g = d[j] * w[j];
      sum_g += g;
      sum_gx += g * xh;
      dw[j] += d[j] * xh;
      db[j] += d[j];
    }
    sum_g *= inv_c;
    sum_gx *= inv_c;
    S* dx = din + i * c;
    for (Index j = 0; j < c; ++j) {
      const S xh = (x[j] - m) * r;
      dx[j] += r * (d[j] * w[j] - sum_g - xh * sum_gx);
    }
  }
}

}  // namespace gridshield::dt::train
