// SPDX-License-Identifier: MIT
// Training op: fully connected layer (PyTorch nn.Linear layout), forward and backward.
#pragma once

#include <Eigen/Core>

#include "gridshield/core/types.hpp"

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
/// @note noexcept; Eigen's GEMM may allocate packing buffers for large shapes (training only).
template <class S>
void linear_forward(S* out, const S* in, const S* w, const S* b, Index n, Index ic,
                    Index oc) noexcept {
  RowMap<S> o(out, n, oc);
  ConstRowMap<S> x(in, n, ic);
  ConstRowMap<S> wm(w, oc, ic);
  o.noalias() = x * wm.transpose();
  if (b != nullptr) {
    Eigen::Map<const Eigen::Matrix<S, 1, Eigen::Dynamic>> bv(b, oc);
    o.rowwise() += bv;
  }
}

/// @brief Backward of linear_forward. ACCUMULATES: din += dout·W, dw += doutᵀ·in, db += Σ_n dout.
/// @param[in,out] din (N, IC) or nullptr (input gradient not needed, e.g. the data embeddings).
/// @param[in,out] dw (OC, IC).
/// @param[in,out] db (OC) or nullptr.
/// @param[in] dout (N, OC); in (N, IC) the forward input; w (OC, IC).
template <class S>
void linear_backward(S* din, S* dw, S* db, const S* dout, const S* in, const S* w, Index n,
                     Index ic, Index oc) noexcept {
  ConstRowMap<S> d(dout, n, oc);
  if (din != nullptr) {
    RowMap<S> dx(din, n, ic);
    ConstRowMap<S> wm(w, oc, ic);
    dx.noalias() += d * wm;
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
