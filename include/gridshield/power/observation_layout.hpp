// SPDX-License-Identifier: MIT
// power::ObservationLayout: where each observation block starts (docs/observation.md#layout).
//
// Order (fixed, docs/observation.md#layout): V (n_bus, p.u.), theta (n_bus, rad), f_coi (1, Hz),
// P_branch (n_branch, MW at the from end), P_gen (n_gen, MW), P_load (n_bus, MW), ACE (n_area, MW).
// For the NPCC case: 140 + 140 + 1 + 233 + 48 + 140 + 6 = 708, P_gen at 514, ACE at 702.
#pragma once

#include "gridshield/core/types.hpp"
#include "gridshield/power/network.hpp"

namespace gridshield::power {

/// Offsets (first index) and sizes of the observation blocks.
struct ObservationLayout {
  Index n_bus = 0, n_branch = 0, n_gen = 0, n_area = 0;
  Index v = 0;         ///< |V| of bus 0, p.u.
  Index theta = 0;     ///< angle of bus 0, rad
  Index f_coi = 0;     ///< centre-of-inertia frequency, Hz
  Index p_branch = 0;  ///< from-end active flow of branch 0, MW
  Index p_gen = 0;     ///< terminal active power of unit 0, MW
  Index p_load = 0;    ///< load of bus 0, MW
  Index ace = 0;       ///< ACE of area 0, MW
  Index size = 0;      ///< total length
};

/// @brief The layout of docs/observation.md#layout for given block sizes.
constexpr ObservationLayout observation_layout(Index n_bus, Index n_branch, Index n_gen,
                                               Index n_area) noexcept {
  ObservationLayout l;
  l.n_bus = n_bus;
  l.n_branch = n_branch;
  l.n_gen = n_gen;
  l.n_area = n_area;
  l.v = 0;
  l.theta = n_bus;
  l.f_coi = 2 * n_bus;
  l.p_branch = l.f_coi + 1;
  l.p_gen = l.p_branch + n_branch;
  l.p_load = l.p_gen + n_gen;
  l.ace = l.p_load + n_bus;
  l.size = l.ace + n_area;
  return l;
}

/// @brief The layout (docs/observation.md#layout) of `net`'s observation (one ACE per area).
inline ObservationLayout observation_layout(const Network& net) noexcept {
  return observation_layout(net.n_bus(), net.n_branch(), net.n_gen(),
                            static_cast<Index>(net.areas.size()));
}

static_assert(observation_layout(140, 233, 48, 6).size == 708);
static_assert(observation_layout(140, 233, 48, 6).p_gen == 514);
static_assert(observation_layout(140, 233, 48, 6).ace == 702);

}  // namespace gridshield::power
