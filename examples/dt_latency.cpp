// SPDX-License-Identifier: MIT
// dt_latency: times one Decision Transformer decision (a full-window dt::forward) on this machine.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include "gridshield/core/clock.hpp"
#include "gridshield/dt/forward.hpp"
#include "gridshield/dt/parallel.hpp"

namespace {
void usage() {
  std::printf(
      "usage: dt_latency [--model M.safetensors] [--threads N] [--iters N] [--context K]\n"
      "                  [--warmup N] [--seed N] [--mode decision|full]\n"
      "Times dt::forward over a random window after warm-up and prints one JSON object:\n"
      "  {\"median_ms\", \"p99_ms\", \"min_ms\", \"mean_ms\", \"gflops\", ...}\n"
      "Without --model it uses random weights of the paper size (6 layers, 8 heads,\n"
      "d_model 256, state 708, action 48, max_timestep 4096). --threads 1 (default) or 2.\n"
      "--context defaults to the model's trained context. --mode decision (default) times\n"
      "dt::forward_decision (the action at the last state token, what a policy needs);\n"
      "--mode full times dt::forward (the head at all K state tokens, what dt_infer runs).\n"
      "cpu_median_ms is the median thread CPU time: on a loaded machine it is closer to\n"
      "the uncontended latency than wall time.\n");
}
}  // namespace

int main(int argc, char** argv) {
  std::string model;
  int threads = 1, iters = 2000, warmup = 200;
  long context = 0;
  unsigned seed = 1;
  std::string mode = "decision";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "dt_latency: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      usage();
      return 0;
    } else if (a == "--model")
      model = next();
    else if (a == "--threads")
      threads = std::atoi(next());
    else if (a == "--iters")
      iters = std::atoi(next());
    else if (a == "--warmup")
      warmup = std::atoi(next());
    else if (a == "--context")
      context = std::atol(next());
    else if (a == "--mode")
      mode = next();
    else if (a == "--seed")
      seed = static_cast<unsigned>(std::atol(next()));
    else {
      std::fprintf(stderr, "dt_latency: unknown argument '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (threads < 1 || threads > 2 || iters < 1 || warmup < 0 || context < 0 ||
      (mode != "decision" && mode != "full")) {
    std::fprintf(
        stderr,
        "dt_latency: need --threads 1|2, --iters >= 1, --context >= 1, --mode decision|full\n");
    return 2;
  }
  try {
    using namespace gridshield;
    dt::Weights w =
        model.empty() ? dt::Weights::random(dt::Config{}, seed) : dt::Weights::load(model);
    const dt::Config& c = w.config();
    const Index K = context > 0 ? context : c.context;
    dt::Workspace ws(w, K);
    dt::ParallelForward par(threads);
    std::mt19937 rng(seed + 1);
    std::normal_distribution<float> nd(0.0f, 1.0f);
    std::vector<float> rtg(K), states(K * c.state_dim), actions(K * c.act_dim);
    std::vector<std::int64_t> ts(K);
    for (auto& v : rtg) v = nd(rng);
    for (auto& v : states) v = nd(rng);
    for (auto& v : actions) v = std::tanh(nd(rng));
    for (Index k = 0; k < K; ++k) ts[k] = std::min<Index>(100 + k, c.max_timestep - 1);
    const dt::Window win{rtg.data(), states.data(), actions.data(), ts.data(), K};
    std::fprintf(stderr, "dt_latency: %s, K=%ld, threads=%d, %d warm-up + %d timed decisions\n",
                 model.empty() ? "random paper-size weights" : model.c_str(), static_cast<long>(K),
                 threads, warmup, iters);
    float sink = 0.0f;
    const bool full = mode == "full";
    auto once = [&]() {
      return full ? par.forward(w, ws, win)(K - 1, 0) : par.forward_decision(w, ws, win)(0);
    };
    for (int i = 0; i < warmup; ++i) sink += once();
    std::vector<double> ms(static_cast<std::size_t>(iters)), cpu(ms.size());
    for (int i = 0; i < iters; ++i) {
      timespec c0, c1;
      clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c0);
      const auto t0 = now_ns();
      sink += once();
      ms[static_cast<std::size_t>(i)] = static_cast<double>(now_ns() - t0) * 1e-6;
      clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c1);
      cpu[static_cast<std::size_t>(i)] = static_cast<double>(c1.tv_sec - c0.tv_sec) * 1e3 +
                                         static_cast<double>(c1.tv_nsec - c0.tv_nsec) * 1e-6;
      if (iters >= 2000 && (i + 1) % (iters / 4) == 0)
        std::fprintf(stderr, "dt_latency: %d/%d\n", i + 1, iters);
    }
    std::sort(cpu.begin(), cpu.end());
    std::vector<double> sorted = ms;
    std::sort(sorted.begin(), sorted.end());
    auto pct = [&](double q) {
      return sorted[std::min(sorted.size() - 1,
                             static_cast<std::size_t>(q * static_cast<double>(sorted.size())))];
    };
    double mean = 0;
    for (double v : ms) mean += v;
    mean /= static_cast<double>(ms.size());
    const double flops = dt::forward_flops(c, K);  // full-window count, both modes
    const double med = pct(0.5);
    std::printf(
        "{\"model\":\"%s\",\"mode\":\"%s\",\"context\":%ld,\"threads\":%d,\"iters\":%d,\"median_"
        "ms\":%.4f,"
        "\"p99_ms\":%.4f,\"min_ms\":%.4f,\"mean_ms\":%.4f,\"gflop_per_decision\":%.4f,"
        "\"gflops\":%.2f,\"cpu_median_ms\":%.4f,\"checksum\":%.6g}\n",
        model.empty() ? "random-paper-size" : model.c_str(), mode.c_str(), static_cast<long>(K),
        threads, iters, med, pct(0.99), sorted.front(), mean, flops * 1e-9, flops * 1e-6 / med,
        cpu[cpu.size() / 2], static_cast<double>(sink));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dt_latency: %s\n", e.what());
    return 1;
  }
  return 0;
}
