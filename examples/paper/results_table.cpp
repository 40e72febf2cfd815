// SPDX-License-Identifier: MIT
// paper/results_table: the SPEC §7.1 performance table on the NPCC plant, both data variants.
//
// Runs the SPEC §7 protocol (22 episodes x 400 steps, seed 31415; eval/protocol.hpp) for PID,
// LQR and the LQR screened by the default shield (CVU + swing twin + PID fallback), on the
// data as given (stiff GENCLS equivalents) and on the physical-inertia variant, and prints
// mean +- std over episodes of each metric of eval/metrics.hpp. The Decision Transformer rows
// join when a trained model is shipped (issue 7).
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "gridshield/control/lqr.hpp"
#include "gridshield/control/pid_agc.hpp"
#include "gridshield/eval/metrics.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/power/npcc140_plant.hpp"

using namespace gridshield;

namespace {

struct Args {
  std::string out = "results/results_table";
  int episodes = 22;
  double low_inertia = 0.30;
  double margin_mw = npcc::ShieldSettings{}.cvu_margin_mw;
};

void usage() {
  std::puts(
      "usage: results_table [--out DIR] [--quick] [--episodes N] [--low-inertia L] [--margin MW]\n"
      "  SPEC 7.1 table: PID, LQR and shielded LQR over the SPEC 7 protocol (seed 31415),\n"
      "  for the NPCC data as given and for the physical-inertia variant of the equivalents.\n"
      "  --out DIR         where results_table.md / .csv / episodes.csv go (default results/results_table)\n"
      "  --quick           4 episodes (2 random + the 2 stress episodes) instead of 22\n"
      "  --episodes N      first N-2 random episodes + the 2 stress episodes\n"
      "  --low-inertia L   low-inertia level of SPEC 3 (0, 0.15, 0.30, 0.50; default 0.30)\n"
      "  --margin MW       CVU certified PTDF margin (default: paper/ptdf_error's AC recommendation)");
}

/// One controller's metrics for one episode.
struct Row {
  double nadir_hz, ace_mw_s, energy_hz2_s, rocof_hz_s, cost_usd, intervention, cvu, twin;
  double cps1_min_pct;
  double baal_samples;
  int plant_failures;
};

Row measure(const eval::EpisodeTrace& tr, const power::Npcc140Plant& plant, int cvu_stage,
            int twin_stage) {
  const Eigen::Map<const VecX> f(tr.f_coi_hz.data(), static_cast<Index>(tr.f_coi_hz.size()));
  eval::CostCurves cc;
  const auto& g = plant.network().generators;
  cc.alpha.resize(48);
  cc.beta.resize(48);
  cc.gamma.resize(48);
  for (Index i = 0; i < 48; ++i) {
    cc.alpha[i] = g[static_cast<std::size_t>(i)].cost_alpha;
    cc.beta[i] = g[static_cast<std::size_t>(i)].cost_beta;
    cc.gamma[i] = g[static_cast<std::size_t>(i)].cost_gamma;
  }
  std::vector<std::uint8_t> cvu(tr.reject_stage.size()), twin(tr.reject_stage.size());
  for (std::size_t k = 0; k < cvu.size(); ++k) {
    cvu[k] = tr.reject_stage[k] == cvu_stage && cvu_stage >= 0;
    twin[k] = tr.reject_stage[k] == twin_stage && twin_stage >= 0;
  }
  const auto iv = eval::intervention_summary(tr.fallback, cvu, twin);
  const VecX bias = VecX::Constant(tr.ace_mw.cols(), plant.config().ace_bias_mw_per_0p1hz);
  const VecX cps1 = eval::cps1_percent(f, tr.ace_mw, tr.dt_s, bias);
  const auto baal = eval::baal_exceedances(f, tr.ace_mw, bias);
  double baal_total = 0;
  for (Index n : baal.exceed_samples) baal_total += static_cast<double>(n);
  return Row{eval::frequency_nadir_hz(f),
             eval::ace_integral_mw_s(tr.ace_mw.bottomRows(tr.steps), tr.dt_s),
             eval::spectral_energy_hz2_s(f, tr.dt_s),
             eval::max_abs_rocof_hz_per_s(f, tr.dt_s),
             eval::dispatch_cost_usd(tr.dispatch_mw, cc, tr.dt_s),
             iv.rate(), iv.cvu_rate(), iv.twin_rate(), cps1.minCoeff(), baal_total,
             tr.plant_failures};
}

std::string pm(const std::vector<double>& v, const char* fmt) {
  const auto s = eval::mean_std(v);
  char a[64], b[64], out[160];
  std::snprintf(a, sizeof a, fmt, s.mean);
  std::snprintf(b, sizeof b, fmt, s.std);
  std::snprintf(out, sizeof out, "%s ± %s", a, b);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "results_table: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") { usage(); return 0; }
    else if (a == "--out") args.out = next();
    else if (a == "--quick") args.episodes = 4;
    else if (a == "--episodes") args.episodes = std::stoi(next());
    else if (a == "--low-inertia") args.low_inertia = std::stod(next());
    else if (a == "--margin") args.margin_mw = std::stod(next());
    else { std::fprintf(stderr, "results_table: unknown argument '%s' (see --help)\n", a.c_str()); return 2; }
  }
  if (args.episodes < 2 || args.episodes > 22) {
    std::fprintf(stderr, "results_table: --episodes must be in [2, 22]\n");
    return 2;
  }
  try {
    std::filesystem::create_directories(args.out);
    std::ofstream md(args.out + "/results_table.md"), csv(args.out + "/results_table.csv"),
        per(args.out + "/episodes.csv");
    csv << "variant,controller,metric,mean,std\n";
    per << "variant,controller,episode,nadir_hz,ace_integral_mw_s,spectral_energy_hz2_s,"
           "max_rocof_hz_s,cost_usd,intervention_rate,cvu_reject_rate,twin_reject_rate,"
           "cps1_min_pct,baal_exceed_samples,plant_failures\n";
    const auto t_start = std::chrono::steady_clock::now();
    for (const bool physical : {false, true}) {
      power::Npcc140PlantConfig cfg;
      cfg.low_inertia_level = args.low_inertia;
      cfg.physical_equivalents = physical;
      const char* variant = physical ? "physical-inertia" : "as-given";
      power::Npcc140Plant probe(cfg);
      auto all = eval::make_protocol(probe.network());
      std::vector<eval::EpisodeSpec> eps(all.begin(), all.begin() + (args.episodes - 2));
      eps.push_back(all[20]);
      eps.push_back(all[21]);
      // The LQR gain for this variant (SPEC §4 50-state model of the live plant).
      const auto lqr_model = control::make_lqr_plant_model(control::lqr_params_from_plant(probe));
      control::CareOptions care;
      care.accept_residual = 1e-4;  // stiff data: see tests/unit/control/test_lqr.cpp
      const auto lqr = control::lqr(lqr_model.a, lqr_model.b, lqr_model.q, lqr_model.r, care);
      const Index pg = 2 * 140 + 1 + 233, ace = pg + 48 + 140;
      auto make_lqr = [&](const power::Npcc140Plant& p) {
        return control::LqrController<power::Npcc140Plant>(
            lqr.k, control::LqrObservationMap{280, ace, 6, pg},
            control::LqrLimits{p.p_min_mw(), p.p_max_mw(), p.ramp_mw_per_step()}, 0.1, &p);
      };
      std::printf("== %s, low inertia %.0f %%: H_sys %.2f s (all), LQR CARE residual %.1e\n",
                  variant, 100 * args.low_inertia, probe.inertia_after().h_sys_all_s,
                  lqr.relative_residual);
      const char* names[] = {"PID", "LQR", "LQR + shield"};
      std::vector<std::vector<Row>> rows(3);
      for (std::size_t e = 0; e < eps.size(); ++e) {
        for (int c = 0; c < 3; ++c) {
          power::Npcc140Plant plant(cfg);
          eval::EpisodeTrace tr;
          int cvu_stage = -1, twin_stage = -1;
          if (c == 0) {
            auto pid = npcc::make_fallback(plant);
            tr = eval::run_episode(plant, pid, eps[e]);
          } else if (c == 1) {
            auto ctl = make_lqr(plant);
            tr = eval::run_episode(plant, ctl, eps[e]);
          } else {
            npcc::ShieldSettings s;
            s.cvu_margin_mw = args.margin_mw;
            auto shield = npcc::make_shield(plant, make_lqr(plant), s);
            tr = eval::run_episode(plant, shield, eps[e]);
            cvu_stage = 0;
            twin_stage = 1;
          }
          const Row r = measure(tr, plant, cvu_stage, twin_stage);
          rows[static_cast<std::size_t>(c)].push_back(r);
          per << variant << "," << names[c] << "," << eps[e].name << "," << r.nadir_hz << ","
              << r.ace_mw_s << "," << r.energy_hz2_s << "," << r.rocof_hz_s << "," << r.cost_usd
              << "," << r.intervention << "," << r.cvu << "," << r.twin << "," << r.cps1_min_pct
              << "," << r.baal_samples << "," << r.plant_failures << "\n";
        }
        const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
        std::fprintf(stderr, "\r  %s: episode %zu/%zu (%s) %.0f s elapsed   ", variant, e + 1,
                     eps.size(), eps[e].name.c_str(), el);
      }
      std::fprintf(stderr, "\n");
      struct Col { const char* name; const char* fmt; double Row::*field; };
      const Col cols[] = {{"Freq. nadir (Hz)", "%.4f", &Row::nadir_hz},
                          {"ACE integral (MW·s)", "%.0f", &Row::ace_mw_s},
                          {"Spectral energy 0.1-2 Hz (Hz²·s)", "%.2e", &Row::energy_hz2_s},
                          {"Max ROCOF, absolute (Hz/s)", "%.4f", &Row::rocof_hz_s},
                          {"Dispatch cost ($)", "%.4g", &Row::cost_usd},
                          {"Intervention rate", "%.4f", &Row::intervention},
                          {"CVU reject rate", "%.4f", &Row::cvu},
                          {"Twin reject rate", "%.4f", &Row::twin},
                          {"CPS1 worst area (%)", "%.1f", &Row::cps1_min_pct},
                          {"BAAL exceedance samples", "%.1f", &Row::baal_samples}};
      char head[256];
      std::snprintf(head, sizeof head,
                    "\n### %s data, %.0f %% low inertia (H_sys %.2f s), %zu episodes x 400 steps, seed 31415\n\n"
                    "| Metric | PID | LQR | LQR + shield |\n|---|---|---|---|\n",
                    variant, 100 * args.low_inertia, probe.inertia_after().h_sys_all_s, eps.size());
      std::string table = head;
      for (const Col& col : cols) {
        table += std::string("| ") + col.name;
        for (int c = 0; c < 3; ++c) {
          std::vector<double> v;
          for (const Row& r : rows[static_cast<std::size_t>(c)]) v.push_back(r.*col.field);
          table += " | " + pm(v, col.fmt);
          const auto s = eval::mean_std(v);
          csv << variant << "," << names[c] << "," << col.name << "," << s.mean << "," << s.std << "\n";
        }
        table += " |\n";
      }
      int fails[3] = {0, 0, 0};
      for (int c = 0; c < 3; ++c)
        for (const Row& r : rows[static_cast<std::size_t>(c)]) fails[c] += r.plant_failures;
      char foot[160];
      std::snprintf(foot, sizeof foot, "\nPlant solver failures (steps): PID %d, LQR %d, LQR + shield %d.\n",
                    fails[0], fails[1], fails[2]);
      table += foot;
      std::fputs(table.c_str(), stdout);
      md << table;
    }
    std::printf("\nwrote %s/{results_table.md, results_table.csv, episodes.csv}\n", args.out.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "results_table: %s\n", e.what());
    return 1;
  }
  return 0;
}
