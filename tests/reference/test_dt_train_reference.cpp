// SPDX-License-Identifier: MIT
// C++ trainer vs PyTorch: 10 AdamW steps of the golden DT give the same losses and weights.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gridshield/dt/train/trainer.hpp"
#include "gridshield/dt/train/weights_adapter.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/io/safetensors.hpp"

namespace dtt = gridshield::dt::train;

namespace {

constexpr double kTolF32Train = 1e-4;  // float trainer vs float64 PyTorch (issue 7)
constexpr double kTolF64Train = 1e-9;  // double trainer vs float64 PyTorch
const std::string kDir = std::string(GRIDSHIELD_TEST_DATA_DIR) + "/dt_train/";
const char* kHint = "regenerate with: /usr/bin/python3 tools/make_dt_train_reference.py";

struct Golden {
  gridshield::io::SafetensorsFile init, batches, ref;
  nlohmann::json hyper;
  long steps = 0, batch = 0;
  Golden()
      : init(gridshield::io::SafetensorsFile::read(kDir + "init.safetensors")),
        batches(gridshield::io::SafetensorsFile::read(kDir + "batches.safetensors")),
        ref(gridshield::io::SafetensorsFile::read(kDir + "reference.safetensors")) {
    for (const auto* f : {&init, &batches, &ref}) {
      REQUIRE_MESSAGE(f->metadata("magic") == "gridshield-dt-train-reference", kHint);
      REQUIRE_MESSAGE(f->metadata("version") == "1", kHint);
    }
    hyper = nlohmann::json::parse(ref.metadata("hyper"));
    steps = std::stol(ref.metadata("steps"));
    batch = std::stol(ref.metadata("batch"));
  }
};

template <class S>
std::vector<S> as(const std::vector<float>& v) {
  return std::vector<S>(v.begin(), v.end());
}

template <class S>
void run_reference(double tol) {
  Golden g;
  const auto w = gridshield::dt::Weights::from_file(g.init);
  const auto dims = dtt::dims_from_config(w.config());
  dtt::TrainerConfig tc;
  tc.adamw.lr = g.hyper["lr"];
  tc.adamw.weight_decay = g.hyper["weight_decay"];
  tc.adamw.beta1 = g.hyper["beta1"];
  tc.adamw.beta2 = g.hyper["beta2"];
  tc.adamw.eps = g.hyper["eps"];
  tc.lambda_ramp = g.hyper["lambda_ramp"];
  tc.grad_clip = g.hyper["grad_clip"];
  tc.dropout = g.hyper["dropout"];
  const auto rtg = as<S>(g.batches.to_vector<float>("returns_to_go"));
  const auto states = as<S>(g.batches.to_vector<float>("states"));
  const auto actions = as<S>(g.batches.to_vector<float>("actions"));
  const auto targets = as<S>(g.batches.to_vector<float>("targets"));
  const auto ts = g.batches.to_vector<std::int64_t>("timesteps");
  const auto losses = g.ref.to_vector<double>("losses");
  const auto norms = g.ref.to_vector<double>("grad_norms");
  const long K = dims.context, B = g.batch;
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    tc.threads = threads;
    dtt::Trainer<S> tr(dims, tc, B, dtt::params_from_weights<S>(w, dtt::ParamLayout(dims)));
    double worst_loss = 0;
    for (long s = 0; s < g.steps; ++s) {
      dtt::BatchView<S> bv{rtg.data() + s * B * K,
                           states.data() + s * B * K * dims.state_dim,
                           actions.data() + s * B * K * dims.act_dim,
                           ts.data() + s * B * K,
                           targets.data() + s * B * K * dims.act_dim,
                           B};
      if (s == 0) {
        // every gradient tensor of the first step against autograd
        const auto l0 = tr.compute_gradients(bv);
        CHECK(std::abs(l0.total - losses[0]) <= tol);
        double worst = 0;
        for (const auto& slot : tr.layout().slots()) {
          const auto ref = g.ref.to_vector<double>("grad0." + slot.name);
          REQUIRE(static_cast<long>(ref.size()) == slot.numel);
          for (long i = 0; i < slot.numel; ++i)
            worst = std::max(worst, std::abs(static_cast<double>(tr.grads()[slot.offset + i]) -
                                             ref[static_cast<std::size_t>(i)]));
        }
        std::printf("[reference] %s threads %d: step-0 gradients max |diff| %.3e\n",
                    sizeof(S) == 4 ? "float " : "double", threads, worst);
        CHECK(worst <= tol);
      }
      const auto l = tr.step(bv);
      worst_loss = std::max(worst_loss, std::abs(l.total - losses[static_cast<std::size_t>(s)]));
      CHECK(std::abs(tr.last_grad_norm() - norms[static_cast<std::size_t>(s)]) <=
            tol * std::max(1.0, norms[static_cast<std::size_t>(s)]));
    }
    double worst_w = 0;
    for (const auto& slot : tr.layout().slots()) {
      const auto ref = g.ref.to_vector<double>("final." + slot.name);
      for (long i = 0; i < slot.numel; ++i)
        worst_w = std::max(worst_w, std::abs(static_cast<double>(tr.params()[slot.offset + i]) -
                                             ref[static_cast<std::size_t>(i)]));
    }
    std::printf(
        "[reference] %s threads %d: %ld steps, losses max |diff| %.3e, final weights "
        "max |diff| %.3e\n",
        sizeof(S) == 4 ? "float " : "double", threads, g.steps, worst_loss, worst_w);
    CHECK_MESSAGE(worst_loss <= tol, kHint);
    CHECK_MESSAGE(worst_w <= tol, kHint);
  }
}

}  // namespace

TEST_CASE("dt::train::Trainer (double) reproduces 10 PyTorch AdamW steps") {
  run_reference<double>(kTolF64Train);
}

TEST_CASE("dt::train::Trainer (float) reproduces 10 PyTorch AdamW steps to 1e-4") {
  run_reference<float>(kTolF32Train);
}
