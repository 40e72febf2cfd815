// SPDX-License-Identifier: MIT
// Continuous algebraic Riccati equation: Hamiltonian matrix-sign iteration + Newton–Kleinman.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>
#include <string>

#include "gridshield/control/lyapunov.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"

namespace gridshield::control {

/// @brief Tolerances and iteration caps of `solve_care`.
struct CareOptions {
  /// Matrix-sign iteration stops when ‖Z_{k+1} − Z_k‖₁ ≤ sign_tol · ‖Z_{k+1}‖₁.
  double sign_tol = 1e-13;
  int max_sign_iterations = 100;
  /// Newton–Kleinman refinement steps after the sign solve (each one Lyapunov solve); stops
  /// early once the relative residual stops decreasing.
  int max_newton_iterations = 6;
  /// Relative tolerance of the PBH rank tests (stabilisability / detectability): a mode λ
  /// with Re λ ≥ −mode_tol·‖A‖ fails if the last pivot |R_nn| of a
  /// column-pivoted QR of [A − λI, B]ᴴ (≈ σ_min) is ≤ rank_tol · ‖[A B]‖_F.
  double rank_tol = 1e-9;
  double mode_tol = 1e-10;
  /// Relative residual above which the result is refused (ConvergenceError).
  double accept_residual = 1e-6;
};

/// @brief The stabilising solution of the CARE and how it was obtained.
struct CareSolution {
  MatX p;                    ///< n×n symmetric positive semi-definite solution
  double relative_residual;  ///< ‖AᵀP + PA − PBR⁻¹BᵀP + Q‖_F / ‖Q‖_F (‖·‖ of 1 if Q = 0)
  double max_closed_loop_real;  ///< max Re λ(A − BR⁻¹BᵀP), < 0 for a stabilising P (1/s)
  int sign_iterations;          ///< matrix-sign iterations used
  int newton_iterations;        ///< Newton–Kleinman refinement steps used
};

namespace detail {

inline std::string format_complex(std::complex<double> z) {
  std::ostringstream os;
  os.precision(6);
  os << z.real() << (z.imag() < 0 ? " - " : " + ") << std::abs(z.imag()) << "i";
  return os.str();
}

/// Relative Frobenius residual of the CARE for P (G = B R⁻¹ Bᵀ).
inline double care_residual(const MatX& a, const MatX& g, const MatX& q, const MatX& p) {
  const MatX res = a.transpose() * p + p * a - p * g * p + q;
  const double qn = q.norm();
  return res.norm() / (qn > 0.0 ? qn : 1.0);
}

/// PBH test: throws ConfigError naming the first non-stabilisable (`controllable` = true, test
/// [A − λI, B]) or non-detectable (`controllable` = false, test [A − λI; C]) mode.
inline void check_pbh(const MatX& a, const MatX& bc, bool controllable, const CareOptions& opt) {
  const Index n = a.rows();
  Eigen::EigenSolver<MatX> es(a, false);
  if (es.info() != Eigen::Success) {
    throw ConfigError("solve_care: the eigenvalues of A could not be computed");
  }
  const double a_norm = std::max(1.0, a.norm());
  const double ref = std::max(1.0, std::sqrt(a.squaredNorm() + bc.squaredNorm()));
  using MatC = Eigen::MatrixXcd;
  for (Index i = 0; i < n; ++i) {
    const std::complex<double> lambda = es.eigenvalues()(i);
    if (lambda.real() < -opt.mode_tol * a_norm) continue;  // stable modes need no test
    MatC m;
    if (controllable) {
      m.resize(n, n + bc.cols());
      m.leftCols(n) = a.cast<std::complex<double>>();
      m.leftCols(n).diagonal().array() -= lambda;
      m.rightCols(bc.cols()) = bc.cast<std::complex<double>>();
    } else {
      m.resize(n + bc.rows(), n);
      m.topRows(n) = a.cast<std::complex<double>>();
      m.topRows(n).diagonal().array() -= lambda;
      m.bottomRows(bc.rows()) = bc.cast<std::complex<double>>();
    }
    // Rank-revealing QR (column pivoting) of the tall form: the last |R_ii| estimates
    // σ_min to within a modest factor at O(n²(n+m)) cost, where an SVD of every unstable
    // mode's matrix would dominate the whole solve.
    const MatC tall = controllable ? MatC(m.adjoint()) : m;
    Eigen::ColPivHouseholderQR<MatC> qr(tall);
    const double smin = std::abs(qr.matrixQR()(n - 1, n - 1));
    if (smin <= opt.rank_tol * ref) {
      throw ConfigError(std::string("solve_care: (A, ") + (controllable ? "B" : "Q") + ") is not " +
                        (controllable ? "stabilisable" : "detectable") +
                        ": mode λ = " + format_complex(lambda) + " (mode " + std::to_string(i) +
                        ") is " + (controllable ? "uncontrollable" : "unobservable") +
                        " and not asymptotically stable (PBH |R_nn| = " + std::to_string(smin) +
                        ")");
    }
  }
}

/// Osborne / Parlett–Reinsch balancing: powers of two d (exact in floating point) such that
/// D⁻¹ M D, D = diag(d), has comparable row and column 1-norms (off-diagonal part).
inline VecX balance_diagonal(const MatX& m) {
  const Index n = m.rows();
  VecX d = VecX::Ones(n);
  MatX w = m.cwiseAbs();
  w.diagonal().setZero();
  for (int sweep = 0; sweep < 50; ++sweep) {
    bool done = true;
    for (Index i = 0; i < n; ++i) {
      const double c = w.col(i).sum(), r = w.row(i).sum();
      if (c == 0.0 || r == 0.0) continue;
      double f = 1.0;
      const double s = c + r;
      double cc = c, rr = r;
      while (cc < rr / 2.0) {
        cc *= 2.0;
        rr /= 2.0;
        f *= 2.0;
      }
      while (cc >= rr * 2.0) {
        cc /= 2.0;
        rr *= 2.0;
        f /= 2.0;
      }
      if ((cc + rr) < 0.95 * s) {
        done = false;
        d[i] *= f;
        w.row(i) /= f;
        w.col(i) *= f;
      }
    }
    if (done) break;
  }
  return d;
}

}  // namespace detail

/// @brief Solves AᵀP + PA − P B R⁻¹ Bᵀ P + Q = 0 for the stabilising solution P.
///
/// Method (all in the library; Eigen has no CARE):
///  1. checks: sizes, finiteness, R symmetric positive definite (Cholesky), Q symmetric
///     positive semi-definite, (A, B) stabilisable and (A, Q^{1/2}) detectable by the PBH
///     rank test on every mode with Re λ ≥ 0;
///  2. Hamiltonian H = [A, −G; −Q, −Aᵀ], G = B R⁻¹ Bᵀ; matrix-sign iteration
///     Z ← (Z/c + c Z⁻¹)/2 with determinant scaling c = |det Z|^{1/2n} (Byers 1987), which
///     converges quadratically to W = sign(H);
///  3. P from the stable invariant subspace: [W₁₂; W₂₂ + I] P = −[W₁₁ + I; W₂₁] (least squares
///     by column-pivoting QR), symmetrised;
///  4. Newton–Kleinman refinement in residual form: (A − GP)ᵀ ΔP + ΔP (A − GP) = −Res(P),
///     P ← P + ΔP, while the residual decreases (restores full accuracy lost in step 3).
/// @param[in] a  n×n state matrix
/// @param[in] b  n×m input matrix
/// @param[in] q  n×n state weight, symmetric PSD
/// @param[in] r  m×m input weight, symmetric PD
/// @throws ConfigError on bad sizes, NaN/Inf, R not PD, Q not PSD, a non-stabilisable or
///         non-detectable pair (the message names the offending mode);
///         ConvergenceError if the sign iteration does not converge or the result is not
///         stabilising or its residual exceeds `opt.accept_residual`.
/// @note Set-up time only (allocates). O(n³) per iteration.
inline CareSolution solve_care(const Eigen::Ref<const MatX>& a, const Eigen::Ref<const MatX>& b,
                               const Eigen::Ref<const MatX>& q, const Eigen::Ref<const MatX>& r,
                               const CareOptions& opt = {}) {
  const Index n = a.rows();
  const Index m = b.cols();
  auto dims = [](const char* name, const Eigen::Ref<const MatX>& x) {
    return std::string(name) + " is " + std::to_string(x.rows()) + "x" + std::to_string(x.cols());
  };
  if (n == 0 || a.cols() != n || b.rows() != n || m == 0 || q.rows() != n || q.cols() != n ||
      r.rows() != m || r.cols() != m) {
    throw ConfigError("solve_care: inconsistent sizes: " + dims("A", a) + ", " + dims("B", b) +
                      ", " + dims("Q", q) + ", " + dims("R", r) +
                      "; expected A n x n, B n x m, Q n x n, R m x m");
  }
  if (!a.allFinite() || !b.allFinite() || !q.allFinite() || !r.allFinite()) {
    throw ConfigError("solve_care: A, B, Q or R has a non-finite entry");
  }
  const double sym_tol = 1e-12;
  if ((q - q.transpose()).norm() > sym_tol * std::max(1.0, q.norm())) {
    throw ConfigError("solve_care: Q is not symmetric");
  }
  if ((r - r.transpose()).norm() > sym_tol * std::max(1.0, r.norm())) {
    throw ConfigError("solve_care: R is not symmetric");
  }
  Eigen::LLT<MatX> r_llt(r);
  if (r_llt.info() != Eigen::Success) {
    throw ConfigError("solve_care: R is not positive definite");
  }
  Eigen::SelfAdjointEigenSolver<MatX> q_es(q);
  const double q_min = q_es.eigenvalues().minCoeff();
  if (q_min < -1e-12 * std::max(1.0, q.norm())) {
    throw ConfigError("solve_care: Q is not positive semi-definite (smallest eigenvalue " +
                      std::to_string(q_min) + ")");
  }
  detail::check_pbh(a, b, true, opt);
  const MatX q_half = q_es.eigenvectors() *
                      q_es.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal() *
                      q_es.eigenvectors().transpose();
  detail::check_pbh(a, q_half, false, opt);

  const MatX g_orig = b * r_llt.solve(b.transpose());  // n×n, B R⁻¹ Bᵀ

  // State scaling x = T x̃, T = diag(t) from balancing |A| + |G| + |Q|: physical units make
  // A, G and Q differ by many orders of magnitude (MW·s next to p.u. speed), which stalls the
  // sign iteration and the Lyapunov solves. Ã = T⁻¹AT, G̃ = T⁻¹GT⁻¹, Q̃ = TQT, P = T⁻¹P̃T⁻¹.
  const VecX t = detail::balance_diagonal(a.cwiseAbs() + g_orig.cwiseAbs() + q.cwiseAbs());
  const VecX ti = t.cwiseInverse();
  const MatX as = ti.asDiagonal() * a * t.asDiagonal();
  const MatX g = ti.asDiagonal() * g_orig * ti.asDiagonal();
  const MatX qs = t.asDiagonal() * q * t.asDiagonal();

  // Hamiltonian and its matrix sign.
  MatX z(2 * n, 2 * n);
  z << as, -g, -qs, -as.transpose();
  MatX z_next(2 * n, 2 * n);
  int it = 0;
  bool converged = false;
  bool scale = true;
  double prev_change = std::numeric_limits<double>::infinity();
  for (; it < opt.max_sign_iterations; ++it) {
    Eigen::PartialPivLU<MatX> lu(z);
    double log_abs_det = 0.0;
    const auto& lu_m = lu.matrixLU();
    for (Index i = 0; i < 2 * n; ++i) log_abs_det += std::log(std::abs(lu_m(i, i)));
    if (!std::isfinite(log_abs_det)) {
      throw ConvergenceError(
          "solve_care: the Hamiltonian iterate became singular: H has eigenvalues on (or "
          "numerically at) the imaginary axis");
    }
    const double c = scale ? std::exp(-log_abs_det / static_cast<double>(2 * n)) : 1.0;
    z_next = 0.5 * (c * z + lu.inverse() / c);
    const double change = (z_next - z).lpNorm<1>();
    const double size = z_next.lpNorm<1>();
    z.swap(z_next);
    // Converged; or stagnating at round-off level (the change stops decreasing), which the
    // Newton refinement below then polishes.
    if (change <= opt.sign_tol * size || (change <= 1e-7 * size && change >= prev_change)) {
      converged = true;
      ++it;
      break;
    }
    prev_change = change;
    // Scaling only helps far from convergence; near it, it can stall the quadratic phase.
    if (change <= 1e-2 * size) scale = false;
  }
  if (!converged) {
    throw ConvergenceError(
        "solve_care: the Hamiltonian matrix-sign iteration did not converge in " +
        std::to_string(opt.max_sign_iterations) +
        " iterations (eigenvalues near the imaginary axis?)");
  }
  MatX lhs(2 * n, n);
  MatX rhs(2 * n, n);
  lhs << z.topRightCorner(n, n), z.bottomRightCorner(n, n) + MatX::Identity(n, n);
  rhs << z.topLeftCorner(n, n) + MatX::Identity(n, n), z.bottomLeftCorner(n, n);
  MatX ps = lhs.colPivHouseholderQr().solve(-rhs);
  ps = 0.5 * (ps + ps.transpose());

  // Newton–Kleinman refinement in the scaled coordinates; the residual that decides is the
  // one of the original equation.
  auto unscale = [&](const MatX& x) -> MatX { return ti.asDiagonal() * x * ti.asDiagonal(); };
  MatX p = unscale(ps);
  double res = detail::care_residual(a, g_orig, q, p);
  int newton = 0;
  for (; newton < opt.max_newton_iterations && std::isfinite(res); ++newton) {
    if (res < 1e-15) break;
    const MatX acl = as - g * ps;
    const MatX r_p = as.transpose() * ps + ps * as - ps * g * ps + qs;
    MatX dp;
    try {
      dp = solve_lyapunov(acl, r_p);
    } catch (const ConfigError&) {
      break;  // closed loop not Hurwitz yet: keep the sign solution, checked below
    }
    const MatX ps_new = ps + dp;
    const MatX p_new = unscale(ps_new);
    const double res_new = detail::care_residual(a, g_orig, q, p_new);
    if (!(res_new < res)) break;
    ps = ps_new;
    p = p_new;
    res = res_new;
  }
  const MatX& g_check = g_orig;
  Eigen::EigenSolver<MatX> cl(a - g_check * p, false);
  const double max_re = cl.eigenvalues().real().maxCoeff();
  if (!(max_re < 0.0)) {
    throw ConvergenceError("solve_care: the solution is not stabilising (max Re λ(A − BK) = " +
                           std::to_string(max_re) + ")");
  }
  if (!(res <= opt.accept_residual)) {
    throw ConvergenceError("solve_care: relative residual " + std::to_string(res) +
                           " exceeds the acceptance limit " + std::to_string(opt.accept_residual));
  }
  return CareSolution{std::move(p), res, max_re, it, newton};
}

}  // namespace gridshield::control
