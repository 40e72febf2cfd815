// SPDX-License-Identifier: MIT
// Island (connected-component) detection and per-island slack choice for outage studies, and
// summarize_islands: the load each island would leave unserved (for reports).
#pragma once

#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

#include "gridshield/core/config.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/network.hpp"

namespace gridshield::power {

/// @brief Islands of a network under a branch/generator status; buffers sized once.
///
/// A bus is *live* when its island holds at least one in-service generator at a PV or slack
/// bus; every live island gets exactly one slack: the raw slack bus when it lies in the island
/// and has an in-service generator, otherwise the bus whose in-service generators have the
/// largest total p_max_mw (ties: lowest bus index). Buses of dead islands (no generator) and
/// raw isolated buses (type 4) are dropped: the power flow holds them at V = 0.
struct Islands {
  std::vector<int> island_of_bus;      ///< n_bus; -1 for raw isolated buses
  std::vector<std::uint8_t> live;      ///< n_bus; 1 if the bus's island has a slack
  std::vector<Index> slack_of_island;  ///< per island: slack bus index, or -1 (dead island)
  int n_islands = 0;                   ///< islands found (live and dead)
  int n_live = 0;                      ///< islands with a slack
  Index n_dead_buses = 0;              ///< buses dropped
  // adjacency of the full network (all branches), CSR: built once
  std::vector<Index> adj_start, adj_bus, adj_branch, stack;
  std::vector<double> gen_cap_of_bus;  ///< scratch, n_bus

  Islands() = default;
  /// @brief Sizes every buffer for `net` (allocates; not for the hot path).
  explicit Islands(const Network& net) {
    const std::size_t n = static_cast<std::size_t>(net.n_bus());
    island_of_bus.assign(n, -1);
    live.assign(n, 0);
    slack_of_island.assign(n, -1);
    stack.reserve(n);
    gen_cap_of_bus.assign(n, 0.0);
    std::vector<Index> deg(n + 1, 0);
    for (const Branch& b : net.branches) {
      ++deg[static_cast<std::size_t>(b.from)];
      ++deg[static_cast<std::size_t>(b.to)];
    }
    adj_start.assign(n + 1, 0);
    for (std::size_t i = 0; i < n; ++i) adj_start[i + 1] = adj_start[i] + deg[i];
    adj_bus.assign(static_cast<std::size_t>(adj_start[n]), 0);
    adj_branch.assign(static_cast<std::size_t>(adj_start[n]), 0);
    std::vector<Index> fill(adj_start.begin(), adj_start.end() - 1);
    for (std::size_t k = 0; k < net.branches.size(); ++k) {
      const Branch& b = net.branches[k];
      const auto f = static_cast<std::size_t>(b.from), t = static_cast<std::size_t>(b.to);
      adj_bus[static_cast<std::size_t>(fill[f])] = b.to;
      adj_branch[static_cast<std::size_t>(fill[f]++)] = static_cast<Index>(k);
      adj_bus[static_cast<std::size_t>(fill[t])] = b.from;
      adj_branch[static_cast<std::size_t>(fill[t]++)] = static_cast<Index>(k);
    }
  }
};

/// @brief True when branch k conducts: in service and neither end is a raw isolated bus.
inline bool branch_conducts(const Network& net, std::span<const std::uint8_t> branch_on,
                            std::size_t k) noexcept {
  const Branch& b = net.branches[k];
  return branch_on[k] != 0 &&
         net.buses[static_cast<std::size_t>(b.from)].type != BusType::isolated &&
         net.buses[static_cast<std::size_t>(b.to)].type != BusType::isolated;
}

/// @brief Finds islands and their slacks.
/// @param[in] branch_on  n_branch flags (1 = in service)
/// @param[in] gen_on     n_gen flags (1 = in service)
/// @param[in,out] isl    workspace built with Islands(net)
/// @note noexcept, allocation-free.
inline void find_islands(const Network& net, std::span<const std::uint8_t> branch_on,
                         std::span<const std::uint8_t> gen_on, Islands& isl) noexcept {
  const std::size_t n = static_cast<std::size_t>(net.n_bus());
  GRIDSHIELD_ASSERT(isl.island_of_bus.size() == n);
  std::fill(isl.island_of_bus.begin(), isl.island_of_bus.end(), -1);
  std::fill(isl.live.begin(), isl.live.end(), 0);
  std::fill(isl.slack_of_island.begin(), isl.slack_of_island.end(), -1);
  std::fill(isl.gen_cap_of_bus.begin(), isl.gen_cap_of_bus.end(), 0.0);
  for (std::size_t g = 0; g < net.generators.size(); ++g) {
    const Generator& gen = net.generators[g];
    const BusType t = net.buses[static_cast<std::size_t>(gen.bus)].type;
    if (gen_on[g] && (t == BusType::pv || t == BusType::slack))
      isl.gen_cap_of_bus[static_cast<std::size_t>(gen.bus)] += std::max(gen.p_max_mw, 1e-6);
  }
  int nis = 0;
  for (std::size_t s = 0; s < n; ++s) {
    if (isl.island_of_bus[s] >= 0 || net.buses[s].type == BusType::isolated) continue;
    const int id = nis++;
    isl.stack.clear();
    isl.stack.push_back(static_cast<Index>(s));
    isl.island_of_bus[s] = id;
    Index best = -1;
    double best_cap = 0.0;
    Index raw_slack = -1;
    while (!isl.stack.empty()) {
      const auto u = static_cast<std::size_t>(isl.stack.back());
      isl.stack.pop_back();
      const double cap = isl.gen_cap_of_bus[u];
      if (cap > 0.0) {
        if (net.buses[u].type == BusType::slack &&
            (raw_slack < 0 || static_cast<Index>(u) < raw_slack))
          raw_slack = static_cast<Index>(u);
        if (cap > best_cap || (cap == best_cap && static_cast<Index>(u) < best)) {
          best_cap = cap;
          best = static_cast<Index>(u);
        }
      }
      for (Index e = isl.adj_start[u]; e < isl.adj_start[u + 1]; ++e) {
        const auto k = static_cast<std::size_t>(isl.adj_branch[static_cast<std::size_t>(e)]);
        if (!branch_conducts(net, branch_on, k)) continue;
        const auto v = static_cast<std::size_t>(isl.adj_bus[static_cast<std::size_t>(e)]);
        if (isl.island_of_bus[v] < 0) {
          isl.island_of_bus[v] = id;
          isl.stack.push_back(static_cast<Index>(v));
        }
      }
    }
    isl.slack_of_island[static_cast<std::size_t>(id)] = raw_slack >= 0 ? raw_slack : best;
  }
  isl.n_islands = nis;
  isl.n_live = 0;
  for (int k = 0; k < nis; ++k)
    if (isl.slack_of_island[static_cast<std::size_t>(k)] >= 0) ++isl.n_live;
  isl.n_dead_buses = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const int id = isl.island_of_bus[i];
    isl.live[i] = (id >= 0 && isl.slack_of_island[static_cast<std::size_t>(id)] >= 0) ? 1 : 0;
    if (!isl.live[i]) ++isl.n_dead_buses;
  }
}

/// @brief One island of summarize_islands. Load is nominal (ZIP parts at 1 p.u.).
struct IslandLoad {
  Index n_buses = 0;
  int first_bus = 0;          ///< raw number of its first bus in bus order
  double load_mw = 0.0;       ///< MW
  double load_mvar = 0.0;     ///< Mvar
  int slack_bus = 0;          ///< raw number of its slack, 0 when it has no generation
  bool swing_in_data = true;  ///< the slack is a type-3 bus of the data (false: chosen)
};

/// @brief Islands of a network status with their load: what a power flow would leave unserved.
struct IslandSummary {
  std::vector<IslandLoad> islands;  ///< in island order of find_islands
  double unserved_mw = 0.0;         ///< load on islands without generation, MW
  int n_unserved = 0;               ///< islands without generation that carry load
  int n_without_swing = 0;          ///< islands with generation but no type-3 bus
  Index n_isolated = 0;             ///< type-4 buses (left out)
  double isolated_load_mw = 0.0;    ///< their load, MW
  /// True when a power flow would solve only part of the load or invent a swing bus.
  [[nodiscard]] bool islanded() const noexcept { return n_unserved > 0 || n_without_swing > 0; }
};

/// @brief Islands, their load and slack for a branch/unit status (allocates; for reports).
inline IslandSummary summarize_islands(const Network& net, std::span<const std::uint8_t> branch_on,
                                       std::span<const std::uint8_t> gen_on) {
  Islands isl(net);
  find_islands(net, branch_on, gen_on, isl);
  IslandSummary s;
  s.islands.resize(static_cast<std::size_t>(isl.n_islands));
  for (std::size_t i = 0; i < net.buses.size(); ++i) {
    const Bus& b = net.buses[i];
    const double p = b.load_p_mw + b.load_ip_mw + b.load_yp_mw;
    const double q = b.load_q_mvar + b.load_iq_mvar - b.load_yq_mvar;
    const int k = isl.island_of_bus[i];
    if (k < 0) {
      ++s.n_isolated;
      s.isolated_load_mw += p;
      continue;
    }
    IslandLoad& il = s.islands[static_cast<std::size_t>(k)];
    if (il.n_buses++ == 0) il.first_bus = b.number;
    il.load_mw += p;
    il.load_mvar += q;
  }
  for (std::size_t k = 0; k < s.islands.size(); ++k) {
    IslandLoad& il = s.islands[k];
    const Index slack = isl.slack_of_island[k];
    if (slack < 0) {
      il.slack_bus = 0;
      il.swing_in_data = false;
      if (il.load_mw != 0.0 || il.load_mvar != 0.0) {
        ++s.n_unserved;
        s.unserved_mw += il.load_mw;
      }
      continue;
    }
    const Bus& sb = net.buses[static_cast<std::size_t>(slack)];
    il.slack_bus = sb.number;
    il.swing_in_data = sb.type == BusType::slack;
    if (!il.swing_in_data) ++s.n_without_swing;
  }
  return s;
}

}  // namespace gridshield::power
