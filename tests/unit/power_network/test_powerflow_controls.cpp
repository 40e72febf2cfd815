// SPDX-License-Identifier: MIT
// The optional power-flow controls (off by default; docs/psse-raw.md#optional-controls) on
// hand-made RAW cases with answers worked out by hand: transformer tap control (COD1 = 1),
// switched-shunt control (MODSW 1), area interchange (PDES/PTOL) and distributed slack.
#include <doctest/doctest.h>

#include <cmath>
#include <string>

#include "gridshield/power/io/psse_raw.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/powerflow.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace test_powerflow_controls {

// A v33 RAW text with every section up to the switched shunts (the others empty), then 'Q'.
std::string raw_case(const std::string& buses, const std::string& loads, const std::string& gens,
                     const std::string& branches, const std::string& xfmrs,
                     const std::string& areas = "", const std::string& swsh = "") {
  std::string t = " 0, 100.00, 33, 0, 0, 60.00 / controls\ncontrols test\n\n" + buses +
                  "0 / end bus\n" + loads + "0 / end load\n0 / end fixed shunt\n" + gens +
                  "0 / end gen\n" + branches + "0 / end branch\n" + xfmrs +
                  "0 / end transformer\n" + areas + "0 / end area\n";
  for (int k = 0; k < 9; ++k) t += "0 / empty section\n";  // 2-term dc .. facts
  return t + swsh + "0 / end switched shunt\nQ\n";
}

const std::string kSlack = "1,'1',0,0,9999,-9999,1.0,0,100,0,1,0,0,1,1,100\n";

}  // namespace test_powerflow_controls

TEST_CASE("power::solve_power_flow tap control (COD1 = 1) brings the bus into its band") {
  using namespace test_powerflow_controls;
  // No load at bus 2: V2 = 1 / tap. WINDV1 1.05 leaves 0.952, below VMI 0.99; taps 0.9 +
  // k 0.00625 (NTP 33); the band's middle 1.0 needs tap 1.0 (8 steps down), V2 = 1.0.
  const std::string buses =
      "1,'ONE',230.0,3,1,1,1,1.0,0.0\n"
      "2,'TWO',115.0,1,1,1,1,1.0,0.0\n";
  const std::string x =
      "1,2,0,'1',1,1,1,0,0,2,'T',1\n0,0.1,100\n1.05,0,0,100,100,100,1,2,1.1,0.9,1.01,0.99,33\n"
      "1.0,0\n";
  const Network net = make_network(parse_raw(raw_case(buses, "", kSlack, "", x), "c.raw"));
  REQUIRE(net.branches[0].tap_control);
  CHECK(net.branches[0].tap_step == doctest::Approx(0.00625));
  PowerFlowData d(net);
  PowerFlowOptions o;
  REQUIRE(solve_power_flow(net, d, o).converged);
  CHECK(d.vm_pu[1] == doctest::Approx(1.0 / 1.05).epsilon(1e-12));  // off by default
  o.tap_control = true;
  const PowerFlowResult& r = solve_power_flow(net, d, o);
  REQUIRE(r.converged);
  CHECK(r.controls_settled);
  CHECK(r.tap_moves == 8);
  CHECK(d.branch_tap[0] == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(d.vm_pu[1] == doctest::Approx(1.0).epsilon(1e-10));
  // the control restarts from the file's ratio at every solve
  o.tap_control = false;
  REQUIRE(solve_power_flow(net, d, o).converged);
  CHECK(d.vm_pu[1] == doctest::Approx(1.0 / 1.05).epsilon(1e-12));
}

TEST_CASE("power::solve_power_flow switched-shunt control (MODSW 1) switches blocks in") {
  using namespace test_powerflow_controls;
  // 30 Mvar of load at bus 2 behind x = 0.1, P = 0 (angles 0): (V - V^2) / x = Q - B V^2.
  // B = 0: V = 0.969 < VSWLO 0.98; one 10 Mvar block: 0.979 (still low); two: 0.989 in band.
  auto v_of = [](double b) {
    const double a = 1.0 - 0.1 * b;  // a V^2 - V + 0.03 = 0
    return (1.0 + std::sqrt(1.0 - 4.0 * a * 0.03)) / (2.0 * a);
  };
  REQUIRE(v_of(0.1) < 0.98);
  const std::string buses =
      "1,'ONE',230.0,3,1,1,1,1.0,0.0\n"
      "2,'TWO',230.0,1,1,1,1,1.0,0.0\n";
  const std::string load = "2,'1',1,1,1,0.0,30.0,0,0,0,0,1,1\n";
  const std::string line = "1,2,'1',0,0.1,0\n";
  const std::string sw = "2,1,0,1,1.02,0.98,0,100,'',0.0,2,10.0\n";
  const Network net =
      make_network(parse_raw(raw_case(buses, load, kSlack, line, "", "", sw), "c.raw"));
  REQUIRE(net.switched_shunts.size() == 1);
  CHECK(net.switched_shunts[0].levels_mvar == std::vector<double>{0.0, 10.0, 20.0});
  PowerFlowData d(net);
  PowerFlowOptions o;
  REQUIRE(solve_power_flow(net, d, o).converged);
  CHECK(d.vm_pu[1] == doctest::Approx(v_of(0.0)).epsilon(1e-10));
  o.switched_shunt_control = true;
  const PowerFlowResult& r = solve_power_flow(net, d, o);
  REQUIRE(r.converged);
  CHECK(r.controls_settled);
  CHECK(r.shunt_moves == 2);
  CHECK(d.sw_shunt_mvar[0] == doctest::Approx(20.0));
  CHECK(d.vm_pu[1] == doctest::Approx(v_of(0.2)).epsilon(1e-10));
}

TEST_CASE("power::solve_power_flow area interchange and distributed slack") {
  using namespace test_powerflow_controls;
  // Lossless lines 1-3 and 2-3; bus 1 (area 1) is the slack, buses 2 and 3 form area 2 with
  // 100 MW of load at bus 3 and a unit at bus 2 (MBASE 300) scheduled at 0 MW.
  const std::string buses =
      "1,'ONE',230.0,3,1,1,1,1.0,0.0\n"
      "2,'TWO',230.0,2,2,1,1,1.0,0.0\n"
      "3,'THREE',230.0,1,2,1,1,1.0,0.0\n";
  const std::string load = "3,'1',1,2,1,100.0,0.0,0,0,0,0,1,1\n";
  const std::string gens = kSlack + "2,'1',0,0,9999,-9999,1.0,0,300,0,1,0,0,1,1,100\n";
  const std::string lines = "1,3,'1',0,0.1,0\n2,3,'1',0,0.1,0\n";
  SUBCASE("PDES 0 for area 2: its unit takes its own load, nothing flows on the tie 1-3") {
    const std::string areas = "1,1,0.0,0.1,'A1'\n2,2,0.0,0.1,'A2'\n";
    const Network net =
        make_network(parse_raw(raw_case(buses, load, gens, lines, "", areas), "c.raw"));
    PowerFlowData d(net);
    PowerFlowOptions o;
    REQUIRE(solve_power_flow(net, d, o).converged);
    CHECK(d.gen_p_mw[0] == doctest::Approx(100.0).epsilon(1e-9));  // off: the slack takes it
    o.area_interchange = true;
    const PowerFlowResult& r = solve_power_flow(net, d, o);
    REQUIRE(r.converged);
    CHECK(r.controls_settled);
    CHECK(d.gen_p_mw[1] == doctest::Approx(100.0).epsilon(1e-9));
    CHECK(std::fabs(d.p_from_mw[0]) < 1e-6);
  }
  SUBCASE("distributed slack: 100 MW shared 1:3 by MBASE 100 / 300") {
    const Network net = make_network(parse_raw(raw_case(buses, load, gens, lines, ""), "c.raw"));
    PowerFlowData d(net);
    PowerFlowOptions o;
    o.distributed_slack = true;
    const PowerFlowResult& r = solve_power_flow(net, d, o);
    REQUIRE(r.converged);
    CHECK(r.controls_settled);
    CHECK(d.gen_p_mw[0] == doctest::Approx(25.0).epsilon(1e-6));
    CHECK(d.gen_p_mw[1] == doctest::Approx(75.0).epsilon(1e-6));
  }
}

TEST_CASE("power::solve_power_flow reactive limits: the limited voltage and the back-off rule") {
  using namespace test_powerflow_controls;
  // Bus 2 unit (VS 1.05, Q in [-20, 20] Mvar) behind x = 0.1, no load: holding 1.05 needs
  // V (V - 1) / x = 52.5 Mvar, so it sits at 20 Mvar: V^2 solves u^2 - (1 + 2 q x) u + (q x)^2.
  auto raw_with = [](const std::string& qt, const std::string& qb) {
    return raw_case("1,'ONE',230.0,3,1,1,1,1.0,0.0\n2,'TWO',230.0,2,1,1,1,1.0,0.0\n", "",
                    kSlack + "2,'1',0,0," + qt + "," + qb + ",1.05,0,100,0,1,0,0,1,1,100\n",
                    "1,2,'1',0,0.1,0\n", "");
  };
  const double q = 0.2, x = 0.1, bq = 1.0 + 2.0 * q * x;
  const double v_lim = std::sqrt(0.5 * (bq + std::sqrt(bq * bq - 4.0 * q * q * x * x)));
  const Network net = make_network(parse_raw(raw_with("20", "-20"), "c.raw"));
  PowerFlowData d(net);
  PowerFlowOptions o;
  o.flat_start = true;
  o.enforce_q_limits = true;
  REQUIRE(solve_power_flow(net, d, o).converged);
  CHECK(d.q_limited[1] == 1);
  CHECK(d.gen_q_mvar[1] == doctest::Approx(20.0).epsilon(1e-12));
  CHECK(d.vm_pu[1] == doctest::Approx(v_lim).epsilon(1e-10));
  // At Qmax with the voltage above its setpoint the unit may regulate again (back-off) ...
  d.vm_pu[1] = 1.06;
  CHECK(detail::pf_apply_q_limits(*d.owned_model(), d, false) == 0);
  CHECK(detail::pf_apply_q_limits(*d.owned_model(), d, true) == 1);
  CHECK(d.q_limited[1] == 0);
  // ... but never a unit without reactive range (QT = QB = 0)
  const Network net0 = make_network(parse_raw(raw_with("0", "0"), "c.raw"));
  PowerFlowData d0(net0);
  REQUIRE(solve_power_flow(net0, d0, o).converged);
  CHECK(d0.q_limited[1] == 1);
  CHECK(d0.vm_pu[1] == doctest::Approx(1.0).epsilon(1e-10));
  d0.vm_pu[1] = 1.06;
  CHECK(detail::pf_apply_q_limits(*d0.owned_model(), d0, true) == 0);
}
