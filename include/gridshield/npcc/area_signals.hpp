// SPDX-License-Identifier: MIT
// Per-area signals of the NPCC plant that the observation of docs/observation.md#layout does not
// carry directly: area frequencies (inertia-weighted mean rotor speed of the area's units) and the
// flow across the interface between two areas (sum of the tie branches' from-end flows, signed
// a -> b).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/power/observation_layout.hpp"

namespace gridshield::npcc {

/// @brief Frequency of each area now, Hz (6): f0 * sum_i H_i S_i w_i / sum_i H_i S_i over the
/// area's in-service units (w_i the rotor speed, p.u.); f0 where an area has none in service.
inline VecX area_frequencies_hz(const power::Npcc140Plant& p) {
  const Index na = power::Npcc140Plant::kAreas;
  VecX num = VecX::Zero(na), den = VecX::Zero(na);
  const auto& units = p.dae().units();
  for (Index k = 0; k < p.action_dim(); ++k) {
    const auto& un = units[static_cast<std::size_t>(k)];
    if (!un.in_service) continue;
    const Index a = p.unit_area()[static_cast<std::size_t>(k)];
    const double w = un.h_s * un.mbase_mva;
    num[a] += w * p.unit_speed_pu()[k];
    den[a] += w;
  }
  const double f0 = p.network().base_freq_hz;
  VecX f(na);
  for (Index a = 0; a < na; ++a) f[a] = den[a] > 0 ? f0 * num[a] / den[a] : f0;
  return f;
}

/// @brief Position (0..5) of the area named `name` (trailing blanks ignored).
/// @throws ConfigError when no area has that name.
inline Index area_index(const power::Network& net, const std::string& name) {
  for (std::size_t a = 0; a < net.areas.size(); ++a) {
    std::string s = net.areas[a].name;
    while (!s.empty() && s.back() == ' ') s.pop_back();
    if (s == name) return static_cast<Index>(a);
  }
  throw ConfigError("npcc::area_index: no area named '" + name + "'");
}

/// The branches between two areas with the sign that orients their flow from a to b.
struct Interface {
  std::vector<std::pair<Index, double>> branches;  ///< (branch index, +1 or -1)
  Index p_branch_offset = 0;                       ///< where P_branch starts in the observation
  /// @brief Flow a -> b, MW, from an observation (from-end flows; a tripped branch reads 0).
  [[nodiscard]] double flow_mw(const VecX& obs) const noexcept {
    double s = 0.0;
    for (const auto& [k, sign] : branches) s += sign * obs[p_branch_offset + k];
    return s;
  }
};

/// @brief The interface between areas `a` and `b` of `plant` (positions, see area_index).
inline Interface make_interface(const power::Npcc140Plant& plant, Index a, Index b) {
  Interface it;
  it.p_branch_offset = power::observation_layout(plant.network()).p_branch;
  const auto& net = plant.network();
  for (std::size_t k = 0; k < net.branches.size(); ++k) {
    const Index af = plant.bus_area()[static_cast<std::size_t>(net.branches[k].from)];
    const Index at = plant.bus_area()[static_cast<std::size_t>(net.branches[k].to)];
    if (af == a && at == b) it.branches.emplace_back(static_cast<Index>(k), 1.0);
    if (af == b && at == a) it.branches.emplace_back(static_cast<Index>(k), -1.0);
  }
  return it;
}

}  // namespace gridshield::npcc
