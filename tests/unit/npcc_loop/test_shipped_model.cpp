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
  auto shield = npcc::make_shield(plant, npcc::make_dt_policy(plant, w, reward));
  const auto eps = eval::make_protocol(plant.network());
  eval::EpisodeSpec ep = eps[2];
  ep.steps = 40;
  const auto tr = eval::run_episode(plant, shield, ep);
  CHECK(tr.steps == 40);
  CHECK(tr.plant_failures == 0);
  CHECK(tr.policy_failures == 0);
  // The executed dispatch stays inside capacity at every step.
  for (int k = 0; k < tr.steps; ++k)
    for (Index i = 0; i < 48; ++i) {
      CHECK(tr.dispatch_mw(k, i) >= plant.p_min_mw()[i] - 1e-9);
      CHECK(tr.dispatch_mw(k, i) <= plant.p_max_mw()[i] + 1e-9);
    }
  // The base case has no violation the reward tolerates away: calm start, reward near -0.1.
  VecX obs;
  power::Npcc140Plant calm;
  calm.observe(obs);
  CHECK(data::reward(reward, obs, calm.setpoints()) == doctest::Approx(-0.1).epsilon(0.05));
}
