// SPDX-License-Identifier: MIT
// data::RewardModel: the reward of docs/dataset.md#reward r_t = r(s_t, a_t), a pure function of the
// observation, the applied setpoints and constants of the network (so DtPolicy can recompute it
// online).
//
//   r_t = -(lambda_f F + lambda_ace A + lambda_c C + lambda_v Psi),  lambda = (1, 1, 0.1, 10)
// on normalised terms:
//   F   = |f_coi - f_nom| / 0.01 Hz                 (10 mHz = 1; a 50 mHz sag gives 5)
//   A   = sum_a |ACE_a| / 100 MW                     (100 MW of area control error = 1)
//   C   = C_op(a_t) / C_op(a_base),  C_op(a) = sum_i alpha_i + beta_i a_i + gamma_i a_i^2 ($/h,
//         the network's cost curves), a_base = the base-case dispatch (load scale 1), so C ~ 1
//         and lambda_c C ~ 0.1 per step: a 1 % cost change moves the reward by 0.001, while a
//         10 mHz deviation or 100 MW of ACE moves it by 1 (frequency and ACE dominate cost);
//   Psi = sum_l max(0, |P_l| - R_l) / 100 MW        (line overload over the rating R_l, MW;
//         unrated branches, R_l = 0, are skipped)
//       + sum_b max(0, |V_b - 1| - delta_v) / 0.01 p.u.,  delta_v = 0.05
//         (each 0.01 p.u. beyond the band = 1, like 100 MW of overload).
// Pre-existing violations: the NPCC base case already has buses outside 0.95-1.05 p.u. that
// no dispatch can fix (their term alone was ~6 per step, x lambda_v = 60, drowning F and A).
// tolerate_base_case() raises each hinge to the base-case value (per bus: max(delta_v,
// |V_b,base - 1|); per line: max(R_l, |P_l,base|)), the same rule the CVU applies: a
// violation that exists before control may stay but not worsen.
// The observation is in the order of docs/observation.md#layout (V 140, theta 140, f_coi, P_branch
// 233, P_gen 48, P_load 140, ACE 6); the offsets are parameters so other plants can use the same
// model.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Core>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/network.hpp"

namespace gridshield::data {

/// Weights and normalisers of the reward (defaults of docs/dataset.md#reward; see the file
/// comment).
struct RewardWeights {
  double lambda_f = 1.0, lambda_ace = 1.0, lambda_c = 0.1, lambda_v = 10.0;
  double f_unit_hz = 0.01;          ///< |Δf| normaliser, Hz
  double ace_unit_mw = 100.0;       ///< Σ|ACE| normaliser, MW
  double overload_unit_mw = 100.0;  ///< line overload normaliser, MW
  double v_unit_pu = 0.01;          ///< voltage excess normaliser, p.u.
  double delta_v_pu = 0.05;         ///< voltage band half-width, p.u.
};

/// @brief Constants of the reward (the Model): layout, nominal frequency, ratings and costs.
struct RewardModel {
  RewardWeights w;
  double f_nom_hz = 60.0;
  Index n_bus = 0, n_branch = 0, n_unit = 0, n_area = 0;
  Index v_offset = 0, f_offset = 0, branch_offset = 0, ace_offset = 0;
  VecX rating_mw;  ///< per branch, MW (0 = unrated)
  /// Per-branch hinge of Psi_line, MW: rating_mw, raised by tolerate_base_case() (0 = unrated).
  VecX line_limit_mw;
  /// Per-bus half-width of the voltage band, p.u.: delta_v, raised by tolerate_base_case().
  VecX v_band_pu;
  VecX cost_alpha, cost_beta, cost_gamma;  ///< per unit: $/h, $/MWh, $/MW^2h
  double base_cost_per_h = 1.0;            ///< C_op(a_base), $/h, > 0
};

/// The four normalised terms and the reward.
struct RewardTerms {
  double freq = 0, ace = 0, cost = 0, psi = 0, psi_line = 0, psi_volt = 0, reward = 0;
};

/// @brief Operating cost C_op(a) = Σ alpha + beta a + gamma a², $/h.
inline double operating_cost_per_h(const RewardModel& m,
                                   const Eigen::Ref<const VecX>& a_mw) noexcept {
  double c = 0;
  for (Index i = 0; i < m.n_unit; ++i)
    c += m.cost_alpha[i] + a_mw[i] * (m.cost_beta[i] + m.cost_gamma[i] * a_mw[i]);
  return c;
}

/// @brief Reward model for an observation laid out as in docs/observation.md#layout (n_bus V,
///        n_bus theta, f, n_branch flows, n_unit P_gen, n_bus loads, n_area ACE).
/// @param base_dispatch_mw the dispatch the cost is normalised by (n_unit), MW.
/// @throws ConfigError on sizes, a non-positive base cost or non-finite constants.
inline RewardModel make_reward_model(const power::Network& net, const VecX& base_dispatch_mw,
                                     const RewardWeights& w = {}) {
  RewardModel m;
  m.w = w;
  m.f_nom_hz = net.base_freq_hz;
  m.n_bus = net.n_bus();
  m.n_branch = net.n_branch();
  m.n_unit = net.n_gen();
  m.n_area = static_cast<Index>(net.areas.size());
  m.v_offset = 0;
  m.f_offset = 2 * m.n_bus;
  m.branch_offset = m.f_offset + 1;
  m.ace_offset = m.branch_offset + m.n_branch + m.n_unit + m.n_bus;
  if (base_dispatch_mw.size() != m.n_unit || !base_dispatch_mw.allFinite())
    throw ConfigError("data::make_reward_model: base_dispatch_mw must have " +
                      std::to_string(m.n_unit) + " finite entries");
  if (!(w.f_unit_hz > 0 && w.ace_unit_mw > 0 && w.overload_unit_mw > 0 && w.v_unit_pu > 0 &&
        w.delta_v_pu >= 0))
    throw ConfigError("data::RewardWeights: normalisers must be positive");
  m.rating_mw.resize(m.n_branch);
  for (Index l = 0; l < m.n_branch; ++l)
    m.rating_mw[l] = net.branches[static_cast<std::size_t>(l)].rating_mw;
  m.line_limit_mw = m.rating_mw;
  m.v_band_pu = VecX::Constant(m.n_bus, w.delta_v_pu);
  m.cost_alpha.resize(m.n_unit);
  m.cost_beta.resize(m.n_unit);
  m.cost_gamma.resize(m.n_unit);
  for (Index i = 0; i < m.n_unit; ++i) {
    const auto& g = net.generators[static_cast<std::size_t>(i)];
    m.cost_alpha[i] = g.cost_alpha;
    m.cost_beta[i] = g.cost_beta;
    m.cost_gamma[i] = g.cost_gamma;
  }
  m.base_cost_per_h = 1.0;
  const double c0 = operating_cost_per_h(m, base_dispatch_mw);
  if (!(c0 > 0 && std::isfinite(c0)))
    throw ConfigError("data::make_reward_model: the base-case cost C_op(a_base) = " +
                      std::to_string(c0) + " $/h must be positive (network '" + net.source + "')");
  m.base_cost_per_h = c0;
  return m;
}

/// @brief Raises the Psi hinges to the violations already present in `base_obs` (an observation
///        of the uncontrolled base case, order of docs/observation.md#layout): per bus max(delta_v,
///        |V - 1|), per rated line max(R, |P|). Returns the number of buses and lines whose hinge
///        was raised.
/// @throws ConfigError if base_obs is too short or not finite.
inline Index tolerate_base_case(RewardModel& m, const Eigen::Ref<const VecX>& base_obs) {
  if (base_obs.size() < m.ace_offset + m.n_area || !base_obs.allFinite())
    throw ConfigError("data::tolerate_base_case: base observation must have " +
                      std::to_string(m.ace_offset + m.n_area) + " finite entries, got " +
                      std::to_string(base_obs.size()));
  Index raised = 0;
  for (Index b = 0; b < m.n_bus; ++b) {
    const double dev = std::abs(base_obs[m.v_offset + b] - 1.0);
    if (dev > m.v_band_pu[b]) {
      m.v_band_pu[b] = dev;
      ++raised;
    }
  }
  for (Index l = 0; l < m.n_branch; ++l) {
    const double p = std::abs(base_obs[m.branch_offset + l]);
    if (m.line_limit_mw[l] > 0 && p > m.line_limit_mw[l]) {
      m.line_limit_mw[l] = p;
      ++raised;
    }
  }
  return raised;
}

/// @brief All terms of r(s, a). `obs` in the order of docs/observation.md#layout (size ≥
/// ace_offset + n_area), `a_mw` the applied setpoints (n_unit). noexcept, allocation-free; the
/// caller checks sizes (a short vector gives NaN, not a read out of range).
inline RewardTerms reward_terms(const RewardModel& m, const Eigen::Ref<const VecX>& obs,
                                const Eigen::Ref<const VecX>& a_mw) noexcept {
  RewardTerms t;
  if (obs.size() < m.ace_offset + m.n_area || a_mw.size() != m.n_unit) {
    t.reward = std::numeric_limits<double>::quiet_NaN();
    return t;
  }
  const RewardWeights& w = m.w;
  t.freq = std::abs(obs[m.f_offset] - m.f_nom_hz) / w.f_unit_hz;
  double ace = 0;
  for (Index a = 0; a < m.n_area; ++a) ace += std::abs(obs[m.ace_offset + a]);
  t.ace = ace / w.ace_unit_mw;
  t.cost = operating_cost_per_h(m, a_mw) / m.base_cost_per_h;
  double line = 0;
  for (Index l = 0; l < m.n_branch; ++l)
    if (m.line_limit_mw[l] > 0)
      line += std::max(0.0, std::abs(obs[m.branch_offset + l]) - m.line_limit_mw[l]);
  double volt = 0;
  for (Index b = 0; b < m.n_bus; ++b)
    volt += std::max(0.0, std::abs(obs[m.v_offset + b] - 1.0) - m.v_band_pu[b]);
  t.psi_line = line / w.overload_unit_mw;
  t.psi_volt = volt / w.v_unit_pu;
  t.psi = t.psi_line + t.psi_volt;
  t.reward =
      -(w.lambda_f * t.freq + w.lambda_ace * t.ace + w.lambda_c * t.cost + w.lambda_v * t.psi);
  return t;
}

/// @brief r(s, a) (reward units). noexcept, allocation-free.
inline double reward(const RewardModel& m, const Eigen::Ref<const VecX>& obs,
                     const Eigen::Ref<const VecX>& a_mw) noexcept {
  return reward_terms(m, obs, a_mw).reward;
}

/// @brief dt::RewardFn adapter: pass `&model` as DtPolicy::Options::reward_user.
inline double reward_fn(const VecX& obs, const VecX& applied, void* user) noexcept {
  return reward(*static_cast<const RewardModel*>(user), obs, applied);
}

}  // namespace gridshield::data
