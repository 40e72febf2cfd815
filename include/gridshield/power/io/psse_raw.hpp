// SPDX-License-Identifier: MIT
// Reader for PSS/E RAW power-flow files, revisions 32 and 33 (the records a power flow needs).
//
// What is read: case identification (SBASE, REV, base frequency, two title lines), buses,
// loads, fixed shunts, generators (WMOD/WPF, IREG, RMPCT), non-transformer branches, two- and
// three-winding transformers, areas, and switched shunts (held at their initial susceptance
// BINIT). The other sections (DC lines, FACTS, impedance tables, zones, owners, GNE, induction
// machines...) are skipped. docs/psse-raw.md lists what is read, what is refused and what is
// reported.
//
// Reporting policy: every record or field that changes the network but is not modelled
// (skipped sections, WMOD codes outside 0..3, transformer tap control COD > 0 and impedance
// tables TAB != 0, switched-shunt control MODSW != 0, area interchange PDES) is named, with its
// line, in RawCase::notes. Values that parse but are physically absurd (see kRawMaxImpedancePu
// and the other bounds below) are named in RawCase::warnings.
//
// Error policy: every problem throws gridshield::LoadError whose message names the source
// (file name or the name given to parse_raw), the 1-based line number, the section, and the
// field (its position and PSS/E name). A file that ends inside a section or before the
// end-of-data record 'Q' is refused unless RawReadOptions::accept_truncated is set. The reader
// never recurses and consumes each line once, so hostile input (truncated, garbled, binary, huge
// numbers, NaN/Inf) ends in an error, not a crash or a hang.
#pragma once

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "gridshield/core/error.hpp"

namespace gridshield::power {

/// Warning bound: a series R or X (system base, p.u.) above this in magnitude acts as an open
/// branch (R = 1e308 makes the branch carry nothing); also applied to the line charging B.
inline constexpr double kRawMaxImpedancePu = 1.0e3;
/// Warning band for a stored bus voltage VM and a generator setpoint VS, p.u.
inline constexpr double kRawMinVoltagePu = 0.5;
inline constexpr double kRawMaxVoltagePu = 1.5;
/// Warning bound for |PG|, |QG| of a unit and |PL|, |QL| of a load, MW / Mvar.
inline constexpr double kRawMaxPowerMw = 1.0e5;
/// Per-record notes of one kind listed before the rest are only counted.
inline constexpr int kRawMaxNotesPerKind = 10;

/// @brief How parse_raw treats files that are not complete.
struct RawReadOptions {
  /// Accept a file that ends inside a section or before the end-of-data 'Q' (the remaining
  /// sections are taken as empty and RawCase::notes says where the file stopped). Off by
  /// default: such a file is usually an interrupted copy and is refused with a LoadError.
  bool accept_truncated = false;
};

/// @brief One bus record (PSS/E fields I, 'NAME', BASKV, IDE, AREA, ZONE, OWNER, VM, VA).
struct RawBus {
  int number = 0;        ///< I, 1..999997
  std::string name;      ///< NAME, trailing blanks removed
  double base_kv = 0.0;  ///< BASKV, kV
  int type = 1;          ///< IDE: 1 PQ, 2 PV, 3 swing, 4 isolated
  int area = 1;          ///< AREA number
  int zone = 1;          ///< ZONE number
  int owner = 1;         ///< OWNER number
  double vm_pu = 1.0;    ///< VM, solved voltage magnitude, p.u.
  double va_deg = 0.0;   ///< VA, solved voltage angle, degrees
  int line = 0;          ///< line number in the source
};

/// @brief One load record (I, ID, STATUS, AREA, ZONE, PL, QL, IP, IQ, YP, YQ, ...).
struct RawLoad {
  int bus = 0;
  std::string id;
  int status = 1;
  int area = 1;
  int zone = 1;
  double pl_mw = 0.0;    ///< constant-power active load, MW
  double ql_mvar = 0.0;  ///< constant-power reactive load, Mvar
  double ip_mw = 0.0;    ///< constant-current active load, MW at 1 p.u. voltage
  double iq_mvar = 0.0;  ///< constant-current reactive load, Mvar at 1 p.u. voltage
  double yp_mw = 0.0;    ///< constant-admittance active load, MW at 1 p.u. voltage
  double yq_mvar =
      0.0;  ///< constant-admittance reactive load, Mvar at 1 p.u.; negative = inductive
  int line = 0;
};

/// @brief One fixed shunt record (I, ID, STATUS, GL, BL).
struct RawFixedShunt {
  int bus = 0;
  std::string id;
  int status = 1;
  double gl_mw = 0.0;    ///< MW at 1 p.u. voltage
  double bl_mvar = 0.0;  ///< Mvar at 1 p.u. voltage; positive = capacitive
  int line = 0;
};

/// @brief One switched shunt, reduced to its initial susceptance (I, ..., STAT, ..., BINIT).
struct RawSwitchedShunt {
  int bus = 0;
  int status = 1;
  double binit_mvar = 0.0;  ///< Mvar at 1 p.u. voltage; positive = capacitive
  int modsw = 1;            ///< MODSW control mode (0 locked, 1 discrete, 2 continuous, ...)
  double vswhi_pu = 1.0;    ///< VSWHI, upper edge of the voltage band (MODSW 1, 2)
  double vswlo_pu = 1.0;    ///< VSWLO, lower edge
  int swrem = 0;            ///< SWREM, regulated bus (0 = own bus)
  /// Blocks (N_i steps of B_i Mvar each), in file order, up to 8.
  std::vector<std::pair<int, double>> blocks;
  int line = 0;
};

/// @brief One generator record (I, ID, PG, QG, QT, QB, VS, IREG, MBASE, ZR, ZX, RT, XT, GTAP,
///        STAT, RMPCT, PT, PB, ...).
struct RawGenerator {
  int bus = 0;
  std::string id;
  double pg_mw = 0.0;
  double qg_mvar = 0.0;
  double qt_mvar = 9999.0;   ///< QT, maximum reactive output
  double qb_mvar = -9999.0;  ///< QB, minimum reactive output
  double vs_pu = 1.0;        ///< VS, regulated voltage setpoint
  int ireg = 0;              ///< IREG, regulated bus (0 = own bus)
  double mbase_mva = 100.0;  ///< MBASE, machine base
  double zr_pu = 0.0, zx_pu = 1.0, rt_pu = 0.0, xt_pu = 0.0, gtap = 1.0;
  int status = 1;
  double rmpct = 100.0;
  double pt_mw = 9999.0;   ///< PT, maximum active output (9999 = unspecified in this data)
  double pb_mw = -9999.0;  ///< PB, minimum active output
  int wmod = 0;      ///< WMOD (field 27): 0 conventional, 1 QT/QB, 2 limits, 3 fixed Q from WPF
  double wpf = 1.0;  ///< WPF, power factor for WMOD 2 and 3 (field 28)
  int line = 0;
};

/// @brief One non-transformer branch (I, J, CKT, R, X, B, RATEA, RATEB, RATEC, GI, BI, GJ, BJ, ST).
struct RawBranch {
  int from = 0;  ///< I
  int to = 0;    ///< |J| (a negative J only marks the metered end)
  std::string ckt;
  double r_pu = 0.0, x_pu = 0.0, b_pu = 0.0;  ///< system base
  double rate_a_mva = 0.0, rate_b_mva = 0.0, rate_c_mva = 0.0;
  double gi_pu = 0.0, bi_pu = 0.0, gj_pu = 0.0, bj_pu = 0.0;  ///< line-end shunts
  int status = 1;
  int line = 0;
};

/// @brief One two-winding transformer (records 1-4 of the PSS/E transformer block).
struct RawTransformer {
  int from = 0;  ///< I, winding 1 bus
  int to = 0;    ///< J, winding 2 bus
  std::string ckt;
  int cw = 1, cz = 1, cm = 1;     ///< winding-data, impedance-data and magnetising-data codes
  double mag1 = 0.0, mag2 = 0.0;  ///< magnetising G, B (CM=1) or no-load loss W, I0 (CM=2)
  int status = 1;
  std::string name;
  double r12 = 0.0, x12 = 0.0;    ///< winding 1-2 impedance in CZ units
  double sbase12_mva = 100.0;     ///< winding base, MVA
  double windv1 = 1.0;            ///< winding 1 ratio or voltage in CW units
  bool windv1_given = true;       ///< false: WINDV1 left blank (CW = 2: bus base kV applies)
  bool windv2_given = true;       ///< false: WINDV2 left blank
  double nomv1_kv = 0.0;          ///< winding 1 nominal voltage, kV (0 = bus base)
  double ang1_deg = 0.0;          ///< phase shift, degrees
  double rata1_mva = 0.0;         ///< rating A, MVA
  int cod1 = 0;                   ///< COD1, tap control mode (1 voltage; optional, see docs)
  int cont1 = 0;                  ///< CONT1, controlled bus (< 0: on the winding-1 side)
  double rma1 = 1.1, rmi1 = 0.9;  ///< RMA1, RMI1: ratio limits in WINDV1 units
  double vma1 = 1.1, vmi1 = 0.9;  ///< VMA1, VMI1: voltage band of the controlled bus, p.u.
  int ntp1 = 33;                  ///< NTP1, tap positions
  int tab1 = 0;                   ///< TAB1, impedance correction table (not modelled)
  double windv2 = 1.0;
  double nomv2_kv = 0.0;
  int line = 0;  ///< line of record 1
};

/// @brief One three-winding transformer (records 1-5 of the PSS/E transformer block, K != 0).
///        make_network models it as a star: a star-point bus and one branch per winding
///        (docs/psse-raw.md#three-winding-transformers). Index w = 0, 1, 2 is winding 1, 2, 3.
struct RawTransformer3 {
  int bus[3] = {0, 0, 0};  ///< I, J, K: the winding buses
  std::string ckt;
  int cw = 1, cz = 1, cm = 1;     ///< winding-data, impedance-data and magnetising-data codes
  double mag1 = 0.0, mag2 = 0.0;  ///< magnetising G, B (CM=1) or no-load loss W, I0 (CM=2)
  int status = 1;  ///< 0 out, 1 in, 2 winding 2 out, 3 winding 3 out, 4 winding 1 out
  std::string name;
  double r[3] = {0.0, 0.0, 0.0};                ///< R1-2, R2-3, R3-1 in CZ units
  double x[3] = {0.0, 0.0, 0.0};                ///< X1-2, X2-3, X3-1 in CZ units
  double sbase_mva[3] = {100.0, 100.0, 100.0};  ///< SBASE1-2, SBASE2-3, SBASE3-1
  double vmstar_pu = 1.0;                       ///< VMSTAR, stored star-point voltage
  double anstar_deg = 0.0;                      ///< ANSTAR, stored star-point angle
  double windv[3] = {1.0, 1.0, 1.0};            ///< WINDV1..3 in CW units
  bool windv_given[3] = {true, true, true};     ///< false: left blank
  double nomv_kv[3] = {0.0, 0.0, 0.0};          ///< NOMV1..3 (0 = bus base)
  double ang_deg[3] = {0.0, 0.0, 0.0};          ///< ANG1..3, phase shift
  double rata_mva[3] = {0.0, 0.0, 0.0};         ///< RATA1..3
  int cod[3] = {0, 0, 0};                       ///< COD1..3 (tap control, not modelled)
  int cont[3] = {0, 0, 0};
  int tab[3] = {0, 0, 0};  ///< TAB1..3 (impedance correction, not modelled)
  int line = 0;            ///< line of record 1
};

/// @brief One area interchange record (I, ISW, PDES, PTOL, 'ARNAME').
struct RawArea {
  int number = 0;
  int swing_bus = 0;
  double pdes_mw = 0.0;
  double ptol_mw = 10.0;
  std::string name;
  int line = 0;
};

/// @brief Everything read from a RAW file, in file order, in the file's own units.
struct RawCase {
  std::string source;          ///< file name or the name given to parse_raw
  int ic = 0;                  ///< IC change code
  double sbase_mva = 100.0;    ///< system base
  int revision = 32;           ///< 32 or 33
  double base_freq_hz = 60.0;  ///< BASFRQ
  std::string title1, title2;
  std::vector<RawBus> buses;
  std::vector<RawLoad> loads;
  std::vector<RawFixedShunt> fixed_shunts;
  std::vector<RawGenerator> generators;
  std::vector<RawBranch> branches;
  std::vector<RawTransformer> transformers;
  std::vector<RawTransformer3> transformers3;  ///< three-winding transformers, in file order
  std::vector<RawArea> areas;
  std::vector<RawSwitchedShunt> switched_shunts;
  std::vector<std::string> notes;     ///< what was skipped or assumed, one sentence each
  std::vector<std::string> warnings;  ///< physically absurd values, naming record and field
};

namespace detail {

/// One field of a record line: its text and whether it was present (empty = default).
struct RawField {
  std::string text;
  bool empty = true;
};

inline std::string trim_copy(std::string_view s) {
  std::size_t a = 0, b = s.size();
  while (a < b && (s[a] == ' ' || s[a] == '\t')) ++a;
  while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\t')) --b;
  return std::string(s.substr(a, b - a));
}

/// Splits one record line into fields: commas or blanks separate, quotes ('..' or "..") group,
/// '/' outside quotes starts a comment, two commas in a row give an empty (default) field.
inline std::vector<RawField> split_raw_line(std::string_view s, const std::string& where) {
  std::vector<RawField> out;
  std::size_t i = 0;
  bool expect_field = true;  // true at line start and right after a comma
  while (i < s.size()) {
    const char c = s[i];
    if (c == ' ' || c == '\t') {
      ++i;
      continue;
    }
    if (c == '/') break;
    if (c == ',') {
      if (expect_field) out.push_back(RawField{});
      expect_field = true;
      ++i;
      continue;
    }
    RawField f;
    f.empty = false;
    if (c == '\'' || c == '"') {
      // A doubled quote inside a quoted string stands for the quote itself ('1'' DROP').
      std::string q;
      std::size_t k = i + 1;
      for (;;) {
        const std::size_t close = s.find(c, k);
        if (close == std::string_view::npos)
          throw LoadError(where + ": unterminated quoted string starting at column " +
                          std::to_string(i + 1));
        q.append(s.substr(k, close - k));
        if (close + 1 < s.size() && s[close + 1] == c) {
          q.push_back(c);
          k = close + 2;
          continue;
        }
        i = close + 1;
        break;
      }
      f.text = trim_copy(q);
    } else {
      const std::size_t start = i;
      while (i < s.size() && s[i] != ',' && s[i] != ' ' && s[i] != '\t' && s[i] != '/') ++i;
      f.text = std::string(s.substr(start, i - start));
    }
    out.push_back(std::move(f));
    expect_field = false;
  }
  return out;
}

/// Reads typed fields of one record, naming source, line, section and field on error.
class RawRecord {
 public:
  RawRecord(std::vector<RawField> fields, const std::string& source, int line,
            std::string_view section)
      : f_(std::move(fields)), source_(source), line_(line), section_(section) {}

  [[nodiscard]] std::size_t size() const noexcept { return f_.size(); }
  [[nodiscard]] bool has(std::size_t k) const noexcept { return k < f_.size() && !f_[k].empty; }

  [[nodiscard]] std::string where(std::size_t k, std::string_view name) const {
    return source_ + ":" + std::to_string(line_) + ": " + std::string(section_) +
           " record, field " + std::to_string(k + 1) + " (" + std::string(name) + ")";
  }

  [[nodiscard]] double real(std::size_t k, std::string_view name,
                            std::optional<double> def = std::nullopt) const {
    if (!has(k)) {
      if (def) return *def;
      throw LoadError(where(k, name) + ": missing (record has " + std::to_string(f_.size()) +
                      " fields)");
    }
    std::string t = f_[k].text;
    for (char& ch : t)
      if (ch == 'D' || ch == 'd') ch = 'E';  // Fortran double-precision exponent
    const char* b = t.data();
    const char* e = t.data() + t.size();
    if (b != e && *b == '+') ++b;
    double v = 0.0;
    const auto r = std::from_chars(b, e, v);
    if (r.ec != std::errc() || r.ptr != e || b == e)
      throw LoadError(where(k, name) + ": not a number: '" + f_[k].text + "'");
    if (!std::isfinite(v)) throw LoadError(where(k, name) + ": not finite: '" + f_[k].text + "'");
    return v;
  }

  [[nodiscard]] int integer(std::size_t k, std::string_view name,
                            std::optional<int> def = std::nullopt) const {
    if (!has(k)) {
      if (def) return *def;
      throw LoadError(where(k, name) + ": missing (record has " + std::to_string(f_.size()) +
                      " fields)");
    }
    const std::string& t = f_[k].text;
    const char* b = t.data();
    const char* e = t.data() + t.size();
    if (b != e && *b == '+') ++b;
    int v = 0;
    const auto r = std::from_chars(b, e, v);
    if (r.ec == std::errc() && r.ptr == e && b != e) return v;
    // Some writers print integers as reals ("1.0"): accept exact integral values only.
    const double d = real(k, name);
    if (d != std::floor(d) || std::fabs(d) > 2.0e9)
      throw LoadError(where(k, name) + ": not an integer: '" + t + "'");
    return static_cast<int>(d);
  }

  [[nodiscard]] std::string text(std::size_t k, std::string_view name,
                                 std::optional<std::string> def = std::nullopt) const {
    if (!has(k)) {
      if (def) return *def;
      throw LoadError(where(k, name) + ": missing");
    }
    return f_[k].text;
  }

  [[nodiscard]] int bus_number(std::size_t k, std::string_view name,
                               bool allow_negative = false) const {
    int v = integer(k, name);
    if (allow_negative && v < 0) v = -v;
    if (v < 1 || v > 999997)
      throw LoadError(where(k, name) + ": bus number " + std::to_string(v) + " outside 1..999997");
    return v;
  }

 private:
  std::vector<RawField> f_;
  const std::string& source_;
  int line_;
  std::string_view section_;
};

/// Line cursor over the text; handles \n, \r\n and \r endings and counts lines from 1.
class RawLines {
 public:
  explicit RawLines(std::string_view text) : text_(text) {}
  bool next(std::string_view& out) {
    if (pos_ >= text_.size()) return false;
    std::size_t e = pos_;
    while (e < text_.size() && text_[e] != '\n' && text_[e] != '\r') ++e;
    out = text_.substr(pos_, e - pos_);
    if (e < text_.size() && text_[e] == '\r' && e + 1 < text_.size() && text_[e + 1] == '\n')
      pos_ = e + 2;
    else
      pos_ = e + 1;
    ++line_;
    return true;
  }
  [[nodiscard]] int line() const noexcept { return line_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  int line_ = 0;
};

/// True for a section terminator ("0 / End of ...") or the end-of-data mark "Q".
inline bool raw_is_terminator(const std::vector<RawField>& f, bool& is_q) {
  is_q = false;
  if (f.empty() || f[0].empty) return false;
  if (f[0].text == "Q" || f[0].text == "q") {
    is_q = true;
    return true;
  }
  return f[0].text == "0" && (f.size() == 1 || f[1].empty);
}

/// Short decimal form of a bound for messages (1000, 0.5, 1e+05).
inline std::string raw_num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

inline std::string rstrip(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.pop_back();
  return s;
}

}  // namespace detail

/// @brief Parses RAW text (revision 32 or 33).
/// @param[in] text         the whole file content
/// @param[in] source_name  name used in error messages and RawCase::source (e.g. the path)
/// @param[in] opts         RawReadOptions::accept_truncated accepts a cut-off file with a note
/// @return every record read, in file order, in PSS/E units; RawCase::notes names what is not
///         modelled, RawCase::warnings what looks physically absurd
/// @throws LoadError naming source, line, section and field on any malformed or truncated input
inline RawCase parse_raw(std::string_view text, const std::string& source_name,
                         const RawReadOptions& opts = {}) {
  using detail::RawRecord;
  RawCase rc;
  // Per-record notes of one kind: the first kRawMaxNotesPerKind are listed, the rest counted.
  enum NoteKind { kNoteXfmr3, kNoteWmod, kNoteCod, kNoteTab, kNoteModsw, kNoteKinds };
  int note_count[kNoteKinds] = {0, 0, 0, 0, 0};
  auto note = [&](NoteKind k, std::string msg) {
    if (note_count[k]++ < kRawMaxNotesPerKind) rc.notes.push_back(std::move(msg));
  };
  auto warn_abs = [&](const RawRecord& r, std::size_t k, std::string_view name, double v,
                      double bound, std::string_view unit, std::string_view why) {
    if (std::fabs(v) > bound)
      rc.warnings.push_back(r.where(k, name) + ": " + std::string(name) + " = " + r.text(k, name) +
                            " " + std::string(unit) + " exceeds " + detail::raw_num(bound) + " " +
                            std::string(unit) + " in magnitude" + std::string(why));
  };
  auto warn_negative = [&](const RawRecord& r, std::size_t k, std::string_view name, double v) {
    if (v < 0.0)
      rc.warnings.push_back(r.where(k, name) + ": negative rating " + r.text(k, name) + " MVA");
  };
  auto warn_voltage = [&](const RawRecord& r, std::size_t k, std::string_view name, double v) {
    if (v < kRawMinVoltagePu || v > kRawMaxVoltagePu)
      rc.warnings.push_back(r.where(k, name) + ": voltage " + r.text(k, name) + " p.u. outside [" +
                            detail::raw_num(kRawMinVoltagePu) + ", " +
                            detail::raw_num(kRawMaxVoltagePu) + "] p.u.");
  };
  rc.source = source_name;
  detail::RawLines lines(text);
  std::string_view ln;

  if (text.find('\0') != std::string_view::npos)
    throw LoadError(source_name + ": contains NUL bytes (binary file, not a PSS/E RAW text)");

  // --- case identification: three lines ---
  if (!lines.next(ln))
    throw LoadError(source_name + ":1: empty file (no case identification line)");
  {
    RawRecord r(detail::split_raw_line(ln, source_name + ":1"), rc.source, 1,
                "case identification");
    rc.ic = r.integer(0, "IC", 0);
    rc.sbase_mva = r.real(1, "SBASE", 100.0);
    if (!(rc.sbase_mva > 0.0))
      throw LoadError(r.where(1, "SBASE") + ": must be positive, got " +
                      std::to_string(rc.sbase_mva));
    rc.revision = r.integer(2, "REV");
    if (rc.revision != 32 && rc.revision != 33)
      throw LoadError(r.where(2, "REV") + ": revision " + std::to_string(rc.revision) +
                      " not supported (this reader reads revisions 32 and 33)");
    rc.base_freq_hz = r.real(5, "BASFRQ", 60.0);
    if (!(rc.base_freq_hz > 0.0)) throw LoadError(r.where(5, "BASFRQ") + ": must be positive");
  }
  if (!lines.next(ln)) throw LoadError(source_name + ":2: file ends before title line 1");
  rc.title1 = detail::rstrip(std::string(ln));
  if (!lines.next(ln)) throw LoadError(source_name + ":3: file ends before title line 2");
  rc.title2 = detail::rstrip(std::string(ln));

  // Section order of revisions 32 and 33 (33 adds induction machines at the end).
  enum Sec {
    kBus,
    kLoad,
    kFixedShunt,
    kGen,
    kBranch,
    kXfmr,
    kArea,
    kTwoTermDc,
    kVscDc,
    kImpCorr,
    kMultiTermDc,
    kMultiSection,
    kZone,
    kInterArea,
    kOwner,
    kFacts,
    kSwitchedShunt,
    kGne,
    kInduction,
    kSecCount
  };
  static constexpr std::string_view kNames[kSecCount] = {"bus",
                                                         "load",
                                                         "fixed shunt",
                                                         "generator",
                                                         "branch",
                                                         "transformer",
                                                         "area interchange",
                                                         "two-terminal dc line",
                                                         "vsc dc line",
                                                         "impedance correction table",
                                                         "multi-terminal dc line",
                                                         "multi-section line",
                                                         "zone",
                                                         "inter-area transfer",
                                                         "owner",
                                                         "facts device",
                                                         "switched shunt",
                                                         "gne device",
                                                         "induction machine"};
  const int last_sec = rc.revision == 33 ? kInduction : kGne;

  bool ended_q = false;
  for (int sec = kBus; sec <= last_sec && !ended_q; ++sec) {
    const std::string_view sname = kNames[sec];
    int skipped = 0, first_skipped = 0, last_skipped = 0;
    int records = 0;             // record lines seen in this section
    bool cut_in_record = false;  // the file ends inside a multi-line transformer record
    bool terminated = false;
    while (!cut_in_record && lines.next(ln)) {
      const int lno = lines.line();
      const std::string where = source_name + ":" + std::to_string(lno);
      auto fields = detail::split_raw_line(ln, where + ": " + std::string(sname) + " record");
      bool is_q = false;
      if (detail::raw_is_terminator(fields, is_q)) {
        terminated = true;
        ended_q = is_q;
        break;
      }
      if (fields.empty()) continue;  // blank or comment-only line
      ++records;
      RawRecord r(std::move(fields), rc.source, lno, sname);
      switch (sec) {
        case kBus: {
          RawBus b;
          b.line = lno;
          b.number = r.bus_number(0, "I");
          b.name = r.text(1, "NAME", std::string{});
          b.base_kv = r.real(2, "BASKV", 0.0);
          if (b.base_kv < 0.0) throw LoadError(r.where(2, "BASKV") + ": negative base voltage");
          b.type = r.integer(3, "IDE", 1);
          if (b.type < 1 || b.type > 4)
            throw LoadError(r.where(3, "IDE") + ": bus type " + std::to_string(b.type) +
                            " not in 1..4");
          b.area = r.integer(4, "AREA", 1);
          b.zone = r.integer(5, "ZONE", 1);
          b.owner = r.integer(6, "OWNER", 1);
          b.vm_pu = r.real(7, "VM", 1.0);
          if (b.vm_pu <= 0.0 || b.vm_pu > 10.0)
            throw LoadError(r.where(7, "VM") + ": voltage magnitude " + r.text(7, "VM") +
                            " outside (0, 10] p.u.");
          if (b.type != 4) warn_voltage(r, 7, "VM", b.vm_pu);
          b.va_deg = r.real(8, "VA", 0.0);
          if (std::fabs(b.va_deg) > 1.0e5)
            throw LoadError(r.where(8, "VA") + ": angle out of range");
          rc.buses.push_back(std::move(b));
          break;
        }
        case kLoad: {
          RawLoad l;
          l.line = lno;
          l.bus = r.bus_number(0, "I");
          l.id = r.text(1, "ID", std::string("1"));
          l.status = r.integer(2, "STATUS", 1);
          l.area = r.integer(3, "AREA", 1);
          l.zone = r.integer(4, "ZONE", 1);
          l.pl_mw = r.real(5, "PL", 0.0);
          l.ql_mvar = r.real(6, "QL", 0.0);
          l.ip_mw = r.real(7, "IP", 0.0);
          l.iq_mvar = r.real(8, "IQ", 0.0);
          l.yp_mw = r.real(9, "YP", 0.0);
          l.yq_mvar = r.real(10, "YQ", 0.0);
          warn_abs(r, 5, "PL", l.pl_mw, kRawMaxPowerMw, "MW", "");
          warn_abs(r, 6, "QL", l.ql_mvar, kRawMaxPowerMw, "Mvar", "");
          rc.loads.push_back(std::move(l));
          break;
        }
        case kFixedShunt: {
          RawFixedShunt s;
          s.line = lno;
          s.bus = r.bus_number(0, "I");
          s.id = r.text(1, "ID", std::string("1"));
          s.status = r.integer(2, "STATUS", 1);
          s.gl_mw = r.real(3, "GL", 0.0);
          s.bl_mvar = r.real(4, "BL", 0.0);
          rc.fixed_shunts.push_back(std::move(s));
          break;
        }
        case kGen: {
          RawGenerator g;
          g.line = lno;
          g.bus = r.bus_number(0, "I");
          g.id = r.text(1, "ID", std::string("1"));
          g.pg_mw = r.real(2, "PG", 0.0);
          g.qg_mvar = r.real(3, "QG", 0.0);
          g.qt_mvar = r.real(4, "QT", 9999.0);
          g.qb_mvar = r.real(5, "QB", -9999.0);
          if (g.qb_mvar > g.qt_mvar)
            throw LoadError(r.where(5, "QB") + ": QB " + r.text(5, "QB") + " exceeds QT " +
                            r.text(4, "QT"));
          g.vs_pu = r.real(6, "VS", 1.0);
          if (g.vs_pu <= 0.0 || g.vs_pu > 10.0)
            throw LoadError(r.where(6, "VS") + ": voltage setpoint outside (0, 10] p.u.");
          warn_voltage(r, 6, "VS", g.vs_pu);
          warn_abs(r, 2, "PG", g.pg_mw, kRawMaxPowerMw, "MW", "");
          warn_abs(r, 3, "QG", g.qg_mvar, kRawMaxPowerMw, "Mvar", "");
          g.ireg = r.integer(7, "IREG", 0);
          if (g.ireg < 0) g.ireg = -g.ireg;
          g.mbase_mva = r.real(8, "MBASE", rc.sbase_mva);
          if (!(g.mbase_mva > 0.0)) throw LoadError(r.where(8, "MBASE") + ": must be positive");
          g.zr_pu = r.real(9, "ZR", 0.0);
          g.zx_pu = r.real(10, "ZX", 1.0);
          g.rt_pu = r.real(11, "RT", 0.0);
          g.xt_pu = r.real(12, "XT", 0.0);
          g.gtap = r.real(13, "GTAP", 1.0);
          g.status = r.integer(14, "STAT", 1);
          g.rmpct = r.real(15, "RMPCT", 100.0);
          g.pt_mw = r.real(16, "PT", 9999.0);
          g.pb_mw = r.real(17, "PB", -9999.0);
          // WMOD and WPF follow the four owner pairs O1,F1..O4,F4 (fields 19-26).
          g.wmod = r.integer(26, "WMOD", 0);
          g.wpf = r.real(27, "WPF", 1.0);
          // WMOD 1: QT/QB as given; 2: +-|PG| tan(acos WPF); 3: Q fixed at PG tan(acos WPF)
          // (docs/psse-raw.md#generators). Other codes are not PSS/E 32/33 codes: reported.
          if ((g.wmod == 2 || g.wmod == 3) && g.status != 0 &&
              (!(std::fabs(g.wpf) > 0.0) || std::fabs(g.wpf) > 1.0))
            throw LoadError(r.where(27, "WPF") + ": power factor " + r.text(27, "WPF", "1.0") +
                            " with WMOD " + std::to_string(g.wmod) +
                            " must be in [-1, 0) or (0, 1]");
          if (g.wmod < 0 || g.wmod > 3)
            note(kNoteWmod, r.where(26, "WMOD") + ": wind machine control mode " +
                                std::to_string(g.wmod) + " at bus " + std::to_string(g.bus) +
                                " not modelled; treated as a conventional unit (QT/QB limits, "
                                "VS setpoint)");
          rc.generators.push_back(std::move(g));
          break;
        }
        case kBranch: {
          RawBranch b;
          b.line = lno;
          b.from = r.bus_number(0, "I", true);
          b.to = r.bus_number(1, "J", true);
          if (b.from == b.to)
            throw LoadError(r.where(1, "J") + ": branch connects bus " + std::to_string(b.from) +
                            " to itself");
          b.ckt = r.text(2, "CKT", std::string("1"));
          b.r_pu = r.real(3, "R");
          b.x_pu = r.real(4, "X");
          b.b_pu = r.real(5, "B", 0.0);
          b.rate_a_mva = r.real(6, "RATEA", 0.0);
          b.rate_b_mva = r.real(7, "RATEB", 0.0);
          b.rate_c_mva = r.real(8, "RATEC", 0.0);
          b.gi_pu = r.real(9, "GI", 0.0);
          b.bi_pu = r.real(10, "BI", 0.0);
          b.gj_pu = r.real(11, "GJ", 0.0);
          b.bj_pu = r.real(12, "BJ", 0.0);
          b.status = r.integer(13, "ST", 1);
          constexpr std::string_view open = ": the branch acts as open";
          warn_abs(r, 3, "R", b.r_pu, kRawMaxImpedancePu, "p.u.", open);
          warn_abs(r, 4, "X", b.x_pu, kRawMaxImpedancePu, "p.u.", open);
          warn_abs(r, 5, "B", b.b_pu, kRawMaxImpedancePu, "p.u.", "");
          warn_negative(r, 6, "RATEA", b.rate_a_mva);
          warn_negative(r, 7, "RATEB", b.rate_b_mva);
          warn_negative(r, 8, "RATEC", b.rate_c_mva);
          rc.branches.push_back(std::move(b));
          break;
        }
        case kXfmr: {
          const int k_bus = r.integer(2, "K", 0);
          const int nrec = k_bus == 0 ? 4 : 5;
          std::vector<RawRecord> recs;
          recs.push_back(std::move(r));
          for (int q = 1; q < nrec; ++q) {
            const bool more = lines.next(ln);
            if (!more && opts.accept_truncated) {
              cut_in_record = true;
              break;
            }
            if (!more)
              throw LoadError(source_name + ":" + std::to_string(lines.line() + 1) +
                              ": transformer record starting at line " + std::to_string(lno) +
                              " is truncated (file ends in record line " + std::to_string(q + 1) +
                              " of " + std::to_string(nrec) + ")");
            const int l2 = lines.line();
            auto f2 = detail::split_raw_line(
                ln, source_name + ":" + std::to_string(l2) + ": transformer record");
            bool q2 = false;
            if (detail::raw_is_terminator(f2, q2) || f2.empty())
              throw LoadError(source_name + ":" + std::to_string(l2) +
                              ": transformer record starting at line " + std::to_string(lno) +
                              " is truncated (expected record line " + std::to_string(q + 1) +
                              " of " + std::to_string(nrec) + ")");
            recs.emplace_back(std::move(f2), rc.source, l2, sname);
          }
          if (cut_in_record) break;
          if (k_bus != 0) {
            const RawRecord& r1 = recs[0];
            const RawRecord& r2 = recs[1];
            RawTransformer3 t;
            t.line = lno;
            t.bus[0] = r1.bus_number(0, "I");
            t.bus[1] = r1.bus_number(1, "J");
            t.bus[2] = r1.bus_number(2, "K");
            if (t.bus[0] == t.bus[1] || t.bus[1] == t.bus[2] || t.bus[0] == t.bus[2])
              throw LoadError(r1.where(2, "K") + ": three-winding transformer " +
                              std::to_string(t.bus[0]) + "-" + std::to_string(t.bus[1]) + "-" +
                              std::to_string(t.bus[2]) + " names one bus twice");
            t.ckt = r1.text(3, "CKT", std::string("1"));
            t.cw = r1.integer(4, "CW", 1);
            t.cz = r1.integer(5, "CZ", 1);
            t.cm = r1.integer(6, "CM", 1);
            if (t.cw < 1 || t.cw > 3) throw LoadError(r1.where(4, "CW") + ": code not in 1..3");
            if (t.cz < 1 || t.cz > 3) throw LoadError(r1.where(5, "CZ") + ": code not in 1..3");
            if (t.cm < 1 || t.cm > 2) throw LoadError(r1.where(6, "CM") + ": code not in 1..2");
            t.mag1 = r1.real(7, "MAG1", 0.0);
            t.mag2 = r1.real(8, "MAG2", 0.0);
            t.name = r1.text(10, "NAME", std::string{});
            t.status = r1.integer(11, "STAT", 1);
            if (t.status < 0 || t.status > 4)
              throw LoadError(r1.where(11, "STAT") + ": status " + std::to_string(t.status) +
                              " not in 0..4");
            static constexpr std::string_view kR[3] = {"R1-2", "R2-3", "R3-1"};
            static constexpr std::string_view kX[3] = {"X1-2", "X2-3", "X3-1"};
            static constexpr std::string_view kS[3] = {"SBASE1-2", "SBASE2-3", "SBASE3-1"};
            for (std::size_t w = 0; w < 3; ++w) {
              t.r[w] = r2.real(3 * w, kR[w], 0.0);
              t.x[w] = r2.real(3 * w + 1, kX[w]);
              t.sbase_mva[w] = r2.real(3 * w + 2, kS[w], rc.sbase_mva);
              if (!(t.sbase_mva[w] > 0.0))
                throw LoadError(r2.where(3 * w + 2, kS[w]) + ": must be positive");
            }
            t.vmstar_pu = r2.real(9, "VMSTAR", 1.0);
            if (t.vmstar_pu <= 0.0 || t.vmstar_pu > 10.0)
              throw LoadError(r2.where(9, "VMSTAR") + ": voltage outside (0, 10] p.u.");
            t.anstar_deg = r2.real(10, "ANSTAR", 0.0);
            static constexpr std::string_view kW[3] = {"WINDV1", "WINDV2", "WINDV3"};
            static constexpr std::string_view kN[3] = {"NOMV1", "NOMV2", "NOMV3"};
            static constexpr std::string_view kA[3] = {"ANG1", "ANG2", "ANG3"};
            static constexpr std::string_view kRa[3] = {"RATA1", "RATA2", "RATA3"};
            static constexpr std::string_view kC[3] = {"COD1", "COD2", "COD3"};
            static constexpr std::string_view kCo[3] = {"CONT1", "CONT2", "CONT3"};
            static constexpr std::string_view kT[3] = {"TAB1", "TAB2", "TAB3"};
            const std::string id = std::to_string(t.bus[0]) + "-" + std::to_string(t.bus[1]) + "-" +
                                   std::to_string(t.bus[2]) + " ckt '" + t.ckt + "'";
            for (std::size_t w = 0; w < 3; ++w) {
              const RawRecord& rw = recs[2 + w];
              t.windv_given[w] = rw.has(0);
              t.windv[w] = rw.real(0, kW[w], t.cw == 2 ? 0.0 : 1.0);
              if (t.cw != 2 && !(t.windv[w] > 0.0))
                throw LoadError(rw.where(0, kW[w]) + ": winding ratio must be positive");
              t.nomv_kv[w] = rw.real(1, kN[w], 0.0);
              t.ang_deg[w] = rw.real(2, kA[w], 0.0);
              if (std::fabs(t.ang_deg[w]) > 180.0)
                throw LoadError(rw.where(2, kA[w]) + ": phase shift outside [-180, 180] degrees");
              t.rata_mva[w] = rw.real(3, kRa[w], 0.0);
              warn_negative(rw, 3, kRa[w], t.rata_mva[w]);
              t.cod[w] = rw.integer(6, kC[w], 0);
              t.cont[w] = rw.integer(7, kCo[w], 0);
              t.tab[w] = rw.integer(13, kT[w], 0);
              if (t.cod[w] > 0)
                note(kNoteCod, rw.where(6, kC[w]) + ": three-winding transformer " + id +
                                   ", winding " + std::to_string(w + 1) + ": tap control mode " +
                                   std::to_string(t.cod[w]) + " (" + std::string(kCo[w]) + " " +
                                   std::to_string(t.cont[w]) +
                                   ") not modelled; the ratio stays at " + std::string(kW[w]));
              if (t.tab[w] != 0)
                note(kNoteTab, rw.where(13, kT[w]) + ": three-winding transformer " + id +
                                   ", winding " + std::to_string(w + 1) +
                                   ": impedance correction table " + std::to_string(t.tab[w]) +
                                   " not applied; the impedances are as given");
            }
            rc.transformers3.push_back(std::move(t));
            break;
          }
          const RawRecord& r1 = recs[0];
          const RawRecord& r2 = recs[1];
          const RawRecord& r3 = recs[2];
          const RawRecord& r4 = recs[3];
          RawTransformer t;
          t.line = lno;
          t.from = r1.bus_number(0, "I");
          t.to = r1.bus_number(1, "J");
          if (t.from == t.to)
            throw LoadError(r1.where(1, "J") + ": transformer connects bus " +
                            std::to_string(t.from) + " to itself");
          t.ckt = r1.text(3, "CKT", std::string("1"));
          t.cw = r1.integer(4, "CW", 1);
          t.cz = r1.integer(5, "CZ", 1);
          t.cm = r1.integer(6, "CM", 1);
          if (t.cw < 1 || t.cw > 3) throw LoadError(r1.where(4, "CW") + ": code not in 1..3");
          if (t.cz < 1 || t.cz > 3) throw LoadError(r1.where(5, "CZ") + ": code not in 1..3");
          if (t.cm < 1 || t.cm > 2) throw LoadError(r1.where(6, "CM") + ": code not in 1..2");
          t.mag1 = r1.real(7, "MAG1", 0.0);
          t.mag2 = r1.real(8, "MAG2", 0.0);
          t.name = r1.text(10, "NAME", std::string{});
          t.status = r1.integer(11, "STAT", 1);
          t.r12 = r2.real(0, "R1-2", 0.0);
          t.x12 = r2.real(1, "X1-2");
          t.sbase12_mva = r2.real(2, "SBASE1-2", rc.sbase_mva);
          if (!(t.sbase12_mva > 0.0))
            throw LoadError(r2.where(2, "SBASE1-2") + ": must be positive");
          t.windv1 = r3.real(0, "WINDV1", t.cw == 2 ? 0.0 : 1.0);
          t.nomv1_kv = r3.real(1, "NOMV1", 0.0);
          t.ang1_deg = r3.real(2, "ANG1", 0.0);
          if (std::fabs(t.ang1_deg) > 180.0)
            throw LoadError(r3.where(2, "ANG1") + ": phase shift outside [-180, 180] degrees");
          t.rata1_mva = r3.real(3, "RATA1", 0.0);
          t.cod1 = r3.integer(6, "COD1", 0);
          t.cont1 = r3.integer(7, "CONT1", 0);
          t.rma1 = r3.real(8, "RMA1", 1.1);
          t.rmi1 = r3.real(9, "RMI1", 0.9);
          t.vma1 = r3.real(10, "VMA1", 1.1);
          t.vmi1 = r3.real(11, "VMI1", 0.9);
          t.ntp1 = r3.integer(12, "NTP1", 33);
          if (t.cod1 == 1 && (t.ntp1 < 2 || !(t.rma1 > t.rmi1) || !(t.vma1 >= t.vmi1)))
            note(kNoteCod, r3.where(8, "RMA1") + ": transformer " + std::to_string(t.from) + "-" +
                               std::to_string(t.to) + " ckt '" + t.ckt +
                               "': tap control range unusable (needs RMA1 > RMI1, VMA1 >= VMI1, "
                               "NTP1 >= 2); the ratio stays at WINDV1/WINDV2 even with "
                               "PowerFlowOptions::tap_control");
          t.tab1 = r3.integer(13, "TAB1", 0);
          t.windv1_given = r3.has(0);
          t.windv2 = r4.real(0, "WINDV2", t.cw == 2 ? 0.0 : 1.0);
          t.windv2_given = r4.has(0);
          t.nomv2_kv = r4.real(1, "NOMV2", 0.0);
          warn_negative(r3, 3, "RATA1", t.rata1_mva);
          if (t.cod1 > 0)
            note(kNoteCod, r3.where(6, "COD1") + ": transformer " + std::to_string(t.from) + "-" +
                               std::to_string(t.to) + " ckt '" + t.ckt + "': tap control mode " +
                               std::to_string(t.cod1) + " (CONT1 " + std::to_string(t.cont1) +
                               (t.cod1 == 1 && t.cont1 != 0
                                    ? ") off by default; the ratio stays at WINDV1/WINDV2 unless "
                                      "PowerFlowOptions::tap_control"
                                    : ") not modelled; the ratio stays at WINDV1/WINDV2"));
          if (t.tab1 != 0)
            note(kNoteTab, r3.where(13, "TAB1") + ": transformer " + std::to_string(t.from) + "-" +
                               std::to_string(t.to) + " ckt '" + t.ckt +
                               "': impedance correction table " + std::to_string(t.tab1) +
                               " not applied; the impedance is R1-2/X1-2 as given");
          if (t.cw != 2 && (!(t.windv1 > 0.0) || !(t.windv2 > 0.0)))
            throw LoadError(r3.where(0, "WINDV1") + ": winding ratios must be positive");
          rc.transformers.push_back(std::move(t));
          break;
        }
        case kArea: {
          RawArea a;
          a.line = lno;
          a.number = r.integer(0, "I");
          if (a.number < 1 || a.number > 9999)
            throw LoadError(r.where(0, "I") + ": area number outside 1..9999");
          a.swing_bus = r.integer(1, "ISW", 0);
          a.pdes_mw = r.real(2, "PDES", 0.0);
          a.ptol_mw = r.real(3, "PTOL", 10.0);
          a.name = r.text(4, "ARNAME", std::string{});
          rc.areas.push_back(std::move(a));
          break;
        }
        case kSwitchedShunt: {
          RawSwitchedShunt s;
          s.line = lno;
          s.bus = r.bus_number(0, "I");
          s.status = r.integer(3, "STAT", 1);
          s.binit_mvar = r.real(9, "BINIT", 0.0);
          s.modsw = r.integer(1, "MODSW", 1);
          s.vswhi_pu = r.real(4, "VSWHI", 1.0);
          s.vswlo_pu = r.real(5, "VSWLO", 1.0);
          s.swrem = r.integer(6, "SWREM", 0);
          if (s.swrem < 0) s.swrem = -s.swrem;
          for (std::size_t k = 0; k < 8; ++k) {
            static constexpr std::string_view kN[8] = {"N1", "N2", "N3", "N4",
                                                       "N5", "N6", "N7", "N8"};
            static constexpr std::string_view kB[8] = {"B1", "B2", "B3", "B4",
                                                       "B5", "B6", "B7", "B8"};
            if (!r.has(10 + 2 * k)) break;
            const int nk = r.integer(10 + 2 * k, kN[k]);
            const double bk = r.real(11 + 2 * k, kB[k], 0.0);
            if (nk < 0 || nk > 9999)
              throw LoadError(r.where(10 + 2 * k, kN[k]) + ": steps outside 0..9999");
            if (nk > 0 && bk != 0.0) s.blocks.emplace_back(nk, bk);
          }
          if (s.modsw == 1 && s.status != 0 && !(s.vswhi_pu >= s.vswlo_pu))
            note(kNoteModsw, r.where(4, "VSWHI") + ": switched shunt at bus " +
                                 std::to_string(s.bus) +
                                 ": VSWHI below VSWLO; held at BINIT even with "
                                 "PowerFlowOptions::switched_shunt_control");
          if (s.modsw != 0 && s.status != 0)
            note(kNoteModsw,
                 r.where(1, "MODSW") + ": switched shunt at bus " + std::to_string(s.bus) +
                     ": control mode " + std::to_string(s.modsw) +
                     (s.modsw == 1
                          ? " off by default; held at BINIT = " + r.text(9, "BINIT", "0") +
                                " Mvar unless PowerFlowOptions::switched_shunt_control"
                          : " not modelled; held at BINIT = " + r.text(9, "BINIT", "0") + " Mvar"));
          rc.switched_shunts.push_back(s);
          break;
        }
        default:
          if (skipped++ == 0) first_skipped = lno;  // sections this reader does not model
          last_skipped = lno;
          break;
      }
    }
    if (!terminated) {
      // A file may end after the last section without 'Q'; anywhere else it was cut off.
      const std::string at = source_name + ":" + std::to_string(lines.line());
      if (sec == kBus)
        throw LoadError(at + ": file ends inside the bus data (no '0' terminator line)");
      const std::string what =
          records > 0 || cut_in_record
              ? "file ends inside the " + std::string(sname) + " data (no '0' record closes " +
                    "the section" + (cut_in_record ? ", and the last record is incomplete" : "") +
                    ")"
              : "file ends after the " + std::string(kNames[sec - 1]) + " data, before the " +
                    std::string(sname) + " data (no end-of-data 'Q' record)";
      if (!opts.accept_truncated)
        throw LoadError(at + ": " + what +
                        ": the file looks cut off; refused (accept it with "
                        "RawReadOptions::accept_truncated, npcc_powerflow --accept-truncated)");
      rc.notes.push_back(at + ": " + what + "; accepted as truncated, later sections taken as " +
                         "empty" + (cut_in_record ? " and the incomplete record dropped" : ""));
      break;
    }
    if (skipped > 0)
      rc.notes.push_back(source_name + ":" + std::to_string(first_skipped) + "-" +
                         std::to_string(last_skipped) + ": skipped " + std::to_string(skipped) +
                         " line(s) of " + std::string(sname) + " data (not modelled)");
  }
  static constexpr std::string_view kNoteNames[kNoteKinds] = {"three-winding transformer", "WMOD",
                                                              "COD1", "TAB1", "MODSW"};
  for (int k = 0; k < kNoteKinds; ++k)
    if (note_count[k] > kRawMaxNotesPerKind)
      rc.notes.push_back("... and " + std::to_string(note_count[k] - kRawMaxNotesPerKind) +
                         " more " + std::string(kNoteNames[k]) + " note(s) not listed");
  if (!rc.switched_shunts.empty())
    rc.notes.push_back(std::to_string(rc.switched_shunts.size()) +
                       " switched shunt(s) held fixed at BINIT (MODSW 1 ones move only with "
                       "PowerFlowOptions::switched_shunt_control)");
  {
    int scheduled = 0;
    const RawArea* first = nullptr;
    for (const RawArea& a : rc.areas)
      if (a.pdes_mw != 0.0 && scheduled++ == 0) first = &a;
    if (first != nullptr)
      rc.notes.push_back(source_name + ":" + std::to_string(first->line) +
                         ": area interchange control off by default: " + std::to_string(scheduled) +
                         " area(s) have a scheduled export PDES (area " +
                         std::to_string(first->number) + ": " + detail::raw_num(first->pdes_mw) +
                         " MW); the power flow leaves the interchange free unless "
                         "PowerFlowOptions::area_interchange");
  }
  if (rc.buses.empty()) throw LoadError(source_name + ": no bus records");
  return rc;
}

/// @brief Reads and parses a RAW file from disk.
/// @param[in] path file name; it appears in every error message
/// @param[in] opts see parse_raw
/// @throws LoadError when the file cannot be opened or is malformed
inline RawCase read_raw(const std::string& path, const RawReadOptions& opts = {}) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw LoadError(path + ": cannot open RAW file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_raw(ss.str(), path, opts);
}

}  // namespace gridshield::power
