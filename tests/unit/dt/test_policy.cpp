// SPDX-License-Identifier: MIT
// dt::DtPolicy on a toy plant: concept, bookkeeping, normalisation, EMA, ramp clip, bad input.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>

#include "gridshield/concepts/policy.hpp"
#include "gridshield/dt/forward.hpp"
#include "gridshield/dt/policy.hpp"

#include "test_tmp.hpp"

namespace {
namespace dt = gridshield::dt;
using gridshield::ActStatus;
using gridshield::Index;

constexpr Index kS = 5, kA = 3;

/// x' = 0.9 x + B a: a stable linear toy plant, observation = state.
struct ToyPlant {
  using Observation = Eigen::VectorXd;
  using Action = Eigen::VectorXd;
  Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(kS, -1.0, 1.0);
  Eigen::MatrixXd B = Eigen::MatrixXd::Constant(kS, kA, 0.1);
  void observe(Observation& o) const noexcept { o = x; }
  gridshield::StepStatus step(const Action& a) noexcept {
    x = 0.9 * x + B * a;
    return gridshield::StepStatus::ok;
  }
  Index action_dim() const noexcept { return kA; }
  Index observation_dim() const noexcept { return kS; }
  void clamp_action(Action& a) const noexcept { a = a.cwiseMax(-5.0).cwiseMin(5.0); }
};
static_assert(gridshield::Plant<ToyPlant>);
static_assert(gridshield::PolicyFor<dt::DtPolicy, ToyPlant>);
static_assert(
    noexcept(std::declval<dt::DtPolicy&>().on_applied(std::declval<const Eigen::VectorXd&>())));

/// Reward of the toy task: minus the L1 norm of the state.
double toy_reward(const Eigen::VectorXd& obs, const Eigen::VectorXd&, void*) noexcept {
  return -obs.lpNorm<1>();
}

std::shared_ptr<const dt::Weights> toy_weights() {
  dt::Config c;
  c.state_dim = kS;
  c.act_dim = kA;
  c.n_layer = 2;
  c.n_head = 2;
  c.d_model = 16;
  c.context = 4;
  c.max_timestep = 64;
  c.rtg_scale = 10.0;
  c.target_return = 5.0;
  auto w = dt::Weights::random(c, 3);
  // Large weights so outputs are far from zero, and a visible normalisation.
  for (auto& p : w.params_mut()) p *= 40.0f;
  w.repack();
  w.set_normalisation(Eigen::VectorXf::LinSpaced(kS, -0.5f, 0.5f),
                      Eigen::VectorXf::Constant(kS, 2.0f), Eigen::Vector3f(0.5f, 1.0f, 2.0f));
  return std::make_shared<const dt::Weights>(std::move(w));
}

/// The network's raw normalised delta for a hand-built window.
Eigen::VectorXf raw(const dt::Weights& w, const std::vector<float>& rtg,
                    const std::vector<float>& s, const std::vector<float>& a,
                    const std::vector<std::int64_t>& t) {
  dt::Workspace ws(w, static_cast<Index>(t.size()));
  return dt::forward_decision(
      w, ws, {rtg.data(), s.data(), a.data(), t.data(), static_cast<Index>(t.size())});
}
}  // namespace

TEST_CASE("dt::DtPolicy first action = initial dispatch + denormalised network delta") {
  const auto w = toy_weights();
  dt::DtPolicy::Options o;
  o.initial_action = Eigen::Vector3d(1.0, 2.0, 3.0);
  dt::DtPolicy pi(w, o);
  ToyPlant plant;
  Eigen::VectorXd obs(kS), out(kA);
  plant.observe(obs);
  REQUIRE(pi.act(obs, out) == ActStatus::ok);
  std::vector<float> s(kS);
  for (Index i = 0; i < kS; ++i)
    s[i] = (static_cast<float>(obs[i]) - w->state_mean()[i]) / w->state_std()[i];
  const Eigen::VectorXf d = raw(*w, {static_cast<float>(5.0 / 10.0)}, s, {0, 0, 0}, {0});
  for (Index j = 0; j < kA; ++j)
    CHECK(out[j] ==
          doctest::Approx(o.initial_action[j] + w->action_scale()[j] * d[j]).epsilon(1e-6));
  CHECK((out - o.initial_action).norm() > 1e-3);  // the test would notice a zero delta
}

TEST_CASE("dt::DtPolicy keeps the (R̂, s, a) ring, return-to-go and timesteps in step") {
  const auto w = toy_weights();
  dt::DtPolicy::Options o;
  o.reward = toy_reward;
  dt::DtPolicy pi(w, o);
  ToyPlant plant;
  Eigen::VectorXd obs(kS), out(kA), applied(kA);
  double rtg = 5.0;
  std::vector<double> rtgs;
  std::vector<Eigen::VectorXd> applieds{Eigen::VectorXd::Zero(kA)};
  for (int t = 0; t < 7; ++t) {
    plant.observe(obs);
    REQUIRE(pi.act(obs, out) == ActStatus::ok);
    rtgs.push_back(rtg);
    applied = 0.5 * out;  // the "shield" changes the proposal
    plant.clamp_action(applied);
    pi.on_applied(applied);
    rtg -= toy_reward(obs, applied, nullptr);
    applieds.push_back(applied);
    (void)plant.step(applied);
    CHECK(pi.return_to_go() == doctest::Approx(rtg));
    const auto win = pi.window();
    const Index n = std::min<Index>(t + 1, 4);
    REQUIRE(win.length == n);
    for (Index k = 0; k < n; ++k) {
      const int step = t - static_cast<int>(n) + 1 + static_cast<int>(k);
      CHECK(win.timesteps[k] == step);
      CHECK(win.returns_to_go[k] == doctest::Approx(rtgs[step] / 10.0).epsilon(1e-6));
      for (Index j = 0; j < kA; ++j) {
        const double tok = (applieds[step + 1][j] - applieds[step][j]) / w->action_scale()[j];
        CHECK(win.actions[k * kA + j] == doctest::Approx(tok).epsilon(1e-5));
      }
    }
  }
  CHECK(pi.step_count() == 7);
  pi.reset();
  CHECK(pi.history_length() == 0);
  CHECK(pi.return_to_go() == 5.0);
}

TEST_CASE("dt::DtPolicy without on_applied takes its own proposal as applied") {
  dt::DtPolicy pi(toy_weights(), {});
  ToyPlant plant;
  Eigen::VectorXd obs(kS), a0(kA), a1(kA);
  plant.observe(obs);
  REQUIRE(pi.act(obs, a0) == ActStatus::ok);
  (void)plant.step(a0);
  plant.observe(obs);
  REQUIRE(pi.act(obs, a1) == ActStatus::ok);
  CHECK(pi.last_applied().isApprox(a0));
}

TEST_CASE("dt::DtPolicy ramp clip bounds every delta and EMA blends with the applied delta") {
  const auto w = toy_weights();
  dt::DtPolicy::Options clip;
  clip.ramp_limit = Eigen::Vector3d(0.01, 0.02, 0.0);
  dt::DtPolicy::Options ema;
  ema.ema_alpha = 0.25;
  dt::DtPolicy pc(w, clip), pe(w, ema), p1(w, {});
  ToyPlant plant;
  Eigen::VectorXd obs(kS), oc(kA), oe(kA), o1(kA);
  Eigen::VectorXd applied = Eigen::VectorXd::Zero(kA), prev_delta = Eigen::VectorXd::Zero(kA);
  for (int t = 0; t < 6; ++t) {
    plant.observe(obs);
    REQUIRE(pc.act(obs, oc) == ActStatus::ok);
    REQUIRE(pe.act(obs, oe) == ActStatus::ok);
    REQUIRE(p1.act(obs, o1) == ActStatus::ok);
    for (Index j = 0; j < kA; ++j)
      CHECK(std::abs(oc[j] - applied[j]) <= clip.ramp_limit[j] + 1e-15);
    const Eigen::VectorXd raw_delta = o1 - applied;
    CHECK((oe - applied).isApprox(0.25 * raw_delta + 0.75 * prev_delta, 1e-12));
    const Eigen::VectorXd next = applied + Eigen::Vector3d(0.1, -0.2, 0.05 * t);
    prev_delta = next - applied;
    applied = next;
    pc.on_applied(applied);
    pe.on_applied(applied);
    p1.on_applied(applied);
    (void)plant.step(applied);
  }
}

TEST_CASE("dt::DtPolicy returns non-OK statuses on NaN/Inf input and non-finite output") {
  const auto w = toy_weights();
  dt::DtPolicy pi(w, {});
  Eigen::VectorXd obs = Eigen::VectorXd::Zero(kS), out(kA);
  obs[2] = std::numeric_limits<double>::quiet_NaN();
  CHECK(pi.act(obs, out) == ActStatus::invalid_observation);
  obs[2] = std::numeric_limits<double>::infinity();
  CHECK(pi.act(obs, out) == ActStatus::invalid_observation);
  CHECK(pi.history_length() == 0);
  Eigen::VectorXd short_obs = Eigen::VectorXd::Zero(kS - 1);
  CHECK(pi.act(short_obs, out) == ActStatus::invalid_observation);

  auto bad = *w;
  bad.params_mut()[bad.layout().predict_action.bias] = std::numeric_limits<float>::quiet_NaN();
  bad.repack();
  dt::DtPolicy pn(std::move(bad), {});
  obs.setZero();
  CHECK(pn.act(obs, out) == ActStatus::non_finite_output);
}

TEST_CASE("dt::DtPolicy rejects options that do not fit the model") {
  const auto w = toy_weights();
  dt::DtPolicy::Options o;
  o.ema_alpha = 0.0;
  CHECK_THROWS_AS(dt::DtPolicy(w, o), gridshield::ConfigError);
  o = {};
  o.ramp_limit = Eigen::VectorXd::Ones(kA + 1);
  CHECK_THROWS_WITH_AS(dt::DtPolicy(w, o), doctest::Contains("'ramp_limit' must have act_dim = 3"),
                       gridshield::ConfigError);
  o = {};
  o.threads = 3;
  CHECK_THROWS_AS(dt::DtPolicy(w, o), gridshield::ConfigError);
}

TEST_CASE("dt::DtPolicy on two threads gives bit-identical actions") {
  const auto w = toy_weights();
  dt::DtPolicy::Options o2;
  o2.threads = 2;
  dt::DtPolicy p1(w, {}), p2(w, o2);
  ToyPlant plant;
  Eigen::VectorXd obs(kS), a1(kA), a2(kA);
  for (int t = 0; t < 6; ++t) {
    plant.observe(obs);
    REQUIRE(p1.act(obs, a1) == ActStatus::ok);
    REQUIRE(p2.act(obs, a2) == ActStatus::ok);
    CHECK(a1 == a2);
    (void)plant.step(a1);
  }
}

TEST_CASE("dt::DtPolicy absolute action mode: setpoints from the head, absolute action tokens") {
  // The same network read as delta and as absolute: on the first step the windows are equal
  // (zero action token), so the proposals differ by exactly action_mean - initial dispatch.
  const auto wd = toy_weights();
  dt::Config ca = wd->config();
  ca.action_mode = dt::ActionMode::absolute;
  dt::Weights wa(ca);
  std::copy(wd->params().begin(), wd->params().end(), wa.params_mut().begin());
  wa.repack();
  wa.set_normalisation(wd->state_mean(), wd->state_std(), wd->action_scale());
  const Eigen::Vector3f mean(10.0f, -20.0f, 30.0f);
  wa.set_action_mean(mean);
  const auto wap = std::make_shared<const dt::Weights>(std::move(wa));
  dt::DtPolicy::Options o;
  o.initial_action = Eigen::Vector3d(1.0, 2.0, 3.0);
  dt::DtPolicy pd(wd, o), pa(wap, o);
  ToyPlant plant;
  Eigen::VectorXd obs(kS), od(kA), oa(kA);
  plant.observe(obs);
  REQUIRE(pd.act(obs, od) == ActStatus::ok);
  REQUIRE(pa.act(obs, oa) == ActStatus::ok);
  const Eigen::VectorXd want = mean.cast<double>() - o.initial_action;
  for (Index j = 0; j < kA; ++j) CHECK(oa[j] - od[j] == doctest::Approx(want[j]).epsilon(1e-5));
  // The applied action becomes the token (a - action_mean) / action_scale.
  const Eigen::Vector3d applied(4.0, 5.0, 6.0);
  pa.on_applied(applied);
  const auto win = pa.window();
  for (Index j = 0; j < kA; ++j)
    CHECK(win.actions[j] == doctest::Approx((applied[j] - mean[j]) / wap->action_scale()[j]));
  // Saved and loaded: the mode and the offset survive the file.
  const auto path = gridshield::testing::tmp_file("dt_policy_absolute.safetensors");
  wap->save(path);
  const auto back = dt::Weights::load(path);
  CHECK(back.config().action_mode == dt::ActionMode::absolute);
  CHECK(back.action_mean() == mean);
  // An unknown mode is refused with the field named.
  CHECK_THROWS_WITH_AS(dt::Config::from_json(R"({"state_dim":5,"act_dim":3,"n_layer":1,"n_head":1,
    "d_model":4,"context":2,"max_timestep":8,"activation":"gelu_tanh","action_tanh":true,
    "layernorm_eps":1e-5,"action_mode":"sideways"})",
                                             "f.safetensors"),
                       doctest::Contains("action_mode"), gridshield::ConfigError);
}
