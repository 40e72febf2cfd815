// SPDX-License-Identifier: MIT
// verify::ModalScreen: stage-3 small-signal screening (docs/verifiers.md#modal). It rejects a
// proposal whose estimated feedback law, closed around the plant and the fallback, would damp an
// inter-area mode below a floor.
//
// Model. Near an operating point a policy is, locally, a feedback law on the loop's
// measurements. The screen reads it as one gain per group (an area), on one signal per group:
//   d_p = Σ_{i in group p} (a_prop,i − a_cf,i)  (MW),   d_p ≈ c_p + g_p (y_p − ȳ_p),
// y_p the group's signal in the observation (the area's ACE on NPCC), a_cf the counterfactual
// (the fallback's action). g is estimated by exponentially weighted least squares with an
// intercept and a ridge term (sufficient statistics, O(p) per call):
//   ĝ_p = S_yd,p / (S_yy,p + r),   S the β-weighted centred (co)variances of y_p and d_p.
// At construction the builder linearises the sampled closed loop under the fallback,
// z⁺ = Φ z + B_d Δ, Δ = G C_d z, G = diag(g), and keeps for each tracked mode i (every
// inter-area mode of the band) its eigenvalue μ_i of Φ and the first-order sensitivity
//   ∂μ_i/∂g_p = (w_iᴴ B_d e_p)(e_pᵀ C_d v_i) / (w_iᴴ v_i)
// (w_i, v_i its left and right eigenvectors). At check time:
//   μ_i(ĝ) = μ_i + Σ_p ĝ_p ∂μ_i/∂g_p,   λ_i = ln μ_i(ĝ)/dt + j 2π m_i/dt,   ζ_i = −Re λ_i/|λ_i|
// (m_i the alias branch of λ_i at construction).
// Rule (modal_verdict): with floor_i = min(zeta_floor, ζ_i(0)) − margin − c ‖ĝ‖∞², reject
// `damping` iff
//   1. ‖d‖_1 > deviation_tol_mw (a proposal equal to the counterfactual always passes), and
//   2. some tracked mode has ζ_i(ĝ) < floor_i, and
//   3. this proposal is what moves it there: ζ_i(ĝ) < ζ_i(ĝ⁰), ĝ⁰ the estimate had this step's
//      proposal equalled the counterfactual (d = 0 in the last sample, the same y).
// c ‖ĝ‖∞² is the certified first-order error (the remainder is second order in the gain; c
// measured against exact eigen-solves for ‖ĝ‖∞ <= gain_certified), `margin` a tolerance.
// Beyond that range c was never measured: a proposal that takes the law further out than the
// counterfactual would (‖ĝ‖∞ > gain_certified and ‖ĝ‖∞ > ‖ĝ⁰‖∞) gets no error credit, its floor
// is min(zeta_floor, ζ_i(0)) − margin (docs/verifiers.md#modal, "Beyond the certified range").
#pragma once

#include <algorithm>
#include <cmath>
#include <complex>
#include <concepts>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "gridshield/core/config.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"

namespace gridshield::verify {

/// @brief A plant the modal screen can read: the setpoints now in force (MW, one per unit), the
/// counterfactual of the three-argument `check`. Optional: `clamp_action(a)` (noexcept), applied
/// to the proposal before it is compared.
template <class P>
concept ModalScreenPlant = requires(const P& p) {
  { p.setpoints() }
  noexcept->std::convertible_to<const VecX&>;
};
namespace detail {
template <class P>
concept ModalClamps = requires(const P& p, VecX& a) {
  { p.clamp_action(a) }
  noexcept;
};
}  // namespace detail

using CVec = Eigen::VectorXcd;
using CMat = Eigen::MatrixXcd;

/// @brief Constants of the modal screen (the Model).
struct ModalScreenModel {
  Index n_units = 0;              ///< action size
  Index n_groups = 0;             ///< p, gain parameters (areas)
  std::vector<Index> unit_group;  ///< n_units: group of each unit (-1: not counted)
  Index signal_offset = 0;        ///< observation index of group 0's signal y (p consecutive)
  double dt_s = 0.1;              ///< sampling period of the loop, s
  CVec mu;                        ///< n_modes: eigenvalues of the fallback's sampled loop
  CMat dmu_dg;                    ///< n_modes x p: first-order sensitivity of mu to g_p
  VecX branch_rad_per_s;          ///< n_modes: 2π m_i / dt, the alias branch of λ_i
  VecX zeta0;                     ///< n_modes: ζ_i under the fallback (ĝ = 0)
  VecX freq_hz;                   ///< n_modes: |Im λ_i| / 2π under the fallback (reported)
  MatX dzeta_dg;                  ///< n_modes x p: ∂ζ_i/∂g_p at ĝ = 0 (reported)
  double zeta_floor = 0.03;  ///< floor_i = min(zeta_floor, zeta0_i) − margin − c ‖ĝ‖∞²
  double margin = 0.002;     ///< tolerance on the damping test
  double error_per_gain2 = 0.0;  ///< c: |ζ_first-order − ζ_exact| <= c ‖ĝ‖∞²

  double gain_certified = 1.0;  ///< ‖ĝ‖∞ up to which c was measured, MW/(unit of y)

  double forgetting = 0.98;        ///< β per call (window ≈ dt / (1 − β))
  double ridge = 1.0;              ///< r, in (unit of y)² · calls: shrinks ĝ towards 0
  double deviation_tol_mw = 1e-6;  ///< ‖d‖_1 at or below this: the counterfactual itself
  [[nodiscard]] Index n_modes() const noexcept { return mu.size(); }
};

/// @brief Validates `m` (dimensions, finiteness, ranges). @throws ConfigError naming the field.
inline const ModalScreenModel& validate(const ModalScreenModel& m) {
  auto fail = [](const std::string& w) { throw ConfigError("ModalScreenModel." + w); };
  if (m.n_units < 1) fail("n_units must be >= 1");
  if (m.n_groups < 1) fail("n_groups must be >= 1");
  if (static_cast<Index>(m.unit_group.size()) != m.n_units)
    fail("unit_group must have n_units entries");
  for (Index g : m.unit_group)
    if (g < -1 || g >= m.n_groups) fail("unit_group entries must lie in [-1, n_groups)");
  if (m.signal_offset < 0) fail("signal_offset must be >= 0");
  if (!(m.dt_s > 0) || !std::isfinite(m.dt_s)) fail("dt_s must be > 0");
  const Index n = m.mu.size();
  if (n < 1) fail("mu must hold at least one mode");
  if (!m.mu.allFinite()) fail("mu must be finite");
  for (Index i = 0; i < n; ++i)
    if (!(std::abs(m.mu[i]) > 0)) fail("mu must be non-zero");
  if (m.dmu_dg.rows() != n || m.dmu_dg.cols() != m.n_groups || !m.dmu_dg.allFinite())
    fail("dmu_dg must be n_modes x n_groups and finite");
  if (m.branch_rad_per_s.size() != n || !m.branch_rad_per_s.allFinite())
    fail("branch_rad_per_s must have n_modes finite entries");
  if (m.zeta0.size() != n || !m.zeta0.allFinite()) fail("zeta0 must have n_modes finite entries");
  if (m.freq_hz.size() != n || !m.freq_hz.allFinite())
    fail("freq_hz must have n_modes finite entries");
  if (m.dzeta_dg.rows() != n || m.dzeta_dg.cols() != m.n_groups || !m.dzeta_dg.allFinite())
    fail("dzeta_dg must be n_modes x n_groups and finite");
  if (!std::isfinite(m.zeta_floor)) fail("zeta_floor must be finite");
  if (!(m.margin >= 0) || !std::isfinite(m.margin)) fail("margin must be >= 0");
  if (!(m.error_per_gain2 >= 0) || !std::isfinite(m.error_per_gain2))
    fail("error_per_gain2 must be >= 0");
  if (!(m.gain_certified > 0)) fail("gain_certified must be > 0");
  if (!(m.forgetting > 0 && m.forgetting < 1)) fail("forgetting must lie in (0, 1)");
  if (!(m.ridge > 0) || !std::isfinite(m.ridge)) fail("ridge must be > 0");
  if (!(m.deviation_tol_mw >= 0) || !std::isfinite(m.deviation_tol_mw))
    fail("deviation_tol_mw must be >= 0");
  return m;
}

/// @brief λ = ln(μ)/dt + j·branch and ζ = −Re λ / |λ| (1 for λ = 0).
inline double modal_zeta(std::complex<double> mu, double dt_s, double branch_rad_per_s) noexcept {
  const std::complex<double> lam =
      std::log(mu) / dt_s + std::complex<double>(0.0, branch_rad_per_s);
  const double mag = std::abs(lam);
  return mag > 1e-12 ? -lam.real() / mag : 1.0;
}

/// @brief ∂ζ/∂g of a mode with eigenvalue μ and sensitivity ∂μ/∂g (chain rule through
/// λ = ln μ / dt: ∂λ = ∂μ / (μ dt)).
inline double modal_dzeta(std::complex<double> mu, std::complex<double> dmu, double dt_s,
                          double branch_rad_per_s) noexcept {
  const std::complex<double> lam =
      std::log(mu) / dt_s + std::complex<double>(0.0, branch_rad_per_s);
  const std::complex<double> dl = dmu / (mu * dt_s);
  const double r = std::abs(lam);
  if (!(r > 1e-12)) return 0.0;
  // ζ = −x/r, r = |λ|: dζ = −(dx r − x dr)/r², dr = Re(conj(λ) dλ)/r
  const double dr = (std::conj(lam) * dl).real() / r;
  return -(dl.real() * r - lam.real() * dr) / (r * r);
}

/// @brief Fills `m.dzeta_dg`, `m.zeta0` from `m.mu`, `m.dmu_dg`, `m.dt_s`, `m.branch_rad_per_s`.
inline void modal_fill_derived(ModalScreenModel& m) {
  const Index n = m.mu.size();
  m.zeta0.resize(n);
  m.dzeta_dg.resize(n, m.dmu_dg.cols());
  for (Index i = 0; i < n; ++i) {
    m.zeta0[i] = modal_zeta(m.mu[i], m.dt_s, m.branch_rad_per_s[i]);
    for (Index p = 0; p < m.dmu_dg.cols(); ++p)
      m.dzeta_dg(i, p) = modal_dzeta(m.mu[i], m.dmu_dg(i, p), m.dt_s, m.branch_rad_per_s[i]);
  }
}

/// @brief The tracked modes and their sensitivities from a sampled closed loop
/// z⁺ = Φ z + B_d Δ with Δ = G C_d z, G = diag(g) (p groups): for each index in `modes` (columns
/// of `v`, rows of `w` = V⁻¹ or any left eigenvectors with w_i v_i ≠ 0), μ_i = `eig[i]`,
/// ∂μ_i/∂g_p = (w_i B_d e_p)(e_pᵀ C_d v_i)/(w_i v_i). Writes mu, dmu_dg (and nothing else).
/// Allocates: not for the hot path. @throws ConfigError when the shapes do not fit.
inline void modal_sensitivities(ModalScreenModel& m, const CVec& eig, const CMat& v, const CMat& w,
                                const MatX& b_d, const MatX& c_d, const std::vector<Index>& modes) {
  const Index n = v.rows(), p = b_d.cols();
  if (v.cols() != eig.size() || w.rows() != eig.size() || w.cols() != n || b_d.rows() != n ||
      c_d.rows() != p || c_d.cols() != n)
    throw ConfigError("modal_sensitivities: eig, v, w, b_d (n x p), c_d (p x n) do not fit");
  m.mu.resize(static_cast<Index>(modes.size()));
  m.dmu_dg.resize(static_cast<Index>(modes.size()), p);
  const CMat bc = b_d.cast<std::complex<double>>(), cc = c_d.cast<std::complex<double>>();
  for (std::size_t k = 0; k < modes.size(); ++k) {
    const Index i = modes[k];
    if (i < 0 || i >= eig.size()) throw ConfigError("modal_sensitivities: mode index out of range");
    const std::complex<double> wv = w.row(i) * v.col(i);
    if (!(std::abs(wv) > 0)) throw ConfigError("modal_sensitivities: w_i v_i = 0");
    const Eigen::RowVectorXcd wb = w.row(i) * bc;  // 1 x p
    const CVec cv = cc * v.col(i);                 // p
    m.mu[static_cast<Index>(k)] = eig[i];
    for (Index q = 0; q < p; ++q) m.dmu_dg(static_cast<Index>(k), q) = wb[q] * cv[q] / wv;
  }
}

/// @brief Workspace of the modal screen (the Data): the regression's statistics and the figures
/// of the last check.
struct ModalScreenData {
  // regression statistics, per group (p)
  double weight = 0.0;  ///< W = Σ β^j
  VecX mean_y, mean_d;  ///< ȳ_p, d̄_p
  VecX s_yy, s_yd;      ///< centred β-weighted sums
  // last check
  VecX dev_mw;            ///< p: d_p of the last proposal
  VecX gain;              ///< p: ĝ_p after the last proposal
  VecX gain_cf;           ///< p: ĝ⁰, the estimate had the last proposal been the counterfactual
  VecX zeta;              ///< n_modes: predicted ζ_i with ĝ
  VecX zeta_cf;           ///< n_modes: predicted ζ_i with ĝ⁰
  VecX prop_mw;           ///< n_units: the proposal as the plant will apply it
  Index worst_mode = -1;  ///< argmin_i ζ_i − floor_i
  double worst_slack = 0.0;  ///< min_i ζ_i − floor_i
  double deviation_l1_mw = 0.0;
  double error_bound = 0.0;  ///< c ‖ĝ‖∞², the certified first-order error of the last check
  bool beyond_certified = false;  ///< ‖ĝ‖∞ > gain_certified (the error bound is extrapolated)

  ModalScreenData() = default;
  explicit ModalScreenData(const ModalScreenModel& m)
      : mean_y(VecX::Zero(m.n_groups)),
        mean_d(VecX::Zero(m.n_groups)),
        s_yy(VecX::Zero(m.n_groups)),
        s_yd(VecX::Zero(m.n_groups)),
        dev_mw(VecX::Zero(m.n_groups)),
        gain(VecX::Zero(m.n_groups)),
        gain_cf(VecX::Zero(m.n_groups)),
        zeta(VecX::Zero(m.n_modes())),
        zeta_cf(VecX::Zero(m.n_modes())),
        prop_mw(VecX::Zero(m.n_units)) {}
};

inline bool is_compatible(const ModalScreenModel& m, const ModalScreenData& d) noexcept {
  return d.mean_y.size() == m.n_groups && d.s_yd.size() == m.n_groups &&
         d.gain.size() == m.n_groups && d.zeta.size() == m.n_modes() &&
         d.zeta_cf.size() == m.n_modes() && d.gain_cf.size() == m.n_groups &&
         d.prop_mw.size() == m.n_units;
}

/// The floor of mode i without the error credit: min(zeta_floor, ζ_i(0)) − margin (beyond the
/// certified gains, modal_verdict).
inline double modal_floor_uncredited(const ModalScreenModel& m, Index i) noexcept {
  return std::min(m.zeta_floor, m.zeta0[i]) - m.margin;
}
/// @brief floor_i = min(zeta_floor, ζ_i(0)) − margin − c ‖ĝ‖∞² of the last update.
inline double modal_floor(const ModalScreenModel& m, const ModalScreenData& d, Index i) noexcept {
  return modal_floor_uncredited(m, i) - d.error_bound;
}

/// @brief Forgets the regression's history (ĝ = 0 again).
inline void modal_reset(ModalScreenData& d) noexcept {
  d.weight = 0.0;
  d.mean_y.setZero();
  d.mean_d.setZero();
  d.s_yy.setZero();
  d.s_yd.setZero();
  d.gain.setZero();
  d.gain_cf.setZero();
  d.error_bound = 0.0;
}

/// @brief One sample of the policy's law: the group deviations d = Σ_group (a_prop − a_cf) and
/// the signals y (`y`, p values) update the β-weighted statistics (West's weighted update:
/// W' = βW + 1, ȳ' = ȳ + δy/W', S' = βS + δy δd βW/W'); then ĝ = S_yd/(S_yy + r), ĝ⁰ (the same
/// with d = 0 in this sample) and the predicted ζ_i of every tracked mode under both.
/// @note noexcept, allocation-free: O(p n_modes).
inline void modal_update(const ModalScreenModel& m, ModalScreenData& d, const VecX& a_prop,
                         const VecX& a_cf, const Eigen::Ref<const VecX>& y) noexcept {
  GRIDSHIELD_ASSERT(is_compatible(m, d));
  const Index p = m.n_groups;
  d.dev_mw.setZero();
  double l1 = 0.0;
  for (Index i = 0; i < m.n_units; ++i) {
    const double di = a_prop[i] - a_cf[i];
    l1 += std::abs(di);
    const Index g = m.unit_group[static_cast<std::size_t>(i)];
    if (g >= 0) d.dev_mw[g] += di;
  }
  d.deviation_l1_mw = l1;
  const double beta = m.forgetting, w_old = beta * d.weight, w_new = w_old + 1.0;
  d.weight = w_new;
  double gmax = 0.0;
  for (Index q = 0; q < p; ++q) {
    const double dy = y[q] - d.mean_y[q], dd = d.dev_mw[q] - d.mean_d[q], d0 = -d.mean_d[q];
    d.mean_y[q] += dy / w_new;
    d.mean_d[q] += dd / w_new;
    d.s_yy[q] = beta * d.s_yy[q] + dy * dy * w_old / w_new;
    const double s_yd_cf = beta * d.s_yd[q] + dy * d0 * w_old / w_new;
    d.s_yd[q] = beta * d.s_yd[q] + dy * dd * w_old / w_new;
    d.gain[q] = d.s_yd[q] / (d.s_yy[q] + m.ridge);
    d.gain_cf[q] = s_yd_cf / (d.s_yy[q] + m.ridge);
    gmax = std::max(gmax, std::abs(d.gain[q]));
  }
  d.beyond_certified = gmax > m.gain_certified;
  d.error_bound = m.error_per_gain2 * gmax * gmax;
  d.worst_mode = -1;
  d.worst_slack = std::numeric_limits<double>::infinity();
  for (Index i = 0; i < m.n_modes(); ++i) {
    std::complex<double> mu = m.mu[i], mu_cf = m.mu[i];
    for (Index q = 0; q < p; ++q) {
      mu += d.gain[q] * m.dmu_dg(i, q);
      mu_cf += d.gain_cf[q] * m.dmu_dg(i, q);
    }
    d.zeta[i] = modal_zeta(mu, m.dt_s, m.branch_rad_per_s[i]);
    d.zeta_cf[i] = modal_zeta(mu_cf, m.dt_s, m.branch_rad_per_s[i]);
    const double slack = d.zeta[i] - modal_floor(m, d, i);
    if (!(slack >= d.worst_slack)) {  // NaN slack is the worst
      d.worst_slack = slack;
      d.worst_mode = i;
    }
  }
}

/// @brief Verdict on the last update (the rule of the file comment): reject `damping` with
/// margin = ζ − floor of the mode (element = its index in the model) when the proposal deviates,
/// the mode falls below its floor and ζ(ĝ) < ζ(ĝ⁰) (this proposal, against the counterfactual in
/// its place, lowers it); else pass with the least slack.
inline Verdict modal_verdict(const ModalScreenModel& m, const ModalScreenData& d) noexcept {
  if (!(d.deviation_l1_mw > m.deviation_tol_mw)) return Verdict::pass_with(d.worst_slack);
  // outside the range where the error was measured, and this proposal is what takes it there
  const double g = d.gain.lpNorm<Eigen::Infinity>(), g_cf = d.gain_cf.lpNorm<Eigen::Infinity>();
  const bool uncertified = g > m.gain_certified && g > g_cf;
  double worst = std::numeric_limits<double>::infinity();
  Index at = -1;
  for (Index i = 0; i < m.n_modes(); ++i) {
    const double floor = uncertified ? modal_floor_uncredited(m, i) : modal_floor(m, d, i);
    const double slack = d.zeta[i] - floor;
    if (!(slack >= 0.0) && d.zeta[i] < d.zeta_cf[i] && !(slack >= worst)) {
      worst = slack;
      at = i;
    }
  }
  if (at >= 0) return Verdict::rejected(Reason::damping, worst, static_cast<std::int32_t>(at));
  return Verdict::pass_with(d.worst_slack);
}

/// @brief The modal screen as a verifier (VerifierFor any ModalScreenPlant with Eigen::VectorXd
/// observations and actions). Never repairs. Each call is one sample of the policy's law: call
/// it once per control step (the shield does).
class ModalScreen {
 public:
  static constexpr const char* name = "modal";

  /// @throws ConfigError as `validate`.
  explicit ModalScreen(ModalScreenModel m) : m_(std::move(m)), d_(validate(m_)) {}

  /// @brief A screen that is switched off: every check passes (margin +inf), nothing is
  /// sampled, `refresh` switches it on (npcc::ShieldSettings::modal_stage = false).
  static ModalScreen off() noexcept { return ModalScreen(); }
  [[nodiscard]] bool enabled() const noexcept { return on_; }

  /// @brief Screens `action` against holding the setpoints in force.
  template <ModalScreenPlant P>
  Verdict check(const P& plant, const VecX& obs, VecX& action) noexcept {
    return check(plant, obs, action, plant.setpoints());
  }

  /// @brief Screens `action` (MW setpoints) against `counterfactual` (the fallback's action this
  /// step): wrong_size / non_finite rejects (nothing recorded), then modal_update with the
  /// signals of `obs` and the proposal clamped as the plant would (when it can), then
  /// modal_verdict. @note noexcept, allocation-free.
  template <ModalScreenPlant P>
  Verdict check(const P& plant, const VecX& obs, VecX& action,
                const VecX& counterfactual) noexcept {
    if (!on_) return Verdict::pass_with(std::numeric_limits<double>::infinity());
    if (action.size() != m_.n_units || counterfactual.size() != m_.n_units ||
        obs.size() < m_.signal_offset + m_.n_groups)
      return Verdict::rejected(Reason::wrong_size);
    const auto y = obs.segment(m_.signal_offset, m_.n_groups);
    if (!action.allFinite() || !counterfactual.allFinite() || !y.allFinite())
      return Verdict::rejected(Reason::non_finite);
    d_.prop_mw = action;
    if constexpr (detail::ModalClamps<P>) plant.clamp_action(d_.prop_mw);
    modal_update(m_, d_, d_.prop_mw, counterfactual, y);
    return modal_verdict(m_, d_);
  }

  /// @brief One sample of the policy's law without a verdict: what `check` records, for a
  /// proposal an earlier stage rejected (the shield calls it then, so the estimate sees every
  /// step the policy proposed). Malformed input is ignored. @note noexcept, allocation-free.
  template <ModalScreenPlant P>
  void sample(const P& plant, const VecX& obs, const VecX& proposal,
              const VecX& counterfactual) noexcept {
    if (!on_ || proposal.size() != m_.n_units || counterfactual.size() != m_.n_units ||
        obs.size() < m_.signal_offset + m_.n_groups)
      return;
    const auto y = obs.segment(m_.signal_offset, m_.n_groups);
    if (!proposal.allFinite() || !counterfactual.allFinite() || !y.allFinite()) return;
    d_.prop_mw = proposal;
    if constexpr (detail::ModalClamps<P>) plant.clamp_action(d_.prop_mw);
    modal_update(m_, d_, d_.prop_mw, counterfactual, y);
  }

  /// @brief Forget the estimated law (e.g. when a new policy takes over).
  void reset() noexcept { modal_reset(d_); }

  /// @brief Replace the model (after a topology change; allocates: not for the hot path). The
  /// regression is restarted. @throws ConfigError as `validate` (unchanged then).
  void refresh(ModalScreenModel m) { refresh(std::move(m), false); }

  /// @brief As `refresh(m)`; with `keep_estimate` the regression's statistics (the estimated law
  /// of the policy, which does not depend on the model) are carried over when the groups agree.
  void refresh(ModalScreenModel m, bool keep_estimate) {
    validate(m);
    ModalScreenData d(m);
    if (keep_estimate && on_ && m.n_groups == m_.n_groups) {
      d.weight = d_.weight;
      d.mean_y = d_.mean_y;
      d.mean_d = d_.mean_d;
      d.s_yy = d_.s_yy;
      d.s_yd = d_.s_yd;
    }
    m_ = std::move(m);
    d_ = std::move(d);
    on_ = true;
  }

  [[nodiscard]] const ModalScreenModel& model() const noexcept { return m_; }
  [[nodiscard]] const ModalScreenData& data() const noexcept { return d_; }

 private:
  ModalScreen() noexcept : on_(false) {}  // off()
  ModalScreenModel m_;
  ModalScreenData d_;
  bool on_ = true;
};

}  // namespace gridshield::verify
