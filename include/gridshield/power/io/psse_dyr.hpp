// SPDX-License-Identifier: MIT
// PSS/E DYR reader for the dynamic models the plant simulates: GENROU, GENSAL, GENCLS (machines),
// IEEEX1, EXDC2, SEXS (exciters), TGOV1, IEEEG1 (governors).
//
// A DYR file is a sequence of records `BUS 'MODEL' ID p1 p2 ... /`, free format, a record may
// span several lines and ends at the first '/'. Parameters follow the PSS/E Model Library
// order (PSS/E 32/33 "Program Application Guide Vol. II", model data sheets):
//   GENROU (14): T'do T''do T'qo T''qo H D Xd Xq X'd X'q X''d Xl S(1.0) S(1.2)
//   GENSAL (12): T'do T''do T''qo H D Xd Xq X'd X''d Xl S(1.0) S(1.2)
//   GENCLS  (2): H D
//   IEEEX1 (16): TR KA TA TB TC VRMAX VRMIN KE TE KF TF1 SWITCH E1 SE(E1) E2 SE(E2)
//   EXDC2  (16): TR KA TA TB TC VRMAX VRMIN KE TE KF TF1 SWITCH E1 SE(E1) E2 SE(E2)
//   SEXS    (6): TA/TB TB K TE EMIN EMAX
//   TGOV1   (7): R T1 VMAX VMIN T2 T3 Dt
//   IEEEG1 (22): JBUS M K T1 T2 T3 UO UC PMAX PMIN T4 K1 K2 T5 K3 K4 T6 K5 K6 T7 K7 K8
//                (JBUS and M are PSS/E's two ICONs, the low-pressure shaft; only 0 0, a single
//                shaft, is simulated)
// Any other model is unsupported: by default a LoadError naming the model and its line; with
// `DyrOptions::allow_unsupported` it is recorded in `DyrCase::unsupported` and skipped; with
// `DyrOptions::replace_similar` GENROE and GENSAE are read as GENROU and GENSAL and listed in
// `DyrCase::replaced` (docs/plant.md#dyr-files).
// Every error names the file (or "<buffer>"), the line and the field.
#pragma once

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "gridshield/core/error.hpp"

namespace gridshield::power {

/// GENROU round-rotor machine parameters (machine base MBASE, times in s).
struct GenrouParams {
  int bus = 0;     ///< bus number (RAW numbering)
  std::string id;  ///< machine id, trimmed ("1")
  int line = 0;    ///< line of the record in the DYR file (1-based)
  double tdo_p_s = 0, tdo_pp_s = 0, tqo_p_s = 0, tqo_pp_s = 0;
  double h_s = 0;   ///< inertia constant, s on MBASE
  double d_pu = 0;  ///< speed damping, p.u. torque / p.u. speed on MBASE
  double xd = 0, xq = 0, xd_p = 0, xq_p = 0, xd_pp = 0, xl = 0;  ///< reactances, p.u. MBASE
  double s10 = 0, s12 = 0;                                       ///< saturation S(1.0), S(1.2)
};

/// GENCLS classical machine (constant voltage behind the RAW source reactance).
struct GenclsParams {
  int bus = 0;
  std::string id;
  int line = 0;
  double h_s = 0;   ///< inertia constant, s on MBASE
  double d_pu = 0;  ///< damping, p.u. on MBASE
};

/// IEEEX1 (IEEE type 1 / DC1) excitation system.
struct Ieeex1Params {
  int bus = 0;
  std::string id;
  int line = 0;
  double tr_s = 0, ka = 0, ta_s = 0, tb_s = 0, tc_s = 0;
  double vrmax = 0, vrmin = 0;  ///< regulator output limits, p.u.
  double ke = 0, te_s = 0, kf = 0, tf_s = 0;
  double switch_flag = 0;                   ///< PSS/E SWITCH field (kept, not used by the model)
  double e1 = 0, se1 = 0, e2 = 0, se2 = 0;  ///< exciter saturation points
};

/// TGOV1 steam turbine-governor.
struct Tgov1Params {
  int bus = 0;
  std::string id;
  int line = 0;
  double r_pu = 0;                  ///< permanent droop, p.u. speed / p.u. power (MBASE)
  double t1_s = 0;                  ///< valve time constant
  double vmax_pu = 0, vmin_pu = 0;  ///< valve limits, p.u. of MBASE
  double t2_s = 0, t3_s = 0;        ///< lead-lag (reheater) time constants
  double dt_pu = 0;                 ///< turbine damping
};

/// GENSAL salient-pole machine parameters (machine base MBASE, times in s). X''q = X''d.
struct GensalParams {
  int bus = 0;
  std::string id;
  int line = 0;
  double tdo_p_s = 0, tdo_pp_s = 0, tqo_pp_s = 0;
  double h_s = 0;                                      ///< inertia constant, s on MBASE
  double d_pu = 0;                                     ///< speed damping, p.u. on MBASE
  double xd = 0, xq = 0, xd_p = 0, xd_pp = 0, xl = 0;  ///< reactances, p.u. MBASE
  double s10 = 0, s12 = 0;                             ///< saturation S(1.0), S(1.2)
};

/// EXDC2 (1981 IEEE type DC2) excitation system: the IEEEX1 data, regulator limits that scale
/// with the terminal voltage.
struct Exdc2Params {
  int bus = 0;
  std::string id;
  int line = 0;
  double tr_s = 0, ka = 0, ta_s = 0, tb_s = 0, tc_s = 0;
  double vrmax = 0, vrmin = 0;  ///< regulator output limits, p.u. of terminal voltage
  double ke = 0, te_s = 0, kf = 0, tf_s = 0;
  double switch_flag = 0;                   ///< PSS/E SWITCH field (kept, not used by the model)
  double e1 = 0, se1 = 0, e2 = 0, se2 = 0;  ///< exciter saturation points
};

/// SEXS simplified excitation system.
struct SexsParams {
  int bus = 0;
  std::string id;
  int line = 0;
  double ta_tb = 0;           ///< lead-lag ratio TA/TB
  double tb_s = 0;            ///< lead-lag denominator time constant
  double k = 0;               ///< gain
  double te_s = 0;            ///< exciter time constant
  double emin = 0, emax = 0;  ///< field voltage limits, p.u.
};

/// IEEEG1 IEEE type 1 steam turbine-governor (single shaft).
struct Ieeeg1Params {
  int bus = 0;
  std::string id;
  int line = 0;
  int jbus = 0, m = 0;        ///< PSS/E ICONs: low-pressure shaft bus and machine (0 0 here)
  double k = 0;               ///< governor gain (1/droop), p.u. power / p.u. speed
  double t1_s = 0, t2_s = 0;  ///< governor lag and lead
  double t3_s = 0;            ///< servo time constant
  double uo = 0, uc = 0;      ///< valve opening / closing rate limits, p.u./s (UC < 0)
  double pmax = 0, pmin = 0;  ///< valve position limits, p.u. of MBASE
  double t4_s = 0, t5_s = 0, t6_s = 0, t7_s = 0;  ///< steam chest, reheat, crossover, 2nd reheat
  double k1 = 0, k2 = 0, k3 = 0, k4 = 0, k5 = 0, k6 = 0, k7 = 0, k8 = 0;  ///< HP/LP fractions
};

/// A record with a model this reader does not simulate.
struct DyrUnsupported {
  int bus = 0;
  std::string model;
  std::string id;
  int line = 0;
};

/// A record read as a similar supported model (DyrOptions::replace_similar).
struct DyrReplaced {
  int bus = 0;
  std::string model;  ///< as written in the file (GENROE, GENSAE)
  std::string id;
  int line = 0;
  std::string read_as;  ///< the supported model it was read as (GENROU, GENSAL)
};

/// Everything read from one DYR file, in file order per model.
struct DyrCase {
  std::string source;  ///< file name or "<buffer>"
  std::vector<GenrouParams> genrou;
  std::vector<GenclsParams> gencls;
  std::vector<Ieeex1Params> ieeex1;
  std::vector<Tgov1Params> tgov1;
  std::vector<GensalParams> gensal;
  std::vector<Exdc2Params> exdc2;
  std::vector<SexsParams> sexs;
  std::vector<Ieeeg1Params> ieeeg1;
  std::vector<DyrUnsupported> unsupported;
  std::vector<DyrReplaced> replaced;
};

/// Reader options.
struct DyrOptions {
  /// Record models other than the eight supported ones in `DyrCase::unsupported` instead of
  /// throwing.
  bool allow_unsupported = false;
  /// Read GENROE as GENROU and GENSAE as GENSAL (the same parameters in the same order; only
  /// the saturation curve through S(1.0) and S(1.2) differs: exponential in the file's model,
  /// quadratic here) and list each in `DyrCase::replaced`; docs/plant.md#dyr-files.
  bool replace_similar = false;
};

namespace detail {

struct DyrToken {
  std::string text;
  int line = 0;
  bool quoted = false;
};

[[noreturn]] inline void dyr_fail(const std::string& src, int line, const std::string& what) {
  throw LoadError(src + ":" + std::to_string(line) + ": " + what);
}

inline double dyr_number(const std::string& src, const DyrToken& t, const std::string& model,
                         const char* field) {
  const std::string& s = t.text;
  // Fortran-style exponents (1.0D-3) are accepted as PSS/E writes them.
  std::string buf = s;
  for (char& c : buf)
    if (c == 'd' || c == 'D') c = 'E';
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(buf.c_str(), &end);
  if (t.quoted || buf.empty() || end != buf.c_str() + buf.size())
    dyr_fail(src, t.line, model + " field " + field + ": '" + s + "' is not a number");
  if (!std::isfinite(v))
    dyr_fail(src, t.line, model + " field " + field + ": value '" + s + "' is not finite");
  return v;
}

inline void dyr_require(const std::string& src, int line, const std::string& model,
                        const char* field, double v, bool ok, const char* rule) {
  if (!ok) {
    std::ostringstream os;
    os << model << " field " << field << " = " << v << " violates " << rule;
    dyr_fail(src, line, os.str());
  }
}

inline std::vector<std::vector<DyrToken>> dyr_records(const std::string& src,
                                                      std::string_view text) {
  std::vector<std::vector<DyrToken>> records;
  std::vector<DyrToken> cur;
  int line = 1;
  std::size_t i = 0;
  const std::size_t n = text.size();
  bool skip_to_eol = false;
  int record_line = 0;
  while (i < n) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      ++i;
      skip_to_eol = false;
      continue;
    }
    if (skip_to_eol) {
      ++i;
      continue;
    }
    if (c == '\0') dyr_fail(src, line, "binary data (NUL byte) in DYR text");
    if (std::isspace(static_cast<unsigned char>(c)) || c == ',') {
      ++i;
      continue;
    }
    if (c == '/') {
      // End of record; whatever follows on the line is a comment.
      if (!cur.empty()) records.push_back(std::move(cur));
      cur.clear();
      skip_to_eol = true;
      ++i;
      continue;
    }
    if (c == '@' && i + 1 < n && text[i + 1] == '!') {  // PSS/E comment line marker
      skip_to_eol = true;
      continue;
    }
    if (cur.empty()) record_line = line;
    (void)record_line;
    DyrToken tok;
    tok.line = line;
    if (c == '\'' || c == '"') {
      const char q = c;
      ++i;
      const std::size_t start = i;
      while (i < n && text[i] != q && text[i] != '\n') ++i;
      if (i >= n || text[i] != q) dyr_fail(src, line, "unterminated quoted string");
      tok.text = std::string(text.substr(start, i - start));
      tok.quoted = true;
      ++i;
    } else {
      const std::size_t start = i;
      while (i < n && !std::isspace(static_cast<unsigned char>(text[i])) && text[i] != ',' &&
             text[i] != '/' && text[i] != '\'' && text[i] != '"')
        ++i;
      tok.text = std::string(text.substr(start, i - start));
    }
    cur.push_back(std::move(tok));
  }
  if (!cur.empty())
    dyr_fail(src, cur.front().line,
             "record starting here is not terminated by '/' (truncated file?)");
  return records;
}

inline std::string dyr_trim(std::string s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  std::size_t k = 0;
  while (k < s.size() && std::isspace(static_cast<unsigned char>(s[k]))) ++k;
  return s.substr(k);
}

}  // namespace detail

/// @brief Parse DYR text. @param text the file contents; @param source name used in errors.
/// @throws LoadError naming source, line and field on malformed or unsupported input.
inline DyrCase parse_dyr(std::string_view text, const std::string& source = "<buffer>",
                         const DyrOptions& opt = {}) {
  using detail::dyr_fail;
  using detail::dyr_number;
  using detail::dyr_require;
  DyrCase out;
  out.source = source;
  const auto records = detail::dyr_records(source, text);
  for (const auto& rec : records) {
    const int line = rec.front().line;
    if (rec.size() < 3)
      dyr_fail(
          source, line,
          "record needs at least BUS 'MODEL' ID, got " + std::to_string(rec.size()) + " field(s)");
    const auto& tb = rec[0];
    double busd = 0.0;
    {
      char* end = nullptr;
      busd = std::strtod(tb.text.c_str(), &end);
      if (tb.quoted || tb.text.empty() || end != tb.text.c_str() + tb.text.size() ||
          !std::isfinite(busd) || busd != std::floor(busd) || busd < 1 || busd > 999999)
        dyr_fail(source, line, "field BUS: '" + tb.text + "' is not a bus number");
    }
    const int bus = static_cast<int>(busd);
    std::string model = rec[1].text;
    for (char& ch : model) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    const std::string id = detail::dyr_trim(rec[2].text);
    if (id.empty() || id.size() > 2)
      dyr_fail(source, line, model + " field ID: '" + rec[2].text + "' is not a machine id");
    // GENROE / GENSAE read as GENROU / GENSAL on request (docs/plant.md#dyr-files)
    std::string read_as = model;
    if (opt.replace_similar && (model == "GENROE" || model == "GENSAE")) {
      read_as = model == "GENROE" ? "GENROU" : "GENSAL";
      out.replaced.push_back({bus, model, id, line, read_as});
    }
    const std::size_t np = rec.size() - 3;
    auto expect = [&](std::size_t want) {
      if (np != want)
        dyr_fail(source, line,
                 model + " at bus " + std::to_string(bus) + " needs " + std::to_string(want) +
                     " parameters, got " + std::to_string(np));
    };
    auto num = [&](std::size_t k, const char* field) {
      return dyr_number(source, rec[3 + k], model, field);
    };
    // IEEEX1 and EXDC2: the same 16 parameters in the same order (PSS/E Model Library)
    auto dc_exciter_fields = [&](auto& p) {
      expect(16);
      p.bus = bus;
      p.id = id;
      p.line = line;
      p.tr_s = num(0, "TR");
      p.ka = num(1, "KA");
      p.ta_s = num(2, "TA");
      p.tb_s = num(3, "TB");
      p.tc_s = num(4, "TC");
      p.vrmax = num(5, "VRMAX");
      p.vrmin = num(6, "VRMIN");
      p.ke = num(7, "KE");
      p.te_s = num(8, "TE");
      p.kf = num(9, "KF");
      p.tf_s = num(10, "TF1");
      p.switch_flag = num(11, "SWITCH");
      p.e1 = num(12, "E1");
      p.se1 = num(13, "SE(E1)");
      p.e2 = num(14, "E2");
      p.se2 = num(15, "SE(E2)");
      for (auto [v, f] :
           {std::pair{p.tr_s, "TR"}, std::pair{p.tb_s, "TB"}, std::pair{p.tc_s, "TC"}})
        dyr_require(source, line, model, f, v, v >= 0, ">= 0");
    };
    if (read_as == "GENROU") {
      expect(14);
      GenrouParams p;
      p.bus = bus;
      p.id = id;
      p.line = line;
      p.tdo_p_s = num(0, "T'do");
      p.tdo_pp_s = num(1, "T''do");
      p.tqo_p_s = num(2, "T'qo");
      p.tqo_pp_s = num(3, "T''qo");
      p.h_s = num(4, "H");
      p.d_pu = num(5, "D");
      p.xd = num(6, "Xd");
      p.xq = num(7, "Xq");
      p.xd_p = num(8, "X'd");
      p.xq_p = num(9, "X'q");
      p.xd_pp = num(10, "X''d");
      p.xl = num(11, "Xl");
      p.s10 = num(12, "S(1.0)");
      p.s12 = num(13, "S(1.2)");
      dyr_require(source, line, model, "T'do", p.tdo_p_s, p.tdo_p_s > 0, "T'do > 0");
      dyr_require(source, line, model, "T''do", p.tdo_pp_s, p.tdo_pp_s > 0, "T''do > 0");
      dyr_require(source, line, model, "T'qo", p.tqo_p_s, p.tqo_p_s > 0, "T'qo > 0");
      dyr_require(source, line, model, "T''qo", p.tqo_pp_s, p.tqo_pp_s > 0, "T''qo > 0");
      dyr_require(source, line, model, "H", p.h_s, p.h_s > 0, "H > 0");
      dyr_require(source, line, model, "Xl", p.xl, p.xl >= 0 && p.xl < p.xd_pp, "0 <= Xl < X''d");
      dyr_require(source, line, model, "X''d", p.xd_pp, p.xd_pp < p.xd_p && p.xd_pp < p.xq_p,
                  "X''d < X'd and X''d < X'q");
      dyr_require(source, line, model, "X'd", p.xd_p, p.xd_p <= p.xd, "X'd <= Xd");
      dyr_require(source, line, model, "X'q", p.xq_p, p.xq_p <= p.xq, "X'q <= Xq");
      dyr_require(source, line, model, "S(1.0)", p.s10, p.s10 >= 0, "S(1.0) >= 0");
      dyr_require(source, line, model, "S(1.2)", p.s12, p.s12 >= p.s10, "S(1.2) >= S(1.0)");
      out.genrou.push_back(std::move(p));
    } else if (read_as == "GENCLS") {
      expect(2);
      GenclsParams p;
      p.bus = bus;
      p.id = id;
      p.line = line;
      p.h_s = num(0, "H");
      p.d_pu = num(1, "D");
      dyr_require(source, line, model, "H", p.h_s, p.h_s > 0, "H > 0");
      out.gencls.push_back(std::move(p));
    } else if (read_as == "IEEEX1") {
      Ieeex1Params p;
      dc_exciter_fields(p);
      dyr_require(source, line, model, "TA", p.ta_s, p.ta_s > 0, "TA > 0");
      dyr_require(source, line, model, "TE", p.te_s, p.te_s > 0, "TE > 0");
      dyr_require(source, line, model, "TF1", p.tf_s, p.tf_s > 0, "TF1 > 0");
      dyr_require(source, line, model, "VRMIN", p.vrmin, p.vrmin <= p.vrmax, "VRMIN <= VRMAX");
      dyr_require(source, line, model, "SE(E1)", p.se1, p.se1 >= 0, ">= 0");
      dyr_require(source, line, model, "SE(E2)", p.se2, p.se2 >= 0, ">= 0");
      dyr_require(source, line, model, "E2", p.e2, p.e2 > p.e1 || (p.se1 == 0 && p.se2 == 0),
                  "E2 > E1");
      out.ieeex1.push_back(std::move(p));
    } else if (read_as == "TGOV1") {
      expect(7);
      Tgov1Params p;
      p.bus = bus;
      p.id = id;
      p.line = line;
      p.r_pu = num(0, "R");
      p.t1_s = num(1, "T1");
      p.vmax_pu = num(2, "VMAX");
      p.vmin_pu = num(3, "VMIN");
      p.t2_s = num(4, "T2");
      p.t3_s = num(5, "T3");
      p.dt_pu = num(6, "Dt");
      dyr_require(source, line, model, "R", p.r_pu, p.r_pu > 0, "R > 0");
      dyr_require(source, line, model, "T1", p.t1_s, p.t1_s > 0, "T1 > 0");
      dyr_require(source, line, model, "T2", p.t2_s, p.t2_s >= 0, "T2 >= 0");
      dyr_require(source, line, model, "T3", p.t3_s, p.t3_s >= 0, "T3 >= 0");
      dyr_require(source, line, model, "VMIN", p.vmin_pu, p.vmin_pu <= p.vmax_pu, "VMIN <= VMAX");
      out.tgov1.push_back(std::move(p));
    } else if (read_as == "GENSAL") {
      expect(12);
      GensalParams p;
      p.bus = bus;
      p.id = id;
      p.line = line;
      p.tdo_p_s = num(0, "T'do");
      p.tdo_pp_s = num(1, "T''do");
      p.tqo_pp_s = num(2, "T''qo");
      p.h_s = num(3, "H");
      p.d_pu = num(4, "D");
      p.xd = num(5, "Xd");
      p.xq = num(6, "Xq");
      p.xd_p = num(7, "X'd");
      p.xd_pp = num(8, "X''d");
      p.xl = num(9, "Xl");
      p.s10 = num(10, "S(1.0)");
      p.s12 = num(11, "S(1.2)");
      dyr_require(source, line, model, "T'do", p.tdo_p_s, p.tdo_p_s > 0, "T'do > 0");
      dyr_require(source, line, model, "T''do", p.tdo_pp_s, p.tdo_pp_s > 0, "T''do > 0");
      dyr_require(source, line, model, "T''qo", p.tqo_pp_s, p.tqo_pp_s > 0, "T''qo > 0");
      dyr_require(source, line, model, "H", p.h_s, p.h_s > 0, "H > 0");
      dyr_require(source, line, model, "Xl", p.xl, p.xl >= 0 && p.xl < p.xd_pp, "0 <= Xl < X''d");
      dyr_require(source, line, model, "X''d", p.xd_pp, p.xd_pp < p.xd_p, "X''d < X'd");
      dyr_require(source, line, model, "X'd", p.xd_p, p.xd_p <= p.xd, "X'd <= Xd");
      dyr_require(source, line, model, "Xq", p.xq, p.xq >= p.xd_pp, "Xq >= X''d");
      dyr_require(source, line, model, "S(1.0)", p.s10, p.s10 >= 0, "S(1.0) >= 0");
      dyr_require(source, line, model, "S(1.2)", p.s12, p.s12 >= p.s10, "S(1.2) >= S(1.0)");
      out.gensal.push_back(std::move(p));
    } else if (read_as == "EXDC2") {
      Exdc2Params p;
      dc_exciter_fields(p);
      dyr_require(source, line, model, "KA", p.ka, p.ka > 0, "KA > 0");
      dyr_require(source, line, model, "TA", p.ta_s, p.ta_s > 0, "TA > 0");
      dyr_require(source, line, model, "TE", p.te_s, p.te_s > 0, "TE > 0");
      dyr_require(source, line, model, "TF1", p.tf_s, p.tf_s > 0, "TF1 > 0");
      dyr_require(source, line, model, "VRMAX", p.vrmax, p.vrmax > 0,
                  "VRMAX > 0 (PSS/E's automatic VRMAX for VRMAX = 0 is not simulated)");
      dyr_require(source, line, model, "VRMIN", p.vrmin, p.vrmin <= p.vrmax, "VRMIN <= VRMAX");
      dyr_require(source, line, model, "SE(E1)", p.se1, p.se1 >= 0, ">= 0");
      dyr_require(source, line, model, "SE(E2)", p.se2, p.se2 >= 0, ">= 0");
      dyr_require(source, line, model, "E2", p.e2, p.e2 > p.e1 || (p.se1 == 0 && p.se2 == 0),
                  "E2 > E1");
      out.exdc2.push_back(std::move(p));
    } else if (read_as == "SEXS") {
      expect(6);
      SexsParams p;
      p.bus = bus;
      p.id = id;
      p.line = line;
      p.ta_tb = num(0, "TA/TB");
      p.tb_s = num(1, "TB");
      p.k = num(2, "K");
      p.te_s = num(3, "TE");
      p.emin = num(4, "EMIN");
      p.emax = num(5, "EMAX");
      dyr_require(source, line, model, "TA/TB", p.ta_tb, p.ta_tb >= 0, "TA/TB >= 0");
      dyr_require(source, line, model, "TB", p.tb_s, p.tb_s >= 0, "TB >= 0");
      dyr_require(source, line, model, "K", p.k, p.k > 0, "K > 0");
      dyr_require(source, line, model, "TE", p.te_s, p.te_s >= 0, "TE >= 0");
      dyr_require(source, line, model, "EMIN", p.emin, p.emin <= p.emax, "EMIN <= EMAX");
      out.sexs.push_back(std::move(p));
    } else if (read_as == "IEEEG1") {
      expect(22);
      Ieeeg1Params p;
      p.bus = bus;
      p.id = id;
      p.line = line;
      const double jbus = num(0, "JBUS"), m = num(1, "M");
      dyr_require(source, line, model, "JBUS", jbus, jbus == 0,
                  "JBUS = 0 (a cross-compound low-pressure shaft is not simulated)");
      dyr_require(source, line, model, "M", m, m == 0,
                  "M = 0 (a cross-compound low-pressure shaft is not simulated)");
      p.k = num(2, "K");
      p.t1_s = num(3, "T1");
      p.t2_s = num(4, "T2");
      p.t3_s = num(5, "T3");
      p.uo = num(6, "UO");
      p.uc = num(7, "UC");
      p.pmax = num(8, "PMAX");
      p.pmin = num(9, "PMIN");
      p.t4_s = num(10, "T4");
      p.k1 = num(11, "K1");
      p.k2 = num(12, "K2");
      p.t5_s = num(13, "T5");
      p.k3 = num(14, "K3");
      p.k4 = num(15, "K4");
      p.t6_s = num(16, "T6");
      p.k5 = num(17, "K5");
      p.k6 = num(18, "K6");
      p.t7_s = num(19, "T7");
      p.k7 = num(20, "K7");
      p.k8 = num(21, "K8");
      dyr_require(source, line, model, "K", p.k, p.k >= 0, "K >= 0");
      for (auto [v, f] :
           {std::pair{p.t1_s, "T1"}, std::pair{p.t2_s, "T2"}, std::pair{p.t4_s, "T4"},
            std::pair{p.t5_s, "T5"}, std::pair{p.t6_s, "T6"}, std::pair{p.t7_s, "T7"}})
        dyr_require(source, line, model, f, v, v >= 0, ">= 0");
      dyr_require(source, line, model, "T2", p.t2_s, p.t1_s > 0 || p.t2_s == 0,
                  "T2 = 0 when T1 = 0 (a pure lead is not realisable)");
      dyr_require(source, line, model, "T3", p.t3_s, p.t3_s > 0, "T3 > 0");
      dyr_require(source, line, model, "UO", p.uo, p.uo > 0, "UO > 0");
      dyr_require(source, line, model, "UC", p.uc, p.uc < 0, "UC < 0");
      dyr_require(source, line, model, "PMIN", p.pmin, p.pmin <= p.pmax, "PMIN <= PMAX");
      const double ksum = p.k1 + p.k2 + p.k3 + p.k4 + p.k5 + p.k6 + p.k7 + p.k8;
      dyr_require(source, line, model, "K1..K8", ksum, ksum > 0,
                  "K1 + K2 + ... + K8 > 0 (the turbine must deliver power)");
      out.ieeeg1.push_back(std::move(p));
    } else {
      if (!opt.allow_unsupported)
        dyr_fail(source, line,
                 "unsupported dynamic model '" + model + "' at bus " + std::to_string(bus) +
                     " (supported: GENROU, GENSAL, GENCLS, IEEEX1, EXDC2, SEXS, TGOV1, IEEEG1)");
      out.unsupported.push_back({bus, model, id, line});
    }
  }
  return out;
}

/// @brief Read a DYR file from disk. @throws LoadError if it cannot be opened or is malformed.
inline DyrCase load_dyr(const std::string& path, const DyrOptions& opt = {}) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw LoadError(path + ": cannot open DYR file");
  std::ostringstream ss;
  ss << f.rdbuf();
  return parse_dyr(ss.str(), path, opt);
}

}  // namespace gridshield::power
