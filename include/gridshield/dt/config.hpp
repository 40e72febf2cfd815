// SPDX-License-Identifier: MIT
// dt::Config: the Decision Transformer's hyper-parameters, the `config` metadata of
// docs/dt.md#config-keys.
#pragma once

#include <cmath>
#include <limits>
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

/// @brief What one action token stands for (docs/dt.md#formulation).
///  - units: one value per unit (act_dim = the plant's units; the paper's formulation).
///  - area_residual: one correction per area, MW, added on top of the tuned AGC's setpoints and
///    distributed to the area's units by the AGC's participation factors (act_dim = areas).
///    Tokens are levels r / action_scale (action_mode absolute with action_mean = 0), so a head
///    that outputs 0 proposes exactly the AGC's setpoints.
enum class ActionSpace { units, area_residual };

/// @brief What the area residual corrects (docs/dt.md#level-residual; area_residual only).
///  - increment: the reference AGC runs in shadow told every applied action (bumpless), so the
///    residual corrects the AGC's increment and a constant bias accumulates in the dispatch.
///  - level: the reference AGC runs free (its state driven by the observations only, never told
///    the applied action); setpoints = its output + the residual, so a constant bias only shifts
///    the setpoints by a constant, whose ACE the AGC's integral action then removes.
enum class ResidualMode { increment, level };

/// @brief What one state token is built from (docs/dt.md#formulation).
///  - full: the whole observation (708 values on the NPCC plant).
///  - compact: dt::CompactFeatures of the observation (dt/features.hpp): per-area ACE, its
///    change, its leaky integral, area frequency deviation, net export, headroom, plus f_coi
///    and ROCOF.
enum class StateFeatures { full, compact };

/// @brief The data term of the training loss (docs/dt.md#training).
enum class LossKind { mse, huber };

/// @brief How the per-output action_scale is fitted (docs/dt.md#normalisation).
///  - max: 1.1 × the largest |target| (every target inside the tanh head's range).
///  - quantile: the `action_scale_quantile` quantile of |target| (robust to rare spikes).
enum class ActionScaling { max, quantile };

/// @brief Learning-rate schedule after the warm-up (docs/dt.md#training).
enum class LrSchedule { constant, cosine };

/// @brief What the return-to-go token measures (docs/dt.md#relative-return-to-go).
///  - absolute: the remaining episode return Σ_{τ≥t} r_τ (the paper's).
///  - relative: the remaining return minus that of the reference controller (the tuned AGC
///    alone on the same disturbances), Σ_{τ≥t} (r_τ − r^ref_τ): "this much better than the
///    AGC". The reference's rewards are not observable online, so at inference the prompt
///    falls linearly to 0 over `rtg_horizon` steps instead of by the realised reward.
enum class RtgMode { absolute, relative };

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
  // Formulation keys (docs/dt.md#formulation): optional, written only when not the default, so
  // files of the paper formulation keep their exact config.
  ActionSpace action_space = ActionSpace::units;         ///< key `action_space`
  ResidualMode residual_mode = ResidualMode::increment;  ///< key `residual_mode`
  StateFeatures state_features = StateFeatures::full;    ///< key `state_features`
  /// Leak time constant of the compact features' ACE integral, s (0 = a plain running sum).
  double ace_integral_tau_s = 30.0;
  /// Control period the compact features' differences and integral use, s.
  double feature_dt_s = 0.1;
  // Training record (how the file was trained; inference does not read them).
  LossKind loss = LossKind::mse;                      ///< key `loss`
  double huber_delta = 1.0;                           ///< key `huber_delta`, normalised units
  ActionScaling action_scaling = ActionScaling::max;  ///< key `action_scaling`
  double action_scale_quantile = 0.99;                ///< key `action_scale_quantile`, (0, 1]
  LrSchedule lr_schedule = LrSchedule::constant;      ///< key `lr_schedule`
  bool zero_init_head = false;                        ///< key `zero_init_head`
  /// Range of the training returns-to-go, reward units (keys `rtg_min`, `rtg_max`): when set,
  /// the policy clamps its prompt into it every step and target_return must lie inside it.
  double rtg_min = -std::numeric_limits<double>::infinity();
  double rtg_max = std::numeric_limits<double>::infinity();
  /// Key `rtg` (written only when relative) and `rtg_horizon` (steps, written with relative):
  /// the training episodes' length, over which the relative prompt falls to 0 at inference.
  RtgMode rtg = RtgMode::absolute;
  Index rtg_horizon = 400;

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
    if (!(ace_integral_tau_s >= 0.0) || !std::isfinite(ace_integral_tau_s))
      bad("ace_integral_tau_s", "must be finite and >= 0");
    if (!(feature_dt_s > 0.0) || !std::isfinite(feature_dt_s))
      bad("feature_dt_s", "must be finite and > 0");
    if (!(huber_delta > 0.0) || !std::isfinite(huber_delta))
      bad("huber_delta", "must be finite and > 0");
    if (!(action_scale_quantile > 0.0 && action_scale_quantile <= 1.0))
      bad("action_scale_quantile", "must be in (0, 1]");
    if (std::isnan(rtg_min) || std::isnan(rtg_max) || rtg_min > rtg_max)
      bad("rtg_min", "must not exceed rtg_max");
    if (target_return < rtg_min || target_return > rtg_max)
      bad("target_return", "(" + std::to_string(target_return) +
                               ") must lie inside [rtg_min, rtg_max] = [" +
                               std::to_string(rtg_min) + ", " + std::to_string(rtg_max) +
                               "], the range of the training returns-to-go");
    if (rtg_horizon < 1) bad("rtg_horizon", "must be >= 1");
    if (action_space == ActionSpace::area_residual && action_mode != ActionMode::absolute)
      bad("action_mode",
          "must be absolute with action_space area_residual (the residual is a level on top of "
          "the AGC, not a change)");
    if (residual_mode == ResidualMode::level && action_space != ActionSpace::area_residual)
      bad("residual_mode", "level needs action_space area_residual");
  }

  /// True when the prompt is clamped (rtg_min and rtg_max were recorded).
  bool has_rtg_range() const noexcept { return std::isfinite(rtg_min) && std::isfinite(rtg_max); }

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
    const Config d;  // formulation keys only when they differ from the paper's defaults
    if (action_space != d.action_space)
      j["action_space"] = action_space == ActionSpace::units ? "units" : "area_residual";
    if (residual_mode != d.residual_mode)
      j["residual_mode"] = residual_mode == ResidualMode::increment ? "increment" : "level";
    if (state_features != d.state_features)
      j["state_features"] = state_features == StateFeatures::full ? "full" : "compact";
    if (state_features == StateFeatures::compact) {
      j["ace_integral_tau_s"] = ace_integral_tau_s;
      j["feature_dt_s"] = feature_dt_s;
    }
    if (loss != d.loss) j["loss"] = loss == LossKind::mse ? "mse" : "huber";
    if (loss == LossKind::huber) j["huber_delta"] = huber_delta;
    if (action_scaling != d.action_scaling)
      j["action_scaling"] = action_scaling == ActionScaling::max ? "max" : "quantile";
    if (action_scaling == ActionScaling::quantile)
      j["action_scale_quantile"] = action_scale_quantile;
    if (lr_schedule != d.lr_schedule)
      j["lr_schedule"] = lr_schedule == LrSchedule::constant ? "constant" : "cosine";
    if (zero_init_head) j["zero_init_head"] = true;
    if (has_rtg_range()) {
      j["rtg_min"] = rtg_min;
      j["rtg_max"] = rtg_max;
    }
    if (rtg == RtgMode::relative) {
      j["rtg"] = "relative";
      j["rtg_horizon"] = rtg_horizon;
    }
    return j.dump();
  }

  /// Parses the `config` JSON string. Every key of docs/dt.md#config-keys except rtg_scale,
  /// target_return, action_mode and the formulation keys (docs/dt.md#formulation) is required;
  /// unknown keys are ignored (forward compatibility).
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
    // An optional string key naming one of two values.
    auto choice = [&](const char* key, const char* a, const char* b, auto& dst, auto va, auto vb) {
      if (!j.contains(key)) return;
      const auto& m = j[key];
      if (!m.is_string()) throw LoadError(source + ": config key '" + key + "' is not a string");
      const auto v = m.get<std::string>();
      if (v == a)
        dst = va;
      else if (v == b)
        dst = vb;
      else
        throw ConfigError(source + ": config field '" + key + "' is '" + v + "', expected " + a +
                          " or " + b);
    };
    choice("action_space", "units", "area_residual", c.action_space, ActionSpace::units,
           ActionSpace::area_residual);
    choice("residual_mode", "increment", "level", c.residual_mode, ResidualMode::increment,
           ResidualMode::level);
    choice("state_features", "full", "compact", c.state_features, StateFeatures::full,
           StateFeatures::compact);
    choice("loss", "mse", "huber", c.loss, LossKind::mse, LossKind::huber);
    choice("action_scaling", "max", "quantile", c.action_scaling, ActionScaling::max,
           ActionScaling::quantile);
    choice("lr_schedule", "constant", "cosine", c.lr_schedule, LrSchedule::constant,
           LrSchedule::cosine);
    number("ace_integral_tau_s", c.ace_integral_tau_s, false);
    number("feature_dt_s", c.feature_dt_s, false);
    number("huber_delta", c.huber_delta, false);
    number("action_scale_quantile", c.action_scale_quantile, false);
    if (j.contains("zero_init_head")) {
      if (!j["zero_init_head"].is_boolean())
        throw LoadError(source + ": config key 'zero_init_head' is not a boolean");
      c.zero_init_head = j["zero_init_head"].get<bool>();
    }
    if (j.contains("rtg_min") != j.contains("rtg_max"))
      throw LoadError(source + ": config has only one of the keys 'rtg_min' and 'rtg_max'");
    number("rtg_min", c.rtg_min, false);
    number("rtg_max", c.rtg_max, false);
    choice("rtg", "absolute", "relative", c.rtg, RtgMode::absolute, RtgMode::relative);
    if (j.contains("rtg_horizon")) {
      if (!j["rtg_horizon"].is_number_integer())
        throw LoadError(source + ": config key 'rtg_horizon' is not an integer");
      c.rtg_horizon = j["rtg_horizon"].get<Index>();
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
