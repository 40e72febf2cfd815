// SPDX-License-Identifier: MIT
// The training side of docs/dt.md#formulation on small in-memory datasets with hand-computed
// answers: area-residual targets (and the refusal without reference_actions), compact feature
// rows, robust action scaling, the training range of returns-to-go and the held-out prompt,
// cosine learning-rate decay, the zero-initialised head.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "gridshield/dt/config.hpp"
#include "gridshield/dt/features.hpp"
#include "gridshield/dt/train/dataset.hpp"
#include "gridshield/dt/train/formulation.hpp"
#include "gridshield/dt/train/trainer.hpp"
#include "gridshield/dt/train/weights_adapter.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/io/safetensors.hpp"

#include "test_tmp.hpp"

namespace dt = gridshield::dt;
namespace dtt = gridshield::dt::train;

namespace formulation_train_test {

using gridshield::Index;

/// Episodes of the given lengths, S = 2, A = 3; rewards r_t given per step.
dtt::OfflineDataset make(const std::vector<int>& lens, const std::vector<float>& rewards) {
  dtt::OfflineDataset d;
  d.state_dim = 2;
  d.act_dim = 3;
  d.source = "toy";
  Index n = 0;
  for (int len : lens)
    for (int t = 0; t < len; ++t, ++n) {
      d.observations.insert(d.observations.end(), {static_cast<float>(t), 1.0f});
      d.actions.insert(d.actions.end(), {100.0f + static_cast<float>(t), 200.0f, 300.0f});
      d.rewards.push_back(rewards.empty() ? -1.0f : rewards[static_cast<std::size_t>(n)]);
      d.terminals.push_back(0);
      d.timeouts.push_back(t + 1 == len);
    }
  d.steps = n;
  return d;
}

/// A tiny network config for trainer tests.
dt::Config tiny() {
  dt::Config c;
  c.state_dim = 2;
  c.act_dim = 3;
  c.n_layer = 1;
  c.n_head = 2;
  c.d_model = 8;
  c.context = 3;
  c.max_timestep = 16;
  return c;
}

TEST_CASE("dt::train::area_residual_targets sums behaviour minus reference per area") {
  auto d = make({2}, {});
  // units 0 and 2 in area 0, unit 1 in area 1
  d.reference_actions = {99.0f,  201.5f, 300.25f,  // step 0
                         100.0f, 200.0f, 299.0f};  // step 1
  const auto r = dtt::area_residual_targets(d, {0, 1, 0}, 2);
  REQUIRE(r.size() == 4);
  // step 0: area 0 = (100 - 99) + (300 - 300.25) = 0.75; area 1 = 200 - 201.5 = -1.5
  CHECK(r[0] == doctest::Approx(0.75));
  CHECK(r[1] == doctest::Approx(-1.5));
  // step 1: area 0 = (101 - 100) + (300 - 299) = 2; area 1 = 0
  CHECK(r[2] == doctest::Approx(2.0));
  CHECK(r[3] == 0.0f);

  dtt::Formulation f;
  f.action_space = dt::ActionSpace::area_residual;
  f.unit_area = {0, 1, 0};
  f.n_areas = 2;
  const auto o = dtt::apply_formulation(d, dtt::split_episodes(d), f);
  CHECK(o.act_dim == 2);
  CHECK(o.actions == r);
  CHECK(o.reference_actions.empty());
  CHECK(o.observations == d.observations);  // full state: unchanged

  // A behaviour that is the reference gives the residual 0 everywhere.
  d.reference_actions = d.actions;
  for (float v : dtt::area_residual_targets(d, {0, 1, 0}, 2)) CHECK(v == 0.0f);
}

TEST_CASE("dt::train::load_dataset_safetensors reads infos/reference_action when present") {
  const auto d = make({2, 1}, {});
  const std::int64_t n = d.steps;
  std::vector<float> ref(d.actions.size());
  for (std::size_t i = 0; i < ref.size(); ++i) ref[i] = 0.5f * static_cast<float>(i);
  auto write = [&](bool with_ref, std::int64_t rows, std::int64_t cols) {
    gridshield::io::SafetensorsWriter w;
    w.add<float>("observations", {n, 2}, std::span<const float>(d.observations));
    w.add<float>("actions", {n, 3}, std::span<const float>(d.actions));
    w.add<float>("rewards", {n}, std::span<const float>(d.rewards));
    w.add<std::uint8_t>("terminals", {n}, std::span<const std::uint8_t>(d.terminals));
    w.add<std::uint8_t>("timeouts", {n}, std::span<const std::uint8_t>(d.timeouts));
    if (with_ref)
      w.add<float>("infos/reference_action", {rows, cols},
                   std::span<const float>(ref.data(), static_cast<std::size_t>(rows * cols)));
    const auto path = gridshield::testing::tmp_file("dt_formulation_ref.safetensors");
    w.write(path);
    return path;
  };
  CHECK(dtt::load_dataset_safetensors(write(false, n, 3)).reference_actions.empty());
  CHECK(dtt::load_dataset_safetensors(write(true, n, 3)).reference_actions == ref);
  CHECK_THROWS_WITH_AS(dtt::load_dataset_safetensors(write(true, 1, 2)),
                       doctest::Contains("tensor 'infos/reference_action' has shape [1, 2], "
                                         "expected [3, 3]"),
                       gridshield::LoadError);
}

TEST_CASE("dt::train::area_residual_targets refuses a dataset without reference_actions") {
  const auto d = make({3}, {});
  CHECK_THROWS_WITH_AS(dtt::area_residual_targets(d, {0, 1, 0}, 2),
                       doctest::Contains("toy: action_space area_residual needs the reference "
                                         "controller's setpoints (N, A), "
                                         "'infos/reference_action'"),
                       gridshield::ConfigError);
  dtt::Formulation f;
  f.action_space = dt::ActionSpace::area_residual;
  f.unit_area = {0, 1, 0};
  f.n_areas = 2;
  CHECK_THROWS_AS(dtt::apply_formulation(d, dtt::split_episodes(d), f), gridshield::ConfigError);
  auto bad = make({3}, {});
  bad.reference_actions = {1.0f, 2.0f};  // wrong size
  CHECK_THROWS_WITH_AS(bad.validate(), doctest::Contains("tensor 'reference_actions' has 2 values"),
                       gridshield::LoadError);
  auto two = make({2}, {});
  two.reference_actions = two.actions;
  CHECK_THROWS_WITH_AS(dtt::area_residual_targets(two, {0, 1}, 2),
                       doctest::Contains("unit-to-area map has 2 entries"),
                       gridshield::ConfigError);
}

TEST_CASE("dt::train::compact_feature_rows follows the documented recurrences per episode") {
  // One area: obs = [theta_a, theta_b, f_coi, P_branch, P_gen_0, P_gen_1, ACE]
  dt::CompactFeatureSpec s;
  s.observation_dim = 7;
  s.f_coi = 2;
  s.dt_s = 0.1;
  s.integral_tau_s = 2.0;
  dt::CompactFeatureSpec::Area a;
  a.ace = 6;
  a.theta = {0, 1};
  a.ties = {{3, -1.0}};
  a.p_gen = {4, 5};
  a.p_max_mw = 500;
  a.p_min_mw = 50;
  s.areas = {a};
  dtt::OfflineDataset d;
  d.state_dim = 7;
  d.act_dim = 1;
  d.source = "toy";
  const double pi = 3.14159265358979323846;
  // two episodes of 3 steps; theta_b wraps across pi in episode 0
  const double th_a[6] = {0.0, 0.01, 0.03, 1.0, 1.0, 1.0};
  const double th_b[6] = {pi - 0.01, -pi + 0.01, -pi + 0.03, 0.5, 0.5, 0.5};
  const double ace[6] = {10, 12, 9, -4, -4, 0};
  const double f[6] = {60.0, 59.99, 59.97, 60.02, 60.02, 60.0};
  for (int t = 0; t < 6; ++t) {
    d.observations.insert(
        d.observations.end(),
        {static_cast<float>(th_a[t]), static_cast<float>(th_b[t]), static_cast<float>(f[t]), 100.0f,
         200.0f, 100.0f, static_cast<float>(ace[t])});
    d.actions.push_back(0.0f);
    d.rewards.push_back(-1.0f);
    d.terminals.push_back(0);
    d.timeouts.push_back(t == 2 || t == 5);
  }
  d.steps = 6;
  const auto eps = dtt::split_episodes(d);
  const auto rows = dtt::compact_feature_rows(d, eps, s);
  REQUIRE(rows.size() == 6 * 9);
  const double rho = std::exp(-0.1 / 2.0);
  auto at = [&](int t, int j) {
    return static_cast<double>(rows[static_cast<std::size_t>(t * 9 + j)]);
  };
  // ACE, dACE, integral
  CHECK(at(0, 0) == doctest::Approx(10));
  CHECK(at(0, 1) == 0.0);
  CHECK(at(0, 2) == doctest::Approx(1.0));
  CHECK(at(1, 1) == doctest::Approx(2));
  CHECK(at(1, 2) == doctest::Approx(rho * 1.0 + 1.2));
  CHECK(at(2, 2) == doctest::Approx(rho * (rho * 1.0 + 1.2) + 0.9));
  // area frequency: step 1 angle changes 0.01 and 0.02 (wrapped), mean 0.015 rad per 0.1 s
  CHECK(at(0, 3) == doctest::Approx(0.0));  // f_coi - f0 at the first step
  CHECK(at(1, 3) == doctest::Approx(0.015 / (2 * pi * 0.1)).epsilon(1e-4));
  CHECK(at(2, 3) == doctest::Approx(0.02 / (2 * pi * 0.1)).epsilon(1e-4));
  // export = -P_branch, headroom up 500 - 300, down 300 - 50
  CHECK(at(1, 4) == doctest::Approx(-100));
  CHECK(at(1, 5) == doctest::Approx(200));
  CHECK(at(1, 6) == doctest::Approx(250));
  // f_coi - f0 and ROCOF
  CHECK(at(2, 7) == doctest::Approx(-0.03).epsilon(1e-4));
  CHECK(at(2, 8) == doctest::Approx(-0.2).epsilon(1e-3));
  // episode 1 starts afresh: no difference, integral from 0
  CHECK(at(3, 1) == 0.0);
  CHECK(at(3, 2) == doctest::Approx(-0.4));
  CHECK(at(3, 3) == doctest::Approx(0.02).epsilon(1e-4));
  CHECK(at(3, 8) == 0.0);
  CHECK(at(5, 1) == doctest::Approx(4));

  dtt::Formulation fm;
  fm.state_features = dt::StateFeatures::compact;
  fm.features = s;
  const auto o = dtt::apply_formulation(d, eps, fm);
  CHECK(o.state_dim == 9);
  CHECK(o.observations == rows);
  d.observations[3 * 7 + 6] = std::numeric_limits<float>::quiet_NaN();
  CHECK_THROWS_AS(dtt::compact_feature_rows(d, eps, s), gridshield::ConfigError);
  s.f_coi = 7;
  CHECK_THROWS_WITH_AS(dt::CompactFeatures{s}, doctest::Contains("f_coi column 7 is outside"),
                       gridshield::ConfigError);
}

TEST_CASE(
    "dt::train::fit_normalisation quantile scaling ignores rare spikes; max keeps 1.1 x max") {
  // one unit, deltas 1, 2, ..., 99 and one spike of 1000
  dtt::OfflineDataset d;
  d.state_dim = 1;
  d.act_dim = 1;
  d.source = "toy";
  float a = 0;
  for (int t = 0; t <= 100; ++t) {
    if (t > 0) a += t < 100 ? static_cast<float>(t) : 1000.0f;
    d.observations.push_back(0.0f);
    d.actions.push_back(a);
    d.rewards.push_back(-1.0f);
    d.terminals.push_back(0);
    d.timeouts.push_back(t == 100);
  }
  d.steps = 101;
  const auto eps = dtt::split_episodes(d);
  const auto zmax = dtt::fit_normalisation(d, eps, {0});
  CHECK(zmax.action_scale[0] == doctest::Approx(1100.0));
  dtt::NormalisationOptions o;
  o.scaling = dt::ActionScaling::quantile;
  o.scale_quantile = 0.9;  // nearest rank ceil(0.9 * 100) = 90 -> the 90th smallest |delta|
  CHECK(dtt::fit_normalisation(d, eps, {0}, o).action_scale[0] == doctest::Approx(90.0));
  o.scale_quantile = 1.0;
  CHECK(dtt::fit_normalisation(d, eps, {0}, o).action_scale[0] == doctest::Approx(1000.0));
  // absolute mode with zero_action_mean: the scale of |a| itself, mean 0
  o.mode = dt::ActionMode::absolute;
  o.zero_action_mean = true;
  o.scale_quantile = 0.5;
  const auto za = dtt::fit_normalisation(d, eps, {0}, o);
  CHECK(za.action_mean[0] == 0.0f);
  std::vector<double> v(d.actions.begin(), d.actions.end());
  std::sort(v.begin(), v.end());
  CHECK(za.action_scale[0] == doctest::Approx(v[50]));  // ceil(0.5 * 101) = 51st smallest
  o.scale_quantile = 0.0;
  CHECK_THROWS_AS(dtt::fit_normalisation(d, eps, {0}, o), gridshield::ConfigError);
}

TEST_CASE("dt::train::held_out_prompt never leaves the training range of returns-to-go") {
  // training episodes 0, 1 (lengths 5, 3, rewards -1): returns-to-go in [-5, -1];
  // held-out episodes 2 (return +3: better than anything seen) and 3 (return -2)
  std::vector<float> r(5 + 3, -1.0f);
  r.insert(r.end(), {1.0f, 2.0f});    // episode 2
  r.insert(r.end(), {-1.0f, -1.0f});  // episode 3
  const auto d = make({5, 3, 2, 2}, r);
  const auto eps = dtt::split_episodes(d);
  const auto z = dtt::fit_normalisation(d, eps, {0, 1});
  CHECK(z.rtg_min == -5.0);
  CHECK(z.rtg_max == -1.0);
  CHECK(z.best_return == -3.0);
  CHECK(dtt::held_out_prompt(d, eps, {3}, z, 1.0) == -2.0);     // inside: kept
  CHECK(dtt::held_out_prompt(d, eps, {2, 3}, z, 1.0) == -1.0);  // +3 clamped to rtg_max
  CHECK(dtt::held_out_prompt(d, eps, {2, 3}, z, 0.5) == -2.0);
  CHECK_THROWS_AS(dtt::held_out_prompt(d, eps, {}, z, 0.5), gridshield::ConfigError);
  // and the config refuses a prompt outside its recorded range
  dt::Config c = tiny();
  c.rtg_min = z.rtg_min;
  c.rtg_max = z.rtg_max;
  c.target_return = dtt::held_out_prompt(d, eps, {2, 3}, z, 1.0);
  CHECK_NOTHROW(c.validate());
  c.target_return = 3.0;
  CHECK_THROWS_WITH_AS(c.validate(), doctest::Contains("must lie inside [rtg_min, rtg_max]"),
                       gridshield::ConfigError);
}

TEST_CASE("dt::train::Trainer::learning_rate: linear warm-up, then cosine to lr_min_ratio") {
  const auto cfg = tiny();
  const auto dims = dtt::dims_from_config(cfg);
  dtt::TrainerConfig tc;
  tc.adamw.lr = 1e-3;
  tc.warmup_steps = 10;
  tc.decay_steps = 100;
  tc.lr_min_ratio = 0.1;
  const dtt::ParamLayout layout(dims);
  dtt::Trainer<float> tr(dims, tc, 2,
                         dtt::params_from_weights<float>(dt::Weights::random(cfg, 3), layout));
  CHECK(tr.learning_rate(0) == doctest::Approx(1e-4));
  CHECK(tr.learning_rate(9) == doctest::Approx(1e-3));
  CHECK(tr.learning_rate(10) == doctest::Approx(1e-3));
  CHECK(tr.learning_rate(60) == doctest::Approx(1e-3 * (0.1 + 0.9 * 0.5)));  // cos(pi/2) = 0
  CHECK(tr.learning_rate(35) ==
        doctest::Approx(1e-3 * (0.1 + 0.9 * 0.5 * (1 + std::cos(3.14159265358979 / 4)))));
  CHECK(tr.learning_rate(110) == doctest::Approx(1e-4));
  CHECK(tr.learning_rate(1000) == doctest::Approx(1e-4));
  tc.decay_steps = 0;  // the old constant schedule
  dtt::Trainer<float> flat(dims, tc, 2,
                           dtt::params_from_weights<float>(dt::Weights::random(cfg, 3), layout));
  CHECK(flat.learning_rate(500) == 1e-3);
  tc.lr_min_ratio = 2;
  CHECK_THROWS_AS(
      dtt::Trainer<float>(dims, tc, 2,
                          dtt::params_from_weights<float>(dt::Weights::random(cfg, 3), layout)),
      gridshield::ConfigError);
}

TEST_CASE("dt::train zero-initialised action head: the initial model predicts exactly 0") {
  const auto cfg = tiny();
  const auto dims = dtt::dims_from_config(cfg);
  const dtt::ParamLayout layout(dims);
  auto p = dtt::params_from_weights<float>(dt::Weights::random(cfg, 9), layout);
  for (const char* n : {"predict_action.weight", "predict_action.bias"}) {
    const auto& s = layout.at(n);
    std::fill_n(p.begin() + s.offset, s.numel, 0.0f);
  }
  const auto d = make({6, 6}, {});
  const auto eps = dtt::split_episodes(d);
  const auto z = dtt::fit_normalisation(d, eps, {0, 1});
  const dtt::WindowData wd(d, dims, z, eps);
  const auto w = wd.windows(eps, {0, 1});
  dtt::Batch<float> b(dims, 4);
  wd.fill(b, w.data(), 4);
  dtt::TrainerConfig tc;
  tc.dropout = 0;
  dtt::Trainer<float> tr(dims, tc, 4, p);
  std::vector<float> pred(static_cast<std::size_t>(4 * dims.context * dims.act_dim), 1.0f);
  const auto l = tr.predict(b.view(), pred.data());
  for (float v : pred) CHECK(v == 0.0f);
  // its loss is the zero predictor's, and the head still gets a gradient (it can learn)
  CHECK(l.mse == doctest::Approx(dtt::zero_predictor_mse(wd, dims, {w.begin(), w.begin() + 4})));
  (void)tr.compute_gradients(b.view(), false);
  const auto& hs = layout.at("predict_action.weight");
  double g2 = 0;
  for (Index i = 0; i < hs.numel; ++i) g2 += std::pow(tr.grads()[hs.offset + i], 2);
  CHECK(g2 > 0);
}

}  // namespace formulation_train_test
