// SPDX-License-Identifier: MIT
// Small-signal analysis of the power-system DAE: A = f_x - f_y g_y^{-1} g_x, eigenvalues,
// electromechanical modes, participation factors.
//
// The Jacobians are central finite differences of the DAE's own residual functions (so they
// linearise exactly what is simulated, limiters inactive at the point); g_y is exact (the
// reduced network admittance and the nonlinear loads' blocks). Participation factors follow
// Perez-Arriaga, Verghese & Schweppe (1982): p_ki = |w_ik v_ki|, normalised per mode to sum 1, with
// W = V^{-1} the left eigenvectors. Frequency f = |Im lambda| / 2pi (Hz); damping ratio zeta = -Re
// / |lambda|.
#pragma once

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

#include "gridshield/power/dae_jacobian.hpp"
#include "gridshield/power/dynamics/dae.hpp"
#include "gridshield/power/dynamics/dynamics_data.hpp"
#include "gridshield/power/dynamics/dynamics_model.hpp"

namespace gridshield::power {

/// One eigenvalue with its characteristics.
struct Mode {
  std::complex<double> lambda;  ///< eigenvalue, 1/s
  double freq_hz = 0.0;         ///< |Im lambda| / 2pi
  double damping_ratio = 0.0;   ///< -Re lambda / |lambda| (fraction; 1 for lambda = 0)
  /// Top participating states: (state index, normalised factor), largest first.
  std::vector<std::pair<Index, double>> participation;
};

/// Result of a linearisation.
struct SmallSignalResult {
  MatX a;                   ///< state matrix, n x n
  std::vector<Mode> modes;  ///< every eigenvalue, sorted by frequency then real part
  std::vector<std::string> state_names;
  /// Modes with 0.1 <= f <= 2.5 Hz (indices into `modes`), the electromechanical band.
  [[nodiscard]] std::vector<std::size_t> band(double f_lo_hz = 0.1, double f_hi_hz = 2.5) const {
    std::vector<std::size_t> out;
    for (std::size_t k = 0; k < modes.size(); ++k)
      if (modes[k].freq_hz >= f_lo_hz && modes[k].freq_hz <= f_hi_hz && modes[k].lambda.imag() > 0)
        out.push_back(k);
    return out;
  }
  /// Indices of eigenvalues with a real part above `tol` (1/s).
  [[nodiscard]] std::vector<std::size_t> unstable(double tol = 1e-6) const {
    std::vector<std::size_t> out;
    for (std::size_t k = 0; k < modes.size(); ++k)
      if (modes[k].lambda.real() > tol) out.push_back(k);
    return out;
  }
};

/// @brief The state matrix at (x, y) of `data` of `model` (y must satisfy g(x, y) = 0).
/// @param eps relative step.
inline MatX state_matrix(const dynamics::DynamicsModel& model, const dynamics::DynamicsData& data,
                         const VecX& x, const VecX& y, double eps = 1e-6) {
  const auto [fx, fy, gx, gy] = dae_jacobian(model, data, x, y, eps);
  const MatX gyinv_gx = gy.partialPivLu().solve(gx);
  return fx - fy * gyinv_gx;
}

/// @brief The state matrix at (x, y) of the DAE `sys` (y must satisfy g(x, y) = 0).
/// @param eps relative step.
inline MatX state_matrix(const dynamics::DaeSystem& sys, const VecX& x, const VecX& y,
                         double eps = 1e-6) {
  return state_matrix(sys.model(), sys.data(), x, y, eps);
}

/// @brief Linearise `data` of `model` at (x, y) and analyse.
/// @param top_k participating states kept per mode.
inline SmallSignalResult analyse_small_signal(const dynamics::DynamicsModel& model,
                                              const dynamics::DynamicsData& data, const VecX& x,
                                              const VecX& y, int top_k = 5) {
  SmallSignalResult r;
  r.a = state_matrix(model, data, x, y);
  r.state_names = model.state_names;
  Eigen::EigenSolver<MatX> es(r.a, true);
  const Eigen::VectorXcd lam = es.eigenvalues();
  const Eigen::MatrixXcd v = es.eigenvectors();
  const Eigen::MatrixXcd w = v.inverse();  // rows: left eigenvectors
  const Index n = r.a.rows();
  r.modes.resize(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) {
    Mode& m = r.modes[static_cast<std::size_t>(i)];
    m.lambda = lam[i];
    m.freq_hz = std::abs(lam[i].imag()) / (2.0 * std::numbers::pi);
    const double mag = std::abs(lam[i]);
    m.damping_ratio = mag > 1e-12 ? -lam[i].real() / mag : 1.0;
    std::vector<std::pair<Index, double>> p(static_cast<std::size_t>(n));
    double sum = 0.0;
    for (Index k = 0; k < n; ++k) {
      const double pk = std::abs(w(i, k) * v(k, i));
      p[static_cast<std::size_t>(k)] = {k, pk};
      sum += pk;
    }
    for (auto& e : p) e.second = sum > 0 ? e.second / sum : 0.0;
    std::partial_sort(p.begin(), p.begin() + std::min<Index>(top_k, n), p.end(),
                      [](const auto& a, const auto& b) { return a.second > b.second; });
    p.resize(static_cast<std::size_t>(std::min<Index>(top_k, n)));
    m.participation = std::move(p);
  }
  std::sort(r.modes.begin(), r.modes.end(), [](const Mode& a, const Mode& b) {
    if (a.freq_hz != b.freq_hz) return a.freq_hz < b.freq_hz;
    if (a.lambda.real() != b.lambda.real()) return a.lambda.real() < b.lambda.real();
    return a.lambda.imag() > b.lambda.imag();
  });
  return r;
}

/// @brief Linearise the DAE `sys` at (x, y) and analyse.
/// @param top_k participating states kept per mode.
inline SmallSignalResult analyse_small_signal(const dynamics::DaeSystem& sys, const VecX& x,
                                              const VecX& y, int top_k = 5) {
  return analyse_small_signal(sys.model(), sys.data(), x, y, top_k);
}

}  // namespace gridshield::power
