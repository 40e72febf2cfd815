// SPDX-License-Identifier: MIT
// TrapezoidSolver::step allocates nothing with the GENSAL, SEXS, EXDC2 and IEEEG1 models
// (counting operator new/malloc and Eigen's no-malloc switch), limiters binding included.
#include <doctest/doctest.h>

#include <cstdint>

#include "../unit/power_dynamics/smib_fixture.hpp"
#include "gridshield/core/no_alloc.hpp"
#include "gridshield/power/dynamics/trapezoid.hpp"

GRIDSHIELD_DEFINE_COUNTING_NEW

using namespace gridshield;
using namespace gridshield::power;
using namespace gridshield::power::dynamics;

TEST_CASE("TrapezoidSolver::step with GENSAL/SEXS/EXDC2/IEEEG1 units allocates nothing") {
  const char* const dyr = smib::kLimitedUnitsDyr;
  DaeSystem sys(smib::grid_two_units(0.4), parse_dyr(dyr));
  TrapezoidSolver ts(sys);
  // a large load step (event: allowed to allocate) drives the exciters and governors into
  // their limits
  sys.add_load(0, 60.0, 40.0);
  sys.solve_algebraic(sys.x(), sys.y_mut());
  ts.restart();
  long long n = 0;
  int ok = 0;
  std::uint8_t holds = 0;
  {
    NoAllocGuard g;
    for (int k = 0; k < 600; ++k) {
      if (k == 300) sys.set_unit_reference(0, sys.units()[0].p_ref + 0.2);
      ok += ts.step(1.0 / 60.0) == TrapStatus::ok ? 1 : 0;
      (void)sys.unit_pm(1, sys.x().data());
      holds |= static_cast<std::uint8_t>(sys.units()[0].hold | sys.units()[1].hold);
    }
    n = g.count();
  }
  CHECK(n == 0);
  CHECK(ok == 600);
  CHECK(holds == 3);  // an exciter limit and a valve limit held at some step
  CHECK(sys.x().allFinite());
}
