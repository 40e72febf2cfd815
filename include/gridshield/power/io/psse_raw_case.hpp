// SPDX-License-Identifier: MIT
// The records of a PSS/E RAW power-flow case (revisions 32 and 33) as parse_raw returns them.
//
// Every record keeps the file's own units and its source line; the bounds below decide which
// parsed values parse_raw reports as physically absurd (docs/psse-raw.md).
#pragma once

#include <string>
#include <utility>
#include <vector>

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

}  // namespace gridshield::power
