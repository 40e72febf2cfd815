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
  const char* const dyr = R"(
    1 'GENSAL' 1  5.0 0.05 0.1  3.0 0.0  1.0 0.6 0.3 0.2 0.15 0.1 0.3 /
    1 'SEXS'   1  0.1 10.0 100.0 0.05 -4.0 2.0 /
    1 'IEEEG1' 1  0 0  20.0 0.5 0.1 0.1 0.05 -0.1 0.45 0.0
                  0.3 0.25 0.0  7.0 0.25 0.0  0.6 0.3 0.0  0.05 0.2 0.0 /
    1 'GENROU' 2  5.7 0.03 0.35 0.05 4.64 0.0 1.905 1.8075 0.36 0.36 0.2327 0.2027 0.05 0.3 /
    1 'EXDC2'  2  0.02 400.0 0.05 0.5 0.2 1.5 -1.5 1.0 0.8 0.03 1.0 0.0 2.4 0.03 3.2 0.5 /
    1 'IEEEG1' 2  0 0  25.0 0.0 0.0 0.15 0.3 -0.5 1.0 0.0
                  0.25 0.3 0.0  5.0 0.4 0.0  0.0 0.0 0.0  0.0 0.0 0.0 /
    2 'GENCLS' 1  1.0E9 0.0 /
  )";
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
