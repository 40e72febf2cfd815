// SPDX-License-Identifier: MIT
// paper/n1_closed_loop (SPEC §7.6, closed loop): each N-1 outage applied mid-episode on the NPCC
// plant under the shielded DT and under PID/AGC; frequency nadir and intervention rate per outage.
//
// Outage list as paper/n1_static: the N branches with the largest base-case |P| (larger end) and
// the N units with the largest p_max_mw (ties: raw order). Each episode: the plant from the
// power flow, the outage at --t-out (default 10 s), no other disturbance, --steps control steps.
// When the outage happens, the CVU's sensitivities (AC PTDF H·A, dV/dP) are replaced by ones
// computed at the post-outage power flow (the outage re-solved from the base case as
// power::run_contingency does, a tripped unit's MW shared pro rata p_max_mw). npcc::refresh_cvu
// is not used for this: it re-linearises at Npcc140Plant::power_flow(), the pre-outage solution
// with the pre-outage topology, so it would restore the sensitivities the outage invalidated.
// If the post-outage flow has no solution the CVU keeps the pre-outage model (column "CVU
// model"), which is what an operator without a converged state estimate would have.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include "gridshield/power/contingency.hpp"
#include "gridshield/power/ptdf.hpp"
#include "paper_eval.hpp"

using namespace gridshield;

namespace {

void usage() {
  std::puts(
      "usage: n1_closed_loop [--out DIR] [--model FILE] [--quick] [--top N] [--steps N] [--t-out "
      "S]\n"
      "                      [--variants LIST] [--jobs N]\n"
      "  Closed-loop N-1 of the NPCC plant: the N (default 20) most loaded branches and the N "
      "largest\n"
      "  units (as paper/n1_static), each tripped at t = S (default 10 s) of an episode of "
      "--steps\n"
      "  (default 400) control steps of 0.1 s with no other disturbance; shielded DT and PID/AGC.\n"
      "  After the trip the CVU is re-linearised at the post-outage AC power flow.\n"
      "  --model FILE     DT checkpoint (default: the shipped models/dt/delta/model.safetensors)\n"
      "  --quick          --top 2 --steps 150\n"
      "  --variants LIST  comma-separated subset of as-given,physical-inertia (default both)\n"
      "  --jobs N         outages run in parallel (default: hardware threads); results do not "
      "depend on N\n"
      "  Writes DIR/n1_closed_loop.md, DIR/n1_closed_loop.csv, DIR/n1_closed_loop.png (gnuplot).");
}

/// The shield, told at the outage time to use the post-outage CVU model.
template <class Shield>
class RefreshingShield {
 public:
  using Observation = VecX;
  using Action = VecX;
  RefreshingShield(Shield s, const power::Npcc140Plant& plant, double t_out_s,
                   std::optional<power::PtdfData> post)
      : shield_(std::move(s)), plant_(&plant), t_out_(t_out_s), post_(std::move(post)) {
    rating_.resize(static_cast<Index>(plant.network().branches.size()));
    for (std::size_t k = 0; k < plant.network().branches.size(); ++k) {
      const double r = plant.network().branches[k].rating_mw;
      rating_[static_cast<Index>(k)] = r > 0 ? r : 1e12;  // the rule of npcc::refresh_cvu
    }
  }
  ActStatus act(const Observation& obs, Action& out) noexcept {
    if (!done_ && plant_->time_s() >= t_out_ - 1e-9) {
      done_ = true;
      if (post_) {
        try {
          shield_.template verifier<0>().refresh_sensitivities(post_->ha_ac, post_->dv_dp_gen,
                                                               rating_);
          refreshed_ = true;
        } catch (...) {
          refreshed_ = false;  // model refused (non-finite): keep the old one
        }
      }
    }
    return shield_.act(obs, out);
  }
  void reset() noexcept {
    done_ = false;
    shield_.reset();
  }
  const auto& record() const noexcept { return shield_.record(); }
  bool refreshed() const noexcept { return refreshed_; }

 private:
  Shield shield_;
  const power::Npcc140Plant* plant_;
  double t_out_;
  std::optional<power::PtdfData> post_;
  VecX rating_;
  bool done_ = false, refreshed_ = false;
};

/// Post-outage AC power flow and PTDF from the plant's base solution (none if no solution).
std::optional<power::PtdfData> post_outage_ptdf(const power::Npcc140Plant& plant,
                                                const power::Contingency& c, bool& converged) {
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
  converged = power::solve_power_flow(net, d).converged;
  if (!converged) return std::nullopt;
  power::PtdfData p(net);
  if (!power::compute_ptdf(net, d, p)) return std::nullopt;
  return p;
}

struct Row {
  int rank;
  power::Contingency c;
  double base_mw;
  bool static_ok;
  paper::Metrics pid, dts;
  bool refreshed;
};

}  // namespace

int main(int argc, char** argv) {
  std::string out = "results/n1_closed_loop", model, variants = "as-given,physical-inertia";
  int top = 20, steps = 400;
  double t_out = 10.0;
  bool quick = false;
  int jobs = paper::default_jobs();
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "n1_closed_loop: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      usage();
      return 0;
    } else if (a == "--out")
      out = next();
    else if (a == "--model")
      model = next();
    else if (a == "--quick")
      quick = true;
    else if (a == "--top")
      top = std::stoi(next());
    else if (a == "--steps")
      steps = std::stoi(next());
    else if (a == "--t-out")
      t_out = std::stod(next());
    else if (a == "--variants")
      variants = next();
    else if (a == "--jobs")
      jobs = std::stoi(next());
    else {
      std::fprintf(stderr, "n1_closed_loop: unknown argument '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (quick) {
    top = std::min(top, 2);
    steps = std::min(steps, 150);
  }
  if (top < 1 || steps < 1 || jobs < 1 || !(t_out >= 0.0 && t_out < steps * 0.1)) {
    std::fprintf(stderr,
                 "n1_closed_loop: need --top >= 1, --steps >= 1, --jobs >= 1 and 0 <= --t-out < "
                 "steps * 0.1 s\n");
    return 2;
  }
  if (model.empty()) model = npcc::default_dt_model_path("delta");
  try {
    const auto t0 = std::chrono::steady_clock::now();
    auto elapsed = [&] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    };
    const auto weights = npcc::load_dt_weights(model);
    std::filesystem::create_directories(out);
    std::ofstream csv(out + "/n1_closed_loop.csv");
    csv << "variant,rank,kind,index,outage,base_mw,static_converged,controller,nadir_hz,peak_hz,"
           "ace_integral_mw_s,max_rocof_hz_s,intervention_rate,cvu_reject_rate,twin_reject_rate,"
           "plant_failures,steps,cvu_refreshed\n";
    std::string md = "# Closed-loop N-1 (SPEC §7.6)\n\n";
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
        t_out, steps, steps * 0.1, model.c_str());
    md += buf;
    std::string gp_data;

    for (const bool physical : {false, true}) {
      const std::string variant = physical ? "physical-inertia" : "as-given";
      if (!paper::has_item(variants, variant)) continue;
      power::Npcc140PlantConfig cfg;
      cfg.physical_equivalents = physical;
      cfg.low_inertia_level = 0.30;
      power::Npcc140Plant probe(cfg);
      const auto& net = probe.network();
      const auto& base = probe.power_flow();

      // The outage list of paper/n1_static.
      std::vector<power::Contingency> list;
      std::vector<double> base_mw;
      std::vector<Index> br(static_cast<std::size_t>(net.n_branch()));
      std::iota(br.begin(), br.end(), Index{0});
      auto flow = [&](Index k) {
        return std::max(std::fabs(base.p_from_mw[k]), std::fabs(base.p_to_mw[k]));
      };
      std::stable_sort(br.begin(), br.end(), [&](Index x, Index y) { return flow(x) > flow(y); });
      for (int i = 0; i < std::min<int>(top, static_cast<int>(br.size())); ++i) {
        const auto& b = net.branches[static_cast<std::size_t>(br[static_cast<std::size_t>(i)])];
        power::Contingency c;
        c.kind = power::Contingency::Kind::branch;
        c.index = br[static_cast<std::size_t>(i)];
        c.label = std::string(b.is_transformer ? "transformer " : "line ") +
                  std::to_string(b.from_number) + "-" + std::to_string(b.to_number) + " (" + b.ckt +
                  ")";
        list.push_back(c);
        base_mw.push_back(flow(c.index));
      }
      std::vector<Index> un(static_cast<std::size_t>(net.n_gen()));
      std::iota(un.begin(), un.end(), Index{0});
      std::stable_sort(un.begin(), un.end(), [&](Index x, Index y) {
        return net.generators[static_cast<std::size_t>(x)].p_max_mw >
               net.generators[static_cast<std::size_t>(y)].p_max_mw;
      });
      for (int i = 0; i < std::min<int>(top, static_cast<int>(un.size())); ++i) {
        const auto& g = net.generators[static_cast<std::size_t>(un[static_cast<std::size_t>(i)])];
        power::Contingency c;
        c.kind = power::Contingency::Kind::generator;
        c.index = un[static_cast<std::size_t>(i)];
        c.label = "unit " + std::to_string(g.bus_number) + " '" + g.id + "'";
        list.push_back(c);
        base_mw.push_back(base.gen_p_mw[c.index]);
      }

      // One outage per index, on `jobs` threads (each its own plants); rows keep the list order.
      std::vector<Row> rows(list.size());
      paper::parallel_for(
          list.size(), jobs,
          [&](std::size_t i) {
            const auto& c = list[i];
            eval::EpisodeSpec spec;
            spec.name = c.label;
            spec.steps = steps;
            power::dynamics::Event e;
            e.t_s = t_out;
            e.kind = c.kind == power::Contingency::Kind::branch
                         ? power::dynamics::EventKind::branch_trip
                         : power::dynamics::EventKind::unit_trip;
            e.index = c.index;
            spec.events.push_back(e);
            Row r{static_cast<int>(i + 1), c, base_mw[i], false, {}, {}, false};
            {
              power::Npcc140Plant plant(cfg);
              auto pid = npcc::make_fallback(plant);
              r.pid = paper::measure(eval::run_episode(plant, pid, spec), plant, false);
            }
            {
              power::Npcc140Plant plant(cfg);
              auto post = post_outage_ptdf(plant, c, r.static_ok);
              const auto reward = npcc::make_reward_model(plant);
              auto shield = npcc::make_shield(plant, npcc::make_dt_policy(plant, weights, reward));
              RefreshingShield<decltype(shield)> ctl(std::move(shield), plant, t_out,
                                                     std::move(post));
              r.dts = paper::measure(eval::run_episode(plant, ctl, spec), plant, true);
              r.refreshed = ctl.refreshed();
            }
            rows[i] = r;
          },
          [&](std::size_t done, std::size_t i) {
            std::fprintf(stderr, "\r  [%4.0f s] %s %zu/%zu %-32s", elapsed(), variant.c_str(), done,
                         list.size(), list[i].label.c_str());
          });
      std::fprintf(stderr, "\n");

      md += "## " + variant + " data\n\n";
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
          std::snprintf(
              buf, sizeof buf,
              "%s,%d,%s,%ld,\"%s\",%.3f,%d,%s,%.6f,%.6f,%.6g,%.6g,%.6f,%.6f,%.6f,%d,%d,%d\n",
              variant.c_str(), r.rank, is_branch ? "branch" : "unit", static_cast<long>(r.c.index),
              r.c.label.c_str(), r.base_mw, r.static_ok ? 1 : 0, k == 0 ? "PID" : "DT + shield",
              m.nadir_hz, m.peak_hz, m.ace_mw_s, m.rocof_hz_s, m.intervention, m.cvu, m.twin,
              m.plant_failures, m.steps, k == 1 && r.refreshed ? 1 : 0);
          csv << buf;
        }
        std::snprintf(buf, sizeof buf, "\"%s %s\" %.6f %.6f %.4f\n",
                      variant == "as-given" ? "A" : "P", r.c.label.c_str(),
                      1000.0 * (60.0 - r.pid.nadir_hz), 1000.0 * (60.0 - r.dts.nadir_hz),
                      100.0 * r.dts.intervention);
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
    }

    // Bar chart: nadir depth (mHz below 60 Hz) per outage, PID vs shielded DT; intervention rate.
    {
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
      if (paper::gnuplot(out, "n1_closed_loop", gp))
        md += "![N-1 closed loop](n1_closed_loop.png)\n\n";
    }
    std::snprintf(buf, sizeof buf, "Wall time %.0f s.\n", elapsed());
    md += buf;
    std::ofstream(out + "/n1_closed_loop.md") << md;
    std::fputs(md.c_str(), stdout);
    std::printf("wrote %s/{n1_closed_loop.md, n1_closed_loop.csv, n1_closed_loop.png}\n",
                out.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "\nn1_closed_loop: %s\n", e.what());
    return 1;
  }
  return 0;
}
