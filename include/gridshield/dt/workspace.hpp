// SPDX-License-Identifier: MIT
// dt::Workspace: every activation buffer of one DT forward pass, sized once at construction.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/dt/config.hpp"
#include "gridshield/dt/ops/attention.hpp"
#include "gridshield/dt/weights.hpp"

namespace gridshield::dt {

/// @brief The Data (CONTRIBUTING.md, Model / Data) for inference: activations for up to
///            `max_context` timesteps
/// (3·max_context tokens). Never resized after construction; one per thread of control.
///
/// Shapes, with T = 3·max_context tokens, C = d_model, A = act_dim:
///   x (T, C) residual stream · xn (T, C) LayerNorm output · qkv (T, 3C) · att (T, C)
///   h (T, 4C) MLP hidden · kt (2, C/NH, T) one head's keys per thread · p (2, T) one query's
///   probabilities per thread actions (max_context, A) the head's output at every state token.
/// With `record_layers`, `layers[0]` holds the embed_ln output, `layers[1+l]` block l's
/// output and `layers[n_layer+1]` the ln_f output (T, C each): for the reference tests.
class Workspace {
 public:
  Workspace() = default;
  /// @param max_context longest window (timesteps) forward() will be given; 0 = cfg.context.
  ///        May exceed the trained context (the context ablation runs K = 64 on a K = 32 model).
  explicit Workspace(const Config& cfg, Index max_context = 0, bool record_layers = false)
      : d_model(cfg.d_model),
        n_head(cfg.n_head),
        state_dim(cfg.state_dim),
        act_dim(cfg.act_dim),
        n_layer(cfg.n_layer) {
    cfg.validate();
    max_context_ = max_context > 0 ? max_context : cfg.context;
    const Index T = Config::tokens(max_context_), C = cfg.d_model;
    x.setZero(T, C);
    xn.setZero(T, C);
    qkv.setZero(T, 3 * C);
    att.setZero(T, C);
    h.setZero(T, 4 * C);
    kt.setZero(2 * cfg.head_size() * ops::attention_kt_stride(T));  // one slice per thread
    p.setZero(2 * ops::attention_kt_stride(T));
    actions.setZero(max_context_, cfg.act_dim);
    if (record_layers)
      layers.assign(static_cast<std::size_t>(cfg.n_layer + 2), RowMatrixXf::Zero(T, C));
  }
  explicit Workspace(const Weights& w, Index max_context = 0, bool record_layers = false)
      : Workspace(w.config(), max_context, record_layers) {}

  /// Longest window (timesteps) this workspace holds.
  Index max_context() const noexcept { return max_context_; }

  // Dimensions this workspace was built for (checked by is_compatible).
  Index d_model = 0, n_head = 0, state_dim = 0, act_dim = 0, n_layer = 0;

  RowMatrixXf x, xn, qkv, att, h;  // see the class comment for shapes
  Eigen::VectorXf kt, p;
  RowMatrixXf actions;              // (max_context, A)
  std::vector<RowMatrixXf> layers;  // empty unless record_layers

 private:
  Index max_context_ = 0;
};

/// True when `ws` was built for a config with the dimensions of `w` (Pinocchio's model.check).
inline bool is_compatible(const Weights& w, const Workspace& ws) noexcept {
  const Config& c = w.config();
  return ws.max_context() > 0 && ws.d_model == c.d_model && ws.n_head == c.n_head &&
         ws.state_dim == c.state_dim && ws.act_dim == c.act_dim && ws.n_layer == c.n_layer &&
         (ws.layers.empty() || static_cast<Index>(ws.layers.size()) == c.n_layer + 2);
}

}  // namespace gridshield::dt
