// SPDX-License-Identifier: MIT
// paper/results_table: the SPEC §7.1 performance table on the NPCC plant, both data variants.
//
// Runs the SPEC §7 protocol (22 episodes x 400 steps, seed 31415; eval/protocol.hpp) for PID,
// LQR, the LQR screened by the default shield (CVU + swing twin + PID fallback), the Decision
// Transformer alone (unshielded) and the shielded DT, on the data as given (stiff GENCLS
// equivalents) and on the physical-inertia variant, and prints mean +- std over episodes of
// each metric of eval/metrics.hpp. The DT is the shipped model (npcc::default_dt_model_path
// ("delta")) or --model PATH; without a model file the DT rows are left out with a note.
// Also written: the per-reason breakdown of the shield's interventions (fallback steps by the
// rejecting verdict's Reason, repairs by Reason, summed over the episodes) and, for the two
// stress episodes (tie trip, extreme step), trajectories of every controller: f_coi, the
// NYISO - NEPOOL area-frequency difference (inertia-weighted mean rotor speeds,
// npcc/area_signals.hpp) and the NYISO -> NEPOOL interface flow (CSV + PNG via gnuplot).
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "gridshield/control/lqr.hpp"
#include "gridshield/control/pid_agc.hpp"
#include "gridshield/eval/cost_curves.hpp"
#include "gridshield/eval/metrics.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/npcc/area_signals.hpp"
#include "gridshield/npcc/dt_policy.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/power/npcc140_plant.hpp"
#include "gridshield/power/observation_layout.hpp"
#include "paper_common.hpp"

using namespace gridshield;

namespace {

struct Args {
  std::string out = "results/results_table";
  int episodes = 22;
  double low_inertia = 0.30;
  double margin_mw = npcc::ShieldSettings{}.cvu_margin_mw;
  std::string model;
  bool no_dt = false;
  int dt_threads = 1;
};

void usage() {
  std::puts(
      "usage: results_table [--out DIR] [--quick] [--episodes N] [--low-inertia L] [--margin MW]\n"
      "                     [--model PATH | --no-dt] [--dt-threads 1|2]\n"
      "  SPEC 7.1 table: PID, LQR, shielded LQR, DT alone and shielded DT over the SPEC 7\n"
      "  protocol (seed 31415), for the NPCC data as given and for the physical-inertia variant.\n"
      "  --out DIR         output folder (default results/results_table): results_table.md/.csv,\n"
      "                    episodes.csv, interventions.csv, "
      "trajectories_<variant>_<episode>.csv/.png\n"
      "  --model PATH      DT model (default: the shipped models/dt/delta/model.safetensors)\n"
      "  --no-dt           leave the DT rows out\n"
      "  --dt-threads N    forward-pass threads of the DT, 1 or 2 (default 1)\n"
      "  --quick           4 episodes (2 random + the 2 stress episodes) instead of 22\n"
      "  --episodes N      first N-2 random episodes + the 2 stress episodes\n"
      "  --low-inertia L   low-inertia level of SPEC 3 (0, 0.15, 0.30, 0.50; default 0.30)\n"
      "  --margin MW       CVU certified PTDF margin (default: paper/ptdf_error's AC "
      "recommendation)");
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
  const eval::CostCurves cc = eval::cost_curves(plant.network());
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
             iv.rate(),
             iv.cvu_rate(),
             iv.twin_rate(),
             cps1.minCoeff(),
             baal_total,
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

/// Stress-episode trajectory of one controller: one sample per control step (and the last).
struct Traj {
  std::vector<double> t_s, f_coi_hz, df_hz, tie_mw;
};

/// What the trajectories need of the plant: the NYISO and NEPOOL areas and their interface.
struct TrajProbe {
  Index nyiso = -1, nepool = -1;
  npcc::Interface iface;
  Index f_offset = 0;
  void sample(Traj& tr, const power::Npcc140Plant& p, const VecX& obs) const {
    const VecX fa = npcc::area_frequencies_hz(p);
    tr.t_s.push_back(p.time_s());
    tr.f_coi_hz.push_back(obs[f_offset]);
    tr.df_hz.push_back(fa[nyiso] - fa[nepool]);
    tr.tie_mw.push_back(iface.flow_mw(obs));
  }
};

/// Wraps a controller: samples the trajectory before each decision (evaluation only: the
/// samples allocate). Forwards record() so the runner still sees the shield's decisions.
template <class C>
struct Recording {
  C* inner;
  const power::Npcc140Plant* plant;
  const TrajProbe* probe;
  Traj* traj;
  ActStatus act(const VecX& obs, VecX& out) noexcept {
    probe->sample(*traj, *plant, obs);
    return inner->act(obs, out);
  }
  void reset() noexcept { inner->reset(); }
  decltype(auto) record() const noexcept requires eval::detail::HasRecord<C> {
    return inner->record();
  }
};

/// Per-reason counts of one controller over all episodes.
struct ReasonCounts {
  std::array<std::uint64_t, kReasonCount> fallback{}, repair{};
  std::uint64_t steps = 0, fallback_steps = 0, cvu_rejects = 0, twin_rejects = 0;
};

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
    if (a == "--help" || a == "-h") {
      usage();
      return 0;
    } else if (a == "--out")
      args.out = next();
    else if (a == "--quick")
      args.episodes = 4;
    else if (a == "--episodes")
      args.episodes = std::stoi(next());
    else if (a == "--low-inertia")
      args.low_inertia = std::stod(next());
    else if (a == "--margin")
      args.margin_mw = std::stod(next());
    else if (a == "--model")
      args.model = next();
    else if (a == "--no-dt")
      args.no_dt = true;
    else if (a == "--dt-threads")
      args.dt_threads = std::stoi(next());
    else {
      std::fprintf(stderr, "results_table: unknown argument '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (args.episodes < 2 || args.episodes > 22) {
    std::fprintf(stderr, "results_table: --episodes must be in [2, 22]\n");
    return 2;
  }
  if (args.dt_threads != 1 && args.dt_threads != 2) {
    std::fprintf(stderr, "results_table: --dt-threads must be 1 or 2\n");
    return 2;
  }
  try {
    std::filesystem::create_directories(args.out);
    std::shared_ptr<const dt::Weights> weights;
    std::string dt_note;
    if (!args.no_dt) {
      const std::string path =
          args.model.empty() ? npcc::default_dt_model_path("delta") : args.model;
      if (std::filesystem::exists(path)) {
        weights = npcc::load_dt_weights(path);
        dt_note = "DT model: " + path;
      } else {
        dt_note = "note: no DT model at " + path +
                  " (train one, or pass --model PATH): the DT rows are left out";
      }
    } else {
      dt_note = "--no-dt: the DT rows are left out";
    }
    std::printf("%s\n", dt_note.c_str());
    std::vector<std::string> names = {"PID", "LQR", "LQR + shield"};
    if (weights) {
      names.push_back("DT alone");
      names.push_back("DT + shield");
    }
    const int nc = static_cast<int>(names.size());
    auto shielded = [](int c) { return c == 2 || c == 4; };
    std::ofstream md(args.out + "/results_table.md"), csv(args.out + "/results_table.csv"),
        per(args.out + "/episodes.csv"), ivs(args.out + "/interventions.csv");
    md << dt_note << "\n";
    csv << "variant,controller,metric,mean,std\n";
    per << "variant,controller,episode,nadir_hz,ace_integral_mw_s,spectral_energy_hz2_s,"
           "max_rocof_hz_s,cost_usd,intervention_rate,cvu_reject_rate,twin_reject_rate,"
           "cps1_min_pct,baal_exceed_samples,plant_failures\n";
    ivs << "variant,controller,kind,reason,count,steps\n";
    const auto t_start = std::chrono::steady_clock::now();
    for (const bool physical : {false, true}) {
      power::Npcc140PlantConfig cfg;
      cfg.low_inertia_level = args.low_inertia;
      cfg.physical_equivalents = physical;
      const char* variant = physical ? "physical-inertia" : "as-given";
      power::Npcc140Plant probe(cfg);
      const auto layout = power::observation_layout(probe.network());
      const auto eps = paper::protocol_subset(probe.network(), args.episodes);
      // The LQR gain for this variant (SPEC §4 50-state model of the live plant).
      const auto lqr_model = control::make_lqr_plant_model(control::lqr_params_from_plant(probe));
      control::CareOptions care;
      care.accept_residual = 1e-4;  // stiff data: see tests/unit/control/test_lqr.cpp
      const auto lqr = control::lqr(lqr_model.a, lqr_model.b, lqr_model.q, lqr_model.r, care);
      auto make_lqr = [&](const power::Npcc140Plant& p) {
        return control::LqrController<power::Npcc140Plant>(
            lqr.k,
            control::LqrObservationMap{layout.f_coi, layout.ace, layout.n_area, layout.p_gen},
            control::LqrLimits{p.p_min_mw(), p.p_max_mw(), p.ramp_mw_per_step()}, 0.1, &p);
      };
      TrajProbe tprobe;
      tprobe.nyiso = npcc::area_index(probe.network(), "NYISO");
      tprobe.nepool = npcc::area_index(probe.network(), "NEPOOL");
      tprobe.iface = npcc::make_interface(probe, tprobe.nyiso, tprobe.nepool);
      tprobe.f_offset = layout.f_coi;
      std::printf("== %s, low inertia %.0f %%: H_sys %.2f s (all), LQR CARE residual %.1e\n",
                  variant, 100 * args.low_inertia, probe.inertia_after().h_sys_all_s,
                  lqr.relative_residual);
      npcc::ShieldSettings ss;
      ss.cvu_margin_mw = args.margin_mw;
      npcc::DtSettings dts;
      dts.threads = args.dt_threads;
      std::vector<std::vector<Row>> rows(static_cast<std::size_t>(nc));
      std::vector<ReasonCounts> reasons(static_cast<std::size_t>(nc));
      std::vector<double> secs(static_cast<std::size_t>(nc), 0.0);
      for (std::size_t e = 0; e < eps.size(); ++e) {
        std::vector<Traj> trajs(static_cast<std::size_t>(nc));
        for (int c = 0; c < nc; ++c) {
          const auto tc0 = std::chrono::steady_clock::now();
          power::Npcc140Plant plant(cfg);
          eval::EpisodeTrace tr;
          Traj& traj = trajs[static_cast<std::size_t>(c)];
          ReasonCounts& rc = reasons[static_cast<std::size_t>(c)];
          auto run = [&](auto& ctl) {
            Recording<std::remove_reference_t<decltype(ctl)>> rec{&ctl, &plant, &tprobe, &traj};
            tr = eval::run_episode(plant, rec, eps[e]);
            VecX obs;
            plant.observe(obs);
            tprobe.sample(traj, plant, obs);  // the state after the last step
          };
          auto count = [&](const auto& shield) {
            const auto& k = shield.counters();
            for (std::size_t r = 0; r < kReasonCount; ++r) {
              rc.fallback[r] += k.fallback_by_reason[r];
              rc.repair[r] += k.repairs_by_reason[r];
            }
            rc.steps += k.steps;
            rc.fallback_steps += k.fallback_steps;
            rc.cvu_rejects += k.stages[0].reject;
            rc.twin_rejects += k.stages[1].reject;
          };
          if (c == 0) {
            auto pid = npcc::make_fallback(plant);
            run(pid);
          } else if (c == 1) {
            auto ctl = make_lqr(plant);
            run(ctl);
          } else if (c == 2) {
            auto shield = npcc::make_shield(plant, make_lqr(plant), ss);
            run(shield);
            count(shield);
          } else if (c == 3) {
            const auto reward = npcc::make_reward_model(plant);
            auto dtp = npcc::make_dt_policy(plant, weights, reward, dts);
            run(dtp);
          } else {
            const auto reward = npcc::make_reward_model(plant);
            auto shield =
                npcc::make_shield(plant, npcc::make_dt_policy(plant, weights, reward, dts), ss);
            run(shield);
            count(shield);
          }
          secs[static_cast<std::size_t>(c)] +=
              std::chrono::duration<double>(std::chrono::steady_clock::now() - tc0).count();
          const Row r = measure(tr, plant, shielded(c) ? 0 : -1, shielded(c) ? 1 : -1);
          rows[static_cast<std::size_t>(c)].push_back(r);
          per << variant << "," << names[static_cast<std::size_t>(c)] << "," << eps[e].name << ","
              << r.nadir_hz << "," << r.ace_mw_s << "," << r.energy_hz2_s << "," << r.rocof_hz_s
              << "," << r.cost_usd << "," << r.intervention << "," << r.cvu << "," << r.twin << ","
              << r.cps1_min_pct << "," << r.baal_samples << "," << r.plant_failures << "\n";
        }
        if (eps[e].stress) {  // trajectories of every controller, wide CSV + PNG
          const std::string stem_name = std::string("trajectories_") + variant + "_" + eps[e].name;
          const std::string stem = args.out + "/" + stem_name;
          std::ofstream tf(stem + ".csv");
          tf.precision(10);
          tf << "t_s";
          for (const auto& n : names)
            tf << "," << n << " f_coi_hz," << n << " f_NYISO-f_NEPOOL_hz," << n
               << " tie_NYISO->NEPOOL_mw";
          tf << "\n";
          std::size_t len = 0;
          for (const auto& t : trajs) len = std::max(len, t.t_s.size());
          for (std::size_t k = 0; k < len; ++k) {
            tf << 0.1 * static_cast<double>(k);
            for (const auto& t : trajs) {
              if (k < t.t_s.size())
                tf << "," << t.f_coi_hz[k] << "," << t.df_hz[k] << "," << t.tie_mw[k];
              else
                tf << ",nan,nan,nan";
            }
            tf << "\n";
          }
          tf.close();
          {
            std::ostringstream g;
            g << "set terminal pngcairo size 1100,1200\nset output '" << stem << ".png'\n"
              << "set datafile separator ','\nset datafile missing 'nan'\nset grid\nset key "
                 "outside right\n"
              << "set multiplot layout 3,1 title '" << variant << " data, " << eps[e].name << "'\n";
            const char* ylabels[3] = {"f_{coi} (Hz)", "f_{NYISO} - f_{NEPOOL} (Hz)",
                                      "NYISO -> NEPOOL (MW)"};
            for (int q = 0; q < 3; ++q) {
              g << "set ylabel '" << ylabels[q] << "'\n"
                << (q == 2 ? "set xlabel 't (s)'\n" : "unset xlabel\n") << "plot ";
              for (int c = 0; c < nc; ++c)
                g << (c ? ", " : "") << "'" << stem << ".csv' every ::1 using 1:" << 2 + 3 * c + q
                  << " with lines lw 1.5 title '" << names[static_cast<std::size_t>(c)] << "'";
              g << "\n";
            }
            g << "unset multiplot\n";
            paper::gnuplot(args.out, stem_name, g.str());
          }
        }
        const double el =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
        std::fprintf(stderr, "\r  %s: episode %zu/%zu (%s) %.0f s elapsed   ", variant, e + 1,
                     eps.size(), eps[e].name.c_str(), el);
      }
      std::fprintf(stderr, "\n");
      struct Col {
        const char* name;
        const char* fmt;
        double Row::*field;
      };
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
                    "\n### %s data, %.0f %% low inertia (H_sys %.2f s), %zu episodes x 400 steps, "
                    "seed 31415\n\n"
                    "| Metric",
                    variant, 100 * args.low_inertia, probe.inertia_after().h_sys_all_s, eps.size());
      std::string table = head;
      for (const auto& n : names) table += " | " + n;
      table += " |\n|---";
      for (int c = 0; c < nc; ++c) table += "|---";
      table += "|\n";
      for (const Col& col : cols) {
        table += std::string("| ") + col.name;
        for (int c = 0; c < nc; ++c) {
          std::vector<double> v;
          for (const Row& r : rows[static_cast<std::size_t>(c)]) v.push_back(r.*col.field);
          table += " | " + pm(v, col.fmt);
          const auto s = eval::mean_std(v);
          // Quoted: a metric name may hold a comma ("Max ROCOF, absolute").
          csv << variant << "," << names[static_cast<std::size_t>(c)] << ",\"" << col.name << "\","
              << s.mean << "," << s.std << "\n";
        }
        table += " |\n";
      }
      table += "\nPlant solver failures (steps):";
      for (int c = 0; c < nc; ++c) {
        int f = 0;
        for (const Row& r : rows[static_cast<std::size_t>(c)]) f += r.plant_failures;
        table += " " + names[static_cast<std::size_t>(c)] + " " + std::to_string(f) +
                 (c + 1 < nc ? "," : ".");
      }
      table += "\nRun time per controller over the episodes (s):";
      for (int c = 0; c < nc; ++c) {
        char b[64];
        std::snprintf(b, sizeof b, " %s %.1f%s", names[static_cast<std::size_t>(c)].c_str(),
                      secs[static_cast<std::size_t>(c)], c + 1 < nc ? "," : ".\n");
        table += b;
      }
      // per-reason breakdown of the shielded rows
      table +=
          "\nShield interventions by reason (steps over all episodes; fallback = the verdict that "
          "made the PID act, repair = a verifier modified the proposal and passed it):\n\n"
          "| Controller | Steps | Fallback steps | CVU rejects | Twin rejects | Fallback by reason "
          "| Repairs by reason |\n"
          "|---|---|---|---|---|---|---|\n";
      for (int c = 0; c < nc; ++c) {
        if (!shielded(c)) continue;
        const ReasonCounts& rc = reasons[static_cast<std::size_t>(c)];
        auto list = [&](const std::array<std::uint64_t, kReasonCount>& a, const char* kind) {
          std::string s;
          for (const auto& [rn, k] : paper::nonzero_reasons(a)) {
            s += (s.empty() ? "" : ", ") + rn + " " + std::to_string(k);
            ivs << variant << "," << names[static_cast<std::size_t>(c)] << "," << kind << "," << rn
                << "," << k << "," << rc.steps << "\n";
          }
          return s.empty() ? std::string("none") : s;
        };
        const std::string fb = list(rc.fallback, "fallback"), rp = list(rc.repair, "repair");
        table += "| " + names[static_cast<std::size_t>(c)] + " | " + std::to_string(rc.steps) +
                 " | " + std::to_string(rc.fallback_steps) + " | " +
                 std::to_string(rc.cvu_rejects) + " | " + std::to_string(rc.twin_rejects) + " | " +
                 fb + " | " + rp + " |\n";
      }
      std::fputs(table.c_str(), stdout);
      md << table;
    }
    std::printf(
        "\nwrote %s/{results_table.md, results_table.csv, episodes.csv, interventions.csv, "
        "trajectories_*.csv/.png}\n",
        args.out.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "results_table: %s\n", e.what());
    return 1;
  }
  return 0;
}
