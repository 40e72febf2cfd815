// SPDX-License-Identifier: MIT
// A DYR file that uses the four models added with issue 19 (GENSAL, SEXS, EXDC2, IEEEG1) next
// to the original four: it parses, initialises flat, simulates a disturbance back to a steady
// state, and unknown models are still refused by name and line.
#include <doctest/doctest.h>

#include <cmath>
#include <string>

#include "gridshield/power/dynamics/trapezoid.hpp"
#include "smib_fixture.hpp"

using namespace gridshield;
using namespace gridshield::power;
using namespace gridshield::power::dynamics;

namespace {

// Two units share bus 1 (GENSAL + SEXS + IEEEG1, GENROU + EXDC2 + IEEEG1), an IEEEX1/TGOV1
// GENROU is not needed: the infinite bus at 2 is a GENCLS.
const char* const kMixedDyr = R"(
  1 'GENSAL' 1  5.0 0.05 0.1  3.0 0.0  1.0 0.6 0.3 0.2 0.15 0.1 0.3 /
  1 'SEXS'   1  0.1 10.0 100.0 0.05 -4.0 5.0 /
  1 'IEEEG1' 1  0 0  20.0 0.5 0.1 0.1 0.5 -1.0 1.0 0.0
                0.3 0.25 0.0  7.0 0.25 0.0  0.6 0.3 0.0  0.05 0.2 0.0 /
  1 'GENROU' 2  5.7 0.03 0.35 0.05 4.64 0.0 1.905 1.8075 0.36 0.36 0.2327 0.2027 0.05 0.3 /
  1 'EXDC2'  2  0.02 40.0 0.05 0.5 0.2 3.5 -3.0 1.0 0.8 0.03 1.0 0.0 2.4 0.03 3.2 0.5 /
  1 'IEEEG1' 2  0 0  25.0 0.0 0.0 0.15 0.3 -0.5 1.0 0.0
                0.25 0.3 0.0  5.0 0.4 0.0  0.0 0.0 0.0  0.0 0.0 0.0 /
  2 'GENCLS' 1  1.0E9 0.0 /
)";

}  // namespace

TEST_CASE("DaeSystem simulates a DYR with GENSAL, SEXS, EXDC2 and IEEEG1 through a load step") {
  const DyrCase dyr = parse_dyr(kMixedDyr, "mixed.dyr");
  CHECK(dyr.gensal.size() == 1);
  CHECK(dyr.sexs.size() == 1);
  CHECK(dyr.exdc2.size() == 1);
  CHECK(dyr.ieeeg1.size() == 2);
  CHECK(dyr.genrou.size() == 1);
  CHECK(dyr.unsupported.empty());
  DaeSystem sys(smib::grid_two_units(0.4), dyr);
  REQUIRE(sys.n_units() == 3);
  CHECK(sys.units()[0].kind == MachineKind::gensal);
  CHECK(sys.units()[1].kind == MachineKind::genrou);
  CHECK(sys.units()[1].n == 6 + 5 + 3);  // GENROU + EXDC2 (TR, TB) + IEEEG1 (GV, x4, x5)
  CHECK(sys.init_notes().empty());
  VecX f(sys.n_states());
  DaeSystem::VecC inj(sys.n_gen_bus());
  sys.eval_f(sys.x(), sys.y(), f, inj);
  CHECK(f.cwiseAbs().maxCoeff() < 1e-10);
  const VecX x0 = sys.x();
  TrapezoidSolver ts(sys);
  double drift = 0.0;
  for (int k = 0; k < 600; ++k) {
    REQUIRE(ts.step(1.0 / 60.0) == TrapStatus::ok);
    drift = std::max(drift, (sys.x() - x0).cwiseAbs().maxCoeff());
  }
  MESSAGE("mixed DYR flat start 10 s: max |x - x0| = " << drift);
  CHECK(drift < 1e-9);
  // 20 MW more load at the machine bus: both governors pick it up, the exciters hold Vt
  const double pm0 = sys.unit_pm(0, sys.x().data()) + sys.unit_pm(1, sys.x().data());
  sys.add_load(0, 20.0, 5.0);
  sys.solve_algebraic(sys.x(), sys.y_mut());
  ts.restart();
  double max_dw = 0.0;
  for (int k = 0; k < 30 * 60; ++k) {
    REQUIRE(ts.step(1.0 / 60.0) == TrapStatus::ok);
    max_dw = std::max(max_dw, std::abs(sys.x()[1]));
  }
  ts.restart();
  VecX f1(sys.n_states());
  sys.eval_f(sys.x(), sys.y(), f1, inj);
  const double pm1 = sys.unit_pm(0, sys.x().data()) + sys.unit_pm(1, sys.x().data());
  MESSAGE("after the load step: max |dw| " << max_dw << ", max |f| at 30 s "
                                           << f1.cwiseAbs().maxCoeff() << ", Pm " << pm0 << " -> "
                                           << pm1);
  CHECK(max_dw > 1e-5);                    // the disturbance is felt
  CHECK(f1.cwiseAbs().maxCoeff() < 1e-3);  // and settles
  CHECK(std::abs(pm1 - pm0) < 1e-3);       // the infinite bus takes the load at rest
  CHECK(std::abs(std::abs(DaeSystem::vg(sys.y(), 0)) - smib::kV1) < 0.01);
}

TEST_CASE("parse_dyr still refuses models it does not simulate, by name and line") {
  CHECK_THROWS_WITH_AS(parse_dyr("1 'GENSAL' 1 5 0.05 0.1 3 0 1 0.6 0.3 0.2 0.15 0.1 0.3 /\n"
                                 "1 'ESST4B' 1 1 2 3 /\n",
                                 "u.dyr"),
                       "[gridshield.load_error] u.dyr:2: unsupported dynamic model 'ESST4B' at "
                       "bus 1 (supported: GENROU, GENSAL, GENCLS, IEEEX1, EXDC2, SEXS, TGOV1, "
                       "IEEEG1)",
                       LoadError);
  const DyrCase c =
      parse_dyr("1 'IEEEG3' 1 1 2 /\n1 'SEXS' 1 0.1 10 100 0.05 -4 5 /", "v.dyr", DyrOptions{true});
  REQUIRE(c.unsupported.size() == 1);
  CHECK(c.unsupported[0].model == "IEEEG3");
  CHECK(c.sexs.size() == 1);
}
