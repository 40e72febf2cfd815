// SPDX-License-Identifier: MIT
// Continuous Lyapunov equation FᵀX + XF = −C by complex Schur (Bartels–Stewart).
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <complex>
#include <string>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"

namespace gridshield::control {

/// @brief Solves the continuous Lyapunov equation Fᵀ X + X F = −C for X.
///
/// Method: complex Schur form of M = Fᵀ = U T Uᴴ (Eigen's ComplexSchur), then the triangular
/// Sylvester equation T Y + Y Tᴴ = −Uᴴ C U column by column from the last one
/// (Bartels–Stewart), X = Re(U Y Uᴴ). O(n³). Unique solution iff λ_i(F) + conj(λ_j(F)) ≠ 0
/// for all i, j — always true for a Hurwitz F.
/// @param[in] f  n×n real matrix (any units; typically a closed-loop A − BK, 1/s)
/// @param[in] c  n×n real symmetric right-hand side
/// @return X, n×n, symmetrised ((X + Xᵀ)/2 to remove round-off asymmetry)
/// @throws ConfigError on non-square or mismatched sizes, non-finite input, or a (near)
///         singular equation (λ_i + conj(λ_j) ≈ 0, e.g. F with eigenvalues on the imaginary axis).
/// @note Set-up time only (allocates).
inline MatX solve_lyapunov(const Eigen::Ref<const MatX>& f, const Eigen::Ref<const MatX>& c) {
  const Index n = f.rows();
  if (f.cols() != n || c.rows() != n || c.cols() != n || n == 0) {
    throw ConfigError("solve_lyapunov: F is " + std::to_string(f.rows()) + "x" +
                      std::to_string(f.cols()) + ", C is " + std::to_string(c.rows()) + "x" +
                      std::to_string(c.cols()) + "; expected two non-empty n x n matrices");
  }
  if (!f.allFinite() || !c.allFinite()) {
    throw ConfigError("solve_lyapunov: F or C has a non-finite entry");
  }
  using Cplx = std::complex<double>;
  using MatC = Eigen::MatrixXcd;
  const MatX m = f.transpose();
  Eigen::ComplexSchur<MatX> schur(m);
  if (schur.info() != Eigen::Success) {
    throw ConfigError("solve_lyapunov: the Schur decomposition of F did not converge");
  }
  const MatC& u = schur.matrixU();
  const MatC& t = schur.matrixT();
  const MatC ct = -(u.adjoint() * c.cast<Cplx>() * u);
  MatC y = MatC::Zero(n, n);
  Eigen::VectorXcd rhs(n);
  MatC shifted(n, n);
  const double scale = std::max(1.0, t.cwiseAbs().maxCoeff());
  for (Index j = n - 1; j >= 0; --j) {
    rhs = ct.col(j);
    for (Index k = j + 1; k < n; ++k) rhs -= y.col(k) * std::conj(t(j, k));
    shifted = t;
    const Cplx shift = std::conj(t(j, j));
    for (Index i = 0; i < n; ++i) {
      shifted(i, i) += shift;
      if (std::abs(shifted(i, i)) <= 1e-14 * scale) {
        throw ConfigError(
            "solve_lyapunov: singular equation: eigenvalues of F with λ_i + conj(λ_j) ≈ 0 "
            "(F must have no eigenvalues symmetric about the imaginary axis)");
      }
    }
    y.col(j) = shifted.triangularView<Eigen::Upper>().solve(rhs);
  }
  const MatX x = (u * y * u.adjoint()).real();
  return 0.5 * (x + x.transpose());
}

}  // namespace gridshield::control
