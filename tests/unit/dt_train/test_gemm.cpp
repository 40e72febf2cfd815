// SPDX-License-Identifier: MIT
// The training ops' register-tile kernel (ops/gemm.hpp) against products computed in double:
// every edge of the tiling (rows past a multiple of 12, columns past a multiple of 32, a
// reduction of length 1), the bias, the accumulating products. test_trainer.cpp trains with
// either kernel.
#include <doctest/doctest.h>

#include <cmath>
#include <random>
#include <vector>

#include "gridshield/dt/train/ops/linear.hpp"

namespace dtt = gridshield::dt::train;
using gridshield::Index;

namespace {
std::vector<float> randn(Index n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> nd(0.f, 1.f);
  std::vector<float> v(static_cast<std::size_t>(n));
  for (auto& x : v) x = nd(rng);
  return v;
}

/// c[i·n + j] += Σ_p a(i, p)·b(p, j) for i < m, j < n, p < kd, in double.
template <class A, class B>
void add_product(std::vector<double>& c, Index m, Index n, Index kd, A a, B b) {
  for (Index i = 0; i < m; ++i)
    for (Index j = 0; j < n; ++j) {
      double acc = 0;
      for (Index p = 0; p < kd; ++p) acc += static_cast<double>(a(i, p)) * b(p, j);
      c[i * n + j] += acc;
    }
}

/// max |got − ref| / (1 + max |ref|)
double rel_diff(const std::vector<float>& got, const std::vector<double>& ref) {
  double worst = 0, scale = 0;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    worst = std::max(worst, std::abs(static_cast<double>(got[i]) - ref[i]));
    scale = std::max(scale, std::abs(ref[i]));
  }
  return worst / (1.0 + scale);
}
}  // namespace

TEST_CASE("training GEMM kernel: linear forward and backward match double-precision products") {
  struct Shape {
    Index n, ic, oc;
  };
  // tiles of 12 rows × 32 columns: exact multiples, one past, one short, a single row/column;
  // row blocks of 240 (two blocks, the second partial) and reduction chunks of 128 and 512 (a
  // reduction of 600 inputs: two chunks of the forward and input gradient; 250 rows: two chunks
  // of the weight gradient)
  const Shape shapes[] = {{96, 128, 384}, {25, 33, 65}, {13, 1, 128}, {12, 708, 32}, {1, 7, 1},
                          {37, 512, 6},   {24, 6, 31},  {11, 64, 48}, {250, 600, 70}};
  for (const auto& s : shapes) {
    CAPTURE(s.n);
    CAPTURE(s.ic);
    CAPTURE(s.oc);
    const auto x = randn(s.n * s.ic, 1), w = randn(s.oc * s.ic, 2), b = randn(s.oc, 3),
               dy = randn(s.n * s.oc, 4), dx0 = randn(s.n * s.ic, 5), dw0 = randn(s.oc * s.ic, 6),
               db0 = randn(s.oc, 7);
    std::vector<double> y_ref(s.n * s.oc), dx_ref(dx0.begin(), dx0.end()),
        dw_ref(dw0.begin(), dw0.end()), db_ref(db0.begin(), db0.end());
    for (Index i = 0; i < s.n; ++i)
      for (Index o = 0; o < s.oc; ++o) {
        y_ref[i * s.oc + o] = b[o];
        db_ref[o] += dy[i * s.oc + o];
      }
    add_product(
        y_ref, s.n, s.oc, s.ic, [&](Index i, Index k) { return x[i * s.ic + k]; },
        [&](Index k, Index o) { return w[o * s.ic + k]; });
    add_product(
        dx_ref, s.n, s.ic, s.oc, [&](Index i, Index o) { return dy[i * s.oc + o]; },
        [&](Index o, Index k) { return w[o * s.ic + k]; });
    add_product(
        dw_ref, s.oc, s.ic, s.n, [&](Index o, Index i) { return dy[i * s.oc + o]; },
        [&](Index i, Index k) { return x[i * s.ic + k]; });
    for (const auto kind : {dtt::Gemm::eigen, dtt::Gemm::avx512}) {
      CAPTURE(static_cast<int>(kind));
      std::vector<float> pack(static_cast<std::size_t>(s.ic * s.oc) + 1, 0.f);
      const dtt::GemmCtx<float> g{kind, pack.data()};
      // outputs start as garbage: the forward overwrites, the backward adds
      std::vector<float> y(s.n * s.oc, 1e30f), y_nb(s.n * s.oc, -7.f), dx = dx0, dw = dw0, db = db0;
      dtt::linear_forward(y.data(), x.data(), w.data(), b.data(), s.n, s.ic, s.oc, g);
      dtt::linear_forward<float>(y_nb.data(), x.data(), w.data(), nullptr, s.n, s.ic, s.oc, g);
      dtt::linear_backward(dx.data(), dw.data(), db.data(), dy.data(), x.data(), w.data(), s.n,
                           s.ic, s.oc, g);
      std::vector<double> y_nb_ref(y_ref);
      for (Index i = 0; i < s.n; ++i)
        for (Index o = 0; o < s.oc; ++o) y_nb_ref[i * s.oc + o] -= b[o];
      // fp32 sums of ≤ 708 (forward, input gradient) or 96 (weight gradient) unit normals
      CHECK(rel_diff(y, y_ref) < 2e-6);
      CHECK(rel_diff(y_nb, y_nb_ref) < 2e-6);
      CHECK(rel_diff(dx, dx_ref) < 2e-6);
      CHECK(rel_diff(dw, dw_ref) < 2e-6);
      CHECK(rel_diff(db, db_ref) < 2e-6);
      // overwriting the input gradient: din = dout·W whatever din held
      std::vector<float> dx_over(s.n * s.ic, 3e30f), dw3 = dw0;
      std::vector<double> dx_over_ref(dx_ref);
      for (std::size_t i = 0; i < dx_over_ref.size(); ++i) dx_over_ref[i] -= dx0[i];
      dtt::linear_backward<float>(dx_over.data(), dw3.data(), nullptr, dy.data(), x.data(),
                                  w.data(), s.n, s.ic, s.oc, g, dtt::InputGrad::overwrite);
      CHECK(rel_diff(dx_over, dx_over_ref) < 2e-6);
      CHECK(rel_diff(dw3, dw_ref) < 2e-6);
      // the input gradient is optional (the embeddings' inputs are data)
      std::vector<float> dw2 = dw0;
      dtt::linear_backward<float>(nullptr, dw2.data(), nullptr, dy.data(), x.data(), w.data(), s.n,
                                  s.ic, s.oc, g);
      CHECK(rel_diff(dw2, dw_ref) < 2e-6);
    }
  }
#if defined(__AVX512F__)
  CHECK(dtt::uses_tile_kernel(dtt::GemmCtx<float>{dtt::Gemm::avx512, nullptr}) == false);
  float one = 0;
  CHECK(dtt::uses_tile_kernel(dtt::GemmCtx<float>{dtt::Gemm::avx512, &one}));
#endif
  CHECK_FALSE(dtt::uses_tile_kernel(dtt::GemmCtx<float>{dtt::Gemm::eigen, nullptr}));
  double d = 0;
  CHECK_FALSE(dtt::uses_tile_kernel(dtt::GemmCtx<double>{dtt::Gemm::avx512, &d}));
}
