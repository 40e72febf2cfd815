// SPDX-License-Identifier: MIT
// control::BoxQpSolver: set_hessian and solve perform no heap allocation once sized.
#include <doctest/doctest.h>

#include <limits>
#include <random>
#include <vector>

#include "gridshield/control/box_qp.hpp"
#include "gridshield/core/no_alloc.hpp"
#include "unit/control/box_qp_problems.hpp"

GRIDSHIELD_DEFINE_COUNTING_NEW

using gridshield::control::BoxQpResult;
using gridshield::control::BoxQpSolver;
using gridshield::control::BoxQpStatus;

TEST_CASE("control::BoxQpSolver::solve and set_hessian do not allocate") {
  using namespace box_qp_test;
  {
    // The counter works: this allocation is seen (operator new, which every build counts).
    gridshield::NoAllocGuard guard;
    auto* p = new int(1);
    CHECK(guard.count() >= 1);
    delete p;
  }
  std::mt19937_64 rng(41);
  const Index n = 300;
  const Problem p = random_problem(rng, n, 1e3);
  const Problem q = random_problem(rng, n, 1e3);
  const Problem wide = random_problem(rng, n, 1e3, true, 6.0);  // few bounds: the Schur path
  std::vector<VecX> gs;
  for (int k = 0; k < 8; ++k)
    gs.push_back(p.g + 0.1 * k * VecX::NullaryExpr(n, [&] {
                         return std::normal_distribution<double>()(rng);
                       }));
  BoxQpSolver solver(n);
  VecX z = VecX::Zero(n), bad_g = p.g;
  bad_g[7] = std::numeric_limits<double>::quiet_NaN();
  int converged = 0, factorizations = 0;
  long long count = -1;
  {
    gridshield::NoAllocGuard guard;
    solver.set_hessian(q.h);
    solver.set_hessian(p.h);
    for (int k = 0; k < 8; ++k) {
      const BoxQpResult r = solver.solve(gs[k], p.lo, p.hi, z);  // warm from the previous one
      converged += r.status == BoxQpStatus::converged;
      factorizations += r.factorizations;
      z.setZero();
      const BoxQpResult rc = solver.solve(gs[k], p.lo, p.hi, z);  // cold
      converged += rc.status == BoxQpStatus::converged;
    }
    const BoxQpResult ri = solver.solve(bad_g, p.lo, p.hi, z);
    converged += ri.status == BoxQpStatus::invalid_input;
    solver.set_hessian(wide.h);
    z.setZero();
    const BoxQpResult rw = solver.solve(wide.g, wide.lo, wide.hi, z);
    converged += rw.status == BoxQpStatus::converged;
    factorizations += rw.factorizations;
    count = guard.count();
  }
  CHECK(converged == 18);
  CHECK(factorizations > 0);  // the factorisation path ran under the guard
  CHECK(count == 0);
}
