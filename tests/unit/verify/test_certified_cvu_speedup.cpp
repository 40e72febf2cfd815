// SPDX-License-Identifier: MIT
// The certified CVU's fast screen (docs/verifiers.md#certified-cvu, "Latency") against the
// implementation it replaced, kept here as `reference` (verbatim but for the budget, judged on the
// predicted state in both since the rule changed): on thousands of checks of the
// real NPCC plant (the tuned AGC in closed loop after load steps, as proposal and as
// counterfactual, and DT-like random proposals of 0.5-100 MW per unit, with the committed error
// model and with smaller ones so that passes, repairs and budgets all occur), the verdicts,
// reasons, elements and margins, the repaired actions, the budgets and every prediction the
// fast screen makes are bit for bit the reference's.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include "gridshield/npcc/certified_cvu_builder.hpp"
#include "gridshield/npcc/shield_loop.hpp"

namespace certified_cvu_speedup_test {
namespace gv = gridshield::verify;
using gridshield::Index;
using gridshield::MatX;
using gridshield::Reason;
using gridshield::VecX;
using gridshield::Verdict;
using gridshield::VerdictKind;
using gv::CertifiedCvuData;
using gv::CertifiedCvuModel;
using gv::CvuBranch;
using gv::CvuElement;
using gv::CvuErrorModel;
using gv::CvuTest;
using gv::settled_output_change;

namespace reference {
// The screen, correction and check as they were before the fast screen (commit 99b46c8), with
// the per-element error scale a_k since the certified error became per element (the rule
// changed in both), the budgets' references set from the measurement for every element (both),
// the relative error term on Σ_u |s_ku| |ΔP_u| instead of |δ_k| (both; the same helper,
// gv::detail::cvu_abs_term) and without the repair's early stop (compared separately below).
inline Verdict screen(const CertifiedCvuModel& m, CertifiedCvuData& d,
                      const Eigen::Ref<const VecX>& obs, const Eigen::Ref<const VecX>& setpoints_mw,
                      const Eigen::Ref<const VecX>& alternative_mw, Eigen::Ref<VecX> action,
                      bool alternative_known = false) noexcept {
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
  gv::detail::BoxRepair box;
  for (Index i = 0; i < n; ++i) {
    const double sp = setpoints_mw[i];
    const double v = gv::detail::box_repair(action, i, m.p_min_mw[i], m.p_max_mw[i], sp,
                                            m.ramp_mw_per_step, box);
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
  // measured values: from-end flows as observed, to-end flows from the measured voltages
  for (Index b = 0; b < nb; ++b) d.v[b] = std::polar(obs[m.v_offset + b], obs[m.theta_offset + b]);
  for (Index k = 0; k < l; ++k) {
    const CvuBranch& br = m.branches[static_cast<std::size_t>(k)];
    d.y[k] = obs[m.p_branch_offset + k];
    d.y[l + k] =
        br.on ? (d.v[br.to] * std::conj(br.ytf * d.v[br.from] + br.ytt * d.v[br.to])).real() *
                    m.base_mva
              : 0.0;
  }
  d.y.tail(nb) = obs.segment(m.v_offset, nb);
  // the budgets' references from the measurement, for every element (since the repair's early
  // stop: a screen that stops at a branch no longer leaves the buses' references unset)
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
  // branch ends (|P| against the ratings), then buses
  double worst = std::numeric_limits<double>::infinity(), least_head = worst;
  Index worst_e = -1, head_e = -1;
  CvuTest worst_t = CvuTest::none;
  d.elements_outside_normal = 0;
  for (Index e = 0; e < 2 * l; ++e) {
    const Index k = e < l ? e : e - l;
    if (!m.branches[static_cast<std::size_t>(k)].on) continue;
    const double rn = m.rate_normal_mw[k], re = m.rate_emergency_mw[k];
    const double sgn = d.pred[e] >= 0.0 ? 1.0 : -1.0;
    // |P| on the band [−∞, rn] ⊂ [−∞, re]: magnitude and signed step towards the limit
    const double alt = d.pred[e] - d.step[e], a = m.error.scale_of(e);
    const double ea =
        std::fma(a, ea_flow, m.error.flow_rel * gv::detail::cvu_abs_term(d, l, e, d.abs_alt));
    const bool alt_outside = std::abs(alt) + ea > re;
    const auto r = gv::detail::cvu_element(
        std::abs(d.pred[e]), sgn * d.step[e], d.ref[e], -std::numeric_limits<double>::infinity(),
        rn, -std::numeric_limits<double>::infinity(), re,
        std::fma(a, d.e_flow_mw, m.error.flow_rel * d.apred[e]),
        gv::detail::cvu_step_error(m, d, e, false, gv::detail::cvu_abs_term(d, l, e, d.abs_step)),
        ea, m.u_flow_mw, m.tau_flow_mw, m.budget_flow_mw, alt_outside);
    d.elements_outside_normal += r.outside ? 1 : 0;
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
  const Index best_branch_e = head_e;
  double vworst = std::numeric_limits<double>::infinity();
  Index vworst_b = -1;
  bool vhigh = false;
  for (Index b = 0; b < nb; ++b) {
    if (!m.bus_screened[static_cast<std::size_t>(b)]) continue;
    const Index e = 2 * l + b;
    const double alt = d.pred[e] - d.step[e], a = m.error.scale_of(e);
    const double ea =
        std::fma(a, ea_volt, m.error.voltage_rel * gv::detail::cvu_abs_term(d, l, e, d.abs_alt));
    const bool alt_outside = alt - ea < m.v_emergency_lo || alt + ea > m.v_emergency_hi;
    const auto r = gv::detail::cvu_element(
        d.pred[e], d.step[e], d.ref[e], m.v_normal_lo, m.v_normal_hi, m.v_emergency_lo,
        m.v_emergency_hi, std::fma(a, d.e_voltage_pu, m.error.voltage_rel * d.apred[e]),
        gv::detail::cvu_step_error(m, d, e, true, gv::detail::cvu_abs_term(d, l, e, d.abs_step)),
        ea, m.u_voltage_pu, m.tau_voltage_pu, m.budget_voltage_pu, alt_outside);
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
  if (best_branch_e >= 0) {
    d.binding = best_branch_e < l ? CvuElement::branch_from : CvuElement::branch_to;
    d.binding_index = best_branch_e < l ? best_branch_e : best_branch_e - l;
  }
  d.margin = least_head;
  if (repair != Reason::none)
    return Verdict::repaired(repair, d.max_clip_mw, static_cast<std::int32_t>(repair_unit));
  return Verdict::pass_with(least_head, static_cast<std::int32_t>(d.binding_index));
}

inline bool correct(const CertifiedCvuModel& m, CertifiedCvuData& d,
                    const Eigen::Ref<const VecX>& setpoints_mw, Eigen::Ref<VecX> action) noexcept {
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

inline Verdict check(const CertifiedCvuModel& m, CertifiedCvuData& d,
                     const Eigen::Ref<const VecX>& obs, const Eigen::Ref<const VecX>& setpoints_mw,
                     const Eigen::Ref<const VecX>& alternative_mw,
                     Eigen::Ref<VecX> action) noexcept {
  d.repair_steps = 0;
  d.repair_kept = 1.0;
  d.repaired_kind = CvuElement::none;
  const Verdict first = screen(m, d, obs, setpoints_mw, alternative_mw, action);
  const bool element_reject =
      first.kind == VerdictKind::reject &&
      (first.reason == Reason::line_overload || first.reason == Reason::line_worsening ||
       first.reason == Reason::voltage_low || first.reason == Reason::voltage_high ||
       first.reason == Reason::voltage_worsening);
  if (!element_reject || m.repair_iterations == 0) return first;
  // keep the box-repaired proposal and the first rejection's details
  d.original = action;
  const CvuElement kind0 = d.binding;
  const Index elem0 = d.binding_index;
  const double margin0 = d.margin;
  for (int it = 0; it < m.repair_iterations; ++it) {
    if (!correct(m, d, setpoints_mw, action)) break;
    ++d.repair_steps;
    const Verdict v = screen(m, d, obs, setpoints_mw, alternative_mw, action, true);
    if (v.kind == VerdictKind::reject) continue;
    // accepted: does it keep the area-level redispatch?
    d.row = d.original - setpoints_mw;
    gv::detail::cvu_area_totals(m, d.row, d.area_proposed);
    d.row = action - setpoints_mw;
    gv::detail::cvu_area_totals(m, d.row, d.area_repaired);
    double dot = 0.0, nn = 0.0;
    for (std::size_t a = 0; a < d.area_proposed.size(); ++a) {
      dot += d.area_proposed[a] * d.area_repaired[a];
      nn += d.area_proposed[a] * d.area_proposed[a];
    }
    d.repair_kept = nn > 1e-12 ? dot / nn : 1.0;
    if (d.repair_kept < m.repair_min_kept) {
      break;
    }
    d.repaired_kind = kind0;
    return Verdict::repaired(first.reason, margin0, static_cast<std::int32_t>(elem0));
  }
  // unrepairable: restore the proposal, and the data of its own screen (the attempts left theirs;
  // the same measurement and references: the same rejection, element and margin as `first`)
  action = d.original;
  const int steps = d.repair_steps;
  const double kept = d.repair_kept;
  (void)screen(m, d, obs, setpoints_mw, alternative_mw, action, true);
  d.repair_steps = steps;
  d.repair_kept = kept;
  return first;
}

}  // namespace reference

/// Bitwise equality of doubles (NaN equal to NaN, +0 unequal to −0).
bool same(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

/// The fast check and the reference side by side, each with its own data (state across steps).
struct Pair {
  const CertifiedCvuModel& m;
  CertifiedCvuData fast, ref;
  int checks = 0, kinds[3] = {0, 0, 0}, repaired = 0, budget = 0, skipped = 0, predicted = 0;
  /// With the early stop (m.repair_early_stop): repairs the reference made that the early stop
  /// gave up (a rejection instead), and the reference's repairs by projection.
  int lost = 0, ref_repaired = 0;
  explicit Pair(const CertifiedCvuModel& model) : m(model), fast(model), ref(model) {}

  /// Checks `action` both ways; @return the fast one's verdict and repaired action.
  Verdict check(const VecX& obs, const VecX& sp, const VecX& alt, VecX& action) {
    VecX a_ref = action;
    const Verdict v = gv::certified_cvu_check(m, fast, obs, sp, alt, action);
    const Verdict w = reference::check(m, ref, obs, sp, alt, a_ref);
    ++checks;
    ++kinds[static_cast<int>(v.kind)];
    repaired += fast.repair_steps > 0 && v.kind == VerdictKind::repair ? 1 : 0;
    budget += fast.failed_test == CvuTest::budget ? 1 : 0;
    const bool early = m.repair_early_stop;
    ref_repaired += ref.repair_steps > 0 && w.kind == VerdictKind::repair ? 1 : 0;
    if (early && v.kind == VerdictKind::reject && w.kind == VerdictKind::repair &&
        ref.repair_steps > 0) {
      // the early stop gave up a repair: the fast check's rejection is its first screen's
      ++lost;
      REQUIRE(fast.repair_steps <= ref.repair_steps);
      return v;
    }
    CAPTURE(early);
    CAPTURE(static_cast<int>(v.kind));
    CAPTURE(static_cast<int>(w.kind));
    CAPTURE(v.margin);
    CAPTURE(w.margin);
    CAPTURE(fast.repair_steps);
    CAPTURE(ref.repair_steps);
    CAPTURE(m.error.scale.size());
    CAPTURE(static_cast<int>(fast.failed_test));
    CAPTURE(static_cast<int>(ref.failed_test));
    CAPTURE(fast.binding_index);
    CAPTURE(ref.binding_index);
    CAPTURE(fast.margin);
    CAPTURE(ref.margin);
    CAPTURE(v.margin - w.margin);
    CAPTURE(checks);
    REQUIRE(v.kind == w.kind);
    REQUIRE(v.reason == w.reason);
    REQUIRE(v.element == w.element);
    REQUIRE(same(v.margin, w.margin));
    for (Index i = 0; i < action.size(); ++i) REQUIRE(same(action[i], a_ref[i]));
    REQUIRE(fast.binding == ref.binding);
    REQUIRE(fast.binding_index == ref.binding_index);
    REQUIRE(fast.failed_test == ref.failed_test);
    REQUIRE(same(fast.margin, ref.margin));
    if (early) {
      // fewer corrections tried; what is kept is only known for those tried
      REQUIRE(fast.repair_steps <= ref.repair_steps);
      if (v.kind == VerdictKind::repair) REQUIRE(same(fast.repair_kept, ref.repair_kept));
    } else {
      REQUIRE(fast.repair_steps == ref.repair_steps);
      REQUIRE(same(fast.repair_kept, ref.repair_kept));
    }
    REQUIRE(fast.repaired_kind == ref.repaired_kind);
    REQUIRE(fast.elements_outside_normal == ref.elements_outside_normal);
    REQUIRE(fast.clipped_units == ref.clipped_units);
    REQUIRE(same(fast.max_clip_mw, ref.max_clip_mw));
    REQUIRE(fast.settles == ref.settles);
    REQUIRE(same(fast.norm_real_mw, ref.norm_real_mw));
    REQUIRE(same(fast.e_flow_mw, ref.e_flow_mw));
    for (Index e = 0; e < fast.y.size(); ++e) {
      REQUIRE(same(fast.y[e], ref.y[e]));
      REQUIRE(same(fast.ref[e], ref.ref[e]));
      // a prediction the fast screen skipped is NaN; every one it made is the reference's
      if (std::isnan(fast.pred[e])) {
        ++skipped;
        REQUIRE(std::isnan(fast.step[e]));
        REQUIRE(std::isnan(fast.apred[e]));
      } else {
        ++predicted;
        REQUIRE(same(fast.pred[e], ref.pred[e]));
        REQUIRE(same(fast.step[e], ref.step[e]));
        REQUIRE(same(fast.apred[e], ref.apred[e]));
      }
    }
    return v;
  }
};

/// The NPCC model with its certified error scaled by `k` (the committed one rejects almost
/// every step; smaller ones let proposals pass and repairs succeed).
CertifiedCvuModel scaled(const CertifiedCvuModel& m0, double k, double tau_k = 1.0,
                         bool early_stop = false) {
  CertifiedCvuModel m = m0;
  m.repair_early_stop = early_stop;
  for (CvuErrorModel* e : {&m.error, &m.step_error}) {
    e->flow_c1 *= k;
    e->flow_c2 *= k;
    e->voltage_c1 *= k;
    e->voltage_c2 *= k;
  }
  m.tau_flow_mw *= tau_k;
  m.tau_voltage_pu *= tau_k;
  return m;
}

TEST_CASE("CertifiedCvu fast screen: bit-identical to the reference on the NPCC plant") {
  namespace gp = gridshield::power;
  gp::Npcc140Plant plant;
  const CertifiedCvuModel m0 = gridshield::npcc::certified_cvu_model(plant);
  auto fb = gridshield::npcc::make_fallback(plant);
  std::vector<CertifiedCvuModel> models;
  for (double k : {1.0, 0.1, 0.01, 0.0}) models.push_back(scaled(m0, k));
  models.push_back(scaled(m0, 0.01, 0.05));  // small materiality: budgets and worsening
  {
    // the global form (no per-element scale), as for a case without a fit
    CertifiedCvuModel g = scaled(m0, 0.1);
    g.error.scale.resize(0);
    g.step_error.scale.resize(0);
    models.push_back(g);
  }
  {
    // the step bounded by the whole prediction's error (no separate step model)
    CertifiedCvuModel w = scaled(m0, 0.1);
    w.separate_step_error = false;
    models.push_back(w);
  }
  // the repair's early stop against the reference without it
  for (double k : {1.0, 0.1, 0.01}) models.push_back(scaled(m0, k, 1.0, true));
  std::vector<Pair> pairs;
  pairs.reserve(models.size() + 2);
  for (const auto& m : models) pairs.emplace_back(m);
  std::mt19937_64 rng(17);
  std::normal_distribution<double> nd(0.0, 1.0);
  const Index n = m0.n_units();
  VecX obs, agc(n), a(n);
  // load steps during the run: the AGC moves the units, the operating point moves
  gp::dynamics::Event e1{0.5, gp::dynamics::EventKind::load_step, 20};
  e1.p_mw = 600.0;
  plant.schedule(e1);
  gp::dynamics::Event e2{6.0, gp::dynamics::EventKind::load_step, 60};
  e2.p_mw = -400.0;
  plant.schedule(e2);
  VecX sp_applied = plant.setpoints();  // what each pair's loop has in force
  const double sigmas[] = {0.5, 2.0, 5.0, 20.0, 100.0};
  for (int t = 0; t < 60; ++t) {
    plant.observe(obs);
    REQUIRE(fb.act(obs, agc) == gridshield::ActStatus::ok);
    const VecX sp = plant.setpoints();
    for (auto& p : pairs) {
      // the AGC's own action (a smooth model-based controller), plain and as counterfactual
      a = agc;
      (void)p.check(obs, sp, sp, a);
      for (double s : sigmas) {
        // DT-like: the AGC's action plus noise, judged against the AGC as the counterfactual,
        // and a random redispatch around the setpoints judged plainly
        a = agc + s * VecX::NullaryExpr(n, [&] { return nd(rng); });
        (void)p.check(obs, sp, agc, a);
        a = sp + s * VecX::NullaryExpr(n, [&] { return nd(rng); });
        (void)p.check(obs, sp, sp, a);
      }
    }
    // the plant applies the AGC's action
    REQUIRE(plant.step(agc) == gridshield::StepStatus::ok);
  }
  // a stream where the accepted proposal is applied: the budgets bind
  for (auto& p : pairs) {
    VecX spp = plant.setpoints();
    plant.observe(obs);
    for (int t = 0; t < 40; ++t) {
      a = spp + 3.0 * VecX::NullaryExpr(n, [&] { return nd(rng); });
      const Verdict v = p.check(obs, spp, spp, a);
      if (v.kind != VerdictKind::reject) spp = a;
    }
  }
  (void)sp_applied;
  // an outage: the model re-linearised with a branch out of service (its ends are not screened)
  plant.schedule(
      gp::dynamics::Event{plant.time_s() + 0.05, gp::dynamics::EventKind::branch_trip, 5});
  for (int t = 0; t < 3; ++t) REQUIRE(plant.step(plant.setpoints()) == gridshield::StepStatus::ok);
  const CertifiedCvuModel m_out = scaled(gridshield::npcc::certified_cvu_model(plant), 1.0);
  REQUIRE(!m_out.branches[5].on);
  const CertifiedCvuModel m_out_small = scaled(m_out, 0.01);
  pairs.emplace_back(m_out);
  pairs.emplace_back(m_out_small);
  plant.observe(obs);
  REQUIRE(fb.act(obs, agc) == gridshield::ActStatus::ok);
  for (std::size_t i = pairs.size() - 2; i < pairs.size(); ++i)
    for (int c = 0; c < 150; ++c) {
      const double s = sigmas[c % 5];
      a = plant.setpoints() + s * VecX::NullaryExpr(n, [&] { return nd(rng); });
      (void)pairs[i].check(obs, plant.setpoints(), c % 2 ? agc : plant.setpoints(), a);
    }
  int checks = 0, pass = 0, repair = 0, reject = 0, repaired = 0, budget = 0;
  long skipped = 0, predicted = 0;
  int lost = 0, early_ref_repaired = 0;
  for (const auto& p : pairs) {
    if (p.m.repair_early_stop) {
      lost += p.lost;
      early_ref_repaired += p.ref_repaired;
    }
    checks += p.checks;
    pass += p.kinds[static_cast<int>(VerdictKind::pass)];
    repair += p.kinds[static_cast<int>(VerdictKind::repair)];
    reject += p.kinds[static_cast<int>(VerdictKind::reject)];
    repaired += p.repaired;
    budget += p.budget;
    skipped += p.skipped;
    predicted += p.predicted;
  }
  std::printf(
      "  fast vs reference CVU: %d checks (%d pass, %d repair of which %d by projection, %d "
      "reject, %d budget), %ld element predictions skipped, %ld made: all identical\n",
      checks, pass, repair, repaired, reject, budget, skipped, predicted);
  std::printf(
      "  early stop: %d of the reference's %d repairs by projection given up (a rejection "
      "instead), every other verdict identical\n",
      lost, early_ref_repaired);
  CHECK(early_ref_repaired > 0);
  // not vacuous: every path ran, and the shortcut skipped and made predictions
  CHECK(checks >= 3500);
  CHECK(pass > 100);
  CHECK(repaired > 10);
  CHECK(reject > 100);
  CHECK(skipped > 0);
  CHECK(predicted > 0);
}

}  // namespace certified_cvu_speedup_test
