// SPDX-License-Identifier: MIT
// PSS/E RAW revisions 34 and 35: the hand-made case4 in revisions 34 and 35 against the same
// network in revision 33, the system switching devices, the fields revisions 34 and 35 add or
// move, and what is refused (docs/psse-raw.md#revision-34, #revision-35).
#include <doctest/doctest.h>

#include <cmath>
#include <cstddef>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>

#include "gridshield/core/error.hpp"
#include "gridshield/power/io/psse_raw.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/powerflow.hpp"

namespace test_psse_raw_v34 {

using gridshield::Index;
using gridshield::LoadError;
using gridshield::power::Network;
using gridshield::power::parse_raw;
using gridshield::power::PowerFlowData;
using gridshield::power::PowerFlowOptions;
using gridshield::power::RawCase;

const std::string kV33Path = GRIDSHIELD_TEST_DATA_DIR "/power/case4_v33.raw";
const std::string kV34Path = GRIDSHIELD_TEST_DATA_DIR "/power/case4_v34.raw";
const std::string kV35Path = GRIDSHIELD_TEST_DATA_DIR "/power/case4_v35.raw";

std::string v34_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  REQUIRE(in);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The text with the one occurrence of from replaced by to (the test fails if it is not there).
std::string v34_replace(std::string s, const std::string& from, const std::string& to) {
  const std::size_t p = s.find(from);
  REQUIRE(p != std::string::npos);
  REQUIRE(s.find(from, p + 1) == std::string::npos);
  return s.replace(p, from.size(), to);
}

// The LoadError message parse_raw and make_network give for text (named t.raw), without the
// exception id, or "" when it loads.
std::string v34_error(const std::string& text) {
  try {
    (void)gridshield::power::make_network(parse_raw(text, "t.raw"));
  } catch (const LoadError& e) {
    // what() starts with the category tag (core/error.hpp); the rest is the message.
    const std::string m = e.what();
    const std::string id = "[gridshield.load_error] ";
    return m.rfind(id, 0) == 0 ? m.substr(id.size()) : m;
  }
  return "";
}

bool v34_has_note(const RawCase& rc, const std::string& text) {
  for (const std::string& n : rc.notes)
    if (n.find(text) != std::string::npos) return true;
  return false;
}

// Flat-start Newton solve; the solved voltages go to d.
void v34_solve(const Network& net, PowerFlowData& d) {
  PowerFlowOptions opt;
  opt.flat_start = true;
  REQUIRE(gridshield::power::solve_power_flow(net, d, opt).converged);
}

// The networks of two files and their flat-start solutions are the same: every branch, every
// unit's fields and every solved voltage.
void v34_check_same_network(const RawCase& a, const RawCase& b) {
  REQUIRE(a.generators.size() == b.generators.size());
  for (std::size_t k = 0; k < a.generators.size(); ++k) {
    CAPTURE(k);
    const auto& ga = a.generators[k];
    const auto& gb = b.generators[k];
    CHECK(ga.mbase_mva == gb.mbase_mva);
    CHECK(ga.zx_pu == gb.zx_pu);
    CHECK(ga.gtap == gb.gtap);
    CHECK(ga.status == gb.status);
    CHECK(ga.rmpct == gb.rmpct);
    CHECK(ga.pt_mw == gb.pt_mw);
    CHECK(ga.pb_mw == gb.pb_mw);
    CHECK(ga.wmod == gb.wmod);
    CHECK(ga.wpf == gb.wpf);
  }
  const Network na = gridshield::power::make_network(a);
  const Network nb = gridshield::power::make_network(b);
  REQUIRE(nb.n_bus() == na.n_bus());
  REQUIRE(nb.n_branch() == na.n_branch());
  for (std::size_t k = 0; k < na.branches.size(); ++k) {
    CAPTURE(k);
    CHECK(nb.branches[k].r_pu == na.branches[k].r_pu);
    CHECK(nb.branches[k].x_pu == na.branches[k].x_pu);
    CHECK(nb.branches[k].b_pu == na.branches[k].b_pu);
    CHECK(nb.branches[k].tap == na.branches[k].tap);
    CHECK(nb.branches[k].rating_mw == na.branches[k].rating_mw);
  }
  for (std::size_t i = 0; i < na.buses.size(); ++i) {
    CHECK(nb.buses[i].shunt_b_mvar == na.buses[i].shunt_b_mvar);
    CHECK(nb.buses[i].load_p_mw == na.buses[i].load_p_mw);
  }
  PowerFlowData da(na), db(nb);
  v34_solve(na, da);
  v34_solve(nb, db);
  for (Index i = 0; i < na.n_bus(); ++i) {
    CHECK(db.vm_pu[i] == doctest::Approx(da.vm_pu[i]).epsilon(1e-12));
    CHECK(db.va_rad[i] == doctest::Approx(da.va_rad[i]).epsilon(1e-12));
  }
  // The solution is not trivial: bus 4 sits well below the flat start.
  CHECK(db.vm_pu[3] < 0.95);
}

// A closed breaker between buses 2 and 3 of case4_v34.raw (X = 1e-4 p.u., STAT as given).
std::string v34_with_breaker(const std::string& stat) {
  return v34_replace(v34_text(kV34Path), "0 / END OF SYSTEM SWITCHING DEVICE DATA",
                     "     2,     3,'@1', 1.00000E-04,  800.00,  800.00,  800.00,    0.00,    "
                     "0.00,    0.00,    0.00,    0.00,    0.00,    0.00,    0.00,    0.00,    " +
                         stat +
                         ",    1,    2,    2,'BRK 2-3'\n0 / END OF SYSTEM SWITCHING DEVICE DATA");
}

}  // namespace test_psse_raw_v34

TEST_CASE(
    "power::parse_raw reads revision 34: case4 gives the network and solution of its revision-33 "
    "twin") {
  using namespace test_psse_raw_v34;
  const RawCase r33 = gridshield::power::read_raw(kV33Path);
  const RawCase r34 = gridshield::power::read_raw(kV34Path);
  CHECK(r34.revision == 34);
  CHECK(r34.title1 == "FOUR BUS HAND CASE");
  CHECK(v34_has_note(r34,
                     "case4_v34.raw:5-13: system-wide data (GENERAL, GAUSS, NEWTON, ADJUST, "
                     "TYSL, SOLVER, RATING) not applied"));
  REQUIRE(r34.branches.size() == 3);
  CHECK(r34.branches[0].name == "LINE 1-2");
  CHECK(r33.branches[0].name.empty());
  // RATE4..12 are 900 and the winding ratings RATE1-4..12 are 400: a field read one place off
  // would put them into GI or COD1.
  for (const auto& b : r34.branches) {
    CHECK(b.rate_a_mva == 500.0);
    CHECK(b.gi_pu == 0.0);
    CHECK(b.bj_pu == 0.0);
    CHECK(b.status == 1);
    CHECK_FALSE(b.switching_device);
  }
  REQUIRE(r34.transformers.size() == 1);
  CHECK(r34.transformers[0].rata1_mva == 300.0);
  CHECK(r34.transformers[0].cod1 == 0);
  CHECK(r34.transformers[0].ntp1 == 33);
  CHECK(r34.transformers[0].rma1 == 1.1);
  v34_check_same_network(r33, r34);
}

TEST_CASE(
    "power::parse_raw reads revision 35: case4 gives the network and solution of its revision-33 "
    "twin") {
  using namespace test_psse_raw_v34;
  const RawCase r33 = gridshield::power::read_raw(kV33Path);
  const RawCase r35 = gridshield::power::read_raw(kV35Path);
  CHECK(r35.revision == 35);
  REQUIRE(r35.transformers.size() == 1);
  CHECK(r35.transformers[0].cod1 == 0);
  CHECK(r35.transformers[0].rma1 == 1.1);
  CHECK(r35.transformers[0].rmi1 == 0.9);
  CHECK(r35.transformers[0].ntp1 == 33);
  CHECK(r35.generators[1].mbase_mva == 200.0);
  v34_check_same_network(r33, r35);
  // A moved field is named at its revision-35 position.
  CHECK(v34_error(v34_replace(v34_text(kV35Path), "     0,   0,   200.000,",
                              "     0,   0,     0.000,")) ==
        "t.raw:30: generator record, field 10 (MBASE): must be positive");
}

TEST_CASE("power::parse_raw revision 35: the switched shunt ID, NREG and block statuses") {
  using namespace test_psse_raw_v34;
  // The same shunt in revision 33 and 35; in 35 its second block is out of service (S2 = 0)
  // and a third block follows.
  const std::string r33_text = v34_replace(
      v34_text(kV33Path), "0 / END OF SWITCHED SHUNT DATA",
      "     4,  1,  0,  1,1.05000,0.95000,     3,  100.0,'            ',   10.00, 2,  5.00, 1,  "
      "20.00\n0 / END OF SWITCHED SHUNT DATA");
  const std::string r35_text = v34_replace(
      v34_text(kV35Path), "0 / END OF SWITCHED SHUNT DATA",
      "     4,'S1',   1,  0,  1,1.05000,0.95000,     3,   0, 100.0,'            ',   10.00, 1, 2,  "
      "5.00, 0, 1,  20.00, 1, 3, -4.00\n0 / END OF SWITCHED SHUNT DATA");
  const RawCase a = parse_raw(r33_text, "t.raw");
  const RawCase b = parse_raw(r35_text, "t.raw");
  REQUIRE(a.switched_shunts.size() == 1);
  REQUIRE(b.switched_shunts.size() == 1);
  const auto& sa = a.switched_shunts[0];
  const auto& sb = b.switched_shunts[0];
  CHECK(sb.id == "S1");
  CHECK(sb.modsw == sa.modsw);
  CHECK(sb.status == sa.status);
  CHECK(sb.vswhi_pu == sa.vswhi_pu);
  CHECK(sb.vswlo_pu == sa.vswlo_pu);
  CHECK(sb.swrem == 3);
  CHECK(sb.binit_mvar == 10.0);
  REQUIRE(sa.blocks.size() == 2);
  REQUIRE(sb.blocks.size() == 2);
  CHECK(sb.blocks[0] == sa.blocks[0]);
  CHECK(sb.blocks[1] == std::pair<int, double>(3, -4.0));
  // Held at BINIT, both give the same network and solution.
  v34_check_same_network(a, b);
  CHECK(v34_error(v34_replace(r35_text, "     3,   0, 100.0", "     9,   0, 100.0")) ==
        "t.raw:65: switched shunt record, field 8 (SWREG): bus 9 is not in the bus data");
  CHECK(v34_error(v34_replace(r35_text, "5.00, 0, 1,", "5.00, 2, 1,")) ==
        "t.raw:65: switched shunt record, field 16 (S2): block status 2 not 0 or 1");
}

TEST_CASE("power::parse_raw revision 34: a closed system switching device ties its buses") {
  using namespace test_psse_raw_v34;
  const Network base = gridshield::power::make_network(parse_raw(v34_text(kV34Path), "t.raw"));
  const RawCase closed_rc = parse_raw(v34_with_breaker("1"), "t.raw");
  REQUIRE(closed_rc.branches.size() == 4);
  const auto& sw = closed_rc.branches[3];
  CHECK(sw.switching_device);
  CHECK(sw.ckt == "@1");
  CHECK(sw.name == "BRK 2-3");
  CHECK(sw.r_pu == 0.0);
  CHECK(sw.x_pu == 1e-4);
  CHECK(sw.b_pu == 0.0);
  CHECK(sw.rate_a_mva == 800.0);
  const Network closed = gridshield::power::make_network(closed_rc);
  const Network open = gridshield::power::make_network(parse_raw(v34_with_breaker("0"), "t.raw"));
  REQUIRE(closed.n_branch() == base.n_branch() + 1);
  PowerFlowData db(base), dc(closed), dopen(open);
  v34_solve(base, db);
  v34_solve(closed, dc);
  v34_solve(open, dopen);
  // Without the breaker buses 2 and 3 are far apart; closed, only the flow times 1e-4 p.u.
  // separates them; open, the network is the base one.
  CHECK(std::fabs(db.vm_pu[1] - db.vm_pu[2]) > 0.01);
  CHECK(std::fabs(dc.vm_pu[1] - dc.vm_pu[2]) < 1e-3);
  CHECK(std::fabs(dc.va_rad[1] - dc.va_rad[2]) < 1e-3);
  for (Index i = 0; i < base.n_bus(); ++i) {
    CHECK(dopen.vm_pu[i] == doctest::Approx(db.vm_pu[i]).epsilon(1e-10));
    CHECK(dopen.va_rad[i] == doctest::Approx(db.va_rad[i]).epsilon(1e-10));
  }
  CHECK(v34_error(v34_with_breaker("2")) ==
        "t.raw:38: system switching device record, field 17 (STAT): status 2 not 0 (open) or 1 "
        "(closed)");
  CHECK(v34_error(v34_replace(v34_with_breaker("1"), "     2,     3,'@1'", "     2,     7,'@1'")) ==
        "t.raw:38: system switching device record, field 2 (J): bus 7 is not in the bus data");
}

TEST_CASE("power::parse_raw revision 34: NREG, NOD1 and DGENF are reported") {
  using namespace test_psse_raw_v34;
  std::string t = v34_text(kV34Path);
  t = v34_replace(t, "0,1.0,0,1.0,0,1.0, 0, 1.0000,   0\n     2,",
                  "0,1.0,0,1.0,0,1.0, 0, 1.0000,   7\n     2,");
  t = v34_replace(t, "0.00000,  0.000,   0\n1.00000,   0.000",
                  "0.00000,  0.000,   5\n1.00000,   0.000");
  t = v34_replace(t, "   1,1,0,     0.000,     0.000,   0\n     4,",
                  "   1,1,0,    20.000,     4.000,   1\n     4,");
  const RawCase rc = parse_raw(t, "t.raw");
  CHECK(v34_has_note(rc,
                     "t.raw:29: generator record, field 29 (NREG): unit '1' at bus 1 regulates "
                     "node 7 of the node-breaker model, which is not read"));
  CHECK(v34_has_note(rc,
                     "t.raw:45: transformer record, field 27 (NOD1): transformer 3-4 ckt '1', "
                     "winding 1: controlled node 5 of the node-breaker model is not read"));
  CHECK(v34_has_note(rc,
                     "t.raw:22: load record, field 17 (DGENF): load '1' at bus 3: distributed "
                     "generation DGENP 20.000 MW, DGENQ 4.000 Mvar not modelled"));
  // The load stays PL/QL as given.
  CHECK(rc.loads[0].pl_mw == 150.0);
}

TEST_CASE("power::parse_raw revision 34: refusals name the line and field") {
  using namespace test_psse_raw_v34;
  const std::string good = v34_text(kV34Path);
  REQUIRE(v34_error(good).empty());
  SUBCASE("substation data") {
    const auto m =
        v34_error(v34_replace(good, "0 / END OF SUBSTATION DATA",
                              "   1,'SUB 1       ', 0.0, 0.0, 0.1\n0 / END OF SUBSTATION DATA"));
    CHECK(m ==
          "t.raw:68: substation record, field 1 (IS): substation data (node-breaker model) "
          "is not supported; the bus-branch data alone may not be the network this file "
          "describes, so the file is refused");
  }
  SUBCASE("no end of the system-wide data") {
    const auto m =
        v34_error(v34_replace(good, "0 / END OF SYSTEM-WIDE DATA, BEGIN BUS DATA\n", ""));
    CHECK(m.find("t.raw:15: system-wide data record: '1' is not a system-wide data keyword") == 0);
  }
  SUBCASE("file ends in the system-wide data") {
    CHECK(
        v34_error(good.substr(0, good.find("RATING, 2"))) ==
        "t.raw:11: file ends inside the system-wide data (no '0 / END OF SYSTEM-WIDE DATA' line)");
  }
  SUBCASE("a moved field names its revision-34 position") {
    const auto m =
        v34_error(v34_replace(good, "'LINE 1-3    ',  500.00", "'LINE 1-3    ',  5x0.00"));
    CHECK(m == "t.raw:34: branch record, field 8 (RATE1): not a number: '5x0.00'");
    const auto m2 =
        v34_error(v34_replace(good, "400.00, 0,      0, 1.10000", "400.00, 0,      0, 1.1x000"));
    CHECK(m2 == "t.raw:45: transformer record, field 18 (RMA1): not a number: '1.1x000'");
  }
  SUBCASE("the case identification after its @! line") {
    const auto m = v34_error(v34_replace(good, "0,   100.00, 34,", "0,   -100.00, 34,"));
    CHECK(m.find("t.raw:2: case identification record, field 2 (SBASE): must be positive") == 0);
  }
  SUBCASE("revision 36 is refused") {
    const auto m = v34_error(v34_replace(good, "0,   100.00, 34,", "0,   100.00, 36,"));
    CHECK(m ==
          "t.raw:2: case identification record, field 3 (REV): revision 36 not supported "
          "(this reader reads revisions 32 to 35)");
  }
  SUBCASE("a tap-control bus names CONT1 at its revision-34 position") {
    const auto m =
        v34_error(v34_replace(good, "400.00, 0,      0, 1.10000", "400.00, 1,      9, 1.10000"));
    CHECK(m == "t.raw:45: transformer record, field 17 (CONT1): bus 9 is not in the bus data");
  }
}
