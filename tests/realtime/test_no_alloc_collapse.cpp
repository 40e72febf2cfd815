// SPDX-License-Identifier: MIT
// CollapseMonitor::step allocates nothing: through a real loss of synchronism (islands
// recomputed after the trips, the detection call included) and on the failure path (residual).
#include <doctest/doctest.h>

#include "gridshield/core/no_alloc.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/power/dynamics/collapse.hpp"

GRIDSHIELD_DEFINE_COUNTING_NEW

namespace test_no_alloc_collapse {

namespace gs = gridshield;
namespace pw = gridshield::power;
namespace dyn = gridshield::power::dynamics;

TEST_CASE("CollapseMonitor::step allocates nothing, detection and failure path included") {
  pw::Npcc140Plant p;
  const auto& net = p.network();
  for (std::size_t k = 0; k < net.branches.size(); ++k) {
    const int f = net.buses[static_cast<std::size_t>(net.branches[k].from)].number;
    const int t = net.buses[static_cast<std::size_t>(net.branches[k].to)].number;
    if ((f == 85 || t == 85) && (f == 88 || t == 88 || f == 112 || t == 112 || f == 87 || t == 87))
      p.schedule({1.0, dyn::EventKind::branch_trip, static_cast<gs::Index>(k)});
  }
  dyn::CollapseMonitor mon(p.dae());
  dyn::CollapseMonitor failing(p.dae());
  gs::VecX a = p.setpoints();
  long long n = 0;
  int calls = 0;
  while (p.time_s() < 2.0 - 1e-9) {
    const gs::StepStatus st = p.step(a);  // the event step allocates (network rebuild)
    gs::NoAllocGuard g;
    (void)mon.step(p.dae(), p.bus_voltages(), p.time_s(), st == gs::StepStatus::not_converged,
                   p.solver_stats());
    (void)mon.step(p.dae(), p.time_s(), false, p.solver_stats());  // voltages computed inside
    ++calls;
    n += g.count();
  }
  {
    gs::NoAllocGuard g;
    (void)failing.step(p.dae(), p.bus_voltages(), p.time_s(), true, p.solver_stats());
    n += g.count();
  }
  CHECK(calls == 20);
  CHECK(mon.event().kind == dyn::CollapseKind::loss_of_synchronism);
  CHECK(failing.collapsed());
  CHECK(n == 0);
}

}  // namespace test_no_alloc_collapse
