// SPDX-License-Identifier: MIT
// Training op: GELU in its two variants (GPT-2 tanh approximation and exact erf), fwd and bwd.
#pragma once

#include <cmath>

#include "gridshield/core/types.hpp"

namespace gridshield::dt::train {

/// Which GELU the network uses (SPEC §5: part of the config).
enum class Gelu { tanh_approx, erf_exact };

/// @brief out = GELU(in) elementwise; tanh variant = torch GELU(approximate='tanh'),
///        erf variant = torch nn.GELU(). @param n number of elements.
template <class S>
void gelu_forward(S* out, const S* in, Index n, Gelu kind) noexcept {
  const S k0 = static_cast<S>(0.7978845608028654);  // √(2/π)
  const S k1 = static_cast<S>(0.044715);
  const S inv_sqrt2 = static_cast<S>(0.7071067811865476);
  if (kind == Gelu::tanh_approx) {
    for (Index i = 0; i < n; ++i) {
      const S x = in[i];
      out[i] = S(0.5) * x * (S(1) + std::tanh(k0 * (x + k1 * x * x * x)));
    }
  } else {
    for (Index i = 0; i < n; ++i) {
      const S x = in[i];
      out[i] = S(0.5) * x * (S(1) + std::erf(x * inv_sqrt2));
    }
  }
}

/// @brief Backward of gelu_forward: din += GELU'(in) · dout (ACCUMULATES). in = forward input.
template <class S>
void gelu_backward(S* din, const S* dout, const S* in, Index n, Gelu kind) noexcept {
  const S k0 = static_cast<S>(0.7978845608028654);
  const S k1 = static_cast<S>(0.044715);
  const S inv_sqrt2 = static_cast<S>(0.7071067811865476);
  const S inv_sqrt2pi = static_cast<S>(0.3989422804014327);  // 1/√(2π)
  if (kind == Gelu::tanh_approx) {
    for (Index i = 0; i < n; ++i) {
      const S x = in[i];
      const S th = std::tanh(k0 * (x + k1 * x * x * x));
      const S g = S(0.5) * (S(1) + th) +
                  S(0.5) * x * (S(1) - th * th) * k0 * (S(1) + S(3) * k1 * x * x);
      din[i] += g * dout[i];
    }
  } else {
    for (Index i = 0; i < n; ++i) {
      const S x = in[i];
      const S g = S(0.5) * (S(1) + std::erf(x * inv_sqrt2)) + x * inv_sqrt2pi * std::exp(-S(0.5) * x * x);
      din[i] += g * dout[i];
    }
  }
}

}  // namespace gridshield::dt::train
