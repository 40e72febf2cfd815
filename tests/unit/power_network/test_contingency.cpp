// SPDX-License-Identifier: MIT
// Tests of power::run_contingency and power::find_loadability_limit.
#include <doctest/doctest.h>

#include "gridshield/npcc/case.hpp"
#include "gridshield/power/contingency.hpp"

using namespace gridshield;
using namespace gridshield::power;

TEST_CASE("power::run_contingency solves a line outage and an islanding transformer outage") {
  const Network net = npcc140_network();
  PowerFlowData base(net);
  REQUIRE(solve_power_flow(net, base).converged);
  Contingency c;
  c.index = net.find_branch(29, 37);
  const ContingencyResult r = run_contingency(net, base, c);
  CHECK(r.converged);
  CHECK(r.verdict == "solved");
  CHECK(r.worst_loading > 0.0);
  c.index = net.find_branch(1, 21);  // unit 21's step-up transformer
  const ContingencyResult r2 = run_contingency(net, base, c);
  CHECK(r2.converged);
  CHECK(r2.n_islands == 2);
  CHECK(r2.verdict.find("solved on 2 live island(s)") == 0);
}

TEST_CASE("power::run_contingency redistributes a tripped unit's output") {
  const Network net = npcc140_network();
  PowerFlowData base(net);
  REQUIRE(solve_power_flow(net, base).converged);
  Contingency c;
  c.kind = Contingency::Kind::generator;
  c.index = 0;
  const ContingencyResult r = run_contingency(net, base, c);
  CHECK(r.converged);
  CHECK(r.verdict == "solved");
}

TEST_CASE("power::run_contingency reports the load-ability limit when no AC solution exists") {
  Network net = npcc140_network();
  // bus 3 (fed by two 0.0435 p.u. transformers) gets 1500 MW: solvable with both, not with one
  const Index b3 = net.bus_index(3);
  net.buses[static_cast<std::size_t>(b3)].load_p_mw = 1500.0;
  net.buses[static_cast<std::size_t>(b3)].load_q_mvar = 0.0;
  PowerFlowData base(net);
  PowerFlowOptions o;
  o.flat_start = true;
  REQUIRE(solve_power_flow(net, base, o).converged);
  Contingency c;
  c.index = net.find_branch(3, 2);
  REQUIRE(c.index >= 206);
  ContingencyOptions opt;
  const ContingencyResult r = run_contingency(net, base, c, opt);
  CHECK_FALSE(r.converged);
  REQUIRE(r.loadability > 0.3);
  CHECK(r.loadability < 0.99);
  CHECK(r.verdict.find("no AC solution at base load (") == 0);
  CHECK(r.verdict.find("(converged)") == std::string::npos);
  CHECK(r.verdict.find("feasible up to") != std::string::npos);
  MESSAGE(r.verdict);
  // the limit is tight: solvable at it, not 2 % above (warm start from the limit)
  PowerFlowData d = base;
  d.branch_in_service[static_cast<std::size_t>(c.index)] = 0;
  d.load_scale = r.loadability;
  d.gen_p_set_mw *= r.loadability;
  CHECK(solve_power_flow(net, d, o).converged);
  d.load_scale = r.loadability + 0.02;
  d.gen_p_set_mw = base.gen_p_set_mw * d.load_scale;
  CHECK_FALSE(solve_power_flow(net, d).converged);
}
