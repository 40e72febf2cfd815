// SPDX-License-Identifier: MIT
// DaeSystem: the power-system DAE as one object, a convenience that owns one DynamicsModel and
// one DynamicsData and forwards to the free functions over them.
//
// The DAE: GENROU/GENSAL/GENCLS machines with an IEEEX1, EXDC2 or SEXS exciter and a TGOV1 or
// IEEEG1 governor (or a 0.5 s Pm lag), loads (constant impedance by default, optionally with
// constant-power and constant-current shares, loads.hpp), and the network algebraic equations,
// reduced exactly onto the generator buses and the buses of the nonlinear loads
// (network_reduction.hpp):
//     dx/dt = f(x, y),     0 = g(x, y) = Y_red y - I_N(x) + I_L(y).
// The pieces, each in its own header: the constants in DynamicsModel (dynamics_model.hpp, which
// also says why the reduction is data), the run-time state and workspace in DynamicsData
// (dynamics_data.hpp), f, g, voltages, currents, limiters and the algebraic solve in
// dae_eval.hpp, the events in dae_events.hpp (docs/plant.md#dynamics-model-and-data). Code that
// wants several simulations of one model, or a cheap perturbed copy, uses those directly; DaeSystem
// keeps the single-simulation interface the plant and the analyses were written against.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "gridshield/core/types.hpp"
#include "gridshield/power/dynamics/dae_eval.hpp"
#include "gridshield/power/dynamics/dae_events.hpp"
#include "gridshield/power/dynamics/dynamics_data.hpp"
#include "gridshield/power/dynamics/dynamics_model.hpp"
#include "gridshield/power/dynamics/grid_data.hpp"
#include "gridshield/power/dynamics/unit.hpp"
#include "gridshield/power/io/psse_dyr.hpp"

namespace gridshield::power::dynamics {

class TrapezoidSolver;

/// @brief The DAE of a power system: one DynamicsModel, one DynamicsData, and the free
/// functions of dae_eval.hpp and dae_events.hpp as members.
///
/// Owns both by value (copies are independent simulations; a TrapezoidSolver bound to it holds
/// its address, so it must not move while one is). units() is a copy of the model's and the
/// data's per-unit values in one record each, refreshed by every member that changes the latter
/// (and by a TrapezoidSolver bound to it, for the limiter holds).
class DaeSystem {
 public:
  using MatU = dynamics::MatU;
  using MatU2 = dynamics::MatU2;
  using Mat2U = dynamics::Mat2U;
  using VecU = dynamics::VecU;
  using MatC = dynamics::MatC;
  using VecC = dynamics::VecC;

  DaeSystem() = default;

  /// @brief Build the DAE for `grid` with the dynamic data `dyr` and initialise it from the
  /// solved flow in `grid` with every derivative zero.
  /// @throws ConfigError when a generator has no machine record, a record names no generator,
  ///         or a machine cannot be initialised.
  /// @param loads the load model (default: constant impedances, dynamics/loads.hpp).
  DaeSystem(const GridData& grid, const DyrCase& dyr, const LoadModel& loads = {})
      : model_(grid, dyr, loads), data_(model_) {
    units_.reserve(model_.units.size());
    for (std::size_t u = 0; u < model_.units.size(); ++u)
      units_.push_back(make_unit(model_.units[u], data_.units[u]));
  }

  /// The constants (pass to the free functions).
  [[nodiscard]] const DynamicsModel& model() const noexcept { return model_; }
  /// The run-time state and workspace (pass to the free functions that read it).
  [[nodiscard]] const DynamicsData& data() const noexcept { return data_; }

  // ------------------------------------------------------------------ sizes and access
  [[nodiscard]] Index n_states() const noexcept { return model_.n_states(); }
  [[nodiscard]] Index n_units() const noexcept { return model_.n_units(); }
  [[nodiscard]] Index n_bus() const noexcept { return model_.n_bus(); }
  [[nodiscard]] Index n_gen_bus() const noexcept { return model_.n_gen_bus(); }
  [[nodiscard]] const std::vector<Unit>& units() const noexcept { return units_; }
  [[nodiscard]] const GridData& grid() const noexcept { return model_.grid; }
  [[nodiscard]] double w0() const noexcept { return model_.w0; }
  /// Differential states (layout: see Unit::off).
  [[nodiscard]] const VecX& x() const noexcept { return data_.x; }
  [[nodiscard]] VecX& x_mut() noexcept { return data_.x; }
  /// Algebraic states: generator-bus voltages, [Re V_g; Im V_g] interleaved (2 n_gen_bus).
  [[nodiscard]] const VecX& y() const noexcept { return data_.y; }
  [[nodiscard]] VecX& y_mut() noexcept { return data_.y; }
  /// Generator-bus index -> bus index.
  [[nodiscard]] const std::vector<Index>& gen_buses() const noexcept { return model_.gen_buses; }
  /// Per-state names ("GENROU_21_1.delta", ...), built at construction.
  [[nodiscard]] const std::vector<std::string>& state_names() const noexcept {
    return model_.state_names;
  }
  /// Initialisation notes (limits widened because the data violate them, ...).
  [[nodiscard]] const std::vector<std::string>& init_notes() const noexcept {
    return model_.init_notes;
  }
  [[nodiscard]] const std::vector<std::uint8_t>& branch_status() const noexcept {
    return data_.branch_on;
  }
  /// Per-bus: 1 when the bus lies in an island with an in-service machine.
  [[nodiscard]] const std::vector<std::uint8_t>& bus_alive() const noexcept {
    return data_.reduction.alive;
  }
  [[nodiscard]] int n_islands() const noexcept { return data_.reduction.n_islands; }
  [[nodiscard]] const std::vector<GenrouParams>& genrou() const noexcept { return model_.genrou; }
  [[nodiscard]] const std::vector<GenclsParams>& gencls() const noexcept { return model_.gencls; }
  [[nodiscard]] const std::vector<Ieeex1Params>& ieeex1() const noexcept { return model_.ieeex1; }
  [[nodiscard]] const std::vector<Tgov1Params>& tgov1() const noexcept { return model_.tgov1; }
  /// Effective TGOV1 valve limits and layout (limits widened at initialisation when the data
  /// violate them).
  [[nodiscard]] const std::vector<Tgov1Const>& tgov1_const() const noexcept {
    return model_.tgov1_const;
  }
  [[nodiscard]] const std::vector<GensalParams>& gensal() const noexcept { return model_.gensal; }
  [[nodiscard]] const std::vector<Exdc2Params>& exdc2() const noexcept { return model_.exdc2; }
  [[nodiscard]] const std::vector<SexsParams>& sexs() const noexcept { return model_.sexs; }
  [[nodiscard]] const std::vector<Ieeeg1Params>& ieeeg1() const noexcept { return model_.ieeeg1; }
  /// Effective EXDC2 constants (KE when automatic, per-Vt limits widened at initialisation).
  [[nodiscard]] const std::vector<Exdc2Const>& exdc2_const() const noexcept {
    return model_.exdc2_const;
  }
  /// Effective SEXS layout and Efd limits.
  [[nodiscard]] const std::vector<SexsConst>& sexs_const() const noexcept {
    return model_.sexs_const;
  }
  /// Effective IEEEG1 layout and valve limits.
  [[nodiscard]] const std::vector<Ieeeg1Const>& ieeeg1_const() const noexcept {
    return model_.ieeeg1_const;
  }
  [[nodiscard]] const std::vector<Complex>& load_admittance() const noexcept {
    return data_.load_y;
  }

  /// Mechanical power of unit u (p.u. MBASE) at states x.
  [[nodiscard]] double unit_pm(Index u, const double* xg) const noexcept {
    return dynamics::unit_pm(model_, u, xg);
  }
  /// Reference of unit u (governor P_ref or lag target), p.u. MBASE.
  void set_unit_reference(Index u, double p_ref_pu) noexcept {
    dynamics::set_unit_reference(model_, data_, u, p_ref_pu);
    sync_unit(static_cast<std::size_t>(u));
  }
  /// Voltage reference of unit u's exciter, p.u. (no effect on a unit without exciter).
  void set_unit_voltage_reference(Index u, double vref_pu) noexcept {
    dynamics::set_unit_voltage_reference(model_, data_, u, vref_pu);
    sync_unit(static_cast<std::size_t>(u));
  }

  /// Subtransient (GENROU, GENSAL) or internal (GENCLS) source voltage of unit `un` at its
  /// states `xu`, network frame, p.u. MBASE.
  [[nodiscard]] Complex unit_source(const Unit& un, const double* xu) const noexcept {
    return dynamics::unit_source(model_, unit_model(un), xu);
  }

  // ------------------------------------------------------------------ model evaluation
  /// @brief Evaluate one unit. @param xu its states; @param v its bus voltage (p.u.);
  /// @param[out] fu derivatives; @param[out] i_norton Norton current (system base);
  /// @param[out] i_mach machine current out of the machine (p.u. MBASE).
  void unit_eval(const Unit& un, const double* xu, Complex v, double* fu, Complex& i_norton,
                 Complex& i_mach) const noexcept {
    dynamics::unit_eval(model_, unit_model(un), unit_state(un), xu, v, fu, i_norton, i_mach);
  }

  /// Voltage of generator bus k from y.
  static Complex vg(const VecX& y, Index k) noexcept { return gen_bus_voltage(y, k); }

  /// @brief f(x, y) into `f` and the Norton injection sum per generator bus into `inj`.
  void eval_f(const VecX& x, const VecX& y, VecX& f, VecC& inj) const noexcept {
    dynamics::eval_f(model_, data_, x, y, f, inj);
  }

  /// @brief g(x, y) = Y_red V_g - I_N(x) (real, 2 n_gen_bus) given the injections `inj`.
  void eval_g(const VecX& y, const VecC& inj, VecX& g) const noexcept {
    dynamics::eval_g(model_, data_, y, inj, g);
  }

  /// @brief All bus voltages from y (dead buses 0). @param[out] v n_bus complex.
  void bus_voltages(const VecX& y, VecC& v) const noexcept {
    dynamics::bus_voltages(model_, data_, y, v);
  }

  /// Machine current of unit u (p.u. MBASE) and its terminal voltage, at (x, y).
  void unit_current(Index u, const VecX& x, const VecX& y, Complex& v,
                    Complex& i_mach) const noexcept {
    dynamics::unit_current(model_, data_, u, x, y, v, i_mach);
  }

  /// @brief Decide which non-windup limiters hold during the next step (at a limit and driven
  /// outward at (x, y)). @return true when any decision changed (the Jacobian must follow).
  bool update_limit_holds(const VecX& x, const VecX& y) noexcept {
    const bool changed = dynamics::update_limit_holds(model_, data_, x, y);
    sync_holds();
    return changed;
  }

  /// Clamp limited states (non-windup limiters) after an accepted step; true if any moved.
  /// EXDC2's limits follow the terminal voltage, taken from the current algebraic state y(); an
  /// EXDC2 whose limiter held during the step is put on its limit at that voltage.
  bool clamp_limits(VecX& x) const noexcept {
    return dynamics::clamp_limits(model_, data_, x, data_.y);
  }

  /// Clamp limited states at the algebraic state `y` (terminal voltages for EXDC2's limits).
  bool clamp_limits(VecX& x, const VecX& y) const noexcept {
    return dynamics::clamp_limits(model_, data_, x, y);
  }

  // ------------------------------------------------------------------ network topology
  /// Yred (n_gen_bus^2 complex).
  [[nodiscard]] const MatC& y_red() const noexcept { return data_.reduction.y_red; }
  /// Real form of Y_red (2 n_gen_bus square), g_y of the DAE.
  [[nodiscard]] const MatX& y_red_real() const noexcept { return data_.reduction.y_red_real; }

  /// @brief Rebuild islands, Y_aug and its exact reduction (allocates: event time only).
  void rebuild_network() { dynamics::rebuild_network(model_, data_); }

  /// @brief Solve the algebraic equations for y at fixed x (exact and linear with
  /// constant-impedance loads; Newton from y with nonlinear loads). @return false when that
  /// Newton did not converge.
  bool solve_algebraic(const VecX& x, VecX& y) const noexcept {
    return dynamics::solve_algebraic(model_, data_, x, y);
  }
  /// g_y at y, exact (Y_red's real form plus the nonlinear loads' blocks); allocates.
  [[nodiscard]] MatX algebraic_jacobian(const VecX& y) const {
    return dynamics::algebraic_jacobian(model_, data_, y);
  }
  /// Nonlinear loads (constant-power or constant-current part), DynamicsModel::load_bus.
  [[nodiscard]] Index n_loads() const noexcept { return model_.n_loads(); }
  /// Their constant-power and constant-current parts now (system base).
  [[nodiscard]] const std::vector<Complex>& load_power_part() const noexcept {
    return data_.load_sp;
  }
  [[nodiscard]] const std::vector<Complex>& load_current_part() const noexcept {
    return data_.load_si;
  }

  /// Counter bumped by every rebuild (solvers refresh their Jacobian when it changes).
  [[nodiscard]] long topology_version() const noexcept { return data_.topology_version; }
  /// Bumped whenever parameters (H, D, references...) change in a way the Jacobian sees.
  [[nodiscard]] long parameter_version() const noexcept { return data_.parameter_version; }
  void touch_parameters() noexcept { dynamics::touch_parameters(data_); }

  // ------------------------------------------------------------------ events (allocating)
  /// Set a branch in or out of service and rebuild the reduction.
  void set_branch(Index k, bool on) { dynamics::set_branch(model_, data_, k, on); }
  /// Trip (or restore) a unit: its Norton source and admittance leave the network, states
  /// freeze.
  void set_unit_in_service(Index u, bool on) {
    dynamics::set_unit_in_service(model_, data_, u, on);
    sync_unit(static_cast<std::size_t>(u));
  }
  /// Add a load step at bus i (MW, Mvar consumption at the initial voltage magnitude, split
  /// by the load model as the initial loads are; dae_events.hpp add_load).
  void add_load(Index i, double p_mw, double q_mvar) {
    dynamics::add_load(model_, data_, i, p_mw, q_mvar);
  }
  /// Scale every load admittance by `s` (load-scale randomisation when re-initialising).
  void scale_loads(double s) { dynamics::scale_loads(model_, data_, s); }
  /// Set unit u's inertia and damping (p.u. on MBASE).
  void set_unit_hd(Index u, double h_s, double d_pu) noexcept {
    dynamics::set_unit_hd(model_, data_, u, h_s, d_pu);
    sync_unit(static_cast<std::size_t>(u));
  }

 private:
  void sync_unit(std::size_t u) noexcept { set_unit_state(units_[u], data_.units[u]); }
  void sync_holds() noexcept {
    for (std::size_t u = 0; u < units_.size(); ++u) units_[u].hold = data_.units[u].hold;
  }

  DynamicsModel model_;
  DynamicsData data_;
  std::vector<Unit> units_;  ///< merged view for units(), see the class comment

  friend class TrapezoidSolver;
};

}  // namespace gridshield::power::dynamics
