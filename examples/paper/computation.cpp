// SPDX-License-Identifier: MIT
// paper/computation: the computation table of docs/evaluation.md#computation: training time and
// per-stage latency.
//
// Training: the DT's wall time, epochs and steps from each shipped model's model_card.json
// (written by examples/train_dt.cpp: training.wall_time_s, training.epochs_run, ...), and the
// LQR's "training", the CARE solve for the live plant, timed here.
// Latency, twice: the shielded delta DT (paper size, npcc::make_dt_policy + npcc::make_shield)
// and the shielded compact residual DT (npcc::make_dt_controller: the DT's area residuals on
// the tuned AGC, the main job's controller) on the NPCC plant over protocol episodes; per
// control step the shield's DecisionRecord gives steady-clock times of the policy (its whole
// act: normalisation, DT forward, denormalisation; the residual DT's also runs its AGC), the
// CVU, the twin and the modal screen (steps where they ran), the fallback (PID/AGC act, run
// every step) and the whole shield step; the time between decisions (plant simulation +
// runner) is shown beside them.
// Median and p99 are eval::quantile_sorted's. Timings depend on the machine's load, which the
// output records (/proc/loadavg at the start and the end).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "format.hpp"
#include "gridshield/control/lqr.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/eval/statistics.hpp"
#include "gridshield/npcc/dt_policy.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "stage_probe.hpp"

using namespace gridshield;
namespace fs = std::filesystem;

namespace {

struct Args {
  std::string out = "results/computation";
  std::string models;  // empty: the shipped models (paper::models_dir)
  int episodes = 1;
  int steps = 400;
  int threads = 1;
  double low_inertia = 0.30;
  bool physical = false;
};

constexpr const char* kAbout =
    "  computation table (docs/evaluation.md#computation): DT training time and epochs from\n"
    "  models/dt/<variant>/\n"
    "  model_card.json, the LQR's CARE solve time, and the per-stage latency of the shielded\n"
    "  delta DT and of the shielded compact residual DT on the NPCC plant (policy, CVU, twin,\n"
    "  modal screen, fallback, whole step: median, p99).";

std::string hms(double s) {
  char b[64];
  if (s >= 3600)
    std::snprintf(b, sizeof b, "%.2f h", s / 3600);
  else if (s >= 60)
    std::snprintf(b, sizeof b, "%.1f min", s / 60);
  else
    std::snprintf(b, sizeof b, "%.1f s", s);
  return b;
}

/// One row of the training table per shipped DT variant, from its model_card.json.
std::string training_rows(const std::string& models, std::ofstream& csv, std::string& missing) {
  std::string md;
  for (const std::string v : {"delta", "absolute"}) {
    const fs::path card_path =
        fs::path(npcc::default_dt_model_path(v, models)).parent_path() / "model_card.json";
    if (!fs::exists(card_path)) {
      md += "| DT (" + v + ") | no " + card_path.string() + " | | | | | | |\n";
      missing += " " + card_path.string();
      continue;
    }
    nlohmann::json card;
    try {
      std::ifstream in(card_path);
      in >> card;
    } catch (const std::exception& e) {
      throw LoadError(card_path.string() + ": not valid JSON (" + e.what() + ")");
    }
    auto num = [&](const nlohmann::json& j, const char* key) -> double {
      if (!j.contains(key) || !j[key].is_number())
        throw LoadError(card_path.string() + ": missing number '" + key + "'");
      return j[key].get<double>();
    };
    if (!card.contains("training") || !card.contains("dataset"))
      throw LoadError(card_path.string() + ": missing 'training' or 'dataset'");
    const auto& t = card["training"];
    const auto& d = card["dataset"];
    const double wall = num(t, "wall_time_s");
    const double epochs = num(t, "epochs_run"), best = num(t, "best_epoch");
    const double steps = num(t, "steps"), threads = num(t, "threads");
    const double ds_steps = num(d, "steps"), frac = num(d, "fraction");
    const double best_val = num(card, "best_val_loss");
    const bool early = t.contains("stopped_early") && t["stopped_early"].is_boolean() &&
                       t["stopped_early"].get<bool>();
    char row[512];
    std::snprintf(row, sizeof row,
                  "| DT (%s) | %s | %.0f (%.0f) | %.0f | %.0f | %.0f (%.2f) | %.5f | %s |\n",
                  v.c_str(), hms(wall).c_str(), epochs, best, steps, threads, ds_steps, frac,
                  best_val, early ? "yes" : "no");
    md += row;
    csv << "dt_" << v << ",training_wall_time," << wall << ",s\n"
        << "dt_" << v << ",epochs_run," << epochs << ",\n"
        << "dt_" << v << ",best_epoch," << best << ",\n"
        << "dt_" << v << ",optimiser_steps," << steps << ",\n"
        << "dt_" << v << ",training_threads," << threads << ",\n"
        << "dt_" << v << ",best_val_loss," << best_val << ",\n";
  }
  return md;
}

/// The LQR's "training": the CARE solve for the live plant, timed here.
std::string lqr_row(const power::Npcc140Plant& probe_plant, std::ofstream& csv) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto lqr_model = control::make_lqr_plant_model(control::lqr_params_from_plant(probe_plant));
  control::CareOptions care;
  care.accept_residual = 1e-4;  // as paper/results_table (stiff data)
  const auto sol = control::lqr(lqr_model.a, lqr_model.b, lqr_model.q, lqr_model.r, care);
  const double care_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  csv << "lqr,care_solve_time," << care_s << ",s\n";
  return "| LQR (CARE, " + std::to_string(lqr_model.a.rows()) + " states) | " + hms(care_s) +
         " (model + Riccati solve, this run; residual " +
         paper::fmt("%.1e", sol.relative_residual) + ") | | | 1 | | | |\n";
}

/// The shielded DT of `weights` over the first protocol episodes, one StepSample per decision:
/// the paper formulation through DtPolicy, any other (the residual DT) through DtController,
/// as paper/results_table runs them.
std::vector<paper::StepSample> run_latency(const Args& args, const power::Npcc140PlantConfig& cfg,
                                           const power::Npcc140Plant& probe_plant,
                                           const std::shared_ptr<const dt::Weights>& weights,
                                           int& plant_failures) {
  const auto all = eval::make_protocol(probe_plant.network());
  std::vector<paper::StepSample> log;
  log.reserve(static_cast<std::size_t>(args.episodes * args.steps) + 8);
  for (int e = 0; e < args.episodes; ++e) {
    eval::EpisodeSpec ep = all[static_cast<std::size_t>(e)];
    ep.steps = args.steps;
    power::Npcc140Plant plant(cfg);
    const auto reward = npcc::make_reward_model(plant);
    npcc::DtSettings ds;
    ds.threads = args.threads;
    paper::Screens screens(plant, npcc::ShieldSettings{}.cvu_margin_mw);
    std::fprintf(stderr, "  episode %d/%d (%s, %d steps)...\n", e + 1, args.episodes,
                 ep.name.c_str(), ep.steps);
    auto go = [&](auto&& policy) {
      auto shield = npcc::make_shield(plant, std::move(policy));
      paper::StageProbe probe(plant, shield, screens, log);
      plant_failures += eval::run_episode(plant, probe, ep).plant_failures;
    };
    if (npcc::is_paper_formulation(weights->config()))
      go(npcc::make_dt_policy(plant, weights, reward, ds));
    else
      go(npcc::make_dt_controller(plant, weights, reward, ds));
  }
  return log;
}

/// One latency study's median and p99 per stage (ms), for the plot.
struct StageTimes {
  std::vector<std::string> names;
  std::vector<double> median_ms, p99_ms;
};

/// Median, p99 and max per stage (Markdown rows, CSV rows with `prefix` before each item, the
/// plot's data); DIR/steps`suffix`.csv.
std::string latency_rows(const Args& args, const std::vector<paper::StepSample>& log,
                         const std::string& prefix, const std::string& suffix, std::ofstream& csv,
                         StageTimes& times) {
  struct Stage {
    const char* name;
    const char* short_name;
    std::vector<std::int64_t> ns;
  };
  std::vector<Stage> stages = {
      {"policy (its whole act: DT forward + normalisation; the residual DT's AGC)", "policy", {}},
      {"stage 1: CVU", "CVU", {}},
      {"stage 2: twin (steps it ran)", "twin", {}},
      {"stage 3: modal screen (steps it ran)", "modal", {}},
      {"fallback (PID/AGC act, every step)", "fallback", {}},
      {"whole shield step", "whole step", {}},
      {"plant simulation + runner (between decisions)", "plant+runner", {}}};
  std::ofstream steps_csv(args.out + "/steps" + suffix + ".csv");
  steps_csv << "step,policy_ns,cvu_ns,twin_ns,modal_ns,fallback_ns,total_ns,between_ns,fallback\n";
  for (std::size_t k = 0; k < log.size(); ++k) {
    const auto& s = log[k];
    stages[0].ns.push_back(s.policy_ns);
    stages[1].ns.push_back(s.cvu_ns);
    if (s.twin_run) stages[2].ns.push_back(s.twin_ns);
    if (s.modal_run) stages[3].ns.push_back(s.modal_ns);
    stages[4].ns.push_back(s.fallback_ns);
    stages[5].ns.push_back(s.total_ns);
    if (s.since_last_ns > 0) stages[6].ns.push_back(s.since_last_ns - s.total_ns);
    steps_csv << k << "," << s.policy_ns << "," << s.cvu_ns << "," << s.twin_ns << "," << s.modal_ns
              << "," << s.fallback_ns << "," << s.total_ns << "," << s.since_last_ns << ","
              << s.fallback << "\n";
  }
  std::string md;
  for (const auto& stage : stages) {
    const auto s = eval::summarize(std::span<const std::int64_t>(stage.ns));
    times.names.push_back(stage.short_name);
    times.median_ms.push_back(s.n == 0 ? 0.0 : s.median * 1e-6);
    times.p99_ms.push_back(s.n == 0 ? 0.0 : s.p99 * 1e-6);
    if (s.n == 0) {
      md += std::string("| ") + stage.name + " | – | – | – | 0 |\n";
      continue;
    }
    md += std::string("| ") + stage.name + " | " + paper::fmt("%.4f", s.median * 1e-6) + " | " +
          paper::fmt("%.4f", s.p99 * 1e-6) + " | " + paper::fmt("%.4f", s.max * 1e-6) + " | " +
          std::to_string(s.n) + " |\n";
    const std::string item = prefix + stage.short_name;
    csv << item << ",latency_median," << s.median * 1e-6 << ",ms\n"
        << item << ",latency_p99," << s.p99 * 1e-6 << ",ms\n"
        << item << ",latency_max," << s.max * 1e-6 << ",ms\n";
  }
  return md;
}

}  // namespace

/// One latency study: the shielded DT `variant` (models/dt/<variant>/) over the protocol's first
/// episodes, per stage. The delta DT's CSV items are unprefixed (paper_numbers.json reads
/// them); every other variant's start with "<variant> ".
std::string latency_study(const Args& args, const std::string& variant,
                          const power::Npcc140PlantConfig& cfg, power::Npcc140Plant& probe_plant,
                          const std::string& models, const std::string& load_start,
                          std::ofstream& csv, StageTimes& times) {
  const std::string model_path = npcc::default_dt_model_path(variant, models);
  const auto weights = npcc::load_dt_weights(model_path);
  const auto t_run = std::chrono::steady_clock::now();
  int plant_failures = 0;
  const auto log = run_latency(args, cfg, probe_plant, weights, plant_failures);
  const double run_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_run).count();
  const std::string load_end = paper::load_average();
  const dt::Config& c = weights->config();
  char head[1200];
  std::snprintf(head, sizeof head,
                "\n### Latency per stage: shielded %s DT on the NPCC plant (%s data, %.0f %% "
                "low inertia), %zu decisions over %d episode(s), DT forward threads %d\n\n"
                "Model %s (%ld layers, d %ld, K %ld, %ld features, %ld outputs). Machine: %s, "
                "%u hardware threads; load average (1/5/15 min) %s at the start, %s at the "
                "end: timings on a loaded machine are inflated.\n\n"
                "| Stage | median (ms) | p99 (ms) | max (ms) | samples |\n|---|---|---|---|---|\n",
                variant.c_str(), args.physical ? "physical-inertia" : "as-given",
                100 * args.low_inertia, log.size(), args.episodes, args.threads, model_path.c_str(),
                static_cast<long>(c.n_layer), static_cast<long>(c.d_model),
                static_cast<long>(c.context), static_cast<long>(c.state_dim),
                static_cast<long>(c.act_dim), eval::cpu_model().c_str(),
                std::thread::hardware_concurrency(), load_start.c_str(), load_end.c_str());
  std::string md = head;
  const bool delta = variant == "delta";
  md += latency_rows(args, log, delta ? "" : variant + " ", delta ? "" : "_" + variant, csv, times);
  md += "\nEpisode run time " + hms(run_s) + "; plant solver failures " +
        std::to_string(plant_failures) + ".\n";
  return md;
}

int main(int argc, char** argv) {
  Args args;
  bool quick = false;
  paper::Cli cli("computation", kAbout);
  cli.out(args.out, "computation.md / .csv / steps.csv / .png")
      .quick(quick, "1 episode of 100 steps")
      .option("--episodes", args.episodes, "N", "the first N protocol episodes (1 = random-00)", 1,
              22)
      .option("--steps", args.steps, "N", "control steps per episode", 1, 400)
      .option("--threads", args.threads, "T", "DT forward threads", 1, 2)
      .models(args.models)
      .option("--low-inertia", args.low_inertia, "L", "low-inertia level, docs/plant.md")
      .physical(args.physical);
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  if (quick && !cli.given("--episodes")) args.episodes = 1;
  if (quick && !cli.given("--steps")) args.steps = 100;
  try {
    fs::create_directories(args.out);
    const std::string models = paper::models_dir(args.models);
    const std::string load_start = paper::load_average();
    std::string md, missing;
    std::ofstream csv(args.out + "/computation.csv");
    csv << "item,quantity,value,unit\n";
    md +=
        "### Training (computation table of docs/evaluation.md#computation)\n\n"
        "| Model | Training wall time | Epochs run (best) | Optimiser steps | Threads | Dataset "
        "steps (fraction) | Best val. loss | Stopped early |\n"
        "|---|---|---|---|---|---|---|---|\n";
    md += training_rows(models, csv, missing);
    power::Npcc140PlantConfig cfg;
    cfg.low_inertia_level = args.low_inertia;
    cfg.physical_equivalents = args.physical;
    power::Npcc140Plant probe_plant(cfg);
    md += lqr_row(probe_plant, csv);
    md += "| PID/AGC | none (fixed gains) | | | | | | |\n";

    StageTimes delta_times, residual_times;
    md += latency_study(args, "delta", cfg, probe_plant, models, load_start, csv, delta_times);
    // the residual DT's study is skipped, and said so, where only the paper models are there
    if (const std::string rp = npcc::default_dt_model_path("residual", models); fs::exists(rp)) {
      md += latency_study(args, "residual", cfg, probe_plant, models, paper::load_average(), csv,
                          residual_times);
    } else {
      md += "\nNo residual DT at " + rp + ": its latency study is skipped.\n";
      missing += " " + rp;
    }
    {
      // a skipped study's columns are 0 (nothing to plot)
      auto at = [](const std::vector<double>& v, std::size_t i) {
        return i < v.size() ? v[i] : 0.0;
      };
      std::ofstream dat(args.out + "/computation_latency.dat");
      dat << "# stage delta_median_ms delta_p99_ms residual_median_ms residual_p99_ms\n";
      for (std::size_t i = 0; i < delta_times.names.size(); ++i)
        dat << '"' << delta_times.names[i] << "\" " << delta_times.median_ms[i] << " "
            << delta_times.p99_ms[i] << " " << at(residual_times.median_ms, i) << " "
            << at(residual_times.p99_ms, i) << "\n";
    }
    const std::string load_end = paper::load_average();
    if (!missing.empty()) md += "\nMissing model files:" + missing + "\n";
    csv << "machine,load_average_start," << '"' << load_start << '"' << ",\n"
        << "machine,load_average_end," << '"' << load_end << '"' << ",\n";
    std::fputs(md.c_str(), stdout);
    std::ofstream(args.out + "/computation.md") << md;
    paper::gnuplot(
        args.out, "computation",
        "set terminal pngcairo size 900,550\nset output '" + args.out +
            "/computation.png'\nset style data histograms\n"
            "set style histogram clustered gap 1\nset style fill solid 0.8 border -1\n"
            "set logscale y\nset ylabel 'latency per step (ms)'\nset grid ytics\n"
            "set title 'Shielded DTs on NPCC: latency per stage (load " +
            load_end + ")'\nplot '" + args.out +
            "/computation_latency.dat' using 2:xtic(1) title 'delta DT, median', '' using 3 "
            "title 'delta DT, p99', '' using 4 title 'residual DT, median', '' using 5 title "
            "'residual DT, p99'\n");
    std::printf("\nwrote %s/{computation.md, computation.csv, steps.csv, steps_residual.csv}\n",
                args.out.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "computation: %s\n", e.what());
    return 1;
  }
  return 0;
}
