// SPDX-License-Identifier: MIT
// paper/report on a small fixture: the paper's number beside ours, agreement by the row's rule,
// the reason (with {ours} and {ref:ID} filled in) only where they differ, "not run" notes and
// missing CSVs named with the program to run, timings, and a clear error on a malformed file.
#include <doctest/doctest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "test_tmp.hpp"

// Whether the build made the example programs this test runs (a compile definition set by the
// build; undefined means yes). When it says yes, a missing program is a failure, not a pass.
#ifndef GRIDSHIELD_HAVE_EXAMPLES
#define GRIDSHIELD_HAVE_EXAMPLES 1
#endif

namespace fs = std::filesystem;

namespace {
const std::string kBin = std::string(GRIDSHIELD_BINARY_DIR) + "/bin/paper/report";

int run(const std::string& cmd, std::string& out) {
  const fs::path log = gridshield::testing::tmp_dir() / "paper_report_program.log";
  const int rc = std::system((cmd + " > " + log.string() + " 2>&1").c_str());
  std::ifstream f(log);
  std::stringstream ss;
  ss << f.rdbuf();
  out = ss.str();
  return rc;
}
std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}
/// The Markdown table line whose first cell is `row` and second `metric`.
std::string line_of(const std::string& md, const std::string& row, const std::string& metric) {
  const std::string key = "| " + row + " | " + metric + " |";
  const auto p = md.find(key);
  if (p == std::string::npos) return {};
  return md.substr(p, md.find('\n', p) - p);
}
}  // namespace

#if GRIDSHIELD_HAVE_EXAMPLES
TEST_CASE("report: paper numbers beside ours, reasons where they differ, missing programs named") {
  REQUIRE_MESSAGE(fs::exists(kBin),
                  kBin << " is missing: build the paper/report program (this build has examples "
                          "on)");
  const fs::path dir = gridshield::testing::fresh_tmp_subdir("paper_report_fixture");
  fs::create_directories(dir / "results/prog");
  std::ofstream(dir / "results/prog/prog.csv")
      << "variant,metric,mean,std,note\n"
         "as-given,\"Freq. nadir (Hz)\",59.97,0.01,\n"
         "physical-inertia,\"Freq. nadir (Hz)\",59.4071,0.002,\n"
         "as-given,H,27.88,0,\n"
         "physical-inertia,H,2.65,0,\n"
         "as-given,rocof,0.005,0,\n"
         "physical-inertia,rocof,0.2,0,\n"
         "as-given,count,2,0,\n"
         "as-given,count,3,0,\n"
         "as-given,ctx64,,,not run (--full)\n"
         "physical-inertia,ctx64,,,not run (--full)\n";
  std::ofstream(dir / "results/timings.csv")
      << "part,status,seconds,command\n"
         "\"prog\",\"ok\",1.5,\"bin/prog --out x\"\n"
         "\"other\",\"missing (not built: bin/other)\",,\"bin/other\"\n"
         "\"total\",\"ok\",3.0,\"./reproduce --quick\"\n";
  std::ofstream(dir / "paper.json") << R"json({"tables": [{
    "id": "perf", "title": "Fixture table", "paper_ref": "Table IV (tab:results)", "program": "prog",
    "columns": [{"label": "ours, as-given", "vars": {"variant": "as-given"}},
                {"label": "ours, physical", "vars": {"variant": "physical-inertia"}}],
    "rows": [
      {"row": "PID", "metric": "nadir", "paper": "59.407 ± 0.006", "value": 59.407, "abs_tol": 0.01, "fmt": "%.4f",
       "ours": {"csv": "prog/prog.csv", "where": {"variant": "{variant}", "metric": "Freq. nadir (Hz)"}, "col": "mean", "std_col": "std"},
       "reason": "ours {ours} Hz from the DYR dynamics, H_sys {ref:hsys} s"},
      {"row": "H_sys", "metric": "s", "paper": "5.2", "value": 5.2, "rel_tol": 0.1, "fmt": "%.2f", "id": "hsys",
       "ours": {"csv": "prog/prog.csv", "where": {"variant": "{variant}", "metric": "H"}, "col": "mean"},
       "reason": "this data's H_sys is {ours} s"},
      {"row": "ROCOF", "metric": "Hz/s", "paper": "< 0.01", "value": 0.01, "cmp": "lt", "fmt": "%.3f",
       "ours": {"csv": "prog/prog.csv", "where": {"variant": "{variant}", "metric": "rocof"}, "col": "mean"},
       "reason": "stress episodes"},
      {"row": "Sum", "metric": "count", "paper": "5", "value": 5, "abs_tol": 0, "fmt": "%.0f",
       "ours": {"csv": "prog/prog.csv", "where": {"metric": "count"}, "col": "mean", "agg": "sum"}, "reason": "never printed"},
      {"row": "K = 64", "metric": "ACE", "paper": "0", "value": 0, "fmt": "%.1f",
       "ours": {"csv": "prog/prog.csv", "where": {"variant": "{variant}", "metric": "ctx64"}, "col": "mean"}},
      {"row": "Latency", "metric": "ms", "paper": "10", "value": 10, "fmt": "%.1f",
       "ours": {"csv": "other/other.csv", "where": {}, "col": "median_ms", "program": "other"}}
    ]}]})json";
  std::string log;
  const int rc = run(kBin + " --results " + (dir / "results").string() + " --paper " +
                         (dir / "paper.json").string() + " --mode quick",
                     log);
  INFO(log);
  REQUIRE(rc == 0);
  const std::string md = slurp(dir / "results/REPORT.md");
  INFO(md);
  // Paper value beside both variants (with our std); the physical value agrees within 0.01 Hz,
  // the as-given one does not, so the reason is printed with {ours} = the differing value and
  // {ref:hsys} = the H_sys row's value in the same column.
  const std::string nadir = line_of(md, "PID", "nadir");
  CHECK(nadir.find("| 59.407 ± 0.006 | 59.9700 ± 0.0100 | 59.4071 ± 0.0020 |") !=
        std::string::npos);
  CHECK(nadir.find("ours 59.9700 Hz from the DYR dynamics, H_sys 27.88 s") != std::string::npos);
  CHECK(line_of(md, "H_sys", "s").find("this data's H_sys is 27.88 s") != std::string::npos);
  // "< 0.01": 0.005 agrees, 0.2 does not.
  CHECK(line_of(md, "ROCOF", "Hz/s").find("stress episodes") != std::string::npos);
  // Both rows of the sum found and added; 2 + 3 = 5 matches, so no reason.
  const std::string sum = line_of(md, "Sum", "count");
  CHECK(sum.find("| 5 |") != std::string::npos);
  CHECK(sum.find("matches") != std::string::npos);
  CHECK(sum.find("never printed") == std::string::npos);
  // An empty value carries the program's note; a missing CSV names the program to run.
  CHECK(line_of(md, "K = 64", "ACE").find("not run (--full)") != std::string::npos);
  CHECK(line_of(md, "Latency", "ms").find("missing other/other.csv: run other") !=
        std::string::npos);
  CHECK(md.find("run `build/bin/paper/other") != std::string::npos);
  // Timings: the recorded total, the missing part listed.
  CHECK(md.find("Total 3 s") != std::string::npos);
  CHECK(md.find("other: missing (not built: bin/other)") != std::string::npos);
  CHECK(md.find("Summary: 1 rows match the paper, 3 differ") != std::string::npos);

  // A malformed paper file: exit status 1 and a message naming the file.
  std::ofstream(dir / "bad.json") << "{\"tables\": [";
  const int bad = run(
      kBin + " --results " + (dir / "results").string() + " --paper " + (dir / "bad.json").string(),
      log);
  CHECK(bad != 0);
  CHECK(log.find("bad.json") != std::string::npos);
  fs::remove_all(dir);
}
#else
TEST_CASE("report: paper numbers beside ours [not run: built without examples]" * doctest::skip()) {
  MESSAGE("GRIDSHIELD_HAVE_EXAMPLES=0: the paper/report program was not built");
}
#endif
