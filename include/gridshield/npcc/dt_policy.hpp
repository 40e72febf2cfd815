// SPDX-License-Identifier: MIT
// The Decision Transformer on the NPCC plant: the shipped model's path, loading, the
// docs/dataset.md#reward reward the prompt falls by, and a dt::DtPolicy set up for the plant
// (dispatch, ramps).
//
//   const auto weights = npcc::load_dt_weights(npcc::default_dt_model_path("delta"));
//   const auto reward = npcc::make_reward_model(plant);        // must outlive the policy
//   auto policy = npcc::make_dt_policy(plant, weights, reward);
//   auto shield = npcc::make_shield(plant, std::move(policy));  // npcc/shield_loop.hpp
//
// Models of another formulation (docs/dt.md#formulation: compact state features, area residuals
// on top of the tuned AGC) run through npcc::DtController (make_dt_controller), which also runs
// the paper formulation.
#pragma once

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gridshield/control/pid_agc.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/data/reward.hpp"
#include "gridshield/dt/features.hpp"
#include "gridshield/dt/policy.hpp"
#include "gridshield/dt/probe.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"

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
  /// Area-residual models only (npcc::DtController): the most each area's residual may change
  /// from the one last applied, MW per step; infinity = no limit (docs/dt.md#residual-step).
  double residual_step_mw = std::numeric_limits<double>::infinity();
};

/// @brief Path of a shipped model: `<models>/dt/<variant>/model.safetensors`, variant "delta"
///        (the main model), "absolute" or "residual" (the compact level residual on the tuned
///        AGC; run it with make_dt_controller). `models_dir` defaults to GRIDSHIELD_MODELS_DIR when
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

/// @brief The compact features (docs/dt.md#compact-features) of the NPCC observation with the
///        constants recorded in `c` (feature_dt_s, ace_integral_tau_s).
inline dt::CompactFeatureSpec npcc_compact_feature_spec(const power::Network& net,
                                                        const dt::Config& c) {
  return dt::compact_feature_spec(net, c.feature_dt_s, c.ace_integral_tau_s);
}

/// @brief state_dim and act_dim a model of formulation `c` needs on the NPCC plant: 708 or the
///        compact features' 44; 48 units or 6 areas.
inline std::pair<Index, Index> npcc_dt_dims(const dt::Config& c) {
  const Index s = c.state_features == dt::StateFeatures::full
                      ? power::Npcc140Plant::kObservationDim
                      : 7 * power::Npcc140Plant::kAreas + 2;  // dt::CompactFeatureSpec::size()
  const Index a = c.action_space == dt::ActionSpace::units ? power::Npcc140Plant::kUnits
                                                           : power::Npcc140Plant::kAreas;
  return {s, a};
}

/// @brief Loads a DT for the NPCC plant, checks it fits (state_dim 708 or 44 with compact
///        features, act_dim 48 or 6 with area residuals, npcc_dt_dims) and probes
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
  const auto [want_s, want_a] = npcc_dt_dims(c);
  if (c.state_dim != want_s || c.act_dim != want_a)
    throw ConfigError(path + ": model has state_dim " + std::to_string(c.state_dim) +
                      " and act_dim " + std::to_string(c.act_dim) + ", the NPCC plant needs " +
                      std::to_string(want_s) + " and " + std::to_string(want_a) +
                      " for its formulation (docs/dt.md#formulation)");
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

/// @brief True for a model of the paper's formulation (48 unit setpoints, the full 708-feature
///        state, absolute return-to-go), the one make_dt_policy() runs.
inline bool is_paper_formulation(const dt::Config& c) noexcept {
  return c.action_space == dt::ActionSpace::units && c.state_features == dt::StateFeatures::full &&
         c.rtg == dt::RtgMode::absolute;
}

/// @brief A DtPolicy for `plant`: starts from the plant's dispatch, clips to its ramp limit
///        (unless `s.clip_ramp` is false) and lowers the prompt by `reward` after each step.
/// `reward` is used by pointer and must outlive the policy.
/// @throws ConfigError when the model does not fit the plant or a setting is invalid.
inline dt::DtPolicy make_dt_policy(const power::Npcc140Plant& plant,
                                   std::shared_ptr<const dt::Weights> weights,
                                   const data::RewardModel& reward, const DtSettings& s = {}) {
  if (!weights) throw ConfigError("npcc::make_dt_policy: no weights");
  if (!is_paper_formulation(weights->config()))
    throw ConfigError(
        "npcc::make_dt_policy: the model uses compact features, area residuals or a relative "
        "return-to-go (docs/dt.md#formulation); run it with npcc::make_dt_controller");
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

/// @brief A DT of any formulation (docs/dt.md#formulation) as a policy for the NPCC plant.
///
/// Per step:
///  1. the state the network sees: the observation (`full`) or dt::CompactFeatures of it
///     (`compact`), the very object the training data were made with (dt/train/formulation.hpp);
///  2. `units`: the inner dt::DtPolicy proposes the 48 setpoints, as make_dt_policy's does;
///     `area_residual`: the reference AGC (the tuned AGC of the plant's variant, the shield's
///     fallback law, run here in shadow and told every applied action) gives setpoints ref,
///     the inner policy gives one correction r_a per area (MW), and
///       out_i = clamp(clamp(ref_i + α_i r_a(i), Pmin_i, Pmax_i), applied_i ± ramp)
///     with α the AGC's participation factors (Σ over an area = 1, so the area's total moves by
///     r_a). A head that outputs 0 gives r = 0 and out = ref exactly: a collapsed model is the
///     AGC, not "no control".
///     With `residual_mode: level` (docs/dt.md#level-residual) the reference AGC runs free:
///     it is never told the applied action, so ref is what the tuned AGC alone would output on
///     these observations and a constant r shifts the setpoints by a constant instead of
///     accumulating in them.
///  3. on_applied(a): the AGC tracks a (increment mode only); the inner policy records the
///     applied residual
///     Σ_{i in area}(a_i − ref_i) (or a itself in `units`) and the reward of docs/dataset.md#reward
///     on the full observation. With a relative return-to-go (config `rtg: relative`,
///     docs/dt.md#relative-return-to-go) the reference's rewards on its own trajectory are not
///     observable, so the prompt falls instead by (its clamped start value) / rtg_horizon per
///     step, reaching 0 ("as good as the AGC from here on") after rtg_horizon steps.
/// act() and on_applied() are noexcept and allocation-free after construction.
class DtController {
 public:
  using Observation = VecX;
  using Action = VecX;

  /// @param reward used by pointer, must outlive the controller.
  /// @param agc the reference AGC; empty = tuned_agc_config(plant) (not certified here: the
  ///        shield certifies its own copy).
  /// @throws ConfigError when the model does not fit the plant or a setting is invalid.
  DtController(const power::Npcc140Plant& plant, std::shared_ptr<const dt::Weights> weights,
               const data::RewardModel& reward, const DtSettings& s = {},
               std::optional<control::AgcConfig> agc = std::nullopt)
      : reward_(&reward), inner_(make_inner(plant, weights, s)) {
    const dt::Config& c = weights->config();
    const auto [want_s, want_a] = npcc_dt_dims(c);
    if (c.state_dim != want_s || c.act_dim != want_a)
      throw ConfigError("npcc::DtController: model has state_dim " + std::to_string(c.state_dim) +
                        " and act_dim " + std::to_string(c.act_dim) + ", its formulation needs " +
                        std::to_string(want_s) + " and " + std::to_string(want_a));
    compact_ = c.state_features == dt::StateFeatures::compact;
    residual_ = c.action_space == dt::ActionSpace::area_residual;
    level_ = residual_ && c.residual_mode == dt::ResidualMode::level;
    relative_ = c.rtg == dt::RtgMode::relative;
    horizon_ = c.rtg_horizon;
    rtg_step_ = inner_.return_to_go() / static_cast<double>(horizon_);
    if (compact_) {
      if (std::abs(c.feature_dt_s - plant.config().control_period_s) > 1e-12)
        throw ConfigError("npcc::DtController: the model's feature_dt_s (" +
                          std::to_string(c.feature_dt_s) + " s) is not the plant's control period");
      fx_ = dt::CompactFeatures(npcc_compact_feature_spec(plant.network(), c));
      feat_ = VecX::Zero(fx_.size());
    }
    obs_ = VecX::Zero(power::Npcc140Plant::kObservationDim);
    initial_ = plant.setpoints();
    applied_ = initial_;
    proposal_ = initial_;
    if (residual_) {
      agc_.emplace(control::pid_agc_model_from_plant(plant, agc ? *agc : tuned_agc_config(plant)));
      ref_ = VecX::Zero(plant.action_dim());
      r_ = VecX::Zero(c.act_dim);
      r_applied_ = VecX::Zero(c.act_dim);
      ramp_ = s.clip_ramp ? plant.ramp_mw_per_step() : std::numeric_limits<double>::infinity();
    }
    if (!(s.residual_step_mw > 0))
      throw ConfigError("npcc::DtController: DtSettings.residual_step_mw must be > 0, got " +
                        std::to_string(s.residual_step_mw));
    residual_step_ = s.residual_step_mw;
  }

  void reset() noexcept {
    inner_.reset();
    rtg_step_ = inner_.return_to_go() / static_cast<double>(horizon_);
    steps_ = 0;
    if (compact_) fx_.reset();
    if (agc_) agc_->reset();
    if (residual_) r_applied_.setZero();
    applied_ = initial_;
    proposal_ = initial_;
    pending_ = false;
  }

  /// @brief The proposal (dim 48, MW) for observation `obs` (dim 708).
  /// @note noexcept, allocation-free.
  [[nodiscard]] ActStatus act(const VecX& obs, VecX& out) noexcept {
    if (obs.size() != obs_.size() || !obs.allFinite()) return ActStatus::invalid_observation;
    if (out.size() != applied_.size()) return ActStatus::failed;
    if (pending_) on_applied(proposal_);
    obs_ = obs;
    if (compact_ && !fx_.compute(obs, feat_)) return ActStatus::invalid_observation;
    const VecX& state = compact_ ? feat_ : obs;
    if (!residual_) {
      const ActStatus st = inner_.act(state, out);
      if (st != ActStatus::ok) return st;
      proposal_ = out;
      pending_ = true;
      return st;
    }
    const ActStatus sa = agc_->act(obs, ref_);
    if (sa != ActStatus::ok) return sa;
    const ActStatus st = inner_.act(state, r_);
    if (st != ActStatus::ok) return st;
    for (Index a = 0; a < r_.size(); ++a)  // no-op at the default infinite limit
      r_[a] = std::clamp(r_[a], r_applied_[a] - residual_step_, r_applied_[a] + residual_step_);
    const auto& m = agc_->model();
    for (Index i = 0; i < out.size(); ++i) {
      const Index a = m.unit_area[static_cast<std::size_t>(i)];
      const double v =
          std::clamp(ref_[i] + m.participation[i] * r_[a], m.p_min_mw[i], m.p_max_mw[i]);
      out[i] = std::clamp(v, applied_[i] - ramp_, applied_[i] + ramp_);
    }
    if (!out.allFinite()) return ActStatus::non_finite_output;
    proposal_ = out;
    pending_ = true;
    return ActStatus::ok;
  }

  /// @brief What the plant received this step (dim 48); see the class comment, step 3.
  /// @note noexcept, allocation-free.
  void on_applied(const VecX& applied) noexcept {
    if (!pending_) return;
    pending_ = false;
    const VecX& a =
        (applied.size() == applied_.size() && applied.allFinite()) ? applied : proposal_;
    if (residual_) {
      if (!level_) agc_->on_applied(a);  // level: the AGC runs free
      const auto& m = agc_->model();
      r_applied_.setZero();
      for (Index i = 0; i < a.size(); ++i)
        r_applied_[m.unit_area[static_cast<std::size_t>(i)]] += a[i] - ref_[i];
      inner_.on_applied(r_applied_);
    } else {
      inner_.on_applied(a);
    }
    if (relative_) {
      if (steps_ < horizon_) inner_.add_reward(rtg_step_);  // linear fall to 0, then 0
      ++steps_;
    } else {
      inner_.add_reward(data::reward_fn(obs_, a, const_cast<data::RewardModel*>(reward_)));
    }
    applied_ = a;
  }

  /// The inner DT (its window, prompt and history).
  const dt::DtPolicy& policy() const noexcept { return inner_; }
  /// The reference AGC's setpoints of the last act (area_residual only; empty otherwise).
  const VecX& reference() const noexcept { return ref_; }
  /// The per-area correction of the last act, MW (area_residual only).
  const VecX& residual() const noexcept { return r_; }
  /// The compact features of the last act (compact only).
  const VecX& features() const noexcept { return feat_; }

 private:
  static dt::DtPolicy make_inner(const power::Npcc140Plant& plant,
                                 const std::shared_ptr<const dt::Weights>& w, const DtSettings& s) {
    if (!w) throw ConfigError("npcc::DtController: no weights");
    const dt::Config& c = w->config();
    dt::DtPolicy::Options o;
    o.target_return = s.target_return;
    o.ema_alpha = s.ema_alpha;
    o.context = s.context;
    o.threads = s.threads;
    if (c.action_space == dt::ActionSpace::units) {
      if (s.clip_ramp) o.ramp_limit = VecX::Constant(plant.action_dim(), plant.ramp_mw_per_step());
      o.initial_action = plant.setpoints();
    } else {
      o.initial_action = VecX::Zero(c.act_dim);  // the AGC itself: no correction yet
    }
    return dt::DtPolicy(w, std::move(o));  // the reward is fed by on_applied (full observation)
  }

  const data::RewardModel* reward_;
  dt::DtPolicy inner_;
  bool compact_ = false, residual_ = false, level_ = false, pending_ = false, relative_ = false;
  Index horizon_ = 1, steps_ = 0;
  double rtg_step_ = 0.0;  // relative: the prompt's fall per step
  dt::CompactFeatures fx_;
  std::optional<control::PidAgc> agc_;
  VecX feat_, obs_, initial_, applied_, proposal_, ref_, r_, r_applied_;
  double ramp_ = 0.0;
  double residual_step_ = std::numeric_limits<double>::infinity();
};

/// @brief A DtController for `plant` (any formulation); `reward` must outlive it.
/// @throws ConfigError as DtController.
inline DtController make_dt_controller(const power::Npcc140Plant& plant,
                                       std::shared_ptr<const dt::Weights> weights,
                                       const data::RewardModel& reward, const DtSettings& s = {}) {
  return DtController(plant, std::move(weights), reward, s);
}

}  // namespace gridshield::npcc
