// SPDX-License-Identifier: MIT
// dt::train::Evaluator (evaluate.hpp): the model and its baselines on the same windows, on
// synthetic data where the answers are known; fit() validates on select_fit_windows().val.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "gridshield/dt/train/dataset.hpp"
#include "gridshield/dt/train/evaluate.hpp"
#include "gridshield/dt/train/fit.hpp"
#include "gridshield/dt/train/trainer.hpp"
#include "gridshield/dt/train/weights_adapter.hpp"
#include "gridshield/dt/weights.hpp"

namespace dt = gridshield::dt;
namespace dtt = gridshield::dt::train;

namespace evaluate_test {

using gridshield::Index;

constexpr Index kS = 3;  // [ACE area 0, ACE area 1, f]
constexpr Index kA = 4;  // units 0, 1 in area 0; units 2, 3 in area 1
constexpr Index kK = 8;

/// Episodes of `len` steps; ACE random (0 at each episode's first step), f random; each unit's
/// setpoint changes by gain_u · ACE of its area (gain 0: constant setpoints, zero targets).
/// A +/- 20 MW jump of unit 3 at step 30 of every episode when `jumps`.
dtt::OfflineDataset make_data(int episodes, int len, double gain, bool jumps, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> nd(0.f, 1.f);
  dtt::OfflineDataset d;
  d.state_dim = kS;
  d.act_dim = kA;
  d.steps = static_cast<Index>(episodes) * len;
  d.source = "synthetic";
  const double g[kA] = {0.5 * gain, 1.5 * gain, -1.0 * gain, 2.0 * gain};
  for (int e = 0; e < episodes; ++e) {
    double a[kA] = {100, 200, 300, 400};
    for (int t = 0; t < len; ++t) {
      const float ace0 = t == 0 ? 0.f : 3.f * nd(rng), ace1 = t == 0 ? 0.f : 2.f * nd(rng);
      d.observations.insert(d.observations.end(), {ace0, ace1, 60.f + 0.01f * nd(rng)});
      for (Index u = 0; u < kA; ++u) a[u] += g[u] * (u < 2 ? ace0 : ace1);
      if (jumps && t == 30) a[3] += (e % 2 ? 20.0 : -20.0);
      for (double v : a) d.actions.push_back(static_cast<float>(v));
      d.rewards.push_back(-1.f);
      d.terminals.push_back(0);
      d.timeouts.push_back(t == len - 1);
    }
  }
  d.validate();
  return d;
}

dtt::EvaluationSetup two_areas() {
  dtt::EvaluationSetup s;
  s.areas.push_back({"A0", {0, 1}, 0, 2, {}});
  s.areas.push_back({"A1", {2, 3}, 1, 2, {}});
  return s;
}

dtt::NetDims dims() {
  dtt::NetDims n;
  n.state_dim = kS;
  n.act_dim = kA;
  n.n_layer = 1;
  n.n_head = 2;
  n.d_model = 8;
  n.context = kK;
  n.max_timestep = 64;
  return n;
}

/// Everything an Evaluator refers to, kept alive together.
struct Fixture {
  dtt::OfflineDataset ds;
  std::vector<dtt::Episode> eps;
  dtt::EpisodeSplit split;
  dtt::Normalisation z;
  dtt::NetDims nd = dims();
  dtt::WindowData wd;
  dtt::Evaluator ev;
  std::vector<Index> train, val;
  Fixture(double gain, bool jumps)
      : ds(make_data(20, 60, gain, jumps, 7)),
        eps(dtt::split_episodes(ds)),
        split(dtt::split_80_10_10(static_cast<Index>(eps.size()), 3)),
        z(dtt::fit_normalisation(ds, eps, split.train)),
        wd(ds, nd, z, eps),
        ev(ds, eps, z, wd, nd, two_areas()),
        train(wd.windows(eps, split.train)),
        val(wd.windows(eps, split.val)) {}
};

}  // namespace evaluate_test

TEST_CASE("dt::train::Evaluator: targets linear in ACE -> the ridge probe has R2 = 1, MSE = 0") {
  const evaluate_test::Fixture f(1.0, false);
  const auto probe = f.ev.fit_probe(f.train, f.val);
  REQUIRE(probe.w.size() == 2);
  CHECK(probe.features[0] == 5);  // 1, ACE, dACE, integral, f
  const auto rep = f.ev.evaluate(f.val, probe);
  REQUIRE(rep.predictors.size() == 3);
  const auto& r = rep.at("ridge probe");
  for (double r2 : r.area_r2) CHECK(r2 > 0.9999);
  CHECK(r.mse < 1e-6 * rep.at("no change").mse);
  CHECK(r.mse_mw2 < 1e-4);
  const auto& zero = rep.at("no change");
  for (double r2 : zero.area_r2) CHECK(r2 < 0.0);  // predicting 0 is worse than the mean
  CHECK(zero.mse > 0.0);
  // i.i.d. ACE: repeating the last change is worse than holding
  CHECK(rep.at("repeat last").mse > zero.mse);
  // ΔP of area 0 is 2·ACE0 (gains 0.5 + 1.5): the probe's ACE weight, summed over the units
  CHECK(probe.w[0].row(1).sum() == doctest::Approx(2.0).epsilon(1e-4));
  CHECK(probe.w[1].row(1).sum() == doctest::Approx(1.0).epsilon(1e-4));
}

TEST_CASE("dt::train::Evaluator: zero targets -> every baseline has MSE 0") {
  const evaluate_test::Fixture f(0.0, false);
  const auto probe = f.ev.fit_probe(f.train, f.val);
  const auto rep = f.ev.evaluate(f.val, probe);
  for (const auto& p : rep.predictors) {
    INFO(p.name);
    CHECK(p.mse == doctest::Approx(0.0));
    CHECK(p.mse_mw2 == doctest::Approx(0.0));
    for (double r2 : p.area_r2) CHECK(std::isnan(r2));  // the target does not vary
  }
  CHECK(rep.event_windows == 0);
  CHECK(std::isnan(rep.at("no change").event_mse));
}

TEST_CASE("dt::train::Evaluator: the model and the baselines see identical windows") {
  using evaluate_test::Index;
  using evaluate_test::kK;
  const evaluate_test::Fixture f(0.2, true);  // ACE-driven steps < 1 MW: only the jumps exceed 5
  const auto probe = f.ev.fit_probe(f.train, f.val);
  Index seen = 0;
  std::vector<float> expect;
  dtt::Batch<float> one(f.nd, 1);
  // a "model" that predicts 0 must reproduce the no-change row exactly; it also checks that it is
  // shown the evaluated windows' targets in order
  auto zero_model = [&](const dtt::BatchView<float>& b, float* pred) {
    for (Index i = 0; i < b.count; ++i) {
      f.wd.fill(one, &f.val[static_cast<std::size_t>(seen + i)], 1);
      for (Index j = 0; j < kK * evaluate_test::kA; ++j)
        CHECK(b.targets[i * kK * evaluate_test::kA + j] == one.targets[j]);
    }
    std::fill_n(pred, b.count * kK * evaluate_test::kA, 0.0f);
    seen += b.count;
  };
  const auto rep = f.ev.evaluate(f.val, probe, zero_model, 5);
  CHECK(seen == static_cast<Index>(f.val.size()));
  CHECK(rep.windows == static_cast<Index>(f.val.size()));
  CHECK(rep.window_hash == dtt::hash_windows(f.val));
  const auto& m = rep.at("model");
  const auto& z = rep.at("no change");
  CHECK(m.mse == z.mse);
  CHECK(m.mse_mw2 == z.mse_mw2);
  CHECK(m.event_mse == z.event_mse);
  CHECK(m.quiet_mse == z.quiet_mse);
  CHECK(m.area_r2 == z.area_r2);
  // "no change" MSE = the mean squared normalised target = zero_predictor_mse on these windows
  CHECK(z.mse == doctest::Approx(dtt::zero_predictor_mse(f.wd, f.nd, f.val)).epsilon(1e-9));
  // the jump at step 30 makes the windows covering it event windows (and only those)
  Index events = 0;
  for (Index w : f.val) {
    const Index t0 = w - f.eps[static_cast<std::size_t>(w / 60)].begin;
    const bool covers = t0 <= 30 && 30 < t0 + kK;
    CHECK(f.ev.is_event(w) == covers);
    events += covers;
  }
  CHECK(rep.event_windows == events);
  CHECK(events > 0);
  CHECK(z.event_mse > z.quiet_mse);
  // a model that predicts the targets exactly: MSE 0, R2 1
  auto oracle = [](const dtt::BatchView<float>& b, float* pred) {
    std::copy_n(b.targets, b.count * kK * evaluate_test::kA, pred);
  };
  const auto exact = f.ev.evaluate(f.val, probe, oracle);
  CHECK(exact.at("model").mse == 0.0);
  for (double r2 : exact.at("model").area_r2) CHECK(r2 == doctest::Approx(1.0));
  CHECK(exact.window_hash == rep.window_hash);
}

TEST_CASE("dt::train::fit validates on select_fit_windows().val, the windows to evaluate on") {
  const evaluate_test::Fixture f(1.0, false);
  dt::Config cfg;
  cfg.state_dim = evaluate_test::kS;
  cfg.act_dim = evaluate_test::kA;
  cfg.n_layer = 1;
  cfg.n_head = 2;
  cfg.d_model = 8;
  cfg.context = evaluate_test::kK;
  cfg.max_timestep = 64;
  const auto nd = dtt::dims_from_config(cfg);
  dtt::TrainerConfig tc;
  dtt::Trainer<float> tr(
      nd, tc, 16,
      dtt::params_from_weights<float>(dt::Weights::random(cfg, 1), dtt::ParamLayout(nd)));
  dtt::FitConfig fc;
  fc.batch = 16;
  fc.max_epochs = 1;
  fc.max_steps_per_epoch = 1;
  fc.val_max = 10;
  fc.seed = 4;
  const auto chosen = dtt::select_fit_windows(f.train, f.val, fc);
  CHECK(chosen.val.size() == 10);
  const auto res = dtt::fit(
      tr, f.wd, f.train, f.val, fc, [](const dtt::StepProgress&) {},
      [](const dtt::EpochRecord&, bool) {});
  CHECK(res.val_window_starts == chosen.val);
  // the model row of evaluate() on those windows is the validation MSE fit() reported
  tr.params_mut().assign(res.best_params.begin(), res.best_params.end());
  const auto rep = f.ev.evaluate(
      chosen.val, dtt::RidgeProbe{},
      [&](const dtt::BatchView<float>& b, float* pred) { (void)tr.predict(b, pred); }, 16);
  CHECK(rep.at("model").mse == doctest::Approx(res.epochs.at(0).val_mse).epsilon(1e-6));
}
