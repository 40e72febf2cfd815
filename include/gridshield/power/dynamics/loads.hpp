// SPDX-License-Identifier: MIT
// Voltage-dependent (ZIP) loads of the time-domain simulation: the shares of every bus load that
// draw constant power and constant current (the rest is a constant impedance), the break
// voltages below which they degrade, and the current one load draws with its 2x2 Jacobian
// (docs/plant.md#network-and-loads).
//
// A bus load S0 = P0 + jQ0 at the initial voltage magnitude v0 is split per component:
//   constant power    S_P = (a_P P0, a_Q Q0), drawn as S_P k_P(|V|)       (P: |V|^0)
//   constant current  S_I = (b_P P0, b_Q Q0) at v0, drawn as S_I k_I(|V|) |V| / v0  (|V|^1)
//   constant impedance the rest, (1 - a - b) of each, folded into the network admittance.
// Constant current means |I| fixed at a fixed angle to V (PSS/E's meaning), so S scales with
// |V|. The break factor k(v) is 1 at and above the break voltage B and falls smoothly to 0
// below it (a C1 piecewise quadratic, impedance-like near 0; docs/plant.md#network-and-loads):
//   k = 1 - 2 ((v - B)/B)^2 for B/2 <= v < B,   k = 2 (v/B)^2 for v < B/2.
#pragma once

#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/dynamics/grid_data.hpp"

namespace gridshield::power::dynamics {

/// @brief How the loads behave in the time domain (shares of each bus load at its initial
/// voltage). The default, every share 0, is the constant-impedance conversion.
struct LoadModel {
  double p_power = 0.0;      ///< share of P drawn at constant power, [0, 1]
  double p_current = 0.0;    ///< share of P drawn at constant current, [0, 1 - p_power]
  double q_power = 0.0;      ///< share of Q drawn at constant power, [0, 1]
  double q_current = 0.0;    ///< share of Q drawn at constant current, [0, 1 - q_power]
  double pq_break_pu = 0.7;  ///< below it constant power degrades (PSS/E's PQBRAK), (0, 2)
  double i_break_pu = 0.5;   ///< below it constant current degrades, (0, 2)
  /// Bus indices kept in the reduced network although they have no load in the case, so that a
  /// load step there can draw constant power or current (only read when a share is nonzero).
  std::vector<Index> extra_buses;

  /// True when every load is a constant impedance (the network stays linear).
  [[nodiscard]] bool all_impedance() const noexcept {
    return p_power == 0.0 && p_current == 0.0 && q_power == 0.0 && q_current == 0.0;
  }

  /// @throws ConfigError naming `where`.field when a share lies outside [0, 1], the shares of
  /// P or of Q sum to more than 1, a break voltage lies outside (0, 2), or a value is NaN.
  void validate(const std::string& where = "LoadModel") const {
    auto share = [&](const char* f, double v) {
      if (!(v >= 0.0 && v <= 1.0))
        throw ConfigError(where + "." + f + " = " + std::to_string(v) + ": must lie in [0, 1]");
    };
    share("p_power", p_power);
    share("p_current", p_current);
    share("q_power", q_power);
    share("q_current", q_current);
    if (p_power + p_current > 1.0 + 1e-12)
      throw ConfigError(where + ".p_power + p_current = " + std::to_string(p_power + p_current) +
                        ": the shares of P must sum to at most 1");
    if (q_power + q_current > 1.0 + 1e-12)
      throw ConfigError(where + ".q_power + q_current = " + std::to_string(q_power + q_current) +
                        ": the shares of Q must sum to at most 1");
    auto brk = [&](const char* f, double v) {
      if (!(v > 0.0 && v < 2.0))
        throw ConfigError(where + "." + f + " = " + std::to_string(v) +
                          ": must lie in (0, 2) p.u.");
    };
    brk("pq_break_pu", pq_break_pu);
    brk("i_break_pu", i_break_pu);
  }
};

/// @brief The split of one bus load s0 (consumption at the initial voltage magnitude v0, system
/// base) by `lm`: constant power s_p, constant current s_i (its power at v0) and the admittance
/// of the rest. @note noexcept.
inline void split_load(const LoadModel& lm, Complex s0, double v0, Complex& s_p, Complex& s_i,
                       Complex& y_z) noexcept {
  s_p = Complex(lm.p_power * s0.real(), lm.q_power * s0.imag());
  s_i = Complex(lm.p_current * s0.real(), lm.q_current * s0.imag());
  const Complex s_z((1.0 - lm.p_power - lm.p_current) * s0.real(),
                    (1.0 - lm.q_power - lm.q_current) * s0.imag());
  y_z = v0 > 0.0 ? std::conj(s_z) / (v0 * v0) : Complex{};
}

/// @brief The break factor k(v) and dk/dv for break voltage b (file comment). @note noexcept.
inline void load_break_factor(double v, double b, double& k, double& dk) noexcept {
  if (v >= b) {
    k = 1.0;
    dk = 0.0;
  } else if (v >= 0.5 * b) {
    const double u = (v - b) / b;
    k = 1.0 - 2.0 * u * u;
    dk = -4.0 * u / b;
  } else {
    k = 2.0 * (v / b) * (v / b);
    dk = 4.0 * v / (b * b);
  }
}

/// @brief The current drawn at voltage `v` by the constant-power part s_p and the
/// constant-current part s_i (power at v0) of one load, and its Jacobian with respect to
/// (Re V, Im V) into `jac` (row-major 2x2: d(Re I, Im I)/d(Re V, Im V)) when non-null.
/// Writing I = Y(|V|) V with Y = conj(s_p) k_P/|V|^2 + conj(s_i) k_I/(v0 |V|) (real factors of
/// |V| times complex constants), dI/dRe V = Y + Y' V Re V/|V| and dI/dIm V = jY + Y' V Im V/|V|.
/// @note noexcept, allocation-free; finite at V = 0 (both parts vanish there smoothly).
inline Complex load_current(const LoadModel& lm, Complex s_p, Complex s_i, double v0, Complex v,
                            double* jac) noexcept {
  const double vm = std::abs(v);
  double kp, dkp, ki, dki;
  load_break_factor(vm, lm.pq_break_pu, kp, dkp);
  load_break_factor(vm, lm.i_break_pu, ki, dki);
  // phi_p = k_P / v^2, phi_i = k_I / v, with their derivatives; below B/2 in closed form
  double phi_p, dphi_p, phi_i, dphi_i;
  if (vm < 0.5 * lm.pq_break_pu) {
    phi_p = 2.0 / (lm.pq_break_pu * lm.pq_break_pu);
    dphi_p = 0.0;
  } else {
    phi_p = kp / (vm * vm);
    dphi_p = dkp / (vm * vm) - 2.0 * kp / (vm * vm * vm);
  }
  if (vm < 0.5 * lm.i_break_pu) {
    phi_i = 2.0 * vm / (lm.i_break_pu * lm.i_break_pu);
    dphi_i = 2.0 / (lm.i_break_pu * lm.i_break_pu);
  } else {
    phi_i = ki / vm;
    dphi_i = dki / vm - ki / (vm * vm);
  }
  const Complex cp = std::conj(s_p), ci = v0 > 0.0 ? std::conj(s_i) / v0 : Complex{};
  const Complex y = cp * phi_p + ci * phi_i;
  const Complex i = y * v;
  if (jac != nullptr) {
    const Complex dy = cp * dphi_p + ci * dphi_i;
    const double cr = vm > 0.0 ? v.real() / vm : 0.0, cj = vm > 0.0 ? v.imag() / vm : 0.0;
    const Complex di_dr = y + dy * v * cr;
    const Complex di_di = Complex(0.0, 1.0) * y + dy * v * cj;
    jac[0] = di_dr.real();
    jac[1] = di_di.real();
    jac[2] = di_dr.imag();
    jac[3] = di_di.imag();
  }
  return i;
}

}  // namespace gridshield::power::dynamics
