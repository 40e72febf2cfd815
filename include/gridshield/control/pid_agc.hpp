// SPDX-License-Identifier: MIT
// control::PidAgc: the deterministic per-area PID/AGC fallback of docs/controllers.md#pid-fallback.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/observation_layout.hpp"

namespace gridshield::control {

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
  Index ace_offset = 0;    ///< observation index of ACE of area 0 (MW), areas consecutive
  Index p_gen_offset = 0;  ///< observation index of P_gen of unit 0 (MW), units consecutive
  // derived by make_pid_agc_model
  VecX participation;        ///< α_i = S_i / Σ_{j in area(i)} S_j (n); Σ over an area = 1
  VecX integral_limit_mw_s;  ///< anti-windup bound on |∫ACE_a dt| (n_areas), MW·s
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
  return m;
}

/// @brief Workspace of the PID/AGC (the Data): integrators and previous values.
struct PidAgcData {
  VecX integral_mw_s;  ///< ∫ACE_a dt per area (n_areas), MW·s
  VecX prev_ace_mw;    ///< ACE at the previous act (n_areas), MW
  VecX demand_mw;      ///< area regulation demand ΔP_a of the last act (n_areas), MW
  VecX base_mw;        ///< dispatch the regulation is added to (n), MW
  VecX prev_out_mw;    ///< the last applied (or output) setpoints (n), MW
  bool started = false;
  PidAgcData() = default;
  explicit PidAgcData(const PidAgcModel& m)
      : integral_mw_s(VecX::Zero(m.n_areas)),
        prev_ace_mw(VecX::Zero(m.n_areas)),
        demand_mw(VecX::Zero(m.n_areas)),
        base_mw(VecX::Zero(m.p_min_mw.size())),
        prev_out_mw(VecX::Zero(m.p_min_mw.size())) {}
};

/// @brief True when `d` was made for `m` (sizes agree).
inline bool is_compatible(const PidAgcModel& m, const PidAgcData& d) noexcept {
  return d.integral_mw_s.size() == m.n_areas && d.prev_ace_mw.size() == m.n_areas &&
         d.base_mw.size() == m.p_min_mw.size() && d.prev_out_mw.size() == m.p_min_mw.size() &&
         m.participation.size() == m.p_min_mw.size();
}

/// @brief One PID/AGC step: setpoints (MW, n) into `out` from the observation.
///
/// Per area a, with ACE_a read at `ace_offset + a` (sign of docs/observation.md#ace: positive =
/// over-generation):
///   I_a ← clamp(I_a + ACE_a dt, ±integral_limit_a)          (rectangle rule, anti-windup)
///   D_a = (ACE_a − ACE_a,prev)/dt   (0 on the first step after reset: no derivative kick)
///   ΔP_a = −(kp ACE_a + ki I_a + kd D_a)                      (MW)
/// and for unit i of area a: out_i = clamp(clamp(base_i + α_i ΔP_a, Pmin_i, Pmax_i),
/// prev_i ± ramp). `base` is P_gen of the first observation after reset (read at
/// `p_gen_offset`); `prev` is the last applied setpoint (see `pid_agc_applied`), or the last
/// output. Deterministic: the same data and observation give the same output.
/// @return invalid_observation (out = previous setpoints, state untouched) when the
///         observation is too short or an ACE/P_gen entry is non-finite.
/// @note noexcept, allocation-free.
inline ActStatus pid_agc_act(const PidAgcModel& m, PidAgcData& d, const Eigen::Ref<const VecX>& obs,
                             Eigen::Ref<VecX> out) noexcept {
  const Index n = m.p_min_mw.size();
  if (out.size() != n || obs.size() < std::max(m.ace_offset + m.n_areas, m.p_gen_offset + n) ||
      !obs.segment(m.ace_offset, m.n_areas).allFinite() ||
      !obs.segment(m.p_gen_offset, n).allFinite()) {
    if (out.size() == n && d.started) out = d.prev_out_mw;
    return ActStatus::invalid_observation;
  }
  if (!d.started) {
    d.base_mw = obs.segment(m.p_gen_offset, n);
    d.prev_out_mw = d.base_mw;
    d.prev_ace_mw = obs.segment(m.ace_offset, m.n_areas);
    d.integral_mw_s.setZero();
  }
  for (Index a = 0; a < m.n_areas; ++a) {
    const double ace = obs[m.ace_offset + a];
    const double lim = m.integral_limit_mw_s[a];
    d.integral_mw_s[a] = std::clamp(d.integral_mw_s[a] + ace * m.dt_s, -lim, lim);
    const double deriv = d.started ? (ace - d.prev_ace_mw[a]) / m.dt_s : 0.0;
    d.demand_mw[a] = -(m.kp * ace + m.ki * d.integral_mw_s[a] + m.kd * deriv);
    d.prev_ace_mw[a] = ace;
  }
  d.started = true;
  for (Index i = 0; i < n; ++i) {
    const Index a = m.unit_area[static_cast<std::size_t>(i)];
    double v = d.base_mw[i] + m.participation[i] * d.demand_mw[a];
    v = std::clamp(v, m.p_min_mw[i], m.p_max_mw[i]);
    v = std::clamp(v, d.prev_out_mw[i] - m.ramp_mw_per_step, d.prev_out_mw[i] + m.ramp_mw_per_step);
    out[i] = v;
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

/// @brief PidAgcModel of a plant shaped like power::Npcc140Plant (observation of
/// docs/observation.md#layout):
/// `unit_area()`, `unit_rating_mva()`, `p_min_mw()`, `p_max_mw()`, `ramp_mw_per_step()`,
/// `config().control_period_s`, `P::kBuses/kBranches/kUnits/kAreas`. Observation offsets from
/// power::observation_layout (NPCC: ACE at 702, P_gen at 514).
template <class P>
PidAgcModel pid_agc_model_from_plant(const P& plant, double kp = 0.5, double ki = 0.1,
                                     double kd = 0.05) {
  PidAgcModel m;
  m.unit_area.assign(plant.unit_area().begin(), plant.unit_area().end());
  m.rating_mva = plant.unit_rating_mva();
  m.p_min_mw = plant.p_min_mw();
  m.p_max_mw = plant.p_max_mw();
  m.ramp_mw_per_step = plant.ramp_mw_per_step();
  m.kp = kp;
  m.ki = ki;
  m.kd = kd;
  m.dt_s = plant.config().control_period_s;
  m.n_areas = P::kAreas;
  constexpr auto layout = power::observation_layout(P::kBuses, P::kBranches, P::kUnits, P::kAreas);
  m.p_gen_offset = layout.p_gen;
  m.ace_offset = layout.ace;
  return make_pid_agc_model(std::move(m));
}

}  // namespace gridshield::control
