// SPDX-License-Identifier: MIT
// Whole-network training forward (with activation caches) and backward for a batch of windows.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include "gridshield/core/config.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/dt/train/ops/attention.hpp"
#include "gridshield/dt/train/ops/dropout.hpp"
#include "gridshield/dt/train/ops/embedding.hpp"
#include "gridshield/dt/train/ops/gelu.hpp"
#include "gridshield/dt/train/ops/layernorm.hpp"
#include "gridshield/dt/train/ops/linear.hpp"
#include "gridshield/dt/train/ops/loss.hpp"
#include "gridshield/dt/train/ops/tanh_head.hpp"
#include "gridshield/dt/train/params.hpp"

namespace gridshield::dt::train {

/// @brief A batch of B windows of K timesteps (all row-major, already normalised).
template <class S>
struct BatchView {
  const S* rtg = nullptr;                   ///< (B, K) scaled returns-to-go R̂
  const S* states = nullptr;                ///< (B, K, S) normalised states
  const S* actions = nullptr;               ///< (B, K, A) action tokens
  const std::int64_t* timesteps = nullptr;  ///< (B, K) in [0, max_timestep)
  const S* targets = nullptr;               ///< (B, K, A) normalised Δa targets
  Index count = 0;                          ///< B

  /// The sub-batch of sequences [begin, begin + n).
  BatchView slice(Index begin, Index n, const NetDims& d) const noexcept {
    BatchView v;
    const Index K = d.context;
    v.rtg = rtg + begin * K;
    v.states = states + begin * K * d.state_dim;
    v.actions = actions + begin * K * d.act_dim;
    v.timesteps = timesteps + begin * K;
    v.targets = targets + begin * K * d.act_dim;
    v.count = n;
    return v;
  }
};

/// @brief Dropout settings of one forward pass; masks are keyed by (seed, step, site, sequence).
struct DropoutCtx {
  double p = 0.0;  ///< probability (0 = no dropout, the evaluation mode)
  std::uint64_t seed = 0;
  std::uint64_t step = 0;    ///< optimiser step (a new mask every step)
  Index first_sequence = 0;  ///< global index of the slice's first sequence
};

/// @brief Activations kept for backward and the backward scratch, for up to `capacity` windows
///        (llm.c's ActivationTensors; Data of the training step). Sized once at construction.
template <class S>
struct Activations {
  Index capacity = 0;
  Index count = 0;  ///< windows of the last forward
  bool dropout_on = false;
  double p = 0;
  // (B·K, C) embeddings, (B·T, C) stacked tokens, LN caches (B·T)
  AlignedVector<S> h_r, h_s, h_a, tokens, emb_mean, emb_rstd, x0;
  std::vector<std::uint8_t> emb_keep;  // (B·T·C)
  struct Layer {
    AlignedVector<S> ln1, ln1_mean, ln1_rstd, qkv, att, atty, res1, ln2, ln2_mean, ln2_rstd, fch,
        fch_gelu, res2;
    std::vector<std::uint8_t> att_keep, proj_keep, fc_keep;
  };
  std::vector<Layer> layers;
  AlignedVector<S> xs, lnf, lnf_mean, lnf_rstd, pred;  // state tokens (B·K, C), head (B·K, A)
  AlignedVector<S> atty_s;  // (B·K, C) last block: attention output at the state tokens
  // backward scratch
  AlignedVector<S> dres, dln, dqkv, datty, dfch, dfch_gelu, dproj, dtok, dh_r, dh_s, dh_a, dxs,
      dlnf, dpred, dhead, att_scratch;
  /// The matrix kernel of every Linear (ops/gemm.hpp) and its packing buffer (the largest
  /// weight: in·out floats).
  Gemm gemm = Gemm::eigen;
  AlignedVector<S> wpack;

  GemmCtx<S> gemm_ctx() noexcept { return {gemm, wpack.data()}; }

  Activations() = default;
  Activations(const NetDims& d, Index cap, bool with_dropout) { resize(d, cap, with_dropout); }

  void resize(const NetDims& d, Index cap, bool with_dropout) {
    capacity = cap;
    dropout_on = with_dropout;
    const Index C = d.d_model, T = d.tokens(), K = d.context, A = d.act_dim, NH = d.n_head;
    const Index N = cap * T, NK = cap * K;
    h_r.assign(NK * C, 0);
    h_s.assign(NK * C, 0);
    h_a.assign(NK * C, 0);
    tokens.assign(N * C, 0);
    emb_mean.assign(N, 0);
    emb_rstd.assign(N, 0);
    x0.assign(N * C, 0);
    emb_keep.assign(with_dropout ? N * C : 0, 1);
    layers.resize(d.n_layer);
    for (auto& L : layers) {
      L.ln1.assign(N * C, 0);
      L.ln1_mean.assign(N, 0);
      L.ln1_rstd.assign(N, 0);
      L.qkv.assign(N * 3 * C, 0);
      L.att.assign(cap * NH * T * T, 0);
      L.atty.assign(N * C, 0);
      L.res1.assign(N * C, 0);
      L.ln2.assign(N * C, 0);
      L.ln2_mean.assign(N, 0);
      L.ln2_rstd.assign(N, 0);
      L.fch.assign(N * 4 * C, 0);
      L.fch_gelu.assign(N * 4 * C, 0);
      L.res2.assign(N * C, 0);
      L.att_keep.assign(with_dropout ? cap * NH * T * T : 0, 1);
      L.proj_keep.assign(with_dropout ? N * C : 0, 1);
      L.fc_keep.assign(with_dropout ? N * C : 0, 1);
    }
    xs.assign(NK * C, 0);
    atty_s.assign(NK * C, 0);
    lnf.assign(NK * C, 0);
    lnf_mean.assign(NK, 0);
    lnf_rstd.assign(NK, 0);
    pred.assign(NK * A, 0);
    dres.assign(N * C, 0);
    dln.assign(N * C, 0);
    dqkv.assign(N * 3 * C, 0);
    datty.assign(N * C, 0);
    dfch.assign(N * 4 * C, 0);
    dfch_gelu.assign(N * 4 * C, 0);
    dproj.assign(N * C, 0);
    dtok.assign(N * C, 0);
    dh_r.assign(NK * C, 0);
    dh_s.assign(NK * C, 0);
    dh_a.assign(NK * C, 0);
    dxs.assign(NK * C, 0);
    dlnf.assign(NK * C, 0);
    dpred.assign(NK * A, 0);
    dhead.assign(NK * A, 0);
    att_scratch.assign(2 * T * T, 0);
    wpack.assign(std::max({4 * C * C, d.state_dim * C, A * C}), 0);
  }
};

namespace detail {
template <class S>
void zero(AlignedVector<S>& v, Index n) noexcept {
  std::fill(v.begin(), v.begin() + n, S(0));
}
/// Draws one dropout mask per sequence for a (B, per_seq) tensor.
inline void draw_masks(std::uint8_t* keep, Index b_count, Index per_seq, const DropoutCtx& ctx,
                       std::uint64_t site) noexcept {
  for (Index b = 0; b < b_count; ++b) {
    MaskStream rng(ctx.seed, ctx.step, site, static_cast<std::uint64_t>(ctx.first_sequence + b));
    dropout_mask(keep + b * per_seq, per_seq, ctx.p, rng);
  }
}
/// dropout_backward over R rows of C; state_rows: row n of the gradient uses mask row 3n+1.
template <class S>
void dropout_rows_backward(S* din, const S* dout, const std::uint8_t* keep, Index rows, Index c,
                           S p, bool state_rows) noexcept {
  if (!state_rows) {
    dropout_backward(din, dout, keep, rows * c, p);
    return;
  }
  for (Index n = 0; n < rows; ++n)
    dropout_backward(din + n * c, dout + n * c, keep + (3 * n + 1) * c, c, p);
}
/// Residual add with optional dropout on the branch: out = x + drop(branch).
template <class S>
void residual_dropout(S* out, const S* x, const S* branch, const std::uint8_t* keep, S p,
                      Index n) noexcept {
  if (keep == nullptr) {
    for (Index i = 0; i < n; ++i) out[i] = x[i] + branch[i];
  } else {
    const S scale = S(1) / (S(1) - p);
    for (Index i = 0; i < n; ++i) out[i] = x[i] + (keep[i] ? branch[i] * scale : S(0));
  }
}
}  // namespace detail

/// @brief Training forward of `batch` (dropout per ctx), caching everything backward needs.
/// @param[out] acts activations; acts.pred (B·K, A) holds Δâ.
/// @param loss_count M of delta_loss_forward: elements in the WHOLE batch (B_total·K·A).
/// @param huber_delta δ of the Huber data term (ops/loss.hpp); 0 = MSE.
/// @param lambda_churn weight of the adjacent-token churn penalty (churn_loss_forward); 0 = off.
/// @param churn_of_error the penalty acts on the change of the error Δâ − Δa (true) or of Δâ.
/// @return the loss parts of this slice (they add up over slices to the full-batch loss).
template <class S>
LossParts train_forward(const NetDims& d, const Tensors<const S>& w, Activations<S>& a,
                        const BatchView<S>& batch, const DropoutCtx& ctx, Index loss_count,
                        double lambda_ramp, double huber_delta = 0.0, double lambda_churn = 0.0,
                        bool churn_of_error = false) noexcept {
  GRIDSHIELD_ASSERT(batch.count <= a.capacity);
  GRIDSHIELD_ASSERT(ctx.p == 0.0 || a.dropout_on);
  const Index B = batch.count, K = d.context, T = d.tokens(), C = d.d_model, A = d.act_dim;
  const Index N = B * T, NK = B * K, NH = d.n_head;
  const S eps = static_cast<S>(d.layernorm_eps);
  const bool drop = ctx.p > 0.0;
  const S p = static_cast<S>(ctx.p);
  a.count = B;
  a.p = ctx.p;

  linear_forward(a.h_r.data(), batch.rtg, w.return_w, w.return_b, NK, 1, C, a.gemm_ctx());
  linear_forward(a.h_s.data(), batch.states, w.state_w, w.state_b, NK, d.state_dim, C,
                 a.gemm_ctx());
  linear_forward(a.h_a.data(), batch.actions, w.action_w, w.action_b, NK, A, C, a.gemm_ctx());
  dt_tokens_forward(a.tokens.data(), a.h_r.data(), a.h_s.data(), a.h_a.data(), batch.timesteps,
                    w.timestep_w, B, K, C);
  layernorm_forward(a.x0.data(), a.emb_mean.data(), a.emb_rstd.data(), a.tokens.data(),
                    w.embed_ln_w, w.embed_ln_b, N, C, eps);
  if (drop) {
    detail::draw_masks(a.emb_keep.data(), B, T * C, ctx, 0);
    dropout_forward(a.x0.data(), a.x0.data(), a.emb_keep.data(), N * C, p);
  }
  const S* x = a.x0.data();
  for (Index l = 0; l < d.n_layer; ++l) {
    auto& L = a.layers[l];
    const auto& bw = w.blocks[l];
    const std::uint64_t site = 1 + 3 * static_cast<std::uint64_t>(l);
    if (drop) {
      detail::draw_masks(L.att_keep.data(), B, NH * T * T, ctx, site);
      detail::draw_masks(L.proj_keep.data(), B, T * C, ctx, site + 1);
      detail::draw_masks(L.fc_keep.data(), B, T * C, ctx, site + 2);
    }
    layernorm_forward(L.ln1.data(), L.ln1_mean.data(), L.ln1_rstd.data(), x, bw.ln1_w, bw.ln1_b, N,
                      C, eps);
    linear_forward(L.qkv.data(), L.ln1.data(), bw.attn_w, bw.attn_b, N, C, 3 * C, a.gemm_ctx());
    attention_forward(L.atty.data(), L.att.data(), L.qkv.data(), drop ? L.att_keep.data() : nullptr,
                      p, a.att_scratch.data(), B, T, C, NH);
    if (l + 1 == d.n_layer) {
      // Last block: only the state tokens 3k+1 reach the head, so after attention (which
      // needs every token's k and v) the block runs on those B·K rows only; L.res1, L.ln2,
      // L.fch, L.fch_gelu and L.res2 then hold B·K rows.
      for (Index n = 0; n < NK; ++n)
        std::memcpy(&a.atty_s[n * C], &L.atty[(3 * n + 1) * C], sizeof(S) * C);
      linear_forward(a.dproj.data(), a.atty_s.data(), bw.proj_w, bw.proj_b, NK, C, C, a.gemm_ctx());
      const S scale = drop ? S(1) / (S(1) - p) : S(1);
      for (Index n = 0; n < NK; ++n) {
        const S* xr = x + (3 * n + 1) * C;
        const S* br = a.dproj.data() + n * C;
        S* o = L.res1.data() + n * C;
        if (drop) {
          // masks stay indexed by token row (3k+1) so they match the per-sequence streams
          const std::uint8_t* kr = L.proj_keep.data() + (3 * n + 1) * C;
          for (Index j = 0; j < C; ++j) o[j] = xr[j] + (kr[j] ? br[j] * scale : S(0));
        } else {
          for (Index j = 0; j < C; ++j) o[j] = xr[j] + br[j];
        }
      }
      layernorm_forward(L.ln2.data(), L.ln2_mean.data(), L.ln2_rstd.data(), L.res1.data(), bw.ln2_w,
                        bw.ln2_b, NK, C, eps);
      linear_forward(L.fch.data(), L.ln2.data(), bw.fc_w, bw.fc_b, NK, C, 4 * C, a.gemm_ctx());
      gelu_forward(L.fch_gelu.data(), L.fch.data(), NK * 4 * C, d.gelu);
      linear_forward(a.dproj.data(), L.fch_gelu.data(), bw.fcproj_w, bw.fcproj_b, NK, 4 * C, C,
                     a.gemm_ctx());
      for (Index n = 0; n < NK; ++n)
        detail::residual_dropout(L.res2.data() + n * C, L.res1.data() + n * C,
                                 a.dproj.data() + n * C,
                                 drop ? L.fc_keep.data() + (3 * n + 1) * C : nullptr, p, C);
      x = L.res2.data();
      break;
    }
    // the c_proj output is only needed for the residual: reuse the dproj scratch for it
    linear_forward(a.dproj.data(), L.atty.data(), bw.proj_w, bw.proj_b, N, C, C, a.gemm_ctx());
    detail::residual_dropout(L.res1.data(), x, a.dproj.data(), drop ? L.proj_keep.data() : nullptr,
                             p, N * C);
    layernorm_forward(L.ln2.data(), L.ln2_mean.data(), L.ln2_rstd.data(), L.res1.data(), bw.ln2_w,
                      bw.ln2_b, N, C, eps);
    linear_forward(L.fch.data(), L.ln2.data(), bw.fc_w, bw.fc_b, N, C, 4 * C, a.gemm_ctx());
    gelu_forward(L.fch_gelu.data(), L.fch.data(), N * 4 * C, d.gelu);
    linear_forward(a.dproj.data(), L.fch_gelu.data(), bw.fcproj_w, bw.fcproj_b, N, 4 * C, C,
                   a.gemm_ctx());
    detail::residual_dropout(L.res2.data(), L.res1.data(), a.dproj.data(),
                             drop ? L.fc_keep.data() : nullptr, p, N * C);
    x = L.res2.data();
  }
  // ln_f is per token and only the state tokens 3k+1 are read: normalise just those.
  std::memcpy(a.xs.data(), x, sizeof(S) * NK * C);  // x = the last block's B·K state rows
  layernorm_forward(a.lnf.data(), a.lnf_mean.data(), a.lnf_rstd.data(), a.xs.data(), w.ln_f_w,
                    w.ln_f_b, NK, C, eps);
  linear_forward(a.pred.data(), a.lnf.data(), w.head_w, w.head_b, NK, C, A, a.gemm_ctx());
  if (d.action_tanh) tanh_forward(a.pred.data(), a.pred.data(), NK * A);
  auto parts = delta_loss_forward(a.pred.data(), batch.targets, NK * A, loss_count, lambda_ramp,
                                  huber_delta);
  parts.churn = churn_loss_forward(a.pred.data(), churn_of_error ? batch.targets : nullptr, B, K, A,
                                   churn_pair_count(loss_count, K), lambda_churn);
  parts.total += parts.churn;
  return parts;
}

/// @brief Backward of train_forward (same batch, same acts). ACCUMULATES into g (the
///        parameter-shaped gradient buffer); the caller zeroes g once per optimiser step.
template <class S>
void train_backward(const NetDims& d, const Tensors<const S>& w, Activations<S>& a,
                    const BatchView<S>& batch, Tensors<S>& g, Index loss_count, double lambda_ramp,
                    double huber_delta = 0.0, double lambda_churn = 0.0,
                    bool churn_of_error = false) noexcept {
  const Index B = a.count, K = d.context, T = d.tokens(), C = d.d_model, A = d.act_dim;
  const Index N = B * T, NK = B * K, NH = d.n_head;
  const S p = static_cast<S>(a.p);
  const bool drop = a.p > 0.0;

  detail::zero(a.dpred, NK * A);
  delta_loss_backward(a.dpred.data(), a.pred.data(), batch.targets, NK * A, loss_count, lambda_ramp,
                      1.0, huber_delta);
  churn_loss_backward(a.dpred.data(), a.pred.data(), churn_of_error ? batch.targets : nullptr, B, K,
                      A, churn_pair_count(loss_count, K), lambda_churn);
  const S* dhead = a.dpred.data();
  if (d.action_tanh) {
    detail::zero(a.dhead, NK * A);
    tanh_backward(a.dhead.data(), a.dpred.data(), a.pred.data(), NK * A);
    dhead = a.dhead.data();
  }
  linear_backward(a.dlnf.data(), g.head_w, g.head_b, dhead, a.lnf.data(), w.head_w, NK, C, A,
                  a.gemm_ctx(), InputGrad::overwrite);
  detail::zero(a.dxs, NK * C);
  layernorm_backward(a.dxs.data(), g.ln_f_w, g.ln_f_b, a.dlnf.data(), a.xs.data(), w.ln_f_w,
                     a.lnf_mean.data(), a.lnf_rstd.data(), NK, C);
  for (Index l = d.n_layer - 1; l >= 0; --l) {
    auto& L = a.layers[l];
    const auto& bw = w.blocks[l];
    auto& gb = g.blocks[l];
    const S* xin = l == 0 ? a.x0.data() : a.layers[l - 1].res2.data();
    const bool last = l + 1 == d.n_layer;
    const Index R = last ? NK : N;  // rows of the MLP half (state rows only in the last block)
    if (last) std::copy(a.dxs.begin(), a.dxs.begin() + NK * C, a.dres.begin());
    // res2 = res1 + drop(c_proj(gelu(c_fc(ln_2(res1)))))
    if (drop) {
      detail::zero(a.dproj, R * C);
      detail::dropout_rows_backward(a.dproj.data(), a.dres.data(), L.fc_keep.data(), R, C, p, last);
    } else {
      std::copy(a.dres.begin(), a.dres.begin() + R * C, a.dproj.begin());
    }
    linear_backward(a.dfch_gelu.data(), gb.fcproj_w, gb.fcproj_b, a.dproj.data(), L.fch_gelu.data(),
                    bw.fcproj_w, R, 4 * C, C, a.gemm_ctx(), InputGrad::overwrite);
    detail::zero(a.dfch, R * 4 * C);
    gelu_backward(a.dfch.data(), a.dfch_gelu.data(), L.fch.data(), R * 4 * C, d.gelu);
    linear_backward(a.dln.data(), gb.fc_w, gb.fc_b, a.dfch.data(), L.ln2.data(), bw.fc_w, R, C,
                    4 * C, a.gemm_ctx(), InputGrad::overwrite);
    layernorm_backward(a.dres.data(), gb.ln2_w, gb.ln2_b, a.dln.data(), L.res1.data(), bw.ln2_w,
                       L.ln2_mean.data(), L.ln2_rstd.data(), R, C);
    // res1 = x + drop(c_proj(attn(c_attn(ln_1(x)))))
    if (drop) {
      detail::zero(a.dproj, R * C);
      detail::dropout_rows_backward(a.dproj.data(), a.dres.data(), L.proj_keep.data(), R, C, p,
                                    last);
    } else {
      std::copy(a.dres.begin(), a.dres.begin() + R * C, a.dproj.begin());
    }
    if (last) {
      // c_proj ran on the state rows: its input gradient goes back to rows 3k+1
      detail::zero(a.datty, N * C);
      linear_backward(a.dlnf.data(), gb.proj_w, gb.proj_b, a.dproj.data(), a.atty_s.data(),
                      bw.proj_w, NK, C, C, a.gemm_ctx(), InputGrad::overwrite);
      for (Index n = 0; n < NK; ++n)
        std::memcpy(&a.datty[(3 * n + 1) * C], &a.dlnf[n * C], sizeof(S) * C);
      // the residual gradient of the block input: d(res1) at the state rows, 0 elsewhere
      std::copy(a.dres.begin(), a.dres.begin() + NK * C, a.dxs.begin());
      detail::zero(a.dres, N * C);
      for (Index n = 0; n < NK; ++n)
        std::memcpy(&a.dres[(3 * n + 1) * C], &a.dxs[n * C], sizeof(S) * C);
    } else {
      linear_backward(a.datty.data(), gb.proj_w, gb.proj_b, a.dproj.data(), L.atty.data(),
                      bw.proj_w, N, C, C, a.gemm_ctx(), InputGrad::overwrite);
    }
    detail::zero(a.dqkv, N * 3 * C);
    attention_backward(a.dqkv.data(), a.datty.data(), L.qkv.data(), L.att.data(),
                       drop ? L.att_keep.data() : nullptr, p, a.att_scratch.data(), B, T, C, NH);
    linear_backward(a.dln.data(), gb.attn_w, gb.attn_b, a.dqkv.data(), L.ln1.data(), bw.attn_w, N,
                    C, 3 * C, a.gemm_ctx(), InputGrad::overwrite);
    layernorm_backward(a.dres.data(), gb.ln1_w, gb.ln1_b, a.dln.data(), xin, bw.ln1_w,
                       L.ln1_mean.data(), L.ln1_rstd.data(), N, C);
  }
  // x0 = drop(embed_ln(tokens))
  const S* dx0 = a.dres.data();
  if (drop) {
    detail::zero(a.dln, N * C);
    dropout_backward(a.dln.data(), a.dres.data(), a.emb_keep.data(), N * C, p);
    dx0 = a.dln.data();
  }
  detail::zero(a.dtok, N * C);
  layernorm_backward(a.dtok.data(), g.embed_ln_w, g.embed_ln_b, dx0, a.tokens.data(), w.embed_ln_w,
                     a.emb_mean.data(), a.emb_rstd.data(), N, C);
  detail::zero(a.dh_r, NK * C);
  detail::zero(a.dh_s, NK * C);
  detail::zero(a.dh_a, NK * C);
  dt_tokens_backward(a.dh_r.data(), a.dh_s.data(), a.dh_a.data(), g.timestep_w, a.dtok.data(),
                     batch.timesteps, B, K, C);
  linear_backward<S>(nullptr, g.return_w, g.return_b, a.dh_r.data(), batch.rtg, w.return_w, NK, 1,
                     C, a.gemm_ctx());
  linear_backward<S>(nullptr, g.state_w, g.state_b, a.dh_s.data(), batch.states, w.state_w, NK,
                     d.state_dim, C, a.gemm_ctx());
  linear_backward<S>(nullptr, g.action_w, g.action_b, a.dh_a.data(), batch.actions, w.action_w, NK,
                     A, C, a.gemm_ctx());
}

}  // namespace gridshield::dt::train
