// SPDX-License-Identifier: MIT
// The shipped Decision Transformers (models/dt/{delta,absolute}: the paper's formulation;
// models/dt/residual: the compact level residual on the tuned AGC, docs/dt.md#formulation): they
// load, have their documented size and the recorded normalisation, their model cards agree with
// the files, and they drive the real plant through the default shield with finite proposals.
#include <doctest/doctest.h>

#include <cstdint>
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

/// What a shipped variant does in 40 steps of protocol episode 2 under the default shield, run
/// without the DT's own ramp clip: only the shield stands between its proposals and the plant.
struct ShippedShieldRun {
  eval::EpisodeTrace trace;
  testing::HandoverViolations violations;
  long long rows = 0;
  std::uint64_t repaired = 0, fallback = 0;
};

template <class Shield>
ShippedShieldRun run_through(power::Npcc140Plant& plant, Shield& shield) {
  eval::EpisodeSpec ep = eval::make_protocol(plant.network())[2];
  ep.steps = 40;
  testing::HandoverRecorder rec(shield, plant, ep.steps);
  ShippedShieldRun r;
  r.trace = eval::run_episode(plant, rec, ep);
  r.rows = rec.rows;
  r.violations = testing::handover_violations(rec);
  r.repaired = shield.counters().repaired_steps;
  r.fallback = shield.counters().fallback_steps;
  return r;
}

ShippedShieldRun run_shipped_through_shield(power::Npcc140Plant& plant, const std::string& variant,
                                            const data::RewardModel& reward) {
  const auto w = npcc::load_dt_weights(npcc::default_dt_model_path(variant));
  npcc::DtSettings ds;
  ds.clip_ramp = false;
  auto run = [&](auto&& policy) {
    auto shield = npcc::make_shield(plant, std::move(policy));
    return run_through(plant, shield);
  };
  if (npcc::is_paper_formulation(w->config()))
    return run(npcc::make_dt_policy(plant, w, reward, ds));
  return run(npcc::make_dt_controller(plant, w, reward, ds));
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
  const auto reward = npcc::make_reward_model(plant);
  const auto r = run_shipped_through_shield(plant, "delta", reward);
  CHECK(r.trace.steps == 40);
  CHECK(r.trace.plant_failures == 0);
  CHECK(r.trace.policy_failures == 0);
  REQUIRE(r.rows == 40);
  // The action the shield hands to the plant (not the plant's clamped setpoints) stays inside
  // capacity and the ramp budget at every step.
  MESSAGE("proposals outside the limits on " << r.violations.proposed_outside
                                             << " of 40 steps; repaired " << r.repaired
                                             << ", fallback " << r.fallback);
  CHECK(r.violations.capacity == 0);
  CHECK(r.violations.ramp == 0);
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
  const auto reward = npcc::make_reward_model(plant);
  const auto r = run_shipped_through_shield(plant, "absolute", reward);
  CHECK(r.trace.plant_failures == 0);
  REQUIRE(r.rows == 40);
  MESSAGE("absolute: proposals outside the limits on " << r.violations.proposed_outside
                                                       << " of 40 steps; repaired " << r.repaired
                                                       << ", fallback " << r.fallback);
  CHECK(r.violations.capacity == 0);
  CHECK(r.violations.ramp == 0);
}

TEST_CASE("shipped residual DT: compact level residual on the tuned AGC, card, shielded run") {
  const auto w = npcc::load_dt_weights(npcc::default_dt_model_path("residual"));
  const dt::Config& c = w->config();
  CHECK(c.n_layer == 3);
  CHECK(c.n_head == 4);
  CHECK(c.d_model == 128);
  CHECK(c.context == 32);
  CHECK(c.action_space == dt::ActionSpace::area_residual);
  CHECK(c.residual_mode == dt::ResidualMode::level);
  CHECK(c.state_features == dt::StateFeatures::compact);
  CHECK(c.rtg == dt::RtgMode::relative);
  CHECK_FALSE(npcc::is_paper_formulation(c));
  const auto card = card_of("residual");
  CHECK(card.at("config") == nlohmann::json::parse(c.to_json()));
  CHECK(card.at("training").at("command").get<std::string>().find("--residual-mode level") !=
        std::string::npos);
  // chosen on closed-loop control: the card holds every epoch's selection score
  REQUIRE(card.at("closed_loop_selection").is_array());
  CHECK(card.at("closed_loop_selection").size() > 1);
  // the paper formulation's factory refuses it, naming the one that runs it
  power::Npcc140Plant plant;
  const auto reward = npcc::make_reward_model(plant);
  CHECK_THROWS_WITH_AS(npcc::make_dt_policy(plant, w, reward),
                       doctest::Contains("make_dt_controller"), ConfigError);
  const auto r = run_shipped_through_shield(plant, "residual", reward);
  CHECK(r.trace.steps == 40);
  CHECK(r.trace.plant_failures == 0);
  CHECK(r.trace.policy_failures == 0);
  REQUIRE(r.rows == 40);
  MESSAGE("residual: repaired " << r.repaired << ", fallback " << r.fallback << " of 40 steps");
  CHECK(r.violations.capacity == 0);
  CHECK(r.violations.ramp == 0);
}
