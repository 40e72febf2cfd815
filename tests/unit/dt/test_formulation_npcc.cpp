// SPDX-License-Identifier: MIT
// npcc::DtController on the NPCC loop (docs/dt.md#formulation): a zero-output area-residual DT
// proposes the tuned AGC's setpoints bit for bit; the compact features the controller computes
// online equal the training rows of dt::train::compact_feature_rows on the same observations.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "gridshield/concepts/policy.hpp"
#include "gridshield/control/pid_agc.hpp"
#include "gridshield/dt/train/formulation.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/npcc/dt_policy.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"

namespace formulation_npcc_test {
namespace dt = gridshield::dt;
namespace npcc = gridshield::npcc;
namespace power = gridshield::power;
using gridshield::ActStatus;
using gridshield::Index;
using gridshield::VecX;

static_assert(gridshield::PolicyFor<npcc::DtController, power::Npcc140Plant>);
static_assert(
    noexcept(std::declval<npcc::DtController&>().on_applied(std::declval<const VecX&>())));

/// A small random DT of the given formulation for the NPCC plant; `zero_head`: head weights and
/// bias 0, so every output is exactly 0.
std::shared_ptr<const dt::Weights> npcc_model(dt::ActionSpace space, dt::StateFeatures feats,
                                              bool zero_head) {
  dt::Config c;
  c.action_space = space;
  c.state_features = feats;
  if (space == dt::ActionSpace::area_residual) c.action_mode = dt::ActionMode::absolute;
  const auto [s, a] = npcc::npcc_dt_dims(c);
  c.state_dim = s;
  c.act_dim = a;
  c.n_layer = 1;
  c.n_head = 2;
  c.d_model = 16;
  c.context = 8;
  c.max_timestep = 64;
  auto w = dt::Weights::random(c, 17);
  for (auto& p : w.params_mut()) p *= 20.0f;  // outputs far from 0 unless the head is zeroed
  if (zero_head)
    for (const char* n : {"predict_action.weight", "predict_action.bias"}) {
      const auto* e = w.layout().find(n);
      REQUIRE(e != nullptr);
      std::fill_n(w.params_mut().begin() + e->offset, e->size(), 0.0f);
    }
  w.repack();
  return std::make_shared<const dt::Weights>(std::move(w));
}

power::Npcc140PlantConfig variant() {
  power::Npcc140PlantConfig pc;
  pc.low_inertia_level = 0.30;
  return pc;
}

void load_step(power::Npcc140Plant& p) {
  power::dynamics::Event e;
  e.kind = power::dynamics::EventKind::load_step;
  e.index = 20;
  e.t_s = 0.3;
  e.p_mw = 250.0;
  p.schedule(e);
}

TEST_CASE(
    "npcc::DtController: a zero-output area_residual DT gives the tuned AGC's setpoints "
    "bit for bit; compact features online = training rows") {
  power::Npcc140Plant pa(variant()), pb(variant());
  load_step(pa);
  load_step(pb);
  const auto reward = npcc::make_reward_model(pa);
  npcc::DtController ctl(
      pa, npcc_model(dt::ActionSpace::area_residual, dt::StateFeatures::compact, true), reward);
  gridshield::control::PidAgc agc(
      gridshield::control::pid_agc_model_from_plant(pb, npcc::tuned_agc_config(pb)));
  constexpr int kSteps = 40;
  VecX oa, ob, ua(pa.action_dim()), ub(pb.action_dim());
  dt::train::OfflineDataset d;  // the observations the controller saw, as training data
  d.state_dim = pa.observation_dim();
  d.act_dim = pa.action_dim();
  d.source = "npcc loop";
  std::vector<VecX> online;
  double moved = 0;
  for (int k = 0; k < kSteps; ++k) {
    pa.observe(oa);
    pb.observe(ob);
    // observations rounded to float, as the dataset stores them, for both controllers
    oa = oa.cast<float>().cast<double>();
    ob = ob.cast<float>().cast<double>();
    REQUIRE(ctl.act(oa, ua) == ActStatus::ok);
    REQUIRE(agc.act(ob, ub) == ActStatus::ok);
    REQUIRE(ua.size() == ub.size());
    for (Index i = 0; i < ua.size(); ++i) REQUIRE(ua[i] == ub[i]);  // bit-identical
    CHECK(ctl.residual().isZero(0.0));
    moved = std::max(moved, (ub - pb.setpoints()).cwiseAbs().maxCoeff());
    online.push_back(ctl.features());
    for (Index j = 0; j < oa.size(); ++j) d.observations.push_back(static_cast<float>(oa[j]));
    for (Index j = 0; j < ua.size(); ++j) d.actions.push_back(static_cast<float>(ua[j]));
    d.rewards.push_back(0.0f);
    d.terminals.push_back(0);
    d.timeouts.push_back(k + 1 == kSteps);
    REQUIRE(pa.step(ua) == gridshield::StepStatus::ok);
    REQUIRE(pb.step(ub) == gridshield::StepStatus::ok);
    ctl.on_applied(ua);
    agc.on_applied(ub);
  }
  CHECK(moved > 0.1);  // the load step made the AGC act: the comparison is not of constants
  d.steps = kSteps;
  const auto spec = npcc::npcc_compact_feature_spec(pa.network(), dt::Config{});
  const auto rows = dt::train::compact_feature_rows(d, dt::train::split_episodes(d), spec);
  const Index F = spec.size();
  REQUIRE(F == 44);
  for (int k = 0; k < kSteps; ++k)
    for (Index j = 0; j < F; ++j)
      REQUIRE(rows[static_cast<std::size_t>(k * F + j)] == static_cast<float>(online[k][j]));
  // the features move with the disturbance (the equality is not of zeros)
  CHECK(std::abs(online.back()[dt::CompactFeatureSpec::area_column(0, 0)]) +
            std::abs(online.back()[spec.global_column(0)]) >
        0.0);
}

TEST_CASE(
    "npcc::DtController: a non-zero residual moves each area's total by r_a; units mode "
    "runs as make_dt_policy; misfit models are refused") {
  power::Npcc140Plant p(variant());
  const auto reward = npcc::make_reward_model(p);
  npcc::DtController res(
      p, npcc_model(dt::ActionSpace::area_residual, dt::StateFeatures::full, false), reward);
  VecX o, u(p.action_dim());
  p.observe(o);
  REQUIRE(res.act(o, u) == ActStatus::ok);
  const VecX& r = res.residual();
  CHECK(r.cwiseAbs().maxCoeff() > 1e-3);
  VecX area_move = VecX::Zero(power::Npcc140Plant::kAreas);
  for (Index i = 0; i < u.size(); ++i)
    area_move[p.unit_area()[static_cast<std::size_t>(i)]] += u[i] - res.reference()[i];
  // unless a unit sits at a capacity limit, the area's total moves by exactly its correction
  std::vector<bool> limited(static_cast<std::size_t>(area_move.size()), false);
  for (Index i = 0; i < u.size(); ++i) {
    const double ref = res.reference()[i];
    if (ref + 1.0 >= p.p_max_mw()[i] || ref - 1.0 <= p.p_min_mw()[i])
      limited[static_cast<std::size_t>(p.unit_area()[static_cast<std::size_t>(i)])] = true;
  }
  int checked = 0;
  for (Index a = 0; a < area_move.size(); ++a)
    if (!limited[static_cast<std::size_t>(a)]) {
      CHECK(area_move[a] == doctest::Approx(r[a]).epsilon(1e-9).scale(1.0));
      ++checked;
    }
  CHECK(checked >= 3);

  // units + full: the same proposals as npcc::make_dt_policy
  const auto w = npcc_model(dt::ActionSpace::units, dt::StateFeatures::full, false);
  npcc::DtController c1(p, w, reward);
  auto c2 = npcc::make_dt_policy(p, w, reward);
  VecX u1(p.action_dim()), u2(p.action_dim());
  for (int k = 0; k < 3; ++k) {
    REQUIRE(c1.act(o, u1) == ActStatus::ok);
    REQUIRE(c2.act(o, u2) == ActStatus::ok);
    CHECK((u1 - u2).cwiseAbs().maxCoeff() == 0.0);
    c1.on_applied(u1);
    c2.on_applied(u2);
    CHECK(c1.policy().return_to_go() == c2.return_to_go());
  }
  // make_dt_policy refuses the new formulations; bad observations are reported
  CHECK_THROWS_WITH_AS(
      npcc::make_dt_policy(
          p, npcc_model(dt::ActionSpace::area_residual, dt::StateFeatures::compact, true), reward),
      doctest::Contains("run it with npcc::make_dt_controller"), gridshield::ConfigError);
  VecX bad = o;
  bad[3] = std::numeric_limits<double>::quiet_NaN();
  CHECK(res.act(bad, u) == ActStatus::invalid_observation);
}

}  // namespace formulation_npcc_test

TEST_CASE(
    "npcc::DtController: a relative return-to-go prompt falls linearly to 0 over rtg_horizon; "
    "the keys are written only when relative") {
  using namespace formulation_npcc_test;
  CHECK(dt::Config{}.to_json().find("\"rtg\"") == std::string::npos);  // shipped files unchanged
  const auto base = npcc_model(dt::ActionSpace::area_residual, dt::StateFeatures::compact, false);
  dt::Config c = base->config();
  c.rtg = dt::RtgMode::relative;
  c.rtg_horizon = 4;
  c.rtg_min = -20.0;
  c.rtg_max = 10.0;
  c.target_return = 6.0;
  const auto back = dt::Config::from_json(c.to_json());
  CHECK(back == c);
  CHECK(c.to_json().find("\"rtg\":\"relative\",\"rtg_horizon\":4") != std::string::npos);
  auto w = dt::Weights::random(c, 5);
  w.repack();
  const auto weights = std::make_shared<const dt::Weights>(std::move(w));
  power::Npcc140Plant p(variant());
  load_step(p);
  const auto reward = npcc::make_reward_model(p);
  npcc::DtController ctl(p, weights, reward);
  CHECK(ctl.policy().return_to_go() == 6.0);
  VecX o, u(p.action_dim());
  const double want[] = {4.5, 3.0, 1.5, 0.0, 0.0, 0.0};  // 6 (1 - t / 4), then 0
  for (double expect : want) {
    p.observe(o);
    REQUIRE(ctl.act(o, u) == ActStatus::ok);
    REQUIRE(p.step(u) == gridshield::StepStatus::ok);
    ctl.on_applied(p.setpoints());
    CHECK(ctl.policy().return_to_go() == doctest::Approx(expect).epsilon(1e-12));
  }
  ctl.reset();
  CHECK(ctl.policy().return_to_go() == 6.0);
  // the paper policy refuses it (it would subtract the realised reward)
  dt::Config cu = dt::Config{};
  cu.n_layer = 1;
  cu.n_head = 2;
  cu.d_model = 16;
  cu.context = 8;
  cu.max_timestep = 64;
  cu.rtg = dt::RtgMode::relative;
  auto wu = dt::Weights::random(cu, 3);
  wu.repack();
  CHECK_THROWS_WITH_AS(
      npcc::make_dt_policy(p, std::make_shared<const dt::Weights>(std::move(wu)), reward),
      doctest::Contains("relative return-to-go"), gridshield::ConfigError);
}
