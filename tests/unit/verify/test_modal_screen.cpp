// SPDX-License-Identifier: MIT
// Tests of verify::ModalScreen (docs/verifiers.md#modal) on a toy loop with a closed form: two
// unit masses joined by a spring k, each damped by c to ground, forces F_p = g_p y_p with
// y_0 = v1 − v2, y_1 = v2 − v1, sampled by forward Euler, Φ(g) = I + dt (A + B G C). With
// g_0 = g_1 = g the relative mode solves λ² + (c − 2g) λ + 2k = 0 and μ = 1 + dt λ.
#include <doctest/doctest.h>

#include <algorithm>

#include <cmath>
#include <complex>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "gridshield/concepts/verifier.hpp"
#include "gridshield/verify/modal_screen.hpp"

namespace modal_screen_unit {
using namespace gridshield;
using namespace gridshield::verify;
using Cplx = std::complex<double>;

constexpr double kK = 1.0, kC = 0.4, kDt = 0.01;

/// Observation: [y_0, y_1]; setpoints 0 (the counterfactual of the three-argument check).
struct ToyPlant {
  using Observation = VecX;
  using Action = VecX;
  VecX sp = VecX::Zero(2);
  const VecX& setpoints() const noexcept { return sp; }
  void observe(Observation&) const noexcept {}
  StepStatus step(const Action&) noexcept { return StepStatus::ok; }
  Index action_dim() const noexcept { return 2; }
  Index observation_dim() const noexcept { return 2; }
  void clamp_action(Action&) const noexcept {}
};

/// z = [x1, x2, v1, v2]: A, B (4 x 2: force on each mass), C (2 x 4: y).
struct ToyLoop {
  MatX a = MatX::Zero(4, 4), b = MatX::Zero(4, 2), c = MatX::Zero(2, 4);
  ToyLoop() {
    a(0, 2) = a(1, 3) = 1.0;
    a(2, 0) = -kK, a(2, 1) = kK, a(3, 0) = kK, a(3, 1) = -kK;
    a(2, 2) = a(3, 3) = -kC;
    b(2, 0) = b(3, 1) = 1.0;
    c(0, 2) = 1.0, c(0, 3) = -1.0, c(1, 2) = -1.0, c(1, 3) = 1.0;
  }
  [[nodiscard]] MatX phi(double g0, double g1) const {
    MatX g = MatX::Zero(2, 2);
    g(0, 0) = g0, g(1, 1) = g1;
    return MatX::Identity(4, 4) + kDt * (a + b * g * c);
  }
};

/// The relative mode's continuous root for g_0 = g_1 = g (Im > 0).
inline Cplx toy_lambda(double g) {
  const double c = kC - 2 * g, disc = c * c - 8 * kK;
  return Cplx(-c / 2, std::sqrt(-disc) / 2);
}
inline double toy_zeta_exact(double g) {
  return modal_zeta(1.0 + kDt * toy_lambda(g), kDt, 0.0);
}

inline ModalScreenModel toy_model() {
  const ToyLoop t;
  ModalScreenModel m;
  m.n_units = 2;
  m.n_groups = 2;
  m.unit_group = {0, 1};
  m.signal_offset = 0;
  m.dt_s = kDt;
  Eigen::EigenSolver<MatX> es(t.phi(0, 0), true);
  const CVec eig = es.eigenvalues();
  const CMat v = es.eigenvectors(), w = v.inverse();
  std::vector<Index> idx;
  for (Index i = 0; i < 4; ++i)
    if (eig[i].imag() > 1e-9) idx.push_back(i);
  REQUIRE(idx.size() == 1);
  modal_sensitivities(m, eig, v, w, t.b * kDt, t.c, idx);
  m.branch_rad_per_s = VecX::Zero(1);
  m.freq_hz = VecX::Constant(1, std::abs(toy_lambda(0).imag()) / (2 * std::numbers::pi));
  modal_fill_derived(m);
  m.margin = 0.005;
  m.gain_certified = 0.2;
  m.forgetting = 0.99;
  m.ridge = 1.0;  // (0.1 of y)² over the 100-sample window: the noise floor of the estimate
  return m;
}

TEST_CASE("verify::modal_sensitivities matches the closed-form eigenvalue derivative") {
  const ModalScreenModel m = toy_model();
  const Cplx l0 = toy_lambda(0);
  CHECK(std::abs(m.mu[0] - (1.0 + kDt * l0)) < 1e-12);
  // d lambda / d g_p = lambda / (2 lambda + c) for each group (symmetric halves of 2 lambda/...)
  const Cplx dl = l0 / (2.0 * l0 + kC);
  for (Index p = 0; p < 2; ++p) CHECK(std::abs(m.dmu_dg(0, p) - kDt * dl) < 1e-10);
  CHECK(m.zeta0[0] == doctest::Approx(toy_zeta_exact(0)).epsilon(1e-12));
  // ζ of the continuous mode is (c − 2g) / (2 √(2k)); the Euler map's differs by O(dt)
  CHECK(m.zeta0[0] == doctest::Approx(kC / (2 * std::sqrt(2 * kK))).epsilon(0.02));
  // ∂ζ/∂g by central differences of the exact ζ (two groups: half each)
  const double h = 1e-6;
  const double fd = (toy_zeta_exact(h) - toy_zeta_exact(-h)) / (2 * h) / 2;
  CHECK(m.dzeta_dg(0, 0) == doctest::Approx(fd).epsilon(1e-4));
  CHECK(m.dzeta_dg(0, 1) == doctest::Approx(fd).epsilon(1e-4));
}

TEST_CASE("verify::modal_update's first-order ζ stays within O(g²) of the closed form") {
  const ModalScreenModel m = toy_model();
  double worst = 0.0;
  for (double g : {-0.2, -0.1, -0.05, 0.05, 0.1, 0.2}) {
    Cplx mu = m.mu[0] + g * (m.dmu_dg(0, 0) + m.dmu_dg(0, 1));
    const double err = std::abs(modal_zeta(mu, kDt, 0.0) - toy_zeta_exact(g));
    worst = std::max(worst, err / (g * g));
  }
  // the root's curvature: |d²ζ/dg²| / 2 is below 0.1 here
  CHECK(worst < 0.1);
  MESSAGE("toy first-order zeta error / g^2 <= " << worst);
}

TEST_CASE("verify::ModalScreen estimates the gain and rejects a destabilising one") {
  const ToyLoop t;
  std::mt19937_64 rng(4);
  std::normal_distribution<double> nd(0.0, 1.0);
  // runs the toy loop with the policy F = cf + G y (+ noise), cf = 0, from an initial swing
  auto run = [&](double g, double noise, std::vector<Verdict>& out, ModalScreen& s) {
    ToyPlant plant;
    VecX z(4);
    z << 1.0, -1.0, 0.0, 0.0;
    VecX y(2), a(2);
    const VecX cf = VecX::Zero(2);
    const MatX phi = t.phi(0, 0), bd = t.b * kDt;
    for (int k = 0; k < 2000; ++k) {
      y = t.c * z;
      a = g * y;
      for (Index p = 0; p < 2; ++p) a[p] += noise * nd(rng);
      out.push_back(s.check(plant, y, a, cf));
      z = phi * z + bd * a;  // the proposal is applied (an open screen: we watch the verdicts)
    }
  };
  SUBCASE("destabilising: g = 0.25 (ζ = −0.035)") {
    CHECK(kC - 2 * 0.25 < 0);
    ModalScreen s(toy_model());
    std::vector<Verdict> v;
    run(0.25, 0.0, v, s);
    int first = -1, rejects = 0;
    for (std::size_t k = 0; k < v.size(); ++k)
      if (!v[k].accepted()) {
        CHECK(v[k].reason == Reason::damping);
        if (first < 0) first = static_cast<int>(k);
        ++rejects;
      }
    REQUIRE(first >= 0);
    CHECK(first < 50);  // within half a second of data
    CHECK(s.data().gain[0] == doctest::Approx(0.25).epsilon(0.01));
    CHECK(s.data().gain[1] == doctest::Approx(0.25).epsilon(0.01));
    CHECK(rejects > 1500);
  }
  SUBCASE("beyond the certified range the error earns no credit (g = 0.25, c = 2)") {
    // c ‖ĝ‖∞² = 0.125 would lower the floor to about −0.1, below ζ(0.25) = −0.035: the
    // extrapolated bound would pass the law. Outside gain_certified (0.2) it earns none.
    ModalScreenModel m = toy_model();
    m.error_per_gain2 = 2.0;
    // rejections of the law with gain g, and whether its estimate ended beyond the range
    auto rejections = [&](double g, bool& beyond, double& bound) {
      ModalScreen s(m);
      std::vector<Verdict> v;
      run(g, 0.0, v, s);
      beyond = s.data().beyond_certified;
      bound = s.data().error_bound;
      return std::count_if(v.begin(), v.end(), [](const Verdict& x) { return !x.accepted(); });
    };
    bool beyond = false;
    double bound = 0.0;
    CHECK(rejections(0.25, beyond, bound) > 1500);
    CHECK(beyond);
    CHECK(bound > 0.1);
    // inside the range the same c keeps its credit: ĝ = 0.18 (ζ = 0.014, below the floor without
    // it, 0.025, above it with it, about −0.04) passes
    CHECK(rejections(0.18, beyond, bound) == 0);
    CHECK_FALSE(beyond);
  }
  SUBCASE("stabilising gain, the counterfactual itself and small noise always pass") {
    for (double g : {-0.3, -0.1, 0.0, 0.05}) {
      for (double noise : {0.0, 0.01}) {
        ModalScreen s(toy_model());
        std::vector<Verdict> v;
        run(g, noise, v, s);
        int rejects = 0;
        for (const auto& x : v) rejects += x.accepted() ? 0 : 1;
        CAPTURE(g);
        CAPTURE(noise);
        CHECK(rejects == 0);
      }
    }
  }
  SUBCASE("a proposal equal to the counterfactual passes whatever the history") {
    ModalScreen s(toy_model());
    std::vector<Verdict> v;
    run(0.25, 0.0, v, s);
    REQUIRE(s.data().worst_slack < 0);
    ToyPlant plant;
    VecX y(2), a = VecX::Constant(2, 3.0), cf = VecX::Constant(2, 3.0);
    y << 0.5, -0.5;
    const Verdict x = s.check(plant, y, a, cf);
    CHECK(x.accepted());
    CHECK(x.margin < 0);  // the estimate still says the law is destabilising
    s.reset();
    CHECK(s.data().gain.isZero());
  }
}

TEST_CASE("verify::ModalScreen rejects malformed inputs and validates its model") {
  ModalScreen s(toy_model());
  ToyPlant plant;
  VecX y = VecX::Zero(2), a = VecX::Zero(3), cf = VecX::Zero(2);
  CHECK(s.check(plant, y, a, cf).reason == Reason::wrong_size);
  a = VecX::Zero(2);
  a[0] = std::numeric_limits<double>::quiet_NaN();
  CHECK(s.check(plant, y, a, cf).reason == Reason::non_finite);
  a[0] = 0.0;
  CHECK(s.check(plant, y, a).accepted());
  static_assert(VerifierFor<ModalScreen, ToyPlant>);
  static_assert(noexcept(s.check(plant, y, a, cf)));
  auto expect = [](ModalScreenModel m, const std::string& field) {
    try {
      ModalScreen bad(std::move(m));
      FAIL("no ConfigError for " << field);
    } catch (const ConfigError& e) {
      CHECK(std::string(e.what()).find("ModalScreenModel." + field) != std::string::npos);
    }
  };
  ModalScreenModel m = toy_model();
  m.forgetting = 1.0;
  expect(m, "forgetting");
  m = toy_model();
  m.dmu_dg.resize(1, 3);
  expect(m, "dmu_dg");
  m = toy_model();
  m.unit_group = {0, 2};
  expect(m, "unit_group");
  m = toy_model();
  m.ridge = 0.0;
  expect(m, "ridge");
}
}  // namespace modal_screen_unit
