// SPDX-License-Identifier: MIT
// The frequency response characteristic of each NPCC area (docs/controllers.md#frequency-bias):
// the MW an area's units give back, in steady state, per Hz of frequency drop, from the dynamic
// data the plant simulates. It is what NERC BAL-003 asks an area's frequency bias to
// approximate, so that an area's ACE reads (close to) zero while its units only give primary
// response to another area's load step, and the AGC of the area where the load changed is the
// one that moves.
//
//   beta_a = sum over area a's in-service units of MBASE (1/R + D + Dt) / f0      (MW/Hz)
// with R the TGOV1 droop, Dt its turbine damping (0 for an ungoverned unit, whose mechanical
// power follows its setpoint through a lag and has no droop) and D the machine's damping
// (p.u. power per p.u. speed on MBASE). The loads are constant admittances in this plant
// (docs/plant.md#network-and-loads): they carry no frequency dependence, so they add nothing.
// Valve limits are not taken into account: a unit at its valve limit responds less than beta
// says.
#pragma once

#include "gridshield/core/types.hpp"
#include "gridshield/npcc/plant.hpp"

namespace gridshield::npcc {

/// @brief beta_a of each area (6), MW/Hz, positive (see the file comment).
inline VecX area_frequency_response_mw_per_hz(const power::Npcc140Plant& plant) {
  const auto& sys = plant.dae();
  const Index na = power::Npcc140Plant::kAreas;
  const double f0 = plant.network().base_freq_hz;
  VecX beta = VecX::Zero(na);
  for (Index u = 0; u < sys.n_units(); ++u) {
    const auto& un = sys.units()[static_cast<std::size_t>(u)];
    if (!un.in_service) continue;
    double k = un.d_pu;
    if (un.governor >= 0) {
      const auto& g = sys.tgov1()[static_cast<std::size_t>(un.governor)];
      k += (g.r_pu > 0 ? 1.0 / g.r_pu : 0.0) + g.dt_pu;
    }
    beta[plant.unit_area()[static_cast<std::size_t>(u)]] += un.mbase_mva * k / f0;
  }
  return beta;
}

/// @brief The frequency bias B_a = -beta_a / 10 of each area, MW/0.1 Hz (NERC sign: negative).
inline VecX frequency_response_bias_mw_per_0p1hz(const power::Npcc140Plant& plant) {
  return -0.1 * area_frequency_response_mw_per_hz(plant);
}

}  // namespace gridshield::npcc
