// SPDX-License-Identifier: MIT
// GENCLS classical machine (PSS/E Model Library): constant voltage behind the source reactance.
//
// Block diagram followed: PSS/E Model Library, "GENCLS: classical generator model" (PowerWorld
// "Transient Stability Block Diagrams" documents the same). Per unit on MBASE.
// States: [delta (rad), dw (p.u.)]. The internal voltage E' = |E'| e^{j delta} is constant in
// magnitude and sits behind ZSORCE = Ra + jX' from the RAW generator record.
//   2H ddw/dt = (Pm - D dw)/(1+dw) - Te,   Te = Pe/(1+dw),   Pe = Re(E' conj(I)),
//   ddelta/dt = w0 dw
// Te is the air-gap torque, as in GENROU (genrou.hpp), where E'' carries the factor (1+dw) and
// Pe = (1+dw) Te: E' here does not, so the torque is the electrical power over the speed. Taking
// Pe for the torque would add Pm to the damping (d/ddw of Pm/(1+dw) is -Pm), which PSS/E's own
// GENCLS does not show (docs/plant.md#validation-against-psse: its swing decays at D/(4H)).
#pragma once

#include <cmath>
#include <complex>

namespace gridshield::power::dynamics {

/// Number of GENCLS states.
inline constexpr int kGenclsStates = 2;

/// @brief Internal voltage phasor E' = e_mag e^{j delta} (network frame, p.u. MBASE).
inline std::complex<double> gencls_e(double e_mag, const double* x) noexcept {
  return std::polar(e_mag, x[0]);
}

/// @brief GENCLS derivatives. @param i_net current out of the machine (p.u. MBASE);
/// @param pm mechanical power (p.u. MBASE); @param w0 rad/s; @param[out] f 2 derivatives.
inline void gencls_f(double e_mag, const double* x, std::complex<double> i_net, double pm,
                     double w0, double h_s, double d_pu, double* f) noexcept {
  const std::complex<double> e = gencls_e(e_mag, x);
  const double w = 1.0 + x[1];
  const double te = (e.real() * i_net.real() + e.imag() * i_net.imag()) / w;
  f[1] = ((pm - d_pu * x[1]) / w - te) / (2.0 * h_s);
  f[0] = w0 * x[1];
}

/// @brief Initialise from terminal V and current I (p.u. MBASE): E' = V + Z I; Pm = Re(E' I*).
inline void gencls_init(std::complex<double> v, std::complex<double> i, std::complex<double> z,
                        double* x, double& e_mag, double& pm) noexcept {
  const std::complex<double> e = v + z * i;
  e_mag = std::abs(e);
  x[0] = std::arg(e);
  x[1] = 0.0;
  pm = e.real() * i.real() + e.imag() * i.imag();
}

}  // namespace gridshield::power::dynamics
