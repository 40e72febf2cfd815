// SPDX-License-Identifier: MIT
// Tests of power::detail::FixedPatternLu and power::JacobianLu (no-pivot LU with fallback).
#include <doctest/doctest.h>

#include <random>

#include <Eigen/Dense>

#include "gridshield/npcc/case.hpp"
#include "gridshield/power/powerflow.hpp"

using namespace gridshield;
using namespace gridshield::power;

TEST_CASE(
    "power::detail::FixedPatternLu solves a sparse diagonally dominant system like a dense LU") {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int n = 60;
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i) t.emplace_back(i, i, 10.0 + u(rng));
  for (int k = 0; k < 150; ++k) {
    const int i = static_cast<int>(rng() % n), j = static_cast<int>(rng() % n);
    if (i == j) continue;
    t.emplace_back(i, j, u(rng));
    t.emplace_back(j, i, u(rng));  // structurally symmetric, numerically not
  }
  Eigen::SparseMatrix<double> a(n, n);
  a.setFromTriplets(t.begin(), t.end());
  a.makeCompressed();
  detail::FixedPatternLu lu;
  lu.analyze(a);
  REQUIRE(lu.factorize(a));
  const VecX b = VecX::LinSpaced(n, -1.0, 2.0);
  VecX x = b;
  lu.solve_in_place(x.data());
  const VecX ref = MatX(a).partialPivLu().solve(b);
  CHECK((x - ref).cwiseAbs().maxCoeff() < 1e-12);
  // new values on the same pattern
  for (Index k = 0; k < a.nonZeros(); ++k) a.valuePtr()[k] *= 1.0 + 0.1 * u(rng);
  REQUIRE(lu.factorize(a));
  x = b;
  lu.solve_in_place(x.data());
  CHECK((x - MatX(a).partialPivLu().solve(b)).cwiseAbs().maxCoeff() < 1e-12);
}

TEST_CASE("power::JacobianLu falls back to pivoting SparseLU on a zero pivot") {
  Eigen::SparseMatrix<double> a(3, 3);
  std::vector<Eigen::Triplet<double>> t{
      {0, 0, 0.0}, {0, 1, 1.0}, {1, 0, 1.0}, {1, 1, 0.0}, {2, 2, 2.0}};
  a.setFromTriplets(t.begin(), t.end());
  a.makeCompressed();
  JacobianLu lu;
  lu.analyze(a);
  REQUIRE(lu.factorize(a));
  CHECK(lu.use_fallback);
  VecX x(3);
  x << 3.0, 4.0, 6.0;
  lu.solve(x);
  CHECK(x[0] == doctest::Approx(4.0));
  CHECK(x[1] == doctest::Approx(3.0));
  CHECK(x[2] == doctest::Approx(3.0));
}

TEST_CASE("power::solve_power_flow on NPCC needs no pivoting fallback") {
  const Network net = npcc140_network();
  PowerFlowData d(net);
  PowerFlowOptions o;
  o.flat_start = true;
  REQUIRE(solve_power_flow(net, d, o).converged);
  CHECK(d.lu.fallbacks == 0);
  CHECK(d.lu.fixed.nonzeros() < 3 * static_cast<std::size_t>(d.jac.nonZeros()));  // little fill
}
