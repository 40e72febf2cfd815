// SPDX-License-Identifier: MIT
// Npcc140Plant::step allocates nothing between events (counting operator new/malloc and
// Eigen's no-malloc switch); applying an event (network rebuild) is measured and reported.
#include <doctest/doctest.h>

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
