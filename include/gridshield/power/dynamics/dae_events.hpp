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
#include <string>

#include "gridshield/core/config.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/dynamics/dynamics_data.hpp"
#include "gridshield/power/dynamics/dynamics_model.hpp"
#include "gridshield/power/dynamics/loads.hpp"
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

/// @brief Whether a load step (p_mw, q_mvar) at bus i stays a constant impedance under the
/// model's load model: every share 0, or no constant-power/current share of a nonzero part.
inline bool load_step_is_impedance(const DynamicsModel& m, Index i, double p_mw,
                                   double q_mvar) noexcept {
  (void)i;
  const LoadModel& lm = m.loads;
  return !((p_mw != 0.0 && lm.p_power + lm.p_current > 0.0) ||
           (q_mvar != 0.0 && lm.q_power + lm.q_current > 0.0));
}

/// @brief Add a load step at bus i: p_mw MW and q_mvar Mvar consumed at the initial voltage
/// magnitude, split by the model's load model as the initial loads are (constant power,
/// constant current at the initial voltage, the rest constant impedance).
/// @throws ConfigError when the step has a constant-power or constant-current part and bus i
/// has no nonlinear load (it is not a bus of the reduced network).
/// @note Allocates: event time only.
inline void add_load(const DynamicsModel& m, DynamicsData& d, Index i, double p_mw, double q_mvar) {
  GRIDSHIELD_ASSERT(i >= 0 && i < m.n_bus());
  if (m.loads.all_impedance()) {
    const double vm2 = std::norm(m.grid.v_pu[static_cast<std::size_t>(i)]);
    d.load_y[static_cast<std::size_t>(i)] +=
        Complex(p_mw, -q_mvar) / m.grid.base_mva / (vm2 > 0 ? vm2 : 1.0);
    rebuild_network(m, d);
    return;
  }
  const Complex s(p_mw / m.grid.base_mva, q_mvar / m.grid.base_mva);
  const Index l = m.load_of(i);
  if (l < 0) {
    if (!load_step_is_impedance(m, i, p_mw, q_mvar))
      throw ConfigError("load step at bus " +
                        std::to_string(m.grid.bus_number[static_cast<std::size_t>(i)]) +
                        ": the bus has no load in the case, so it is not a bus of the reduced "
                        "network and cannot take a constant-power or constant-current load "
                        "(docs/plant.md#network-and-loads)");
    const double vm2 = std::norm(m.grid.v_pu[static_cast<std::size_t>(i)]);
    d.load_y[static_cast<std::size_t>(i)] += std::conj(s) / (vm2 > 0 ? vm2 : 1.0);
    rebuild_network(m, d);
    return;
  }
  Complex sp, si, yz;
  split_load(m.loads, s, m.load_v0[static_cast<std::size_t>(l)], sp, si, yz);
  d.load_y[static_cast<std::size_t>(i)] += yz;
  d.load_sp[static_cast<std::size_t>(l)] += sp;
  d.load_si[static_cast<std::size_t>(l)] += si;
  rebuild_network(m, d);
}

/// @brief Scale every load by `s`, its admittance and its constant-power and constant-current
/// parts (load-scale randomisation when re-initialising). @note Allocates: event time only.
inline void scale_loads(const DynamicsModel& m, DynamicsData& d, double s) {
  for (auto& y : d.load_y) y *= s;
  for (auto& p : d.load_sp) p *= s;
  for (auto& p : d.load_si) p *= s;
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
