// SPDX-License-Identifier: MIT
// The certified CVU of the NPCC shield against oracles it does not share code with for its
// decision (docs/verifiers.md#oracle): the re-solved nonlinear quasi-static network
// (power::QuasiStaticOracle) at loads 0.8, 1.0 and 1.2, and the dynamic plant itself held for
// 30 s. Soundness: no accepted proposal crosses an emergency limit or worsens an element outside
// its normal band by more than tau. Non-vacuity: false rejections <= 5 %. A mutant CVU with one
// sensitivity row zeroed must be caught by the same judge.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "gridshield/npcc/shield_loop.hpp"

using namespace gridshield;

namespace cvu_oracle_test {

constexpr auto L = power::Npcc140Plant::kLayout;

/// The oracle's verdict on a (repaired) proposal a, judged from the true settled values.
struct Judge {
  bool violates = false;    ///< crosses E, or worsens an element outside N by more than tau
  bool acceptable = false;  ///< the rule with exact values (no error) would accept it
};

Judge judge(const verify::CertifiedCvuModel& m, const VecX& y,
            const power::QuasiStaticSolution& s) {
  Judge j;
  j.acceptable = true;
  const Index l = m.n_branches(), nb = m.n_buses();
  auto element = [&](double meas, double truth, double lo, double hi, double elo, double ehi,
                     double tau) {
    if (truth >= lo && truth <= hi) return;
    const bool high = truth > hi;
    const double adverse = std::max(0.0, high ? truth - meas : meas - truth);
    const bool bad = truth < elo || truth > ehi || adverse > tau + 1e-9;
    j.violates = j.violates || bad;
    j.acceptable = j.acceptable && !bad;
  };
  constexpr double inf = std::numeric_limits<double>::infinity();
  for (Index k = 0; k < l; ++k) {
    if (!m.branches[static_cast<std::size_t>(k)].on) continue;
    element(std::abs(y[k]), std::abs(s.s_from[k].real() * m.base_mva), -inf, m.rate_normal_mw[k],
            -inf, m.rate_emergency_mw[k], m.tau_flow_mw);
    element(std::abs(y[l + k]), std::abs(s.s_to[k].real() * m.base_mva), -inf, m.rate_normal_mw[k],
            -inf, m.rate_emergency_mw[k], m.tau_flow_mw);
  }
  for (Index b = 0; b < nb; ++b)
    if (m.bus_screened[static_cast<std::size_t>(b)])
      element(y[2 * l + b], s.vm[b], m.v_normal_lo, m.v_normal_hi, m.v_emergency_lo,
              m.v_emergency_hi, m.tau_voltage_pu);
  return j;
}

struct Tally {
  int samples = 0, accepted = 0, repaired = 0, unsound = 0, oracle_ok = 0, false_reject = 0,
      no_solution = 0;
};

/// Screens `a` with a fresh CVU (no budget spent) and judges it with the oracle.
void screen(const verify::CertifiedCvuModel& m, const power::Npcc140Plant& plant,
            const power::QuasiStaticOracle& oracle, const VecX& obs, VecX a, Tally& t) {
  verify::CertifiedCvu cvu(m);
  const Verdict v = cvu.check(plant, obs, a);
  const VecX delivered = a.cwiseMax(m.p_lo_mw).cwiseMin(m.p_hi_mw);
  const auto sol = oracle.solve(delivered - obs.segment(L.p_gen, L.n_gen));
  ++t.samples;
  if (!sol.converged) {  // no settled state: only a rejection is right
    ++t.no_solution;
    if (v.kind != VerdictKind::reject) ++t.unsound;
    return;
  }
  const Judge j = judge(m, cvu.data().y, sol);
  const bool acc = v.kind != VerdictKind::reject;
  t.accepted += acc ? 1 : 0;
  t.repaired += cvu.data().repair_steps > 0 && acc ? 1 : 0;
  t.unsound += acc && j.violates ? 1 : 0;
  t.oracle_ok += j.acceptable ? 1 : 0;
  t.false_reject += !acc && j.acceptable ? 1 : 0;
}

/// Proposals of the kinds the issue names: random at four step sizes, sensitivity-aligned on
/// the most loaded elements, and on the acceptance boundary (bisection on the CVU's verdict).
Tally sample_at(double load, int per_kind, std::uint32_t seed,
                const verify::CertifiedCvuModel* mutant = nullptr) {
  power::Npcc140PlantConfig cfg;
  cfg.load_scale = load;
  power::Npcc140Plant plant(cfg);
  const verify::CertifiedCvuModel m = mutant ? *mutant : npcc::certified_cvu_model(plant);
  const power::QuasiStaticOracle oracle(power::quasi_static_from_dae(plant.dae()));
  VecX obs;
  plant.observe(obs);
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  std::uniform_real_distribution<double> ud(0.0, 1.0);
  Tally t;
  const VecX& sp = plant.setpoints();
  for (double sigma : {0.1, 1.0, 5.0, 20.0})
    for (int i = 0; i < per_kind; ++i) {
      VecX a = sp;
      for (Index u = 0; u < a.size(); ++u) a[u] += sigma * nd(rng);
      screen(m, plant, oracle, obs, a, t);
    }
  // aligned: push a random loaded branch end or bus towards its nearer limit with its top units
  const auto aligned = [&](int i) {
    const Index l = m.n_branches(), ne = 2 * l + m.n_buses();
    const Index e = static_cast<Index>(i * 7919) % ne;
    VecX row = e < l       ? VecX(m.s_from.row(e))
               : e < 2 * l ? VecX(m.s_to.row(e - l))
                           : VecX(m.s_v.row(e - 2 * l));
    VecX dir = VecX::Zero(row.size());
    for (int r = 0; r < 4; ++r) {
      Index u;
      row.cwiseAbs().maxCoeff(&u);
      dir[u] = row[u] >= 0 ? 1.0 : -1.0;
      row[u] = 0.0;
    }
    return dir;
  };
  for (int i = 0; i < per_kind; ++i) {
    const VecX dir = aligned(i);
    VecX a = sp + (5.0 + 295.0 * ud(rng) * ud(rng)) * dir;
    screen(m, plant, oracle, obs, a, t);
  }
  // boundary: the largest multiple of an aligned direction the rule accepts without repair
  // (bisection), just inside
  verify::CertifiedCvuModel m0 = m;
  m0.repair_iterations = 0;
  for (int i = 0; i < per_kind / 4; ++i) {
    const VecX dir = aligned(i + 1000);
    double lo = 0.0, hi = 300.0;
    for (int it = 0; it < 30; ++it) {
      const double mid = 0.5 * (lo + hi);
      verify::CertifiedCvu cvu(m0);
      VecX a = sp + mid * dir;
      (cvu.check(plant, obs, a).kind != VerdictKind::reject ? lo : hi) = mid;
    }
    if (lo > 0.0) screen(m0, plant, oracle, obs, VecX(sp + lo * dir), t);
  }
  return t;
}

/// The three load levels, sampled once and shared by the soundness and non-vacuity cases.
const std::array<Tally, 3>& tallies() {
  static const std::array<Tally, 3> t{sample_at(0.8, 640, 17), sample_at(1.0, 640, 17),
                                      sample_at(1.2, 640, 17)};
  return t;
}
constexpr std::array<double, 3> kLoads{0.8, 1.0, 1.2};

TEST_CASE("certified CVU: sound against the re-solved network (>= 10,000 proposals)") {
  Tally all;
  for (std::size_t i = 0; i < kLoads.size(); ++i) {
    const double load = kLoads[i];
    const Tally& t = tallies()[i];
    std::printf(
        "  load %.1f: %d proposals, %d accepted (%d after a repair), %d unsound, %d false "
        "rejects of %d acceptable, %d without a settled state\n",
        load, t.samples, t.accepted, t.repaired, t.unsound, t.false_reject, t.oracle_ok,
        t.no_solution);
    CHECK(t.unsound == 0);
    all.samples += t.samples;
  }
  CHECK(all.samples >= 10000);
}

// The non-vacuity targets. With the certified error the fit measures today (linear in
// ||delta||_1, set by valve-limit kinks and the unsettled plant at high load: see
// docs/verifiers.md#certified-error) they are not met; these cases run and report, marked
// may_fail, until a sharper error form meets them.
TEST_CASE("certified CVU: false rejections against the oracle at most 5 % (target)" *
          doctest::may_fail()) {
  for (std::size_t i = 0; i < kLoads.size(); ++i) {
    const Tally& t = tallies()[i];
    std::printf("  load %.1f: false rejections %.1f %% of %d acceptable\n", kLoads[i],
                100.0 * t.false_reject / std::max(1, t.oracle_ok), t.oracle_ok);
    CHECK(t.false_reject <= 0.05 * t.oracle_ok);
  }
}

// Non-vacuity: met since the error is chosen per load band (docs/verifiers.md#load-bands);
// before, the all-level margin refused these at buses outside their normal band.
TEST_CASE("certified CVU: a random 0.1 MW action at 0.8x load passes") {
  power::Npcc140PlantConfig cfg;
  cfg.load_scale = 0.8;
  power::Npcc140Plant plant(cfg);
  auto cvu = npcc::make_certified_cvu(plant);
  VecX obs;
  plant.observe(obs);
  std::mt19937 rng(5);
  std::normal_distribution<double> nd(0.0, 0.1);
  for (int i = 0; i < 50; ++i) {
    VecX a = plant.setpoints();
    for (Index u = 0; u < a.size(); ++u) a[u] += nd(rng);
    CHECK(cvu.check(plant, obs, a).kind != VerdictKind::reject);
  }
}

TEST_CASE("certified CVU: the oracle judge catches a zeroed sensitivity row (mutant)") {
  // the mutant forgets how units move the most loaded branch at 1.2x load
  power::Npcc140PlantConfig cfg;
  cfg.load_scale = 1.2;
  power::Npcc140Plant plant(cfg);
  verify::CertifiedCvuModel m = npcc::certified_cvu_model(plant);
  VecX obs;
  plant.observe(obs);
  Index k;
  (obs.segment(L.p_branch, L.n_branch).cwiseAbs().array() / m.rate_emergency_mw.array())
      .maxCoeff(&k);
  m.s_from.row(k).setZero();
  m.s_to.row(k).setZero();
  // without the certified error, whose margin would hide the mutant: this tests the judge
  m.error = verify::CvuErrorModel{};
  const Tally t = sample_at(1.2, 200, 23, &m);
  CHECK(t.unsound > 0);
}

TEST_CASE("certified CVU: predictions hold on the dynamic plant after 30 s") {
  // the plant mismatch the certified error covers (docs/verifiers.md#certified-error)
  std::mt19937 rng(9);
  std::normal_distribution<double> nd(0.0, 1.0);
  for (int i = 0; i < 3; ++i) {
    power::Npcc140Plant plant;
    const verify::CertifiedCvuModel m = npcc::certified_cvu_model(plant);
    verify::CertifiedCvu cvu(m);
    VecX obs;
    plant.observe(obs);
    VecX a = plant.setpoints();
    for (Index u = 0; u < a.size(); ++u) a[u] += 6.0 * nd(rng);
    cvu.check(plant, obs, a);
    const auto& d = cvu.data();
    const Index l = m.n_branches();
    // every element's prediction (the screen skips those it proves inside N_k)
    VecX pred(2 * l + m.n_buses());
    pred.head(l) = d.y.head(l) + m.s_from * d.net_real;
    pred.tail(m.n_buses()) = d.y.tail(m.n_buses()) + m.s_v * d.net_real;
    // the relative term's base, Σ_u |s_ku| |ΔP_u| (docs/verifiers.md#certified-error)
    VecX base(2 * l + m.n_buses());
    base.head(l) = m.s_from.cwiseAbs() * d.net_real.cwiseAbs();
    base.tail(m.n_buses()) = m.s_v.cwiseAbs() * d.net_real.cwiseAbs();
    const double ef = d.e_flow_mw, ev = d.e_voltage_pu;
    for (int s = 0; s < 300; ++s) REQUIRE(plant.step(a) == StepStatus::ok);
    plant.observe(obs);
    double worst_f = 0, worst_v = 0;  // error beyond the relative term, over the own bound
    // each element's error beyond its relative term, against its own a_k (c1 x + c2 x²)
    // (docs/verifiers.md#certified-error)
    for (Index k = 0; k < l; ++k)
      worst_f =
          std::max(worst_f, (std::abs(obs[L.p_branch + k] - pred[k]) - m.error.flow_rel * base[k]) /
                                (m.error.scale_of(k) * ef));
    for (Index b = 0; b < m.n_buses(); ++b)
      if (m.bus_screened[static_cast<std::size_t>(b)])
        worst_v = std::max(worst_v, (std::abs(obs[L.v + b] - pred[2 * l + b]) -
                                     m.error.voltage_rel * base[2 * l + b]) /
                                        (m.error.scale_of(2 * l + b) * ev));
    std::printf(
        "  DAE after 30 s: ||d||_1 %.0f MW, largest error / own bound: flows %.3f, voltages "
        "%.3f\n",
        d.norm_real_mw, worst_f, worst_v);
    CHECK(worst_f <= 1.0);
    CHECK(worst_v <= 1.0);
  }
}

TEST_CASE("certified CVU: the settled change shares an imbalance as the re-solved model does") {
  // At load 1.18 the scaled dispatch leaves units without a governor at capacity; their share
  // of an imbalance is damping, which neither the plant nor the quasi-static model limits. A
  // CVU that stopped them at capacity erred linearly, 0.05 MW of flow per MW of change
  // (docs/verifiers.md#settled-change); the linearisation itself errs by about 1e-4 MW/MW at
  // 5 MW.
  power::Npcc140PlantConfig cfg;
  cfg.load_scale = 1.18;
  power::Npcc140Plant plant(cfg);
  const VecX sp = plant.setpoints();
  for (int k = 0; k < 300; ++k) REQUIRE(plant.step(sp) == StepStatus::ok);
  const npcc::CvuLinearModel lin = npcc::cvu_linear_model(plant);
  const power::QuasiStaticModel& qm = lin.qs;
  const Index n = qm.n_units();
  const VecX p0 = power::quasi_static_outputs(qm) * qm.base_mva;
  int ungoverned_at_capacity = 0;
  for (Index u = 0; u < n; ++u)
    ungoverned_at_capacity +=
        !plant.unit_governed(u) && lin.share[u] > 0 && p0[u] >= plant.p_max_mw()[u] - 1e-6;
  REQUIRE(ungoverned_at_capacity > 0);  // the case this test is about
  const power::QuasiStaticSolution r0 = power::quasi_static_solve(qm, VecX::Zero(n));
  REQUIRE(r0.converged);
  std::mt19937 rng(18);
  std::normal_distribution<double> nd(0.0, 1.0);
  double worst = 0.0;
  VecX net(n);
  for (int t = 0; t < 20; ++t) {
    VecX d(n);
    for (Index u = 0; u < n; ++u)
      d[u] = qm.units[static_cast<std::size_t>(u)].in_service ? nd(rng) : 0.0;
    d *= 5.0 / d.lpNorm<1>();
    for (Index u = 0; u < n; ++u)
      d[u] = std::clamp(std::clamp(p0[u] + d[u], plant.p_min_mw()[u], plant.p_max_mw()[u]),
                        lin.p_lo_mw[u], lin.p_hi_mw[u]) -
             p0[u];
    REQUIRE(verify::settled_output_change(d, p0, lin.share, lin.lambda_mw, lin.p_lo_mw, lin.p_hi_mw,
                                          net));
    const power::QuasiStaticSolution r = power::quasi_static_solve(qm, d);
    REQUIRE(r.converged);
    const VecX truth = (r.s_from - r0.s_from).real() * qm.base_mva;
    worst = std::max(worst, (truth - lin.s_from * net).lpNorm<Eigen::Infinity>() / d.lpNorm<1>());
  }
  std::printf("  load 1.18, %d ungoverned units at capacity: worst flow error %.2e MW/MW\n",
              ungoverned_at_capacity, worst);
  CHECK(worst < 2e-3);
}

// A target the CVU does not meet yet (docs/verifiers.md#settled-change): a unit at its valve
// limit has no share of an imbalance in the quasi-static model, in either direction, so the CVU
// predicts 0 where a TGOV1 at VMAX closes its valve when the others' outputs must fall. Both
// repairs measured so far raised the closed loop's interventions at load 1.1 and were not kept:
// the share kept in the model (the linearisation then takes the free side of the kink) and, on
// top of it, a one-sided linearisation (one lambda per direction).
TEST_CASE("certified CVU: units at a valve limit back off on the plant as predicted (target)" *
          doctest::may_fail()) {
  // At load 1.1 seven governed units sit at VMAX; 10 MW more at one unit lowers the others'
  // outputs (the plant moved unit 17 by -0.51 MW where the CVU predicts 0).
  power::Npcc140PlantConfig cfg;
  cfg.load_scale = 1.1;
  power::Npcc140Plant plant(cfg), base(cfg);
  const VecX sp = plant.setpoints();
  for (int k = 0; k < 300; ++k) {
    REQUIRE(plant.step(sp) == StepStatus::ok);
    REQUIRE(base.step(sp) == StepStatus::ok);
  }
  const npcc::CvuLinearModel lin = npcc::cvu_linear_model(plant);
  const Index n = lin.qs.n_units();
  VecX obs;
  plant.observe(obs);
  const VecX p0 = obs.segment(L.p_gen, n);
  std::vector<Index> at_vmax;
  for (Index u = 0; u < n; ++u)
    if (plant.unit_governed(u) && lin.qs.units[static_cast<std::size_t>(u)].in_service &&
        p0[u] >= lin.p_hi_mw[u] - 1e-6)
      at_vmax.push_back(u);
  REQUIRE(at_vmax.size() >= 3);
  // the largest governed unit clear of its limits takes the step
  Index mover = -1;
  for (Index u = 0; u < n; ++u)
    if (plant.unit_governed(u) && p0[u] < lin.p_hi_mw[u] - 20.0 &&
        (mover < 0 || lin.share[u] > lin.share[mover]))
      mover = u;
  REQUIRE(mover >= 0);
  VecX d = VecX::Zero(n);
  d[mover] = 10.0;
  VecX net(n);
  REQUIRE(verify::settled_output_change(d, p0, lin.share, lin.lambda_mw, lin.p_lo_mw, lin.p_hi_mw,
                                        net));
  const VecX a = sp + d;
  for (int k = 0; k < 300; ++k) {
    REQUIRE(plant.step(a) == StepStatus::ok);
    REQUIRE(base.step(sp) == StepStatus::ok);
  }
  VecX o0;
  plant.observe(obs);
  base.observe(o0);
  const VecX real = obs.segment(L.p_gen, n) - o0.segment(L.p_gen, n);
  double worst = 0.0, moved = 0.0;
  for (Index u : at_vmax) {
    worst = std::max(worst, std::abs(real[u] - net[u]));
    moved = std::max(moved, -real[u]);
  }
  std::printf("  load 1.1: %zu units at VMAX back off by up to %.3f MW, predicted within %.3f MW\n",
              at_vmax.size(), moved, worst);
  CHECK(moved > 0.2);  // the case this test is about: they do move
  CHECK(worst < 0.1);
}

}  // namespace cvu_oracle_test
