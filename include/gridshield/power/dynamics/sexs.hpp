// SPDX-License-Identifier: MIT
// SEXS simplified excitation system (PSS/E Model Library), derivatives and init.
//
// Block diagram followed: PSS/E Model Library, "SEXS: simplified excitation system" (PowerWorld's
// "Transient Stability Block Diagrams" documents the same): the error Vref - Vt passes a
// lead-lag (1 + sTA)/(1 + sTB) with TA = (TA/TB) TB, then the exciter K/(1 + sTE) whose output
// Efd has non-windup limits EMIN..EMAX. A zero TB bypasses the lead-lag (gain 1) and a zero TE
// makes the exciter the static gain K with its output clipped to EMIN..EMAX (this library's
// treatment of zero time constants, as for IEEEX1's TR and TB: no division by zero, no state).
// There is no transducer lag: Vt is the terminal voltage magnitude.
//   y = (TA/TB) u + (1 - TA/TB) x_ll,   TB dx_ll/dt = u - x_ll,   u = Vref - Vt
//   TE dEfd/dt = K y - Efd   (held at EMIN/EMAX while driven outward)
// States (present ones only, in this order): [x_ll if TB > 0, Efd if TE > 0].
#pragma once

#include <algorithm>

#include "gridshield/power/io/psse_dyr.hpp"

namespace gridshield::power::dynamics {

/// Derived layout and limits of one SEXS.
struct SexsConst {
  bool has_tb = false, has_te = false;
  int n_states = 0;
  int i_ll = -1, i_efd = -1;
  double emax = 0, emin = 0;  ///< effective limits (widened at init if the data violate them)
  explicit SexsConst(const SexsParams& p = {}) noexcept
      : has_tb(p.tb_s > 0), has_te(p.te_s > 0), emax(p.emax), emin(p.emin) {
    int k = 0;
    if (has_tb) i_ll = k++;
    if (has_te) i_efd = k++;
    n_states = k;
  }
};

/// @brief Lead-lag output y for the input u = Vref - Vt.
inline double sexs_leadlag(const SexsParams& p, const SexsConst& c, const double* x,
                           double u) noexcept {
  return c.has_tb ? p.ta_tb * u + (1.0 - p.ta_tb) * x[c.i_ll] : u;
}

/// @brief Field voltage Efd (the state, or the clipped static gain when TE = 0).
/// @param vt terminal voltage magnitude (p.u.); @param vref reference.
inline double sexs_efd(const SexsParams& p, const SexsConst& c, const double* x, double vt,
                       double vref) noexcept {
  if (c.has_te) return x[c.i_efd];
  return std::clamp(p.k * sexs_leadlag(p, c, x, vref - vt), c.emin, c.emax);
}

/// @brief SEXS derivatives. @param hold_efd the non-windup limiter holds Efd this step (decided
/// by the solver at the step start with limiter_holds(), see ieeex1_f).
inline void sexs_f(const SexsParams& p, const SexsConst& c, const double* x, double vt, double vref,
                   double* f, bool hold_efd = false) noexcept {
  const double u = vref - vt;
  if (c.has_tb) f[c.i_ll] = (u - x[c.i_ll]) / p.tb_s;
  if (c.has_te)
    f[c.i_efd] = hold_efd ? 0.0 : (p.k * sexs_leadlag(p, c, x, u) - x[c.i_efd]) / p.te_s;
}

/// @brief Initialise for field voltage efd0 and terminal voltage vt0 with every derivative zero:
/// u0 = efd0/K, x_ll = u0, Vref = vt0 + u0. Widens EMIN/EMAX in `c` if efd0 lies outside them
/// (returns false then).
inline bool sexs_init(const SexsParams& p, SexsConst& c, double efd0, double vt0, double* x,
                      double& vref) noexcept {
  bool within = true;
  if (efd0 > c.emax) {
    c.emax = efd0;
    within = false;
  }
  if (efd0 < c.emin) {
    c.emin = efd0;
    within = false;
  }
  const double u0 = efd0 / p.k;
  if (c.has_tb) x[c.i_ll] = u0;
  if (c.has_te) x[c.i_efd] = efd0;
  vref = vt0 + u0;
  return within;
}

/// @brief Clamp the limited state after an accepted step (non-windup limiter).
inline void sexs_clamp(const SexsConst& c, double* x) noexcept {
  if (c.has_te) x[c.i_efd] = std::clamp(x[c.i_efd], c.emin, c.emax);
}

}  // namespace gridshield::power::dynamics
