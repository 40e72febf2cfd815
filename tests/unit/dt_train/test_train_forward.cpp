// SPDX-License-Identifier: MIT
// The training forward (dropout off, float) agrees with the inference dt::forward and
// dt::forward_decision (whose kernels take other paths for other head sizes and widths).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "gridshield/dt/forward.hpp"
#include "gridshield/dt/train/model.hpp"
#include "gridshield/dt/train/weights_adapter.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/dt/workspace.hpp"

namespace dt = gridshield::dt;
namespace dtt = gridshield::dt::train;

namespace {
constexpr double kTolF32Fwd = 1e-5;

void compare(const dt::Config& cfg, unsigned seed) {
  // non-trivial biases and LayerNorm parameters: randomise every parameter
  dt::Weights w = dt::Weights::random(cfg, seed);
  {
    std::mt19937 rng(seed + 1);
    std::normal_distribution<float> nd(0.f, 0.05f);
    auto p = w.params_mut();
    for (auto& x : p) x += nd(rng);
    w.repack();
  }
  const auto dims = dtt::dims_from_config(cfg);
  const dtt::ParamLayout layout(dims);
  const auto params = dtt::params_from_weights<float>(w, layout);
  const long B = 3, K = cfg.context;
  std::mt19937 rng(seed + 2);
  std::normal_distribution<float> nd(0.f, 1.f);
  std::vector<float> rtg(B * K), st(B * K * cfg.state_dim), ac(B * K * cfg.act_dim),
      tg(B * K * cfg.act_dim, 0.f);
  for (auto& x : rtg) x = nd(rng);
  for (auto& x : st) x = nd(rng);
  for (auto& x : ac) x = nd(rng);
  std::vector<std::int64_t> ts(B * K);
  for (long i = 0; i < B * K; ++i) ts[i] = (7 * i + 3) % cfg.max_timestep;
  dtt::Activations<float> acts(dims, B, false);
  const auto tw = dtt::bind_tensors<const float>(layout, dims, params.data());
  (void)dtt::train_forward(dims, tw, acts,
                           {rtg.data(), st.data(), ac.data(), ts.data(), tg.data(), B},
                           dtt::DropoutCtx{}, B * K * cfg.act_dim, 0.0);
  dt::Workspace ws(w);
  double worst = 0, scale = 0, worst_decision = 0;
  for (long b = 0; b < B; ++b) {
    dt::Window win{rtg.data() + b * K, st.data() + b * K * cfg.state_dim,
                   ac.data() + b * K * cfg.act_dim, ts.data() + b * K, K};
    const auto out = dt::forward(w, ws, win);
    for (long k = 0; k < K; ++k)
      for (long j = 0; j < cfg.act_dim; ++j) {
        const double ref = out(k, j);
        const double got = acts.pred[(b * K + k) * cfg.act_dim + j];
        worst = std::max(worst, std::abs(ref - got));
        scale = std::max(scale, std::abs(ref));
      }
    // the decision pass (queries of the last block on the last row only) at the last state token
    const auto last = dt::forward_decision(w, ws, win);
    for (long j = 0; j < cfg.act_dim; ++j)
      worst_decision = std::max(
          worst_decision,
          std::abs(double(last(j)) - double(acts.pred[(b * K + K - 1) * cfg.act_dim + j])));
  }
  MESSAGE("train forward vs dt::forward: max |diff| "
          << worst << " (max |out| " << scale << "), vs dt::forward_decision " << worst_decision);
  CHECK(scale > 0.05);  // the comparison is not between two near-zero outputs
  CHECK(worst <= kTolF32Fwd);
  CHECK(worst_decision <= kTolF32Fwd);
}
}  // namespace

TEST_CASE("dt::train::train_forward (dropout off) matches dt::forward on the same weights") {
  dt::Config cfg;
  cfg.state_dim = 12;
  cfg.act_dim = 4;
  cfg.n_layer = 2;
  cfg.n_head = 4;
  cfg.d_model = 32;
  cfg.context = 8;
  cfg.max_timestep = 64;
  SUBCASE("gelu_tanh, tanh head") {
    compare(cfg, 1);
  }
  SUBCASE("gelu_erf, linear head") {
    cfg.activation = dt::Activation::gelu_erf;
    cfg.action_tanh = false;
    compare(cfg, 2);
  }
  SUBCASE("paper size") {
    compare(dt::Config{}, 3);
  }
  SUBCASE("head size 16, a width that is no multiple of the 32-column panel, 33 tokens") {
    cfg.d_model = 48;
    cfg.n_head = 3;
    cfg.context = 11;
    compare(cfg, 4);
  }
  SUBCASE("the compact residual size: head size 32, 96 tokens") {
    cfg.d_model = 128;
    cfg.n_layer = 3;
    cfg.context = 32;
    cfg.state_dim = 44;
    cfg.act_dim = 6;
    compare(cfg, 5);
  }
}

TEST_CASE("dt::train::ParamLayout is dt::Layout: same names, offsets and shapes") {
  for (const auto& cfg : {dt::Config{}, [] {
                            dt::Config c;
                            c.n_layer = 1;
                            c.state_dim = 3;
                            return c;
                          }()}) {
    const dt::Layout l(cfg);
    CHECK_NOTHROW(dtt::check_same_layout(dtt::ParamLayout(dtt::dims_from_config(cfg)), l));
    CHECK(static_cast<gridshield::Index>(l.total) == cfg.parameter_count());
  }
  dt::Config a, b;
  b.n_layer = 5;
  CHECK_THROWS_AS(dtt::check_same_layout(dtt::ParamLayout(dtt::dims_from_config(b)), dt::Layout(a)),
                  gridshield::ConfigError);
}
