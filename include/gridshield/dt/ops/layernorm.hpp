// SPDX-License-Identifier: MIT
// LayerNorm forward over the rows of a row-major activation buffer (torch.nn.LayerNorm).
#pragma once

#include <cmath>

#include <Eigen/Core>

namespace gridshield::dt::ops {

/// @brief out[r] = (x[r] - mean) / sqrt(var + eps) ⊙ w + b for each of `rows` rows of C floats,
/// biased variance as torch. `out` may alias `x`. Rows are read at stride ldx, written at ldo.
/// @note noexcept, allocation-free.
inline void layernorm_forward(float* out, Eigen::Index ldo, const float* x, Eigen::Index ldx,
                              Eigen::Index rows, Eigen::Index C, const float* w, const float* b,
                              float eps) noexcept {
  using Vec = Eigen::Map<const Eigen::ArrayXf>;
  const Vec gw(w, C), gb(b, C);
  for (Eigen::Index r = 0; r < rows; ++r) {
    Vec xr(x + r * ldx, C);
    const float mean = xr.sum() / static_cast<float>(C);
    const float var = (xr - mean).square().sum() / static_cast<float>(C);
    const float rstd = 1.0f / std::sqrt(var + eps);
    Eigen::Map<Eigen::ArrayXf> o(out + r * ldo, C);
    o = (xr - mean) * rstd * gw + gb;
  }
}

}  // namespace gridshield::dt::ops
