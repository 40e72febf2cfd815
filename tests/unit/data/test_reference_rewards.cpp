// SPDX-License-Identifier: MIT
// GeneratorConfig::reference_rewards and the relative return-to-go
// (docs/dt.md#relative-return-to-go, docs/dataset.md#file-layout): with the tuned AGC as the
// behaviour its independent reference run reproduces the rewards bit for bit, so every relative
// return-to-go is exactly 0; with another behaviour the reference rewards equal a separate
// tuned-AGC dataset of the same seed (the paired run of docs/dataset.md#behaviour-mix);
// episodes/reference_* are the sums of the stored steps; the safetensors form round-trips
// infos/reference_reward; a dataset without it is refused by --rtg relative with the file named.
#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

#include "gridshield/data/generator.hpp"
#include "gridshield/dt/train/dataset.hpp"

#include "test_tmp.hpp"

using namespace gridshield;

namespace test_reference_rewards {
data::GeneratorConfig only(data::BehaviourKind k, std::uint64_t seed) {
  data::GeneratorConfig g;
  g.seed = seed;
  g.total_steps = 2 * 60;
  g.episode_steps = 60;
  g.first_event_s = 0.5;  // events inside the short episodes
  g.behaviour_weight = {0, 0, 0, 0, 0};
  g.behaviour_weight[static_cast<std::size_t>(k)] = 1;
  g.noise_probability = {1, 0, 0, 0, 0};
  g.reference_rewards = true;
  return g;
}
dt::train::OfflineDataset offline(const data::Dataset& d) {
  dt::train::OfflineDataset o;
  o.steps = d.steps;
  o.state_dim = d.state_dim;
  o.act_dim = d.act_dim;
  o.observations = d.observations;
  o.actions = d.actions;
  o.rewards = d.rewards;
  o.terminals = d.terminals;
  o.timeouts = d.timeouts;
  o.reference_rewards = d.reference_rewards;
  o.source = "generated";
  return o;
}
}  // namespace test_reference_rewards

TEST_CASE("data::generate: with the tuned AGC as behaviour the relative return-to-go is 0") {
  using namespace test_reference_rewards;
  const auto d = data::generate(only(data::BehaviourKind::tuned_agc, 3), 1);
  REQUIRE(d.reference_rewards.size() == static_cast<std::size_t>(d.steps));
  double gap = 0, total = 0;
  for (Index t = 0; t < d.steps; ++t) {
    gap = std::max(gap, static_cast<double>(std::abs(d.rewards[t] - d.reference_rewards[t])));
    total += std::abs(d.rewards[t]);
  }
  CHECK(gap == 0.0);  // an independent plant and AGC, the same draws: bit for bit
  CHECK(total > 0.0);
  for (const auto& p : d.episodes) {
    CHECK(p.reference_steps == p.steps);
    CHECK(p.reference_return == doctest::Approx(p.episode_return).epsilon(1e-12));
    CHECK(p.reference_ace_integral_mw_s == doctest::Approx(p.ace_integral_mw_s).epsilon(1e-12));
  }
  auto o = offline(d);
  dt::train::make_rewards_relative(o);
  const auto eps = dt::train::split_episodes(o);
  std::vector<Index> all;
  for (std::size_t e = 0; e < eps.size(); ++e) all.push_back(static_cast<Index>(e));
  const auto z = dt::train::fit_normalisation(o, eps, all);
  CHECK(z.rtg_min == 0.0);  // every return-to-go of every step
  CHECK(z.rtg_max == 0.0);
  for (float r : o.rewards) CHECK(r == 0.0f);
}

TEST_CASE("data::generate: the reference rewards are the tuned AGC's run on the same episode") {
  using namespace test_reference_rewards;
  const auto mpc = data::generate(only(data::BehaviourKind::mpc, 9), 1);
  auto g = only(data::BehaviourKind::tuned_agc, 9);
  g.reference_rewards = false;
  const auto agc = data::generate(g, 1);  // the paired run of the tuned AGC alone
  REQUIRE(mpc.steps == agc.steps);
  CHECK(agc.reference_rewards.empty());
  double gap = 0, diff = 0;
  for (Index t = 0; t < mpc.steps; ++t) {
    gap = std::max(gap, static_cast<double>(std::abs(mpc.reference_rewards[t] - agc.rewards[t])));
    diff += std::abs(mpc.rewards[t] - mpc.reference_rewards[t]);
  }
  CHECK(gap == 0.0);
  CHECK(diff > 1e-3);  // the MPC is not the AGC: the relative returns are not 0
  for (std::size_t e = 0; e < mpc.episodes.size(); ++e) {
    const auto& p = mpc.episodes[e];
    double sum = 0;
    for (Index t = p.begin; t < p.begin + p.steps_done; ++t) sum += mpc.reference_rewards[t];
    CHECK(p.reference_return == doctest::Approx(sum).epsilon(1e-5));
    CHECK(p.reference_return == doctest::Approx(agc.episodes[e].episode_return).epsilon(1e-12));
    CHECK(p.reference_ace_integral_mw_s ==
          doctest::Approx(agc.episodes[e].ace_integral_mw_s).epsilon(1e-12));
  }
  // the safetensors form carries infos/reference_reward; the relative rewards follow
  const auto path = gridshield::testing::tmp_file("reference_rewards.safetensors");
  data::write_dataset_safetensors(mpc, path, data::provenance(only(data::BehaviourKind::mpc, 9)));
  auto back = dt::train::load_dataset_safetensors(path);
  CHECK(back.reference_rewards == mpc.reference_rewards);
  dt::train::make_rewards_relative(back);
  for (Index t = 0; t < back.steps; ++t)
    CHECK(back.rewards[t] == mpc.rewards[t] - mpc.reference_rewards[t]);
  // a file without it: --rtg relative is refused, naming the file
  const auto path_old = gridshield::testing::tmp_file("no_reference_rewards.safetensors");
  data::write_dataset_safetensors(agc, path_old, data::provenance(g));
  auto old = dt::train::load_dataset_safetensors(path_old);
  CHECK(old.reference_rewards.empty());
  CHECK_THROWS_WITH_AS(dt::train::make_rewards_relative(old),
                       doctest::Contains("no_reference_rewards.safetensors: --rtg relative needs"),
                       ConfigError);
}
