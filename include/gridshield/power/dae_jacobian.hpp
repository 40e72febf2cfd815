// SPDX-License-Identifier: MIT
// power::dae_jacobian: the Jacobians f_x, f_y, g_x of the power-system DAE at (x, y), by central
// finite differences of its own residual functions, so they linearise exactly what is simulated
// (limiters as they hold at the point). g_y is exact: the reduced network admittance
// (DynamicsData::reduction.y_red_real) plus the nonlinear loads' blocks (dynamics/loads.hpp,
// dynamics::algebraic_jacobian). Shared by the small-signal analysis
// (power/small_signal.hpp) and the settled sensitivity (power/settled_sensitivity.hpp).
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Core>

#include "gridshield/core/types.hpp"
#include "gridshield/power/dynamics/dae.hpp"
#include "gridshield/power/dynamics/dae_eval.hpp"
#include "gridshield/power/dynamics/dynamics_data.hpp"
#include "gridshield/power/dynamics/dynamics_model.hpp"

namespace gridshield::power {

/// f_x (nx × nx), f_y (nx × ny), g_x (ny × nx), g_y (ny × ny), ny = 2 n_gen_bus.
struct DaeJacobian {
  MatX fx, fy, gx, gy;
};

/// @brief The Jacobians at (x, y) of `data` of `model` (its limiter holds and references).
/// @param eps relative step (absolute below 1).
inline DaeJacobian dae_jacobian(const dynamics::DynamicsModel& model,
                                const dynamics::DynamicsData& data, const VecX& x, const VecX& y,
                                double eps = 1e-6) {
  const Index nx = model.n_states(), ny = 2 * model.n_gen_bus();
  DaeJacobian j{MatX(nx, nx), MatX(nx, ny), MatX(ny, nx),
                dynamics::algebraic_jacobian(model, data, y)};
  VecX fp(nx), fm(nx), gp(ny), gm(ny);
  dynamics::VecC inj(model.n_gen_bus());
  VecX xp = x, yp = y;
  for (Index k = 0; k < nx; ++k) {
    const double d = eps * std::max(1.0, std::abs(x[k]));
    xp[k] = x[k] + d;
    dynamics::eval_f(model, data, xp, y, fp, inj);
    dynamics::eval_g(model, data, y, inj, gp);
    xp[k] = x[k] - d;
    dynamics::eval_f(model, data, xp, y, fm, inj);
    dynamics::eval_g(model, data, y, inj, gm);
    xp[k] = x[k];
    j.fx.col(k) = (fp - fm) / (2 * d);
    j.gx.col(k) = (gp - gm) / (2 * d);
  }
  for (Index k = 0; k < ny; ++k) {
    const double d = eps * std::max(1.0, std::abs(y[k]));
    yp[k] = y[k] + d;
    dynamics::eval_f(model, data, x, yp, fp, inj);
    yp[k] = y[k] - d;
    dynamics::eval_f(model, data, x, yp, fm, inj);
    yp[k] = y[k];
    j.fy.col(k) = (fp - fm) / (2 * d);
  }
  return j;
}

/// @brief The Jacobians at (x, y) of the DAE `sys`. @param eps relative step (absolute below 1).
inline DaeJacobian dae_jacobian(const dynamics::DaeSystem& sys, const VecX& x, const VecX& y,
                                double eps = 1e-6) {
  return dae_jacobian(sys.model(), sys.data(), x, y, eps);
}

}  // namespace gridshield::power
