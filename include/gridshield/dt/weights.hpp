// SPDX-License-Identifier: MIT
// dt::Layout and dt::Weights: the DT's parameters in one contiguous float buffer with named views.
//
// The Layout fixes, for a Config, where every tensor of docs/dt.md#tensor-names lives in a flat
// float buffer (PyTorch nn.Linear layout, weight [out, in] row-major, so safetensors data is copied
// without a transpose). Gradients and AdamW moments use the same Layout, so optimiser steps and
// zeroing are single loops over `Layout::total` floats.
//
// dt::Weights is the Model of CONTRIBUTING.md's Model / Data rule: immutable once built, shareable
// between any number of Workspaces and threads. It also keeps a *packed* copy of every linear layer
// for the inference kernel (detail/gemm.hpp); whoever changes the flat parameters (a trainer) must
// call `repack()` before the next dt::forward (checked by GRIDSHIELD_ASSERT).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "gridshield/core/config.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/dt/config.hpp"
#include "gridshield/dt/detail/gemm.hpp"
#include "gridshield/io/safetensors.hpp"

namespace gridshield::dt {

/// Row-major float matrix: PyTorch's layout for weights and for [tokens, features] activations.
using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// @brief Offsets (in floats) of every tensor in the flat parameter buffer.
struct Layout {
  /// One tensor of the table: name of docs/dt.md#tensor-names, first float, shape (row-major).
  struct Entry {
    std::string name;
    std::size_t offset = 0;
    std::vector<std::int64_t> shape;
    std::size_t size() const noexcept {
      std::size_t n = 1;
      for (auto d : shape) n *= static_cast<std::size_t>(d);
      return n;
    }
  };
  /// A linear layer: weight [out, in] at `weight`, bias [out] at `bias`.
  struct Linear {
    std::size_t weight = 0, bias = 0;
    Index out = 0, in = 0;
  };
  /// A LayerNorm: gain [n] at `weight`, shift [n] at `bias`.
  struct Norm {
    std::size_t weight = 0, bias = 0;
    Index n = 0;
  };
  struct Block {
    Norm ln_1;
    Linear c_attn;     ///< [3C, C]; rows [0,C) q, [C,2C) k, [2C,3C) v
    Linear attn_proj;  ///< blocks.i.attn.c_proj [C, C]
    Norm ln_2;
    Linear c_fc;      ///< [4C, C]
    Linear mlp_proj;  ///< blocks.i.mlp.c_proj [C, 4C]
  };

  std::vector<Entry> entries;      ///< in canonical order (the order below)
  std::size_t total = 0;           ///< floats in the buffer
  std::size_t embed_timestep = 0;  ///< table [max_timestep, C]
  Linear embed_return, embed_state, embed_action;
  Norm embed_ln;
  std::vector<Block> blocks;
  Norm ln_f;
  Linear predict_action;

  Layout() = default;
  explicit Layout(const Config& c) {
    const Index d = c.d_model;
    auto add = [&](const std::string& name, std::vector<std::int64_t> shape) {
      Entry e{name, total, std::move(shape)};
      total += e.size();
      entries.push_back(std::move(e));
      return entries.back().offset;
    };
    auto lin = [&](const std::string& name, Index out, Index in) {
      Linear l;
      l.out = out;
      l.in = in;
      l.weight = add(name + ".weight", {out, in});
      l.bias = add(name + ".bias", {out});
      return l;
    };
    auto ln = [&](const std::string& name, Index n) {
      Norm l;
      l.n = n;
      l.weight = add(name + ".weight", {n});
      l.bias = add(name + ".bias", {n});
      return l;
    };
    embed_timestep = add("embed_timestep.weight", {c.max_timestep, d});
    embed_return = lin("embed_return", d, 1);
    embed_state = lin("embed_state", d, c.state_dim);
    embed_action = lin("embed_action", d, c.act_dim);
    embed_ln = ln("embed_ln", d);
    for (Index i = 0; i < c.n_layer; ++i) {
      const std::string p = "blocks." + std::to_string(i) + ".";
      Block b;
      b.ln_1 = ln(p + "ln_1", d);
      b.c_attn = lin(p + "attn.c_attn", 3 * d, d);
      b.attn_proj = lin(p + "attn.c_proj", d, d);
      b.ln_2 = ln(p + "ln_2", d);
      b.c_fc = lin(p + "mlp.c_fc", 4 * d, d);
      b.mlp_proj = lin(p + "mlp.c_proj", d, 4 * d);
      blocks.push_back(b);
    }
    ln_f = ln("ln_f", d);
    predict_action = lin("predict_action", c.act_dim, d);
  }

  /// The entry called `name`, or nullptr.
  const Entry* find(const std::string& name) const noexcept {
    for (const auto& e : entries)
      if (e.name == name) return &e;
    return nullptr;
  }
};

/// Names of the optional normalisation tensors (docs/dt.md#weights-file); absent means identity.
inline constexpr const char* kStateMeanName = "norm.state_mean";
inline constexpr const char* kStateStdName = "norm.state_std";
inline constexpr const char* kActionScaleName = "norm.action_scale";
/// Offset of absolute action tokens (ActionMode::absolute); absent means zeros.
inline constexpr const char* kActionMeanName = "norm.action_mean";

/// @brief The DT's constants: Config, flat parameters, normalisation, packed inference copy.
class Weights {
 public:
  Weights() = default;

  /// Zero-filled parameters for `cfg` (LayerNorm gains 1), identity normalisation.
  explicit Weights(const Config& cfg) : cfg_(cfg), layout_(cfg) {
    cfg_.validate();
    params_.assign(layout_.total, 0.0f);
    for (const auto* n : norms()) std::fill_n(params_.data() + n->weight, n->n, 1.0f);
    state_mean_ = Eigen::VectorXf::Zero(cfg.state_dim);
    state_std_ = Eigen::VectorXf::Ones(cfg.state_dim);
    action_scale_ = Eigen::VectorXf::Ones(cfg.act_dim);
    action_mean_ = Eigen::VectorXf::Zero(cfg.act_dim);
    repack();
  }

  /// GPT-2 style random initialisation (N(0, 0.02) weights, zero biases, unit LN gains,
  /// N(0, 0.02/sqrt(2 n_layer)) residual projections), seeded: for benchmarks and tests.
  static Weights random(const Config& cfg, std::uint32_t seed) {
    Weights w(cfg);
    std::mt19937 rng(seed);
    std::normal_distribution<float> nd(0.0f, 0.02f);
    const float proj = 0.02f / std::sqrt(2.0f * static_cast<float>(cfg.n_layer));
    std::normal_distribution<float> np(0.0f, proj);
    auto fill = [&](std::size_t off, std::size_t n, auto& dist) {
      for (std::size_t i = 0; i < n; ++i) w.params_[off + i] = dist(rng);
    };
    const auto& L = w.layout_;
    fill(L.embed_timestep, static_cast<std::size_t>(cfg.max_timestep * cfg.d_model), nd);
    for (const auto* l : {&L.embed_return, &L.embed_state, &L.embed_action, &L.predict_action})
      fill(l->weight, static_cast<std::size_t>(l->out * l->in), nd);
    for (const auto& b : L.blocks) {
      fill(b.c_attn.weight, static_cast<std::size_t>(b.c_attn.out * b.c_attn.in), nd);
      fill(b.c_fc.weight, static_cast<std::size_t>(b.c_fc.out * b.c_fc.in), nd);
      fill(b.attn_proj.weight, static_cast<std::size_t>(b.attn_proj.out * b.attn_proj.in), np);
      fill(b.mlp_proj.weight, static_cast<std::size_t>(b.mlp_proj.out * b.mlp_proj.in), np);
    }
    w.repack();
    return w;
  }

  /// @brief Loads a safetensors file (docs/dt.md#weights-file): the config from
  /// `__metadata__["config"]`, every tensor of the Layout (F32, exact shape), the optional
  /// norm.* tensors.
  /// @throws LoadError naming the file and the tensor (missing, wrong dtype or shape,
  ///         non-finite value, norm.state_std <= 0); ConfigError for a bad config value.
  ///         Nothing is returned unless everything loaded (all-or-nothing).
  static Weights load(const std::string& path) {
    const auto f = io::SafetensorsFile::read(path);
    return from_file(f);
  }

  /// As load(), from an already validated file image.
  static Weights from_file(const io::SafetensorsFile& f) {
    const Config cfg = Config::from_json(f.metadata("config"), f.path());
    // The parameters are allocated from the config before any tensor is read: refuse a
    // config that the file's data cannot possibly fill, so a few corrupt header bytes cannot
    // make the loader allocate gigabytes.
    // (The end of the last tensor bounds the data section from below; a missing tensor is
    // left to the per-tensor check, which names it.)
    std::uint64_t have_bytes = 0;
    for (const auto& n : f.names()) have_bytes = std::max<std::uint64_t>(have_bytes, f.info(n).end);
    const auto need_bytes = static_cast<std::uint64_t>(cfg.parameter_count()) * sizeof(float);
    if (have_bytes < need_bytes)
      throw LoadError(f.path() + ": config needs " + std::to_string(cfg.parameter_count()) +
                      " F32 parameters (" + std::to_string(need_bytes) +
                      " bytes), but the file's tensor data is only " + std::to_string(have_bytes) +
                      " bytes (config does not match the tensors, or the file is truncated)");
    Weights w(cfg);
    for (const auto& e : w.layout_.entries) {
      std::span<float> dst(w.params_.data() + e.offset, e.size());
      f.copy_f32(e.name, e.shape, dst);
      check_finite(f.path(), e.name, dst);
    }
    auto opt = [&](const char* name, Index n, Eigen::VectorXf& dst) {
      if (!f.contains(name)) return false;
      const std::int64_t shape[] = {n};
      f.copy_f32(name, shape, std::span<float>(dst.data(), static_cast<std::size_t>(n)));
      check_finite(f.path(), name, std::span<const float>(dst.data(), static_cast<std::size_t>(n)));
      return true;
    };
    w.has_norm_[0] = opt(kStateMeanName, cfg.state_dim, w.state_mean_);
    w.has_norm_[1] = opt(kStateStdName, cfg.state_dim, w.state_std_);
    w.has_norm_[2] = opt(kActionScaleName, cfg.act_dim, w.action_scale_);
    w.has_norm_[3] = opt(kActionMeanName, cfg.act_dim, w.action_mean_);
    for (Index i = 0; i < cfg.state_dim; ++i)
      if (!(w.state_std_[i] > 0.0f))
        throw LoadError(f.path() + ": tensor '" + std::string(kStateStdName) + "' has value " +
                        std::to_string(w.state_std_[i]) + " <= 0 at index " + std::to_string(i));
    for (Index i = 0; i < cfg.act_dim; ++i)
      if (!(w.action_scale_[i] > 0.0f))
        throw LoadError(f.path() + ": tensor '" + std::string(kActionScaleName) + "' has value " +
                        std::to_string(w.action_scale_[i]) + " <= 0 at index " + std::to_string(i));
    w.repack();
    return w;
  }

  /// Writes the file of docs/dt.md#weights-file (all parameters, the norm.* tensors that were
  /// loaded or set, config metadata plus `extra_metadata`). @throws LoadError when the file cannot
  /// be written.
  void save(const std::string& path,
            const std::map<std::string, std::string>& extra_metadata = {}) const {
    io::SafetensorsWriter wr;
    for (const auto& e : layout_.entries)
      wr.add<float>(e.name, e.shape, std::span<const float>(params_.data() + e.offset, e.size()));
    auto opt = [&](int i, const char* name, const Eigen::VectorXf& v) {
      if (has_norm_[i])
        wr.add<float>(name, {v.size()},
                      std::span<const float>(v.data(), static_cast<std::size_t>(v.size())));
    };
    opt(0, kStateMeanName, state_mean_);
    opt(1, kStateStdName, state_std_);
    opt(2, kActionScaleName, action_scale_);
    opt(3, kActionMeanName, action_mean_);
    for (const auto& [k, v] : extra_metadata) wr.set_metadata(k, v);
    wr.set_metadata("config", cfg_.to_json());
    wr.write(path);
  }

  const Config& config() const noexcept { return cfg_; }
  const Layout& layout() const noexcept { return layout_; }

  /// The flat parameter buffer (Layout::total floats, canonical order).
  std::span<const float> params() const noexcept { return params_; }
  /// Mutable parameters (for a trainer); marks the packed copy stale until repack().
  std::span<float> params_mut() noexcept {
    stale_ = true;
    return params_;
  }
  /// Rebuilds the packed inference copy from the flat parameters (allocates; not hot path).
  void repack() {
    const auto& L = layout_;
    packs_.clear();
    std::size_t total = 0;
    auto plan = [&](const Layout::Linear& l) {
      detail::PackedLinear p;
      p.out = l.out;
      p.in = l.in;
      p.offset = total;
      total += p.floats();
      p.bias = total;
      total += static_cast<std::size_t>(p.panels()) * detail::kPanel;
      packs_.push_back(p);
    };
    plan(L.embed_state);
    plan(L.embed_action);
    for (const auto& b : L.blocks) {
      plan(b.c_attn);
      plan(b.attn_proj);
      plan(b.c_fc);
      plan(b.mlp_proj);
    }
    plan(L.predict_action);
    packed_.assign(total, 0.0f);
    std::size_t i = 0;
    auto fill = [&](const Layout::Linear& l) {
      const auto& p = packs_[i++];
      detail::pack_linear(p, params_.data() + l.weight, params_.data() + l.bias,
                          packed_.data() + p.offset, packed_.data() + p.bias);
    };
    fill(L.embed_state);
    fill(L.embed_action);
    for (const auto& b : L.blocks) {
      fill(b.c_attn);
      fill(b.attn_proj);
      fill(b.c_fc);
      fill(b.mlp_proj);
    }
    fill(L.predict_action);
    stale_ = false;
  }
  /// True when params_mut() was taken since the last repack().
  bool packed_stale() const noexcept { return stale_; }

  /// Read-only view of a weight matrix [out, in] (row-major, PyTorch layout).
  Eigen::Map<const RowMatrixXf> weight(const Layout::Linear& l) const noexcept {
    return {params_.data() + l.weight, l.out, l.in};
  }
  /// Read-only view of a bias or LayerNorm vector of n floats at `offset`.
  Eigen::Map<const Eigen::VectorXf> vector(std::size_t offset, Index n) const noexcept {
    return {params_.data() + offset, n};
  }
  /// Read-only view of the timestep table [max_timestep, C].
  Eigen::Map<const RowMatrixXf> timestep_table() const noexcept {
    return {params_.data() + layout_.embed_timestep, cfg_.max_timestep, cfg_.d_model};
  }

  /// Normalisation (identity when the file had none): s_norm = (s - mean) / std and
  /// a = scale ⊙ network output. Dimensions S, S, A.
  const Eigen::VectorXf& state_mean() const noexcept { return state_mean_; }
  const Eigen::VectorXf& state_std() const noexcept { return state_std_; }
  const Eigen::VectorXf& action_scale() const noexcept { return action_scale_; }
  bool has_state_norm() const noexcept { return has_norm_[0] || has_norm_[1]; }
  bool has_action_scale() const noexcept { return has_norm_[2]; }
  /// Offset of absolute action tokens (zeros unless loaded or set).
  const Eigen::VectorXf& action_mean() const noexcept { return action_mean_; }
  /// Sets the normalisation tensors (they are then saved). @throws ConfigError on size/sign.
  void set_normalisation(const Eigen::VectorXf& mean, const Eigen::VectorXf& stdev,
                         const Eigen::VectorXf& action_scale) {
    if (mean.size() != cfg_.state_dim || stdev.size() != cfg_.state_dim ||
        action_scale.size() != cfg_.act_dim)
      throw ConfigError("dt::Weights::set_normalisation: sizes " + std::to_string(mean.size()) +
                        "/" + std::to_string(stdev.size()) + "/" +
                        std::to_string(action_scale.size()) + ", expected S=" +
                        std::to_string(cfg_.state_dim) + ", S, A=" + std::to_string(cfg_.act_dim));
    if (!(stdev.array() > 0.0f).all() || !(action_scale.array() > 0.0f).all() || !mean.allFinite())
      throw ConfigError("dt::Weights::set_normalisation: std and scale must be > 0, mean finite");
    state_mean_ = mean;
    state_std_ = stdev;
    action_scale_ = action_scale;
    has_norm_[0] = has_norm_[1] = has_norm_[2] = true;
  }
  /// Sets the absolute-action offset norm.action_mean (ActionMode::absolute; saved).
  /// @throws ConfigError on size or a non-finite value.
  void set_action_mean(const Eigen::VectorXf& mean) {
    if (mean.size() != cfg_.act_dim || !mean.allFinite())
      throw ConfigError("dt::Weights::set_action_mean: need " + std::to_string(cfg_.act_dim) +
                        " finite entries, got " + std::to_string(mean.size()));
    action_mean_ = mean;
    has_norm_[3] = true;
  }

  /// Packed inference copy (detail): per-linear descriptors in the order embed_state,
  /// embed_action, then per block c_attn, attn_proj, c_fc, mlp_proj, then predict_action.
  const std::vector<detail::PackedLinear>& packs() const noexcept { return packs_; }
  const float* packed() const noexcept { return packed_.data(); }

 private:
  static void check_finite(const std::string& path, const std::string& name,
                           std::span<const float> v) {
    for (std::size_t i = 0; i < v.size(); ++i)
      if (!std::isfinite(v[i]))
        throw LoadError(path + ": tensor '" + name + "' has a non-finite value at flat index " +
                        std::to_string(i));
  }
  std::vector<const Layout::Norm*> norms() const {
    std::vector<const Layout::Norm*> n{&layout_.embed_ln, &layout_.ln_f};
    for (const auto& b : layout_.blocks) {
      n.push_back(&b.ln_1);
      n.push_back(&b.ln_2);
    }
    return n;
  }

  Config cfg_;
  Layout layout_;
  std::vector<float> params_;
  Eigen::VectorXf state_mean_, state_std_, action_scale_, action_mean_;
  bool has_norm_[4] = {false, false, false, false};
  std::vector<detail::PackedLinear> packs_;
  std::vector<float, Eigen::aligned_allocator<float>> packed_;
  bool stale_ = false;
};

}  // namespace gridshield::dt
