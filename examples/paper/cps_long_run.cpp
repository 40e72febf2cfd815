// SPDX-License-Identifier: MIT
// paper/cps_long_run: NERC's CPS1 where it means something: an hour of random load steps
// (docs/evaluation.md#cps1).
//
//   cps_long_run [--out DIR] [--minutes M] [--seed S] [--physical]
//
// CPS1 (BAL-001-2 R1) averages ACE x Δf over clock minutes, and NERC judges it over twelve
// months; a 40 s episode is one partial minute. This program runs M minutes (default 60) of
// load steps on the NPCC plant: every 20-90 s (uniform) a step at a uniformly drawn loaded bus
// of ±(20..150) MW (reactive part by eval::load_step_q_mvar), the sign flipped when the sum of
// the steps would leave ±600 MW, std::mt19937_64 seeded with S (default 2718). The AGC with the
// paper's gains, the tuned AGC and the MPC each run the same hour. Reported per controller:
// CPS1 per area with the paper's B (the ACE the plant observes) and with the frequency response
// bias beta_a (the ACE the tuned AGC and the MPC regulate), BAAL exceedance samples, ACE RMS and
// the integral of |ACE|, f RMS, the nadir and solver failures. Writes DIR/cps_long_run.md and .csv.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "cli.hpp"
#include "gridshield/eval/metrics.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/npcc/frequency_bias.hpp"
#include "gridshield/npcc/mpc.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"

using namespace gridshield;

namespace {

eval::EpisodeSpec long_run(const power::Network& net, int minutes, std::uint64_t seed) {
  std::vector<Index> loads;
  for (std::size_t i = 0; i < net.buses.size(); ++i)
    if (net.buses[i].load_p_mw > 0) loads.push_back(static_cast<Index>(i));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> gap(20.0, 90.0), size(20.0, 150.0);
  std::uniform_int_distribution<std::size_t> pick(0, loads.size() - 1);
  std::bernoulli_distribution up(0.5);
  eval::EpisodeSpec ep;
  ep.name = "long-run";
  ep.steps = minutes * 600;
  double t = gap(rng), total = 0.0;
  while (t < minutes * 60.0 - 1.0) {
    double p = (up(rng) ? 1.0 : -1.0) * size(rng);
    if (std::abs(total + p) > 600.0) p = -p;
    total += p;
    power::dynamics::Event e{std::round(t * 10.0) / 10.0, power::dynamics::EventKind::load_step,
                             loads[pick(rng)]};
    e.p_mw = p;
    e.q_mvar = eval::load_step_q_mvar(net, p);
    ep.events.push_back(e);
    t += gap(rng);
  }
  return ep;
}

struct Result {
  std::string name;
  std::vector<double> minute_ace_mw;  ///< mean over each minute of sum_a |ACE_a| (paper B)
  VecX cps1_paper, cps1_beta;
  double baal_paper = 0, baal_beta = 0, ace_rms = 0, ace_int = 0, f_rms_mhz = 0, nadir = 0;
  int failures = 0, steps = 0;
  double seconds = 0;
};

Result measure(const std::string& name, const eval::EpisodeTrace& tr,
               const power::Npcc140Plant& plant, const VecX& beta_bias, double secs) {
  Result r;
  r.name = name;
  const Eigen::Map<const VecX> f(tr.f_coi_hz.data(), static_cast<Index>(tr.f_coi_hz.size()));
  const VecX bp = VecX::Constant(tr.ace_mw.cols(), plant.config().ace_bias_mw_per_0p1hz);
  MatX ace_beta = tr.ace_mw;
  for (Index k = 0; k < ace_beta.rows(); ++k)
    for (Index a = 0; a < ace_beta.cols(); ++a)
      ace_beta(k, a) += 10.0 * (bp[a] - beta_bias[a]) * (f[k] - 60.0);
  r.cps1_paper = eval::cps1_percent(f, tr.ace_mw, tr.dt_s, bp);
  r.cps1_beta = eval::cps1_percent(f, ace_beta, tr.dt_s, beta_bias);
  for (Index n : eval::baal_exceedances(f, tr.ace_mw, bp).exceed_samples)
    r.baal_paper += static_cast<double>(n);
  for (Index n : eval::baal_exceedances(f, ace_beta, beta_bias).exceed_samples)
    r.baal_beta += static_cast<double>(n);
  r.ace_rms = std::sqrt(tr.ace_mw.array().square().mean());
  r.ace_int = eval::ace_integral_mw_s(tr.ace_mw.bottomRows(tr.steps), tr.dt_s);
  r.f_rms_mhz = 1e3 * std::sqrt((f.array() - 60.0).square().mean());
  r.nadir = f.minCoeff();
  r.failures = tr.plant_failures;
  r.steps = tr.steps;
  const Index per = static_cast<Index>(std::lround(60.0 / tr.dt_s));
  for (Index s0 = 0; s0 + per <= tr.ace_mw.rows(); s0 += per)
    r.minute_ace_mw.push_back(tr.ace_mw.middleRows(s0, per).cwiseAbs().rowwise().sum().mean());
  r.seconds = secs;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out = "results/cps_long_run";
  int minutes = 60;
  std::uint64_t seed = 2718;
  bool physical = false;
  paper::Cli cli(
      "cps_long_run",
      "  CPS1 (NERC BAL-001-2 R1) over an hour of random load steps for the AGC with the\n"
      "  paper's gains, the tuned AGC and the MPC (docs/evaluation.md#cps1).");
  cli.out(out)
      .option("--minutes", minutes, "M", "length of the run", 2, 24 * 60)
      .option("--seed", seed, "S", "seed of the load steps")
      .physical(physical);
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  try {
    std::filesystem::create_directories(out);
    power::Npcc140PlantConfig cfg;
    cfg.physical_equivalents = physical;
    const power::Npcc140Plant probe(cfg);
    const auto ep = long_run(probe.network(), minutes, seed);
    const VecX beta_bias = npcc::frequency_response_bias_mw_per_0p1hz(probe);
    std::printf("%s data, %d min, %zu load steps (seed %llu)\n", physical ? "physical" : "as given",
                minutes, ep.events.size(), static_cast<unsigned long long>(seed));
    std::vector<Result> rs;
    for (int c = 0; c < 3; ++c) {
      power::Npcc140Plant plant(cfg);
      const auto t0 = std::chrono::steady_clock::now();
      eval::EpisodeTrace tr;
      std::string name;
      if (c == 0) {
        npcc::ShieldSettings s;
        s.agc = control::AgcConfig::paper();
        auto agc = npcc::make_fallback(plant, s);
        tr = eval::run_episode(plant, agc, ep);
        name = "AGC (paper gains)";
      } else if (c == 1) {
        auto agc = npcc::make_fallback(plant);
        tr = eval::run_episode(plant, agc, ep);
        name = "AGC (tuned)";
      } else {
        npcc::MpcController mpc(plant, npcc::make_fallback(plant).model());
        tr = eval::run_episode(plant, mpc, ep);
        name = "MPC";
      }
      const double secs =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      rs.push_back(measure(name, tr, plant, beta_bias, secs));
      std::fprintf(stderr, "  %s: %.1f s\n", name.c_str(), secs);
    }
    std::string md = "# CPS1 over a long run (docs/evaluation.md#cps1)\n\n";
    char b[512];
    std::snprintf(b, sizeof b,
                  "%s data, %d minutes, %zu load steps of ±(20..150) MW every 20-90 s, seed "
                  "%llu. CPS1 per area (%%), NERC BAL-001-2 R1, epsilon1 = 18 mHz; >= 100 %% "
                  "complies.\n\n| Controller | CPS1, paper B (min / mean over areas) | CPS1, "
                  "beta_a | BAAL samples, paper B | BAAL samples, beta_a | ACE RMS (MW) | "
                  "ACE integral (MW s) | f RMS (mHz) | nadir (Hz) | solver failures |\n"
                  "|---|---|---|---|---|---|---|---|---|---|\n",
                  physical ? "Physical-inertia" : "As-given", minutes, ep.events.size(),
                  static_cast<unsigned long long>(seed));
    md += b;
    std::ofstream csv(out + "/cps_long_run.csv");
    csv << "controller,area,cps1_paper_pct,cps1_beta_pct\n";
    for (const auto& r : rs) {
      std::snprintf(b, sizeof b,
                    "| %s | %.1f / %.1f | %.1f / %.1f | %.0f | %.0f | %.1f | %.0f | %.2f | %.4f | "
                    "%d |\n",
                    r.name.c_str(), r.cps1_paper.minCoeff(), r.cps1_paper.mean(),
                    r.cps1_beta.minCoeff(), r.cps1_beta.mean(), r.baal_paper, r.baal_beta,
                    r.ace_rms, r.ace_int, r.f_rms_mhz, r.nadir, r.failures);
      md += b;
      for (Index a = 0; a < r.cps1_paper.size(); ++a)
        csv << r.name << "," << a << "," << r.cps1_paper[a] << "," << r.cps1_beta[a] << "\n";
    }
    {  // minute by minute: where in the hour the ACE is
      std::ofstream m(out + "/cps_long_run_minutes.csv");
      m << "minute";
      for (const auto& r : rs) m << "," << r.name;
      m << "\n";
      for (std::size_t k = 0; k < rs[0].minute_ace_mw.size(); ++k) {
        m << k;
        for (const auto& r : rs)
          m << "," << (k < r.minute_ace_mw.size() ? r.minute_ace_mw[k] : 0.0);
        m << "\n";
      }
    }
    std::ofstream(out + "/cps_long_run.md") << md;
    std::printf("\n%s\nwrote %s/{cps_long_run.md, cps_long_run.csv}\n", md.c_str(), out.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cps_long_run: %s\n", e.what());
    return 1;
  }
  return 0;
}
