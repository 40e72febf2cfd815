// SPDX-License-Identifier: MIT
// Collapse monitor: tells a real collapse of the simulated system (loss of synchronism, voltage
// collapse, frequency collapse) from a bare failure of the DAE solver, with the time and the
// units or buses involved (criteria: docs/plant.md#collapse).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <numbers>
#include <string>
#include <string_view>
#include <vector>

#include "gridshield/core/config.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/dynamics/dae.hpp"
#include "gridshield/power/dynamics/trapezoid.hpp"

namespace gridshield::power::dynamics {

/// What the monitor found (the first event it saw is kept).
enum class CollapseKind : std::uint8_t {
  none = 0,             ///< nothing so far
  loss_of_synchronism,  ///< a unit's rotor angle left its island's centre of inertia
  voltage_collapse,     ///< bus voltages stayed below the ride-through envelope
  frequency_collapse,   ///< an island's centre-of-inertia frequency left the band
  solver_failure,       ///< the solver failed and no criterion above holds
};

/// Stable names for logs ("loss_of_synchronism").
constexpr std::string_view to_string(CollapseKind k) noexcept {
  switch (k) {
    case CollapseKind::none:
      return "none";
    case CollapseKind::loss_of_synchronism:
      return "loss_of_synchronism";
    case CollapseKind::voltage_collapse:
      return "voltage_collapse";
    case CollapseKind::frequency_collapse:
      return "frequency_collapse";
    case CollapseKind::solver_failure:
      return "solver_failure";
  }
  return "unknown";
}

/// One level of the low-voltage envelope: a bus below `v_pu` for at least `hold_s`.
struct VoltageTier {
  double v_pu = 0.0;
  double hold_s = 0.0;
};

/// Number of levels of the low-voltage envelope.
inline constexpr int kCollapseVoltageTiers = 3;
/// Most units or buses an event names (the rest are counted).
inline constexpr int kCollapseMaxNamed = 8;

/// @brief Thresholds of the collapse criteria (docs/plant.md#collapse for where they come from).
struct CollapseLimits {
  /// Rotor angle of an in-service unit relative to its island's centre of inertia, deg.
  double angle_limit_deg = 180.0;
  /// Low-voltage envelope, deepest level first: NERC PRC-024-2's no-trip boundary.
  std::array<VoltageTier, kCollapseVoltageTiers> v_tiers = {
      {{0.45, 0.15}, {0.65, 0.30}, {0.75, 2.00}}};
  /// At a solver failure, a live bus below this voltage makes it a voltage collapse, p.u.
  double v_sag_pu = 0.75;
  /// At a solver failure with constant-power or constant-current loads: how far along the held
  /// state's derivatives the network equations are re-solved (at 1/4, 1/2 and all of it; the
  /// smallest step of the plants), s. No solution there is a voltage collapse.
  double nose_probe_s = 1.0 / 120.0;
  /// Band of an island's centre-of-inertia frequency, Hz (PRC-024-2, Eastern Interconnection).
  double f_min_hz = 57.8;
  double f_max_hz = 61.8;

  /// @throws ConfigError naming the field when a limit is not positive, the tiers are not
  ///         ordered (deeper levels shorter), or the band is empty.
  void validate() const {
    auto bad = [](const std::string& field, double v, const char* want) {
      throw ConfigError("CollapseLimits." + field + " = " + std::to_string(v) + ": " + want);
    };
    if (!(angle_limit_deg > 0.0) || !std::isfinite(angle_limit_deg))
      bad("angle_limit_deg", angle_limit_deg, "must be positive and finite");
    for (int k = 0; k < kCollapseVoltageTiers; ++k) {
      const VoltageTier& t = v_tiers[static_cast<std::size_t>(k)];
      const std::string f = "v_tiers[" + std::to_string(k) + "]";
      if (!(t.v_pu > 0.0 && t.v_pu < 2.0)) bad(f + ".v_pu", t.v_pu, "must lie in (0, 2) p.u.");
      if (!(t.hold_s >= 0.0) || !std::isfinite(t.hold_s))
        bad(f + ".hold_s", t.hold_s, "must be >= 0 and finite");
      if (k > 0) {
        const VoltageTier& p = v_tiers[static_cast<std::size_t>(k - 1)];
        if (!(t.v_pu > p.v_pu)) bad(f + ".v_pu", t.v_pu, "must exceed the level before it");
        if (!(t.hold_s >= p.hold_s)) bad(f + ".hold_s", t.hold_s, "must be >= the hold before it");
      }
    }
    if (!(v_sag_pu > 0.0 && v_sag_pu < 2.0)) bad("v_sag_pu", v_sag_pu, "must lie in (0, 2) p.u.");
    if (!(nose_probe_s >= 0.0 && nose_probe_s <= 1.0))
      bad("nose_probe_s", nose_probe_s, "must lie in [0, 1] s");
    if (!(f_min_hz > 0.0 && f_max_hz > f_min_hz) || !std::isfinite(f_max_hz))
      bad("f_max_hz", f_max_hz, "the band [f_min_hz, f_max_hz] must be non-empty and positive");
  }
};

/// @brief The first collapse event: what, when, and which units or buses.
struct CollapseEvent {
  CollapseKind kind = CollapseKind::none;
  double t_s = 0.0;            ///< time of the call that found it, s
  double since_s = 0.0;        ///< onset: first call that saw the named buses below the level, s
  bool solver_failed = false;  ///< the solver also failed at this call
  /// Limit that was crossed: deg (angle), p.u. (voltage tier or sag level), Hz (band edge).
  double limit = 0.0;
  double hold_s = 0.0;  ///< voltage tier hold, s (0 otherwise)
  int n_named = 0;      ///< entries of element/value in use
  int n_total = 0;      ///< elements that met the criterion (or units in the island)
  /// Unit index (generator order) or bus index, worst first.
  std::array<Index, kCollapseMaxNamed> element{};
  /// Angle from the centre of inertia (deg), |V| (p.u.), or the island frequency (Hz).
  std::array<double, kCollapseMaxNamed> value{};
  // the state at detection, for the report
  double max_angle_deg = 0.0;  ///< largest |angle from the island COI| over in-service units
  double min_v_pu = 0.0;       ///< lowest live-bus voltage
  Index min_v_bus = -1;        ///< its bus index
  double f_coi_hz = 0.0;       ///< frequency of the centre of inertia of all in-service units
  TrapStats stats{};           ///< solver counters at detection
  long iterations_step = 0;    ///< Newton iterations since the previous call
  long failures_step = 0;      ///< failed steps since the previous call
  /// max |g(x, y)| of the network equations at the held state (computed at a failure), p.u.
  double residual_pu = 0.0;
  bool non_finite = false;      ///< a rotor angle, speed or voltage was not finite
  bool sag_at_failure = false;  ///< voltage collapse by the v_sag_pu rule at a solver failure
  /// Voltage collapse because, at a solver failure, the network equations with the nonlinear
  /// loads have no solution near the held state or a little along its derivatives (the loads'
  /// demand is past the nose of the PV curve); element/value are then the lowest-voltage buses
  /// of those loads.
  bool no_network_solution = false;
  double nose_after_s = 0.0;  ///< where along the derivatives the solution was lost, s (0: at)
};

/// @brief Constants of the monitor: limits and the names of units and buses of one DaeSystem.
struct CollapseModel {
  CollapseLimits limits;
  Index n_bus = 0, n_units = 0, n_states = 0, n_gen_bus = 0;
  double f0_hz = 60.0;
  std::vector<int> bus_number;       ///< RAW number of each bus
  std::vector<Index> unit_bus;       ///< bus index of each unit
  std::vector<int> unit_bus_number;  ///< RAW bus number of each unit
  std::vector<std::string> unit_id;  ///< machine id of each unit

  CollapseModel() = default;
  /// @throws ConfigError when `limits` is invalid (CollapseLimits::validate).
  explicit CollapseModel(const DaeSystem& sys, const CollapseLimits& lim = {}) : limits(lim) {
    limits.validate();
    n_bus = sys.n_bus();
    n_units = sys.n_units();
    n_states = sys.n_states();
    n_gen_bus = sys.n_gen_bus();
    f0_hz = sys.grid().f_hz;
    bus_number = sys.grid().bus_number;
    for (const Unit& un : sys.units()) {
      const GridGen& g = sys.grid().gens[static_cast<std::size_t>(un.gen)];
      unit_bus.push_back(g.bus);
      unit_bus_number.push_back(g.bus_number);
      unit_id.push_back(g.id);
    }
  }
};

/// @brief Workspace of the monitor, sized by the model; holds the first event.
struct CollapseData {
  CollapseEvent event;
  std::vector<Index> island;  ///< n_bus: root bus of each bus's island (live topology)
  std::vector<double> w_sum, w_delta, w_dw;  ///< n_bus, indexed by root: sum H S, H S delta, H S dw
  std::vector<int> n_in;                     ///< n_bus, indexed by root: in-service units
  /// n_bus x tiers: time of the first call of the current run below each level (NaN: above).
  std::vector<std::array<double, kCollapseVoltageTiers>> below_since;
  DaeSystem::VecC v_bus;  ///< n_bus, when the monitor computes the voltages itself
  VecX f, g;              ///< n_states, 2 n_gen_bus: residual at a failure
  DaeSystem::VecC inj;    ///< n_gen_bus
  VecX y_try;             ///< 2 n_gen_bus: the re-solve of the network at a failure
  VecX x_try;             ///< n_states: the state it is re-solved at
  long topology = std::numeric_limits<long>::min();
  TrapStats last_stats{};
  bool have_stats = false;
  // diagnostics of the last call
  double last_max_angle_deg = 0.0, last_min_v_pu = 0.0, last_f_coi_hz = 0.0;
  Index last_min_v_bus = -1;

  CollapseData() = default;
  explicit CollapseData(const CollapseModel& m) {
    const auto nb = static_cast<std::size_t>(m.n_bus);
    island.assign(nb, 0);
    w_sum.assign(nb, 0.0);
    w_delta.assign(nb, 0.0);
    w_dw.assign(nb, 0.0);
    n_in.assign(nb, 0);
    below_since.assign(nb, {});
    v_bus = DaeSystem::VecC::Zero(m.n_bus);
    f = VecX::Zero(m.n_states);
    g = VecX::Zero(2 * m.n_gen_bus);
    inj = DaeSystem::VecC::Zero(m.n_gen_bus);
    y_try = VecX::Zero(2 * m.n_gen_bus);
    x_try = VecX::Zero(m.n_states);
    reset_timers();
  }

  /// Forget the event and every timer (a new run from a fresh plant).
  void reset() noexcept {
    event = CollapseEvent{};
    topology = std::numeric_limits<long>::min();
    have_stats = false;
    reset_timers();
  }

 private:
  void reset_timers() noexcept {
    for (auto& b : below_since) b.fill(std::numeric_limits<double>::quiet_NaN());
  }
};

/// True when `data` was sized for `model` and `model` for `sys`.
inline bool is_compatible(const CollapseModel& m, const CollapseData& d,
                          const DaeSystem& sys) noexcept {
  return m.n_bus == sys.n_bus() && m.n_units == sys.n_units() && m.n_states == sys.n_states() &&
         m.n_gen_bus == sys.n_gen_bus() && static_cast<Index>(d.island.size()) == m.n_bus &&
         d.f.size() == m.n_states;
}

}  // namespace gridshield::power::dynamics

// Helpers in the module's detail namespace (a dynamics::detail would make `detail::` ambiguous
// for code that uses both gridshield::power and gridshield::power::dynamics).
namespace gridshield::power::detail {

/// Insert (idx, key) into the worst-first list of `ev` (by key, descending), keeping at most
/// dynamics::kCollapseMaxNamed; `value` is what the report shows.
inline void collapse_push(dynamics::CollapseEvent& ev, Index idx, double key, double value,
                          std::array<double, dynamics::kCollapseMaxNamed>& keys) noexcept {
  ++ev.n_total;
  int pos = ev.n_named;
  while (pos > 0 && keys[static_cast<std::size_t>(pos - 1)] < key) --pos;
  if (pos >= dynamics::kCollapseMaxNamed) return;
  const int last = std::min(ev.n_named, dynamics::kCollapseMaxNamed - 1);
  for (int k = last; k > pos; --k) {
    const auto dst = static_cast<std::size_t>(k), src = static_cast<std::size_t>(k - 1);
    ev.element[dst] = ev.element[src];
    ev.value[dst] = ev.value[src];
    keys[dst] = keys[src];
  }
  ev.element[static_cast<std::size_t>(pos)] = idx;
  ev.value[static_cast<std::size_t>(pos)] = value;
  keys[static_cast<std::size_t>(pos)] = key;
  if (ev.n_named < dynamics::kCollapseMaxNamed) ++ev.n_named;
}

/// Islands of the live topology by union-find over in-service branches (allocation-free).
inline void collapse_islands(const dynamics::DaeSystem& sys, dynamics::CollapseData& d) noexcept {
  auto& p = d.island;
  for (std::size_t i = 0; i < p.size(); ++i) p[i] = static_cast<Index>(i);
  auto find = [&](Index a) {
    while (p[static_cast<std::size_t>(a)] != a) {
      const Index up = p[static_cast<std::size_t>(p[static_cast<std::size_t>(a)])];
      p[static_cast<std::size_t>(a)] = up;
      a = up;
    }
    return a;
  };
  const auto& on = sys.branch_status();
  const auto& br = sys.grid().branches;
  for (std::size_t k = 0; k < br.size(); ++k) {
    if (!on[k]) continue;
    const Index a = find(br[k].from), b = find(br[k].to);
    if (a != b) p[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
  }
  for (std::size_t i = 0; i < p.size(); ++i) p[i] = find(static_cast<Index>(i));
  d.topology = sys.topology_version();
}

}  // namespace gridshield::power::detail

namespace gridshield::power::dynamics {

/// @brief Classify the state of `sys` after a control step (criteria of
/// docs/plant.md#collapse, checked in this order):
///  1. loss of synchronism: an in-service unit's rotor angle differs from the centre of inertia
///     (H S-weighted) of its island's in-service units by more than `angle_limit_deg`
///     (islands with one unit are skipped);
///  2. voltage collapse: a live bus stayed below a level of the envelope `v_tiers` on every
///     call for at least its hold; or, when the solver failed, a live bus is below `v_sag_pu`,
///     or (nonlinear loads) the network equations have no solution at the held state or
///     within `nose_probe_s` along its derivatives;
///  3. frequency collapse: an island's centre-of-inertia frequency lies outside
///     [f_min_hz, f_max_hz];
///  4. solver failure: `solver_failed` and none of the above (or a non-finite state).
/// The first event is kept in `d.event`; later calls return its kind and do nothing else.
/// @param[in] v_bus bus voltages of `sys` now (n_bus, p.u.), e.g. the plant's measurement.
/// @param[in] t_s simulation time of the state, s.
/// @param[in] solver_failed whether the step that led here failed (state held).
/// @param[in] stats the solver's counters now (differences to the previous call are reported).
/// @return the kind of the kept event (none while nothing happened).
/// @note noexcept, allocation-free.
inline CollapseKind check_collapse(const CollapseModel& m, CollapseData& d, const DaeSystem& sys,
                                   const DaeSystem::VecC& v_bus, double t_s, bool solver_failed,
                                   const TrapStats& stats) noexcept {
  GRIDSHIELD_ASSERT(is_compatible(m, d, sys));
  GRIDSHIELD_ASSERT(v_bus.size() == m.n_bus);
  if (d.event.kind != CollapseKind::none) return d.event.kind;
  const CollapseLimits& L = m.limits;
  if (d.topology != sys.topology_version()) detail::collapse_islands(sys, d);
  const auto& x = sys.x();
  const auto& units = sys.units();
  bool non_finite = false;
  // centres of inertia per island
  for (const Index u : m.unit_bus) {
    const auto r = static_cast<std::size_t>(d.island[static_cast<std::size_t>(u)]);
    d.w_sum[r] = d.w_delta[r] = d.w_dw[r] = 0.0;
    d.n_in[r] = 0;
  }
  double all_w = 0.0, all_wdw = 0.0;
  for (Index k = 0; k < m.n_units; ++k) {
    const Unit& un = units[static_cast<std::size_t>(k)];
    if (!un.in_service) continue;
    const double delta = x[un.off], dw = x[un.off + 1];
    non_finite |= !std::isfinite(delta) || !std::isfinite(dw);
    const auto r = static_cast<std::size_t>(
        d.island[static_cast<std::size_t>(m.unit_bus[static_cast<std::size_t>(k)])]);
    const double w = un.h_s * un.mbase_mva;
    d.w_sum[r] += w;
    d.w_delta[r] += w * delta;
    d.w_dw[r] += w * dw;
    ++d.n_in[r];
    all_w += w;
    all_wdw += w * dw;
  }
  const double f_coi = m.f0_hz * (1.0 + (all_w > 0.0 ? all_wdw / all_w : 0.0));
  // 1. rotor angles
  constexpr double kDeg = 180.0 / std::numbers::pi;
  CollapseEvent ev;
  std::array<double, kCollapseMaxNamed> keys{};
  double max_angle = 0.0;
  for (Index k = 0; k < m.n_units; ++k) {
    const Unit& un = units[static_cast<std::size_t>(k)];
    if (!un.in_service) continue;
    const auto r = static_cast<std::size_t>(
        d.island[static_cast<std::size_t>(m.unit_bus[static_cast<std::size_t>(k)])]);
    if (d.n_in[r] < 2 || !(d.w_sum[r] > 0.0)) continue;
    const double rel_deg = (x[un.off] - d.w_delta[r] / d.w_sum[r]) * kDeg;
    max_angle = std::max(max_angle, std::abs(rel_deg));
    if (std::abs(rel_deg) > L.angle_limit_deg)
      detail::collapse_push(ev, k, std::abs(rel_deg), rel_deg, keys);
  }
  if (ev.n_total > 0) {
    ev.kind = CollapseKind::loss_of_synchronism;
    ev.limit = L.angle_limit_deg;
  }
  // 2. voltages: envelope timers (always updated, so holds run while nothing else fires)
  const auto& alive = sys.bus_alive();
  double v_min = std::numeric_limits<double>::infinity();
  Index v_min_bus = -1;
  int fired_tier = -1;
  for (Index i = 0; i < m.n_bus; ++i) {
    auto& since = d.below_since[static_cast<std::size_t>(i)];
    if (!alive[static_cast<std::size_t>(i)]) {
      since.fill(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    const double vm = std::abs(v_bus[i]);
    if (!std::isfinite(vm)) {
      non_finite = true;
      continue;
    }
    if (vm < v_min) {
      v_min = vm;
      v_min_bus = i;
    }
    for (int k = 0; k < kCollapseVoltageTiers; ++k) {
      double& s = since[static_cast<std::size_t>(k)];
      if (vm < L.v_tiers[static_cast<std::size_t>(k)].v_pu) {
        if (std::isnan(s)) s = t_s;
        if (t_s - s >= L.v_tiers[static_cast<std::size_t>(k)].hold_s - 1e-9 &&
            (fired_tier < 0 || k < fired_tier))
          fired_tier = k;
      } else {
        s = std::numeric_limits<double>::quiet_NaN();
      }
    }
  }
  if (ev.kind == CollapseKind::none && fired_tier >= 0) {
    const VoltageTier& tier = L.v_tiers[static_cast<std::size_t>(fired_tier)];
    ev.kind = CollapseKind::voltage_collapse;
    ev.limit = tier.v_pu;
    ev.hold_s = tier.hold_s;
    ev.since_s = t_s;
    for (Index i = 0; i < m.n_bus; ++i) {
      const double s =
          d.below_since[static_cast<std::size_t>(i)][static_cast<std::size_t>(fired_tier)];
      if (std::isnan(s) || t_s - s < tier.hold_s - 1e-9) continue;
      const double vm = std::abs(v_bus[i]);
      detail::collapse_push(ev, i, -vm, vm, keys);
      ev.since_s = std::min(ev.since_s, s);
    }
  }
  if (ev.kind == CollapseKind::none && solver_failed && v_min < L.v_sag_pu) {
    ev.kind = CollapseKind::voltage_collapse;
    ev.limit = L.v_sag_pu;
    ev.sag_at_failure = true;
    ev.since_s = t_s;
    const std::size_t last = kCollapseVoltageTiers - 1;
    for (Index i = 0; i < m.n_bus; ++i) {
      if (!alive[static_cast<std::size_t>(i)]) continue;
      const double vm = std::abs(v_bus[i]);
      if (!(vm < L.v_sag_pu)) continue;
      detail::collapse_push(ev, i, -vm, vm, keys);
      const double s = d.below_since[static_cast<std::size_t>(i)][last];
      if (!std::isnan(s)) ev.since_s = std::min(ev.since_s, s);
    }
  }
  // ... or, with nonlinear loads, the network equations have no solution at the held state
  if (ev.kind == CollapseKind::none && solver_failed && sys.n_loads() > 0) {
    // the held state, then a little along its derivatives (where the failed step was heading)
    sys.eval_f(x, sys.y(), d.f, d.inj);
    bool lost = false;
    double at_s = 0.0;
    for (const double frac : {0.0, 0.25, 0.5, 1.0}) {
      at_s = frac * L.nose_probe_s;
      d.x_try = x + at_s * d.f;
      d.y_try = sys.y();
      if (!d.x_try.allFinite() || !sys.solve_algebraic(d.x_try, d.y_try)) {
        lost = d.x_try.allFinite();
        break;
      }
    }
    if (lost) {
      ev.kind = CollapseKind::voltage_collapse;
      ev.limit = L.v_sag_pu;
      ev.no_network_solution = true;
      ev.nose_after_s = at_s;
      ev.since_s = t_s;
      const auto& model = sys.model();
      for (Index l = 0; l < model.n_loads(); ++l) {
        const Index i = model.load_bus[static_cast<std::size_t>(l)];
        if (!alive[static_cast<std::size_t>(i)]) continue;
        const double vm = std::abs(v_bus[i]);
        if (std::isfinite(vm)) detail::collapse_push(ev, i, -vm, vm, keys);
      }
    }
  }
  // 3. island frequencies
  if (ev.kind == CollapseKind::none) {
    for (Index k = 0; k < m.n_units && ev.kind == CollapseKind::none; ++k) {
      const Unit& un = units[static_cast<std::size_t>(k)];
      if (!un.in_service) continue;
      const auto r = static_cast<std::size_t>(
          d.island[static_cast<std::size_t>(m.unit_bus[static_cast<std::size_t>(k)])]);
      if (!(d.w_sum[r] > 0.0)) continue;
      const double f = m.f0_hz * (1.0 + d.w_dw[r] / d.w_sum[r]);
      if (f >= L.f_min_hz && f <= L.f_max_hz) continue;
      ev.kind = CollapseKind::frequency_collapse;
      ev.limit = f < L.f_min_hz ? L.f_min_hz : L.f_max_hz;
      for (Index j = 0; j < m.n_units; ++j) {  // the island's units, heaviest first
        const Unit& uj = units[static_cast<std::size_t>(j)];
        if (!uj.in_service ||
            static_cast<std::size_t>(
                d.island[static_cast<std::size_t>(m.unit_bus[static_cast<std::size_t>(j)])]) != r)
          continue;
        detail::collapse_push(ev, j, uj.h_s * uj.mbase_mva, f, keys);
      }
    }
  }
  // 4. a failure the state does not explain
  if (ev.kind == CollapseKind::none && (solver_failed || non_finite))
    ev.kind = CollapseKind::solver_failure;
  const long it_step = d.have_stats ? stats.iterations - d.last_stats.iterations : 0;
  const long fail_step = d.have_stats ? stats.failures - d.last_stats.failures : 0;
  d.last_stats = stats;
  d.have_stats = true;
  d.last_max_angle_deg = max_angle;
  d.last_min_v_pu = v_min;
  d.last_min_v_bus = v_min_bus;
  d.last_f_coi_hz = f_coi;
  if (ev.kind == CollapseKind::none) return CollapseKind::none;
  ev.t_s = t_s;
  if (ev.kind != CollapseKind::voltage_collapse) ev.since_s = t_s;
  ev.solver_failed = solver_failed;
  ev.non_finite = non_finite;
  ev.max_angle_deg = max_angle;
  ev.min_v_pu = v_min;
  ev.min_v_bus = v_min_bus;
  ev.f_coi_hz = f_coi;
  ev.stats = stats;
  ev.iterations_step = it_step;
  ev.failures_step = fail_step;
  if (solver_failed) {  // how far the held state is from the network equations
    sys.eval_f(x, sys.y(), d.f, d.inj);
    sys.eval_g(sys.y(), d.inj, d.g);
    ev.residual_pu = d.g.size() > 0 ? d.g.cwiseAbs().maxCoeff() : 0.0;
  }
  d.event = ev;
  return ev.kind;
}

/// @brief As above, computing the bus voltages from `sys` into `d.v_bus`.
/// @note noexcept, allocation-free.
inline CollapseKind check_collapse(const CollapseModel& m, CollapseData& d, const DaeSystem& sys,
                                   double t_s, bool solver_failed,
                                   const TrapStats& stats) noexcept {
  if (d.event.kind != CollapseKind::none) return d.event.kind;
  sys.bus_voltages(sys.y(), d.v_bus);
  return check_collapse(m, d, sys, d.v_bus, t_s, solver_failed, stats);
}

/// @brief One line for programs and logs, e.g. "loss of synchronism at t = 1.60 s: unit 86/1
/// (bus/id) beyond 180 deg of the centre of inertia (213.8 deg)". Allocates: not for the hot
/// path. "no collapse" while nothing happened.
inline std::string describe(const CollapseModel& m, const CollapseEvent& ev) {
  auto num = [](const char* fmt, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, fmt, v);
    return std::string(buf);
  };
  auto unit = [&](Index k) {
    return std::to_string(m.unit_bus_number[static_cast<std::size_t>(k)]) + "/" +
           m.unit_id[static_cast<std::size_t>(k)];
  };
  auto bus = [&](Index i) { return std::to_string(m.bus_number[static_cast<std::size_t>(i)]); };
  auto more = [&]() {
    return ev.n_total > ev.n_named ? " and " + std::to_string(ev.n_total - ev.n_named) + " more"
                                   : std::string();
  };
  const std::string at = " at t = " + num("%.2f", ev.t_s) + " s: ";
  const std::string failed = ev.solver_failed ? " (the solver also failed at this step)" : "";
  std::string s;
  switch (ev.kind) {
    case CollapseKind::none:
      return "no collapse";
    case CollapseKind::loss_of_synchronism: {
      s = "loss of synchronism" + at + (ev.n_total > 1 ? "units " : "unit ");
      std::string deg;
      for (int k = 0; k < ev.n_named; ++k) {
        s += (k ? ", " : "") + unit(ev.element[static_cast<std::size_t>(k)]);
        deg += (k ? ", " : "") + num("%.1f", ev.value[static_cast<std::size_t>(k)]);
      }
      return s + more() + " (bus/id) beyond " + num("%.0f", ev.limit) +
             " deg of the centre of inertia (" + deg + " deg)" + failed;
    }
    case CollapseKind::voltage_collapse: {
      if (ev.no_network_solution) {
        s = "voltage collapse" + at + "the network equations have no solution " +
            (ev.nose_after_s > 0.0
                 ? num("%.4f", ev.nose_after_s) + " s along the held state's derivatives"
                 : std::string("at the held state")) +
            " (the loads' demand is past the nose of the PV curve) when the solver failed; "
            "lowest voltages at load " +
            (ev.n_total > 1 ? "buses " : "bus ");
        for (int k = 0; k < ev.n_named; ++k)
          s += (k ? ", " : "") + bus(ev.element[static_cast<std::size_t>(k)]) + " (" +
               num("%.3f", ev.value[static_cast<std::size_t>(k)]) + " p.u.)";
        return s + more();
      }
      s = "voltage collapse" + at + (ev.n_total > 1 ? "buses " : "bus ");
      for (int k = 0; k < ev.n_named; ++k)
        s += (k ? ", " : "") + bus(ev.element[static_cast<std::size_t>(k)]) + " (" +
             num("%.3f", ev.value[static_cast<std::size_t>(k)]) + " p.u.)";
      s += more() + " below " + num("%.2f", ev.limit) + " p.u.";
      if (!ev.sag_at_failure)
        s += " for " + num("%.2f", ev.t_s - ev.since_s) +
             " s (since t = " + num("%.2f", ev.since_s) + " s; envelope hold " +
             num("%.2f", ev.hold_s) + " s)";
      else
        s += " when the solver failed";
      return s + (ev.sag_at_failure ? "" : failed);
    }
    case CollapseKind::frequency_collapse: {
      const double f = ev.n_named > 0 ? ev.value[0] : ev.f_coi_hz;
      s = "frequency collapse" + at + "f_coi = " + num("%.3f", f) + " Hz " +
          (f < ev.limit ? "below " : "above ") + num("%.1f", ev.limit) + " Hz in the island of ";
      if (ev.n_total == m.n_units) {
        s += "all " + std::to_string(ev.n_total) + " units";
      } else {
        s += "units ";
        for (int k = 0; k < ev.n_named; ++k)
          s += (k ? ", " : "") + unit(ev.element[static_cast<std::size_t>(k)]);
        s += more() + " (bus/id)";
      }
      return s + failed;
    }
    case CollapseKind::solver_failure: {
      s = "solver failure" + at;
      s += ev.non_finite ? "the state is not finite; " : "no collapse criterion holds (";
      if (!ev.non_finite)
        s += "largest angle from the centre of inertia " + num("%.1f", ev.max_angle_deg) +
             " deg, lowest voltage " + num("%.3f", ev.min_v_pu) + " p.u. at bus " +
             (ev.min_v_bus >= 0 ? bus(ev.min_v_bus) : std::string("-")) + ", f_coi " +
             num("%.3f", ev.f_coi_hz) + " Hz); ";
      s += "Newton did not converge: " + std::to_string(ev.iterations_step) + " iterations and " +
           std::to_string(ev.failures_step) + " failed steps since the previous call (" +
           std::to_string(ev.stats.iterations) + " iterations, " +
           std::to_string(ev.stats.refreshes) + " Jacobian refreshes, " +
           std::to_string(ev.stats.failures) + " failures in all); network residual at the " +
           "held state " + num("%.2e", ev.residual_pu) + " p.u.";
      return s;
    }
  }
  return "unknown";
}

/// @brief The monitor as one object: a CollapseModel and its CollapseData.
class CollapseMonitor {
 public:
  CollapseMonitor() = default;
  /// @brief Sized from `sys` (the DAE it will watch; it must outlive no call: the DAE is passed
  /// to every step).
  /// @throws ConfigError when `limits` is invalid.
  explicit CollapseMonitor(const DaeSystem& sys, const CollapseLimits& limits = {})
      : model_(sys, limits), data_(model_) {}

  /// @brief check_collapse with the caller's bus voltages (n_bus, p.u.).
  /// @note noexcept, allocation-free.
  CollapseKind step(const DaeSystem& sys, const DaeSystem::VecC& v_bus, double t_s,
                    bool solver_failed, const TrapStats& stats) noexcept {
    return check_collapse(model_, data_, sys, v_bus, t_s, solver_failed, stats);
  }
  /// @brief check_collapse computing the bus voltages itself.
  /// @note noexcept, allocation-free.
  CollapseKind step(const DaeSystem& sys, double t_s, bool solver_failed,
                    const TrapStats& stats) noexcept {
    return check_collapse(model_, data_, sys, t_s, solver_failed, stats);
  }

  [[nodiscard]] bool collapsed() const noexcept { return data_.event.kind != CollapseKind::none; }
  [[nodiscard]] const CollapseEvent& event() const noexcept { return data_.event; }
  /// One line (allocates), see describe().
  [[nodiscard]] std::string describe() const { return dynamics::describe(model_, data_.event); }
  /// Forget the event and the timers (new run).
  void reset() noexcept { data_.reset(); }
  [[nodiscard]] const CollapseModel& model() const noexcept { return model_; }
  [[nodiscard]] const CollapseData& data() const noexcept { return data_; }

 private:
  CollapseModel model_;
  CollapseData data_;
};

}  // namespace gridshield::power::dynamics
