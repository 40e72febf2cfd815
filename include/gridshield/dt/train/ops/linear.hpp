// SPDX-License-Identifier: MIT
// Training op: fully connected layer (PyTorch nn.Linear layout), forward and backward.
#pragma once

#include <type_traits>

#include <Eigen/Core>

#include "gridshield/core/types.hpp"
#include "gridshield/dt/train/ops/gemm.hpp"

namespace gridshield::dt::train {

/// Row-major dynamic matrix map used by every training kernel (PyTorch memory order).
template <class S>
using RowMap = Eigen::Map<Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;
template <class S>
using ConstRowMap =
    Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;

/// @brief out = in · Wᵀ + b (torch.nn.functional.linear).
/// @param[out] out (N, OC) row-major; overwritten.
/// @param[in] in (N, IC) row-major.
/// @param[in] w (OC, IC) row-major, PyTorch layout.
/// @param[in] b (OC) or nullptr for no bias.
/// @param[in] g the matrix kernel (ops/gemm.hpp); Eigen's by default.
/// @note noexcept; Eigen's GEMM may allocate packing buffers for large shapes (training only).
template <class S>
void linear_forward(S* out, const S* in, const S* w, const S* b, Index n, Index ic, Index oc,
                    GemmCtx<S> g = {}) noexcept {
  if constexpr (std::is_same_v<S, float>) {
    if (uses_tile_kernel(g)) {
      gemm_linear_forward(out, in, w, b, n, ic, oc, g.pack);
      return;
    }
  }
  RowMap<S> o(out, n, oc);
  ConstRowMap<S> x(in, n, ic);
  ConstRowMap<S> wm(w, oc, ic);
  o.noalias() = x * wm.transpose();
  if (b != nullptr) {
    Eigen::Map<const Eigen::Matrix<S, 1, Eigen::Dynamic>> bv(b, oc);
    o.rowwise() += bv;
  }
}

/// What linear_backward does with the input gradient.
enum class InputGrad {
  accumulate,  ///< din += dout·W
  overwrite,   ///< din = dout·W (saves zeroing din first; the same values)
};

/// @brief Backward of linear_forward. ACCUMULATES dw += doutᵀ·in, db += Σ_n dout, and
///        din += dout·W (or din = dout·W, `mode`).
/// @param[in,out] din (N, IC) or nullptr (input gradient not needed, e.g. the data embeddings).
/// @param[in,out] dw (OC, IC).
/// @param[in,out] db (OC) or nullptr.
/// @param[in] dout (N, OC); in (N, IC) the forward input; w (OC, IC).
/// @param[in] g the matrix kernel (ops/gemm.hpp); Eigen's by default.
template <class S>
void linear_backward(S* din, S* dw, S* db, const S* dout, const S* in, const S* w, Index n,
                     Index ic, Index oc, GemmCtx<S> g = {},
                     InputGrad mode = InputGrad::accumulate) noexcept {
  ConstRowMap<S> d(dout, n, oc);
  if constexpr (std::is_same_v<S, float>) {
    if (uses_tile_kernel(g)) {
      if (din != nullptr)
        gemm_linear_backward_input(din, dout, w, n, ic, oc, mode == InputGrad::accumulate);
      gemm_linear_backward_weight(dw, dout, in, n, ic, oc);
      if (db != nullptr) {
        Eigen::Map<Eigen::Matrix<S, 1, Eigen::Dynamic>> dbv(db, oc);
        dbv += d.colwise().sum();
      }
      return;
    }
  }
  if (din != nullptr) {
    RowMap<S> dx(din, n, ic);
    ConstRowMap<S> wm(w, oc, ic);
    if (mode == InputGrad::accumulate)
      dx.noalias() += d * wm;
    else
      dx.noalias() = d * wm;
  }
  RowMap<S> dwm(dw, oc, ic);
  ConstRowMap<S> x(in, n, ic);
  dwm.noalias() += d.transpose() * x;
  if (db != nullptr) {
    Eigen::Map<Eigen::Matrix<S, 1, Eigen::Dynamic>> dbv(db, oc);
    dbv += d.colwise().sum();
  }
}

}  // namespace gridshield::dt::train
