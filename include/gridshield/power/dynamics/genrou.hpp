// SPDX-License-Identifier: MIT
// GENROU round-rotor synchronous machine (PSS/E Model Library), right-hand sides and init.
//
// Block diagram followed: PSS/E Model Library, "GENROU: round rotor generator model (quadratic
// saturation)", as also documented in PowerWorld's "Transient Stability Block Diagrams" and
// Sauer & Pai, "Power System Dynamics and Stability" (1998), Sec. 7.3 (two-axis subtransient
// model with leakage Xl and X''d = X''q). All quantities are per unit on the machine base
// MBASE; time constants in s; the rotor angle delta is the q-axis angle in the network frame.
//
// States (this library's order): [delta (rad), dw (p.u. speed deviation), E'q, E'd, psi_kd,
// psi_kq].
//   psi''d =  E'q (X''d-Xl)/(X'd-Xl) + psi_kd (X'd-X''d)/(X'd-Xl)
//   psi''q = -E'd (X''q-Xl)/(X'q-Xl) + psi_kq (X'q-X''q)/(X'q-Xl)
//   T'do  dE'q/dt   = Efd - E'q - (Xd-X'd)[Id - (X'd-X''d)/(X'd-Xl)^2 (psi_kd + (X'd-Xl)Id - E'q)]
//                     - psi''d Sat(|psi''|)
//   T''do dpsi_kd/dt = E'q - psi_kd - (X'd-Xl) Id
//   T'qo  dE'd/dt   = -E'd + (Xq-X'q)[Iq - (X'q-X''q)/(X'q-Xl)^2 (psi_kq + (X'q-Xl)Iq + E'd)]
//                     + psi''q Sat(|psi''|) (Xq-Xl)/(Xd-Xl)
//   T''qo dpsi_kq/dt = -psi_kq - E'd - (X'q-Xl) Iq
//   2H ddw/dt = (Pm - D dw)/(1+dw) - Te,   Te = psi''d Iq - psi''q Id,   ddelta/dt = w0 dw
// Stator (algebraic, PSS/E): the subtransient voltage E'' = (1+dw)(-psi''q + j psi''d) (d+jq
// components) drives the source impedance ZSORCE = Ra + jX''d into the terminal bus, so the
// machine is a Norton source E''/Z in parallel with 1/Z at its bus.
// Saturation (PSS/E quadratic): Sat(x) = B (x-A)^2 / x for x > A, else 0, with A, B fitted so
// that Sat(1.0) = S(1.0) and Sat(1.2) = S(1.2). S(1.0) = 0 means no saturation whatever S(1.2)
// says, as PSS/E reads it (docs/plant.md#validation-against-psse: with S(1.0) = 0, S(1.2) = 1
// PSS/E's trajectory is the unsaturated machine's).
#pragma once

#include <cmath>
#include <complex>

#include "gridshield/power/io/psse_dyr.hpp"

namespace gridshield::power::dynamics {

/// Number of GENROU states.
inline constexpr int kGenrouStates = 6;

/// @brief PSS/E quadratic saturation coefficients (A, B) through (1.0, s10) and (1.2, s12).
struct QuadSat {
  double a = 0.0;
  double b = 0.0;
  /// Sat(x) = B (x - A)^2 / x for x > A, else 0.
  double operator()(double x) const noexcept {
    if (b == 0.0 || x <= a || x <= 0.0) return 0.0;
    const double d = x - a;
    return b * d * d / x;
  }
  /// Fit through (x1, s1) and (x2, s2) with s = B (x-A)^2 / x (x2 > x1 > 0).
  static QuadSat fit(double x1, double s1, double x2, double s2) noexcept {
    QuadSat q;
    if (s1 <= 0.0 && s2 <= 0.0) return q;
    if (s1 <= 0.0) {  // curve starts at x1
      q.a = x1;
      q.b = s2 * x2 / ((x2 - x1) * (x2 - x1));
      return q;
    }
    const double r = std::sqrt((s2 * x2) / (s1 * x1));  // = (x2-A)/(x1-A)
    q.a = (x2 - r * x1) / (1.0 - r);
    q.b = s1 * x1 / ((x1 - q.a) * (x1 - q.a));
    return q;
  }
};

/// Constants derived once from the GENROU parameters.
struct GenrouConst {
  double kd1 = 0, kd2 = 0, kq1 = 0, kq2 = 0;  ///< flux weights of psi''d, psi''q
  double gd = 0, gq = 0;                      ///< (X'-X'')/(X'-Xl)^2
  double qsat_scale = 0;                      ///< (Xq-Xl)/(Xd-Xl)
  QuadSat sat;
  explicit GenrouConst(const GenrouParams& p = {}) noexcept {
    if (p.xd_p <= p.xl || p.xq_p <= p.xl) return;
    kd1 = (p.xd_pp - p.xl) / (p.xd_p - p.xl);
    kd2 = (p.xd_p - p.xd_pp) / (p.xd_p - p.xl);
    kq1 = (p.xd_pp - p.xl) / (p.xq_p - p.xl);
    kq2 = (p.xq_p - p.xd_pp) / (p.xq_p - p.xl);
    gd = (p.xd_p - p.xd_pp) / ((p.xd_p - p.xl) * (p.xd_p - p.xl));
    gq = (p.xq_p - p.xd_pp) / ((p.xq_p - p.xl) * (p.xq_p - p.xl));
    qsat_scale = (p.xd > p.xl) ? (p.xq - p.xl) / (p.xd - p.xl) : 0.0;
    if (p.s10 > 0.0) sat = QuadSat::fit(1.0, p.s10, 1.2, p.s12);
  }
};

/// @brief Subtransient flux linkages (psi''d, psi''q) from the states x[0..5].
inline void genrou_psi_pp(const GenrouConst& c, const double* x, double& psi_d,
                          double& psi_q) noexcept {
  psi_d = c.kd1 * x[2] + c.kd2 * x[4];
  psi_q = -c.kq1 * x[3] + c.kq2 * x[5];
}

/// @brief Subtransient source voltage E'' in the network frame (p.u. MBASE), PSS/E speed effect
/// included: E'' = (1+dw)(-psi''q + j psi''d) e^{j(delta - pi/2)}.
inline std::complex<double> genrou_e_pp(const GenrouConst& c, const double* x) noexcept {
  double pd, pq;
  genrou_psi_pp(c, x, pd, pq);
  const double w = 1.0 + x[1];
  // e^{j(delta-pi/2)} = sin(delta) - j cos(delta)
  const double s = std::sin(x[0]), co = std::cos(x[0]);
  const double ed = -w * pq, eq = w * pd;
  return {ed * s + eq * co, -ed * co + eq * s};
}

/// @brief Network-frame phasor -> machine (d, q) components at rotor angle delta.
inline void to_dq(std::complex<double> z, double delta, double& d, double& q) noexcept {
  const double s = std::sin(delta), co = std::cos(delta);
  d = z.real() * s - z.imag() * co;
  q = z.real() * co + z.imag() * s;
}

/// @brief GENROU state derivatives. @param i_net machine current out of the machine, network
/// frame, p.u. MBASE; @param efd field voltage p.u.; @param pm mechanical power p.u. MBASE;
/// @param w0 rated angular frequency rad/s; @param[out] f 6 derivatives.
inline void genrou_f(const GenrouParams& p, const GenrouConst& c, const double* x,
                     std::complex<double> i_net, double efd, double pm, double w0, double h_s,
                     double d_pu, double* f) noexcept {
  double id, iq;
  to_dq(i_net, x[0], id, iq);
  double pd, pq;
  genrou_psi_pp(c, x, pd, pq);
  const double sat = c.sat(std::sqrt(pd * pd + pq * pq));
  const double eqp = x[2], edp = x[3], pkd = x[4], pkq = x[5];
  f[2] =
      (efd - eqp - (p.xd - p.xd_p) * (id - c.gd * (pkd + (p.xd_p - p.xl) * id - eqp)) - pd * sat) /
      p.tdo_p_s;
  f[4] = (eqp - pkd - (p.xd_p - p.xl) * id) / p.tdo_pp_s;
  f[3] = (-edp + (p.xq - p.xq_p) * (iq - c.gq * (pkq + (p.xq_p - p.xl) * iq + edp)) +
          pq * sat * c.qsat_scale) /
         p.tqo_p_s;
  f[5] = (-pkq - edp - (p.xq_p - p.xl) * iq) / p.tqo_pp_s;
  const double te = pd * iq - pq * id;
  const double w = 1.0 + x[1];
  f[1] = ((pm - d_pu * x[1]) / w - te) / (2.0 * h_s);
  f[0] = w0 * x[1];
}

/// @brief Air-gap torque Te = psi''d Iq - psi''q Id (p.u. MBASE).
inline double genrou_te(const GenrouConst& c, const double* x,
                        std::complex<double> i_net) noexcept {
  double id, iq, pd, pq;
  to_dq(i_net, x[0], id, iq);
  genrou_psi_pp(c, x, pd, pq);
  return pd * iq - pq * id;
}

/// @brief Steady-state initialisation from the terminal voltage and current (network frame,
/// p.u. MBASE) with every derivative zero, saturation included (Newton on the field equations).
/// @param[out] x 6 states, @param[out] efd field voltage, @param[out] pm mechanical power.
/// @return false when the local Newton did not converge.
inline bool genrou_init(const GenrouParams& p, const GenrouConst& c, std::complex<double> v,
                        std::complex<double> i, double ra, double* x, double& efd,
                        double& pm) noexcept {
  // Unsaturated start: q axis along E_q = V + (Ra + jXq) I.
  const std::complex<double> eq_ph = v + std::complex<double>(ra, p.xq) * i;
  double delta = std::arg(eq_ph);
  const std::complex<double> epp_target = v + std::complex<double>(ra, p.xd_pp) * i;
  // Unknowns u = [delta, E'q, E'd, psi_kd, psi_kq, Efd]; equations: E'' matches target (2),
  // four flux derivatives zero. Start from the unsaturated closed form.
  double u[6];
  {
    double id, iq;
    to_dq(i, delta, id, iq);
    double vd, vq;
    to_dq(v, delta, vd, vq);
    const double eqp = vq + ra * iq + p.xd_p * id;
    const double edp = (p.xq - p.xq_p) * iq;
    u[0] = delta;
    u[1] = eqp;
    u[2] = edp;
    u[3] = eqp - (p.xd_p - p.xl) * id;
    u[4] = -edp - (p.xq_p - p.xl) * iq;
    u[5] = eqp + (p.xd - p.xd_p) * id;
  }
  auto residual = [&](const double* uu, double* r) {
    double xx[6] = {uu[0], 0.0, uu[1], uu[2], uu[3], uu[4]};
    const std::complex<double> e = genrou_e_pp(c, xx);
    r[0] = e.real() - epp_target.real();
    r[1] = e.imag() - epp_target.imag();
    double f[6];
    genrou_f(p, c, xx, i, uu[5], 0.0, 1.0, 1.0, 0.0, f);
    r[2] = f[2] * p.tdo_p_s;
    r[3] = f[3] * p.tqo_p_s;
    r[4] = f[4] * p.tdo_pp_s;
    r[5] = f[5] * p.tqo_pp_s;
  };
  for (int it = 0; it < 50; ++it) {
    double r[6];
    residual(u, r);
    double nr = 0;
    for (double v_ : r) nr = std::max(nr, std::abs(v_));
    if (nr < 1e-13) break;
    double jac[6][7];
    for (int k = 0; k < 6; ++k) {
      double up[6];
      for (int m = 0; m < 6; ++m) up[m] = u[m];
      const double hh = 1e-7 * (1.0 + std::abs(u[k]));
      up[k] += hh;
      double rp[6];
      residual(up, rp);
      for (int m = 0; m < 6; ++m) jac[m][k] = (rp[m] - r[m]) / hh;
    }
    for (int m = 0; m < 6; ++m) jac[m][6] = -r[m];
    // Gaussian elimination with partial pivoting (6x6).
    for (int col = 0; col < 6; ++col) {
      int piv = col;
      for (int m = col + 1; m < 6; ++m)
        if (std::abs(jac[m][col]) > std::abs(jac[piv][col])) piv = m;
      if (std::abs(jac[piv][col]) < 1e-300) return false;
      if (piv != col)
        for (int k = 0; k < 7; ++k) std::swap(jac[piv][k], jac[col][k]);
      for (int m = col + 1; m < 6; ++m) {
        const double fct = jac[m][col] / jac[col][col];
        for (int k = col; k < 7; ++k) jac[m][k] -= fct * jac[col][k];
      }
    }
    double du[6];
    for (int m = 5; m >= 0; --m) {
      double s = jac[m][6];
      for (int k = m + 1; k < 6; ++k) s -= jac[m][k] * du[k];
      du[m] = s / jac[m][m];
    }
    for (int m = 0; m < 6; ++m) u[m] += du[m];
  }
  double r[6];
  residual(u, r);
  double nr = 0;
  for (double v_ : r) nr = std::max(nr, std::abs(v_));
  x[0] = u[0];
  x[1] = 0.0;
  x[2] = u[1];
  x[3] = u[2];
  x[4] = u[3];
  x[5] = u[4];
  efd = u[5];
  pm = genrou_te(c, x, i);  // at dw = 0, Pm = Te
  return nr < 1e-10;
}

}  // namespace gridshield::power::dynamics
