// SPDX-License-Identifier: MIT
// verify::CertifiedCvu: stage-1 constraint verification with certified marginal harm
// (docs/verifiers.md#certified-cvu).
//
// For every element k (both ends of every branch, every energised bus) with measured value y_k,
// normal band N_k, emergency band E_k, predicted settled value ŷ_k = y_k + s_k·Δ and certified
// error e(‖Δ‖₁) (docs/verifiers.md#certified-error), a proposal is accepted when every element
//   * stays inside N_k with e + u to spare (u: measurement uncertainty), or
//   * stays inside E_k with e to spare, its adverse change this step plus its error is at most
//     the materiality τ_k, and its predicted settled value with its error is at most the budget
//     T_k past the value at which it left N_k.
// Δ is taken against the measured (realised) generation for the prediction, so changes still
// in flight through the unit lags count; the step's own change (against the setpoints in force)
// is what materiality judges; the budget judges the predicted settled value against the value at
// which the element left N_k.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <concepts>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "gridshield/core/config.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/verify/cvu.hpp"

namespace gridshield::verify {

/// @brief Certified error of the linear prediction of one element,
/// e_k = rel Σ_u |s_ku| |ΔP_u| + a_k (c1 x + c2 x²), with s_k the element's sensitivity row,
/// ΔP the units' settled output change, x = ‖ΔP‖₁ (MW) and a_k the element's scale
/// (docs/verifiers.md#certified-error). The first term bounds a relative error of every
/// sensitivity entry (it is at least rel |δ_k|, δ_k = s_k·ΔP, and unlike it does not vanish
/// when the units' contributions cancel).
struct CvuErrorModel {
  double flow_c1 = 0.0;      ///< MW per MW
  double flow_c2 = 0.0;      ///< MW per MW²
  double voltage_c1 = 0.0;   ///< p.u. per MW
  double voltage_c2 = 0.0;   ///< p.u. per MW²
  double flow_rel = 0.0;     ///< share of Σ_u |s_ku| |ΔP_u| (flows)
  double voltage_rel = 0.0;  ///< share of Σ_u |s_ku| |ΔP_u| (voltages)
  /// Per element a_k >= 0, 2L + N entries: from ends, to ends (branch index), buses (bus index),
  /// fitted by `paper/cvu_error_fit`. Empty: 1 for every element (the global form, for a case
  /// without a per-element fit).
  VecX scale;
  /// The part of e_k that the scale multiplies: c1 x + c2 x².
  [[nodiscard]] double flow_mw(double x) const noexcept { return (flow_c1 + flow_c2 * x) * x; }
  [[nodiscard]] double voltage_pu(double x) const noexcept {
    return (voltage_c1 + voltage_c2 * x) * x;
  }
  /// a_k of element `e` (index into the 2L + N elements).
  [[nodiscard]] double scale_of(Index e) const noexcept {
    return scale.size() == 0 ? 1.0 : scale[e];
  }
};

/// True when every constant of `e` (c1, c2, rel of flows and voltages) is finite and >= 0.
[[nodiscard]] inline bool error_constants_valid(const CvuErrorModel& e) noexcept {
  for (double c : {e.flow_c1, e.flow_c2, e.voltage_c1, e.voltage_c2, e.flow_rel, e.voltage_rel})
    if (!(c >= 0) || !std::isfinite(c)) return false;
  return true;
}

/// True when `e.scale` has `elements` (2L + N) finite entries >= 0, or is empty and
/// `empty_ok` (the global form).
[[nodiscard]] inline bool error_scale_valid(const CvuErrorModel& e, Index elements,
                                            bool empty_ok) noexcept {
  if (e.scale.size() == 0) return empty_ok;
  return e.scale.size() == elements && e.scale.allFinite() && (e.scale.array() >= 0).all();
}

/// @brief The units' settled output change, MW, when what they are asked to deliver changes by
/// `delta` (docs/verifiers.md#settled-change). The network settles where generation meets load
/// and losses: the imbalance λ is taken by the units in proportion to their frequency response
/// w (`share`), each within its deliverable range [lo, hi]:
///   out_u = clamp(p_u + delta_u + w_u λ, lo_u, hi_u) − p_u,
/// with Σ out = Σ delta + λ0 Σ w, λ0 = lambda_mw · delta (the linear model's shared imbalance,
/// losses included). Where no unit reaches a limit, λ = λ0 and out = delta + w λ0; otherwise λ
/// is found by bisection, so the limits the units reach are modelled, not left to the error.
/// `p_mw` is the units' output now (measured). Empty `share`: out = delta.
/// @return false when the units' ranges cannot take the imbalance (out then holds the nearest
/// attainable change). @note noexcept, allocation-free.
inline bool settled_output_change(const Eigen::Ref<const VecX>& delta,
                                  const Eigen::Ref<const VecX>& p_mw, const VecX& share,
                                  const VecX& lambda_mw, const VecX& lo, const VecX& hi,
                                  Eigen::Ref<VecX> out) noexcept {
  const Index n = delta.size();
  if (share.size() != n) {
    out = delta;
    return true;
  }
  const double lam0 = lambda_mw.dot(delta);
  double target = delta.sum(), wsum = 0.0;
  for (Index u = 0; u < n; ++u) wsum += share[u];
  target += lam0 * wsum;
  auto total = [&](double lam) {
    double t = 0.0;
    for (Index u = 0; u < n; ++u) {
      out[u] = std::clamp(p_mw[u] + delta[u] + share[u] * lam, std::min(lo[u], p_mw[u] + delta[u]),
                          std::max(hi[u], p_mw[u] + delta[u])) -
               p_mw[u];
      t += out[u];
    }
    return t;
  };
  const double t0 = total(lam0);
  if (std::abs(t0 - target) <= 1e-9 * (1.0 + std::abs(target))) return true;
  // bracket the λ that balances: widen from λ0 towards the missing power (limits may be
  // infinite, so no closed-form end point)
  const bool up = t0 < target;
  double a = lam0, b = lam0, step = std::abs(target - t0) / std::max(wsum, 1e-12) + 1.0;
  for (int it = 0;; ++it) {
    if (it == 64) {
      (void)total(up ? b : a);
      return false;
    }
    (up ? b : a) = lam0 + (up ? step : -step);
    const double t = total(up ? b : a);
    if (up ? t >= target : t <= target) break;
    if (!std::isfinite(t)) return false;
    step *= 2.0;
  }
  for (int it = 0; it < 100 && b - a > 1e-9 * (1.0 + std::abs(b)); ++it) {
    const double c = 0.5 * (a + b);
    (total(c) < target ? a : b) = c;
  }
  (void)total(0.5 * (a + b));
  return true;
}

/// One branch as the CVU needs it to compute the to-end flow from measured voltages.
struct CvuBranch {
  Index from = 0, to = 0;
  std::complex<double> ytf, ytt;  ///< [I_t] = [ytf ytt][V_f; V_t], p.u. on base_mva
  bool on = true;
};

/// @brief Constants of the certified CVU (the Model). n units, L branches, N buses.
struct CertifiedCvuModel {
  MatX s_from;                      ///< L×n, MW/MW: active power into each branch at its from end
  MatX s_to;                        ///< L×n, MW/MW: at its to end
  MatX s_v;                         ///< N×n, p.u./MW
  std::vector<CvuBranch> branches;  ///< L
  double base_mva = 100.0;
  std::vector<std::uint8_t> bus_screened;               ///< N, 1 = screened (energised)
  VecX rate_normal_mw;                                  ///< L, normal rating (N_k), MW
  VecX rate_emergency_mw;                               ///< L, emergency rating (E_k), MW
  double v_normal_lo = 0.95, v_normal_hi = 1.05;        ///< p.u.
  double v_emergency_lo = 0.90, v_emergency_hi = 1.10;  ///< p.u.
  CvuErrorModel error;
  /// Certified error of the step's prediction s_k·(ΔP_proposal − ΔP_alternative), the claim the
  /// materiality test makes (docs/verifiers.md#step-error). A step's error is a different and
  /// much smaller quantity than the whole prediction's from the measured outputs: the lags of
  /// units still settling cancel between the two. `error` applied to the step bounds it too (the
  /// rule before the step's model was fitted); with `separate_step_error`, for steps of ‖ΔP‖₁ at
  /// most `step_error_max_mw` (the largest its fit drew), each element takes the smaller of the
  /// two bounds (detail::cvu_step_error).
  CvuErrorModel step_error;
  bool separate_step_error = false;
  double step_error_max_mw = std::numeric_limits<double>::infinity();
  /// Whether `step_error` bounds a step of ‖ΔP‖₁ = `step_mw`.
  [[nodiscard]] bool step_error_applies(double step_mw) const noexcept {
    return separate_step_error && step_mw <= step_error_max_mw;
  }
  double u_flow_mw = 0.0;           ///< measurement uncertainty of a flow, MW
  double u_voltage_pu = 0.0;        ///< of a voltage, p.u.
  double tau_flow_mw = 1.0;         ///< materiality: adverse change per step, MW
  double tau_voltage_pu = 1e-3;     ///< p.u.
  double budget_flow_mw = 10.0;     ///< budget since the element left N_k, MW
  double budget_voltage_pu = 5e-3;  ///< p.u.
  VecX p_min_mw, p_max_mw;          ///< capacity (n), the repair box
  double ramp_mw_per_step = 300.0;
  VecX p_lo_mw, p_hi_mw;  ///< output the units can deliver (valve limits; may be ±inf), n
  /// The units' response to an imbalance (settled_output_change): each unit's share w_u (n)
  /// and the shared imbalance per MW of each unit's change (n, the quasi-static model's
  /// lambda_mw). Both empty: the prediction uses the change asked of the units as it is.
  VecX share, lambda_mw;
  /// Repair by projection (docs/verifiers.md#repair): at most this many corrections of a
  /// rejected proposal, each re-verified by the same test; 0 = reject without trying.
  int repair_iterations = 6;
  /// A repair is refused (the fallback acts) when it keeps less than this share of the
  /// proposal's area-level redispatch (what moves ACE), measured as the projection of the
  /// repaired area totals on the proposed ones.
  double repair_min_kept = 0.5;
  /// Stop repairing as soon as no correction can pass (docs/verifiers.md#repair): the binding
  /// element's error alone leaves its failed test no room, or a correction would keep less than
  /// `repair_min_kept`. Only ever turns a repair into a rejection (the fallback acts).
  bool repair_early_stop = true;
  /// Repair by shrinking (docs/verifiers.md#repair): when the corrections fail, try this many
  /// proposals on the segment to the alternative, alternative + α (proposal − alternative) with
  /// α = repair_shrink_min^(j / repair_shrink), j = 1..repair_shrink, each re-verified by the
  /// same test and refused below `repair_min_kept` like a correction; 0 = off (the default).
  int repair_shrink = 0;
  double repair_shrink_min = 0.5;  ///< the smallest α tried, in (0, 1)
  std::vector<Index> unit_area;    ///< n, area of each unit (0-based); empty: one area
  Index v_offset = 0, theta_offset = 0, p_branch_offset = 0, p_gen_offset = 0;
  [[nodiscard]] Index n_units() const noexcept { return s_from.cols(); }
  [[nodiscard]] Index n_branches() const noexcept { return s_from.rows(); }
  [[nodiscard]] Index n_buses() const noexcept { return s_v.rows(); }
};

/// @brief Validates a CertifiedCvuModel. @throws ConfigError naming the field.
inline void validate(const CertifiedCvuModel& m) {
  auto fail = [](const std::string& w) { throw ConfigError("CertifiedCvuModel." + w); };
  const Index n = m.n_units(), l = m.n_branches(), nb = m.n_buses();
  const auto ln = std::to_string(l), nn = std::to_string(n), bn = std::to_string(nb);
  if (n == 0 || l == 0 || nb == 0) fail("s_from / s_v are empty");
  if (m.s_to.rows() != l || m.s_to.cols() != n) fail("s_to must be " + ln + "x" + nn);
  if (m.s_v.cols() != n) fail("s_v must have " + nn + " columns");
  if (static_cast<Index>(m.branches.size()) != l) fail("branches must have " + ln + " entries");
  if (static_cast<Index>(m.bus_screened.size()) != nb)
    fail("bus_screened must have " + bn + " entries");
  if (m.rate_normal_mw.size() != l || m.rate_emergency_mw.size() != l)
    fail("rate_normal_mw / rate_emergency_mw must have " + ln + " entries");
  for (auto* v : {&m.p_min_mw, &m.p_max_mw, &m.p_lo_mw, &m.p_hi_mw})
    if (v->size() != n)
      fail("p_min_mw, p_max_mw, p_lo_mw and p_hi_mw must have " + nn + " entries");
  if (!m.s_from.allFinite() || !m.s_to.allFinite() || !m.s_v.allFinite())
    fail("a sensitivity is not finite");
  for (const auto& b : m.branches)
    if (b.from < 0 || b.from >= nb || b.to < 0 || b.to >= nb)
      fail("branches: a bus index is out of range");
  if (!((m.rate_normal_mw.array() > 0).all() &&
        (m.rate_emergency_mw.array() >= m.rate_normal_mw.array()).all()))
    fail("ratings must satisfy 0 < rate_normal_mw <= rate_emergency_mw");
  if (!(m.v_emergency_lo <= m.v_normal_lo && m.v_normal_lo < m.v_normal_hi &&
        m.v_normal_hi <= m.v_emergency_hi))
    fail(
        "voltage bands must satisfy v_emergency_lo <= v_normal_lo < v_normal_hi <= v_emergency_hi");
  if (!error_constants_valid(m.error)) fail("error: constants must be finite and >= 0");
  for (double c : {m.u_flow_mw, m.u_voltage_pu, m.tau_flow_mw, m.tau_voltage_pu, m.budget_flow_mw,
                   m.budget_voltage_pu})
    if (!(c >= 0) || !std::isfinite(c))
      fail("uncertainties, materialities and budgets must be finite and >= 0");
  if (m.separate_step_error && !(m.step_error_max_mw > 0)) fail("step_error_max_mw must be > 0");
  if (m.separate_step_error && !error_constants_valid(m.step_error))
    fail("step_error: constants must be finite and >= 0");
  if (m.separate_step_error && !error_scale_valid(m.step_error, 2 * l + nb, true))
    fail("step_error.scale must be empty or have 2L + N = " + std::to_string(2 * l + nb) +
         " finite entries >= 0");
  if (!error_scale_valid(m.error, 2 * l + nb, true))
    fail("error.scale must be empty or have 2L + N = " + std::to_string(2 * l + nb) +
         " finite entries >= 0");
  if ((m.p_min_mw.array() > m.p_max_mw.array()).any()) fail("p_min_mw exceeds p_max_mw");
  if ((m.p_lo_mw.array() > m.p_hi_mw.array()).any()) fail("p_lo_mw exceeds p_hi_mw");
  if (m.share.size() != m.lambda_mw.size() || (m.share.size() != 0 && m.share.size() != n))
    fail("share and lambda_mw must both be empty or both have " + nn + " entries");
  if (!m.share.allFinite() || !m.lambda_mw.allFinite() || (m.share.array() < 0).any())
    fail("share must be finite and >= 0, lambda_mw finite");
  if (!(m.ramp_mw_per_step > 0)) fail("ramp_mw_per_step must be > 0");
  if (!(m.base_mva > 0)) fail("base_mva must be > 0");
  if (m.repair_iterations < 0 || !(m.repair_min_kept >= 0 && m.repair_min_kept <= 1))
    fail("repair_iterations must be >= 0 and repair_min_kept in [0, 1]");
  if (m.repair_shrink < 0 || !(m.repair_shrink_min > 0 && m.repair_shrink_min < 1))
    fail("repair_shrink must be >= 0 and repair_shrink_min in (0, 1)");
  if (!m.unit_area.empty() && static_cast<Index>(m.unit_area.size()) != n)
    fail("unit_area must be empty or have " + nn + " entries");
  for (Index a : m.unit_area)
    if (a < 0 || a >= 64) fail("unit_area entries must lie in [0, 64)");
  if (m.v_offset < 0 || m.theta_offset < 0 || m.p_branch_offset < 0 || m.p_gen_offset < 0)
    fail("observation offsets must be >= 0");
}

/// Which test an element failed (docs/verifiers.md#certified-cvu).
enum class CvuTest : std::uint8_t {
  none = 0,
  emergency,    ///< the predicted value plus its error leaves the emergency band
  materiality,  ///< the adverse change this step plus its error exceeds τ
  budget,       ///< the adverse changes since the element left its normal band exceed T
};

constexpr std::string_view to_string(CvuTest t) noexcept {
  switch (t) {
    case CvuTest::none:
      return "none";
    case CvuTest::emergency:
      return "emergency";
    case CvuTest::materiality:
      return "materiality";
    case CvuTest::budget:
      return "budget";
  }
  return "unknown";
}

/// Which kind of element bound: the from or to end of a branch, or a bus.
enum class CvuElement : std::uint8_t { none = 0, branch_from, branch_to, bus };

constexpr std::string_view to_string(CvuElement e) noexcept {
  switch (e) {
    case CvuElement::none:
      return "none";
    case CvuElement::branch_from:
      return "branch_from";
    case CvuElement::branch_to:
      return "branch_to";
    case CvuElement::bus:
      return "bus";
  }
  return "unknown";
}

/// @brief Workspace and state of the certified CVU (the Data), sized once.
///
/// State across steps: the measured value at which each element left its normal band (`ref`),
/// against which the budget is judged (docs/verifiers.md#certified-cvu).
struct CertifiedCvuData {
  VecX d_real;    ///< n, delivered proposal − measured generation, MW
  VecX d_step;    ///< n, delivered alternative − measured generation, MW
  VecX net_real;  ///< n, settled output change of the proposal (settled_output_change)
  VecX net_alt;   ///< n, of the alternative (once per check: the repairs share it)
  VecX net_step;  ///< n, the proposal's minus the alternative's
  VecX y;         ///< 2L + N measured values (from flows, to flows, voltages)
  /// 2L + N predicted settled values; NaN for an element the screen did not predict because
  /// a bound proves it inside N_k with its errors to spare (docs/verifiers.md#certified-cvu)
  VecX pred;
  VecX step;  ///< 2L + N this step's change (NaN where `pred` is)
  /// 2L + N: Σ_u |s_ku| |ΔP_u| of the proposal's settled change, the relative error term's base
  /// (CvuErrorModel; NaN where `pred` is)
  VecX apred;
  VecX abs_real, abs_step, abs_alt;  ///< n: |net_real|, |net_step|, |net_alt|
  /// 2L + N: measured value (|P| for flows) when the element was first seen outside its
  /// normal band; NaN while it is inside
  VecX ref;
  Eigen::VectorXcd v;  ///< N complex bus voltages from the observation
  // the last check
  double norm_real_mw = 0, norm_step_mw = 0;  ///< ‖net_real‖₁, ‖net_step‖₁
  double norm_alt_mw = 0;   ///< the alternative's settled output change, ‖·‖₁
  bool settles = true;      ///< the units' ranges can take the proposal's imbalance
  bool alt_settles = true;  ///< and the alternative's
  /// c1 x + c2 x² of the prediction (flows, voltages); element k's error is a_k times this
  /// plus rel Σ_u |s_ku| |ΔP_u| (CvuErrorModel::scale)
  double e_flow_mw = 0, e_voltage_pu = 0;
  CvuElement binding = CvuElement::none;  ///< the element that decided (or the tightest)
  Index binding_index = -1;               ///< branch or bus index
  CvuTest failed_test = CvuTest::none;
  double margin = 0;  ///< of the binding element, MW or p.u. (< 0: violated)
  Index clipped_units = 0;
  double max_clip_mw = 0;
  Index elements_outside_normal = 0;  ///< elements whose prediction leaves N_k
  // repair by projection (docs/verifiers.md#repair)
  VecX original;  ///< n, the proposal after the capacity/ramp repair
  VecX row;       ///< n, scratch: the binding element's sensitivity
  std::array<double, 64> area_proposed{}, area_repaired{};  ///< area totals of the redispatch
  /// Proposals the last check re-screened: corrections and shrunk steps (0: none tried or needed).
  int repair_steps = 0;
  double repair_kept = 1.0;  ///< share of the area redispatch the repair kept
  /// α of an accepted repair by shrinking (the share of the step kept), 1 when none.
  double repair_alpha = 1.0;
  /// The kind of the element a repair fixed (the verdict gives its reason and index).
  CvuElement repaired_kind = CvuElement::none;
  // The screen's shortcut (docs/verifiers.md#certified-cvu, "Latency"): derived from the model
  // by `prepare`, which the constructor and CertifiedCvu::refresh call. Empty: every element is
  // predicted.
  VecX row_l2, row_l1;  ///< 2L + N: ‖s_k‖₂ and ‖s_k‖₁ of every element's sensitivity row
  MatX abs_from, abs_to, abs_v;  ///< |s_from|, |s_to|, |s_v| (the relative error term)
  VecX escale;                   ///< 2L + N: every element's error scale a_k (1 without a fit)
  VecX escale_step;              ///< 2L + N: the step error's a_k (CertifiedCvuModel::step_error)
  double row_l1_max = 0.0;       ///< the largest ‖s_k‖₁
  VecX head_margin;              ///< 2L, scratch: normal-band headroom of the branch ends predicted
  VecX lower, slack;  ///< 2L + N, scratch: lower bound of each normal headroom, its slack
  std::vector<std::uint8_t> predicted;  ///< 2L + N, scratch: predicted this screen
  /// Per block of kCvuBlock rows of s_from, s_to, s_v: wanted, predicted (this screen).
  std::vector<std::uint8_t> block_want, block_done;
  Index n_blocks_branch = 0, n_blocks_bus = 0;  ///< blocks of s_from (= of s_to) and of s_v
  // the first screen's results, restored when no repair is accepted
  VecX first_d_real, first_net_real, first_net_step, first_pred, first_step, first_apred;
  CertifiedCvuData() = default;
  explicit CertifiedCvuData(const CertifiedCvuModel& m) {
    const Index n = m.n_units(), ne = 2 * m.n_branches() + m.n_buses();
    d_real.setZero(n);
    d_step.setZero(n);
    net_real.setZero(n);
    net_alt.setZero(n);
    net_step.setZero(n);
    y.setZero(ne);
    pred.setZero(ne);
    step.setZero(ne);
    apred.setZero(ne);
    abs_real.setZero(n);
    abs_step.setZero(n);
    abs_alt.setZero(n);
    ref.setConstant(ne, std::numeric_limits<double>::quiet_NaN());
    v.setZero(m.n_buses());
    original.setZero(n);
    row.setZero(n);
    head_margin.setZero(2 * m.n_branches());
    first_d_real.setZero(n);
    first_net_real.setZero(n);
    first_net_step.setZero(n);
    first_pred.setZero(ne);
    first_step.setZero(ne);
    first_apred.setZero(ne);
    prepare(m);
  }

  /// Rows per block of the screen's partial products. A multiple of every SIMD width Eigen
  /// uses for doubles, so that a row is computed by the same kernel path, in the same order,
  /// as in the full product (bit-identical predictions).
  static constexpr Index kCvuBlock = 8;
  /// Blocks of a matrix of `rows` rows: the last takes a lone remainder row, which Eigen would
  /// otherwise compute as a dot product (another summation order).
  static Index blocks_of(Index rows) noexcept {
    return rows % kCvuBlock == 1 && rows > 1 ? rows / kCvuBlock
                                             : (rows + kCvuBlock - 1) / kCvuBlock;
  }

  /// @brief Derives the screen's shortcut data from `m` (allocates; not for the hot path).
  void prepare(const CertifiedCvuModel& m) {
    const Index l = m.n_branches(), nb = m.n_buses();
    row_l2.resize(2 * l + nb);
    row_l1.resize(2 * l + nb);
    row_l2.head(l) = m.s_from.rowwise().norm();
    row_l2.segment(l, l) = m.s_to.rowwise().norm();
    row_l2.tail(nb) = m.s_v.rowwise().norm();
    row_l1.head(l) = m.s_from.rowwise().lpNorm<1>();
    row_l1.segment(l, l) = m.s_to.rowwise().lpNorm<1>();
    row_l1.tail(nb) = m.s_v.rowwise().lpNorm<1>();
    row_l1_max = row_l1.maxCoeff();
    abs_from = m.s_from.cwiseAbs();
    abs_to = m.s_to.cwiseAbs();
    abs_v = m.s_v.cwiseAbs();
    escale = m.error.scale.size() == 2 * l + nb ? m.error.scale : VecX::Ones(2 * l + nb);
    const CvuErrorModel& se = m.step_error;
    escale_step = m.separate_step_error && se.scale.size() == 2 * l + nb ? se.scale
                  : m.separate_step_error                                ? VecX::Ones(2 * l + nb)
                                                                         : escale;
    lower.setZero(2 * l + nb);
    slack.setZero(2 * l + nb);
    predicted.assign(static_cast<std::size_t>(2 * l + nb), 0);
    n_blocks_branch = blocks_of(l);
    n_blocks_bus = blocks_of(nb);
    const auto nblk = static_cast<std::size_t>(2 * n_blocks_branch + n_blocks_bus);
    block_want.assign(nblk, 0);
    block_done.assign(nblk, 0);
  }
};

inline bool is_compatible(const CertifiedCvuModel& m, const CertifiedCvuData& d) noexcept {
  return d.d_real.size() == m.n_units() && d.v.size() == m.n_buses() &&
         d.y.size() == 2 * m.n_branches() + m.n_buses() && d.escale.size() == d.y.size() &&
         d.escale_step.size() == d.y.size() && d.head_margin.size() == 2 * m.n_branches() &&
         d.first_pred.size() == d.y.size() && d.apred.size() == d.y.size() &&
         d.abs_from.rows() == m.n_branches() && d.abs_v.rows() == m.n_buses() &&
         d.abs_from.cols() == m.n_units();
}

namespace detail {

/// Σ_u |s_ku| |ΔP_u| of element `e` (from ends, to ends, buses; L branches) for |ΔP| = `v`:
/// the base of the relative error term (CvuErrorModel).
inline double cvu_abs_term(const CertifiedCvuData& d, Index l, Index e, const VecX& v) noexcept {
  return e < l       ? d.abs_from.row(e).dot(v)
         : e < 2 * l ? d.abs_to.row(e - l).dot(v)
                     : d.abs_v.row(e - 2 * l).dot(v);
}

/// Certified error of element `e`'s step prediction (docs/verifiers.md#step-error): the whole
/// prediction's model applied to the step, or, for a step its own model covers
/// (CertifiedCvuModel::step_error_applies), the smaller of the two bounds (both hold, so the
/// smaller does). `bus`: a voltage (else a flow); `abs_term` = Σ_u |s_eu| |ΔP_step,u|.
inline double cvu_step_error(const CertifiedCvuModel& m, const CertifiedCvuData& d, Index e,
                             bool bus, double abs_term) noexcept {
  const double x = d.norm_step_mw;
  const CvuErrorModel& w = m.error;
  const double ew = std::fma(d.escale[e], bus ? w.voltage_pu(x) : w.flow_mw(x),
                             (bus ? w.voltage_rel : w.flow_rel) * abs_term);
  if (!m.step_error_applies(x)) return ew;
  const CvuErrorModel& s = m.step_error;
  const double es = std::fma(d.escale_step[e], bus ? s.voltage_pu(x) : s.flow_mw(x),
                             (bus ? s.voltage_rel : s.flow_rel) * abs_term);
  return std::min(ew, es);
}

/// Outcome of one element against its bands.
struct CvuElementResult {
  CvuTest failed = CvuTest::none;
  double margin = 0.0;    ///< of the failed test, or the normal-band headroom when passed
  bool outside = false;   ///< took the emergency path
  double worsened = 0.0;  ///< worst settled value's distance past the reference (budget test)
};

/// The rule of the file comment for one element on a band [lo, hi] ⊂ [elo, ehi]: `pred` the
/// predicted value with the proposal, `step` its difference from the alternative's (the
/// counterfactual's, or the setpoints in force), `ref` the measured value at which the element
/// left N (NaN: it is inside N now, the band edge is the reference), `e_alt` the alternative's
/// certified error, `alt_outside_e` whether the alternative's own prediction leaves E with its
/// error (then rejecting would not keep the element inside E: the proposal is judged by its
/// difference alone; likewise for the budget).
inline CvuElementResult cvu_element(double pred, double step, double ref, double lo, double hi,
                                    double elo, double ehi, double e_real, double e_step,
                                    double e_alt, double u, double tau, double budget,
                                    bool alt_outside_e) noexcept {
  CvuElementResult r;
  const double normal = std::min(pred - lo, hi - pred) - e_real - u;
  if (normal >= 0.0) {
    r.margin = normal;
    return r;
  }
  r.outside = true;
  const double emergency = std::min(pred - elo, ehi - pred) - e_real;
  if (!(emergency >= 0.0) && !alt_outside_e) {
    r.failed = CvuTest::emergency;
    r.margin = emergency;
    return r;
  }
  // adverse: the most this step can move the element towards the nearer band edge, its
  // predicted change that way plus its certified error. A step predicted to improve the element
  // by more than its error cannot worsen it; one that improves it by less still may, by the rest.
  const bool high = pred - lo > hi - pred;
  const double adverse = std::max(0.0, (high ? step : -step) + e_step);
  const double mat = tau - adverse;
  if (!(mat >= 0.0)) {
    r.failed = CvuTest::materiality;
    r.margin = mat;
    return r;
  }
  // budget: the worst settled value with the proposal against the value at which the element
  // left N. Judged on the predicted state, so the certified errors of past steps do not add up:
  // what they did is in the measurement the prediction starts from.
  const double from = std::isnan(ref) ? (high ? hi : lo) : ref;
  r.worsened = high ? pred + e_real - from : from - (pred - e_real);
  const double left = budget - r.worsened;
  if (!(left >= 0.0)) {
    const double alt = pred - step;
    const double alt_worsened = high ? alt + e_alt - from : from - (alt - e_alt);
    // the alternative leaves the budget as well: rejecting would not keep it, the proposal is
    // judged by its difference (the materiality above)
    if (!(alt_worsened > budget)) {
      r.failed = CvuTest::budget;
      r.margin = left;
      return r;
    }
  }
  r.margin = normal;
  return r;
}

}  // namespace detail

/// @brief Check of `action` (setpoints, MW, n) against the measurement `obs` and the setpoints
/// in force (docs/verifiers.md#certified-cvu):
///  1. wrong size / non-finite → reject;
///  2. repair: clamp to capacity, then to ±ramp around the setpoints;
///  3. predict every element's settled value from the units' settled output change
///     (settled_output_change) for Δ = clamp(a, p_lo, p_hi) − P_gen measured, and this step's
///     change from the difference of the settled changes of the proposal and of the setpoints in
///     force; a proposal whose imbalance the units' ranges cannot take is rejected
///     (capacity_limit);
///  4. the rule of the file comment; a rejection names the element (branch or bus index; the
///     end and the failed test are in CertifiedCvuData), reason line_overload /
///     voltage_low / voltage_high for the emergency band, line_worsening / voltage_worsening
///     for materiality and budget;
///  5. otherwise a repair verdict when anything was clipped, else pass with the least
///     normal-band headroom (MW) of any branch end.
/// @note noexcept, allocation-free.
namespace detail {
/// `alternative_known`: d.d_step, d.net_alt, d.norm_alt_mw, d.alt_settles and the measured
/// values d.y already hold this alternative's values at this measurement (a repair attempt
/// re-screens with both unchanged).
inline Verdict certified_cvu_screen(const CertifiedCvuModel& m, CertifiedCvuData& d,
                                    const Eigen::Ref<const VecX>& obs,
                                    const Eigen::Ref<const VecX>& setpoints_mw,
                                    const Eigen::Ref<const VecX>& alternative_mw,
                                    Eigen::Ref<VecX> action,
                                    bool alternative_known = false) noexcept {
  GRIDSHIELD_ASSERT(is_compatible(m, d));
  const Index n = m.n_units(), l = m.n_branches(), nb = m.n_buses();
  d.binding = CvuElement::none;
  d.binding_index = -1;
  d.failed_test = CvuTest::none;
  if (action.size() != n || setpoints_mw.size() != n || alternative_mw.size() != n ||
      obs.size() < std::max({m.p_branch_offset + l, m.v_offset + nb, m.theta_offset + nb,
                             m.p_gen_offset + n}))
    return Verdict::rejected(Reason::wrong_size);
  if (!action.allFinite() || !alternative_mw.allFinite())
    return Verdict::rejected(Reason::non_finite);
  // repair
  detail::BoxRepair box;
  for (Index i = 0; i < n; ++i) {
    const double sp = setpoints_mw[i];
    const double v =
        detail::box_repair(action, i, m.p_min_mw[i], m.p_max_mw[i], sp, m.ramp_mw_per_step, box);
    d.d_real[i] = std::clamp(v, m.p_lo_mw[i], m.p_hi_mw[i]) - obs[m.p_gen_offset + i];
  }
  d.clipped_units = box.clipped_units;
  d.max_clip_mw = box.max_clip_mw;
  const Reason repair = box.reason;
  const Index repair_unit = box.unit;
  if (!d.d_real.allFinite()) return Verdict::rejected(Reason::non_finite);
  // where the units settle: with the alternative, and with the proposal
  const auto p_meas = obs.segment(m.p_gen_offset, n);
  if (!alternative_known) {
    for (Index i = 0; i < n; ++i)
      d.d_step[i] = std::clamp(alternative_mw[i], m.p_lo_mw[i], m.p_hi_mw[i]) - p_meas[i];
    if (!d.d_step.allFinite()) return Verdict::rejected(Reason::non_finite);
    d.alt_settles = settled_output_change(d.d_step, p_meas, m.share, m.lambda_mw, m.p_lo_mw,
                                          m.p_hi_mw, d.net_alt);
    d.norm_alt_mw = d.net_alt.lpNorm<1>();
    d.abs_alt = d.net_alt.cwiseAbs();
  }
  d.settles = settled_output_change(d.d_real, p_meas, m.share, m.lambda_mw, m.p_lo_mw, m.p_hi_mw,
                                    d.net_real);
  // the units' ranges cannot take the imbalance: no settled state to certify
  if (!d.settles || !d.alt_settles) return Verdict::rejected(Reason::capacity_limit);
  d.net_step = d.net_real - d.net_alt;
  d.abs_real = d.net_real.cwiseAbs();
  d.abs_step = d.net_step.cwiseAbs();
  d.norm_real_mw = d.net_real.lpNorm<1>();
  d.norm_step_mw = d.net_step.lpNorm<1>();
  d.e_flow_mw = m.error.flow_mw(d.norm_real_mw);
  d.e_voltage_pu = m.error.voltage_pu(d.norm_real_mw);
  const double ea_flow = m.error.flow_mw(d.norm_alt_mw);
  const double ea_volt = m.error.voltage_pu(d.norm_alt_mw);
  // measured values: from-end flows as observed, to-end flows from the measured voltages (once
  // per check: a repair attempt re-screens the same measurement)
  if (!alternative_known) {
    for (Index b = 0; b < nb; ++b)
      d.v[b] = std::polar(obs[m.v_offset + b], obs[m.theta_offset + b]);
    for (Index k = 0; k < l; ++k) {
      const CvuBranch& br = m.branches[static_cast<std::size_t>(k)];
      d.y[k] = obs[m.p_branch_offset + k];
      d.y[l + k] =
          br.on ? (d.v[br.to] * std::conj(br.ytf * d.v[br.from] + br.ytt * d.v[br.to])).real() *
                      m.base_mva
                : 0.0;
    }
    d.y.tail(nb) = obs.segment(m.v_offset, nb);
    // the budgets' references: where each element left N_k (cleared when it is back), from
    // the measurement, whatever the screen goes on to find (a screen that stops at a branch
    // must not leave a bus's reference to a later, worse measurement)
    for (Index e = 0; e < 2 * l; ++e) {
      const Index k = e < l ? e : e - l;
      if (!m.branches[static_cast<std::size_t>(k)].on) continue;
      if (std::abs(d.y[e]) <= m.rate_normal_mw[k])
        d.ref[e] = std::numeric_limits<double>::quiet_NaN();
      else if (std::isnan(d.ref[e]))
        d.ref[e] = std::abs(d.y[e]);
    }
    for (Index b = 0; b < nb; ++b) {
      if (!m.bus_screened[static_cast<std::size_t>(b)]) continue;
      const Index e = 2 * l + b;
      if (d.y[e] >= m.v_normal_lo && d.y[e] <= m.v_normal_hi)
        d.ref[e] = std::numeric_limits<double>::quiet_NaN();
      else if (std::isnan(d.ref[e]))
        d.ref[e] = d.y[e];
    }
  }
  // The shortcut (docs/verifiers.md#certified-cvu, "Latency"): |δ_k| = |s_k·Δ| <= B_k =
  // min(‖s_k‖₂‖Δ‖₂, ‖s_k‖₁‖Δ‖∞), so an element whose measured headroom exceeds
  // (1 + rel) B_k + e + u passes N_k whatever δ_k is (Σ_u |s_ku| |ΔP_u| <= B_k as well), and
  // meets no budget: its prediction is
  // not needed. The others are predicted in blocks of rows, each row by the same Eigen kernel
  // path as the full product (bit-identical). It needs every prediction finite, as the full
  // path checks: y finite and no product able to overflow.
  constexpr Index kB = CertifiedCvuData::kCvuBlock;
  const Index ne = 2 * l + nb, nbb = d.n_blocks_branch, nbv = d.n_blocks_bus;
  const double xr2 = d.net_real.norm(), xri = d.net_real.lpNorm<Eigen::Infinity>();
  const double xsi = d.net_step.lpNorm<Eigen::Infinity>();
  const bool shortcut = d.row_l2.size() == ne && d.row_l1.size() == ne &&
                        static_cast<Index>(d.block_want.size()) == 2 * nbb + nbv &&
                        nbb == CertifiedCvuData::blocks_of(l) &&
                        nbv == CertifiedCvuData::blocks_of(nb) &&
                        static_cast<Index>(d.predicted.size()) == ne && d.lower.size() == ne &&
                        d.slack.size() == ne && (d.y.array().abs() < 1e300).all() &&
                        d.row_l1_max * std::max(xri, xsi) < 1e300;
  auto bound = [&](Index e) { return std::min(d.row_l2[e] * xr2, d.row_l1[e] * xri); };
  constexpr double kSlack = 1e-9;  // relative; rounding is ~1e-15 of the terms
  auto block_of = [](Index r, Index nblk) { return std::min(r / kB, nblk - 1); };
  // predict the wanted blocks of `s` (rows `rows`, elements from `off`, blocks from `blk0`)
  auto predict = [&](const MatX& s, const MatX& sa, Index off, Index rows, Index blk0, Index nblk) {
    for (Index b = 0; b < nblk;) {
      const auto i = static_cast<std::size_t>(blk0 + b);
      if (!d.block_want[i] || d.block_done[i]) {
        ++b;
        continue;
      }
      Index b1 = b;
      while (b1 < nblk && d.block_want[static_cast<std::size_t>(blk0 + b1)] &&
             !d.block_done[static_cast<std::size_t>(blk0 + b1)]) {
        d.block_done[static_cast<std::size_t>(blk0 + b1)] = 1;
        ++b1;
      }
      const Index r0 = b * kB, len = (b1 == nblk ? rows : b1 * kB) - r0;
      d.pred.segment(off + r0, len).noalias() = s.middleRows(r0, len) * d.net_real;
      d.step.segment(off + r0, len).noalias() = s.middleRows(r0, len) * d.net_step;
      d.apred.segment(off + r0, len).noalias() = sa.middleRows(r0, len) * d.abs_real;
      d.pred.segment(off + r0, len) += d.y.segment(off + r0, len);
      std::fill_n(d.predicted.begin() + off + r0, len, std::uint8_t{1});
      b = b1;
    }
  };
  auto done = [&](Index e) { return !shortcut || d.predicted[static_cast<std::size_t>(e)] != 0; };
  // want the blocks (of `nblk` from `blk0`) holding an element (from `off`, `rows` of them)
  // whose lower bound does not exceed its slack plus `above`
  auto want = [&](Index off, Index rows, Index blk0, Index nblk, double above) {
    for (Index b = 0; b < nblk; ++b) {
      const Index r1 = b + 1 == nblk ? rows : (b + 1) * kB;
      bool w = false;
      for (Index r = b * kB; r < r1; ++r) w = w || !(d.lower[off + r] > d.slack[off + r] + above);
      if (w) d.block_want[static_cast<std::size_t>(blk0 + b)] = 1;
    }
  };
  if (shortcut) {
    d.pred.setConstant(std::numeric_limits<double>::quiet_NaN());
    d.step.setConstant(std::numeric_limits<double>::quiet_NaN());
    d.apred.setConstant(std::numeric_limits<double>::quiet_NaN());
    std::fill(d.block_want.begin(), d.block_want.end(), std::uint8_t{0});
    std::fill(d.block_done.begin(), d.block_done.end(), std::uint8_t{0});
    std::fill(d.predicted.begin(), d.predicted.end(), std::uint8_t{0});
    // every element's bound at once (a branch out of service may want a block: harmless)
    for (Index part = 0; part < 2; ++part) {
      const auto ay = d.y.segment(part * l, l).array().abs();
      const auto bk = (d.row_l2.segment(part * l, l).array() * xr2)
                          .min(d.row_l1.segment(part * l, l).array() * xri);
      const auto rn = m.rate_normal_mw.array();
      const auto ef = d.escale.segment(part * l, l).array() * d.e_flow_mw + m.u_flow_mw;
      d.lower.segment(part * l, l) = rn - ay - (1.0 + m.error.flow_rel) * bk - ef;
      d.slack.segment(part * l, l) = kSlack * (rn + ay + bk + ef);
    }
    {
      const auto y = d.y.tail(nb).array();
      const auto bk = (d.row_l2.tail(nb).array() * xr2).min(d.row_l1.tail(nb).array() * xri);
      const auto ev = d.escale.tail(nb).array() * d.e_voltage_pu + m.u_voltage_pu;
      d.lower.tail(nb) =
          (y - m.v_normal_lo).min(m.v_normal_hi - y) - (1.0 + m.error.voltage_rel) * bk - ev;
      d.slack.tail(nb) =
          kSlack * (y.abs() + std::abs(m.v_normal_lo) + std::abs(m.v_normal_hi) + bk + ev);
    }
    want(0, l, 0, nbb, 0.0);
    want(l, l, nbb, nbb, 0.0);
    predict(m.s_from, d.abs_from, 0, l, 0, nbb);
    predict(m.s_to, d.abs_to, l, l, nbb, nbb);
  } else {
    d.pred.head(l).noalias() = m.s_from * d.net_real;
    d.pred.segment(l, l).noalias() = m.s_to * d.net_real;
    d.pred.tail(nb).noalias() = m.s_v * d.net_real;
    d.step.head(l).noalias() = m.s_from * d.net_step;
    d.step.segment(l, l).noalias() = m.s_to * d.net_step;
    d.step.tail(nb).noalias() = m.s_v * d.net_step;
    d.apred.head(l).noalias() = d.abs_from * d.abs_real;
    d.apred.segment(l, l).noalias() = d.abs_to * d.abs_real;
    d.apred.tail(nb).noalias() = d.abs_v * d.abs_real;
    d.pred += d.y;
    if (!d.pred.allFinite() || !d.step.allFinite()) return Verdict::rejected(Reason::non_finite);
  }
  // branch ends (|P| against the ratings), then buses
  double worst = std::numeric_limits<double>::infinity(), least_head = worst;
  Index worst_e = -1, head_e = -1;
  CvuTest worst_t = CvuTest::none;
  d.elements_outside_normal = 0;
  // The errors a_k·e + rel·Σ_u|s_ku||ΔP_u| are formed with std::fma: one rounding, the same in
  // every build and inlining context (two products and a sum may be fused either way under
  // -ffp-contract, which would break the bit-identity test of the fast screen).
  auto branch_end = [&](Index e) {
    const Index k = e < l ? e : e - l;
    const double rn = m.rate_normal_mw[k], re = m.rate_emergency_mw[k];
    const double sgn = d.pred[e] >= 0.0 ? 1.0 : -1.0, a = d.escale[e];
    // |P| on the band [−∞, rn] ⊂ [−∞, re]: magnitude and signed step towards the limit
    const double alt = d.pred[e] - d.step[e];
    const double ea =
        std::fma(a, ea_flow, m.error.flow_rel * detail::cvu_abs_term(d, l, e, d.abs_alt));
    const bool alt_outside = std::abs(alt) + ea > re;
    return detail::cvu_element(
        std::abs(d.pred[e]), sgn * d.step[e], d.ref[e], -std::numeric_limits<double>::infinity(),
        rn, -std::numeric_limits<double>::infinity(), re,
        std::fma(a, d.e_flow_mw, m.error.flow_rel * d.apred[e]),
        detail::cvu_step_error(m, d, e, false, detail::cvu_abs_term(d, l, e, d.abs_step)), ea,
        m.u_flow_mw, m.tau_flow_mw, m.budget_flow_mw, alt_outside);
  };
  for (Index e = 0; e < 2 * l; ++e) {
    const Index k = e < l ? e : e - l;
    if (!m.branches[static_cast<std::size_t>(k)].on) continue;
    if (!done(e)) continue;  // inside N_k with room: passes
    {
      // the normal test of cvu_element, the same arithmetic (min(|P| + ∞, rn − |P|) = rn − |P|):
      // an end that passes it needs nothing else
      const double normal = m.rate_normal_mw[k] - std::abs(d.pred[e]) -
                            (std::fma(d.escale[e], d.e_flow_mw, m.error.flow_rel * d.apred[e])) -
                            m.u_flow_mw;
      if (normal >= 0.0) {
        d.head_margin[e] = normal;
        if (normal < least_head) {
          least_head = normal;
          head_e = e;
        }
        continue;
      }
    }
    const auto r = branch_end(e);
    d.elements_outside_normal += r.outside ? 1 : 0;
    d.head_margin[e] = r.margin;
    if (r.failed != CvuTest::none) {
      if (r.margin < worst) {
        worst = r.margin;
        worst_e = e;
        worst_t = r.failed;
      }
    } else if (r.margin < least_head) {
      least_head = r.margin;
      head_e = e;
    }
  }
  if (worst_t != CvuTest::none) {
    d.binding = worst_e < l ? CvuElement::branch_from : CvuElement::branch_to;
    d.binding_index = worst_e < l ? worst_e : worst_e - l;
    d.failed_test = worst_t;
    d.margin = worst;
    return Verdict::rejected(
        worst_t == CvuTest::emergency ? Reason::line_overload : Reason::line_worsening, worst,
        static_cast<std::int32_t>(d.binding_index));
  }
  if (shortcut) {
    want(2 * l, nb, 2 * nbb, nbv, 0.0);
    predict(m.s_v, d.abs_v, 2 * l, nb, 2 * nbb, nbv);
  }
  double vworst = std::numeric_limits<double>::infinity();
  Index vworst_b = -1;
  bool vhigh = false;
  for (Index b = 0; b < nb; ++b) {
    if (!m.bus_screened[static_cast<std::size_t>(b)]) continue;
    const Index e = 2 * l + b;
    if (!done(e)) continue;  // inside N_k with room: passes
    // the normal test of cvu_element, the same arithmetic: a bus that passes it needs no more
    const double a = d.escale[e];
    if (std::min(d.pred[e] - m.v_normal_lo, m.v_normal_hi - d.pred[e]) -
            (std::fma(a, d.e_voltage_pu, m.error.voltage_rel * d.apred[e])) - m.u_voltage_pu >=
        0.0)
      continue;
    const double alt = d.pred[e] - d.step[e];
    const double ea =
        std::fma(a, ea_volt, m.error.voltage_rel * detail::cvu_abs_term(d, l, e, d.abs_alt));
    const bool alt_outside = alt - ea < m.v_emergency_lo || alt + ea > m.v_emergency_hi;
    const auto r = detail::cvu_element(
        d.pred[e], d.step[e], d.ref[e], m.v_normal_lo, m.v_normal_hi, m.v_emergency_lo,
        m.v_emergency_hi, std::fma(a, d.e_voltage_pu, m.error.voltage_rel * d.apred[e]),
        detail::cvu_step_error(m, d, e, true, detail::cvu_abs_term(d, l, e, d.abs_step)), ea,
        m.u_voltage_pu, m.tau_voltage_pu, m.budget_voltage_pu, alt_outside);
    d.elements_outside_normal += r.outside ? 1 : 0;
    if (r.failed != CvuTest::none && r.margin < vworst) {
      vworst = r.margin;
      vworst_b = b;
      worst_t = r.failed;
      vhigh = d.pred[e] - m.v_normal_lo > m.v_normal_hi - d.pred[e];
    }
  }
  if (worst_t != CvuTest::none) {
    d.binding = CvuElement::bus;
    d.binding_index = vworst_b;
    d.failed_test = worst_t;
    d.margin = vworst;
    const Reason why = worst_t != CvuTest::emergency ? Reason::voltage_worsening
                       : vhigh                       ? Reason::voltage_high
                                                     : Reason::voltage_low;
    return Verdict::rejected(why, vworst, static_cast<std::int32_t>(vworst_b));
  }
  if (shortcut) {
    // accepted: the least headroom of any branch end. A skipped end's headroom is at least its
    // lower bound; the least is at most U, the smallest headroom predicted or upper bound
    // (rn − |y| + B − e − u) of one not predicted. Predict every end whose lower bound is not
    // above U; the others cannot be (or tie) the least.
    double u_head = least_head;
    for (Index e = 0; e < 2 * l; ++e) {
      const Index k = e < l ? e : e - l;
      if (!m.branches[static_cast<std::size_t>(k)].on || done(e)) continue;
      u_head = std::min(u_head, m.rate_normal_mw[k] - std::abs(d.y[e]) + bound(e) -
                                    d.escale[e] * d.e_flow_mw - m.u_flow_mw);
    }
    // every branch block wanted so far is predicted; from here `want` marks the new ones
    std::fill(d.block_want.begin(), d.block_want.begin() + 2 * nbb, std::uint8_t{0});
    bool more = false;
    for (Index e = 0; e < 2 * l; ++e) {
      if (!m.branches[static_cast<std::size_t>(e < l ? e : e - l)].on || done(e)) continue;
      if (!(d.lower[e] > d.slack[e] + u_head + kSlack * std::abs(u_head))) {
        d.block_want[static_cast<std::size_t>(e < l ? block_of(e, nbb)
                                                    : nbb + block_of(e - l, nbb))] = 1;
        more = true;
      }
    }
    if (more) {
      // the newly predicted ends are inside N_k with room (their lower bound is positive):
      // they pass; only their headroom counts
      predict(m.s_from, d.abs_from, 0, l, 0, nbb);
      predict(m.s_to, d.abs_to, l, l, nbb, nbb);
      least_head = std::numeric_limits<double>::infinity();
      head_e = -1;
      for (Index e = 0; e < 2 * l; ++e) {
        const Index k = e < l ? e : e - l;
        if (!m.branches[static_cast<std::size_t>(k)].on || !done(e)) continue;
        if (d.block_want[static_cast<std::size_t>(e < l ? block_of(e, nbb)
                                                        : nbb + block_of(e - l, nbb))]) {
          const auto r = branch_end(e);
          GRIDSHIELD_ASSERT(r.failed == CvuTest::none && !r.outside);
          d.head_margin[e] = r.margin;
        }
        if (d.head_margin[e] < least_head) {
          least_head = d.head_margin[e];
          head_e = e;
        }
      }
    }
  }
  if (head_e >= 0) {
    d.binding = head_e < l ? CvuElement::branch_from : CvuElement::branch_to;
    d.binding_index = head_e < l ? head_e : head_e - l;
  }
  d.margin = least_head;
  if (repair != Reason::none)
    return Verdict::repaired(repair, d.max_clip_mw, static_cast<std::int32_t>(repair_unit));
  return Verdict::pass_with(least_head, static_cast<std::int32_t>(d.binding_index));
}

/// Area totals of `delta` into `out` (one area when the model has no map).
inline void cvu_area_totals(const CertifiedCvuModel& m, const VecX& delta,
                            std::array<double, 64>& out) noexcept {
  out.fill(0.0);
  for (Index u = 0; u < delta.size(); ++u)
    out[m.unit_area.empty() ? 0
                            : static_cast<std::size_t>(m.unit_area[static_cast<std::size_t>(u)])] +=
        delta[u];
}

/// One correction of `action` for the element the last screen rejected: the least-norm move
/// of the units that can still move (inside capacity, ramp and delivery range) that brings the
/// element's failed quantity back by its margin plus 5 %. @return false when no unit can move.
inline bool cvu_correct(const CertifiedCvuModel& m, CertifiedCvuData& d,
                        const Eigen::Ref<const VecX>& setpoints_mw,
                        Eigen::Ref<VecX> action) noexcept {
  const Index l = m.n_branches(), n = m.n_units();
  const Index k = d.binding_index;
  double sigma = 1.0;
  if (d.binding == CvuElement::branch_from) {
    d.row = m.s_from.row(k).transpose();
    sigma = d.pred[k] >= 0 ? 1.0 : -1.0;
  } else if (d.binding == CvuElement::branch_to) {
    d.row = m.s_to.row(k).transpose();
    sigma = d.pred[l + k] >= 0 ? 1.0 : -1.0;
  } else if (d.binding == CvuElement::bus) {
    d.row = m.s_v.row(k).transpose();
    const double v = d.pred[2 * l + k];
    sigma = v - m.v_normal_lo > m.v_normal_hi - v ? 1.0 : -1.0;
  } else {
    return false;
  }
  // the move needed along σ·row: the margin (negative) plus 5 % and a resolution step
  const double tiny = d.binding == CvuElement::bus ? 1e-6 : 1e-3;
  const double need = -(1.05 * d.margin - tiny);  // > 0: how far σ·row·Δa must fall
  // each unit's box: capacity, ramp around the setpoint in force, delivery range
  auto lo_of = [&](Index u) {
    return std::max({m.p_min_mw[u], setpoints_mw[u] - m.ramp_mw_per_step, m.p_lo_mw[u]});
  };
  auto hi_of = [&](Index u) {
    return std::min({m.p_max_mw[u], setpoints_mw[u] + m.ramp_mw_per_step, m.p_hi_mw[u]});
  };
  double norm2 = 0.0;  // over the units that can move the way they must
  for (Index u = 0; u < n; ++u) {
    const double dir = -sigma * d.row[u];  // the sign each unit must move
    if ((dir > 0 && action[u] >= hi_of(u)) || (dir < 0 && action[u] <= lo_of(u))) d.row[u] = 0.0;
    norm2 += d.row[u] * d.row[u];
  }
  if (!(norm2 > 0.0)) return false;
  for (Index u = 0; u < n; ++u)
    action[u] = std::clamp(action[u] - sigma * need * d.row[u] / norm2,
                           std::min(lo_of(u), action[u]), std::max(hi_of(u), action[u]));
  return true;
}
/// True when the last screen's binding element cannot pass by a correction along its row
/// (docs/verifiers.md#repair): its error alone at the present change, a_k (c1 x + c2 x²),
/// leaves its failed test no room — at least the half-width of E_k (emergency) or τ
/// (materiality). A correction moves units along the element's row, away from the proposal,
/// and adds to the change, so to the error. A heuristic for speed: it only ever turns a repair
/// into a rejection.
inline bool cvu_no_room(const CertifiedCvuModel& m, const CertifiedCvuData& d) noexcept {
  const Index l = m.n_branches();
  Index e = -1;
  if (d.binding == CvuElement::branch_from) e = d.binding_index;
  if (d.binding == CvuElement::branch_to) e = l + d.binding_index;
  if (d.binding == CvuElement::bus) e = 2 * l + d.binding_index;
  if (e < 0) return false;
  const double a = d.escale[e];
  const bool bus = d.binding == CvuElement::bus;
  if (d.failed_test == CvuTest::emergency)
    return a * (bus ? d.e_voltage_pu : d.e_flow_mw) >=
           (bus ? 0.5 * (m.v_emergency_hi - m.v_emergency_lo)
                : m.rate_emergency_mw[d.binding_index]);
  if (d.failed_test == CvuTest::materiality) {
    return detail::cvu_step_error(m, d, e, bus, 0.0) >= (bus ? m.tau_voltage_pu : m.tau_flow_mw);
  }
  return false;
}

/// Share of the proposal's area-level redispatch (`d.original` against the setpoints) that
/// `action` keeps: the projection of its area totals on the proposed ones.
inline double cvu_kept(const CertifiedCvuModel& m, CertifiedCvuData& d,
                       const Eigen::Ref<const VecX>& setpoints_mw,
                       const Eigen::Ref<const VecX>& action) noexcept {
  d.row = d.original - setpoints_mw;
  cvu_area_totals(m, d.row, d.area_proposed);
  d.row = action - setpoints_mw;
  cvu_area_totals(m, d.row, d.area_repaired);
  double dot = 0.0, nn = 0.0;
  for (std::size_t a = 0; a < d.area_proposed.size(); ++a) {
    dot += d.area_proposed[a] * d.area_repaired[a];
    nn += d.area_proposed[a] * d.area_proposed[a];
  }
  return nn > 1e-12 ? dot / nn : 1.0;
}
}  // namespace detail

/// @brief The check of the file comment, with repair by projection (docs/verifiers.md#repair):
/// when the screen rejects for an element (not for bad input), the proposal is corrected along
/// that element's sensitivity, within the capacity, ramp and delivery box, and screened again,
/// up to `repair_iterations` times; soundness rests on the re-screen, never on the correction.
/// A correction that keeps less than `repair_min_kept` of the proposal's area redispatch is
/// refused. A repaired proposal returns a repair verdict with the first rejection's reason and
/// element (CertifiedCvuData says how many steps and what share was kept); an unrepairable one
/// is rejected as the first screen found it, the action restored.
/// @note noexcept, allocation-free.
inline Verdict certified_cvu_check(const CertifiedCvuModel& m, CertifiedCvuData& d,
                                   const Eigen::Ref<const VecX>& obs,
                                   const Eigen::Ref<const VecX>& setpoints_mw,
                                   const Eigen::Ref<const VecX>& alternative_mw,
                                   Eigen::Ref<VecX> action) noexcept {
  d.repair_steps = 0;
  d.repair_kept = 1.0;
  d.repair_alpha = 1.0;
  d.repaired_kind = CvuElement::none;
  const Verdict first =
      detail::certified_cvu_screen(m, d, obs, setpoints_mw, alternative_mw, action);
  const bool element_reject =
      first.kind == VerdictKind::reject &&
      (first.reason == Reason::line_overload || first.reason == Reason::line_worsening ||
       first.reason == Reason::voltage_low || first.reason == Reason::voltage_high ||
       first.reason == Reason::voltage_worsening);
  if (!element_reject || (m.repair_iterations == 0 && m.repair_shrink == 0)) return first;
  // keep the box-repaired proposal and the first rejection's details, and its screen's data
  // (restored below instead of screening it again)
  d.original = action;
  d.first_d_real = d.d_real;
  d.first_net_real = d.net_real;
  d.first_net_step = d.net_step;
  d.first_pred = d.pred;
  d.first_step = d.step;
  d.first_apred = d.apred;
  const bool settles0 = d.settles;
  const double norm_real0 = d.norm_real_mw, norm_step0 = d.norm_step_mw;
  const double e_flow0 = d.e_flow_mw, e_voltage0 = d.e_voltage_pu;
  const CvuTest test0 = d.failed_test;
  const Index outside0 = d.elements_outside_normal;
  const CvuElement kind0 = d.binding;
  const Index elem0 = d.binding_index;
  const double margin0 = d.margin;
  for (int it = 0; it < m.repair_iterations; ++it) {
    if (m.repair_early_stop && detail::cvu_no_room(m, d)) break;
    if (!detail::cvu_correct(m, d, setpoints_mw, action)) break;
    // a correction that keeps too little is refused if accepted: do not screen it
    if (m.repair_early_stop) {
      const double kept = detail::cvu_kept(m, d, setpoints_mw, action);
      if (kept < m.repair_min_kept) {
        d.repair_kept = kept;
        break;
      }
    }
    ++d.repair_steps;
    const Verdict v =
        detail::certified_cvu_screen(m, d, obs, setpoints_mw, alternative_mw, action, true);
    if (v.kind == VerdictKind::reject) continue;
    // accepted: does it keep the area-level redispatch?
    d.repair_kept = detail::cvu_kept(m, d, setpoints_mw, action);
    if (d.repair_kept < m.repair_min_kept) {
      break;
    }
    d.repaired_kind = kind0;
    return Verdict::repaired(first.reason, margin0, static_cast<std::int32_t>(elem0));
  }
  // shrink towards the alternative: the step scaled by α (what the alternative does at α = 0
  // passes every element test, docs/verifiers.md#counterfactual)
  for (int j = 1; j <= m.repair_shrink; ++j) {
    const double alpha = std::pow(m.repair_shrink_min, static_cast<double>(j) / m.repair_shrink);
    action = alternative_mw + alpha * (d.original - alternative_mw);
    ++d.repair_steps;
    const Verdict v =
        detail::certified_cvu_screen(m, d, obs, setpoints_mw, alternative_mw, action, true);
    if (v.kind == VerdictKind::reject) continue;
    d.repair_kept = detail::cvu_kept(m, d, setpoints_mw, action);
    if (d.repair_kept < m.repair_min_kept) break;
    d.repair_alpha = alpha;
    d.repaired_kind = kind0;
    return Verdict::repaired(first.reason, margin0, static_cast<std::int32_t>(elem0));
  }
  // unrepairable: restore the proposal, and the data of its own screen (the attempts left
  // theirs). Screening the restored proposal again would give the same: the same measurement,
  // the budgets' references already updated; it is already inside its box, so
  // nothing is clipped.
  action = d.original;
  d.d_real = d.first_d_real;
  d.net_real = d.first_net_real;
  d.net_step = d.first_net_step;
  d.pred = d.first_pred;
  d.step = d.first_step;
  d.apred = d.first_apred;
  d.settles = settles0;
  d.norm_real_mw = norm_real0;
  d.norm_step_mw = norm_step0;
  d.e_flow_mw = e_flow0;
  d.e_voltage_pu = e_voltage0;
  d.binding = kind0;
  d.binding_index = elem0;
  d.failed_test = test0;
  d.margin = margin0;
  d.elements_outside_normal = outside0;
  d.clipped_units = 0;
  d.max_clip_mw = 0.0;
  return first;
}

/// @brief The certified CVU as a verifier; owns its model and data.
class CertifiedCvu {
 public:
  static constexpr const char* name = "cvu";

  /// @throws ConfigError as `validate`.
  explicit CertifiedCvu(CertifiedCvuModel m) : m_(std::move(m)) {
    validate(m_);
    d_ = CertifiedCvuData(m_);
  }

  template <CvuPlant P>
  Verdict check(const P& plant, const VecX& obs, VecX& action) noexcept {
    return certified_cvu_check(m_, d_, obs, plant.setpoints(), plant.setpoints(), action);
  }

  /// @brief The check judged against `counterfactual`, the action that acts if this one is
  /// rejected (the fallback's, docs/verifiers.md#counterfactual): the step an element is judged by
  /// with is the proposal's difference from it, and an element the counterfactual would take
  /// out of its emergency band as well is judged by that difference alone
  /// (docs/verifiers.md#certified-cvu). The counterfactual itself is never rejected for an
  /// element.
  template <CvuPlant P>
  Verdict check(const P& plant, const VecX& obs, VecX& action,
                const VecX& counterfactual) noexcept {
    return certified_cvu_check(m_, d_, obs, plant.setpoints(), counterfactual, action);
  }

  /// @brief New sensitivities, ratings and limits of the same dimensions (after a topology
  /// change or load drift); the budgets' references are kept. Not for the hot path.
  /// @throws ConfigError on a dimension mismatch or invalid model (the model is unchanged).
  void refresh(CertifiedCvuModel next) {
    validate(next);
    if (next.n_units() != m_.n_units() || next.n_branches() != m_.n_branches() ||
        next.n_buses() != m_.n_buses())
      throw ConfigError("CertifiedCvu::refresh: dimensions differ from the model's");
    m_ = std::move(next);
    d_.prepare(m_);
  }

  [[nodiscard]] const CertifiedCvuModel& model() const noexcept { return m_; }
  [[nodiscard]] const CertifiedCvuData& data() const noexcept { return d_; }

 private:
  CertifiedCvuModel m_;
  CertifiedCvuData d_;
};

}  // namespace gridshield::verify
