// SPDX-License-Identifier: MIT
// dt::forward, dt::forward_decision and DtPolicy::act allocate nothing after construction.
#include <doctest/doctest.h>

#include <memory>

#include "gridshield/core/no_alloc.hpp"
#include "gridshield/dt/forward.hpp"
#include "gridshield/dt/parallel.hpp"
#include "gridshield/dt/policy.hpp"

GRIDSHIELD_DEFINE_COUNTING_NEW

namespace {
namespace dt = gridshield::dt;
}

TEST_CASE("dt::forward at the paper size (K = 32 and 64) makes no heap allocation") {
  const auto w = dt::Weights::random(dt::Config{}, 11);  // 6 layers, d 256, S 708, A 48
  for (const gridshield::Index K : {32, 64}) {
    dt::Workspace ws(w, K);
    dt::ParallelForward two(2);
    std::vector<float> rtg(K, 0.5f), s(K * 708, 0.1f), a(K * 48, 0.0f);
    std::vector<std::int64_t> t(K);
    for (gridshield::Index k = 0; k < K; ++k) t[k] = k;
    const dt::Window win{rtg.data(), s.data(), a.data(), t.data(), K};
    float sink = dt::forward(w, ws, win)(0, 0);  // warm-up outside the guard
    sink += two.forward(w, ws, win)(0, 0);
    long long n = 0;
    {
      gridshield::NoAllocGuard g;
      for (int i = 0; i < 3; ++i) {
        sink += dt::forward(w, ws, win)(K - 1, 0);
        sink += dt::forward_decision(w, ws, win)(0);
        sink += two.forward_decision(w, ws, win)(1);
      }
      n = g.count();
    }
    CHECK(n == 0);
    CHECK(std::isfinite(sink));
  }
}

TEST_CASE("dt::DtPolicy::act and on_applied make no heap allocation over 100 steps") {
  dt::Config c;
  c.state_dim = 708;
  c.act_dim = 48;
  c.n_layer = 2;  // paper width, fewer layers: keeps the test fast
  auto w = std::make_shared<const dt::Weights>(dt::Weights::random(c, 5));
  dt::DtPolicy::Options o;
  o.ema_alpha = 0.5;
  o.ramp_limit = Eigen::VectorXd::Constant(48, 0.05);
  o.reward = [](const Eigen::VectorXd& s, const Eigen::VectorXd&, void*) noexcept {
    return -s.cwiseAbs().sum();
  };
  dt::DtPolicy pi(w, o);
  Eigen::VectorXd obs = Eigen::VectorXd::Constant(708, 0.2), out(48), applied(48);
  REQUIRE(pi.act(obs, out) == gridshield::ActStatus::ok);  // warm-up
  long long n = 0;
  int ok = 0;
  {
    gridshield::NoAllocGuard g;
    for (int i = 0; i < 100; ++i) {
      obs[i % 708] += 0.01;
      ok += pi.act(obs, out) == gridshield::ActStatus::ok;
      applied = 0.9 * out;
      pi.on_applied(applied);
    }
    n = g.count();
  }
  CHECK(n == 0);
  CHECK(ok == 100);
  CHECK(pi.history_length() == 32);
}

TEST_CASE("the allocation counter of this test sees an allocation (the tests above can fail)") {
  gridshield::NoAllocGuard g;
  auto* v = new std::vector<int>(10);
  CHECK(g.count() >= 2);
  delete v;
}
