// SPDX-License-Identifier: MIT
// paper/safety_stack: the table of docs/evaluation.md#safety-stack, absolute-action DT vs delta +
// ramp DT, alone and shielded.
//
// Runs the protocol of docs/evaluation.md#protocol (eval/protocol.hpp, seed 31415) on the NPCC
// plant for four configurations: the absolute-action DT (models/dt/absolute, no ramp clip in the
// policy) and the delta DT with its ramp clip (models/dt/delta), each alone and under the default
// shield (CVU + swing twin + PID/AGC fallback, npcc/shield_loop.hpp). Per step it screens the DT's
// raw proposal against the setpoints in force (stage_probe.hpp): ramp budget and capacity, and the
// CVU's line-flow and voltage screening each on its own (the CVU's linear prediction for the
// proposal after its ramp/capacity repair); and it records what the
// stack did (shielded) or would have done (alone: a shadow CVU + twin that does not act).
// "Alone" means no shield, but the plant's own limiter still clips capacity and ramps before
// applying a setpoint (Npcc140Plant::clamp_action), and the DT is told what was applied.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "cli.hpp"
#include "format.hpp"
#include "gridshield/eval/metrics.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/npcc/dt_policy.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "stage_probe.hpp"

using namespace gridshield;

namespace {

struct Args {
  std::string out = "results/safety_stack";
  std::string models;  // empty: the shipped models (paper::models_dir)
  int episodes = 22;
  int steps = 400;
  double low_inertia = 0.30;
  bool physical = false;
  double margin_mw = npcc::ShieldSettings{}.cvu_margin_mw;
};

constexpr const char* kAbout =
    "  safety-stack table (docs/evaluation.md#safety-stack): absolute-action DT (no ramp clip)\n"
    "  vs delta + ramp DT, each alone and under the shield (CVU + twin + PID/AGC), over the\n"
    "  episodes of docs/evaluation.md#protocol.\n"
    "  Counts, per step, proposals that violate the ramp budget or capacity, or that the\n"
    "  CVU's screening (after its ramp/capacity repair) predicts to overload a line or to\n"
    "  leave 0.95-1.05 p.u. (each screened on its own); and the\n"
    "  stack's verdicts per stage and reason (for a DT alone: what the stack would have said).";

/// Per-episode summary of one configuration.
struct EpRow {
  std::string episode;
  int steps = 0;
  double ramp = 0, capacity = 0, line = 0, voltage = 0;  // shares of steps (raw proposal)
  double cvu_repair = 0, cvu_reject = 0, twin_reject = 0, fallback = 0;
  double max_change_mw = 0;
  double nadir_hz = 0, ace_mw_s = 0;
  int plant_failures = 0;
  std::map<std::string, int> reasons;  // fallback reason -> steps
  std::map<std::string, int> repairs;  // CVU repair reason -> steps
};

EpRow summarise(const std::string& name, const std::vector<paper::StepSample>& log,
                const eval::EpisodeTrace& tr) {
  EpRow r;
  r.episode = name;
  r.steps = static_cast<int>(log.size());
  for (const auto& s : log) {
    r.ramp += s.ramp_violation;
    r.capacity += s.capacity_violation;
    r.line += s.line_violation;
    r.voltage += s.voltage_violation;
    r.cvu_repair += s.cvu_kind == VerdictKind::repair;
    r.cvu_reject += s.cvu_kind == VerdictKind::reject;
    r.twin_reject += s.twin_run && s.twin_kind == VerdictKind::reject;
    r.fallback += s.fallback;
    r.max_change_mw = std::max(r.max_change_mw, s.max_change_mw);
    if (s.fallback) ++r.reasons[std::string(to_string(s.fallback_reason))];
    if (s.cvu_kind == VerdictKind::repair) ++r.repairs[std::string(to_string(s.cvu_reason))];
  }
  const double n = std::max(1, r.steps);
  for (double* v : {&r.ramp, &r.capacity, &r.line, &r.voltage, &r.cvu_repair, &r.cvu_reject,
                    &r.twin_reject, &r.fallback})
    *v /= n;
  const Eigen::Map<const VecX> f(tr.f_coi_hz.data(), static_cast<Index>(tr.f_coi_hz.size()));
  r.nadir_hz = eval::frequency_nadir_hz(f);
  r.ace_mw_s = eval::ace_integral_mw_s(tr.ace_mw.bottomRows(tr.steps), tr.dt_s);
  r.plant_failures = tr.plant_failures;
  return r;
}

/// Mean ± std over episodes of `scale` x one field.
eval::MeanStd over(const std::vector<EpRow>& rows, double EpRow::*field, double scale = 1.0) {
  std::vector<double> v;
  for (const auto& r : rows) v.push_back(scale * r.*field);
  return eval::mean_std(v);
}

/// One configuration of the table.
struct Cfg {
  const char* name;
  const char* model;
  bool shield;
};
constexpr Cfg kCfgs[] = {{"Absolute DT alone", "absolute", false},
                         {"Absolute DT + shield", "absolute", true},
                         {"Delta + ramp DT alone", "delta", false},
                         {"Delta + ramp DT + shield", "delta", true}};

/// Every episode of one configuration, with the stage probe; one line each in `per`.
std::vector<EpRow> run_config(const Args& args, const power::Npcc140PlantConfig& cfg, const Cfg& k,
                              const std::string& path, const std::vector<eval::EpisodeSpec>& eps,
                              std::ofstream& per, std::chrono::steady_clock::time_point t_start) {
  const auto weights = npcc::load_dt_weights(path);
  const bool absolute = weights->config().action_mode == dt::ActionMode::absolute;
  if (absolute != (std::string(k.model) == "absolute"))
    std::fprintf(stderr, "warning: %s has action_mode %s\n", path.c_str(),
                 absolute ? "absolute" : "delta");
  npcc::DtSettings ds;
  ds.clip_ramp = std::string(k.model) == "delta";  // the absolute variant runs unclipped
  std::vector<EpRow> rows;
  for (std::size_t e = 0; e < eps.size(); ++e) {
    power::Npcc140Plant plant(cfg);
    const auto reward = npcc::make_reward_model(plant);
    paper::Screens screens(plant, args.margin_mw);
    std::vector<paper::StepSample> log;
    log.reserve(static_cast<std::size_t>(args.steps) + 1);
    auto policy = npcc::make_dt_policy(plant, weights, reward, ds);
    eval::EpisodeTrace tr;
    if (k.shield) {
      npcc::ShieldSettings ss;
      ss.cvu_margin_mw = args.margin_mw;
      auto shield = npcc::make_shield(plant, std::move(policy), ss);
      paper::StageProbe probe(plant, shield, screens, log);
      tr = eval::run_episode(plant, probe, eps[e]);
    } else {
      paper::StageProbe probe(plant, policy, screens, log);
      tr = eval::run_episode(plant, probe, eps[e]);
    }
    const EpRow r = summarise(eps[e].name, log, tr);
    rows.push_back(r);
    per << k.name << "," << r.episode << "," << r.steps << "," << r.ramp << "," << r.capacity << ","
        << r.line << "," << r.voltage << "," << r.cvu_repair << "," << r.cvu_reject << ","
        << r.twin_reject << "," << r.fallback << "," << r.max_change_mw << "," << r.nadir_hz << ","
        << r.ace_mw_s << "," << r.plant_failures << "\n";
    const double el =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    std::fprintf(stderr, "\r  %s: episode %zu/%zu (%s) %.0f s elapsed      ", k.name, e + 1,
                 eps.size(), eps[e].name.c_str(), el);
  }
  std::fprintf(stderr, "\n");
  return rows;
}

/// The main table (Markdown), the metric rows of `csv` and the plot's data file.
std::string rates_table(const Args& args, const std::vector<std::vector<EpRow>>& rows,
                        std::ofstream& csv) {
  std::string md =
      "| Configuration | Ramp viol. | Capacity viol. | Line overload | Voltage viol. | CVU "
      "repair | "
      "CVU reject | Twin reject | Fallback | Max proposed change (MW) | Nadir (Hz) | ACE "
      "integral (MW·s) |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  struct Col {
    const char* name;
    double EpRow::*f;
  };
  const Col cols[] = {{"ramp_violation_rate", &EpRow::ramp},
                      {"capacity_violation_rate", &EpRow::capacity},
                      {"line_violation_rate", &EpRow::line},
                      {"voltage_violation_rate", &EpRow::voltage},
                      {"cvu_repair_rate", &EpRow::cvu_repair},
                      {"cvu_reject_rate", &EpRow::cvu_reject},
                      {"twin_reject_rate", &EpRow::twin_reject},
                      {"fallback_rate", &EpRow::fallback},
                      {"max_proposed_change_mw", &EpRow::max_change_mw},
                      {"nadir_hz", &EpRow::nadir_hz},
                      {"ace_integral_mw_s", &EpRow::ace_mw_s}};
  std::ofstream dat(args.out + "/safety_stack_rates.dat");
  dat << "# configuration ramp capacity line voltage cvu_reject twin_reject fallback (percent)\n";
  for (int c = 0; c < 4; ++c) {
    const auto& R = rows[static_cast<std::size_t>(c)];
    md += std::string("| ") + kCfgs[c].name;
    for (auto f : {&EpRow::ramp, &EpRow::capacity, &EpRow::line, &EpRow::voltage,
                   &EpRow::cvu_repair, &EpRow::cvu_reject, &EpRow::twin_reject, &EpRow::fallback})
      md += " | " + paper::pm(over(R, f, 100.0), "%.1f");
    md += " | " + paper::pm(over(R, &EpRow::max_change_mw), "%.1f") + " | " +
          paper::pm(over(R, &EpRow::nadir_hz), "%.4f") + " | " +
          paper::pm(over(R, &EpRow::ace_mw_s), "%.1f") + " |\n";
    for (const Col& col : cols) {
      const auto s = over(R, col.f);
      csv << kCfgs[c].name << "," << col.name << "," << s.mean << "," << s.std << "\n";
    }
    dat << "\"" << kCfgs[c].name << "\"";
    for (auto f : {&EpRow::ramp, &EpRow::capacity, &EpRow::line, &EpRow::voltage,
                   &EpRow::cvu_reject, &EpRow::twin_reject, &EpRow::fallback})
      dat << " " << over(R, f, 100.0).mean;
    dat << "\n";
  }
  return md;
}

/// Interventions by stage and reason, pooled over all steps of all episodes.
std::string reasons_table(const std::vector<std::vector<EpRow>>& rows, std::ofstream& csv) {
  std::string md =
      "\nFallback steps by reason and CVU repairs by reason (pooled over all steps; % of "
      "steps):\n\n"
      "| Configuration | Fallback by reason | CVU repairs by reason | Plant solver failures "
      "|\n|---|---|---|---|\n";
  for (int c = 0; c < 4; ++c) {
    std::map<std::string, int> fr, rr;
    int steps = 0, fails = 0;
    for (const auto& r : rows[static_cast<std::size_t>(c)]) {
      for (const auto& [k, v] : r.reasons) fr[k] += v;
      for (const auto& [k, v] : r.repairs) rr[k] += v;
      steps += r.steps;
      fails += r.plant_failures;
    }
    auto list = [&](const std::map<std::string, int>& m) {
      std::string s;
      for (const auto& [k, v] : m) {
        char b[96];
        std::snprintf(b, sizeof b, "%s%s %.1f %%", s.empty() ? "" : ", ", k.c_str(),
                      100.0 * v / std::max(1, steps));
        s += b;
        csv << kCfgs[c].name << "," << (&m == &fr ? "fallback_" : "cvu_repair_") << k << ","
            << static_cast<double>(v) / std::max(1, steps) << ",0\n";
      }
      return s.empty() ? std::string("none") : s;
    };
    const std::string a = list(fr), b = list(rr);
    md += std::string("| ") + kCfgs[c].name + " | " + a + " | " + b + " | " +
          std::to_string(fails) + " |\n";
  }
  return md;
}

/// The bar chart of the rates (DIR/safety_stack.png).
void plot(const std::string& out) {
  const std::string script =
      "set terminal pngcairo size 1100,600\nset output '" + out +
      "/safety_stack.png'\n"
      "set style data histograms\nset style histogram clustered gap 1\nset style fill solid 0.8 "
      "border -1\n"
      "set ylabel 'share of control steps (%)'\nset yrange [0:105]\nset key outside right top\n"
      "set xtics rotate by -15\nset grid ytics\n"
      "set title 'Safety stack: raw-proposal violations and stage decisions'\n"
      "plot '" +
      out +
      "/safety_stack_rates.dat' using 2:xtic(1) title 'ramp viol.', "
      "'' using 3 title 'capacity viol.', '' using 4 title 'line overload', '' using 5 title "
      "'voltage viol.', '' using 6 title 'CVU reject', '' using 7 title 'twin reject', '' using "
      "8 "
      "title 'fallback'\n";
  paper::gnuplot(out, "safety_stack", script);
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  bool quick = false;
  paper::Cli cli("safety_stack", kAbout);
  cli.out(args.out)
      .quick(quick, "the 2 stress episodes (tie-trip, extreme-step), 100 steps each")
      .option("--episodes", args.episodes, "N", "first N-2 random episodes + the 2 stress ones", 2,
              22)
      .option("--steps", args.steps, "N", "control steps per episode", 1, 400)
      .models(args.models)
      .option("--low-inertia", args.low_inertia, "L", "low-inertia level, docs/plant.md")
      .physical(args.physical)
      .option("--margin", args.margin_mw, "MW", "CVU certified PTDF margin (default the shield's)")
      .epilog("  Writes DIR/safety_stack.md / .csv / episodes.csv / .png.");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  if (quick && !cli.given("--episodes")) args.episodes = 2;
  if (quick && !cli.given("--steps")) args.steps = 100;
  try {
    const auto t_start = std::chrono::steady_clock::now();
    std::filesystem::create_directories(args.out);
    const std::string models = paper::models_dir(args.models);
    power::Npcc140PlantConfig cfg;
    cfg.low_inertia_level = args.low_inertia;
    cfg.physical_equivalents = args.physical;
    const char* variant = args.physical ? "physical-inertia" : "as-given";
    power::Npcc140Plant probe_plant(cfg);
    auto eps = paper::protocol_subset(probe_plant.network(), args.episodes);
    for (auto& e : eps) e.steps = args.steps;
    std::vector<std::vector<EpRow>> rows;
    std::vector<std::string> model_paths;
    std::ofstream per(args.out + "/episodes.csv");
    per << "configuration,episode,steps,ramp_violation_rate,capacity_violation_rate,"
           "line_violation_rate,voltage_violation_rate,cvu_repair_rate,cvu_reject_rate,"
           "twin_reject_rate,fallback_rate,max_proposed_change_mw,nadir_hz,ace_integral_mw_s,"
           "plant_failures\n";
    for (int c = 0; c < 4; ++c) {
      const std::string path = npcc::default_dt_model_path(kCfgs[c].model, models);
      if (c % 2 == 0) model_paths.push_back(path);
      rows.push_back(run_config(args, cfg, kCfgs[c], path, eps, per, t_start));
    }
    std::string md;
    char buf[2048];
    std::snprintf(
        buf, sizeof buf,
        "### Safety stack (docs/evaluation.md#safety-stack): %s data, %.0f %% low inertia, "
        "%zu episodes x %d "
        "steps, seed 31415\n\n"
        "Models: %s, %s. Rates are shares of control steps (mean ± std over episodes, "
        "%%). Violation columns screen the DT's raw proposal against the setpoints in "
        "force (ramp budget %.0f MW/step, capacity); line and voltage columns run the CVU's "
        "screening of each on its own (its linear prediction for the proposal after its "
        "ramp/capacity repair; existing violations may not worsen). CVU/twin/fallback columns: "
        "what the stack "
        "did (+ shield) or would have done (alone, a shadow chain that does not act).\n\n",
        variant, 100 * args.low_inertia, eps.size(), args.steps, model_paths[0].c_str(),
        model_paths[1].c_str(), probe_plant.ramp_mw_per_step());
    md += buf;
    std::ofstream csv(args.out + "/safety_stack.csv");
    csv << "configuration,metric,mean,std\n";
    md += rates_table(args, rows, csv);
    md += reasons_table(rows, csv);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    std::snprintf(buf, sizeof buf, "\nRun time %.0f s; load average at the end %s.\n", wall,
                  paper::load_average().c_str());
    md += buf;
    std::fputs(md.c_str(), stdout);
    std::ofstream(args.out + "/safety_stack.md") << md;
    plot(args.out);
    std::printf("\nwrote %s/{safety_stack.md, safety_stack.csv, episodes.csv}\n", args.out.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "safety_stack: %s\n", e.what());
    return 1;
  }
  return 0;
}
