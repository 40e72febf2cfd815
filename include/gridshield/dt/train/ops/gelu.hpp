// SPDX-License-Identifier: MIT
// Training op: GELU in its two variants (GPT-2 tanh approximation and exact erf), fwd and bwd.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <unsupported/Eigen/SpecialFunctions>

#include "gridshield/core/types.hpp"

namespace gridshield::dt::train {

/// Which GELU the network uses (docs/dt.md#architecture: part of the config).
enum class Gelu { tanh_approx, erf_exact };

/// @brief out = GELU(in) elementwise; tanh variant = torch GELU(approximate='tanh'),
///        erf variant = torch nn.GELU(). @param n number of elements.
/// @note Eigen array expressions: vectorised tanh/erf for float (training), std:: precision
///       for double (gradient checks).
template <class S>
void gelu_forward(S* out, const S* in, Index n, Gelu kind) noexcept {
  using Arr = Eigen::Array<S, Eigen::Dynamic, 1>;
  Eigen::Map<const Arr> x(in, n);
  Eigen::Map<Arr> y(out, n);
  const S k0 = static_cast<S>(0.7978845608028654);  // √(2/π)
  const S k1 = static_cast<S>(0.044715);
  const S inv_sqrt2 = static_cast<S>(0.7071067811865476);
  // chunks keep the temporaries in L1 and let the loop run without heap allocation
  constexpr Index kChunk = 1024;
  for (Index i = 0; i < n; i += kChunk) {
    const Index m = std::min(kChunk, n - i);
    auto xs = x.segment(i, m);
    if (kind == Gelu::tanh_approx)
      y.segment(i, m) = S(0.5) * xs * (S(1) + (k0 * (xs + k1 * xs * xs * xs)).tanh());
    else
      y.segment(i, m) = S(0.5) * xs * (S(1) + (xs * inv_sqrt2).erf());
  }
}

/// @brief Backward of gelu_forward: din += GELU'(in) · dout (ACCUMULATES). in = forward input.
template <class S>
void gelu_backward(S* din, const S* dout, const S* in, Index n, Gelu kind) noexcept {
  using Arr = Eigen::Array<S, Eigen::Dynamic, 1>;
  Eigen::Map<const Arr> x(in, n), d(dout, n);
  Eigen::Map<Arr> dx(din, n);
  const S k0 = static_cast<S>(0.7978845608028654);
  const S k1 = static_cast<S>(0.044715);
  const S inv_sqrt2 = static_cast<S>(0.7071067811865476);
  const S inv_sqrt2pi = static_cast<S>(0.3989422804014327);  // 1/√(2π)
  constexpr Index kChunk = 1024;
  Eigen::Array<S, kChunk, 1> t;  // tanh or erf of the chunk (stack, 4-8 KiB)
  for (Index i = 0; i < n; i += kChunk) {
    const Index m = std::min(kChunk, n - i);
    auto xs = x.segment(i, m);
    auto ts = t.head(m);
    if (kind == Gelu::tanh_approx) {
      ts = (k0 * (xs + k1 * xs * xs * xs)).tanh();
      dx.segment(i, m) += (S(0.5) * (S(1) + ts) +
                           S(0.5) * xs * (S(1) - ts * ts) * k0 * (S(1) + S(3) * k1 * xs * xs)) *
                          d.segment(i, m);
    } else {
      ts = (xs * inv_sqrt2).erf();
      dx.segment(i, m) +=
          (S(0.5) * (S(1) + ts) + xs * inv_sqrt2pi * (S(-0.5) * xs * xs).exp()) * d.segment(i, m);
    }
  }
}

}  // namespace gridshield::dt::train
