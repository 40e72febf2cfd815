// SPDX-License-Identifier: MIT
// Tests of control::solve_care and solve_lyapunov against analytic solutions and residuals.
#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <random>

#include "gridshield/control/care.hpp"
#include "gridshield/control/lyapunov.hpp"

using gridshield::ConfigError;
using gridshield::MatX;
using gridshield::control::solve_care;
using gridshield::control::solve_lyapunov;

namespace {
MatX mat1(double v) {
  return MatX::Constant(1, 1, v);
}

MatX random_matrix(std::mt19937_64& rng, int rows, int cols, double sd) {
  std::normal_distribution<double> nd(0.0, sd);
  MatX m(rows, cols);
  for (int j = 0; j < cols; ++j)
    for (int i = 0; i < rows; ++i) m(i, j) = nd(rng);
  return m;
}
}  // namespace

TEST_CASE("control::solve_care matches the analytic 1x1 solution") {
  // 2ap − p²b²/r + q = 0  ⇒  p = r (a + sqrt(a² + b² q / r)) / b²  (the positive root).
  const double cases[][4] = {{1.0, 1.0, 1.0, 1.0},
                             {-2.0, 0.5, 3.0, 0.2},
                             {0.0, 2.0, 1.0, 4.0},
                             {5.0, 1.0, 0.5, 1.0},
                             {-1.0, 3.0, 10.0, 0.01}};
  for (const auto& c : cases) {
    const double a = c[0], b = c[1], q = c[2], r = c[3];
    if (q == 0.0 && a < 0.0) continue;
    const double p_exact = r * (a + std::sqrt(a * a + b * b * q / r)) / (b * b);
    const auto sol = solve_care(mat1(a), mat1(b), mat1(q), mat1(r));
    CHECK(sol.p(0, 0) == doctest::Approx(p_exact).epsilon(1e-12));
    CHECK(sol.max_closed_loop_real < 0.0);
  }
}

TEST_CASE("control::solve_care matches the analytic 2x2 double-integrator solution") {
  // A = [0 1; 0 0], B = [0; 1], Q = I, R = 1:  P = [√3 1; 1 √3], K = [1 √3].
  MatX a(2, 2), b(2, 1);
  a << 0, 1, 0, 0;
  b << 0, 1;
  const auto sol = solve_care(a, b, MatX::Identity(2, 2), mat1(1.0));
  const double s3 = std::sqrt(3.0);
  CHECK(sol.p(0, 0) == doctest::Approx(s3).epsilon(1e-12));
  CHECK(sol.p(0, 1) == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(sol.p(1, 0) == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(sol.p(1, 1) == doctest::Approx(s3).epsilon(1e-12));

  // Scalar-weighted variant: Q = diag(q1, 0), R = r: P12 = sqrt(q1 r), P22 = sqrt(2 r P12),
  // P11 = P12 P22 / r (from the three scalar equations of the CARE).
  const double q1 = 4.0, r = 0.25;
  MatX q = MatX::Zero(2, 2);
  q(0, 0) = q1;
  const auto s2 = solve_care(a, b, q, mat1(r));
  const double p12 = std::sqrt(q1 * r), p22 = std::sqrt(2.0 * r * p12), p11 = p12 * p22 / r;
  CHECK(s2.p(0, 0) == doctest::Approx(p11).epsilon(1e-11));
  CHECK(s2.p(0, 1) == doctest::Approx(p12).epsilon(1e-11));
  CHECK(s2.p(1, 1) == doctest::Approx(p22).epsilon(1e-11));
}

TEST_CASE("control::solve_care: relative residual <= 1e-9 and stabilising on random systems") {
  std::mt19937_64 rng(20261213);
  for (int n : {3, 10, 25, 50, 75, 100}) {
    for (int trial = 0; trial < 2; ++trial) {
      // A single input steering many unstable modes gives ‖P‖ ~ 1e6 and a round-off floor
      // eps·‖P‖²‖G‖/‖Q‖ far above 1e-9, so the random systems use m = n/3 and n/2 inputs (‖P‖ up to
      // ~1e3).
      const int m = std::max(2, n / (trial == 0 ? 3 : 2));
      // Unstable in general: entries N(0, 1/n) give a spectrum in the unit disc, shifted by +0.3.
      MatX a = random_matrix(rng, n, n, 1.0 / std::sqrt(double(n)));
      a.diagonal().array() += 0.3;
      const MatX b = random_matrix(rng, n, m, 1.0);
      const MatX c = random_matrix(rng, n, n, 1.0 / std::sqrt(double(n)));
      const MatX q = c.transpose() * c + 0.1 * MatX::Identity(n, n);
      const MatX rh = random_matrix(rng, m, m, 0.3);
      const MatX r = rh * rh.transpose() + MatX::Identity(m, m);
      const auto sol = solve_care(a, b, q, r);
      const MatX g = b * r.llt().solve(b.transpose());
      const MatX res = a.transpose() * sol.p + sol.p * a - sol.p * g * sol.p + q;
      const double rel = res.norm() / q.norm();
      std::printf(
          "  CARE n=%3d m=%2d: rel residual %.2e, |P| %.2e, max Re(cl) %.3f, sign its %d, newton "
          "%d\n",
          n, m, rel, sol.p.norm(), sol.max_closed_loop_real, sol.sign_iterations,
          sol.newton_iterations);
      CHECK(rel <= 1e-9);
      Eigen::EigenSolver<MatX> es(a - g * sol.p, false);
      CHECK(es.eigenvalues().real().maxCoeff() < 0.0);
      CHECK((sol.p - sol.p.transpose()).norm() <= 1e-12 * sol.p.norm());
      Eigen::SelfAdjointEigenSolver<MatX> pe(sol.p);
      CHECK(pe.eigenvalues().minCoeff() > -1e-9 * sol.p.norm());
    }
  }
}

TEST_CASE("control::solve_care rejects non-stabilisable and non-detectable input") {
  MatX a(2, 2), b(2, 1);
  a << 1, 0, 0, -1;
  b << 0, 1;  // the unstable mode at +1 is not reachable
  CHECK_THROWS_AS(solve_care(a, b, MatX::Identity(2, 2), mat1(1.0)), ConfigError);
  CHECK_THROWS_WITH(solve_care(a, b, MatX::Identity(2, 2), mat1(1.0)),
                    doctest::Contains("is not stabilisable: mode λ = 1 + 0i"));
  MatX b2 = MatX::Identity(2, 2);
  MatX q = MatX::Zero(2, 2);
  q(1, 1) = 1.0;  // the unstable mode is not seen by Q
  CHECK_THROWS_WITH_AS(solve_care(a, b2, q, MatX::Identity(2, 2)),
                       doctest::Contains("is not detectable"), ConfigError);
  // A marginal (imaginary-axis) unobservable mode: undamped oscillator, Q = 0.
  MatX osc(2, 2);
  osc << 0, 1, -1, 0;
  CHECK_THROWS_AS(solve_care(osc, b2, MatX::Zero(2, 2), MatX::Identity(2, 2)), ConfigError);
  // Bad sizes, NaN, R not PD, Q not PSD.
  CHECK_THROWS_WITH_AS(solve_care(a, MatX::Ones(3, 1), MatX::Identity(2, 2), mat1(1.0)),
                       doctest::Contains("inconsistent sizes"), ConfigError);
  MatX an = a;
  an(0, 1) = std::nan("");
  CHECK_THROWS_WITH_AS(solve_care(an, b, MatX::Identity(2, 2), mat1(1.0)),
                       doctest::Contains("non-finite"), ConfigError);
  CHECK_THROWS_WITH_AS(solve_care(a, b, MatX::Identity(2, 2), mat1(-1.0)),
                       doctest::Contains("R is not positive definite"), ConfigError);
  CHECK_THROWS_WITH_AS(solve_care(a, b2, -MatX::Identity(2, 2), MatX::Identity(2, 2)),
                       doctest::Contains("Q is not positive semi-definite"), ConfigError);
}

TEST_CASE("control::solve_lyapunov solves FᵀX + XF = −C") {
  std::mt19937_64 rng(7);
  for (int n : {1, 4, 40}) {
    MatX f = random_matrix(rng, n, n, 1.0 / std::sqrt(double(n)));
    f.diagonal().array() -= 2.0;  // Hurwitz
    MatX c0 = random_matrix(rng, n, n, 1.0);
    const MatX c = c0 * c0.transpose();
    const MatX x = solve_lyapunov(f, c);
    CHECK((f.transpose() * x + x * f + c).norm() <= 1e-12 * c.norm() * n);
  }
  // 1×1: 2 f x = −c.
  CHECK(solve_lyapunov(mat1(-0.5), mat1(3.0))(0, 0) == doctest::Approx(3.0));
  MatX osc(2, 2);
  osc << 0, 1, -1, 0;
  CHECK_THROWS_AS(solve_lyapunov(osc, MatX::Identity(2, 2)), ConfigError);
}
