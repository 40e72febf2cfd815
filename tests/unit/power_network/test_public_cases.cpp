// SPDX-License-Identifier: MIT
// Validation suite: public PSS/E RAW cases from other open-source tools (tests/data/power/cases,
// each with its PROVENANCE.md), solved from a flat start and compared with the solution stored
// in the file, or, where that stored solution does not solve the file's own data, checked to be
// reported as such (docs/psse-raw.md#validation-suite).
#include <doctest/doctest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "gridshield/power/io/psse_raw.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/powerflow.hpp"
#include "gridshield/power/stored_solution.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace test_public_cases {

// One committed case and what is expected of it, with the reason.
struct PublicCase {
  const char* path;         // below tests/data/power/cases
  bool stored_solves;       // the stored VM/VA solve the file's data (within 1 MW/Mvar)
  bool agrees;              // the power flow lands within 1e-4 p.u. / 0.01 deg of them
  bool q_limits;            // solve with generator reactive limits enforced
  double worst_mw_or_mvar;  // stored_solves == false: the expected worst mismatch
  int worst_bus;            // ... and where it is
  Index n_bus, n_branch;    // size of the network built (three-winding stars included)
  const char* reason;       // why the expectation holds
};

// Largest |dV| (p.u.) and |dtheta| (deg) between the power flow and the stored voltages, over
// the buses the power flow solved.
void max_deviation(const Network& net, const PowerFlowData& d, double& dv, double& dth) {
  dv = 0.0;
  dth = 0.0;
  for (Index i = 0; i < net.n_bus(); ++i) {
    const auto ui = static_cast<std::size_t>(i);
    if (d.bus_type[ui] == BusType::isolated) continue;
    const Bus& b = net.buses[ui];
    dv = std::max(dv, std::fabs(d.vm_pu[i] - b.vm_pu));
    double a = d.va_rad[i] * 180.0 / std::numbers::pi - b.va_deg;
    a = std::remainder(a, 360.0);
    dth = std::max(dth, std::fabs(a));
  }
}

const std::vector<PublicCase>& cases() {
  static const std::vector<PublicCase> c = {
      {"case3_powermodels/case3.raw", true, true, false, 0.0, 0, 3, 3,
       "MATPOWER's case3 as RAW v33 (PowerModels.jl), five units, a doubled quote in a name"},
      {"ieee24_rts79_powermodels/case24.raw", true, true, false, 0.0, 0, 24, 38,
       "MATPOWER's case24_ieee_rts written as RAW v33 by PowerModels.jl; MATPOWER's solution"},
      {"ieee30_powermodels/case30.raw", true, true, false, 0.0, 0, 30, 41,
       "MATPOWER's case30 as RAW v33 (PowerModels.jl); MATPOWER's solution"},
      {"rts96_case73_powermodels/case73.raw", true, true, false, 0.0, 0, 73, 120,
       "IEEE RTS-96 three-area case as RAW v33 (PowerModels.jl); MATPOWER's solution"},
      {"ieee14_powermodels/case14.raw", false, false, false, 4.22, 4, 14, 20,
       "the stored voltages are the published IEEE 14-bus values, printed with 3 decimals "
       "(VM) and 2 (VA): that rounding alone leaves 4.2 Mvar at bus 4"},
      {"frankenstein00_powermodels/frankenstein_00.raw", false, false, false, 1561.2, 1005, 4, 3,
       "a parser test of PowerModels.jl written by hand: its VM/VA were never solved"},
      {"wscc9_benchmark_sienna/9_Bus_benchmark.raw", false, false, false, 10.0, 8, 9, 9,
       "written by PowerWorld Simulator; the load at bus 8 is 110 MW, the stored voltages are "
       "those of the WSCC 9-bus case with its usual 100 MW there"},
      {"wecc240_sienna/240busWECC_2018_PSS33.raw", false, true, true, 4.72, 2401, 243, 451,
       "PSS/E-written (rawd32) reduced WECC case: the stored voltages leave 4.7 Mvar at the "
       "stiff 500 kV bus 2401, but the power flow with remote regulation and Q limits lands "
       "within 4.3e-5 p.u. of them"},
      {"three_winding_powermodels/three_winding_test.raw", false, false, false, 151.0, 1005, 8, 15,
       "five three-winding transformers with STAT 0..4 (stars at buses 1004-1008, the first "
       "isolated) written by hand for PowerModels.jl; the VM/VA were never solved"},
      {"wecc179_paraemt/wecc179.raw", false, true, false, 3.29, 72, 179, 263,
       "PSS/E-written RAW revision 34 (PSS(R)E-34.8) WECC 179-bus case: the printed voltages "
       "leave 3.3 Mvar at bus 72, but the flat-start power flow lands within 5.1e-6 p.u. of them"},
      {"ieee39_paraemt/39bus.raw", false, false, false, 110.4, 6, 39, 46,
       "PSS/E-written RAW revision 34 New England 39-bus case whose transformer 31-6 has WINDV1 "
       "0.97143 while the stored voltages were solved with 1.0: the mismatch sits at its two ends "
       "only (the next test case solves it with 1.0)"},
      {"wecc240_paraemt/WECC240.raw", false, true, true, 5.44, 2401, 243, 451,
       "PSS/E-written RAW revision 34 WECC 240-bus case: the stored voltages nearly solve the "
       "data (5.4 Mvar at the stiff bus 2401); 19 plants regulate a remote PV bus (IREG) and "
       "share its reactive output by plant RMPCT, and with Q limits the power flow lands within "
       "5.0e-6 p.u. of the stored voltages"},
  };
  return c;
}

// The text of a committed case.
std::string public_case_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  REQUIRE(in);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace test_public_cases

TEST_CASE("public PSS/E cases: power flow against the stored solution") {
  using namespace test_public_cases;
  for (const PublicCase& pc : cases()) {
    CAPTURE(pc.path);
    CAPTURE(pc.reason);
    const std::string path = std::string(GRIDSHIELD_TEST_DATA_DIR "/power/cases/") + pc.path;
    const Network net = make_network(read_raw(path));
    CHECK(net.n_bus() == pc.n_bus);
    CHECK(net.n_branch() == pc.n_branch);
    const StoredSolutionCheck sc = check_stored_solution(net);
    CAPTURE(sc.worst_p_mw);
    CAPTURE(sc.worst_p_bus);
    CAPTURE(sc.worst_q_mvar);
    CAPTURE(sc.worst_q_bus);
    CHECK(sc.solves == pc.stored_solves);

    PowerFlowData d(net);
    PowerFlowOptions opt;
    opt.flat_start = true;
    opt.enforce_q_limits = pc.q_limits;
    const PowerFlowResult& r = solve_power_flow(net, d, opt);
    REQUIRE(r.converged);
    Index isolated = 0;  // only type-4 buses may be dropped (e.g. the star of a STAT 0 winding)
    for (const Bus& b : net.buses) isolated += b.type == BusType::isolated ? 1 : 0;
    CHECK(r.n_dead_buses == isolated);
    double dv = 0.0, dth = 0.0;
    max_deviation(net, d, dv, dth);
    CAPTURE(dv);
    CAPTURE(dth);
    MESSAGE(std::string(pc.path) << ": max |dV| " << dv << " p.u., max |dtheta| " << dth
                                 << " deg, stored-solution mismatch " << sc.worst_p_mw
                                 << " MW (bus " << sc.worst_p_bus << "), " << sc.worst_q_mvar
                                 << " Mvar (bus " << sc.worst_q_bus << ")");
    if (pc.agrees) {
      CHECK(dv <= 1e-4);
      CHECK(dth <= 0.01);
    }
    if (!pc.stored_solves) {
      const bool p_worse = sc.worst_p_mw >= sc.worst_q_mvar;
      const double worst = p_worse ? sc.worst_p_mw : sc.worst_q_mvar;
      const int bus = p_worse ? sc.worst_p_bus : sc.worst_q_bus;
      CHECK(worst == doctest::Approx(pc.worst_mw_or_mvar).epsilon(0.01));
      CHECK(bus == pc.worst_bus);
    }
  }
}

TEST_CASE(
    "public PSS/E cases: the 39-bus case solves to its stored voltages with WINDV1 = 1.0 at 31-6") {
  using namespace test_public_cases;
  const std::string path =
      std::string(GRIDSHIELD_TEST_DATA_DIR "/power/cases/") + "ieee39_paraemt/39bus.raw";
  std::string text = public_case_text(path);
  const std::string from = "0.97143,   0.000,   0.000,";
  const std::size_t p = text.find(from);
  REQUIRE(p != std::string::npos);
  REQUIRE(text.find(from, p + 1) == std::string::npos);
  text.replace(p, 7, "1.00000");
  const Network net = make_network(parse_raw(text, path));
  const StoredSolutionCheck sc = check_stored_solution(net);
  CAPTURE(sc.worst_p_mw);
  CAPTURE(sc.worst_q_mvar);
  CHECK(sc.solves);
  PowerFlowData d(net);
  PowerFlowOptions opt;
  opt.flat_start = true;
  REQUIRE(solve_power_flow(net, d, opt).converged);
  double dv = 0.0, dth = 0.0;
  max_deviation(net, d, dv, dth);
  MESSAGE("39bus.raw with WINDV1 = 1.0 at 31-6: max |dV| "
          << dv << " p.u., max |dtheta| " << dth << " deg, stored-solution mismatch "
          << sc.worst_p_mw << " MW, " << sc.worst_q_mvar << " Mvar");
  CHECK(dv <= 1e-4);
  CHECK(dth <= 0.01);
}
