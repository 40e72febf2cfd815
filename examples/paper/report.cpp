// SPDX-License-Identifier: MIT
// paper/report: results/REPORT.md from the paper programs' CSV files and the paper's numbers.
//
// Reads examples/paper/paper_numbers.json (the paper's tables, transcribed, each row with the
// lookup that finds our number in a program's CSV and the reason printed where they differ),
// every CSV it names under the results folder, and results/timings.csv (written by ./reproduce:
// part,status,seconds,command). Writes one Markdown file: a summary, every paper table with
// the paper's number beside ours (one column per plant variant or method) and a one-line reason
// wherever they differ, the time each part took, what is missing and which program to run for
// it, and each program's own Markdown output.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "format.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kAbout =
    "  Writes DIR/REPORT.md (or FILE): every table of the paper (FILE, default\n"
    "  <repo>/examples/paper/paper_numbers.json) with our numbers from the programs' CSV files\n"
    "  under DIR, the paper's number beside ours, a one-line reason where they differ, the\n"
    "  timings of DIR/timings.csv (part,status,seconds,command; written by ./reproduce) and\n"
    "  each program's own Markdown output (DIR/<program>/*.md).";

/// A CSV file as rows of named fields (first line = header). Quoted fields may hold commas
/// and doubled quotes.
struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  int col(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return static_cast<int>(i);
    return -1;
  }
};

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cur += '"';
        ++i;
      } else if (c == '"')
        quoted = false;
      else
        cur += c;
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

std::optional<Csv> read_csv(const fs::path& p) {
  std::ifstream f(p);
  if (!f) return std::nullopt;
  Csv c;
  std::string line;
  if (!std::getline(f, line)) return c;
  c.header = split_csv_line(line);
  while (std::getline(f, line))
    if (!line.empty()) c.rows.push_back(split_csv_line(line));
  return c;
}

std::optional<double> to_number(const std::string& s) {
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str()) return std::nullopt;
  while (*end == ' ') ++end;
  if (*end != '\0') return std::nullopt;
  return v;
}

/// Replaces every {name} of `vars` in `s`.
std::string subst(std::string s, const std::map<std::string, std::string>& vars) {
  for (const auto& [k, v] : vars) {
    const std::string key = "{" + k + "}";
    for (std::size_t p = s.find(key); p != std::string::npos; p = s.find(key, p + v.size()))
      s.replace(p, key.size(), v);
  }
  return s;
}

std::string fmt_num(const std::string& f, double v) {
  return paper::fmt(f.c_str(), v);
}

/// Our value for one row and one column.
struct Ours {
  std::optional<double> value, std;
  std::string missing;  ///< why there is no value ("" when there is one)
  std::string program;  ///< the program to run when the file is missing
  bool file_missing = false;
};

class Report {
 public:
  Report(fs::path results, fs::path repo) : results_(std::move(results)), repo_(std::move(repo)) {}

  const Csv* csv(const std::string& rel) {
    auto it = cache_.find(rel);
    if (it == cache_.end()) {
      auto c = read_csv(results_ / rel);
      it = cache_.emplace(rel, c ? std::make_unique<Csv>(std::move(*c)) : nullptr).first;
    }
    return it->second.get();
  }

  Ours lookup(const json& L, const std::map<std::string, std::string>& vars,
              const std::string& program) {
    Ours o;
    o.program = L.value("program", program);
    if (L.contains("max_of")) {
      for (const auto& t : L["max_of"]) {
        const Ours a = lookup(t, vars, program);
        if (!a.value) return a;
        o.value = o.value ? std::max(*o.value, *a.value) : *a.value;
      }
      return o;
    }
    const double scale = L.value("scale", 1.0);
    if (L.contains("json")) {
      std::string path = subst(L["json"].get<std::string>(), vars);
      const fs::path full = path.rfind('@', 0) == 0 ? repo_ / path.substr(1) : results_ / path;
      std::ifstream f(full);
      if (!f) {
        o.missing = "missing file " + path;
        o.file_missing = true;
        return o;
      }
      json j;
      try {
        j = json::parse(f);
      } catch (const std::exception& e) {
        o.missing = path + ": not valid JSON";
        return o;
      }
      const json* cur = &j;
      std::stringstream keys(L.value("key", std::string()));
      std::string k;
      while (std::getline(keys, k, '.')) {
        if (!cur->is_object() || !cur->contains(k)) {
          o.missing = path + " has no key " + L.value("key", std::string());
          return o;
        }
        cur = &(*cur)[k];
      }
      if (!cur->is_number()) {
        o.missing = path + ": " + L.value("key", std::string()) + " is not a number";
        return o;
      }
      o.value = cur->get<double>() * scale;
      return o;
    }
    const std::string rel = subst(L.at("csv").get<std::string>(), vars);
    const Csv* c = csv(rel);
    if (!c) {
      o.missing = "missing " + rel;
      o.file_missing = true;
      return o;
    }
    const int col = c->col(L.at("col").get<std::string>());
    if (col < 0) {
      o.missing = rel + " has no column '" + L.at("col").get<std::string>() + "'";
      return o;
    }
    const int std_col = L.contains("std_col") ? c->col(L["std_col"].get<std::string>()) : -1;
    const int note_col = c->col("note");
    std::vector<std::pair<int, std::string>> where;
    if (L.contains("where"))
      for (const auto& [k, v] : L["where"].items()) {
        const int ci = c->col(k);
        if (ci < 0) {
          o.missing = rel + " has no column '" + k + "'";
          return o;
        }
        where.emplace_back(ci, subst(v.get<std::string>(), vars));
      }
    std::vector<std::tuple<int, double, double>> ranges;
    if (L.contains("range"))
      for (const auto& [k, v] : L["range"].items()) {
        const int ci = c->col(k);
        if (ci < 0) {
          o.missing = rel + " has no column '" + k + "'";
          return o;
        }
        ranges.emplace_back(ci, v.at(0).get<double>(), v.at(1).get<double>());
      }
    const std::string agg = L.value("agg", std::string("first"));
    std::vector<double> vals, stds;
    std::string note;
    for (const auto& r : c->rows) {
      auto field = [&](int i) {
        return i >= 0 && i < static_cast<int>(r.size()) ? r[static_cast<std::size_t>(i)]
                                                        : std::string();
      };
      bool ok = true;
      for (const auto& [ci, v] : where) ok = ok && field(ci) == v;
      for (const auto& [ci, lo, hi] : ranges) {
        const auto x = to_number(field(ci));
        ok = ok && x && *x >= lo && *x <= hi;
      }
      if (!ok) continue;
      const auto x = to_number(field(col));
      if (!x) {
        if (note.empty()) note = field(note_col);
        continue;
      }
      vals.push_back(*x);
      if (const auto s = to_number(field(std_col))) stds.push_back(*s);
      if (agg == "first") break;
    }
    if (agg == "count") {
      o.value = static_cast<double>(vals.size());
      return o;
    }
    if (vals.empty()) {
      std::string w;
      const json where_j = L.value("where", json::object());  // a named copy: items() refers to it
      for (const auto& [k, v] : where_j.items())
        w += (w.empty() ? "" : ", ") + k + " = " + subst(v.get<std::string>(), vars);
      o.missing = note.empty() ? "no row (" + w + ") in " + rel : note;
      return o;
    }
    double v = vals[0];
    if (agg == "sum" || agg == "mean") {
      v = 0;
      for (double x : vals) v += x;
      if (agg == "mean") v /= static_cast<double>(vals.size());
    } else if (agg == "min") {
      v = *std::min_element(vals.begin(), vals.end());
    } else if (agg == "max") {
      v = *std::max_element(vals.begin(), vals.end());
    }
    o.value = v * scale;
    if (agg == "first" && !stds.empty()) o.std = stds[0] * scale;
    return o;
  }

 private:
  fs::path results_, repo_;
  std::map<std::string, std::unique_ptr<Csv>> cache_;
};

/// Does our value agree with the paper's?
bool agrees(const json& row, double ours) {
  const std::string cmp = row.value("cmp", std::string("approx"));
  if (cmp == "na" || !row.contains("value") || row["value"].is_null()) return true;
  const double v = row["value"].get<double>();
  if (cmp == "lt") return ours < v;
  if (cmp == "gt") return ours > v;
  if (cmp == "range") return ours >= row.value("lo", v) && ours <= row.value("hi", v);
  const bool has_abs = row.contains("abs_tol"), has_rel = row.contains("rel_tol");
  const double tol =
      std::max(row.value("abs_tol", 0.0),
               (has_abs || has_rel ? row.value("rel_tol", 0.0) : 0.05) * std::abs(v));
  return std::abs(ours - v) <= tol + 1e-12 * std::abs(v);
}

std::string md_escape(std::string s) {
  for (std::size_t p = s.find('|'); p != std::string::npos; p = s.find('|', p + 2))
    s.replace(p, 1, "\\|");
  return s;
}

/// One cell of a paper table: our value and whether it agrees with the paper's.
struct Cell {
  Ours ours;
  bool agree = true;
};
using Cells = std::vector<std::vector<std::vector<Cell>>>;               // [table][row][column]
using Refs = std::map<std::string, std::map<std::size_t, std::string>>;  // id -> column -> text

/// Pass 1: every value of every row and column (and the {ref:ID} texts for the reasons).
Cells lookup_all(const json& paper, Report& rep, Refs& refs) {
  Cells cells;
  for (const auto& t : paper["tables"]) {
    auto& tc = cells.emplace_back();
    const std::string program = t.value("program", std::string());
    for (const auto& row : t.at("rows")) {
      auto& rc = tc.emplace_back();
      std::size_t ci = 0;
      for (const auto& col : t.at("columns")) {
        std::map<std::string, std::string> vars;
        const json vars_j = col.value("vars", json::object());
        for (const auto& [k, v] : vars_j.items()) vars[k] = v.get<std::string>();
        Cell c;
        c.ours = rep.lookup(row.at("ours"), vars, program);
        if (c.ours.value) {
          c.agree = agrees(row, *c.ours.value);
          if (row.contains("id"))
            refs[subst(row["id"].get<std::string>(), vars)][ci] =
                fmt_num(row.value("fmt", std::string("%.4g")), *c.ours.value);
        }
        rc.push_back(c);
        ++ci;
      }
    }
  }
  return cells;
}

/// The counts of the summary line.
struct Tally {
  int agree = 0, differ = 0, missing = 0, na = 0;
  std::map<std::string, std::vector<std::string>> to_run;  // program -> tables it provides
};

/// Pass 2: the Markdown of every paper table.
std::string tables_md(const json& paper, const Cells& cells, const Refs& refs, Tally& tally) {
  auto resolve_refs = [&](std::string s, std::size_t ci) {
    for (std::size_t p = s.find("{ref:"); p != std::string::npos; p = s.find("{ref:", p + 1)) {
      const std::size_t e = s.find('}', p);
      if (e == std::string::npos) break;
      const std::string id = s.substr(p + 5, e - p - 5);
      std::string v = "(not measured)";
      if (auto it = refs.find(id); it != refs.end() && !it->second.empty()) {
        auto jt = it->second.find(ci);
        v = jt != it->second.end() ? jt->second : it->second.begin()->second;
      }
      s.replace(p, e - p + 1, v);
    }
    return s;
  };
  int& n_agree = tally.agree;
  int& n_differ = tally.differ;
  int& n_missing = tally.missing;
  int& n_na = tally.na;
  auto& to_run = tally.to_run;
  // Pass 2: the Markdown.
  std::string body;
  std::size_t ti = 0;
  for (const auto& t : paper["tables"]) {
    const auto& cols = t.at("columns");
    body += "### " + t.value("title", std::string()) +
            " — paper: " + t.value("paper_ref", std::string()) + "\n\n";
    if (t.contains("note")) body += t["note"].get<std::string>() + "\n\n";
    body += "| Row | Metric | Paper";
    std::string sep = "|---|---|---";
    for (const auto& c : cols) {
      body += " | " + c.value("label", std::string("ours"));
      sep += "|---";
    }
    body += " | Agreement / why they differ |\n" + sep + "|---|\n";
    std::size_t ri = 0;
    for (const auto& row : t.at("rows")) {
      const auto& rc = cells[ti][ri];
      const std::string f = row.value("fmt", std::string("%.4g"));
      body += "| " + md_escape(row.value("row", std::string())) + " | " +
              md_escape(row.value("metric", std::string())) + " | " +
              md_escape(row.value("paper", std::string()));
      bool any_value = false, all_agree = true, any_missing = false;
      std::string first_diff, missing_text;
      std::size_t diff_col = 0;
      for (std::size_t ci = 0; ci < rc.size(); ++ci) {
        const Cell& c = rc[ci];
        if (c.ours.value) {
          any_value = true;
          std::string s = fmt_num(f, *c.ours.value);
          if (c.ours.std) s += " ± " + fmt_num(f, *c.ours.std);
          body += " | " + s;
          if (!c.agree && all_agree) {
            first_diff = fmt_num(f, *c.ours.value);
            diff_col = ci;
          }
          all_agree = all_agree && c.agree;
        } else {
          any_missing = true;
          body += " | –";
          if (missing_text.empty()) {
            missing_text = c.ours.missing;
            if (c.ours.file_missing && !c.ours.program.empty()) {
              missing_text += ": run " + c.ours.program;
              auto& tabs = to_run[c.ours.program];
              const std::string id = t.value("id", std::string());
              if (std::find(tabs.begin(), tabs.end(), id) == tabs.end()) tabs.push_back(id);
            }
          }
        }
      }
      const bool na = row.value("cmp", std::string("approx")) == "na" || !row.contains("value") ||
                      row["value"].is_null();
      std::string why;
      if (!any_value) {
        why = "missing: " + missing_text;
        ++n_missing;
      } else if (na) {
        why = "no number in the paper to compare";
        ++n_na;
      } else if (all_agree) {
        why = "matches";
        ++n_agree;
      } else {
        std::map<std::string, std::string> v = {{"ours", first_diff},
                                                {"paper", row.value("paper", std::string())}};
        why = resolve_refs(subst(row.value("reason", std::string("(no reason recorded)")), v),
                           diff_col);
        if (why.empty()) why = "(no reason recorded)";
        ++n_differ;
      }
      if (any_value && any_missing) {
        std::string labels;
        for (std::size_t ci = 0; ci < rc.size(); ++ci)
          if (!rc[ci].ours.value)
            labels += (labels.empty() ? "" : ", ") + cols[ci].value("label", std::string("ours"));
        why += " (no value for " + labels + ")";
      }
      body += " | " + md_escape(why) + " |\n";
      ++ri;
    }
    body += "\n";
    ++ti;
  }

  return body;
}

/// The time each part took (DIR/timings.csv) and the parts that did not succeed.
std::string timings_md(const fs::path& results, std::vector<std::string>& missing_parts) {
  // Timings and missing programs.
  std::string timing;
  double total_s = 0, total_given = -1;
  if (const auto tc = read_csv(results / "timings.csv")) {
    const int cp = tc->col("part"), cs = tc->col("status"), ct = tc->col("seconds"),
              cc = tc->col("command");
    timing += "| Part | Status | Wall time (s) | Command |\n|---|---|---|---|\n";
    for (const auto& r : tc->rows) {
      auto field = [&](int i) {
        return i >= 0 && i < static_cast<int>(r.size()) ? r[static_cast<std::size_t>(i)]
                                                        : std::string();
      };
      const auto s = to_number(field(ct));
      if (s && field(cp) == "total")
        total_given = *s;
      else if (s)
        total_s += *s;
      timing += "| " + md_escape(field(cp)) + " | " + md_escape(field(cs)) + " | " +
                (s ? fmt_num("%.1f", *s) : "–") + " | `" + md_escape(field(cc)) + "` |\n";
      if (field(cs) != "ok" && !field(cs).empty())
        missing_parts.push_back(field(cp) + ": " + field(cs));
    }
    if (total_given >= 0) total_s = total_given;
    timing += "\nTotal " + fmt_num("%.0f", total_s) + " s (" + fmt_num("%.1f", total_s / 60.0) +
              " min).\n";
  } else {
    timing = "No " + (results / "timings.csv").string() + " (it is written by ./reproduce).\n";
  }

  return timing;
}

/// Each program's own Markdown (every *.md under `results` but `out`), headings demoted.
std::string own_outputs_md(const fs::path& results, const fs::path& out) {
  std::ostringstream md;
  // Each program's own Markdown.
  std::vector<fs::path> mds;
  if (fs::exists(results))
    for (const auto& e : fs::recursive_directory_iterator(results))
      if (e.is_regular_file() && e.path().extension() == ".md" &&
          e.path().filename() != out.filename())
        mds.push_back(e.path());
  std::sort(mds.begin(), mds.end());
  if (!mds.empty()) {
    md << "## Each program's own output\n\n";
    for (const auto& p : mds) {
      std::ifstream f(p);
      std::stringstream ss;
      ss << f.rdbuf();
      std::string text = ss.str();
      // Demote the program's headings below ours.
      std::string demoted;
      std::istringstream ls(text);
      const std::string dir = fs::relative(p.parent_path(), results).generic_string();
      for (std::string line; std::getline(ls, line);) {
        if (line.rfind('#', 0) == 0) line = "###" + line;
        // Images are named relative to the program's folder; REPORT.md lives above it.
        for (std::size_t q = line.find("]("); q != std::string::npos && dir != ".";
             q = line.find("](", q + 2))
          if (line.compare(q + 2, 4, "http") != 0 && line.rfind("![", 0) == 0)
            line.insert(q + 2, dir + "/");
        demoted += line + "\n";
      }
      md << "<details><summary>" << fs::relative(p, results).string() << "</summary>\n\n"
         << demoted << "\n</details>\n\n";
    }
  }
  return md.str();
}

/// The head of REPORT.md: what it is, the summary counts and what is missing.
std::string summary_md(const std::string& results, const std::string& mode,
                       const std::string& commit, const Tally& tally,
                       const std::vector<std::string>& missing_parts) {
  const int n_agree = tally.agree, n_differ = tally.differ, n_missing = tally.missing,
            n_na = tally.na;
  const auto& to_run = tally.to_run;
  std::ostringstream md;
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  char date[64];
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  md << "# Reproducing the paper: our numbers beside the paper's\n\n"
     << "Generated " << date << " by `paper/report`"
     << (mode.empty() ? "" : " (mode: " + mode + ")")
     << (commit.empty() ? "" : ", source " + commit) << ", from the CSV files under `" << results
     << "/` and the paper's numbers in `examples/paper/paper_numbers.json`. Every number in the "
        "'ours' columns "
        "was computed by the program named in its table; nothing is copied from the paper. Two "
        "plant variants: "
        "**as-given** (the NPCC data as distributed: 21 GENCLS external equivalents, four with H "
        "= 1000 s) and "
        "**physical inertia** (the equivalents rescaled to H = 5 s, D = 1 p.u. on a rating "
        "derived from their output).\n\n"
     << "Summary: " << n_agree << " rows match the paper, " << n_differ
     << " differ (reason given), " << n_missing << " have no number of ours yet, " << n_na
     << " have no paper number to compare.\n\n";
  if (!to_run.empty() || !missing_parts.empty()) {
    md << "## Missing\n\n";
    for (const auto& p : missing_parts) md << "- " << p << "\n";
    for (const auto& [prog, tabs] : to_run) {
      std::string list;
      for (const auto& t : tabs) list += (list.empty() ? "" : ", ") + t;
      md << "- no output of `" << prog << "` (tables: " << list << ")";
      if (prog.find(' ') ==
          std::string::npos)  // a program of ours, not a note such as "train_dt (model card)"
        md << ": run `build/bin/" << (prog == "npcc_eigen" ? "" : "paper/") << prog << " --out "
           << results << "/" << prog << "` (or `./reproduce`)";
      md << "\n";
    }
    md << "\n";
  }
  return md.str();
}

}  // namespace

int main(int argc, char** argv) {
  std::string results = "results", paper_file, out, repo, mode, commit;
#ifdef GRIDSHIELD_SOURCE_DIR
  repo = GRIDSHIELD_SOURCE_DIR;
#else
  repo = ".";
#endif
  paper::Cli cli("report", kAbout);
  cli.option("--results", results, "DIR", "the programs' output folders")
      .option("--paper", paper_file, "FILE",
              "the paper's numbers (default <repo>/examples/paper/"
              "paper_numbers.json)")
      .option("--out", out, "FILE", "the report (default DIR/REPORT.md)")
      .option("--repo", repo, "DIR", "repository root for '@' paths in the paper file")
      .option("--mode", mode, "TEXT", "run mode printed in the header (e.g. quick, full)")
      .option("--commit", commit, "TEXT", "source revision printed in the header");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  if (paper_file.empty())
    paper_file = (fs::path(repo) / "examples/paper/paper_numbers.json").string();
  if (out.empty()) out = (fs::path(results) / "REPORT.md").string();

  json paper;
  try {
    std::ifstream f(paper_file);
    if (!f) throw std::runtime_error("cannot open the file");
    paper = json::parse(f);
    if (!paper.contains("tables") || !paper["tables"].is_array())
      throw std::runtime_error("no 'tables' array");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "report: %s: %s\n", paper_file.c_str(), e.what());
    return 1;
  }

  try {
    Report rep(results, repo);
    Refs refs;
    const Cells cells = lookup_all(paper, rep, refs);
    Tally tally;
    const std::string body = tables_md(paper, cells, refs, tally);
    std::vector<std::string> missing_parts;
    const std::string timing = timings_md(results, missing_parts);
    std::ostringstream md;
    md << summary_md(results, mode, commit, tally, missing_parts);
    md << "## Tables\n\n" << body << "## Time each part took\n\n" << timing << "\n";

    md << own_outputs_md(results, out);
    fs::create_directories(fs::path(out).parent_path().empty() ? fs::path(".")
                                                               : fs::path(out).parent_path());
    std::ofstream(out) << md.str();
    std::printf(
        "report: %d rows match, %d differ, %d missing, %d without a paper number; wrote %s\n",
        tally.agree, tally.differ, tally.missing, tally.na, out.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "report: %s: %s\n", paper_file.c_str(), e.what());
    return 1;
  }
  return 0;
}
