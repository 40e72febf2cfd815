// SPDX-License-Identifier: MIT
// The formulation keys of docs/dt.md#formulation in dt::Config (defaults written as before,
// round trip, bad values) and the prompt clamp of dt::DtPolicy (docs/dt.md#prompt).
#include <doctest/doctest.h>

#include <cmath>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "gridshield/dt/config.hpp"
#include "gridshield/dt/policy.hpp"
#include "gridshield/dt/weights.hpp"

#include "test_tmp.hpp"

namespace formulation_test {
namespace dt = gridshield::dt;
using gridshield::ActStatus;
using gridshield::Index;

dt::Config small() {
  dt::Config c;
  c.state_dim = 4;
  c.act_dim = 2;
  c.n_layer = 1;
  c.n_head = 2;
  c.d_model = 8;
  c.context = 4;
  c.max_timestep = 32;
  c.rtg_scale = 2.0;
  return c;
}

/// Every step's reward: +5 (the prompt falls by 5) or −5 (it rises by 5).
double plus5(const Eigen::VectorXd&, const Eigen::VectorXd&, void*) noexcept {
  return 5.0;
}
double minus5(const Eigen::VectorXd&, const Eigen::VectorXd&, void*) noexcept {
  return -5.0;
}

TEST_CASE("dt::Config formulation keys: the paper defaults write no new key") {
  const dt::Config c = small();
  const auto j = nlohmann::json::parse(c.to_json());
  CHECK(j.size() == 13);  // the 13 keys of the paper formulation, as before
  for (const char* k :
       {"action_space", "state_features", "loss", "huber_delta", "action_scaling", "lr_schedule",
        "zero_init_head", "rtg_min", "rtg_max", "ace_integral_tau_s"})
    CHECK_FALSE(j.contains(k));
  const auto back = dt::Config::from_json(c.to_json());
  CHECK(back == c);
  CHECK(back.action_space == dt::ActionSpace::units);
  CHECK(back.state_features == dt::StateFeatures::full);
  CHECK(back.loss == dt::LossKind::mse);
  CHECK_FALSE(back.has_rtg_range());
}

TEST_CASE("dt::Config formulation keys round-trip through JSON and the weights file") {
  dt::Config c = small();
  c.action_space = dt::ActionSpace::area_residual;
  c.action_mode = dt::ActionMode::absolute;
  c.state_features = dt::StateFeatures::compact;
  c.ace_integral_tau_s = 12.5;
  c.loss = dt::LossKind::huber;
  c.huber_delta = 0.5;
  c.action_scaling = dt::ActionScaling::quantile;
  c.action_scale_quantile = 0.95;
  c.lr_schedule = dt::LrSchedule::cosine;
  c.zero_init_head = true;
  c.rtg_min = -40.0;
  c.rtg_max = -1.0;
  c.target_return = -3.0;
  const auto j = nlohmann::json::parse(c.to_json());
  CHECK(j.at("action_space") == "area_residual");
  CHECK(j.at("state_features") == "compact");
  CHECK(j.at("loss") == "huber");
  CHECK(j.at("huber_delta") == 0.5);
  CHECK(j.at("action_scaling") == "quantile");
  CHECK(j.at("lr_schedule") == "cosine");
  CHECK(j.at("rtg_min") == -40.0);
  CHECK(dt::Config::from_json(c.to_json()) == c);
  const auto path = gridshield::testing::tmp_file("dt_formulation_cfg.safetensors");
  dt::Weights(c).save(path);
  CHECK(dt::Weights::load(path).config() == c);
}

TEST_CASE("dt::Config formulation keys: bad values are refused, naming the key") {
  const auto base = nlohmann::json::parse(small().to_json());
  auto with = [&](const char* k, nlohmann::json v) {
    auto j = base;
    j[k] = v;
    return j.dump();
  };
  CHECK_THROWS_WITH_AS(dt::Config::from_json(with("action_space", "areas"), "m.st"),
                       doctest::Contains("m.st: config field 'action_space' is 'areas', "
                                         "expected units or area_residual"),
                       gridshield::ConfigError);
  CHECK_THROWS_WITH_AS(dt::Config::from_json(with("state_features", 3), "m.st"),
                       doctest::Contains("m.st: config key 'state_features' is not a string"),
                       gridshield::LoadError);
  CHECK_THROWS_WITH_AS(
      dt::Config::from_json(with("loss", "l1"), "m.st"),
      doctest::Contains("m.st: config field 'loss' is 'l1', expected mse or huber"),
      gridshield::ConfigError);
  CHECK_THROWS_WITH_AS(dt::Config::from_json(with("huber_delta", -1.0), "m.st"),
                       doctest::Contains("'huber_delta' must be finite and > 0"),
                       gridshield::ConfigError);
  CHECK_THROWS_WITH_AS(dt::Config::from_json(with("action_space", "area_residual"), "m.st"),
                       doctest::Contains("'action_mode' must be absolute with action_space "
                                         "area_residual"),
                       gridshield::ConfigError);
  CHECK_THROWS_WITH_AS(
      dt::Config::from_json(with("rtg_min", -5.0), "m.st"),
      doctest::Contains("m.st: config has only one of the keys 'rtg_min' and 'rtg_max'"),
      gridshield::LoadError);
  auto j = base;
  j["rtg_min"] = -5.0;
  j["rtg_max"] = -1.0;
  j["target_return"] = 0.5;  // above the training range
  CHECK_THROWS_WITH_AS(dt::Config::from_json(j.dump(), "m.st"),
                       doctest::Contains("'target_return' (0.500000) must lie inside"),
                       gridshield::ConfigError);
  j["target_return"] = -2.0;
  CHECK(dt::Config::from_json(j.dump(), "m.st").has_rtg_range());
  CHECK_THROWS_WITH_AS(dt::Config::from_json(with("zero_init_head", 1), "m.st"),
                       doctest::Contains("m.st: config key 'zero_init_head' is not a boolean"),
                       gridshield::LoadError);
}

TEST_CASE("dt::DtPolicy keeps the prompt inside the training range of returns-to-go") {
  dt::Config c = small();
  c.rtg_min = -10.0;
  c.rtg_max = -2.0;
  c.target_return = -3.0;
  const auto w = std::make_shared<const dt::Weights>(dt::Weights::random(c, 4));
  Eigen::VectorXd obs = Eigen::VectorXd::Ones(4), out(2);
  for (auto fn : {&plus5, &minus5}) {
    dt::DtPolicy::Options o;
    o.reward = fn;
    dt::DtPolicy pi(w, o);
    CHECK(pi.return_to_go() == -3.0);
    for (int t = 0; t < 10; ++t) {
      REQUIRE(pi.act(obs, out) == ActStatus::ok);
      // the token the network read at this step
      const auto win = pi.window();
      const float rhat = win.returns_to_go[win.length - 1];
      CHECK(rhat >= static_cast<float>(-10.0 / 2.0));
      CHECK(rhat <= static_cast<float>(-2.0 / 2.0));
      pi.on_applied(out);
      CHECK(pi.return_to_go() >= -10.0);
      CHECK(pi.return_to_go() <= -2.0);
    }
    // +5 per step drives the prompt down to rtg_min, −5 up to rtg_max, and no further
    CHECK(pi.return_to_go() == (fn == &plus5 ? -10.0 : -2.0));
  }
  // an explicit prompt outside the range starts clamped; add_reward is clamped too
  dt::DtPolicy::Options o;
  o.target_return = 100.0;
  dt::DtPolicy pi(w, o);
  CHECK(pi.return_to_go() == -2.0);
  pi.add_reward(1e9);
  CHECK(pi.return_to_go() == -10.0);
  // a model without a recorded range behaves as before: no clamp
  dt::Config free = small();
  free.target_return = 100.0;
  dt::DtPolicy::Options of;
  of.reward = &minus5;
  dt::DtPolicy pf(std::make_shared<const dt::Weights>(dt::Weights::random(free, 4)), of);
  REQUIRE(pf.act(obs, out) == ActStatus::ok);
  pf.on_applied(out);
  CHECK(pf.return_to_go() == 105.0);
}

}  // namespace formulation_test
