// SPDX-License-Identifier: MIT
// GENSAL salient-pole synchronous machine (PSS/E Model Library), right-hand sides and init.
//
// Block diagram followed: PSS/E Model Library, "GENSAL: salient pole generator model (quadratic
// saturation on d-axis)"; PowerWorld's "Transient Stability Block Diagrams" documents the same.
// It is GENROU's d axis with one q-axis (damper) circuit, X''q = X''d, no q-axis transient
// (X'q = Xq), and saturation on the d axis only, as a function of E'q. Per unit on MBASE, time
// constants in s, delta the q-axis angle in the network frame (the conventions of genrou.hpp).
//
// States (this library's order): [delta (rad), dw (p.u.), E'q, psi_kd, psi''q].
//   psi''d = E'q (X''d-Xl)/(X'd-Xl) + psi_kd (X'd-X''d)/(X'd-Xl)
//   T'do  dE'q/dt    = Efd - E'q - E'q Sat(E'q)
//                      - (Xd-X'd)[Id + (X'd-X''d)/(X'd-Xl)^2 (E'q - psi_kd - (X'd-Xl) Id)]
//   T''do dpsi_kd/dt = E'q - psi_kd - (X'd-Xl) Id
//   T''qo dpsi''q/dt = -psi''q - (Xq-X''d) Iq
//   2H ddw/dt = (Pm - D dw)/(1+dw) - Te,   Te = psi''d Iq - psi''q Id,   ddelta/dt = w0 dw
// The bracket of the E'q equation is the field current XadIfd of the PSS/E diagram. Stator as
// GENROU: E'' = (1+dw)(-psi''q + j psi''d) (d + jq components) behind ZSORCE = Ra + jX''d.
// Saturation: PSS/E quadratic Sat(x) = B (x-A)^2 / x through S(1.0) and S(1.2) (QuadSat), so
// that on open circuit Efd = Vt (1 + S(Vt)) at Vt = 1.0 and 1.2.
// With X'q = Xq and no saturation GENROU reduces to exactly these equations (psi''q is then
// GENROU's psi_kq (Xq-X''d)/(Xq-Xl) and E'd stays 0); tests/unit/power_dynamics/test_gensal.cpp
// checks that.
#pragma once

#include <cmath>
#include <complex>

#include "gridshield/power/dynamics/genrou.hpp"
#include "gridshield/power/io/psse_dyr.hpp"

namespace gridshield::power::dynamics {

/// Number of GENSAL states.
inline constexpr int kGensalStates = 5;

/// Constants derived once from the GENSAL parameters.
struct GensalConst {
  double kd1 = 0, kd2 = 0;  ///< flux weights of psi''d
  double gd = 0;            ///< (X'd-X''d)/(X'd-Xl)^2
  QuadSat sat;
  explicit GensalConst(const GensalParams& p = {}) noexcept {
    if (p.xd_p <= p.xl) return;
    kd1 = (p.xd_pp - p.xl) / (p.xd_p - p.xl);
    kd2 = (p.xd_p - p.xd_pp) / (p.xd_p - p.xl);
    gd = (p.xd_p - p.xd_pp) / ((p.xd_p - p.xl) * (p.xd_p - p.xl));
    sat = QuadSat::fit(1.0, p.s10, 1.2, p.s12);
  }
};

/// @brief psi''d from the states x[0..4].
inline double gensal_psi_d(const GensalConst& c, const double* x) noexcept {
  return c.kd1 * x[2] + c.kd2 * x[3];
}

/// @brief Subtransient source voltage E'' in the network frame (p.u. MBASE), speed effect
/// included: E'' = (1+dw)(-psi''q + j psi''d) e^{j(delta - pi/2)}.
inline std::complex<double> gensal_e_pp(const GensalConst& c, const double* x) noexcept {
  const double w = 1.0 + x[1];
  const double s = std::sin(x[0]), co = std::cos(x[0]);
  const double ed = -w * x[4], eq = w * gensal_psi_d(c, x);
  return {ed * s + eq * co, -ed * co + eq * s};
}

/// @brief Air-gap torque Te = psi''d Iq - psi''q Id (p.u. MBASE).
inline double gensal_te(const GensalConst& c, const double* x,
                        std::complex<double> i_net) noexcept {
  double id, iq;
  to_dq(i_net, x[0], id, iq);
  return gensal_psi_d(c, x) * iq - x[4] * id;
}

/// @brief GENSAL state derivatives. @param i_net machine current out of the machine, network
/// frame, p.u. MBASE; @param efd field voltage p.u.; @param pm mechanical power p.u. MBASE;
/// @param w0 rated angular frequency rad/s; @param[out] f 5 derivatives.
inline void gensal_f(const GensalParams& p, const GensalConst& c, const double* x,
                     std::complex<double> i_net, double efd, double pm, double w0, double h_s,
                     double d_pu, double* f) noexcept {
  double id, iq;
  to_dq(i_net, x[0], id, iq);
  const double eqp = x[2], pkd = x[3], ppq = x[4];
  const double xad_ifd =
      eqp + eqp * c.sat(eqp) + (p.xd - p.xd_p) * (id + c.gd * (eqp - pkd - (p.xd_p - p.xl) * id));
  f[2] = (efd - xad_ifd) / p.tdo_p_s;
  f[3] = (eqp - pkd - (p.xd_p - p.xl) * id) / p.tdo_pp_s;
  f[4] = (-ppq - (p.xq - p.xd_pp) * iq) / p.tqo_pp_s;
  const double te = gensal_psi_d(c, x) * iq - ppq * id;
  const double w = 1.0 + x[1];
  f[1] = ((pm - d_pu * x[1]) / w - te) / (2.0 * h_s);
  f[0] = w0 * x[1];
}

/// @brief Steady-state initialisation from the terminal voltage and current (network frame,
/// p.u. MBASE) with every derivative zero, in closed form (saturation acts on the d axis only,
/// so the q axis fixes delta exactly):
///   delta = arg(V + (Ra + jXq) I);  psi''q = -(Xq-X''d) Iq;  psi''d = Re-q part of
///   V + (Ra + jX''d) I;  E'q = psi''d + (X'd-X''d) Id;  psi_kd = E'q - (X'd-Xl) Id;
///   Efd = E'q (1 + Sat(E'q)) + (Xd-X'd) Id;  Pm = Te.
/// @param[out] x 5 states, @param[out] efd field voltage, @param[out] pm mechanical power.
/// @return false when a value is not finite.
inline bool gensal_init(const GensalParams& p, const GensalConst& c, std::complex<double> v,
                        std::complex<double> i, double ra, double* x, double& efd,
                        double& pm) noexcept {
  const double delta = std::arg(v + std::complex<double>(ra, p.xq) * i);
  double id, iq, ed, eq;
  to_dq(i, delta, id, iq);
  to_dq(v + std::complex<double>(ra, p.xd_pp) * i, delta, ed, eq);
  (void)ed;  // equals (Xq-X''d) Iq by the choice of delta
  const double eqp = eq + (p.xd_p - p.xd_pp) * id;
  x[0] = delta;
  x[1] = 0.0;
  x[2] = eqp;
  x[3] = eqp - (p.xd_p - p.xl) * id;
  x[4] = -(p.xq - p.xd_pp) * iq;
  efd = eqp + eqp * c.sat(eqp) + (p.xd - p.xd_p) * id;
  pm = gensal_te(c, x, i);
  bool ok = std::isfinite(efd) && std::isfinite(pm);
  for (int k = 0; k < kGensalStates; ++k) ok = ok && std::isfinite(x[k]);
  return ok;
}

}  // namespace gridshield::power::dynamics
