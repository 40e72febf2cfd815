// SPDX-License-Identifier: MIT
// Training op: the optional tanh squashing of the action head, forward and backward.
#pragma once

#include <cmath>

#include "gridshield/core/types.hpp"

namespace gridshield::dt::train {

/// @brief out = tanh(in) elementwise (n values). In-place is allowed.
template <class S>
void tanh_forward(S* out, const S* in, Index n) noexcept {
  for (Index i = 0; i < n; ++i) out[i] = std::tanh(in[i]);
}

/// @brief Backward of tanh_forward from its OUTPUT y: din += (1 − y²) · dout (ACCUMULATES).
template <class S>
void tanh_backward(S* din, const S* dout, const S* out, Index n) noexcept {
  for (Index i = 0; i < n; ++i) din[i] += (S(1) - out[i] * out[i]) * dout[i];
}

}  // namespace gridshield::dt::train
