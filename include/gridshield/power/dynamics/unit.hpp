// SPDX-License-Identifier: MIT
// One generating unit of the power-system DAE: its model kinds, its constants (UnitModel), the
// values that change at run time (UnitState), and both in one record (Unit).
#pragma once

#include <complex>
#include <cstdint>

#include <Eigen/Core>

#include "gridshield/core/types.hpp"
#include "gridshield/power/dynamics/grid_data.hpp"

namespace gridshield::power::dynamics {

/// Machine model of a unit.
enum class MachineKind : std::uint8_t { genrou, gencls, gensal };
/// Excitation system of a unit (none: constant Efd).
enum class ExciterKind : std::uint8_t { none, ieeex1, exdc2, sexs };
/// Turbine-governor of a unit (none: the Pm lag of an ungoverned unit).
enum class GovernorKind : std::uint8_t { none, tgov1, ieeeg1 };

/// Largest number of states of one unit (GENROU 6 + IEEEX1 or EXDC2 5 + IEEEG1 6 = 17).
inline constexpr int kMaxUnitStates = 17;

/// Time constant of the Pm lag of an ungoverned unit (docs/plant.md#control-interface), s.
inline constexpr double kUngovernedLagS = 0.5;

/// Dense complex matrix and vector (network admittances, phasors).
using MatC = Eigen::Matrix<Complex, Eigen::Dynamic, Eigen::Dynamic>;
using VecC = Eigen::Matrix<Complex, Eigen::Dynamic, 1>;
/// Per-unit blocks, at most kMaxUnitStates rows: fixed capacity, so they never allocate after
/// construction. MatU (n × n), MatU2 (n × 2), Mat2U (2 × n), VecU (n).
using MatU =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxUnitStates, kMaxUnitStates>;
using MatU2 = Eigen::Matrix<double, Eigen::Dynamic, 2, 0, kMaxUnitStates, 2>;
using Mat2U = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, kMaxUnitStates>;
using VecU = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxUnitStates, 1>;

/// @brief The constants of one unit: which models it has, where its states lie, its Norton
/// source, and the operating-point constants fixed at initialisation. Part of DynamicsModel.
struct UnitModel {
  MachineKind kind = MachineKind::gencls;
  Index gen = 0;     ///< index into GridData::gens (raw generator order)
  int machine = -1;  ///< index into the genrou / gencls / gensal parameter arrays (by kind)
  ExciterKind exc_kind = ExciterKind::none;
  int exc = -1;  ///< index into the ieeex1 / exdc2 / sexs arrays (by exc_kind), -1 = none
  GovernorKind gov_kind = GovernorKind::none;
  int gov = -1;  ///< index into the tgov1 / ieeeg1 arrays (by gov_kind), -1 = Pm lag
  /// Index into the ieeex1 arrays when the exciter is an IEEEX1, else -1 (kept for the users of
  /// ieeex1(); `exc_kind` says whether a unit has any exciter).
  int exciter = -1;
  /// Index into the tgov1 arrays when the governor is a TGOV1, else -1 (kept for the users of
  /// tgov1() and tgov1_const(); `gov_kind` says whether a unit has any governor).
  int governor = -1;
  int off = 0;       ///< first state in x
  int n = 0;         ///< number of states
  int off_exc = -1;  ///< exciter states (relative to off), -1 when none
  int off_gov = -1;  ///< governor or lag states (relative to off)
  Index gbus = 0;    ///< position of its bus among the generator buses
  double mbase_mva = 100.0;
  Complex z_mach;          ///< Ra + jX''d (GENROU, GENSAL) or ZSORCE (GENCLS), p.u. MBASE
  Complex y_sys;           ///< Norton admittance on the system base
  Complex y_mach;          ///< 1 / z_mach
  double h_data_s = 0.0;   ///< inertia from the DYR file, s on MBASE
  double d_data_pu = 0.0;  ///< damping from the DYR file, p.u. on MBASE
  // operating-point constants set at initialisation
  double e_mag = 0.0;      ///< GENCLS |E'|
  double efd_const = 0.0;  ///< Efd of a GENROU or GENSAL without exciter
};

/// @brief What of a unit changes while it runs: service status (trips), limiter holds (every
/// step), inertia and damping (randomisation, events) and the references (control). Part of
/// DynamicsData.
struct UnitState {
  bool in_service = true;
  /// Limiter holds this step: bit 0 the exciter's limited state (IEEEX1/EXDC2 VR, SEXS Efd),
  /// bit 1 the governor's valve (TGOV1 valve, IEEEG1 GV).
  std::uint8_t hold = 0;
  double h_s = 0.0;    ///< inertia in use (after scaling), s on MBASE
  double d_pu = 0.0;   ///< damping in use, p.u. on MBASE
  double vref = 0.0;   ///< exciter reference, p.u.
  double p_ref = 0.0;  ///< governor reference or Pm-lag target, p.u. MBASE
};

/// @brief One generating unit: machine + optional exciter + governor (or Pm lag), constants and
/// run-time values in one record. What DaeSystem::units() shows (a copy it keeps current) and
/// what the model's set-up works on; the free functions take the two halves, UnitModel from
/// DynamicsModel::units and UnitState from DynamicsData::units.
struct Unit : UnitModel, UnitState {};

/// The constants of `un`.
inline UnitModel unit_model(const Unit& un) noexcept {
  return static_cast<const UnitModel&>(un);
}

/// The run-time values of `un`.
inline UnitState unit_state(const Unit& un) noexcept {
  return static_cast<const UnitState&>(un);
}

/// Overwrite the run-time values of `un` with `st`.
inline void set_unit_state(Unit& un, const UnitState& st) noexcept {
  static_cast<UnitState&>(un) = st;
}

/// One record from the two halves.
inline Unit make_unit(const UnitModel& m, const UnitState& st) noexcept {
  Unit un;
  static_cast<UnitModel&>(un) = m;
  static_cast<UnitState&>(un) = st;
  return un;
}

}  // namespace gridshield::power::dynamics
