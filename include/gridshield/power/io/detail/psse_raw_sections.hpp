// SPDX-License-Identifier: MIT
// One reader per PSS/E RAW section (revisions 32 and 33), and the table parse_raw walks.
//
// Each reader takes one record (the first line of a multi-line transformer block), appends what
// it reads to RawParseContext::rc, and throws LoadError naming source, line, section and field
// for a value it refuses. What each section reads, refuses and reports: docs/psse-raw.md.
#pragma once

#include <cmath>
#include <cstddef>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "gridshield/core/error.hpp"
#include "gridshield/power/io/detail/psse_raw_context.hpp"
#include "gridshield/power/io/detail/psse_raw_record.hpp"
#include "gridshield/power/io/psse_raw_case.hpp"

namespace gridshield::power::detail {

/// Case identification (line 1: IC, SBASE, REV, ..., BASFRQ) and the two title lines.
inline void read_raw_case_identification(RawParseContext& ctx) {
  RawCase& rc = ctx.rc;
  const std::string& src = rc.source;
  std::string_view ln;
  if (!ctx.lines.next(ln)) throw LoadError(src + ":1: empty file (no case identification line)");
  {
    RawRecord r(split_raw_line(ln, src + ":1"), rc.source, 1, "case identification");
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
  if (!ctx.lines.next(ln)) throw LoadError(src + ":2: file ends before title line 1");
  rc.title1 = rstrip(std::string(ln));
  if (!ctx.lines.next(ln)) throw LoadError(src + ":3: file ends before title line 2");
  rc.title2 = rstrip(std::string(ln));
}

/// Bus record: I, 'NAME', BASKV, IDE, AREA, ZONE, OWNER, VM, VA.
inline void read_raw_bus(RawParseContext& ctx, const RawRecord& r) {
  RawBus b;
  b.line = r.line();
  b.number = r.bus_number(0, "I");
  b.name = r.text(1, "NAME", std::string{});
  b.base_kv = r.real(2, "BASKV", 0.0);
  if (b.base_kv < 0.0) throw LoadError(r.where(2, "BASKV") + ": negative base voltage");
  b.type = r.integer(3, "IDE", 1);
  if (b.type < 1 || b.type > 4)
    throw LoadError(r.where(3, "IDE") + ": bus type " + std::to_string(b.type) + " not in 1..4");
  b.area = r.integer(4, "AREA", 1);
  b.zone = r.integer(5, "ZONE", 1);
  b.owner = r.integer(6, "OWNER", 1);
  b.vm_pu = r.real(7, "VM", 1.0);
  if (b.vm_pu <= 0.0 || b.vm_pu > 10.0)
    throw LoadError(r.where(7, "VM") + ": voltage magnitude " + r.text(7, "VM") +
                    " outside (0, 10] p.u.");
  if (b.type != 4) ctx.warn_voltage(r, 7, "VM", b.vm_pu);
  b.va_deg = r.real(8, "VA", 0.0);
  if (std::fabs(b.va_deg) > 1.0e5) throw LoadError(r.where(8, "VA") + ": angle out of range");
  ctx.rc.buses.push_back(std::move(b));
}

/// Fields 1-3 that loads and fixed shunts share: I (bus), ID, STATUS; and the record's line.
template <class Device>
void read_raw_bus_device(const RawRecord& r, Device& d) {
  d.line = r.line();
  d.bus = r.bus_number(0, "I");
  d.id = r.text(1, "ID", std::string("1"));
  d.status = r.integer(2, "STATUS", 1);
}

/// Load record: I, ID, STATUS, AREA, ZONE, PL, QL, IP, IQ, YP, YQ (the rest is not read).
inline void read_raw_load(RawParseContext& ctx, const RawRecord& r) {
  RawLoad l;
  read_raw_bus_device(r, l);
  l.area = r.integer(3, "AREA", 1);
  l.zone = r.integer(4, "ZONE", 1);
  l.pl_mw = r.real(5, "PL", 0.0);
  l.ql_mvar = r.real(6, "QL", 0.0);
  l.ip_mw = r.real(7, "IP", 0.0);
  l.iq_mvar = r.real(8, "IQ", 0.0);
  l.yp_mw = r.real(9, "YP", 0.0);
  l.yq_mvar = r.real(10, "YQ", 0.0);
  ctx.warn_abs(r, 5, "PL", l.pl_mw, kRawMaxPowerMw, "MW", "");
  ctx.warn_abs(r, 6, "QL", l.ql_mvar, kRawMaxPowerMw, "Mvar", "");
  ctx.rc.loads.push_back(std::move(l));
}

/// Fixed shunt record: I, ID, STATUS, GL, BL.
inline void read_raw_fixed_shunt(RawParseContext& ctx, const RawRecord& r) {
  RawFixedShunt s;
  read_raw_bus_device(r, s);
  s.gl_mw = r.real(3, "GL", 0.0);
  s.bl_mvar = r.real(4, "BL", 0.0);
  ctx.rc.fixed_shunts.push_back(std::move(s));
}

/// Generator record: I, ID, PG, QG, QT, QB, VS, IREG, MBASE, ZR, ZX, RT, XT, GTAP, STAT, RMPCT,
/// PT, PB, O1, F1 .. O4, F4, WMOD, WPF.
inline void read_raw_generator(RawParseContext& ctx, const RawRecord& r) {
  RawGenerator g;
  g.line = r.line();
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
  ctx.warn_voltage(r, 6, "VS", g.vs_pu);
  ctx.warn_abs(r, 2, "PG", g.pg_mw, kRawMaxPowerMw, "MW", "");
  ctx.warn_abs(r, 3, "QG", g.qg_mvar, kRawMaxPowerMw, "Mvar", "");
  g.ireg = r.integer(7, "IREG", 0);
  if (g.ireg < 0) g.ireg = -g.ireg;
  g.mbase_mva = r.real(8, "MBASE", ctx.rc.sbase_mva);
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
                    " with WMOD " + std::to_string(g.wmod) + " must be in [-1, 0) or (0, 1]");
  if (g.wmod < 0 || g.wmod > 3)
    ctx.note(RawNoteKind::wmod, r.where(26, "WMOD") + ": wind machine control mode " +
                                    std::to_string(g.wmod) + " at bus " + std::to_string(g.bus) +
                                    " not modelled; treated as a conventional unit (QT/QB "
                                    "limits, VS setpoint)");
  ctx.rc.generators.push_back(std::move(g));
}

/// Non-transformer branch record: I, J, CKT, R, X, B, RATEA, RATEB, RATEC, GI, BI, GJ, BJ, ST.
inline void read_raw_branch(RawParseContext& ctx, const RawRecord& r) {
  RawBranch b;
  b.line = r.line();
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
  ctx.warn_abs(r, 3, "R", b.r_pu, kRawMaxImpedancePu, "p.u.", open);
  ctx.warn_abs(r, 4, "X", b.x_pu, kRawMaxImpedancePu, "p.u.", open);
  ctx.warn_abs(r, 5, "B", b.b_pu, kRawMaxImpedancePu, "p.u.", "");
  ctx.warn_negative(r, 6, "RATEA", b.rate_a_mva);
  ctx.warn_negative(r, 7, "RATEB", b.rate_b_mva);
  ctx.warn_negative(r, 8, "RATEC", b.rate_c_mva);
  ctx.rc.branches.push_back(std::move(b));
}

/// Record-1 fields that two- and three-winding transformers share, in file order: CKT, the
/// CW/CZ/CM codes, MAG1, MAG2, NAME, STAT (STAT's range differs and is checked by the caller).
template <class Transformer>
void read_raw_transformer_codes(const RawRecord& r1, Transformer& t) {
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
}

/// A phase shift ANGn (degrees) in field k, refused outside [-180, 180].
inline double read_raw_phase_shift(const RawRecord& r, std::size_t k, std::string_view name) {
  const double ang = r.real(k, name, 0.0);
  if (std::fabs(ang) > 180.0)
    throw LoadError(r.where(k, name) + ": phase shift outside [-180, 180] degrees");
  return ang;
}

/// Two-winding transformer block: r1 is record 1, more holds records 2-4.
inline void read_raw_transformer2(RawParseContext& ctx, const RawRecord& r1,
                                  const std::vector<RawRecord>& more) {
  const RawRecord& r2 = more[0];
  const RawRecord& r3 = more[1];
  const RawRecord& r4 = more[2];
  RawTransformer t;
  t.line = r1.line();
  t.from = r1.bus_number(0, "I");
  t.to = r1.bus_number(1, "J");
  if (t.from == t.to)
    throw LoadError(r1.where(1, "J") + ": transformer connects bus " + std::to_string(t.from) +
                    " to itself");
  read_raw_transformer_codes(r1, t);
  t.r12 = r2.real(0, "R1-2", 0.0);
  t.x12 = r2.real(1, "X1-2");
  t.sbase12_mva = r2.real(2, "SBASE1-2", ctx.rc.sbase_mva);
  if (!(t.sbase12_mva > 0.0)) throw LoadError(r2.where(2, "SBASE1-2") + ": must be positive");
  t.windv1 = r3.real(0, "WINDV1", t.cw == 2 ? 0.0 : 1.0);
  t.nomv1_kv = r3.real(1, "NOMV1", 0.0);
  t.ang1_deg = read_raw_phase_shift(r3, 2, "ANG1");
  t.rata1_mva = r3.real(3, "RATA1", 0.0);
  t.cod1 = r3.integer(6, "COD1", 0);
  t.cont1 = r3.integer(7, "CONT1", 0);
  t.rma1 = r3.real(8, "RMA1", 1.1);
  t.rmi1 = r3.real(9, "RMI1", 0.9);
  t.vma1 = r3.real(10, "VMA1", 1.1);
  t.vmi1 = r3.real(11, "VMI1", 0.9);
  t.ntp1 = r3.integer(12, "NTP1", 33);
  const std::string id =
      "transformer " + std::to_string(t.from) + "-" + std::to_string(t.to) + " ckt '" + t.ckt + "'";
  if (t.cod1 == 1 && (t.ntp1 < 2 || !(t.rma1 > t.rmi1) || !(t.vma1 >= t.vmi1)))
    ctx.note(RawNoteKind::cod, r3.where(8, "RMA1") + ": " + id +
                                   ": tap control range unusable (needs RMA1 > RMI1, VMA1 >= "
                                   "VMI1, NTP1 >= 2); the ratio stays at WINDV1/WINDV2 even "
                                   "with PowerFlowOptions::tap_control");
  t.tab1 = r3.integer(13, "TAB1", 0);
  t.windv1_given = r3.has(0);
  t.windv2 = r4.real(0, "WINDV2", t.cw == 2 ? 0.0 : 1.0);
  t.windv2_given = r4.has(0);
  t.nomv2_kv = r4.real(1, "NOMV2", 0.0);
  ctx.warn_negative(r3, 3, "RATA1", t.rata1_mva);
  if (t.cod1 > 0)
    ctx.note(RawNoteKind::cod, r3.where(6, "COD1") + ": " + id + ": tap control mode " +
                                   std::to_string(t.cod1) + " (CONT1 " + std::to_string(t.cont1) +
                                   (t.cod1 == 1 && t.cont1 != 0
                                        ? ") off by default; the ratio stays at WINDV1/WINDV2 "
                                          "unless PowerFlowOptions::tap_control"
                                        : ") not modelled; the ratio stays at WINDV1/WINDV2"));
  if (t.tab1 != 0)
    ctx.note(RawNoteKind::tab, r3.where(13, "TAB1") + ": " + id + ": impedance correction table " +
                                   std::to_string(t.tab1) +
                                   " not applied; the impedance is R1-2/X1-2 as given");
  if (t.cw != 2 && (!(t.windv1 > 0.0) || !(t.windv2 > 0.0)))
    throw LoadError(r3.where(0, "WINDV1") + ": winding ratios must be positive");
  ctx.rc.transformers.push_back(std::move(t));
}

/// Three-winding transformer block (K != 0): r1 is record 1, more holds records 2-5.
inline void read_raw_transformer3(RawParseContext& ctx, const RawRecord& r1,
                                  const std::vector<RawRecord>& more) {
  const RawRecord& r2 = more[0];
  RawTransformer3 t;
  t.line = r1.line();
  t.bus[0] = r1.bus_number(0, "I");
  t.bus[1] = r1.bus_number(1, "J");
  t.bus[2] = r1.bus_number(2, "K");
  const std::string buses =
      std::to_string(t.bus[0]) + "-" + std::to_string(t.bus[1]) + "-" + std::to_string(t.bus[2]);
  if (t.bus[0] == t.bus[1] || t.bus[1] == t.bus[2] || t.bus[0] == t.bus[2])
    throw LoadError(r1.where(2, "K") + ": three-winding transformer " + buses +
                    " names one bus twice");
  read_raw_transformer_codes(r1, t);
  if (t.status < 0 || t.status > 4)
    throw LoadError(r1.where(11, "STAT") + ": status " + std::to_string(t.status) + " not in 0..4");
  static constexpr std::string_view kR[3] = {"R1-2", "R2-3", "R3-1"};
  static constexpr std::string_view kX[3] = {"X1-2", "X2-3", "X3-1"};
  static constexpr std::string_view kS[3] = {"SBASE1-2", "SBASE2-3", "SBASE3-1"};
  for (std::size_t w = 0; w < 3; ++w) {
    t.r[w] = r2.real(3 * w, kR[w], 0.0);
    t.x[w] = r2.real(3 * w + 1, kX[w]);
    t.sbase_mva[w] = r2.real(3 * w + 2, kS[w], ctx.rc.sbase_mva);
    if (!(t.sbase_mva[w] > 0.0)) throw LoadError(r2.where(3 * w + 2, kS[w]) + ": must be positive");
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
  const std::string id = buses + " ckt '" + t.ckt + "'";
  for (std::size_t w = 0; w < 3; ++w) {
    const RawRecord& rw = more[1 + w];
    t.windv_given[w] = rw.has(0);
    t.windv[w] = rw.real(0, kW[w], t.cw == 2 ? 0.0 : 1.0);
    if (t.cw != 2 && !(t.windv[w] > 0.0))
      throw LoadError(rw.where(0, kW[w]) + ": winding ratio must be positive");
    t.nomv_kv[w] = rw.real(1, kN[w], 0.0);
    t.ang_deg[w] = read_raw_phase_shift(rw, 2, kA[w]);
    t.rata_mva[w] = rw.real(3, kRa[w], 0.0);
    ctx.warn_negative(rw, 3, kRa[w], t.rata_mva[w]);
    t.cod[w] = rw.integer(6, kC[w], 0);
    t.cont[w] = rw.integer(7, kCo[w], 0);
    t.tab[w] = rw.integer(13, kT[w], 0);
    const std::string winding =
        ": three-winding transformer " + id + ", winding " + std::to_string(w + 1) + ": ";
    if (t.cod[w] > 0)
      ctx.note(RawNoteKind::cod, rw.where(6, kC[w]) + winding + "tap control mode " +
                                     std::to_string(t.cod[w]) + " (" + std::string(kCo[w]) + " " +
                                     std::to_string(t.cont[w]) +
                                     ") not modelled; the ratio stays at " + std::string(kW[w]));
    if (t.tab[w] != 0)
      ctx.note(RawNoteKind::tab, rw.where(13, kT[w]) + winding + "impedance correction table " +
                                     std::to_string(t.tab[w]) +
                                     " not applied; the impedances are as given");
  }
  ctx.rc.transformers3.push_back(std::move(t));
}

/// Reads the lines after record 1 of a transformer block (records 2..nrec) into more. Returns
/// false when the file ends inside the block and RawReadOptions::accept_truncated is set;
/// without it that, and a terminator or blank line inside the block, is a LoadError.
inline bool read_raw_transformer_lines(RawParseContext& ctx, int first_line, int nrec,
                                       std::vector<RawRecord>& more) {
  const std::string& src = ctx.rc.source;
  std::string_view ln;
  for (int q = 1; q < nrec; ++q) {
    const bool got = ctx.lines.next(ln);
    if (!got && ctx.opts.accept_truncated) return false;
    if (!got)
      throw LoadError(src + ":" + std::to_string(ctx.lines.line() + 1) +
                      ": transformer record starting at line " + std::to_string(first_line) +
                      " is truncated (file ends in record line " + std::to_string(q + 1) + " of " +
                      std::to_string(nrec) + ")");
    const int l2 = ctx.lines.line();
    auto f2 = split_raw_line(ln, src + ":" + std::to_string(l2) + ": transformer record");
    bool q2 = false;
    if (raw_is_terminator(f2, q2) || f2.empty())
      throw LoadError(src + ":" + std::to_string(l2) + ": transformer record starting at line " +
                      std::to_string(first_line) + " is truncated (expected record line " +
                      std::to_string(q + 1) + " of " + std::to_string(nrec) + ")");
    more.emplace_back(std::move(f2), ctx.rc.source, l2, ctx.section.name);
  }
  return true;
}

/// Transformer block: 4 records for two windings (K = 0), 5 for three. A block the file cuts
/// off (accepted only with RawReadOptions::accept_truncated) sets section.cut_in_record.
inline void read_raw_transformer(RawParseContext& ctx, const RawRecord& r1) {
  const int k_bus = r1.integer(2, "K", 0);
  const int nrec = k_bus == 0 ? 4 : 5;
  std::vector<RawRecord> more;
  more.reserve(static_cast<std::size_t>(nrec - 1));
  if (!read_raw_transformer_lines(ctx, r1.line(), nrec, more)) {
    ctx.section.cut_in_record = true;
    return;
  }
  if (k_bus != 0)
    read_raw_transformer3(ctx, r1, more);
  else
    read_raw_transformer2(ctx, r1, more);
}

/// Area interchange record: I, ISW, PDES, PTOL, 'ARNAME'.
inline void read_raw_area(RawParseContext& ctx, const RawRecord& r) {
  RawArea a;
  a.line = r.line();
  a.number = r.integer(0, "I");
  if (a.number < 1 || a.number > 9999)
    throw LoadError(r.where(0, "I") + ": area number outside 1..9999");
  a.swing_bus = r.integer(1, "ISW", 0);
  a.pdes_mw = r.real(2, "PDES", 0.0);
  a.ptol_mw = r.real(3, "PTOL", 10.0);
  a.name = r.text(4, "ARNAME", std::string{});
  ctx.rc.areas.push_back(std::move(a));
}

/// Switched shunt record: I, MODSW, ADJM, STAT, VSWHI, VSWLO, SWREM, RMPCT, 'RMIDNT', BINIT,
/// N1, B1 .. N8, B8 (held at BINIT; the blocks are kept for the optional control).
inline void read_raw_switched_shunt(RawParseContext& ctx, const RawRecord& r) {
  RawSwitchedShunt s;
  s.line = r.line();
  s.bus = r.bus_number(0, "I");
  s.status = r.integer(3, "STAT", 1);
  s.binit_mvar = r.real(9, "BINIT", 0.0);
  s.modsw = r.integer(1, "MODSW", 1);
  s.vswhi_pu = r.real(4, "VSWHI", 1.0);
  s.vswlo_pu = r.real(5, "VSWLO", 1.0);
  s.swrem = r.integer(6, "SWREM", 0);
  if (s.swrem < 0) s.swrem = -s.swrem;
  static constexpr std::string_view kN[8] = {"N1", "N2", "N3", "N4", "N5", "N6", "N7", "N8"};
  static constexpr std::string_view kB[8] = {"B1", "B2", "B3", "B4", "B5", "B6", "B7", "B8"};
  for (std::size_t k = 0; k < 8; ++k) {
    if (!r.has(10 + 2 * k)) break;
    const int nk = r.integer(10 + 2 * k, kN[k]);
    const double bk = r.real(11 + 2 * k, kB[k], 0.0);
    if (nk < 0 || nk > 9999)
      throw LoadError(r.where(10 + 2 * k, kN[k]) + ": steps outside 0..9999");
    if (nk > 0 && bk != 0.0) s.blocks.emplace_back(nk, bk);
  }
  const std::string at = ": switched shunt at bus " + std::to_string(s.bus);
  if (s.modsw == 1 && s.status != 0 && !(s.vswhi_pu >= s.vswlo_pu))
    ctx.note(RawNoteKind::modsw, r.where(4, "VSWHI") + at +
                                     ": VSWHI below VSWLO; held at BINIT even with "
                                     "PowerFlowOptions::switched_shunt_control");
  if (s.modsw != 0 && s.status != 0)
    ctx.note(
        RawNoteKind::modsw,
        r.where(1, "MODSW") + at + ": control mode " + std::to_string(s.modsw) +
            (s.modsw == 1 ? " off by default; held at BINIT = " + r.text(9, "BINIT", "0") +
                                " Mvar unless PowerFlowOptions::switched_shunt_control"
                          : " not modelled; held at BINIT = " + r.text(9, "BINIT", "0") + " Mvar"));
  ctx.rc.switched_shunts.push_back(std::move(s));
}

/// A record of a section this reader does not model: only its line is kept, for the note
/// parse_raw adds when the section closes.
inline void skip_raw_record(RawParseContext& ctx, const RawRecord& r) {
  RawSectionState& s = ctx.section;
  if (s.skipped++ == 0) s.first_skipped = r.line();
  s.last_skipped = r.line();
}

/// One RAW section: its name in messages and the reader of its records.
struct RawSection {
  std::string_view name;
  void (*read)(RawParseContext&, const RawRecord&);
};

/// The sections in file order: revision 32 ends with the GNE devices, revision 33 adds the
/// induction machines.
inline constexpr RawSection kRawSections[] = {
    {"bus", read_raw_bus},
    {"load", read_raw_load},
    {"fixed shunt", read_raw_fixed_shunt},
    {"generator", read_raw_generator},
    {"branch", read_raw_branch},
    {"transformer", read_raw_transformer},
    {"area interchange", read_raw_area},
    {"two-terminal dc line", skip_raw_record},
    {"vsc dc line", skip_raw_record},
    {"impedance correction table", skip_raw_record},
    {"multi-terminal dc line", skip_raw_record},
    {"multi-section line", skip_raw_record},
    {"zone", skip_raw_record},
    {"inter-area transfer", skip_raw_record},
    {"owner", skip_raw_record},
    {"facts device", skip_raw_record},
    {"switched shunt", read_raw_switched_shunt},
    {"gne device", skip_raw_record},
    {"induction machine", skip_raw_record},
};
/// Number of sections of a revision-32 and a revision-33 file.
inline constexpr int kRawSectionsRev32 = 18;
inline constexpr int kRawSectionsRev33 = 19;
static_assert(sizeof(kRawSections) / sizeof(kRawSections[0]) == kRawSectionsRev33);

/// The notes that summarise the whole case, added after the last section: per-kind note counts
/// beyond kRawMaxNotesPerKind, the switched shunts held at BINIT, scheduled area interchange.
inline void add_raw_closing_notes(RawParseContext& ctx) {
  RawCase& rc = ctx.rc;
  for (int k = 0; k < kRawNoteKinds; ++k) {
    const int n = ctx.note_count(static_cast<RawNoteKind>(k));
    if (n > kRawMaxNotesPerKind)
      rc.notes.push_back("... and " + std::to_string(n - kRawMaxNotesPerKind) + " more " +
                         std::string(kRawNoteKindNames[k]) + " note(s) not listed");
  }
  if (!rc.switched_shunts.empty())
    rc.notes.push_back(std::to_string(rc.switched_shunts.size()) +
                       " switched shunt(s) held fixed at BINIT (MODSW 1 ones move only with "
                       "PowerFlowOptions::switched_shunt_control)");
  int scheduled = 0;
  const RawArea* first = nullptr;
  for (const RawArea& a : rc.areas)
    if (a.pdes_mw != 0.0 && scheduled++ == 0) first = &a;
  if (first != nullptr)
    rc.notes.push_back(rc.source + ":" + std::to_string(first->line) +
                       ": area interchange control off by default: " + std::to_string(scheduled) +
                       " area(s) have a scheduled export PDES (area " +
                       std::to_string(first->number) + ": " + raw_num(first->pdes_mw) +
                       " MW); the power flow leaves the interchange free unless "
                       "PowerFlowOptions::area_interchange");
}

}  // namespace gridshield::power::detail
