// SPDX-License-Identifier: MIT
// Random box-constrained QPs for the tests of control::BoxQpSolver (tests/unit/control and
// tests/realtime).
#pragma once

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "gridshield/core/types.hpp"

namespace box_qp_test {

using gridshield::Index;
using gridshield::MatX;
using gridshield::VecX;

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Q diag(λ) Qᵀ with Q Haar-random orthogonal and λ log-spaced from 1 to `cond`, shuffled.
inline MatX random_spd(std::mt19937_64& rng, Index n, double cond) {
  std::normal_distribution<double> nd(0.0, 1.0);
  const MatX a = MatX::NullaryExpr(n, n, [&] { return nd(rng); });
  const Eigen::HouseholderQR<MatX> qr(a);
  const MatX q = qr.householderQ();
  VecX lambda(n);
  for (Index i = 0; i < n; ++i)
    lambda[i] = n == 1 ? 1.0 : std::pow(cond, double(i) / double(n - 1));
  std::shuffle(lambda.data(), lambda.data() + n, rng);
  MatX h = q * lambda.asDiagonal() * q.transpose();
  return 0.5 * (h + h.transpose());
}

struct Problem {
  MatX h;
  VecX g, lo, hi;
};

/// A box with every kind of bound: two-sided (most), lower only, upper only, none, and a few
/// fixed variables; g puts the unconstrained minimiser at N(0, 2²), so with `width` 1.5 about
/// half the bounds bind and with 6 a few.
inline Problem random_problem(std::mt19937_64& rng, Index n, double cond, bool with_fixed = true,
                              double width = 1.5) {
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> nd(0.0, 1.0);
  Problem p;
  p.h = random_spd(rng, n, cond);
  p.lo.resize(n);
  p.hi.resize(n);
  for (Index i = 0; i < n; ++i) {
    const double kind = u01(rng);
    const double a = -width * u01(rng), b = width * u01(rng);
    if (kind < 0.6) {
      p.lo[i] = a;
      p.hi[i] = b;
    } else if (kind < 0.72) {
      p.lo[i] = a;
      p.hi[i] = kInf;
    } else if (kind < 0.84) {
      p.lo[i] = -kInf;
      p.hi[i] = b;
    } else if (kind < 0.95 || !with_fixed) {
      p.lo[i] = -kInf;
      p.hi[i] = kInf;
    } else {
      p.lo[i] = p.hi[i] = a;
    }
  }
  const VecX z_free = 2.0 * VecX::NullaryExpr(n, [&] { return nd(rng); });
  p.g = -(p.h * z_free);
  return p;
}

}  // namespace box_qp_test
