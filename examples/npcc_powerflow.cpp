// SPDX-License-Identifier: MIT
// npcc_powerflow: solves the AC power flow of the NPCC case (or a given RAW file), writes bus and
// branch results and the DC/AC PTDF as CSV, and prints the §2 rule tables on request.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "gridshield/npcc/case.hpp"
#include "gridshield/power/powerflow.hpp"
#include "gridshield/power/ptdf.hpp"
#include "gridshield/power/stored_solution.hpp"

using namespace gridshield;
using namespace gridshield::power;

// examples/gridshield_powerflow.cpp builds this program again under its own name, with --raw
// required (no NPCC default).
#ifndef GRIDSHIELD_POWERFLOW_PROGRAM
#define GRIDSHIELD_POWERFLOW_PROGRAM "npcc_powerflow"
#define GRIDSHIELD_POWERFLOW_NEEDS_RAW false
#endif

namespace {
constexpr const char* kProg = GRIDSHIELD_POWERFLOW_PROGRAM;
constexpr bool kNeedsRaw = GRIDSHIELD_POWERFLOW_NEEDS_RAW;

void usage() {
  std::printf("usage: %s [--out DIR] %s [--accept-truncated] [--allow-islands]\n", kProg,
              kNeedsRaw ? "--raw FILE" : "[--raw FILE]");
  if (kNeedsRaw)
    std::printf(
        "  (%s is npcc_powerflow without the built-in NPCC case: the options and\n"
        "  outputs below are the same; default DIR %s_out)\n",
        kProg, kProg);
  std::puts(
      "                      [--npcc-rules] [--q-limits] [--rules]\n"
      "  Solves the AC power flow (Newton-Raphson, flat start) of the built-in NPCC 140-bus case\n"
      "  and writes to DIR (default npcc_powerflow_out):\n"
      "    buses.csv     bus,name,area,vm_pu,va_deg             (raw bus order; area = area "
      "number)\n"
      "    branches.csv  "
      "index,from,to,ckt,is_transformer,p_from_mw,q_from_mvar,p_to_mw,q_to_mvar,rating_mw\n"
      "                  (raw order: lines, then transformers; index from 0; from/to raw bus "
      "numbers)\n"
      "    ptdf_dc.csv, ptdf_ac.csv  branch x bus PTDF (MW/MW), first line the bus numbers\n"
      "    README.md     the slack convention and the run summary\n"
      "  --raw FILE     solve FILE instead of the embedded case (ratings from its RATEA)\n"
      "  --accept-truncated  read a FILE that ends inside a section or before its final 'Q'\n"
      "                 (refused by default: it looks like an interrupted copy)\n"
      "  --allow-islands  solve and write a network split into islands: load on islands\n"
      "                 without generation is left unserved, islands without a slack bus get\n"
      "                 one; without this option such a case is reported, nothing is written\n"
      "                 and the exit status is 3\n"
      "  --npcc-rules   with --raw: apply the NPCC rating/capacity/cost rules to FILE\n"
      "  --q-limits     enforce generator reactive limits (PV->PQ)\n"
      "  --tap-control, --switched-shunt-control, --area-interchange, --distributed-slack\n"
      "                 optional controls of the power flow, off by default\n"
      "                 (docs/psse-raw.md#optional-controls)\n"
      "  --rules        print the rule tables as Markdown (docs/npcc-data.md#derived-rules), and\n"
      "                 write them to DIR/rules.md\n"
      "  --help         this text\n"
      "  Before solving it prints the reader's notes (what the file holds that is not modelled)\n"
      "  and warnings (physically absurd values), and how well the voltages stored in the file\n"
      "  solve its own data (docs/psse-raw.md). Exit status: 0 solved and written, 1 error or\n"
      "  no convergence, 2 bad arguments, 3 islanded case without --allow-islands.");
}

void write_ptdf(const std::string& path, const Network& net, const MatX& h) {
  std::ofstream o(path);
  for (Index i = 0; i < net.n_bus(); ++i)
    o << (i ? "," : "") << net.buses[static_cast<std::size_t>(i)].number;
  o << "\n";
  char buf[32];
  for (Index k = 0; k < h.rows(); ++k) {
    for (Index i = 0; i < h.cols(); ++i) {
      std::snprintf(buf, sizeof buf, "%.9g", h(k, i));
      o << (i ? "," : "") << buf;
    }
    o << "\n";
  }
}

std::string rules_markdown(const Network& net, const PowerFlowData& d) {
  std::string s;
  char buf[512];
  s += "## Rule 1: branch ratings by voltage class (then raised to keep base loading <= 80 %)\n\n";
  s += "| class (highest base kV of the two ends) | rating, MW |\n|---|---|\n";
  for (const auto& c : npcc140::kRatingClasses) {
    std::snprintf(buf, sizeof buf, "| %s (> %.0f kV) | %.0f |\n", std::string(c.label).c_str(),
                  c.kv_above, c.rating_mw);
    s += buf;
  }
  std::snprintf(buf, sizeof buf,
                "\nRaise: rating = max(class, ceil(|P_base| / %.2f / %.0f) * %.0f MW), |P_base| "
                "the larger end flow.\n\n",
                npcc140::kMaxBaseLoading, npcc140::kRatingStepMw, npcc140::kRatingStepMw);
  s += buf;
  s += "Branches whose rating was raised above their class:\n\n| index | from | to | ckt | class "
       "MW | base flow MW | rating MW |\n|---|---|---|---|---|---|---|\n";
  int per_class[4] = {0, 0, 0, 0};
  for (Index k = 0; k < net.n_branch(); ++k) {
    const Branch& b = net.branches[static_cast<std::size_t>(k)];
    const double kva = net.buses[static_cast<std::size_t>(b.from)].base_kv,
                 kvb = net.buses[static_cast<std::size_t>(b.to)].base_kv;
    const double cls = npcc140::class_rating_mw(kva, kvb);
    for (int c = 0; c < 4; ++c)
      if (cls == npcc140::kRatingClasses[c].rating_mw) ++per_class[c];
    const double flow = std::max(std::fabs(d.p_from_mw[k]), std::fabs(d.p_to_mw[k]));
    if (b.rating_mw > cls) {
      std::snprintf(buf, sizeof buf, "| %ld | %d | %d | %s | %.0f | %.1f | %.0f |\n",
                    static_cast<long>(k), b.from_number, b.to_number, b.ckt.c_str(), cls, flow,
                    b.rating_mw);
      s += buf;
    }
  }
  s += "\nBranches per class: ";
  for (int c = 0; c < 4; ++c) {
    std::snprintf(buf, sizeof buf, "%s%s: %d", c ? ", " : "",
                  std::string(npcc140::kRatingClasses[c].label).c_str(), per_class[c]);
    s += buf;
  }
  s += "\n\n## Rules 2-4: unit capacity, minimum output, cost\n\n";
  std::snprintf(
      buf, sizeof buf,
      "Pmax = max(MBASE, %.2f * PG) rounded up to %.0f MW; Pmin = min(%.2f * Pmax, PG).\n\n",
      npcc140::kPmaxHeadroom, npcc140::kPmaxStepMw, npcc140::kPminFraction);
  s += buf;
  s += "| cost class | alpha $/h | beta $/MWh | gamma $/MW^2h |\n|---|---|---|---|\n";
  for (const auto& c : npcc140::kCostClasses) {
    std::snprintf(buf, sizeof buf, "| %s | %.0f | %.1f | %.4f |\n", std::string(c.label).c_str(),
                  c.alpha_per_h, c.beta_per_mwh, c.gamma_per_mw2h);
    s += buf;
  }
  s += "\n| unit | bus | id | MBASE | PG MW | Pmax MW | Pmin MW | alpha | beta | gamma "
       "|\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (Index g = 0; g < net.n_gen(); ++g) {
    const Generator& u = net.generators[static_cast<std::size_t>(g)];
    std::snprintf(buf, sizeof buf,
                  "| %ld | %d | %s | %.0f | %.2f | %.0f | %.2f | %.0f | %.1f | %.4f |\n",
                  static_cast<long>(g), u.bus_number, u.id.c_str(), u.mbase_mva, u.p_mw, u.p_max_mw,
                  u.p_min_mw, u.cost_alpha, u.cost_beta, u.cost_gamma);
    s += buf;
  }
  return s;
}
// Island report of the network at its file status (power::summarize_islands): prints each
// island that has load but no generation (with the MW unserved) and each island whose slack is
// not a type-3 bus; returns true when the case is islanded in either way.
bool report_islands(const Network& net, const PowerFlowData& d, double& unserved_mw) {
  const IslandSummary s = summarize_islands(net, d.branch_in_service, d.gen_in_service);
  int listed = 0;
  for (std::size_t k = 0; k < s.islands.size(); ++k) {
    const IslandLoad& il = s.islands[k];
    const bool dead = il.slack_bus == 0 && (il.load_mw != 0.0 || il.load_mvar != 0.0);
    const bool chosen = il.slack_bus != 0 && !il.swing_in_data;
    if (!dead && !chosen) continue;
    if (listed++ >= 20) continue;
    if (dead)
      std::printf(
          "  island %zu (%ld bus(es), first bus %d): no generation, %.1f MW / %.1f Mvar "
          "of load unserved\n",
          k + 1, static_cast<long>(il.n_buses), il.first_bus, il.load_mw, il.load_mvar);
    else
      std::printf(
          "  island %zu (%ld bus(es), first bus %d): no type-3 (swing) bus; bus %d would "
          "take the slack, %.1f MW of load\n",
          k + 1, static_cast<long>(il.n_buses), il.first_bus, il.slack_bus, il.load_mw);
  }
  if (listed > 20) std::printf("  ... %d more island(s) not listed\n", listed - 20);
  std::printf("islands: %zu", s.islands.size());
  if (s.n_unserved > 0)
    std::printf("; %.1f MW of load unserved on %d island(s) without generation", s.unserved_mw,
                s.n_unserved);
  if (s.n_without_swing > 0) std::printf("; %d island(s) without a swing bus", s.n_without_swing);
  std::printf("\n");
  if (s.n_isolated > 0)
    std::printf("  note: %ld bus(es) of type 4 (isolated) left out, with %.1f MW of load\n",
                static_cast<long>(s.n_isolated), s.isolated_load_mw);
  unserved_mw = s.unserved_mw;
  return s.islanded();
}

void report_stored_solution(const Network& net) {
  const StoredSolutionCheck c = check_stored_solution(net);
  std::printf(
      "stored solution (the file's VM/VA) against the file's data, %ld buses: worst mismatch "
      "%.3g MW at bus %d, %.3g Mvar at bus %d (tolerance %.3g MW/Mvar)\n",
      static_cast<long>(c.n_checked), c.worst_p_mw, c.worst_p_bus, c.worst_q_mvar, c.worst_q_bus,
      c.tolerance_mw);
  std::printf(
      "  stored outputs: slack PG off by %.3g MW (bus %d), PV QG off by %.3g Mvar (bus %d)\n",
      c.worst_slack_p_mw, c.worst_slack_p_bus, c.worst_pv_q_mvar, c.worst_pv_q_bus);
  if (c.solves) {
    std::printf("  the stored voltages solve this file's data\n");
  } else {
    const bool p_worse = c.worst_p_mw / std::max(c.tolerance_mw, 1e-300) >=
                         c.worst_q_mvar / std::max(c.tolerance_mw, 1e-300);
    if (p_worse)
      std::printf(
          "  the stored voltages do not solve this file's data: worst mismatch %.1f MW at "
          "bus %d; expect the power flow to differ from them\n",
          c.worst_p_mw, c.worst_p_bus);
    else
      std::printf(
          "  the stored voltages do not solve this file's data: worst mismatch %.1f Mvar "
          "at bus %d; expect the power flow to differ from them\n",
          c.worst_q_mvar, c.worst_q_bus);
  }
}
}  // namespace

int main(int argc, char** argv) {
  std::string out = std::string(kProg) + "_out", raw;
  bool q_limits = false, print_rules = false, npcc_rules = false, allow_islands = false;
  PowerFlowOptions ctl;  // only the optional controls are read from it
  RawReadOptions read_opts;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      usage();
      return 0;
    } else if (a == "--out" && i + 1 < argc)
      out = argv[++i];
    else if (a == "--raw" && i + 1 < argc)
      raw = argv[++i];
    else if (a == "--q-limits")
      q_limits = true;
    else if (a == "--tap-control")
      ctl.tap_control = true;
    else if (a == "--switched-shunt-control")
      ctl.switched_shunt_control = true;
    else if (a == "--area-interchange")
      ctl.area_interchange = true;
    else if (a == "--distributed-slack")
      ctl.distributed_slack = true;
    else if (a == "--accept-truncated")
      read_opts.accept_truncated = true;
    else if (a == "--allow-islands")
      allow_islands = true;
    else if (a == "--rules")
      print_rules = true;
    else if (a == "--npcc-rules")
      npcc_rules = true;
    else {
      std::fprintf(stderr, "%s: unknown argument '%s' (try --help)\n", kProg, a.c_str());
      return 2;
    }
  }
  if (kNeedsRaw && raw.empty()) {
    std::fprintf(stderr, "%s: --raw FILE is required (try --help)\n", kProg);
    return 2;
  }
  try {
    const Network net = raw.empty() ? npcc140_network()
                                    : (npcc_rules ? npcc140_network_from_file(raw, read_opts)
                                                  : load_network(raw, read_opts));
    std::printf(
        "case: %s (%s)\n  %ld buses, %ld branches (%ld lines + %ld transformers), %ld units, %zu "
        "areas\n",
        net.source.c_str(), net.title.c_str(), static_cast<long>(net.n_bus()),
        static_cast<long>(net.n_branch()), static_cast<long>(net.n_lines),
        static_cast<long>(net.n_branch() - net.n_lines), static_cast<long>(net.n_gen()),
        net.areas.size());
    for (const auto& n : net.notes) std::printf("  note: %s\n", n.c_str());
    for (const auto& w : net.warnings) std::printf("  warning: %s\n", w.c_str());
    report_stored_solution(net);
    PowerFlowData d(net);
    double unserved_mw = 0.0;
    const bool islanded = report_islands(net, d, unserved_mw);
    if (islanded && !allow_islands) {
      std::fprintf(stderr,
                   "%s: the network is split: %.1f MW of load has no generation "
                   "and/or an island has no swing bus (listed above); not solved, nothing "
                   "written. Pass --allow-islands to solve the islands that have generation and "
                   "write their results.\n",
                   kProg, unserved_mw);
      return 3;
    }
    PowerFlowOptions opt;
    opt.flat_start = true;
    opt.enforce_q_limits = q_limits;
    opt.tap_control = ctl.tap_control;
    opt.switched_shunt_control = ctl.switched_shunt_control;
    opt.area_interchange = ctl.area_interchange;
    opt.distributed_slack = ctl.distributed_slack;
    const auto t0 = std::chrono::steady_clock::now();
    const PowerFlowResult& r = solve_power_flow(net, d, opt);
    const double t_pf =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    std::printf(
        "power flow (flat start%s%s): %s in %d iterations, %.3f ms; mismatch history (p.u.):",
        q_limits ? ", Q limits" : "", islanded ? ", islanded: live islands only" : "",
        std::string(to_string(r.outcome)).c_str(), r.iterations, t_pf);
    for (double m : d.mismatch_history) std::printf(" %.2e", m);
    std::printf("\n");
    if (opt.tap_control || opt.switched_shunt_control || opt.area_interchange ||
        opt.distributed_slack)
      std::printf("controls: %d round(s), %d tap step(s), %d switched-shunt move(s), %s\n",
                  r.control_rounds, r.tap_moves, r.shunt_moves,
                  r.controls_settled ? "settled" : "NOT settled (a limit or the round cap)");
    if (!r.converged) {
      std::fprintf(stderr, "%s: the power flow did not converge\n", kProg);
      return 1;
    }
    double dv = 0, da = 0;
    int bv = 0, ba = 0;
    for (Index i = 0; i < net.n_bus(); ++i) {
      const Bus& b = net.buses[static_cast<std::size_t>(i)];
      if (d.bus_type[static_cast<std::size_t>(i)] == BusType::isolated) continue;  // dropped
      const double e1 = std::fabs(d.vm_pu[i] - b.vm_pu),
                   e2 = std::fabs(d.va_rad[i] * 180.0 / std::numbers::pi - b.va_deg);
      if (e1 > dv) {
        dv = e1;
        bv = b.number;
      }
      if (e2 > da) {
        da = e2;
        ba = b.number;
      }
    }
    double pg = 0, pl = 0, worst = 0;
    Index wk = -1;
    for (Index g = 0; g < net.n_gen(); ++g) pg += d.gen_p_mw[g];
    for (Index i = 0; i < net.n_bus(); ++i) {  // at the solved voltage (ZIP parts included)
      double lp, lq, dlp, dlq;
      detail::load_at(net, d, static_cast<std::size_t>(i), d.vm_pu[i], lp, lq, dlp, dlq);
      pl += d.bus_type[static_cast<std::size_t>(i)] == BusType::isolated ? d.load_p_mw[i] : lp;
    }
    for (Index k = 0; k < net.n_branch(); ++k) {
      const double rt = net.branches[static_cast<std::size_t>(k)].rating_mw;
      if (rt > 0) {
        const double l = std::max(std::fabs(d.p_from_mw[k]), std::fabs(d.p_to_mw[k])) / rt;
        if (l > worst) {
          worst = l;
          wk = k;
        }
      }
    }
    std::printf(
        "vs raw solved voltages: max |dV| = %.2e p.u. (bus %d), max |dtheta| = %.2e deg (bus %d)\n",
        dv, bv, da, ba);
    std::printf(
        "generation %.1f MW, load %.1f MW (%.1f MW of it unserved), losses %.2f MW; "
        "islands %d\n",
        pg, pl, unserved_mw, d.losses_mw, r.n_islands);
    if (wk >= 0)
      std::printf("most loaded branch: index %ld (%d-%d) at %.1f %% of %.0f MW\n",
                  static_cast<long>(wk), net.branches[static_cast<std::size_t>(wk)].from_number,
                  net.branches[static_cast<std::size_t>(wk)].to_number, 100 * worst,
                  net.branches[static_cast<std::size_t>(wk)].rating_mw);

    PtdfData p(net);
    const auto t1 = std::chrono::steady_clock::now();
    const bool ok_dc = compute_dc_ptdf(net, d.branch_in_service, d.gen_in_service, p);
    const auto t2 = std::chrono::steady_clock::now();
    const bool ok_ac = compute_ac_ptdf(net, d, p);
    const auto t3 = std::chrono::steady_clock::now();
    if (!ok_dc || !ok_ac) {
      std::fprintf(stderr, "%s: PTDF failed\n", kProg);
      return 1;
    }
    std::printf("PTDF: DC %.3f ms, AC %.3f ms (one cold build each); max |H_ac - H_dc| = %.4f\n",
                std::chrono::duration<double, std::milli>(t2 - t1).count(),
                std::chrono::duration<double, std::milli>(t3 - t2).count(),
                (p.h_ac - p.h_dc).cwiseAbs().maxCoeff());

    std::filesystem::create_directories(out);
    {
      std::ofstream o(out + "/buses.csv");
      o << "bus,name,area,vm_pu,va_deg\n";
      char buf[256];
      for (Index i = 0; i < net.n_bus(); ++i) {
        const Bus& b = net.buses[static_cast<std::size_t>(i)];
        std::snprintf(buf, sizeof buf, "%d,%s,%d,%.8f,%.6f\n", b.number, b.name.c_str(), b.area,
                      d.vm_pu[i], d.va_rad[i] * 180.0 / std::numbers::pi);
        o << buf;
      }
    }
    {
      std::ofstream o(out + "/branches.csv");
      o << "index,from,to,ckt,is_transformer,p_from_mw,q_from_mvar,p_to_mw,q_to_mvar,rating_mw\n";
      char buf[256];
      for (Index k = 0; k < net.n_branch(); ++k) {
        const Branch& b = net.branches[static_cast<std::size_t>(k)];
        std::snprintf(buf, sizeof buf, "%ld,%d,%d,%s,%d,%.6f,%.6f,%.6f,%.6f,%.1f\n",
                      static_cast<long>(k), b.from_number, b.to_number, b.ckt.c_str(),
                      b.is_transformer ? 1 : 0, d.p_from_mw[k], d.q_from_mvar[k], d.p_to_mw[k],
                      d.q_to_mvar[k], b.rating_mw);
        o << buf;
      }
    }
    write_ptdf(out + "/ptdf_dc.csv", net, p.h_dc);
    write_ptdf(out + "/ptdf_ac.csv", net, p.h_ac);
    {
      std::ofstream o(out + "/README.md");
      o << "# " << kProg << " output\n\nCase: " << net.source << "\n\n"
        << "- `buses.csv`: bus, name, area (area number), vm_pu, va_deg, raw bus order.\n"
        << "- `branches.csv`: raw order, non-transformer branches first, then two-winding "
           "transformers; "
           "index from 0; from/to are raw bus numbers; flows are into the branch at each end (MW, "
           "Mvar); "
           "rating_mw from the NPCC rules (models/npcc140/ratings.md).\n"
        << "- `ptdf_dc.csv`, `ptdf_ac.csv`: " << net.n_branch() << " rows in branches.csv order x "
        << net.n_bus()
        << " columns in bus order; the first line holds the bus numbers. Entry (k, i) is the "
           "change of "
           "branch k's from-end active flow (MW) per MW injected at bus i.\n\n"
        << "## Slack convention\n\nDistributed slack by rating: the MW injected at bus i is "
           "withdrawn from all "
           "in-service generating units in proportion to their capacity p_max_mw (weights w, sum "
           "1), so "
           "H w = 0. For a balanced redispatch (sum of deltas 0) this equals any single-slack "
           "PTDF. "
           "The single-slack matrices (injection withdrawn at the slack bus 78) are available in "
           "the "
           "library as PtdfData::h_dc_slack / h_ac_slack. The DC PTDF uses b = 1/(x tap) (no R, no "
           "shunts); "
           "the AC PTDF is the exact linearisation of the AC power flow at this operating point "
           "(from its Jacobian).\n\n"
        << "## Run\n\n";
      char buf[256];
      std::snprintf(buf, sizeof buf,
                    "- power flow: %s, %d iterations from a flat start\n- max |dV| vs raw = %.2e "
                    "p.u., max |dtheta| = %.2e deg\n- losses %.2f MW\n- islands: %d, "
                    "unserved load %.1f MW%s\n",
                    std::string(to_string(r.outcome)).c_str(), r.iterations, dv, da, d.losses_mw,
                    r.n_islands, unserved_mw,
                    islanded ? " (islanded results, --allow-islands)" : "");
      o << buf;
    }
    if (print_rules) {
      const std::string md = rules_markdown(net, d);
      std::fputs(md.c_str(), stdout);
      std::ofstream(out + "/rules.md") << md;
    }
    std::printf("wrote %s/{buses.csv, branches.csv, ptdf_dc.csv, ptdf_ac.csv, README.md%s}\n",
                out.c_str(), print_rules ? ", rules.md" : "");
  } catch (const Error& e) {
    std::fprintf(stderr, "%s: %s\n", kProg, e.what());
    return 1;
  }
  return 0;
}
