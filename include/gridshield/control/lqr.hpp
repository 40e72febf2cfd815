// SPDX-License-Identifier: MIT
// LQR gain from the library's CARE, the 50-state AGC model (docs/controllers.md#lqr),
// LqrController.
#pragma once

#include <algorithm>
#include <cmath>
#include <concepts>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "gridshield/control/care.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"

namespace gridshield::control {

/// @brief An LQR design: gain, Riccati solution and closed-loop figures.
struct LqrSolution {
  MatX k;                       ///< m×n gain, u = −K x
  MatX p;                       ///< n×n CARE solution
  double relative_residual;     ///< of the CARE (see CareSolution)
  double max_closed_loop_real;  ///< max Re λ(A − BK), 1/s
};

/// @brief K = R⁻¹BᵀP with P the stabilising CARE solution (u = −Kx minimises ∫xᵀQx + uᵀRu).
/// @throws as `solve_care`.
inline LqrSolution lqr(const Eigen::Ref<const MatX>& a, const Eigen::Ref<const MatX>& b,
                       const Eigen::Ref<const MatX>& q, const Eigen::Ref<const MatX>& r,
                       const CareOptions& opt = {}) {
  CareSolution s = solve_care(a, b, q, r, opt);
  MatX k = r.llt().solve(b.transpose() * s.p);
  return LqrSolution{std::move(k), std::move(s.p), s.relative_residual, s.max_closed_loop_real};
}

/// @brief Plain inputs of the LQR model (docs/controllers.md#lqr) of a plant of n units.
///
/// Per-unit quantities are on each unit's machine base `s_base_mva` (the base of its H and D).
struct LqrPlantParams {
  double f0_hz = 60.0;
  VecX h_s;            ///< inertia constants, s on s_base_mva (n), > 0
  VecX d_pu;           ///< damping, p.u. power / p.u. speed on s_base_mva (n), ≥ 0
  VecX s_base_mva;     ///< machine bases (n), > 0
  VecX s_rating_mva;   ///< ratings for the input weights R_ii = c / S_rating,i (n), > 0
  VecX droop_gain_pu;  ///< governor lump 1/R_i on s_base_mva (n; 0 for an ungoverned unit)
  /// System frequency bias β = Σ_a −10 B_a, MW/Hz (positive; B_a negative per NERC).
  double bias_mw_per_hz = 60.0 * 10.0;
  /// ∂(Σ_a ΔP_tie,a)/∂P_gen,i, MW/MW (n). Zero for a lossless DC PTDF (the area interchanges
  /// sum to zero); non-zero with AC (lossy) sensitivities. Empty means zero.
  VecX tie_sum_sensitivity;
  double t_filter_s = 0.1;  ///< frequency-measurement filter of the Δf state, s
  /// Coherency rate σ, 1/s: the synchronising pull of each unit's speed towards the centre of
  /// inertia, standing in for the angle states the 50-state model does not carry.
  double coherency_rate_per_s = 1.0;
  double q_f = 100.0;       ///< Q weight of Δf, 1/Hz²
  double q_ace_int = 50.0;  ///< Q weight of ∫ΣACE, 1/(MW·s)²
  double q_omega = 1.0;     ///< Q weight of each Δω_i, 1/p.u.²
  /// c in R_ii = c / S_rating,i, MVA/MW². The paper leaves c free. With c = 1 the design
  /// asks for Σ_i K_f,i ≈ 3·10⁴ MW/Hz and Σ K_I ≈ 650 1/s on a 12-unit, 8.4 GVA test system,
  /// far beyond a 300 MW / 0.1 s ramp budget and unstable against the unmodelled 0.5 s
  /// governor lag; c = 1e6 gives Σ K_I ≈ 0.65 1/s, the order of a per-area AGC integral gain.
  double r_scale = 1e6;
};

/// @brief State-space model ẋ = A x + B u of docs/controllers.md#lqr with its LQR weights.
struct LqrPlantModel {
  MatX a;  ///< (n+2)×(n+2)
  MatX b;  ///< (n+2)×n, input u = setpoint deltas in MW
  MatX q;  ///< (n+2)×(n+2), diag(q_f, q_ace_int, q_omega, …)
  MatX r;  ///< n×n, diag(c / S_rating,i)
};

namespace detail {
/// @brief The size and range checks of the per-unit data of `p` (h_s, d_pu, s_base_mva,
/// s_rating_mva, droop_gain_pu, tie_sum_sensitivity), shared by the LQR models of this header
/// and of control/lqr_ace.hpp so that both reject the same data with the same messages.
/// @throws ConfigError naming the field.
inline void check_lqr_unit_data(const LqrPlantParams& p) {
  const Index n = p.h_s.size();
  auto need = [&](const VecX& v, const char* name) {
    if (v.size() != n)
      throw ConfigError(std::string("LqrPlantParams.") + name + " has " + std::to_string(v.size()) +
                        " entries, expected " + std::to_string(n));
    if (!v.allFinite()) throw ConfigError(std::string("LqrPlantParams.") + name + " is not finite");
  };
  if (n == 0) throw ConfigError("LqrPlantParams.h_s is empty");
  need(p.h_s, "h_s");
  need(p.d_pu, "d_pu");
  need(p.s_base_mva, "s_base_mva");
  need(p.s_rating_mva, "s_rating_mva");
  need(p.droop_gain_pu, "droop_gain_pu");
  if (p.tie_sum_sensitivity.size() != 0) need(p.tie_sum_sensitivity, "tie_sum_sensitivity");
  if ((p.h_s.array() <= 0).any()) throw ConfigError("LqrPlantParams.h_s must be > 0");
  if ((p.s_base_mva.array() <= 0).any() || (p.s_rating_mva.array() <= 0).any())
    throw ConfigError("LqrPlantParams.s_base_mva and s_rating_mva must be > 0");
  if ((p.d_pu.array() < 0).any() || (p.droop_gain_pu.array() < 0).any())
    throw ConfigError("LqrPlantParams.d_pu and droop_gain_pu must be >= 0");
}

/// @brief Writes the measured-frequency filter row (row 0: T_f dΔf/dt = f0 ω̄ − Δf) and the n
/// unit swing rows (rows and columns w0 .. w0 + n − 1, see make_lqr_plant_model) into `a`
/// (nx×nx) and `b` (nx×n), which the caller has zeroed. `p` must have passed
/// check_lqr_unit_data.
inline void write_lqr_swing_rows(const LqrPlantParams& p, Index w0, MatX& a, MatX& b) {
  const Index n = p.h_s.size();
  const VecX hs = p.h_s.cwiseProduct(p.s_base_mva);  // MW·s
  const double hs_sum = hs.sum();
  const VecX w = hs / hs_sum;
  const double sigma = p.coherency_rate_per_s;
  a(0, 0) = -1.0 / p.t_filter_s;
  a.block(0, w0, 1, n) = (p.f0_hz / p.t_filter_s) * w.transpose();
  for (Index i = 0; i < n; ++i) {
    a.block(w0 + i, w0, 1, n) = sigma * w.transpose();
    a(w0 + i, w0 + i) -= (p.d_pu[i] + p.droop_gain_pu[i]) / (2.0 * p.h_s[i]) + sigma;
    b.row(w0 + i).setConstant(1.0 / (2.0 * hs_sum));
  }
}
}  // namespace detail

/// @brief Builds the 50-state (n + 2) model x = [Δf (Hz), ∫ΣACE (MW·s), Δω_1..Δω_n (p.u.)].
///
/// Equations (u_j = setpoint change of unit j in MW, w_k = H_k S_k / Σ H S, ω̄ = Σ w_k Δω_k):
///  * unit swing, governor lumped as an instantaneous droop K_i = 1/R_i, the total input
///    shared by inertia (the network's inertial response) and a coherency pull σ:
///      dΔω_i/dt = Σ_j u_j / (2 Σ_k H_k S_k) − (D_i + K_i)/(2 H_i) Δω_i − σ (Δω_i − ω̄);
///    weighted by w_i and summed this is exactly the centre-of-inertia swing equation
///    2 H_sys S_sys dω̄/dt = Σ u − Σ (D_i + K_i) S_i Δω_i;
///  * measured frequency through a first-order filter: T_f dΔf/dt = f0 ω̄ − Δf;
///  * integrated ACE summed over areas: d/dt ∫ΣACE = Σ_a ACE_a = Σ_j s_j u_j + β Δf, with
///    ACE_a = ΔP_tie,a − 10 B_a Δf (docs/observation.md#ace) and s_j the tie-sum sensitivity from
///    the PTDF.
/// Weights: Q = diag(q_f, q_ace_int, q_omega … q_omega), R = diag(c / S_rating,i)
/// (docs/controllers.md#lqr).
/// @throws ConfigError on mismatched sizes or out-of-range values (naming the field).
inline LqrPlantModel make_lqr_plant_model(const LqrPlantParams& p) {
  const Index n = p.h_s.size();
  detail::check_lqr_unit_data(p);
  if (!(p.f0_hz > 0 && p.t_filter_s > 0 && p.coherency_rate_per_s >= 0 && p.r_scale > 0 &&
        p.q_f >= 0 && p.q_ace_int >= 0 && p.q_omega >= 0 && std::isfinite(p.bias_mw_per_hz)))
    throw ConfigError("LqrPlantParams: f0_hz, t_filter_s, r_scale must be > 0; weights >= 0");
  const Index nx = n + 2;
  LqrPlantModel m;
  m.a = MatX::Zero(nx, nx);
  m.b = MatX::Zero(nx, n);
  detail::write_lqr_swing_rows(p, 2, m.a, m.b);
  m.a(1, 0) = p.bias_mw_per_hz;
  if (p.tie_sum_sensitivity.size() == n) m.b.row(1) = p.tie_sum_sensitivity.transpose();
  m.q = MatX::Zero(nx, nx);
  m.q(0, 0) = p.q_f;
  m.q(1, 1) = p.q_ace_int;
  for (Index i = 0; i < n; ++i) m.q(2 + i, 2 + i) = p.q_omega;
  m.r = MatX::Zero(n, n);
  for (Index i = 0; i < n; ++i) m.r(i, i) = p.r_scale / p.s_rating_mva[i];
  return m;
}

/// @brief Where `LqrController` finds its measurements in the plant's observation.
struct LqrObservationMap {
  Index f_offset = 0;    ///< index of f_coi (Hz)
  Index ace_offset = 0;  ///< index of ACE of the first area (MW), areas consecutive
  Index n_areas = 1;
  Index p_gen_offset = 0;  ///< index of P_gen of the first unit (MW), units consecutive
};

/// @brief Limits the controller respects itself (it is a baseline that may run unshielded).
struct LqrLimits {
  VecX p_min_mw;                    ///< n (empty: no capacity clip)
  VecX p_max_mw;                    ///< n
  double ramp_mw_per_step = 300.0;  ///< per control step, relative to the previous output
};

namespace detail {
/// A plant that reports per-unit speeds (p.u., 1 = nominal) as an Eigen vector.
template <class P>
concept ReportsUnitSpeeds = requires(const P& p) {
  { p.unit_speed_pu() }
  noexcept->std::convertible_to<const VecX&>;
};
}  // namespace detail

/// @brief The LQR baseline as a policy for plant `P` (docs/controllers.md#lqr).
///
/// Each `act` builds x = [f − f0, ∫ΣACE, Δω_1..Δω_n] and outputs setpoints
/// P_base + u, u = −K x, where
///  * f and ACE come from the observation at the offsets of `LqrObservationMap`;
///  * ∫ΣACE is integrated here, rectangle rule with the control period dt (MW·s);
///  * Δω_i = ω_i − 1 from `plant->unit_speed_pu()` when `P` provides it and a plant pointer
///    was given; otherwise each Δω_i is estimated as (f − f0)/f0 (the coherent assumption of
///    the model), because the observation of docs/observation.md#layout carries no unit speeds;
///  * P_base is the P_gen of the first observation after construction or `reset()` (the
///    operating point the model was linearised at);
///  * outputs are clipped to [p_min, p_max] and to ±ramp around the previous output.
/// `act` is noexcept and allocation-free. Non-finite measurements give
/// `ActStatus::invalid_observation` and leave `out` at the previous output.
template <class P>
class LqrController {
 public:
  /// @param gain  n×(n+2) gain K (from `lqr`)
  /// @param map   observation offsets; @param limits  clip limits; @param dt_s control period
  /// @param plant optional, for unit speeds (kept as a pointer; must outlive the controller)
  /// @throws ConfigError on inconsistent dimensions.
  LqrController(MatX gain, LqrObservationMap map, LqrLimits limits, double dt_s,
                const P* plant = nullptr)
      : k_(std::move(gain)), map_(map), lim_(std::move(limits)), dt_s_(dt_s), plant_(plant) {
    const Index n = k_.rows();
    if (n == 0 || k_.cols() != n + 2)
      throw ConfigError("LqrController: gain is " + std::to_string(k_.rows()) + "x" +
                        std::to_string(k_.cols()) + ", expected n x (n+2)");
    if (!(dt_s > 0)) throw ConfigError("LqrController: dt_s must be > 0");
    if (map_.n_areas < 1 || map_.f_offset < 0 || map_.ace_offset < 0 || map_.p_gen_offset < 0)
      throw ConfigError("LqrController: observation offsets must be >= 0 and n_areas >= 1");
    if (lim_.p_min_mw.size() != 0 && (lim_.p_min_mw.size() != n || lim_.p_max_mw.size() != n))
      throw ConfigError("LqrController: limits must have one entry per unit");
    x_ = VecX::Zero(n + 2);
    u_ = VecX::Zero(n);
    base_ = VecX::Zero(n);
    prev_ = VecX::Zero(n);
  }

  [[nodiscard]] Index n_units() const noexcept { return k_.rows(); }
  [[nodiscard]] const VecX& state() const noexcept { return x_; }  ///< last x (n+2)
  [[nodiscard]] const MatX& gain() const noexcept { return k_; }

  /// @brief Setpoints (MW, n) for the current observation. See the class comment.
  ActStatus act(const VecX& obs, VecX& out) noexcept {
    const Index n = k_.rows();
    const Index need =
        std::max({map_.f_offset + 1, map_.ace_offset + map_.n_areas, map_.p_gen_offset + n});
    if (obs.size() < need || out.size() != n) return ActStatus::invalid_observation;
    const double f = obs[map_.f_offset];
    double ace_sum = 0.0;
    for (Index a = 0; a < map_.n_areas; ++a) ace_sum += obs[map_.ace_offset + a];
    if (!std::isfinite(f) || !std::isfinite(ace_sum) ||
        !obs.segment(map_.p_gen_offset, n).allFinite()) {
      out = prev_;
      return ActStatus::invalid_observation;
    }
    if (!started_) {
      base_ = obs.segment(map_.p_gen_offset, n);
      prev_ = base_;
      started_ = true;
    }
    x_[0] = f - f0_hz_;
    x_[1] += ace_sum * dt_s_;
    bool speeds = false;
    if constexpr (detail::ReportsUnitSpeeds<P>) {
      if (plant_ != nullptr && plant_->unit_speed_pu().size() == n) {
        x_.tail(n) = plant_->unit_speed_pu().array() - 1.0;
        speeds = true;
      }
    }
    if (!speeds) x_.tail(n).setConstant(x_[0] / f0_hz_);
    u_.noalias() = -k_ * x_;
    for (Index i = 0; i < n; ++i) {
      double v = base_[i] + u_[i];
      if (lim_.p_min_mw.size() == n) v = std::clamp(v, lim_.p_min_mw[i], lim_.p_max_mw[i]);
      v = std::clamp(v, prev_[i] - lim_.ramp_mw_per_step, prev_[i] + lim_.ramp_mw_per_step);
      out[i] = v;
    }
    prev_ = out;
    return ActStatus::ok;
  }

  /// @brief Start of an episode: integrator zero, base dispatch re-read at the next act.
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
  LqrObservationMap map_;
  LqrLimits lim_;
  double dt_s_;
  const P* plant_;
  double f0_hz_ = 60.0;
  bool started_ = false;
  VecX x_, u_, base_, prev_;
};

/// @brief LqrPlantParams of a plant shaped like power::Npcc140Plant: reads each unit's H, D
/// and machine base (`plant.dae().units()`), the TGOV1 droop (`plant.dae().tgov1()`,
/// K_i = 1/R_i, 0 for an ungoverned unit), the ratings (`plant.unit_rating_mva()`), the ACE
/// bias (`plant.config().ace_bias_mw_per_0p1hz`, every area) and the area count
/// (`P::kAreas`). The tie-sum sensitivity is left zero (lossless DC PTDF).
template <class P>
LqrPlantParams lqr_params_from_plant(const P& plant) {
  const auto& units = plant.dae().units();
  const auto& gov = plant.dae().tgov1();
  const Index n = static_cast<Index>(units.size());
  LqrPlantParams p;
  p.h_s.resize(n);
  p.d_pu.resize(n);
  p.s_base_mva.resize(n);
  p.droop_gain_pu.resize(n);
  p.s_rating_mva = plant.unit_rating_mva();
  for (Index i = 0; i < n; ++i) {
    const auto& u = units[static_cast<std::size_t>(i)];
    p.h_s[i] = u.h_s;
    p.d_pu[i] = u.d_pu;
    p.s_base_mva[i] = u.mbase_mva;
    p.droop_gain_pu[i] = 0.0;
    if (u.governor >= 0) {
      const double r = gov[static_cast<std::size_t>(u.governor)].r_pu;
      p.droop_gain_pu[i] = r > 0 ? 1.0 / r : 0.0;
    }
  }
  p.bias_mw_per_hz = -10.0 * plant.config().ace_bias_mw_per_0p1hz * static_cast<double>(P::kAreas);
  return p;
}

}  // namespace gridshield::control
