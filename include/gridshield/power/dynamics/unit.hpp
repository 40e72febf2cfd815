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
struct Unit {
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
  double h_s = 0.0;        ///< inertia in use (after scaling), s on MBASE
  double d_pu = 0.0;       ///< damping in use, p.u. on MBASE
  double h_data_s = 0.0;   ///< inertia from the DYR file
  double d_data_pu = 0.0;  ///< damping from the DYR file
  bool in_service = true;
  /// Limiter holds this step: bit 0 the exciter's limited state (IEEEX1/EXDC2 VR, SEXS Efd),
  /// bit 1 the governor's valve (TGOV1 valve, IEEEG1 GV).
  std::uint8_t hold = 0;
  // operating-point constants set at initialisation
  double e_mag = 0.0;      ///< GENCLS |E'|
  double efd_const = 0.0;  ///< Efd of a GENROU or GENSAL without exciter
  double vref = 0.0;       ///< exciter reference
  double p_ref = 0.0;      ///< governor reference or Pm-lag target, p.u. MBASE
};

/// The constants of `un`.
inline UnitModel unit_model(const Unit& un) noexcept {
  UnitModel m;
  m.kind = un.kind;
  m.gen = un.gen;
  m.machine = un.machine;
  m.exc_kind = un.exc_kind;
  m.exc = un.exc;
  m.gov_kind = un.gov_kind;
  m.gov = un.gov;
  m.exciter = un.exciter;
  m.governor = un.governor;
  m.off = un.off;
  m.n = un.n;
  m.off_exc = un.off_exc;
  m.off_gov = un.off_gov;
  m.gbus = un.gbus;
  m.mbase_mva = un.mbase_mva;
  m.z_mach = un.z_mach;
  m.y_sys = un.y_sys;
  m.y_mach = un.y_mach;
  m.h_data_s = un.h_data_s;
  m.d_data_pu = un.d_data_pu;
  m.e_mag = un.e_mag;
  m.efd_const = un.efd_const;
  return m;
}

/// The run-time values of `un`.
inline UnitState unit_state(const Unit& un) noexcept {
  UnitState st;
  st.in_service = un.in_service;
  st.hold = un.hold;
  st.h_s = un.h_s;
  st.d_pu = un.d_pu;
  st.vref = un.vref;
  st.p_ref = un.p_ref;
  return st;
}

/// Overwrite the run-time values of `un` with `st`.
inline void set_unit_state(Unit& un, const UnitState& st) noexcept {
  un.in_service = st.in_service;
  un.hold = st.hold;
  un.h_s = st.h_s;
  un.d_pu = st.d_pu;
  un.vref = st.vref;
  un.p_ref = st.p_ref;
}

/// One record from the two halves.
inline Unit make_unit(const UnitModel& m, const UnitState& st) noexcept {
  Unit un;
  un.kind = m.kind;
  un.gen = m.gen;
  un.machine = m.machine;
  un.exc_kind = m.exc_kind;
  un.exc = m.exc;
  un.gov_kind = m.gov_kind;
  un.gov = m.gov;
  un.exciter = m.exciter;
  un.governor = m.governor;
  un.off = m.off;
  un.n = m.n;
  un.off_exc = m.off_exc;
  un.off_gov = m.off_gov;
  un.gbus = m.gbus;
  un.mbase_mva = m.mbase_mva;
  un.z_mach = m.z_mach;
  un.y_sys = m.y_sys;
  un.y_mach = m.y_mach;
  un.h_data_s = m.h_data_s;
  un.d_data_pu = m.d_data_pu;
  un.e_mag = m.e_mag;
  un.efd_const = m.efd_const;
  set_unit_state(un, st);
  return un;
}

}  // namespace gridshield::power::dynamics
