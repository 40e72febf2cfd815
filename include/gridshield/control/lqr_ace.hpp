// SPDX-License-Identifier: MIT
// LQR for AGC with each area's ACE integral in the state (tie-line bias control), its
// (n + m + 1)-state model and LqrAceController (docs/controllers.md#lqr-for-ace).
//
// The LQR of control/lqr.hpp integrates only Σ_a ACE_a = β Δf (lossless network), so it
// restores f_coi but nothing in its cost sees where the power flows: the tie flows stay off
// schedule. Here every area's ACE integral is a state, and the steady state of the closed
// loop (every integrator at rest) has ACE_a = 0 in every area, i.e. Δf = 0 and every net
// interchange on schedule.
//
// Model (n units, m areas, unit_area(i) = area of unit i, u_j = setpoint change of unit j in
// MW, S_i the machine base, K_i = 1/R_i the governor lumped as a droop, w_k = H_k S_k / Σ H S,
// ω̄ = Σ w_k Δω_k; the speed and filter rows are those of make_lqr_plant_model):
//   x = [Δf (Hz), z_1 .. z_m (z_a = ∫ACE_a, MW·s), Δω_1 .. Δω_n (p.u.)]
//   dΔω_i/dt = Σ_j u_j / (2 Σ_k H_k S_k) − (D_i + K_i)/(2 H_i) Δω_i − σ (Δω_i − ω̄)
//   T_f dΔf/dt = f0 ω̄ − Δf
//   dz_a/dt = ACE_a = ΔNI_a − 10 B_a Δf      (ACE positive = over-generation; B_a ≤ 0)
// with the area's net interchange change its units' electrical output change,
//   ΔNI_a = Σ_{j∈a} u_j − Σ_{i∈a} [ (D_i + K_i) S_i Δω_i + 2 H_i S_i dΔω_i/dt ]
// (setpoint change, minus what the units' droop and damping take back, minus what their
// rotors store; the load of the linear model does not change). dΔω_i/dt is the model's own
// swing row, linear in x and u, so each ACE row of [A B] is
//   A_z_a = −10 B_a e_Δf − Σ_{i∈a} [ (D_i + K_i) S_i e_ω_i + 2 H_i S_i A_ω_i ],
//   B_z_a = Σ_{j∈a} e_j − Σ_{i∈a} 2 H_i S_i B_ω_i.
// Substituting the swing row, the primary-response terms cancel and
//   ΔNI_a = Σ_{j∈a} u_j − W_a Σ_j u_j + 2 σ Σ_{i∈a} H_i S_i (Δω_i − ω̄),  W_a = Σ_{i∈a} w_i:
// an area keeps the share of its own setpoint change that its inertia does not absorb, and
// exchanges synchronising power with the others through the coherency term. Summed over the
// areas, Σ_a W_a = 1 and Σ_i H_i S_i (Δω_i − ω̄) = 0, so Σ_a ΔNI_a = 0 (the centre-of-inertia
// balance 2 H_sys S_sys dω̄/dt = Σ u − Σ (D_i + K_i) S_i Δω_i) and Σ_a ACE_a = β Δf with
// β = Σ_a −10 B_a: the sum of the ACE rows is control/lqr.hpp's ∫ΣACE row with no tie-sum
// sensitivity.
//
// All units of one area enter the model through the same column of B, and R = diag(c / S_i),
// so K = R⁻¹BᵀP gives the units of an area gain rows proportional to their ratings: in steady
// state an area's units move by its share in proportion to rating, and an area whose net
// change is zero has every unit back on schedule.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "gridshield/control/lqr.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"

namespace gridshield::control {

/// @brief Inputs of the LQR-for-ACE model (docs/controllers.md#lqr-for-ace).
///
/// Weight defaults (docs/controllers.md#lqr-for-ace gives the measurements): q_f, q_omega and c
/// as control/lqr.hpp. The ACE integral is in MW·s, so its weight is read through the gain it
/// gives: an area's units answer its integral with K_I,a ≈ √(q_ace_int S_a / c) (1/s, S_a the
/// area's rating; the scalar LQR of ż = U_a with cost q z² + (c/S_a) U_a²). q_ace_int = 100
/// gives 0.6 to 0.8 1/s in the large NPCC areas, the order of the tuned AGC's integral gain
/// (0.44 1/s behind a 0.4 s filter). On NPCC it leaves the band modes' damping as in the open
/// loop, and it gives the smallest Σ∫Σ|ACE| over the protocol of the weights that do not
/// deepen the worst nadir (q ≥ 200 do).
struct LqrAceParams {
  /// Per-unit data of the swing and filter rows: f0_hz, h_s, d_pu, s_base_mva, s_rating_mva,
  /// droop_gain_pu, t_filter_s, coherency_rate_per_s (as control/lqr.hpp). Its weights and
  /// bias_mw_per_hz are not read (the fields below replace them); its tie_sum_sensitivity
  /// must be empty (the per-area interchange above is that of a lossless network).
  LqrPlantParams unit;
  std::vector<Index> unit_area;  ///< area (0 .. m − 1) of each unit (n)
  /// Frequency bias B_a of each area, MW/0.1 Hz, NERC sign (≤ 0); its size sets m.
  VecX bias_mw_per_0p1hz;
  double q_f = 100.0;        ///< Q weight of Δf, 1/Hz²
  double q_ace_int = 100.0;  ///< Q weight of each area's ∫ACE, 1/(MW·s)²
  double q_omega = 1.0;      ///< Q weight of each Δω_i, 1/p.u.²
  double r_scale = 1e6;      ///< c in R_ii = c / S_rating,i, MVA/MW²
};

/// @brief ẋ = A x + B u of docs/controllers.md#lqr-for-ace with its LQR weights.
struct LqrAceModel {
  MatX a;  ///< (n+m+1)×(n+m+1)
  MatX b;  ///< (n+m+1)×n, input u = setpoint deltas in MW
  MatX q;  ///< diag(q_f, q_ace_int … (m), q_omega … (n))
  MatX r;  ///< n×n, diag(c / S_rating,i)
  /// t of the scaled state x̃ = diag(t) x the CARE is solved in (lqr_ace): every state as the
  /// momentum it stands for, MW·s — Δf by 2 Σ H S / f0 per Hz, z_a by 1, Δω_i by 2 H_i S_i.
  VecX state_scale;
  Index n_units = 0;
  Index n_areas = 0;
  /// Offsets in x: Δf at 0, ∫ACE_a at 1 + a, Δω_i at omega_offset() + i.
  [[nodiscard]] Index omega_offset() const noexcept { return 1 + n_areas; }
};

namespace detail {
/// Checks unit_area (n entries in [0, m), every area with a unit), naming `who` and the field.
inline void check_unit_area(const std::vector<Index>& unit_area, Index n, Index m,
                            const std::string& who) {
  if (static_cast<Index>(unit_area.size()) != n)
    throw ConfigError(who + ".unit_area has " + std::to_string(unit_area.size()) +
                      " entries, expected " + std::to_string(n));
  std::vector<int> count(static_cast<std::size_t>(m), 0);
  for (std::size_t i = 0; i < unit_area.size(); ++i) {
    const Index a = unit_area[i];
    if (a < 0 || a >= m)
      throw ConfigError(who + ".unit_area[" + std::to_string(i) + "] = " + std::to_string(a) +
                        " is out of range [0, " + std::to_string(m) + ")");
    ++count[static_cast<std::size_t>(a)];
  }
  for (Index a = 0; a < m; ++a)
    if (count[static_cast<std::size_t>(a)] == 0)
      throw ConfigError(who + ".unit_area: area " + std::to_string(a) + " has no units");
}
}  // namespace detail

/// @brief Builds the (n + m + 1)-state model of the file comment and its weights
/// Q = diag(q_f, q_ace_int … , q_omega …), R = diag(c / S_rating,i).
/// @throws ConfigError on mismatched sizes or out-of-range values (naming the field).
inline LqrAceModel make_lqr_ace_model(const LqrAceParams& p) {
  const LqrPlantParams& up = p.unit;
  detail::check_lqr_unit_data(up);
  const Index n = up.h_s.size();
  if (up.tie_sum_sensitivity.size() != 0)
    throw ConfigError(
        "LqrAceParams.unit.tie_sum_sensitivity must be empty (the per-area model is lossless)");
  if (!(up.f0_hz > 0 && up.t_filter_s > 0 && up.coherency_rate_per_s >= 0))
    throw ConfigError(
        "LqrAceParams.unit: f0_hz and t_filter_s must be > 0, coherency_rate_per_s >= 0");
  const Index m = p.bias_mw_per_0p1hz.size();
  if (m == 0) throw ConfigError("LqrAceParams.bias_mw_per_0p1hz is empty (one entry per area)");
  if (!p.bias_mw_per_0p1hz.allFinite() || (p.bias_mw_per_0p1hz.array() > 0).any())
    throw ConfigError("LqrAceParams.bias_mw_per_0p1hz must be finite and <= 0 (NERC sign)");
  detail::check_unit_area(p.unit_area, n, m, "LqrAceParams");
  if (!(std::isfinite(p.q_f) && p.q_f >= 0))
    throw ConfigError("LqrAceParams.q_f must be finite and >= 0");
  if (!(std::isfinite(p.q_ace_int) && p.q_ace_int >= 0))
    throw ConfigError("LqrAceParams.q_ace_int must be finite and >= 0");
  if (!(std::isfinite(p.q_omega) && p.q_omega >= 0))
    throw ConfigError("LqrAceParams.q_omega must be finite and >= 0");
  if (!(std::isfinite(p.r_scale) && p.r_scale > 0))
    throw ConfigError("LqrAceParams.r_scale must be finite and > 0");

  const Index w0 = 1 + m, nx = n + m + 1;
  LqrAceModel md;
  md.n_units = n;
  md.n_areas = m;
  md.a = MatX::Zero(nx, nx);
  md.b = MatX::Zero(nx, n);
  detail::write_lqr_swing_rows(up, w0, md.a, md.b);
  // ACE rows from the swing rows just written (file comment): the inertial term is the
  // model's own dΔω_i/dt, so the rows stay consistent with it whatever the swing rows hold.
  for (Index a = 0; a < m; ++a) md.a(1 + a, 0) = -10.0 * p.bias_mw_per_0p1hz[a];
  for (Index i = 0; i < n; ++i) {
    const Index a = p.unit_area[static_cast<std::size_t>(i)];
    const double two_hs = 2.0 * up.h_s[i] * up.s_base_mva[i];  // MW·s per p.u. speed rate
    md.a.row(1 + a) -= two_hs * md.a.row(w0 + i);
    md.a(1 + a, w0 + i) -= (up.d_pu[i] + up.droop_gain_pu[i]) * up.s_base_mva[i];
    md.b.row(1 + a) -= two_hs * md.b.row(w0 + i);
    md.b(1 + a, i) += 1.0;
  }
  md.q = MatX::Zero(nx, nx);
  md.q(0, 0) = p.q_f;
  for (Index a = 0; a < m; ++a) md.q(1 + a, 1 + a) = p.q_ace_int;
  for (Index i = 0; i < n; ++i) md.q(w0 + i, w0 + i) = p.q_omega;
  md.r = MatX::Zero(n, n);
  for (Index i = 0; i < n; ++i) md.r(i, i) = p.r_scale / up.s_rating_mva[i];
  md.state_scale = VecX::Ones(nx);
  for (Index i = 0; i < n; ++i) md.state_scale[w0 + i] = 2.0 * up.h_s[i] * up.s_base_mva[i];
  md.state_scale[0] = md.state_scale.tail(n).sum() / up.f0_hz;
  return md;
}

/// @brief The LQR gain of `m`: control::lqr on the scaled state x̃ = diag(t) x
/// (t = m.state_scale), returned in the units of x.
///
/// Why scaled: in the units of x the ACE rows carry 2 σ H_i S_i (up to 2·10⁵ MW per p.u. speed
/// on NPCC) next to setpoint entries of 10⁻⁶ p.u./s per MW, so the PBH test of solve_care
/// reports the integrators as uncontrollable and the sign iteration loses the solution (relative
/// residual 0.02 to 40 on NPCC); in momentum units every entry of [Ã B̃] is O(10⁻³ .. 10²). The
/// transform is exact: with Ã = T A T⁻¹, B̃ = T B, Q̃ = T⁻¹ Q T⁻¹ the CARE solutions are
/// related by P = T P̃ T and the gains by K = K̃ T, the cost and the closed-loop eigenvalues are
/// the same. `relative_residual` is that of the scaled CARE (relative to ‖Q̃‖).
/// @throws as `solve_care`.
inline LqrSolution lqr_ace(const LqrAceModel& m, const CareOptions& opt = {}) {
  const VecX& t = m.state_scale;
  const VecX ti = t.cwiseInverse();
  const MatX a = t.asDiagonal() * m.a * ti.asDiagonal();
  const MatX b = t.asDiagonal() * m.b;
  const MatX q = ti.asDiagonal() * m.q * ti.asDiagonal();
  LqrSolution s = lqr(a, b, q, m.r, opt);
  s.k = s.k * t.asDiagonal();
  s.p = t.asDiagonal() * s.p * t.asDiagonal();
  return s;
}

/// @brief Options of LqrAceController.
struct LqrAceOptions {
  /// Stop integrating an area's ACE while all its units are clipped against it (see
  /// LqrAceController).
  bool anti_windup = true;
  /// e_a = ACE_a + rebias_a (f − f0), MW/Hz per area (m), or empty for none: the ACE the
  /// controller integrates when its model's bias B_a differs from the bias B_obs,a the
  /// observed ACE uses, rebias_a = 10 (B_obs,a − B_a) (lqr_ace_rebias). Then the integrated
  /// e_a is the ACE of the model.
  VecX rebias_mw_per_hz;
};

/// @brief rebias_a = 10 (B_obs,a − B_a), MW/Hz: the LqrAceOptions::rebias_mw_per_hz that makes
/// a controller designed with biases `model_bias_mw_per_0p1hz` integrate its model's ACE from an
/// observation whose ACE uses `observed_bias_mw_per_0p1hz` (both MW/0.1 Hz, one per area).
/// @throws ConfigError on a size mismatch.
inline VecX lqr_ace_rebias(const VecX& model_bias_mw_per_0p1hz,
                           const VecX& observed_bias_mw_per_0p1hz) {
  if (model_bias_mw_per_0p1hz.size() != observed_bias_mw_per_0p1hz.size())
    throw ConfigError("lqr_ace_rebias: observed_bias_mw_per_0p1hz has " +
                      std::to_string(observed_bias_mw_per_0p1hz.size()) + " entries, expected " +
                      std::to_string(model_bias_mw_per_0p1hz.size()));
  return 10.0 * (observed_bias_mw_per_0p1hz - model_bias_mw_per_0p1hz);
}

/// @brief The LQR for ACE as a policy for plant `P` (docs/controllers.md#lqr-for-ace).
///
/// Each `act` builds x = [f − f0, z_1 .. z_m, Δω_1 .. Δω_n] and outputs setpoints P_base + u,
/// u = −K x, where
///  * f and the m ACEs come from the observation at the offsets of `LqrObservationMap`
///    (n_areas = m);
///  * z_a = ∫e_a is integrated here, rectangle rule with the control period dt (MW·s), with
///    e_a = ACE_a, or ACE_a + rebias_a (f − f0) when LqrAceOptions::rebias_mw_per_hz is set;
///  * Δω_i = ω_i − 1 from `plant->unit_speed_pu()` when `P` provides it and a plant pointer was
///    given, otherwise (f − f0)/f0 for every unit, as LqrController does;
///  * P_base is the P_gen of the first observation after construction or `reset()`;
///  * outputs are clipped to [p_min, p_max] and to ±ramp around the previous output.
/// Anti-windup (LqrAceOptions::anti_windup, on by default): z_a is not integrated while every
/// unit of area a was clipped, at the previous act, on the side the integration would push it
/// further (e_a < 0 asks area a for more generation: skipped while all its units sat below
/// their command; e_a > 0: skipped while all sat above it). Then the integral cannot grow while
/// the area cannot answer it, and it has nothing to unwind once the area can again.
/// `act` is noexcept and allocation-free. A non-finite measurement (f, an ACE, P_gen or a unit
/// speed) gives `ActStatus::invalid_observation` and leaves `out` at the previous output.
template <class P>
class LqrAceController {
 public:
  /// @param gain      n×(n+m+1) gain K (from `lqr_ace`)
  /// @param unit_area area (0 .. m − 1) of each unit, for the anti-windup
  /// @param map       observation offsets, n_areas = m; @param limits clip limits
  /// @param dt_s      control period; @param plant optional, for unit speeds (kept as a
  ///                  pointer; must outlive the controller); @param options see above
  /// @throws ConfigError on inconsistent dimensions, naming the argument.
  LqrAceController(MatX gain, std::vector<Index> unit_area, LqrObservationMap map, LqrLimits limits,
                   double dt_s, const P* plant = nullptr, LqrAceOptions options = {})
      : k_(std::move(gain)),
        unit_area_(std::move(unit_area)),
        map_(map),
        lim_(std::move(limits)),
        dt_s_(dt_s),
        plant_(plant),
        opt_(std::move(options)) {
    const Index n = k_.rows(), m = map_.n_areas;
    if (m < 1) throw ConfigError("LqrAceController: map.n_areas must be >= 1");
    if (n == 0 || k_.cols() != n + m + 1)
      throw ConfigError("LqrAceController: gain is " + std::to_string(k_.rows()) + "x" +
                        std::to_string(k_.cols()) + ", expected n x (n + n_areas + 1) with " +
                        "n_areas = " + std::to_string(m));
    if (!k_.allFinite()) throw ConfigError("LqrAceController: gain is not finite");
    detail::check_unit_area(unit_area_, n, m, "LqrAceController");
    if (!(dt_s > 0 && std::isfinite(dt_s)))
      throw ConfigError("LqrAceController: dt_s must be finite and > 0");
    if (map_.f_offset < 0 || map_.ace_offset < 0 || map_.p_gen_offset < 0)
      throw ConfigError("LqrAceController: map offsets must be >= 0");
    if (lim_.p_min_mw.size() != 0 && (lim_.p_min_mw.size() != n || lim_.p_max_mw.size() != n))
      throw ConfigError("LqrAceController: limits.p_min_mw and p_max_mw must have " +
                        std::to_string(n) + " entries (or p_min_mw none)");
    if (!(lim_.ramp_mw_per_step >= 0))
      throw ConfigError("LqrAceController: limits.ramp_mw_per_step must be >= 0");
    if (opt_.rebias_mw_per_hz.size() != 0 &&
        (opt_.rebias_mw_per_hz.size() != m || !opt_.rebias_mw_per_hz.allFinite()))
      throw ConfigError("LqrAceController: options.rebias_mw_per_hz must be empty or have " +
                        std::to_string(m) + " finite entries");
    x_ = VecX::Zero(n + m + 1);
    u_ = VecX::Zero(n);
    base_ = VecX::Zero(n);
    prev_ = VecX::Zero(n);
    area_units_.assign(static_cast<std::size_t>(m), 0);
    for (const Index a : unit_area_) ++area_units_[static_cast<std::size_t>(a)];
    below_.assign(static_cast<std::size_t>(m), 0);
    above_.assign(static_cast<std::size_t>(m), 0);
  }

  [[nodiscard]] Index n_units() const noexcept { return k_.rows(); }
  [[nodiscard]] Index n_areas() const noexcept { return map_.n_areas; }
  [[nodiscard]] const VecX& state() const noexcept { return x_; }  ///< last x (n+m+1)
  [[nodiscard]] const MatX& gain() const noexcept { return k_; }
  /// ∫ACE_a of every area, MW·s (m).
  [[nodiscard]] auto ace_integral_mw_s() const noexcept { return x_.segment(1, map_.n_areas); }

  /// @brief Setpoints (MW, n) for the current observation. See the class comment.
  ActStatus act(const VecX& obs, VecX& out) noexcept {
    const Index n = k_.rows(), m = map_.n_areas;
    const Index need = std::max({map_.f_offset + 1, map_.ace_offset + m, map_.p_gen_offset + n});
    if (obs.size() < need || out.size() != n) return ActStatus::invalid_observation;
    const double f = obs[map_.f_offset];
    bool speeds = false;
    bool finite = std::isfinite(f) && obs.segment(map_.ace_offset, m).allFinite() &&
                  obs.segment(map_.p_gen_offset, n).allFinite();
    if constexpr (detail::ReportsUnitSpeeds<P>) {
      if (plant_ != nullptr && plant_->unit_speed_pu().size() == n) {
        speeds = true;
        finite = finite && plant_->unit_speed_pu().allFinite();
      }
    }
    if (!finite) {
      out = prev_;
      return ActStatus::invalid_observation;
    }
    if (!started_) {
      base_ = obs.segment(map_.p_gen_offset, n);
      prev_ = base_;
      std::fill(below_.begin(), below_.end(), Index{0});
      std::fill(above_.begin(), above_.end(), Index{0});
      started_ = true;
    }
    x_[0] = f - f0_hz_;
    const bool rebias = opt_.rebias_mw_per_hz.size() == m;
    for (Index a = 0; a < m; ++a) {
      double e = obs[map_.ace_offset + a];
      if (rebias) e += opt_.rebias_mw_per_hz[a] * x_[0];
      const auto ai = static_cast<std::size_t>(a);
      const bool all_below = below_[ai] == area_units_[ai],
                 all_above = above_[ai] == area_units_[ai];
      if (opt_.anti_windup && ((e < 0.0 && all_below) || (e > 0.0 && all_above))) continue;
      x_[1 + a] += e * dt_s_;
    }
    if constexpr (detail::ReportsUnitSpeeds<P>) {
      if (speeds) x_.tail(n) = plant_->unit_speed_pu().array() - 1.0;
    }
    if (!speeds) x_.tail(n).setConstant(x_[0] / f0_hz_);
    u_.noalias() = -k_ * x_;
    // Count, per area, the units whose output sits below / above their command.
    std::fill(below_.begin(), below_.end(), Index{0});
    std::fill(above_.begin(), above_.end(), Index{0});
    for (Index i = 0; i < n; ++i) {
      const double cmd = base_[i] + u_[i];
      double v = cmd;
      if (lim_.p_min_mw.size() == n) v = std::clamp(v, lim_.p_min_mw[i], lim_.p_max_mw[i]);
      v = std::clamp(v, prev_[i] - lim_.ramp_mw_per_step, prev_[i] + lim_.ramp_mw_per_step);
      out[i] = v;
      const auto ai = static_cast<std::size_t>(unit_area_[static_cast<std::size_t>(i)]);
      if (v < cmd) ++below_[ai];
      if (v > cmd) ++above_[ai];
    }
    prev_ = out;
    return ActStatus::ok;
  }

  /// @brief Start of an episode: integrators zero, base dispatch re-read at the next act.
  void reset() noexcept {
    x_.setZero();
    started_ = false;
  }

  /// @brief Bumpless tracking of what the plant received (docs/controllers.md#bumpless): when
  /// `applied` differs from the last output (a shield's fallback acted instead), the base
  /// dispatch moves by the difference, so the next output continues from the action in force
  /// (the controller acts in velocity form from there) instead of from a proposal that was
  /// never applied and would drift further from it every step. Equal actions change nothing.
  /// Non-finite or wrongly sized input is ignored. noexcept, allocation-free.
  void on_applied(const VecX& applied) noexcept {
    if (!started_ || applied.size() != prev_.size() || !applied.allFinite()) return;
    base_ -= prev_ - applied;
    prev_ = applied;
  }

  /// Nominal frequency, Hz (default 60).
  void set_nominal_frequency(double f0_hz) noexcept { f0_hz_ = f0_hz; }

 private:
  MatX k_;
  std::vector<Index> unit_area_;
  LqrObservationMap map_;
  LqrLimits lim_;
  double dt_s_;
  const P* plant_;
  LqrAceOptions opt_;
  double f0_hz_ = 60.0;
  bool started_ = false;
  VecX x_, u_, base_, prev_;
  std::vector<Index> area_units_;  ///< units per area
  /// Per area: how many of its units the last act clipped below (above) their command.
  std::vector<Index> below_, above_;
};

/// @brief LqrAceParams of a plant shaped like power::Npcc140Plant: the per-unit data of
/// `lqr_params_from_plant`, its `unit_area()`, and the plant's own bias
/// `config().ace_bias_mw_per_0p1hz` for each of the `P::kAreas` areas (the bias its observed
/// ACE uses, so the model's ACE is the one the controller integrates).
template <class P>
LqrAceParams lqr_ace_params_from_plant(const P& plant) {
  LqrAceParams p;
  p.unit = lqr_params_from_plant(plant);
  p.unit_area.assign(plant.unit_area().begin(), plant.unit_area().end());
  p.bias_mw_per_0p1hz = VecX::Constant(P::kAreas, plant.config().ace_bias_mw_per_0p1hz);
  return p;
}

}  // namespace gridshield::control
