// SPDX-License-Identifier: MIT
// The run-time changes of a DynamicsData: branch and unit status, load steps, inertia and
// damping, references, and the rebuild of the network reduction they need.
//
// They change the data only (the model stays shared and constant, dynamics_model.hpp). Those
// that change the network (set_branch, set_unit_in_service, add_load, scale_loads) rebuild the
// reduction and allocate: event time, never inside a step. The others are noexcept and
// allocation-free. After any of them the algebraic state is stale until solve_algebraic
// (dae_eval.hpp) and an integrator must restart (docs/plant.md#events).
#pragma once

#include <complex>
#include <cstdint>

#include "gridshield/core/config.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/dynamics/dynamics_data.hpp"
#include "gridshield/power/dynamics/dynamics_model.hpp"
#include "gridshield/power/dynamics/network_reduction.hpp"

namespace gridshield::power::dynamics {

/// @brief Rebuild islands, Y_aug and its exact reduction from d's branch status, unit service
/// and loads; bumps d.topology_version. @note Allocates: event time only.
inline void rebuild_network(const DynamicsModel& m, DynamicsData& d) {
  reduce_network(m.grid, m.units, d.units, m.gen_buses, m.other_buses, d.branch_on, d.load_y,
                 d.reduction);
  ++d.topology_version;
}

/// Mark a parameter change a Jacobian sees (bumps d.parameter_version).
inline void touch_parameters(DynamicsData& d) noexcept {
  ++d.parameter_version;
}

/// @brief Set branch k in (`on`) or out of service and rebuild the reduction.
/// @note Allocates: event time only.
inline void set_branch(const DynamicsModel& m, DynamicsData& d, Index k, bool on) {
  GRIDSHIELD_ASSERT(k >= 0 && k < static_cast<Index>(d.branch_on.size()));
  d.branch_on[static_cast<std::size_t>(k)] = on ? 1 : 0;
  rebuild_network(m, d);
}

/// @brief Trip (or restore) unit u: its Norton source and admittance leave the network, its
/// states freeze. @note Allocates: event time only.
inline void set_unit_in_service(const DynamicsModel& m, DynamicsData& d, Index u, bool on) {
  GRIDSHIELD_ASSERT(u >= 0 && u < m.n_units());
  d.units[static_cast<std::size_t>(u)].in_service = on;
  rebuild_network(m, d);
  touch_parameters(d);
}

/// @brief Add a load step at bus i: p_mw MW and q_mvar Mvar consumed at the initial voltage
/// magnitude, folded into the constant admittance as the initial loads are.
/// @note Allocates: event time only.
inline void add_load(const DynamicsModel& m, DynamicsData& d, Index i, double p_mw, double q_mvar) {
  GRIDSHIELD_ASSERT(i >= 0 && i < m.n_bus());
  const double vm2 = std::norm(m.grid.v_pu[static_cast<std::size_t>(i)]);
  d.load_y[static_cast<std::size_t>(i)] +=
      Complex(p_mw, -q_mvar) / m.grid.base_mva / (vm2 > 0 ? vm2 : 1.0);
  rebuild_network(m, d);
}

/// @brief Scale every load admittance by `s` (load-scale randomisation when re-initialising).
/// @note Allocates: event time only.
inline void scale_loads(const DynamicsModel& m, DynamicsData& d, double s) {
  for (auto& y : d.load_y) y *= s;
  rebuild_network(m, d);
}

/// @brief Set unit u's inertia h_s (s) and damping d_pu (p.u.), both on MBASE.
/// @note noexcept, allocation-free.
inline void set_unit_hd(const DynamicsModel& m, DynamicsData& d, Index u, double h_s,
                        double d_pu) noexcept {
  GRIDSHIELD_ASSERT(u >= 0 && u < m.n_units());
  (void)m;
  d.units[static_cast<std::size_t>(u)].h_s = h_s;
  d.units[static_cast<std::size_t>(u)].d_pu = d_pu;
  touch_parameters(d);
}

/// @brief Set unit u's reference (governor P_ref or Pm-lag target), p.u. MBASE.
/// @note noexcept, allocation-free.
inline void set_unit_reference(const DynamicsModel& m, DynamicsData& d, Index u,
                               double p_ref_pu) noexcept {
  GRIDSHIELD_ASSERT(u >= 0 && u < m.n_units());
  (void)m;
  d.units[static_cast<std::size_t>(u)].p_ref = p_ref_pu;
}

/// @brief Set the voltage reference of unit u's exciter, p.u. (no effect on a unit without
/// exciter). @note noexcept, allocation-free.
inline void set_unit_voltage_reference(const DynamicsModel& m, DynamicsData& d, Index u,
                                       double vref_pu) noexcept {
  GRIDSHIELD_ASSERT(u >= 0 && u < m.n_units());
  (void)m;
  d.units[static_cast<std::size_t>(u)].vref = vref_pu;
}

}  // namespace gridshield::power::dynamics
