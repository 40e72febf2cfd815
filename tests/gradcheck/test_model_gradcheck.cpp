// SPDX-License-Identifier: MIT
// Whole-network gradient check (double): train_backward vs central differences of the loss.
#include <doctest/doctest.h>

#include <cstdint>
#include <random>
#include <vector>

#include "gradcheck/gradcheck_util.hpp"
#include "gridshield/dt/train/model.hpp"

namespace dtt = gridshield::dt::train;
using V = std::vector<double>;

namespace {

struct TinyProblem {
  dtt::NetDims d;
  dtt::ParamLayout layout;
  V params, grads;
  V rtg, states, actions, targets;
  std::vector<std::int64_t> ts;
  long B = 3;

  explicit TinyProblem(dtt::NetDims dims, unsigned seed) : d(dims), layout(dims) {
    std::mt19937_64 rng(seed);
    params = gradcheck::random_vec(static_cast<std::size_t>(layout.size()), rng, 0.4);
    // LayerNorm gains near one, like a trained network, keep the check well conditioned
    for (const auto& s : layout.slots())
      if (s.name.find("ln") != std::string::npos && s.name.find("weight") != std::string::npos)
        for (long i = 0; i < s.numel; ++i) params[s.offset + i] += 1.0;
    grads.assign(params.size(), 0.0);
    const long K = d.context;
    rtg = gradcheck::random_vec(B * K, rng);
    states = gradcheck::random_vec(B * K * d.state_dim, rng);
    actions = gradcheck::random_vec(B * K * d.act_dim, rng);
    targets = gradcheck::random_vec(B * K * d.act_dim, rng, 0.5);
    std::uniform_int_distribution<std::int64_t> ud(0, d.max_timestep - 1);
    for (long i = 0; i < B * K; ++i) ts.push_back(ud(rng));
  }
  dtt::BatchView<double> batch() const {
    return {rtg.data(), states.data(), actions.data(), ts.data(), targets.data(), B};
  }
};

void run_model_check(const dtt::NetDims& dims, double p_drop, const char* label,
                     double lambda_churn = 0.0) {
  TinyProblem pb(dims, 99);
  const double lambda = 0.05;
  const long count = pb.B * dims.context * dims.act_dim;
  dtt::Activations<double> acts(dims, pb.B, p_drop > 0);
  dtt::DropoutCtx ctx;
  ctx.p = p_drop;
  ctx.seed = 5;
  ctx.step = 3;
  auto loss = [&] {
    auto w = dtt::bind_tensors<const double>(pb.layout, dims, pb.params.data());
    return dtt::train_forward(dims, w, acts, pb.batch(), ctx, count, lambda, 0.0, lambda_churn)
        .total;
  };
  loss();
  auto w = dtt::bind_tensors<const double>(pb.layout, dims, pb.params.data());
  auto g = dtt::bind_tensors<double>(pb.layout, dims, pb.grads.data());
  dtt::train_backward(dims, w, acts, pb.batch(), g, count, lambda, 0.0, lambda_churn);
  // every tensor: a few random entries of each, plus every entry of the small ones
  std::mt19937_64 rng(1234);
  std::vector<std::size_t> subset;
  for (const auto& s : pb.layout.slots()) {
    if (s.numel <= 24) {
      for (long i = 0; i < s.numel; ++i) subset.push_back(static_cast<std::size_t>(s.offset + i));
    } else {
      std::uniform_int_distribution<long> ud(0, s.numel - 1);
      for (int i = 0; i < 6; ++i) subset.push_back(static_cast<std::size_t>(s.offset + ud(rng)));
    }
  }
  // timestep rows that are used (the rest have zero gradient, checked below)
  const auto& tslot = pb.layout.at("embed_timestep.weight");
  for (long i = 0; i < 4; ++i)
    for (long c = 0; c < dims.d_model; c += 3)
      subset.push_back(static_cast<std::size_t>(tslot.offset + pb.ts[i] * dims.d_model + c));
  GRADCHECK_EXPECT(label, gradcheck::check(pb.params, pb.grads, loss, subset));
  // a timestep row no window uses receives exactly zero gradient
  std::vector<bool> used(dims.max_timestep, false);
  for (auto t : pb.ts) used[t] = true;
  for (long r = 0; r < dims.max_timestep; ++r)
    if (!used[r])
      for (long c = 0; c < dims.d_model; ++c)
        CHECK(pb.grads[tslot.offset + r * dims.d_model + c] == 0.0);
}

dtt::NetDims tiny_dims() {
  dtt::NetDims d;
  d.state_dim = 5;
  d.act_dim = 3;
  d.n_layer = 2;
  d.n_head = 2;
  d.d_model = 8;
  d.context = 4;
  d.max_timestep = 16;
  return d;
}

}  // namespace

TEST_CASE("dt::train::train_backward matches finite differences on the whole network") {
  auto d = tiny_dims();
  SUBCASE("gelu_tanh, tanh head, no dropout") {
    run_model_check(d, 0.0, "model gelu_tanh+tanh");
  }
  SUBCASE("gelu_erf, linear head, no dropout") {
    d.gelu = dtt::Gelu::erf_exact;
    d.action_tanh = false;
    run_model_check(d, 0.0, "model gelu_erf+linear head");
  }
  SUBCASE("gelu_tanh, tanh head, dropout 0.1 (fixed masks)") {
    run_model_check(d, 0.1, "model dropout 0.1");
  }
  SUBCASE("linear head with the churn penalty (docs/dt.md#churn)") {
    d.action_tanh = false;
    run_model_check(d, 0.0, "model churn 0.5", 0.5);
  }
}

TEST_CASE("dt::train::train_backward on sub-batches adds up to the whole-batch gradient") {
  const auto d = tiny_dims();
  TinyProblem pb(d, 7);
  const long count = pb.B * d.context * d.act_dim;
  dtt::DropoutCtx ctx;
  ctx.p = 0.1;
  ctx.seed = 9;
  auto w = dtt::bind_tensors<const double>(pb.layout, d, pb.params.data());
  dtt::Activations<double> acts(d, pb.B, true);
  V whole(pb.params.size(), 0.0), split(pb.params.size(), 0.0);
  auto gw = dtt::bind_tensors<double>(pb.layout, d, whole.data());
  const double lw = dtt::train_forward(d, w, acts, pb.batch(), ctx, count, 0.05, 0.0, 0.3).total;
  dtt::train_backward(d, w, acts, pb.batch(), gw, count, 0.05, 0.0, 0.3);
  auto gs = dtt::bind_tensors<double>(pb.layout, d, split.data());
  double ls = 0;
  for (long b0 : {0L, 2L}) {
    const long n = b0 == 0 ? 2 : 1;
    auto sub = pb.batch().slice(b0, n, d);
    dtt::DropoutCtx c2 = ctx;
    c2.first_sequence = b0;  // masks are keyed by the global sequence index
    ls += dtt::train_forward(d, w, acts, sub, c2, count, 0.05, 0.0, 0.3).total;
    dtt::train_backward(d, w, acts, sub, gs, count, 0.05, 0.0, 0.3);
  }
  CHECK(ls == doctest::Approx(lw).epsilon(1e-13));
  // only the summation order differs: agreement to round-off relative to the gradient scale
  double worst = 0, gmax = 0;
  for (std::size_t i = 0; i < whole.size(); ++i) {
    worst = std::max(worst, std::abs(whole[i] - split[i]));
    gmax = std::max(gmax, std::abs(whole[i]));
  }
  CHECK(gmax > 0);
  CHECK(worst <= 1e-12 * gmax);
}
