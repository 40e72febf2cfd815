// SPDX-License-Identifier: MIT
// The shipped Decision Transformers (models/dt/{delta,absolute}): they load, have the paper's
// size and the recorded normalisation, their model cards agree with the files, and they drive
// the real plant through the default shield with finite proposals.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "gridshield/eval/protocol.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/npcc/dt_policy.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "handover_recorder.hpp"

using namespace gridshield;

namespace {
nlohmann::json card_of(const std::string& variant) {
  const auto p = std::filesystem::path(GRIDSHIELD_MODELS_DIR) / "dt" / variant / "model_card.json";
  std::ifstream in(p);
  REQUIRE_MESSAGE(in.good(), "missing " << p.string());
  return nlohmann::json::parse(in);
}
}  // namespace

TEST_CASE("shipped DT models: paper size, normalisation, model card matches the file") {
  for (const char* variant : {"delta", "absolute"}) {
    CAPTURE(variant);
    const auto w = npcc::load_dt_weights(npcc::default_dt_model_path(variant));
    const dt::Config& c = w->config();
    CHECK(c.n_layer == 6);
    CHECK(c.n_head == 8);
    CHECK(c.d_model == 256);
    CHECK(c.context == 32);
    CHECK(c.action_mode ==
          (std::string(variant) == "delta" ? dt::ActionMode::delta : dt::ActionMode::absolute));
    CHECK(w->has_state_norm());
    CHECK(w->has_action_scale());
    CHECK(c.rtg_scale > 0.0);
    const auto card = card_of(variant);
    CHECK(card.at("config") == nlohmann::json::parse(c.to_json()));
    CHECK(card.at("training").at("command").get<std::string>().find("train_dt") !=
          std::string::npos);
    CHECK(card.at("best_val_loss").get<double>() > 0.0);
  }
}

TEST_CASE("shipped delta DT drives the NPCC plant through the default shield") {
  power::Npcc140Plant plant;
  const auto w = npcc::load_dt_weights(npcc::default_dt_model_path("delta"));
  const auto reward = npcc::make_reward_model(plant);
  // Without the DT's own ramp clip: the shield alone must keep the dispatch inside the limits.
  npcc::DtSettings ds;
  ds.clip_ramp = false;
  auto shield = npcc::make_shield(plant, npcc::make_dt_policy(plant, w, reward, ds));
  const auto eps = eval::make_protocol(plant.network());
  eval::EpisodeSpec ep = eps[2];
  ep.steps = 40;
  testing::HandoverRecorder rec(shield, plant, ep.steps);
  const auto tr = eval::run_episode(plant, rec, ep);
  CHECK(tr.steps == 40);
  CHECK(tr.plant_failures == 0);
  CHECK(tr.policy_failures == 0);
  REQUIRE(rec.rows == 40);
  // The action the shield hands to the plant (not the plant's clamped setpoints) stays inside
  // capacity and the ramp budget at every step.
  const auto v = testing::handover_violations(rec);
  const auto& c = shield.counters();
  MESSAGE("proposals outside the limits on " << v.proposed_outside << " of 40 steps; repaired "
                                             << c.repaired_steps << ", fallback "
                                             << c.fallback_steps);
  CHECK(v.capacity == 0);
  CHECK(v.ramp == 0);
  // The base case has no violation the reward tolerates away: calm start, reward near -0.1.
  VecX obs;
  power::Npcc140Plant calm;
  calm.observe(obs);
  CHECK(data::reward(reward, obs, calm.setpoints()) == doctest::Approx(-0.1).epsilon(0.05));
}

TEST_CASE("shipped absolute DT: the default shield keeps its proposals inside the limits") {
  // The absolute-action variant proposes setpoints, not changes, and runs without the ramp
  // clip, so nothing but the shield stands between its proposals and the plant. (Over these
  // 40 steps its proposals stay inside the limits; the fallback acts on some steps.)
  power::Npcc140Plant plant;
  const auto w = npcc::load_dt_weights(npcc::default_dt_model_path("absolute"));
  const auto reward = npcc::make_reward_model(plant);
  npcc::DtSettings ds;
  ds.clip_ramp = false;
  auto shield = npcc::make_shield(plant, npcc::make_dt_policy(plant, w, reward, ds));
  const auto eps = eval::make_protocol(plant.network());
  eval::EpisodeSpec ep = eps[2];
  ep.steps = 40;
  testing::HandoverRecorder rec(shield, plant, ep.steps);
  const auto tr = eval::run_episode(plant, rec, ep);
  CHECK(tr.plant_failures == 0);
  REQUIRE(rec.rows == 40);
  const auto v = testing::handover_violations(rec);
  const auto& c = shield.counters();
  MESSAGE("absolute: proposals outside the limits on "
          << v.proposed_outside << " of 40 steps; repaired " << c.repaired_steps << ", fallback "
          << c.fallback_steps);
  CHECK(v.capacity == 0);
  CHECK(v.ramp == 0);
}
