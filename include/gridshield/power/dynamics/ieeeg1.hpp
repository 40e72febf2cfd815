// SPDX-License-Identifier: MIT
// IEEEG1 IEEE type 1 steam turbine-governor (PSS/E Model Library), derivatives and init.
//
// Block diagram followed: PSS/E Model Library, "IEEEG1: IEEE type 1 speed-governing model"
// (IEEE Committee Report, "Dynamic Models for Steam and Hydro Turbines in Power System
// Studies", IEEE Trans. PAS-92, 1973): the speed deviation through K (1 + sT2)/(1 + sT1) is
// subtracted from the reference Po and the valve position GV; the difference over T3 is the
// valve speed, limited to UC..UO (UC < 0), and integrates into GV with non-windup position
// limits PMIN..PMAX. GV feeds four steam lags 1/(1+sT4) (chest), 1/(1+sT5) (reheat),
// 1/(1+sT6) (crossover), 1/(1+sT7) (second reheat); the high- and low-pressure mechanical
// powers are K1 x4 + K3 x5 + K5 x6 + K7 x7 and K2 x4 + K4 x5 + K6 x6 + K8 x7. Only the single
// shaft (JBUS = 0) is simulated, so Pm = HP + LP drives the one machine. Per unit on MBASE.
//   y  = (T2/T1) K dw + (1 - T2/T1) x_ll,   T1 dx_ll/dt = K dw - x_ll     (T1 = 0: y = K dw)
//   dGV/dt = clamp((Po - y - GV)/T3, UC, UO)  (held at PMIN/PMAX while driven outward)
//   T4 dx4/dt = GV - x4,  T5 dx5/dt = x4 - x5,  T6 dx6/dt = x5 - x6,  T7 dx7/dt = x6 - x7
// A zero T4..T7 bypasses its lag (output = input, no state). As for TGOV1 (tgov1.hpp) the
// reference is kept in power units, P_ref = Po (K1 + ... + K8), so that at rest P_ref equals
// the dispatched Pm (the same dynamics as PSS/E's valve-unit Po; identical when the K sum to 1).
// States (present ones only, in this order): [x_ll if T1>0, GV, x4 if T4>0, x5 if T5>0,
// x6 if T6>0, x7 if T7>0].
#pragma once

#include <algorithm>

#include "gridshield/power/io/psse_dyr.hpp"

namespace gridshield::power::dynamics {

/// Derived layout and limits of one IEEEG1.
struct Ieeeg1Const {
  bool has_t1 = false;
  bool has_lag[4] = {false, false, false, false};  ///< T4, T5, T6, T7 > 0
  int n_states = 1;
  int i_ll = -1, i_gv = 0;
  int i_lag[4] = {-1, -1, -1, -1};  ///< states of the four steam lags (-1: bypassed)
  double t_lag[4] = {0, 0, 0, 0};
  double k_stage[4] = {0, 0, 0, 0};  ///< HP + LP fraction of each stage output
  double ksum = 1.0;                 ///< K1 + ... + K8
  double pmax = 0, pmin = 0;         ///< effective valve limits (widened at init if violated)
  explicit Ieeeg1Const(const Ieeeg1Params& p = {}) noexcept : pmax(p.pmax), pmin(p.pmin) {
    has_t1 = p.t1_s > 0;
    t_lag[0] = p.t4_s;
    t_lag[1] = p.t5_s;
    t_lag[2] = p.t6_s;
    t_lag[3] = p.t7_s;
    k_stage[0] = p.k1 + p.k2;
    k_stage[1] = p.k3 + p.k4;
    k_stage[2] = p.k5 + p.k6;
    k_stage[3] = p.k7 + p.k8;
    ksum = k_stage[0] + k_stage[1] + k_stage[2] + k_stage[3];
    int k = 0;
    if (has_t1) i_ll = k++;
    i_gv = k++;
    for (int s = 0; s < 4; ++s) {
      has_lag[s] = t_lag[s] > 0;
      if (has_lag[s]) i_lag[s] = k++;
    }
    n_states = k;
  }
};

/// @brief Mechanical power Pm (p.u. MBASE) from the states.
inline double ieeeg1_pm(const Ieeeg1Const& c, const double* x) noexcept {
  double in = x[c.i_gv], pm = 0.0;
  for (int s = 0; s < 4; ++s) {
    const double out = c.has_lag[s] ? x[c.i_lag[s]] : in;
    pm += c.k_stage[s] * out;
    in = out;
  }
  return pm;
}

/// @brief IEEEG1 derivatives. @param p_ref reference in power units (p.u. MBASE);
/// @param dw speed deviation (p.u.); @param hold_gv the non-windup position limiter holds GV this
/// step (decided by the solver at the step start with limiter_holds(), see ieeex1_f).
inline void ieeeg1_f(const Ieeeg1Params& p, const Ieeeg1Const& c, const double* x, double p_ref,
                     double dw, double* f, bool hold_gv = false) noexcept {
  const double u = p.k * dw;
  double y = u;
  if (c.has_t1) {
    y = p.t2_s / p.t1_s * u + (1.0 - p.t2_s / p.t1_s) * x[c.i_ll];
    f[c.i_ll] = (u - x[c.i_ll]) / p.t1_s;
  }
  const double po = p_ref / c.ksum;
  const double rate = std::clamp((po - y - x[c.i_gv]) / p.t3_s, p.uc, p.uo);
  f[c.i_gv] = hold_gv ? 0.0 : rate;
  double in = x[c.i_gv];
  for (int s = 0; s < 4; ++s) {
    if (!c.has_lag[s]) continue;
    const int k = c.i_lag[s];
    f[k] = (in - x[k]) / c.t_lag[s];
    in = x[k];
  }
}

/// @brief Initialise for mechanical power pm0 at rated speed: GV = x4..x7 = pm0 / (K1+...+K8),
/// x_ll = 0, P_ref = pm0. Widens the valve limits if GV lies outside them (returns false then).
inline bool ieeeg1_init(const Ieeeg1Params& p, Ieeeg1Const& c, double pm0, double* x,
                        double& p_ref) noexcept {
  (void)p;
  const double gv0 = pm0 / c.ksum;
  bool within = true;
  if (gv0 > c.pmax) {
    c.pmax = gv0;
    within = false;
  }
  if (gv0 < c.pmin) {
    c.pmin = gv0;
    within = false;
  }
  if (c.has_t1) x[c.i_ll] = 0.0;
  x[c.i_gv] = gv0;
  for (int s = 0; s < 4; ++s)
    if (c.has_lag[s]) x[c.i_lag[s]] = gv0;
  p_ref = pm0;
  return within;
}

/// @brief Clamp the valve position after an accepted step (non-windup limiter).
inline void ieeeg1_clamp(const Ieeeg1Const& c, double* x) noexcept {
  x[c.i_gv] = std::clamp(x[c.i_gv], c.pmin, c.pmax);
}

}  // namespace gridshield::power::dynamics
