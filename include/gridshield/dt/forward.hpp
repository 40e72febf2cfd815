// SPDX-License-Identifier: MIT
// dt::forward: the Decision Transformer's inference pass over one window (SPEC §5).
#pragma once

#include <algorithm>
#include <cstdint>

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
template <Epilogue E>
inline void linear(const Weights& w, std::size_t pack, Index m, const float* x, Index lda,
                   float* y, Index ldc) noexcept {
  const PackedLinear& p = w.packs()[pack];
  linear_panels<E>(p, w.packed(), m, x, lda, y, ldc, 0, p.panels());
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
inline Eigen::Map<const RowMatrixXf> forward(const Weights& w, Workspace& ws,
                                             const Window& win) noexcept {
  GRIDSHIELD_ASSERT(is_compatible(w, ws));
  GRIDSHIELD_ASSERT(win.length >= 1 && win.length <= ws.max_context());
  GRIDSHIELD_ASSERT(!w.packed_stale());
  using detail::Epilogue;
  const Config& c = w.config();
  const Layout& L = w.layout();
  const Index K = win.length, T = 3 * K, C = c.d_model, S = c.state_dim, A = c.act_dim;
  const float eps = static_cast<float>(c.layernorm_eps);
  const float* P = w.params().data();
  float* x = ws.x.data();    // (T, C)
  float* xn = ws.xn.data();  // (T, C)

  // Embeddings: token 3k = return, 3k+1 = state, 3k+2 = action (row stride 3C per kind).
  detail::linear<Epilogue::store>(w, 0, K, win.states, S, x + C, 3 * C);
  detail::linear<Epilogue::store>(w, 1, K, win.actions, A, x + 2 * C, 3 * C);
  const float* wr = P + L.embed_return.weight;  // (C, 1)
  const float* br = P + L.embed_return.bias;
  const float* table = P + L.embed_timestep;    // (max_timestep, C)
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
  ops::layernorm_forward(x, C, x, C, T, C, P + L.embed_ln.weight, P + L.embed_ln.bias, eps);
  if (!ws.layers.empty()) ws.layers[0].topRows(T) = ws.x.topRows(T);

  for (Index l = 0; l < c.n_layer; ++l) {
    const Layout::Block& b = L.blocks[static_cast<std::size_t>(l)];
    const std::size_t pk = 2 + 4 * static_cast<std::size_t>(l);
    ops::layernorm_forward(xn, C, x, C, T, C, P + b.ln_1.weight, P + b.ln_1.bias, eps);
    detail::linear<Epilogue::store>(w, pk + 0, T, xn, C, ws.qkv.data(), 3 * C);
    ops::attention_forward(ws.att.data(), ws.qkv.data(), T, C, c.n_head, ws.kt.data(),
                           ws.p.data());
    detail::linear<Epilogue::accumulate>(w, pk + 1, T, ws.att.data(), C, x, C);
    ops::layernorm_forward(xn, C, x, C, T, C, P + b.ln_2.weight, P + b.ln_2.bias, eps);
    detail::linear<Epilogue::store>(w, pk + 2, T, xn, C, ws.h.data(), 4 * C);
    ops::gelu_forward(ws.h.data(), T * 4 * C, c.activation);
    detail::linear<Epilogue::accumulate>(w, pk + 3, T, ws.h.data(), 4 * C, x, C);
    if (!ws.layers.empty()) ws.layers[static_cast<std::size_t>(l) + 1].topRows(T) = ws.x.topRows(T);
  }

  ops::layernorm_forward(xn, C, x, C, T, C, P + L.ln_f.weight, P + L.ln_f.bias, eps);
  if (!ws.layers.empty())
    ws.layers[static_cast<std::size_t>(c.n_layer) + 1].topRows(T) = ws.xn.topRows(T);
  // Head at the state tokens only: rows 3k+1 of xn, stride 3C.
  detail::linear<Epilogue::store>(w, 2 + 4 * static_cast<std::size_t>(c.n_layer), K, xn + C,
                                  3 * C, ws.actions.data(), A);
  if (c.action_tanh) {
    Eigen::Map<Eigen::ArrayXf> a(ws.actions.data(), K * A);
    a = a.tanh();
  }
  return {ws.actions.data(), K, A};
}

}  // namespace gridshield::dt
