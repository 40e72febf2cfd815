// SPDX-License-Identifier: MIT
// DynamicsData: the run-time state of the power-system DAE (x, y, the units' references,
// holds, inertia and service, branch status, loads, the current network reduction) and every
// scratch buffer the evaluation functions need, sized by DynamicsData(const DynamicsModel&).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "gridshield/core/types.hpp"
#include "gridshield/power/dynamics/dynamics_model.hpp"
#include "gridshield/power/dynamics/network_reduction.hpp"
#include "gridshield/power/dynamics/unit.hpp"

namespace gridshield::power::dynamics {

/// @brief Everything of one simulation of a DynamicsModel that changes at run time.
///
/// Built at the model's initial equilibrium; the free functions of dae_eval.hpp read it and the
/// event functions of dae_events.hpp change it. Why the network reduction is here and not in the
/// model: dynamics_model.hpp, header comment. Owns no reference to its model, so copies are
/// independent simulations of the same model.
struct DynamicsData {
  VecX x;  ///< (n_states) differential states, layout UnitModel::off
  VecX y;  ///< (2 n_gen_bus) generator-bus voltages, [Re V_g; Im V_g] interleaved, p.u.
  std::vector<UnitState> units;         ///< per unit: service, holds, H, D, references
  std::vector<std::uint8_t> branch_on;  ///< per branch: 1 in service
  std::vector<Complex> load_y;          ///< per bus: load admittance, system base
  /// Per nonlinear load of the model (DynamicsModel::load_bus): constant-power part and
  /// constant-current part (its power at the initial voltage), system base. Empty when every
  /// load is a constant impedance.
  std::vector<Complex> load_sp, load_si;
  NetworkReduction reduction;  ///< of the present branch_on, units, load_y
  /// Bumped by every rebuild of the reduction (solvers refresh their Jacobian when it changes).
  long topology_version = 0;
  /// Bumped whenever parameters (H, D, service...) change in a way a Jacobian sees.
  long parameter_version = 0;
  // scratch
  /// (n_gen_bus), (n_other_bus): bus_voltages' generator-bus and other-bus phasors. Scratch,
  /// not state, hence mutable: bus_voltages on a const data writes them (one data per thread).
  mutable VecC vg_scratch, vn_scratch;
  /// (n_gen_bus) solve_algebraic's Norton injections and generator-bus phasors (mutable
  /// scratch, as vg_scratch: solve_algebraic writes them on a const data).
  mutable VecC inj_scratch, sol_scratch;
  /// solve_algebraic's Newton with nonlinear loads: residual, update, start (2 n_gen_bus), Jacobian
  /// and its factors (2 n_gen_bus square); empty without nonlinear loads. Mutable scratch (as
  /// vg_scratch) so that a const data can be re-solved (the collapse monitor's check).
  mutable VecX alg_g, alg_dy, alg_y0;
  mutable MatX alg_jac;
  mutable Eigen::PartialPivLU<MatX> alg_lu;

  DynamicsData() = default;
  /// @brief The data of `m` at its initial equilibrium (x0, y0, base-case status and loads).
  explicit DynamicsData(const DynamicsModel& m)
      : x(m.x0),
        y(m.y0),
        units(m.unit_state0),
        branch_on(m.branch_on0),
        load_y(m.load_y0),
        reduction(m.reduction0),
        vg_scratch(VecC::Zero(m.n_gen_bus())),
        vn_scratch(VecC::Zero(m.n_other_bus())),
        inj_scratch(VecC::Zero(m.n_gen_bus())),
        sol_scratch(VecC::Zero(m.n_gen_bus())) {
    if (m.n_loads() > 0) {
      load_sp = m.load_sp0;
      load_si = m.load_si0;
      const Index ny = 2 * m.n_gen_bus();
      alg_g = VecX::Zero(ny);
      alg_dy = VecX::Zero(ny);
      alg_y0 = VecX::Zero(ny);
      alg_jac = MatX::Zero(ny, ny);
      alg_lu = Eigen::PartialPivLU<MatX>(ny);
    }
  }
};

/// @brief Whether `d` has the sizes of `m` (a debug check before the free functions).
inline bool is_compatible(const DynamicsModel& m, const DynamicsData& d) noexcept {
  const Index ng = m.n_gen_bus(), nn = m.n_other_bus();
  return d.x.size() == m.n_states() && d.y.size() == 2 * ng &&
         static_cast<Index>(d.units.size()) == m.n_units() &&
         d.branch_on.size() == m.grid.branches.size() &&
         static_cast<Index>(d.load_y.size()) == m.n_bus() &&
         static_cast<Index>(d.reduction.alive.size()) == m.n_bus() &&
         d.reduction.y_red.rows() == ng && d.reduction.y_red.cols() == ng &&
         d.reduction.k.rows() == nn && d.reduction.k.cols() == ng &&
         d.reduction.y_red_real.rows() == 2 * ng && d.vg_scratch.size() == ng &&
         d.vn_scratch.size() == nn && d.inj_scratch.size() == ng && d.sol_scratch.size() == ng &&
         static_cast<Index>(d.load_sp.size()) == m.n_loads() &&
         static_cast<Index>(d.load_si.size()) == m.n_loads();
}

}  // namespace gridshield::power::dynamics
