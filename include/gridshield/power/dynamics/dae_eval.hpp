// SPDX-License-Identifier: MIT
// The evaluation functions of the power-system DAE over (DynamicsModel, DynamicsData):
// dx/dt = f(x, y), 0 = g(x, y) = Y_red y - I_N(x), bus voltages, unit currents, the limiters'
// holds and clamps, and the exact algebraic solve.
//
// Formulation (docs/plant.md#dynamics). x: per unit, [machine | exciter | governor or Pm lag]
// (layouts in genrou.hpp, gensal.hpp, gencls.hpp, ieeex1.hpp, exdc2.hpp, sexs.hpp, tgov1.hpp,
// ieeeg1.hpp). y: the generator-bus voltages (network_reduction.hpp), real and imaginary parts
// interleaved. g_y = Y_red is constant between events. Every function here is noexcept and
// allocation-free: they are the hot path of the integrators.
#pragma once

#include <cmath>
#include <complex>
#include <cstdint>

#include <Eigen/Core>

#include "gridshield/core/types.hpp"
#include "gridshield/power/dynamics/dynamics_data.hpp"
#include "gridshield/power/dynamics/dynamics_model.hpp"
#include "gridshield/power/dynamics/exdc2.hpp"
#include "gridshield/power/dynamics/gencls.hpp"
#include "gridshield/power/dynamics/genrou.hpp"
#include "gridshield/power/dynamics/gensal.hpp"
#include "gridshield/power/dynamics/ieeeg1.hpp"
#include "gridshield/power/dynamics/ieeex1.hpp"
#include "gridshield/power/dynamics/sexs.hpp"
#include "gridshield/power/dynamics/tgov1.hpp"
#include "gridshield/power/dynamics/unit.hpp"

namespace gridshield::power::dynamics {

/// Voltage of generator bus k from y (2 n_gen_bus, interleaved), p.u.
inline Complex gen_bus_voltage(const VecX& y, Index k) noexcept {
  return {y[2 * k], y[2 * k + 1]};
}

/// @brief Mechanical power of unit u at the states `xg` (all n_states), p.u. MBASE.
/// @note noexcept, allocation-free.
inline double unit_pm(const DynamicsModel& m, Index u, const double* xg) noexcept {
  const UnitModel& un = m.units[static_cast<std::size_t>(u)];
  const double* xu = xg + un.off;
  if (un.gov_kind == GovernorKind::tgov1)
    return tgov1_pm(m.tgov1[static_cast<std::size_t>(un.gov)],
                    m.tgov1_const[static_cast<std::size_t>(un.gov)], xu + un.off_gov, xu[1]);
  if (un.gov_kind == GovernorKind::ieeeg1)
    return ieeeg1_pm(m.ieeeg1_const[static_cast<std::size_t>(un.gov)], xu + un.off_gov);
  return xu[un.off_gov];
}

/// @brief Evaluate one unit.
/// @param[in] un, st the unit's constants and run-time values
/// @param[in] xu its states (un.n); @param[in] v its bus voltage, p.u.
/// @param[out] fu derivatives (un.n); @param[out] i_norton Norton current, system base;
/// @param[out] i_mach machine current out of the machine, p.u. MBASE.
/// @note noexcept, allocation-free.
inline void unit_eval(const DynamicsModel& m, const UnitModel& un, const UnitState& st,
                      const double* xu, Complex v, double* fu, Complex& i_norton,
                      Complex& i_mach) noexcept {
  if (!st.in_service) {
    for (int k = 0; k < un.n; ++k) fu[k] = 0.0;
    i_norton = Complex{};
    i_mach = Complex{};
    return;
  }
  const Complex e = unit_source(m, un, xu);
  i_mach = (e - v) * un.y_mach;
  i_norton = e * un.y_sys;
  // exciter
  double efd = un.efd_const;
  const bool hold_exc = (st.hold & 1) != 0;
  const auto ke = static_cast<std::size_t>(un.exc);
  switch (un.exc_kind) {
    case ExciterKind::ieeex1: {
      const auto& p = m.ieeex1[ke];
      const auto& c = m.ieeex1_const[ke];
      ieeex1_f(p, c, xu + un.off_exc, std::abs(v), st.vref, fu + un.off_exc, hold_exc);
      efd = xu[un.off_exc + c.i_efd];
      break;
    }
    case ExciterKind::exdc2: {
      const auto& c = m.exdc2_const[ke];
      exdc2_f(c, xu + un.off_exc, std::abs(v), st.vref, fu + un.off_exc, hold_exc);
      efd = xu[un.off_exc + c.layout.i_efd];
      break;
    }
    case ExciterKind::sexs: {
      const auto& p = m.sexs[ke];
      const auto& c = m.sexs_const[ke];
      const double vt = std::abs(v);
      sexs_f(p, c, xu + un.off_exc, vt, st.vref, fu + un.off_exc, hold_exc);
      efd = sexs_efd(p, c, xu + un.off_exc, vt, st.vref);
      break;
    }
    case ExciterKind::none:
      break;
  }
  // governor / lag
  double pm;
  const bool hold_gov = (st.hold & 2) != 0;
  const auto kg = static_cast<std::size_t>(un.gov);
  switch (un.gov_kind) {
    case GovernorKind::tgov1: {
      const auto& p = m.tgov1[kg];
      const auto& c = m.tgov1_const[kg];
      tgov1_f(p, c, xu + un.off_gov, st.p_ref, xu[1], fu + un.off_gov, hold_gov);
      pm = tgov1_pm(p, c, xu + un.off_gov, xu[1]);
      break;
    }
    case GovernorKind::ieeeg1: {
      const auto& c = m.ieeeg1_const[kg];
      ieeeg1_f(m.ieeeg1[kg], c, xu + un.off_gov, st.p_ref, xu[1], fu + un.off_gov, hold_gov);
      pm = ieeeg1_pm(c, xu + un.off_gov);
      break;
    }
    case GovernorKind::none:
    default:
      fu[un.off_gov] = (st.p_ref - xu[un.off_gov]) / kUngovernedLagS;
      pm = xu[un.off_gov];
      break;
  }
  const auto km = static_cast<std::size_t>(un.machine);
  switch (un.kind) {
    case MachineKind::genrou:
      genrou_f(m.genrou[km], m.genrou_const[km], xu, i_mach, efd, pm, m.w0, st.h_s, st.d_pu, fu);
      break;
    case MachineKind::gensal:
      gensal_f(m.gensal[km], m.gensal_const[km], xu, i_mach, efd, pm, m.w0, st.h_s, st.d_pu, fu);
      break;
    case MachineKind::gencls:
      gencls_f(un.e_mag, xu, i_mach, pm, m.w0, st.h_s, st.d_pu, fu);
      break;
  }
}

/// @brief f(x, y) into `f` (n_states) and the Norton injection sum per generator bus into `inj`
/// (n_gen_bus, system base), with the units' values and holds of `d`.
/// @note noexcept, allocation-free.
inline void eval_f(const DynamicsModel& m, const DynamicsData& d, const VecX& x, const VecX& y,
                   VecX& f, VecC& inj) noexcept {
  inj.setZero();
  for (std::size_t u = 0; u < m.units.size(); ++u) {
    const UnitModel& un = m.units[u];
    Complex in, im;
    unit_eval(m, un, d.units[u], x.data() + un.off, gen_bus_voltage(y, un.gbus), f.data() + un.off,
              in, im);
    inj[un.gbus] += in;
  }
}

/// @brief g(x, y) = Y_red V_g - I_N(x) into `g` (2 n_gen_bus) given the injections `inj` of
/// eval_f. @note noexcept, allocation-free.
inline void eval_g(const DynamicsModel& m, const DynamicsData& d, const VecX& y, const VecC& inj,
                   VecX& g) noexcept {
  g.noalias() = d.reduction.y_red_real * y;
  for (Index i = 0; i < m.n_gen_bus(); ++i) {
    g[2 * i] -= inj[i].real();
    g[2 * i + 1] -= inj[i].imag();
  }
  if (m.n_loads() > 0)
    dae_detail::add_load_currents(m, d.reduction, d.load_sp, d.load_si, y, &g, nullptr);
}

/// @brief Add the nonlinear loads' part of g_y at `y` (their 2x2 blocks on the diagonal) to
/// `j` (2 n_gen_bus square, e.g. holding Y_red's real form); nothing without nonlinear loads.
/// @note noexcept, allocation-free.
inline void add_load_jacobian(const DynamicsModel& m, const DynamicsData& d, const VecX& y,
                              MatX& j) noexcept {
  if (m.n_loads() > 0)
    dae_detail::add_load_currents(m, d.reduction, d.load_sp, d.load_si, y, nullptr, &j);
}

/// @brief g_y at `y`, exact: Y_red's real form plus the nonlinear loads' blocks (2 n_gen_bus
/// square). @note Allocates (analyses, not the hot path).
inline MatX algebraic_jacobian(const DynamicsModel& m, const DynamicsData& d, const VecX& y) {
  MatX j = d.reduction.y_red_real;
  add_load_jacobian(m, d, y, j);
  return j;
}

/// @brief The power drawn by nonlinear load l (DynamicsModel::load_bus) at its bus voltage `v`:
/// its constant-power and constant-current parts (the impedance part is d.load_y's), p.u.
/// @note noexcept, allocation-free.
inline Complex nonlinear_load_power(const DynamicsModel& m, const DynamicsData& d, Index l,
                                    Complex v) noexcept {
  const auto k = static_cast<std::size_t>(l);
  return v * std::conj(load_current(m.loads, d.load_sp[k], d.load_si[k], m.load_v0[k], v, nullptr));
}

/// @brief All bus voltages from y (dead buses 0). @param[out] v (n_bus) complex, p.u.
/// @note noexcept, allocation-free; writes the data's scratch (mutable).
inline void bus_voltages(const DynamicsModel& m, const DynamicsData& d, const VecX& y,
                         VecC& v) noexcept {
  const Index ng = m.n_gen_bus(), nn = m.n_other_bus();
  for (Index k = 0; k < ng; ++k) d.vg_scratch[k] = gen_bus_voltage(y, k);
  d.vn_scratch.noalias() = d.reduction.k * d.vg_scratch;
  for (Index k = 0; k < ng; ++k) v[m.gen_buses[static_cast<std::size_t>(k)]] = d.vg_scratch[k];
  for (Index k = 0; k < nn; ++k) v[m.other_buses[static_cast<std::size_t>(k)]] = d.vn_scratch[k];
}

/// @brief Machine current of unit u and its terminal voltage at (x, y).
/// @param[out] v terminal voltage, p.u.; @param[out] i_mach p.u. MBASE (0 when out of service).
/// @note noexcept, allocation-free.
inline void unit_current(const DynamicsModel& m, const DynamicsData& d, Index u, const VecX& x,
                         const VecX& y, Complex& v, Complex& i_mach) noexcept {
  const UnitModel& un = m.units[static_cast<std::size_t>(u)];
  v = gen_bus_voltage(y, un.gbus);
  if (!d.units[static_cast<std::size_t>(u)].in_service) {
    i_mach = Complex{};
    return;
  }
  const Complex e = unit_source(m, un, x.data() + un.off);
  i_mach = (e - v) * un.y_mach;
}

/// @brief Decide which non-windup limiters hold during the next step (at a limit and driven
/// outward at (x, y)) and store them in d.units[].hold.
/// @return true when any decision changed (the Jacobian must follow).
/// @note noexcept, allocation-free.
inline bool update_limit_holds(const DynamicsModel& m, DynamicsData& d, const VecX& x,
                               const VecX& y) noexcept {
  bool changed = false;
  double fu[kMaxUnitStates];
  for (std::size_t u = 0; u < m.units.size(); ++u) {
    const UnitModel& un = m.units[u];
    UnitState& st = d.units[u];
    const std::uint8_t before = st.hold;
    st.hold = 0;
    if (!st.in_service || (un.exc_kind == ExciterKind::none && un.gov_kind == GovernorKind::none))
      continue;
    Complex a, b;
    const double* xu = x.data() + un.off;
    const Complex v = gen_bus_voltage(y, un.gbus);
    unit_eval(m, un, st, xu, v, fu, a, b);
    std::uint8_t h = 0;
    const auto ke = static_cast<std::size_t>(un.exc);
    switch (un.exc_kind) {
      case ExciterKind::ieeex1: {
        const auto& c = m.ieeex1_const[ke];
        const int k = un.off_exc + c.i_vr;
        if (limiter_holds(xu[k], fu[k], c.vrmin, c.vrmax)) h |= 1;
        break;
      }
      case ExciterKind::exdc2: {
        const auto& c = m.exdc2_const[ke];
        const int k = un.off_exc + c.layout.i_vr;
        const double vt = std::abs(v);
        if (limiter_holds(xu[k], fu[k], c.vr_lo(vt), c.vr_hi(vt))) h |= 1;
        break;
      }
      case ExciterKind::sexs: {
        const auto& c = m.sexs_const[ke];
        if (c.has_te) {
          const int k = un.off_exc + c.i_efd;
          if (limiter_holds(xu[k], fu[k], c.emin, c.emax)) h |= 1;
        }
        break;
      }
      case ExciterKind::none:
        break;
    }
    const auto kg = static_cast<std::size_t>(un.gov);
    switch (un.gov_kind) {
      case GovernorKind::tgov1: {
        const auto& c = m.tgov1_const[kg];
        if (limiter_holds(xu[un.off_gov], fu[un.off_gov], c.vmin, c.vmax)) h |= 2;
        break;
      }
      case GovernorKind::ieeeg1: {
        const auto& c = m.ieeeg1_const[kg];
        const int k = un.off_gov + c.i_gv;
        if (limiter_holds(xu[k], fu[k], c.pmin, c.pmax)) h |= 2;
        break;
      }
      case GovernorKind::none:
        break;
    }
    st.hold = h;
    changed |= h != before;
  }
  return changed;
}

/// @brief Clamp limited states (non-windup limiters) of `x` after an accepted step.
/// EXDC2's limits follow the terminal voltage, taken from `y`; an EXDC2 whose limiter held
/// during the step (d.units[].hold) is put on its limit at that voltage.
/// @return true if any state moved. @note noexcept, allocation-free.
inline bool clamp_limits(const DynamicsModel& m, const DynamicsData& d, VecX& x,
                         const VecX& y) noexcept {
  bool moved = false;
  for (std::size_t u = 0; u < m.units.size(); ++u) {
    const UnitModel& un = m.units[u];
    double* xu = x.data() + un.off;
    const auto ke = static_cast<std::size_t>(un.exc);
    switch (un.exc_kind) {
      case ExciterKind::ieeex1: {
        const auto& c = m.ieeex1_const[ke];
        const double before = xu[un.off_exc + c.i_vr];
        ieeex1_clamp(c, xu + un.off_exc);
        moved |= before != xu[un.off_exc + c.i_vr];
        break;
      }
      case ExciterKind::exdc2: {
        const auto& c = m.exdc2_const[ke];
        const double before = xu[un.off_exc + c.layout.i_vr];
        const double vt = std::abs(gen_bus_voltage(y, un.gbus));
        if ((d.units[u].hold & 1) != 0)
          exdc2_follow_limit(c, xu + un.off_exc, vt);  // held: VR stays on its moving limit
        else
          exdc2_clamp(c, xu + un.off_exc, vt);
        moved |= before != xu[un.off_exc + c.layout.i_vr];
        break;
      }
      case ExciterKind::sexs: {
        const auto& c = m.sexs_const[ke];
        if (c.has_te) {
          const double before = xu[un.off_exc + c.i_efd];
          sexs_clamp(c, xu + un.off_exc);
          moved |= before != xu[un.off_exc + c.i_efd];
        }
        break;
      }
      case ExciterKind::none:
        break;
    }
    const auto kg = static_cast<std::size_t>(un.gov);
    switch (un.gov_kind) {
      case GovernorKind::tgov1: {
        const auto& c = m.tgov1_const[kg];
        const double before = xu[un.off_gov];
        tgov1_clamp(c, xu + un.off_gov);
        moved |= before != xu[un.off_gov];
        break;
      }
      case GovernorKind::ieeeg1: {
        const auto& c = m.ieeeg1_const[kg];
        const double before = xu[un.off_gov + c.i_gv];
        ieeeg1_clamp(c, xu + un.off_gov);
        moved |= before != xu[un.off_gov + c.i_gv];
        break;
      }
      case GovernorKind::none:
        break;
    }
  }
  return moved;
}

/// @brief Solve the algebraic equations for y (2 n_gen_bus) at fixed x. With constant-impedance
/// loads they are linear: one solve with the factors of the present reduction. With nonlinear
/// loads, Newton from `y` (docs/plant.md#network-and-loads). `x` and `y` may be d.x and d.y.
/// @return false when the Newton did not converge (no voltage solution near `y`; y is left as
/// given); always true with constant-impedance loads.
/// @note noexcept, allocation-free (the factors and scratch are sized with the data).
inline bool solve_algebraic(const DynamicsModel& m, const DynamicsData& d, const VecX& x,
                            VecX& y) noexcept {
  if (m.n_loads() == 0) {
    dae_detail::solve_gen_voltages(m, d.units, d.reduction, x, d.inj_scratch, d.sol_scratch, y);
    return true;
  }
  return dae_detail::solve_with_loads(m, d.units, d.reduction, d.load_sp, d.load_si, x,
                                      d.inj_scratch, d.sol_scratch, y, d.alg_y0, d.alg_g, d.alg_dy,
                                      d.alg_jac, d.alg_lu);
}

}  // namespace gridshield::power::dynamics
