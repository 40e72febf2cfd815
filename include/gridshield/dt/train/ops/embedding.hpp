// SPDX-License-Identifier: MIT
// Training ops: table lookup (timestep embedding) and the DT token stacking, fwd and bwd.
#pragma once

#include <cstdint>

#include "gridshield/core/types.hpp"

namespace gridshield::dt::train {

/// @brief out[n, :] = table[idx[n], :] (torch.nn.Embedding). Indices must lie in [0, rows).
/// @param[out] out (N, C); @param[in] idx (N); @param[in] table (rows, C).
template <class S>
void embedding_forward(S* out, const std::int64_t* idx, const S* table, Index n, Index c) noexcept {
  for (Index i = 0; i < n; ++i) {
    const S* row = table + idx[i] * c;
    S* o = out + i * c;
    for (Index j = 0; j < c; ++j) o[j] = row[j];
  }
}

/// @brief Backward of embedding_forward: dtable[idx[n], :] += dout[n, :] (ACCUMULATES).
template <class S>
void embedding_backward(S* dtable, const S* dout, const std::int64_t* idx, Index n,
                        Index c) noexcept {
  for (Index i = 0; i < n; ++i) {
    S* row = dtable + idx[i] * c;
    const S* d = dout + i * c;
    for (Index j = 0; j < c; ++j) row[j] += d[j];
  }
}

/// @brief Builds the DT token sequence: x[b, 3k + j, :] = h_j[b, k, :] + table[ts[b, k], :]
///        for j = 0 (return), 1 (state), 2 (action) (token order R̂, s, a:
///        docs/dt.md#architecture).
/// @param[out] x (B, 3K, C).
/// @param[in] h_r, h_s, h_a (B, K, C) the three linear embeddings.
/// @param[in] ts (B, K) timesteps; table (max_timestep, C).
template <class S>
void dt_tokens_forward(S* x, const S* h_r, const S* h_s, const S* h_a, const std::int64_t* ts,
                       const S* table, Index b_count, Index k_count, Index c) noexcept {
  const S* hs[3] = {h_r, h_s, h_a};
  for (Index n = 0; n < b_count * k_count; ++n) {
    const S* te = table + ts[n] * c;
    for (int j = 0; j < 3; ++j) {
      S* o = x + (3 * n + j) * c;
      const S* h = hs[j] + n * c;
      for (Index i = 0; i < c; ++i) o[i] = h[i] + te[i];
    }
  }
}

/// @brief Backward of dt_tokens_forward. ACCUMULATES into dh_r, dh_s, dh_a (B, K, C) and
///        dtable (max_timestep, C). @param[in] dx (B, 3K, C).
template <class S>
void dt_tokens_backward(S* dh_r, S* dh_s, S* dh_a, S* dtable, const S* dx, const std::int64_t* ts,
                        Index b_count, Index k_count, Index c) noexcept {
  S* dhs[3] = {dh_r, dh_s, dh_a};
  for (Index n = 0; n < b_count * k_count; ++n) {
    S* dte = dtable + ts[n] * c;
    for (int j = 0; j < 3; ++j) {
      const S* d = dx + (3 * n + j) * c;
      S* dh = dhs[j] + n * c;
      for (Index i = 0; i < c; ++i) {
        dh[i] += d[i];
        dte[i] += d[i];
      }
    }
  }
}

}  // namespace gridshield::dt::train
