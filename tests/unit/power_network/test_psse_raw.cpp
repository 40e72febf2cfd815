// SPDX-License-Identifier: MIT
// Tests of power::parse_raw / read_raw and power::make_network: real files, v33, hostile input.
#include <doctest/doctest.h>

#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "gridshield/power/io/psse_raw.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/powerflow.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace {
std::string slurp_raw_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
const std::string kRawPath = GRIDSHIELD_MODELS_DIR "/npcc140/npcc.raw";

// Message of the LoadError thrown by parsing `text`, or "" when it parses.
std::string load_error_of(const std::string& text) {
  try {
    (void)make_network(parse_raw(text, "t.raw"));
  } catch (const LoadError& e) {
    return e.what();
  }
  return "";
}

// Replaces the first occurrence of `from` by `to` (fails the test when absent).
std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const auto p = s.find(from);
  REQUIRE(p != std::string::npos);
  s.replace(p, from.size(), to);
  return s;
}
}  // namespace

TEST_CASE("power::read_raw reads every NPCC record the power flow needs") {
  const RawCase rc = read_raw(kRawPath);
  CHECK(rc.revision == 32);
  CHECK(rc.sbase_mva == 100.0);
  CHECK(rc.base_freq_hz == 60.0);
  CHECK(rc.buses.size() == 140);
  CHECK(rc.generators.size() == 48);
  CHECK(rc.branches.size() == 206);
  CHECK(rc.transformers.size() == 27);
  CHECK(rc.areas.size() == 6);
  CHECK(rc.fixed_shunts.empty());
  CHECK(rc.buses[0].number == 1);
  CHECK(rc.buses[0].name == "MILLSTONE PT");
  CHECK(rc.buses[0].vm_pu == doctest::Approx(1.01517));
  CHECK(rc.buses[0].va_deg == doctest::Approx(4.8434));
  CHECK(rc.areas[0].name == "NEPOOL");
  CHECK(rc.areas[5].name == "PJM");
  // generator 21: PG 650, MBASE 750
  CHECK(rc.generators[0].bus == 21);
  CHECK(rc.generators[0].pg_mw == doctest::Approx(650.0));
  CHECK(rc.generators[0].mbase_mva == doctest::Approx(750.0));
  // the first transformer record: 1 -> 21, X = 0.02
  CHECK(rc.transformers[0].from == 1);
  CHECK(rc.transformers[0].to == 21);
  CHECK(rc.transformers[0].x12 == doctest::Approx(0.02));
  double load = 0.0;
  for (const auto& l : rc.loads) load += l.pl_mw;
  CHECK(load == doctest::Approx(27700.0).epsilon(0.02));  // "about 27.7 GW"
}

TEST_CASE("power::make_network orders branches lines first and maps bus numbers") {
  const Network net = load_network(kRawPath);
  REQUIRE(net.n_bus() == 140);
  REQUIRE(net.n_branch() == 233);
  CHECK(net.n_lines == 206);
  for (Index k = 0; k < net.n_branch(); ++k)
    CHECK(net.branches[static_cast<std::size_t>(k)].is_transformer == (k >= 206));
  CHECK(net.bus_index(78) >= 0);
  CHECK(net.buses[static_cast<std::size_t>(net.bus_index(78))].type == BusType::slack);
  CHECK(net.bus_index(999) == -1);
  CHECK(net.find_branch(29, 37) >= 0);  // docs/evaluation.md#protocol stress tie 29-37
}

TEST_CASE("power::parse_raw reads a revision-33 case and skips the sections it does not model") {
  const RawCase rc = read_raw(GRIDSHIELD_TEST_DATA_DIR "/power/case4_v33.raw");
  CHECK(rc.revision == 33);
  CHECK(rc.buses.size() == 4);
  CHECK(rc.loads.size() == 2);
  CHECK(rc.fixed_shunts.size() == 1);
  CHECK(rc.generators.size() == 2);
  CHECK(rc.branches.size() == 3);
  REQUIRE(rc.transformers.size() == 1);
  CHECK(rc.transformers[0].windv1 == doctest::Approx(1.025));
  CHECK(rc.areas.size() == 2);
  bool zone_note = false;
  for (const auto& n : rc.notes) zone_note |= n.find("zone") != std::string::npos;
  CHECK(zone_note);
  const Network net = make_network(rc);
  CHECK(net.branches[3].tap == doctest::Approx(1.025));
  CHECK(net.buses[3].shunt_b_mvar == doctest::Approx(5.0));
}

TEST_CASE("power::parse_raw errors name the source, line and field") {
  const std::string good = slurp_raw_file(kRawPath);
  REQUIRE(load_error_of(good).empty());
  SUBCASE("bad number") {
    const auto m = load_error_of(replaced(good, "1.01517,   4.8434", "1.0x517,   4.8434"));
    CHECK(m.find("t.raw:4: bus record, field 8 (VM): not a number: '1.0x517'") !=
          std::string::npos);
  }
  SUBCASE("NaN") {
    const auto m = load_error_of(replaced(good, "1.01517,   4.8434", "1.01517,   nan"));
    CHECK(m.find("t.raw:4: bus record, field 9 (VA): not finite") != std::string::npos);
  }
  SUBCASE("unknown bus") {
    const auto m = load_error_of(
        replaced(good, "     3,'1 ',1,   1,   1,     9.000", "   333,'1 ',1,   1,   1,     9.000"));
    CHECK(m.find("t.raw:145: load record, field 1 (I): bus 333 is not in the bus data") !=
          std::string::npos);
  }
  SUBCASE("duplicate bus") {
    const auto m = load_error_of(
        replaced(good, "     2,'MONTVILLE   ', 345.0000", "     1,'MONTVILLE   ', 345.0000"));
    CHECK(m.find("t.raw:5: bus record, field 1 (I): bus number 1 already defined at line 4") !=
          std::string::npos);
  }
  SUBCASE("unterminated quote") {
    const auto m = load_error_of(replaced(good, "'MILLSTONE PT'", "'MILLSTONE PT"));
    CHECK(m.find("t.raw:4") != std::string::npos);
    CHECK(m.find("unterminated quoted string") != std::string::npos);
  }
  SUBCASE("unsupported revision") {
    const auto m = load_error_of(replaced(good, "0,   100.00,  32,", "0,   100.00,  36,"));
    CHECK(m.find("t.raw:1: case identification record, field 3 (REV): revision 36 not supported "
                 "(this reader reads revisions 32 to 35)") != std::string::npos);
  }
  SUBCASE("missing field") {
    const auto m = load_error_of(
        replaced(good,
                 "     1,      2,'1 ', 4.00000E-4, 4.30000E-3,   0.07000,    0.00,    0.00,    "
                 "0.00,  0.00000,  0.00000,  0.00000,  0.00000,1,2,   0.00,   1,1.0000",
                 "     1,      2,'1 ', 4.00000E-4"));
    CHECK(m.find("t.raw:288: branch record, field 5 (X): missing") != std::string::npos);
  }
  SUBCASE("truncated transformer") {
    const auto p = good.find(" 0 /End of Branch data");
    const auto cut =
        good.find('\n', good.find('\n', p) + 1);  // keep the first transformer line only
    const auto m = load_error_of(good.substr(0, cut + 1));
    CHECK(m.find("transformer record starting at line 495 is truncated") != std::string::npos);
  }
  SUBCASE("truncated bus data") {
    const auto m = load_error_of(good.substr(0, good.find("    50,")));
    CHECK(m.find("file ends inside the bus data") != std::string::npos);
  }
  SUBCASE("empty and binary") {
    CHECK(load_error_of("").find("empty file") != std::string::npos);
    CHECK(load_error_of(std::string("0, 100, 32\0\x01\x02", 13)).find("NUL bytes") !=
          std::string::npos);
  }
  SUBCASE("self loop") {
    const auto m = load_error_of(
        replaced(good, "     1,      2,'1 ', 4.00000E-4", "     1,      1,'1 ', 4.00000E-4"));
    CHECK(m.find("connects bus 1 to itself") != std::string::npos);
  }
  SUBCASE("missing file") {
    CHECK_THROWS_WITH_AS(read_raw("/nonexistent/x.raw"),
                         doctest::Contains("/nonexistent/x.raw: cannot open RAW file"), LoadError);
  }
}

TEST_CASE("power::parse_raw never crashes or hangs on truncated, garbled or hostile text") {
  const std::string good = slurp_raw_file(kRawPath);
  std::mt19937 rng(20261213u);
  int parsed = 0, rejected = 0, solved = 0;
  auto attempt = [&](const std::string& text) {
    try {
      Network net = make_network(parse_raw(text, "fuzz.raw"));
      ++parsed;
      PowerFlowData d(net);
      PowerFlowOptions o;
      o.max_iterations = 15;
      const auto& r = solve_power_flow(net, d, o);  // any outcome is fine; it must return
      solved += r.converged ? 1 : 0;
    } catch (const Error&) {
      ++rejected;  // LoadError or ConfigError: a clear refusal
    }
  };
  // every truncation point on a coarse grid
  for (std::size_t cut = 0; cut < good.size(); cut += 1013) attempt(good.substr(0, cut));
  // random byte mutations
  const std::string alphabet = "0123456789.,-+'/ eEqQ\n\r\t\"xX\x7f\xff";
  for (int trial = 0; trial < 150; ++trial) {
    std::string t = good;
    const int nmut = 1 + static_cast<int>(rng() % 8);
    for (int m = 0; m < nmut; ++m) t[rng() % t.size()] = alphabet[rng() % alphabet.size()];
    attempt(t);
  }
  // pure garbage
  for (int trial = 0; trial < 20; ++trial) {
    std::string t(1 + rng() % 4000, ' ');
    for (auto& c : t) c = static_cast<char>(1 + rng() % 255);
    attempt(t);
  }
  // huge values and odd records
  attempt(replaced(good, "1.01517,   4.8434", "1.01517,   1e308"));
  attempt(replaced(good, "4.00000E-4, 4.30000E-3", "0.0, 0.0"));  // zero-impedance jumper
  attempt(replaced(good, "0,   100.00,  32,", "0,   -5,  32,"));
  MESSAGE("fuzz: parsed " << parsed << ", rejected " << rejected << ", solved " << solved);
  CHECK(parsed + rejected > 200);
  CHECK(rejected > 0);
  CHECK(parsed > 0);
}
