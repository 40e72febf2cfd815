// SPDX-License-Identifier: MIT
// Tests of control::BoxQpSolver against KKT conditions, brute-force active-set enumeration and
// closed forms.
#include <doctest/doctest.h>

#include <Eigen/LU>
#include <Eigen/QR>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "gridshield/control/box_qp.hpp"
#include "unit/control/box_qp_problems.hpp"

namespace box_qp_test {

using gridshield::ConfigError;
using gridshield::Index;
using gridshield::MatX;
using gridshield::VecX;
using gridshield::control::BoxQpOptions;
using gridshield::control::BoxQpResult;
using gridshield::control::BoxQpSolver;
using gridshield::control::BoxQpStatus;

double objective(const Problem& p, const VecX& z) {
  return 0.5 * z.dot(p.h * z) + p.g.dot(z);
}

/// Worst violations of the KKT conditions of the box QP at z, each relative to
/// s = max(1, ‖g‖∞, ‖H‖∞‖z‖∞), computed without the solver: μ_lo = max(∇f, 0) and
/// μ_hi = max(−∇f, 0) are the only multipliers that satisfy stationarity ∇f − μ_lo + μ_hi = 0
/// with μ ≥ 0; the conditions left are complementarity μ_lo(z − lo) = 0, μ_hi(hi − z) = 0 (a
/// missing bound has μ = 0) and feasibility; and on the variables strictly inside the box the
/// gradient itself must vanish.
struct KktReport {
  double infeasibility = 0.0;  ///< max(lo − z, z − hi, 0), absolute
  double complementarity = 0.0;
  double free_gradient = 0.0;  ///< max |∇f_i| over lo_i < z_i < hi_i
  double wrong_sign = 0.0;     ///< max over z_i = lo_i of −∇f_i and over z_i = hi_i of ∇f_i
};

KktReport kkt_report(const Problem& p, const VecX& z) {
  const VecX grad = p.h * z + p.g;
  const double h_inf = p.h.cwiseAbs().rowwise().sum().maxCoeff();
  const double s =
      std::max({1.0, p.g.lpNorm<Eigen::Infinity>(), h_inf * z.lpNorm<Eigen::Infinity>()});
  KktReport r;
  for (Index i = 0; i < z.size(); ++i) {
    r.infeasibility = std::max({r.infeasibility, p.lo[i] - z[i], z[i] - p.hi[i]});
    const double mu_lo = std::max(grad[i], 0.0), mu_hi = std::max(-grad[i], 0.0);
    // min(1, distance): the product for a finite distance, the multiplier itself for a
    // missing bound (distance +∞).
    const double c =
        std::max(mu_lo * std::min(1.0, z[i] - p.lo[i]), mu_hi * std::min(1.0, p.hi[i] - z[i]));
    r.complementarity = std::max(r.complementarity, c / s);
    const bool at_lo = z[i] == p.lo[i], at_hi = z[i] == p.hi[i];
    if (!at_lo && !at_hi) r.free_gradient = std::max(r.free_gradient, std::abs(grad[i]) / s);
    if (at_lo && !at_hi) r.wrong_sign = std::max(r.wrong_sign, -grad[i] / s);
    if (at_hi && !at_lo) r.wrong_sign = std::max(r.wrong_sign, grad[i] / s);
  }
  return r;
}

void check_kkt(const Problem& p, const VecX& z, double tol) {
  const KktReport r = kkt_report(p, z);
  CHECK(r.infeasibility == 0.0);
  CHECK(r.complementarity <= tol);
  CHECK(r.free_gradient <= tol);
  CHECK(r.wrong_sign <= tol);
}

/// The minimiser by enumeration of all 3ⁿ assignments (lower / free / upper): each fixes the
/// bounded variables, solves the free block's stationarity H_FF z_F = −(g_F + H_FB z_B) with a
/// full-pivot LU (not the solver's Cholesky), and is a candidate if z_F is inside the box.
/// The optimum is the minimiser of f over its own face, so it is the lowest candidate.
struct BruteForce {
  VecX z;
  double f = kInf;
  bool kkt_signs = false;  ///< the winner's multipliers have the right sign
};

BruteForce brute_force(const Problem& p) {
  const Index n = p.g.size();
  BruteForce best;
  std::vector<int> state(static_cast<std::size_t>(n), 0);  // 0 lower, 1 free, 2 upper
  long total = 1;
  for (Index i = 0; i < n; ++i) total *= 3;
  for (long code = 0; code < total; ++code) {
    long c = code;
    bool possible = true;
    VecX z = VecX::Zero(n);
    std::vector<Index> free_idx;
    for (Index i = 0; i < n; ++i) {
      state[i] = int(c % 3);
      c /= 3;
      if (state[i] == 0) z[i] = p.lo[i];
      if (state[i] == 2) z[i] = p.hi[i];
      if (state[i] != 1 && !std::isfinite(z[i])) possible = false;
      if (state[i] == 1) free_idx.push_back(i);
    }
    if (!possible) continue;
    const Index m = Index(free_idx.size());
    if (m > 0) {
      MatX hff(m, m);
      VecX rhs(m);
      for (Index a = 0; a < m; ++a) {
        rhs[a] = -p.g[free_idx[a]];
        for (Index j = 0; j < n; ++j)
          if (state[j] != 1) rhs[a] -= p.h(free_idx[a], j) * z[j];
        for (Index b = 0; b < m; ++b) hff(a, b) = p.h(free_idx[a], free_idx[b]);
      }
      const VecX zf = hff.fullPivLu().solve(rhs);
      for (Index a = 0; a < m; ++a) {
        const Index i = free_idx[a];
        if (zf[a] < p.lo[i] - 1e-12 || zf[a] > p.hi[i] + 1e-12) possible = false;
        z[i] = std::clamp(zf[a], p.lo[i], p.hi[i]);
      }
    }
    if (!possible) continue;
    const double f = objective(p, z);
    if (f < best.f) {
      best.f = f;
      best.z = z;
      const VecX grad = p.h * z + p.g;
      best.kkt_signs = true;
      for (Index i = 0; i < n; ++i) {
        if (state[i] == 0 && p.lo[i] != p.hi[i] && grad[i] < -1e-9) best.kkt_signs = false;
        if (state[i] == 2 && p.lo[i] != p.hi[i] && grad[i] > 1e-9) best.kkt_signs = false;
      }
    }
  }
  return best;
}

BoxQpResult solve_cold(BoxQpSolver& s, const Problem& p, VecX& z) {
  z = VecX::Zero(p.g.size());
  return s.solve(p.g, p.lo, p.hi, z);
}

}  // namespace box_qp_test

TEST_CASE("control::BoxQpSolver meets the KKT conditions on random problems, n = 5 to 300") {
  using namespace box_qp_test;
  std::mt19937_64 rng(20260301);
  for (Index n : {5, 20, 100, 300}) {
    // Trials 0-2: about half the bounds active (the free-block factor serves); 3: a few
    // (the Schur complement of H⁻¹ does).
    for (int trial = 0; trial < 4; ++trial) {
      const Problem p =
          random_problem(rng, n, trial == 2 ? 1e4 : 1e2, true, trial == 3 ? 6.0 : 1.5);
      BoxQpSolver solver(p.h);
      VecX z;
      const BoxQpResult r = solve_cold(solver, p, z);
      Index n_active = 0;
      for (Index i = 0; i < n; ++i) n_active += (z[i] == p.lo[i] || z[i] == p.hi[i]);
      std::printf(
          "  BoxQP n=%3d trial %d: %s, %2d its, %2d factorisations, kkt %.1e, %3d/%3d "
          "bounds active\n",
          int(n), trial, std::string(to_string(r.status)).c_str(), r.iterations, r.factorizations,
          r.kkt_residual, int(n_active), int(n));
      CHECK(r.status == BoxQpStatus::converged);
      CHECK(r.iterations <= 25);
      CHECK(n_active > 0);
      CHECK(n_active < n);
      check_kkt(p, z, 1e-9);
      // The residual the solver reports is the one of the z it returned.
      const VecX grad = p.h * z + p.g;
      const VecX proj = (z - grad).cwiseMax(p.lo).cwiseMin(p.hi);
      CHECK(r.kkt_residual == doctest::Approx((z - proj).lpNorm<Eigen::Infinity>()).epsilon(1e-6));
    }
  }
}

TEST_CASE("control::BoxQpSolver matches brute-force active-set enumeration for n <= 6") {
  using namespace box_qp_test;
  std::mt19937_64 rng(77);
  BoxQpOptions opt;
  opt.tol = 1e-13;
  int cases = 0;
  for (Index n = 1; n <= 6; ++n) {
    for (int trial = 0; trial < 12; ++trial) {
      const Problem p = random_problem(rng, n, trial % 3 == 0 ? 1e3 : 10.0);
      const BruteForce bf = brute_force(p);
      REQUIRE(std::isfinite(bf.f));
      CHECK(bf.kkt_signs);
      BoxQpSolver solver(p.h, opt);
      VecX z;
      const BoxQpResult r = solve_cold(solver, p, z);
      CHECK(r.status == BoxQpStatus::converged);
      const double err =
          (z - bf.z).lpNorm<Eigen::Infinity>() / (1.0 + bf.z.lpNorm<Eigen::Infinity>());
      INFO("n = ", n, ", trial ", trial, ", |z - z_bf| = ", err);
      CHECK(err <= 1e-10);
      CHECK(objective(p, z) <= bf.f + 1e-12 * (1.0 + std::abs(bf.f)));
      ++cases;
    }
  }
  CHECK(cases == 72);
}

TEST_CASE("control::BoxQpSolver without bounds returns H^-1(-g) in one Newton step") {
  using namespace box_qp_test;
  std::mt19937_64 rng(5);
  for (Index n : {1, 7, 60}) {
    Problem p;
    p.h = random_spd(rng, n, 1e3);
    p.g = VecX::NullaryExpr(n, [&] { return std::normal_distribution<double>(0.0, 3.0)(rng); });
    p.lo = VecX::Constant(n, -kInf);
    p.hi = VecX::Constant(n, kInf);
    const VecX z_ref = p.h.colPivHouseholderQr().solve(-p.g);
    BoxQpSolver solver(p.h);
    VecX z;
    const BoxQpResult r = solve_cold(solver, p, z);
    CHECK(r.status == BoxQpStatus::converged);
    CHECK(r.iterations == 1);
    CHECK(r.factorizations == 0);  // the factor of the whole H from set_hessian serves
    CHECK((z - z_ref).norm() <= 1e-11 * z_ref.norm());
    // Finite bounds that do not bind give the same answer.
    p.lo = z_ref.array() - 10.0;
    p.hi = z_ref.array() + 10.0;
    const BoxQpResult r2 = solve_cold(solver, p, z);
    CHECK(r2.status == BoxQpStatus::converged);
    CHECK((z - z_ref).norm() <= 1e-11 * z_ref.norm());
  }
}

TEST_CASE("control::BoxQpSolver finds a vertex where every bound is active") {
  using namespace box_qp_test;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.5, 2.0);
  for (Index n : {3, 40, 150}) {
    Problem p;
    p.h = random_spd(rng, n, 1e2);
    p.lo = VecX::NullaryExpr(n, [&] { return -u(rng); });
    p.hi = VecX::NullaryExpr(n, [&] { return u(rng); });
    // A vertex z* and a gradient there that points out of the box at every variable: by the
    // KKT conditions z* is the minimiser.
    VecX z_star(n), mu(n);
    for (Index i = 0; i < n; ++i) {
      const bool lower = std::bernoulli_distribution(0.5)(rng);
      z_star[i] = lower ? p.lo[i] : p.hi[i];
      mu[i] = lower ? u(rng) : -u(rng);
    }
    p.g = mu - p.h * z_star;
    BoxQpSolver solver(p.h);
    VecX z;
    const BoxQpResult r = solve_cold(solver, p, z);
    INFO("n = ", n, ", iterations ", r.iterations);
    CHECK(r.status == BoxQpStatus::converged);
    CHECK(z == z_star);  // bitwise: the solver returns bounds exactly
    CHECK(r.kkt_residual == 0.0);
    CHECK(r.iterations <= 12);
  }
}

TEST_CASE("control::BoxQpSolver solves problems with cond(H) = 1e8") {
  using namespace box_qp_test;
  std::mt19937_64 rng(99);
  for (Index n : {4, 6}) {
    for (int trial = 0; trial < 4; ++trial) {
      const Problem p = random_problem(rng, n, 1e8);
      const BruteForce bf = brute_force(p);
      BoxQpSolver solver(p.h);
      VecX z;
      const BoxQpResult r = solve_cold(solver, p, z);
      CHECK(r.status == BoxQpStatus::converged);
      CHECK(objective(p, z) <= bf.f + 1e-10 * (1.0 + std::abs(bf.f)));
      check_kkt(p, z, 1e-9);
    }
  }
  for (Index n : {50, 200}) {
    // The eigenvalues from 1e-8 to 1 (small H) and from 1 to 1e8 (large H): the stopping
    // rule is relative to ‖H‖∞‖z‖∞, so both converge. The small-H problems have wide boxes
    // (a few active bounds), so the Schur-complement path runs at cond 1e8 too.
    for (double s : {1e-8, 1.0}) {
      Problem p = random_problem(rng, n, 1e8, true, s == 1.0 ? 1.5 : 6.0);
      p.h *= s;
      p.g *= s;
      BoxQpSolver solver(p.h);
      VecX z;
      const BoxQpResult r = solve_cold(solver, p, z);
      std::printf(
          "  BoxQP cond 1e8 n=%3d eig(H) in [%.0e, %.0e]: %s, %d its, %d factorisations, "
          "kkt %.1e\n",
          int(n), s, 1e8 * s, std::string(to_string(r.status)).c_str(), r.iterations,
          r.factorizations, r.kkt_residual);
      CHECK(r.status == BoxQpStatus::converged);
      check_kkt(p, z, 1e-9);
    }
  }
}

TEST_CASE("control::BoxQpSolver warm-started at the solution takes at most one step") {
  using namespace box_qp_test;
  std::mt19937_64 rng(3);
  for (Index n : {10, 120}) {
    const Problem p = random_problem(rng, n, 1e3);
    BoxQpSolver solver(p.h);
    VecX z;
    REQUIRE(solve_cold(solver, p, z).status == BoxQpStatus::converged);
    const VecX z_star = z;
    const BoxQpResult r = solver.solve(p.g, p.lo, p.hi, z);
    CHECK(r.status == BoxQpStatus::converged);
    CHECK(r.iterations <= 1);
    CHECK(r.factorizations == 0);
    CHECK((z - z_star).lpNorm<Eigen::Infinity>() <=
          1e-12 * (1.0 + z_star.lpNorm<Eigen::Infinity>()));
    // An MPC step: g moves a little. From the old solution the active set is (nearly) the
    // same, so the kept free-block factor serves and few steps are needed.
    Problem q = p;
    q.g += 1e-3 * VecX::NullaryExpr(n, [&] { return std::normal_distribution<double>()(rng); });
    const BoxQpResult rw = solver.solve(q.g, q.lo, q.hi, z);
    VecX z_cold;
    const BoxQpResult rc = solve_cold(solver, q, z_cold);
    std::printf("  BoxQP n=%3d perturbed g: warm %d its / %d factorisations, cold %d its / %d\n",
                int(n), rw.iterations, rw.factorizations, rc.iterations, rc.factorizations);
    CHECK(rw.status == BoxQpStatus::converged);
    CHECK(rw.iterations <= 3);
    CHECK(rw.iterations <= rc.iterations);
    CHECK((z - z_cold).lpNorm<Eigen::Infinity>() <= 1e-8);
    check_kkt(q, z, 1e-9);
  }
  // A warm start outside the box is projected first.
  const Problem p = random_problem(rng, 8, 10.0);
  BoxQpSolver solver(p.h);
  VecX z_ref, z = VecX::Constant(8, 1e6);
  REQUIRE(solve_cold(solver, p, z_ref).status == BoxQpStatus::converged);
  CHECK(solver.solve(p.g, p.lo, p.hi, z).status == BoxQpStatus::converged);
  CHECK((z - z_ref).lpNorm<Eigen::Infinity>() <= 1e-9);
}

TEST_CASE("control::BoxQpSolver reports invalid_input and leaves z untouched") {
  using namespace box_qp_test;
  std::mt19937_64 rng(8);
  const Index n = 6;
  const Problem p = random_problem(rng, n, 10.0, false);
  BoxQpSolver solver(p.h);
  const VecX z0 = VecX::LinSpaced(n, -0.3, 0.4);
  auto check_invalid = [&](const VecX& g, const VecX& lo, const VecX& hi, VecX z) {
    const VecX before = z;
    BoxQpResult r;
    CHECK_NOTHROW(r = solver.solve(g, lo, hi, z));
    CHECK(r.status == BoxQpStatus::invalid_input);
    CHECK(r.iterations == 0);
    CHECK(std::isnan(r.kkt_residual));
    REQUIRE(z.size() == before.size());
    CHECK(std::memcmp(z.data(), before.data(), sizeof(double) * std::size_t(z.size())) == 0);
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  VecX g = p.g, lo = p.lo, hi = p.hi;
  SUBCASE("NaN in g") {
    g[2] = nan;
    check_invalid(g, lo, hi, z0);
  }
  SUBCASE("Inf in g") {
    g[0] = -kInf;
    check_invalid(g, lo, hi, z0);
  }
  SUBCASE("NaN bound") {
    lo[3] = nan;
    check_invalid(g, lo, hi, z0);
    lo = p.lo;
    hi[5] = nan;
    check_invalid(g, lo, hi, z0);
  }
  SUBCASE("lo > hi") {
    lo[1] = 1.0;
    hi[1] = 0.5;
    check_invalid(g, lo, hi, z0);
  }
  SUBCASE("lo = +inf or hi = -inf") {
    lo[4] = kInf;
    hi[4] = kInf;
    check_invalid(g, lo, hi, z0);
    lo = p.lo;
    hi = p.hi;
    lo[4] = -kInf;
    hi[4] = -kInf;
    check_invalid(g, lo, hi, z0);
  }
  SUBCASE("non-finite warm start") {
    VecX z = z0;
    z[1] = nan;
    check_invalid(g, lo, hi, z);
  }
  SUBCASE("wrong sizes") {
    check_invalid(VecX(g.head(n - 1)), lo, hi, z0);
    check_invalid(g, VecX(lo.head(n - 1)), hi, z0);
    check_invalid(g, lo, VecX::Constant(n + 1, 1.0), z0);
    check_invalid(g, lo, hi, VecX::Zero(n - 1));
  }
  SUBCASE("no Hessian set") {
    BoxQpSolver bare(n);
    VecX z = z0;
    const BoxQpResult r = bare.solve(g, lo, hi, z);
    CHECK(r.status == BoxQpStatus::invalid_input);
    CHECK(z == z0);
  }
  // The same solver still solves valid input afterwards.
  VecX z = z0;
  CHECK(solver.solve(p.g, p.lo, p.hi, z).status == BoxQpStatus::converged);
}

TEST_CASE("control::BoxQpSolver rejects bad options and Hessians at set-up") {
  using namespace box_qp_test;
  CHECK_THROWS_WITH_AS(BoxQpSolver(0), doctest::Contains("n must be >= 1, got 0"), ConfigError);
  BoxQpOptions o;
  o.tol = 0.0;
  CHECK_THROWS_WITH_AS(BoxQpSolver(3, o), doctest::Contains("BoxQpOptions.tol must be positive"),
                       ConfigError);
  o = {};
  o.max_iter = -1;
  CHECK_THROWS_WITH_AS(BoxQpSolver(3, o), doctest::Contains("BoxQpOptions.max_iter must be >= 0"),
                       ConfigError);
  o = {};
  o.tol = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH_AS(BoxQpSolver(3, o), doctest::Contains("BoxQpOptions.tol must be positive"),
                       ConfigError);
  o = {};
  o.max_iter = 0;  // allowed: only evaluates the residual
  CHECK_NOTHROW(BoxQpSolver(3, o));

  BoxQpSolver s(3);
  CHECK_FALSE(s.has_hessian());
  CHECK_THROWS_WITH_AS(s.set_hessian(MatX::Identity(4, 4)),
                       doctest::Contains("H is 4x4, expected 3x3"), ConfigError);
  MatX h = MatX::Identity(3, 3);
  h(1, 2) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH_AS(s.set_hessian(h), doctest::Contains("H(1, 2) is not finite"), ConfigError);
  h = MatX::Identity(3, 3);
  h(0, 2) = 0.1;
  CHECK_THROWS_WITH_AS(s.set_hessian(h), doctest::Contains("H is not symmetric"), ConfigError);
  h(2, 0) = 0.1;
  h(1, 1) = -1.0;
  CHECK_THROWS_WITH_AS(s.set_hessian(h), doctest::Contains("H is not positive definite"),
                       ConfigError);
  // A failed set_hessian leaves no Hessian behind (rather than half of one).
  CHECK_FALSE(s.has_hessian());
  h(1, 1) = 1.0;
  CHECK_NOTHROW(s.set_hessian(h));
  CHECK(s.has_hessian());
  // set_hessian(hessian()) is safe (the argument aliases the stored matrix).
  CHECK_NOTHROW(s.set_hessian(s.hessian()));
  CHECK(s.hessian() == h);
}
