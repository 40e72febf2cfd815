// SPDX-License-Identifier: MIT
// The N-1 outage list of paper/n1_static and paper/n1_closed_loop: the most loaded branches and
// the largest units of a solved base case.
#pragma once

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "gridshield/power/contingency.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/powerflow.hpp"

namespace paper {

/// One outage of the list and the base-case MW it takes out (branch: the larger end's |P|;
/// unit: its output).
struct N1Outage {
  gridshield::power::Contingency c;
  double base_mw = 0.0;
};

/// @brief The `top` branches with the largest base-case |P| (larger end), then the `top` units
/// with the largest p_max_mw; ties keep the raw order (stable sort).
inline std::vector<N1Outage> n1_outages(const gridshield::power::Network& net,
                                        const gridshield::power::PowerFlowData& base, int top) {
  using gridshield::Index;
  using gridshield::power::Contingency;
  std::vector<N1Outage> list;
  auto flow = [&](Index k) {
    return std::max(std::fabs(base.p_from_mw[k]), std::fabs(base.p_to_mw[k]));
  };
  std::vector<Index> br(static_cast<std::size_t>(net.n_branch()));
  std::iota(br.begin(), br.end(), Index{0});
  std::stable_sort(br.begin(), br.end(), [&](Index x, Index y) { return flow(x) > flow(y); });
  for (int i = 0; i < std::min<int>(top, static_cast<int>(br.size())); ++i) {
    const auto& b = net.branches[static_cast<std::size_t>(br[static_cast<std::size_t>(i)])];
    Contingency c;
    c.kind = Contingency::Kind::branch;
    c.index = br[static_cast<std::size_t>(i)];
    c.label = std::string(b.is_transformer ? "transformer " : "line ") +
              std::to_string(b.from_number) + "-" + std::to_string(b.to_number) + " (" + b.ckt +
              ")";
    list.push_back({c, flow(c.index)});
  }
  std::vector<Index> un(static_cast<std::size_t>(net.n_gen()));
  std::iota(un.begin(), un.end(), Index{0});
  std::stable_sort(un.begin(), un.end(), [&](Index x, Index y) {
    return net.generators[static_cast<std::size_t>(x)].p_max_mw >
           net.generators[static_cast<std::size_t>(y)].p_max_mw;
  });
  for (int i = 0; i < std::min<int>(top, static_cast<int>(un.size())); ++i) {
    const auto& g = net.generators[static_cast<std::size_t>(un[static_cast<std::size_t>(i)])];
    Contingency c;
    c.kind = Contingency::Kind::generator;
    c.index = un[static_cast<std::size_t>(i)];
    c.label = "unit " + std::to_string(g.bus_number) + " '" + g.id + "'";
    list.push_back({c, base.gen_p_mw[c.index]});
  }
  return list;
}

}  // namespace paper
