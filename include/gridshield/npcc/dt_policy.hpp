// SPDX-License-Identifier: MIT
// The Decision Transformer on the NPCC plant: the shipped model's path, loading, the
// docs/dataset.md#reward reward the prompt falls by, and a dt::DtPolicy set up for the plant
// (dispatch, ramps).
//
//   const auto weights = npcc::load_dt_weights(npcc::default_dt_model_path("delta"));
//   const auto reward = npcc::make_reward_model(plant);        // must outlive the policy
//   auto policy = npcc::make_dt_policy(plant, weights, reward);
//   auto shield = npcc::make_shield(plant, std::move(policy));  // npcc/shield_loop.hpp
#pragma once

#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>

#include "gridshield/core/error.hpp"
#include "gridshield/data/reward.hpp"
#include "gridshield/dt/policy.hpp"
#include "gridshield/dt/probe.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/power/npcc140_plant.hpp"

namespace gridshield::npcc {

/// How make_dt_policy() sets up the DT.
struct DtSettings {
  /// Return to ask for at t = 0 (reward units); NaN = the model's config.target_return.
  double target_return = std::numeric_limits<double>::quiet_NaN();
  /// EMA weight of the newest delta (1 = no smoothing).
  double ema_alpha = 1.0;
  /// Clip each proposed change to the plant's ramp limit (MW per step). The absolute-action
  /// variant of the safety-stack table (docs/evaluation.md#safety-stack) runs with false: the
  /// shield must catch it.
  bool clip_ramp = true;
  /// Forward-pass threads, 1 or 2.
  int threads = 1;
  /// Context fed to the network (timesteps); 0 = the model's trained K.
  Index context = 0;
};

/// @brief Path of a shipped model: `<models>/dt/<variant>/model.safetensors`, variant "delta"
///        (the main model) or "absolute". `models_dir` defaults to GRIDSHIELD_MODELS_DIR when
///        the program was built with it (examples, tests), else "models".
inline std::string default_dt_model_path(const std::string& variant = "delta",
                                         std::string models_dir = {}) {
  if (models_dir.empty()) {
#ifdef GRIDSHIELD_MODELS_DIR
    models_dir = GRIDSHIELD_MODELS_DIR;
#else
    models_dir = "models";
#endif
  }
  return (std::filesystem::path(models_dir) / "dt" / variant / "model.safetensors").string();
}

/// @brief Loads a DT for the NPCC plant, checks it fits (state_dim 708, act_dim 48) and probes
///        it (dt::probe_outputs): a model whose outputs are NaN/Inf on the probe windows is
///        refused here rather than leaving the shield on its fallback for every step.
/// @throws LoadError (missing or corrupt file, non-finite outputs; naming the file) or
///         ConfigError (wrong dimensions).
/// @note Allocates and runs the network a few times (≈ 5 forward passes): load time only.
inline std::shared_ptr<const dt::Weights> load_dt_weights(const std::string& path) {
  if (!std::filesystem::exists(path))
    throw LoadError(path +
                    ": no such model file (train one with build/bin/train_dt, see "
                    "models/dt/README.md)");
  auto w = std::make_shared<const dt::Weights>(dt::Weights::load(path));
  const auto& c = w->config();
  // Dimensions first: probing a model of the wrong size would only say less.
  if (c.state_dim != power::Npcc140Plant::kObservationDim ||
      c.act_dim != power::Npcc140Plant::kUnits)
    throw ConfigError(path + ": model has state_dim " + std::to_string(c.state_dim) +
                      " and act_dim " + std::to_string(c.act_dim) + ", the NPCC plant needs " +
                      std::to_string(power::Npcc140Plant::kObservationDim) + " and " +
                      std::to_string(power::Npcc140Plant::kUnits));
  dt::probe_outputs(*w, path);
  return w;
}

/// @brief The reward (docs/dataset.md#reward) of `plant` as the dataset generator computes it: cost
/// normalised by
///        the plant's initial dispatch, the plant's initial voltage and line violations tolerated.
inline data::RewardModel make_reward_model(const power::Npcc140Plant& plant,
                                           const data::RewardWeights& w = {}) {
  data::RewardModel m = data::make_reward_model(plant.network(), plant.setpoints(), w);
  VecX obs;
  plant.observe(obs);
  data::tolerate_base_case(m, obs);
  return m;
}

/// @brief A DtPolicy for `plant`: starts from the plant's dispatch, clips to its ramp limit
///        (unless `s.clip_ramp` is false) and lowers the prompt by `reward` after each step.
/// `reward` is used by pointer and must outlive the policy.
/// @throws ConfigError when the model does not fit the plant or a setting is invalid.
inline dt::DtPolicy make_dt_policy(const power::Npcc140Plant& plant,
                                   std::shared_ptr<const dt::Weights> weights,
                                   const data::RewardModel& reward, const DtSettings& s = {}) {
  if (!weights) throw ConfigError("npcc::make_dt_policy: no weights");
  dt::DtPolicy::Options o;
  o.target_return = s.target_return;
  o.ema_alpha = s.ema_alpha;
  if (s.clip_ramp) o.ramp_limit = VecX::Constant(plant.action_dim(), plant.ramp_mw_per_step());
  o.initial_action = plant.setpoints();
  o.context = s.context;
  o.threads = s.threads;
  o.reward = &data::reward_fn;
  o.reward_user = const_cast<data::RewardModel*>(&reward);  // reward_fn only reads it
  return dt::DtPolicy(std::move(weights), std::move(o));
}

}  // namespace gridshield::npcc
