// SPDX-License-Identifier: MIT
// TGOV1 steam turbine-governor (PSS/E Model Library), derivatives and init.
//
// Block diagram followed: PSS/E Model Library, "TGOV1: steam turbine-governor model": speed
// error over droop R into the valve lag 1/(1+sT1) with non-windup limits VMIN..VMAX, then the
// reheater lead-lag (1+sT2)/(1+sT3), minus the turbine damping Dt dw. Per unit on MBASE.
// PSS/E writes the input as (Pref - dw)/R with Pref in speed units; this library keeps the
// reference in power units, P_ref = Pref/R, so the valve input is P_ref - dw/R (identical
// dynamics; P_ref equals the dispatched Pm at rest). T3 = 0 bypasses the lead-lag.
// States: [x_valve, x_ll if T3 > 0].
#pragma once

#include <algorithm>

#include "gridshield/power/io/psse_dyr.hpp"

namespace gridshield::power::dynamics {

/// Derived layout of one TGOV1.
struct Tgov1Const {
  bool has_t3 = false;
  int n_states = 1;
  double vmax = 0, vmin = 0;  ///< effective valve limits (widened at init if violated)
  explicit Tgov1Const(const Tgov1Params& p = {}) noexcept
      : has_t3(p.t3_s > 0), n_states(p.t3_s > 0 ? 2 : 1), vmax(p.vmax_pu), vmin(p.vmin_pu) {}
};

/// @brief Mechanical power output Pm (p.u. MBASE) from the states and speed deviation.
inline double tgov1_pm(const Tgov1Params& p, const Tgov1Const& c, const double* x,
                       double dw) noexcept {
  const double out = c.has_t3 ? (p.t2_s / p.t3_s) * x[0] + (1.0 - p.t2_s / p.t3_s) * x[1] : x[0];
  return out - p.dt_pu * dw;
}

/// @brief TGOV1 derivatives. @param p_ref reference (p.u. MBASE); @param dw speed deviation.
/// @param hold_valve the non-windup valve limiter holds the valve this step (see ieeex1_f).
inline void tgov1_f(const Tgov1Params& p, const Tgov1Const& c, const double* x, double p_ref,
                    double dw, double* f, bool hold_valve = false) noexcept {
  f[0] = hold_valve ? 0.0 : (p_ref - dw / p.r_pu - x[0]) / p.t1_s;
  if (c.has_t3) f[1] = (x[0] - x[1]) / p.t3_s;
}

/// @brief Initialise for mechanical power pm0 at rated speed; widens the valve limits if pm0
/// lies outside them (returns false then).
inline bool tgov1_init(const Tgov1Params& p, Tgov1Const& c, double pm0, double* x,
                       double& p_ref) noexcept {
  (void)p;
  bool within = true;
  if (pm0 > c.vmax) {
    c.vmax = pm0;
    within = false;
  }
  if (pm0 < c.vmin) {
    c.vmin = pm0;
    within = false;
  }
  x[0] = pm0;
  if (c.has_t3) x[1] = pm0;
  p_ref = pm0;
  return within;
}

/// @brief Clamp the valve after an accepted step (non-windup limiter).
inline void tgov1_clamp(const Tgov1Const& c, double* x) noexcept {
  x[0] = std::clamp(x[0], c.vmin, c.vmax);
}

}  // namespace gridshield::power::dynamics
