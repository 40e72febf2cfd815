// SPDX-License-Identifier: MIT
// IEEEX1 excitation system (PSS/E Model Library; IEEE Std 421.5 type DC1A), derivatives and init.
//
// Block diagram followed: PSS/E Model Library, "IEEEX1: 1979 IEEE type 1 excitation system
// model" (IEEE Committee Report 1981 / IEEE Std 421.5 DC1A): transducer 1/(1+sTR), summing
// junction Vref - Vm - Vf, lead-lag (1+sTC)/(1+sTB), regulator KA/(1+sTA) with non-windup
// limits VRMIN..VRMAX, exciter 1/(KE + sTE) with saturation VX = Efd SE(Efd), rate feedback
// sKF/(1+sTF1) on Efd. As PSS/E does, a zero TR or TB bypasses its block (no division by a zero
// time constant); negative KE is allowed (self-excited shunt field). SE is PSS/E's quadratic
// SE(x) = B (x-A)^2 / x through (E1, SE(E1)) and (E2, SE(E2)).
// States (present ones only, in this order): [Vm if TR>0, x_ll if TB>0, VR, Efd, x_f].
#pragma once

#include <algorithm>

#include "gridshield/power/dynamics/genrou.hpp"
#include "gridshield/power/io/psse_dyr.hpp"

namespace gridshield::power::dynamics {

/// Derived layout and constants of one IEEEX1.
struct Ieeex1Const {
  bool has_tr = false, has_tb = false;
  int n_states = 3;
  int i_vm = -1, i_ll = -1, i_vr = 0, i_efd = 1, i_xf = 2;
  QuadSat se;
  double vrmax = 0, vrmin = 0;  ///< effective limits (widened at init if the data violate them)
  explicit Ieeex1Const(const Ieeex1Params& p = {}) noexcept {
    has_tr = p.tr_s > 0;
    has_tb = p.tb_s > 0;
    int k = 0;
    if (has_tr) i_vm = k++;
    if (has_tb) i_ll = k++;
    i_vr = k++;
    i_efd = k++;
    i_xf = k++;
    n_states = k;
    se = QuadSat::fit(p.e1, p.se1, p.e2, p.se2);
    vrmax = p.vrmax;
    vrmin = p.vrmin;
  }
};

/// @brief True when a non-windup limited state sits at a limit and is driven outward: it is
/// then held (derivative 0). @param d the unlimited derivative.
inline bool limiter_holds(double x, double d, double lo, double hi) noexcept {
  return (x >= hi && d > 0.0) || (x <= lo && d < 0.0);
}

/// @brief IEEEX1 derivatives. @param vt terminal voltage magnitude (p.u.); @param vref reference;
/// @param hold_vr the non-windup limiter holds VR this step (decided by the solver at the step
/// start with limiter_holds(), so the Newton residual stays smooth within a step).
inline void ieeex1_f(const Ieeex1Params& p, const Ieeex1Const& c, const double* x, double vt,
                     double vref, double* f, bool hold_vr = false) noexcept {
  const double vm = c.has_tr ? x[c.i_vm] : vt;
  const double efd = x[c.i_efd];
  const double vf = p.kf / p.tf_s * (efd - x[c.i_xf]);
  const double u = vref - vm - vf;
  double y = u;
  if (c.has_tb) {
    y = p.tc_s / p.tb_s * u + (1.0 - p.tc_s / p.tb_s) * x[c.i_ll];
    f[c.i_ll] = (u - x[c.i_ll]) / p.tb_s;
  }
  if (c.has_tr) f[c.i_vm] = (vt - x[c.i_vm]) / p.tr_s;
  const double vr = x[c.i_vr];
  // Non-windup limiter: the state stops at its limit while driven outward.
  f[c.i_vr] = hold_vr ? 0.0 : (p.ka * y - vr) / p.ta_s;
  f[c.i_efd] = (vr - (p.ke + c.se(efd)) * efd) / p.te_s;
  f[c.i_xf] = (efd - x[c.i_xf]) / p.tf_s;
}

/// @brief Initialise for field voltage efd0 and terminal voltage vt0 with every derivative zero.
/// Widens VRMIN/VRMAX in `c` if the initial VR lies outside them (returns false then).
inline bool ieeex1_init(const Ieeex1Params& p, Ieeex1Const& c, double efd0, double vt0, double* x,
                        double& vref) noexcept {
  const double vr0 = (p.ke + c.se(efd0)) * efd0;
  bool within = true;
  if (vr0 > c.vrmax) {
    c.vrmax = vr0;
    within = false;
  }
  if (vr0 < c.vrmin) {
    c.vrmin = vr0;
    within = false;
  }
  const double y0 = vr0 / p.ka;
  if (c.has_tr) x[c.i_vm] = vt0;
  if (c.has_tb) x[c.i_ll] = y0;  // lead-lag at rest: output = input = y0
  x[c.i_vr] = vr0;
  x[c.i_efd] = efd0;
  x[c.i_xf] = efd0;
  vref = vt0 + y0;
  return within;
}

/// @brief Clamp the limited state after an accepted step (non-windup limiter).
inline void ieeex1_clamp(const Ieeex1Const& c, double* x) noexcept {
  x[c.i_vr] = std::clamp(x[c.i_vr], c.vrmin, c.vrmax);
}

}  // namespace gridshield::power::dynamics
