// SPDX-License-Identifier: MIT
// Training throughput of the Decision Transformer (sequences per second, batch 64): the paper
// size and the compact size of the shipped residual DT (models/dt/residual/, docs/dt.md).
#include <benchmark/benchmark.h>

#include <cstdint>
#include <fstream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "gridshield/dt/train/trainer.hpp"

namespace dtt = gridshield::dt::train;

namespace {

dtt::NetDims paper_dims() {
  return dtt::NetDims{};
}  // 708/48, 6 layers, 8 heads, d 256, K 32

/// The shipped compact residual DT's network (models/dt/residual/model_card.json): 44 compact
/// features, 6 area residuals, 3 layers, 4 heads, d 128, K 32, linear action head.
dtt::NetDims compact_dims() {
  dtt::NetDims d;
  d.state_dim = 44;
  d.act_dim = 6;
  d.n_layer = 3;
  d.n_head = 4;
  d.d_model = 128;
  d.action_tanh = false;
  return d;
}

struct Data {
  std::vector<float> rtg, states, actions, targets;
  std::vector<std::int64_t> ts;
  explicit Data(const dtt::NetDims& d, long B) {
    std::mt19937 rng(3);
    std::normal_distribution<float> nd(0.f, 1.f);
    const long K = d.context;
    auto fill = [&](std::vector<float>& v, long n) {
      v.resize(static_cast<std::size_t>(n));
      for (auto& x : v) x = nd(rng);
    };
    fill(rtg, B * K);
    fill(states, B * K * d.state_dim);
    fill(actions, B * K * d.act_dim);
    fill(targets, B * K * d.act_dim);
    std::uniform_int_distribution<std::int64_t> ud(0, d.max_timestep - 1);
    for (long i = 0; i < B * K; ++i) ts.push_back(ud(rng));
  }
};

std::vector<float> random_params(const dtt::ParamLayout& layout) {
  std::mt19937 rng(1);
  std::normal_distribution<float> nd(0.f, 0.02f);
  std::vector<float> p(static_cast<std::size_t>(layout.size()));
  for (auto& x : p) x = nd(rng);
  for (const auto& s : layout.slots())
    if (s.name.find("ln") != std::string::npos && s.name.find("weight") != std::string::npos)
      for (long i = 0; i < s.numel; ++i) p[s.offset + i] = 1.f;
  return p;
}

std::string cpu_model() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown";
}

/// Trainer + data built once per (batch, threads, kernel) so iterations time only the steps.
struct Fixture {
  dtt::NetDims d;
  Data data;
  std::unique_ptr<dtt::Trainer<float>> tr;
  dtt::BatchView<float> bv;
  Fixture(const dtt::NetDims& dims, long B, int threads, dtt::Gemm gemm) : d(dims), data(d, B) {
    dtt::TrainerConfig tc;
    tc.threads = threads;
    tc.gemm = gemm;
    const dtt::ParamLayout layout(d);
    tr = std::make_unique<dtt::Trainer<float>>(d, tc, B, random_params(layout));
    bv = {data.rtg.data(), data.states.data(),  data.actions.data(),
          data.ts.data(),  data.targets.data(), B};
    (void)tr->step(bv);  // warm-up: first touch of every buffer, malloc arenas settle
  }
};

/// One full optimiser step (forward, backward, clip, AdamW) per iteration, dropout 0.1, on a
/// network of `dims` (`which` keys the fixture); range 2 picks the matrix kernel (0 Eigen's GEMM,
/// 1 the register-tile kernel of dt/train/ops/gemm.hpp).
void train_step(benchmark::State& state, int which, const dtt::NetDims& dims) {
  const long B = state.range(0);
  const int threads = static_cast<int>(state.range(1));
  const auto gemm = state.range(2) == 0 ? dtt::Gemm::eigen : dtt::Gemm::avx512;
  static std::unique_ptr<Fixture> fx;
  static long fx_key = -1;
  const long key = ((B * 16 + threads) * 4 + which) * 2 + state.range(2);
  if (fx_key != key) {
    fx.reset();
    fx = std::make_unique<Fixture>(dims, B, threads, gemm);
    fx_key = key;
  }
  for (auto _ : state) {
    auto l = fx->tr->step(fx->bv);
    benchmark::DoNotOptimize(l);
  }
  state.counters["seq_per_s"] =
      benchmark::Counter(static_cast<double>(B * state.iterations()), benchmark::Counter::kIsRate);
  state.SetItemsProcessed(B * state.iterations());
}

void BM_dt_train_step(benchmark::State& state) {
  train_step(state, 0, paper_dims());
}
void BM_dt_train_step_compact(benchmark::State& state) {
  train_step(state, 1, compact_dims());
}

}  // namespace

/// Batch 64 on one and two threads with either kernel, wall time, at least 5 s per run (a step
/// takes 0.1-2 s).
void train_args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"batch", "threads", "gemm"})
      ->Args({64, 1, 0})
      ->Args({64, 1, 1})
      ->Args({64, 2, 0})
      ->Args({64, 2, 1})
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime()
      ->MinTime(5.0);
}

BENCHMARK(BM_dt_train_step)->Apply(train_args);

BENCHMARK(BM_dt_train_step_compact)->Apply(train_args);

int main(int argc, char** argv) {
  benchmark::AddCustomContext("cpu", cpu_model());
  benchmark::AddCustomContext("build",
                              "-O3 -march=native, float; gemm 0 = Eigen, 1 = register tiles");
  benchmark::AddCustomContext("model",
                              "paper size: 6 layers, 8 heads, d 256, K 32, S 708, A 48; compact: "
                              "3 layers, 4 heads, d 128, K 32, S 44, A 6");
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
