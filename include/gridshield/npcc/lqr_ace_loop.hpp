// SPDX-License-Identifier: MIT
// npcc small-signal map of the sampled closed loop with control::LqrAceController
// (docs/controllers.md#lqr-for-ace), for the damping analysis of npcc/small_signal_loop.hpp
// (docs/evaluation.md#damping): the same sampled plant and output rows, the controller's m
// ACE integrators as extra states.
#pragma once

#include <string>

#include <Eigen/Core>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/npcc/small_signal_loop.hpp"

namespace gridshield::npcc {

/// @brief LQR for ACE in the loop (control::LqrAceController without clips, so without its
/// anti-windup, and with measured unit speeds).
///
/// Controller states: Z_{k-1} = the m areas' ACE integrals (MW s), m = lp.c_ace.rows(). With
/// C_e = C_ace re-biased (row a plus rebias_a C_f, control::LqrAceOptions::rebias_mw_per_hz;
/// C_e = C_ace when `rebias_mw_per_hz` is empty) and Z_k = Z_{k-1} + dt C_e x_k:
///   u_k = -K [C_f x_k; Z_k; E_omega x_k],  K = [K_f, K_Z, K_omega] (n x (n + m + 1)),
/// so with state [x_k; Z_{k-1}]
///   x_{k+1} = (Phi - Gamma (K_f C_f + dt K_Z C_e + K_omega E_omega)) x_k - Gamma K_Z Z_{k-1},
///   Z_k     = dt C_e x_k + Z_{k-1}.
/// The units' areas enter the controller only through its anti-windup, which the unclipped law
/// does not have, so the map needs none.
/// @throws ConfigError when K does not fit the plant (n x (n + m + 1)) or the rebias has
/// neither 0 nor m entries.
inline SampledLoop lqr_ace_loop(const LinearPlant& lp, const SampledPlant& sp, const MatX& k,
                                const VecX& rebias_mw_per_hz = VecX()) {
  const Index nx = sp.phi.rows(), nu = sp.gamma.cols(), na = lp.c_ace.rows();
  if (k.rows() != nu || k.cols() != nu + na + 1)
    throw ConfigError("npcc::lqr_ace_loop: the gain is " + std::to_string(k.rows()) + " x " +
                      std::to_string(k.cols()) + ", expected " + std::to_string(nu) + " x " +
                      std::to_string(nu + na + 1));
  if (rebias_mw_per_hz.size() != 0 && rebias_mw_per_hz.size() != na)
    throw ConfigError("npcc::lqr_ace_loop: rebias_mw_per_hz has " +
                      std::to_string(rebias_mw_per_hz.size()) + " entries, expected 0 or " +
                      std::to_string(na));
  MatX ce = lp.c_ace;
  if (rebias_mw_per_hz.size() == na)
    for (Index a = 0; a < na; ++a) ce.row(a) += rebias_mw_per_hz[a] * lp.c_f.row(0);
  const double dt = sp.dt_s;
  const MatX kz = k.middleCols(1, na);  // nu x na
  const MatX kx = k.col(0) * lp.c_f + dt * kz * ce + k.rightCols(nu) * lp.e_omega;
  SampledLoop l;
  l.name = "LQR-ACE";
  l.n_plant = nx;
  l.dt_s = dt;
  l.phi = MatX::Zero(nx + na, nx + na);
  l.phi.topLeftCorner(nx, nx) = sp.phi - sp.gamma * kx;
  l.phi.topRightCorner(nx, na) = -sp.gamma * kz;
  l.phi.bottomLeftCorner(na, nx) = dt * ce;
  l.phi.bottomRightCorner(na, na) = MatX::Identity(na, na);
  return l;
}

}  // namespace gridshield::npcc
