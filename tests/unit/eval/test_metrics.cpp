// SPDX-License-Identifier: MIT
// Analytic tests of the eval metrics (nadir, ACE integral, spectral energy, ROCOF, cost, NERC).
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "gridshield/eval/metrics.hpp"

using gridshield::ConfigError;
using gridshield::MatX;
using gridshield::VecX;
using namespace gridshield::eval;

TEST_CASE("eval::spectral_energy_hz2_s obeys Parseval for a pure sinusoid") {
  const double dt = 0.1, a = 0.01;
  const int n = 400;  // 40 s: 0.5 Hz makes 20 whole cycles
  VecX f(n), g(n);
  for (int i = 0; i < n; ++i) {
    f[i] = 60.0 + a * std::sin(2 * std::numbers::pi * 0.5 * i * dt);
    g[i] = 60.0 + a * std::sin(2 * std::numbers::pi * 3.0 * i * dt);  // outside the band
  }
  // ∫ (a sin)² dt over whole cycles = a² T / 2
  const double exact = a * a * n * dt / 2.0;
  CHECK(spectral_energy_hz2_s(f, dt) == doctest::Approx(exact).epsilon(1e-10));
  CHECK(spectral_energy_hz2_s(g, dt) < 1e-20);
  // full band (0..Nyquist) = Σ Δf² dt exactly, whatever the signal
  VecX h(n);
  for (int i = 0; i < n; ++i) h[i] = 60.0 + 0.003 * std::cos(0.37 * i) + 1e-3 * ((i * 7) % 5);
  const double total = (h.array() - 60.0).square().sum() * dt;
  CHECK(spectral_energy_hz2_s(h, dt, 60.0, 0.0, 5.0) == doctest::Approx(total).epsilon(1e-10));
}

TEST_CASE("eval::frequency_nadir_hz, ace_integral_mw_s, max_abs_rocof_hz_per_s") {
  VecX f(6);
  f << 60.0, 59.95, 59.90, 59.92, 59.97, 60.0;
  CHECK(frequency_nadir_hz(f) == 59.90);
  MatX ace(3, 2);
  ace << 1, -2, 3, 4, -5, 0;
  CHECK(ace_integral_mw_s(ace, 0.1) == doctest::Approx(1.5));
  // ramp of −0.5 Hz/s sampled at 0.1 s: ROCOF 0.5 for every window
  VecX r(21);
  for (int i = 0; i < 21; ++i) r[i] = 60.0 - 0.05 * i;
  CHECK(max_abs_rocof_hz_per_s(r, 0.1) == doctest::Approx(0.5));
  CHECK(max_abs_rocof_hz_per_s(r, 0.1, 0.0) == doctest::Approx(0.5));
  // one-sample window sees the 0.5 Hz/s step of f above, the 0.5 s window averages it
  CHECK(max_abs_rocof_hz_per_s(f, 0.1, 0.1) == doctest::Approx(0.5));
  CHECK_THROWS_AS(frequency_nadir_hz(VecX()), ConfigError);
}

TEST_CASE("eval::dispatch_cost_usd integrates the quadratic cost curves") {
  MatX p(2, 2);
  p << 100, 200, 100, 200;  // 2 samples × 0.5 h
  CostCurves c{VecX::Constant(2, 10.0), VecX::Constant(2, 20.0), VecX::Constant(2, 0.01)};
  // per hour: (10 + 2000 + 100) + (10 + 4000 + 400) = 6520 $/h; 1 h in total
  CHECK(dispatch_cost_usd(p, c, 1800.0) == doctest::Approx(6520.0));
  CHECK_THROWS_AS(dispatch_cost_usd(p, CostCurves{VecX(1), VecX(1), VecX(1)}, 0.1), ConfigError);
}

TEST_CASE("eval::intervention_summary and mean_std") {
  std::vector<std::uint8_t> fb{1, 0, 1, 0}, cvu{1, 0, 0, 0}, twin{0, 0, 1, 0};
  const auto s = intervention_summary(fb, cvu, twin);
  CHECK(s.rate() == 0.5);
  CHECK(s.cvu_rate() == 0.25);
  CHECK(s.twin_rate() == 0.25);
  std::vector<double> v{1.0, 2.0, 3.0, 4.0};
  const auto ms = mean_std(v);
  CHECK(ms.mean == 2.5);
  CHECK(ms.std == doctest::Approx(std::sqrt(5.0 / 3.0)));
}

TEST_CASE("eval::cps1_percent and baal_exceedances follow BAL-001-2") {
  // One area, B = −10 MW/0.1 Hz, constant ΔF = −0.018 Hz = −ε1 and ACE = −100 MW:
  // CF = (−100 / 100)(−0.018) / 0.018² = 1/0.018 → CPS1 = (2 − 55.56)·100 %.
  const int n = 1200;  // two minutes at 0.1 s
  VecX f = VecX::Constant(n, 60.0 - 0.018);
  MatX ace = MatX::Constant(n, 1, -100.0);
  VecX b = VecX::Constant(1, -10.0);
  CHECK(cps1_percent(f, ace, 0.1, b)[0] == doctest::Approx((2.0 - 1.0 / 0.018) * 100.0));
  // ACE zero → CF = 0 → CPS1 = 200 %
  CHECK(cps1_percent(f, MatX::Zero(n, 1), 0.1, b)[0] == doctest::Approx(200.0));
  // BAAL_low at ΔF = −0.018: −10B·FTL²/ΔF = 100·0.054²/(−0.018) = −16.2 MW
  MatX ace2(3, 1);
  ace2 << -16.0, -16.5, -20.0;
  VecX f2 = VecX::Constant(3, 60.0 - 0.018);
  const auto c = baal_exceedances(f2, ace2, b);
  CHECK(c.exceed_samples[0] == 2);
  CHECK(c.longest_run[0] == 2);
  // over-frequency side mirrors it; at exactly 60 Hz nothing exceeds
  VecX f3 = VecX::Constant(3, 60.0 + 0.018);
  CHECK(baal_exceedances(f3, -ace2, b).exceed_samples[0] == 2);
  CHECK(baal_exceedances(VecX::Constant(3, 60.0), ace2 * 100, b).exceed_samples[0] == 0);
  CHECK_THROWS_AS(cps1_percent(f, ace, 0.1, VecX::Constant(1, 10.0)), ConfigError);
}
