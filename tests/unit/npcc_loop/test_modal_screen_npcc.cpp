// SPDX-License-Identifier: MIT
// The modal screen (stage 3, docs/verifiers.md#modal) on the NPCC plant with the tuned AGC: the
// first-order ζ of the tracked inter-area modes against exact eigen-solves of the closed loop
// with the gain (the measured error the margin certifies), a destabilising-gain mutant rejected
// within seconds of a load step in a three-stage shield, and the fallback itself and small
// random noise never rejected.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Eigenvalues>

#include "gridshield/eval/protocol.hpp"
#include "gridshield/npcc/modal_screen_builder.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/shield/shielded_controller.hpp"
#include "gridshield/verify/modal_screen.hpp"

namespace modal_npcc_test {
using namespace gridshield;
using power::Npcc140Plant;
constexpr auto kL = Npcc140Plant::kLayout;

/// A policy that is the fallback plus a gain on each area's ACE, spread by the fallback's
/// participation, plus optional Gaussian noise per unit: proposal − counterfactual = g P ACE + n.
struct GainMutant {
  control::PidAgc inner;
  double gain = 0.0;      ///< MW per MW of the area's ACE, every step
  double noise_mw = 0.0;  ///< σ per unit
  std::mt19937_64 rng{11};
  std::normal_distribution<double> nd{0.0, 1.0};
  static constexpr const char* name = "gain_mutant";
  ActStatus act(const VecX& obs, VecX& out) noexcept {
    const ActStatus s = inner.act(obs, out);
    const auto& m = inner.model();
    for (Index i = 0; i < out.size(); ++i) {
      const Index a = m.unit_area[static_cast<std::size_t>(i)];
      out[i] += gain * m.participation[i] * obs[kL.ace + a];
      if (noise_mw > 0) out[i] += noise_mw * nd(rng);
    }
    return s;
  }
  void reset() noexcept { inner.reset(); }
  void on_applied(const VecX& a) noexcept { inner.on_applied(a); }
};

/// The stages, built once for the default plant (time 0).
struct Stages {
  control::PidAgc fallback;
  verify::CertifiedCvu cvu;
  verify::CounterfactualTwin twin;
  verify::ModalScreen modal;
  npcc::ModalLoop loop;
};
inline const Stages& stages() {
  static const Stages s = [] {
    const Npcc140Plant plant;
    control::PidAgc fb = npcc::make_fallback(plant);
    npcc::ModalLoop ml = npcc::modal_loop(plant, fb);
    verify::ModalScreen modal = npcc::make_modal_screen(plant, fb);
    return Stages{fb, npcc::make_certified_cvu(plant), npcc::make_counterfactual_twin(plant),
                  std::move(modal), std::move(ml)};
  }();
  return s;
}

/// ζ of tracked mode i in the exact loop Φ + B_d G C_d, followed from G = 0 in `n` steps (the
/// eigenvalue nearest the last one at each step).
inline std::vector<double> exact_zetas(const Stages& s, const VecX& g, int n = 3) {
  const auto& m = s.modal.model();
  std::vector<std::complex<double>> mu(m.mu.data(), m.mu.data() + m.n_modes());
  for (int k = 1; k <= n; ++k) {
    const MatX phi = s.loop.loop.phi + s.loop.b_d * ((double(k) / n) * g).asDiagonal() * s.loop.c_d;
    Eigen::EigenSolver<MatX> es(phi, false);
    const Eigen::VectorXcd ev = es.eigenvalues();
    for (auto& x : mu) {
      Index best = 0;
      for (Index j = 1; j < ev.size(); ++j)
        if (std::abs(ev[j] - x) < std::abs(ev[best] - x)) best = j;
      x = ev[best];
    }
  }
  std::vector<double> z;
  for (Index i = 0; i < m.n_modes(); ++i)
    z.push_back(verify::modal_zeta(mu[static_cast<std::size_t>(i)], m.dt_s, m.branch_rad_per_s[i]));
  return z;
}
inline double predicted_zeta(const verify::ModalScreenModel& m, Index i, const VecX& g) {
  std::complex<double> mu = m.mu[i];
  for (Index p = 0; p < m.n_groups; ++p) mu += g[p] * m.dmu_dg(i, p);
  return verify::modal_zeta(mu, m.dt_s, m.branch_rad_per_s[i]);
}

TEST_CASE("npcc::make_modal_screen: first-order ζ against exact eigen-solves of the loop") {
  const Stages& s = stages();
  const auto& m = s.modal.model();
  REQUIRE(m.n_modes() >= 1);
  for (Index i = 0; i < m.n_modes(); ++i)
    std::printf("modal: tracked mode %ld: %.3f Hz, zeta %.4f under the fallback\n",
                static_cast<long>(i), m.freq_hz[i], m.zeta0[i]);
  const npcc::ModalSettings set;
  std::vector<VecX> gains;
  for (double g : {-0.1, -0.05, -0.02, 0.02, 0.05, 0.1}) gains.push_back(VecX::Constant(6, g));
  for (Index a : {1, 4, 5})
    for (double g : {-0.1, 0.1}) {
      VecX v = VecX::Zero(6);
      v[a] = g;
      gains.push_back(v);
    }
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  for (int k = 0; k < 3; ++k) gains.push_back(VecX::NullaryExpr(6, [&] { return u(rng); }));
  double err_near = 0.0, err_all = 0.0, ratio = 0.0;
  for (const VecX& g : gains) {
    const std::vector<double> ze = exact_zetas(s, g);
    const double g2 = g.cwiseAbs().maxCoeff() * g.cwiseAbs().maxCoeff();
    for (Index i = 0; i < m.n_modes(); ++i) {
      const double zp = predicted_zeta(m, i, g), e = std::abs(zp - ze[static_cast<std::size_t>(i)]);
      err_all = std::max(err_all, e);
      if (zp <= 0.1) {  // where the rule can fire (a rejection needs ζ_pred < 0.03)
        err_near = std::max(err_near, e);
        ratio = std::max(ratio, e / g2);
      }
    }
  }
  std::printf(
      "modal: first-order zeta error over %zu gains |g| <= 0.1: %.4f where zeta_pred <= 0.1  "
      "(max error / |g|^2 = %.2f), %.4f over all modes\n",
      gains.size(), err_near, ratio, err_all);
  CHECK(ratio <= set.error_per_gain2);
  // the mutant's gain (-0.1 on every area's ACE, every step) really destabilises the loop, and the
  // first-order prediction says so
  const VecX bad = VecX::Constant(6, -0.1);
  const std::vector<double> ze = exact_zetas(s, bad);
  CHECK(*std::min_element(ze.begin(), ze.end()) < 0.0);
  double zp = 1.0;
  for (Index i = 0; i < m.n_modes(); ++i) zp = std::min(zp, predicted_zeta(m, i, bad));
  CHECK(zp < set.zeta_floor - m.margin - set.error_per_gain2 * 0.01);
}

struct RunResult {
  int modal_rejects = 0, first_reject_step = -1, other_rejects = 0, modal_checks = 0;
  double min_slack = 1e9, gain_lo = 0.0, gain_hi = 0.0;  ///< ĝ at the end
  Reason other_reason = Reason::none;  ///< of the first step an earlier stage rejected
};
/// A shield made by `make(plant)` whose stage `Stage` is the modal screen, 300 MW load step at
/// NYISO's largest load bus at 1 s, 7 s run.
template <std::size_t Stage, class Make>
inline RunResult run_chain(Make make) {
  Npcc140Plant plant;
  power::dynamics::Event e{1.0, power::dynamics::EventKind::load_step,
                           eval::largest_load_bus(plant.network(), "NYISO")};
  e.p_mw = 300.0;
  e.q_mvar = eval::load_step_q_mvar(plant.network(), 300.0);
  plant.schedule(e);
  auto shield = make(plant);
  VecX obs, act(48);
  RunResult r;
  for (int k = 0; k < 70; ++k) {
    plant.observe(obs);
    const auto& rec = shield.step(obs, act);
    if (rec.stages_run == Stage + 1) {
      ++r.modal_checks;
      const Verdict& v = rec.verdicts[Stage];
      r.min_slack = std::min(r.min_slack, v.margin);
      if (!v.accepted()) {
        CHECK(v.reason == Reason::damping);
        ++r.modal_rejects;
        if (r.first_reject_step < 0) r.first_reject_step = k;
      }
    } else if (rec.rejecting_stage != kNoStage) {
      if (r.other_rejects++ == 0) r.other_reason = rec.fallback_reason;
    }
    REQUIRE(plant.step(act) == StepStatus::ok);
  }
  const VecX& g = shield.template verifier<Stage>().data().gain;
  r.gain_lo = g.minCoeff();
  r.gain_hi = g.maxCoeff();
  return r;
}

/// The modal screen alone as the shield's chain, or as stage 3 after the CVU and the twin:
///   ShieldedController<Npcc140Plant, Policy, PidAgc, CertifiedCvu, CounterfactualTwin,
///                      ModalScreen>(plant, policy, fallback, cvu, twin, modal)
inline RunResult run_shield(GainMutant policy, bool three_stages = false) {
  const Stages& s = stages();
  if (three_stages)
    return run_chain<2>([&](const Npcc140Plant& plant) {
      return ShieldedController<Npcc140Plant, GainMutant, control::PidAgc, verify::CertifiedCvu,
                                verify::CounterfactualTwin, verify::ModalScreen>(
          plant, std::move(policy), s.fallback, s.cvu, s.twin, s.modal);
    });
  return run_chain<0>([&](const Npcc140Plant& plant) {
    return ShieldedController<Npcc140Plant, GainMutant, control::PidAgc, verify::ModalScreen>(
        plant, std::move(policy), s.fallback, s.modal);
  });
}

TEST_CASE("npcc::make_modal_screen as stage 3 rejects a destabilising gain after a load step") {
  const Stages& s = stages();
  GainMutant bad{s.fallback};
  bad.gain = -0.1;
  const RunResult r = run_shield(bad);
  std::printf(
      "modal: mutant g = -0.1: %d modal rejects of %d checks, first at %.1f s (step at "
      "1.0 s), least slack %.4f, final gain estimate %.4f..%.4f\n",
      r.modal_rejects, r.modal_checks, r.first_reject_step * 0.1, r.min_slack, r.gain_lo,
      r.gain_hi);
  REQUIRE(r.first_reject_step >= 0);
  CHECK(r.first_reject_step >= 10);  // nothing before the event
  CHECK(r.first_reject_step <= 40);  // within 3 s of it
  CHECK(r.modal_rejects >= 20);
}

TEST_CASE("npcc::make_modal_screen as stage 3 after the CVU and the twin") {
  const Stages& s = stages();
  for (double g : {0.0, -0.1}) {
    GainMutant p{s.fallback};
    p.gain = g;
    const RunResult r = run_shield(p, true);
    std::printf(
        "modal: three stages, g = %.1f: %d modal rejects of %d checks, %d steps rejected "
        "by stages 1-2 (first: %s)\n",
        g, r.modal_rejects, r.modal_checks, r.other_rejects,
        std::string(to_string(r.other_reason)).c_str());
    if (g == 0.0) CHECK(r.modal_checks == 70);
  }
}

TEST_CASE("npcc::make_modal_screen never rejects the fallback itself or small random noise") {
  const Stages& s = stages();
  for (double noise : {0.0, 2.0}) {
    GainMutant p{s.fallback};
    p.noise_mw = noise;
    const RunResult r = run_shield(p);
    std::printf(
        "modal: fallback + noise %.0f MW: %d modal rejects of %d checks, least slack %.4f\n", noise,
        r.modal_rejects, r.modal_checks, r.min_slack);
    CAPTURE(noise);
    CHECK(r.modal_rejects == 0);
    CHECK(r.modal_checks >= 60);
  }
  static_assert(VerifierFor<verify::ModalScreen, Npcc140Plant>);
}

/// The default shield (npcc::make_shield, the modal screen as stage 3) on `policy`, 300 MW load
/// step at NYISO's largest load bus at 1 s, 7 s run: steps per stage verdict.
struct DefaultRun {
  int first_intervention = -1, first_damping = -1, damping = 0, interventions = 0;
  int reached_stage3 = 0, stage3_rejects = 0;
  int would_reject = 0;  ///< steps whose sampled estimate stage 3 would reject, reached or not
  int first_would = -1;
  double gain_lo = 0.0, gain_hi = 0.0;
};
inline DefaultRun run_default(GainMutant policy, const npcc::ShieldSettings& ss = {}) {
  Npcc140Plant plant;
  power::dynamics::Event e{1.0, power::dynamics::EventKind::load_step,
                           eval::largest_load_bus(plant.network(), "NYISO")};
  e.p_mw = 300.0;
  e.q_mvar = eval::load_step_q_mvar(plant.network(), 300.0);
  plant.schedule(e);
  auto shield = npcc::make_shield(plant, std::move(policy), ss);
  npcc::ShieldRefresher refresher(plant, ss);
  VecX obs, act(48);
  DefaultRun r;
  for (int k = 0; k < 70; ++k) {
    plant.observe(obs);
    const auto& rec = shield.step(obs, act);
    if (rec.actor == Actor::fallback) {
      ++r.interventions;
      if (r.first_intervention < 0) r.first_intervention = k;
    }
    if (rec.fallback_reason == Reason::damping) {
      ++r.damping;
      if (r.first_damping < 0) r.first_damping = k;
    }
    // stage 3's rule on this step's sample (ModalScreen::sample when an earlier stage rejected)
    const auto& modal = shield.verifier<2>();
    if (modal.enabled() && !verify::modal_verdict(modal.model(), modal.data()).accepted())
      if (r.would_reject++ == 0) r.first_would = k;
    REQUIRE(plant.step(act) == StepStatus::ok);
    refresher.maybe_refresh(shield, plant);
  }
  const auto& st = shield.counters().stages[2];
  r.reached_stage3 = static_cast<int>(st.total());
  r.stage3_rejects = static_cast<int>(st.reject);
  const VecX& g = shield.verifier<2>().data().gain;
  if (g.size() > 0) {
    r.gain_lo = g.minCoeff();
    r.gain_hi = g.maxCoeff();
  }
  return r;
}

TEST_CASE("npcc::make_shield: the destabilising gain is rejected within 3 s of a load step") {
  static_assert(std::is_same_v<
                std::remove_cvref_t<decltype(npcc::make_shield(std::declval<const Npcc140Plant&>(),
                                                               std::declval<GainMutant>())
                                                 .template verifier<2>())>,
                verify::ModalScreen>);
  const Stages& s = stages();
  GainMutant bad{s.fallback};
  bad.gain = -0.1;
  const DefaultRun r = run_default(bad);
  std::printf(
      "modal: make_shield, mutant g = -0.1: first intervention at %.1f s (step at 1.0 s), %d "
      "interventions of 70 steps, %d by damping (first at %.1f s); stage 3 reached on %d "
      "steps, %d rejects; its rule would reject %d steps (first at %.1f s); gain estimate "
      "%.4f..%.4f (sampled on "
      "every step)\n",
      r.first_intervention * 0.1, r.interventions, r.damping, r.first_damping * 0.1,
      r.reached_stage3, r.stage3_rejects, r.would_reject, r.first_would * 0.1, r.gain_lo,
      r.gain_hi);
  REQUIRE(r.first_intervention >= 0);
  CHECK(r.first_intervention >= 10);  // nothing before the event
  CHECK(r.first_intervention <= 40);  // within 3 s of it
  CHECK(r.interventions >= 20);
  // stage 3 on its own: its rule rejects the sampled law within 3 s of the step, whether or not
  // the CVU got there first (the CVU rejects it from 1.0 s on today)
  CHECK(r.would_reject >= 20);
  CHECK(r.first_would >= 10);
  CHECK(r.first_would <= 40);
  // the screen learns the law from every proposal, also those the CVU rejected
  CHECK(r.gain_hi < -0.05);
}

TEST_CASE("npcc::make_shield: stage 3 never rejects the tuned AGC or small noise on it") {
  const Stages& s = stages();
  for (double noise : {0.0, 2.0}) {
    GainMutant p{s.fallback};
    p.noise_mw = noise;
    const DefaultRun r = run_default(p);
    std::printf(
        "modal: make_shield, fallback + noise %.0f MW: stage 3 reached on %d steps, %d rejects, "
        "%d steps its rule would reject; %d interventions in all\n",
        noise, r.reached_stage3, r.stage3_rejects, r.would_reject, r.interventions);
    CAPTURE(noise);
    CHECK(r.stage3_rejects == 0);
    CHECK(r.damping == 0);
    CHECK(r.would_reject == 0);  // also on the steps the CVU rejected (it sees every sample)
    if (noise == 0.0) CHECK(r.reached_stage3 == 70);
  }
}

TEST_CASE("npcc::ShieldSettings::modal_stage = false switches stage 3 off") {
  const Stages& s = stages();
  GainMutant bad{s.fallback};
  bad.gain = -0.1;
  npcc::ShieldSettings off;
  off.modal_stage = false;
  const DefaultRun r = run_default(bad, off);
  CHECK(r.damping == 0);
  CHECK(r.stage3_rejects == 0);
  CHECK(r.gain_lo == 0.0);  // nothing sampled
}

TEST_CASE("npcc::ModalRefresher re-linearises after a branch trip and keeps the estimate") {
  Npcc140Plant plant;
  const Stages& s = stages();
  verify::ModalScreen modal(s.modal.model());
  npcc::ModalRefresher refresher(plant, npcc::ModalSettings{});
  VecX obs, a(48), cf = plant.setpoints();
  plant.observe(obs);
  for (int k = 0; k < 5; ++k) {
    a = cf + VecX::Constant(48, 1.0 + k);
    (void)modal.check(plant, obs, a, cf);
  }
  const double w = modal.data().weight, syd = modal.data().s_yd.sum();
  CHECK_FALSE(refresher.maybe_refresh(modal, plant, s.fallback));  // nothing changed
  // the least loaded in-service branch whose loss keeps the network connected: trip branch 0's
  // parallel or any branch the plant survives; use the protocol's tie-trip event
  Index br = -1;
  for (const auto& ep : eval::make_protocol(plant.network()))
    for (const auto& e : ep.events)
      if (e.kind == power::dynamics::EventKind::branch_trip && br < 0) br = e.index;
  REQUIRE(br >= 0);
  plant.schedule({plant.time_s() + 0.05, power::dynamics::EventKind::branch_trip, br});
  REQUIRE(plant.step(plant.setpoints()) == StepStatus::ok);
  REQUIRE(refresher.needs_refresh(plant));
  CHECK(refresher.maybe_refresh(modal, plant, s.fallback));
  CHECK(refresher.refreshes() == 1);
  CHECK(modal.data().weight == w);
  CHECK(modal.data().s_yd.sum() == syd);
  CHECK_FALSE(refresher.needs_refresh(plant));
  // the modes moved with the network
  double moved = 0.0;
  for (Index i = 0; i < std::min(modal.model().n_modes(), s.modal.model().n_modes()); ++i)
    moved = std::max(moved, std::abs(modal.model().mu[i] - s.modal.model().mu[i]));
  CHECK(moved > 0.0);
}

TEST_CASE("npcc::make_modal_screen: settings errors name the field") {
  const Stages& s = stages();
  npcc::ModalSettings bad;
  bad.window_s = 0.05;
  CHECK_THROWS_WITH_AS(npcc::modal_screen_model(s.loop, bad), doctest::Contains("window_s"),
                       ConfigError);
}
}  // namespace modal_npcc_test
