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

/// Per-record notes whose number is capped (the rest counted in one closing note).
enum class RawNoteKind : int { wmod, cod, tab, modsw };
inline constexpr int kRawNoteKinds = 4;
/// How the closing "... and N more X note(s)" line names each kind, in RawNoteKind order.
inline constexpr std::string_view kRawNoteKindNames[kRawNoteKinds] = {"WMOD", "COD1", "TAB1",
                                                                      "MODSW"};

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
  int note_count_[kRawNoteKinds] = {0, 0, 0, 0};
};

}  // namespace gridshield::power::detail
