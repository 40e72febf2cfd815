// SPDX-License-Identifier: MIT
// npcc::MpcController: its step-response model against the nonlinear plant, control against the
// tuned AGC on a reference disturbance, re-linearisation after a trip, and bad input.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>

#include "gridshield/eval/runner.hpp"
#include "gridshield/npcc/mpc.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/npcc/tune_agc.hpp"

using namespace gridshield;

namespace mpc_test {
/// The MPC's outputs of the plant now: ACE with the AGC's bias (6) and Δf_coi.
VecX outputs(const power::Npcc140Plant& p, const control::PidAgcModel& m) {
  VecX y(7);
  const double df = p.f_coi_hz() - m.f0_hz;
  for (Index a = 0; a < 6; ++a) y[a] = p.ace_mw()[a] + m.rebias_mw_per_hz[a] * df;
  y[6] = df;
  return y;
}
}  // namespace mpc_test

TEST_CASE("MPC step responses predict the nonlinear plant's response to an area's setpoints") {
  power::Npcc140Plant plant;
  const auto agc = npcc::make_fallback(plant).model();
  const npcc::MpcController mpc(plant, agc);
  const auto& s = mpc.model().s;  // (Nm + 1) 7 x 6
  // 30 MW more in area 2 (NYISO in case order), shared by participation, held for 30 s
  VecX set = plant.setpoints();
  for (Index i = 0; i < 48; ++i)
    if (agc.unit_area[static_cast<std::size_t>(i)] == 2) set[i] += 30.0 * agc.participation[i];
  const VecX y0 = mpc_test::outputs(plant, agc);
  for (int k = 1; k <= 300; ++k) {
    REQUIRE(plant.step(set) == StepStatus::ok);
    if (k != 50 && k != 300) continue;
    const VecX dy = mpc_test::outputs(plant, agc) - y0;
    const VecX pred = 30.0 * s.block(k * 7, 2, 7, 1);
    INFO("step " << k << ": measured ACE/df " << dy.transpose() << "; predicted "
                 << pred.transpose());
    // the ACE of the moving area and the frequency to 10 %, the others to 10 % of the largest
    CHECK(std::abs(dy[2] - pred[2]) < 0.1 * std::abs(pred[2]));
    CHECK(std::abs(dy[6] - pred[6]) < 0.1 * std::abs(pred[6]));
    CHECK((dy.head(6) - pred.head(6)).cwiseAbs().maxCoeff() <
          0.1 * pred.head(6).cwiseAbs().maxCoeff());
  }
}

TEST_CASE("MPC beats the tuned AGC on a reference disturbance, QP converged every step") {
  const power::Npcc140PlantConfig cfg;
  power::Npcc140Plant probe(cfg);
  const auto refs = npcc::reference_disturbances(probe.network());
  auto agc = npcc::make_fallback(probe);
  npcc::MpcController mpc(probe, agc.model());
  const auto& ep = refs[2];
  power::Npcc140Plant p_mpc(cfg), p_agc(cfg);
  struct Checked {  // records the QP's status every step
    npcc::MpcController* c;
    int bad = 0;
    ActStatus act(const VecX& o, VecX& u) noexcept {
      const ActStatus s = c->act(o, u);
      if (c->last_qp().status != control::BoxQpStatus::converged) ++bad;
      return s;
    }
    void reset() noexcept { c->reset(); }
  } checked{&mpc};
  const auto t_mpc = eval::run_episode(p_mpc, checked, ep);
  const auto t_agc = eval::run_episode(p_agc, agc, ep);
  CHECK(t_mpc.plant_failures == 0);
  CHECK(t_mpc.policy_failures == 0);
  CHECK(checked.bad == 0);
  const double a_mpc = npcc::regulated_ace_integral_mw_s(t_mpc, agc.model());
  const double a_agc = npcc::regulated_ace_integral_mw_s(t_agc, agc.model());
  INFO("ACE integral: MPC " << a_mpc << ", tuned AGC " << a_agc);
  CHECK(a_mpc < a_agc);
  const double nadir_mpc = *std::min_element(t_mpc.f_coi_hz.begin(), t_mpc.f_coi_hz.end());
  const double nadir_agc = *std::min_element(t_agc.f_coi_hz.begin(), t_agc.f_coi_hz.end());
  CHECK(nadir_mpc >= nadir_agc - 1e-4);
  // the ACE is removed: the last second within 5 % of the peak
  const MatX& ace = t_mpc.ace_mw;
  CHECK(ace.bottomRows(10).cwiseAbs().maxCoeff() < 0.05 * ace.cwiseAbs().maxCoeff());
}

TEST_CASE("MPC: a trip calls for a refresh, bad input is refused") {
  power::Npcc140Plant plant;
  npcc::MpcController mpc(plant, npcc::make_fallback(plant).model());
  CHECK_FALSE(mpc.needs_refresh(plant));
  plant.schedule(power::dynamics::Event{0.05, power::dynamics::EventKind::branch_trip, 0});
  REQUIRE(plant.step(plant.setpoints()) == StepStatus::ok);
  CHECK(mpc.needs_refresh(plant));
  mpc.refresh(plant);
  CHECK_FALSE(mpc.needs_refresh(plant));
  VecX obs, out(48);
  plant.observe(obs);
  REQUIRE(mpc.act(obs, out) == ActStatus::ok);
  const VecX keep = out;
  obs[702] = std::nan("");
  CHECK(mpc.act(obs, out) == ActStatus::invalid_observation);
  CHECK(out == keep);
  npcc::MpcSettings bad;
  bad.blocks = {100, 100};
  CHECK_THROWS_WITH_AS(npcc::MpcController(plant, npcc::make_fallback(plant).model(), bad),
                       doctest::Contains("more than the prediction horizon"), ConfigError);
  bad = {};
  bad.r_move = 0.0;
  CHECK_THROWS_WITH_AS(npcc::MpcController(plant, npcc::make_fallback(plant).model(), bad),
                       doctest::Contains("r_move > 0"), ConfigError);
}
