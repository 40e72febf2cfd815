// SPDX-License-Identifier: MIT
// n1_static (SPEC §7.6, static part): AC power flow after each of the 20 most loaded branch
// outages and the 20 largest unit outages of the NPCC case; islanding and infeasible cases named.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <string>
#include <vector>

#include "gridshield/power/contingency.hpp"
#include "gridshield/power/npcc140_case.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace {
void usage() {
  std::puts(
      "usage: paper_n1_static [--out DIR] [--top N] [--q-limits] [--no-redistribute]\n"
      "  Static N-1 of the NPCC 140-bus base case: the N (default 20) branches with the largest "
      "base\n"
      "  |P| (larger end) and the N units with the largest capacity p_max_mw (ties: raw order).\n"
      "  Each outage: AC power flow (warm start, flat-start retry, line search); islands solved\n"
      "  separately (one slack each, buses without a unit dropped); a tripped unit's MW shared by "
      "the\n"
      "  other units pro rata p_max_mw (unless --no-redistribute: then the slack bus 78 takes "
      "it).\n"
      "  With no AC solution at base load, load and dispatch are scaled down (continuation) to "
      "the\n"
      "  largest solvable level: 'feasible up to N % of base load'.\n"
      "  Writes DIR/n1_static.md and DIR/n1_static.csv (default DIR n1_static_out).");
}
std::string csv_escape(const std::string& s) {
  return "\"" + s + "\"";
}
}  // namespace

int main(int argc, char** argv) {
  std::string out = "n1_static_out";
  int top = 20;
  ContingencyOptions opt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      usage();
      return 0;
    } else if (a == "--out" && i + 1 < argc)
      out = argv[++i];
    else if (a == "--top" && i + 1 < argc)
      top = std::max(1, std::atoi(argv[++i]));
    else if (a == "--q-limits")
      opt.pf.enforce_q_limits = true;
    else if (a == "--no-redistribute")
      opt.redistribute_lost_generation = false;
    else {
      std::fprintf(stderr, "paper_n1_static: unknown argument '%s' (try --help)\n", a.c_str());
      return 2;
    }
  }
  const Network net = npcc140_network();
  PowerFlowData base(net);
  if (!solve_power_flow(net, base, opt.pf).converged) {
    std::fprintf(stderr, "base case did not converge\n");
    return 1;
  }

  std::vector<Contingency> list;
  std::vector<Index> br(static_cast<std::size_t>(net.n_branch()));
  std::iota(br.begin(), br.end(), Index{0});
  auto flow = [&](Index k) {
    return std::max(std::fabs(base.p_from_mw[k]), std::fabs(base.p_to_mw[k]));
  };
  std::stable_sort(br.begin(), br.end(), [&](Index a, Index b) { return flow(a) > flow(b); });
  for (int i = 0; i < std::min<int>(top, static_cast<int>(br.size())); ++i) {
    const Branch& b = net.branches[static_cast<std::size_t>(br[static_cast<std::size_t>(i)])];
    Contingency c;
    c.kind = Contingency::Kind::branch;
    c.index = br[static_cast<std::size_t>(i)];
    c.label = std::string(b.is_transformer ? "transformer " : "line ") +
              std::to_string(b.from_number) + "-" + std::to_string(b.to_number) + " (" + b.ckt +
              ")";
    list.push_back(c);
  }
  std::vector<Index> un(static_cast<std::size_t>(net.n_gen()));
  std::iota(un.begin(), un.end(), Index{0});
  std::stable_sort(un.begin(), un.end(), [&](Index a, Index b) {
    return net.generators[static_cast<std::size_t>(a)].p_max_mw >
           net.generators[static_cast<std::size_t>(b)].p_max_mw;
  });
  for (int i = 0; i < std::min<int>(top, static_cast<int>(un.size())); ++i) {
    const Generator& g = net.generators[static_cast<std::size_t>(un[static_cast<std::size_t>(i)])];
    Contingency c;
    c.kind = Contingency::Kind::generator;
    c.index = un[static_cast<std::size_t>(i)];
    c.label = "unit " + std::to_string(g.bus_number) + " '" + g.id + "'";
    list.push_back(c);
  }

  std::filesystem::create_directories(out);
  std::ofstream csv(out + "/n1_static.csv");
  csv << "rank,kind,index,outage,base_mw,converged,iterations,flat_start,islands,dead_buses,lost_"
         "load_mw,"
         "worst_loading_pct,worst_branch,vmin_pu,vmax_pu,loadability_pct,verdict\n";
  std::string md = "# Static N-1 of the NPCC 140-bus case (SPEC §7.6)\n\n";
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
  int n_ok = 0, n_island = 0, n_infeasible = 0, n_over = 0;
  char buf[600];
  for (std::size_t i = 0; i < list.size(); ++i) {
    const Contingency& c = list[i];
    const double base_mw =
        c.kind == Contingency::Kind::branch ? flow(c.index) : base.gen_p_mw[c.index];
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
  std::ofstream(out + "/n1_static.md") << md;
  std::fputs(md.c_str(), stdout);
  std::printf("wrote %s/{n1_static.md, n1_static.csv}\n", out.c_str());
  return 0;
}
