// SPDX-License-Identifier: MIT
// data/behaviour.hpp: OU statistics against the analytic stationary law of the discrete
// process, portable normal stream, PID + noise composition, the PolicyFor concept.
#include <doctest/doctest.h>

#include <cmath>

#include "gridshield/concepts/policy.hpp"
#include "gridshield/data/behaviour.hpp"
#include "gridshield/npcc/plant.hpp"

using namespace gridshield;

static_assert(PolicyFor<data::OuPidBehaviour, power::Npcc140Plant>);

TEST_CASE("normal stream: mean 0, variance 1, deterministic per seed") {
  data::NormalStream a(7), b(7), c(8);
  double s = 0, s2 = 0, s4 = 0;
  const int n = 200000;
  bool differ = false;
  for (int i = 0; i < n; ++i) {
    const double x = a.next();
    CHECK_EQ(x, b.next());
    if (x != c.next()) differ = true;
    s += x;
    s2 += x * x;
    s4 += x * x * x * x;
  }
  CHECK(differ);
  CHECK(std::abs(s / n) < 0.01);  // 4.5 standard errors
  CHECK(s2 / n == doctest::Approx(1.0).epsilon(0.01));
  CHECK(s4 / n == doctest::Approx(3.0).epsilon(0.04));  // Gaussian kurtosis
}

TEST_CASE("OU: stationary std sigma/sqrt(2 theta - theta^2) and lag-1 correlation 1 - theta") {
  // x_{k+1} = (1-θ) x_k + σ ε: Var = (1-θ)² Var + σ², so Var = σ²/(2θ-θ²); Cov(x_k+1, x_k) =
  // (1-θ) Var.
  const double theta = 0.15, sigma = 0.2;
  CHECK(data::ou_stationary_std(theta, sigma) == doctest::Approx(0.2 / std::sqrt(0.2775)));
  data::OuNoise ou(48, theta, sigma, 42);
  for (int k = 0; k < 300; ++k) ou.step();  // burn in (0.85^300 ~ 1e-21)
  double s2 = 0, lag = 0;
  VecX prev = ou.state();
  const int n = 40000;
  for (int k = 0; k < n; ++k) {
    const VecX& x = ou.step();
    s2 += x.squaredNorm();
    lag += x.dot(prev);
    prev = x;
  }
  const double var = s2 / (48.0 * n);
  CHECK(std::sqrt(var) == doctest::Approx(data::ou_stationary_std(theta, sigma)).epsilon(0.02));
  CHECK(lag / s2 == doctest::Approx(1.0 - theta).epsilon(0.01));
  // the continuous-time formula σ/sqrt(2θ) would be 0.365: the test tells the two apart
  CHECK(std::abs(std::sqrt(var) - sigma / std::sqrt(2 * theta)) > 0.008);
}

TEST_CASE("OU: reset, reseed and bad settings") {
  data::OuNoise a(3, 0.15, 0.2, 1), b(3, 0.15, 0.2, 1);
  a.step();
  a.reset();
  CHECK(a.state().isZero());
  a.reseed(5);
  b.reseed(5);
  CHECK(a.step() == b.step());
  CHECK_THROWS_AS(data::OuNoise(3, 0.0, 0.2, 1), ConfigError);
  CHECK_THROWS_AS(data::OuNoise(3, 2.0, 0.2, 1), ConfigError);
  CHECK_THROWS_AS(data::OuNoise(3, 0.15, -1.0, 1), ConfigError);
  CHECK_THROWS_AS(data::OuNoise(0, 0.15, 0.2, 1), ConfigError);
}

TEST_CASE("behaviour: PID output plus kappa * rating * OU state, on the NPCC plant") {
  power::Npcc140Plant plant;
  const auto pid_model = control::pid_agc_model_from_plant(plant, 0.5, 0.1, 0.05);
  data::OuConfig oc;
  oc.seed = 99;
  data::OuPidBehaviour beh(pid_model, plant.unit_rating_mva(), oc);
  control::PidAgc pid(pid_model);
  data::OuNoise ou(48, oc.theta, oc.sigma, oc.seed);
  CHECK(beh.action_scale_mw().isApprox(0.05 * plant.unit_rating_mva()));
  VecX obs, a(48), ap(48);
  plant.observe(obs);
  for (int k = 0; k < 5; ++k) {
    REQUIRE(beh.act(obs, a) == ActStatus::ok);
    REQUIRE(pid.act(obs, ap) == ActStatus::ok);
    const VecX& x = ou.step();
    CHECK((a - ap - beh.action_scale_mw().cwiseProduct(x)).cwiseAbs().maxCoeff() < 1e-9);
    plant.clamp_action(a);
    REQUIRE(plant.step(a) == StepStatus::ok);
    beh.on_applied(plant.setpoints());
    pid.on_applied(plant.setpoints());
    plant.observe(obs);
  }
  // invalid observation: no noise added, PID's status passed through
  VecX bad = obs;
  bad[702] = std::nan("");
  CHECK(beh.act(bad, a) == ActStatus::invalid_observation);
  CHECK_THROWS_AS(data::OuPidBehaviour(pid_model, VecX::Ones(3), oc), ConfigError);
}
