// SPDX-License-Identifier: MIT
// The two-area swing plant the AGC and LQR-for-ACE tests of tests/unit/control run against.
#pragma once

#include <Eigen/Core>

#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"

namespace control_test {

using gridshield::Index;
using gridshield::VecX;

/// Two areas, two units each, linear swing model in MW and Hz:
///   M_a dΔf_a/dt = ΔPm_a − ΔPL_a − ΔPtie_a − D_a Δf_a,   M_a = 2 H S_a / f0 (MW·s/Hz)
///   dΔPtie_12/dt = T (Δf_1 − Δf_2)   (T in MW/(Hz·s): 2π × synchronising coefficient)
///   T_g dPm_i/dt = (P_set,i − R_i⁻¹ Δf_a(i)) − Pm_i              (droop R_i, MW/Hz)
/// Observation: [f_coi, ACE_1, ACE_2, P_gen_1..4]; ACE_a = ΔPtie_a − 10 B Δf_a, B = −10.
struct TwoAreaPlant {
  using Observation = VecX;
  using Action = VecX;
  static constexpr double f0 = 60.0, h = 5.0, d_mw_per_hz = 50.0, t_sync = 400.0, t_gov = 0.5,
                          droop_mw_per_hz = 300.0;  // per area, shared equally by its units
  static constexpr double s_unit[4] = {450.0, 450.0, 500.0, 500.0};  ///< machine bases, MVA
  double s_area[2] = {900.0, 1000.0};
  double df[2] = {0, 0}, ptie = 0, load[2] = {0, 0};
  double pm[4] = {400, 200, 300, 300}, pset[4] = {400, 200, 300, 300};
  static constexpr int area_of[4] = {0, 0, 1, 1};
  void observe(Observation& o) const noexcept {
    o.resize(7);
    const double m0 = s_area[0], m1 = s_area[1];
    o[0] = f0 + (m0 * df[0] + m1 * df[1]) / (m0 + m1);
    o[1] = ptie + 100.0 * df[0];
    o[2] = -ptie + 100.0 * df[1];
    for (int i = 0; i < 4; ++i) o[3 + i] = pm[i];
  }
  gridshield::StepStatus step(const Action& a) noexcept {
    for (int i = 0; i < 4; ++i) pset[i] = a[i];
    const double dt = 0.001;
    for (int k = 0; k < 100; ++k) {
      double dpm[2] = {0, 0};
      for (int i = 0; i < 4; ++i) {
        const double target = pset[i] - droop_mw_per_hz / 2 * df[area_of[i]];
        pm[i] += dt * (target - pm[i]) / t_gov;
      }
      dpm[0] = pm[0] + pm[1] - 600.0;
      dpm[1] = pm[2] + pm[3] - 600.0;
      const double tie_dot = t_sync * (df[0] - df[1]);
      for (int ar = 0; ar < 2; ++ar) {
        const double m = 2.0 * h * s_area[ar] / f0;
        const double acc = dpm[ar] - load[ar] - (ar == 0 ? ptie : -ptie) - d_mw_per_hz * df[ar];
        df[ar] += dt * acc / m;
      }
      ptie += dt * tie_dot;
    }
    return gridshield::StepStatus::ok;
  }
  Index action_dim() const noexcept { return 4; }
  Index observation_dim() const noexcept { return 7; }
  void clamp_action(Action&) const noexcept {}
};

}  // namespace control_test
