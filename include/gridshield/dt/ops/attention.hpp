// SPDX-License-Identifier: MIT
// Causal multi-head self-attention forward on a stacked q|k|v buffer (GPT-2 layout).
#pragma once

#include <cmath>

#include <Eigen/Core>

namespace gridshield::dt::ops {

/// @brief y[i, h*hs:(h+1)*hs] = Σ_{j≤i} softmax_j(q_i·k_j / √hs) v_j for every head h.
/// @param qkv   [T, 3C] row-major: q = columns [0,C), k = [C,2C), v = [2C,3C); head h is
///              columns h*hs..h*hs+hs-1 of each (hs = C / NH)
/// @param y     [T, C] row-major output
/// @param kt    scratch of at least hs*T floats (one head's keys, transposed)
/// @param p     scratch of at least T floats (one query's probabilities)
/// @note noexcept, allocation-free. Loops are ordered so the inner ones are unit-stride.
inline void attention_forward(float* y, const float* qkv, Eigen::Index T, Eigen::Index C,
                              Eigen::Index NH, float* kt, float* p) noexcept {
  const Eigen::Index hs = C / NH, ld = 3 * C;
  const float scale = 1.0f / std::sqrt(static_cast<float>(hs));
  for (Eigen::Index h = 0; h < NH; ++h) {
    const float* q = qkv + h * hs;
    const float* k = qkv + C + h * hs;
    const float* v = qkv + 2 * C + h * hs;
    for (Eigen::Index j = 0; j < T; ++j)  // kt: (hs, T)
      for (Eigen::Index d = 0; d < hs; ++d) kt[d * T + j] = k[j * ld + d];
    for (Eigen::Index i = 0; i < T; ++i) {
      const Eigen::Index n = i + 1;  // causal: keys 0..i
      const float* qi = q + i * ld;
      for (Eigen::Index j = 0; j < n; ++j) p[j] = 0.0f;
      for (Eigen::Index d = 0; d < hs; ++d) {
        const float qd = qi[d] * scale;
        const float* kd = kt + d * T;
        for (Eigen::Index j = 0; j < n; ++j) p[j] += qd * kd[j];
      }
      Eigen::Map<Eigen::ArrayXf> pa(p, n);
      const float m = pa.maxCoeff();
      pa = (pa - m).exp();
      const float inv = 1.0f / pa.sum();
      float* yi = y + i * C + h * hs;
      for (Eigen::Index d = 0; d < hs; ++d) yi[d] = 0.0f;
      for (Eigen::Index j = 0; j < n; ++j) {
        const float pj = p[j] * inv;
        const float* vj = v + j * ld;
        for (Eigen::Index d = 0; d < hs; ++d) yi[d] += pj * vj[d];
      }
    }
  }
}

}  // namespace gridshield::dt::ops
