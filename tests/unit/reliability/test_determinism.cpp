// SPDX-License-Identifier: MIT
// Determinism: the same seeds give bit-identical decision records and trajectories.
#include <doctest/doctest.h>

#include <cstdint>
#include <cstring>
#include <vector>

#include "gridshield/shield/shielded_controller.hpp"
#include "gridshield/telemetry/faulty_plant.hpp"
#include "shield_fixture.hpp"

using namespace gridshield;
using namespace gridshield::test;

namespace {
// FNV-1a over raw bytes: doubles are hashed by bit pattern, so -0.0 vs 0.0 or one ulp differ.
struct Hash {
  std::uint64_t h = 1469598103934665603ULL;
  void bytes(const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ c[i]) * 1099511628211ULL;
  }
  template <class T>
  void pod(const T& v) {
    bytes(&v, sizeof v);
  }
  void vec(const Eigen::VectorXd& v) {
    bytes(v.data(), sizeof(double) * static_cast<std::size_t>(v.size()));
  }
};

using FP =
    telemetry::FaultyPlant<GridToy, telemetry::GaussianNoise, telemetry::Dropout, telemetry::Delay>;
using Shield = ShieldedController<FP, AdversarialPolicy, ToBaseFallback, RampCapacityClip,
                                  FlowScreen, ChaosStage>;

// One hash per step over everything a record holds except wall-clock timings, plus the
// plant's true state after the step.
std::vector<std::uint64_t> episode(FP& plant, Shield& shield, int steps) {
  std::vector<std::uint64_t> out;
  out.reserve(static_cast<std::size_t>(steps));
  Eigen::VectorXd obs(plant.observation_dim()), act(plant.action_dim());
  for (int k = 0; k < steps; ++k) {
    plant.observe(obs);
    const auto& r = shield.step(obs, act);
    (void)plant.step(act);
    Hash h;
    h.pod(r.step);
    h.vec(r.proposal);
    h.vec(r.final_action);
    for (std::uint32_t i = 0; i < r.stages_run; ++i) {
      h.pod(r.verdicts[i].kind);
      h.pod(r.verdicts[i].reason);
      h.pod(r.verdicts[i].margin);
      h.pod(r.verdicts[i].element);
    }
    h.pod(r.stages_run);
    h.pod(r.actor);
    h.pod(r.policy_status);
    h.pod(r.fallback_reason);
    h.pod(r.rejecting_stage);
    h.pod(r.fallback_status);
    h.pod(r.held_last_action);
    h.vec(act);
    h.vec(plant.true_observation());
    h.vec(plant.faulted_observation());
    out.push_back(h.h);
  }
  return out;
}

std::vector<std::uint64_t> fresh_run(std::uint64_t policy_seed, std::uint64_t noise_seed,
                                     int steps) {
  FP plant(GridToy{}, telemetry::GaussianNoise(0.5, noise_seed),
           telemetry::Dropout(0.05, noise_seed + 1), telemetry::Delay(1));
  const GridToy& g = plant.inner();
  Shield shield(plant, AdversarialPolicy(g, policy_seed), ToBaseFallback(g), RampCapacityClip{},
                FlowScreen{}, ChaosStage(policy_seed + 2));
  return episode(plant, shield, steps);
}

// Index of the first differing step (-1 if none), so a failure says where runs diverge.
long first_divergence(const std::vector<std::uint64_t>& a, const std::vector<std::uint64_t>& b) {
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i)
    if (a[i] != b[i]) return static_cast<long>(i);
  return a.size() == b.size() ? -1 : static_cast<long>(std::min(a.size(), b.size()));
}
}  // namespace

TEST_CASE(
    "ShieldedController + FaultyPlant: same seeds give bit-identical records and trajectories") {
  constexpr int kSteps = 20000;
  const auto a = fresh_run(11, 5, kSteps);
  const auto b = fresh_run(11, 5, kSteps);
  CHECK(first_divergence(a, b) == -1);
  // A test that cannot fail is a defect: another seed must change the run, early.
  const long policy_div = first_divergence(a, fresh_run(12, 5, kSteps));
  const long noise_div = first_divergence(a, fresh_run(11, 6, kSteps));
  CHECK(policy_div >= 0);
  CHECK(policy_div < 10);
  CHECK(noise_div >= 0);
  CHECK(noise_div < 10);
}

TEST_CASE(
    "ShieldedController + FaultyPlant: reset of every component replays the episode exactly") {
  FP plant(GridToy{}, telemetry::GaussianNoise(0.5, 3), telemetry::Dropout(0.05, 4),
           telemetry::Delay(2));
  const GridToy& g = plant.inner();
  Shield shield(plant, AdversarialPolicy(g, 8), ToBaseFallback(g), RampCapacityClip{}, FlowScreen{},
                ChaosStage(9));
  const auto first = episode(plant, shield, 3000);
  plant.inner().reset();
  plant.refresh();
  shield.reset();
  shield.verifier<2>().reset();
  shield.reset_counters();
  const auto second = episode(plant, shield, 3000);
  CHECK(first_divergence(first, second) == -1);
}
