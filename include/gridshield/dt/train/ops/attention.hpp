// SPDX-License-Identifier: MIT
// Training op: causal multi-head self-attention core (softmax(QKᵀ/√hs)·V), forward and backward.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "gridshield/core/types.hpp"

namespace gridshield::dt::train {

namespace detail {
template <class S>
using StridedRowMap = Eigen::Map<Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>,
                                 0, Eigen::OuterStride<>>;
template <class S>
using ConstStridedRowMap =
    Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>, 0,
               Eigen::OuterStride<>>;
template <class S>
using SquareMap = Eigen::Map<Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;
}  // namespace detail

/// @brief Causal attention for B sequences of T tokens, NH heads of size hs = C/NH.
///
/// Head h uses columns h·hs..h·hs+hs−1 of the q, k and v blocks of qkv (q,k,v stacked as in
/// GPT-2's c_attn, docs/dt.md#architecture). Token i attends to tokens j ≤ i.
/// @param[out] out (B, T, C) head outputs concatenated (before c_proj).
/// @param[out] att (B, NH, T, T) softmax probabilities, zero above the diagonal (cache).
/// @param[in] qkv (B, T, 3C).
/// @param[in] keep (B, NH, T, T) attention-dropout mask, or nullptr for no dropout.
/// @param[in] p dropout probability used with keep.
/// @param scratch (T, T) workspace.
template <class S>
void attention_forward(S* out, S* att, const S* qkv, const std::uint8_t* keep, S p, S* scratch,
                       Index b_count, Index t_count, Index c, Index nh) noexcept {
  using namespace detail;
  const Index hs = c / nh;
  const Index T = t_count;
  const S scale = S(1) / std::sqrt(static_cast<S>(hs));
  const S keep_scale = S(1) / (S(1) - p);
  for (Index b = 0; b < b_count; ++b) {
    const S* base = qkv + b * T * 3 * c;
    for (Index h = 0; h < nh; ++h) {
      ConstStridedRowMap<S> q(base + h * hs, T, hs, Eigen::OuterStride<>(3 * c));
      ConstStridedRowMap<S> k(base + c + h * hs, T, hs, Eigen::OuterStride<>(3 * c));
      ConstStridedRowMap<S> v(base + 2 * c + h * hs, T, hs, Eigen::OuterStride<>(3 * c));
      S* a = att + (b * nh + h) * T * T;
      SquareMap<S> am(a, T, T);
      am.noalias() = q * k.transpose();
      for (Index i = 0; i < T; ++i) {
        // causal softmax of row i over j ≤ i (vectorised exp; max-subtracted for range)
        Eigen::Map<Eigen::Array<S, 1, Eigen::Dynamic>> row(a + i * T, i + 1);
        const S mx = row.maxCoeff() * scale;
        row = (row * scale - mx).exp();
        row *= S(1) / row.sum();
        for (Index j = i + 1; j < T; ++j) a[i * T + j] = S(0);
      }
      StridedRowMap<S> o(out + b * T * c + h * hs, T, hs, Eigen::OuterStride<>(c));
      if (keep != nullptr) {
        const std::uint8_t* kp = keep + (b * nh + h) * T * T;
        for (Index i = 0; i < T * T; ++i) scratch[i] = kp[i] ? a[i] * keep_scale : S(0);
        SquareMap<S> pd(scratch, T, T);
        o.noalias() = pd * v;
      } else {
        o.noalias() = am * v;
      }
    }
  }
}

/// @brief Backward of attention_forward. ACCUMULATES into dqkv (B, T, 3C).
/// @param[in] dout (B, T, C); qkv, att, keep, p as in forward.
/// @param scratch (2, T, T) workspace.
template <class S>
void attention_backward(S* dqkv, const S* dout, const S* qkv, const S* att,
                        const std::uint8_t* keep, S p, S* scratch, Index b_count, Index t_count,
                        Index c, Index nh) noexcept {
  using namespace detail;
  const Index hs = c / nh;
  const Index T = t_count;
  const S scale = S(1) / std::sqrt(static_cast<S>(hs));
  const S keep_scale = S(1) / (S(1) - p);
  S* pd = scratch;          // (T, T) dropped-out probabilities
  S* dp = scratch + T * T;  // (T, T) gradient w.r.t. probabilities, then scores
  for (Index b = 0; b < b_count; ++b) {
    const S* base = qkv + b * T * 3 * c;
    S* dbase = dqkv + b * T * 3 * c;
    for (Index h = 0; h < nh; ++h) {
      const Eigen::OuterStride<> s3(3 * c);
      ConstStridedRowMap<S> q(base + h * hs, T, hs, s3);
      ConstStridedRowMap<S> k(base + c + h * hs, T, hs, s3);
      ConstStridedRowMap<S> v(base + 2 * c + h * hs, T, hs, s3);
      StridedRowMap<S> dq(dbase + h * hs, T, hs, s3);
      StridedRowMap<S> dk(dbase + c + h * hs, T, hs, s3);
      StridedRowMap<S> dv(dbase + 2 * c + h * hs, T, hs, s3);
      ConstStridedRowMap<S> dO(dout + b * T * c + h * hs, T, hs, Eigen::OuterStride<>(c));
      const S* a = att + (b * nh + h) * T * T;
      const std::uint8_t* kp = keep != nullptr ? keep + (b * nh + h) * T * T : nullptr;
      SquareMap<S> pdm(pd, T, T);
      SquareMap<S> dpm(dp, T, T);
      if (kp != nullptr) {
        for (Index i = 0; i < T * T; ++i) pd[i] = kp[i] ? a[i] * keep_scale : S(0);
        dv.noalias() += pdm.transpose() * dO;
      } else {
        Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> am(a, T,
                                                                                               T);
        dv.noalias() += am.transpose() * dO;
      }
      dpm.noalias() = dO * v.transpose();
      // softmax backward on the causal rows: dS = P ⊙ (dP − Σ_j P·dP), times the score scale.
      for (Index i = 0; i < T; ++i) {
        S* drow = dp + i * T;
        const S* prow = a + i * T;
        if (kp != nullptr) {
          const std::uint8_t* krow = kp + i * T;
          for (Index j = 0; j <= i; ++j) drow[j] = krow[j] ? drow[j] * keep_scale : S(0);
        }
        S dot = 0;
        for (Index j = 0; j <= i; ++j) dot += prow[j] * drow[j];
        for (Index j = 0; j <= i; ++j) drow[j] = prow[j] * (drow[j] - dot) * scale;
        for (Index j = i + 1; j < T; ++j) drow[j] = S(0);
      }
      dq.noalias() += dpm * k;
      dk.noalias() += dpm.transpose() * q;
    }
  }
}

}  // namespace gridshield::dt::train
