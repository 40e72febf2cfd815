// SPDX-License-Identifier: MIT
// The counterfactual twin (verify/counterfactual_twin.hpp, docs/verifiers.md#twin-v2) of the live
// NPCC plant: step responses of the linearised DAE (npcc::linearise_plant, governors, exciters
// and the network included), sampled with a zero-order hold at the control period.
//
//   auto twin = npcc::make_counterfactual_twin(plant);        // 20 s horizon
//   npcc::refresh_twin(shield, plant);                         // after a topology event
#pragma once

#include <cmath>
#include <cstddef>
#include <iterator>
#include <limits>
#include <optional>
#include <string>
#include <utility>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/small_signal_loop.hpp"
#include "gridshield/verify/counterfactual_twin.hpp"

namespace gridshield::npcc {

/// One row of the twin's certified error on the NPCC plant: for the equivalents variant and
/// plants with load_scale <= load_scale_max.
struct TwinErrorRow {
  bool physical_equivalents = false;
  double load_scale_max = 0.0;
  verify::TwinErrorModel error{};
};

/// @brief The certified error of the twin's predicted difference on the NPCC plant, measured
/// against the DAE by `test_unit_npcc_loop -tc='twin error fit*' --no-skip`
/// (docs/verifiers.md#twin-v2): sup_k |Δf_pred - Δf_DAE| <= c0 + c1 x + c2 x², x = ||Δ||_1 MW.
inline constexpr TwinErrorRow kTwinErrorModels[] = {
    {false, 1.1, {2.0e-3, 1.1e-5, 0.0}},    // fit on 118 samples, 0 of 58 held out above
    {false, 1e9, {2.1e-4, 1.7e-4, 0.0}},    // load 1.2: 29 samples, 0 of 15
    {true, 1.1, {2.3e-3, 2.0e-5, 6.4e-8}},  // physical equivalents: 29 samples, 0 of 15
    {true, 1e9, {3.2e-1, 3.2e-4, 0.0}},     // physical, load 1.2: 30 samples, 0 of 14
};

/// @brief The row of kTwinErrorModels for a plant configuration.
inline std::size_t twin_error_row(const power::Npcc140PlantConfig& c) noexcept {
  std::size_t best = 0;
  bool found = false;
  for (std::size_t r = 0; r < std::size(kTwinErrorModels); ++r) {
    const auto& row = kTwinErrorModels[r];
    if (row.physical_equivalents != c.physical_equivalents) continue;
    if (!found || c.load_scale <= row.load_scale_max) best = r;
    if (c.load_scale <= row.load_scale_max) return r;
    found = true;
  }
  return best;
}

/// Settings of the NPCC counterfactual twin.
struct TwinSettings {
  double horizon_s = 20.0;        ///< look-ahead, s (10-30 s in the issue)
  double fit_window_s = 10.0;     ///< oldest disturbance age the fit considers, s
  double band_hz = 0.054;         ///< materiality band 60 ± band (NERC BAL-001 trigger band)
  double nadir_min_hz = 59.5;     ///< largest-unit trip: the nadir must stay >= this + margin
  double nadir_margin_hz = 0.05;  ///< margin over nadir_min_hz
  bool headroom = true;           ///< run the largest-unit-trip check
  /// Certified error; empty: the kTwinErrorModels row of the plant's configuration.
  std::optional<verify::TwinErrorModel> error;
};

/// @brief The twin's model at the live plant: one linearisation (npcc::linearise_plant), one
/// ZOH discretisation at the control period of [B, E] (E: a 1 MW load step seen by the machines'
/// swing equations in proportion to their inertia H_i MBASE_i, i.e. -1/(2 Σ H MBASE) on every
/// in-service speed state), then K + M output recursions (f_coi and ACE rows of C times Φ^j Γ).
/// Allocates (~0.3 s on the NPCC case): not for the hot path.
/// @throws ConfigError naming the field (horizon_s, fit_window_s, ...) or as linearise_plant.
inline verify::CounterfactualTwinModel counterfactual_twin_model(const power::Npcc140Plant& plant,
                                                                 const TwinSettings& s = {}) {
  const double dt = plant.config().control_period_s;
  if (!(s.horizon_s >= dt) || !(s.horizon_s <= 600.0))
    throw ConfigError("TwinSettings.horizon_s must lie in [control period, 600] s");
  if (!(s.fit_window_s >= dt) || !(s.fit_window_s <= 600.0))
    throw ConfigError("TwinSettings.fit_window_s must lie in [control period, 600] s");
  const Index nu = power::Npcc140Plant::kUnits, na = power::Npcc140Plant::kAreas;
  verify::CounterfactualTwinModel m;
  m.n_units = nu;
  m.n_areas = na;
  m.n_steps = static_cast<Index>(std::lround(s.horizon_s / dt));
  m.n_fit = static_cast<Index>(std::lround(s.fit_window_s / dt));
  m.dt_s = dt;
  m.f0_hz = plant.dae().grid().f_hz;
  m.band_hz = s.band_hz;
  m.nadir_min_hz = s.nadir_min_hz;
  m.nadir_margin_hz = s.nadir_margin_hz;
  m.headroom = s.headroom;
  m.error = s.error ? *s.error : kTwinErrorModels[twin_error_row(plant.config())].error;
  constexpr auto L = power::Npcc140Plant::kLayout;
  m.f_offset = L.f_coi;
  m.p_gen_offset = L.p_gen;
  m.ace_offset = L.ace;

  LinearPlant lp = linearise_plant(plant);
  const Index nx = lp.a.rows();
  double hm = 0.0;
  for (const auto& un : plant.dae().units())
    if (un.in_service) hm += un.h_s * un.mbase_mva;
  if (!(hm > 0)) throw ConfigError("npcc::counterfactual_twin_model: no inertia in service");
  VecX e = VecX::Zero(nx);
  for (const auto& un : plant.dae().units())
    if (un.in_service) e[un.off + 1] = -1.0 / (2.0 * hm);
  verify::twin_step_responses(m, lp.a, lp.b, e, lp.c_f, lp.c_ace);
  // valve limits: a TGOV1 valve at nominal frequency sits at p_ref; setpoint a_k moves p_ref by
  // (a_k - sp_k) / MBASE, so it follows a_k over [VMIN, VMAX] MBASE + (sp_k - p_ref_k MBASE)
  const auto& sys = plant.dae();
  m.u_lo_mw = VecX::Constant(nu, -std::numeric_limits<double>::infinity());
  m.u_hi_mw = VecX::Constant(nu, std::numeric_limits<double>::infinity());
  for (Index k = 0; k < nu; ++k) {
    const auto& un = sys.units()[static_cast<std::size_t>(k)];
    if (!un.in_service || un.governor < 0) continue;
    const auto& gc = sys.tgov1_const()[static_cast<std::size_t>(un.governor)];
    const double off = plant.setpoints()[k] - un.p_ref * un.mbase_mva;
    m.u_lo_mw[k] = std::min(gc.vmin * un.mbase_mva + off, plant.setpoints()[k]);
    m.u_hi_mw[k] = std::max(gc.vmax * un.mbase_mva + off, plant.setpoints()[k]);
  }
  verify::validate(m);
  return m;
}

/// @brief The counterfactual twin of the live plant. @throws as counterfactual_twin_model.
inline verify::CounterfactualTwin make_counterfactual_twin(const power::Npcc140Plant& plant,
                                                           const TwinSettings& s = {}) {
  return verify::CounterfactualTwin(counterfactual_twin_model(plant, s));
}

/// @brief Re-linearise a counterfactual twin at the live plant (after a trip or a load step).
/// Allocates; not for the hot path. @throws as counterfactual_twin_model (the twin is unchanged).
inline void refresh_twin(verify::CounterfactualTwin& twin, const power::Npcc140Plant& plant,
                         const TwinSettings& s = {}) {
  twin.refresh(counterfactual_twin_model(plant, s));
}

}  // namespace gridshield::npcc
