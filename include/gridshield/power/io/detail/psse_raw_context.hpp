// SPDX-License-Identifier: MIT
// The state the PSS/E RAW section readers share: the case being built, the line cursor, the
// options, the per-section counts, and the note and warning helpers.
//
// Reporting policy (docs/psse-raw.md#what-is-reported-not-modelled): per-record notes of one
// kind are listed up to kRawMaxNotesPerKind and then only counted; warnings name a value that
// parses but is physically absurd, with its record and field.
#pragma once

#include <cmath>
#include <cstddef>
#include <string>
#include <string_view>
#include <utility>

#include "gridshield/power/io/detail/psse_raw_record.hpp"
#include "gridshield/power/io/psse_raw_case.hpp"

namespace gridshield::power::detail {

/// Per-record notes whose number is capped (the rest counted in one closing note). The last
/// two occur in revision-34 files only: a node of the node-breaker model named by NREG or NODn,
/// and distributed generation at a load (DGENF).
enum class RawNoteKind : int { wmod, cod, tab, modsw, node, dgen };
inline constexpr int kRawNoteKinds = 6;
/// How the closing "... and N more X note(s)" line names each kind, in RawNoteKind order.
inline constexpr std::string_view kRawNoteKindNames[kRawNoteKinds] = {"WMOD",  "COD1",     "TAB1",
                                                                      "MODSW", "NREG/NOD", "DGENF"};

/// @brief Where the fields that moved between revisions sit in their records (0-based), and
///        the names messages give them (docs/psse-raw.md#revision-34).
///
/// Revision 34 inserts the branch NAME and nine more ratings (RATE1..RATE12) before GI, and
/// nine more ratings per transformer winding before CODn; everything else the reader uses keeps
/// its position, and the fields revision 34 appends (generator and switched-shunt NREG,
/// transformer NODn, load DGENP/DGENQ/DGENF) have an index here (-1: absent in this revision).
/// Revision 35 moves the generator NREG after IREG and adds BASLOD after PB (MBASE .. WPF
/// move), moves NODn after CONTn (RMAn .. TABn move by one) and gives the switched shunt an ID,
/// NREG after SWREG and a status Si before each block (docs/psse-raw.md#revision-35).
struct RawLayout {
  int revision = 33;
  // Non-transformer branch record.
  int branch_name = -1;         ///< 'NAME' (revision 34, 35)
  std::size_t branch_rate = 6;  ///< first of the three ratings read (RATEA / RATE1)
  std::size_t branch_gi = 9;    ///< GI; BI, GJ, BJ and ST follow
  std::string_view branch_rate_names[3] = {"RATEA", "RATEB", "RATEC"};
  // Transformer winding record (record 3, and 4 and 5 of a three-winding transformer).
  std::size_t winding_cod = 6;  ///< CODn; CONTn follows
  std::size_t winding_rma = 8;  ///< RMAn; RMIn, VMAn, VMIn, NTPn, TABn follow
  int winding_node = -1;        ///< NODn (revision 34, 35)
  std::string_view winding_rate_names[3] = {"RATA1", "RATA2", "RATA3"};
  // Generator record.
  std::size_t generator_mbase = 8;  ///< MBASE; ZR, ZX, RT, XT, GTAP, STAT, RMPCT, PT, PB follow
  std::size_t generator_wmod = 26;  ///< WMOD; WPF follows
  int generator_nreg = -1;          ///< NREG (revision 34, 35)
  // Switched shunt record.
  int switched_shunt_id = -1;             ///< 'ID' (revision 35)
  std::size_t switched_shunt_modsw = 1;   ///< MODSW; ADJM, STAT, VSWHI, VSWLO, SWREM follow
  std::size_t switched_shunt_binit = 9;   ///< BINIT
  std::size_t switched_shunt_block = 10;  ///< the first block: N1 (revision 35: S1)
  std::size_t switched_shunt_stride = 2;  ///< fields per block: Ni, Bi (revision 35: Si, Ni, Bi)
  int switched_shunt_nreg = -1;           ///< NREG (revision 34, 35)
  std::string_view swrem_name = "SWREM";
  // Load record.
  int load_dgen = -1;  ///< DGENP; DGENQ and DGENF follow (revision 34, 35)
};

/// @brief The field layout of a revision (32 to 35; parse_raw refuses the others first).
inline RawLayout raw_layout(int revision) {
  RawLayout l;
  l.revision = revision;
  if (revision < 34) return l;
  l.branch_name = 6;
  l.branch_rate = 7;
  l.branch_gi = 19;
  l.branch_rate_names[0] = "RATE1";
  l.branch_rate_names[1] = "RATE2";
  l.branch_rate_names[2] = "RATE3";
  l.winding_cod = 15;
  l.winding_rma = 17;
  l.winding_node = 26;
  l.winding_rate_names[0] = "RATE1-1";
  l.winding_rate_names[1] = "RATE2-1";
  l.winding_rate_names[2] = "RATE3-1";
  l.generator_nreg = 28;
  l.switched_shunt_nreg = 26;
  l.load_dgen = 14;
  l.swrem_name = "SWREG";
  if (revision < 35) return l;
  l.winding_node = 17;
  l.winding_rma = 18;
  l.generator_nreg = 8;
  l.generator_mbase = 9;
  l.generator_wmod = 28;
  l.switched_shunt_id = 1;
  l.switched_shunt_modsw = 2;
  l.switched_shunt_nreg = 8;
  l.switched_shunt_binit = 11;
  l.switched_shunt_block = 12;
  l.switched_shunt_stride = 3;
  return l;
}

/// What parse_raw tracks while it reads one section.
struct RawSectionState {
  std::string_view name;       ///< section name as messages print it ("bus", "transformer")
  int records = 0;             ///< record lines seen in this section
  int skipped = 0;             ///< lines of a section this reader does not model
  int first_skipped = 0;       ///< line of the first of them
  int last_skipped = 0;        ///< line of the last of them
  bool cut_in_record = false;  ///< the file ends inside a multi-line transformer record
};

/// @brief Everything the section readers share while parse_raw reads one file.
struct RawParseContext {
  /// @param[in] text     the whole file content (must outlive the context)
  /// @param[in] source   file name or the name given to parse_raw
  /// @param[in] options  see RawReadOptions
  RawParseContext(std::string_view text, const std::string& source, const RawReadOptions& options)
      : lines(text), opts(options) {
    rc.source = source;
  }

  RawCase rc;                  ///< the case being built
  RawLines lines;              ///< cursor over the text; every line is consumed once
  const RawReadOptions& opts;  ///< how a cut-off file is treated
  RawSectionState section;     ///< the section being read
  RawLayout layout;            ///< field positions of the file's revision (set after line 1)

  /// Adds a per-record note unless kRawMaxNotesPerKind of its kind are listed already.
  void note(RawNoteKind kind, std::string msg) {
    if (note_count_[static_cast<int>(kind)]++ < kRawMaxNotesPerKind)
      rc.notes.push_back(std::move(msg));
  }

  /// Notes of one kind seen so far, listed or not.
  [[nodiscard]] int note_count(RawNoteKind kind) const noexcept {
    return note_count_[static_cast<int>(kind)];
  }

  /// Warns when |v| of field k exceeds bound; why is appended to the message (may be empty).
  void warn_abs(const RawRecord& r, std::size_t k, std::string_view name, double v, double bound,
                std::string_view unit, std::string_view why) {
    if (std::fabs(v) > bound)
      rc.warnings.push_back(r.where(k, name) + ": " + std::string(name) + " = " + r.text(k, name) +
                            " " + std::string(unit) + " exceeds " + raw_num(bound) + " " +
                            std::string(unit) + " in magnitude" + std::string(why));
  }

  /// Warns on a negative rating (MVA) in field k.
  void warn_negative(const RawRecord& r, std::size_t k, std::string_view name, double v) {
    if (v < 0.0)
      rc.warnings.push_back(r.where(k, name) + ": negative rating " + r.text(k, name) + " MVA");
  }

  /// Warns on a voltage (p.u.) in field k outside [kRawMinVoltagePu, kRawMaxVoltagePu].
  void warn_voltage(const RawRecord& r, std::size_t k, std::string_view name, double v) {
    if (v < kRawMinVoltagePu || v > kRawMaxVoltagePu)
      rc.warnings.push_back(r.where(k, name) + ": voltage " + r.text(k, name) + " p.u. outside [" +
                            raw_num(kRawMinVoltagePu) + ", " + raw_num(kRawMaxVoltagePu) +
                            "] p.u.");
  }

 private:
  int note_count_[kRawNoteKinds] = {0, 0, 0, 0, 0, 0};
};

}  // namespace gridshield::power::detail
