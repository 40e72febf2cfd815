// SPDX-License-Identifier: MIT
// verify::CounterfactualTwin ("twin v2"): stage-2 look-ahead frequency screening against the
// counterfactual, the fallback's action (docs/verifiers.md#twin-v2).
//
// Model (precomputed step responses, linear, superposition; k = 1..K, t_k = k dt):
//   f_cf[k]   = f_now + P_d (s_d[j* + k] - s_d[j*]) + (G_f (a_cf - sp))[k]    the counterfactual
//   f_prop[k] = f_cf[k] + (G_f (a_prop - a_cf))[k]                             the proposal
// G_f (K x n_u): f_coi change (Hz) at t_k per MW of a setpoint step held from now; s_d (Hz per
// MW): f_coi change at t_j after a 1 MW load step at t = 0; (P_d, j*) the disturbance step and its
// age that explain the measured f and ROCOF (twin_estimate_disturbance).
// Rule: harm J(f) = sum_k max(0, |f_k - f0| - band) dt (Hz s, outside the materiality band);
// J_low(prop) the same with the band widened by the certified error e(||a_prop - a_cf||_1) of the
// predicted difference. Reject frequency_worsening iff J_low(prop) > J(cf) (the proposal is worse
// than the counterfactual by more than the error); reject frequency_nadir iff, after the loss of
// the largest unit, the predicted nadir is below nadir_min + margin and more than e below the
// counterfactual's. A proposal at least as good as the counterfactual on both is never rejected.
#pragma once

#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>

#include <Eigen/Core>
#include <unsupported/Eigen/MatrixFunctions>

#include "gridshield/core/config.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"

namespace gridshield::verify {

/// @brief A plant the counterfactual twin can read: the setpoints now in force, MW, one per unit.
///
/// Requirement: `cp.setpoints()` is noexcept and returns `const Eigen::VectorXd&`. Optional:
/// `cp.rocof_hz_per_s()` (noexcept, double; the change of f_coi over the last control period
/// divided by it, as Npcc140Plant measures it; 0 without it) and `cp.clamp_action(a)` (noexcept;
/// the twin predicts with the proposal as the plant will apply it).
template <class P>
concept CounterfactualTwinPlant = requires(const P& p) {
  { p.setpoints() }
  noexcept->std::convertible_to<const VecX&>;
};
namespace detail {
template <class P>
concept TwinReadsRocof = requires(const P& p) {
  { p.rocof_hz_per_s() }
  noexcept->std::convertible_to<double>;
};
template <class P>
concept TwinClamps = requires(const P& p, VecX& a) {
  { p.clamp_action(a) }
  noexcept;
};
}  // namespace detail

/// @brief Certified error of the predicted proposal-vs-counterfactual frequency difference:
/// sup_k |Δf_pred[k] - Δf_true[k]| <= c0 + c1 x + c2 x² (Hz), x = ||a_prop - a_cf||_1 (MW).
struct TwinErrorModel {
  double c0_hz = 0.0;
  double c1_hz_per_mw = 0.0;
  double c2_hz_per_mw2 = 0.0;
  [[nodiscard]] double operator()(double x_mw) const noexcept {
    return c0_hz + c1_hz_per_mw * x_mw + c2_hz_per_mw2 * x_mw * x_mw;
  }
};

/// @brief Constants of the counterfactual twin (the Model): step responses and limits.
struct CounterfactualTwinModel {
  Index n_units = 0;  ///< action size
  Index n_areas = 0;  ///< ACE outputs (0: no ACE forecast)
  Index n_steps = 0;  ///< K, horizon = K dt
  Index n_fit = 0;    ///< M, the disturbance's age is searched over j = 1..M steps
  double dt_s = 0.1;  ///< the control period (the plant's ROCOF window)
  double f0_hz = 60.0;
  double band_hz = 0.054;          ///< materiality band f0 ± band (NERC BAL-001 trigger band)
  double nadir_min_hz = 59.5;      ///< headroom: the nadir after the largest-unit trip
  double nadir_margin_hz = 0.05;   ///< ... must stay >= nadir_min_hz + nadir_margin_hz
  bool headroom = true;            ///< run the largest-unit-trip check
  double rocof_weight_s = 1.0;     ///< weight of the ROCOF residual in the disturbance fit, s
  double in_service_min_mw = 1.0;  ///< a unit with measured |P_gen| below this is not in service
  TwinErrorModel error{};          ///< certified error of the predicted difference
  /// Setpoint range (MW) over which a unit's valve follows its setpoint at nominal frequency
  /// (governor valve limits); setpoints enter the prediction clipped to it. Empty: no limits.
  VecX u_lo_mw, u_hi_mw;
  MatX g_f;            ///< K x n_u: Δf_coi (Hz) at t_k per MW of setpoint step held from t = 0
  MatX g_ace;          ///< (n_areas K) x n_u: ΔACE_a (MW) at t_k, row a K + k - 1
  VecX s_d;            ///< M + K + 1: Δf_coi (Hz) at t_j, j = 0.., per MW of load step at t = 0
  Index f_offset = 0;  ///< observation index of f_coi, Hz
  Index p_gen_offset = 0;  ///< observation index of P_gen of unit 0, MW
  Index ace_offset = 0;    ///< observation index of ACE of area 0, MW
};

/// @brief Validates `m` (dimensions, finiteness, limits).
/// @throws ConfigError naming the field.
inline const CounterfactualTwinModel& validate(const CounterfactualTwinModel& m) {
  auto fail = [](const std::string& w) { throw ConfigError("CounterfactualTwinModel." + w); };
  if (m.n_units < 1) fail("n_units must be >= 1");
  if (m.n_areas < 0) fail("n_areas must be >= 0");
  if (m.n_steps < 1) fail("n_steps must be >= 1");
  if (m.n_fit < 1) fail("n_fit must be >= 1");
  if (!(m.dt_s > 0) || !std::isfinite(m.dt_s)) fail("dt_s must be > 0");
  if (!(m.f0_hz > 0) || !std::isfinite(m.f0_hz)) fail("f0_hz must be > 0");
  if (!(m.band_hz >= 0) || !std::isfinite(m.band_hz)) fail("band_hz must be >= 0");
  if (!std::isfinite(m.nadir_min_hz)) fail("nadir_min_hz must be finite");
  if (!std::isfinite(m.nadir_margin_hz)) fail("nadir_margin_hz must be finite");
  if (!(m.rocof_weight_s >= 0) || !std::isfinite(m.rocof_weight_s))
    fail("rocof_weight_s must be >= 0");
  if (!(m.in_service_min_mw >= 0)) fail("in_service_min_mw must be >= 0");
  if (!(m.error.c0_hz >= 0) || !(m.error.c1_hz_per_mw >= 0) || !(m.error.c2_hz_per_mw2 >= 0) ||
      !std::isfinite(m.error.c0_hz + m.error.c1_hz_per_mw + m.error.c2_hz_per_mw2))
    fail("error constants must be finite and >= 0");
  if (m.g_f.rows() != m.n_steps || m.g_f.cols() != m.n_units || !m.g_f.allFinite())
    fail("g_f must be n_steps x n_units and finite");
  if (m.g_ace.rows() != m.n_areas * m.n_steps || m.g_ace.cols() != m.n_units ||
      !m.g_ace.allFinite())
    fail("g_ace must be (n_areas n_steps) x n_units and finite");
  if (m.s_d.size() != m.n_fit + m.n_steps + 1 || !m.s_d.allFinite())
    fail("s_d must have n_fit + n_steps + 1 finite entries");
  if (m.f_offset < 0 || m.p_gen_offset < 0 || m.ace_offset < 0) fail("offsets must be >= 0");
  if (m.u_lo_mw.size() != m.u_hi_mw.size() ||
      (m.u_lo_mw.size() != 0 && m.u_lo_mw.size() != m.n_units))
    fail("u_lo_mw and u_hi_mw must both be empty or have n_units entries");
  for (Index i = 0; i < m.u_lo_mw.size(); ++i)
    if (std::isnan(m.u_lo_mw[i]) || std::isnan(m.u_hi_mw[i]) || !(m.u_lo_mw[i] <= m.u_hi_mw[i]))
      fail("u_lo_mw must be <= u_hi_mw (no NaN)");
  return m;
}

/// @brief Fills `m.g_f`, `m.g_ace` and `m.s_d` from a continuous linear model
///   dx/dt = A x + B u + e d,   Δf_coi = c_f x (Hz),   ΔACE = C_ace x (MW, n_areas rows),
/// u the setpoint change (MW, n_units), d the load step (MW), sampled with a zero-order hold at
/// `m.dt_s` (exp([[A, B e], [0, 0]] dt) = [[Φ, Γ], [0, I]]), x(0) = 0: the response at t_k is
/// Σ_{j<k} C Φ^j Γ, formed by K + M output recursions r_{j+1} = r_j Φ.
/// Uses m.n_units, n_areas, n_steps, n_fit, dt_s. Allocates: not for the hot path.
/// @throws ConfigError naming the argument whose shape does not fit.
inline void twin_step_responses(CounterfactualTwinModel& m, const MatX& a, const MatX& b,
                                const VecX& e, const MatX& c_f, const MatX& c_ace) {
  const Index nx = a.rows(), nu = m.n_units, na = m.n_areas;
  auto fail = [](const std::string& w) { throw ConfigError("twin_step_responses: " + w); };
  if (a.cols() != nx || nx < 1) fail("a must be square");
  if (b.rows() != nx || b.cols() != nu) fail("b must be nx x n_units");
  if (e.size() != nx) fail("e must have nx entries");
  if (c_f.rows() != 1 || c_f.cols() != nx) fail("c_f must be 1 x nx");
  if (c_ace.rows() != na || (na > 0 && c_ace.cols() != nx)) fail("c_ace must be n_areas x nx");
  if (m.n_steps < 1 || m.n_fit < 1 || !(m.dt_s > 0)) fail("n_steps, n_fit, dt_s must be positive");
  MatX big = MatX::Zero(nx + nu + 1, nx + nu + 1);
  big.topLeftCorner(nx, nx) = a * m.dt_s;
  big.block(0, nx, nx, nu) = b * m.dt_s;
  big.block(0, nx + nu, nx, 1) = e * m.dt_s;
  const MatX ex = big.exp();
  const MatX phi = ex.topLeftCorner(nx, nx), gamma = ex.block(0, nx, nx, nu + 1);
  MatX r(1 + na, nx);
  r.topRows(1) = c_f;
  if (na > 0) r.bottomRows(na) = c_ace;
  MatX acc = MatX::Zero(1 + na, nu + 1), tmp(1 + na, nx);
  const Index K = m.n_steps, n = m.n_fit + m.n_steps;
  m.g_f.resize(K, nu);
  m.g_ace.resize(na * K, nu);
  m.s_d = VecX::Zero(n + 1);
  for (Index k = 1; k <= n; ++k) {
    acc.noalias() += r * gamma;
    if (k <= K) {
      m.g_f.row(k - 1) = acc.block(0, 0, 1, nu);
      for (Index ar = 0; ar < na; ++ar) m.g_ace.row(ar * K + k - 1) = acc.block(1 + ar, 0, 1, nu);
    }
    m.s_d[k] = acc(0, nu);
    tmp.noalias() = r * phi;
    r.swap(tmp);
  }
}

/// Which test decided the last verdict.
enum class TwinTest : std::uint8_t { none, input, band_harm, headroom };

/// @brief Workspace of the twin (the Data): trajectories and figures of the last prediction.
struct CounterfactualTwinData {
  VecX f_cf_hz;    ///< K + 1: the counterfactual's predicted f_coi (k = 0 now)
  VecX f_prop_hz;  ///< K + 1: the proposal's
  VecX df_hz;      ///< K: f_prop - f_cf at t_k (the certified part)
  VecX u_cf_hz;    ///< K: the counterfactual's forced part G_f (a_cf - sp)
  MatX ace_mw;     ///< n_areas x K: ACE forecast under the proposal (ACE now + G_ace (a - sp))
  VecX prop_mw;    ///< n_u: the proposal as the plant will apply it
  VecX delta_mw;   ///< n_u: prop - a_cf (both clipped to the valve range)
  VecX forced_mw;  ///< n_u: a_cf - sp (both clipped to the valve range)
  VecX clip_mw;    ///< n_u: workspace
  VecX ace_tmp;    ///< n_areas K
  double disturbance_mw = 0.0;  ///< P_d, load-step equivalent (positive = load increase)
  double disturbance_age_s = 0.0;
  double delta_l1_mw = 0.0;                       ///< ||prop - a_cf||_1
  double error_hz = 0.0;                          ///< e(||Δ||_1)
  double harm_cf_hz_s = 0.0;                      ///< J(cf)
  double harm_prop_hz_s = 0.0;                    ///< J(prop)
  double harm_prop_low_hz_s = 0.0;                ///< J_low(prop): band widened by error_hz
  double nadir_cf_hz = 0.0, nadir_prop_hz = 0.0;  ///< min over the horizon, no trip
  double trip_mw_cf = 0.0, trip_mw_prop = 0.0;    ///< output of the largest in-service unit
  Index trip_unit_prop = -1;
  double trip_nadir_cf_hz = 0.0, trip_nadir_prop_hz = 0.0;  ///< nadir after that unit's trip
  TwinTest decided_by = TwinTest::none;
  CounterfactualTwinData() = default;
  explicit CounterfactualTwinData(const CounterfactualTwinModel& m)
      : f_cf_hz(VecX::Zero(m.n_steps + 1)),
        f_prop_hz(VecX::Zero(m.n_steps + 1)),
        df_hz(VecX::Zero(m.n_steps)),
        u_cf_hz(VecX::Zero(m.n_steps)),
        ace_mw(MatX::Zero(m.n_areas, m.n_steps)),
        prop_mw(VecX::Zero(m.n_units)),
        delta_mw(VecX::Zero(m.n_units)),
        forced_mw(VecX::Zero(m.n_units)),
        clip_mw(VecX::Zero(m.n_units)),
        ace_tmp(VecX::Zero(m.n_areas * m.n_steps)) {}
};

inline bool is_compatible(const CounterfactualTwinModel& m,
                          const CounterfactualTwinData& d) noexcept {
  return d.f_cf_hz.size() == m.n_steps + 1 && d.df_hz.size() == m.n_steps &&
         d.prop_mw.size() == m.n_units && d.ace_tmp.size() == m.n_areas * m.n_steps &&
         d.ace_mw.rows() == m.n_areas && d.ace_mw.cols() == m.n_steps;
}

/// A disturbance step and its age that explain the measurement.
struct TwinDisturbance {
  double p_mw = 0.0;  ///< load-step equivalent, MW
  Index age = 0;      ///< steps since it happened (0: none)
};

/// @brief The load step P_d, j* steps ago, that best explains the measured deviation
/// Δf = f_now - f0 and the measured ROCOF (a backward difference over dt): for each age j = 1..M,
/// P_j minimises (Δf - P s_d[j])² + w² (rocof - P (s_d[j] - s_d[j-1])/dt)², w = rocof_weight_s;
/// the j with the least residual wins, and "no disturbance" (P = 0) wins ties.
/// @note noexcept, allocation-free; M multiply-adds.
inline TwinDisturbance twin_estimate_disturbance(const CounterfactualTwinModel& m, double f_now_hz,
                                                 double rocof_hz_per_s) noexcept {
  const double df = f_now_hz - m.f0_hz, w2 = m.rocof_weight_s * m.rocof_weight_s;
  TwinDisturbance best;
  double best_res = df * df + w2 * rocof_hz_per_s * rocof_hz_per_s;
  const double scale = best_res;
  if (!(scale > 0)) return best;
  for (Index j = 1; j <= m.n_fit; ++j) {
    const double s = m.s_d[j], r = (m.s_d[j] - m.s_d[j - 1]) / m.dt_s;
    const double den = s * s + w2 * r * r;
    if (!(den > 0)) continue;
    const double p = (df * s + w2 * rocof_hz_per_s * r) / den;
    const double e1 = df - p * s, e2 = rocof_hz_per_s - p * r;
    const double res = e1 * e1 + w2 * e2 * e2;
    if (res < best_res - 1e-12 * scale) {
      best_res = res;
      best = {p, j};
    }
  }
  return best;
}

namespace detail {
/// sum_k max(0, |f_k - f0| - band) dt over k = 1..K.
inline double twin_harm(const VecX& f, double f0, double band, double dt) noexcept {
  double j = 0.0;
  for (Index k = 1; k < f.size(); ++k) j += std::max(0.0, std::abs(f[k] - f0) - band);
  return j * dt;
}
/// min_k (f_k + trip s_d[k]) over k = 1..K.
inline double twin_trip_nadir(const CounterfactualTwinModel& m, const VecX& f,
                              double trip_mw) noexcept {
  double n = std::numeric_limits<double>::infinity();
  for (Index k = 1; k <= m.n_steps; ++k) n = std::min(n, f[k] + trip_mw * m.s_d[k]);
  return n;
}
}  // namespace detail

/// @brief Predicts the counterfactual's and the proposal's f_coi over the horizon, their harm,
/// their nadir after the loss of the largest in-service unit, and the ACE forecast.
///
/// `sp` the setpoints in force, `a_cf` the counterfactual, `a_prop` the proposal (as the plant
/// will apply them; all three clipped to [u_lo_mw, u_hi_mw] when the model has it), `p_gen_mw`
/// measured unit outputs (n_u), `ace_now_mw` (n_areas). The largest unit under an action a is
/// argmax_i (p_gen_i + a_i - sp_i) over units with |p_gen_i| >= in_service_min_mw; its trip is a
/// load step of that size now (s_d).
/// @note noexcept, allocation-free: 2 (K x n_u) and one (n_areas K x n_u) matrix-vector products.
inline void twin_predict(const CounterfactualTwinModel& m, CounterfactualTwinData& d,
                         double f_now_hz, double rocof_hz_per_s, const VecX& sp, const VecX& a_cf,
                         const VecX& a_prop, const Eigen::Ref<const VecX>& p_gen_mw,
                         const Eigen::Ref<const VecX>& ace_now_mw) noexcept {
  GRIDSHIELD_ASSERT(is_compatible(m, d));
  const Index K = m.n_steps;
  const TwinDisturbance dist = twin_estimate_disturbance(m, f_now_hz, rocof_hz_per_s);
  d.disturbance_mw = dist.p_mw;
  d.disturbance_age_s = static_cast<double>(dist.age) * m.dt_s;
  if (m.u_lo_mw.size() == m.n_units) {
    d.clip_mw = a_cf.cwiseMax(m.u_lo_mw).cwiseMin(m.u_hi_mw);
    d.forced_mw = d.clip_mw - sp.cwiseMax(m.u_lo_mw).cwiseMin(m.u_hi_mw);
    d.delta_mw = a_prop.cwiseMax(m.u_lo_mw).cwiseMin(m.u_hi_mw) - d.clip_mw;
  } else {
    d.forced_mw = a_cf - sp;
    d.delta_mw = a_prop - a_cf;
  }
  d.delta_l1_mw = d.delta_mw.lpNorm<1>();
  d.error_hz = m.error(d.delta_l1_mw);
  d.u_cf_hz.noalias() = m.g_f * d.forced_mw;
  d.df_hz.noalias() = m.g_f * d.delta_mw;
  const double s0 = m.s_d[dist.age];
  d.f_cf_hz[0] = f_now_hz;
  d.f_prop_hz[0] = f_now_hz;
  double ncf = std::numeric_limits<double>::infinity(), npr = ncf;
  for (Index k = 1; k <= K; ++k) {
    const double f = f_now_hz + dist.p_mw * (m.s_d[dist.age + k] - s0) + d.u_cf_hz[k - 1];
    d.f_cf_hz[k] = f;
    d.f_prop_hz[k] = f + d.df_hz[k - 1];
    ncf = std::min(ncf, f);
    npr = std::min(npr, d.f_prop_hz[k]);
  }
  d.nadir_cf_hz = ncf;
  d.nadir_prop_hz = npr;
  d.harm_cf_hz_s = detail::twin_harm(d.f_cf_hz, m.f0_hz, m.band_hz, m.dt_s);
  d.harm_prop_hz_s = detail::twin_harm(d.f_prop_hz, m.f0_hz, m.band_hz, m.dt_s);
  d.harm_prop_low_hz_s = detail::twin_harm(d.f_prop_hz, m.f0_hz, m.band_hz + d.error_hz, m.dt_s);
  // the largest in-service unit under either action
  double tc = 0.0, tp = 0.0;
  Index up = -1;
  for (Index i = 0; i < m.n_units; ++i) {
    if (!(std::abs(p_gen_mw[i]) >= m.in_service_min_mw)) continue;
    const double pc = p_gen_mw[i] + d.forced_mw[i], pp = pc + d.delta_mw[i];
    tc = std::max(tc, pc);
    if (pp > tp) {
      tp = pp;
      up = i;
    }
  }
  d.trip_mw_cf = tc;
  d.trip_mw_prop = tp;
  d.trip_unit_prop = up;
  d.trip_nadir_cf_hz = detail::twin_trip_nadir(m, d.f_cf_hz, tc);
  d.trip_nadir_prop_hz = detail::twin_trip_nadir(m, d.f_prop_hz, tp);
  // ACE forecast under the proposal
  if (m.n_areas > 0) {
    d.delta_mw += d.forced_mw;  // prop - sp (delta_mw is not read again)
    d.ace_tmp.noalias() = m.g_ace * d.delta_mw;
    d.delta_mw -= d.forced_mw;
    for (Index a = 0; a < m.n_areas; ++a)
      for (Index k = 0; k < K; ++k) d.ace_mw(a, k) = ace_now_mw[a] + d.ace_tmp[a * K + k];
  }
}

/// @brief Verdict on the last prediction (docs/verifiers.md#twin-v2):
///  1. reject frequency_worsening when J_low(prop) > J(cf) (margin = J(cf) - J_low(prop), Hz s);
///  2. (headroom) reject frequency_nadir when trip_nadir(prop) < nadir_min + margin and
///     trip_nadir(prop) + e < trip_nadir(cf) (margin = trip_nadir(prop) - nadir_min - margin, Hz);
///  3. else pass with margin = trip_nadir(prop) - nadir_min - margin (Hz; J(cf) - J_low(prop)
///     when headroom is off).
inline Verdict twin_verdict(const CounterfactualTwinModel& m, CounterfactualTwinData& d) noexcept {
  const double harm_margin = d.harm_cf_hz_s - d.harm_prop_low_hz_s;
  if (!(harm_margin >= 0.0)) {
    d.decided_by = TwinTest::band_harm;
    return Verdict::rejected(Reason::frequency_worsening, harm_margin);
  }
  if (!m.headroom) {
    d.decided_by = TwinTest::none;
    return Verdict::pass_with(harm_margin);
  }
  const double nadir_margin = d.trip_nadir_prop_hz - (m.nadir_min_hz + m.nadir_margin_hz);
  if (!(nadir_margin >= 0.0) && d.trip_nadir_prop_hz + d.error_hz < d.trip_nadir_cf_hz) {
    d.decided_by = TwinTest::headroom;
    return Verdict::rejected(Reason::frequency_nadir, nadir_margin, d.trip_unit_prop);
  }
  d.decided_by = TwinTest::none;
  return Verdict::pass_with(nadir_margin);
}

/// @brief The counterfactual twin as a verifier (VerifierFor any CounterfactualTwinPlant with
/// Eigen::VectorXd observations and actions). Never repairs.
class CounterfactualTwin {
 public:
  static constexpr const char* name = "twin";

  /// @throws ConfigError as `validate`.
  explicit CounterfactualTwin(CounterfactualTwinModel m) : m_(std::move(m)), d_(validate(m_)) {}

  /// @brief Screens `action` against holding the setpoints in force.
  template <CounterfactualTwinPlant P>
  Verdict check(const P& plant, const VecX& obs, VecX& action) noexcept {
    return check(plant, obs, action, plant.setpoints());
  }

  /// @brief Screens `action` (MW setpoints) against `counterfactual` (the fallback's action this
  /// step, as the plant would apply it): wrong_size / non_finite rejects, then twin_predict with
  /// f_coi, P_gen and ACE from `obs`, the ROCOF from the plant (0 if it reports none), the
  /// proposal clamped as the plant would (when it can), then twin_verdict.
  /// @note noexcept, allocation-free.
  template <CounterfactualTwinPlant P>
  Verdict check(const P& plant, const VecX& obs, VecX& action,
                const VecX& counterfactual) noexcept {
    const VecX& sp = plant.setpoints();
    const Index need =
        std::max({m_.f_offset + 1, m_.p_gen_offset + m_.n_units, m_.ace_offset + m_.n_areas});
    if (action.size() != m_.n_units || sp.size() != m_.n_units ||
        counterfactual.size() != m_.n_units || obs.size() < need) {
      d_.decided_by = TwinTest::input;
      return Verdict::rejected(Reason::wrong_size);
    }
    if (!action.allFinite() || !counterfactual.allFinite() || !std::isfinite(obs[m_.f_offset])) {
      d_.decided_by = TwinTest::input;
      return Verdict::rejected(Reason::non_finite);
    }
    d_.prop_mw = action;
    if constexpr (detail::TwinClamps<P>) plant.clamp_action(d_.prop_mw);
    double rocof = 0.0;
    if constexpr (detail::TwinReadsRocof<P>) rocof = plant.rocof_hz_per_s();
    if (!std::isfinite(rocof)) rocof = 0.0;
    twin_predict(m_, d_, obs[m_.f_offset], rocof, sp, counterfactual, d_.prop_mw,
                 obs.segment(m_.p_gen_offset, m_.n_units), obs.segment(m_.ace_offset, m_.n_areas));
    return twin_verdict(m_, d_);
  }

  /// @brief Replace the model (after a topology change; allocates: not for the hot path).
  /// @throws ConfigError as `validate` (the twin is unchanged then).
  void refresh(CounterfactualTwinModel m) {
    validate(m);
    CounterfactualTwinData d(m);
    m_ = std::move(m);
    d_ = std::move(d);
  }

  [[nodiscard]] const CounterfactualTwinModel& model() const noexcept { return m_; }
  [[nodiscard]] const CounterfactualTwinData& data() const noexcept { return d_; }

 private:
  CounterfactualTwinModel m_;
  CounterfactualTwinData d_;
};

}  // namespace gridshield::verify
