// SPDX-License-Identifier: MIT
// AdamW, clipping, Trainer determinism, fit() early stopping and the checkpoint round trip.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <random>
#include <utility>
#include <vector>

#include "gridshield/dt/forward.hpp"
#include "gridshield/dt/train/dataset.hpp"
#include "gridshield/dt/train/fit.hpp"
#include "gridshield/dt/train/trainer.hpp"
#include "gridshield/dt/train/weights_adapter.hpp"
#include "gridshield/dt/weights.hpp"

#include "test_tmp.hpp"

namespace dt = gridshield::dt;
namespace dtt = gridshield::dt::train;
using gridshield::Index;

namespace {

dt::Config tiny_config(Index S = 6, Index A = 2) {
  dt::Config c;
  c.state_dim = S;
  c.act_dim = A;
  c.n_layer = 2;
  c.n_head = 2;
  c.d_model = 16;
  c.context = 4;
  c.max_timestep = 64;
  return c;
}

/// Episodes where the next action delta is a fixed linear function of the state.
dtt::OfflineDataset synthetic(Index S, Index A, int episodes, int len, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> nd(0.f, 1.f);
  std::vector<float> W(static_cast<std::size_t>(A * S));
  for (auto& w : W) w = 0.5f * nd(rng);
  dtt::OfflineDataset d;
  d.state_dim = S;
  d.act_dim = A;
  d.source = "synthetic";
  for (int e = 0; e < episodes; ++e) {
    std::vector<float> s(static_cast<std::size_t>(S)), a(static_cast<std::size_t>(A), 0.f);
    for (int t = 0; t < len; ++t) {
      for (auto& x : s) x = 0.8f * x + 0.6f * nd(rng);
      for (Index j = 0; j < A; ++j) {
        float da = 0;
        for (Index i = 0; i < S; ++i) da += W[j * S + i] * s[i];
        a[j] += da;
      }
      d.observations.insert(d.observations.end(), s.begin(), s.end());
      d.actions.insert(d.actions.end(), a.begin(), a.end());
      d.rewards.push_back(-std::abs(s[0]));
      d.terminals.push_back(0);
      d.timeouts.push_back(t == len - 1);
    }
  }
  d.steps = static_cast<Index>(d.rewards.size());
  d.validate();
  return d;
}

/// The first 8 windows of synthetic(6, 2, 4, 40, seed), normalised on its four episodes.
struct TinyBatch {
  dt::Config cfg = tiny_config();
  dtt::NetDims dims = dtt::dims_from_config(cfg);
  dtt::Batch<float> b{dims, 8};
  explicit TinyBatch(unsigned seed) {
    const auto ds = synthetic(6, 2, 4, 40, seed);
    const auto eps = dtt::split_episodes(ds);
    const auto z = dtt::fit_normalisation(ds, eps, {0, 1, 2, 3});
    const dtt::WindowData wd(ds, dims, z, eps);
    const auto starts = wd.windows(eps, {0, 1, 2, 3});
    wd.fill(b, starts.data(), 8);
  }
};

}  // namespace

TEST_CASE("dt::train::AdamW matches the closed form of torch.optim.AdamW") {
  dtt::NetDims d;
  d.state_dim = 1;
  d.act_dim = 1;
  d.n_layer = 1;
  d.n_head = 1;
  d.d_model = 1;
  d.context = 1;
  d.max_timestep = 1;
  const dtt::ParamLayout layout(d);
  dtt::AdamWConfig cfg;
  cfg.lr = 0.1;
  cfg.weight_decay = 0.5;
  dtt::AdamW<double> opt(layout, cfg);
  std::vector<double> p(static_cast<std::size_t>(layout.size()), 1.0), g(p.size(), 0.2);
  opt.step(p.data(), g.data());
  opt.step(p.data(), g.data());
  // by hand, two steps with constant g = 0.2 (m̂ = g, v̂ = g² after bias correction)
  auto expect = [&](bool decay) {
    double x = 1.0;
    for (int t = 1; t <= 2; ++t) {
      if (decay) x *= 1.0 - 0.1 * 0.5;
      x -= 0.1 * 0.2 / (0.2 + 1e-8);
    }
    return x;
  };
  const auto& w = layout.at("embed_state.weight");
  const auto& b = layout.at("embed_state.bias");
  const auto& ln = layout.at("embed_ln.weight");
  const auto& te = layout.at("embed_timestep.weight");
  CHECK(w.decay);
  CHECK_FALSE(b.decay);
  CHECK_FALSE(ln.decay);
  CHECK_FALSE(te.decay);
  CHECK(p[w.offset] == doctest::Approx(expect(true)).epsilon(1e-12));
  CHECK(p[b.offset] == doctest::Approx(expect(false)).epsilon(1e-12));
  CHECK(p[te.offset] == doctest::Approx(expect(false)).epsilon(1e-12));
}

TEST_CASE("dt::train::clip_grad_norm scales to max_norm like torch.nn.utils.clip_grad_norm_") {
  std::vector<double> g = {3.0, 4.0};
  CHECK(dtt::clip_grad_norm(g.data(), 2, 1.0) == doctest::Approx(5.0));
  CHECK(g[0] == doctest::Approx(3.0 / (5.0 + 1e-6)));
  CHECK(std::hypot(g[0], g[1]) == doctest::Approx(1.0).epsilon(1e-6));
  std::vector<double> h = {0.3, 0.4};
  dtt::clip_grad_norm(h.data(), 2, 1.0);
  CHECK(h[0] == 0.3);  // below the bound: untouched
}

TEST_CASE("dt::train::Trainer is deterministic for a thread count and close across counts") {
  const TinyBatch tb(1);
  const auto& cfg = tb.cfg;
  const auto& dims = tb.dims;
  const auto& b = tb.b;
  const auto init = dt::Weights::random(cfg, 5);
  auto run = [&](int threads) {
    dtt::TrainerConfig tc;
    tc.threads = threads;
    tc.seed = 11;
    dtt::Trainer<float> tr(dims, tc, 8,
                           dtt::params_from_weights<float>(init, dtt::ParamLayout(dims)));
    for (int i = 0; i < 5; ++i) (void)tr.step(b.view());
    return tr.params();
  };
  const auto a1 = run(1), a2 = run(1), b2 = run(2), c2 = run(2);
  CHECK(a1 == a2);  // bit for bit
  CHECK(b2 == c2);
  double worst = 0, moved = 0;
  const auto p0 = init.params();
  for (std::size_t i = 0; i < a1.size(); ++i) {
    worst = std::max(worst, static_cast<double>(std::abs(a1[i] - b2[i])));
    moved = std::max(moved, static_cast<double>(std::abs(a1[i] - p0[i])));
  }
  CHECK(moved > 1e-4);  // the steps did something
  CHECK(worst < 1e-5);  // same masks; only the float summation order differs
}

TEST_CASE("dt::train::Trainer trains alike with Eigen's GEMM and the register-tile kernel") {
  const TinyBatch tb(4);
  const auto init = dt::Weights::random(tb.cfg, 9);
  auto run = [&](dtt::Gemm kind, int threads) {
    dtt::TrainerConfig tc;
    tc.threads = threads;
    tc.seed = 3;
    tc.gemm = kind;
    dtt::Trainer<float> tr(tb.dims, tc, 8,
                           dtt::params_from_weights<float>(init, dtt::ParamLayout(tb.dims)));
    for (int i = 0; i < 5; ++i) (void)tr.step(tb.b.view());
    return std::make_pair(tr.evaluate(tb.b.view()).total, tr.params());
  };
  const auto p0 = init.params();
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    const auto [loss_e, pe] = run(dtt::Gemm::eigen, threads);
    const auto [loss_t, pt] = run(dtt::Gemm::avx512, threads);
    double worst = 0, moved = 0;
    for (std::size_t i = 0; i < pe.size(); ++i) {
      worst = std::max(worst, static_cast<double>(std::abs(pe[i] - pt[i])));
      moved = std::max(moved, static_cast<double>(std::abs(pe[i] - p0[i])));
    }
    CHECK(moved > 1e-4);
    CHECK(worst < 1e-5);  // as for two thread counts: only the float summation order differs
    CHECK(loss_t == doctest::Approx(loss_e).epsilon(1e-5));
  }
}

TEST_CASE("dt::train::Trainer adds the churn penalty to the loss, split over threads alike") {
  const TinyBatch tb(2);
  const auto& cfg = tb.cfg;
  const auto& dims = tb.dims;
  const auto& b = tb.b;
  const auto params =
      dtt::params_from_weights<float>(dt::Weights::random(cfg, 7), dtt::ParamLayout(dims));
  auto eval = [&](double lambda, bool of_error, int threads) {
    dtt::TrainerConfig tc;
    tc.lambda_churn = lambda;
    tc.churn_of_error = of_error;
    tc.threads = threads;
    dtt::Trainer<float> tr(dims, tc, 8, params);
    return tr.evaluate(b.view());
  };
  const auto off = eval(0.0, false, 1), on = eval(0.5, false, 1), on2 = eval(0.5, false, 2);
  const auto err = eval(0.5, true, 1);
  CHECK(off.churn == 0.0);
  CHECK(on.churn > 0.0);
  CHECK(err.churn > 0.0);
  CHECK(err.churn != doctest::Approx(on.churn));  // the targets' changes enter
  CHECK(on.total == doctest::Approx(off.total + on.churn).epsilon(1e-12));
  CHECK(on.mse == off.mse);  // the data term does not see the penalty
  CHECK(on2.churn == doctest::Approx(on.churn).epsilon(1e-6));  // windows never straddle threads
  dtt::TrainerConfig bad;
  bad.lambda_churn = -1.0;
  CHECK_THROWS_AS(dtt::Trainer<float>(dims, bad, 8, params), gridshield::ConfigError);
}

TEST_CASE("dt::train::fit stops after `patience` epochs without improvement") {
  const auto cfg = tiny_config();
  const auto dims = dtt::dims_from_config(cfg);
  const auto ds = synthetic(6, 2, 10, 30, 2);
  const auto eps = dtt::split_episodes(ds);
  const auto split = dtt::split_80_10_10(static_cast<Index>(eps.size()), 0);
  const auto z = dtt::fit_normalisation(ds, eps, split.train);
  const dtt::WindowData wd(ds, dims, z, eps);
  dtt::TrainerConfig tc;
  tc.adamw.lr = 0.0;  // nothing changes: the validation loss never improves after epoch 1
  tc.adamw.weight_decay = 0.0;
  dtt::Trainer<float> tr(
      dims, tc, 16,
      dtt::params_from_weights<float>(dt::Weights::random(cfg, 1), dtt::ParamLayout(dims)));
  dtt::FitConfig fc;
  fc.batch = 16;
  fc.max_epochs = 20;
  fc.patience = 5;
  fc.max_steps_per_epoch = 2;
  int epochs_seen = 0, bests = 0;
  const auto res = dtt::fit(
      tr, wd, wd.windows(eps, split.train), wd.windows(eps, split.val), fc,
      [](const dtt::StepProgress&) {},
      [&](const dtt::EpochRecord&, bool best) {
        ++epochs_seen;
        bests += best;
      });
  CHECK(res.stopped_early);
  CHECK(res.epochs.size() == 6);  // the best epoch + 5 without improvement
  CHECK(epochs_seen == 6);
  CHECK(bests == 1);
  CHECK(res.best_epoch == 1);
}

TEST_CASE("dt::train::fit lowers the validation loss; the checkpoint loads into dt::forward") {
  const auto cfg0 = tiny_config();
  const auto ds = synthetic(6, 2, 12, 60, 3);
  const auto eps = dtt::split_episodes(ds);
  const auto split = dtt::split_80_10_10(static_cast<Index>(eps.size()), 0);
  const auto z = dtt::fit_normalisation(ds, eps, split.train);
  auto cfg = cfg0;
  cfg.rtg_scale = z.rtg_scale;
  cfg.target_return = z.target_return;
  const auto dims = dtt::dims_from_config(cfg);
  const dtt::ParamLayout layout(dims);
  const dtt::WindowData wd(ds, dims, z, eps);
  dtt::TrainerConfig tc;
  tc.adamw.lr = 3e-3;
  tc.threads = 2;
  dtt::Trainer<float> tr(dims, tc, 32,
                         dtt::params_from_weights<float>(dt::Weights::random(cfg, 4), layout));
  dtt::FitConfig fc;
  fc.batch = 32;
  fc.max_epochs = 4;
  fc.max_steps_per_epoch = 25;
  const auto val = wd.windows(eps, split.val);
  const double before = dtt::evaluate_windows(tr, wd, val, 32).total;
  const auto res = dtt::fit(
      tr, wd, wd.windows(eps, split.train), val, fc, [](const dtt::StepProgress&) {},
      [](const dtt::EpochRecord&, bool) {});
  MESSAGE("validation loss " << before << " -> " << res.best_val);
  CHECK(res.best_val < 0.5 * before);

  // save as the file of docs/dt.md#weights-file, load back through dt::Weights, compare with the
  // training forward
  const auto path = gridshield::testing::tmp_file("dt_train_ckpt.safetensors");
  auto w = dtt::weights_from_params(cfg, layout, res.best_params.data());
  w.set_normalisation(z.state_mean, z.state_std, z.action_scale);
  w.save(path, {{"training", "{}"}});
  const auto back = dt::Weights::load(path);
  CHECK(back.config().rtg_scale == doctest::Approx(z.rtg_scale));
  CHECK(back.has_action_scale());
  CHECK(back.action_scale().isApprox(z.action_scale));
  dtt::Batch<float> b(dims, 1);
  wd.fill(b, val.data(), 1);
  dtt::Activations<float> acts(dims, 1, false);
  (void)dtt::train_forward(dims,
                           dtt::bind_tensors<const float>(layout, dims, res.best_params.data()),
                           acts, b.view(), dtt::DropoutCtx{}, dims.context * dims.act_dim, 0.0);
  dt::Workspace ws(back);
  const auto out = dt::forward(
      back, ws,
      {b.rtg.data(), b.states.data(), b.actions.data(), b.timesteps.data(), dims.context});
  for (Index k = 0; k < dims.context; ++k)
    for (Index j = 0; j < dims.act_dim; ++j)
      CHECK(out(k, j) == doctest::Approx(acts.pred[k * dims.act_dim + j]).epsilon(1e-5));
}
