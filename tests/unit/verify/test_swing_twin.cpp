// SPDX-License-Identifier: MIT
// Tests of verify::SwingTwin against closed-form step responses and its verdicts.
#include <doctest/doctest.h>

#include <cmath>
#include <complex>
#include <cstdio>

#include "gridshield/concepts/verifier.hpp"
#include "gridshield/verify/swing_twin.hpp"

using gridshield::ConfigError;
using gridshield::Reason;
using gridshield::VecX;
using gridshield::VerdictKind;
using namespace gridshield::verify;
using Cplx = std::complex<double>;

namespace {
struct TwinMockPlant {
  using Observation = VecX;
  using Action = VecX;
  VecX sp = VecX::Constant(4, 100.0);
  const VecX& setpoints() const noexcept { return sp; }
  void observe(Observation&) const noexcept {}
  gridshield::StepStatus step(const Action&) noexcept { return gridshield::StepStatus::ok; }
  gridshield::Index action_dim() const noexcept { return 4; }
  gridshield::Index observation_dim() const noexcept { return 1; }
  void clamp_action(Action&) const noexcept {}
};
struct RocofPlant : TwinMockPlant {
  double r = 0.0;
  double rocof_hz_per_s() const noexcept { return r; }
};
SwingModel base(double h, double d, double k) {
  SwingModel m;
  m.h_sys_s = h;
  m.d_sys_pu = d;
  m.gov_gain_pu = k;
  m.s_sys_mva = 1000.0;
  return m;
}
}  // namespace

static_assert(gridshield::VerifierFor<SwingTwin, TwinMockPlant>);
static_assert(gridshield::VerifierFor<SwingTwin, RocofPlant>);

TEST_CASE("verify::swing_predict: first-order step response without governor") {
  // Disturbance step ΔP (p.u.), no governor: Δf(t) = −f0 (ΔP/D)(1 − e^{−t D/(2H)}).
  const double h = 4.0, dsys = 1.5, f0 = 60.0, dp = 0.02;
  const SwingModel m = make_swing_model(base(h, dsys, 0.0));
  SwingData d(m);
  // rocof now = −f0 ΔP/(2H) reproduces a disturbance d = ΔP at f = f0 (see swing_predict)
  swing_predict(m, d, f0, -f0 * dp / (2 * h), 0.0);
  double worst = 0.0;
  for (int k = 0; k <= m.n_steps; ++k) {
    const double t = k * m.dt_s;
    const double exact = f0 - f0 * dp / dsys * (1.0 - std::exp(-t * dsys / (2 * h)));
    worst = std::max(worst, std::abs(d.f_hz[k] - exact));
  }
  std::printf("  twin first-order: max |f - closed form| = %.2e Hz over 1 s\n", worst);
  CHECK(worst < 1e-12);
  CHECK(d.nadir_hz == doctest::Approx(d.f_hz[m.n_steps]));
}

TEST_CASE("verify::swing_predict: second-order step response with the governor lump") {
  // 2H x' = −ΔP + g − D x, T g' = −K x − g. x(s) = −ΔP (1 + sT) / (s q(s)),
  // q(s) = 2HT s² + (2H + DT) s + D + K; residues at 0, s1, s2.
  const double h = 3.0, dsys = 1.0, k = 20.0, t = 0.5, f0 = 60.0, dp = 0.05;
  SwingModel mm = base(h, dsys, k);
  mm.t_gov_s = t;
  const SwingModel m = make_swing_model(mm);
  SwingData d(m);
  swing_predict(m, d, f0, -f0 * dp / (2 * h), 0.0);
  const double a2 = 2 * h * t, a1 = 2 * h + dsys * t, a0 = dsys + k;
  const Cplx disc = std::sqrt(Cplx(a1 * a1 - 4 * a2 * a0, 0.0));
  const Cplx s1 = (-a1 + disc) / (2 * a2), s2 = (-a1 - disc) / (2 * a2);
  double worst = 0.0;
  for (int i = 0; i <= m.n_steps; ++i) {
    const double tt = i * m.dt_s;
    const Cplx r1 = (1.0 + s1 * t) / (s1 * a2 * (s1 - s2)) * std::exp(s1 * tt);
    const Cplx r2 = (1.0 + s2 * t) / (s2 * a2 * (s2 - s1)) * std::exp(s2 * tt);
    const double x = -dp * (1.0 / a0 + (r1 + r2).real());
    worst = std::max(worst, std::abs(d.f_hz[i] - f0 * (1.0 + x)));
  }
  std::printf(
      "  twin second-order (underdamped, roots %.3f±%.3fi): max |f - closed form| = %.2e Hz\n",
      s1.real(), std::abs(s1.imag()), worst);
  CHECK(std::abs(s1.imag()) > 0.0);  // the case really is oscillatory
  CHECK(worst < 1e-12);
  // ROCOF at t=0+: −f0 ΔP/(2H) exactly; the 10 ms difference is within 1 % of it
  CHECK(d.max_abs_rocof_hz_per_s == doctest::Approx(f0 * dp / (2 * h)).epsilon(0.01));
}

TEST_CASE("verify::swing_predict: setpoint change through the unit lag") {
  // x(s) = u / (s (1 + s Ts)(2H s + D)), K = 0: residues at 0, −1/Ts, −D/2H.
  const double h = 5.0, dsys = 2.0, ts = 0.5, f0 = 60.0, dp_mw = 30.0, s_mva = 1000.0;
  const SwingModel m = make_swing_model(base(h, dsys, 0.0));
  SwingData d(m);
  swing_predict(m, d, f0, 0.0, dp_mw);
  const double u = dp_mw / s_mva, p1 = -1.0 / ts, p2 = -dsys / (2 * h);
  double worst = 0.0;
  for (int i = 0; i <= m.n_steps; ++i) {
    const double t = i * m.dt_s;
    const double x = u / (2 * h * ts) *
                     (1.0 / (p1 * p2) + std::exp(p1 * t) / (p1 * (p1 - p2)) +
                      std::exp(p2 * t) / (p2 * (p2 - p1)));
    worst = std::max(worst, std::abs(d.f_hz[i] - f0 * (1.0 + x)));
  }
  CHECK(worst < 1e-12);
}

TEST_CASE("verify::SwingTwin verdicts: nadir, ROCOF, pass, bad input") {
  SwingTwin twin(base(2.0, 1.0, 0.0));
  TwinMockPlant plant;
  VecX obs(1), a(4);
  obs[0] = 60.0;
  a = plant.sp;
  auto v = twin.check(plant, obs, a);
  CHECK(v.kind == VerdictKind::pass);
  CHECK(v.margin == doctest::Approx(0.6));
  // +200 MW on a 1000 MVA, H = 2 s system: ROCOF up to f0·0.2/4 = 3 Hz/s after the lag
  // (upwards, so the nadir stays at 60 Hz and the ROCOF test decides)
  a[0] += 200.0;
  v = twin.check(plant, obs, a);
  CHECK(v.kind == VerdictKind::reject);
  CHECK(v.reason == Reason::rocof);
  CHECK(v.margin < 0.0);
  CHECK(a[0] == 100.0 + 200.0);  // never repaired
  // already at 59.45 Hz and falling at 0.1 Hz/s: the nadir crosses 59.4 within 1 s
  RocofPlant rp;
  rp.r = -0.1;
  obs[0] = 59.45;
  a = rp.sp;
  v = twin.check(rp, obs, a);
  CHECK(v.reason == Reason::frequency_nadir);
  CHECK(v.margin == doctest::Approx(twin.data().nadir_hz - 59.4));
  CHECK(v.margin < 0.0);
  a[1] = std::nan("");
  CHECK(twin.check(plant, obs, a).reason == Reason::non_finite);
  VecX short_a(3);
  short_a.setZero();
  CHECK(twin.check(plant, obs, short_a).reason == Reason::wrong_size);
  SwingModel bad = base(0.0, 1.0, 0.0);
  CHECK_THROWS_WITH_AS(SwingTwin{bad}, doctest::Contains("SwingModel.h_sys_s"), ConfigError);
}
