// SPDX-License-Identifier: MIT
// ptdf_error (docs/evaluation.md#ptdf-error): DC and AC PTDF flow predictions against re-solved AC
// power flows for random balanced redispatches of 10-300 MW, and the certified margin this
// recommends for the CVU.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "cli.hpp"
#include "gridshield/npcc/case.hpp"
#include "gridshield/power/powerflow.hpp"
#include "gridshield/power/ptdf.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace {
constexpr const char* kAbout =
    "  For redispatch magnitudes M = 10, 50, 100, 200, 300 MW draws N random balanced\n"
    "  redispatches of the NPCC base case, re-solves the AC power flow for each, and compares\n"
    "  the branch flow changes with the DC and AC PTDF predictions (H·A·delta, distributed\n"
    "  slack). The draw (seed S, std::mt19937_64): z_g ~ N(0,1) by Box-Muller for each of the\n"
    "  47 non-slack units, minus their mean (sum 0), scaled so the MW moved up (sum of positive\n"
    "  deltas) equals M; a draw that would push a unit outside [Pmin, Pmax] is redrawn.\n"
    "  Per sample: the max and the mean over the 233 branches of |predicted - AC| (MW, from\n"
    "  end). Table: max over samples of the per-sample max, mean of the per-sample means, the\n"
    "  max as % of M, and the 95th percentile (nearest rank) of the per-sample max.\n"
    "  Recommended CVU margin = max(1.5 x p95, observed max) at the 300 MW ramp budget.";

struct Stats {
  double max_err = 0, mean_err = 0, rel_pct = 0, p95 = 0;
};

double p95_nearest_rank(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t idx =
      static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(v.size()))) - 1;
  return v[std::min(idx, v.size() - 1)];
}

/// The per-magnitude errors of the DC and AC PTDF over `samples` draws each.
struct Draws {
  Stats dc[5], ac[5];
  int redraws = 0, failed = 0;
};

constexpr double kMags[] = {10, 50, 100, 200, 300};

/// Draws and re-solves every sample; one line each in `samples_csv`.
Draws run_draws(const Network& net, const PowerFlowData& base, const PtdfData& p, int samples,
                std::uint64_t seed, std::ofstream& samples_csv) {
  Draws w;
  const Index ng = net.n_gen();
  std::vector<Index> movable;
  for (Index g = 0; g < ng; ++g)
    if (base.bus_type[static_cast<std::size_t>(net.generators[static_cast<std::size_t>(g)].bus)] !=
        BusType::slack)
      movable.push_back(g);

  std::mt19937_64 rng(seed);
  auto uniform = [&rng] { return (static_cast<double>(rng() >> 11) + 0.5) * 0x1.0p-53; };
  auto normal = [&] {
    return std::sqrt(-2.0 * std::log(uniform())) *
           std::cos(2.0 * 3.14159265358979323846 * uniform());
  };
  PowerFlowData d = base;
  VecX delta(ng);
  for (int m = 0; m < 5; ++m) {
    const double M = kMags[m];
    std::vector<double> dc_max, ac_max;
    double dc_mean_sum = 0, ac_mean_sum = 0;
    for (int s = 0; s < samples; ++s) {
      for (int attempt = 0;; ++attempt) {
        delta.setZero();
        double mean = 0;
        for (Index g : movable) {
          delta[g] = normal();
          mean += delta[g];
        }
        mean /= static_cast<double>(movable.size());
        double up = 0;
        for (Index g : movable) {
          delta[g] -= mean;
          up += std::max(delta[g], 0.0);
        }
        delta *= M / up;
        bool ok = true;
        for (Index g : movable) {
          const double pn = base.gen_p_set_mw[g] + delta[g];
          const Generator& u = net.generators[static_cast<std::size_t>(g)];
          if (pn > u.p_max_mw || pn < u.p_min_mw) ok = false;
        }
        if (ok) break;
        ++w.redraws;
      }
      d = base;
      d.gen_p_set_mw = base.gen_p_set_mw + delta;
      const PowerFlowResult& r = solve_power_flow(net, d);
      if (!r.converged) {
        ++w.failed;
        continue;
      }
      const VecX df = d.p_from_mw - base.p_from_mw;
      const VecX e_dc = (p.ha_dc * delta - df).cwiseAbs();
      const VecX e_ac = (p.ha_ac * delta - df).cwiseAbs();
      dc_max.push_back(e_dc.maxCoeff());
      ac_max.push_back(e_ac.maxCoeff());
      dc_mean_sum += e_dc.mean();
      ac_mean_sum += e_ac.mean();
      char buf[200];
      std::snprintf(buf, sizeof buf, "%.0f,%d,%.6f,%.6f,%.6f,%.6f,%d\n", M, s, e_dc.maxCoeff(),
                    e_dc.mean(), e_ac.maxCoeff(), e_ac.mean(), r.iterations);
      samples_csv << buf;
    }
    const double ns = static_cast<double>(dc_max.size());
    w.dc[m] = {*std::max_element(dc_max.begin(), dc_max.end()), dc_mean_sum / ns, 0,
               p95_nearest_rank(dc_max)};
    w.ac[m] = {*std::max_element(ac_max.begin(), ac_max.end()), ac_mean_sum / ns, 0,
               p95_nearest_rank(ac_max)};
    w.dc[m].rel_pct = 100.0 * w.dc[m].max_err / M;
    w.ac[m].rel_pct = 100.0 * w.ac[m].max_err / M;
    std::fprintf(stderr, "  %.0f MW: %zu samples solved (DC max %.3f MW, AC max %.4f MW)\n", M,
                 dc_max.size(), w.dc[m].max_err, w.ac[m].max_err);
  }
  return w;
}

/// The Markdown table and DIR/ptdf_error.csv of the draws.
std::string tables(const Draws& w, int samples, std::uint64_t seed, std::ofstream& csv) {
  const auto& dc = w.dc;
  const auto& ac = w.ac;
  const double margin_ac = std::ceil(100.0 * std::max(1.5 * ac[4].p95, ac[4].max_err)) / 100.0;
  const double margin_dc = std::ceil(100.0 * std::max(1.5 * dc[4].p95, dc[4].max_err)) / 100.0;
  csv << "magnitude_mw,method,samples,max_err_mw,mean_err_mw,rel_err_pct,p95_max_err_mw\n";
  std::string md = "# PTDF error vs re-solved AC power flow (docs/evaluation.md#ptdf-error)\n\n";
  char buf[400];
  std::snprintf(
      buf, sizeof buf,
      "NPCC 140-bus base case, %d random balanced redispatches per magnitude (seed %llu, draw in "
      "`paper_ptdf_error --help`), 233 branches, from-end active flow. %d draws outside unit "
      "limits "
      "were redrawn; %d re-solves failed.\n\n",
      samples, static_cast<unsigned long long>(seed), w.redraws, w.failed);
  md += buf;
  md +=
      "| redispatch MW | DC max err MW | DC mean err MW | DC max/M % | DC p95 max MW | AC max err "
      "MW | AC mean err MW | AC max/M % | AC p95 max MW |\n";
  md += "|---|---|---|---|---|---|---|---|---|\n";
  for (int m = 0; m < 5; ++m) {
    std::snprintf(buf, sizeof buf,
                  "| %.0f | %.3f | %.4f | %.3f | %.3f | %.5f | %.6f | %.5f | %.5f |\n", kMags[m],
                  dc[m].max_err, dc[m].mean_err, dc[m].rel_pct, dc[m].p95, ac[m].max_err,
                  ac[m].mean_err, ac[m].rel_pct, ac[m].p95);
    md += buf;
    std::snprintf(buf, sizeof buf,
                  "%.0f,dc,%d,%.6f,%.6f,%.6f,%.6f\n%.0f,ac,%d,%.6f,%.6f,%.6f,%.6f\n", kMags[m],
                  samples, dc[m].max_err, dc[m].mean_err, dc[m].rel_pct, dc[m].p95, kMags[m],
                  samples, ac[m].max_err, ac[m].mean_err, ac[m].rel_pct, ac[m].p95);
    csv << buf;
  }
  std::snprintf(
      buf, sizeof buf,
      "\nRecommended certified CVU margin at the 300 MW ramp budget, max(1.5 x p95, observed max): "
      "**%.2f MW with the AC PTDF**, %.2f MW with the DC PTDF.\n",
      margin_ac, margin_dc);
  md += buf;
  return md;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out = "ptdf_error_out";
  int samples = 200;
  std::uint64_t seed = 7404;
  paper::Cli cli("ptdf_error", kAbout);
  cli.out(out)
      .option("--samples", samples, "N", "draws per magnitude", 1)
      .option("--seed", seed, "S", "seed of the draws")
      .epilog("  Writes DIR/ptdf_error.md, DIR/ptdf_error.csv, DIR/ptdf_error_samples.csv.");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  const Network net = npcc140_network();
  PowerFlowData base(net);
  if (!solve_power_flow(net, base).converged) {
    std::fprintf(stderr, "base case did not converge\n");
    return 1;
  }
  PtdfData p(net);
  if (!compute_ptdf(net, base, p)) {
    std::fprintf(stderr, "PTDF failed\n");
    return 1;
  }
  std::filesystem::create_directories(out);
  std::ofstream samples_csv(out + "/ptdf_error_samples.csv");
  samples_csv << "magnitude_mw,sample,dc_max_err_mw,dc_mean_err_mw,ac_max_err_mw,ac_mean_err_mw,ac_"
                 "iterations\n";
  const Draws w = run_draws(net, base, p, samples, seed, samples_csv);
  std::ofstream csv(out + "/ptdf_error.csv");
  const std::string md = tables(w, samples, seed, csv);
  std::ofstream(out + "/ptdf_error.md") << md;
  std::fputs(md.c_str(), stdout);
  std::printf("wrote %s/{ptdf_error.md, ptdf_error.csv, ptdf_error_samples.csv}\n", out.c_str());
  return 0;
}
