// SPDX-License-Identifier: MIT
// The programs gridshield_simulate and gridshield_eigen (docs/plant.md#programs) on the Kundur
// two-area case: the CSV's columns and rows for a tie-circuit trip, the steady frequency after a
// load step against the governors' droop, the messages naming an argument whose branch or bus
// does not exist, and the eigenvalue table's inter-area mode.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "test_tmp.hpp"

// Whether the build made the example programs this test runs (a compile definition set by the
// build; undefined means yes). When it says yes, a missing program is a failure, not a pass.
#ifndef GRIDSHIELD_HAVE_EXAMPLES
#define GRIDSHIELD_HAVE_EXAMPLES 1
#endif

namespace test_gridshield_simulate_program {

const std::string kSimBin = std::string(GRIDSHIELD_BINARY_DIR) + "/bin/gridshield_simulate";
const std::string kEigBin = std::string(GRIDSHIELD_BINARY_DIR) + "/bin/gridshield_eigen";
const std::string kCase =
    std::string(GRIDSHIELD_TEST_DATA_DIR) + "/power/cases/kundur_two_area_handmade/kundur_two_area";

// Runs a program (`bin`) with `args` on the Kundur case; returns its exit status, its output in
// `log`.
int run_sim(const std::string& args, std::string& log, const std::string& bin = kSimBin) {
  const std::string out = gridshield::testing::tmp_file("gridshield_simulate.log");
  const std::string cmd = bin + " --raw " + kCase + ".raw --dyr " + kCase + ".dyr " + args;
  const int rc = std::system((cmd + " > " + out + " 2>&1").c_str());
  std::ifstream f(out);
  std::stringstream ss;
  ss << f.rdbuf();
  log = ss.str();
  return rc;
}

// The CSV as a header and rows of numbers.
struct SimCsv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  [[nodiscard]] std::size_t col(const std::string& name) const {
    for (std::size_t k = 0; k < header.size(); ++k)
      if (header[k] == name) return k;
    return header.size();
  }
};

// A cell as a number; NaN for a name (the eigenvalue table's state columns).
double cell_number(const std::string& cell) {
  char* end = nullptr;
  const double v = std::strtod(cell.c_str(), &end);
  return end == cell.c_str() + cell.size() && !cell.empty() ? v : std::nan("");
}

SimCsv read_sim_csv(const std::string& path) {
  SimCsv c;
  std::ifstream f(path);
  std::string line;
  bool first = true;
  while (std::getline(f, line)) {
    std::stringstream ss(line);
    std::string cell;
    std::vector<double> row;
    while (std::getline(ss, cell, ',')) {
      if (first)
        c.header.push_back(cell);
      else
        row.push_back(cell_number(cell));
    }
    if (!first) c.rows.push_back(row);
    first = false;
  }
  return c;
}

}  // namespace test_gridshield_simulate_program

#if GRIDSHIELD_HAVE_EXAMPLES
TEST_CASE("gridshield_simulate: a Kundur tie-circuit trip writes every unit and bus at 0.01 s") {
  using namespace test_gridshield_simulate_program;
  REQUIRE_MESSAGE(std::filesystem::exists(kSimBin),
                  kSimBin << " is missing: build the gridshield_simulate target");
  const std::string dir = gridshield::testing::tmp_file("gridshield_simulate_trip");
  std::string log;
  const int rc = run_sim("--trip-branch 7,8,1@1 --duration 5 --out " + dir, log);
  INFO(log);
  REQUIRE(rc == 0);
  CHECK(log.find("real-time factor") != std::string::npos);
  const SimCsv c = read_sim_csv(dir + "/trajectory.csv");
  std::vector<std::string> want = {"t"};
  for (const char* kind : {"omega_", "delta_"})
    for (int b = 1; b <= 4; ++b) want.push_back(kind + std::to_string(b) + "_1");
  want.emplace_back("f_coi_hz");
  for (int b = 1; b <= 11; ++b) want.push_back("v_" + std::to_string(b));
  CHECK(c.header == want);
  REQUIRE(c.rows.size() == 501);
  CHECK(c.rows.back()[0] == doctest::Approx(5.0));
  for (const auto& r : c.rows) REQUIRE(r.size() == want.size());
  // at rest before the trip (speeds 1, 60 Hz, the power flow's 1.03 p.u. at G1), moving after
  const auto& r0 = c.rows[50];  // t = 0.5 s
  for (std::size_t k = 1; k <= 4; ++k) CHECK(std::abs(r0[k] - 1.0) < 1e-12);
  CHECK(r0[c.col("f_coi_hz")] == doctest::Approx(60.0).epsilon(1e-12));
  CHECK(r0[c.col("v_1")] == doctest::Approx(1.03).epsilon(1e-9));
  double swing = 0.0;
  for (const auto& r : c.rows) swing = std::max(swing, std::abs(r[1] - r[3]));
  CHECK(swing > 1e-3);  // G1 against G3: the inter-area swing the trip starts
}

TEST_CASE("gridshield_simulate: after a load step f_coi settles on the governors' droop") {
  using namespace test_gridshield_simulate_program;
  REQUIRE(std::filesystem::exists(kSimBin));
  const std::string dir = gridshield::testing::tmp_file("gridshield_simulate_step");
  std::string log;
  const int rc = run_sim("--load-step 7,100@1 --duration 40 --out " + dir, log);
  INFO(log);
  REQUIRE(rc == 0);
  const SimCsv c = read_sim_csv(dir + "/trajectory.csv");
  const std::size_t fc = c.col("f_coi_hz");
  REQUIRE(fc < c.header.size());
  double sum = 0.0;
  int n = 0;
  for (const auto& r : c.rows)
    if (r[0] >= 30.0) {
      sum += r[fc];
      ++n;
    }
  REQUIRE(n > 0);
  // Four TGOV1 with R = 0.05 on 900 MVA take 100 MW with df = -100 MW R f0 / (4 x 900 MW):
  // -0.0833 Hz. The step's admittance draws 100 MW at the initial voltage; voltages and losses
  // move a little after it, hence 6 % of df.
  const double df_droop = -100.0 * 0.05 * 60.0 / 3600.0;
  MESSAGE("mean f_coi over 30-40 s " << sum / n << " Hz, droop " << 60.0 + df_droop << " Hz");
  CHECK(std::abs(sum / n - (60.0 + df_droop)) < 0.06 * std::abs(df_droop));
}

TEST_CASE("gridshield_simulate: a branch or bus the case lacks is named with its argument") {
  using namespace test_gridshield_simulate_program;
  REQUIRE(std::filesystem::exists(kSimBin));
  const std::string dir = gridshield::testing::tmp_file("gridshield_simulate_bad");
  std::string log;
  CHECK(run_sim("--trip-branch 7,8,3@1 --out " + dir, log) != 0);
  CHECK(log.find("--trip-branch 7,8,3@1: no branch 7-8 circuit '3' in ") != std::string::npos);
  CHECK(run_sim("--load-step 12,100@1 --out " + dir, log) != 0);
  CHECK(log.find("--load-step 12,100@1: no bus 12 in ") != std::string::npos);
  CHECK(run_sim("--trip-branch 7,8@1 --out " + dir, log) != 0);
  CHECK(log.find("--trip-branch 7,8@1: expected FROM,TO,CKT@T") != std::string::npos);
  CHECK(!std::filesystem::exists(dir + "/trajectory.csv"));
}
TEST_CASE("gridshield_eigen: the Kundur case's table holds every state and the inter-area mode") {
  using namespace test_gridshield_simulate_program;
  REQUIRE_MESSAGE(std::filesystem::exists(kEigBin),
                  kEigBin << " is missing: build the gridshield_eigen target");
  const std::string dir = gridshield::testing::tmp_file("gridshield_eigen_kundur");
  std::string log;
  REQUIRE(run_sim("--out " + dir, log, kEigBin) == 0);
  INFO(log);
  const SimCsv c = read_sim_csv(dir + "/eig_base.csv");
  CHECK(c.header.size() == 14);  // real, imag, freq_hz, damping_ratio, 5 x (state, pf)
  CHECK(c.rows.size() == 36);    // 4 x (GENROU 6 + SEXS 1 + TGOV1 2)
  // The book's high-gain exciter case (test_kundur_two_area.cpp): one inter-area pair in
  // 0.55-0.70 Hz with |zeta| < 0.02, two local pairs in 1.05-1.25 Hz.
  int inter = 0, local = 0;
  for (const auto& r : c.rows) {
    if (r[1] <= 0.0) continue;
    if (r[2] > 0.55 && r[2] < 0.70 && std::abs(r[3]) < 0.02) ++inter;
    if (r[2] > 1.05 && r[2] < 1.25) ++local;
  }
  CHECK(inter == 1);
  CHECK(local == 2);
}
#else
TEST_CASE("gridshield_simulate on the Kundur case [not run: built without examples]" *
          doctest::skip()) {
  MESSAGE("GRIDSHIELD_HAVE_EXAMPLES=0: gridshield_simulate and gridshield_eigen were not built");
}
#endif
