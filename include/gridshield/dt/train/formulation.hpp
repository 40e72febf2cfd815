// SPDX-License-Identifier: MIT
// dt::train::apply_formulation: the offline dataset in the state features and action space of
// docs/dt.md#formulation (compact features, area residuals on top of the reference AGC).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/dt/config.hpp"
#include "gridshield/dt/features.hpp"
#include "gridshield/dt/train/dataset.hpp"

namespace gridshield::dt::train {

/// @brief The formulation a model is trained in (the config keys action_space and
///        state_features) and what it needs from the plant.
struct Formulation {
  ActionSpace action_space = ActionSpace::units;
  StateFeatures state_features = StateFeatures::full;
  CompactFeatureSpec features;   ///< used with StateFeatures::compact
  std::vector<Index> unit_area;  ///< area of each action column, used with area_residual
  Index n_areas = 0;             ///< used with area_residual
};

/// @brief Per area a and step t, r_t,a = Σ_{u in a} (a_t,u − ref_t,u), MW: the behaviour's
///        difference from the reference controller (OfflineDataset::reference_actions, the
///        tuned AGC run in shadow), the target of ActionSpace::area_residual.
/// @return (N, n_areas) row-major.
/// @throws ConfigError when the dataset has no reference_actions (naming the file) or the unit
///         map does not fit.
inline std::vector<float> area_residual_targets(const OfflineDataset& d,
                                                const std::vector<Index>& unit_area,
                                                Index n_areas) {
  if (d.reference_actions.empty())
    throw ConfigError(d.source +
                      ": action_space area_residual needs the reference controller's setpoints "
                      "(N, A), 'infos/reference_action' of the dataset (docs/dataset.md); this "
                      "dataset has none (regenerate it with gen_dataset, or let train_dt compute "
                      "them with --reference-agc)");
  if (static_cast<Index>(unit_area.size()) != d.act_dim || n_areas < 1)
    throw ConfigError(d.source + ": area_residual: the unit-to-area map has " +
                      std::to_string(unit_area.size()) + " entries, the actions " +
                      std::to_string(d.act_dim));
  for (Index a : unit_area)
    if (a < 0 || a >= n_areas)
      throw ConfigError(d.source + ": area_residual: a unit's area is outside [0, " +
                        std::to_string(n_areas) + ")");
  const Index A = d.act_dim;
  std::vector<float> r(static_cast<std::size_t>(d.steps * n_areas), 0.0f);
  for (Index t = 0; t < d.steps; ++t) {
    // summed in double: the area totals are thousands of MW, the residuals a few
    Eigen::VectorXd s = Eigen::VectorXd::Zero(n_areas);
    for (Index u = 0; u < A; ++u)
      s[unit_area[static_cast<std::size_t>(u)]] +=
          static_cast<double>(d.actions[t * A + u]) - d.reference_actions[t * A + u];
    for (Index a = 0; a < n_areas; ++a) r[t * n_areas + a] = static_cast<float>(s[a]);
  }
  return r;
}

/// @brief The compact features (dt::CompactFeatures, reset at every episode start) of every
///        step: (N, spec.size()) row-major, exactly what the policy computes online.
/// @throws ConfigError when the observation has the wrong width or a value read is not finite.
inline std::vector<float> compact_feature_rows(const OfflineDataset& d,
                                               const std::vector<Episode>& eps,
                                               const CompactFeatureSpec& spec) {
  CompactFeatures fx(spec);
  if (d.state_dim != fx.observation_dim())
    throw ConfigError(d.source + ": compact features read an observation of " +
                      std::to_string(fx.observation_dim()) + " values, the dataset has " +
                      std::to_string(d.state_dim));
  const Index F = fx.size(), S = d.state_dim;
  std::vector<float> out(static_cast<std::size_t>(d.steps * F), 0.0f);
  Eigen::VectorXd row(F);
  for (const auto& ep : eps) {
    fx.reset();
    for (Index t = ep.begin; t < ep.end; ++t) {
      const Eigen::Map<const Eigen::VectorXf> obs(&d.observations[t * S], S);
      if (!fx.compute(obs, row))
        throw ConfigError(d.source + ": compact features of step " + std::to_string(t) +
                          " could not be formed (non-finite observation)");
      for (Index j = 0; j < F; ++j) out[t * F + j] = static_cast<float>(row[j]);
    }
  }
  return out;
}

/// @brief The dataset in formulation `f`: observations replaced by the compact features
///        (StateFeatures::compact), actions by the area residuals (ActionSpace::area_residual;
///        reference_actions are then dropped: they are folded into the targets). Rewards,
///        terminals and timeouts are kept. With units + full the dataset is returned unchanged.
/// @throws ConfigError as area_residual_targets and compact_feature_rows.
inline OfflineDataset apply_formulation(const OfflineDataset& d, const std::vector<Episode>& eps,
                                        const Formulation& f) {
  OfflineDataset o = d;
  if (f.state_features == StateFeatures::compact) {
    o.observations = compact_feature_rows(d, eps, f.features);
    o.state_dim = f.features.size();
  }
  if (f.action_space == ActionSpace::area_residual) {
    o.actions = area_residual_targets(d, f.unit_area, f.n_areas);
    o.act_dim = f.n_areas;
    o.reference_actions.clear();
  }
  o.validate();
  return o;
}

}  // namespace gridshield::dt::train
