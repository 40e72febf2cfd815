// SPDX-License-Identifier: MIT
// dt::forward: the Decision Transformer's inference pass over one window (docs/dt.md#architecture).
#pragma once

#include <algorithm>
#include <cstdint>
#include <utility>

#include <Eigen/Core>

#include "gridshield/core/config.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/dt/config.hpp"
#include "gridshield/dt/detail/gemm.hpp"
#include "gridshield/dt/ops/attention.hpp"
#include "gridshield/dt/ops/gelu.hpp"
#include "gridshield/dt/ops/layernorm.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/dt/workspace.hpp"

namespace gridshield::dt {

/// @brief One window of K timesteps, oldest first, as raw network inputs (already
/// normalised and scaled; dt_infer's input tensors). All arrays row-major and contiguous.
struct Window {
  const float* returns_to_go = nullptr;     ///< (K) R̂_k, i.e. [K, 1]
  const float* states = nullptr;            ///< (K, S)
  const float* actions = nullptr;           ///< (K, A); the last row is not seen by any
                                            ///< state token's prediction (causal mask)
  const std::int64_t* timesteps = nullptr;  ///< (K), each in [0, max_timestep)
  Index length = 0;                         ///< K, 1 ≤ K ≤ workspace.max_context()
};

namespace detail {
/// Runs f(part, parts) once with part = 0, parts = 1 (the single-threaded executor).
struct SerialExec {
  template <class F>
  void parallel(F&& f) noexcept {
    f(0, 1);
  }
};

/// [begin, end) of part `i` of `n` equal splits of [0, total).
inline std::pair<Index, Index> split(Index total, int i, int n) noexcept {
  return {total * i / n, total * (i + 1) / n};
}

/// linear_par over the output panels [p_begin, p_end) only (columns 32·p_begin onwards).
template <Epilogue E, class Exec>
inline void linear_par(Exec& ex, const Weights& w, std::size_t pack, Index m, const float* x,
                       Index lda, float* y, Index ldc, Index p_begin, Index p_end) noexcept {
  const PackedLinear& p = w.packs()[pack];
  ex.parallel([&](int i, int n) {
    const auto [b, e] = split(p_end - p_begin, i, n);
    linear_panels<E>(p, w.packed(), m, x, lda, y, ldc, p_begin + b, p_begin + e);
  });
}

template <Epilogue E, class Exec>
inline void linear_par(Exec& ex, const Weights& w, std::size_t pack, Index m, const float* x,
                       Index lda, float* y, Index ldc) noexcept {
  linear_par<E>(ex, w, pack, m, x, lda, y, ldc, 0, w.packs()[pack].panels());
}

template <class Exec>
inline void layernorm_par(Exec& ex, float* out, const float* x, Index rows, Index C, const float* g,
                          const float* b, float eps) noexcept {
  ex.parallel([&](int i, int n) {
    const auto [r0, r1] = split(rows, i, n);
    ops::layernorm_forward(out + r0 * C, C, x + r0 * C, C, r1 - r0, C, g, b, eps);
  });
}

/// The forward pass of dt::forward, with its data-parallel parts handed to `ex`.
/// LastOnly: only the prediction at the last state token is wanted (a policy decision).
/// Causality makes every other output irrelevant to it, so the last step's action token is
/// dropped everywhere and the last block runs its attention query, projection and MLP on
/// that one row; earlier blocks still process the whole window (their keys and values feed
/// the last row). The result equals row K-1 of the full pass.
template <bool LastOnly, class Exec>
inline void forward_impl(const Weights& w, Workspace& ws, const Window& win, Exec& ex) noexcept {
  GRIDSHIELD_ASSERT(is_compatible(w, ws));
  GRIDSHIELD_ASSERT(win.length >= 1 && win.length <= ws.max_context());
  GRIDSHIELD_ASSERT(!w.packed_stale());
  const Config& c = w.config();
  const Layout& L = w.layout();
  const Index K = win.length, C = c.d_model, S = c.state_dim, A = c.act_dim;
  const Index T = LastOnly ? 3 * K - 1 : 3 * K;  // tokens processed
  const Index hs = c.head_size();
  const Index kt_slice = hs * ops::attention_kt_stride(T), p_slice = ops::attention_kt_stride(T);
  const float eps = static_cast<float>(c.layernorm_eps);
  const float* P = w.params().data();
  float* x = ws.x.data();    // (T, C)
  float* xn = ws.xn.data();  // (T, C)

  // Embeddings: token 3k = return, 3k+1 = state, 3k+2 = action (row stride 3C per kind).
  linear_par<Epilogue::store>(ex, w, 0, K, win.states, S, x + C, 3 * C);
  linear_par<Epilogue::store>(ex, w, 1, K, win.actions, A, x + 2 * C, 3 * C);
  const float* wr = P + L.embed_return.weight;  // (C, 1)
  const float* br = P + L.embed_return.bias;
  const float* table = P + L.embed_timestep;  // (max_timestep, C)
  for (Index k = 0; k < K; ++k) {
    std::int64_t t = win.timesteps[k];
    GRIDSHIELD_ASSERT(t >= 0 && t < c.max_timestep);
    t = std::clamp<std::int64_t>(t, 0, c.max_timestep - 1);
    const float* te = table + t * C;
    const float r = win.returns_to_go[k];
    float* x0 = x + (3 * k) * C;
    for (Index j = 0; j < C; ++j) {
      x0[j] = wr[j] * r + br[j] + te[j];
      x0[C + j] += te[j];
      x0[2 * C + j] += te[j];
    }
  }
  layernorm_par(ex, x, x, T, C, P + L.embed_ln.weight, P + L.embed_ln.bias, eps);
  if (!ws.layers.empty()) ws.layers[0].topRows(T) = ws.x.topRows(T);

  for (Index l = 0; l < c.n_layer; ++l) {
    const Layout::Block& b = L.blocks[static_cast<std::size_t>(l)];
    const std::size_t pk = 2 + 4 * static_cast<std::size_t>(l);
    // Rows whose outputs are needed from this block: all, or just the last one.
    const Index r0 = (LastOnly && l == c.n_layer - 1) ? T - 1 : 0, m = T - r0;
    layernorm_par(ex, xn, x, T, C, P + b.ln_1.weight, P + b.ln_1.bias, eps);
    if (r0 > 0 && C % kPanel == 0) {
      // the last block of a decision: queries of the last row only, keys and values of all
      const Index qp = C / kPanel;
      linear_par<Epilogue::store>(ex, w, pk + 0, 1, xn + r0 * C, C, ws.qkv.data() + r0 * 3 * C,
                                  3 * C, 0, qp);
      linear_par<Epilogue::store>(ex, w, pk + 0, T, xn, C, ws.qkv.data(), 3 * C, qp, 3 * qp);
    } else {
      linear_par<Epilogue::store>(ex, w, pk + 0, T, xn, C, ws.qkv.data(), 3 * C);
    }
    ex.parallel([&](int i, int n) {  // heads split between threads; kt/p scratch per part
      const auto [h0, h1] = split(c.n_head, i, n);
      float* kt = ws.kt.data() + static_cast<Index>(i) * kt_slice;
      float* p = ws.p.data() + static_cast<Index>(i) * p_slice;
      for (Index h = h0; h < h1; ++h)
        ops::attention_head_forward(ws.att.data(), C, ws.qkv.data(), r0, T, C, hs, h, kt, p);
    });
    float* xr = x + r0 * C;
    float* xnr = xn + r0 * C;
    linear_par<Epilogue::accumulate>(ex, w, pk + 1, m, ws.att.data() + r0 * C, C, xr, C);
    layernorm_par(ex, xnr, xr, m, C, P + b.ln_2.weight, P + b.ln_2.bias, eps);
    linear_par<Epilogue::store>(ex, w, pk + 2, m, xnr, C, ws.h.data(), 4 * C);
    ex.parallel([&](int i, int n) {
      const auto [a0, a1] = split(m, i, n);
      ops::gelu_forward(ws.h.data() + a0 * 4 * C, (a1 - a0) * 4 * C, c.activation);
    });
    linear_par<Epilogue::accumulate>(ex, w, pk + 3, m, ws.h.data(), 4 * C, xr, C);
    if (!ws.layers.empty()) ws.layers[static_cast<std::size_t>(l) + 1].topRows(T) = ws.x.topRows(T);
  }

  const std::size_t head = 2 + 4 * static_cast<std::size_t>(c.n_layer);
  if constexpr (LastOnly) {
    const Index r = T - 1;  // = 3(K-1)+1, the last state token
    ops::layernorm_forward(xn + r * C, C, x + r * C, C, 1, C, P + L.ln_f.weight, P + L.ln_f.bias,
                           eps);
    linear_par<Epilogue::store>(ex, w, head, 1, xn + r * C, C, ws.actions.data() + (K - 1) * A, A);
    if (c.action_tanh) {
      Eigen::Map<Eigen::ArrayXf> a(ws.actions.data() + (K - 1) * A, A);
      a = a.tanh();
    }
  } else {
    layernorm_par(ex, xn, x, T, C, P + L.ln_f.weight, P + L.ln_f.bias, eps);
    if (!ws.layers.empty())
      ws.layers[static_cast<std::size_t>(c.n_layer) + 1].topRows(T) = ws.xn.topRows(T);
    // Head at the state tokens only: rows 3k+1 of xn, stride 3C.
    linear_par<Epilogue::store>(ex, w, head, K, xn + C, 3 * C, ws.actions.data(), A);
    if (c.action_tanh) {
      Eigen::Map<Eigen::ArrayXf> a(ws.actions.data(), K * A);
      a = a.tanh();
    }
  }
}
}  // namespace detail

/// @brief Runs the network on `win` and returns the head's output at every state token
/// (token 3k+1), a (K, A) view into `ws.actions`.
///
/// tokens (R̂_k, s_k, a_k) -> linear embeddings + timestep embedding -> embed_ln ->
/// n_layer × [x += attn(ln_1 x); x += mlp(ln_2 x)] -> ln_f -> predict_action (-> tanh).
/// Timesteps outside [0, max_timestep) are clamped to the table (asserted in debug).
/// @pre is_compatible(w, ws), 1 ≤ win.length ≤ ws.max_context(), !w.packed_stale()
/// @note noexcept, allocation-free, single-threaded; deterministic (same inputs, same bits).
///       dt::ParallelForward (parallel.hpp) runs the same pass on two threads.
inline Eigen::Map<const RowMatrixXf> forward(const Weights& w, Workspace& ws,
                                             const Window& win) noexcept {
  detail::SerialExec ex;
  detail::forward_impl<false>(w, ws, win, ex);
  return {ws.actions.data(), win.length, w.config().act_dim};
}

/// @brief The decision a policy needs: the head's output at the last state token only
/// (A values, a view into row K-1 of `ws.actions`), equal to row K-1 of forward().
/// Skips the work causality makes irrelevant to that output (the last step's action token,
/// and every other row of the last block's queries, attention output and MLP): about 15 %
/// fewer flops at the paper size. Other rows of ws.actions are not written. With record_layers,
/// the last block's recorded output is valid at row 3K-2 only.
/// @pre as forward(). @note noexcept, allocation-free.
inline Eigen::Map<const Eigen::VectorXf> forward_decision(const Weights& w, Workspace& ws,
                                                          const Window& win) noexcept {
  detail::SerialExec ex;
  detail::forward_impl<true>(w, ws, win, ex);
  return {ws.actions.data() + (win.length - 1) * w.config().act_dim, w.config().act_dim};
}

}  // namespace gridshield::dt
