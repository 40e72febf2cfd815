// SPDX-License-Identifier: MIT
// npcc::DtController with residual_mode level (docs/dt.md#level-residual): the reference AGC
// runs free, never told the applied action. A zero-output model is the tuned AGC bit for bit;
// with a constant residual the reference stays the free AGC replayed on the same observations
// (bit for bit) and each area's total sits exactly r_a above it, while the increment mode's
// reference drifts away from that replay (the bias accumulates).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

#include "gridshield/control/pid_agc.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/npcc/dt_policy.hpp"
#include "gridshield/npcc/plant.hpp"

namespace level_residual_test {
namespace dt = gridshield::dt;
namespace npcc = gridshield::npcc;
namespace power = gridshield::power;
using gridshield::ActStatus;
using gridshield::Index;
using gridshield::VecX;

/// A small compact area-residual DT whose head weights are 0 and whose bias is `bias`: every
/// output is the constant tanh(bias) (action_scale 1), whatever the input.
std::shared_ptr<const dt::Weights> biased_model(dt::ResidualMode mode, float bias) {
  dt::Config c;
  c.action_space = dt::ActionSpace::area_residual;
  c.state_features = dt::StateFeatures::compact;
  c.action_mode = dt::ActionMode::absolute;
  c.residual_mode = mode;
  const auto [s, a] = npcc::npcc_dt_dims(c);
  c.state_dim = s;
  c.act_dim = a;
  c.n_layer = 1;
  c.n_head = 2;
  c.d_model = 16;
  c.context = 8;
  c.max_timestep = 64;
  auto w = dt::Weights::random(c, 23);
  for (auto& p : w.params_mut()) p *= 20.0f;
  const auto* e = w.layout().find("predict_action.weight");
  REQUIRE(e != nullptr);
  std::fill_n(w.params_mut().begin() + e->offset, e->size(), 0.0f);
  e = w.layout().find("predict_action.bias");
  REQUIRE(e != nullptr);
  std::fill_n(w.params_mut().begin() + e->offset, e->size(), bias);
  w.repack();
  return std::make_shared<const dt::Weights>(std::move(w));
}

power::Npcc140PlantConfig variant() {
  power::Npcc140PlantConfig pc;
  pc.low_inertia_level = 0.30;
  return pc;
}

/// A 250 MW load step at bus 20 at t = 0.3 s.
void load_step(power::Npcc140Plant& p) {
  power::dynamics::Event e;
  e.kind = power::dynamics::EventKind::load_step;
  e.index = 20;
  e.t_s = 0.3;
  e.p_mw = 250.0;
  p.schedule(e);
}

gridshield::control::PidAgc tuned_agc(const power::Npcc140Plant& p) {
  return gridshield::control::PidAgc(
      gridshield::control::pid_agc_model_from_plant(p, npcc::tuned_agc_config(p)));
}

constexpr int kSteps = 40;

/// Runs `ctl` on a stepped plant for kSteps; a free tuned AGC (never told the applied action)
/// sees the same observations. Returns the largest |ctl.reference() - free AGC| over the run;
/// `area_err` gets the largest |Σ_area (u - ref) - r_a| and `r_seen` the largest |r|.
double run_against_free_agc(npcc::DtController& ctl, double& area_err, double& r_seen) {
  power::Npcc140Plant p(variant());
  load_step(p);
  auto free = tuned_agc(p);
  VecX o, u(p.action_dim()), f(p.action_dim()), sum(power::Npcc140Plant::kAreas);
  double ref_err = 0.0;
  area_err = 0.0;
  r_seen = 0.0;
  for (int k = 0; k < kSteps; ++k) {
    p.observe(o);
    REQUIRE(ctl.act(o, u) == ActStatus::ok);
    REQUIRE(free.act(o, f) == ActStatus::ok);
    ref_err = std::max(ref_err, (ctl.reference() - f).cwiseAbs().maxCoeff());
    sum.setZero();
    for (Index i = 0; i < u.size(); ++i)
      sum[p.unit_area()[static_cast<std::size_t>(i)]] += u[i] - ctl.reference()[i];
    area_err = std::max(area_err, (sum - ctl.residual()).cwiseAbs().maxCoeff());
    r_seen = std::max(r_seen, ctl.residual().cwiseAbs().maxCoeff());
    REQUIRE(p.step(u) == gridshield::StepStatus::ok);
    ctl.on_applied(p.setpoints());
  }
  return ref_err;
}

}  // namespace level_residual_test

TEST_CASE(
    "npcc::DtController residual_mode level: a zero-output model is the tuned AGC bit for "
    "bit; a constant residual shifts the free AGC's setpoints, the increment mode drifts") {
  using namespace level_residual_test;
  // the key: written only when level, read back, refused without area residuals
  CHECK(dt::Config{}.to_json().find("residual_mode") == std::string::npos);
  const auto lvl = biased_model(dt::ResidualMode::level, 0.0f);
  CHECK(lvl->config().to_json().find("\"residual_mode\":\"level\"") != std::string::npos);
  CHECK(dt::Config::from_json(lvl->config().to_json()) == lvl->config());
  dt::Config bad;
  bad.residual_mode = dt::ResidualMode::level;
  CHECK_THROWS_WITH_AS(bad.validate(), doctest::Contains("residual_mode"), gridshield::ConfigError);

  // zero output: the tuned AGC alone on its own plant, bit for bit, over 40 steps of a load step
  {
    power::Npcc140Plant pa(variant()), pb(variant());
    load_step(pa);
    load_step(pb);
    const auto reward = npcc::make_reward_model(pa);
    npcc::DtController ctl(pa, lvl, reward);
    auto agc = tuned_agc(pb);
    VecX oa, ob, ua(pa.action_dim()), ub(pb.action_dim());
    double moved = 0.0;
    for (int k = 0; k < kSteps; ++k) {
      pa.observe(oa);
      pb.observe(ob);
      REQUIRE(ctl.act(oa, ua) == ActStatus::ok);
      REQUIRE(agc.act(ob, ub) == ActStatus::ok);
      for (Index i = 0; i < ua.size(); ++i) REQUIRE(ua[i] == ub[i]);  // bit-identical
      moved = std::max(moved, (ub - pb.setpoints()).cwiseAbs().maxCoeff());
      REQUIRE(pa.step(ua) == gridshield::StepStatus::ok);
      REQUIRE(pb.step(ub) == gridshield::StepStatus::ok);
      ctl.on_applied(pa.setpoints());
      agc.on_applied(pb.setpoints());
    }
    CHECK(moved > 0.1);  // the AGC acted: the comparison is not of constants
  }

  // constant residual r = tanh(0.5) MW per area
  const double r = std::tanh(0.5);
  const power::Npcc140Plant p0(variant());
  const auto reward = npcc::make_reward_model(p0);
  {
    npcc::DtController ctl(p0, biased_model(dt::ResidualMode::level, 0.5f), reward);
    double area_err = 0.0, r_seen = 0.0;
    const double ref_err = run_against_free_agc(ctl, area_err, r_seen);
    CHECK(r_seen == doctest::Approx(r).epsilon(1e-6));
    CHECK(ref_err == 0.0);   // the reference is the free AGC on these observations
    CHECK(area_err < 1e-9);  // each area's total sits r_a above it
  }
  {
    npcc::DtController ctl(p0, biased_model(dt::ResidualMode::increment, 0.5f), reward);
    double area_err = 0.0, r_seen = 0.0;
    const double ref_err = run_against_free_agc(ctl, area_err, r_seen);
    MESSAGE("increment mode: largest |reference - free AGC| = " << ref_err << " MW");
    CHECK(r_seen == doctest::Approx(r).epsilon(1e-6));
    // told the applied setpoints, the bumpless AGC starts every step from them: its reference
    // holds the accumulated residual, far more than the one-step shift α_i r ≤ r of level mode
    CHECK(ref_err > 10.0 * r);
  }
}

TEST_CASE("npcc::DtController residual_step_mw: the residual ramps to its value at the limit") {
  using namespace level_residual_test;
  const double r = std::tanh(0.5), step = 0.1;  // the constant residual, MW per area
  power::Npcc140Plant p(variant());
  const auto reward = npcc::make_reward_model(p);
  npcc::DtSettings ds;
  ds.residual_step_mw = step;
  npcc::DtController ctl(p, biased_model(dt::ResidualMode::level, 0.5f), reward, ds);
  VecX o, u(p.action_dim());
  for (int k = 0; k < 8; ++k) {
    CAPTURE(k);
    p.observe(o);
    REQUIRE(ctl.act(o, u) == ActStatus::ok);
    // each area's residual moves at most `step` from the one applied: min(r, (k + 1) step)
    // (r is the float network's tanh: 1e-6)
    const double want = std::min(r, (k + 1) * step);
    CHECK(ctl.residual().minCoeff() == doctest::Approx(want).epsilon(1e-6));
    CHECK(ctl.residual().maxCoeff() == doctest::Approx(want).epsilon(1e-6));
    REQUIRE(p.step(u) == gridshield::StepStatus::ok);
    ctl.on_applied(p.setpoints());
  }
  ds.residual_step_mw = 0.0;
  CHECK_THROWS_WITH_AS(
      npcc::DtController(p, biased_model(dt::ResidualMode::level, 0.5f), reward, ds),
      doctest::Contains("residual_step_mw"), gridshield::ConfigError);
}
