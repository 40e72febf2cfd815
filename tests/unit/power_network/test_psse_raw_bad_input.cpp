// SPDX-License-Identifier: MIT
// Bad input for the RAW reader (issue 19): truncated files, physically absurd values, records
// that are not modelled, islands without generation, and the stored-solution check.
#include <doctest/doctest.h>

#include <string>

#include "gridshield/npcc/case.hpp"
#include "gridshield/power/io/psse_raw.hpp"
#include "gridshield/power/islands.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/stored_solution.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace raw_bad_input_test {

std::string npcc_text() {
  return std::string(npcc140_raw_text());
}

// The text up to and including line `n` (1-based), each line with its '\n'.
std::string first_lines(const std::string& s, int n) {
  std::size_t p = 0;
  for (int k = 0; k < n; ++k) p = s.find('\n', p) + 1;
  return s.substr(0, p);
}

// Message of the LoadError that parse_raw throws on `text`, or "" when it parses.
std::string refusal(const std::string& text, const RawReadOptions& opts = {}) {
  try {
    (void)parse_raw(text, "t.raw", opts);
  } catch (const LoadError& e) {
    return e.what();
  }
  return "";
}

std::string with(std::string s, const std::string& from, const std::string& to) {
  const auto p = s.find(from);
  REQUIRE(p != std::string::npos);
  s.replace(p, from.size(), to);
  return s;
}

bool has_line_with(const std::vector<std::string>& v, const std::string& a,
                   const std::string& b = "") {
  for (const auto& s : v)
    if (s.find(a) != std::string::npos && s.find(b) != std::string::npos) return true;
  return false;
}

}  // namespace raw_bad_input_test

using namespace raw_bad_input_test;

TEST_CASE("power::parse_raw refuses a file cut off inside a section unless told to accept it") {
  const std::string good = npcc_text();
  // the branch section runs from line 288 to its terminator at line 494
  const std::string cut = first_lines(good, 320);
  SUBCASE("inside the branch data: refused, naming file, line and section") {
    const std::string m = refusal(cut);
    CHECK(m.find("t.raw:320: file ends inside the branch data (no '0' record closes the "
                 "section): the file looks cut off; refused") != std::string::npos);
    CHECK(m.find("accept_truncated") != std::string::npos);
  }
  SUBCASE("inside a line (an interrupted copy): refused") {
    const std::string m = refusal(cut.substr(0, cut.size() - 30));
    CHECK(m.find("t.raw:320: file ends inside the branch data") != std::string::npos);
  }
  SUBCASE("accepted with RawReadOptions::accept_truncated, with a note") {
    RawReadOptions o;
    o.accept_truncated = true;
    const RawCase rc = parse_raw(cut, "t.raw", o);
    CHECK(rc.branches.size() == 320 - 287);
    CHECK(rc.transformers.empty());
    CHECK(has_line_with(rc.notes, "t.raw:320: file ends inside the branch data",
                        "accepted as truncated, later sections taken as empty"));
  }
  SUBCASE("at a section boundary, before the final Q: refused") {
    const std::string m = refusal(first_lines(good, 494));
    CHECK(m.find("t.raw:494: file ends after the branch data, before the transformer data (no "
                 "end-of-data 'Q' record)") != std::string::npos);
  }
  SUBCASE("inside a transformer record: refused, or accepted without the partial record") {
    const std::string t = first_lines(good, 496);
    CHECK(refusal(t).find("transformer record starting at line 495 is truncated") !=
          std::string::npos);
    RawReadOptions o;
    o.accept_truncated = true;
    const RawCase rc = parse_raw(t, "t.raw", o);
    CHECK(rc.transformers.empty());
    CHECK(has_line_with(rc.notes, "t.raw:496: file ends inside the transformer data",
                        "incomplete record dropped"));
  }
  SUBCASE("a complete file without the final Q is read without a note") {
    const std::string no_q = good.substr(0, good.rfind("Q"));
    const RawCase rc = parse_raw(no_q, "t.raw");
    CHECK(rc.notes.empty());
    CHECK(rc.transformers.size() == 27);
  }
  SUBCASE("the bus data cut off is refused even when truncation is accepted") {
    RawReadOptions o;
    o.accept_truncated = true;
    CHECK(refusal(first_lines(good, 60), o).find("file ends inside the bus data") !=
          std::string::npos);
  }
}

TEST_CASE("power::summarize_islands reports the load left without generation per island") {
  RawReadOptions o;
  o.accept_truncated = true;
  // cut in the branch data: the generator step-up transformers are missing
  const Network net = make_network(parse_raw(first_lines(npcc_text(), 320), "t.raw", o));
  const auto br = branch_status_mask(net);
  std::vector<std::uint8_t> gen(net.generators.size(), 1);
  const IslandSummary s = summarize_islands(net, br, gen);
  CHECK(s.islanded());
  CHECK(s.islands.size() == 113);
  CHECK(s.n_unserved == 43);
  CHECK(s.unserved_mw == doctest::Approx(15161.0));
  CHECK(s.n_without_swing == 45);
  double total = 0.0;
  for (const IslandLoad& il : s.islands) total += il.slack_bus == 0 ? il.load_mw : 0.0;
  CHECK(total == doctest::Approx(s.unserved_mw));
  // the intact case: one island, its swing bus from the data
  const Network full = npcc140_network();
  const IslandSummary f =
      summarize_islands(full, branch_status_mask(full),
                        std::vector<std::uint8_t>(full.generators.size(), std::uint8_t{1}));
  CHECK_FALSE(f.islanded());
  REQUIRE(f.islands.size() == 1);
  CHECK(f.islands[0].slack_bus == 78);
  CHECK(f.unserved_mw == 0.0);
}

TEST_CASE("power::check_stored_solution: the NPCC file's voltages solve its data") {
  const Network net = make_network(npcc140_raw_case());
  const StoredSolutionCheck c = check_stored_solution(net);
  CHECK(c.n_checked == 140);
  CHECK(c.solves);
  // measured: 0.077 MW at bus 35, 0.42 Mvar at bus 33 (VM 5 and VA 4 decimals in the file)
  CHECK(c.worst_p_mw < 0.1);
  CHECK(c.worst_q_mvar < 0.5);
  CHECK(c.worst_slack_p_mw < 0.1);
  CHECK(c.worst_pv_q_mvar < 0.5);
}

TEST_CASE("power::check_stored_solution finds a generator changed by 100 MW") {
  // generator at bus 21: PG 650 -> 750 MW, the stored voltages untouched
  const std::string text = with(npcc_text(), "    21,'1 ',   650.000,", "    21,'1 ',   750.000,");
  const Network net = make_network(parse_raw(text, "t.raw"));
  const StoredSolutionCheck c = check_stored_solution(net);
  CHECK_FALSE(c.solves);
  CHECK(c.worst_p_bus == 21);
  CHECK(c.worst_p_mw == doctest::Approx(100.0).epsilon(0.002));
  CHECK(c.worst_q_mvar < 0.5);
  // a looser tolerance accepts it
  CHECK(check_stored_solution(net, 200.0).solves);
}

TEST_CASE("power::parse_raw warns about physically absurd values, naming record and field") {
  const std::string good = npcc_text();
  SUBCASE("the NPCC case draws no warning") {
    const RawCase rc = npcc140_raw_case();
    CHECK(rc.warnings.empty());
    CHECK(make_network(rc).warnings.empty());
    CHECK(rc.notes.empty());
  }
  SUBCASE("R = 1e308 on a line") {
    const RawCase rc = parse_raw(
        with(good, "     1,      2,'1 ', 4.00000E-4", "     1,      2,'1 ', 1e308"), "t.raw");
    REQUIRE(rc.warnings.size() == 1);
    CHECK(rc.warnings[0] ==
          "t.raw:288: branch record, field 4 (R): R = 1e308 p.u. exceeds 1000 p.u. in "
          "magnitude: the branch acts as open");
  }
  SUBCASE("X, negative rating, voltages, powers") {
    std::string t = with(good, "4.00000E-4, 4.30000E-3,   0.07000,    0.00,",
                         "4.00000E-4, -2e3,   0.07000,    -5.00,");
    t = with(t, "1.01517,   4.8434", "1.60000,   4.8434");
    t = with(t, "    21,'1 ',   650.000,", "    21,'1 ',   2e5,");
    const RawCase rc = parse_raw(t, "t.raw");
    CHECK(has_line_with(rc.warnings,
                        "t.raw:288: branch record, field 5 (X): X = -2e3 p.u. exceeds 1000"));
    CHECK(has_line_with(rc.warnings, "t.raw:288: branch record, field 7 (RATEA): negative"));
    CHECK(has_line_with(rc.warnings,
                        "t.raw:4: bus record, field 8 (VM): voltage 1.60000 p.u. "
                        "outside [0.5, 1.5] p.u."));
    CHECK(has_line_with(rc.warnings,
                        "generator record, field 3 (PG): PG = 2e5 MW exceeds "
                        "100000 MW"));
    CHECK(rc.warnings.size() == 4);
  }
  SUBCASE("transformer impedance and ratio (built network)") {
    // first transformer, lines 495-498: X1-2 = 0.02 -> 5000, WINDV1 1.0 -> 3.0
    std::string t = with(good, " 0.00000E+0, 2.00000E-2,   100.00", " 0.00000E+0, 5000,   100.00");
    t = with(t, "1.00000,   0.000,   0.000,     0.00,", "3.00000,   0.000,   0.000,     0.00,");
    const Network net = make_network(parse_raw(t, "t.raw"));
    CHECK(has_line_with(net.warnings, "t.raw:496: transformer record line 2, field 2 (X1-2)",
                        "acts as open"));
    CHECK(has_line_with(net.warnings,
                        "t.raw:497: transformer record line 3, field 1 (WINDV1): "
                        "ratio 3.000000 p.u. outside [0.5, 2]"));
  }
}

TEST_CASE("power::parse_raw names every record it reads but does not model") {
  const RawCase rc = read_raw(GRIDSHIELD_TEST_DATA_DIR "/power/case4_v33_unmodelled.raw");
  const std::string f = GRIDSHIELD_TEST_DATA_DIR "/power/case4_v33_unmodelled.raw";
  // WMOD 2 is modelled (limits +-PG tan(acos WPF)): no note
  CHECK_FALSE(has_line_with(rc.notes, "WMOD"));
  CHECK(has_line_with(rc.notes, f + ":23: transformer record, field 7 (COD1): transformer 3-4 "
                                    "ckt '1': tap control mode 1 (CONT1 4) off by default"));
  CHECK(has_line_with(rc.notes, f + ":23: transformer record, field 14 (TAB1)",
                      "impedance correction table 1 not applied"));
  // the three-winding transformer 1-2-4 is modelled (a star bus): no note
  CHECK_FALSE(has_line_with(rc.notes, "three-winding"));
  REQUIRE(rc.transformers3.size() == 1);
  CHECK(
      has_line_with(rc.notes, f + ":52: switched shunt record, field 2 (MODSW): switched "
                                  "shunt at bus 3: control mode 1 off by default; held at BINIT"));
  CHECK(has_line_with(rc.notes, f + ":38-40: skipped 3 line(s) of two-terminal dc line data"));
  CHECK(has_line_with(rc.notes, "area interchange control off by default: 1 area(s)",
                      "area 1: 50 MW"));
  REQUIRE(rc.transformers.size() == 2);
  CHECK_FALSE(rc.transformers[1].windv1_given);
  const Network net = make_network(rc);
  // remote regulation is modelled (IREG names the load bus 3): no note, the unit holds bus 3
  CHECK(net.generators[1].reg_bus == net.bus_index(3));
  // WMOD 2, PG 100 MW, WPF 0.95: Q limits +-100 sqrt(1 - 0.95^2) / 0.95 = +-32.868 Mvar
  CHECK(net.generators[1].q_max_mvar == doctest::Approx(32.8684).epsilon(1e-5));
  CHECK(net.generators[1].q_min_mvar == doctest::Approx(-32.8684).epsilon(1e-5));
  CHECK(net.n_bus() == 5);
  CHECK(net.buses[4].is_star);
  CHECK(has_line_with(net.notes, f + ":25: transformer 2-4 ckt '2': CW = 2 with WINDV1/WINDV2 "
                                     "blank: the bus base kV is used"));
  CHECK(net.branches[4].tap == doctest::Approx(1.0));
  CHECK(rc.warnings.empty());
  CHECK(net.warnings.empty());
}
