// SPDX-License-Identifier: MIT
// paper/n1_closed_loop (docs/evaluation.md#n-1, closed loop): each N-1 outage applied mid-episode
// on the NPCC plant under the shielded DT and under PID/AGC; frequency nadir and intervention rate
// per outage.
//
// Outage list as paper/n1_static: the N branches with the largest base-case |P| (larger end) and
// the N units with the largest p_max_mw (ties: raw order). Each episode: the plant from the
// power flow, the outage at --t-out (default 10 s), no other disturbance, --steps control steps.
// When the outage happens, the certified CVU is re-linearised at the live post-outage plant
// (npcc::CvuRefresher, docs/verifiers.md#refresh). If that model cannot be formed (an islanded
// network) the CVU keeps the pre-outage model (column "CVU model"), which is what an operator
// without a converged state estimate would have. The column "post-outage PF" says whether the
// static power flow of the outage (re-solved from the base case as power::run_contingency does,
// a tripped unit's MW shared pro rata p_max_mw) converges.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "cli.hpp"
#include "gridshield/power/contingency.hpp"
#include "gridshield/power/ptdf.hpp"
#include "n1_outages.hpp"
#include "paper_eval.hpp"

using namespace gridshield;

namespace {

constexpr const char* kAbout =
    "  Closed-loop N-1 of the NPCC plant: the N most loaded branches and the N largest units\n"
    "  (as paper/n1_static), each tripped at t = S of an episode of --steps control steps of\n"
    "  0.1 s with no other disturbance; shielded DT and PID/AGC. After the trip the CVU is\n"
    "  re-linearised at the live post-outage plant.";

struct Args {
  std::string out = "results/n1_closed_loop", model, variants = "as-given,physical-inertia";
  int top = 20, steps = 400;
  double t_out = 10.0;
  bool quick = false;
  int jobs = paper::default_jobs();
};

/// The shield, its certified CVU and modal screen kept at the live plant by a ShieldRefresher (the
/// refresh allocates: this harness wrapper is not a real-time controller).
template <class Shield>
class RefreshingShield {
 public:
  using Observation = VecX;
  using Action = VecX;
  RefreshingShield(Shield s, const power::Npcc140Plant& plant)
      : shield_(std::move(s)), plant_(&plant), refresher_(plant, npcc::ShieldSettings{}) {}
  ActStatus act(const Observation& obs, Action& out) noexcept {
    try {
      refreshed_ = refresher_.maybe_refresh(shield_, *plant_) || refreshed_;
    } catch (...) {
    }
    return shield_.act(obs, out);
  }
  void reset() noexcept { shield_.reset(); }
  const auto& record() const noexcept { return shield_.record(); }
  bool refreshed() const noexcept { return refreshed_; }

 private:
  Shield shield_;
  const power::Npcc140Plant* plant_;
  npcc::ShieldRefresher refresher_;
  bool refreshed_ = false;
};

/// Whether the post-outage static AC power flow from the plant's base solution converges.
bool post_outage_flow_converges(const power::Npcc140Plant& plant, const power::Contingency& c) {
  const auto& net = plant.network();
  power::PowerFlowData d = plant.power_flow();
  if (c.kind == power::Contingency::Kind::branch) {
    d.branch_in_service[static_cast<std::size_t>(c.index)] = 0;
  } else {
    d.gen_in_service[static_cast<std::size_t>(c.index)] = 0;
    const double lost = d.gen_p_mw[c.index];
    double cap = 0.0;
    for (std::size_t k = 0; k < net.generators.size(); ++k)
      if (d.gen_in_service[k]) cap += net.generators[k].p_max_mw;
    for (std::size_t k = 0; k < net.generators.size(); ++k)
      if (d.gen_in_service[k])
        d.gen_p_set_mw[static_cast<Index>(k)] += lost * net.generators[k].p_max_mw / cap;
  }
  return power::solve_power_flow(net, d).converged;
}

struct Row {
  int rank;
  power::Contingency c;
  double base_mw;
  bool static_ok;
  paper::Metrics pid, dts;
  bool refreshed;
};

/// One outage under PID/AGC and under the shielded DT (post-outage CVU model at the trip).
Row run_outage(const Args& a, const power::Npcc140PlantConfig& cfg,
               const std::shared_ptr<const dt::Weights>& weights, const paper::N1Outage& o,
               int rank) {
  const auto& c = o.c;
  eval::EpisodeSpec spec;
  spec.name = c.label;
  spec.steps = a.steps;
  power::dynamics::Event e;
  e.t_s = a.t_out;
  e.kind = c.kind == power::Contingency::Kind::branch ? power::dynamics::EventKind::branch_trip
                                                      : power::dynamics::EventKind::unit_trip;
  e.index = c.index;
  spec.events.push_back(e);
  Row r{rank, c, o.base_mw, false, {}, {}, false};
  {
    power::Npcc140Plant plant(cfg);
    auto pid = npcc::make_fallback(plant);
    r.pid = paper::measure(eval::run_episode(plant, pid, spec), plant, false);
  }
  {
    power::Npcc140Plant plant(cfg);
    r.static_ok = post_outage_flow_converges(plant, c);
    const auto reward = npcc::make_reward_model(plant);
    auto shield = npcc::make_shield(plant, npcc::make_dt_policy(plant, weights, reward));
    RefreshingShield<decltype(shield)> ctl(std::move(shield), plant);
    r.dts = paper::measure(eval::run_episode(plant, ctl, spec), plant, true);
    r.refreshed = ctl.refreshed();
  }
  return r;
}

/// The rows of one variant: the Markdown table and summary, CSV lines and the plot's data.
std::string variant_tables(const std::string& variant, const std::vector<Row>& rows,
                           std::ofstream& csv, std::string& gp_data) {
  char buf[700];
  std::string md = "## " + variant + " data\n\n";
  md +=
      "| # | outage | base MW | post-outage PF | PID nadir (Hz) | DT + shield nadir (Hz) | DT "
      "+ shield "
      "intervention (%) | CVU rejects (%) | twin rejects (%) | CVU model | plant failures PID "
      "/ DT |\n";
  md += "|---|---|---|---|---|---|---|---|---|---|---|\n";
  int n_branch = 0, n_branch_ok = 0, n_unit = 0, n_unit_ok = 0;
  double worst_pid = 1e9, worst_dt = 1e9, iv_sum = 0, iv_min = 1e9, iv_max = -1;
  for (const auto& r : rows) {
    const bool is_branch = r.c.kind == power::Contingency::Kind::branch;
    (is_branch ? n_branch : n_unit)++;
    if (r.static_ok) (is_branch ? n_branch_ok : n_unit_ok)++;
    worst_pid = std::min(worst_pid, r.pid.nadir_hz);
    worst_dt = std::min(worst_dt, r.dts.nadir_hz);
    iv_sum += r.dts.intervention;
    iv_min = std::min(iv_min, r.dts.intervention);
    iv_max = std::max(iv_max, r.dts.intervention);
    std::snprintf(buf, sizeof buf,
                  "| %d | %s | %.0f | %s | %.5f | %.5f | %.2f | %.2f | %.2f | %s | %d / %d |\n",
                  r.rank, r.c.label.c_str(), r.base_mw, r.static_ok ? "solved" : "no solution",
                  r.pid.nadir_hz, r.dts.nadir_hz, 100 * r.dts.intervention, 100 * r.dts.cvu,
                  100 * r.dts.twin, r.refreshed ? "post" : "pre", r.pid.plant_failures,
                  r.dts.plant_failures);
    md += buf;
    for (int k = 0; k < 2; ++k) {
      const paper::Metrics& m = k == 0 ? r.pid : r.dts;
      std::snprintf(buf, sizeof buf,
                    "%s,%d,%s,%ld,\"%s\",%.3f,%d,%s,%.6f,%.6f,%.6g,%.6g,%.6f,%.6f,%.6f,%d,%d,%d\n",
                    variant.c_str(), r.rank, is_branch ? "branch" : "unit",
                    static_cast<long>(r.c.index), r.c.label.c_str(), r.base_mw, r.static_ok ? 1 : 0,
                    k == 0 ? "PID" : "DT + shield", m.nadir_hz, m.peak_hz, m.ace_mw_s, m.rocof_hz_s,
                    m.intervention, m.cvu, m.twin, m.plant_failures, m.steps,
                    k == 1 && r.refreshed ? 1 : 0);
      csv << buf;
    }
    std::snprintf(buf, sizeof buf, "\"%s %s\" %.6f %.6f %.4f\n", variant == "as-given" ? "A" : "P",
                  r.c.label.c_str(), 1000.0 * (60.0 - r.pid.nadir_hz),
                  1000.0 * (60.0 - r.dts.nadir_hz), 100.0 * r.dts.intervention);
    gp_data += buf;
  }
  std::snprintf(buf, sizeof buf,
                "\n%d branch outages (%d with a post-outage AC solution), %d unit outages (%d "
                "solved). Worst nadir: "
                "PID %.5f Hz, shielded DT %.5f Hz. Shielded-DT intervention rate %.2f–%.2f %% "
                "(mean %.2f %%).\n\n",
                n_branch, n_branch_ok, n_unit, n_unit_ok, worst_pid, worst_dt, 100 * iv_min,
                100 * iv_max,
                100 * iv_sum / static_cast<double>(std::max<std::size_t>(1, rows.size())));
  md += buf;
  return md;
}

/// Every outage of one variant on a.jobs threads (each its own plants); rows keep list order.
std::string run_variant(const Args& a, const std::shared_ptr<const dt::Weights>& weights,
                        bool physical, std::ofstream& csv, std::string& gp_data,
                        const std::function<double()>& elapsed) {
  const std::string variant = physical ? "physical-inertia" : "as-given";
  power::Npcc140PlantConfig cfg;
  cfg.physical_equivalents = physical;
  cfg.low_inertia_level = 0.30;
  power::Npcc140Plant probe(cfg);
  const auto list = paper::n1_outages(probe.network(), probe.power_flow(), a.top);
  std::vector<Row> rows(list.size());
  paper::parallel_for(
      list.size(), a.jobs,
      [&](std::size_t i) {
        rows[i] = run_outage(a, cfg, weights, list[i], static_cast<int>(i + 1));
      },
      [&](std::size_t done, std::size_t i) {
        std::fprintf(stderr, "\r  [%4.0f s] %s %zu/%zu %-32s", elapsed(), variant.c_str(), done,
                     list.size(), list[i].c.label.c_str());
      });
  std::fprintf(stderr, "\n");
  return variant_tables(variant, rows, csv, gp_data);
}

/// Bar chart: nadir depth (mHz below 60 Hz) per outage, PID vs shielded DT; intervention rate.
std::string plot(const std::string& out, const std::string& gp_data) {
  std::ofstream(out + "/n1_closed_loop.dat") << gp_data;
  const std::string png = out + "/n1_closed_loop.png";
  const std::string gp =
      "set terminal pngcairo size 1400,900\nset output '" + png +
      "'\nset multiplot layout 2,1\n"
      "set style data histograms\nset style histogram cluster gap 1\nset style fill solid 0.8\n"
      "set xtics rotate by -60 font ',8'\nset grid y\nset key top right\nset yrange [0:*]\n"
      "set title 'Closed-loop N-1: frequency nadir depth (A = as given, P = physical "
      "inertia)'\n"
      "set ylabel '60 Hz - nadir (mHz)'\n"
      "plot '" +
      out +
      "/n1_closed_loop.dat' using 2:xtic(1) title 'PID', '' using 3 title 'DT + shield'\n"
      "set title 'Shielded DT intervention rate per outage'\nset ylabel 'intervention (%)'\n"
      "plot '" +
      out + "/n1_closed_loop.dat' using 4:xtic(1) title 'DT + shield' lc 2\nunset multiplot\n";
  return paper::gnuplot(out, "n1_closed_loop", gp) ? "![N-1 closed loop](n1_closed_loop.png)\n\n"
                                                   : "";
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  paper::Cli cli("n1_closed_loop", kAbout);
  cli.out(a.out)
      .model(a.model)
      .quick(a.quick, "--top 2 --steps 150 (at most)")
      .option("--top", a.top, "N", "branch outages and unit outages, each", 1)
      .option("--steps", a.steps, "N", "control steps of 0.1 s per episode", 1)
      .option("--t-out", a.t_out, "S", "outage time (s), 0 <= S < steps * 0.1 s")
      .option("--variants", a.variants, "LIST", "comma-separated subset of the default")
      .jobs(a.jobs, "outages run in parallel")
      .epilog("  Writes DIR/n1_closed_loop.md, DIR/n1_closed_loop.csv, DIR/n1_closed_loop.png.");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  if (a.quick) {
    a.top = std::min(a.top, 2);
    a.steps = std::min(a.steps, 150);
  }
  if (!(a.t_out >= 0.0 && a.t_out < a.steps * 0.1))
    return cli.error("need 0 <= --t-out < steps * 0.1 s");
  try {
    a.model = paper::dt_model_path(a.model);
    const auto t0 = std::chrono::steady_clock::now();
    const std::function<double()> elapsed = [&] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    };
    const auto weights = npcc::load_dt_weights(a.model);
    std::filesystem::create_directories(a.out);
    std::ofstream csv(a.out + "/n1_closed_loop.csv");
    csv << "variant,rank,kind,index,outage,base_mw,static_converged,controller,nadir_hz,peak_hz,"
           "ace_integral_mw_s,max_rocof_hz_s,intervention_rate,cvu_reject_rate,twin_reject_rate,"
           "plant_failures,steps,cvu_refreshed\n";
    std::string md = "# Closed-loop N-1 (docs/evaluation.md#n-1)\n\n";
    char buf[700];
    std::snprintf(
        buf, sizeof buf,
        "Each outage at t = %.1f s of a %d-step (%.0f s) episode with no other disturbance; 30 %% "
        "low "
        "inertia. Shielded DT = model `%s` screened by CVU + swing twin, PID/AGC fallback; after "
        "the "
        "outage the CVU uses the AC PTDF of the post-outage power flow (\"CVU model\": post = "
        "re-linearised, pre = no post-outage solution, kept). Intervention = share of steps the "
        "fallback acted.\n\n",
        a.t_out, a.steps, a.steps * 0.1, a.model.c_str());
    md += buf;
    std::string gp_data;
    for (const bool physical : {false, true})
      if (paper::has_item(a.variants, physical ? "physical-inertia" : "as-given"))
        md += run_variant(a, weights, physical, csv, gp_data, elapsed);
    md += plot(a.out, gp_data);
    std::snprintf(buf, sizeof buf, "Wall time %.0f s.\n", elapsed());
    md += buf;
    std::ofstream(a.out + "/n1_closed_loop.md") << md;
    std::fputs(md.c_str(), stdout);
    std::printf("wrote %s/{n1_closed_loop.md, n1_closed_loop.csv, n1_closed_loop.png}\n",
                a.out.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "\nn1_closed_loop: %s\n", e.what());
    return 1;
  }
  return 0;
}
