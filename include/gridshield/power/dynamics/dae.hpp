// SPDX-License-Identifier: MIT
// The power-system DAE: GENROU/GENCLS machines with IEEEX1 and TGOV1 (or a 0.5 s Pm lag),
// constant-impedance loads, and the network algebraic equations, reduced exactly.
//
// Formulation. Differential states x: per unit, [machine | exciter | governor or Pm lag]
// (layouts in genrou.hpp, gencls.hpp, ieeex1.hpp, tgov1.hpp). Every machine is, as in PSS/E, a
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
#include "gridshield/power/dynamics/gencls.hpp"
#include "gridshield/power/dynamics/genrou.hpp"
#include "gridshield/power/dynamics/grid_data.hpp"
#include "gridshield/power/dynamics/ieeex1.hpp"
#include "gridshield/power/dynamics/tgov1.hpp"
#include "gridshield/power/io/psse_dyr.hpp"

namespace gridshield::power::dynamics {

/// Machine model of a unit.
enum class MachineKind : std::uint8_t { genrou, gencls };

/// Largest number of states of one unit (GENROU 6 + IEEEX1 5 + TGOV1 2 = 13).
inline constexpr int kMaxUnitStates = 16;

/// Time constant of the Pm lag of an ungoverned unit (docs/plant.md#control-interface), s.
inline constexpr double kUngovernedLagS = 0.5;

/// @brief One generating unit: machine + optional exciter + governor (or Pm lag).
struct Unit {
  MachineKind kind = MachineKind::gencls;
  Index gen = 0;      ///< index into GridData::gens (raw generator order)
  int machine = -1;   ///< index into genrou / gencls parameter arrays
  int exciter = -1;   ///< index into ieeex1 arrays, -1 = constant Efd
  int governor = -1;  ///< index into tgov1 arrays, -1 = Pm lag
  int off = 0;        ///< first state in x
  int n = 0;          ///< number of states
  int off_exc = -1;   ///< exciter states (relative to off), -1 when none
  int off_gov = -1;   ///< governor or lag states (relative to off)
  Index gbus = 0;     ///< position of its bus among the generator buses
  double mbase_mva = 100.0;
  Complex z_mach;          ///< Ra + jX'' (GENROU) or ZSORCE (GENCLS), p.u. MBASE
  Complex y_sys;           ///< Norton admittance on the system base
  Complex y_mach;          ///< 1 / z_mach
  double h_s = 0.0;        ///< inertia in use (after scaling), s on MBASE
  double d_pu = 0.0;       ///< damping in use, p.u. on MBASE
  double h_data_s = 0.0;   ///< inertia from the DYR file
  double d_data_pu = 0.0;  ///< damping from the DYR file
  bool in_service = true;
  std::uint8_t hold = 0;  ///< limiter holds this step: bit 0 exciter VR, bit 1 governor valve
  // operating-point constants set at initialisation
  double e_mag = 0.0;      ///< GENCLS |E'|
  double efd_const = 0.0;  ///< Efd of a GENROU without exciter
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
  [[nodiscard]] const std::vector<Complex>& load_admittance() const noexcept { return load_y_; }

  /// Mechanical power of unit u (p.u. MBASE) at states x.
  [[nodiscard]] double unit_pm(Index u, const double* xg) const noexcept {
    const Unit& un = units_[static_cast<std::size_t>(u)];
    const double* xu = xg + un.off;
    if (un.governor >= 0)
      return tgov1_pm(tgov1_[static_cast<std::size_t>(un.governor)],
                      tgov1c_[static_cast<std::size_t>(un.governor)], xu + un.off_gov, xu[1]);
    return xu[un.off_gov];
  }
  /// Reference of unit u (governor P_ref or lag target), p.u. MBASE.
  void set_unit_reference(Index u, double p_ref_pu) noexcept {
    units_[static_cast<std::size_t>(u)].p_ref = p_ref_pu;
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
    Complex e;
    if (un.kind == MachineKind::genrou)
      e = genrou_e_pp(grc_[static_cast<std::size_t>(un.machine)], xu);
    else
      e = gencls_e(un.e_mag, xu);
    i_mach = (e - v) * un.y_mach;
    i_norton = e * un.y_sys;
    // exciter
    double efd = un.efd_const;
    if (un.exciter >= 0) {
      const auto& p = ieeex1_[static_cast<std::size_t>(un.exciter)];
      const auto& c = ieeex1c_[static_cast<std::size_t>(un.exciter)];
      ieeex1_f(p, c, xu + un.off_exc, std::abs(v), un.vref, fu + un.off_exc, (un.hold & 1) != 0);
      efd = xu[un.off_exc + c.i_efd];
    }
    // governor / lag
    double pm;
    if (un.governor >= 0) {
      const auto& p = tgov1_[static_cast<std::size_t>(un.governor)];
      const auto& c = tgov1c_[static_cast<std::size_t>(un.governor)];
      tgov1_f(p, c, xu + un.off_gov, un.p_ref, xu[1], fu + un.off_gov, (un.hold & 2) != 0);
      pm = tgov1_pm(p, c, xu + un.off_gov, xu[1]);
    } else {
      fu[un.off_gov] = (un.p_ref - xu[un.off_gov]) / kUngovernedLagS;
      pm = xu[un.off_gov];
    }
    if (un.kind == MachineKind::genrou)
      genrou_f(genrou_[static_cast<std::size_t>(un.machine)],
               grc_[static_cast<std::size_t>(un.machine)], xu, i_mach, efd, pm, w0_, un.h_s,
               un.d_pu, fu);
    else
      gencls_f(un.e_mag, xu, i_mach, pm, w0_, un.h_s, un.d_pu, fu);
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
    const Complex e =
        un.kind == MachineKind::genrou
            ? genrou_e_pp(grc_[static_cast<std::size_t>(un.machine)], x.data() + un.off)
            : gencls_e(un.e_mag, x.data() + un.off);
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
      if (!un.in_service || (un.exciter < 0 && un.governor < 0)) continue;
      Complex a, b;
      const double* xu = x.data() + un.off;
      unit_eval(un, xu, vg(y, un.gbus), fu, a, b);
      std::uint8_t h = 0;
      if (un.exciter >= 0) {
        const auto& c = ieeex1c_[static_cast<std::size_t>(un.exciter)];
        const int k = un.off_exc + c.i_vr;
        if (limiter_holds(xu[k], fu[k], c.vrmin, c.vrmax)) h |= 1;
      }
      if (un.governor >= 0) {
        const auto& c = tgov1c_[static_cast<std::size_t>(un.governor)];
        if (limiter_holds(xu[un.off_gov], fu[un.off_gov], c.vmin, c.vmax)) h |= 2;
      }
      un.hold = h;
      changed |= h != before;
    }
    return changed;
  }

  /// Clamp limited states (non-windup limiters) after an accepted step; true if any moved.
  bool clamp_limits(VecX& x) const noexcept {
    bool moved = false;
    for (const Unit& un : units_) {
      double* xu = x.data() + un.off;
      if (un.exciter >= 0) {
        const auto& c = ieeex1c_[static_cast<std::size_t>(un.exciter)];
        const double before = xu[un.off_exc + c.i_vr];
        ieeex1_clamp(c, xu + un.off_exc);
        moved |= before != xu[un.off_exc + c.i_vr];
      }
      if (un.governor >= 0) {
        const auto& c = tgov1c_[static_cast<std::size_t>(un.governor)];
        const double before = xu[un.off_gov];
        tgov1_clamp(c, xu + un.off_gov);
        moved |= before != xu[un.off_gov];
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
      const Complex e =
          un.kind == MachineKind::genrou
              ? genrou_e_pp(grc_[static_cast<std::size_t>(un.machine)], x.data() + un.off)
              : gencls_e(un.e_mag, x.data() + un.off);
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
    genrou_ = dyr.genrou;
    gencls_ = dyr.gencls;
    ieeex1_ = dyr.ieeex1;
    tgov1_ = dyr.tgov1;
    for (const auto& p : genrou_) grc_.emplace_back(p);
    for (const auto& p : ieeex1_) ieeex1c_.emplace_back(p);
    for (const auto& p : tgov1_) tgov1c_.emplace_back(p);
    const auto& gens = grid_.gens;
    auto find_gen = [&](int bus, const std::string& id, const std::string& model, int line) {
      for (std::size_t g = 0; g < gens.size(); ++g)
        if (gens[g].bus_number == bus && gens[g].id == id) return static_cast<Index>(g);
      throw ConfigError(dyr.source + ":" + std::to_string(line) + ": " + model + " at bus " +
                        std::to_string(bus) + " id '" + id + "' names no generator of the network");
    };
    std::vector<int> mach_of(gens.size(), -1), kind_of(gens.size(), -1), exc_of(gens.size(), -1),
        gov_of(gens.size(), -1);
    for (std::size_t k = 0; k < genrou_.size(); ++k) {
      const Index g = find_gen(genrou_[k].bus, genrou_[k].id, "GENROU", genrou_[k].line);
      if (mach_of[static_cast<std::size_t>(g)] >= 0)
        throw ConfigError(dyr.source + ":" + std::to_string(genrou_[k].line) +
                          ": second machine model for generator at bus " +
                          std::to_string(genrou_[k].bus));
      mach_of[static_cast<std::size_t>(g)] = static_cast<int>(k);
      kind_of[static_cast<std::size_t>(g)] = 0;
    }
    for (std::size_t k = 0; k < gencls_.size(); ++k) {
      const Index g = find_gen(gencls_[k].bus, gencls_[k].id, "GENCLS", gencls_[k].line);
      if (mach_of[static_cast<std::size_t>(g)] >= 0)
        throw ConfigError(dyr.source + ":" + std::to_string(gencls_[k].line) +
                          ": second machine model for generator at bus " +
                          std::to_string(gencls_[k].bus));
      mach_of[static_cast<std::size_t>(g)] = static_cast<int>(k);
      kind_of[static_cast<std::size_t>(g)] = 1;
    }
    for (std::size_t k = 0; k < ieeex1_.size(); ++k) {
      const Index g = find_gen(ieeex1_[k].bus, ieeex1_[k].id, "IEEEX1", ieeex1_[k].line);
      if (kind_of[static_cast<std::size_t>(g)] != 0)
        throw ConfigError(dyr.source + ":" + std::to_string(ieeex1_[k].line) + ": IEEEX1 at bus " +
                          std::to_string(ieeex1_[k].bus) +
                          " needs a GENROU machine (GENCLS has no field winding)");
      exc_of[static_cast<std::size_t>(g)] = static_cast<int>(k);
    }
    for (std::size_t k = 0; k < tgov1_.size(); ++k) {
      const Index g = find_gen(tgov1_[k].bus, tgov1_[k].id, "TGOV1", tgov1_[k].line);
      gov_of[static_cast<std::size_t>(g)] = static_cast<int>(k);
    }
    // generator buses in order of first appearance
    std::vector<Index> gpos(static_cast<std::size_t>(grid_.n_bus()), -1);
    int off = 0;
    for (std::size_t g = 0; g < gens.size(); ++g) {
      if (mach_of[g] < 0)
        throw ConfigError(dyr.source + ": generator at bus " + std::to_string(gens[g].bus_number) +
                          " id '" + gens[g].id + "' has no machine model (GENROU/GENCLS)");
      Unit un;
      un.kind = kind_of[g] == 0 ? MachineKind::genrou : MachineKind::gencls;
      un.gen = static_cast<Index>(g);
      un.machine = mach_of[g];
      un.exciter = exc_of[g];
      un.governor = gov_of[g];
      un.mbase_mva = gens[g].mbase_mva;
      un.in_service = gens[g].in_service;
      std::string tag;
      if (un.kind == MachineKind::genrou) {
        const auto& p = genrou_[static_cast<std::size_t>(un.machine)];
        un.z_mach = Complex(gens[g].z_source_pu.real(), p.xd_pp);
        un.h_data_s = p.h_s;
        un.d_data_pu = p.d_pu;
        un.n = kGenrouStates;
        tag = "GENROU_";
      } else {
        const auto& p = gencls_[static_cast<std::size_t>(un.machine)];
        un.z_mach = gens[g].z_source_pu;
        un.h_data_s = p.h_s;
        un.d_data_pu = p.d_pu;
        un.n = kGenclsStates;
        tag = "GENCLS_";
      }
      if (std::abs(un.z_mach) <= 0.0)
        throw ConfigError("generator at bus " + std::to_string(gens[g].bus_number) +
                          ": zero source impedance");
      un.h_s = un.h_data_s;
      un.d_pu = un.d_data_pu;
      un.y_sys = (un.mbase_mva / grid_.base_mva) / un.z_mach;
      un.y_mach = 1.0 / un.z_mach;
      tag += std::to_string(gens[g].bus_number) + "_" + gens[g].id;
      std::vector<std::string> local;
      if (un.kind == MachineKind::genrou)
        local = {".delta", ".dw", ".Eq_p", ".Ed_p", ".psi_kd", ".psi_kq"};
      else
        local = {".delta", ".dw"};
      if (un.exciter >= 0) {
        const auto& c = ieeex1c_[static_cast<std::size_t>(un.exciter)];
        un.off_exc = un.n;
        std::vector<std::string> en(static_cast<std::size_t>(c.n_states));
        if (c.has_tr) en[static_cast<std::size_t>(c.i_vm)] = ".exc_Vm";
        if (c.has_tb) en[static_cast<std::size_t>(c.i_ll)] = ".exc_xll";
        en[static_cast<std::size_t>(c.i_vr)] = ".exc_VR";
        en[static_cast<std::size_t>(c.i_efd)] = ".exc_Efd";
        en[static_cast<std::size_t>(c.i_xf)] = ".exc_xf";
        for (auto& s : en) local.push_back(s);
        un.n += c.n_states;
      }
      un.off_gov = un.n;
      if (un.governor >= 0) {
        const auto& c = tgov1c_[static_cast<std::size_t>(un.governor)];
        local.push_back(".gov_valve");
        if (c.has_t3) local.push_back(".gov_xll");
        un.n += c.n_states;
      } else {
        local.push_back(".Pm_lag");
        un.n += 1;
      }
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
      if (un.kind == MachineKind::genrou) {
        const auto& p = genrou_[static_cast<std::size_t>(un.machine)];
        double efd0 = 0.0;
        if (!genrou_init(p, grc_[static_cast<std::size_t>(un.machine)], vb, i_mach,
                         un.z_mach.real(), xu, efd0, pm0))
          throw ConfigError("GENROU at bus " + tag + ": initialisation did not converge");
        un.efd_const = efd0;
        if (un.exciter >= 0) {
          auto& c = ieeex1c_[static_cast<std::size_t>(un.exciter)];
          if (!ieeex1_init(ieeex1_[static_cast<std::size_t>(un.exciter)], c, efd0, std::abs(vb),
                           xu + un.off_exc, un.vref))
            notes_.push_back("IEEEX1 at bus " + tag +
                             ": initial VR outside [VRMIN, VRMAX]; "
                             "limit widened to the initial value");
        }
      } else {
        gencls_init(vb, i_mach, un.z_mach, xu, un.e_mag, pm0);
      }
      if (un.governor >= 0) {
        auto& c = tgov1c_[static_cast<std::size_t>(un.governor)];
        if (!tgov1_init(tgov1_[static_cast<std::size_t>(un.governor)], c, pm0, xu + un.off_gov,
                        un.p_ref))
          notes_.push_back("TGOV1 at bus " + tag + ": initial valve " + std::to_string(pm0) +
                           " p.u. outside [VMIN, VMAX]; limit widened to the initial value");
      } else {
        xu[un.off_gov] = pm0;
        un.p_ref = pm0;
      }
    }
    rebuild_network();
    solve_algebraic(x_, y_);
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
