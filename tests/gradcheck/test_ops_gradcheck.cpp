// SPDX-License-Identifier: MIT
// Central-difference checks (double) of every training op's backward on tiny shapes.
#include <doctest/doctest.h>

#include <cstdint>
#include <random>
#include <vector>

#include "gradcheck/gradcheck_util.hpp"
#include "gridshield/dt/train/ops/attention.hpp"
#include "gridshield/dt/train/ops/dropout.hpp"
#include "gridshield/dt/train/ops/embedding.hpp"
#include "gridshield/dt/train/ops/gelu.hpp"
#include "gridshield/dt/train/ops/layernorm.hpp"
#include "gridshield/dt/train/ops/linear.hpp"
#include "gridshield/dt/train/ops/loss.hpp"
#include "gridshield/dt/train/ops/tanh_head.hpp"

namespace dtt = gridshield::dt::train;
using gradcheck::check;
using gradcheck::dot;
using gradcheck::minus;
using gradcheck::random_vec;
using V = std::vector<double>;

TEST_CASE("dt::train::linear_backward matches finite differences") {
  std::mt19937_64 rng(1);
  const long n = 5, ic = 4, oc = 3;
  V x = random_vec(n * ic, rng), w = random_vec(oc * ic, rng), b = random_vec(oc, rng);
  const V r = random_vec(n * oc, rng);
  V y(n * oc);
  auto loss = [&] {
    dtt::linear_forward(y.data(), x.data(), w.data(), b.data(), n, ic, oc);
    return dot(r, y);
  };
  // pre-filled gradients: backward must add to them
  const V px = random_vec(x.size(), rng), pw = random_vec(w.size(), rng), pb = random_vec(oc, rng);
  V dx = px, dw = pw, db = pb;
  dtt::linear_backward(dx.data(), dw.data(), db.data(), r.data(), x.data(), w.data(), n, ic, oc);
  GRADCHECK_EXPECT("linear d_in", check(x, minus(dx, px), loss));
  GRADCHECK_EXPECT("linear d_weight", check(w, minus(dw, pw), loss));
  GRADCHECK_EXPECT("linear d_bias", check(b, minus(db, pb), loss));
}

TEST_CASE("dt::train::layernorm_backward matches finite differences") {
  std::mt19937_64 rng(2);
  const long n = 4, c = 6;
  V x = random_vec(n * c, rng, 2.0), w = random_vec(c, rng), b = random_vec(c, rng);
  for (long i = 0; i < n * c; ++i) x[i] += 0.5 * static_cast<double>(i % c);  // non-zero mean
  const V r = random_vec(n * c, rng);
  V y(n * c), mean(n), rstd(n);
  auto loss = [&] {
    dtt::layernorm_forward(y.data(), mean.data(), rstd.data(), x.data(), w.data(), b.data(), n, c,
                           1e-5);
    return dot(r, y);
  };
  loss();
  const V px = random_vec(x.size(), rng), pw = random_vec(c, rng), pb = random_vec(c, rng);
  V dx = px, dw = pw, db = pb;
  dtt::layernorm_backward(dx.data(), dw.data(), db.data(), r.data(), x.data(), w.data(),
                          mean.data(), rstd.data(), n, c);
  GRADCHECK_EXPECT("layernorm d_in", check(x, minus(dx, px), loss));
  GRADCHECK_EXPECT("layernorm d_weight", check(w, minus(dw, pw), loss));
  GRADCHECK_EXPECT("layernorm d_bias", check(b, minus(db, pb), loss));
}

TEST_CASE("dt::train::gelu_backward matches finite differences (tanh and erf)") {
  for (auto kind : {dtt::Gelu::tanh_approx, dtt::Gelu::erf_exact}) {
    std::mt19937_64 rng(3);
    const long n = 24;
    V x = random_vec(n, rng, 1.5);
    const V r = random_vec(n, rng);
    V y(n);
    auto loss = [&] {
      dtt::gelu_forward(y.data(), x.data(), n, kind);
      return dot(r, y);
    };
    const V px = random_vec(n, rng);
    V dx = px;
    dtt::gelu_backward(dx.data(), r.data(), x.data(), n, kind);
    GRADCHECK_EXPECT(kind == dtt::Gelu::tanh_approx ? "gelu_tanh d_in" : "gelu_erf d_in",
                     check(x, minus(dx, px), loss));
  }
}

TEST_CASE("dt::gelu_forward values match the closed forms") {
  // GELU_erf(1) = 0.5·(1 + erf(1/√2)) = 0.8413447460685429; tanh variant (PyTorch) 0.8411919906
  double x = 1.0, y = 0;
  dtt::gelu_forward(&y, &x, 1, dtt::Gelu::erf_exact);
  CHECK(y == doctest::Approx(0.8413447460685429).epsilon(1e-15));
  dtt::gelu_forward(&y, &x, 1, dtt::Gelu::tanh_approx);
  CHECK(y == doctest::Approx(0.8411919906082768).epsilon(1e-12));
}

TEST_CASE("dt::train::attention_backward matches finite differences") {
  for (const bool with_dropout : {false, true}) {
    std::mt19937_64 rng(4);
    const long B = 2, T = 5, C = 8, NH = 2;
    V qkv = random_vec(B * T * 3 * C, rng);
    const V r = random_vec(B * T * C, rng);
    V y(B * T * C), att(B * NH * T * T), scratch(2 * T * T);
    std::vector<std::uint8_t> keep(B * NH * T * T);
    dtt::MaskStream ms(7, 0, 0, 0);
    dtt::dropout_mask(keep.data(), static_cast<long>(keep.size()), 0.25, ms);
    const std::uint8_t* kp = with_dropout ? keep.data() : nullptr;
    auto loss = [&] {
      dtt::attention_forward(y.data(), att.data(), qkv.data(), kp, 0.25, scratch.data(), B, T, C,
                             NH);
      return dot(r, y);
    };
    loss();
    // causality: probabilities above the diagonal are exactly zero and rows sum to one
    for (long i = 0; i < T; ++i) {
      double s = 0;
      for (long j = 0; j < T; ++j) {
        if (j > i) CHECK(att[i * T + j] == 0.0);
        s += att[i * T + j];
      }
      CHECK(s == doctest::Approx(1.0).epsilon(1e-14));
    }
    const V pq = random_vec(qkv.size(), rng);
    V dqkv = pq;
    dtt::attention_backward(dqkv.data(), r.data(), qkv.data(), att.data(), kp, 0.25, scratch.data(),
                            B, T, C, NH);
    GRADCHECK_EXPECT(with_dropout ? "attention(+dropout) d_qkv" : "attention d_qkv",
                     check(qkv, minus(dqkv, pq), loss));
  }
}

TEST_CASE("dt::train::embedding_backward and dt_tokens_backward match finite differences") {
  std::mt19937_64 rng(5);
  const long B = 2, K = 3, C = 4, rows = 7;
  const std::vector<std::int64_t> ts = {0, 3, 3, 6, 2, 0};  // repeats exercise the scatter-add
  V table = random_vec(rows * C, rng), hr = random_vec(B * K * C, rng),
    hs = random_vec(B * K * C, rng), ha = random_vec(B * K * C, rng);
  {
    const V r = random_vec(B * K * C, rng);
    V y(B * K * C);
    auto loss = [&] {
      dtt::embedding_forward(y.data(), ts.data(), table.data(), B * K, C);
      return dot(r, y);
    };
    const V pt = random_vec(table.size(), rng);
    V dt = pt;
    dtt::embedding_backward(dt.data(), r.data(), ts.data(), B * K, C);
    GRADCHECK_EXPECT("embedding d_table", check(table, minus(dt, pt), loss));
  }
  const V r = random_vec(B * 3 * K * C, rng);
  V x(B * 3 * K * C);
  auto loss = [&] {
    dtt::dt_tokens_forward(x.data(), hr.data(), hs.data(), ha.data(), ts.data(), table.data(), B, K,
                           C);
    return dot(r, x);
  };
  const V pr = random_vec(hr.size(), rng), pt = random_vec(table.size(), rng);
  V dr = pr, ds(hs.size(), 0.0), da(ha.size(), 0.0), dt = pt;
  dtt::dt_tokens_backward(dr.data(), ds.data(), da.data(), dt.data(), r.data(), ts.data(), B, K, C);
  GRADCHECK_EXPECT("dt_tokens d_return_emb", check(hr, minus(dr, pr), loss));
  GRADCHECK_EXPECT("dt_tokens d_state_emb", check(hs, ds, loss));
  GRADCHECK_EXPECT("dt_tokens d_action_emb", check(ha, da, loss));
  GRADCHECK_EXPECT("dt_tokens d_timestep_table", check(table, minus(dt, pt), loss));
}

TEST_CASE("dt::train::dropout_backward matches finite differences") {
  std::mt19937_64 rng(6);
  const long n = 40;
  V x = random_vec(n, rng);
  const V r = random_vec(n, rng);
  std::vector<std::uint8_t> keep(n);
  dtt::MaskStream ms(11, 2, 3, 4);
  dtt::dropout_mask(keep.data(), n, 0.3, ms);
  long dropped = 0;
  for (auto k : keep) dropped += k == 0;
  CHECK(dropped > 0);
  CHECK(dropped < n);
  V y(n);
  auto loss = [&] {
    dtt::dropout_forward(y.data(), x.data(), keep.data(), n, 0.3);
    return dot(r, y);
  };
  const V px = random_vec(n, rng);
  V dx = px;
  dtt::dropout_backward(dx.data(), r.data(), keep.data(), n, 0.3);
  GRADCHECK_EXPECT("dropout d_in", check(x, minus(dx, px), loss));
}

TEST_CASE("dt::train::dropout_mask drops about p of the values, reproducibly") {
  std::vector<std::uint8_t> a(100000), b(100000);
  dtt::MaskStream s1(42, 1, 2, 3), s2(42, 1, 2, 3), s3(42, 1, 2, 4);
  dtt::dropout_mask(a.data(), 100000, 0.1, s1);
  dtt::dropout_mask(b.data(), 100000, 0.1, s2);
  CHECK(a == b);
  long kept = 0;
  for (auto k : a) kept += k;
  CHECK(kept == doctest::Approx(90000).epsilon(0.01));
  dtt::dropout_mask(b.data(), 100000, 0.1, s3);
  CHECK(a != b);  // another sequence index gives another mask
}

TEST_CASE("dt::train::tanh_backward matches finite differences") {
  std::mt19937_64 rng(7);
  const long n = 16;
  V x = random_vec(n, rng);
  const V r = random_vec(n, rng);
  V y(n);
  auto loss = [&] {
    dtt::tanh_forward(y.data(), x.data(), n);
    return dot(r, y);
  };
  loss();
  const V px = random_vec(n, rng);
  V dx = px;
  dtt::tanh_backward(dx.data(), r.data(), y.data(), n);
  GRADCHECK_EXPECT("tanh d_in", check(x, minus(dx, px), loss));
}

TEST_CASE("dt::train::delta_loss_backward matches finite differences") {
  std::mt19937_64 rng(8);
  const long n = 12;
  V pred = random_vec(n, rng);
  const V target = random_vec(n, rng);
  const double lambda = 0.3;
  auto loss = [&] {
    return dtt::delta_loss_forward(pred.data(), target.data(), n, n, lambda).total;
  };
  const auto parts = dtt::delta_loss_forward(pred.data(), target.data(), n, n, lambda);
  double mse = 0, sq = 0;
  for (long i = 0; i < n; ++i) {
    mse += (pred[i] - target[i]) * (pred[i] - target[i]);
    sq += pred[i] * pred[i];
  }
  CHECK(parts.mse == doctest::Approx(mse / n).epsilon(1e-14));
  CHECK(parts.ramp == doctest::Approx(lambda * sq / n).epsilon(1e-14));
  const V pp = random_vec(n, rng);
  V dp = pp;
  dtt::delta_loss_backward(dp.data(), pred.data(), target.data(), n, n, lambda);
  GRADCHECK_EXPECT("delta_loss d_pred", check(pred, minus(dp, pp), loss));
}

TEST_CASE("dt::train::churn_loss_backward matches finite differences") {
  std::mt19937_64 rng(83);
  const long B = 3, K = 4, A = 2, n = B * K * A;
  V pred = random_vec(n, rng);
  const V target = random_vec(n, rng);
  const double lambda = 0.7;
  const long pairs = dtt::churn_pair_count(n, K);
  CHECK(pairs == B * (K - 1) * A);
  for (const bool of_error : {false, true}) {
    CAPTURE(of_error);
    const double* y = of_error ? target.data() : nullptr;
    auto loss = [&] { return dtt::churn_loss_forward(pred.data(), y, B, K, A, pairs, lambda); };
    // Independent value: squared differences of tokens t and t-1 within each window only
    // (never across the boundary of two windows), of the prediction or of its error.
    double sq = 0;
    for (long b = 0; b < B; ++b)
      for (long t = 1; t < K; ++t)
        for (long j = 0; j < A; ++j) {
          const long i1 = (b * K + t) * A + j, i0 = (b * K + t - 1) * A + j;
          double d = pred[i1] - pred[i0];
          if (of_error) d -= target[i1] - target[i0];
          sq += d * d;
        }
    CHECK(loss() == doctest::Approx(lambda * sq / pairs).epsilon(1e-14));
    const V pp = random_vec(n, rng);
    V dp = pp;
    dtt::churn_loss_backward(dp.data(), pred.data(), y, B, K, A, pairs, lambda);
    GRADCHECK_EXPECT(of_error ? "churn_loss (error) d_pred" : "churn_loss d_pred",
                     check(pred, minus(dp, pp), loss));
  }
  // A prediction constant within each window has no churn, whatever the windows' levels; a
  // prediction that follows the target's changes has no error churn, whatever its offset.
  V flat(n), follow(n);
  for (long b = 0; b < B; ++b)
    for (long i = 0; i < K * A; ++i) {
      flat[b * K * A + i] = static_cast<double>(b) - 1.0 * static_cast<double>(i % A);
      follow[b * K * A + i] = target[b * K * A + i] + 0.3 * static_cast<double>(b + i % A);
    }
  CHECK(dtt::churn_loss_forward(flat.data(), static_cast<const double*>(nullptr), B, K, A, pairs,
                                lambda) == 0.0);
  CHECK(dtt::churn_loss_forward(follow.data(), target.data(), B, K, A, pairs, lambda) < 1e-24);
  CHECK(dtt::churn_loss_forward(pred.data(), static_cast<const double*>(nullptr), B, 1, A,
                                dtt::churn_pair_count(n, 1), lambda) == 0.0);
}

TEST_CASE("dt::train::delta_loss_backward with a Huber data term matches finite differences") {
  std::mt19937_64 rng(81);
  const long n = 16;
  V pred = random_vec(n, rng, 2.0);  // about half the residuals beyond delta
  const V target = random_vec(n, rng);
  const double lambda = 0.2, delta = 0.7;
  // No residual within 1e-3 of the kink |d| = delta (h_δ is C¹ but not C² there).
  for (long i = 0; i < n; ++i)
    if (std::abs(std::abs(pred[i] - target[i]) - delta) < 1e-3) pred[i] += 0.01;
  auto loss = [&] {
    return dtt::delta_loss_forward(pred.data(), target.data(), n, n, lambda, delta).total;
  };
  const auto parts = dtt::delta_loss_forward(pred.data(), target.data(), n, n, lambda, delta);
  // Independent value: 2 × torch.nn.HuberLoss(delta) = 2 × (½d² or δ(|d| − ½δ)).
  double hub = 0, mse = 0;
  int outside = 0;
  for (long i = 0; i < n; ++i) {
    const double d = pred[i] - target[i];
    mse += d * d;
    if (std::abs(d) < delta) {
      hub += 2 * 0.5 * d * d;
    } else {
      hub += 2 * delta * (std::abs(d) - 0.5 * delta);
      ++outside;
    }
  }
  CHECK(outside >= 3);
  CHECK(parts.huber == doctest::Approx(hub / n).epsilon(1e-14));
  CHECK(parts.mse == doctest::Approx(mse / n).epsilon(1e-14));  // still reported
  CHECK(parts.total == doctest::Approx(parts.huber + parts.ramp).epsilon(1e-14));
  const V pp = random_vec(n, rng);
  V dp = pp;
  dtt::delta_loss_backward(dp.data(), pred.data(), target.data(), n, n, lambda, 1.0, delta);
  GRADCHECK_EXPECT("huber delta_loss d_pred", check(pred, minus(dp, pp), loss));
}
