// SPDX-License-Identifier: MIT
// Tests of verify::CounterfactualTwin (docs/verifiers.md#twin-v2) on a toy plant with a closed
// form: one machine with a governor, 2H x' = g - D x - d/S, T g' = u/S - g - K x (x = Δf/f0).
#include <doctest/doctest.h>

#include <cmath>
#include <complex>
#include <random>

#include "gridshield/concepts/verifier.hpp"
#include "gridshield/shield/shielded_controller.hpp"
#include "gridshield/verify/counterfactual_twin.hpp"

namespace cf_twin_unit {
using namespace gridshield;
using namespace gridshield::verify;
using Cplx = std::complex<double>;

constexpr double kH = 4.0, kD = 1.0, kK = 20.0, kT = 0.5, kS = 1000.0, kF0 = 60.0;
constexpr double kBias = -10.0;  // MW / 0.1 Hz: ΔACE = -10 B Δf
constexpr Index kUnits = 2;

/// Observation: [f_coi, P_gen (2), ACE (1)].
struct ToyPlant {
  using Observation = VecX;
  using Action = VecX;
  VecX sp = VecX::Constant(kUnits, 200.0);
  double rocof = 0.0;
  const VecX& setpoints() const noexcept { return sp; }
  double rocof_hz_per_s() const noexcept { return rocof; }
  void observe(Observation&) const noexcept {}
  StepStatus step(const Action&) noexcept { return StepStatus::ok; }
  Index action_dim() const noexcept { return kUnits; }
  Index observation_dim() const noexcept { return 4; }
  void clamp_action(Action&) const noexcept {}
};

/// The toy model's twin: unit 0 moves the governor by 1 MW per MW, unit 1 by 0.5.
inline CounterfactualTwinModel toy_model(Index k_steps = 200, Index m_fit = 100) {
  CounterfactualTwinModel m;
  m.n_units = kUnits;
  m.n_areas = 1;
  m.n_steps = k_steps;
  m.n_fit = m_fit;
  m.dt_s = 0.1;
  m.f0_hz = kF0;
  m.f_offset = 0;
  m.p_gen_offset = 1;
  m.ace_offset = 3;
  m.error = {1e-4, 1e-6, 0.0};
  MatX a(2, 2), b(2, kUnits), cf(1, 2), cace(1, 2);
  a << -kD / (2 * kH), 1.0 / (2 * kH), -kK / kT, -1.0 / kT;
  b << 0.0, 0.0, 1.0 / (kT * kS), 0.5 / (kT * kS);
  VecX e(2);
  e << -1.0 / (2 * kH * kS), 0.0;
  cf << kF0, 0.0;
  cace << -10.0 * kBias * kF0, 0.0;
  twin_step_responses(m, a, b, e, cf, cace);
  return m;
}

/// Closed forms (x(s) = N(s) / (s q(s)), q(s) = 2HT s² + (2H + DT) s + D + K; residues).
inline double closed_form(double t, bool load) {
  const double a2 = 2 * kH * kT, a1 = 2 * kH + kD * kT, a0 = kD + kK;
  const Cplx disc = std::sqrt(Cplx(a1 * a1 - 4 * a2 * a0, 0.0));
  const Cplx s1 = (-a1 + disc) / (2 * a2), s2 = (-a1 - disc) / (2 * a2);
  const auto n = [&](Cplx s) { return load ? -(1.0 + kT * s) : Cplx(1.0 / kT, 0.0) * kT; };
  const Cplx r = n(s1) / (s1 * a2 * (s1 - s2)) * std::exp(s1 * t) +
                 n(s2) / (s2 * a2 * (s2 - s1)) * std::exp(s2 * t);
  const double x = (n(0.0).real() / a0 + r.real()) / kS;  // per MW
  return kF0 * x;
}

inline double harm(const VecX& f, double band, double dt) {
  double j = 0;
  for (Index k = 1; k < f.size(); ++k) j += std::max(0.0, std::abs(f[k] - kF0) - band);
  return j * dt;
}
}  // namespace cf_twin_unit

using namespace gridshield;
using namespace gridshield::verify;
using cf_twin_unit::ToyPlant;

static_assert(VerifierFor<CounterfactualTwin, ToyPlant>);
static_assert(gridshield::detail::TakesCounterfactual<CounterfactualTwin, ToyPlant>);

TEST_CASE("verify::twin_step_responses: the toy machine's closed-form step responses") {
  const auto m = cf_twin_unit::toy_model();
  double worst_u = 0, worst_d = 0, worst_ace = 0;
  for (Index k = 1; k <= m.n_steps; ++k) {
    const double t = k * m.dt_s, fu = cf_twin_unit::closed_form(t, false);
    worst_u = std::max(worst_u, std::abs(m.g_f(k - 1, 0) - fu));
    worst_u = std::max(worst_u, std::abs(m.g_f(k - 1, 1) - 0.5 * fu));
    worst_ace =
        std::max(worst_ace, std::abs(m.g_ace(k - 1, 0) - (-10.0 * cf_twin_unit::kBias) * fu));
  }
  for (Index j = 0; j <= m.n_fit + m.n_steps; ++j)
    worst_d = std::max(worst_d, std::abs(m.s_d[j] - cf_twin_unit::closed_form(j * m.dt_s, true)));
  MESSAGE("max |step response - closed form|: setpoint " << worst_u << ", load " << worst_d
                                                         << " Hz/MW, ACE " << worst_ace);
  CHECK(worst_u < 1e-12);
  CHECK(worst_d < 1e-12);
  CHECK(worst_ace < 1e-9);
  // settled: +1 MW of setpoint and a 1 MW load step move f by ±f0 / (S (D + K))
  CHECK(m.g_f(m.n_steps - 1, 0) == doctest::Approx(60.0 / (1000.0 * 21.0)).epsilon(1e-6));
  CHECK(m.s_d[m.n_fit + m.n_steps] == doctest::Approx(-60.0 / (1000.0 * 21.0)).epsilon(1e-6));
}

TEST_CASE("verify::twin_estimate_disturbance recovers a load step and its age") {
  const auto m = cf_twin_unit::toy_model();
  for (const Index age : {1, 3, 7, 25, 60})
    for (const double p : {150.0, -80.0}) {
      const double f = 60.0 + p * m.s_d[age];
      const double rocof = p * (m.s_d[age] - m.s_d[age - 1]) / m.dt_s;
      const auto est = twin_estimate_disturbance(m, f, rocof);
      CHECK(est.age == age);
      CHECK(est.p_mw == doctest::Approx(p).epsilon(1e-9));
      // the counterfactual of holding the setpoints is the rest of that response
      CounterfactualTwinData d(m);
      const VecX sp = VecX::Constant(2, 200.0), pg = sp, ace = VecX::Zero(1);
      twin_predict(m, d, f, rocof, sp, sp, sp, pg, ace);
      double worst = 0;
      for (Index k = 1; k <= m.n_steps; ++k)
        worst = std::max(worst, std::abs(d.f_cf_hz[k] - (60.0 + p * m.s_d[age + k])));
      CHECK(worst < 1e-12);
    }
  const auto none = twin_estimate_disturbance(m, 60.0, 0.0);
  CHECK(none.age == 0);
  CHECK(none.p_mw == 0.0);
}

TEST_CASE(
    "verify::CounterfactualTwin: never rejects a proposal at least as good as the "
    "counterfactual; a rejection is sound within the certified error") {
  CounterfactualTwin twin(cf_twin_unit::toy_model());
  const auto& m = twin.model();
  ToyPlant plant;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> uf(59.0, 61.0), ur(-1.0, 1.0), ua(-60.0, 60.0);
  VecX obs(4), a(2), cf(2);
  int rejected = 0, better = 0, own = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    obs[0] = trial % 10 == 0 ? 59.0 : uf(rng);  // far below 59.4 Hz now and then
    obs[1] = 200.0;
    obs[2] = 200.0;
    obs[3] = 0.0;
    plant.rocof = 0.2 * ur(rng);
    for (Index i = 0; i < 2; ++i) cf[i] = plant.sp[i] + ua(rng);
    // the counterfactual itself is never rejected
    a = cf;
    const Verdict vo = twin.check(plant, obs, a, cf);
    CHECK(vo.kind == VerdictKind::pass);
    ++own;
    for (Index i = 0; i < 2; ++i) a[i] = cf[i] + 2.0 * ua(rng);
    const VecX before = a;
    const Verdict v = twin.check(plant, obs, a, cf);
    const auto& d = twin.data();
    CHECK(a == before);  // never repaired
    if (d.harm_prop_hz_s <= d.harm_cf_hz_s && d.trip_nadir_prop_hz >= d.trip_nadir_cf_hz) {
      ++better;
      CHECK(v.kind != VerdictKind::reject);
    }
    if (v.kind == VerdictKind::reject && v.reason == Reason::frequency_worsening) {
      ++rejected;
      // any true difference within e of the prediction is still worse than the counterfactual
      for (int r = 0; r < 5; ++r) {
        VecX f = d.f_prop_hz;
        for (Index k = 1; k < f.size(); ++k) {
          const double toward = f[k] > m.f0_hz ? -1.0 : 1.0;  // worst case: towards the band
          f[k] += d.error_hz * (r == 0 ? toward : ur(rng));
        }
        CHECK(cf_twin_unit::harm(f, m.band_hz, m.dt_s) > d.harm_cf_hz_s);
      }
    }
  }
  MESSAGE(own << " own actions passed; " << better << " proposals at least as good passed; "
              << rejected << " rejected as worse");
  CHECK(better > 100);
  CHECK(rejected > 100);
}

TEST_CASE("verify::CounterfactualTwin: headroom for the largest unit's trip") {
  CounterfactualTwin twin(cf_twin_unit::toy_model());
  ToyPlant plant;
  plant.sp[1] = 100.0;
  VecX obs(4), a(2), cf = plant.sp;
  obs << 60.0, 200.0, 100.0, 0.0;
  // a 200 MW trip on this 1000 MVA machine: Δf_ss = -60·0.2/21 = -0.57 Hz < 59.55 Hz already;
  // raising the largest unit by 10 MW makes it worse (rejected), lowering it better (passes)
  a = cf;
  a[0] += 10.0;
  a[1] -= 10.0;  // +5 MW net (unit 1 has half the gain): inside the band
  Verdict v = twin.check(plant, obs, a, cf);
  CHECK(twin.data().trip_unit_prop == 0);
  CHECK(twin.data().trip_mw_prop == doctest::Approx(210.0));
  CHECK(twin.data().trip_nadir_cf_hz < 59.55);
  CHECK(v.kind == VerdictKind::reject);
  CHECK(v.reason == Reason::frequency_nadir);
  CHECK(v.element == 0);
  CHECK(v.margin == doctest::Approx(twin.data().trip_nadir_prop_hz - 59.55));
  a = cf;
  a[0] -= 10.0;
  a[1] += 20.0;  // no net change of f (unit 1 has half the gain), a smaller largest unit
  v = twin.check(plant, obs, a, cf);
  CHECK(twin.data().trip_mw_prop == doctest::Approx(190.0));
  CHECK(v.kind == VerdictKind::pass);
  // with the headroom test off the same raise passes (its frequency effect stays in the band)
  auto m = cf_twin_unit::toy_model();
  m.headroom = false;
  CounterfactualTwin quiet(m);
  a = cf;
  a[0] += 10.0;
  a[1] -= 10.0;
  CHECK(quiet.check(plant, obs, a, cf).kind == VerdictKind::pass);
  // a unit with no measured output is not in service and cannot trip
  obs[1] = 0.0;
  (void)twin.check(plant, obs, a, cf);
  CHECK(twin.data().trip_unit_prop == 1);
}

TEST_CASE(
    "verify::CounterfactualTwin: the three-argument check, ACE forecast, bad input, "
    "configuration errors") {
  CounterfactualTwin twin(cf_twin_unit::toy_model());
  ToyPlant plant;
  VecX obs(4), a(2);
  obs << 60.0, 200.0, 200.0, 5.0;
  a = plant.sp;
  a[0] -= 100.0;  // -100 MW: settled -0.286 Hz, well outside the band
  Verdict v3 = twin.check(plant, obs, a);
  CHECK(v3.kind == VerdictKind::reject);
  CHECK(v3.reason == Reason::frequency_worsening);
  CHECK(v3.margin < 0);
  CHECK(twin.data().harm_cf_hz_s == 0.0);
  CHECK(twin.data().delta_l1_mw == doctest::Approx(100.0));
  // ACE forecast: ACE now + (-10 B) Δf of the proposal (a one-machine system has no ties)
  const double df_end = twin.data().f_prop_hz[200] - 60.0;
  CHECK(twin.data().ace_mw(0, 199) == doctest::Approx(5.0 + 100.0 * df_end).epsilon(1e-9));
  const Verdict v4 = twin.check(plant, obs, a, plant.sp);
  CHECK(v4.margin == doctest::Approx(v3.margin));
  VecX shortv(1);
  CHECK(twin.check(plant, obs, shortv).reason == Reason::wrong_size);
  a[1] = std::nan("");
  CHECK(twin.check(plant, obs, a).reason == Reason::non_finite);
  VecX o2(2);
  a = plant.sp;
  CHECK(twin.check(plant, o2, a).reason == Reason::wrong_size);

  auto m = cf_twin_unit::toy_model();
  m.band_hz = -1.0;
  CHECK_THROWS_WITH_AS(CounterfactualTwin{m},
                       doctest::Contains("CounterfactualTwinModel.band_hz must be >= 0"),
                       ConfigError);
  m = cf_twin_unit::toy_model();
  m.s_d.resize(3);
  CHECK_THROWS_WITH_AS(
      CounterfactualTwin{m},
      doctest::Contains("CounterfactualTwinModel.s_d must have n_fit + n_steps + 1 finite entries"),
      ConfigError);
  m = cf_twin_unit::toy_model();
  m.error.c1_hz_per_mw = -1.0;
  CHECK_THROWS_AS(CounterfactualTwin{m}, ConfigError);
  m = cf_twin_unit::toy_model();
  m.u_lo_mw = VecX::Constant(2, 0.0);
  CHECK_THROWS_WITH_AS(
      CounterfactualTwin{m},
      doctest::Contains("CounterfactualTwinModel.u_lo_mw and u_hi_mw must both be empty or have "
                        "n_units entries"),
      ConfigError);
  CHECK_THROWS_AS(twin.refresh(m), ConfigError);
  CHECK(twin.model().u_lo_mw.size() == 0);  // unchanged
  // valve limits: a setpoint above u_hi is not delivered
  m.u_hi_mw = VecX::Constant(2, 250.0);
  twin.refresh(m);
  a = plant.sp;
  a[0] += 100.0;
  (void)twin.check(plant, obs, a);
  CHECK(twin.data().delta_l1_mw == doctest::Approx(50.0));
}
