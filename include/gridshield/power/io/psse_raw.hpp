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
// line, in RawCase::notes. Values that parse but are physically absurd (kRawMaxImpedancePu and
// the other bounds in psse_raw_case.hpp) are named in RawCase::warnings.
//
// Error policy: every problem throws gridshield::LoadError whose message names the source
// (file name or the name given to parse_raw), the 1-based line number, the section, and the
// field (its position and PSS/E name). A file that ends inside a section or before the
// end-of-data record 'Q' is refused unless RawReadOptions::accept_truncated is set. The reader
// never recurses and consumes each line once, so hostile input (truncated, garbled, binary, huge
// numbers, NaN/Inf) ends in an error, not a crash or a hang.
//
// Layout: the records are declared in psse_raw_case.hpp, the field splitter and typed field
// reader in detail/psse_raw_record.hpp, the state the section readers share (case, line
// cursor, note counts, warning helpers) in detail/psse_raw_context.hpp, and one reader per
// section in detail/psse_raw_sections.hpp; parse_raw below walks the sections in file order.
#pragma once

#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>

#include "gridshield/core/error.hpp"
#include "gridshield/power/io/detail/psse_raw_context.hpp"
#include "gridshield/power/io/detail/psse_raw_record.hpp"
#include "gridshield/power/io/detail/psse_raw_sections.hpp"
#include "gridshield/power/io/psse_raw_case.hpp"

namespace gridshield::power {

/// @brief Parses RAW text (revision 32 or 33).
/// @param[in] text         the whole file content
/// @param[in] source_name  name used in error messages and RawCase::source (e.g. the path)
/// @param[in] opts         RawReadOptions::accept_truncated accepts a cut-off file with a note
/// @return every record read, in file order, in PSS/E units; RawCase::notes names what is not
///         modelled, RawCase::warnings what looks physically absurd
/// @throws LoadError naming source, line, section and field on any malformed or truncated input
inline RawCase parse_raw(std::string_view text, const std::string& source_name,
                         const RawReadOptions& opts = {}) {
  using detail::kRawSections;
  detail::RawParseContext ctx(text, source_name, opts);
  if (text.find('\0') != std::string_view::npos)
    throw LoadError(source_name + ": contains NUL bytes (binary file, not a PSS/E RAW text)");
  detail::read_raw_case_identification(ctx);

  const int sections =
      ctx.rc.revision == 33 ? detail::kRawSectionsRev33 : detail::kRawSectionsRev32;
  bool ended_q = false;
  for (int sec = 0; sec < sections && !ended_q; ++sec) {
    const std::string_view sname = kRawSections[sec].name;
    ctx.section = detail::RawSectionState{};
    ctx.section.name = sname;
    bool terminated = false;
    std::string_view ln;
    while (!ctx.section.cut_in_record && ctx.lines.next(ln)) {
      const int lno = ctx.lines.line();
      const std::string where = source_name + ":" + std::to_string(lno);
      auto fields = detail::split_raw_line(ln, where + ": " + std::string(sname) + " record");
      bool is_q = false;
      if (detail::raw_is_terminator(fields, is_q)) {
        terminated = true;
        ended_q = is_q;
        break;
      }
      if (fields.empty()) continue;  // blank or comment-only line
      ++ctx.section.records;
      const detail::RawRecord r(std::move(fields), ctx.rc.source, lno, sname);
      kRawSections[sec].read(ctx, r);
    }
    const detail::RawSectionState& st = ctx.section;
    if (!terminated) {
      // A file may end after the last section without 'Q'; anywhere else it was cut off.
      const std::string at = source_name + ":" + std::to_string(ctx.lines.line());
      if (sec == 0)
        throw LoadError(at + ": file ends inside the bus data (no '0' terminator line)");
      const std::string what =
          st.records > 0 || st.cut_in_record
              ? "file ends inside the " + std::string(sname) + " data (no '0' record closes " +
                    "the section" +
                    (st.cut_in_record ? ", and the last record is incomplete" : "") + ")"
              : "file ends after the " + std::string(kRawSections[sec - 1].name) +
                    " data, before the " + std::string(sname) + " data (no end-of-data 'Q' record)";
      if (!opts.accept_truncated)
        throw LoadError(at + ": " + what +
                        ": the file looks cut off; refused (accept it with "
                        "RawReadOptions::accept_truncated, npcc_powerflow --accept-truncated)");
      ctx.rc.notes.push_back(at + ": " + what +
                             "; accepted as truncated, later sections taken as empty" +
                             (st.cut_in_record ? " and the incomplete record dropped" : ""));
      break;
    }
    if (st.skipped > 0)
      ctx.rc.notes.push_back(source_name + ":" + std::to_string(st.first_skipped) + "-" +
                             std::to_string(st.last_skipped) + ": skipped " +
                             std::to_string(st.skipped) + " line(s) of " + std::string(sname) +
                             " data (not modelled)");
  }
  detail::add_raw_closing_notes(ctx);
  if (ctx.rc.buses.empty()) throw LoadError(source_name + ": no bus records");
  return std::move(ctx.rc);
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
