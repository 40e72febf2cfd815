// SPDX-License-Identifier: MIT
// eval::matrix_pencil: damped modes (frequency, damping ratio, energy) of sampled ring-down
// signals by the total-least-squares matrix pencil method, several channels sharing the poles.
//
// Method (Hua & Sarkar, IEEE Trans. ASSP 38(5), 1990; multi-channel form as in power-system
// ring-down analysis): for each channel c with N samples y_c[0..N-1] (spacing dt) build the
// Hankel matrix Y_c (N-L) x (L+1), row i = y_c[i..i+L], L = pencil parameter (N/3 by default);
// stack the channels vertically, take the SVD Y = U S V^T, keep the M right singular vectors
// whose singular values exceed `sv_rel_tol * s_max` (M <= max_order); V1 / V2 = those vectors
// without their last / first row; the poles are the eigenvalues z_i of pinv(V1) V2. Then
// lambda_i = ln(z_i)/dt (1/s), f_i = |Im lambda_i|/2pi (Hz), zeta_i = -Re lambda_i/|lambda_i|,
// and the complex amplitudes h_ic by least squares on the Vandermonde matrix z_i^k.
// Energy of a mode: sum_c |h_ic|^2 sum_k |z_i|^{2k} (in the channels' squared units; a conjugate
// pair is reported once, at Im lambda >= 0, with the energy of both members).
// Valid for 0 < f < 1/(2 dt) (Nyquist); this is an analysis tool (allocates), not hot path.
#pragma once

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"

namespace gridshield::eval {

/// One fitted mode (Im lambda >= 0 representative of a conjugate pair).
struct PencilMode {
  std::complex<double> z;       ///< discrete pole (per sample)
  std::complex<double> lambda;  ///< continuous eigenvalue ln(z)/dt, 1/s
  double freq_hz = 0.0;         ///< |Im lambda| / 2pi, Hz
  double damping_ratio = 1.0;   ///< -Re lambda / |lambda| (fraction)
  double energy = 0.0;          ///< sum over channels and samples of the mode's squared signal
};

/// Result of a fit.
struct PencilFit {
  std::vector<PencilMode> modes;   ///< sorted by energy, largest first
  int order = 0;                   ///< model order M (poles, conjugates counted separately)
  double relative_residual = 0.0;  ///< ||Y - fit||_F / ||Y||_F over all channels and samples
  /// @brief The most energetic mode with f_lo <= f <= f_hi, or nullptr.
  [[nodiscard]] const PencilMode* dominant(double f_lo_hz, double f_hi_hz) const noexcept {
    for (const auto& m : modes)
      if (m.freq_hz >= f_lo_hz && m.freq_hz <= f_hi_hz) return &m;
    return nullptr;
  }
};

/// Options of the fit.
struct PencilOptions {
  int max_order = 40;        ///< at most this many poles
  double sv_rel_tol = 1e-3;  ///< keep singular values above this fraction of the largest
  int pencil = 0;            ///< L; 0 = N/3
};

/// @brief Fit damped exponentials to `signals` (N samples x C channels, spacing `dt_s`).
/// @throws ConfigError when N < 8, dt_s <= 0, or a sample is not finite.
inline PencilFit matrix_pencil(const Eigen::Ref<const MatX>& signals, double dt_s,
                               const PencilOptions& opt = {}) {
  const Index n = signals.rows(), nc = signals.cols();
  if (n < 8 || nc < 1) throw ConfigError("matrix_pencil: need at least 8 samples and 1 channel");
  if (!(dt_s > 0)) throw ConfigError("matrix_pencil: dt_s must be > 0");
  if (!signals.allFinite()) throw ConfigError("matrix_pencil: a sample is not finite");
  const Index l = opt.pencil > 0 ? std::min<Index>(opt.pencil, n - 2) : std::max<Index>(2, n / 3);
  const Index rows = n - l;
  MatX y(rows * nc, l + 1);
  for (Index c = 0; c < nc; ++c)
    for (Index i = 0; i < rows; ++i)
      y.row(c * rows + i) = signals.col(c).segment(i, l + 1).transpose();
  Eigen::BDCSVD<MatX> svd(y, Eigen::ComputeThinV);
  const VecX& s = svd.singularValues();
  PencilFit fit;
  if (s.size() == 0 || !(s[0] > 0)) return fit;  // all-zero signal: no modes
  Index m = 0;
  while (m < s.size() && m < opt.max_order && m < l && s[m] > opt.sv_rel_tol * s[0]) ++m;
  if (m == 0) return fit;
  const MatX v = svd.matrixV().leftCols(m);
  const MatX v1 = v.topRows(l), v2 = v.bottomRows(l);
  // pinv(V1) V2 via least squares (V1 has full column rank m <= l)
  const MatX zmat = v1.colPivHouseholderQr().solve(v2);
  Eigen::EigenSolver<MatX> es(zmat, false);
  const Eigen::VectorXcd z = es.eigenvalues();
  fit.order = static_cast<int>(m);
  // amplitudes: Vandermonde least squares per channel
  Eigen::MatrixXcd vand(n, m);
  for (Index i = 0; i < m; ++i) {
    std::complex<double> p(1.0, 0.0);
    for (Index k = 0; k < n; ++k) {
      vand(k, i) = p;
      p *= z[i];
    }
  }
  const Eigen::MatrixXcd h = vand.colPivHouseholderQr().solve(signals.cast<std::complex<double>>());
  const Eigen::MatrixXcd recon = vand * h;
  const double ynorm = signals.norm();
  fit.relative_residual = ynorm > 0 ? (recon.real() - signals).norm() / ynorm : 0.0;
  for (Index i = 0; i < m; ++i) {
    if (z[i].imag() < -1e-12) continue;  // the conjugate's representative is the one above
    if (std::abs(z[i]) < 1e-300) continue;
    PencilMode md;
    md.z = z[i];
    md.lambda = std::log(z[i]) / dt_s;
    md.freq_hz = std::abs(md.lambda.imag()) / (2.0 * std::numbers::pi);
    const double mag = std::abs(md.lambda);
    md.damping_ratio = mag > 1e-12 ? -md.lambda.real() / mag : 1.0;
    const double r2 = std::norm(z[i]);
    const double geo = std::abs(r2 - 1.0) < 1e-12
                           ? static_cast<double>(n)
                           : (1.0 - std::pow(r2, static_cast<double>(n))) / (1.0 - r2);
    const double pair = z[i].imag() > 1e-12 ? 2.0 : 1.0;  // a pair carries twice the energy
    md.energy = pair * h.row(i).squaredNorm() * geo;
    fit.modes.push_back(md);
  }
  std::sort(fit.modes.begin(), fit.modes.end(),
            [](const PencilMode& a, const PencilMode& b) { return a.energy > b.energy; });
  return fit;
}

}  // namespace gridshield::eval
