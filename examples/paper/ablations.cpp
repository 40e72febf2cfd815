// SPDX-License-Identifier: MIT
// paper/ablations: the ablations of docs/evaluation.md#ablations (inertia level, load level,
// context K, control step Δt, data fraction) for PID, the DT alone and the shielded DT on the NPCC
// plant.
//
// Every study runs episodes of the protocol of docs/evaluation.md#protocol (eval/protocol.hpp, seed
// 31415) on both data variants (as given, physical inertia). The context study evaluates the
// shipped K = 32 model with a shorter (or longer) window through DtPolicy::Options::context: no
// retraining. The Δt study evaluates one checkpoint at control periods 0.05..1.0 s (the paper's
// protocol: one independently retrained checkpoint, swept step; the shipped model until that one is
// trained); the data-fraction study needs one retrained checkpoint per fraction. Both retrainings
// are written to DIR/retrain_commands.sh (gen_dataset / train_dt, equal budget per checkpoint);
// checkpoints found at its paths are evaluated, otherwise the rows say "not run". The cells
// (episode × controller) of each level run on --jobs threads.
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "format.hpp"
#include "paper_eval.hpp"

using namespace gridshield;

namespace {

struct Args {
  std::string out = "results/ablations";
  std::string model;
  int episodes = 22;
  int steps = 400;
  bool full = false;
  bool quick = false;
  int jobs = paper::default_jobs();
  double low_inertia = 0.30;
  std::string studies = "inertia,load,context,dt,fraction";
  std::string variants = "as-given,physical-inertia";
};

constexpr const char* kAbout =
    "  ablations (docs/evaluation.md#ablations) on the NPCC plant, PID / DT alone / shielded\n"
    "  DT, episodes of docs/evaluation.md#protocol\n"
    "  (seed 31415):\n"
    "    inertia  low-inertia level 0, 15, 30, 50 % (H_sys reported per level)\n"
    "    load     load scale 0.8, 0.9, 1.0, 1.1, 1.2 of base (30 % low inertia)\n"
    "    context  the trained K = 32 model evaluated with K = 8, 16, 32 (and 64 with --full);\n"
    "             DtPolicy::Options::context, no retraining\n"
    "    dt       control step 0.05, 0.1, 0.2, 0.5, 1.0 s with one checkpoint (--full only):\n"
    "             DIR/retrain/dt_sweep when trained (as the paper), else the shipped model\n"
    "    fraction data fraction 10, 25, 50, 75, 100 %: needs retraining; --full prints the\n"
    "             train_dt commands (DIR/retrain_commands.sh) and evaluates checkpoints found\n"
    "             there";

bool has(const std::string& list, const std::string& item) {
  return paper::has_item(list, item);
}

using paper::fmt;
using paper::pm;

/// One line on a retrained checkpoint from the model_card.json beside it (train_dt writes it):
/// how much data and training it got. Empty when there is no card.
std::string checkpoint_summary(const std::string& model_path) {
  const auto card_path = std::filesystem::path(model_path).parent_path() / "model_card.json";
  std::ifstream in(card_path);
  if (!in) return "";
  try {
    const auto c = nlohmann::json::parse(in);
    const auto& t = c.at("training");
    const auto& d = c.at("dataset");
    return std::to_string(d.at("train_windows_used").get<long long>()) +
           " training windows (fraction " + fmt("%.2f", d.at("fraction").get<double>()) + " of " +
           d.at("file").get<std::string>() + "), " +
           std::to_string(t.at("steps").get<long long>()) + " optimiser steps (batch " +
           std::to_string(t.at("batch").get<int>()) + ") in " +
           fmt("%.1f", t.at("wall_time_s").get<double>() / 60.0) + " min, best validation loss " +
           fmt("%.5f", c.at("best_val_loss").get<double>()) + " at epoch " +
           std::to_string(t.at("best_epoch").get<int>()) + " of " +
           std::to_string(t.at("epochs_run").get<int>());
  } catch (const std::exception& e) {
    return std::string("unreadable model card ") + card_path.string() + ": " + e.what();
  }
}

/// Collects CSV rows and Markdown tables.
struct Out {
  std::ofstream csv;
  std::string md;
  void row(const std::string& study, const std::string& variant, const std::string& level,
           const std::string& ctl, const std::string& metric, double mean, double std, Index n,
           const std::string& note = "") {
    char b[64], c[64];
    std::snprintf(b, sizeof b, "%.9g", mean);
    std::snprintf(c, sizeof c, "%.9g", std);
    csv << study << "," << variant << "," << level << "," << ctl << ",\"" << metric << "\","
        << (std::isnan(mean) ? "" : b) << "," << (std::isnan(std) ? "" : c) << "," << n << ",\""
        << note << "\"\n";
  }
};

/// One level of one study: metrics of each controller, written as CSV rows and a Markdown row.
struct LevelResult {
  std::string level;
  std::map<paper::Controller, std::vector<paper::Metrics>> by;
  std::string note;
};

/// The shielded DT's fallback steps by the verdict's reason (% of all steps of the level), as
/// CSV rows "Fallback: <reason> (%)" and one Markdown line per level: which check rejects.
void emit_reasons(Out& o, const std::string& study, const std::string& variant,
                  const std::vector<LevelResult>& levels) {
  std::string md;
  for (const auto& L : levels) {
    const auto it = L.by.find(paper::Controller::dt_shield);
    if (it == L.by.end() || it->second.empty()) continue;
    std::array<std::uint64_t, kReasonCount> n{};
    std::uint64_t steps = 0;
    for (const auto& m : it->second) {
      steps += static_cast<std::uint64_t>(m.steps);
      for (std::size_t r = 0; r < kReasonCount; ++r) n[r] += m.fallback_by_reason[r];
    }
    if (steps == 0) continue;
    std::string list;
    for (const auto& [rn, k] : paper::nonzero_reasons(n)) {
      const double pct = 100.0 * static_cast<double>(k) / static_cast<double>(steps);
      o.row(study, variant, L.level, paper::controller_name(paper::Controller::dt_shield),
            "Fallback: " + rn + " (%)", pct, NAN, static_cast<Index>(it->second.size()), L.note);
      list += (list.empty() ? "" : ", ") + rn + " " + fmt("%.2f", pct) + " %";
    }
    md += "| " + L.level + " | " + (list.empty() ? std::string("none") : list) + " |\n";
  }
  if (md.empty()) return;
  o.md +=
      "DT + shield fallback steps by reason (% of all steps):\n\n| level | reasons |\n|---|---|\n" +
      md + "\n";
}

void emit(Out& o, const std::string& study, const std::string& variant,
          const std::vector<LevelResult>& levels, const std::vector<paper::Controller>& ctls,
          const std::string& level_head) {
  std::string head = "| " + level_head;
  std::string sep = "|---";
  for (auto c : ctls) {
    const std::string n = paper::controller_name(c);
    head += " | " + n + " nadir (Hz) | " + n + " ACE integral (MW·s)";
    sep += "|---|---";
    if (c == paper::Controller::dt_shield) {
      head += " | " + n + " intervention (%)";
      sep += "|---";
    }
  }
  o.md += head + " |\n" + sep + "|\n";
  for (const auto& L : levels) {
    std::string line = "| " + L.level;
    for (auto c : ctls) {
      const auto it = L.by.find(c);
      const std::string cn = paper::controller_name(c);
      if (it == L.by.end() || it->second.empty()) {
        line += " | " + (L.note.empty() ? std::string("not run") : L.note) + " | –";
        if (c == paper::Controller::dt_shield) line += " | –";
        o.row(study, variant, L.level, cn, "ACE integral (MW·s)", NAN, NAN, 0,
              L.note.empty() ? "not run" : L.note);
        continue;
      }
      const auto& v = it->second;
      const auto nad = paper::over(v, [](const auto& m) { return m.nadir_hz; });
      const auto ace = paper::over(v, [](const auto& m) { return m.ace_mw_s; });
      const auto iv = paper::over(v, [](const auto& m) { return 100.0 * m.intervention; });
      const auto cvu = paper::over(v, [](const auto& m) { return 100.0 * m.cvu; });
      const auto twin = paper::over(v, [](const auto& m) { return 100.0 * m.twin; });
      const auto en = paper::over(v, [](const auto& m) { return m.energy_hz2_s; });
      const auto rocof = paper::over(v, [](const auto& m) { return m.rocof_hz_s; });
      int fails = 0;
      for (const auto& m : v) fails += m.plant_failures;
      line += " | " + pm(nad, "%.4f") + " | " + pm(ace, "%.0f");
      if (c == paper::Controller::dt_shield) line += " | " + pm(iv, "%.2f");
      o.row(study, variant, L.level, cn, "Freq. nadir (Hz)", nad.mean, nad.std, nad.n, L.note);
      o.row(study, variant, L.level, cn, "ACE integral (MW·s)", ace.mean, ace.std, ace.n, L.note);
      o.row(study, variant, L.level, cn, "Spectral energy 0.1-2 Hz (Hz²·s)", en.mean, en.std, en.n,
            L.note);
      o.row(study, variant, L.level, cn, "Max ROCOF, absolute (Hz/s)", rocof.mean, rocof.std,
            rocof.n, L.note);
      o.row(study, variant, L.level, cn, "Plant solver failures (steps)", fails, 0,
            static_cast<Index>(v.size()), L.note);
      if (c == paper::Controller::dt_shield) {
        o.row(study, variant, L.level, cn, "Intervention rate (%)", iv.mean, iv.std, iv.n, L.note);
        o.row(study, variant, L.level, cn, "CVU reject rate (%)", cvu.mean, cvu.std, cvu.n, L.note);
        o.row(study, variant, L.level, cn, "Twin reject rate (%)", twin.mean, twin.std, twin.n,
              L.note);
      }
    }
    o.md += line + " |\n";
  }
  o.md += "\n";
  emit_reasons(o, study, variant, levels);
}

/// What every study shares: the arguments, the shipped model, the clock and the level runner.
struct Ctx {
  const Args& a;
  std::shared_ptr<const dt::Weights> weights;
  Index trained_k = 0;
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  const std::vector<paper::Controller> all3 = {paper::Controller::pid, paper::Controller::dt,
                                               paper::Controller::dt_shield};
  const npcc::DtSettings dts{};

  double elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  /// The protocol episodes of the run, each a.steps long.
  std::vector<eval::EpisodeSpec> subset(const power::Network& net) const {
    auto eps = paper::protocol_subset(net, a.episodes);
    for (auto& ep : eps) ep.steps = a.steps;
    return eps;
  }
  /// Every (episode, controller) of one level, run on a.jobs threads; the order of L.by's
  /// vectors is the episode order whatever a.jobs is.
  void run_level(const power::Npcc140PlantConfig& cfg, const std::vector<eval::EpisodeSpec>& eps,
                 const std::vector<paper::Controller>& ctls, const npcc::DtSettings& s,
                 LevelResult& L, const std::string& tag, double dt_s = 0.1,
                 const std::shared_ptr<const dt::Weights>& w = nullptr) const {
    std::vector<paper::Cell> cells;
    for (const auto& ep : eps)
      for (paper::Controller c : ctls)
        cells.push_back({cfg, ep, c, w ? w : weights, s, dt_s,
                         tag + " " + ep.name + " " + paper::controller_name(c)});
    auto progress = [&](std::size_t done, std::size_t total, const std::string& what) {
      std::fprintf(stderr, "\r  [%5.0f s] %3zu/%-3zu %-60s", elapsed(), done, total, what.c_str());
    };
    const auto m = paper::run_cells(cells, a.jobs, progress);
    for (std::size_t i = 0; i < cells.size(); ++i) L.by[cells[i].controller].push_back(m[i]);
  }
};

/// Inertia level: 0, 15, 30, 50 % of the machines at low inertia.
void study_inertia(Ctx& x, Out& o, const std::string& variant,
                   const power::Npcc140PlantConfig& base) {
  o.md +=
      "### Inertia level (share of the 48 machines, largest rating first, with H <- max(0.1 "
      "H, 0.05 s))\n\n";
  std::vector<LevelResult> levels;
  std::string hs = "| level | H_sys all machines (s) | H_sys GENROU (s) |\n|---|---|---|\n";
  for (const double lvl : {0.0, 0.15, 0.30, 0.50}) {
    power::Npcc140PlantConfig cfg = base;
    cfg.low_inertia_level = lvl;
    LevelResult L;
    char name[16];
    std::snprintf(name, sizeof name, "%.0f%%", 100 * lvl);
    L.level = name;
    power::Npcc140Plant probe(cfg);
    const auto& in = probe.inertia_after();
    o.row("inertia", variant, L.level, "-", "H_sys all (s)", in.h_sys_all_s, 0, 1);
    o.row("inertia", variant, L.level, "-", "H_sys GENROU (s)", in.h_sys_genrou_s, 0, 1);
    hs += "| " + L.level + " | " + fmt("%.2f", in.h_sys_all_s) + " | " +
          fmt("%.2f", in.h_sys_genrou_s) + " |\n";
    x.run_level(cfg, x.subset(probe.network()), x.all3, x.dts, L, variant + " inertia " + L.level);
    levels.push_back(std::move(L));
  }
  o.md += hs + "\n";
  emit(o, "inertia", variant, levels, x.all3, "inertia reduction");
}

/// Load level: every load and dispatch scaled 0.8 ... 1.2.
void study_load(Ctx& x, Out& o, const std::string& variant, const power::Npcc140PlantConfig& base) {
  o.md += "### Load level (every load and dispatch scaled before the power flow)\n\n";
  std::vector<LevelResult> levels;
  for (const double ls : {0.8, 0.9, 1.0, 1.1, 1.2}) {
    power::Npcc140PlantConfig cfg = base;
    cfg.load_scale = ls;
    LevelResult L;
    L.level = fmt("%.1fx", ls);
    try {
      power::Npcc140Plant probe(cfg);
      x.run_level(cfg, x.subset(probe.network()), x.all3, x.dts, L, variant + " load " + L.level);
    } catch (const std::exception& e) {
      L.by.clear();
      L.note = std::string("plant set-up failed: ") + e.what();
    }
    levels.push_back(std::move(L));
  }
  emit(o, "load", variant, levels, x.all3, "load scale");
}

/// Context K: the trained model with a shorter (or longer) window.
void study_context(Ctx& x, Out& o, const std::string& variant,
                   const power::Npcc140PlantConfig& base) {
  const Args& a = x.a;
  using C = paper::Controller;
  o.md += "### Context K (the K = " + std::to_string(x.trained_k) +
          " model evaluated with a shorter/longer window; no retraining)\n\n";
  std::vector<LevelResult> levels;
  std::vector<Index> ks = {8, 16, 32};
  if (a.full) ks.push_back(64);
  power::Npcc140Plant probe(base);
  const auto eps = x.subset(probe.network());
  for (const Index k : ks) {
    LevelResult L;
    L.level = std::to_string(k);
    npcc::DtSettings s = x.dts;
    s.context = k;
    x.run_level(base, eps, {C::dt, C::dt_shield}, s, L, variant + " K " + L.level);
    levels.push_back(std::move(L));
  }
  if (!a.full) {
    LevelResult L;
    L.level = "64";
    L.note = "not run (--full)";
    levels.push_back(std::move(L));
  }
  emit(o, "context", variant, levels, {C::dt, C::dt_shield}, "K");
}

/// Control step Δt: one checkpoint at 0.05 ... 1.0 s (--full).
void study_dt(Ctx& x, Out& o, const std::string& variant, const power::Npcc140PlantConfig& base) {
  const Args& a = x.a;
  using C = paper::Controller;
  o.md +=
      "### Control step Δt (one checkpoint, trained at 0.1 s, evaluated at each step; "
      "ramp budget 300 MW per step)\n\n";
  std::vector<LevelResult> levels;
  // The paper swept Δt with an independently retrained checkpoint; ours when trained
  // (retrain_commands.sh), else the shipped model.
  // Loaded (and probed) only when the sweep runs (--full).
  const std::string sweep_ckpt = a.out + "/retrain/dt_sweep/model.safetensors";
  const auto sweep_w =
      a.full && std::filesystem::exists(sweep_ckpt) ? npcc::load_dt_weights(sweep_ckpt) : x.weights;
  if (a.full)
    o.md += std::string("Checkpoint: ") +
            (sweep_w == x.weights ? "the shipped model (no `" + sweep_ckpt + "` yet)"
                                  : "`" + sweep_ckpt + "`: " + checkpoint_summary(sweep_ckpt)) +
            ".\n\n";
  for (const double step : {0.05, 0.1, 0.2, 0.5, 1.0}) {
    LevelResult L;
    L.level = fmt("%.2f s", step);
    if (!a.full) {
      L.note = "not run (--full)";
    } else {
      power::Npcc140PlantConfig cfg = base;
      cfg.control_period_s = step;
      power::Npcc140Plant probe(cfg);
      auto eps = x.subset(probe.network());
      for (auto& ep : eps) ep.steps = static_cast<int>(std::lround(a.steps * 0.1 / step));
      x.run_level(cfg, eps, {C::pid, C::dt_shield}, x.dts, L, variant + " dt " + L.level, step,
                  sweep_w);
    }
    levels.push_back(std::move(L));
  }
  emit(o, "dt", variant, levels, {C::pid, C::dt_shield}, "Δt");
}

/// Data fraction: one retrained checkpoint per fraction, where trained.
void study_fraction(Ctx& x, Out& o, const std::string& variant,
                    const power::Npcc140PlantConfig& base) {
  const Args& a = x.a;
  using C = paper::Controller;
  o.md += "### Data fraction (one DT retrained per fraction)\n\n";
  std::vector<LevelResult> levels;
  std::string cards;
  for (const int pct : {10, 25, 50, 75, 100}) {
    LevelResult L;
    L.level = std::to_string(pct) + "%";
    const std::string ckpt =
        a.out + "/retrain/fraction_" + std::to_string(pct) + "/model.safetensors";
    if (!std::filesystem::exists(ckpt)) {
      L.note = "not run (needs retraining: " + a.out + "/retrain_commands.sh)";
    } else {
      const auto w = npcc::load_dt_weights(ckpt);
      power::Npcc140Plant probe(base);
      x.run_level(base, x.subset(probe.network()), {C::dt_shield}, x.dts, L,
                  variant + " fraction " + L.level, 0.1, w);
      L.note = "checkpoint " + ckpt;
      cards += "| " + L.level + " | " + checkpoint_summary(ckpt) + " |\n";
    }
    levels.push_back(std::move(L));
  }
  if (!cards.empty())
    o.md +=
        "Checkpoints (equal wall-clock budget each):\n\n| data fraction | training "
        "|\n|---|---|\n" +
        cards + "\n";
  emit(o, "fraction", variant, levels, {C::dt_shield}, "data fraction");
}

/// The retraining the fraction study needs (and the paper's separately trained Δt checkpoint),
/// written to DIR/retrain_commands.sh (and printed with --full); returns the script.
std::string write_retrain_commands(const Args& a) {
  // The retraining the fraction study needs (and the paper's separately trained Δt checkpoint).
  // The 12 h set of docs/dataset.md#episodes with the shipped model's OU noise
  // (models/dt/train.sh: --ou-kappa
  // 0.005), and the shipped delta model's optimiser settings. Every checkpoint gets the same
  // wall-clock budget, so the fractions differ in data, not in training time.
  const std::string data =
      "${GRIDSHIELD_RETRAIN_DATASET:-" + a.out + "/retrain/npcc_12h_k0.005.h5}";
  const std::string common =
      " --threads 2 --batch 64 --max-steps 100 --val-max 1024 --warmup 50 --max-minutes \"$M\" "
      "--patience 5";
  std::string sh =
      "#!/usr/bin/env bash\n# Retraining for the data-fraction and control-step "
      "(docs/evaluation.md#ablations) "
      "ablations (written by\n"
      "# paper/ablations; run from the repository root). Each checkpoint trains for at most $M "
      "minutes\n"
      "# (GRIDSHIELD_RETRAIN_MINUTES, default 44 as the shipped model): about 4.5 h on 2 cores "
      "in all.\n"
      "# A checkpoint already trained is kept; delete its folder to retrain it.\nset -euo "
      "pipefail\n"
      "B=${GRIDSHIELD_BUILD_DIR:-build}\nD=" +
      data +
      "\nM=${GRIDSHIELD_RETRAIN_MINUTES:-44}\n"
      "mkdir -p \"$(dirname \"$D\")\"\n"
      "[ -f \"$D\" ] || $B/bin/gen_dataset --hours 12 --seed 42 --ou-kappa 0.005 --out \"$D\"\n";
  for (const int pct : {10, 25, 50, 75, 100}) {
    char b[64];
    std::snprintf(b, sizeof b, "%.2f", pct / 100.0);
    const std::string dir = a.out + "/retrain/fraction_" + std::to_string(pct);
    sh += "[ -f " + dir + "/model.safetensors ] || $B/bin/train_dt --data \"$D\" --out " + dir +
          " --fraction " + b + common + " --seed 1\n";
  }
  sh +=
      "# The paper's Δt sweep used one independently retrained checkpoint (batch 256, early "
      "stopping):\n"
      "[ -f " +
      a.out + "/retrain/dt_sweep/model.safetensors ] || $B/bin/train_dt --data \"$D\" --out " +
      a.out +
      "/retrain/dt_sweep --threads 2 --batch 256 --max-steps 25 --val-max 1024 --warmup 12 "
      "--max-minutes \"$M\" --patience 5 --seed 3\n";
  std::ofstream(a.out + "/retrain_commands.sh") << sh;
  std::filesystem::permissions(a.out + "/retrain_commands.sh", std::filesystem::perms::owner_exec,
                               std::filesystem::perm_options::add);
  if (a.full) std::printf("Retraining commands (not run by this program):\n%s\n", sh.c_str());
  return sh;
}

/// Figures: ACE integral vs level (inertia, load), one line per controller and variant.
void figures(const Args& a, Out& o) {
  // Figures: ACE integral vs level (inertia, load), one line per controller and variant.
  for (const char* study : {"inertia", "load"}) {
    if (!has(a.studies, study)) continue;
    const std::string png = a.out + "/ablations_" + study + ".png";
    std::string gp =
        "set terminal pngcairo size 1000,600\nset output '" + png +
        "'\n"
        "set datafile separator ','\nset title 'Ablation: " +
        std::string(study) +
        " level (mean ACE integral over episodes)'\nset ylabel 'ACE integral (MW s)'\n"
        "set style data histograms\nset style histogram cluster gap 1\nset style fill solid 0.8\n"
        "set key outside\nset grid y\n";
    const std::string csv = a.out + "/ablations.csv";
    gp += "plot ";
    bool first = true;
    for (const char* v : {"as-given", "physical-inertia"})
      for (const char* c : {"PID", "DT", "DT + shield"}) {
        if (!has(a.variants, v)) continue;
        gp += std::string(first ? "" : ", ") + "'< grep \"^" + study + "," + v + ",.*," + c +
              ",.ACE integral\" " + csv + "' using 6:xtic(3) title '" + v + " " + c + "'";
        first = false;
      }
    gp += "\n";
    if (paper::gnuplot(a.out, "ablations_" + std::string(study), gp))
      o.md += "\n![" + std::string(study) + "](ablations_" + study + ".png)\n";
  }
}

/// The head of ablations.md: the model, the episodes and what the cells hold.
void header(const Args& a, Index trained_k, Out& o) {
  o.md = "# Ablations (docs/evaluation.md#ablations)\n\n";
  char b[512];
  std::snprintf(
      b, sizeof b,
      "Model `%s` (trained context K = %ld). %d episode(s) of docs/evaluation.md#protocol per cell "
      "(seed 31415; 1 = random-00, N >= 2 = the first N-2 random + both stress "
      "episodes), %d steps of 0.1 s (the Δt study: the same duration). Mean ± std over "
      "episodes. "
      "Intervention = share of steps where the PID fallback acted.\n\n",
      a.model.c_str(), static_cast<long>(trained_k), a.episodes, a.steps);
  o.md += b;
  power::Npcc140Plant probe0{power::Npcc140PlantConfig{}};
  o.md += "Episodes (eval::describe):\n\n```\n" +
          eval::describe(probe0.network(), paper::protocol_subset(probe0.network(), a.episodes)) +
          "```\n\n";
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  paper::Cli cli("ablations", kAbout);
  cli.out(a.out)
      .model(a.model)
      .quick(a.quick, "1 episode (random-00) of 200 steps; dt and fraction rows 'not run'")
      .flag("--full", a.full, "22 episodes, K = 64 too, the dt sweep, retraining commands")
      .option("--episodes", a.episodes, "N",
              "1: random-00; N >= 2: the first N-2 random + both stress episodes", 1, 22)
      .option("--steps", a.steps, "N", "control steps of 0.1 s per episode (--quick: 200)", 10)
      .option("--studies", a.studies, "LIST", "comma-separated subset of the default")
      .jobs(a.jobs, "episodes run in parallel")
      .option("--variants", a.variants, "LIST", "comma-separated subset of the default")
      .option("--low-inertia", a.low_inertia, "L", "low-inertia level outside the inertia study")
      .epilog(
          "  Writes DIR/ablations.md, DIR/ablations.csv "
          "(study,variant,level,controller,metric,mean,std,n,note),\n"
          "  DIR/ablations_inertia.png, DIR/ablations_load.png (gnuplot) and "
          "DIR/retrain_commands.sh.");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  if (a.quick && a.full) return cli.error("--quick and --full exclude each other");
  if (a.quick && !cli.given("--episodes")) a.episodes = 1;
  if (a.quick && !cli.given("--steps")) a.steps = 200;
  try {
    a.model = paper::dt_model_path(a.model);
    Ctx x{a, npcc::load_dt_weights(a.model)};
    x.trained_k = x.weights->config().context;
    std::filesystem::create_directories(a.out);
    Out o;
    o.csv.open(a.out + "/ablations.csv");
    o.csv << "study,variant,level,controller,metric,mean,std,n,note\n";
    header(a, x.trained_k, o);
    for (const bool physical : {false, true}) {
      const std::string variant = physical ? "physical-inertia" : "as-given";
      if (!has(a.variants, variant)) continue;
      power::Npcc140PlantConfig base;
      base.physical_equivalents = physical;
      base.low_inertia_level = a.low_inertia;
      o.md += "## " + variant + " data\n\n";
      if (has(a.studies, "inertia")) study_inertia(x, o, variant, base);
      if (has(a.studies, "load")) study_load(x, o, variant, base);
      if (has(a.studies, "context")) study_context(x, o, variant, base);
      if (has(a.studies, "dt")) study_dt(x, o, variant, base);
      if (has(a.studies, "fraction")) study_fraction(x, o, variant, base);
    }
    std::fprintf(stderr, "\n");
    write_retrain_commands(a);  // and prints them with --full
    o.md += "Retraining commands for the data-fraction study: `" + a.out + "/retrain_commands.sh`" +
            (a.full ? " (printed above by --full)" : "") + ".\n";
    char tb[96];
    std::snprintf(tb, sizeof tb, "\nWall time %.0f s.\n", x.elapsed());
    o.md += tb;
    figures(a, o);
    std::ofstream(a.out + "/ablations.md") << o.md;
    std::fputs(o.md.c_str(), stdout);
    std::printf("wrote %s/{ablations.md, ablations.csv, retrain_commands.sh}\n", a.out.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "\nablations: %s\n", e.what());
    return 1;
  }
  return 0;
}
