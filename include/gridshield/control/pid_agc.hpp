// SPDX-License-Identifier: MIT
// control::PidAgc: the deterministic per-area AGC fallback of docs/controllers.md#pid-fallback,
// with its two presets (control::AgcConfig): the paper's PID on raw ACE (position form) and AGC
// as practised (filtered ACE, PI in incremental form, optional deadband, AGC cycle, frequency
// bias of the caller's choice; docs/controllers.md#agc).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/observation_layout.hpp"

namespace gridshield::control {

/// How the regulation demand becomes setpoints (docs/controllers.md#agc).
enum class AgcLaw : std::uint8_t {
  /// out = base + α ΔP with ΔP = −(kp e + ki ∫e + kd ė): the paper's PID; `base` is the
  /// dispatch at the first act after reset, the integral clamped (anti-windup by bound).
  position,
  /// out = last applied + α' Δ(ΔP), the velocity form of the same PI(D) law: bumpless by
  /// construction (it continues from whatever the plant holds, e.g. a policy's action), and
  /// what cannot be realised because a unit sits at a capacity or ramp limit is dropped, not
  /// stored (anti-windup); α' renormalises the participation over units with headroom.
  incremental,
};

/// @brief Constants of the PID/AGC fallback (the Model). Built from plain data; see
/// `make_pid_agc_model` for validation and the derived participation factors.
struct PidAgcModel {
  std::vector<Index> unit_area;     ///< area (0..n_areas−1) of each unit (n)
  VecX rating_mva;                  ///< ratings for participation (n), > 0
  VecX p_min_mw, p_max_mw;          ///< capacity limits (n), MW
  double ramp_mw_per_step = 300.0;  ///< |Δ setpoint| per control step, MW
  double kp = 0.5;                  ///< proportional gain, MW/MW
  double ki = 0.1;                  ///< integral gain, 1/s (on ∫ACE dt, MW·s)
  double kd = 0.05;                 ///< derivative gain, s (on dACE/dt, MW/s)
  double dt_s = 0.1;                ///< control period, s
  Index n_areas = 1;
  Index ace_offset = 0;           ///< observation index of ACE of area 0 (MW), areas consecutive
  Index p_gen_offset = 0;         ///< observation index of P_gen of unit 0 (MW), units consecutive
  AgcLaw law = AgcLaw::position;  ///< see AgcLaw
  double filter_s = 0.0;          ///< ACE filter time constant T_f, s (0 = raw ACE)
  double deadband_mw = 0.0;       ///< soft deadband on the filtered ACE, MW (0 = none)
  int cycle_steps = 1;            ///< the AGC acts every N control steps and holds between
  /// Re-biasing of the observed ACE (n_areas; empty = use it as observed):
  /// e_a = ACE_a + rebias_a (f_coi − f0_hz), rebias_a = 10 (B_plant − B_a) for a bias B_a of
  /// the caller's choice (NERC sign, MW/0.1 Hz; docs/controllers.md#agc).
  VecX rebias_mw_per_hz;
  Index f_offset = -1;  ///< observation index of f_coi (Hz); needed when rebias is set
  double f0_hz = 60.0;
  // derived by make_pid_agc_model
  VecX participation;        ///< α_i = S_i / Σ_{j in area(i)} S_j (n); Σ over an area = 1
  VecX integral_limit_mw_s;  ///< anti-windup bound on |∫ACE_a dt| (n_areas), MW·s
  double filter_gain = 1.0;  ///< α = 1 − exp(−N dt / T_f) (1 when T_f = 0)
};

/// @brief Validates `m` and fills its participation factors and anti-windup bounds.
///
/// The anti-windup bound is |∫ACE_a| ≤ Σ_{i in a}(Pmax_i − Pmin_i) / ki: the integral term
/// alone can then at most sweep the area's whole capacity range.
/// @throws ConfigError naming the field: sizes, non-finite values, ratings ≤ 0, Pmin > Pmax,
///         an area index out of range, an area without units, gains < 0, dt ≤ 0.
inline PidAgcModel make_pid_agc_model(PidAgcModel m) {
  const Index n = static_cast<Index>(m.unit_area.size());
  auto fail = [](const std::string& what) { throw ConfigError("PidAgcModel." + what); };
  if (n == 0) fail("unit_area is empty");
  if (m.rating_mva.size() != n || m.p_min_mw.size() != n || m.p_max_mw.size() != n)
    fail("rating_mva, p_min_mw and p_max_mw must have " + std::to_string(n) +
         " entries (one per unit)");
  if (!m.rating_mva.allFinite() || !m.p_min_mw.allFinite() || !m.p_max_mw.allFinite())
    fail("rating_mva / p_min_mw / p_max_mw has a non-finite entry");
  if (m.n_areas < 1) fail("n_areas must be >= 1");
  if (!(m.kp >= 0 && m.ki >= 0 && m.kd >= 0 && std::isfinite(m.kp + m.ki + m.kd)))
    fail("kp, ki, kd must be finite and >= 0");
  if (!(m.dt_s > 0)) fail("dt_s must be > 0");
  if (!(m.ramp_mw_per_step > 0)) fail("ramp_mw_per_step must be > 0");
  if (m.ace_offset < 0 || m.p_gen_offset < 0) fail("observation offsets must be >= 0");
  if (!(m.filter_s >= 0 && std::isfinite(m.filter_s))) fail("filter_s must be finite and >= 0");
  if (!(m.deadband_mw >= 0 && std::isfinite(m.deadband_mw)))
    fail("deadband_mw must be finite and >= 0");
  if (m.cycle_steps < 1) fail("cycle_steps must be >= 1");
  if (m.rebias_mw_per_hz.size() != 0) {
    if (m.rebias_mw_per_hz.size() != m.n_areas)
      fail("rebias_mw_per_hz must be empty or have n_areas = " + std::to_string(m.n_areas) +
           " entries");
    if (!m.rebias_mw_per_hz.allFinite()) fail("rebias_mw_per_hz has a non-finite entry");
    if (m.f_offset < 0) fail("f_offset must be set (>= 0) when rebias_mw_per_hz is");
    if (!(m.f0_hz > 0)) fail("f0_hz must be > 0");
  }
  VecX area_s = VecX::Zero(m.n_areas), area_span = VecX::Zero(m.n_areas);
  for (Index i = 0; i < n; ++i) {
    const Index a = m.unit_area[static_cast<std::size_t>(i)];
    if (a < 0 || a >= m.n_areas)
      fail("unit_area[" + std::to_string(i) + "] = " + std::to_string(a) + " is out of range");
    if (!(m.rating_mva[i] > 0)) fail("rating_mva[" + std::to_string(i) + "] must be > 0");
    if (m.p_min_mw[i] > m.p_max_mw[i]) fail("p_min_mw[" + std::to_string(i) + "] exceeds p_max_mw");
    area_s[a] += m.rating_mva[i];
    area_span[a] += m.p_max_mw[i] - m.p_min_mw[i];
  }
  for (Index a = 0; a < m.n_areas; ++a)
    if (!(area_s[a] > 0)) fail("area " + std::to_string(a) + " has no units");
  m.participation.resize(n);
  for (Index i = 0; i < n; ++i)
    m.participation[i] = m.rating_mva[i] / area_s[m.unit_area[static_cast<std::size_t>(i)]];
  m.integral_limit_mw_s.resize(m.n_areas);
  for (Index a = 0; a < m.n_areas; ++a)
    m.integral_limit_mw_s[a] = m.ki > 0 ? area_span[a] / m.ki : 0.0;
  m.filter_gain = m.filter_s > 0 ? 1.0 - std::exp(-m.cycle_steps * m.dt_s / m.filter_s) : 1.0;
  return m;
}

/// @brief Workspace of the PID/AGC (the Data): integrators and previous values.
struct PidAgcData {
  VecX integral_mw_s;  ///< ∫ACE_a dt per area (n_areas), MW·s
  VecX prev_ace_mw;    ///< ACE at the previous act (n_areas), MW
  VecX demand_mw;      ///< area regulation demand ΔP_a of the last act (n_areas), MW
  VecX base_mw;        ///< dispatch the regulation is added to (n), MW
  VecX prev_out_mw;    ///< the last applied (or output) setpoints (n), MW
  VecX filtered_mw;    ///< filtered ACE per area (n_areas), MW
  VecX input_mw;       ///< filtered ACE after the deadband: e_k, e_{k−1}, e_{k−2} (3 n_areas)
  long cycle = 0;      ///< acts since reset
  bool started = false;
  PidAgcData() = default;
  explicit PidAgcData(const PidAgcModel& m)
      : integral_mw_s(VecX::Zero(m.n_areas)),
        prev_ace_mw(VecX::Zero(m.n_areas)),
        demand_mw(VecX::Zero(m.n_areas)),
        base_mw(VecX::Zero(m.p_min_mw.size())),
        prev_out_mw(VecX::Zero(m.p_min_mw.size())),
        filtered_mw(VecX::Zero(m.n_areas)),
        input_mw(VecX::Zero(3 * m.n_areas)) {}
};

/// @brief True when `d` was made for `m` (sizes agree).
inline bool is_compatible(const PidAgcModel& m, const PidAgcData& d) noexcept {
  return d.integral_mw_s.size() == m.n_areas && d.prev_ace_mw.size() == m.n_areas &&
         d.base_mw.size() == m.p_min_mw.size() && d.prev_out_mw.size() == m.p_min_mw.size() &&
         m.participation.size() == m.p_min_mw.size() && d.filtered_mw.size() == m.n_areas &&
         d.input_mw.size() == 3 * m.n_areas;
}

namespace detail {
/// The regulated error of area a: observed ACE, re-biased when the model asks for it.
inline double agc_error(const PidAgcModel& m, const Eigen::Ref<const VecX>& obs, Index a) noexcept {
  double e = obs[m.ace_offset + a];
  if (m.rebias_mw_per_hz.size() != 0) e += m.rebias_mw_per_hz[a] * (obs[m.f_offset] - m.f0_hz);
  return e;
}
/// out_i = clamp(clamp(prev_i + α'_i δ_a, Pmin_i, Pmax_i), prev_i ± ramp), α' = α renormalised
/// over the units of area a that can still move in the sign of δ_a (`share_sum`: n_areas
/// scratch). What no unit can take is dropped: the incremental law's anti-windup, and how the
/// MPC (npcc/mpc.hpp) hands its area levels to the units.
inline void distribute_increment(const PidAgcModel& m, const Eigen::Ref<const VecX>& prev,
                                 const Eigen::Ref<const VecX>& delta, Eigen::Ref<VecX> share_sum,
                                 Eigen::Ref<VecX> out) noexcept {
  const Index n = prev.size();
  auto room = [&](Index i, double dl) {
    return dl >= 0 ? prev[i] < m.p_max_mw[i] : prev[i] > m.p_min_mw[i];
  };
  share_sum.setZero();
  for (Index i = 0; i < n; ++i) {
    const Index a = m.unit_area[static_cast<std::size_t>(i)];
    if (room(i, delta[a])) share_sum[a] += m.participation[i];
  }
  for (Index i = 0; i < n; ++i) {
    const Index a = m.unit_area[static_cast<std::size_t>(i)];
    const double share =
        room(i, delta[a]) && share_sum[a] > 0 ? m.participation[i] / share_sum[a] : 0.0;
    const double v = std::clamp(prev[i] + share * delta[a], m.p_min_mw[i], m.p_max_mw[i]);
    out[i] = std::clamp(v, prev[i] - m.ramp_mw_per_step, prev[i] + m.ramp_mw_per_step);
  }
}
/// Soft deadband: 0 inside ±db, shifted by db outside (continuous, no jump at the edge).
inline double soft_deadband(double e, double db) noexcept {
  return e > db ? e - db : (e < -db ? e + db : 0.0);
}
}  // namespace detail

/// @brief One AGC step: setpoints (MW, n) into `out` from the observation.
///
/// Per area a, with ACE_a read at `ace_offset + a` (sign of docs/observation.md#ace: positive =
/// over-generation) and re-biased when `rebias_mw_per_hz` is set (detail::agc_error), the AGC
/// acts every `cycle_steps` = N control steps (T = N dt; between them it repeats its last output):
///   ē_a ← ē_a + α (ACE_a − ē_a)         (first-order filter, α = 1 − e^{−T/T_f}; ē = ACE at start)
///   e_a = deadband(ē_a)                  (soft: 0 inside ±deadband_mw)
/// Position law (the paper's PID, `AgcLaw::position`):
///   I_a ← clamp(I_a + e_a T, ±integral_limit_a)          (rectangle rule, anti-windup)
///   D_a = (e_a − e_a,prev)/T   (0 on the first step after reset: no derivative kick)
///   ΔP_a = −(kp e_a + ki I_a + kd D_a)                      (MW)
///   out_i = clamp(clamp(base_i + α_i ΔP_a, Pmin_i, Pmax_i), prev_i ± ramp)
/// with `base` P_gen of the first observation after reset (read at `p_gen_offset`).
/// Incremental law (`AgcLaw::incremental`), the velocity form of the same PI(D):
///   δ_a = −(kp (e_a − e_a,prev) + ki T e_a + kd (e_a − 2 e_a,prev + e_a,prev2)/T)
///   out_i = clamp(clamp(prev_i + α'_i δ_a, Pmin_i, Pmax_i), prev_i ± ramp)
/// where α'_i renormalises α over the area's units that can still move in the sign of δ_a.
/// `prev` is the last applied setpoint (see `pid_agc_applied`), or the last output.
/// Deterministic: the same data and observation give the same output.
/// @return invalid_observation (out = previous setpoints, state untouched) when the
///         observation is too short or an ACE/P_gen (or f_coi, when re-biasing) entry is
///         non-finite.
/// @note noexcept, allocation-free.
inline ActStatus pid_agc_act(const PidAgcModel& m, PidAgcData& d, const Eigen::Ref<const VecX>& obs,
                             Eigen::Ref<VecX> out) noexcept {
  const Index n = m.p_min_mw.size(), na = m.n_areas;
  const bool rebias = m.rebias_mw_per_hz.size() != 0;
  if (out.size() != n || obs.size() < std::max(m.ace_offset + na, m.p_gen_offset + n) ||
      (rebias && (obs.size() <= m.f_offset || !std::isfinite(obs[m.f_offset]))) ||
      !obs.segment(m.ace_offset, na).allFinite() || !obs.segment(m.p_gen_offset, n).allFinite()) {
    if (out.size() == n && d.started) out = d.prev_out_mw;
    return ActStatus::invalid_observation;
  }
  const bool first = !d.started;
  if (first) {
    d.base_mw = obs.segment(m.p_gen_offset, n);
    d.prev_out_mw = d.base_mw;
    d.integral_mw_s.setZero();
    d.cycle = 0;
    for (Index a = 0; a < na; ++a) {
      d.filtered_mw[a] = detail::agc_error(m, obs, a);
      d.prev_ace_mw[a] = detail::soft_deadband(d.filtered_mw[a], m.deadband_mw);
    }
    for (Index j = 0; j < 3; ++j) d.input_mw.segment(j * na, na) = d.prev_ace_mw;
  }
  d.started = true;
  if (d.cycle++ % m.cycle_steps != 0) {  // between AGC cycles: hold
    out = d.prev_out_mw;
    return ActStatus::ok;
  }
  const double t = m.cycle_steps * m.dt_s;
  for (Index a = 0; a < na; ++a) {
    d.filtered_mw[a] += m.filter_gain * (detail::agc_error(m, obs, a) - d.filtered_mw[a]);
    const double e = detail::soft_deadband(d.filtered_mw[a], m.deadband_mw);
    if (m.law == AgcLaw::position) {
      const double lim = m.integral_limit_mw_s[a];
      d.integral_mw_s[a] = std::clamp(d.integral_mw_s[a] + e * t, -lim, lim);
      const double deriv = first ? 0.0 : (e - d.prev_ace_mw[a]) / t;
      d.demand_mw[a] = -(m.kp * e + m.ki * d.integral_mw_s[a] + m.kd * deriv);
    } else {
      const double e1 = d.input_mw[na + a], e2 = d.input_mw[2 * na + a];
      d.demand_mw[a] = -(m.kp * (e - e1) + m.ki * t * e + m.kd * (e - 2.0 * e1 + e2) / t);
      d.input_mw[2 * na + a] = e1;
      d.input_mw[na + a] = e;
    }
    d.prev_ace_mw[a] = e;
  }
  if (m.law == AgcLaw::position) {
    for (Index i = 0; i < n; ++i) {
      const Index a = m.unit_area[static_cast<std::size_t>(i)];
      double v = d.base_mw[i] + m.participation[i] * d.demand_mw[a];
      v = std::clamp(v, m.p_min_mw[i], m.p_max_mw[i]);
      v = std::clamp(v, d.prev_out_mw[i] - m.ramp_mw_per_step,
                     d.prev_out_mw[i] + m.ramp_mw_per_step);
      out[i] = v;
    }
  } else {
    // the incremental law has no integrator: integral_mw_s is the scratch of the shares
    detail::distribute_increment(m, d.prev_out_mw, d.demand_mw, d.integral_mw_s, out);
  }
  d.prev_out_mw = out;
  return ActStatus::ok;
}

/// @brief Tells the PID the setpoints the plant actually received (ramp reference).
inline void pid_agc_applied(const PidAgcModel& m, PidAgcData& d,
                            const Eigen::Ref<const VecX>& applied) noexcept {
  if (applied.size() == m.p_min_mw.size() && applied.allFinite()) d.prev_out_mw = applied;
}

/// @brief The PID/AGC fallback as a policy (FallbackFor any plant with Eigen::VectorXd
/// observations and actions): owns a PidAgcModel and its PidAgcData.
class PidAgc {
 public:
  static constexpr bool is_fallback = true;
  static constexpr const char* name = "pid_agc";

  /// @throws ConfigError as `make_pid_agc_model`.
  explicit PidAgc(PidAgcModel model) : m_(make_pid_agc_model(std::move(model))), d_(m_) {}

  /// @brief See `pid_agc_act`. noexcept, allocation-free.
  ActStatus act(const VecX& obs, VecX& out) noexcept { return pid_agc_act(m_, d_, obs, out); }
  /// @brief Integrators and derivative memory cleared; base dispatch re-read at the next act.
  void reset() noexcept {
    d_.integral_mw_s.setZero();
    d_.prev_ace_mw.setZero();
    d_.demand_mw.setZero();
    d_.filtered_mw.setZero();
    d_.input_mw.setZero();
    d_.cycle = 0;
    d_.started = false;
  }
  /// @brief The shield's hand-over hook: the applied setpoints become the ramp reference.
  void on_applied(const VecX& applied) noexcept { pid_agc_applied(m_, d_, applied); }

  [[nodiscard]] const PidAgcModel& model() const noexcept { return m_; }
  [[nodiscard]] const PidAgcData& data() const noexcept { return d_; }

 private:
  PidAgcModel m_;
  PidAgcData d_;
};

/// @brief How an AGC is set up (docs/controllers.md#agc): law, gains, filter, deadband, cycle
/// and frequency bias. Two presets: `paper()` (the source paper's PID on raw ACE, kept for the
/// reproduction; it takes damping away on the NPCC plant, so it opts out of certification) and
/// the default-constructed one, AGC as practised (filtered ACE, PI in incremental form, no
/// derivative). The NPCC builders replace the default's gains by the tuned ones of the plant's
/// variant (npcc/tuned_agc.hpp).
struct AgcConfig {
  std::string preset = "practised";  ///< a label for reports
  AgcLaw law = AgcLaw::incremental;
  double kp = 0.1;           ///< MW/MW on the filtered ACE
  double ki = 0.05;          ///< 1/s on its integral
  double kd = 0.0;           ///< s on its rate
  double filter_s = 2.0;     ///< ACE filter time constant T_f, s (0 = raw)
  double deadband_mw = 0.0;  ///< soft deadband on the filtered ACE, MW
  int cycle_steps = 1;       ///< act every N control steps
  /// Frequency bias B_a the AGC regulates with (NERC sign: negative, MW/0.1 Hz), one per area;
  /// empty = the ACE as the plant observes it (the plant's own bias). The NPCC builders fill
  /// the areas' frequency response characteristic here (npcc/frequency_bias.hpp).
  VecX bias_mw_per_0p1hz;
  /// The NPCC builders certify the fallback (npcc/certify_fallback.hpp) and throw when it
  /// fails; false opts out, and reports must say so.
  bool certify = true;

  /// The source paper's gains (kp, ki, kd) = (0.5, 0.1, 0.05) on raw ACE every step, position
  /// form, the plant's bias, uncertified.
  static AgcConfig paper() {
    AgcConfig c;
    c.preset = "paper";
    c.law = AgcLaw::position;
    c.kp = 0.5;
    c.ki = 0.1;
    c.kd = 0.05;
    c.filter_s = 0.0;
    c.certify = false;
    return c;
  }
};

/// @brief PidAgcModel of a plant shaped like power::Npcc140Plant (observation of
/// docs/observation.md#layout):
/// `unit_area()`, `unit_rating_mva()`, `p_min_mw()`, `p_max_mw()`, `ramp_mw_per_step()`,
/// `config().control_period_s`, `config().ace_bias_mw_per_0p1hz`,
/// `network().base_freq_hz`, `P::kBuses/kBranches/kUnits/kAreas`. Observation offsets from
/// power::observation_layout (NPCC: f_coi at 280, P_gen at 514, ACE at 702).
/// @throws ConfigError as make_pid_agc_model, or when the bias has the wrong size.
template <class P>
PidAgcModel pid_agc_model_from_plant(const P& plant, const AgcConfig& c) {
  PidAgcModel m;
  m.unit_area.assign(plant.unit_area().begin(), plant.unit_area().end());
  m.rating_mva = plant.unit_rating_mva();
  m.p_min_mw = plant.p_min_mw();
  m.p_max_mw = plant.p_max_mw();
  m.ramp_mw_per_step = plant.ramp_mw_per_step();
  m.kp = c.kp;
  m.ki = c.ki;
  m.kd = c.kd;
  m.law = c.law;
  m.filter_s = c.filter_s;
  m.deadband_mw = c.deadband_mw;
  m.cycle_steps = c.cycle_steps;
  m.dt_s = plant.config().control_period_s;
  m.n_areas = P::kAreas;
  constexpr auto layout = power::observation_layout(P::kBuses, P::kBranches, P::kUnits, P::kAreas);
  m.p_gen_offset = layout.p_gen;
  m.ace_offset = layout.ace;
  if (c.bias_mw_per_0p1hz.size() != 0) {
    if (c.bias_mw_per_0p1hz.size() != P::kAreas)
      throw ConfigError("AgcConfig.bias_mw_per_0p1hz has " +
                        std::to_string(c.bias_mw_per_0p1hz.size()) + " entries, expected " +
                        std::to_string(P::kAreas) + " (one per area)");
    m.rebias_mw_per_hz = 10.0 * (VecX::Constant(P::kAreas, plant.config().ace_bias_mw_per_0p1hz) -
                                 c.bias_mw_per_0p1hz);
    m.f_offset = layout.f_coi;
    m.f0_hz = plant.network().base_freq_hz;
  }
  return make_pid_agc_model(std::move(m));
}

/// @brief The paper's PID (position form) with gains (kp, ki, kd) on the plant's observed ACE.
template <class P>
PidAgcModel pid_agc_model_from_plant(const P& plant, double kp = 0.5, double ki = 0.1,
                                     double kd = 0.05) {
  AgcConfig c = AgcConfig::paper();
  c.kp = kp;
  c.ki = ki;
  c.kd = kd;
  return pid_agc_model_from_plant(plant, c);
}

}  // namespace gridshield::control
