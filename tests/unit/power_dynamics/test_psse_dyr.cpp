// SPDX-License-Identifier: MIT
// power::parse_dyr: the NPCC file, exact parameter values, and every error path.
#include <doctest/doctest.h>

#include <string>

#include "gridshield/npcc/case.hpp"
#include "gridshield/power/io/psse_dyr.hpp"

using namespace gridshield;
using namespace gridshield::power;

TEST_CASE("parse_dyr reads the NPCC file: 27 GENROU, 21 GENCLS, 24 IEEEX1, 29 TGOV1") {
  const DyrCase c = load_dyr(GRIDSHIELD_MODELS_DIR "/npcc140/npcc_full.dyr");
  CHECK(c.genrou.size() == 27);
  CHECK(c.gencls.size() == 21);
  CHECK(c.ieeex1.size() == 24);
  CHECK(c.tgov1.size() == 29);
  CHECK(c.unsupported.empty());
  // first record, field by field (PSS/E order)
  const GenrouParams& g = c.genrou[0];
  CHECK(g.bus == 21);
  CHECK(g.id == "1");
  CHECK(g.line == 1);
  CHECK(g.tdo_p_s == 5.7);
  CHECK(g.tdo_pp_s == 0.03);
  CHECK(g.tqo_p_s == 0.35);
  CHECK(g.tqo_pp_s == 0.05);
  CHECK(g.h_s == 4.64);
  CHECK(g.xd == 1.905);
  CHECK(g.xq == 1.8075);
  CHECK(g.xd_pp == 0.2327);
  CHECK(g.xl == 0.2027);
  // GENCLS with H = 1000 at the slack bus 78
  bool found78 = false;
  for (const auto& e : c.gencls)
    if (e.bus == 78) {
      found78 = true;
      CHECK(e.h_s == 1000.0);
      CHECK(e.d_pu == 1000.0);
    }
  CHECK(found78);
  // negative KE and zero TR/TB present
  int neg_ke = 0;
  for (const auto& e : c.ieeex1) {
    neg_ke += e.ke < 0 ? 1 : 0;
    CHECK(e.tr_s == 0.0);
    CHECK(e.tb_s == 0.0);
  }
  CHECK(neg_ke > 0);
  CHECK(c.tgov1.back().bus == 133);
  CHECK(c.tgov1.back().vmax_pu == 100.0);
  // the embedded copy parses to the same
  const DyrCase e = parse_dyr(npcc140_dyr_text(), "embedded");
  CHECK(e.genrou.size() == 27);
  CHECK(e.tgov1.size() == 29);
}

TEST_CASE("parse_dyr errors name the file, line and field") {
  CHECK_THROWS_WITH_AS(load_dyr("/nonexistent/x.dyr"),
                       "[gridshield.load_error] /nonexistent/x.dyr: cannot open DYR file",
                       LoadError);
  // unsupported model with its line number
  CHECK_THROWS_WITH_AS(parse_dyr("1 'GENCLS' 1 3.0 0.0 /\n\n 5 'ESST1A' 1 1 2 3 /\n", "a.dyr"),
                       "[gridshield.load_error] a.dyr:3: unsupported dynamic model 'ESST1A' at "
                       "bus 5 (supported: GENROU, GENSAL, GENCLS, IEEEX1, EXDC2, SEXS, TGOV1, "
                       "IEEEG1)",
                       LoadError);
  // ...or recorded when allowed
  const DyrCase u = parse_dyr("5 'ESST1A' 1 1 2 3 /\n7 'GENCLS' 1 3 0 /", "b.dyr", {true});
  REQUIRE(u.unsupported.size() == 1);
  CHECK(u.unsupported[0].model == "ESST1A");
  CHECK(u.unsupported[0].line == 1);
  CHECK(u.gencls.size() == 1);
  // wrong parameter count
  CHECK_THROWS_WITH_AS(parse_dyr("7 'TGOV1' 1 0.05 0.5 1.0 0.3 6 6 /", "c.dyr"),
                       "[gridshield.load_error] c.dyr:1: TGOV1 at bus 7 needs 7 parameters, got 6",
                       LoadError);
  // garbled number names the field
  CHECK_THROWS_WITH_AS(parse_dyr("7 'GENCLS' 1\n  3.0x 0.0 /", "d.dyr"),
                       "[gridshield.load_error] d.dyr:2: GENCLS field H: '3.0x' is not a number",
                       LoadError);
  // non-finite
  CHECK_THROWS_AS(parse_dyr("7 'GENCLS' 1 nan 0.0 /", "e.dyr"), LoadError);
  CHECK_THROWS_AS(parse_dyr("7 'GENCLS' 1 inf 0.0 /", "e.dyr"), LoadError);
  // truncated file: record without '/'
  CHECK_THROWS_WITH_AS(parse_dyr("7 'GENCLS' 1 3.0 0.0 /\n8 'GENCLS' 1 3.0", "f.dyr"),
                       "[gridshield.load_error] f.dyr:2: record starting here is not terminated "
                       "by '/' (truncated file?)",
                       LoadError);
  // bad bus
  CHECK_THROWS_WITH_AS(parse_dyr("x7 'GENCLS' 1 3 0 /", "g.dyr"),
                       "[gridshield.load_error] g.dyr:1: field BUS: 'x7' is not a bus number",
                       LoadError);
  // physically invalid parameter
  CHECK_THROWS_WITH_AS(parse_dyr("7 'GENCLS' 1 0 0 /", "h.dyr"),
                       "[gridshield.load_error] h.dyr:1: GENCLS field H = 0 violates H > 0",
                       LoadError);
  CHECK_THROWS_AS(parse_dyr("7 'IEEEX1' 1 0 50 0 0 0 1 -1 1 0.5 0.08 1 0 2 0.1 3 0.3 /", "i.dyr"),
                  LoadError);  // TA = 0
  CHECK_THROWS_AS(parse_dyr("7 'GENCLS' 1 3 0 /\n'oops /", "j.dyr"),
                  LoadError);  // unterminated quote
  CHECK_THROWS_AS(parse_dyr(std::string("7 'GENCLS' 1 3\0 0 /", 19), "k.dyr"), LoadError);  // NUL
  CHECK_THROWS_AS(parse_dyr("7 'GENCLS' /", "l.dyr"), LoadError);  // too short
}

TEST_CASE("parse_dyr reads GENROE/GENSAE as GENROU/GENSAL only when asked, and says so") {
  const std::string text =
      "1 'GENROE' 1 8 0.03 0.4 0.05 6.5 0 1.8 1.7 0.3 0.55 0.25 0.2 0.0392 0.2672 /\n"
      "2 'GENSAE' 1 5 0.05 0.1 3 0 1.6 1.0 0.3 0.2 0.15 0.1 0.3 /\n";
  CHECK_THROWS_WITH_AS(parse_dyr(text, "r.dyr"),
                       doctest::Contains("r.dyr:1: unsupported dynamic model 'GENROE' at bus 1"),
                       LoadError);
  DyrOptions opt;
  opt.replace_similar = true;
  const DyrCase c = parse_dyr(text, "r.dyr", opt);
  REQUIRE(c.genrou.size() == 1);
  REQUIRE(c.gensal.size() == 1);
  CHECK(c.genrou[0].h_s == 6.5);
  CHECK(c.genrou[0].s12 == 0.2672);
  CHECK(c.gensal[0].xd == 1.6);
  REQUIRE(c.replaced.size() == 2);
  CHECK(c.replaced[0].model == "GENROE");
  CHECK(c.replaced[0].read_as == "GENROU");
  CHECK(c.replaced[0].line == 1);
  CHECK(c.replaced[1].model == "GENSAE");
  CHECK(c.replaced[1].read_as == "GENSAL");
  CHECK(c.replaced[1].bus == 2);
  CHECK(c.unsupported.empty());
  // a record that is no dynamic model at all (an event line some tools append) is refused
  // with its line, whatever the options
  opt.allow_unsupported = true;
  CHECK_THROWS_WITH_AS(parse_dyr(text + "'TRIP' 1.0 5 6 /\n", "r.dyr", opt),
                       doctest::Contains("r.dyr:3: field BUS"), LoadError);
}

TEST_CASE("parse_dyr survives hostile input without crashing") {
  // every prefix of a valid record, and byte garbage: either parses or throws LoadError
  const std::string good =
      "21 'GENROU' 1 5.7 0.03 0.35 0.05 4.64 0 1.905 1.8075 0.36 0.36 0.2327 0.2027 0 0 /\n";
  for (std::size_t n = 0; n <= good.size(); ++n) {
    try {
      (void)parse_dyr(good.substr(0, n), "prefix");
    } catch (const LoadError&) {
    }
  }
  std::string junk;
  unsigned s = 12345;
  for (int k = 0; k < 4000; ++k) {
    s = s * 1103515245u + 12345u;
    junk.push_back(static_cast<char>(" /'0123456789.eE-+GENCLS\n"[(s >> 16) % 26]));
  }
  for (std::size_t off = 0; off < junk.size(); off += 97) {
    try {
      (void)parse_dyr(junk.substr(off, 300), "junk");
    } catch (const LoadError&) {
    }
  }
  CHECK(true);
}
