// SPDX-License-Identifier: MIT
// n1_static (docs/evaluation.md#n-1, static part): AC power flow after each of the 20 most loaded
// branch outages and the 20 largest unit outages of the NPCC case; islanding and infeasible cases
// named.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "gridshield/npcc/case.hpp"
#include "gridshield/power/contingency.hpp"
#include "n1_outages.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace {

constexpr const char* kAbout =
    "  Static N-1 of the NPCC 140-bus base case: the N branches with the largest base |P|\n"
    "  (larger end) and the N units with the largest capacity p_max_mw (ties: raw order).\n"
    "  Each outage: AC power flow (warm start, flat-start retry, line search); islands solved\n"
    "  separately (one slack each, buses without a unit dropped); a tripped unit's MW shared by\n"
    "  the other units pro rata p_max_mw (unless --no-redistribute: then the slack bus 78 takes\n"
    "  it). With no AC solution at base load, load and dispatch are scaled down (continuation)\n"
    "  to the largest solvable level: 'feasible up to N % of base load'.";

std::string csv_escape(const std::string& s) {
  return "\"" + s + "\"";
}

/// The Markdown header of the study: the rules of the base case and of the table.
std::string md_header(const ContingencyOptions& opt) {
  std::string md = "# Static N-1 of the NPCC 140-bus case (docs/evaluation.md#n-1)\n\n";
  md +=
      "Base case: AC power flow of the embedded case, NPCC rules for ratings. Worst loading = max "
      "|P| / rating over in-service branches. ";
  md += opt.redistribute_lost_generation
            ? "A tripped unit's output is shared by the remaining units pro rata p_max_mw.\n\n"
            : "A tripped unit's output is taken by the slack bus 78.\n\n";
  md +=
      "Where no AC solution exists at base load (Newton with line search, warm start and "
      "flat-start retry all fail), "
      "load and non-slack dispatch are scaled down together and continuation finds the largest "
      "solvable scale; "
      "the loading and voltage columns of such rows are those at that limit. A branch outage that "
      "islands a unit "
      "leaves the unit's island with its own slack and the main island's slack (bus 78) takes the "
      "lost output.\n\n";
  md +=
      "| # | outage | base MW | converged | iter | islands | lost load MW | worst loading | V "
      "min..max p.u. | verdict |\n";
  md += "|---|---|---|---|---|---|---|---|---|---|\n";
  return md;
}

/// Runs every outage of `list`: one Markdown row and one CSV line each, then the summary line.
std::string run_outages(const Network& net, const PowerFlowData& base,
                        const std::vector<paper::N1Outage>& list, const ContingencyOptions& opt,
                        std::ofstream& csv) {
  std::string md;
  int n_ok = 0, n_island = 0, n_infeasible = 0, n_over = 0;
  char buf[600];
  for (std::size_t i = 0; i < list.size(); ++i) {
    const Contingency& c = list[i].c;
    const double base_mw = list[i].base_mw;
    std::fprintf(stderr, "  [%2zu/%zu] %s ...\n", i + 1, list.size(), c.label.c_str());
    const ContingencyResult r = run_contingency(net, base, c, opt);
    if (r.converged) ++n_ok;
    if (r.converged && r.n_islands > 1) ++n_island;
    if (!r.converged) ++n_infeasible;
    if (r.worst_loading > 1.0) ++n_over;
    std::string worst = "-";
    if (r.worst_branch >= 0) {
      const Branch& wb = net.branches[static_cast<std::size_t>(r.worst_branch)];
      std::snprintf(buf, sizeof buf, "%.1f %% (%d-%d)", 100 * r.worst_loading, wb.from_number,
                    wb.to_number);
      worst = buf;
    }
    std::snprintf(buf, sizeof buf,
                  "| %zu | %s | %.0f | %s | %d | %d | %.0f | %s | %.3f..%.3f | %s |\n", i + 1,
                  c.label.c_str(), base_mw, r.converged ? "yes" : "no", r.iterations, r.n_islands,
                  r.lost_load_mw, worst.c_str(), r.min_vm_pu, r.max_vm_pu, r.verdict.c_str());
    md += buf;
    std::snprintf(
        buf, sizeof buf, "%zu,%s,%ld,%s,%.3f,%d,%d,%d,%d,%ld,%.3f,%.3f,%ld,%.5f,%.5f,%.2f,%s\n",
        i + 1, c.kind == Contingency::Kind::branch ? "branch" : "unit", static_cast<long>(c.index),
        csv_escape(c.label).c_str(), base_mw, r.converged ? 1 : 0, r.iterations,
        r.flat_start_needed ? 1 : 0, r.n_islands, static_cast<long>(r.n_dead_buses), r.lost_load_mw,
        100 * r.worst_loading, static_cast<long>(r.worst_branch), r.min_vm_pu, r.max_vm_pu,
        std::isnan(r.loadability) ? 100.0 : 100 * r.loadability, csv_escape(r.verdict).c_str());
    csv << buf;
  }
  std::snprintf(buf, sizeof buf,
                "\n%zu outages: %d solved at base load (%d of them on islands), %d without an AC "
                "solution at base load "
                "(load-ability given), %d with a branch above its rating.\n",
                list.size(), n_ok, n_island, n_infeasible, n_over);
  md += buf;
  return md;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out = "n1_static_out";
  int top = 20;
  ContingencyOptions opt;
  bool no_redistribute = false;
  paper::Cli cli("n1_static", kAbout);
  cli.out(out)
      .option("--top", top, "N", "branch outages and unit outages, each", 1)
      .flag("--q-limits", opt.pf.enforce_q_limits, "enforce the units' reactive limits")
      .flag("--no-redistribute", no_redistribute, "the slack bus takes a tripped unit's MW")
      .epilog("  Writes DIR/n1_static.md and DIR/n1_static.csv.");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  if (no_redistribute) opt.redistribute_lost_generation = false;

  const Network net = npcc140_network();
  PowerFlowData base(net);
  if (!solve_power_flow(net, base, opt.pf).converged) {
    std::fprintf(stderr, "base case did not converge\n");
    return 1;
  }
  const auto list = paper::n1_outages(net, base, top);

  std::filesystem::create_directories(out);
  std::ofstream csv(out + "/n1_static.csv");
  csv << "rank,kind,index,outage,base_mw,converged,iterations,flat_start,islands,dead_buses,lost_"
         "load_mw,"
         "worst_loading_pct,worst_branch,vmin_pu,vmax_pu,loadability_pct,verdict\n";
  const std::string md = md_header(opt) + run_outages(net, base, list, opt, csv);
  std::ofstream(out + "/n1_static.md") << md;
  std::fputs(md.c_str(), stdout);
  std::printf("wrote %s/{n1_static.md, n1_static.csv}\n", out.c_str());
  return 0;
}
