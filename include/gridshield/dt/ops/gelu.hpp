// SPDX-License-Identifier: MIT
// GELU forward in both variants of docs/dt.md#architecture: GPT-2's tanh approximation and the
// exact erf form.
#pragma once

#include <Eigen/Core>
#include <unsupported/Eigen/SpecialFunctions>

#include "gridshield/dt/config.hpp"

namespace gridshield::dt::ops {

/// @brief In place over n floats: gelu_tanh(x) = ½x(1 + tanh(√(2/π)(x + 0.044715x³)))
/// (torch approximate='tanh'), gelu_erf(x) = ½x(1 + erf(x/√2)) (torch default).
/// Uses Eigen's vectorised tanh/erf (a few ulp in float).
/// @note noexcept, allocation-free.
inline void gelu_forward(float* x, Eigen::Index n, Activation act) noexcept {
  Eigen::Map<Eigen::ArrayXf> a(x, n);
  if (act == Activation::gelu_tanh) {
    constexpr float c = 0.7978845608028654f;  // sqrt(2/pi)
    a = 0.5f * a * (1.0f + (c * (a + 0.044715f * a.cube())).tanh());
  } else {
    constexpr float r = 0.7071067811865476f;  // 1/sqrt(2)
    a = 0.5f * a * (1.0f + (a * r).erf());
  }
}

}  // namespace gridshield::dt::ops
