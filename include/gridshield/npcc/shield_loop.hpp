// SPDX-License-Identifier: MIT
// The default instantiation: any policy on Npcc140Plant, screened by the CVU and the swing
// twin, with the PID/AGC fallback (docs/controllers.md#npcc-shield).
//
//   auto shield = npcc::make_shield(plant, my_policy);   // ShieldedController<Npcc140Plant,
//                                                        //   Policy, PidAgc, Cvu, SwingTwin>
// The CVU's sensitivities (AC PTDF H·A and dV/dP) are computed at the plant's initial
// operating point; after a topology change call `refresh_cvu(shield, plant)`.
#pragma once

#include <utility>

#include "gridshield/control/pid_agc.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/power/npcc140_plant.hpp"
#include "gridshield/power/ptdf.hpp"
#include "gridshield/shield/shielded_controller.hpp"
#include "gridshield/verify/cvu.hpp"
#include "gridshield/verify/swing_twin.hpp"

namespace gridshield::npcc {

/// Settings of the default shield.
struct ShieldSettings {
  /// Certified PTDF error margin, MW, subtracted from every rating. The default is what
  /// `paper/ptdf_error` recommends for the AC PTDF at the 300 MW ramp budget on the base case
  /// (max(1.5 p95, observed max) = 0.90 MW); rerun it after changing the case.
  double cvu_margin_mw = 0.90;
  /// PID/AGC gains of the fallback (docs/controllers.md#pid-fallback).
  double kp = 0.5, ki = 0.1, kd = 0.05;
};

/// @brief AC PTDF sensitivities at the plant's current power-flow solution.
/// @throws ConvergenceError if the sensitivities cannot be formed (singular Jacobian).
inline power::PtdfData ptdf_at_operating_point(const power::Npcc140Plant& plant) {
  power::PowerFlowData pf = plant.power_flow();
  power::PtdfData ptdf(plant.network());
  if (!power::compute_ptdf(plant.network(), pf, ptdf))
    throw ConvergenceError("npcc::ptdf_at_operating_point: PTDF could not be formed");
  return ptdf;
}

/// @brief Stage 1 of the default shield: ramp/capacity repair, line and voltage screening.
inline verify::Cvu make_cvu(const power::Npcc140Plant& plant, double margin_mw) {
  return verify::Cvu(
      verify::cvu_model_from_plant(plant, ptdf_at_operating_point(plant), margin_mw));
}

/// @brief Stage 2: the aggregate swing twin with parameters of the live plant.
inline verify::SwingTwin make_twin(const power::Npcc140Plant& plant) {
  return verify::SwingTwin(verify::swing_model_from_plant(plant));
}

/// @brief The PID/AGC fallback with the plant's areas, ratings and limits.
inline control::PidAgc make_fallback(const power::Npcc140Plant& plant,
                                     const ShieldSettings& s = {}) {
  return control::PidAgc(control::pid_agc_model_from_plant(plant, s.kp, s.ki, s.kd));
}

/// @brief ShieldedController<Npcc140Plant, Policy, PidAgc, Cvu, SwingTwin> for `policy`.
template <PolicyFor<power::Npcc140Plant> Policy>
auto make_shield(const power::Npcc140Plant& plant, Policy policy, const ShieldSettings& s = {}) {
  return ShieldedController<power::Npcc140Plant, Policy, control::PidAgc, verify::Cvu,
                            verify::SwingTwin>(plant, std::move(policy), make_fallback(plant, s),
                                               make_cvu(plant, s.cvu_margin_mw), make_twin(plant));
}

/// @brief After a topology change (a trip): recompute the CVU's H·A and dV/dP at the plant's
/// current power-flow solution. Allocates; not for the hot path.
template <class Shield>
void refresh_cvu(Shield& shield, const power::Npcc140Plant& plant) {
  const power::PtdfData p = ptdf_at_operating_point(plant);
  shield.template verifier<0>().refresh_sensitivities(
      p.ha_ac, p.dv_dp_gen, verify::screening_ratings_mw(plant.network()));
}

}  // namespace gridshield::npcc
