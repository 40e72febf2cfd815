// SPDX-License-Identifier: MIT
// The pieces composed on the real plant: a Decision Transformer policy shielded by the PID/AGC
// fallback on Npcc140Plant, run through the evaluation runner.
#include <doctest/doctest.h>

#include <memory>

#include "gridshield/control/pid_agc.hpp"
#include "gridshield/dt/policy.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/shield/shielded_controller.hpp"
#include "handover_recorder.hpp"

using namespace gridshield;

static_assert(PolicyFor<dt::DtPolicy, power::Npcc140Plant>);
static_assert(FallbackFor<control::PidAgc, power::Npcc140Plant>);

namespace {
/// A small DT over the real observation (708) and action (48) dimensions, random weights.
std::shared_ptr<const dt::Weights> small_npcc_dt() {
  dt::Config cfg;
  cfg.n_layer = 1;
  cfg.n_head = 2;
  cfg.d_model = 32;
  cfg.context = 8;
  cfg.max_timestep = 512;
  return std::make_shared<const dt::Weights>(dt::Weights::random(cfg, 7));
}
}  // namespace

TEST_CASE(
    "ShieldedController<Npcc140Plant, DtPolicy, PidAgc, Cvu, SwingTwin> runs an evaluation "
    "episode") {
  power::Npcc140Plant plant;
  // The random network's outputs scaled to hundreds of MW: proposals leave capacity and the
  // ramp budget, so the limits below are the shield's work and not the DT's.
  auto w = std::make_shared<dt::Weights>(*small_npcc_dt());
  VecX obs0;
  plant.observe(obs0);
  w->set_normalisation(obs0.cast<float>(), Eigen::VectorXf::Ones(708),
                       Eigen::VectorXf::Constant(48, 2000.0f));
  dt::DtPolicy::Options opt;
  opt.initial_action = plant.setpoints();
  control::PidAgc pid(control::pid_agc_model_from_plant(plant));
  ShieldedController shield(plant, dt::DtPolicy(w, opt), std::move(pid), npcc::make_cvu(plant, 0.9),
                            npcc::make_twin(plant));

  const auto eps = eval::make_protocol(plant.network());
  eval::EpisodeSpec ep = eps[2];  // one load step at 11.7 s
  ep.steps = 150;
  testing::HandoverRecorder rec(shield, plant, ep.steps);
  const auto tr = eval::run_episode(plant, rec, ep);
  CHECK(tr.steps == 150);
  CHECK(tr.plant_failures == 0);
  CHECK(tr.policy_failures == 0);
  const auto& c = shield.counters();
  CHECK(c.steps == 150);
  REQUIRE(rec.rows == 150);
  // The action the shield hands to the plant (before the plant's own clamp) respects capacity
  // and the ramp budget at every step, while the raw proposals did not.
  const auto v = testing::handover_violations(rec);
  MESSAGE("proposals outside the limits on " << v.proposed_outside << " of 150 steps; repaired "
                                             << c.repaired_steps << ", fallback "
                                             << c.fallback_steps);
  CHECK(v.capacity == 0);
  CHECK(v.ramp == 0);
  CHECK(v.proposed_outside > 0);
  CHECK(c.repairs(Reason::ramp_limit) + c.repairs(Reason::capacity_limit) > 0);
  // The frequency stays near nominal for a 109 MW step on this stiff system.
  for (double f : tr.f_coi_hz) CHECK(std::abs(f - 60.0) < 0.05);
}

TEST_CASE("DtPolicy on Npcc140Plant refuses a NaN observation and the shield falls back") {
  power::Npcc140Plant plant;
  dt::DtPolicy::Options opt;
  opt.initial_action = plant.setpoints();
  control::PidAgc pid(control::pid_agc_model_from_plant(plant));
  ShieldedController shield(plant, dt::DtPolicy(small_npcc_dt(), opt), std::move(pid));
  Eigen::VectorXd obs(708), act(48);
  plant.observe(obs);
  obs[300] = std::numeric_limits<double>::quiet_NaN();  // one branch flow
  const auto& rec = shield.step(obs, act);
  CHECK(rec.actor == Actor::fallback);
  CHECK(rec.fallback_reason == Reason::non_finite);
  CHECK(act.allFinite());
}
