// SPDX-License-Identifier: MIT
// Bridges the training layout to dt::Config / dt::Weights (same order, same offsets, same file).
#pragma once

#include <map>
#include <span>
#include <string>
#include <vector>

#include "gridshield/core/error.hpp"
#include "gridshield/dt/config.hpp"
#include "gridshield/dt/train/params.hpp"
#include "gridshield/dt/weights.hpp"

namespace gridshield::dt::train {

/// @brief The training dimensions of an inference config.
inline NetDims dims_from_config(const Config& c) {
  NetDims d;
  d.state_dim = c.state_dim;
  d.act_dim = c.act_dim;
  d.n_layer = c.n_layer;
  d.n_head = c.n_head;
  d.d_model = c.d_model;
  d.context = c.context;
  d.max_timestep = c.max_timestep;
  d.gelu = c.activation == Activation::gelu_tanh ? Gelu::tanh_approx : Gelu::erf_exact;
  d.action_tanh = c.action_tanh;
  d.layernorm_eps = c.layernorm_eps;
  return d;
}

/// @brief Throws ConfigError unless the training layout and dt::Layout agree tensor by tensor
///        (name, offset, shape): then a training buffer IS a dt::Weights parameter buffer.
inline void check_same_layout(const ParamLayout& p, const Layout& l) {
  if (p.slots().size() != l.entries.size() || static_cast<std::size_t>(p.size()) != l.total)
    throw ConfigError("dt::train: training layout has " + std::to_string(p.slots().size()) +
                      " tensors / " + std::to_string(p.size()) + " floats, dt::Layout " +
                      std::to_string(l.entries.size()) + " / " + std::to_string(l.total));
  for (std::size_t i = 0; i < l.entries.size(); ++i) {
    const auto& a = p.slots()[i];
    const auto& b = l.entries[i];
    bool same = a.name == b.name && static_cast<std::size_t>(a.offset) == b.offset &&
                a.shape.size() == b.shape.size();
    for (std::size_t k = 0; same && k < a.shape.size(); ++k) same = a.shape[k] == b.shape[k];
    if (!same)
      throw ConfigError("dt::train: tensor " + std::to_string(i) + " differs: training '" + a.name +
                        "' vs dt::Layout '" + b.name + "'");
  }
}

/// @brief Copies the parameters of `w` into a training buffer of scalar S.
template <class S>
std::vector<S> params_from_weights(const Weights& w, const ParamLayout& layout) {
  check_same_layout(layout, w.layout());
  const auto src = w.params();
  return std::vector<S>(src.begin(), src.end());
}

/// @brief A dt::Weights holding `params` (layout.size() values) for config `cfg`.
/// @param norm optional normalisation (state mean, state std, action scale); empty = identity.
template <class S>
Weights weights_from_params(const Config& cfg, const ParamLayout& layout, const S* params) {
  Weights w(cfg);
  check_same_layout(layout, w.layout());
  auto dst = w.params_mut();
  for (std::size_t i = 0; i < dst.size(); ++i) dst[i] = static_cast<float>(params[i]);
  w.repack();
  return w;
}

}  // namespace gridshield::dt::train
