// SPDX-License-Identifier: MIT
// DynamicsModel: the constants of the power-system DAE (unit parameters and their derived
// constants, the grid, the state layout, the bus partition) and the initial operating point it
// was initialised at.
//
// What is model and what is data (docs/plant.md#dynamics-model-and-data). The model holds what no
// event changes: the grid as given, every DYR record with its derived constants (limits widened at
// initialisation included), the units' layout in x and their Norton sources, the partition of
// the buses into generator buses and the others, state names and initialisation notes. It also
// keeps the initial operating point (x0, y0, the units' initial references, the base-case
// status and loads and their reduction) so that DynamicsData(model) starts at the equilibrium
// without redoing the initialisation.
//
// The network reduction Y_red, K is data. Branch status, unit service and load admittances
// change at run time (events), and the reduction and its islands follow from them, so they sit
// in the data next to what they follow, and an event rebuilds them in place. Only the sizes are
// the model's: the bus partition never changes (a tripped unit's bus stays a generator bus; a
// dead bus is held at 0 inside the same partition), so Y_red is always n_gen_bus square and K
// n_other_bus x n_gen_bus. Rebuilding the model for an event instead would make it mutable and
// shared: one data's line trip would change the network of every other data of the same model
// (parallel rollouts, the perturbed copies of settled_sensitivity and small_signal_loop), and it
// would re-run the initialisation, which an event must not do.
#pragma once

#include <cmath>
#include <complex>
#include <cstdint>
#include <numbers>
#include <string>
#include <utility>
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
#include "gridshield/power/dynamics/loads.hpp"
#include "gridshield/power/dynamics/network_reduction.hpp"
#include "gridshield/power/dynamics/sexs.hpp"
#include "gridshield/power/dynamics/tgov1.hpp"
#include "gridshield/power/dynamics/unit.hpp"
#include "gridshield/power/io/psse_dyr.hpp"

namespace gridshield::power::dynamics {

struct DynamicsModel;

/// @brief Subtransient (GENROU, GENSAL) or internal (GENCLS) source voltage of unit `un` at its
/// states `xu` (un.n values), network frame, p.u. MBASE.
/// @note noexcept, allocation-free.
inline Complex unit_source(const DynamicsModel& m, const UnitModel& un, const double* xu) noexcept;

// Helpers of the model's set-up. Not `detail`: gridshield::power::detail exists, and code that
// uses both power and power::dynamics would find two.
namespace dae_detail {
/// Generator-bus voltages at states x: I_N from the in-service units' sources, Y_red V_g = I_N
/// with the factors in `r`, written interleaved into y (2 n_gen_bus). `inj` and `vg` are
/// n_gen_bus scratch vectors.
inline void solve_gen_voltages(const DynamicsModel& m, const std::vector<UnitState>& states,
                               const NetworkReduction& r, const VecX& x, VecC& inj, VecC& vg,
                               VecX& y) noexcept;
}  // namespace dae_detail

/// @brief The constants of the power-system DAE and the operating point it was initialised at.
///
/// Built once from a solved flow (GridData) and the dynamic records (DyrCase); never changed
/// afterwards (pass it as `const DynamicsModel&`). Every run-time quantity lives in a
/// DynamicsData sized by `DynamicsData(const DynamicsModel&)`; one model serves any number of
/// datas. Parameter arrays are indexed by UnitModel::machine (by kind), ::exc (by exc_kind) and
/// ::gov (by gov_kind).
struct DynamicsModel {
  GridData grid;                 ///< the network and solved flow the model was built from
  double w0 = 0.0;               ///< nominal angular frequency, rad/s
  std::string dyr_source;        ///< file name of the DYR records (messages)
  std::vector<UnitModel> units;  ///< one per generator of `grid`, raw generator order
  std::vector<GenrouParams> genrou;
  std::vector<GenrouConst> genrou_const;
  std::vector<GenclsParams> gencls;
  std::vector<GensalParams> gensal;
  std::vector<GensalConst> gensal_const;
  std::vector<Ieeex1Params> ieeex1;
  std::vector<Ieeex1Const> ieeex1_const;  ///< effective (limits widened at initialisation)
  std::vector<Exdc2Params> exdc2;
  std::vector<Exdc2Const> exdc2_const;  ///< effective (KE when automatic, widened limits)
  std::vector<SexsParams> sexs;
  std::vector<SexsConst> sexs_const;  ///< effective layout and Efd limits
  std::vector<Tgov1Params> tgov1;
  std::vector<Tgov1Const> tgov1_const;  ///< effective valve limits and layout
  std::vector<Ieeeg1Params> ieeeg1;
  std::vector<Ieeeg1Const> ieeeg1_const;  ///< effective layout and valve limits
  /// Retained bus index -> bus index: the generator buses first (first appearance; units' gbus
  /// index them), then the buses of the nonlinear loads that are not generator buses (load
  /// order). Every "generator-bus" size (y, Y_red) counts all of them.
  std::vector<Index> gen_buses;
  std::vector<Index> other_buses;  ///< the remaining buses, ascending
  Index n_machine_bus = 0;         ///< how many of gen_buses carry units (the first ones)
  // loads (docs/plant.md#network-and-loads): shares and breaks, and the loads with a constant-
  // power or constant-current part ("nonlinear loads"), none when loads.all_impedance()
  LoadModel loads;
  std::vector<Index> load_bus;     ///< per nonlinear load: its bus index
  std::vector<Index> load_pos;     ///< per nonlinear load: its retained bus index (into y)
  std::vector<double> load_v0;     ///< per nonlinear load: initial |V|, p.u.
  std::vector<Complex> load_sp0;   ///< per nonlinear load: initial constant-power part
  std::vector<Complex> load_si0;   ///< per nonlinear load: initial constant-current part at v0
  std::vector<Index> load_of_bus;  ///< per bus: its nonlinear load or -1 (empty: none at all)
  std::vector<std::string> state_names;  ///< per state, "GENROU_21_1.delta", ...
  std::vector<std::string> init_notes;   ///< limits widened because the data violate them, ...
  // initial operating point (every derivative zero), where DynamicsData(model) starts
  VecX x0;                             ///< (n_states) differential states
  VecX y0;                             ///< (2 n_gen_bus) generator-bus voltages, Re/Im interleaved
  std::vector<UnitState> unit_state0;  ///< per unit: service, references, H and D from the data
  std::vector<std::uint8_t> branch_on0;  ///< per branch: 1 in service (from `grid`)
  std::vector<Complex> load_y0;          ///< per bus: load admittance from the flow, system base
  NetworkReduction reduction0;           ///< the reduction of the base case

  DynamicsModel() = default;

  /// @brief Build the DAE for `grid_in` with the dynamic data `dyr` and initialise it from the
  /// solved flow in `grid_in` with every derivative zero.
  /// @throws ConfigError when a generator has no machine record, a record names no generator,
  ///         or a machine cannot be initialised.
  /// @param loads the load model (default: every load a constant impedance at its initial
  /// voltage); the loads with a constant-power or constant-current share are kept as buses of
  /// the reduced network. @throws ConfigError also when `loads` is invalid.
  DynamicsModel(const GridData& grid_in, const DyrCase& dyr, const LoadModel& loads = {});

  [[nodiscard]] Index n_states() const noexcept { return x0.size(); }
  /// Nonlinear loads (with a constant-power or constant-current part).
  [[nodiscard]] Index n_loads() const noexcept { return static_cast<Index>(load_bus.size()); }
  /// The nonlinear load of bus i, or -1.
  [[nodiscard]] Index load_of(Index i) const noexcept {
    return load_of_bus.empty() ? -1 : load_of_bus[static_cast<std::size_t>(i)];
  }
  [[nodiscard]] Index n_units() const noexcept { return static_cast<Index>(units.size()); }
  [[nodiscard]] Index n_bus() const noexcept { return grid.n_bus(); }
  [[nodiscard]] Index n_gen_bus() const noexcept { return static_cast<Index>(gen_buses.size()); }
  [[nodiscard]] Index n_other_bus() const noexcept {
    return static_cast<Index>(other_buses.size());
  }
};

inline Complex unit_source(const DynamicsModel& m, const UnitModel& un, const double* xu) noexcept {
  switch (un.kind) {
    case MachineKind::genrou:
      return genrou_e_pp(m.genrou_const[static_cast<std::size_t>(un.machine)], xu);
    case MachineKind::gensal:
      return gensal_e_pp(m.gensal_const[static_cast<std::size_t>(un.machine)], xu);
    case MachineKind::gencls:
      break;
  }
  return gencls_e(un.e_mag, xu);
}

namespace dae_detail {
inline void solve_gen_voltages(const DynamicsModel& m, const std::vector<UnitState>& states,
                               const NetworkReduction& r, const VecX& x, VecC& inj, VecC& vg,
                               VecX& y) noexcept {
  inj.setZero();
  for (std::size_t u = 0; u < m.units.size(); ++u) {
    if (!states[u].in_service) continue;
    const UnitModel& un = m.units[u];
    const Complex e = unit_source(m, un, x.data() + un.off);
    inj[un.gbus] += e * un.y_sys;
  }
  vg = r.y_red_lu.solve(inj);
  for (Index k = 0; k < vg.size(); ++k) {
    y[2 * k] = vg[k].real();
    y[2 * k + 1] = vg[k].imag();
  }
}

/// g += the nonlinear loads' currents at the retained buses (2 n_gen_bus, interleaved), with the
/// constant-power parts `sp` and constant-current parts `si` (one per nonlinear load of `m`);
/// loads on dead buses draw nothing. When `jac` is non-null, their 2x2 Jacobian blocks are added
/// to it too (2 n_gen_bus square).
inline void add_load_currents(const DynamicsModel& m, const NetworkReduction& r,
                              const std::vector<Complex>& sp, const std::vector<Complex>& si,
                              const VecX& y, VecX* g, MatX* jac) noexcept {
  double j[4];
  for (std::size_t l = 0; l < m.load_bus.size(); ++l) {
    if (!r.alive[static_cast<std::size_t>(m.load_bus[l])]) continue;
    const Index k = m.load_pos[l];
    const Complex i = load_current(m.loads, sp[l], si[l], m.load_v0[l],
                                   Complex(y[2 * k], y[2 * k + 1]), jac ? j : nullptr);
    if (g != nullptr) {
      (*g)[2 * k] += i.real();
      (*g)[2 * k + 1] += i.imag();
    }
    if (jac != nullptr) {
      (*jac)(2 * k, 2 * k) += j[0];
      (*jac)(2 * k, 2 * k + 1) += j[1];
      (*jac)(2 * k + 1, 2 * k) += j[2];
      (*jac)(2 * k + 1, 2 * k + 1) += j[3];
    }
  }
}

/// Newton iterations limit and tolerance (max |update|, p.u.) of the algebraic solve with
/// nonlinear loads.
inline constexpr int kLoadNewtonMaxIter = 30;
inline constexpr double kLoadNewtonTol = 1e-12;

/// The retained-bus voltages at states x with nonlinear loads: Newton on
/// g(y) = Y_red y - I_N(x) + I_L(y) from `y` (when finite; else from the solve without the
/// nonlinear loads), full Jacobian each iteration. `inj` (n_gen_bus), `g`, `dy` (2 n_gen_bus),
/// `jac` and `lu` (2 n_gen_bus square) are scratch. @return false when it did not converge
/// (no voltage solution near `y`: past the nose of the loads' PV curve); y is then reset to its
/// start (kept in `y_start`, 2 n_gen_bus scratch). @note noexcept, allocation-free with sized
/// scratch.
inline bool solve_with_loads(const DynamicsModel& m, const std::vector<UnitState>& states,
                             const NetworkReduction& r, const std::vector<Complex>& sp,
                             const std::vector<Complex>& si, const VecX& x, VecC& inj, VecC& vg,
                             VecX& y, VecX& y_start, VecX& g, VecX& dy, MatX& jac,
                             Eigen::PartialPivLU<MatX>& lu) noexcept {
  if (!y.allFinite()) solve_gen_voltages(m, states, r, x, inj, vg, y);
  y_start = y;
  // inj: the units' Norton currents (solve_gen_voltages left them there only on that path)
  inj.setZero();
  for (std::size_t u = 0; u < m.units.size(); ++u) {
    if (!states[u].in_service) continue;
    const UnitModel& un = m.units[u];
    inj[un.gbus] += unit_source(m, un, x.data() + un.off) * un.y_sys;
  }
  for (int it = 0; it < kLoadNewtonMaxIter; ++it) {
    g.noalias() = r.y_red_real * y;
    for (Index k = 0; k < inj.size(); ++k) {
      g[2 * k] -= inj[k].real();
      g[2 * k + 1] -= inj[k].imag();
    }
    jac = r.y_red_real;
    add_load_currents(m, r, sp, si, y, &g, &jac);
    lu.compute(jac);
    dy.noalias() = lu.solve(g);
    y -= dy;
    const double dmax = dy.cwiseAbs().maxCoeff();
    if (!std::isfinite(dmax)) break;
    if (dmax < kLoadNewtonTol) return true;
  }
  y = y_start;
  return false;
}

/// @brief The set-up of a DynamicsModel: the units built from the DYR records on one record per
/// unit (Unit), initialised from the flow, and the base-case reduction.
///
/// Runs once, inside DynamicsModel's constructor, which then keeps the results. It is the code
/// DaeSystem was built with before the Model/Data split, kept in that shape on purpose: with
/// FMA, g++ contracts the complex products of the injection sums in an operand order that
/// follows the whole function as compiled, so restructuring it moved the initial point by an
/// ulp and every NPCC trajectory with it (docs/plant.md#dynamics-model-and-data).
class DynamicsBuilder {
 public:
  DynamicsBuilder(const GridData& grid, const DyrCase& dyr) : grid_(grid) {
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
  std::vector<std::uint8_t> branch_on_;
  std::vector<std::string> names_, notes_;
  VecX x_, y_;
  std::vector<UnitModel> unit_models_;
  std::vector<UnitState> unit_states_;
  NetworkReduction red_;

 private:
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

  /// The two halves of every unit and the base-case reduction.
  void rebuild_network() {
    unit_models_.clear();
    unit_states_.clear();
    for (const Unit& u : units_) {
      unit_models_.push_back(unit_model(u));
      unit_states_.push_back(unit_state(u));
    }
    reduce_network(grid_, unit_models_, unit_states_, gbus_, nbus_, branch_on_, load_y_, red_);
  }

  void solve_algebraic(const VecX& x, VecX& y) {
    VecC inj = VecC::Zero(ng_);
    for (const Unit& un : units_) {
      if (!un.in_service) continue;
      const Complex e = unit_source(un, x.data() + un.off);
      inj[un.gbus] += e * un.y_sys;
    }
    Eigen::PartialPivLU<MatC> lu(red_.y_red);
    const VecC v = lu.solve(inj);
    for (Index k = 0; k < ng_; ++k) {
      y[2 * k] = v[k].real();
      y[2 * k + 1] = v[k].imag();
    }
  }
};

}  // namespace dae_detail

namespace dae_detail {
/// Split the loads of `m` (built with every load a constant impedance) by `lm`, retain the buses
/// of the nonlinear loads, rebuild the base-case reduction and extend y0 with their voltages.
/// The exact solve at the initial point is left to the caller (it needs a DynamicsData).
inline void convert_loads(DynamicsModel& m, const LoadModel& lm);
}  // namespace dae_detail

inline DynamicsModel::DynamicsModel(const GridData& grid_in, const DyrCase& dyr,
                                    const LoadModel& lm) {
  lm.validate();
  dae_detail::DynamicsBuilder b(grid_in, dyr);
  grid = std::move(b.grid_);
  w0 = b.w0_;
  dyr_source = std::move(b.dyr_source_);
  units = std::move(b.unit_models_);
  genrou = std::move(b.genrou_);
  genrou_const = std::move(b.grc_);
  gencls = std::move(b.gencls_);
  gensal = std::move(b.gensal_);
  gensal_const = std::move(b.gsc_);
  ieeex1 = std::move(b.ieeex1_);
  ieeex1_const = std::move(b.ieeex1c_);
  exdc2 = std::move(b.exdc2_);
  exdc2_const = std::move(b.exdc2c_);
  sexs = std::move(b.sexs_);
  sexs_const = std::move(b.sexsc_);
  tgov1 = std::move(b.tgov1_);
  tgov1_const = std::move(b.tgov1c_);
  ieeeg1 = std::move(b.ieeeg1_);
  ieeeg1_const = std::move(b.ieeeg1c_);
  gen_buses = std::move(b.gbus_);
  other_buses = std::move(b.nbus_);
  state_names = std::move(b.names_);
  init_notes = std::move(b.notes_);
  x0 = std::move(b.x_);
  y0 = std::move(b.y_);
  unit_state0 = std::move(b.unit_states_);
  branch_on0 = std::move(b.branch_on_);
  load_y0 = std::move(b.load_y_);
  reduction0 = std::move(b.red_);
  n_machine_bus = static_cast<Index>(gen_buses.size());
  loads = lm;
  if (!lm.all_impedance()) dae_detail::convert_loads(*this, lm);
}

namespace dae_detail {
inline void convert_loads(DynamicsModel& m, const LoadModel& lm) {
  const Index nb = m.n_bus();
  std::vector<Index> pos(static_cast<std::size_t>(nb), -1);
  for (std::size_t k = 0; k < m.gen_buses.size(); ++k)
    pos[static_cast<std::size_t>(m.gen_buses[k])] = static_cast<Index>(k);
  m.load_of_bus.assign(static_cast<std::size_t>(nb), -1);
  std::vector<Index> others;
  for (Index i = 0; i < nb; ++i) {
    const Complex s0 = m.grid.load_s_pu[static_cast<std::size_t>(i)];
    const double v0 = std::abs(m.grid.v_pu[static_cast<std::size_t>(i)]);
    const bool nonlinear = v0 > 0.0 && ((s0.real() != 0.0 && lm.p_power + lm.p_current > 0.0) ||
                                        (s0.imag() != 0.0 && lm.q_power + lm.q_current > 0.0));
    if (!nonlinear) continue;
    Complex sp, si, yz;  // (the extra buses of lm join below, drawing nothing until a step)
    split_load(lm, s0, v0, sp, si, yz);
    m.load_y0[static_cast<std::size_t>(i)] = yz;
    if (pos[static_cast<std::size_t>(i)] < 0) {
      pos[static_cast<std::size_t>(i)] = static_cast<Index>(m.gen_buses.size());
      m.gen_buses.push_back(i);
    }
    m.load_of_bus[static_cast<std::size_t>(i)] = static_cast<Index>(m.load_bus.size());
    m.load_bus.push_back(i);
    m.load_pos.push_back(pos[static_cast<std::size_t>(i)]);
    m.load_v0.push_back(v0);
    m.load_sp0.push_back(sp);
    m.load_si0.push_back(si);
  }
  for (const Index i : lm.extra_buses) {  // no load yet: an entry drawing nothing
    if (i < 0 || i >= nb)
      throw ConfigError("LoadModel.extra_buses: bus index " + std::to_string(i) +
                        " out of range [0, " + std::to_string(nb) + ")");
    if (m.load_of_bus[static_cast<std::size_t>(i)] >= 0) continue;
    if (pos[static_cast<std::size_t>(i)] < 0) {
      pos[static_cast<std::size_t>(i)] = static_cast<Index>(m.gen_buses.size());
      m.gen_buses.push_back(i);
    }
    m.load_of_bus[static_cast<std::size_t>(i)] = static_cast<Index>(m.load_bus.size());
    m.load_bus.push_back(i);
    m.load_pos.push_back(pos[static_cast<std::size_t>(i)]);
    m.load_v0.push_back(std::abs(m.grid.v_pu[static_cast<std::size_t>(i)]));
    m.load_sp0.emplace_back();
    m.load_si0.emplace_back();
  }
  for (const Index i : m.other_buses)
    if (pos[static_cast<std::size_t>(i)] < 0) others.push_back(i);
  m.other_buses = std::move(others);
  reduce_network(m.grid, m.units, m.unit_state0, m.gen_buses, m.other_buses, m.branch_on0,
                 m.load_y0, m.reduction0);
  // y0 at the appended buses: the flow's voltages (the generator buses keep theirs)
  VecX y(2 * m.n_gen_bus());
  y.head(m.y0.size()) = m.y0;
  for (Index k = m.n_machine_bus; k < m.n_gen_bus(); ++k) {
    const Complex v =
        m.grid.v_pu[static_cast<std::size_t>(m.gen_buses[static_cast<std::size_t>(k)])];
    y[2 * k] = v.real();
    y[2 * k + 1] = v.imag();
  }
  // the exact initial point of these equations (the flow's voltages meet them to its tolerance)
  const Index ng = m.n_gen_bus();
  VecC inj(ng), vg(ng);
  VecX g(2 * ng), dy(2 * ng), y_start(2 * ng);
  MatX jac(2 * ng, 2 * ng);
  Eigen::PartialPivLU<MatX> lu(2 * ng);
  if (!solve_with_loads(m, m.unit_state0, m.reduction0, m.load_sp0, m.load_si0, m.x0, inj, vg, y,
                        y_start, g, dy, jac, lu))
    throw ConfigError(m.dyr_source + ": the network equations with the configured load model " +
                      "have no solution at the initial point");
  m.y0 = std::move(y);
}
}  // namespace dae_detail

}  // namespace gridshield::power::dynamics
