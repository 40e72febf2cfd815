// SPDX-License-Identifier: MIT
// The power-system DAE: GENROU/GENSAL/GENCLS machines with an IEEEX1, EXDC2 or SEXS exciter and
// a TGOV1 or IEEEG1 governor (or a 0.5 s Pm lag), constant-impedance loads, and the network
// algebraic equations, reduced exactly.
//
// Formulation. Differential states x: per unit, [machine | exciter | governor or Pm lag]
// (layouts in genrou.hpp, gensal.hpp, gencls.hpp, ieeex1.hpp, exdc2.hpp, sexs.hpp, tgov1.hpp,
// ieeeg1.hpp). Every machine is, as in PSS/E, a
// Norton source E''/Z_source in parallel with 1/Z_source at its bus; loads are constant
// admittances fixed from the initial flow (docs/plant.md#network-and-loads). The network is then
// linear in the bus voltages, Y_aug V = I_N(x), with I_N nonzero only at generator buses. It is
// Kron-reduced exactly onto the generator buses: Y_red V_g = I_N(x), and the other buses follow
// from V_n = K V_g (K = -Y_nn^{-1} Y_ng). The algebraic unknowns y are the generator-bus voltages
// (real and imaginary parts), so
//     dx/dt = f(x, y),     0 = g(x, y) = Y_red y - I_N(x).
// g_y = Y_red is constant between topology events; the Newton matrix of the trapezoidal rule is
// block-diagonal over units bordered by Y_red, and is solved by a Schur complement onto y
// (dense, 2 x n_genbus). Everything is preallocated: the hot path allocates nothing; topology
// and load events rebuild the reduction (and may allocate).
// Islands: after each topology change, buses are grouped into islands; an island without an
// in-service machine is dead (its voltages are held at 0 and its branches carry nothing).
#pragma once

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <numbers>
#include <numeric>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/dynamics/exdc2.hpp"
#include "gridshield/power/dynamics/gencls.hpp"
#include "gridshield/power/dynamics/genrou.hpp"
#include "gridshield/power/dynamics/gensal.hpp"
#include "gridshield/power/dynamics/grid_data.hpp"
#include "gridshield/power/dynamics/ieeeg1.hpp"
#include "gridshield/power/dynamics/ieeex1.hpp"
#include "gridshield/power/dynamics/sexs.hpp"
#include "gridshield/power/dynamics/tgov1.hpp"
#include "gridshield/power/io/psse_dyr.hpp"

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

/// @brief One generating unit: machine + optional exciter + governor (or Pm lag).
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

/// @brief The DAE of a power system, its workspace, and the exact network reduction.
class DaeSystem {
 public:
  using MatU =
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxUnitStates, kMaxUnitStates>;
  using MatU2 = Eigen::Matrix<double, Eigen::Dynamic, 2, 0, kMaxUnitStates, 2>;
  using Mat2U = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, kMaxUnitStates>;
  using VecU = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxUnitStates, 1>;
  using MatC = Eigen::Matrix<Complex, Eigen::Dynamic, Eigen::Dynamic>;
  using VecC = Eigen::Matrix<Complex, Eigen::Dynamic, 1>;

  DaeSystem() = default;

  /// @brief Build the DAE for `grid` with the dynamic data `dyr` and initialise it from the
  /// solved flow in `grid` with every derivative zero.
  /// @throws ConfigError when a generator has no machine record, a record names no generator,
  ///         or a machine cannot be initialised.
  DaeSystem(const GridData& grid, const DyrCase& dyr) : grid_(grid) {
    w0_ = 2.0 * std::numbers::pi * grid.f_hz;
    build_units(dyr);
    nb_ = grid_.n_bus();
    load_y_.assign(static_cast<std::size_t>(nb_), Complex{});
    for (Index i = 0; i < nb_; ++i) {
      const Complex v = grid_.v_pu[static_cast<std::size_t>(i)];
      const double vm2 = std::norm(v);
      load_y_[static_cast<std::size_t>(i)] =
          vm2 > 0 ? std::conj(grid_.load_s_pu[static_cast<std::size_t>(i)]) / vm2 : Complex{};
    }
    branch_on_.resize(grid_.branches.size());
    for (std::size_t k = 0; k < grid_.branches.size(); ++k)
      branch_on_[k] = grid_.branches[k].in_service ? 1 : 0;
    allocate();
    initialise();
  }

  // ------------------------------------------------------------------ sizes and access
  [[nodiscard]] Index n_states() const noexcept { return nx_; }
  [[nodiscard]] Index n_units() const noexcept { return static_cast<Index>(units_.size()); }
  [[nodiscard]] Index n_bus() const noexcept { return nb_; }
  [[nodiscard]] Index n_gen_bus() const noexcept { return ng_; }
  [[nodiscard]] const std::vector<Unit>& units() const noexcept { return units_; }
  [[nodiscard]] const GridData& grid() const noexcept { return grid_; }
  [[nodiscard]] double w0() const noexcept { return w0_; }
  /// Differential states (layout: see Unit::off).
  [[nodiscard]] const VecX& x() const noexcept { return x_; }
  [[nodiscard]] VecX& x_mut() noexcept { return x_; }
  /// Algebraic states: generator-bus voltages, [Re V_g; Im V_g] interleaved (2 n_gen_bus).
  [[nodiscard]] const VecX& y() const noexcept { return y_; }
  [[nodiscard]] VecX& y_mut() noexcept { return y_; }
  /// Generator-bus index -> bus index.
  [[nodiscard]] const std::vector<Index>& gen_buses() const noexcept { return gbus_; }
  /// Per-state names ("GENROU_21_1.delta", ...), built at construction.
  [[nodiscard]] const std::vector<std::string>& state_names() const noexcept { return names_; }
  /// Initialisation notes (limits widened because the data violate them, ...).
  [[nodiscard]] const std::vector<std::string>& init_notes() const noexcept { return notes_; }
  [[nodiscard]] const std::vector<std::uint8_t>& branch_status() const noexcept {
    return branch_on_;
  }
  /// Per-bus: 1 when the bus lies in an island with an in-service machine.
  [[nodiscard]] const std::vector<std::uint8_t>& bus_alive() const noexcept { return alive_; }
  [[nodiscard]] int n_islands() const noexcept { return n_islands_; }
  [[nodiscard]] const std::vector<GenrouParams>& genrou() const noexcept { return genrou_; }
  [[nodiscard]] const std::vector<GenclsParams>& gencls() const noexcept { return gencls_; }
  [[nodiscard]] const std::vector<Ieeex1Params>& ieeex1() const noexcept { return ieeex1_; }
  [[nodiscard]] const std::vector<Tgov1Params>& tgov1() const noexcept { return tgov1_; }
  /// Effective TGOV1 valve limits and layout (limits widened at initialisation when the data
  /// violate them).
  [[nodiscard]] const std::vector<Tgov1Const>& tgov1_const() const noexcept { return tgov1c_; }
  [[nodiscard]] const std::vector<GensalParams>& gensal() const noexcept { return gensal_; }
  [[nodiscard]] const std::vector<Exdc2Params>& exdc2() const noexcept { return exdc2_; }
  [[nodiscard]] const std::vector<SexsParams>& sexs() const noexcept { return sexs_; }
  [[nodiscard]] const std::vector<Ieeeg1Params>& ieeeg1() const noexcept { return ieeeg1_; }
  /// Effective EXDC2 constants (KE when automatic, per-Vt limits widened at initialisation).
  [[nodiscard]] const std::vector<Exdc2Const>& exdc2_const() const noexcept { return exdc2c_; }
  /// Effective SEXS layout and Efd limits.
  [[nodiscard]] const std::vector<SexsConst>& sexs_const() const noexcept { return sexsc_; }
  /// Effective IEEEG1 layout and valve limits.
  [[nodiscard]] const std::vector<Ieeeg1Const>& ieeeg1_const() const noexcept { return ieeeg1c_; }
  [[nodiscard]] const std::vector<Complex>& load_admittance() const noexcept { return load_y_; }

  /// Mechanical power of unit u (p.u. MBASE) at states x.
  [[nodiscard]] double unit_pm(Index u, const double* xg) const noexcept {
    const Unit& un = units_[static_cast<std::size_t>(u)];
    const double* xu = xg + un.off;
    if (un.gov_kind == GovernorKind::tgov1)
      return tgov1_pm(tgov1_[static_cast<std::size_t>(un.gov)],
                      tgov1c_[static_cast<std::size_t>(un.gov)], xu + un.off_gov, xu[1]);
    if (un.gov_kind == GovernorKind::ieeeg1)
      return ieeeg1_pm(ieeeg1c_[static_cast<std::size_t>(un.gov)], xu + un.off_gov);
    return xu[un.off_gov];
  }
  /// Reference of unit u (governor P_ref or lag target), p.u. MBASE.
  void set_unit_reference(Index u, double p_ref_pu) noexcept {
    units_[static_cast<std::size_t>(u)].p_ref = p_ref_pu;
  }
  /// Voltage reference of unit u's exciter, p.u. (no effect on a unit without exciter).
  void set_unit_voltage_reference(Index u, double vref_pu) noexcept {
    units_[static_cast<std::size_t>(u)].vref = vref_pu;
  }

  /// Subtransient (GENROU, GENSAL) or internal (GENCLS) source voltage of unit `un` at its
  /// states `xu`, network frame, p.u. MBASE.
  [[nodiscard]] Complex unit_source(const Unit& un, const double* xu) const noexcept {
    switch (un.kind) {
      case MachineKind::genrou:
        return genrou_e_pp(grc_[static_cast<std::size_t>(un.machine)], xu);
      case MachineKind::gensal:
        return gensal_e_pp(gsc_[static_cast<std::size_t>(un.machine)], xu);
      case MachineKind::gencls:
        break;
    }
    return gencls_e(un.e_mag, xu);
  }

  // ------------------------------------------------------------------ model evaluation
  /// @brief Evaluate one unit. @param xu its states; @param v its bus voltage (p.u.);
  /// @param[out] fu derivatives; @param[out] i_norton Norton current (system base);
  /// @param[out] i_mach machine current out of the machine (p.u. MBASE).
  void unit_eval(const Unit& un, const double* xu, Complex v, double* fu, Complex& i_norton,
                 Complex& i_mach) const noexcept {
    if (!un.in_service) {
      for (int k = 0; k < un.n; ++k) fu[k] = 0.0;
      i_norton = Complex{};
      i_mach = Complex{};
      return;
    }
    const Complex e = unit_source(un, xu);
    i_mach = (e - v) * un.y_mach;
    i_norton = e * un.y_sys;
    // exciter
    double efd = un.efd_const;
    const bool hold_exc = (un.hold & 1) != 0;
    const auto ke = static_cast<std::size_t>(un.exc);
    switch (un.exc_kind) {
      case ExciterKind::ieeex1: {
        const auto& p = ieeex1_[ke];
        const auto& c = ieeex1c_[ke];
        ieeex1_f(p, c, xu + un.off_exc, std::abs(v), un.vref, fu + un.off_exc, hold_exc);
        efd = xu[un.off_exc + c.i_efd];
        break;
      }
      case ExciterKind::exdc2: {
        const auto& c = exdc2c_[ke];
        exdc2_f(c, xu + un.off_exc, std::abs(v), un.vref, fu + un.off_exc, hold_exc);
        efd = xu[un.off_exc + c.layout.i_efd];
        break;
      }
      case ExciterKind::sexs: {
        const auto& p = sexs_[ke];
        const auto& c = sexsc_[ke];
        const double vt = std::abs(v);
        sexs_f(p, c, xu + un.off_exc, vt, un.vref, fu + un.off_exc, hold_exc);
        efd = sexs_efd(p, c, xu + un.off_exc, vt, un.vref);
        break;
      }
      case ExciterKind::none:
        break;
    }
    // governor / lag
    double pm;
    const bool hold_gov = (un.hold & 2) != 0;
    const auto kg = static_cast<std::size_t>(un.gov);
    switch (un.gov_kind) {
      case GovernorKind::tgov1: {
        const auto& p = tgov1_[kg];
        const auto& c = tgov1c_[kg];
        tgov1_f(p, c, xu + un.off_gov, un.p_ref, xu[1], fu + un.off_gov, hold_gov);
        pm = tgov1_pm(p, c, xu + un.off_gov, xu[1]);
        break;
      }
      case GovernorKind::ieeeg1: {
        const auto& c = ieeeg1c_[kg];
        ieeeg1_f(ieeeg1_[kg], c, xu + un.off_gov, un.p_ref, xu[1], fu + un.off_gov, hold_gov);
        pm = ieeeg1_pm(c, xu + un.off_gov);
        break;
      }
      case GovernorKind::none:
      default:
        fu[un.off_gov] = (un.p_ref - xu[un.off_gov]) / kUngovernedLagS;
        pm = xu[un.off_gov];
        break;
    }
    const auto km = static_cast<std::size_t>(un.machine);
    switch (un.kind) {
      case MachineKind::genrou:
        genrou_f(genrou_[km], grc_[km], xu, i_mach, efd, pm, w0_, un.h_s, un.d_pu, fu);
        break;
      case MachineKind::gensal:
        gensal_f(gensal_[km], gsc_[km], xu, i_mach, efd, pm, w0_, un.h_s, un.d_pu, fu);
        break;
      case MachineKind::gencls:
        gencls_f(un.e_mag, xu, i_mach, pm, w0_, un.h_s, un.d_pu, fu);
        break;
    }
  }

  /// Voltage of generator bus k from y.
  static Complex vg(const VecX& y, Index k) noexcept { return {y[2 * k], y[2 * k + 1]}; }

  /// @brief f(x, y) into `f` and the Norton injection sum per generator bus into `inj`.
  void eval_f(const VecX& x, const VecX& y, VecX& f, VecC& inj) const noexcept {
    inj.setZero();
    for (const Unit& un : units_) {
      Complex in, im;
      unit_eval(un, x.data() + un.off, vg(y, un.gbus), f.data() + un.off, in, im);
      inj[un.gbus] += in;
    }
  }

  /// @brief g(x, y) = Y_red V_g - I_N(x) (real, 2 n_gen_bus) given the injections `inj`.
  void eval_g(const VecX& y, const VecC& inj, VecX& g) const noexcept {
    g.noalias() = yred_real_ * y;
    for (Index i = 0; i < ng_; ++i) {
      g[2 * i] -= inj[i].real();
      g[2 * i + 1] -= inj[i].imag();
    }
  }

  /// @brief All bus voltages from y (dead buses 0). @param[out] v n_bus complex.
  void bus_voltages(const VecX& y, VecC& v) const noexcept {
    for (Index k = 0; k < ng_; ++k) vgc_[k] = vg(y, k);
    vnc_.noalias() = kred_ * vgc_;
    for (Index k = 0; k < ng_; ++k) v[gbus_[static_cast<std::size_t>(k)]] = vgc_[k];
    for (Index k = 0; k < nn_; ++k) v[nbus_[static_cast<std::size_t>(k)]] = vnc_[k];
  }

  /// Machine current of unit u (p.u. MBASE) and its terminal voltage, at (x, y).
  void unit_current(Index u, const VecX& x, const VecX& y, Complex& v,
                    Complex& i_mach) const noexcept {
    const Unit& un = units_[static_cast<std::size_t>(u)];
    v = vg(y, un.gbus);
    if (!un.in_service) {
      i_mach = Complex{};
      return;
    }
    const Complex e = unit_source(un, x.data() + un.off);
    i_mach = (e - v) * un.y_mach;
  }

  /// @brief Decide which non-windup limiters hold during the next step (at a limit and driven
  /// outward at (x, y)). @return true when any decision changed (the Jacobian must follow).
  bool update_limit_holds(const VecX& x, const VecX& y) noexcept {
    bool changed = false;
    double fu[kMaxUnitStates];
    for (Unit& un : units_) {
      const std::uint8_t before = un.hold;
      un.hold = 0;
      if (!un.in_service || (un.exc_kind == ExciterKind::none && un.gov_kind == GovernorKind::none))
        continue;
      Complex a, b;
      const double* xu = x.data() + un.off;
      const Complex v = vg(y, un.gbus);
      unit_eval(un, xu, v, fu, a, b);
      std::uint8_t h = 0;
      const auto ke = static_cast<std::size_t>(un.exc);
      switch (un.exc_kind) {
        case ExciterKind::ieeex1: {
          const auto& c = ieeex1c_[ke];
          const int k = un.off_exc + c.i_vr;
          if (limiter_holds(xu[k], fu[k], c.vrmin, c.vrmax)) h |= 1;
          break;
        }
        case ExciterKind::exdc2: {
          const auto& c = exdc2c_[ke];
          const int k = un.off_exc + c.layout.i_vr;
          const double vt = std::abs(v);
          if (limiter_holds(xu[k], fu[k], c.vr_lo(vt), c.vr_hi(vt))) h |= 1;
          break;
        }
        case ExciterKind::sexs: {
          const auto& c = sexsc_[ke];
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
          const auto& c = tgov1c_[kg];
          if (limiter_holds(xu[un.off_gov], fu[un.off_gov], c.vmin, c.vmax)) h |= 2;
          break;
        }
        case GovernorKind::ieeeg1: {
          const auto& c = ieeeg1c_[kg];
          const int k = un.off_gov + c.i_gv;
          if (limiter_holds(xu[k], fu[k], c.pmin, c.pmax)) h |= 2;
          break;
        }
        case GovernorKind::none:
          break;
      }
      un.hold = h;
      changed |= h != before;
    }
    return changed;
  }

  /// Clamp limited states (non-windup limiters) after an accepted step; true if any moved.
  /// EXDC2's limits follow the terminal voltage, taken from the current algebraic state y(); an
  /// EXDC2 whose limiter held during the step is put on its limit at that voltage.
  bool clamp_limits(VecX& x) const noexcept { return clamp_limits(x, y_); }

  /// Clamp limited states at the algebraic state `y` (terminal voltages for EXDC2's limits).
  bool clamp_limits(VecX& x, const VecX& y) const noexcept {
    bool moved = false;
    for (const Unit& un : units_) {
      double* xu = x.data() + un.off;
      const auto ke = static_cast<std::size_t>(un.exc);
      switch (un.exc_kind) {
        case ExciterKind::ieeex1: {
          const auto& c = ieeex1c_[ke];
          const double before = xu[un.off_exc + c.i_vr];
          ieeex1_clamp(c, xu + un.off_exc);
          moved |= before != xu[un.off_exc + c.i_vr];
          break;
        }
        case ExciterKind::exdc2: {
          const auto& c = exdc2c_[ke];
          const double before = xu[un.off_exc + c.layout.i_vr];
          const double vt = std::abs(vg(y, un.gbus));
          if ((un.hold & 1) != 0)
            exdc2_follow_limit(c, xu + un.off_exc, vt);  // held: VR stays on its moving limit
          else
            exdc2_clamp(c, xu + un.off_exc, vt);
          moved |= before != xu[un.off_exc + c.layout.i_vr];
          break;
        }
        case ExciterKind::sexs: {
          const auto& c = sexsc_[ke];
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
          const auto& c = tgov1c_[kg];
          const double before = xu[un.off_gov];
          tgov1_clamp(c, xu + un.off_gov);
          moved |= before != xu[un.off_gov];
          break;
        }
        case GovernorKind::ieeeg1: {
          const auto& c = ieeeg1c_[kg];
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

  // ------------------------------------------------------------------ network topology
  /// Yred (n_gen_bus^2 complex), K (non-gen buses x gen buses).
  [[nodiscard]] const MatC& y_red() const noexcept { return yred_; }

  /// @brief Rebuild islands, Y_aug and its exact reduction (allocates: event time only).
  void rebuild_network() {
    // islands by union-find over in-service branches
    std::vector<Index> parent(static_cast<std::size_t>(nb_));
    std::iota(parent.begin(), parent.end(), Index{0});
    auto find = [&](Index a) {
      while (parent[static_cast<std::size_t>(a)] != a)
        a = parent[static_cast<std::size_t>(a)] =
            parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(a)])];
      return a;
    };
    for (std::size_t k = 0; k < grid_.branches.size(); ++k) {
      if (!branch_on_[k]) continue;
      const Index a = find(grid_.branches[k].from), b = find(grid_.branches[k].to);
      if (a != b) parent[static_cast<std::size_t>(a)] = b;
    }
    std::vector<std::uint8_t> root_alive(static_cast<std::size_t>(nb_), 0);
    for (const Unit& un : units_)
      if (un.in_service)
        root_alive[static_cast<std::size_t>(find(gbus_[static_cast<std::size_t>(un.gbus)]))] = 1;
    alive_.assign(static_cast<std::size_t>(nb_), 0);
    std::vector<std::uint8_t> is_root(static_cast<std::size_t>(nb_), 0);
    n_islands_ = 0;
    for (Index i = 0; i < nb_; ++i) {
      const Index r = find(i);
      alive_[static_cast<std::size_t>(i)] = root_alive[static_cast<std::size_t>(r)];
      if (!is_root[static_cast<std::size_t>(r)] && root_alive[static_cast<std::size_t>(r)]) {
        is_root[static_cast<std::size_t>(r)] = 1;
        ++n_islands_;
      }
    }
    // dense Y_aug
    MatC yaug = MatC::Zero(nb_, nb_);
    for (Index i = 0; i < nb_; ++i)
      yaug(i, i) +=
          grid_.shunt_pu[static_cast<std::size_t>(i)] + load_y_[static_cast<std::size_t>(i)];
    for (std::size_t k = 0; k < grid_.branches.size(); ++k) {
      if (!branch_on_[k]) continue;
      const GridBranch& b = grid_.branches[k];
      yaug(b.from, b.from) += b.yff;
      yaug(b.from, b.to) += b.yft;
      yaug(b.to, b.from) += b.ytf;
      yaug(b.to, b.to) += b.ytt;
    }
    for (const Unit& un : units_)
      if (un.in_service) {
        const Index b = gbus_[static_cast<std::size_t>(un.gbus)];
        yaug(b, b) += un.y_sys;
      }
    // dead buses: decouple, V = 0
    for (Index i = 0; i < nb_; ++i)
      if (!alive_[static_cast<std::size_t>(i)]) {
        yaug.row(i).setZero();
        yaug.col(i).setZero();
        yaug(i, i) = 1.0;
      }
    MatC ygg(ng_, ng_), ygn(ng_, nn_), yng(nn_, ng_), ynn(nn_, nn_);
    for (Index a = 0; a < ng_; ++a) {
      for (Index b = 0; b < ng_; ++b) ygg(a, b) = yaug(gbus_[a], gbus_[b]);
      for (Index b = 0; b < nn_; ++b) ygn(a, b) = yaug(gbus_[a], nbus_[b]);
    }
    for (Index a = 0; a < nn_; ++a) {
      for (Index b = 0; b < ng_; ++b) yng(a, b) = yaug(nbus_[a], gbus_[b]);
      for (Index b = 0; b < nn_; ++b) ynn(a, b) = yaug(nbus_[a], nbus_[b]);
    }
    if (nn_ > 0) {
      Eigen::PartialPivLU<MatC> lu(ynn);
      kred_ = -lu.solve(yng);
      yred_ = ygg + ygn * kred_;
    } else {
      yred_ = ygg;
    }
    // real form of Y_red for the Schur complement
    for (Index a = 0; a < ng_; ++a)
      for (Index b = 0; b < ng_; ++b) {
        const Complex c = yred_(a, b);
        yred_real_(2 * a, 2 * b) = c.real();
        yred_real_(2 * a, 2 * b + 1) = -c.imag();
        yred_real_(2 * a + 1, 2 * b) = c.imag();
        yred_real_(2 * a + 1, 2 * b + 1) = c.real();
      }
    ++topology_version_;
  }

  /// @brief Solve the algebraic equations for y at fixed x (exact: they are linear in y).
  void solve_algebraic(const VecX& x, VecX& y) {
    VecC inj = VecC::Zero(ng_);
    for (const Unit& un : units_) {
      if (!un.in_service) continue;
      const Complex e = unit_source(un, x.data() + un.off);
      inj[un.gbus] += e * un.y_sys;
    }
    Eigen::PartialPivLU<MatC> lu(yred_);
    const VecC v = lu.solve(inj);
    for (Index k = 0; k < ng_; ++k) {
      y[2 * k] = v[k].real();
      y[2 * k + 1] = v[k].imag();
    }
  }

  /// Counter bumped by every rebuild (solvers refresh their Jacobian when it changes).
  [[nodiscard]] long topology_version() const noexcept { return topology_version_; }
  /// Bumped whenever parameters (H, D, references...) change in a way the Jacobian sees.
  [[nodiscard]] long parameter_version() const noexcept { return parameter_version_; }
  void touch_parameters() noexcept { ++parameter_version_; }

  // ------------------------------------------------------------------ events (allocating)
  /// Set a branch in or out of service and rebuild the reduction.
  void set_branch(Index k, bool on) {
    branch_on_[static_cast<std::size_t>(k)] = on ? 1 : 0;
    rebuild_network();
  }
  /// Trip (or restore) a unit: its Norton source and admittance leave the network, states
  /// freeze.
  void set_unit_in_service(Index u, bool on) {
    units_[static_cast<std::size_t>(u)].in_service = on;
    rebuild_network();
    touch_parameters();
  }
  /// Add a load step at bus i (MW, Mvar consumption at the initial voltage magnitude, folded
  /// into the constant admittance as the initial loads are).
  void add_load(Index i, double p_mw, double q_mvar) {
    const double vm2 = std::norm(grid_.v_pu[static_cast<std::size_t>(i)]);
    load_y_[static_cast<std::size_t>(i)] +=
        Complex(p_mw, -q_mvar) / grid_.base_mva / (vm2 > 0 ? vm2 : 1.0);
    rebuild_network();
  }
  /// Scale every load admittance by `s` (load-scale randomisation when re-initialising).
  void scale_loads(double s) {
    for (auto& y : load_y_) y *= s;
    rebuild_network();
  }
  /// Set unit u's inertia and damping (p.u. on MBASE).
  void set_unit_hd(Index u, double h_s, double d_pu) noexcept {
    units_[static_cast<std::size_t>(u)].h_s = h_s;
    units_[static_cast<std::size_t>(u)].d_pu = d_pu;
    touch_parameters();
  }

 private:
  void build_units(const DyrCase& dyr) {
    dyr_source_ = dyr.source;
    genrou_ = dyr.genrou;
    gencls_ = dyr.gencls;
    gensal_ = dyr.gensal;
    ieeex1_ = dyr.ieeex1;
    exdc2_ = dyr.exdc2;
    sexs_ = dyr.sexs;
    tgov1_ = dyr.tgov1;
    ieeeg1_ = dyr.ieeeg1;
    for (const auto& p : genrou_) grc_.emplace_back(p);
    for (const auto& p : gensal_) gsc_.emplace_back(p);
    for (const auto& p : ieeex1_) ieeex1c_.emplace_back(p);
    for (const auto& p : exdc2_) exdc2c_.emplace_back(p);
    for (const auto& p : sexs_) sexsc_.emplace_back(p);
    for (const auto& p : tgov1_) tgov1c_.emplace_back(p);
    for (const auto& p : ieeeg1_) ieeeg1c_.emplace_back(p);
    const auto& gens = grid_.gens;
    auto where = [&](int line) { return dyr.source + ":" + std::to_string(line) + ": "; };
    auto find_gen = [&](int bus, const std::string& id, const std::string& model, int line) {
      for (std::size_t g = 0; g < gens.size(); ++g)
        if (gens[g].bus_number == bus && gens[g].id == id) return static_cast<std::size_t>(g);
      throw ConfigError(where(line) + model + " at bus " + std::to_string(bus) + " id '" + id +
                        "' names no generator of the network");
    };
    const std::size_t ng = gens.size();
    std::vector<int> mach_of(ng, -1), exc_of(ng, -1), gov_of(ng, -1);
    std::vector<MachineKind> kind_of(ng, MachineKind::gencls);
    std::vector<ExciterKind> exck_of(ng, ExciterKind::none);
    std::vector<GovernorKind> govk_of(ng, GovernorKind::none);
    auto add_machine = [&](MachineKind kind, const char* model, int bus, const std::string& id,
                           int line, std::size_t k) {
      const std::size_t g = find_gen(bus, id, model, line);
      if (mach_of[g] >= 0)
        throw ConfigError(where(line) + "second machine model for generator at bus " +
                          std::to_string(bus));
      mach_of[g] = static_cast<int>(k);
      kind_of[g] = kind;
    };
    for (std::size_t k = 0; k < genrou_.size(); ++k)
      add_machine(MachineKind::genrou, "GENROU", genrou_[k].bus, genrou_[k].id, genrou_[k].line, k);
    for (std::size_t k = 0; k < gencls_.size(); ++k)
      add_machine(MachineKind::gencls, "GENCLS", gencls_[k].bus, gencls_[k].id, gencls_[k].line, k);
    for (std::size_t k = 0; k < gensal_.size(); ++k)
      add_machine(MachineKind::gensal, "GENSAL", gensal_[k].bus, gensal_[k].id, gensal_[k].line, k);
    auto add_exciter = [&](ExciterKind kind, const char* model, int bus, const std::string& id,
                           int line, std::size_t k) {
      const std::size_t g = find_gen(bus, id, model, line);
      if (mach_of[g] < 0 || kind_of[g] == MachineKind::gencls)
        throw ConfigError(where(line) + model + " at bus " + std::to_string(bus) +
                          " needs a GENROU or GENSAL machine (GENCLS has no field winding)");
      if (exck_of[g] != ExciterKind::none)
        throw ConfigError(where(line) + "second exciter model for generator at bus " +
                          std::to_string(bus));
      exc_of[g] = static_cast<int>(k);
      exck_of[g] = kind;
    };
    for (std::size_t k = 0; k < ieeex1_.size(); ++k)
      add_exciter(ExciterKind::ieeex1, "IEEEX1", ieeex1_[k].bus, ieeex1_[k].id, ieeex1_[k].line, k);
    for (std::size_t k = 0; k < exdc2_.size(); ++k)
      add_exciter(ExciterKind::exdc2, "EXDC2", exdc2_[k].bus, exdc2_[k].id, exdc2_[k].line, k);
    for (std::size_t k = 0; k < sexs_.size(); ++k)
      add_exciter(ExciterKind::sexs, "SEXS", sexs_[k].bus, sexs_[k].id, sexs_[k].line, k);
    auto add_governor = [&](GovernorKind kind, const char* model, int bus, const std::string& id,
                            int line, std::size_t k) {
      const std::size_t g = find_gen(bus, id, model, line);
      if (govk_of[g] != GovernorKind::none)
        throw ConfigError(where(line) + "second governor model for generator at bus " +
                          std::to_string(bus));
      gov_of[g] = static_cast<int>(k);
      govk_of[g] = kind;
    };
    for (std::size_t k = 0; k < tgov1_.size(); ++k)
      add_governor(GovernorKind::tgov1, "TGOV1", tgov1_[k].bus, tgov1_[k].id, tgov1_[k].line, k);
    for (std::size_t k = 0; k < ieeeg1_.size(); ++k)
      add_governor(GovernorKind::ieeeg1, "IEEEG1", ieeeg1_[k].bus, ieeeg1_[k].id, ieeeg1_[k].line,
                   k);
    // generator buses in order of first appearance
    std::vector<Index> gpos(static_cast<std::size_t>(grid_.n_bus()), -1);
    int off = 0;
    for (std::size_t g = 0; g < ng; ++g) {
      if (mach_of[g] < 0)
        throw ConfigError(dyr.source + ": generator at bus " + std::to_string(gens[g].bus_number) +
                          " id '" + gens[g].id + "' has no machine model (GENROU/GENSAL/GENCLS)");
      Unit un;
      un.kind = kind_of[g];
      un.gen = static_cast<Index>(g);
      un.machine = mach_of[g];
      un.exc_kind = exck_of[g];
      un.exc = exc_of[g];
      un.gov_kind = govk_of[g];
      un.gov = gov_of[g];
      un.exciter = un.exc_kind == ExciterKind::ieeex1 ? un.exc : -1;
      un.governor = un.gov_kind == GovernorKind::tgov1 ? un.gov : -1;
      un.mbase_mva = gens[g].mbase_mva;
      un.in_service = gens[g].in_service;
      std::string tag;
      std::vector<std::string> local;
      const auto km = static_cast<std::size_t>(un.machine);
      switch (un.kind) {
        case MachineKind::genrou: {
          const auto& p = genrou_[km];
          un.z_mach = Complex(gens[g].z_source_pu.real(), p.xd_pp);
          un.h_data_s = p.h_s;
          un.d_data_pu = p.d_pu;
          un.n = kGenrouStates;
          tag = "GENROU_";
          local = {".delta", ".dw", ".Eq_p", ".Ed_p", ".psi_kd", ".psi_kq"};
          break;
        }
        case MachineKind::gensal: {
          const auto& p = gensal_[km];
          un.z_mach = Complex(gens[g].z_source_pu.real(), p.xd_pp);
          un.h_data_s = p.h_s;
          un.d_data_pu = p.d_pu;
          un.n = kGensalStates;
          tag = "GENSAL_";
          local = {".delta", ".dw", ".Eq_p", ".psi_kd", ".psi_pp_q"};
          break;
        }
        case MachineKind::gencls: {
          const auto& p = gencls_[km];
          un.z_mach = gens[g].z_source_pu;
          un.h_data_s = p.h_s;
          un.d_data_pu = p.d_pu;
          un.n = kGenclsStates;
          tag = "GENCLS_";
          local = {".delta", ".dw"};
          break;
        }
      }
      if (std::abs(un.z_mach) <= 0.0)
        throw ConfigError("generator at bus " + std::to_string(gens[g].bus_number) +
                          ": zero source impedance");
      un.h_s = un.h_data_s;
      un.d_pu = un.d_data_pu;
      un.y_sys = (un.mbase_mva / grid_.base_mva) / un.z_mach;
      un.y_mach = 1.0 / un.z_mach;
      tag += std::to_string(gens[g].bus_number) + "_" + gens[g].id;
      const auto ke = static_cast<std::size_t>(un.exc);
      auto dc1_names = [&](const Ieeex1Const& c) {
        std::vector<std::string> en(static_cast<std::size_t>(c.n_states));
        if (c.has_tr) en[static_cast<std::size_t>(c.i_vm)] = ".exc_Vm";
        if (c.has_tb) en[static_cast<std::size_t>(c.i_ll)] = ".exc_xll";
        en[static_cast<std::size_t>(c.i_vr)] = ".exc_VR";
        en[static_cast<std::size_t>(c.i_efd)] = ".exc_Efd";
        en[static_cast<std::size_t>(c.i_xf)] = ".exc_xf";
        for (auto& s : en) local.push_back(s);
        return c.n_states;
      };
      switch (un.exc_kind) {
        case ExciterKind::ieeex1:
          un.off_exc = un.n;
          un.n += dc1_names(ieeex1c_[ke]);
          break;
        case ExciterKind::exdc2:
          un.off_exc = un.n;
          un.n += dc1_names(exdc2c_[ke].layout);
          break;
        case ExciterKind::sexs: {
          const auto& c = sexsc_[ke];
          un.off_exc = un.n;
          if (c.has_tb) local.push_back(".exc_xll");
          if (c.has_te) local.push_back(".exc_Efd");
          un.n += c.n_states;
          break;
        }
        case ExciterKind::none:
          break;
      }
      un.off_gov = un.n;
      const auto kg = static_cast<std::size_t>(un.gov);
      switch (un.gov_kind) {
        case GovernorKind::tgov1: {
          const auto& c = tgov1c_[kg];
          local.push_back(".gov_valve");
          if (c.has_t3) local.push_back(".gov_xll");
          un.n += c.n_states;
          break;
        }
        case GovernorKind::ieeeg1: {
          const auto& c = ieeeg1c_[kg];
          if (c.has_t1) local.push_back(".gov_xll");
          local.push_back(".gov_GV");
          static const char* const lag_names[4] = {".gov_x4", ".gov_x5", ".gov_x6", ".gov_x7"};
          for (int s = 0; s < 4; ++s)
            if (c.has_lag[s]) local.push_back(lag_names[s]);
          un.n += c.n_states;
          break;
        }
        case GovernorKind::none:
          local.push_back(".Pm_lag");
          un.n += 1;
          break;
      }
      if (un.n > kMaxUnitStates)
        throw ConfigError("generator at bus " + std::to_string(gens[g].bus_number) + ": " +
                          std::to_string(un.n) +
                          " states, more than kMaxUnitStates = " + std::to_string(kMaxUnitStates));
      for (auto& s : local) names_.push_back(tag + s);
      un.off = off;
      off += un.n;
      const Index b = gens[g].bus;
      if (gpos[static_cast<std::size_t>(b)] < 0) {
        gpos[static_cast<std::size_t>(b)] = static_cast<Index>(gbus_.size());
        gbus_.push_back(b);
      }
      un.gbus = gpos[static_cast<std::size_t>(b)];
      units_.push_back(un);
    }
    nx_ = off;
    for (Index i = 0; i < grid_.n_bus(); ++i)
      if (gpos[static_cast<std::size_t>(i)] < 0) nbus_.push_back(i);
    ng_ = static_cast<Index>(gbus_.size());
    nn_ = static_cast<Index>(nbus_.size());
  }

  void allocate() {
    x_ = VecX::Zero(nx_);
    y_ = VecX::Zero(2 * ng_);
    yred_ = MatC::Zero(ng_, ng_);
    yred_real_ = MatX::Zero(2 * ng_, 2 * ng_);
    kred_ = MatC::Zero(nn_, ng_);
    vgc_ = VecC::Zero(ng_);
    vnc_ = VecC::Zero(nn_);
  }

  void initialise() {
    // Generator injections consistent with this Ybus and the loads at the solved voltages:
    // S_inj,i = V_i conj((Y V)_i) + S_load,i, shared between the units of a bus in proportion
    // to their solved outputs (equal shares when those are zero).
    VecC v(nb_);
    for (Index i = 0; i < nb_; ++i) v[i] = grid_.v_pu[static_cast<std::size_t>(i)];
    VecC yv = VecC::Zero(nb_);
    for (Index i = 0; i < nb_; ++i) yv[i] += grid_.shunt_pu[static_cast<std::size_t>(i)] * v[i];
    for (std::size_t k = 0; k < grid_.branches.size(); ++k) {
      if (!branch_on_[k]) continue;
      const GridBranch& b = grid_.branches[k];
      yv[b.from] += b.yff * v[b.from] + b.yft * v[b.to];
      yv[b.to] += b.ytf * v[b.from] + b.ytt * v[b.to];
    }
    std::vector<Complex> s_bus(static_cast<std::size_t>(nb_));
    for (Index i = 0; i < nb_; ++i)
      s_bus[static_cast<std::size_t>(i)] =
          v[i] * std::conj(yv[i]) + grid_.load_s_pu[static_cast<std::size_t>(i)];
    std::vector<Complex> s_sum(static_cast<std::size_t>(nb_));
    std::vector<int> cnt(static_cast<std::size_t>(nb_), 0);
    for (const Unit& un : units_)
      if (un.in_service) {
        const Index b = grid_.gens[static_cast<std::size_t>(un.gen)].bus;
        s_sum[static_cast<std::size_t>(b)] += grid_.gens[static_cast<std::size_t>(un.gen)].s_pu;
        ++cnt[static_cast<std::size_t>(b)];
      }
    for (Unit& un : units_) {
      const GridGen& gg = grid_.gens[static_cast<std::size_t>(un.gen)];
      const Index b = gg.bus;
      const Complex vb = v[b];
      double* xu = x_.data() + un.off;
      for (int k = 0; k < un.n; ++k) xu[k] = 0.0;
      if (!un.in_service) continue;
      // share of the bus injection
      const Complex tot = s_sum[static_cast<std::size_t>(b)];
      Complex s_u;
      const int c = cnt[static_cast<std::size_t>(b)];
      auto share = [&](double part, double whole) {
        return std::abs(whole) > 1e-12 ? part / whole : 1.0 / c;
      };
      s_u = Complex(s_bus[static_cast<std::size_t>(b)].real() * share(gg.s_pu.real(), tot.real()),
                    s_bus[static_cast<std::size_t>(b)].imag() * share(gg.s_pu.imag(), tot.imag()));
      const Complex s_mach = s_u * grid_.base_mva / un.mbase_mva;
      const Complex i_mach = std::conj(s_mach / vb);
      double pm0 = 0.0;
      const std::string tag = std::to_string(gg.bus_number) + " '" + gg.id + "'";
      auto at = [&](int line) { return dyr_source_ + ":" + std::to_string(line) + ": "; };
      const auto km = static_cast<std::size_t>(un.machine);
      double efd0 = 0.0;
      switch (un.kind) {
        case MachineKind::genrou: {
          const auto& p = genrou_[km];
          if (!genrou_init(p, grc_[km], vb, i_mach, un.z_mach.real(), xu, efd0, pm0))
            throw ConfigError("GENROU at bus " + tag + ": initialisation did not converge");
          un.efd_const = efd0;
          break;
        }
        case MachineKind::gensal: {
          const auto& p = gensal_[km];
          if (!gensal_init(p, gsc_[km], vb, i_mach, un.z_mach.real(), xu, efd0, pm0))
            throw ConfigError(at(p.line) + "GENSAL at bus " + tag +
                              ": initialisation gives a non-finite state");
          un.efd_const = efd0;
          break;
        }
        case MachineKind::gencls:
          gencls_init(vb, i_mach, un.z_mach, xu, un.e_mag, pm0);
          break;
      }
      const auto ke = static_cast<std::size_t>(un.exc);
      switch (un.exc_kind) {
        case ExciterKind::ieeex1: {
          auto& lc = ieeex1c_[ke];
          if (!ieeex1_init(ieeex1_[ke], lc, efd0, std::abs(vb), xu + un.off_exc, un.vref))
            notes_.push_back("IEEEX1 at bus " + tag +
                             ": initial VR outside [VRMIN, VRMAX]; "
                             "limit widened to the initial value");
          break;
        }
        case ExciterKind::exdc2: {
          auto& lc = exdc2c_[ke];
          bool widened = false;
          if (!exdc2_init(lc, efd0, std::abs(vb), xu + un.off_exc, un.vref, widened))
            throw ConfigError(at(exdc2_[ke].line) + "EXDC2 at bus " + tag +
                              ": no steady state for Efd0 = " + std::to_string(efd0) +
                              ", Vt = " + std::to_string(std::abs(vb)) +
                              (lc.ke_automatic ? " (KE = 0 needs Efd0 > 0)" : ""));
          if (widened)
            notes_.push_back("EXDC2 at bus " + tag +
                             ": initial VR outside [VRMIN Vt, VRMAX Vt]; "
                             "limit widened to the initial value");
          break;
        }
        case ExciterKind::sexs: {
          auto& lc = sexsc_[ke];
          if (!sexs_init(sexs_[ke], lc, efd0, std::abs(vb), xu + un.off_exc, un.vref))
            notes_.push_back("SEXS at bus " + tag + ": initial Efd " + std::to_string(efd0) +
                             " outside [EMIN, EMAX]; limit widened to the initial value");
          break;
        }
        case ExciterKind::none:
          break;
      }
      const auto kg = static_cast<std::size_t>(un.gov);
      switch (un.gov_kind) {
        case GovernorKind::tgov1: {
          auto& lc = tgov1c_[kg];
          if (!tgov1_init(tgov1_[kg], lc, pm0, xu + un.off_gov, un.p_ref))
            notes_.push_back("TGOV1 at bus " + tag + ": initial valve " + std::to_string(pm0) +
                             " p.u. outside [VMIN, VMAX]; limit widened to the initial value");
          break;
        }
        case GovernorKind::ieeeg1: {
          auto& lc = ieeeg1c_[kg];
          if (!ieeeg1_init(ieeeg1_[kg], lc, pm0, xu + un.off_gov, un.p_ref))
            notes_.push_back("IEEEG1 at bus " + tag + ": initial valve " +
                             std::to_string(pm0 / lc.ksum) +
                             " p.u. outside [PMIN, PMAX]; limit widened to the initial value");
          break;
        }
        case GovernorKind::none:
          xu[un.off_gov] = pm0;
          un.p_ref = pm0;
          break;
      }
      if (un.kind == MachineKind::gensal || un.exc_kind == ExciterKind::exdc2 ||
          un.exc_kind == ExciterKind::sexs || un.gov_kind == GovernorKind::ieeeg1) {
        // extreme (valid) data can overflow: refuse with the records' lines, not NaN states
        bool finite = std::isfinite(un.vref) && std::isfinite(un.p_ref);
        for (int k = 0; k < un.n; ++k) finite = finite && std::isfinite(xu[k]);
        if (!finite)
          throw ConfigError(dyr_source_ + ": unit at bus " + tag + " (DYR lines " +
                            record_lines(un) + "): initialisation gives a non-finite state");
      }
    }
    rebuild_network();
    solve_algebraic(x_, y_);
  }

  /// The DYR lines of unit un's records, "a, b, c" (machine, exciter, governor).
  [[nodiscard]] std::string record_lines(const Unit& un) const {
    const auto km = static_cast<std::size_t>(un.machine);
    int lines[3] = {0, 0, 0};
    switch (un.kind) {
      case MachineKind::genrou:
        lines[0] = genrou_[km].line;
        break;
      case MachineKind::gensal:
        lines[0] = gensal_[km].line;
        break;
      case MachineKind::gencls:
        lines[0] = gencls_[km].line;
        break;
    }
    const auto ke = static_cast<std::size_t>(un.exc);
    switch (un.exc_kind) {
      case ExciterKind::ieeex1:
        lines[1] = ieeex1_[ke].line;
        break;
      case ExciterKind::exdc2:
        lines[1] = exdc2_[ke].line;
        break;
      case ExciterKind::sexs:
        lines[1] = sexs_[ke].line;
        break;
      case ExciterKind::none:
        break;
    }
    const auto kg = static_cast<std::size_t>(un.gov);
    switch (un.gov_kind) {
      case GovernorKind::tgov1:
        lines[2] = tgov1_[kg].line;
        break;
      case GovernorKind::ieeeg1:
        lines[2] = ieeeg1_[kg].line;
        break;
      case GovernorKind::none:
        break;
    }
    std::string out;
    for (int l : lines)
      if (l > 0) out += (out.empty() ? "" : ", ") + std::to_string(l);
    return out;
  }

  GridData grid_;
  double w0_ = 0.0;
  Index nb_ = 0, ng_ = 0, nn_ = 0, nx_ = 0;
  std::vector<Unit> units_;
  std::vector<GenrouParams> genrou_;
  std::vector<GenrouConst> grc_;
  std::vector<GenclsParams> gencls_;
  std::vector<Ieeex1Params> ieeex1_;
  std::vector<Ieeex1Const> ieeex1c_;
  std::vector<Tgov1Params> tgov1_;
  std::vector<Tgov1Const> tgov1c_;
  std::vector<GensalParams> gensal_;
  std::vector<GensalConst> gsc_;
  std::vector<Exdc2Params> exdc2_;
  std::vector<Exdc2Const> exdc2c_;
  std::vector<SexsParams> sexs_;
  std::vector<SexsConst> sexsc_;
  std::vector<Ieeeg1Params> ieeeg1_;
  std::vector<Ieeeg1Const> ieeeg1c_;
  std::string dyr_source_;
  std::vector<Index> gbus_, nbus_;
  std::vector<Complex> load_y_;
  std::vector<std::uint8_t> branch_on_, alive_;
  int n_islands_ = 0;
  std::vector<std::string> names_, notes_;
  VecX x_, y_;
  MatC yred_, kred_;
  MatX yred_real_;
  mutable VecC vgc_, vnc_;
  long topology_version_ = 0, parameter_version_ = 0;

  friend class TrapezoidSolver;

 public:
  /// Real form of Y_red (2 n_gen_bus square), g_y of the DAE.
  [[nodiscard]] const MatX& y_red_real() const noexcept { return yred_real_; }
};

}  // namespace gridshield::power::dynamics
