// SPDX-License-Identifier: MIT
// AC power flow: damped Newton-Raphson in polar form on a sparse Jacobian of fixed pattern.
//
// Formulation. The unknowns are all bus angles and magnitudes, x = [theta (n); V (n)], and the
// equations are 2n rows: for each bus, the P row and the Q row. Rows of fixed quantities are
// replaced by identity rows (slack: theta = theta_ref and V = V_set; PV: V = V_set; dropped
// bus: theta = 0 and V = 0). So bus-type changes (PV->PQ on reactive limits), outages and
// islanding change values, never the sparsity pattern: the pattern is that of the Ybus of the
// full network, analysed once (the symbolic LU) when the PowerFlowModel is built.
//
// Model and Data (docs/plant.md#power-flow-model-and-data). PowerFlowModel holds what no solve
// changes: a copy of the network, the Ybus and Jacobian patterns with the value positions of every
// branch, diagonal and Ybus entry, the branch admittances at the file's ratios, the symbolic LU and
// the remote-regulation groups. PowerFlowData(const PowerFlowModel&) holds the operating point
// (statuses, setpoints, loads), the values on those patterns (Ybus for the current branch status
// and shunts, admittances at the current ratios, Jacobian and its numeric LU), the bus
// classification, the controls' state and the solution. solve_power_flow(model, data, options)
// is the solve; PowerFlowData(const Network&) and solve_power_flow(net, data, options) are the
// conveniences of one network and one workspace: that data builds and owns its model.
//
// Robustness: backtracking line search on ||F||_2 (Armijo), a flat-start retry when the warm
// start fails, islands detected before every solve (each island with a generator gets a slack,
// the rest is dropped). Continuation for load-ability limits lives in contingency.hpp.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstdint>
#include <limits>
#include <memory>
#include <numbers>
#include <span>
#include <string_view>
#include <vector>

#include <Eigen/SparseCore>
#include <Eigen/SparseLU>

#include "gridshield/core/config.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/detail/fixed_pattern_lu.hpp"
#include "gridshield/power/islands.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/ybus.hpp"

namespace gridshield::power {

/// @brief Factorisation of the power-flow Jacobian: a no-pivoting LU on the fixed pattern
///        (detail::FixedPatternLu, symbolic step once) with Eigen's pivoting SparseLU as the
///        fallback when a pivot is tiny. Copyable and movable (Eigen's solvers are neither: a
///        copy starts a fresh SparseLU and analyses on first use).
struct JacobianLu {
  using Solver = Eigen::SparseLU<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>>;
  detail::FixedPatternLu fixed;
  std::unique_ptr<Solver> solver = std::make_unique<Solver>();
  bool analyzed = false;      ///< SparseLU pattern analysed
  bool use_fallback = false;  ///< the last factorisation is SparseLU's
  int fallbacks = 0;          ///< how often the fallback was needed (diagnostics)
  JacobianLu() = default;
  JacobianLu(const JacobianLu& o)
      : fixed(o.fixed), solver(std::make_unique<Solver>()), fallbacks(o.fallbacks) {}
  JacobianLu& operator=(const JacobianLu& o) {
    if (this != &o) {
      fixed = o.fixed;
      solver = std::make_unique<Solver>();
      analyzed = false;
      use_fallback = false;
      fallbacks = o.fallbacks;
    }
    return *this;
  }
  JacobianLu(JacobianLu&&) noexcept = default;
  JacobianLu& operator=(JacobianLu&&) noexcept = default;
  /// Symbolic analysis of the fixed pattern (allocates). The power flow does it once in
  /// PowerFlowModel (jac_symbolic) and copies the result into each PowerFlowData's `fixed`.
  void analyze(const Eigen::SparseMatrix<double>& jac) { fixed.analyze(jac); }
  /// Factorises `jac`; true on success. The no-pivot path is allocation-free.
  bool factorize(const Eigen::SparseMatrix<double>& jac) noexcept {
    if (fixed.analyzed() && fixed.factorize(jac)) {
      use_fallback = false;
      return true;
    }
    use_fallback = true;
    ++fallbacks;
    if (!analyzed) {
      solver->analyzePattern(jac);
      analyzed = true;
    }
    solver->factorize(jac);
    return solver->info() == Eigen::Success;
  }
  /// Solves J x = b in place (x holds b on entry).
  void solve(VecX& x) noexcept {
    if (!use_fallback)
      fixed.solve_in_place(x.data());
    else
      x = solver->solve(x).eval();
  }
  /// Solves J X = B column by column in place.
  void solve_columns(MatX& x) noexcept {
    if (!use_fallback) {
      for (Index c = 0; c < x.cols(); ++c) fixed.solve_in_place(x.col(c).data());
    } else {
      x = solver->solve(x).eval();
    }
  }
};

/// @brief Settings of one power-flow solve.
struct PowerFlowOptions {
  double tolerance_pu = 1e-10;    ///< max |mismatch| over all equations, p.u. on base MVA
  int max_iterations = 25;        ///< Newton iterations per attempt
  bool enforce_q_limits = false;  ///< PV->PQ when a PV bus's generators exceed Qmax/Qmin
  int max_q_limit_rounds = 10;    ///< outer rounds of type switching
  /// With enforce_q_limits: a bus held at Qmax whose voltage ends above its setpoint (at Qmin:
  /// below) goes back to PV, so a limit hit only on the way from a flat start does not stick.
  bool q_limit_backoff = true;
  bool line_search = true;       ///< backtracking on ||F||_2
  bool flat_start = false;       ///< start from V = V_set / 1, theta = theta_ref (else warm)
  bool flat_start_retry = true;  ///< retry from a flat start when the first attempt fails
  // Optional controls, off by default as in MATPOWER and ANDES (docs/psse-raw.md#optional-
  // controls): outer rounds after the Newton solve, each followed by a warm re-solve.
  bool tap_control = false;             ///< transformer ratios hold their bus (Branch::tap_control)
  bool switched_shunt_control = false;  ///< MODSW 1 switched shunts hold their bus in band
  bool area_interchange = false;        ///< area swing units hold each area's export at PDES
  bool distributed_slack = false;       ///< every unit takes the slack in proportion to MBASE
  int max_control_rounds = 40;          ///< outer control rounds at most
};

/// @brief How a solve ended.
enum class PowerFlowOutcome : std::uint8_t {
  converged,       ///< mismatch below tolerance
  max_iterations,  ///< no convergence within the iteration limit (after any retry)
  singular,        ///< the Jacobian could not be factorised
  non_finite,      ///< NaN/Inf in the state or the inputs
  no_live_island,  ///< no island has a generator: nothing to solve
};

/// @brief Name of an outcome, for logs and tables.
constexpr std::string_view to_string(PowerFlowOutcome o) noexcept {
  switch (o) {
    case PowerFlowOutcome::converged:
      return "converged";
    case PowerFlowOutcome::max_iterations:
      return "max_iterations";
    case PowerFlowOutcome::singular:
      return "singular_jacobian";
    case PowerFlowOutcome::non_finite:
      return "non_finite";
    case PowerFlowOutcome::no_live_island:
      return "no_live_island";
  }
  return "unknown";
}

/// @brief Summary of the last solve.
struct PowerFlowResult {
  PowerFlowOutcome outcome = PowerFlowOutcome::max_iterations;
  bool converged = false;
  int iterations = 0;            ///< Newton iterations of the successful (or last) attempt
  int total_iterations = 0;      ///< all iterations, all attempts and Q-limit rounds
  double max_mismatch_pu = 0.0;  ///< final inf-norm of the mismatch
  bool used_flat_start = false;  ///< the flat-start retry was needed
  int q_limited_gens = 0;        ///< PV buses switched to PQ
  int n_islands = 0;             ///< islands found
  int n_live_islands = 0;        ///< islands solved
  Index n_dead_buses = 0;        ///< buses dropped (no generator in their island, or isolated)
  double lost_load_mw = 0.0;     ///< constant-power load on dropped buses, MW
  int control_rounds = 0;        ///< outer control rounds that changed something
  int tap_moves = 0;             ///< tap changes (steps, summed over transformers)
  int shunt_moves = 0;           ///< switched-shunt level changes
  bool controls_settled = true;  ///< the controls ended within their bands / tolerances
};

/// @brief The constants of the power flow of one network (the Model): everything that does not
///        change between solves, built once from a Network
///        (docs/plant.md#power-flow-model-and-data).
///
/// Holds its own copy of the network (so it never dangles and nothing can change under it),
/// the pattern of the full network's Ybus (every branch whatever its status, every diagonal, and
/// the entries remote regulation needs) with the value positions of each branch and diagonal,
/// the branch admittances at the file's ratios, the Jacobian pattern with the positions of each
/// Ybus entry's four derivatives and its symbolic LU analysis, and the remote-regulation groups
/// of the units. Branch and unit status, setpoints, loads, tap and shunt positions are the
/// operating point and live in PowerFlowData: they change Ybus and Jacobian values, never their
/// patterns. Immutable after construction: pass it as `const PowerFlowModel&`; any number of
/// PowerFlowData may share one.
class PowerFlowModel {
 public:
  PowerFlowModel() = default;
  /// @brief Copies `net` and analyses its Ybus and Jacobian patterns (allocates; set-up only).
  /// @throws ConfigError when the network has no bus
  explicit PowerFlowModel(const Network& net);

  Network net;  ///< the network the model was built from (a copy)
  Index n = 0;  ///< buses
  /// Ybus pattern of the full network, values zero (PowerFlowData::ybus_g/ybus_b hold values).
  Eigen::SparseMatrix<double> ybus_pattern;
  std::vector<Index> diag_pos;                   ///< n_bus, position of Y_ii in the value arrays
  std::vector<std::array<Index, 4>> branch_pos;  ///< n_branch, positions of ff, ft, tf, tt
  std::vector<BranchAdmittance> branch_y;        ///< n_branch, pi-model at the file's ratio
  std::vector<Index> ybus_row, ybus_col;         ///< per Ybus nonzero: row, column
  Eigen::SparseMatrix<double> jac_pattern;       ///< 2n x 2n Jacobian pattern, values zero
  std::vector<std::array<Index, 4>> jac_pos;     ///< per Ybus nonzero: (Pθ, PV, Qθ, QV) positions
  detail::FixedPatternLu jac_symbolic;           ///< symbolic LU of jac_pattern (analysed once)
  /// Remote regulation (docs/psse-raw.md#remote-regulation): the remote bus named by the first
  /// unit at each bus that regulates one, and the other buses naming the same remote bus.
  bool has_remote_regulation = false;           ///< some unit of the network regulates a remote bus
  std::vector<Index> reg_target;                ///< n_bus: remote bus of the units at i, or -1
  std::vector<std::vector<Index>> share_group;  ///< n_bus: other buses regulating the same bus
};

/// @brief Power-flow workspace (the Data of a PowerFlowModel) and its operating point.
///
/// Inputs you may change between solves (sizes fixed): branch_in_service, gen_in_service,
/// gen_p_set_mw, gen_v_set_pu, load_p_mw, load_q_mvar, load_scale. Outputs are written by
/// solve_power_flow. The voltages start at the raw file's solved values (a warm start).
/// Sized by PowerFlowData(const PowerFlowModel&), which keeps no reference to the model (the
/// caller passes it to every solve). PowerFlowData(const Network&) is the convenience that
/// builds a model and owns it (shared with its copies), for solve_power_flow(net, data).
class PowerFlowData {
 public:
  PowerFlowData() = default;
  /// @brief Sizes every buffer for `model` and copies its patterns (allocates; set-up only).
  explicit PowerFlowData(const PowerFlowModel& model);
  /// @brief Builds a PowerFlowModel of `net`, owned by this data and its copies, and sizes the
  ///        workspace for it (allocates; analyses the patterns: set-up only).
  /// @throws ConfigError when the network has no bus
  explicit PowerFlowData(const Network& net)
      : PowerFlowData(std::make_shared<const PowerFlowModel>(net)) {}

  /// @brief The model built by PowerFlowData(const Network&), or nullptr when this data was
  ///        sized from a caller's model (or default-constructed).
  [[nodiscard]] const PowerFlowModel* owned_model() const noexcept { return own_model_.get(); }

  // ---- operating point (inputs) ----
  std::vector<std::uint8_t> branch_in_service;  ///< n_branch, 1 = in service
  std::vector<std::uint8_t> gen_in_service;     ///< n_gen
  VecX gen_p_set_mw;        ///< n_gen; active setpoint (slack units: output computed instead)
  VecX gen_v_set_pu;        ///< n_gen; voltage setpoint of the unit's bus
  VecX load_p_mw;           ///< n_bus; constant-power active load (network value at construction)
  VecX load_q_mvar;         ///< n_bus; constant-power reactive load
  double load_scale = 1.0;  ///< multiplies every load component (P, Q, ZIP parts)

  // ---- solution (outputs) ----
  VecX vm_pu;          ///< n_bus, voltage magnitude (0 on dropped buses)
  VecX va_rad;         ///< n_bus, voltage angle, rad
  Eigen::VectorXcd v;  ///< n_bus, complex voltage, p.u.
  VecX gen_p_mw;       ///< n_gen, active output (0 when out of service or dropped)
  VecX gen_q_mvar;     ///< n_gen, reactive output
  VecX p_from_mw, q_from_mvar, p_to_mw, q_to_mvar;  ///< n_branch, flows into the branch at each end
  double losses_mw = 0.0;                           ///< sum over branches of p_from + p_to, MW
  std::vector<double> mismatch_history;  ///< inf-norm per iteration of the last solve, p.u.
  PowerFlowResult result;
  Islands islands;                      ///< islands of the last solve
  std::vector<BusType> bus_type;        ///< effective type in the last solve (isolated = dropped)
  std::vector<std::uint8_t> q_limited;  ///< n_bus, 1 where a PV bus was switched to PQ
  VecX theta_ref_rad;                   ///< n_bus, reference angle used when the bus is a slack
  VecX q_fixed_bus_mvar;                ///< n_bus, generator Q held at a limit where q_limited
  VecX q_fixed_gen_bus_mvar;            ///< n_bus, Q of the fixed-Q units (WMOD 3) at the bus
  /// Remote regulation (docs/psse-raw.md#remote-regulation), decided by every classification:
  /// the bus whose voltage bus i's voltage row holds (i itself unless its units regulate a
  /// remote PQ bus), and, when another bus already holds that remote bus, that bus (the
  /// leader: bus i's row then shares the reactive power with it in proportion to RMPCT).
  std::vector<Index> v_ctl_bus;         ///< n_bus
  std::vector<Index> share_leader;      ///< n_bus, -1 where bus i holds a voltage itself
  VecX q_share_weight;                  ///< n_bus, RMPCT of the plant (first in-service unit), %
  std::vector<Index> leader_of_target;  ///< n_bus scratch
  /// Optional controls (PowerFlowOptions): current ratio of every branch (Branch::tap unless
  /// tap control moved it), switched-shunt totals and the extra Mvar at their buses, and the
  /// active-power change given to each unit by area interchange or distributed slack.
  VecX branch_tap;                    ///< n_branch
  std::vector<double> sw_shunt_mvar;  ///< per Network::switched_shunts, current total
  VecX shunt_ctl_mvar;                ///< n_bus, switched-shunt change from BINIT, Mvar at 1 p.u.
  VecX gen_p_ctl_mw;                  ///< n_gen, change of active setpoint by the controls
  bool ctl_taps = false, ctl_shunts = false, ctl_p = false;  ///< which are in force

  // ---- values on the model's patterns (read-only for users; PTDF uses them) ----
  Eigen::SparseMatrix<double> ybus_g, ybus_b;  ///< Ybus real/imag parts for the current status
  std::vector<BranchAdmittance> branch_y;      ///< n_branch, pi-model at the current ratio
  Eigen::SparseMatrix<double> jac;             ///< 2n x 2n, values at the current state
  JacobianLu lu;                               ///< factorisation of jac (symbolic part copied)
  VecX f, dx, x_trial_va, x_trial_vm, p_calc, q_calc, p_spec, q_spec, v_set_bus;
  VecX f_trial;
  bool factor_ok = false;  ///< lu holds a factorisation of jac at the current solution
  Index n = 0;             ///< buses

 private:
  explicit PowerFlowData(std::shared_ptr<const PowerFlowModel> model) : PowerFlowData(*model) {
    own_model_ = std::move(model);
  }
  std::shared_ptr<const PowerFlowModel> own_model_;  ///< set by PowerFlowData(const Network&)
};

namespace detail {

/// Loads at voltage v (p.u.): returns P (MW) and Q (Mvar), and their derivatives d/dV.
inline void load_at(const Network& net, const PowerFlowData& d, std::size_t i, double vm, double& p,
                    double& q, double& dp, double& dq) noexcept {
  const Bus& b = net.buses[i];
  const double s = d.load_scale;
  p = s * (d.load_p_mw[static_cast<Index>(i)] + b.load_ip_mw * vm + b.load_yp_mw * vm * vm);
  q = s * (d.load_q_mvar[static_cast<Index>(i)] + b.load_iq_mvar * vm - b.load_yq_mvar * vm * vm);
  dp = s * (b.load_ip_mw + 2.0 * b.load_yp_mw * vm);
  dq = s * (b.load_iq_mvar - 2.0 * b.load_yq_mvar * vm);
}

/// Writes Ybus values for the current branch status (pattern untouched).
inline void pf_fill_ybus(const PowerFlowModel& m, PowerFlowData& d) noexcept {
  const Network& net = m.net;
  double* g = d.ybus_g.valuePtr();
  double* b = d.ybus_b.valuePtr();
  std::fill(g, g + d.ybus_g.nonZeros(), 0.0);
  std::fill(b, b + d.ybus_b.nonZeros(), 0.0);
  for (std::size_t i = 0; i < net.buses.size(); ++i) {
    g[m.diag_pos[i]] += net.buses[i].shunt_g_mw / net.base_mva;
    b[m.diag_pos[i]] += net.buses[i].shunt_b_mvar / net.base_mva;
  }
  if (d.ctl_shunts)
    for (std::size_t i = 0; i < net.buses.size(); ++i)
      b[m.diag_pos[i]] += d.shunt_ctl_mvar[static_cast<Index>(i)] / net.base_mva;
  for (std::size_t k = 0; k < net.branches.size(); ++k) {
    if (!branch_conducts(net, d.branch_in_service, k)) continue;
    const BranchAdmittance& a = d.branch_y[k];
    const auto& p = m.branch_pos[k];
    g[p[0]] += a.yff.real();
    b[p[0]] += a.yff.imag();
    g[p[1]] += a.yft.real();
    b[p[1]] += a.yft.imag();
    g[p[2]] += a.ytf.real();
    b[p[2]] += a.ytf.imag();
    g[p[3]] += a.ytt.real();
    b[p[3]] += a.ytt.imag();
  }
}

/// Remote regulation: a PV bus whose first in-service unit names a remote PQ bus of its island
/// (Generator::reg_bus) holds that bus's voltage instead of its own; a second PV bus naming the
/// same remote bus shares the reactive power with the first in proportion to RMPCT, as PSS/E
/// does. A remote bus that is PV itself (its own units hold it) leads every bus naming it
/// (docs/psse-raw.md#remote-regulation). Allocation-free.
inline void pf_classify_remote(const PowerFlowModel& m, PowerFlowData& d) noexcept {
  const Network& net = m.net;
  const std::size_t n = net.buses.size();
  for (std::size_t i = 0; i < n; ++i) {
    d.v_ctl_bus[i] = static_cast<Index>(i);
    d.share_leader[i] = -1;
    d.leader_of_target[i] = -1;
    d.q_share_weight[static_cast<Index>(i)] = 0.0;
  }
  // RMPCT is a plant's share (every unit record of the plant repeats it): the first in-service
  // unit's value, not the sum over units (docs/psse-raw.md#remote-regulation)
  for (std::size_t g = 0; g < net.generators.size(); ++g)
    if (d.gen_in_service[g] && d.q_share_weight[net.generators[g].bus] == 0.0)
      d.q_share_weight[net.generators[g].bus] = net.generators[g].rmpct;
  for (std::size_t i = 0; i < n; ++i) {
    const Index r = m.reg_target[i];
    if (r < 0) continue;
    d.v_ctl_bus[i] = r;
    const auto ur = static_cast<std::size_t>(r);
    if (d.bus_type[i] != BusType::pv || d.islands.island_of_bus[ur] != d.islands.island_of_bus[i]) {
      d.v_ctl_bus[i] = static_cast<Index>(i);  // not a voltage-holding bus now: own bus
      continue;
    }
    if (d.bus_type[ur] == BusType::pv && m.reg_target[ur] < 0 && d.q_share_weight[r] > 0.0) {
      // The remote bus holds its own voltage with its own units: bus i shares the reactive
      // output with them by RMPCT, the remote bus leading.
      d.share_leader[i] = r;
      d.v_ctl_bus[i] = static_cast<Index>(i);
      continue;
    }
    if (d.bus_type[ur] != BusType::pq) {
      d.v_ctl_bus[i] = static_cast<Index>(i);
      continue;
    }
    if (d.leader_of_target[ur] < 0) {
      d.leader_of_target[ur] = static_cast<Index>(i);
    } else {
      d.share_leader[i] = d.leader_of_target[ur];
      d.v_ctl_bus[i] = static_cast<Index>(i);
    }
  }
}

/// Decides effective bus types, setpoints and reference angles from islands and statuses.
inline void pf_classify(const PowerFlowModel& m, PowerFlowData& d) noexcept {
  const Network& net = m.net;
  const std::size_t n = net.buses.size();
  find_islands(net, d.branch_in_service, d.gen_in_service, d.islands);
  for (std::size_t i = 0; i < n; ++i) d.v_set_bus[static_cast<Index>(i)] = 0.0;
  // a bus regulates when it has an in-service unit and is raw PV/slack
  std::vector<BusType>& t = d.bus_type;
  for (std::size_t i = 0; i < n; ++i) t[i] = BusType::pq;
  for (std::size_t g = 0; g < net.generators.size(); ++g) {
    const Generator& gen = net.generators[g];
    const auto i = static_cast<std::size_t>(gen.bus);
    const BusType rt = net.buses[i].type;
    if (!d.gen_in_service[g] || gen.fixed_q || (rt != BusType::pv && rt != BusType::slack))
      continue;
    if (t[i] == BusType::pq)
      d.v_set_bus[static_cast<Index>(i)] = d.gen_v_set_pu[static_cast<Index>(g)];
    t[i] = BusType::pv;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!d.islands.live[i]) {
      t[i] = BusType::isolated;
      continue;
    }
    if (t[i] == BusType::pv && d.q_limited[i]) t[i] = BusType::pq;
  }
  for (int k = 0; k < d.islands.n_islands; ++k) {
    const Index s = d.islands.slack_of_island[static_cast<std::size_t>(k)];
    if (s >= 0) t[static_cast<std::size_t>(s)] = BusType::slack;
  }
  if (m.has_remote_regulation) pf_classify_remote(m, d);
}

/// Computes P_calc, Q_calc (p.u.) from the current V, theta; v is updated.
inline void pf_injections(PowerFlowData& d, const VecX& va, const VecX& vm) noexcept {
  const Index n = d.n;
  for (Index i = 0; i < n; ++i) d.v[i] = std::polar(vm[i], va[i]);
  d.p_calc.setZero();
  d.q_calc.setZero();
  // I = Y V, S = V conj(I), accumulated column by column
  for (Index j = 0; j < n; ++j) {
    const Complex vj = d.v[j];
    for (Eigen::SparseMatrix<double>::InnerIterator itg(d.ybus_g, j), itb(d.ybus_b, j); itg;
         ++itg, ++itb) {
      const Index i = itg.row();
      const Complex yij(itg.value(), itb.value());
      const Complex s = d.v[i] * std::conj(yij * vj);
      d.p_calc[i] += s.real();
      d.q_calc[i] += s.imag();
    }
  }
}

/// Mismatch F for state (va, vm); returns its inf-norm. Needs pf_injections first.
inline double pf_mismatch(const PowerFlowModel& m, PowerFlowData& d, const VecX& va, const VecX& vm,
                          VecX& f) noexcept {
  const Network& net = m.net;
  const Index n = d.n;
  const double base = net.base_mva;
  d.p_spec.setZero();
  d.q_spec.setZero();
  for (std::size_t g = 0; g < net.generators.size(); ++g) {
    if (!d.gen_in_service[g]) continue;
    const auto i = net.generators[g].bus;
    d.p_spec[i] += d.gen_p_set_mw[static_cast<Index>(g)];
    if (d.ctl_p) d.p_spec[i] += d.gen_p_ctl_mw[static_cast<Index>(g)];
    d.q_spec[i] += net.generators[g].q_mvar;  // used only where the bus is PQ (raw PQ gen bus)
  }
  double worst = 0.0;
  for (Index i = 0; i < n; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const BusType t = d.bus_type[ui];
    double pl, ql, dpl, dql;
    load_at(net, d, ui, vm[i], pl, ql, dpl, dql);
    switch (t) {
      case BusType::isolated:
        f[i] = va[i];
        f[n + i] = vm[i];
        break;
      case BusType::slack:
        f[i] = va[i] - d.theta_ref_rad[i];
        f[n + i] = vm[i] - d.v_set_bus[i];
        break;
      case BusType::pv:
        f[i] = d.p_calc[i] - (d.p_spec[i] - pl) / base;
        if (!m.has_remote_regulation) {
          f[n + i] = vm[i] - d.v_set_bus[i];
        } else if (const Index l = d.share_leader[ui]; l < 0) {
          f[n + i] = vm[d.v_ctl_bus[ui]] - d.v_set_bus[i];
        } else {
          // Q_i - (w_i / w_l) Q_l = 0: reactive output shared with the leader by RMPCT
          double pll, qll, dpll, dqll;
          load_at(net, d, static_cast<std::size_t>(l), vm[l], pll, qll, dpll, dqll);
          const double ratio = d.q_share_weight[i] / d.q_share_weight[l];
          f[n + i] = d.q_calc[i] + ql / base - ratio * (d.q_calc[l] + qll / base);
        }
        break;
      case BusType::pq: {
        const double qg = d.q_limited[ui] ? d.q_fixed_bus_mvar[i] : d.q_spec[i];
        f[i] = d.p_calc[i] - (d.p_spec[i] - pl) / base;
        f[n + i] = d.q_calc[i] - (qg - ql) / base;
        break;
      }
    }
    worst = std::max({worst, std::fabs(f[i]), std::fabs(f[n + i])});
  }
  if (!std::isfinite(worst)) return std::numeric_limits<double>::infinity();
  return worst;
}

/// Position of entry (row, col) in the value array of a compressed column-major matrix.
template <class Sp>
inline Index sparse_pos(const Sp& m, Index row, Index col) noexcept {
  const auto* outer = m.outerIndexPtr();
  const auto* inner = m.innerIndexPtr();
  const auto* b = inner + outer[col];
  const auto* e = inner + outer[col + 1];
  const auto* it = std::lower_bound(b, e, static_cast<typename Sp::StorageIndex>(row));
  GRIDSHIELD_ASSERT(it != e && *it == row);
  return static_cast<Index>(it - inner);
}

/// Fills the Jacobian values for state (va, vm); needs pf_injections at that state first.
inline void pf_jacobian(const PowerFlowModel& m, PowerFlowData& d, const VecX& vm) noexcept {
  const Network& net = m.net;
  const Index n = d.n;
  const double base = net.base_mva;
  double* J = d.jac.valuePtr();
  std::fill(J, J + d.jac.nonZeros(), 0.0);
  const double* gv = d.ybus_g.valuePtr();
  const double* bv = d.ybus_b.valuePtr();
  const Index nnz = d.ybus_g.nonZeros();
  for (Index k = 0; k < nnz; ++k) {
    const Index i = m.ybus_row[static_cast<std::size_t>(k)];
    const Index j = m.ybus_col[static_cast<std::size_t>(k)];
    const BusType ti = d.bus_type[static_cast<std::size_t>(i)];
    const bool prow = ti == BusType::pv || ti == BusType::pq;
    const bool qrow = ti == BusType::pq;
    if (!prow) continue;
    const auto& pos = m.jac_pos[static_cast<std::size_t>(k)];
    const double G = gv[k], B = bv[k];
    double dp_dth, dp_dv, dq_dth, dq_dv;
    if (i == j) {
      const double vi = std::max(vm[i], 1e-6);
      const double P = d.p_calc[i], Q = d.q_calc[i];
      double pl, ql, dpl, dql;
      load_at(net, d, static_cast<std::size_t>(i), vm[i], pl, ql, dpl, dql);
      dp_dth = -Q - B * vi * vi;
      dp_dv = P / vi + G * vi + dpl / base;
      dq_dth = P - G * vi * vi;
      dq_dv = Q / vi - B * vi + dql / base;
    } else {
      const Complex vi = d.v[i], vj = d.v[j];
      // θij via the complex product avoids two trig calls
      const Complex e = vi * std::conj(vj);     // Vi Vj e^{jθij}
      const double c = e.real(), s = e.imag();  // Vi Vj cos, Vi Vj sin
      const double vjm = std::max(vm[j], 1e-6);
      dp_dth = G * s - B * c;
      dp_dv = (G * c + B * s) / vjm;
      dq_dth = -(G * c + B * s);
      dq_dv = (G * s - B * c) / vjm;
    }
    J[pos[0]] = dp_dth;
    J[pos[1]] = dp_dv;
    if (qrow) {
      J[pos[2]] = dq_dth;
      J[pos[3]] = dq_dv;
    } else if (m.has_remote_regulation) {
      // Q-sharing rows of remote regulation (pf_classify_remote); the pattern holds them
      const auto ui = static_cast<std::size_t>(i);
      if (d.share_leader[ui] >= 0) {
        J[pos[2]] += dq_dth;
        J[pos[3]] += dq_dv;
      }
      for (const Index fb : m.share_group[ui]) {
        if (d.share_leader[static_cast<std::size_t>(fb)] != i) continue;
        const double ratio = d.q_share_weight[fb] / d.q_share_weight[i];
        J[sparse_pos(d.jac, n + fb, j)] -= ratio * dq_dth;
        J[sparse_pos(d.jac, n + fb, n + j)] -= ratio * dq_dv;
      }
    }
  }
  for (Index i = 0; i < n; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const BusType ti = d.bus_type[ui];
    const auto& pos = m.jac_pos[static_cast<std::size_t>(m.diag_pos[ui])];
    if (!(ti == BusType::pv || ti == BusType::pq)) J[pos[0]] = 1.0;
    if (ti == BusType::pq) continue;
    if (ti == BusType::pv && m.has_remote_regulation) {
      if (d.share_leader[ui] >= 0) continue;  // Q-sharing row, filled above
      if (d.v_ctl_bus[ui] != i) {
        J[sparse_pos(d.jac, n + i, n + d.v_ctl_bus[ui])] = 1.0;
        continue;
      }
    }
    J[pos[3]] = 1.0;
  }
}

/// Sets the start state of an attempt: flat or warm; dead buses at zero.
inline void pf_start(const PowerFlowModel& m, PowerFlowData& d, bool flat) noexcept {
  for (Index i = 0; i < d.n; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const BusType t = d.bus_type[ui];
    if (t == BusType::isolated) {
      d.va_rad[i] = 0.0;
      d.vm_pu[i] = 0.0;
      continue;
    }
    const Index s =
        d.islands.slack_of_island[static_cast<std::size_t>(d.islands.island_of_bus[ui])];
    const bool bad = !std::isfinite(d.vm_pu[i]) || !std::isfinite(d.va_rad[i]) ||
                     d.vm_pu[i] < 0.3 || d.vm_pu[i] > 2.0;
    if (flat || bad) {
      d.va_rad[i] = d.theta_ref_rad[s];
      d.vm_pu[i] = 1.0;
    }
    if (t == BusType::pv || t == BusType::slack) d.vm_pu[i] = d.v_set_bus[i];
    if (t == BusType::slack) d.va_rad[i] = d.theta_ref_rad[i];
  }
  if (!m.has_remote_regulation) return;
  for (Index i = 0; i < d.n; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    if (d.bus_type[ui] != BusType::pv || d.v_ctl_bus[ui] == i) continue;
    if (flat) d.vm_pu[i] = 1.0;  // the unit's own bus floats; the remote bus starts at its set
    d.vm_pu[d.v_ctl_bus[ui]] = d.v_set_bus[i];
  }
}

/// One Newton attempt from the current state; returns the outcome.
inline PowerFlowOutcome pf_newton(const PowerFlowModel& m, PowerFlowData& d,
                                  const PowerFlowOptions& opt, int& iters) noexcept {
  const Index n = d.n;
  iters = 0;
  pf_injections(d, d.va_rad, d.vm_pu);
  double norm = pf_mismatch(m, d, d.va_rad, d.vm_pu, d.f);
  for (int it = 0;; ++it) {
    if (d.mismatch_history.size() < d.mismatch_history.capacity())
      d.mismatch_history.push_back(norm);
    d.result.max_mismatch_pu = norm;
    if (!std::isfinite(norm)) return PowerFlowOutcome::non_finite;
    if (norm < opt.tolerance_pu) return PowerFlowOutcome::converged;
    if (it >= opt.max_iterations) return PowerFlowOutcome::max_iterations;
    pf_jacobian(m, d, d.vm_pu);
    d.factor_ok = false;
    if (!d.lu.factorize(d.jac)) return PowerFlowOutcome::singular;
    d.dx = d.f;
    d.lu.solve(d.dx);
    if (!d.dx.allFinite()) return PowerFlowOutcome::singular;
    ++iters;
    ++d.result.total_iterations;
    const double f2 = d.f.norm();
    double alpha = 1.0;
    double best_alpha = 1.0, best_norm2 = std::numeric_limits<double>::infinity();
    const int max_halvings = opt.line_search ? 12 : 0;
    bool accepted = false;
    for (int h = 0; h <= max_halvings; ++h, alpha *= 0.5) {
      d.x_trial_va = d.va_rad - alpha * d.dx.head(n);
      d.x_trial_vm = d.vm_pu - alpha * d.dx.tail(n);
      bool ok = true;
      for (Index i = 0; i < n; ++i)
        if (d.bus_type[static_cast<std::size_t>(i)] != BusType::isolated &&
            !(d.x_trial_vm[i] > 0.0))
          ok = false;
      if (!ok) continue;
      pf_injections(d, d.x_trial_va, d.x_trial_vm);
      (void)pf_mismatch(m, d, d.x_trial_va, d.x_trial_vm, d.f_trial);
      const double n2 = d.f_trial.norm();
      if (n2 < best_norm2) {
        best_norm2 = n2;
        best_alpha = alpha;
      }
      if (!opt.line_search || n2 <= (1.0 - 1e-4 * alpha) * f2) {
        accepted = true;
        break;
      }
    }
    // Without an Armijo step, take the best trial step: progress beats stalling.
    const double step = accepted ? alpha : best_alpha;
    d.va_rad -= step * d.dx.head(n);
    d.vm_pu -= step * d.dx.tail(n);
    pf_injections(d, d.va_rad, d.vm_pu);
    norm = pf_mismatch(m, d, d.va_rad, d.vm_pu, d.f);
  }
}

/// Generator outputs, branch flows and losses from the solved state.
inline void pf_outputs(const PowerFlowModel& m, PowerFlowData& d) noexcept {
  const Network& net = m.net;
  const double base = net.base_mva;
  pf_injections(d, d.va_rad, d.vm_pu);
  // per-bus share denominators (MBASE of in-service regulating units)
  d.x_trial_va.setZero();  // reused: sum of MBASE per bus (of the units sharing its Q)
  d.q_fixed_gen_bus_mvar.setZero();
  for (std::size_t g = 0; g < net.generators.size(); ++g) {
    if (!d.gen_in_service[g]) continue;
    const Generator& gen = net.generators[g];
    if (gen.fixed_q)
      d.q_fixed_gen_bus_mvar[gen.bus] += gen.q_mvar;
    else
      d.x_trial_va[gen.bus] += gen.mbase_mva;
  }
  d.x_trial_vm.setZero();  // reused: sum of q_max at limited buses (for limit shares)
  for (std::size_t g = 0; g < net.generators.size(); ++g) {
    const Generator& gen = net.generators[g];
    const auto i = static_cast<std::size_t>(gen.bus);
    const auto ig = static_cast<Index>(g);
    const BusType t = d.bus_type[i];
    if (!d.gen_in_service[g] || t == BusType::isolated) {
      d.gen_p_mw[ig] = 0.0;
      d.gen_q_mvar[ig] = 0.0;
      continue;
    }
    double pl, ql, dpl, dql;
    load_at(net, d, i, d.vm_pu[gen.bus], pl, ql, dpl, dql);
    const double p_set = d.ctl_p ? d.gen_p_set_mw[ig] + d.gen_p_ctl_mw[ig] : d.gen_p_set_mw[ig];
    if (gen.fixed_q) {
      d.gen_p_mw[ig] = p_set;
      d.gen_q_mvar[ig] = gen.q_mvar;
      continue;
    }
    const double share = gen.mbase_mva / d.x_trial_va[gen.bus];
    if (t == BusType::slack)
      d.gen_p_mw[ig] = share * (d.p_calc[gen.bus] * base + pl);
    else
      d.gen_p_mw[ig] = p_set;
    if (t == BusType::slack || t == BusType::pv) {
      d.gen_q_mvar[ig] = share * (d.q_calc[gen.bus] * base + ql - d.q_fixed_gen_bus_mvar[gen.bus]);
    } else if (d.q_limited[i]) {
      const bool at_max = d.q_fixed_bus_mvar[gen.bus] >= 0.0;
      d.gen_q_mvar[ig] = at_max ? gen.q_max_mvar : gen.q_min_mvar;
    } else {
      d.gen_q_mvar[ig] = gen.q_mvar;
    }
  }
  d.losses_mw = 0.0;
  for (std::size_t k = 0; k < net.branches.size(); ++k) {
    const Branch& br = net.branches[k];
    const auto ik = static_cast<Index>(k);
    const bool on = branch_conducts(net, d.branch_in_service, k) &&
                    d.bus_type[static_cast<std::size_t>(br.from)] != BusType::isolated;
    if (!on) {
      d.p_from_mw[ik] = d.q_from_mvar[ik] = d.p_to_mw[ik] = d.q_to_mvar[ik] = 0.0;
      continue;
    }
    const BranchAdmittance& a = d.branch_y[k];
    const Complex vf = d.v[br.from], vt = d.v[br.to];
    const Complex sf = vf * std::conj(a.yff * vf + a.yft * vt) * base;
    const Complex st = vt * std::conj(a.ytf * vf + a.ytt * vt) * base;
    d.p_from_mw[ik] = sf.real();
    d.q_from_mvar[ik] = sf.imag();
    d.p_to_mw[ik] = st.real();
    d.q_to_mvar[ik] = st.imag();
    d.losses_mw += sf.real() + st.real();
  }
}

/// Switches PV buses whose units exceed their reactive limits to PQ, and (backoff) limited
/// buses whose voltage passed their setpoint back to PV; returns how many switched.
inline int pf_apply_q_limits(const PowerFlowModel& m, PowerFlowData& d,
                             bool backoff = false) noexcept {
  const Network& net = m.net;
  const double base = net.base_mva;
  int switched = 0;
  for (Index i = 0; i < d.n; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    if (backoff && d.q_limited[ui] && d.bus_type[ui] == BusType::pq) {
      double qmax = 0.0, qmin = 0.0;
      for (std::size_t g = 0; g < net.generators.size(); ++g) {
        if (net.generators[g].bus != i || !d.gen_in_service[g]) continue;
        qmax += net.generators[g].q_max_mvar;
        qmin += net.generators[g].q_min_mvar;
      }
      const double qf = d.q_fixed_bus_mvar[i];
      const bool at_max = std::fabs(qf - qmax) <= std::fabs(qf - qmin);
      const Index c = m.has_remote_regulation && m.reg_target[ui] >= 0 ? m.reg_target[ui] : i;
      const double v = d.vm_pu[c], vs = d.v_set_bus[i];
      // a unit without reactive range (QT = QB) never regulates
      if (qmax - qmin > 1e-9 && ((at_max && v > vs + 1e-6) || (!at_max && v < vs - 1e-6))) {
        d.q_limited[ui] = 0;
        ++switched;
      }
      continue;
    }
    if (d.bus_type[ui] != BusType::pv) continue;
    double qmax = 0.0, qmin = 0.0;
    for (std::size_t g = 0; g < net.generators.size(); ++g) {
      if (net.generators[g].bus != i || !d.gen_in_service[g]) continue;
      qmax += net.generators[g].q_max_mvar;  // a fixed-Q unit adds its Q to both limits
      qmin += net.generators[g].q_min_mvar;
    }
    double pl, ql, dpl, dql;
    load_at(net, d, ui, d.vm_pu[i], pl, ql, dpl, dql);
    const double qg = d.q_calc[i] * base + ql;
    if (qg > qmax + 1e-6 || qg < qmin - 1e-6) {
      d.q_limited[ui] = 1;
      d.q_fixed_bus_mvar[i] = qg > qmax ? qmax : qmin;
      ++switched;
    }
  }
  return switched;
}

/// Tap control round: every in-service transformer with Branch::tap_control whose bus lies
/// outside its band moves toward the band's middle by whole steps (dV/V ~ dtap/tap), within
/// [tap_min, tap_max]. Returns the steps moved; `outside` counts buses left outside their band.
inline int pf_adjust_taps(const PowerFlowModel& m, PowerFlowData& d, int& outside) noexcept {
  const Network& net = m.net;
  int moves = 0;
  for (std::size_t k = 0; k < net.branches.size(); ++k) {
    const Branch& b = net.branches[k];
    if (!b.tap_control || !branch_conducts(net, d.branch_in_service, k)) continue;
    const auto c = static_cast<std::size_t>(b.tap_ctl_bus);
    if (d.bus_type[c] == BusType::isolated) continue;
    const double v = d.vm_pu[b.tap_ctl_bus];
    if (v >= b.tap_v_min_pu - 1e-9 && v <= b.tap_v_max_pu + 1e-9) continue;
    const auto ik = static_cast<Index>(k);
    const double tap = d.branch_tap[ik];
    const double target = 0.5 * (b.tap_v_min_pu + b.tap_v_max_pu);
    // ratio change that moves V to the target: V falls with the ratio on the winding-2 side
    double dtap = tap * (target - v) / v;
    if (!b.tap_ctl_raises_with_tap) dtap = -dtap;
    double steps = std::round(dtap / b.tap_step);
    if (steps == 0.0) steps = dtap > 0.0 ? 1.0 : -1.0;
    const double next = std::clamp(tap + steps * b.tap_step, b.tap_min, b.tap_max);
    if (std::fabs(next - tap) < 1e-12) {
      ++outside;  // at a limit
      continue;
    }
    moves += static_cast<int>(std::lround(std::fabs(next - tap) / b.tap_step));
    d.branch_tap[ik] = next;
    d.branch_y[k] = branch_admittance(b, next);
  }
  return moves;
}

/// Switched-shunt round: a MODSW 1 shunt whose regulated bus lies below VSWLO (above VSWHI)
/// moves one admissible total up (down). Returns the moves; `outside` counts shunts left
/// outside their band at the end of their range.
inline int pf_adjust_shunts(const PowerFlowModel& m, PowerFlowData& d, int& outside) noexcept {
  const Network& net = m.net;
  int moves = 0;
  for (std::size_t k = 0; k < net.switched_shunts.size(); ++k) {
    const SwitchedShunt& s = net.switched_shunts[k];
    if (d.bus_type[static_cast<std::size_t>(s.bus)] == BusType::isolated) continue;
    const double v = d.vm_pu[s.reg_bus];
    const double cur = d.sw_shunt_mvar[k];
    double next = cur;
    if (v < s.v_lo_pu - 1e-9) {
      for (const double l : s.levels_mvar)
        if (l > cur + 1e-9) {
          next = l;
          break;
        }
    } else if (v > s.v_hi_pu + 1e-9) {
      for (auto it = s.levels_mvar.rbegin(); it != s.levels_mvar.rend(); ++it)
        if (*it < cur - 1e-9) {
          next = *it;
          break;
        }
    } else {
      continue;
    }
    if (next == cur) {
      ++outside;
      continue;
    }
    d.sw_shunt_mvar[k] = next;
    d.shunt_ctl_mvar[s.bus] += next - cur;
    ++moves;
  }
  return moves;
}

/// Area interchange round: the in-service units at each area's swing bus ISW (not a system
/// slack bus) change their active setpoint, shared by MBASE, by the area's export error
/// PDES - (tie-line flow out of the area). Returns the number of areas moved; `worst` is the
/// largest |error| beyond PTOL before the move, MW.
inline int pf_adjust_interchange(const PowerFlowModel& m, PowerFlowData& d,
                                 double& worst) noexcept {
  const Network& net = m.net;
  int moved = 0;
  for (const Area& a : net.areas) {
    const Index isw = a.swing_bus_number > 0 ? net.bus_index(a.swing_bus_number) : Index{-1};
    if (isw < 0 || d.bus_type[static_cast<std::size_t>(isw)] != BusType::pv) continue;
    double exp_mw = 0.0;
    for (std::size_t k = 0; k < net.branches.size(); ++k) {
      const Branch& b = net.branches[k];
      const int af = net.buses[static_cast<std::size_t>(b.from)].area;
      const int at = net.buses[static_cast<std::size_t>(b.to)].area;
      if (af == a.number && at != a.number) exp_mw += d.p_from_mw[static_cast<Index>(k)];
      if (at == a.number && af != a.number) exp_mw += d.p_to_mw[static_cast<Index>(k)];
    }
    const double err = a.p_des_mw - exp_mw;
    if (std::fabs(err) <= a.p_tol_mw) continue;
    worst = std::max(worst, std::fabs(err) - a.p_tol_mw);
    double mb = 0.0;
    for (std::size_t g = 0; g < net.generators.size(); ++g)
      if (d.gen_in_service[g] && net.generators[g].bus == isw) mb += net.generators[g].mbase_mva;
    if (!(mb > 0.0)) continue;
    for (std::size_t g = 0; g < net.generators.size(); ++g)
      if (d.gen_in_service[g] && net.generators[g].bus == isw)
        d.gen_p_ctl_mw[static_cast<Index>(g)] += err * net.generators[g].mbase_mva / mb;
    ++moved;
  }
  return moved;
}

/// Distributed-slack round: in each island, what its slack units produce beyond their schedule
/// is shared by every in-service regulating unit of the island in proportion to MBASE (the
/// slack units keep their share). Returns 1 when some unit moved by more than 1e-3 MW.
inline int pf_adjust_distributed_slack(const PowerFlowModel& m, PowerFlowData& d) noexcept {
  const Network& net = m.net;
  int moved = 0;
  for (int isl = 0; isl < d.islands.n_islands; ++isl) {
    const Index s = d.islands.slack_of_island[static_cast<std::size_t>(isl)];
    if (s < 0) continue;
    double excess = 0.0, mb = 0.0, mb_slack = 0.0;
    for (std::size_t g = 0; g < net.generators.size(); ++g) {
      const Generator& gen = net.generators[g];
      const auto b = static_cast<std::size_t>(gen.bus);
      if (!d.gen_in_service[g] || d.islands.island_of_bus[b] != isl) continue;
      if (d.bus_type[b] != BusType::pv && d.bus_type[b] != BusType::slack && !d.q_limited[b])
        continue;
      const auto ig = static_cast<Index>(g);
      mb += gen.mbase_mva;
      if (gen.bus == s) {
        mb_slack += gen.mbase_mva;
        excess += d.gen_p_mw[ig] - d.gen_p_set_mw[ig];
      } else {
        excess += d.gen_p_ctl_mw[ig];  // what the others took so far
      }
    }
    if (!(mb > 0.0) || !(mb > mb_slack)) continue;
    for (std::size_t g = 0; g < net.generators.size(); ++g) {
      const Generator& gen = net.generators[g];
      const auto b = static_cast<std::size_t>(gen.bus);
      if (!d.gen_in_service[g] || d.islands.island_of_bus[b] != isl || gen.bus == s) continue;
      if (d.bus_type[b] != BusType::pv && !d.q_limited[b]) continue;
      const auto ig = static_cast<Index>(g);
      const double share = excess * gen.mbase_mva / mb;
      if (std::fabs(share - d.gen_p_ctl_mw[ig]) > 1e-3) moved = 1;
      d.gen_p_ctl_mw[ig] = share;
    }
  }
  return moved;
}

}  // namespace detail

inline PowerFlowModel::PowerFlowModel(const Network& network) : net(network) {
  n = net.n_bus();
  const auto un = static_cast<std::size_t>(n);
  const Index nb = net.n_branch();
  if (n == 0) throw ConfigError(net.source + ": power flow needs at least one bus");
  // Ybus pattern of the full network (all branches, any status) plus every diagonal.
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(un + 4 * static_cast<std::size_t>(nb));
  for (Index i = 0; i < n; ++i) trip.emplace_back(i, i, 1.0);
  for (const Branch& b : net.branches) {
    trip.emplace_back(b.from, b.to, 1.0);
    trip.emplace_back(b.to, b.from, 1.0);
  }
  // Remote regulation: entries (c, r) for a regulating bus c and its remote bus r, and the
  // entries of the Q-sharing rows (c, m) for every m of the row of another bus regulating r.
  // They hold zeros in Ybus; Jacobian rows of such buses use them (pf_classify_remote).
  reg_target.assign(un, -1);
  share_group.assign(un, {});
  for (const Generator& g : net.generators)
    if (g.reg_bus >= 0 && g.reg_bus != g.bus && reg_target[static_cast<std::size_t>(g.bus)] < 0) {
      has_remote_regulation = true;
      reg_target[static_cast<std::size_t>(g.bus)] = g.reg_bus;
      trip.emplace_back(g.bus, g.reg_bus, 1.0);
    }
  if (has_remote_regulation) {
    std::vector<std::vector<Index>> nbrs(un), by_target(un);
    for (const Branch& b : net.branches) {
      nbrs[static_cast<std::size_t>(b.from)].push_back(b.to);
      nbrs[static_cast<std::size_t>(b.to)].push_back(b.from);
    }
    for (std::size_t c = 0; c < un; ++c)
      if (reg_target[c] >= 0)
        by_target[static_cast<std::size_t>(reg_target[c])].push_back(static_cast<Index>(c));
    for (std::size_t r = 0; r < un; ++r) {
      const std::vector<Index>& group = by_target[r];
      for (const Index c : group)
        for (const Index o : group) {
          if (o == c) continue;
          share_group[static_cast<std::size_t>(c)].push_back(o);
          trip.emplace_back(c, o, 1.0);
          for (const Index m : nbrs[static_cast<std::size_t>(o)]) trip.emplace_back(c, m, 1.0);
        }
      // a remote PV bus may lead its group (pf_classify_remote): rows of c use its Q
      if (net.buses[r].type != BusType::pv || group.empty()) continue;
      for (const Index c : group) {
        share_group[r].push_back(c);
        for (const Index m : nbrs[r]) trip.emplace_back(c, m, 1.0);
      }
    }
  }
  ybus_pattern.resize(n, n);
  ybus_pattern.setFromTriplets(trip.begin(), trip.end());
  ybus_pattern.makeCompressed();
  std::fill(ybus_pattern.valuePtr(), ybus_pattern.valuePtr() + ybus_pattern.nonZeros(), 0.0);
  diag_pos.resize(un);
  for (Index i = 0; i < n; ++i)
    diag_pos[static_cast<std::size_t>(i)] = detail::sparse_pos(ybus_pattern, i, i);
  branch_pos.resize(static_cast<std::size_t>(nb));
  branch_y.resize(static_cast<std::size_t>(nb));
  for (std::size_t k = 0; k < net.branches.size(); ++k) {
    const Branch& b = net.branches[k];
    branch_pos[k] = {detail::sparse_pos(ybus_pattern, b.from, b.from),
                     detail::sparse_pos(ybus_pattern, b.from, b.to),
                     detail::sparse_pos(ybus_pattern, b.to, b.from),
                     detail::sparse_pos(ybus_pattern, b.to, b.to)};
    branch_y[k] = branch_admittance(b);
  }
  const Index nnz = ybus_pattern.nonZeros();
  ybus_row.resize(static_cast<std::size_t>(nnz));
  ybus_col.resize(static_cast<std::size_t>(nnz));
  for (Index j = 0; j < n; ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(ybus_pattern, j); it; ++it) {
      const auto k = static_cast<std::size_t>(&it.value() - ybus_pattern.valuePtr());
      ybus_row[k] = it.row();
      ybus_col[k] = j;
    }
  std::vector<Eigen::Triplet<double>> jt;
  jt.reserve(4 * static_cast<std::size_t>(nnz));
  for (Index k = 0; k < nnz; ++k) {
    const Index i = ybus_row[static_cast<std::size_t>(k)],
                j = ybus_col[static_cast<std::size_t>(k)];
    jt.emplace_back(i, j, 1.0);
    jt.emplace_back(i, n + j, 1.0);
    jt.emplace_back(n + i, j, 1.0);
    jt.emplace_back(n + i, n + j, 1.0);
  }
  jac_pattern.resize(2 * n, 2 * n);
  jac_pattern.setFromTriplets(jt.begin(), jt.end());
  jac_pattern.makeCompressed();
  std::fill(jac_pattern.valuePtr(), jac_pattern.valuePtr() + jac_pattern.nonZeros(), 0.0);
  jac_pos.resize(static_cast<std::size_t>(nnz));
  for (Index k = 0; k < nnz; ++k) {
    const Index i = ybus_row[static_cast<std::size_t>(k)],
                j = ybus_col[static_cast<std::size_t>(k)];
    jac_pos[static_cast<std::size_t>(k)] = {
        detail::sparse_pos(jac_pattern, i, j), detail::sparse_pos(jac_pattern, i, n + j),
        detail::sparse_pos(jac_pattern, n + i, j), detail::sparse_pos(jac_pattern, n + i, n + j)};
  }
  jac_symbolic.analyze(jac_pattern);
}

inline PowerFlowData::PowerFlowData(const PowerFlowModel& model) {
  const Network& net = model.net;
  n = model.n;
  const auto un = static_cast<std::size_t>(n);
  const Index nb = net.n_branch(), ng = net.n_gen();
  if (n == 0) throw ConfigError(net.source + ": power flow needs at least one bus");
  branch_in_service = branch_status_mask(net);
  gen_in_service.resize(static_cast<std::size_t>(ng));
  gen_p_set_mw.resize(ng);
  gen_v_set_pu.resize(ng);
  for (Index g = 0; g < ng; ++g) {
    const Generator& gen = net.generators[static_cast<std::size_t>(g)];
    gen_in_service[static_cast<std::size_t>(g)] = gen.in_service ? 1 : 0;
    gen_p_set_mw[g] = gen.p_mw;
    gen_v_set_pu[g] = gen.v_set_pu;
  }
  load_p_mw.resize(n);
  load_q_mvar.resize(n);
  vm_pu.resize(n);
  va_rad.resize(n);
  theta_ref_rad.resize(n);
  for (Index i = 0; i < n; ++i) {
    const Bus& b = net.buses[static_cast<std::size_t>(i)];
    load_p_mw[i] = b.load_p_mw;
    load_q_mvar[i] = b.load_q_mvar;
    vm_pu[i] = b.vm_pu;
    va_rad[i] = b.va_deg * std::numbers::pi / 180.0;
    theta_ref_rad[i] = va_rad[i];
  }
  v.resize(n);
  gen_p_mw = VecX::Zero(ng);
  gen_q_mvar = VecX::Zero(ng);
  p_from_mw = VecX::Zero(nb);
  q_from_mvar = VecX::Zero(nb);
  p_to_mw = VecX::Zero(nb);
  q_to_mvar = VecX::Zero(nb);
  mismatch_history.reserve(1024);
  islands = Islands(net);
  bus_type.assign(un, BusType::pq);
  q_limited.assign(un, 0);
  q_fixed_bus_mvar = VecX::Zero(n);
  q_fixed_gen_bus_mvar = VecX::Zero(n);
  branch_tap.resize(nb);
  for (Index k = 0; k < nb; ++k) branch_tap[k] = net.branches[static_cast<std::size_t>(k)].tap;
  sw_shunt_mvar.resize(net.switched_shunts.size());
  for (std::size_t k = 0; k < net.switched_shunts.size(); ++k)
    sw_shunt_mvar[k] = net.switched_shunts[k].binit_mvar;
  shunt_ctl_mvar = VecX::Zero(n);
  gen_p_ctl_mw = VecX::Zero(ng);
  f.resize(2 * n);
  f_trial.resize(2 * n);
  dx.resize(2 * n);
  x_trial_va.resize(n);
  x_trial_vm.resize(n);
  p_calc.resize(n);
  q_calc.resize(n);
  p_spec.resize(n);
  q_spec.resize(n);
  v_set_bus = VecX::Zero(n);
  v_ctl_bus.resize(un);
  for (std::size_t i = 0; i < un; ++i) v_ctl_bus[i] = static_cast<Index>(i);
  share_leader.assign(un, -1);
  leader_of_target.assign(un, -1);
  q_share_weight = VecX::Zero(n);
  ybus_g = model.ybus_pattern;
  ybus_b = model.ybus_pattern;
  branch_y = model.branch_y;
  jac = model.jac_pattern;
  lu.fixed = model.jac_symbolic;
}

/// @brief True when `data` was built for `net` (sizes match).
inline bool is_compatible(const Network& net, const PowerFlowData& data) noexcept {
  return data.n == net.n_bus() && data.branch_in_service.size() == net.branches.size() &&
         data.gen_in_service.size() == net.generators.size() && data.vm_pu.size() == net.n_bus();
}

/// @brief True when `data` was sized for `model` (sizes and pattern sizes match).
inline bool is_compatible(const PowerFlowModel& model, const PowerFlowData& data) noexcept {
  return is_compatible(model.net, data) &&
         data.ybus_g.nonZeros() == model.ybus_pattern.nonZeros() &&
         data.jac.nonZeros() == model.jac_pattern.nonZeros() &&
         data.branch_y.size() == model.branch_y.size();
}

namespace detail {

/// Newton attempts with the flat-start retry and the reactive-limit rounds; writes data.result's
/// outcome, iterations, used_flat_start and q_limited_gens.
inline void pf_solve_rounds(const PowerFlowModel& m, PowerFlowData& data,
                            const PowerFlowOptions& opt, bool flat) noexcept {
  PowerFlowResult& r = data.result;
  int it = 0;
  for (int round = 0;; ++round) {
    pf_start(m, data, flat);
    PowerFlowOutcome o = pf_newton(m, data, opt, it);
    if (o != PowerFlowOutcome::converged && opt.flat_start_retry && !flat) {
      pf_start(m, data, true);
      o = pf_newton(m, data, opt, it);
      r.used_flat_start = true;
    }
    r.outcome = o;
    r.iterations = it;
    if (o != PowerFlowOutcome::converged) break;
    if (!opt.enforce_q_limits || round >= opt.max_q_limit_rounds) break;
    pf_injections(data, data.va_rad, data.vm_pu);
    const int sw = pf_apply_q_limits(m, data, opt.q_limit_backoff);
    if (sw == 0) break;
    r.q_limited_gens += sw;
    pf_classify(m, data);
  }
}

}  // namespace detail

/// @brief Solves the AC power flow for the operating point held in `data`.
/// @param[in] m     the power-flow model of the network
/// @param[in,out] data  workspace sized by PowerFlowData(m), with the operating point; receives
///                  V, θ, unit outputs, flows
/// @param[in] opt   tolerances and strategy
/// @return data.result (also stored there)
/// @note noexcept; allocation-free on the no-pivot LU path; only Eigen's pivoting SparseLU
///       fallback (a tiny pivot) allocates inside its factorize.
inline const PowerFlowResult& solve_power_flow(const PowerFlowModel& m, PowerFlowData& data,
                                               const PowerFlowOptions& opt = {}) noexcept {
  GRIDSHIELD_ASSERT(is_compatible(m, data));
  const Network& net = m.net;
  PowerFlowResult& r = data.result;
  r = PowerFlowResult{};
  data.mismatch_history.clear();
  data.factor_ok = false;
  std::fill(data.q_limited.begin(), data.q_limited.end(), 0);
  if (!data.gen_p_set_mw.allFinite() || !data.gen_v_set_pu.allFinite() ||
      !data.load_p_mw.allFinite() || !data.load_q_mvar.allFinite() ||
      !std::isfinite(data.load_scale)) {
    r.outcome = PowerFlowOutcome::non_finite;
    return r;
  }
  // Optional controls start from the file's values at every solve.
  const bool any_control = opt.tap_control || opt.switched_shunt_control || opt.area_interchange ||
                           opt.distributed_slack;
  if (data.ctl_taps || opt.tap_control)
    for (std::size_t k = 0; k < net.branches.size(); ++k)
      if (net.branches[k].tap_control) {
        data.branch_tap[static_cast<Index>(k)] = net.branches[k].tap;
        data.branch_y[k] = m.branch_y[k];
      }
  for (std::size_t k = 0; k < net.switched_shunts.size(); ++k)
    data.sw_shunt_mvar[k] = net.switched_shunts[k].binit_mvar;
  data.shunt_ctl_mvar.setZero();
  data.gen_p_ctl_mw.setZero();
  data.ctl_taps = opt.tap_control;
  data.ctl_shunts = opt.switched_shunt_control;
  data.ctl_p = opt.area_interchange || opt.distributed_slack;
  detail::pf_fill_ybus(m, data);
  detail::pf_classify(m, data);
  r.n_islands = data.islands.n_islands;
  r.n_live_islands = data.islands.n_live;
  r.n_dead_buses = data.islands.n_dead_buses;
  for (Index i = 0; i < data.n; ++i)
    if (data.bus_type[static_cast<std::size_t>(i)] == BusType::isolated)
      r.lost_load_mw += data.load_scale * data.load_p_mw[i];
  if (data.islands.n_live == 0) {
    r.outcome = PowerFlowOutcome::no_live_island;
    return r;
  }
  detail::pf_solve_rounds(m, data, opt, opt.flat_start);
  if (r.outcome == PowerFlowOutcome::converged && any_control) {
    // Outer control rounds (docs/psse-raw.md#optional-controls), each with a warm re-solve.
    for (int round = 0; round < opt.max_control_rounds; ++round) {
      detail::pf_outputs(m, data);
      int outside = 0, changed = 0;
      double worst = 0.0;
      if (opt.tap_control) {
        const int moved = detail::pf_adjust_taps(m, data, outside);
        r.tap_moves += moved;
        changed += moved;
      }
      if (opt.switched_shunt_control) {
        const int moved = detail::pf_adjust_shunts(m, data, outside);
        r.shunt_moves += moved;
        changed += moved;
      }
      if (opt.area_interchange) changed += detail::pf_adjust_interchange(m, data, worst);
      if (opt.distributed_slack) changed += detail::pf_adjust_distributed_slack(m, data);
      r.controls_settled = outside == 0 && changed == 0;
      if (changed == 0) break;
      ++r.control_rounds;
      if (opt.tap_control || opt.switched_shunt_control) detail::pf_fill_ybus(m, data);
      detail::pf_solve_rounds(m, data, opt, false);
      if (r.outcome != PowerFlowOutcome::converged) break;
      if (round + 1 == opt.max_control_rounds) r.controls_settled = false;
    }
  }
  r.converged = r.outcome == PowerFlowOutcome::converged;
  if (r.converged) detail::pf_outputs(m, data);
  return r;
}

/// @brief Convenience for a PowerFlowData built by PowerFlowData(const Network&): solves with
///        the model that data owns.
/// @param[in] net   the network `data` was built from (only its sizes are checked: the solve
///                  reads the model's copy, so later edits of `net` are not seen)
/// @param[in,out] data  workspace that owns its model (data.owned_model() != nullptr)
/// @param[in] opt   tolerances and strategy
/// @return data.result (also stored there)
/// @note as solve_power_flow(const PowerFlowModel&, ...).
inline const PowerFlowResult& solve_power_flow(const Network& net, PowerFlowData& data,
                                               const PowerFlowOptions& opt = {}) noexcept {
  GRIDSHIELD_ASSERT(data.owned_model() != nullptr && is_compatible(net, data));
  (void)net;
  return solve_power_flow(*data.owned_model(), data, opt);
}

}  // namespace gridshield::power
