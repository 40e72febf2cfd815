// SPDX-License-Identifier: MIT
// EXDC2 excitation system (PSS/E Model Library; 1981 IEEE type DC2), derivatives and init.
//
// Block diagram followed: PSS/E Model Library, "EXDC2: 1981 IEEE type DC2 excitation system
// model" (IEEE Committee Report, "Excitation System Models for Power System Stability Studies",
// IEEE Trans. PAS-100, 1981). It is the type DC1 diagram of IEEEX1 (ieeex1.hpp: transducer
// 1/(1+sTR), lead-lag (1+sTC)/(1+sTB), regulator KA/(1+sTA), exciter 1/(KE+sTE) with
// saturation Efd SE(Efd), rate feedback sKF/(1+sTF1) on Efd) with one difference, the one that
// defines type DC2: the regulator's non-windup limits are proportional to the terminal voltage,
//   VRMIN Vt <= VR <= VRMAX Vt,
// with Vt the terminal voltage magnitude at the instant (a bus-fed regulator supply). While the
// limiter holds VR (at a limit, driven outward) VR follows that limit as Vt moves: after each
// step in which it held, VR is set to the limit at the new Vt (exdc2_follow_limit), as an
// explicit simulator's per-step clamp to VRMAX ET does. Zero TR or
// TB bypasses its block as in IEEEX1. KE = 0 is PSS/E's "automatic" self-excited field
// (Program Application Guide, DC exciter data): KE is set at initialisation to
// VRMAX/(10 Efd0) - SE(Efd0), so that the initial VR is VRMAX/10; PSS/E's other automatic rule
// (VRMAX = 0) is refused at load. The SWITCH field is read and not used.
// States (present ones only, in this order): [Vm if TR>0, x_ll if TB>0, VR, Efd, x_f].
#pragma once

#include <algorithm>
#include <cmath>

#include "gridshield/power/dynamics/ieeex1.hpp"
#include "gridshield/power/io/psse_dyr.hpp"

namespace gridshield::power::dynamics {

/// Derived layout and constants of one EXDC2.
struct Exdc2Const {
  Ieeex1Params eff;    ///< the parameters in the DC1 form, KE the effective value
  Ieeex1Const layout;  ///< state layout and saturation (its VR limits are not used)
  double vrmax = 0;    ///< effective upper limit per unit of Vt (widened at init if violated)
  double vrmin = 0;    ///< effective lower limit per unit of Vt
  bool ke_automatic = false;  ///< KE = 0 in the data: KE computed at initialisation
  explicit Exdc2Const(const Exdc2Params& p = {}) noexcept : eff(to_dc1(p)), layout(eff) {
    vrmax = p.vrmax;
    vrmin = p.vrmin;
    ke_automatic = p.ke == 0.0;
  }
  static Ieeex1Params to_dc1(const Exdc2Params& p) noexcept {
    Ieeex1Params q;
    q.bus = p.bus;
    q.id = p.id;
    q.line = p.line;
    q.tr_s = p.tr_s;
    q.ka = p.ka;
    q.ta_s = p.ta_s;
    q.tb_s = p.tb_s;
    q.tc_s = p.tc_s;
    q.vrmax = p.vrmax;
    q.vrmin = p.vrmin;
    q.ke = p.ke;
    q.te_s = p.te_s;
    q.kf = p.kf;
    q.tf_s = p.tf_s;
    q.switch_flag = p.switch_flag;
    q.e1 = p.e1;
    q.se1 = p.se1;
    q.e2 = p.e2;
    q.se2 = p.se2;
    return q;
  }
  /// Regulator limits at terminal voltage magnitude vt.
  [[nodiscard]] double vr_hi(double vt) const noexcept { return vrmax * vt; }
  [[nodiscard]] double vr_lo(double vt) const noexcept { return vrmin * vt; }
};

/// @brief EXDC2 derivatives (the DC1 right-hand side of ieeex1_f with the effective KE).
/// @param vt terminal voltage magnitude (p.u.); @param hold_vr the non-windup limiter holds VR.
inline void exdc2_f(const Exdc2Const& c, const double* x, double vt, double vref, double* f,
                    bool hold_vr = false) noexcept {
  ieeex1_f(c.eff, c.layout, x, vt, vref, f, hold_vr);
}

/// @brief Initialise for field voltage efd0 and terminal voltage vt0 with every derivative zero:
/// KE (if automatic), VR0 = (KE + SE(Efd0)) Efd0, lead-lag at rest, x_f = Efd0,
/// Vref = vt0 + VR0/KA. Widens the per-Vt limits in `c` if VR0 lies outside VRMIN vt0..VRMAX vt0
/// (`widened` set then).
/// @return false when no steady state exists (automatic KE with Efd0 <= 0, vt0 <= 0, or a
/// non-finite value).
inline bool exdc2_init(Exdc2Const& c, double efd0, double vt0, double* x, double& vref,
                       bool& widened) noexcept {
  widened = false;
  if (!(vt0 > 0.0)) return false;
  if (c.ke_automatic) {
    if (!(efd0 > 0.0)) return false;
    c.eff.ke = c.vrmax / (10.0 * efd0) - c.layout.se(efd0);
  }
  const double vr0 = (c.eff.ke + c.layout.se(efd0)) * efd0;
  if (!std::isfinite(vr0)) return false;
  if (vr0 > c.vr_hi(vt0)) {
    c.vrmax = vr0 / vt0;
    widened = true;
  }
  if (vr0 < c.vr_lo(vt0)) {
    c.vrmin = vr0 / vt0;
    widened = true;
  }
  const Ieeex1Const& l = c.layout;
  const double y0 = vr0 / c.eff.ka;
  if (l.has_tr) x[l.i_vm] = vt0;
  if (l.has_tb) x[l.i_ll] = y0;
  x[l.i_vr] = vr0;
  x[l.i_efd] = efd0;
  x[l.i_xf] = efd0;
  vref = vt0 + y0;
  return true;
}

/// @brief After a step in which the limiter held VR at a limit: put VR on that limit at the new
/// terminal voltage vt (the nearer of the two, the one it was held at).
inline void exdc2_follow_limit(const Exdc2Const& c, double* x, double vt) noexcept {
  const int k = c.layout.i_vr;
  const double hi = c.vr_hi(vt), lo = c.vr_lo(vt);
  x[k] = std::abs(x[k] - hi) <= std::abs(x[k] - lo) ? hi : lo;
}

/// @brief Clamp VR to the limits at terminal voltage vt after an accepted step.
inline void exdc2_clamp(const Exdc2Const& c, double* x, double vt) noexcept {
  const int k = c.layout.i_vr;
  x[k] = std::clamp(x[k], c.vr_lo(vt), c.vr_hi(vt));
}

}  // namespace gridshield::power::dynamics
