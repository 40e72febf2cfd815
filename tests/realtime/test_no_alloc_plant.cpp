// SPDX-License-Identifier: MIT
// Npcc140Plant::step allocates nothing between events (counting operator new/malloc and
// Eigen's no-malloc switch); applying an event (network rebuild) is measured and reported.
#include <doctest/doctest.h>

#include <string>

#include "gridshield/core/no_alloc.hpp"
#include "gridshield/npcc/plant.hpp"

GRIDSHIELD_DEFINE_COUNTING_NEW

using namespace gridshield;
using namespace gridshield::power;

TEST_CASE("Npcc140Plant::step and observe allocate nothing after construction") {
  Npcc140Plant p;
  p.schedule({0.5, dynamics::EventKind::load_step, p.network().bus_index(29), 300.0, 0.0});
  VecX a = p.setpoints();
  VecX obs(p.observation_dim());
  long long event_allocs = 0;
  {
    // the event step rebuilds the reduced network: measured, allowed to allocate
    const long long before = alloc_counter().load();
    for (int k = 0; k < 10; ++k) (void)p.step(a);
    event_allocs = alloc_counter().load() - before;
  }
  MESSAGE("allocations in the 10 steps containing the load-step event: " << event_allocs);
  long long n = 0;
  {
    NoAllocGuard g;
    for (int k = 0; k < 100; ++k) {
      a[0] = p.setpoints()[0] + 5.0;  // moving setpoints: governors, lags, Jacobian refreshes
      (void)p.step(a);
      p.observe(obs);
      p.clamp_action(a);
    }
    n = g.count();
  }
  CHECK(n == 0);
  CHECK(obs.allFinite());
}

TEST_CASE(
    "PsseDynamicPlant::step with constant-power and constant-current loads allocates nothing") {
  // Kundur two-area case with a ZIP mix: the nonlinear loads' currents, their Jacobian blocks
  // in the Schur complement and the Newton of the algebraic solve run in the hot path.
  PsseDynamicPlantConfig cfg;
  cfg.loads.p_power = 0.5;
  cfg.loads.p_current = 0.3;
  cfg.loads.q_power = 0.6;
  cfg.loads.q_current = 0.2;
  const std::string dir =
      std::string(GRIDSHIELD_TEST_DATA_DIR) + "/power/cases/kundur_two_area_handmade/";
  PsseDynamicPlant p(dir + "kundur_two_area.raw", dir + "kundur_two_area.dyr", cfg);
  REQUIRE(p.dae().n_loads() == 2);
  p.schedule({0.5, dynamics::EventKind::branch_trip, p.network().find_branch(7, 8, "1")});
  p.schedule({0.7, dynamics::EventKind::load_step, p.network().bus_index(9), 30.0, 3.0});
  VecX a = p.setpoints();
  VecX obs(p.observation_dim());
  for (int k = 0; k < 10; ++k) (void)p.step(a);  // the events (allowed to allocate)
  VecX x = p.dae().x(), y = p.dae().y();
  long long n = 0;
  bool solved = false;
  {
    NoAllocGuard g;
    for (int k = 0; k < 100; ++k) {
      a[0] = p.setpoints()[0] + (k % 2 == 0 ? 5.0 : -5.0);  // moving, not ramping away
      (void)p.step(a);
      p.observe(obs);
    }
    solved = p.dae().solve_algebraic(x, y);  // the algebraic Newton (collapse monitor's re-solve)
    n = g.count();
  }
  CHECK(n == 0);
  CHECK(solved);
  CHECK(obs.allFinite());
  CHECK(p.collapse().kind == dynamics::CollapseKind::none);
}

TEST_CASE("CollapseMonitor's re-solve of the network at a failure allocates nothing") {
  // Kundur with constant-power loads past the nose (tests/unit/power_dynamics/test_loads.cpp):
  // at the held state a fresh monitor, told the step failed, re-solves the network along the
  // state's derivatives and names the voltage collapse without allocating.
  PsseDynamicPlantConfig cfg;
  cfg.loads.p_power = 1.0;
  cfg.loads.q_power = 1.0;
  const std::string dir =
      std::string(GRIDSHIELD_TEST_DATA_DIR) + "/power/cases/kundur_two_area_handmade/";
  PsseDynamicPlant p(dir + "kundur_two_area.raw", dir + "kundur_two_area.dyr", cfg);
  p.schedule({0.5, dynamics::EventKind::branch_trip, p.network().find_branch(7, 8, "1")});
  p.schedule({0.7, dynamics::EventKind::load_step, p.network().bus_index(9), 100.0, 10.0});
  for (int k = 0; k < 10 && p.collapse().kind == dynamics::CollapseKind::none; ++k)
    (void)p.step(p.setpoints());
  REQUIRE(p.collapse().kind == dynamics::CollapseKind::voltage_collapse);
  const dynamics::DaeSystem sys = p.dae();
  dynamics::CollapseMonitor mon(sys);
  long long n = 0;
  dynamics::CollapseKind kind = dynamics::CollapseKind::none;
  {
    NoAllocGuard g;
    kind = mon.step(sys, p.time_s(), true, p.solver_stats());
    n = g.count();
  }
  CHECK(n == 0);
  CHECK(kind == dynamics::CollapseKind::voltage_collapse);
  CHECK(mon.event().no_network_solution);
}
