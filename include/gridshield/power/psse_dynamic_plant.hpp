// SPDX-License-Identifier: MIT
// power::PsseDynamicPlant: any supported PSS/E case (RAW + DYR) in the time domain, satisfying
// gridshield::Plant (docs/plant.md#any-case).
//
// Every control period (0.1 s) the plant takes one MW setpoint per generator (generator order of
// the RAW file), limits them (capacity, then ramp +-300 MW relative to the last applied
// setpoints), applies them (a governed unit's setpoint sets its governor reference; an ungoverned
// unit's mechanical power follows it through a 0.5 s lag, docs/plant.md#control-interface) and
// integrates the DAE of dynamics/dae.hpp with the trapezoidal rule (dynamics/trapezoid.hpp) at
// step h. Loads are constant admittances at the initial power-flow voltage by default; the
// config's `loads` gives shares drawn at constant power and constant current instead
// (docs/plant.md#network-and-loads).
//
// Observation (order of docs/observation.md#layout, sized from the case): V (n_bus, p.u.), theta
// (n_bus, rad, network frame rotating at the base frequency), f_coi (1, Hz), P_branch (n_branch, MW
// at the from end, branch order of the Network), P_gen (n_unit, MW at the terminals), P_load
// (n_bus, MW), ACE per area (n_area, MW, area order). ACE_a = (P_tie,a - P_tie,a^sched) -
// 10 B_a (f_coi - f_base) with B_a = -10 MW/0.1 Hz by default (NERC sign: B negative, so an area
// short of generation, importing more while the frequency sags, sees a negative ACE and raises its
// units); the schedule is the initial interchange.
//
// Variants and knobs (applied in this order at construction):
//  * physical_equivalents: every GENCLS unit gets H = physical_h_s and D = physical_d_pu on a
//    rating S_eq = 100 MVA * ceil(1.25 |S_0| / 100 MVA) (at least MBASE) derived from its initial
//    output S_0; its electrical data stay on MBASE (H and D are converted).
//  * low_inertia_level in [0, 1]: rank the machines by rating (MBASE; S_eq for equivalents in the
//    physical variant) descending, ties by generator order, take the top round(level n_unit) and
//    set H <- max(0.1 H, 0.05 s) (docs/plant.md#low-inertia).
//  * inertia_scale, damping_scale multiply every H and D; load_scale multiplies every load and
//    every generator dispatch before the power flow (so the slack does not absorb it).
// H_sys = sum H_i S_i / sum S_i (S_i the rating above) is reported before and after the
// modification, over all machines and over GENROU only.
// power::Npcc140Plant (npcc/plant.hpp) is this plant on the embedded NPCC case with its rules.
//
// Real-time: step() is noexcept and does not allocate between events (measured by
// tests/realtime/test_no_alloc_plant.cpp); applying a scheduled event rebuilds the reduced
// network and allocates.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <numeric>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/dynamics/collapse.hpp"
#include "gridshield/power/dynamics/dae.hpp"
#include "gridshield/power/dynamics/events.hpp"
#include "gridshield/power/dynamics/trapezoid.hpp"
#include "gridshield/power/io/psse_dyr.hpp"
#include "gridshield/power/io/psse_raw.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/observation_layout.hpp"
#include "gridshield/power/powerflow.hpp"
#include "gridshield/power/ybus.hpp"

namespace gridshield::power {

/// Configuration of the plant.
struct PsseDynamicPlantConfig {
  double h_s = 1.0 / 60.0;               ///< integration step, in [1/120, 1/30] s, dividing 0.1 s
  double control_period_s = 0.1;         ///< one step() advances this much
  double low_inertia_level = 0.0;        ///< share in [0, 1] (docs/plant.md#low-inertia)
  bool physical_equivalents = false;     ///< physical-inertia variant of the GENCLS equivalents
  double load_scale = 1.0;               ///< domain randomisation: loads and dispatch
  double inertia_scale = 1.0;            ///< domain randomisation: every H
  double damping_scale = 1.0;            ///< domain randomisation: every D
  double ace_bias_mw_per_0p1hz = -10.0;  ///< B_a (NERC sign, negative), every area
  double ramp_mw_per_step = 300.0;       ///< ramp budget per control step
  double physical_h_s = 5.0;             ///< H of an equivalent in the physical variant (on S_eq)
  double physical_d_pu = 1.0;            ///< D of an equivalent in the physical variant (on S_eq)
  /// Load model in the time domain: shares of every bus load (at its initial voltage) drawn at
  /// constant power and constant current, the rest constant impedance; default all impedance
  /// (docs/plant.md#network-and-loads).
  dynamics::LoadModel loads;
};

/// Inertia summary, docs/plant.md#low-inertia.
struct InertiaSummary {
  double h_sys_all_s = 0.0;     ///< sum H S / sum S over all machines
  double h_sys_genrou_s = 0.0;  ///< same over GENROU machines only
  double s_all_mva = 0.0;       ///< sum of ratings
};

/// @brief Builds the dynamics snapshot from a Network and its solved power flow.
/// @param z_source ZSORCE per generator (generator order), p.u. on MBASE.
inline dynamics::GridData make_grid_data(const Network& net, const PowerFlowData& pf,
                                         const std::vector<dynamics::Complex>& z_source) {
  dynamics::GridData g;
  g.base_mva = net.base_mva;
  g.f_hz = net.base_freq_hz;
  const Index nb = net.n_bus();
  for (Index i = 0; i < nb; ++i) {
    const Bus& b = net.buses[static_cast<std::size_t>(i)];
    g.bus_number.push_back(b.number);
    g.bus_area.push_back(b.area);
    g.shunt_pu.emplace_back(b.shunt_g_mw / net.base_mva, b.shunt_b_mvar / net.base_mva);
    const double vm = std::abs(pf.v[i]);
    double p, q, dp, dq;
    detail::load_at(net, pf, static_cast<std::size_t>(i), vm, p, q, dp, dq);
    g.load_s_pu.emplace_back(p / net.base_mva, q / net.base_mva);
    g.v_pu.push_back(pf.v[i]);
  }
  for (std::size_t k = 0; k < net.branches.size(); ++k) {
    const BranchAdmittance a = branch_admittance(net.branches[k]);
    dynamics::GridBranch b;
    b.from = net.branches[k].from;
    b.to = net.branches[k].to;
    b.yff = a.yff;
    b.yft = a.yft;
    b.ytf = a.ytf;
    b.ytt = a.ytt;
    b.in_service = pf.branch_in_service[k] != 0;
    g.branches.push_back(b);
  }
  for (std::size_t k = 0; k < net.generators.size(); ++k) {
    const Generator& gen = net.generators[k];
    dynamics::GridGen gg;
    gg.bus = gen.bus;
    gg.bus_number = gen.bus_number;
    gg.id = gen.id;
    gg.mbase_mva = gen.mbase_mva;
    gg.z_source_pu = z_source.at(k);
    gg.s_pu = dynamics::Complex(pf.gen_p_mw[static_cast<Index>(k)],
                                pf.gen_q_mvar[static_cast<Index>(k)]) /
              net.base_mva;
    gg.in_service = pf.gen_in_service[k] != 0;
    g.gens.push_back(gg);
  }
  return g;
}

/// @brief ZSORCE of every generator of `net` from the raw records (matched by bus and id).
inline std::vector<dynamics::Complex> source_impedances(const Network& net, const RawCase& raw) {
  std::vector<dynamics::Complex> z;
  for (const Generator& g : net.generators) {
    bool found = false;
    for (const RawGenerator& r : raw.generators) {
      std::string rid = r.id;
      while (!rid.empty() && rid.back() == ' ') rid.pop_back();
      if (r.bus == g.bus_number && rid == g.id) {
        z.emplace_back(r.zr_pu, r.zx_pu);
        found = true;
        break;
      }
    }
    if (!found)
      throw ConfigError(raw.source + ": no generator record for bus " +
                        std::to_string(g.bus_number) + " id '" + g.id + "'");
  }
  return z;
}

/// @brief The time-domain plant of any supported PSS/E case (docs/plant.md). See the file
/// comment.
class PsseDynamicPlant {
 public:
  using Observation = Eigen::VectorXd;
  using Action = Eigen::VectorXd;
  /// @brief The plant of `net` (built from `raw` by make_network, possibly with rules applied)
  /// with the dynamic models of `dyr`.
  /// @param raw the raw records `net` came from (source impedances ZSORCE).
  /// @throws ConfigError on bad configuration or a unit without a dynamic model,
  /// ConvergenceError when the initial power flow fails.
  PsseDynamicPlant(Network net, const RawCase& raw, const DyrCase& dyr,
                   const PsseDynamicPlantConfig& cfg = {})
      : net_(std::move(net)), cfg_(cfg), pf_(net_) {
    if (net_.n_gen() == 0) throw ConfigError(net_.source + ": the case has no generators");
    const double steps = cfg_.control_period_s / cfg_.h_s;
    if (!(cfg_.h_s >= 1.0 / 120.0 - 1e-12 && cfg_.h_s <= 1.0 / 30.0 + 1e-12) ||
        std::abs(steps - std::round(steps)) > 1e-9)
      throw ConfigError("PsseDynamicPlantConfig.h_s = " + std::to_string(cfg_.h_s) +
                        " s: must lie in [1/120, 1/30] s and divide the control period");
    substeps_ = static_cast<int>(std::lround(steps));
    if (!(cfg_.low_inertia_level >= 0.0 && cfg_.low_inertia_level <= 1.0))
      throw ConfigError("PsseDynamicPlantConfig.low_inertia_level = " +
                        std::to_string(cfg_.low_inertia_level) + ": must lie in [0, 1]");
    if (!(cfg_.load_scale > 0 && cfg_.inertia_scale > 0 && cfg_.damping_scale >= 0))
      throw ConfigError("PsseDynamicPlantConfig: scales must be positive");
    cfg_.loads.validate("PsseDynamicPlantConfig.loads");
    // power flow at the (scaled) operating point
    pf_.load_scale = cfg_.load_scale;
    pf_.gen_p_set_mw *= cfg_.load_scale;
    const PowerFlowResult& res = solve_power_flow(net_, pf_, PowerFlowOptions{});
    if (res.outcome != PowerFlowOutcome::converged)
      throw ConvergenceError(net_.source + ": initial power flow did not converge (" +
                             std::string(to_string(res.outcome)) + ")");
    sys_ = dynamics::DaeSystem(make_grid_data(net_, pf_, source_impedances(net_, raw)), dyr,
                               cfg_.loads);
    n_bus_ = net_.n_bus();
    n_branch_ = net_.n_branch();
    n_unit_ = net_.n_gen();
    n_area_ = static_cast<Index>(net_.areas.size());
    layout_ = observation_layout(n_bus_, n_branch_, n_unit_, n_area_);
    setup_inertia();
    solver_ = dynamics::TrapezoidSolver(sys_);
    collapse_ = dynamics::CollapseMonitor(sys_);
    allocate_and_measure();
  }

  /// @brief The plant of a RAW file and a DYR file (read_raw + make_network, load_dyr).
  /// @throws LoadError naming file and line on malformed input; as the constructor above.
  PsseDynamicPlant(const std::string& raw_path, const std::string& dyr_path,
                   const PsseDynamicPlantConfig& cfg = {}, const RawReadOptions& raw_opts = {},
                   const DyrOptions& dyr_opts = {})
      : PsseDynamicPlant(read_case(raw_path, raw_opts), dyr_path, cfg, dyr_opts) {}

  PsseDynamicPlant(const PsseDynamicPlant&) = delete;
  PsseDynamicPlant& operator=(const PsseDynamicPlant&) = delete;

  // ------------------------------------------------------------------ sizes
  /// Buses, branches, units (generator order of the RAW file) and areas of the case.
  [[nodiscard]] Index n_bus() const noexcept { return n_bus_; }
  [[nodiscard]] Index n_branch() const noexcept { return n_branch_; }
  [[nodiscard]] Index n_unit() const noexcept { return n_unit_; }
  [[nodiscard]] Index n_area() const noexcept { return n_area_; }
  /// Where each block of the observation starts (docs/observation.md#layout).
  [[nodiscard]] const ObservationLayout& layout() const noexcept { return layout_; }

  // ------------------------------------------------------------------ Plant concept
  [[nodiscard]] Index action_dim() const noexcept { return n_unit_; }
  [[nodiscard]] Index observation_dim() const noexcept { return layout_.size; }

  /// @brief Copy the latest measurements (observation_dim() values, order of
  /// docs/observation.md#layout) into `obs`.
  /// @note noexcept, allocation-free when `obs` already has observation_dim() entries.
  void observe(Observation& obs) const noexcept {
    if (obs.size() != layout_.size) obs.resize(layout_.size);
    obs = obs_;
  }

  /// @brief Limit `a` (MW, n_unit()) to capacity [Pmin, Pmax], then to +-ramp around the last
  /// applied setpoints. Non-finite entries become the last setpoint.
  void clamp_action(Action& a) const noexcept {
    if (a.size() != n_unit_) return;
    for (Index k = 0; k < n_unit_; ++k) {
      double v = a[k];
      if (!std::isfinite(v)) v = setpoints_[k];
      v = std::clamp(v, pmin_[k], pmax_[k]);
      v = std::clamp(v, setpoints_[k] - cfg_.ramp_mw_per_step,
                     setpoints_[k] + cfg_.ramp_mw_per_step);
      a[k] = v;
    }
  }

  /// @brief Apply n_unit() setpoints (MW) for one control period and integrate.
  /// @return ok, islanded (the network is split; simulation continues), invalid_action (wrong
  /// size or non-finite; nothing applied), not_converged (state held at the last good step).
  StepStatus step(const Action& action) noexcept {
    if (action.size() != n_unit_ || !action.allFinite()) return StepStatus::invalid_action;
    act_buf_ = action;
    clamp_action(act_buf_);
    setpoints_ = act_buf_;
    for (Index k = 0; k < n_unit_; ++k) {
      const auto& un = sys_.units()[static_cast<std::size_t>(k)];
      sys_.set_unit_reference(k, p_ref0_[k] + (setpoints_[k] - setpoints0_[k]) / un.mbase_mva);
    }
    StepStatus st = StepStatus::ok;
    for (int s = 0; s < substeps_; ++s) {
      apply_due_events();
      if (solver_.step(cfg_.h_s) != dynamics::TrapStatus::ok) {
        st = StepStatus::not_converged;
        break;
      }
      ++k_step_;
    }
    apply_due_events();
    measure();
    (void)collapse_.step(sys_, v_bus_, time_s(), st == StepStatus::not_converged, solver_.stats());
    if (st == StepStatus::ok && (sys_.n_islands() > 1 || dead_buses_ > 0))
      st = StepStatus::islanded;
    return st;
  }

  // ------------------------------------------------------------------ simulation control
  /// @brief Integrate one step h with the current setpoints (no control action); for scenario
  /// runs at a finer output rate. Measurements are refreshed.
  StepStatus advance_one_step() noexcept {
    apply_due_events();
    const bool failed = solver_.step(cfg_.h_s) != dynamics::TrapStatus::ok;
    if (!failed) {
      ++k_step_;
      apply_due_events();
    }
    measure();
    (void)collapse_.step(sys_, v_bus_, time_s(), failed, solver_.stats());
    if (failed) return StepStatus::not_converged;
    return (sys_.n_islands() > 1 || dead_buses_ > 0) ? StepStatus::islanded : StepStatus::ok;
  }

  /// @brief Schedule an event (allocates; call before stepping). Index ranges are checked.
  /// @throws ConfigError on an index out of range or a time in the past, or a load step with a
  /// constant-power or constant-current part at a bus without load.
  void schedule(const dynamics::Event& e) {
    const Index lim = e.kind == dynamics::EventKind::load_step ? n_bus_
                      : (e.kind == dynamics::EventKind::branch_trip ||
                         e.kind == dynamics::EventKind::branch_close)
                          ? n_branch_
                          : n_unit_;
    if ((e.kind != dynamics::EventKind::inertia_scale &&
         e.kind != dynamics::EventKind::damping_scale) &&
        (e.index < 0 || e.index >= lim))
      throw ConfigError("event index " + std::to_string(e.index) + " out of range");
    if (e.t_s < time_s() - 1e-12) throw ConfigError("event time lies in the past");
    if (e.kind == dynamics::EventKind::load_step && sys_.model().load_of(e.index) < 0 &&
        !dynamics::load_step_is_impedance(sys_.model(), e.index, e.p_mw, e.q_mvar))
      throw ConfigError("load step at bus " +
                        std::to_string(net_.buses[static_cast<std::size_t>(e.index)].number) +
                        ": the bus has no load in the case, so with PsseDynamicPlantConfig.loads "
                        "drawing constant power or current it cannot take one unless it is in "
                        "loads.extra_buses (docs/plant.md#network-and-loads)");
    events_.push_back(e);
  }

  /// Simulation time, s.
  [[nodiscard]] double time_s() const noexcept { return static_cast<double>(k_step_) * cfg_.h_s; }
  /// Integration step, s.
  [[nodiscard]] double h_s() const noexcept { return cfg_.h_s; }
  [[nodiscard]] const PsseDynamicPlantConfig& config() const noexcept { return cfg_; }

  // ------------------------------------------------------------------ accessors
  /// Last applied setpoints, MW (48, generator order).
  [[nodiscard]] const VecX& setpoints() const noexcept { return setpoints_; }
  /// Capacity limits and ramp budget per unit, MW (48).
  [[nodiscard]] const VecX& p_min_mw() const noexcept { return pmin_; }
  [[nodiscard]] const VecX& p_max_mw() const noexcept { return pmax_; }
  [[nodiscard]] double ramp_mw_per_step() const noexcept { return cfg_.ramp_mw_per_step; }
  /// Area position (0..5) of each unit.
  [[nodiscard]] const std::vector<Index>& unit_area() const noexcept { return unit_area_; }
  /// Area position (0..5) of each bus.
  [[nodiscard]] const std::vector<Index>& bus_area() const noexcept { return bus_area_; }
  /// True when unit k has a TGOV1 governor.
  [[nodiscard]] bool unit_governed(Index k) const noexcept {
    return sys_.units()[static_cast<std::size_t>(k)].governor >= 0;
  }
  /// Machine rating used for inertia (MBASE; S_eq for equivalents in the physical variant).
  [[nodiscard]] const VecX& unit_rating_mva() const noexcept { return rating_; }
  /// The network and the power flow it was initialised from (for PTDF / CVU).
  [[nodiscard]] const Network& network() const noexcept { return net_; }
  [[nodiscard]] const PowerFlowData& power_flow() const noexcept { return pf_; }
  /// The DAE and its solver (small-signal analysis, diagnostics).
  [[nodiscard]] const dynamics::DaeSystem& dae() const noexcept { return sys_; }
  [[nodiscard]] const dynamics::TrapStats& solver_stats() const noexcept { return solver_.stats(); }
  /// Complex bus voltages (p.u., n_bus()) at the current time.
  [[nodiscard]] const dynamics::DaeSystem::VecC& bus_voltages() const noexcept { return v_bus_; }
  /// Unit speeds, p.u. (48, 1 = 60 Hz).
  [[nodiscard]] const VecX& unit_speed_pu() const noexcept { return speed_; }
  /// Unit mechanical power, MW (48).
  [[nodiscard]] const VecX& unit_pm_mw() const noexcept { return pm_mw_; }
  /// Centre-of-inertia frequency, Hz.
  [[nodiscard]] double f_coi_hz() const noexcept { return f_coi_; }
  /// Measured rate of change of f_coi, Hz/s: the change since the previous measurement over
  /// the time between them (one control period, or one integration step under
  /// advance_one_step), as a PMU-style window; 0 before the first step.
  [[nodiscard]] double rocof_hz_per_s() const noexcept { return rocof_; }
  /// Net interchange per area (MW, export positive) and its schedule.
  [[nodiscard]] const VecX& tie_flow_mw() const noexcept { return tie_; }
  [[nodiscard]] const VecX& tie_schedule_mw() const noexcept { return tie_sched_; }
  /// Area control error per area, MW (formula of docs/observation.md#ace).
  [[nodiscard]] const VecX& ace_mw() const noexcept { return ace_; }
  /// Branches whose ends lie in different areas (indices).
  [[nodiscard]] const std::vector<Index>& tie_branches() const noexcept { return ties_; }
  /// Inertia before the modifications of docs/plant.md#low-inertia (after the variant) and after
  /// all of them.
  [[nodiscard]] const InertiaSummary& inertia_before() const noexcept { return h_before_; }
  [[nodiscard]] const InertiaSummary& inertia_after() const noexcept { return h_after_; }
  /// Units whose inertia the low-inertia rule reduced.
  [[nodiscard]] const std::vector<Index>& low_inertia_units() const noexcept { return low_units_; }
  /// Initialisation notes (limits widened...).
  [[nodiscard]] const std::vector<std::string>& notes() const noexcept { return sys_.init_notes(); }
  /// The first collapse of the run (kind `none` until one happens): loss of synchronism,
  /// voltage collapse, frequency collapse or a bare solver failure, with its time and the units
  /// or buses involved (docs/plant.md#collapse). Watched after every step and advance_one_step.
  [[nodiscard]] const dynamics::CollapseEvent& collapse() const noexcept {
    return collapse_.event();
  }
  /// That event in one line, e.g. "loss of synchronism at t = 1.60 s: unit 86/1 ..." (allocates;
  /// for programs and logs).
  [[nodiscard]] std::string collapse_report() const { return collapse_.describe(); }
  /// Buses without a source (dead islands) now.
  [[nodiscard]] Index dead_buses() const noexcept { return dead_buses_; }

  /// @brief Scale every unit's inertia and damping relative to the configured values now
  /// (domain randomisation inside an episode; refreshes the Jacobian, allocation-free).
  void set_inertia_damping_scale(double h_scale, double d_scale) noexcept {
    for (Index k = 0; k < n_unit_; ++k)
      sys_.set_unit_hd(k, h_cfg_[k] * h_scale, d_cfg_[k] * d_scale);
  }

 private:
  void setup_inertia() {
    const auto& units = sys_.units();
    rating_ = VecX(n_unit_);
    h_cfg_ = VecX(n_unit_);
    d_cfg_ = VecX(n_unit_);
    for (Index k = 0; k < n_unit_; ++k) {
      const auto& un = units[static_cast<std::size_t>(k)];
      double h = un.h_data_s, d = un.d_data_pu, s = un.mbase_mva;
      if (cfg_.physical_equivalents && un.kind == dynamics::MachineKind::gencls) {
        const auto& gg = sys_.grid().gens[static_cast<std::size_t>(k)];
        const double s0 = std::abs(gg.s_pu) * sys_.grid().base_mva;
        s = std::max(un.mbase_mva, 100.0 * std::ceil(1.25 * s0 / 100.0));
        h = cfg_.physical_h_s * s / un.mbase_mva;
        d = cfg_.physical_d_pu * s / un.mbase_mva;
      }
      rating_[k] = s;
      h_cfg_[k] = h;
      d_cfg_[k] = d;
    }
    h_before_ = summarise(h_cfg_);
    // low-inertia rule: rank by rating, ties by generator order
    std::vector<Index> order(static_cast<std::size_t>(n_unit_));
    std::iota(order.begin(), order.end(), Index{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](Index a, Index b) { return rating_[a] > rating_[b]; });
    const auto n_low = static_cast<std::size_t>(std::lround(cfg_.low_inertia_level * n_unit_));
    for (std::size_t r = 0; r < n_low; ++r) {
      const Index k = order[r];
      // H on MBASE; the rule acts on H on the rating (same ratio), floor 0.05 s on the rating
      const double base_ratio = rating_[k] / units[static_cast<std::size_t>(k)].mbase_mva;
      const double h_rated = h_cfg_[k] / base_ratio;
      h_cfg_[k] = std::max(0.1 * h_rated, 0.05) * base_ratio;
      low_units_.push_back(k);
    }
    for (Index k = 0; k < n_unit_; ++k) {
      h_cfg_[k] *= cfg_.inertia_scale;
      d_cfg_[k] *= cfg_.damping_scale;
      sys_.set_unit_hd(k, h_cfg_[k], d_cfg_[k]);
    }
    h_after_ = summarise(h_cfg_);
  }

  InertiaSummary summarise(const VecX& h_mbase) const {
    InertiaSummary s;
    double num = 0, den = 0, numr = 0, denr = 0;
    for (Index k = 0; k < n_unit_; ++k) {
      const auto& un = sys_.units()[static_cast<std::size_t>(k)];
      const double h_rated = h_mbase[k] * un.mbase_mva / rating_[k];
      num += h_rated * rating_[k];
      den += rating_[k];
      if (un.kind == dynamics::MachineKind::genrou) {
        numr += h_rated * rating_[k];
        denr += rating_[k];
      }
    }
    s.h_sys_all_s = num / den;
    s.h_sys_genrou_s = denr > 0 ? numr / denr : 0.0;
    s.s_all_mva = den;
    return s;
  }

  void allocate_and_measure() {
    setpoints_ = VecX(n_unit_);
    setpoints0_ = VecX(n_unit_);
    p_ref0_ = VecX(n_unit_);
    pmin_ = VecX(n_unit_);
    pmax_ = VecX(n_unit_);
    act_buf_ = VecX(n_unit_);
    for (Index k = 0; k < n_unit_; ++k) {
      setpoints_[k] = pf_.gen_p_mw[k];
      p_ref0_[k] = sys_.units()[static_cast<std::size_t>(k)].p_ref;
      const Generator& g = net_.generators[static_cast<std::size_t>(k)];
      // capacity from the rules; the initial dispatch always lies inside (scaled cases)
      pmax_[k] = std::max(g.p_max_mw, setpoints_[k]);
      pmin_[k] = std::min(g.p_min_mw, setpoints_[k]);
    }
    setpoints0_ = setpoints_;
    for (const Bus& b : net_.buses) bus_area_.push_back(net_.area_index(b.area));
    for (const Generator& g : net_.generators)
      unit_area_.push_back(bus_area_[static_cast<std::size_t>(g.bus)]);
    for (Index k = 0; k < n_branch_; ++k) {
      const Branch& br = net_.branches[static_cast<std::size_t>(k)];
      if (bus_area_[static_cast<std::size_t>(br.from)] !=
          bus_area_[static_cast<std::size_t>(br.to)])
        ties_.push_back(k);
    }
    hs_ = VecX(n_unit_);
    v_bus_ = dynamics::DaeSystem::VecC::Zero(n_bus_);
    obs_ = VecX::Zero(layout_.size);
    speed_ = VecX::Zero(n_unit_);
    pm_mw_ = VecX::Zero(n_unit_);
    tie_ = VecX::Zero(n_area_);
    tie_sched_ = VecX::Zero(n_area_);
    ace_ = VecX::Zero(n_area_);
    events_.reserve(64);
    measure();
    tie_sched_ = tie_;
    measure();
  }

  void apply_due_events() noexcept {
    bool any = false;
    const double t = time_s();
    for (auto& e : events_) {
      if (e.done || e.t_s > t + 1e-9) continue;
      e.done = true;
      any = true;
      // Rebuilding the reduction allocates; a throw here (out of memory) cannot be reported
      // from a noexcept step, so it terminates, as any allocation failure would.
      switch (e.kind) {
        case dynamics::EventKind::load_step:
          sys_.add_load(e.index, e.p_mw, e.q_mvar);
          break;
        case dynamics::EventKind::branch_trip:
          sys_.set_branch(e.index, false);
          break;
        case dynamics::EventKind::branch_close:
          sys_.set_branch(e.index, true);
          break;
        case dynamics::EventKind::unit_trip:
          sys_.set_unit_in_service(e.index, false);
          break;
        case dynamics::EventKind::inertia_scale:
          for (Index k = 0; k < n_unit_; ++k) {
            const auto& un = sys_.units()[static_cast<std::size_t>(k)];
            sys_.set_unit_hd(k, h_cfg_[k] * e.value, un.d_pu);
          }
          break;
        case dynamics::EventKind::damping_scale:
          for (Index k = 0; k < n_unit_; ++k) {
            const auto& un = sys_.units()[static_cast<std::size_t>(k)];
            sys_.set_unit_hd(k, un.h_s, d_cfg_[k] * e.value);
          }
          break;
      }
    }
    if (any) {
      // with nonlinear loads a failure (no solution near the pre-event voltages) leaves y as it
      // was; the next step fails and the collapse monitor names it
      (void)sys_.solve_algebraic(sys_.x(), sys_.y_mut());
      solver_.restart();
      dead_buses_ = 0;
      for (auto a : sys_.bus_alive()) dead_buses_ += a ? 0 : 1;
    }
  }

  void measure() noexcept {
    const auto& x = sys_.x();
    const auto& y = sys_.y();
    sys_.bus_voltages(y, v_bus_);
    const double base = net_.base_mva;
    // units
    double num = 0, den = 0;
    const ObservationLayout& L = layout_;
    for (Index k = 0; k < n_unit_; ++k) {
      const auto& un = sys_.units()[static_cast<std::size_t>(k)];
      speed_[k] = 1.0 + x[un.off + 1];
      pm_mw_[k] = un.in_service ? sys_.unit_pm(k, x.data()) * un.mbase_mva : 0.0;
      dynamics::Complex v, i;
      sys_.unit_current(k, x, y, v, i);
      obs_[L.p_gen + k] = (v * std::conj(i)).real() * un.mbase_mva;
      if (un.in_service) {
        const double w = un.h_s * un.mbase_mva;
        num += w * x[un.off + 1];
        den += w;
      }
    }
    f_coi_ = sys_.grid().f_hz * (1.0 + (den > 0 ? num / den : 0.0));
    if (const double t = time_s(); t > t_meas_ + 1e-12) {  // re-measurements after events keep it
      rocof_ = (f_coi_ - f_meas_) / (t - t_meas_);
      t_meas_ = t;
      f_meas_ = f_coi_;
    } else if (k_step_ == 0) {
      f_meas_ = f_coi_;
    }
    // buses
    for (Index i = 0; i < n_bus_; ++i) {
      obs_[L.v + i] = std::abs(v_bus_[i]);
      obs_[L.theta + i] = std::arg(v_bus_[i]);
      obs_[L.p_load + i] =
          std::norm(v_bus_[i]) * sys_.load_admittance()[static_cast<std::size_t>(i)].real() * base;
    }
    for (Index l = 0; l < sys_.n_loads(); ++l) {  // constant-power and constant-current parts
      const Index i = sys_.model().load_bus[static_cast<std::size_t>(l)];
      if (sys_.bus_alive()[static_cast<std::size_t>(i)])
        obs_[L.p_load + i] +=
            dynamics::nonlinear_load_power(sys_.model(), sys_.data(), l, v_bus_[i]).real() * base;
    }
    obs_[L.f_coi] = f_coi_;
    // branches and interchange
    tie_.setZero();
    const auto& on = sys_.branch_status();
    for (Index k = 0; k < n_branch_; ++k) {
      const auto& b = sys_.grid().branches[static_cast<std::size_t>(k)];
      double pf = 0.0, pt = 0.0;
      if (on[static_cast<std::size_t>(k)]) {
        const auto vf = v_bus_[b.from], vt = v_bus_[b.to];
        pf = (vf * std::conj(b.yff * vf + b.yft * vt)).real() * base;
        pt = (vt * std::conj(b.ytf * vf + b.ytt * vt)).real() * base;
      }
      obs_[L.p_branch + k] = pf;
      const Index af = bus_area_[static_cast<std::size_t>(b.from)];
      const Index at = bus_area_[static_cast<std::size_t>(b.to)];
      if (af != at) {
        tie_[af] += pf;
        tie_[at] += pt;
      }
    }
    const double df = f_coi_ - sys_.grid().f_hz;
    for (Index a = 0; a < n_area_; ++a) {
      ace_[a] = (tie_[a] - tie_sched_[a]) - 10.0 * cfg_.ace_bias_mw_per_0p1hz * df;
      obs_[L.ace + a] = ace_[a];
    }
  }

  /// The network and raw records of a RAW file (for the from-files constructor).
  struct CaseFiles {
    Network net;
    RawCase raw;
  };
  static CaseFiles read_case(const std::string& raw_path, const RawReadOptions& opts) {
    CaseFiles c;
    c.raw = read_raw(raw_path, opts);
    c.net = make_network(c.raw);
    return c;
  }
  PsseDynamicPlant(CaseFiles c, const std::string& dyr_path, const PsseDynamicPlantConfig& cfg,
                   const DyrOptions& dyr_opts)
      : PsseDynamicPlant(std::move(c.net), c.raw, load_dyr(dyr_path, dyr_opts), cfg) {}

  Network net_;
  PsseDynamicPlantConfig cfg_;
  PowerFlowData pf_;
  dynamics::DaeSystem sys_;
  dynamics::TrapezoidSolver solver_;
  dynamics::CollapseMonitor collapse_;
  Index n_bus_ = 0, n_branch_ = 0, n_unit_ = 0, n_area_ = 0;
  ObservationLayout layout_;
  int substeps_ = 6;
  long k_step_ = 0;
  VecX setpoints_, setpoints0_, p_ref0_, pmin_, pmax_, act_buf_;
  VecX rating_, h_cfg_, d_cfg_, hs_;
  InertiaSummary h_before_, h_after_;
  std::vector<Index> low_units_, unit_area_, bus_area_, ties_;
  std::vector<dynamics::Event> events_;
  dynamics::DaeSystem::VecC v_bus_;
  VecX obs_, speed_, pm_mw_, tie_, tie_sched_, ace_;
  double f_coi_ = 60.0;
  double rocof_ = 0.0, f_meas_ = 60.0, t_meas_ = 0.0;  ///< rocof_hz_per_s() and its window
  Index dead_buses_ = 0;
};

}  // namespace gridshield::power
