// SPDX-License-Identifier: MIT
// Training-side parameter layout: the tensors of docs/dt.md#tensor-names in one contiguous buffer
// (any Scalar).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/dt/train/ops/gelu.hpp"

namespace gridshield::dt::train {

/// @brief std::vector on 64-byte (EIGEN_MAX_ALIGN_BYTES) aligned storage.
///
/// Every training buffer uses it: Eigen's vectorised reductions peel a different number of
/// leading scalars depending on the address, so equal alignment is what makes two runs with
/// the same thread count agree bit for bit.
template <class S>
using AlignedVector = std::vector<S, Eigen::aligned_allocator<S>>;

/// @brief Network dimensions and switches needed by the training kernels (config of
///                docs/dt.md#config-keys).
struct NetDims {
  Index state_dim = 708;      ///< S
  Index act_dim = 48;         ///< A
  Index n_layer = 6;          ///< L
  Index n_head = 8;           ///< NH
  Index d_model = 256;        ///< C
  Index context = 32;         ///< K timesteps = 3K tokens
  Index max_timestep = 4096;  ///< rows of embed_timestep
  Gelu gelu = Gelu::tanh_approx;
  bool action_tanh = true;
  double layernorm_eps = 1e-5;

  Index tokens() const noexcept { return 3 * context; }

  /// @throws ConfigError on non-positive sizes or d_model not divisible by n_head.
  void validate() const {
    if (state_dim <= 0 || act_dim <= 0 || n_layer <= 0 || n_head <= 0 || d_model <= 0 ||
        context <= 0 || max_timestep <= 0)
      throw ConfigError("dt::train::NetDims: every dimension must be positive");
    if (d_model % n_head != 0)
      throw ConfigError("dt::train::NetDims: d_model " + std::to_string(d_model) +
                        " is not divisible by n_head " + std::to_string(n_head));
  }
};

/// @brief One named tensor of the parameter buffer.
struct TensorSlot {
  std::string name;          ///< docs/dt.md#tensor-names, e.g. "blocks.0.attn.c_attn.weight"
  Index offset = 0;          ///< first element in the buffer
  std::vector<Index> shape;  ///< PyTorch shape ([out, in] for nn.Linear weights)
  Index numel = 0;
  /// AdamW decoupled weight decay applies to this tensor: the nn.Linear weight matrices only.
  /// Biases, LayerNorm gains/offsets and the timestep embedding table are not decayed (the
  /// minGPT/nanoGPT convention); tools/make_dt_train_reference.py uses the same groups.
  bool decay = false;
};

/// @brief name → (offset, shape) table of every trainable tensor, in order of
/// docs/dt.md#tensor-names.
///
/// Parameters, gradients and both AdamW moments use this one layout (llm.c style), so zeroing,
/// reduction, clipping and the optimiser are single loops over a flat buffer.
class ParamLayout {
 public:
  ParamLayout() = default;
  explicit ParamLayout(const NetDims& d) {
    d.validate();
    const Index C = d.d_model;
    add("embed_timestep.weight", {d.max_timestep, C}, false);
    add("embed_return.weight", {C, 1}, true);
    add("embed_return.bias", {C}, false);
    add("embed_state.weight", {C, d.state_dim}, true);
    add("embed_state.bias", {C}, false);
    add("embed_action.weight", {C, d.act_dim}, true);
    add("embed_action.bias", {C}, false);
    add("embed_ln.weight", {C}, false);
    add("embed_ln.bias", {C}, false);
    for (Index l = 0; l < d.n_layer; ++l) {
      const std::string p = "blocks." + std::to_string(l) + ".";
      add(p + "ln_1.weight", {C}, false);
      add(p + "ln_1.bias", {C}, false);
      add(p + "attn.c_attn.weight", {3 * C, C}, true);
      add(p + "attn.c_attn.bias", {3 * C}, false);
      add(p + "attn.c_proj.weight", {C, C}, true);
      add(p + "attn.c_proj.bias", {C}, false);
      add(p + "ln_2.weight", {C}, false);
      add(p + "ln_2.bias", {C}, false);
      add(p + "mlp.c_fc.weight", {4 * C, C}, true);
      add(p + "mlp.c_fc.bias", {4 * C}, false);
      add(p + "mlp.c_proj.weight", {C, 4 * C}, true);
      add(p + "mlp.c_proj.bias", {C}, false);
    }
    add("ln_f.weight", {C}, false);
    add("ln_f.bias", {C}, false);
    add("predict_action.weight", {d.act_dim, C}, true);
    add("predict_action.bias", {d.act_dim}, false);
  }

  const std::vector<TensorSlot>& slots() const noexcept { return slots_; }
  Index size() const noexcept { return total_; }

  /// @return the slot called name. @throws LoadError when there is none.
  const TensorSlot& at(const std::string& name) const {
    for (const auto& s : slots_)
      if (s.name == name) return s;
    throw LoadError("dt::train::ParamLayout: no tensor '" + name + "'");
  }
  Index offset(const std::string& name) const { return at(name).offset; }

 private:
  void add(std::string name, std::vector<Index> shape, bool decay) {
    TensorSlot s;
    s.name = std::move(name);
    s.offset = total_;
    s.numel = 1;
    for (Index v : shape) s.numel *= v;
    s.shape = std::move(shape);
    s.decay = decay;
    total_ += s.numel;
    slots_.push_back(std::move(s));
  }
  std::vector<TensorSlot> slots_;
  Index total_ = 0;
};

/// @brief Typed pointers of one block's tensors (P = S* or const S*).
template <class P>
struct BlockTensors {
  P ln1_w, ln1_b, attn_w, attn_b, proj_w, proj_b, ln2_w, ln2_b, fc_w, fc_b, fcproj_w, fcproj_b;
};

/// @brief Typed pointers into a parameter-shaped buffer (weights, gradients or moments).
template <class S>
struct Tensors {
  S* timestep_w;
  S *return_w, *return_b, *state_w, *state_b, *action_w, *action_b;
  S *embed_ln_w, *embed_ln_b;
  std::vector<BlockTensors<S*>> blocks;
  S *ln_f_w, *ln_f_b, *head_w, *head_b;
};

/// @brief Binds the pointers of a buffer laid out by `layout` (base has layout.size() values).
template <class S>
Tensors<S> bind_tensors(const ParamLayout& layout, const NetDims& d, S* base) {
  auto at = [&](const std::string& n) { return base + layout.offset(n); };
  Tensors<S> t;
  t.timestep_w = at("embed_timestep.weight");
  t.return_w = at("embed_return.weight");
  t.return_b = at("embed_return.bias");
  t.state_w = at("embed_state.weight");
  t.state_b = at("embed_state.bias");
  t.action_w = at("embed_action.weight");
  t.action_b = at("embed_action.bias");
  t.embed_ln_w = at("embed_ln.weight");
  t.embed_ln_b = at("embed_ln.bias");
  for (Index l = 0; l < d.n_layer; ++l) {
    const std::string p = "blocks." + std::to_string(l) + ".";
    t.blocks.push_back({at(p + "ln_1.weight"), at(p + "ln_1.bias"), at(p + "attn.c_attn.weight"),
                        at(p + "attn.c_attn.bias"), at(p + "attn.c_proj.weight"),
                        at(p + "attn.c_proj.bias"), at(p + "ln_2.weight"), at(p + "ln_2.bias"),
                        at(p + "mlp.c_fc.weight"), at(p + "mlp.c_fc.bias"),
                        at(p + "mlp.c_proj.weight"), at(p + "mlp.c_proj.bias")});
  }
  t.ln_f_w = at("ln_f.weight");
  t.ln_f_b = at("ln_f.bias");
  t.head_w = at("predict_action.weight");
  t.head_b = at("predict_action.bias");
  return t;
}

}  // namespace gridshield::dt::train
