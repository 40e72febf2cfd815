// SPDX-License-Identifier: MIT
// control::nelder_mead against functions whose minimum is known.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>

#include "gridshield/control/nelder_mead.hpp"

using gridshield::VecX;
using gridshield::control::nelder_mead;
using gridshield::control::NelderMeadOptions;

TEST_CASE("control::nelder_mead finds the Rosenbrock minimum (1, 1)") {
  auto rosen = [](const VecX& x) {
    return 100.0 * std::pow(x[1] - x[0] * x[0], 2) + std::pow(1.0 - x[0], 2);
  };
  VecX x0(2);
  x0 << -1.2, 1.0;
  NelderMeadOptions o;
  o.max_evaluations = 2000;
  o.f_tol = 1e-12;
  o.x_tol = 1e-8;
  const auto r = nelder_mead(rosen, x0, VecX::Constant(2, 0.5), o);
  CHECK(r.converged);
  CHECK(r.x[0] == doctest::Approx(1.0).epsilon(1e-5));
  CHECK(r.x[1] == doctest::Approx(1.0).epsilon(1e-5));
  CHECK(r.f < 1e-10);
  CHECK(r.evaluations <= 2000);
}

TEST_CASE("control::nelder_mead: a quadratic in 3-D, +inf outside a box, the budget is kept") {
  auto f = [](const VecX& x) {
    if (x[2] > 2.0) return std::numeric_limits<double>::infinity();  // infeasible region
    return std::pow(x[0] - 3.0, 2) + 2.0 * std::pow(x[1] + 1.0, 2) + std::pow(x[2] - 1.5, 2);
  };
  VecX x0 = VecX::Zero(3);
  int seen = 0;
  const auto r = nelder_mead(f, x0, VecX::Constant(3, 1.0), {400, 1e-12, 1e-7},
                             [&](const VecX&, double) { ++seen; });
  CHECK(r.converged);
  CHECK(seen == r.evaluations);
  CHECK(r.x[0] == doctest::Approx(3.0).epsilon(1e-5));
  CHECK(r.x[1] == doctest::Approx(-1.0).epsilon(1e-5));
  CHECK(r.x[2] == doctest::Approx(1.5).epsilon(1e-5));
  const auto capped = nelder_mead(f, x0, VecX::Constant(3, 1.0), {20, 1e-12, 1e-12});
  CHECK_FALSE(capped.converged);
  CHECK(capped.evaluations <= 20 + 3);  // a shrink may finish its n evaluations
  CHECK_THROWS_AS(nelder_mead(f, VecX(), VecX()), gridshield::ConfigError);
}
