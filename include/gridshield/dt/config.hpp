// SPDX-License-Identifier: MIT
// dt::Config: the Decision Transformer's hyper-parameters, the `config` metadata of
// docs/dt.md#config-keys.
#pragma once

#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"

namespace gridshield::dt {

/// @brief GELU variant of the MLP (docs/dt.md#architecture): GPT-2's tanh approximation or the
///        exact erf form.
enum class Activation { gelu_tanh, gelu_erf };

/// @brief What the action tokens and the head mean (docs/dt.md#policy,
/// docs/evaluation.md#safety-stack).
///  - delta: normalised setpoint changes Δa / action_scale (the default, trained with the ramp
///    penalty); the policy adds the delta to the last applied dispatch.
///  - absolute: normalised setpoints (a − action_mean) / action_scale (the safety-stack
///    comparison's variant, no ramp penalty); the policy proposes the setpoints directly.
enum class ActionMode { delta, absolute };

/// @brief Hyper-parameters of the network. Stored as a JSON string under
/// `__metadata__["config"]` of the weights file, with exactly these keys.
struct Config {
  Index state_dim = 708;      ///< S, observation features per state token
  Index act_dim = 48;         ///< A, action features (normalised setpoint deltas)
  Index n_layer = 6;          ///< transformer blocks
  Index n_head = 8;           ///< attention heads; d_model / n_head = head size
  Index d_model = 256;        ///< C, embedding width
  Index context = 32;         ///< K the model was trained with (timesteps; 3K tokens)
  Index max_timestep = 4096;  ///< rows of the timestep embedding table
  Activation activation = Activation::gelu_tanh;
  bool action_tanh = true;      ///< tanh on the action head
  double layernorm_eps = 1e-5;  ///< every LayerNorm's epsilon
  double rtg_scale = 1.0;       ///< return-to-go input = remaining return / rtg_scale
  double target_return = 0.0;   ///< default prompt (episode return to ask for), reward units
  ActionMode action_mode = ActionMode::delta;  ///< key `action_mode`, optional (default delta)

  Index head_size() const noexcept { return d_model / n_head; }
  /// Tokens in a window of k timesteps.
  static constexpr Index tokens(Index k) noexcept { return 3 * k; }

  /// Number of trainable floats (the size of dt::Weights' flat buffer).
  Index parameter_count() const noexcept {
    const Index d = d_model;
    const Index per_block =
        2 * d + (3 * d * d + 3 * d) + (d * d + d) + 2 * d + (4 * d * d + 4 * d) + (4 * d * d + d);
    return max_timestep * d + (d + d) + (state_dim * d + d) + (act_dim * d + d) + 2 * d +
           n_layer * per_block + 2 * d + (d * act_dim + act_dim);
  }

  /// Throws ConfigError (naming `source` and the field) unless every value is usable.
  void validate(const std::string& source = "dt::Config") const {
    auto bad = [&](const std::string& f, const std::string& why) {
      throw ConfigError(source + ": config field '" + f + "' " + why);
    };
    if (state_dim < 1) bad("state_dim", "must be >= 1");
    if (act_dim < 1) bad("act_dim", "must be >= 1");
    if (n_layer < 1) bad("n_layer", "must be >= 1");
    if (n_head < 1) bad("n_head", "must be >= 1");
    if (d_model < 1 || d_model % n_head != 0)
      bad("d_model", "must be a positive multiple of n_head (" + std::to_string(n_head) + ")");
    if (context < 1) bad("context", "must be >= 1");
    if (max_timestep < 1) bad("max_timestep", "must be >= 1");
    // Upper bounds keep parameter_count() free of signed overflow (largest total about
    // 2^46) and stop a malformed file from asking for absurd buffers; every real model is
    // far below them.
    auto at_most = [&](const char* f, Index v, Index max) {
      if (v > max) bad(f, "is " + std::to_string(v) + ", above the limit " + std::to_string(max));
    };
    at_most("state_dim", state_dim, Index{1} << 20);
    at_most("act_dim", act_dim, Index{1} << 20);
    at_most("n_layer", n_layer, Index{1} << 10);
    at_most("d_model", d_model, Index{1} << 16);
    at_most("context", context, Index{1} << 16);
    at_most("max_timestep", max_timestep, Index{1} << 24);
    if (!(layernorm_eps > 0.0) || !std::isfinite(layernorm_eps))
      bad("layernorm_eps", "must be finite and > 0");
    if (!(rtg_scale > 0.0) || !std::isfinite(rtg_scale)) bad("rtg_scale", "must be finite and > 0");
    if (!std::isfinite(target_return)) bad("target_return", "must be finite");
  }

  /// The JSON object of docs/dt.md#config-keys (compact, key order as in that table).
  std::string to_json() const {
    nlohmann::ordered_json j;
    j["state_dim"] = state_dim;
    j["act_dim"] = act_dim;
    j["n_layer"] = n_layer;
    j["n_head"] = n_head;
    j["d_model"] = d_model;
    j["context"] = context;
    j["max_timestep"] = max_timestep;
    j["activation"] = activation == Activation::gelu_tanh ? "gelu_tanh" : "gelu_erf";
    j["action_tanh"] = action_tanh;
    j["layernorm_eps"] = layernorm_eps;
    j["rtg_scale"] = rtg_scale;
    j["target_return"] = target_return;
    j["action_mode"] = action_mode == ActionMode::delta ? "delta" : "absolute";
    return j.dump();
  }

  /// Parses the `config` JSON string. Every key of docs/dt.md#config-keys except rtg_scale,
  /// target_return and action_mode is required; unknown keys are ignored (forward compatibility).
  /// @throws LoadError (bad JSON, missing or mistyped key) or ConfigError (bad value), both
  ///         naming `source` (the file) and the key.
  static Config from_json(const std::string& text, const std::string& source = "config") {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
      throw LoadError(source + ": __metadata__ 'config' is not valid JSON: " + e.what());
    }
    if (!j.is_object()) throw LoadError(source + ": __metadata__ 'config' is not a JSON object");
    Config c;
    auto integer = [&](const char* key, Index& dst) {
      if (!j.contains(key)) throw LoadError(source + ": config has no key '" + key + "'");
      if (!j[key].is_number_integer())
        throw LoadError(source + ": config key '" + key + "' is not an integer");
      dst = j[key].get<Index>();
    };
    auto number = [&](const char* key, double& dst, bool required) {
      if (!j.contains(key)) {
        if (required) throw LoadError(source + ": config has no key '" + key + "'");
        return;
      }
      if (!j[key].is_number())
        throw LoadError(source + ": config key '" + key + "' is not a number");
      dst = j[key].get<double>();
    };
    integer("state_dim", c.state_dim);
    integer("act_dim", c.act_dim);
    integer("n_layer", c.n_layer);
    integer("n_head", c.n_head);
    integer("d_model", c.d_model);
    integer("context", c.context);
    integer("max_timestep", c.max_timestep);
    if (!j.contains("activation") || !j["activation"].is_string())
      throw LoadError(source + ": config has no string key 'activation'");
    const auto act = j["activation"].get<std::string>();
    if (act == "gelu_tanh")
      c.activation = Activation::gelu_tanh;
    else if (act == "gelu_erf")
      c.activation = Activation::gelu_erf;
    else
      throw ConfigError(source + ": config field 'activation' is '" + act +
                        "', expected gelu_tanh or gelu_erf");
    if (!j.contains("action_tanh") || !j["action_tanh"].is_boolean())
      throw LoadError(source + ": config has no boolean key 'action_tanh'");
    c.action_tanh = j["action_tanh"].get<bool>();
    number("layernorm_eps", c.layernorm_eps, true);
    number("rtg_scale", c.rtg_scale, false);
    number("target_return", c.target_return, false);
    if (j.contains("action_mode")) {
      const auto& m = j["action_mode"];
      if (!m.is_string()) throw LoadError(source + ": config key 'action_mode' is not a string");
      const auto v = m.get<std::string>();
      if (v == "delta")
        c.action_mode = ActionMode::delta;
      else if (v == "absolute")
        c.action_mode = ActionMode::absolute;
      else
        throw ConfigError(source + ": config field 'action_mode' is '" + v +
                          "', expected delta or absolute");
    }
    c.validate(source);
    return c;
  }

  friend bool operator==(const Config&, const Config&) = default;
};

/// Floating-point operations of one forward pass over k timesteps (multiply-add = 2 flops),
/// counting the linear layers, the attention products and the head; the figure behind the
/// GFLOP/s of the benchmarks.
inline double forward_flops(const Config& c, Index k) noexcept {
  const double t = 3.0 * static_cast<double>(k), d = static_cast<double>(c.d_model);
  const double kk = static_cast<double>(k);
  double f = 2.0 * kk * d * (static_cast<double>(c.state_dim) + static_cast<double>(c.act_dim) + 1);
  const double per_block = 2.0 * t * d * (3 * d + d + 4 * d + 4 * d)  // c_attn, c_proj, mlp
                           + 2.0 * 2.0 * t * t * d;                   // QKᵀ and PV (full square)
  f += static_cast<double>(c.n_layer) * per_block;
  f += 2.0 * kk * d * static_cast<double>(c.act_dim);
  return f;
}

}  // namespace gridshield::dt
