// SPDX-License-Identifier: MIT
// power::solve_power_flow (warm start, no-pivot LU path), compute_ac_ptdf / compute_dc_ptdf and
// the CVU screening product allocate nothing after construction.
#include <doctest/doctest.h>

#include "gridshield/core/no_alloc.hpp"
#include "gridshield/npcc/case.hpp"
#include "gridshield/power/powerflow.hpp"
#include "gridshield/power/ptdf.hpp"

GRIDSHIELD_DEFINE_COUNTING_NEW

using namespace gridshield;
using namespace gridshield::power;

TEST_CASE("power::solve_power_flow and the PTDF builds allocate nothing after construction") {
  const Network net = npcc140_network();
  PowerFlowData d(net);
  PtdfData p(net);
  REQUIRE(solve_power_flow(net, d).converged);
  REQUIRE(compute_ptdf(net, d, p));
  VecX delta = VecX::Zero(net.n_gen()), pred(net.n_branch());
  delta[0] = 10.0;
  delta[30] = -10.0;
  long long n = 0;
  int converged = 0;
  {
    NoAllocGuard g;
    for (int k = 0; k < 20; ++k) {
      d.gen_p_set_mw[0] += (k % 2 ? -15.0 : 15.0);
      d.gen_p_set_mw[30] -= (k % 2 ? -15.0 : 15.0);
      converged += solve_power_flow(net, d).converged ? 1 : 0;
      (void)compute_ac_ptdf(net, d, p);
      (void)compute_dc_ptdf(net, d.branch_in_service, d.gen_in_service, p);
      pred.noalias() = p.ha_ac * delta;
      pred += d.p_from_mw;
    }
    n = g.count();
  }
  CHECK(converged == 20);
  CHECK(d.lu.fallbacks == 0);
  CHECK(n == 0);
}
