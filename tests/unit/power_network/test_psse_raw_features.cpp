// SPDX-License-Identifier: MIT
// Hand-made RAW cases, one per reader feature, each against an answer computed by hand
// (docs/psse-raw.md): two- and three-winding transformers with every CW, CZ and CM code and
// phase shift, remote voltage regulation with RMPCT sharing, WMOD/WPF reactive limits, doubled
// quotes in names.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "gridshield/power/io/psse_raw.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/powerflow.hpp"
#include "gridshield/power/stored_solution.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace test_psse_raw_features {

constexpr double kPi = std::numbers::pi;

// A v33 RAW text: the given bus, load, generator, branch and transformer records, then 'Q'.
std::string raw_text(const std::string& buses, const std::string& loads, const std::string& gens,
                     const std::string& branches, const std::string& xfmrs) {
  return " 0, 100.00, 33, 0, 0, 60.00 / hand-made\nfeature test\n\n" + buses + "0 / end bus\n" +
         loads + "0 / end load\n0 / end fixed shunt\n" + gens + "0 / end gen\n" + branches +
         "0 / end branch\n" + xfmrs + "0 / end transformer\nQ\n";
}

struct Solved {
  Network net;
  PowerFlowData d;
  PowerFlowResult r;
};

Solved solve(const std::string& text, bool q_limits = false) {
  Solved s{make_network(parse_raw(text, "feature.raw")), {}, {}};
  s.d = PowerFlowData(s.net);
  PowerFlowOptions o;
  o.flat_start = true;
  o.enforce_q_limits = q_limits;
  s.r = solve_power_flow(s.net, s.d, o);
  return s;
}

double vm(const Solved& s, int bus) {
  return s.d.vm_pu[s.net.bus_index(bus)];
}
double va_deg(const Solved& s, int bus) {
  return s.d.va_rad[s.net.bus_index(bus)] * 180.0 / kPi;
}

// Two buses joined by a lossless series reactance X (p.u.), sending end at V1 angle 0, receiving
// end drawing P (p.u.) and no Q: V2 = V1 cos(d), sin(2d) = 2 P X / V1^2, angle(V2) = -d.
void two_bus_answer(double v1, double x, double p, double& v2, double& delta_rad) {
  delta_rad = 0.5 * std::asin(2.0 * p * x / (v1 * v1));
  v2 = v1 * std::cos(delta_rad);
}

const std::string kBus2 =
    "1,'ONE',230.0,3,1,1,1,1.0,0.0\n"
    "2,'TWO',115.0,1,1,1,1,1.0,0.0\n";
const std::string kSlack1 = "1,'1',0,0,9999,-9999,1.0,0,100,0,1,0,0,1,1,100,9999,-9999\n";
const std::string kLoad2 = "2,'1',1,1,1,50.0,0.0,0,0,0,0,1,1\n";

// One two-winding transformer 1-2 with the given codes and record lines 2-4.
std::string xfmr2(const std::string& codes, const std::string& l2, const std::string& l3,
                  const std::string& l4, const std::string& mag = "0,0") {
  return "1,2,0,'1'," + codes + "," + mag + ",2,'T',1\n" + l2 + "\n" + l3 + "\n" + l4 + "\n";
}

}  // namespace test_psse_raw_features

TEST_CASE(
    "power::make_network two-winding transformer: every CW and CZ code gives the same "
    "analytic answer") {
  using namespace test_psse_raw_features;
  // X = 0.1 p.u. on 100 MVA, ratio 1: 50 MW at bus 2 gives the two-bus answer.
  double v2 = 0.0, d = 0.0;
  two_bus_answer(1.0, 0.1, 0.5, v2, d);
  struct Variant {
    const char* what;
    std::string codes, l2, l3, l4;
  };
  const Variant variants[] = {
      {"CW 1 CZ 1", "1,1,1", "0.0,0.1,100", "1.0,0,0,100", "1.0,0"},
      {"CW 2 (kV) CZ 2 (winding base 200 MVA)", "2,2,1", "0.0,0.2,200", "230.0,0,0,100", "115.0,0"},
      {"CW 2 with WINDV blank (bus base kV)", "2,1,1", "0.0,0.1,100", ",0,0,100", ",0"},
      {"CW 3 (p.u. of NOMV = bus kV) CZ 3 (0 W, |Z| on 50 MVA)", "3,3,1", "0.0,0.05,50",
       "1.0,230.0,0,100", "1.0,115.0"},
  };
  for (const Variant& v : variants) {
    CAPTURE(v.what);
    const Solved s = solve(raw_text(kBus2, kLoad2, kSlack1, "", xfmr2(v.codes, v.l2, v.l3, v.l4)));
    REQUIRE(s.r.converged);
    CHECK(vm(s, 2) == doctest::Approx(v2).epsilon(1e-9));
    CHECK(va_deg(s, 2) == doctest::Approx(-d * 180.0 / kPi).epsilon(1e-9));
  }
}

TEST_CASE(
    "power::make_network two-winding transformer: ratios, t2^2 impedance, NOMV base, "
    "phase shift") {
  using namespace test_psse_raw_features;
  SUBCASE("off-nominal WINDV1 with no load: V2 = V1 t2 / t1 for CW 1, 2 and 3") {
    for (const char* l3 : {"1.05,0,0,100", "241.5,0,0,100", "1.05,230,0,100"}) {
      const std::string codes = std::string(l3).rfind("241.5", 0) == 0               ? "2,1,1"
                                : std::string(l3).find(",230,") != std::string::npos ? "3,1,1"
                                                                                     : "1,1,1";
      const std::string l4 = codes[0] == '2' ? "115,0" : codes[0] == '3' ? "1.0,115" : "1.0,0";
      CAPTURE(l3);
      const Solved s = solve(raw_text(kBus2, "", kSlack1, "", xfmr2(codes, "0,0.1,100", l3, l4)));
      REQUIRE(s.r.converged);
      CHECK(vm(s, 2) == doctest::Approx(1.0 / 1.05).epsilon(1e-12));
    }
  }
  SUBCASE("WINDV2 = 1.1: the impedance seen from bus 2 is X t2^2") {
    // Bus 1 at 1.0 seen through t1/t2 is 1.1 p.u.; X' = 0.1 * 1.21.
    double v2 = 0.0, d = 0.0;
    two_bus_answer(1.1, 0.121, 0.5, v2, d);
    const Solved s = solve(
        raw_text(kBus2, kLoad2, kSlack1, "", xfmr2("1,1,1", "0,0.1,100", "1.0,0,0,100", "1.1,0")));
    REQUIRE(s.r.converged);
    CHECK(vm(s, 2) == doctest::Approx(v2).epsilon(1e-9));
    CHECK(va_deg(s, 2) == doctest::Approx(-d * 180.0 / kPi).epsilon(1e-9));
  }
  SUBCASE("CZ 2 with NOMV1 = 220 kV on a 230 kV bus: X scaled by (220/230)^2") {
    // CW 3, WINDV 1 on NOMV 220 / 115: t1 = 220/230; CZ 2: X = 0.1 (220/230)^2 on 100 MVA.
    const double a = 220.0 / 230.0;
    double v2 = 0.0, d = 0.0;
    two_bus_answer(1.0 / a, 0.1 * a * a, 0.5, v2, d);
    const Solved s = solve(raw_text(kBus2, kLoad2, kSlack1, "",
                                    xfmr2("3,2,1", "0,0.1,100", "1.0,220,0,100", "1.0,115")));
    REQUIRE(s.r.converged);
    CHECK(s.net.branches[0].x_pu == doctest::Approx(0.1 * a * a).epsilon(1e-12));
    CHECK(s.net.branches[0].tap == doctest::Approx(a).epsilon(1e-12));
    CHECK(vm(s, 2) == doctest::Approx(v2).epsilon(1e-9));
  }
  SUBCASE("ANG1 = 30 degrees shifts bus 2 by -30 degrees, the flow unchanged") {
    double v2 = 0.0, d = 0.0;
    two_bus_answer(1.0, 0.1, 0.5, v2, d);
    const Solved s = solve(
        raw_text(kBus2, kLoad2, kSlack1, "", xfmr2("1,1,1", "0,0.1,100", "1.0,0,30,100", "1.0,0")));
    REQUIRE(s.r.converged);
    CHECK(vm(s, 2) == doctest::Approx(v2).epsilon(1e-9));
    CHECK(va_deg(s, 2) == doctest::Approx(-30.0 - d * 180.0 / kPi).epsilon(1e-9));
  }
  SUBCASE("CM 1 and CM 2 magnetising admittance at bus 1") {
    // bus 2 without load: the slack supplies only the magnetising losses, G V1^2 = G.
    // CM 1: G = 0.002 p.u. -> 0.2 MW. CM 2: 150 kW no-load loss -> 0.15 MW, I0 = 0.01 p.u. on
    // 200 MVA -> |Y| = 0.02 p.u. on 100 MVA, B = -sqrt(|Y|^2 - G^2).
    const Solved s1 =
        solve(raw_text(kBus2, "", kSlack1, "",
                       xfmr2("1,1,1", "0,0.1,100", "1.0,0,0,100", "1.0,0", "0.002,-0.01")));
    REQUIRE(s1.r.converged);
    CHECK(s1.d.gen_p_mw[0] == doctest::Approx(0.2).epsilon(1e-9));
    CHECK(s1.d.gen_q_mvar[0] == doctest::Approx(1.0).epsilon(1e-9));
    const Solved s2 =
        solve(raw_text(kBus2, "", kSlack1, "",
                       xfmr2("1,1,2", "0,0.1,200", "1.0,0,0,100", "1.0,0", "150000,0.01")));
    REQUIRE(s2.r.converged);
    const double g = 0.0015, y = 0.02;
    CHECK(s2.d.gen_p_mw[0] == doctest::Approx(100.0 * g).epsilon(1e-9));
    CHECK(s2.d.gen_q_mvar[0] == doctest::Approx(100.0 * std::sqrt(y * y - g * g)).epsilon(1e-9));
  }
}

TEST_CASE(
    "power::make_network three-winding transformer: star equivalent against the "
    "two-bus answer") {
  using namespace test_psse_raw_features;
  // X12 = X23 = X31 = 0.1: star legs 0.05 each. 50 MW at bus 2, bus 3 open: bus 1 to bus 2 is
  // X12 = 0.1 (the two-bus answer), the star point and bus 3 sit at the middle (V1 + V2) / 2.
  const std::string buses = kBus2 + "3,'THREE',13.8,1,1,1,1,1.0,0.0\n";
  double v2 = 0.0, d = 0.0;
  two_bus_answer(1.0, 0.1, 0.5, v2, d);
  const std::complex<double> vmid = 0.5 * (1.0 + std::polar(v2, -d));
  struct Variant {
    const char* what;
    std::string codes, l2, w1, w2, w3;
    double shift2_deg;
  };
  const Variant variants[] = {
      {"CW 1 CZ 1", "1,1,1", "0,0.1,100,0,0.1,100,0,0.1,100,1.0,0", "1.0,0,0,100", "1.0,0,0,100",
       "1.0,0,0,100", 0.0},
      {"CW 2 CZ 2 (windings on 50/100/200 MVA)", "2,2,1", "0,0.05,50,0,0.1,100,0,0.2,200,1.0,0",
       "230,0,0,100", "115,0,0,100", "13.8,0,0,100", 0.0},
      {"CW 3 CZ 3, ANG2 = 10 degrees", "3,3,1", "0,0.1,100,0,0.1,100,0,0.1,100,1.0,0",
       "1.0,230,0,100", "1.0,115,10,100", "1.0,13.8,0,100", 10.0},
  };
  for (const Variant& v : variants) {
    CAPTURE(v.what);
    const std::string x3 = "1,2,3,'1'," + v.codes + ",0,0,2,'T3',1\n" + v.l2 + "\n" + v.w1 + "\n" +
                           v.w2 + "\n" + v.w3 + "\n";
    const Solved s = solve(raw_text(buses, kLoad2, kSlack1, "", x3));
    REQUIRE(s.r.converged);
    REQUIRE(s.net.n_bus() == 4);
    REQUIRE(s.net.n_branch() == 3);
    CHECK(s.net.buses[3].is_star);
    CHECK(s.net.buses[3].number == 4);  // above every file bus
    CHECK(s.net.branches[1].x_pu == doctest::Approx(0.05).epsilon(1e-12));
    CHECK(vm(s, 2) == doctest::Approx(v2).epsilon(1e-9));
    CHECK(va_deg(s, 2) == doctest::Approx(v.shift2_deg - d * 180.0 / kPi).epsilon(1e-9));
    CHECK(vm(s, 3) == doctest::Approx(std::abs(vmid)).epsilon(1e-9));
    CHECK(va_deg(s, 3) == doctest::Approx(std::arg(vmid) * 180.0 / kPi).epsilon(1e-9));
    CHECK(vm(s, 4) == doctest::Approx(std::abs(vmid)).epsilon(1e-9));
  }
  SUBCASE("CM 1 and CM 2 magnetising admittance at the winding-1 bus") {
    // no load anywhere: the slack supplies only G V1^2 (and -B V1^2 Mvar)
    const std::string l2 =
        "0,0.1,200,0,0.1,100,0,0.1,100,1.0,0\n1.0,0,0,100\n1.0,0,0,100\n"
        "1.0,0,0,100\n";
    const Solved s1 =
        solve(raw_text(buses, "", kSlack1, "", "1,2,3,'1',1,1,1,0.002,-0.01,2,'T3',1\n" + l2));
    REQUIRE(s1.r.converged);
    CHECK(s1.d.gen_p_mw[0] == doctest::Approx(0.2).epsilon(1e-9));
    CHECK(s1.d.gen_q_mvar[0] == doctest::Approx(1.0).epsilon(1e-9));
    // CM 2: 150 kW no-load loss, I0 = 0.01 p.u. on SBASE1-2 = 200 MVA: |Y| = 0.02 on 100 MVA
    const Solved s2 =
        solve(raw_text(buses, "", kSlack1, "", "1,2,3,'1',1,1,2,150000,0.01,2,'T3',1\n" + l2));
    REQUIRE(s2.r.converged);
    CHECK(s2.d.gen_p_mw[0] == doctest::Approx(0.15).epsilon(1e-9));
    CHECK(s2.d.gen_q_mvar[0] ==
          doctest::Approx(100.0 * std::sqrt(0.02 * 0.02 - 0.0015 * 0.0015)).epsilon(1e-9));
  }
  SUBCASE("STAT 3 takes winding 3 out; STAT 0 all and the star bus is isolated") {
    const std::string l =
        "0,0.1,100,0,0.1,100,0,0.1,100,1.0,0\n1.0,0,0,100\n1.0,0,0,100\n1.0,0,0,"
        "100\n";
    const Network n3 = make_network(parse_raw(
        raw_text(buses, kLoad2, kSlack1, "", "1,2,3,'1',1,1,1,0,0,2,'T3',3\n" + l), "feature.raw"));
    CHECK(n3.branches[0].in_service);
    CHECK(n3.branches[1].in_service);
    CHECK_FALSE(n3.branches[2].in_service);
    const Network n0 = make_network(parse_raw(
        raw_text(buses, kLoad2, kSlack1, "", "1,2,3,'1',1,1,1,0,0,2,'T3',0\n" + l), "feature.raw"));
    CHECK(n0.buses[3].type == BusType::isolated);
    for (const Branch& b : n0.branches) CHECK_FALSE(b.in_service);
  }
}

TEST_CASE("power::solve_power_flow remote regulation (IREG) and RMPCT sharing") {
  using namespace test_psse_raw_features;
  // Lossless lines 1-3, 2-3 (and 4-3), x = 0.1; no P anywhere, so every angle is 0. The unit(s)
  // hold bus 3 at 1.0 p.u. against 50 Mvar of load there; nothing flows on 1-3.
  const std::string buses =
      "1,'ONE',230.0,3,1,1,1,1.0,0.0\n"
      "2,'TWO',230.0,2,1,1,1,1.0,0.0\n"
      "3,'THREE',230.0,1,1,1,1,1.0,0.0\n"
      "4,'FOUR',230.0,2,1,1,1,1.0,0.0\n";
  const std::string load = "3,'1',1,1,1,0.0,50.0,0,0,0,0,1,1\n";
  const std::string lines = "1,3,'1',0,0.1,0\n2,3,'1',0,0.1,0\n4,3,'1',0,0.1,0\n";
  SUBCASE("one unit: V2 = 1 + Q x at bus 3, Q2 = V2 (V2 - 1) / x") {
    const std::string gens = kSlack1 + "2,'1',0,0,9999,-9999,1.0,3,100,0,1,0,0,1,1,100\n" +
                             "4,'1',0,0,9999,-9999,1.0,0,100,0,1,0,0,1,0,100\n";
    const Solved s = solve(raw_text(buses, load, gens, lines, ""));
    REQUIRE(s.r.converged);
    CHECK(vm(s, 3) == doctest::Approx(1.0).epsilon(1e-12));
    CHECK(vm(s, 2) == doctest::Approx(1.05).epsilon(1e-9));
    CHECK(s.d.gen_q_mvar[1] == doctest::Approx(100.0 * 1.05 * 0.05 / 0.1).epsilon(1e-9));
    CHECK(std::fabs(s.d.gen_q_mvar[0]) < 1e-7);
    // the stored-solution check treats bus 2 as regulating: its Q is free
    CHECK(check_stored_solution(s.net).worst_q_bus != 2);
  }
  SUBCASE("two units share 3:1 by RMPCT 75/25") {
    // a = V2 - 1, b = V4 - 1: a + b = 0.05 (50 Mvar into bus 3 at 1.0), (1+a) a = 3 (1+b) b.
    const double b = (-4.1 + std::sqrt(4.1 * 4.1 + 8.0 * 0.0525)) / 4.0;
    const double a = 0.05 - b;
    const std::string gens = kSlack1 + "2,'1',0,0,9999,-9999,1.0,3,100,0,1,0,0,1,1,75\n" +
                             "4,'1',0,0,9999,-9999,1.0,3,100,0,1,0,0,1,1,25\n";
    const Solved s = solve(raw_text(buses, load, gens, lines, ""));
    REQUIRE(s.r.converged);
    CHECK(vm(s, 3) == doctest::Approx(1.0).epsilon(1e-12));
    CHECK(vm(s, 2) == doctest::Approx(1.0 + a).epsilon(1e-9));
    CHECK(vm(s, 4) == doctest::Approx(1.0 + b).epsilon(1e-9));
    CHECK(s.d.gen_q_mvar[1] == doctest::Approx(3.0 * s.d.gen_q_mvar[2]).epsilon(1e-9));
    CHECK(s.d.gen_q_mvar[1] + s.d.gen_q_mvar[2] ==
          doctest::Approx(100.0 * ((1 + a) * a + (1 + b) * b) / 0.1).epsilon(1e-9));
  }
  SUBCASE("a remote bus that is itself a PV bus: it holds its own voltage, bus 2 shares Q") {
    // Bus 4 holds 1.0 with its unit; bus 2 names bus 4 and shares the reactive output with it
    // 1:1 (RMPCT 100 / 100). No P, angles 0: Q2 = V2 (V2 - V3) / x = Q4 = (1 - V3) / x and
    // bus 3 balances 50 Mvar: V3 ((1 - V3) + (V2 - V3) + (1 - V3)) / x = 0.5.
    const std::string gens = kSlack1 + "2,'1',0,0,9999,-9999,1.02,4,100,0,1,0,0,1,1,100\n" +
                             "4,'1',0,0,9999,-9999,1.0,0,100,0,1,0,0,1,1,100\n";
    const Solved s = solve(raw_text(buses, load, gens, lines, ""));
    REQUIRE(s.r.converged);
    const auto v2_of = [](double v3) { return 0.5 * (v3 + std::sqrt(v3 * v3 + 4.0 * (1.0 - v3))); };
    double lo = 0.9, hi = 1.0;  // bisection on V3 of the bus-3 balance
    for (int it = 0; it < 200; ++it) {
      const double v3 = 0.5 * (lo + hi);
      const double q_in = v3 * ((1.0 - v3) + (v2_of(v3) - v3) + (1.0 - v3)) / 0.1;
      (q_in > 0.5 ? lo : hi) = v3;
    }
    const double v3 = 0.5 * (lo + hi);
    CHECK(vm(s, 4) == doctest::Approx(1.0).epsilon(1e-12));
    CHECK(vm(s, 3) == doctest::Approx(v3).epsilon(1e-9));
    CHECK(vm(s, 2) == doctest::Approx(v2_of(v3)).epsilon(1e-9));
    CHECK(s.d.gen_q_mvar[1] == doctest::Approx(s.d.gen_q_mvar[2]).epsilon(1e-9));
    CHECK(s.d.gen_q_mvar[2] == doctest::Approx(100.0 * (1.0 - v3) / 0.1).epsilon(1e-9));
    for (const std::string& n : s.net.notes) CHECK(n.find("(IREG)") == std::string::npos);
  }
  SUBCASE("a remote bus that is the swing bus: own bus regulated, with a note") {
    const std::string gens = kSlack1 + "2,'1',0,0,9999,-9999,1.02,1,100,0,1,0,0,1,1,100\n" +
                             "4,'1',0,0,9999,-9999,1.0,0,100,0,1,0,0,1,1,100\n";
    const Solved s = solve(raw_text(buses, load, gens, lines, ""));
    REQUIRE(s.r.converged);
    CHECK(vm(s, 2) == doctest::Approx(1.02).epsilon(1e-12));
    bool noted = false;
    for (const std::string& n : s.net.notes)
      noted = noted || n.find(
                           "feature.raw:13: generator record, field 8 (IREG): unit '1' at bus "
                           "2 names bus 1 of type 3 (not a type 1 or 2 bus); it regulates its "
                           "own bus instead") != std::string::npos;
    CHECK(noted);
  }
}

TEST_CASE("power::make_network generator WMOD / WPF reactive capability") {
  using namespace test_psse_raw_features;
  // Bus 2 unit: PG 40 MW, WPF 0.8: |Q| = 40 * 0.6 / 0.8 = 30 Mvar.
  const std::string buses =
      "1,'ONE',230.0,3,1,1,1,1.0,0.0\n"
      "2,'TWO',230.0,2,1,1,1,1.0,0.0\n";
  const std::string line = "1,2,'1',0,0.1,0\n";
  auto gen2 = [](int wmod, double wpf, double vs) {
    return kSlack1 + "2,'W',40,0,500,-500," + std::to_string(vs) +
           ",0,100,0,1,0,0,1,1,100,100,0,1,1,0,1,0,1,0,1," + std::to_string(wmod) + "," +
           std::to_string(wpf) + "\n";
  };
  // Bus 2 injecting S = 0.4 + j q (p.u.) into a lossless line x = 0.1 from V1 = 1:
  // u = V2^2 solves u^2 - (1 + 2 q x) u + x^2 (p^2 + q^2) = 0 (larger root).
  auto v2_of = [](double p, double q) {
    const double x = 0.1, bq = 1.0 + 2.0 * q * x, c = x * x * (p * p + q * q);
    return std::sqrt(0.5 * (bq + std::sqrt(bq * bq - 4.0 * c)));
  };
  SUBCASE("WMOD 3, WPF 0.8: Q fixed at +30 Mvar, the unit regulates nothing") {
    const Solved s = solve(raw_text(buses, "", gen2(3, 0.8, 1.0), line, ""));
    REQUIRE(s.r.converged);
    CHECK(s.net.generators[1].fixed_q);
    CHECK(s.d.gen_q_mvar[1] == doctest::Approx(30.0).epsilon(1e-12));
    CHECK(vm(s, 2) == doctest::Approx(v2_of(0.4, 0.3)).epsilon(1e-9));
  }
  SUBCASE("WMOD 3, WPF -0.8: Q opposite to P, -30 Mvar") {
    const Solved s = solve(raw_text(buses, "", gen2(3, -0.8, 1.0), line, ""));
    REQUIRE(s.r.converged);
    CHECK(s.d.gen_q_mvar[1] == doctest::Approx(-30.0).epsilon(1e-12));
    CHECK(vm(s, 2) == doctest::Approx(v2_of(0.4, -0.3)).epsilon(1e-9));
  }
  SUBCASE("WMOD 2, WPF 0.8: limits +-30 Mvar; VS 1.1 needs more, so the unit sits at +30") {
    const Solved s = solve(raw_text(buses, "", gen2(2, 0.8, 1.1), line, ""), true);
    REQUIRE(s.r.converged);
    CHECK(s.net.generators[1].q_max_mvar == doctest::Approx(30.0).epsilon(1e-12));
    CHECK(s.net.generators[1].q_min_mvar == doctest::Approx(-30.0).epsilon(1e-12));
    CHECK(s.r.q_limited_gens == 1);
    CHECK(s.d.gen_q_mvar[1] == doctest::Approx(30.0).epsilon(1e-12));
    CHECK(vm(s, 2) == doctest::Approx(v2_of(0.4, 0.3)).epsilon(1e-9));
  }
  SUBCASE("WMOD 1: QT/QB as given, no note; WPF 0 with WMOD 2 is refused") {
    const RawCase rc = parse_raw(raw_text(buses, "", gen2(1, 1.0, 1.0), line, ""), "feature.raw");
    CHECK(rc.notes.empty());
    CHECK(make_network(rc).generators[1].q_max_mvar == doctest::Approx(500.0));
    CHECK_THROWS_WITH_AS(
        (void)parse_raw(raw_text(buses, "", gen2(2, 0.0, 1.0), line, ""), "feature.raw"),
        doctest::Contains("feature.raw:10: generator record, field 28 (WPF): power factor "
                          "0.000000 with WMOD 2 must be in [-1, 0) or (0, 1]"),
        LoadError);
  }
}

TEST_CASE("power::parse_raw reads a doubled quote inside a quoted name") {
  using namespace test_psse_raw_features;
  const RawCase rc = parse_raw(
      raw_text("1,'1'' DROP',230.0,3,1,1,1,1.0,0.0\n", "", kSlack1, "", ""), "feature.raw");
  REQUIRE(rc.buses.size() == 1);
  CHECK(rc.buses[0].name == "1' DROP");
  CHECK(rc.buses[0].base_kv == doctest::Approx(230.0));
}

TEST_CASE("power::make_network zero-impedance branch: x = 1e-4 p.u. in series, with a note") {
  using namespace test_psse_raw_features;
  // 1 -(x 0.1)- 2 -(R = X = 0)- 3, 50 MW at bus 3, nothing at bus 2: the two reactances add,
  // so bus 3 gets the two-bus answer for X = 0.1 + 1e-4, and bus 2 differs from it by 1e-3 of
  // the drop.
  const std::string buses = kBus2 + "3,'THREE',115.0,1,1,1,1,1.0,0.0\n";
  const std::string load3 = "3,'1',1,1,1,50.0,0.0,0,0,0,0,1,1\n";
  const std::string lines = "1,2,'1',0,0.1,0\n2,3,'1',0,0,0\n";
  const Solved s = solve(raw_text(buses, load3, kSlack1, lines, ""));
  REQUIRE(s.r.converged);
  double v3 = 0.0, d = 0.0;
  two_bus_answer(1.0, 0.1 + kMinBranchImpedancePu, 0.5, v3, d);
  CHECK(vm(s, 3) == doctest::Approx(v3).epsilon(1e-9));
  CHECK(va_deg(s, 3) == doctest::Approx(-d * 180.0 / kPi).epsilon(1e-9));
  CHECK(std::fabs(vm(s, 2) - vm(s, 3)) < 1e-4);
  bool noted = false;
  for (const std::string& n : s.net.notes)
    noted = noted || n == "1 branch(es) below the zero-impedance threshold modelled with "
                          "x = 1e-4 p.u.";
  CHECK(noted);
}
