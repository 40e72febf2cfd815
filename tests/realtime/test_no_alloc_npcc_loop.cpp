// SPDX-License-Identifier: MIT
// The shield's step on the real plant, with a Decision Transformer policy and the PID/AGC
// fallback, performs no heap allocation after warm-up (the plant's own step is measured in
// test_no_alloc_plant.cpp).
#include <doctest/doctest.h>

#include <memory>

#include "gridshield/control/lqr_ace.hpp"
#include "gridshield/control/pid_agc.hpp"
#include "gridshield/core/no_alloc.hpp"
#include "gridshield/dt/policy.hpp"
#include "gridshield/npcc/counterfactual_twin_builder.hpp"
#include "gridshield/npcc/mpc.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/shield/shielded_controller.hpp"

GRIDSHIELD_DEFINE_COUNTING_NEW

using namespace gridshield;

TEST_CASE("ShieldedController<Npcc140Plant, DtPolicy, PidAgc>::step allocates nothing") {
  power::Npcc140Plant plant;
  dt::Config cfg;
  cfg.n_layer = 2;
  cfg.n_head = 4;
  cfg.d_model = 64;
  cfg.context = 16;
  cfg.max_timestep = 512;
  dt::DtPolicy::Options opt;
  opt.initial_action = plant.setpoints();
  opt.ramp_limit = Eigen::VectorXd::Constant(48, 300.0);
  control::PidAgc pid(control::pid_agc_model_from_plant(plant));
  ShieldedController shield(
      plant, dt::DtPolicy(std::make_shared<const dt::Weights>(dt::Weights::random(cfg, 3)), opt),
      std::move(pid));
  Eigen::VectorXd obs(708), act(48);
  for (int k = 0; k < 20; ++k) {  // warm-up, fills the DT context
    plant.observe(obs);
    (void)shield.step(obs, act);
    REQUIRE(plant.step(act) == StepStatus::ok);
  }
  long long during = 0;
  for (int k = 0; k < 30; ++k) {
    plant.observe(obs);
    {
      NoAllocGuard guard;
      (void)shield.step(obs, act);
      during += guard.count();
    }
    REQUIRE(plant.step(act) == StepStatus::ok);
  }
  CHECK(during == 0);
  // The counter does count: a control allocation is seen.
  NoAllocGuard control_guard;
  auto* p = new int(1);
  CHECK(control_guard.count() >= 1);
  delete p;
}

TEST_CASE("the tuned AGC and the MPC allocate nothing in act() and on_applied()") {
  power::Npcc140Plant plant;
  auto agc = npcc::make_fallback(plant);
  npcc::MpcController mpc(plant, agc.model());
  power::dynamics::Event e{1.0, power::dynamics::EventKind::load_step, 20};
  e.p_mw = 150.0;
  plant.schedule(e);
  Eigen::VectorXd obs(708), act(48), other(48);
  long long during = 0;
  for (int k = 0; k < 40; ++k) {
    plant.observe(obs);
    {
      NoAllocGuard guard;
      (void)agc.act(obs, other);
      agc.on_applied(other);
      (void)mpc.act(obs, act);
      mpc.on_applied(act);
      during += guard.count();
    }
    REQUIRE(plant.step(act) == StepStatus::ok);
  }
  CHECK(during == 0);
}

TEST_CASE("the LQR for ACE allocates nothing in act()") {
  power::Npcc140Plant plant;
  const auto params = control::lqr_ace_params_from_plant(plant);
  control::CareOptions care;
  care.accept_residual = 1e-4;
  const auto sol = control::lqr_ace(control::make_lqr_ace_model(params), care);
  const auto& l = power::Npcc140Plant::kLayout;
  control::LqrAceController<power::Npcc140Plant> ctl(
      sol.k, params.unit_area, control::LqrObservationMap{l.f_coi, l.ace, l.n_area, l.p_gen},
      control::LqrLimits{plant.p_min_mw(), plant.p_max_mw(), plant.ramp_mw_per_step()}, 0.1,
      &plant);
  power::dynamics::Event e{1.0, power::dynamics::EventKind::load_step, 20};
  e.p_mw = 150.0;
  plant.schedule(e);
  Eigen::VectorXd obs(708), act(48);
  long long during = 0;
  for (int k = 0; k < 40; ++k) {
    plant.observe(obs);
    {
      NoAllocGuard guard;
      (void)ctl.act(obs, act);
      during += guard.count();
    }
    REQUIRE(plant.step(act) == StepStatus::ok);
  }
  CHECK(during == 0);
}

TEST_CASE("the certified CVU allocates nothing in check(), budgets and repairs included") {
  power::Npcc140Plant plant;
  auto cvu = npcc::make_certified_cvu(plant);
  Eigen::VectorXd obs(708), act(48);
  plant.observe(obs);
  long long during = 0;
  for (int k = 0; k < 30; ++k) {
    act = plant.setpoints();
    act[k % 48] += (k % 2 ? 1.0 : -1.0) * (k < 10 ? 0.5 : 900.0);  // small, then clipped
    NoAllocGuard guard;
    (void)cvu.check(plant, obs, act);
    during += guard.count();
  }
  CHECK(during == 0);
}

TEST_CASE("the counterfactual twin allocates nothing in check(), both forms, every test reached") {
  power::Npcc140Plant plant;
  power::dynamics::Event e{0.5, power::dynamics::EventKind::load_step, 20};
  e.p_mw = 600.0;
  plant.schedule(e);
  // A zero certified error: with the fitted one (docs/verifiers.md#twin-v2) even this 2.9 GW
  // drop is not certainly worse, and the reject path must be reached here; what allocates
  // does not depend on the constants.
  npcc::TwinSettings ts;
  ts.error = verify::TwinErrorModel{};
  auto twin = npcc::make_counterfactual_twin(plant, ts);
  Eigen::VectorXd obs(708), act(48), cf(48);
  long long during = 0;
  int rejected = 0, passed = 0;
  for (int k = 0; k < 30; ++k) {
    plant.observe(obs);
    cf = plant.setpoints();
    act = cf;
    act.array() += (k % 3 == 0) ? -60.0 : 1.0;  // a 2.9 GW drop every third step
    {
      NoAllocGuard guard;
      const Verdict v4 = twin.check(plant, obs, act, cf);
      const Verdict v3 = twin.check(plant, obs, act);
      during += guard.count();
      rejected += v4.kind == VerdictKind::reject ? 1 : 0;
      passed += v3.kind == VerdictKind::pass ? 1 : 0;
    }
    REQUIRE(plant.step(cf) == StepStatus::ok);
  }
  CHECK(during == 0);
  CHECK(rejected > 0);
  CHECK(passed > 0);
}
