// SPDX-License-Identifier: MIT
// Per-call latency (median, p99) of control::BoxQpSolver::solve on condensed MPC problems,
// warm-started from the shifted previous solution and cold-started from zero.
#include <benchmark/benchmark.h>

#include <Eigen/QR>
#include <random>
#include <vector>

#include "fixtures.hpp"
#include "gridshield/control/box_qp.hpp"
#include "gridshield/core/clock.hpp"

using namespace gridshield;

namespace {

/// A closed-loop run of a dense (condensed) MPC: x⁺ = A x + B u + w with 8 states and 4
/// inputs, horizon N = n / 4, cost Σ ‖x_k‖² + 0.1 ‖u_k‖², |u| ≤ 0.3. A is a random rotation
/// scaled by 1.01 (slightly unstable, oscillatory), B ~ N(0, 0.3²), x₀ ~ N(0, 3²), w ~ N(0,
/// 0.3²), so the early inputs of the horizon saturate (counter active_fraction). H = ΓᵀΓ +
/// 0.1 I is fixed; per step g = ΓᵀΦx changes, and the warm start is the previous solution
/// shifted by one step (its last input repeated), as an MPC would use it.
struct MpcScenario {
  static constexpr Index kNx = 8, kNu = 4;
  MatX h;
  VecX lo, hi;
  std::vector<VecX> g, warm;  // per case
  double active_fraction = 0.0;

  MpcScenario(Index n, int n_cases) {
    const Index horizon = n / kNu;
    std::mt19937_64 rng(2027);
    std::normal_distribution<double> nd(0.0, 1.0);
    const MatX rnd = MatX::NullaryExpr(kNx, kNx, [&] { return nd(rng); });
    const MatX a = 1.01 * MatX(Eigen::HouseholderQR<MatX>(rnd).householderQ());
    const MatX b = MatX::NullaryExpr(kNx, kNu, [&] { return 0.3 * nd(rng); });
    // x_(k+1) = A^(k+1) x + Σ_(j≤k) A^(k−j) B u_j: Φ's block k is A^(k+1), Γ's block (k, j)
    // is A^(k−j) B.
    std::vector<MatX> a_pow_b{b};
    MatX phi(horizon * kNx, kNx), gamma = MatX::Zero(horizon * kNx, n);
    MatX a_pow = a;
    for (Index k = 0; k < horizon; ++k) {
      if (k > 0) a_pow_b.push_back(a * a_pow_b.back());
      for (Index j = 0; j <= k; ++j) gamma.block(k * kNx, j * kNu, kNx, kNu) = a_pow_b[k - j];
      phi.block(k * kNx, 0, kNx, kNx) = a_pow;
      a_pow = a * a_pow;
    }
    h = gamma.transpose() * gamma;
    h.diagonal().array() += 0.1;
    h = 0.5 * (h + h.transpose());
    const MatX gt_phi = gamma.transpose() * phi;
    lo = VecX::Constant(n, -0.3);
    hi = VecX::Constant(n, 0.3);

    control::BoxQpSolver solver(h);
    VecX x = VecX::NullaryExpr(kNx, [&] { return 3.0 * nd(rng); });
    VecX z = VecX::Zero(n), shifted(n);
    long active = 0;
    for (int c = 0; c < n_cases; ++c) {
      shifted.head(n - kNu) = z.tail(n - kNu);
      shifted.tail(kNu) = z.tail(kNu);
      warm.push_back(shifted);
      g.push_back(gt_phi * x);
      z = shifted;
      (void)solver.solve(g.back(), lo, hi, z);
      for (Index i = 0; i < n; ++i) active += (z[i] == lo[i] || z[i] == hi[i]);
      x = a * x + b * z.head(kNu) + VecX::NullaryExpr(kNx, [&] { return 0.3 * nd(rng); });
    }
    active_fraction = double(active) / double(n * n_cases);
  }
};

constexpr int kCases = 256;
constexpr std::size_t kCap = 1u << 20;

/// Args: n (variables), warm (1: from the shifted previous solution, 0: from z = 0). The
/// cases are solved in closed-loop order, so the kept free-block factor is the one a running
/// MPC would have; a cold start reuses it only where its last free set happens to match.
void BM_box_qp_solve(benchmark::State& st) {
  const Index n = st.range(0);
  const bool warm = st.range(1) != 0;
  const MpcScenario sc(n, kCases + 1);
  control::BoxQpSolver solver(sc.h);
  VecX z(n);
  bench::LatencySamples t(kCap);
  long iterations = 0, factorizations = 0, failures = 0;
  std::size_t c = 0;
  for (auto _ : st) {
    const std::size_t k = 1 + c % kCases;
    if (warm)
      z = sc.warm[k];
    else
      z.setZero();
    const auto t0 = now_ns();
    const control::BoxQpResult r = solver.solve(sc.g[k], sc.lo, sc.hi, z);
    const auto t1 = now_ns();
    benchmark::DoNotOptimize(z.data());
    t.add(t1 - t0);
    iterations += r.iterations;
    factorizations += r.factorizations;
    failures += r.status != control::BoxQpStatus::converged;
    ++c;
  }
  t.report(st, bench::TimeUnit::us);
  const double calls = double(c > 0 ? c : 1);
  st.counters["iterations_mean"] = double(iterations) / calls;
  st.counters["factorizations_mean"] = double(factorizations) / calls;
  st.counters["not_converged"] = double(failures);
  st.counters["active_fraction"] = sc.active_fraction;
}
BENCHMARK(BM_box_qp_solve)
    ->ArgNames({"n", "warm"})
    ->ArgsProduct({{60, 120, 240}, {1, 0}})
    ->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  return gridshield::bench::run_benchmarks(argc, argv);
}
