// SPDX-License-Identifier: MIT
// The exact Kron reduction of the dynamic network onto the generator buses, with its islands:
// Y_red V_g = I_N(x) and V_n = K V_g (docs/plant.md#network-and-loads).
//
// Every machine is a Norton source E''/Z_source in parallel with 1/Z_source at its bus and every
// load a constant admittance, so the network is linear in the bus voltages, Y_aug V = I_N(x),
// with I_N nonzero only at generator buses. Partitioning the buses into generator buses (g) and
// the others (n), Y_red = Y_gg + Y_gn K with K = -Y_nn^{-1} Y_ng. Islands: buses are grouped by
// the in-service branches; an island without an in-service machine is dead (its buses are
// decoupled and held at V = 0, its branches carry nothing).
#pragma once

#include <cstdint>
#include <numeric>
#include <vector>

#include <Eigen/Dense>

#include "gridshield/core/types.hpp"
#include "gridshield/power/dynamics/grid_data.hpp"
#include "gridshield/power/dynamics/unit.hpp"

namespace gridshield::power::dynamics {

/// @brief The reduction for one topology, unit status and set of load admittances.
/// Sizes follow the bus partition (n_gen_bus = g, the other buses n), which never changes.
struct NetworkReduction {
  std::vector<std::uint8_t> alive;     ///< per bus: 1 when its island has an in-service machine
  int n_islands = 0;                   ///< islands with an in-service machine
  MatC y_red;                          ///< (g, g) reduced admittance, system base
  MatC k;                              ///< (n, g) V_n = K V_g
  MatX y_red_real;                     ///< (2g, 2g) real form of Y_red: g_y of the DAE
  Eigen::PartialPivLU<MatC> y_red_lu;  ///< factors of y_red (the algebraic solve)
};

/// @brief Build islands, Y_aug and its exact reduction into `r`.
/// @param grid the network; @param units the units' constants (Norton admittances, buses);
/// @param states the units' service status (one per unit); @param gen_buses, @param other_buses
/// the bus partition (bus indices); @param branch_on per branch, 1 in service;
/// @param load_y per bus, the load admittance (system base).
/// @note Allocates (dense Y_aug and its blocks): event and set-up time only.
inline void reduce_network(const GridData& grid, const std::vector<UnitModel>& units,
                           const std::vector<UnitState>& states,
                           const std::vector<Index>& gen_buses,
                           const std::vector<Index>& other_buses,
                           const std::vector<std::uint8_t>& branch_on,
                           const std::vector<Complex>& load_y, NetworkReduction& r) {
  const Index nb = grid.n_bus();
  const auto ng = static_cast<Index>(gen_buses.size());
  const auto nn = static_cast<Index>(other_buses.size());
  // islands by union-find over in-service branches
  std::vector<Index> parent(static_cast<std::size_t>(nb));
  std::iota(parent.begin(), parent.end(), Index{0});
  auto find = [&](Index a) {
    while (parent[static_cast<std::size_t>(a)] != a)
      a = parent[static_cast<std::size_t>(a)] =
          parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(a)])];
    return a;
  };
  for (std::size_t k = 0; k < grid.branches.size(); ++k) {
    if (!branch_on[k]) continue;
    const Index a = find(grid.branches[k].from), b = find(grid.branches[k].to);
    if (a != b) parent[static_cast<std::size_t>(a)] = b;
  }
  std::vector<std::uint8_t> root_alive(static_cast<std::size_t>(nb), 0);
  for (std::size_t u = 0; u < units.size(); ++u)
    if (states[u].in_service)
      root_alive[static_cast<std::size_t>(
          find(gen_buses[static_cast<std::size_t>(units[u].gbus)]))] = 1;
  r.alive.assign(static_cast<std::size_t>(nb), 0);
  std::vector<std::uint8_t> is_root(static_cast<std::size_t>(nb), 0);
  r.n_islands = 0;
  for (Index i = 0; i < nb; ++i) {
    const Index root = find(i);
    r.alive[static_cast<std::size_t>(i)] = root_alive[static_cast<std::size_t>(root)];
    if (!is_root[static_cast<std::size_t>(root)] && root_alive[static_cast<std::size_t>(root)]) {
      is_root[static_cast<std::size_t>(root)] = 1;
      ++r.n_islands;
    }
  }
  // dense Y_aug
  MatC yaug = MatC::Zero(nb, nb);
  for (Index i = 0; i < nb; ++i)
    yaug(i, i) += grid.shunt_pu[static_cast<std::size_t>(i)] + load_y[static_cast<std::size_t>(i)];
  for (std::size_t k = 0; k < grid.branches.size(); ++k) {
    if (!branch_on[k]) continue;
    const GridBranch& b = grid.branches[k];
    yaug(b.from, b.from) += b.yff;
    yaug(b.from, b.to) += b.yft;
    yaug(b.to, b.from) += b.ytf;
    yaug(b.to, b.to) += b.ytt;
  }
  for (std::size_t u = 0; u < units.size(); ++u)
    if (states[u].in_service) {
      const Index b = gen_buses[static_cast<std::size_t>(units[u].gbus)];
      yaug(b, b) += units[u].y_sys;
    }
  // dead buses: decouple, V = 0
  for (Index i = 0; i < nb; ++i)
    if (!r.alive[static_cast<std::size_t>(i)]) {
      yaug.row(i).setZero();
      yaug.col(i).setZero();
      yaug(i, i) = 1.0;
    }
  const auto gb = [&](Index a) { return gen_buses[static_cast<std::size_t>(a)]; };
  const auto ob = [&](Index a) { return other_buses[static_cast<std::size_t>(a)]; };
  MatC ygg(ng, ng), ygn(ng, nn), yng(nn, ng), ynn(nn, nn);
  for (Index a = 0; a < ng; ++a) {
    for (Index b = 0; b < ng; ++b) ygg(a, b) = yaug(gb(a), gb(b));
    for (Index b = 0; b < nn; ++b) ygn(a, b) = yaug(gb(a), ob(b));
  }
  for (Index a = 0; a < nn; ++a) {
    for (Index b = 0; b < ng; ++b) yng(a, b) = yaug(ob(a), gb(b));
    for (Index b = 0; b < nn; ++b) ynn(a, b) = yaug(ob(a), ob(b));
  }
  if (nn > 0) {
    Eigen::PartialPivLU<MatC> lu(ynn);
    r.k = -lu.solve(yng);
    r.y_red = ygg + ygn * r.k;
  } else {
    r.k = MatC::Zero(0, ng);
    r.y_red = ygg;
  }
  // real form of Y_red for the Schur complement
  r.y_red_real.resize(2 * ng, 2 * ng);
  for (Index a = 0; a < ng; ++a)
    for (Index b = 0; b < ng; ++b) {
      const Complex c = r.y_red(a, b);
      r.y_red_real(2 * a, 2 * b) = c.real();
      r.y_red_real(2 * a, 2 * b + 1) = -c.imag();
      r.y_red_real(2 * a + 1, 2 * b) = c.imag();
      r.y_red_real(2 * a + 1, 2 * b + 1) = c.real();
    }
  r.y_red_lu.compute(r.y_red);
}

}  // namespace gridshield::power::dynamics
