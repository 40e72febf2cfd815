// SPDX-License-Identifier: MIT
// PsseDynamicPlant against trajectories simulated by PSS/E (tests/data/power/psse_reference,
// PROVENANCE.md there): GENROU at three saturation levels, GENSAL, GENROU + SEXS with and without
// TE, and GENCLS, each a single machine against an infinite bus through the branch trip at 1 s
// that PSS/E simulated; the same case with constant-current and constant-power loads shows that
// the comparison sees the load model; GENROE and GENSAE read as GENROU and GENSAL measure what that
// approximation costs, and a finer step shows which residuals are integration error.
// docs/plant.md#validation-against-psse lists the errors.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "gridshield/power/dynamics/dae.hpp"
#include "gridshield/power/dynamics/events.hpp"
#include "gridshield/power/dynamics/sexs.hpp"
#include "gridshield/power/dynamics/trapezoid.hpp"
#include "gridshield/power/io/psse_dyr.hpp"
#include "gridshield/power/io/psse_raw.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/powerflow.hpp"
#include "gridshield/power/psse_dynamic_plant.hpp"

namespace test_psse_reference {

using namespace gridshield;
using namespace gridshield::power;

const std::string kRefDir = GRIDSHIELD_TEST_DATA_DIR "/power/psse_reference/";

// Our step (h in [1/120, 1/30] s, dividing 0.1 s, docs/plant.md#integration) and PSS/E's output
// step. Every third of our steps (0.025 s) falls on every fifth PSS/E row: no interpolation.
constexpr double kStepS = 1.0 / 120.0;
constexpr double kPsseStepS = 0.005;
constexpr int kOursPerSample = 3;
constexpr int kPssePerSample = 5;
constexpr double kEndS = 20.0;
constexpr double kTripS = 1.0;

// PSS/E reads a GENCLS with H = 0 as an infinite bus; our DYR reader requires H > 0, so the test
// gives such a machine H = 1e9 s: after the trip its speed moves by dP/(2H) per second, which
// over 20 s turns its angle by less than 1e-5 deg.
const std::string kInfiniteBusH = "1.0E9";

// The rows of a PSS/E channel file by output step q = round(t / 0.005). PSS/E sums its time in
// single precision (the last row says 19.9996 s), so a row may lie up to 1 ms off the grid. At
// the event PSS/E writes two rows with the same time, before and after the switching; the later
// one is kept, as our plant reports the state after an event that falls on a step.
std::map<long, std::vector<double>> read_psse_rows(const std::string& path) {
  std::ifstream in(path);
  REQUIRE_MESSAGE(in.good(), "cannot open " << path);
  std::map<long, std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) {
      char* end = nullptr;
      row.push_back(std::strtod(cell.c_str(), &end));
      REQUIRE_MESSAGE(end != cell.c_str(), path << ": not a number: '" << cell << "'");
    }
    if (row.empty()) continue;
    const long q = std::lround(row[0] / kPsseStepS);
    REQUIRE_MESSAGE(std::abs(row[0] - static_cast<double>(q) * kPsseStepS) < 1e-3,
                    path << ": time " << row[0] << " off the 5 ms grid");
    rows[q] = row;
  }
  return rows;
}

// The DYR records of `path` with every GENCLS of H = 0 given kInfiniteBusH (see there).
DyrCase read_dyr_infinite_bus(const std::string& path, const DyrOptions& opts = {}) {
  std::ifstream in(path, std::ios::binary);
  REQUIRE_MESSAGE(in.good(), "cannot open " << path);
  std::stringstream buf;
  buf << in.rdbuf();
  std::string text;
  for (const auto& rec : detail::dyr_records(path, buf.str())) {
    for (std::size_t k = 0; k < rec.size(); ++k) {
      std::string t = rec[k].text;
      if (k == 3 && rec[1].text == "GENCLS" && std::strtod(t.c_str(), nullptr) == 0.0)
        t = kInfiniteBusH;
      text += rec[k].quoted ? "'" + t + "' " : t + " ";
    }
    text += "/\n";
  }
  return parse_dyr(text, path, opts);
}

// One compared quantity: our value from the plant, PSS/E's from a column of its file.
struct PsseChannel {
  std::string name;
  int column = 0;    // 0-based column of the PSS/E file
  double tol = 0.0;  // allowed max |ours - PSS/E| over the run
  std::function<double(const PsseDynamicPlant&)> ours;
  int row_offset = 0;  // compare with the PSS/E row this many output steps later (SEXS, TE = 0)
};

// Errors of one channel, and both series at the sample times.
struct ChannelResult {
  double max_abs = 0.0, rms = 0.0, t_max_s = 0.0;
  std::vector<double> t_s, ours, psse;
};

// Degrees of unit k's rotor angle (the q axis in the network frame, as PSS/E's ANGL).
double rotor_angle_deg(const PsseDynamicPlant& p, Index k) {
  const auto& un = p.dae().units()[static_cast<std::size_t>(k)];
  return p.dae().x()[un.off] * 180.0 / std::numbers::pi;
}

std::complex<double> bus_v(const PsseDynamicPlant& p, int number) {
  return p.bus_voltages()[p.network().bus_index(number)];
}

// Complex power into branch k at its from end (from_end) or at its to end, MVA.
std::complex<double> branch_s_mva(const PsseDynamicPlant& p, Index k, bool from_end) {
  const auto& b = p.dae().grid().branches[static_cast<std::size_t>(k)];
  if (!p.dae().branch_status()[static_cast<std::size_t>(k)]) return {};
  const auto vf = p.bus_voltages()[b.from], vt = p.bus_voltages()[b.to];
  const std::complex<double> s =
      from_end ? vf * std::conj(b.yff * vf + b.yft * vt) : vt * std::conj(b.ytf * vf + b.ytt * vt);
  return s * p.network().base_mva;
}

// Field voltage of unit k's SEXS, p.u.
double sexs_efd_pu(const PsseDynamicPlant& p, Index k) {
  const auto& sys = p.dae();
  const auto& un = sys.units()[static_cast<std::size_t>(k)];
  const auto e = static_cast<std::size_t>(un.exc);
  const Index bus = p.network().generators[static_cast<std::size_t>(k)].bus;
  return dynamics::sexs_efd(sys.sexs()[e], sys.sexs_const()[e],
                            sys.x().data() + un.off + un.off_exc, std::abs(p.bus_voltages()[bus]),
                            un.vref);
}

// Run `dyr` on `raw` (files of folder `dir`) with the trip of branch from-to circuit "1" at 1 s
// for 20 s, and compare every channel with the PSS/E file `csv` every 0.025 s.
std::vector<ChannelResult> run_against_psse(const std::string& dir, const std::string& raw_file,
                                            const std::string& dyr_file,
                                            const std::string& csv_file, int trip_from, int trip_to,
                                            const std::vector<PsseChannel>& channels,
                                            bool check = true, const DyrOptions& dyr_opts = {}) {
  const RawCase raw = read_raw(kRefDir + dir + raw_file);
  PsseDynamicPlantConfig cfg;
  cfg.h_s = kStepS;
  PsseDynamicPlant plant(make_network(raw), raw,
                         read_dyr_infinite_bus(kRefDir + dir + dyr_file, dyr_opts), cfg);
  const Index br = plant.network().find_branch(trip_from, trip_to, "1");
  REQUIRE(br >= 0);
  dynamics::Event trip;
  trip.t_s = kTripS;
  trip.kind = dynamics::EventKind::branch_trip;
  trip.index = br;
  plant.schedule(trip);
  const auto rows = read_psse_rows(kRefDir + dir + csv_file);
  std::vector<ChannelResult> res(channels.size());
  const long n_steps = std::lround(kEndS / kStepS);
  for (long n = 0; n <= n_steps; ++n) {
    if (n > 0) REQUIRE(plant.advance_one_step() == StepStatus::ok);
    if (n % kOursPerSample != 0) continue;
    const long q = n / kOursPerSample * kPssePerSample;
    const auto it = rows.find(q);
    REQUIRE_MESSAGE(it != rows.end(), csv_file << ": no row at t = " << q * kPsseStepS);
    for (std::size_t c = 0; c < channels.size(); ++c) {
      const auto row = rows.find(q + channels[c].row_offset);
      if (row == rows.end()) continue;
      ChannelResult& r = res[c];
      r.t_s.push_back(plant.time_s());
      r.ours.push_back(channels[c].ours(plant));
      r.psse.push_back(row->second.at(static_cast<std::size_t>(channels[c].column)));
    }
  }
  for (std::size_t c = 0; c < channels.size(); ++c) {
    ChannelResult& r = res[c];
    double sq = 0.0;
    for (std::size_t k = 0; k < r.t_s.size(); ++k) {
      const double e = std::abs(r.ours[k] - r.psse[k]);
      sq += e * e;
      if (e > r.max_abs) {
        r.max_abs = e;
        r.t_max_s = r.t_s[k];
      }
    }
    r.rms = std::sqrt(sq / static_cast<double>(r.t_s.size()));
    MESSAGE(dir << dyr_file << " vs " << csv_file << ", " << channels[c].name << ": max "
                << r.max_abs << " at t = " << r.t_max_s << " s, rms " << r.rms);
    if (check)
      CHECK_MESSAGE(r.max_abs <= channels[c].tol, dir << dyr_file << " " << channels[c].name
                                                      << ": max error " << r.max_abs << " > "
                                                      << channels[c].tol);
  }
  return res;
}

// Decay rate (1/s) of the swing in `x` between the windows [a0, a0 + w] and [a1, a1 + w]: the
// oscillation amplitude is sqrt(2) times the RMS deviation from the window mean.
double swing_decay_per_s(const ChannelResult& r, const std::vector<double>& x, double a0, double a1,
                         double w) {
  auto amplitude = [&](double t0) {
    double s = 0.0, s2 = 0.0;
    int n = 0;
    for (std::size_t k = 0; k < r.t_s.size(); ++k)
      if (r.t_s[k] >= t0 - 1e-9 && r.t_s[k] <= t0 + w + 1e-9) {
        s += x[k];
        s2 += x[k] * x[k];
        ++n;
      }
    REQUIRE(n > 10);
    const double mean = s / n;
    return std::sqrt(2.0 * (s2 / n - mean * mean));
  };
  return std::log(amplitude(a0) / amplitude(a1)) / (a1 - a0);
}

// The rotor angle of unit 1 (bus 102), PSS/E's column 1 in the GENROU, GENSAL and GENCLS files.
PsseChannel angle_channel(double tol_deg) {
  return {"rotor angle (deg)", 1, tol_deg,
          [](const PsseDynamicPlant& p) { return rotor_angle_deg(p, 1); }};
}

TEST_CASE("PsseDynamicPlant: GENROU against PSS/E after a line trip (three saturation levels)") {
  // Measured max 0.0111 deg (rms 0.0037) for all three; with h = 1/1200 s it is 0.0102 deg, so it
  // is not our step. Reading S(1.0) = 0 as a curve starting at 1.0 (before the fix of
  // genrou.hpp) gave 3.8 deg on the second file.
  const std::vector<std::string> dyrs = {"ThreeBus_GENROU.dyr", "ThreeBus_GENROU_NO_SAT.dyr",
                                         "ThreeBus_GENROU_HIGH_SAT.dyr"};
  const std::vector<std::string> csvs = {"TEST_GENROU.csv", "TEST_GENROU_NO_SAT.csv",
                                         "TEST_GENROU_HIGH_SAT.csv"};
  for (std::size_t k = 0; k < dyrs.size(); ++k) {
    const auto r = run_against_psse("genrou/", "ThreeBusMulti.raw", dyrs[k], csvs[k], 101, 102,
                                    {angle_channel(0.02)});
    // the initialisation alone: PSS/E's angle at rest (58.96, 55.09, 48.25 deg)
    CHECK(std::abs(r[0].ours[0] - r[0].psse[0]) < 1e-4);
  }
}

TEST_CASE("PsseDynamicPlant: GENSAL against PSS/E after a line trip") {
  // measured max 0.0024 deg, rms 0.0009
  const auto r = run_against_psse("gensal/", "ThreeBusMulti.raw", "ThreeBus_GENSAL.dyr",
                                  "TEST_GENSAL.csv", 101, 102, {angle_channel(0.005)});
  CHECK(std::abs(r[0].ours[0] - r[0].psse[0]) < 1e-4);
}

// The SEXS channels of the PSS/E files: V102, flows at both ends of 101-103, Efd, Pm.
std::vector<PsseChannel> sexs_channels(Index b13, double efd_tol, int efd_row_offset) {
  return {
      {"V102 (p.u.)", 1, 2.5e-4, [](const PsseDynamicPlant& p) { return std::abs(bus_v(p, 102)); }},
      {"P101-103 (MW)", 2, 0.08,
       [b13](const PsseDynamicPlant& p) { return branch_s_mva(p, b13, true).real(); }},
      {"Q101-103 (Mvar)", 3, 0.1,
       [b13](const PsseDynamicPlant& p) { return branch_s_mva(p, b13, true).imag(); }},
      {"P103-101 (MW)", 4, 0.08,
       [b13](const PsseDynamicPlant& p) { return branch_s_mva(p, b13, false).real(); }},
      {"Q103-101 (Mvar)", 5, 0.1,
       [b13](const PsseDynamicPlant& p) { return branch_s_mva(p, b13, false).imag(); }},
      {"Efd (p.u.)", 6, efd_tol, [](const PsseDynamicPlant& p) { return sexs_efd_pu(p, 1); },
       efd_row_offset},
      // no governor: constant mechanical power in both
      {"Pm (p.u.)", 7, 1e-9,
       [](const PsseDynamicPlant& p) { return p.dae().unit_pm(1, p.dae().x().data()); }},
  };
}

TEST_CASE("PsseDynamicPlant: GENROU + SEXS against PSS/E after a line trip") {
  const RawCase raw = read_raw(kRefDir + "sexs/ThreeBusMulti.raw");
  const Index b13 = make_network(raw).find_branch(101, 103, "1");
  REQUIRE(b13 >= 0);
  // Measured (both files): V102 1.23e-4 p.u., P 0.038 MW, Q 0.053 Mvar; Efd 2.5e-4 p.u. (TE > 0).
  run_against_psse("sexs/", "ThreeBusMulti.raw", "ThreeBus_SEXS.dyr", "SEXS_RESULTS.csv", 101, 102,
                   sexs_channels(b13, 5e-4, 0));
  // With TE = 0, Efd = K (TA/TB u + ...) is algebraic in Vt, and PSS/E writes it one output step
  // late: its row after the switching holds the value before it (2.15312), its next row our value
  // at the switching (2.39349). Compared with the next row: measured max 1.0e-3 p.u. (against the
  // same row: 4.0e-3 in the first 25 ms after the trip), which is K TA/TB = 8 times the V102
  // error, as an algebraic Efd must be.
  const auto rows = read_psse_rows(kRefDir + "sexs/SEXS_RESULTS_NoTE.csv");
  const long q_trip = std::lround(kTripS / kPsseStepS);
  CHECK(rows.at(q_trip)[6] == doctest::Approx(rows.at(q_trip - 1)[6]).epsilon(1e-9));
  const auto r = run_against_psse("sexs/", "ThreeBusMulti.raw", "ThreeBus_SEXS_noTE.dyr",
                                  "SEXS_RESULTS_NoTE.csv", 101, 102, sexs_channels(b13, 2e-3, 1));
  const auto at_trip = std::lround(kTripS / (kOursPerSample * kStepS));
  CHECK(r[5].ours[static_cast<std::size_t>(at_trip)] ==
        doctest::Approx(rows.at(q_trip + 1)[6]).epsilon(1e-5));
}

TEST_CASE("PsseDynamicPlant: GENCLS against PSS/E after one circuit of a double line trips") {
  // Measured max 0.100 deg, rms 0.052, of a 1.3 deg swing at 2 Hz: a phase drift (our
  // trapezoidal rule at 1/120 s lengthens the period by (w h)^2/12 ~ 9e-4, PSS/E's second-order
  // explicit rule at 5 ms shortens it by (w h)^2/6 ~ 7e-4); with h = 1/1200 s it is 0.064 deg.
  const auto r = run_against_psse("gencls_omib/", "OMIB.raw", "OMIB.dyr", "Test01_delta.csv", 101,
                                  102, {angle_channel(0.13)});
  // The swing decays at D/(4H) = 2/(4 x 3.148) = 0.159 1/s in PSS/E. Measured: PSS/E 0.1587,
  // ours 0.1584; taking the electrical power for the torque (before the fix of gencls.hpp) adds
  // Pm/(4H) and gave 0.198.
  const double s_psse = swing_decay_per_s(r[0], r[0].psse, 1.5, 7.5, 2.0);
  const double s_ours = swing_decay_per_s(r[0], r[0].ours, 1.5, 7.5, 2.0);
  MESSAGE("GENCLS swing decay: PSS/E " << s_psse << " 1/s, ours " << s_ours << " 1/s");
  CHECK(s_psse == doctest::Approx(2.0 / (4.0 * 3.148)).epsilon(0.01));
  CHECK(s_ours == doctest::Approx(s_psse).epsilon(0.01));
}

// Max |rotor angle of unit 1 - PSS/E| (deg) every 0.025 s over 20 s, integrating the DAE of the
// case with the trapezoidal rule at step 0.025 s / per_sample (below the plant's range of steps:
// the plant is the same DAE at h = 1/120 s, docs/plant.md#integration).
double dae_angle_error_deg(const std::string& dir, const std::string& raw_file,
                           const std::string& dyr_file, const std::string& csv_file,
                           int per_sample) {
  const RawCase raw = read_raw(kRefDir + dir + raw_file);
  const Network net = make_network(raw);
  PowerFlowData pf(net);
  REQUIRE(solve_power_flow(net, pf, PowerFlowOptions{}).outcome == PowerFlowOutcome::converged);
  dynamics::DaeSystem sys(make_grid_data(net, pf, source_impedances(net, raw)),
                          read_dyr_infinite_bus(kRefDir + dir + dyr_file));
  dynamics::TrapezoidSolver solver(sys);
  const double h = 0.025 / per_sample;
  const auto rows = read_psse_rows(kRefDir + dir + csv_file);
  const Index br = net.find_branch(101, 102, "1");
  REQUIRE(br >= 0);
  const long n_steps = std::lround(kEndS / h), n_trip = std::lround(kTripS / h);
  const int off = sys.units()[1].off;
  double err = 0.0;
  for (long n = 0; n <= n_steps; ++n) {
    if (n > 0) REQUIRE(solver.step(h) == dynamics::TrapStatus::ok);
    if (n == n_trip) {
      sys.set_branch(br, false);
      sys.solve_algebraic(sys.x(), sys.y_mut());
      solver.restart();
    }
    if (n % per_sample != 0) continue;
    const double ours = sys.x()[off] * 180.0 / std::numbers::pi;
    err = std::max(err, std::abs(ours - rows.at(n / per_sample * kPssePerSample)[1]));
  }
  return err;
}

TEST_CASE("DaeSystem: what is left against PSS/E is not our step, except in the GENCLS swing") {
  // At h = 1/1200 s (ten times finer than the plant's) the errors of the PsseDynamicPlant cases
  // above barely move for GENROU (measured 0.0111 -> 0.0102 deg) and fall by a third for the
  // lightly damped GENCLS swing (0.100 -> 0.064 deg), where the trapezoidal rule's period error
  // (w h)^2/12 ~ 9e-4 at 1/120 s shows as a phase drift.
  const double roe_coarse = dae_angle_error_deg("genrou/", "ThreeBusMulti.raw",
                                                "ThreeBus_GENROU.dyr", "TEST_GENROU.csv", 3);
  const double roe_fine = dae_angle_error_deg("genrou/", "ThreeBusMulti.raw", "ThreeBus_GENROU.dyr",
                                              "TEST_GENROU.csv", 30);
  const double cls_coarse =
      dae_angle_error_deg("gencls_omib/", "OMIB.raw", "OMIB.dyr", "Test01_delta.csv", 3);
  const double cls_fine =
      dae_angle_error_deg("gencls_omib/", "OMIB.raw", "OMIB.dyr", "Test01_delta.csv", 30);
  MESSAGE("GENROU " << roe_coarse << " -> " << roe_fine << " deg, GENCLS " << cls_coarse << " -> "
                    << cls_fine << " deg (h = 1/120 -> 1/1200 s)");
  CHECK(roe_fine > 0.8 * roe_coarse);
  CHECK(roe_fine < 0.015);
  CHECK(cls_fine < 0.75 * cls_coarse);
  CHECK(cls_fine > 0.04);
}

TEST_CASE(
    "PsseDynamicPlant: GENROE and GENSAE read as GENROU and GENSAL are off PSS/E by the "
    "saturation curve") {
  // DyrOptions::replace_similar keeps the parameters and replaces PSS/E's exponential saturation
  // by the quadratic one through the same S(1.0), S(1.2) (docs/plant.md#dyr-files). Measured
  // max (and at rest): GENROE 0.946 deg (0.242), GENROE with S = 0.04/0.8 2.72 deg (0.926),
  // GENSAE 2.00 deg (2.00); the exact models above agree within 0.011 deg. The GENSAE data are
  // the GENSAL case's, and PSS/E's own GENSAL and GENSAE runs differ by the same 2.00 deg.
  DyrOptions similar;
  similar.replace_similar = true;
  const auto roe =
      run_against_psse("genroe/", "ThreeBusMulti.raw", "ThreeBus_GENROE.dyr", "TEST_GENROE.csv",
                       101, 102, {angle_channel(1.2)}, true, similar);
  const auto roe_hi =
      run_against_psse("genroe/", "ThreeBusMulti.raw", "ThreeBus_GENROE_HIGH_SAT.dyr",
                       "TEST_GENROE_HIGH_SAT.csv", 101, 102, {angle_channel(3.5)}, true, similar);
  const auto sae =
      run_against_psse("gensae/", "ThreeBusMulti.raw", "ThreeBus_GENSAE.dyr", "TEST_GENSAE.csv",
                       101, 102, {angle_channel(2.5)}, true, similar);
  // the approximation shows, and grows with saturation
  CHECK(roe[0].max_abs > 0.5);
  CHECK(roe_hi[0].max_abs > 2.0 * roe[0].max_abs);
  CHECK(sae[0].max_abs > 1.0);
  const auto sal = read_psse_rows(kRefDir + "gensal/TEST_GENSAL.csv");
  const auto sae_rows = read_psse_rows(kRefDir + "gensae/TEST_GENSAE.csv");
  CHECK(std::abs(sal.at(0)[1] - sae_rows.at(0)[1]) ==
        doctest::Approx(std::abs(sae[0].ours[0] - sae[0].psse[0])).epsilon(1e-3));
}

TEST_CASE("PsseDynamicPlant: the PSS/E comparison sees the load model") {
  // PSS/E ran one GENROU case (no exciter) with constant-current and with constant-power loads;
  // ours are constant admittances (docs/plant.md#network-and-loads), the model of the PSS/E runs
  // above, where V102 agrees within 1.23e-4 p.u. Here, after the trip, V102 differs by measured
  // 0.0040 p.u. (constant current) and 0.0097 p.u. (constant power), growing with the machine's
  // flux decay to a maximum near 15 s.
  const std::vector<PsseChannel> ch = {
      {"V102 (p.u.)", 1, 0.0, [](const PsseDynamicPlant& p) { return std::abs(bus_v(p, 102)); }},
      {"V103 (p.u.)", 3, 0.0, [](const PsseDynamicPlant& p) { return std::abs(bus_v(p, 103)); }},
  };
  const auto ci = run_against_psse("load_models/", "ThreeBusMulti.raw", "ThreeBus_GENROU.dyr",
                                   "constantcurrent.csv", 101, 102, ch, false);
  const auto cp = run_against_psse("load_models/", "ThreeBusMulti.raw", "ThreeBus_GENROU.dyr",
                                   "constantpower.csv", 101, 102, ch, false);
  // the same operating point before the trip (the load model does not enter the power flow)
  CHECK(std::abs(ci[1].ours[0] - ci[1].psse[0]) < 1e-5);
  CHECK(std::abs(cp[1].ours[0] - cp[1].psse[0]) < 1e-5);
  // far outside the V tolerance of the constant-admittance comparisons, and ordered by how far
  // each load model is from constant admittance
  CHECK(ci[0].max_abs > 10 * 2.5e-4);
  CHECK(cp[0].max_abs > 2 * ci[0].max_abs);
}

}  // namespace test_psse_reference
