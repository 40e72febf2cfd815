// SPDX-License-Identifier: MIT
// power::Network, the immutable power-system model (buses, branches, generators, areas).
//
// Data model (everything a power flow, a PTDF or a dynamic simulation reads):
//  * Buses in raw-file order, index 0..n_bus-1, then one star-point bus per three-winding
//    transformer (Bus::is_star; docs/psse-raw.md#three-winding-transformers). Each keeps its raw
//    number (bus_index(number) maps back), name, area, base kV, raw type (PQ/PV/slack/isolated) and
//    the raw-file solved voltage (vm_pu, va_deg). Loads are aggregated per bus (in-service load
//    records only), split into constant power (load_p_mw, load_q_mvar), constant current (MW/Mvar
//    at 1 p.u.) and constant admittance (MW/Mvar at 1 p.u.) parts. Fixed and switched shunts are
//    aggregated per bus into shunt_g_mw / shunt_b_mvar (at 1 p.u. voltage; b > 0 capacitive).
//  * Branches: all non-transformer branches in raw order, then all two-winding transformers in
//    raw order (for the NPCC case 206 + 27 = 233), then three windings (bus to star) per
//    three-winding transformer. Each is a pi model on the system base:
//    series r_pu + j x_pu, total line charging b_pu, end shunts (g/b_from, g/b_to), and an ideal
//    transformer of ratio tap∠shift on the FROM side (tap = 1, shift = 0 for lines), exactly
//    the MATPOWER branch model. Out-of-service branches are kept (in_service = false) so indices
//    never move. rating_mw is the thermal limit used by the CVU (0 = unrated).
//  * Generators in raw order (48 for NPCC) with bus index, machine id, raw dispatch (p_mw,
//    q_mvar), reactive limits (WMOD/WPF applied), voltage setpoint and the bus it regulates
//    (IREG, docs/psse-raw.md#remote-regulation), MBASE, status, and the planning data the raw
//    file lacks (p_max_mw, p_min_mw, quadratic cost) set by a rule (see npcc/rules.hpp).
//  * Areas in raw order with number and name.
//
// A Network is a Model in the house-style sense: built once (make_network may throw), then only
// read. Operating-point changes (dispatch, load, outages) live in PowerFlowData, not here.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/io/psse_raw.hpp"

namespace gridshield::power {

/// Bus type as PSS/E codes it (IDE).
enum class BusType : std::uint8_t { pq = 1, pv = 2, slack = 3, isolated = 4 };

/// @brief One bus. Loads and shunts are per-bus aggregates.
struct Bus {
  int number = 0;    ///< raw bus number
  std::string name;  ///< raw name, trailing blanks removed
  int area = 1;      ///< raw area number
  int zone = 1;
  double base_kv = 0.0;        ///< kV
  BusType type = BusType::pq;  ///< raw type (the power flow derives its own effective type)
  double vm_pu = 1.0;          ///< raw solved voltage magnitude, p.u.
  double va_deg = 0.0;         ///< raw solved voltage angle, degrees
  double load_p_mw = 0.0;      ///< constant-power active load, MW
  double load_q_mvar = 0.0;    ///< constant-power reactive load, Mvar
  double load_ip_mw = 0.0;     ///< constant-current active load, MW at 1 p.u.
  double load_iq_mvar = 0.0;   ///< constant-current reactive load, Mvar at 1 p.u.
  double load_yp_mw = 0.0;     ///< constant-admittance active load, MW at 1 p.u.
  double load_yq_mvar =
      0.0;  ///< constant-admittance reactive, Mvar at 1 p.u. (PSS/E sign: < 0 inductive)
  double shunt_g_mw = 0.0;    ///< shunt conductance, MW at 1 p.u.
  double shunt_b_mvar = 0.0;  ///< shunt susceptance, Mvar at 1 p.u. (> 0 capacitive)
  bool is_star = false;       ///< star point of a three-winding transformer (not in the file)
};

/// @brief One branch: MATPOWER pi model, ideal transformer tap∠shift at the from end.
struct Branch {
  Index from = 0;       ///< bus index of the from end (raw I)
  Index to = 0;         ///< bus index of the to end (raw J)
  int from_number = 0;  ///< raw bus numbers
  int to_number = 0;
  std::string ckt;  ///< circuit id
  bool is_transformer = false;
  double r_pu = 0.0;  ///< series resistance, system base
  double x_pu = 0.0;  ///< series reactance, system base
  double b_pu = 0.0;  ///< total line charging, system base
  double g_from_pu = 0.0,
         b_from_pu = 0.0;  ///< shunt at the from end (line GI/BI, transformer magnetising)
  double g_to_pu = 0.0, b_to_pu = 0.0;  ///< shunt at the to end
  double tap = 1.0;                     ///< off-nominal turns ratio (from side), p.u.
  double shift_deg = 0.0;               ///< phase shift, degrees
  bool in_service = true;
  double rating_mw = 0.0;  ///< thermal rating for screening, MW (0 = unrated)
  int raw_line = 0;        ///< source line of the record
  /// Tap control (two-winding COD1 = 1, used only with PowerFlowOptions::tap_control): the
  /// ratio moves in steps of tap_step within [tap_min, tap_max] (units of `tap`) until bus
  /// tap_ctl_bus lies in [tap_v_min_pu, tap_v_max_pu] (docs/psse-raw.md#optional-controls).
  bool tap_control = false;
  Index tap_ctl_bus = -1;
  bool tap_ctl_raises_with_tap = false;  ///< CONT1 < 0: the bus is on the winding-1 side
  double tap_min = 0.0, tap_max = 0.0, tap_step = 0.0;
  double tap_v_min_pu = 0.0, tap_v_max_pu = 0.0;
};

/// @brief One generating unit.
struct Generator {
  Index bus = 0;        ///< bus index
  int bus_number = 0;   ///< raw bus number
  std::string id;       ///< machine id (e.g. "1")
  double p_mw = 0.0;    ///< raw dispatch, MW
  double q_mvar = 0.0;  ///< raw reactive output, Mvar
  double q_max_mvar = 9999.0;
  double q_min_mvar = -9999.0;
  double v_set_pu = 1.0;   ///< voltage setpoint, p.u.
  int reg_bus_number = 0;  ///< raw IREG (0 = own bus)
  /// Bus index whose voltage the unit holds at v_set_pu: -1 = its own bus. make_network sets it
  /// from IREG when the regulated bus is a PQ bus (docs/psse-raw.md#remote-regulation).
  Index reg_bus = -1;
  double rmpct = 100.0;  ///< RMPCT, share (%) of the reactive power among remote regulators
  /// The unit holds its reactive output at q_mvar and regulates no voltage (PSS/E WMOD = 3).
  bool fixed_q = false;
  double mbase_mva = 100.0;  ///< machine base, MVA
  bool in_service = true;
  double p_max_mw = 0.0;    ///< capacity, MW (rule-based for NPCC; raw PT otherwise)
  double p_min_mw = 0.0;    ///< minimum stable output, MW
  double cost_alpha = 0.0;  ///< cost C(P) = alpha + beta P + gamma P^2: $/h
  double cost_beta = 0.0;   ///< $/MWh
  double cost_gamma = 0.0;  ///< $/MW^2h
  int raw_line = 0;
};

/// @brief One control area.
struct Area {
  int number = 0;
  std::string name;
  int swing_bus_number = 0;
  double p_des_mw = 0.0;   ///< scheduled net export, MW
  double p_tol_mw = 10.0;  ///< PTOL, interchange tolerance, MW
};

/// @brief A switched shunt under voltage control (MODSW 1, used only with
///        PowerFlowOptions::switched_shunt_control; docs/psse-raw.md#optional-controls). Its
///        BINIT is part of Bus::shunt_b_mvar; the control moves between the admissible totals.
struct SwitchedShunt {
  Index bus = 0;      ///< bus index of the shunt
  Index reg_bus = 0;  ///< bus whose voltage it holds in [v_lo_pu, v_hi_pu] (SWREM or own)
  double v_lo_pu = 1.0, v_hi_pu = 1.0;
  double binit_mvar = 0.0;          ///< initial total, Mvar at 1 p.u.
  std::vector<double> levels_mvar;  ///< admissible totals, ascending (0 and the block sums)
  int raw_line = 0;
};

/// @brief The power-system model. Immutable by convention once built; see the file comment.
struct Network {
  std::string source;       ///< where it came from (file name or "embedded:npcc140")
  std::string title;        ///< the raw file's first title line
  double base_mva = 100.0;  ///< system base, MVA
  double base_freq_hz = 60.0;
  std::vector<Bus> buses;
  std::vector<Branch> branches;  ///< lines first, then transformers
  std::vector<Generator> generators;
  std::vector<Area> areas;
  std::vector<SwitchedShunt> switched_shunts;  ///< in-service MODSW 1 switched shunts
  Index n_lines = 0;                  ///< branches[0..n_lines) are non-transformer branches
  std::vector<std::string> notes;     ///< reader and builder notes (skipped sections, assumptions)
  std::vector<std::string> warnings;  ///< physically absurd values (reader and builder)

  [[nodiscard]] Index n_bus() const noexcept { return static_cast<Index>(buses.size()); }
  [[nodiscard]] Index n_branch() const noexcept { return static_cast<Index>(branches.size()); }
  [[nodiscard]] Index n_gen() const noexcept { return static_cast<Index>(generators.size()); }

  /// @brief Bus index of a raw bus number, or -1 when there is no such bus.
  [[nodiscard]] Index bus_index(int number) const noexcept {
    const auto it = index_of_.find(number);
    return it == index_of_.end() ? Index{-1} : it->second;
  }
  /// @brief Area position (0-based) of an area number, or -1.
  [[nodiscard]] Index area_index(int number) const noexcept {
    for (std::size_t k = 0; k < areas.size(); ++k)
      if (areas[k].number == number) return static_cast<Index>(k);
    return -1;
  }
  /// @brief Index of the first in-service branch between two raw bus numbers (either
  ///        direction) with circuit id ckt ("" = any), or -1.
  [[nodiscard]] Index find_branch(int bus_a, int bus_b,
                                  const std::string& ckt = "") const noexcept {
    for (std::size_t k = 0; k < branches.size(); ++k) {
      const Branch& b = branches[k];
      const bool ends = (b.from_number == bus_a && b.to_number == bus_b) ||
                        (b.from_number == bus_b && b.to_number == bus_a);
      if (ends && (ckt.empty() || b.ckt == ckt)) return static_cast<Index>(k);
    }
    return -1;
  }

  /// @brief Rebuilds the number->index map; call after filling `buses` by hand.
  void reindex() {
    index_of_.clear();
    for (std::size_t i = 0; i < buses.size(); ++i) {
      if (!index_of_.emplace(buses[i].number, static_cast<Index>(i)).second)
        throw LoadError(source + ": duplicate bus number " + std::to_string(buses[i].number));
    }
  }

 private:
  std::unordered_map<int, Index> index_of_;
};

/// Minimum series impedance, p.u.: PSS/E treats smaller branches as zero-impedance jumpers
/// (its default threshold ZTHRES = 0.0001); we model them as x = 1e-4 so Ybus stays finite.
inline constexpr double kMinBranchImpedancePu = 1.0e-4;
/// Warning band for a transformer's effective turns ratio (bus-base p.u.).
inline constexpr double kRawMinTapPu = 0.5;
inline constexpr double kRawMaxTapPu = 2.0;

/// @brief Builds a Network from parsed RAW records.
/// @param[in] rc parsed case (parse_raw / read_raw)
/// @return the model; ratings from RATEA (MVA taken as MW), capacities from PT/PB where the
///         file gives them (|PT| < 9999), else MBASE; no costs. Use npcc/rules.hpp for NPCC.
/// @throws LoadError naming the source line when a record references an unknown bus, or when
///         bus numbers repeat
namespace detail {

/// Winding turns ratio in p.u. of the winding bus's base voltage, from the CW code: 1 ratio
/// already in bus-base p.u.; 2 winding voltage in kV (blank: the bus base kV, as PSS/E does);
/// 3 ratio in p.u. of the nominal winding voltage NOMV (0: the bus base kV).
inline double raw_winding_ratio(int cw, double windv, bool given, double nomv_kv, double bus_kv) {
  if (cw == 2) return (given ? windv : bus_kv) / bus_kv;
  if (cw == 3) return windv * (nomv_kv > 0.0 ? nomv_kv : bus_kv) / bus_kv;
  return windv;
}

/// Winding impedance R + jX from CZ units to p.u. on the system base. CZ 1: already there;
/// CZ 2: p.u. on the winding base (SBASE, NOMV); CZ 3: R is the load loss in W and X the
/// impedance magnitude, both on the winding base. NOMV (0 = bus base) rescales CZ 2 and 3 by
/// (NOMV / bus kV)^2, the change of voltage base (PowerModels.jl does the same).
inline void raw_winding_impedance(int cz, double sbase_sys, double sbase_w, double nomv_kv,
                                  double bus_kv, double& r, double& x) {
  if (cz == 1) return;
  if (cz == 3) {
    const double r_w = (r / 1.0e6) / sbase_w;
    x = std::sqrt(std::max(x * x - r_w * r_w, 0.0));
    r = r_w;
  }
  double k = sbase_sys / sbase_w;
  if (nomv_kv > 0.0 && bus_kv > 0.0) k *= (nomv_kv / bus_kv) * (nomv_kv / bus_kv);
  r *= k;
  x *= k;
}

}  // namespace detail

inline Network make_network(const RawCase& rc) {
  Network net;
  net.source = rc.source;
  net.title = rc.title1;
  net.base_mva = rc.sbase_mva;
  net.base_freq_hz = rc.base_freq_hz;
  net.notes = rc.notes;
  net.warnings = rc.warnings;
  const std::string& src = rc.source;
  auto where = [&src](int line) { return src + ":" + std::to_string(line); };

  net.buses.reserve(rc.buses.size());
  for (const RawBus& rb : rc.buses) {
    Bus b;
    b.number = rb.number;
    b.name = rb.name;
    b.area = rb.area;
    b.zone = rb.zone;
    b.base_kv = rb.base_kv;
    b.type = static_cast<BusType>(rb.type);
    b.vm_pu = rb.vm_pu;
    b.va_deg = rb.va_deg;
    net.buses.push_back(std::move(b));
  }
  {
    // duplicate check with the offending line
    std::unordered_map<int, int> seen;
    for (const RawBus& rb : rc.buses) {
      auto [it, fresh] = seen.emplace(rb.number, rb.line);
      if (!fresh)
        throw LoadError(where(rb.line) + ": bus record, field 1 (I): bus number " +
                        std::to_string(rb.number) + " already defined at line " +
                        std::to_string(it->second));
    }
  }
  net.reindex();
  // Fields whose position depends on the revision (docs/psse-raw.md#revision-34), as messages
  // name them.
  const detail::RawLayout lay = detail::raw_layout(rc.revision);
  const std::string swrem_field =
      std::to_string(lay.switched_shunt_modsw + 6) + " (" + std::string(lay.swrem_name) + ")";
  const std::string cont1_field = std::to_string(lay.winding_cod + 2) + " (CONT1)";
  auto bus_of = [&](int number, int line, const char* section, const char* field) {
    const Index i = net.bus_index(number);
    if (i < 0)
      throw LoadError(where(line) + ": " + section + " record, field " + field + ": bus " +
                      std::to_string(number) + " is not in the bus data");
    return i;
  };

  for (const RawLoad& l : rc.loads) {
    const Index i = bus_of(l.bus, l.line, "load", "1 (I)");
    if (l.status == 0) continue;
    Bus& b = net.buses[static_cast<std::size_t>(i)];
    b.load_p_mw += l.pl_mw;
    b.load_q_mvar += l.ql_mvar;
    b.load_ip_mw += l.ip_mw;
    b.load_iq_mvar += l.iq_mvar;
    b.load_yp_mw += l.yp_mw;
    b.load_yq_mvar += l.yq_mvar;
  }
  for (const RawFixedShunt& s : rc.fixed_shunts) {
    const Index i = bus_of(s.bus, s.line, "fixed shunt", "1 (I)");
    if (s.status == 0) continue;
    net.buses[static_cast<std::size_t>(i)].shunt_g_mw += s.gl_mw;
    net.buses[static_cast<std::size_t>(i)].shunt_b_mvar += s.bl_mvar;
  }
  for (const RawSwitchedShunt& s : rc.switched_shunts) {
    const Index i = bus_of(s.bus, s.line, "switched shunt", "1 (I)");
    if (s.status == 0) continue;
    net.buses[static_cast<std::size_t>(i)].shunt_b_mvar += s.binit_mvar;
    if (s.modsw != 1 || !(s.vswhi_pu >= s.vswlo_pu)) continue;  // the reader noted a bad band
    SwitchedShunt c;
    c.bus = i;
    c.reg_bus = s.swrem != 0 ? bus_of(s.swrem, s.line, "switched shunt", swrem_field.c_str()) : i;
    c.v_lo_pu = s.vswlo_pu;
    c.v_hi_pu = s.vswhi_pu;
    c.binit_mvar = s.binit_mvar;
    c.raw_line = s.line;
    // Reactor blocks (B < 0) and capacitor blocks (B > 0) switch in file order, one step at a
    // time: the admissible totals are 0 and the running sums of each kind.
    c.levels_mvar.push_back(0.0);
    double react = 0.0, cap = 0.0;
    for (const auto& [steps, b] : s.blocks)
      for (int k = 0; k < steps; ++k) {
        double& sum = b < 0.0 ? react : cap;
        sum += b;
        c.levels_mvar.push_back(sum);
      }
    std::sort(c.levels_mvar.begin(), c.levels_mvar.end());
    net.switched_shunts.push_back(std::move(c));
  }

  for (const RawGenerator& rg : rc.generators) {
    Generator g;
    g.bus = bus_of(rg.bus, rg.line, "generator", "1 (I)");
    g.bus_number = rg.bus;
    g.id = rg.id;
    g.p_mw = rg.pg_mw;
    g.q_mvar = rg.qg_mvar;
    g.q_max_mvar = rg.qt_mvar;
    g.q_min_mvar = rg.qb_mvar;
    g.v_set_pu = rg.vs_pu;
    g.reg_bus_number = rg.ireg;
    g.rmpct = rg.rmpct > 0.0 ? rg.rmpct : 100.0;
    if (rg.ireg != 0 && rg.ireg != rg.bus) {
      const Index r = bus_of(rg.ireg, rg.line, "generator", "8 (IREG)");
      const BusType rt = net.buses[static_cast<std::size_t>(r)].type;
      if (rt == BusType::pq || rt == BusType::pv) {
        g.reg_bus = r;  // remote regulation, modelled by the power flow
      } else {
        // PSS/E's remote target is a type 1 or 2 bus; a unit naming the swing bus (or an
        // isolated one) holds its own bus instead (reported).
        net.notes.push_back(where(rg.line) + ": generator record, field 8 (IREG): unit '" + rg.id +
                            "' at bus " + std::to_string(rg.bus) + " names bus " +
                            std::to_string(rg.ireg) + " of type " +
                            std::to_string(static_cast<int>(rt)) +
                            " (not a type 1 or 2 bus); it regulates its own bus instead");
      }
    }
    if (rg.wmod == 2 || rg.wmod == 3) {
      // Reactive capability from the power factor WPF (docs/psse-raw.md#generators).
      const double pf = std::fabs(rg.wpf);
      const double q = std::fabs(rg.pg_mw) * std::sqrt(std::max(1.0 - pf * pf, 0.0)) / pf;
      if (rg.wmod == 2) {
        g.q_max_mvar = q;
        g.q_min_mvar = -q;
      } else {
        const bool same_sign = rg.wpf > 0.0;
        const double qs = (rg.pg_mw >= 0.0) == same_sign ? q : -q;
        g.q_mvar = qs;
        g.q_max_mvar = qs;
        g.q_min_mvar = qs;
        g.fixed_q = true;
      }
    }
    g.mbase_mva = rg.mbase_mva;
    g.in_service = rg.status != 0;
    const bool pt_given = std::fabs(rg.pt_mw) < 9999.0 && rg.pt_mw > 0.0;
    g.p_max_mw = pt_given ? rg.pt_mw : rg.mbase_mva;
    g.p_min_mw = std::fabs(rg.pb_mw) < 9999.0 ? rg.pb_mw : 0.0;
    g.raw_line = rg.line;
    net.generators.push_back(std::move(g));
  }

  for (const RawBranch& rb : rc.branches) {
    Branch b;
    const char* section = rb.switching_device ? "system switching device" : "branch";
    b.from = bus_of(rb.from, rb.line, section, "1 (I)");
    b.to = bus_of(rb.to, rb.line, section, "2 (J)");
    b.from_number = rb.from;
    b.to_number = rb.to;
    b.ckt = rb.ckt;
    b.r_pu = rb.r_pu;
    b.x_pu = rb.x_pu;
    b.b_pu = rb.b_pu;
    b.g_from_pu = rb.gi_pu;
    b.b_from_pu = rb.bi_pu;
    b.g_to_pu = rb.gj_pu;
    b.b_to_pu = rb.bj_pu;
    b.in_service = rb.status != 0;
    b.rating_mw = rb.rate_a_mva;
    b.raw_line = rb.line;
    net.branches.push_back(std::move(b));
  }
  net.n_lines = static_cast<Index>(net.branches.size());

  for (const RawTransformer& t : rc.transformers) {
    Branch b;
    b.from = bus_of(t.from, t.line, "transformer", "1 (I)");
    b.to = bus_of(t.to, t.line, "transformer", "2 (J)");
    b.from_number = t.from;
    b.to_number = t.to;
    b.ckt = t.ckt;
    b.is_transformer = true;
    b.in_service = t.status != 0;
    b.raw_line = t.line;
    b.rating_mw = t.rata1_mva;
    const double kv_i = net.buses[static_cast<std::size_t>(b.from)].base_kv;
    const double kv_j = net.buses[static_cast<std::size_t>(b.to)].base_kv;
    // Turns ratio in p.u. of the bus base voltages (CW codes of PSS/E).
    if ((t.cw == 2 || t.cw == 3) && (!(kv_i > 0.0) || !(kv_j > 0.0)))
      throw LoadError(where(t.line) + ": transformer record, field 5 (CW): code " +
                      std::to_string(t.cw) + " needs positive base kV at both buses");
    if (t.cw == 2 && (!t.windv1_given || !t.windv2_given))
      net.notes.push_back(where(t.line) + ": transformer " + std::to_string(t.from) + "-" +
                          std::to_string(t.to) + " ckt '" + t.ckt +
                          "': CW = 2 with WINDV1/WINDV2 blank: the bus base kV is used");
    const double t1 = detail::raw_winding_ratio(t.cw, t.windv1, t.windv1_given, t.nomv1_kv, kv_i);
    const double t2 = detail::raw_winding_ratio(t.cw, t.windv2, t.windv2_given, t.nomv2_kv, kv_j);
    if (!(t1 > 0.0) || !(t2 > 0.0))
      throw LoadError(where(t.line) +
                      ": transformer record, line 3 (WINDV1/WINDV2): winding "
                      "voltages must be positive");
    b.tap = t1 / t2;
    if (b.tap < kRawMinTapPu || b.tap > kRawMaxTapPu)
      net.warnings.push_back(where(t.line + 2) +
                             ": transformer record line 3, field 1 (WINDV1): "
                             "ratio " +
                             std::to_string(b.tap) + " p.u. outside [" +
                             detail::raw_num(kRawMinTapPu) + ", " + detail::raw_num(kRawMaxTapPu) +
                             "]");
    b.shift_deg = t.ang1_deg;
    // Impedance on the system base (CZ codes). PSS/E places it between the two windings' ideal
    // transformers; seen from bus J through winding 2's ratio t2 it is t2^2 larger, and the
    // ratio at bus I becomes t1/t2 (the MATPOWER branch model). t2 = 1 leaves it unchanged.
    double r = t.r12, x = t.x12;
    detail::raw_winding_impedance(t.cz, net.base_mva, t.sbase12_mva, t.nomv1_kv, kv_i, r, x);
    r *= t2 * t2;
    x *= t2 * t2;
    b.r_pu = r;
    b.x_pu = x;
    if (t.cod1 == 1 && t.cont1 != 0 && t.status != 0 && t.ntp1 >= 2 && t.rma1 > t.rmi1 &&
        t.vma1 >= t.vmi1) {
      // Ratio limits and step in units of `tap`: WINDV1 enters t1 linearly (CW codes).
      const double per_windv = detail::raw_winding_ratio(t.cw, 1.0, true, t.nomv1_kv, kv_i) / t2;
      b.tap_control = true;
      b.tap_ctl_bus = bus_of(std::abs(t.cont1), t.line + 2, "transformer", cont1_field.c_str());
      b.tap_ctl_raises_with_tap = t.cont1 < 0;
      b.tap_min = t.rmi1 * per_windv;
      b.tap_max = t.rma1 * per_windv;
      b.tap_step = (t.rma1 - t.rmi1) / (t.ntp1 - 1) * per_windv;
      b.tap_v_min_pu = t.vmi1;
      b.tap_v_max_pu = t.vma1;
    }
    for (const auto& [v, name] : {std::pair{r, "1 (R1-2)"}, std::pair{x, "2 (X1-2)"}})
      if (std::fabs(v) > kRawMaxImpedancePu)
        net.warnings.push_back(where(t.line + 1) + ": transformer record line 2, field " + name +
                               ": |" + std::to_string(v) + "| p.u. on the system base exceeds " +
                               detail::raw_num(kRawMaxImpedancePu) +
                               " p.u.: the transformer acts as open");
    // Magnetising admittance at the winding-1 bus (CM codes).
    if (t.cm == 1) {
      b.g_from_pu = t.mag1;
      b.b_from_pu = t.mag2;
    } else {
      const double g = (t.mag1 / 1.0e6) / net.base_mva;
      const double y = t.mag2 * t.sbase12_mva / net.base_mva;
      b.g_from_pu = g;
      b.b_from_pu = -std::sqrt(std::max(y * y - g * g, 0.0));
    }
    net.branches.push_back(std::move(b));
  }

  // Three-winding transformers: a star-point bus each (numbered above every file bus, in file
  // order) and one branch per winding from its bus to the star (docs/psse-raw.md).
  {
    int next_number = 0;
    for (const Bus& b : net.buses) next_number = std::max(next_number, b.number);
    for (const RawTransformer3& t : rc.transformers3) {
      Index wb[3];
      double kv[3];
      static constexpr const char* kField[3] = {"1 (I)", "2 (J)", "3 (K)"};
      for (std::size_t w = 0; w < 3; ++w) {
        wb[w] = bus_of(t.bus[w], t.line, "three-winding transformer", kField[w]);
        kv[w] = net.buses[static_cast<std::size_t>(wb[w])].base_kv;
        if ((t.cw == 2 || t.cw == 3) && !(kv[w] > 0.0))
          throw LoadError(where(t.line) + ": transformer record, field 5 (CW): code " +
                          std::to_string(t.cw) + " needs positive base kV at bus " +
                          std::to_string(t.bus[w]));
      }
      const std::string id = std::to_string(t.bus[0]) + "-" + std::to_string(t.bus[1]) + "-" +
                             std::to_string(t.bus[2]) + " ckt '" + t.ckt + "'";
      const Bus& b1 = net.buses[static_cast<std::size_t>(wb[0])];
      Bus star;
      star.number = ++next_number;
      star.name = "STAR " + id;
      star.area = b1.area;
      star.zone = b1.zone;
      star.base_kv = b1.base_kv;
      star.type = t.status == 0 ? BusType::isolated : BusType::pq;
      star.vm_pu = t.vmstar_pu;
      star.va_deg = t.anstar_deg;
      star.is_star = true;
      net.buses.push_back(std::move(star));
      const auto s_idx = static_cast<Index>(net.buses.size() - 1);
      // Pair impedances on the system base, each converted with its first winding's NOMV and
      // bus (1-2: winding 1, 2-3: winding 2, 3-1: winding 3), then the star (delta-wye):
      // Z1 = (Z12 + Z31 - Z23) / 2 and cyclically.
      double rp[3], xp[3];
      for (std::size_t w = 0; w < 3; ++w) {
        rp[w] = t.r[w];
        xp[w] = t.x[w];
        detail::raw_winding_impedance(t.cz, net.base_mva, t.sbase_mva[w], t.nomv_kv[w], kv[w],
                                      rp[w], xp[w]);
      }
      const double rs[3] = {0.5 * (rp[0] + rp[2] - rp[1]), 0.5 * (rp[0] + rp[1] - rp[2]),
                            0.5 * (rp[1] + rp[2] - rp[0])};
      const double xs[3] = {0.5 * (xp[0] + xp[2] - xp[1]), 0.5 * (xp[0] + xp[1] - xp[2]),
                            0.5 * (xp[1] + xp[2] - xp[0])};
      for (std::size_t w = 0; w < 3; ++w) {
        Branch b;
        b.from = wb[w];
        b.to = s_idx;
        b.from_number = t.bus[w];
        b.to_number = net.buses[static_cast<std::size_t>(s_idx)].number;
        b.ckt = t.ckt;
        b.is_transformer = true;
        // STAT 2, 3, 4: winding 2, 3, 1 out of service
        const int out_code = w == 0 ? 4 : static_cast<int>(w) + 1;
        b.in_service = t.status != 0 && t.status != out_code;
        b.raw_line = t.line;
        b.rating_mw = t.rata_mva[w];
        b.tap = detail::raw_winding_ratio(t.cw, t.windv[w], t.windv_given[w], t.nomv_kv[w], kv[w]);
        if (!(b.tap > 0.0))
          throw LoadError(where(t.line + 2 + static_cast<int>(w)) + ": transformer record line " +
                          std::to_string(3 + w) + ", field 1 (WINDV" + std::to_string(w + 1) +
                          "): winding voltage must be positive");
        if (t.cw == 2 && !t.windv_given[w])
          net.notes.push_back(where(t.line + 2 + static_cast<int>(w)) +
                              ": three-winding transformer " + id + ": CW = 2 with WINDV" +
                              std::to_string(w + 1) + " blank: the bus base kV is used");
        if (b.tap < kRawMinTapPu || b.tap > kRawMaxTapPu)
          net.warnings.push_back(
              where(t.line + 2 + static_cast<int>(w)) + ": transformer record line " +
              std::to_string(3 + w) + ", field 1 (WINDV" + std::to_string(w + 1) + "): ratio " +
              std::to_string(b.tap) + " p.u. outside [" + detail::raw_num(kRawMinTapPu) + ", " +
              detail::raw_num(kRawMaxTapPu) + "]");
        b.shift_deg = t.ang_deg[w];
        b.r_pu = rs[w];
        b.x_pu = xs[w];
        if (w == 0) {
          // magnetising admittance at the winding-1 bus, as for two-winding transformers
          if (t.cm == 1) {
            b.g_from_pu = t.mag1;
            b.b_from_pu = t.mag2;
          } else {
            const double g = (t.mag1 / 1.0e6) / net.base_mva;
            const double y = t.mag2 * t.sbase_mva[0] / net.base_mva;
            b.g_from_pu = g;
            b.b_from_pu = -std::sqrt(std::max(y * y - g * g, 0.0));
          }
        }
        for (const auto& [v, name] : {std::pair{b.r_pu, "R"}, std::pair{b.x_pu, "X"}})
          if (std::fabs(v) > kRawMaxImpedancePu)
            net.warnings.push_back(where(t.line + 1) + ": three-winding transformer " + id +
                                   ", winding " + std::to_string(w + 1) + ": star " + name + " |" +
                                   std::to_string(v) + "| p.u. exceeds " +
                                   detail::raw_num(kRawMaxImpedancePu) +
                                   " p.u.: the winding acts as open");
        net.branches.push_back(std::move(b));
      }
    }
    if (!rc.transformers3.empty()) net.reindex();
  }

  int jumpers = 0;
  for (Branch& b : net.branches) {
    if (std::hypot(b.r_pu, b.x_pu) < kMinBranchImpedancePu) {
      b.x_pu = kMinBranchImpedancePu;
      ++jumpers;
    }
  }
  if (jumpers > 0)
    net.notes.push_back(std::to_string(jumpers) +
                        " branch(es) below the zero-impedance threshold "
                        "modelled with x = 1e-4 p.u.");

  for (const RawArea& ra : rc.areas) {
    Area a;
    a.number = ra.number;
    a.name = ra.name;
    a.swing_bus_number = ra.swing_bus;
    a.p_des_mw = ra.pdes_mw;
    a.p_tol_mw = ra.ptol_mw > 0.0 ? ra.ptol_mw : 10.0;
    net.areas.push_back(std::move(a));
  }
  // Areas used by buses but missing from the area data get a record, so area_index works.
  for (const Bus& b : net.buses) {
    if (net.area_index(b.area) < 0) {
      Area a;
      a.number = b.area;
      a.name = "AREA " + std::to_string(b.area);
      net.areas.push_back(std::move(a));
    }
  }
  return net;
}

/// @brief Reads a RAW file and builds its Network (make_network(read_raw(path, opts))).
inline Network load_network(const std::string& raw_path, const RawReadOptions& opts = {}) {
  return make_network(read_raw(raw_path, opts));
}

}  // namespace gridshield::power
