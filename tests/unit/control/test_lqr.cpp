// SPDX-License-Identifier: MIT
// Tests of control::lqr, the LQR model of docs/controllers.md#lqr and LqrController (toy and real
// NPCC plant).
#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>

#include "gridshield/concepts/policy.hpp"
#include "gridshield/control/lqr.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/npcc/plant.hpp"

using gridshield::ActStatus;
using gridshield::ConfigError;
using gridshield::Index;
using gridshield::MatX;
using gridshield::VecX;
using namespace gridshield::control;

namespace {
LqrPlantParams synthetic_params(int n) {
  LqrPlantParams p;
  p.h_s = VecX::LinSpaced(n, 3.0, 8.0);
  p.d_pu = VecX::LinSpaced(n, 0.0, 2.0);
  p.s_base_mva = VecX::LinSpaced(n, 200.0, 1200.0);
  p.s_rating_mva = p.s_base_mva;
  p.droop_gain_pu = VecX::Constant(n, 20.0);
  for (int i = 0; i < n; i += 3) p.droop_gain_pu[i] = 0.0;  // some ungoverned units
  return p;
}

/// One-area, n-unit coherent plant in MW/Hz with a 0.5 s governor lag, for closed-loop tests.
struct CoherentPlant {
  using Observation = VecX;
  using Action = VecX;
  int n;
  double m_mw_s_per_hz, d_mw_per_hz, df = 0, load = 0;
  VecX pm, pset, droop_mw_per_hz;
  explicit CoherentPlant(const LqrPlantParams& p) : n(int(p.h_s.size())) {
    m_mw_s_per_hz = 2.0 * p.h_s.dot(p.s_base_mva) / 60.0;
    d_mw_per_hz = p.d_pu.dot(p.s_base_mva) / 60.0;
    droop_mw_per_hz = p.droop_gain_pu.cwiseProduct(p.s_base_mva) / 60.0;
    pm = VecX::Constant(n, 100.0);
    pset = pm;
  }
  void observe(Observation& o) const noexcept {
    o.resize(2 + n);
    o[0] = 60.0 + df;
    o[1] = 600.0 * df;  // one area: ACE = −10 B Δf with β = 600 MW/Hz
    o.tail(n) = pm;
  }
  gridshield::StepStatus step(const Action& a) noexcept {
    pset = a;
    for (int k = 0; k < 100; ++k) {
      const double dt = 0.001;
      for (int i = 0; i < n; ++i) pm[i] += dt * (pset[i] - droop_mw_per_hz[i] * df - pm[i]) / 0.5;
      df += dt * (pm.sum() - 100.0 * n - load - d_mw_per_hz * df) / m_mw_s_per_hz;
    }
    return gridshield::StepStatus::ok;
  }
  Index action_dim() const noexcept { return n; }
  Index observation_dim() const noexcept { return 2 + n; }
  void clamp_action(Action&) const noexcept {}
};
}  // namespace

static_assert(gridshield::PolicyFor<LqrController<CoherentPlant>, CoherentPlant>);
static_assert(gridshield::PolicyFor<LqrController<gridshield::power::Npcc140Plant>,
                                    gridshield::power::Npcc140Plant>);

TEST_CASE("control::lqr gives the analytic double-integrator gain") {
  MatX a(2, 2), b(2, 1);
  a << 0, 1, 0, 0;
  b << 0, 1;
  const auto s = lqr(a, b, MatX::Identity(2, 2), MatX::Identity(1, 1));
  CHECK(s.k(0, 0) == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(s.k(0, 1) == doctest::Approx(std::sqrt(3.0)).epsilon(1e-12));
}

TEST_CASE("control::make_lqr_plant_model: structure, COI swing equation, weights") {
  const int n = 12;
  const LqrPlantParams p = synthetic_params(n);
  const LqrPlantModel m = make_lqr_plant_model(p);
  REQUIRE(m.a.rows() == n + 2);
  REQUIRE(m.b.cols() == n);
  const VecX hs = p.h_s.cwiseProduct(p.s_base_mva);
  const VecX w = hs / hs.sum();
  // wᵀ (speed rows) = COI swing: 2 ΣHS dω̄/dt = Σu − Σ (D_i + K_i) S_i Δω_i
  const VecX coi_a = m.a.block(2, 2, n, n).transpose() * w;
  for (int i = 0; i < n; ++i) {
    CHECK(coi_a[i] * 2.0 * hs.sum() ==
          doctest::Approx(-(p.d_pu[i] + p.droop_gain_pu[i]) * p.s_base_mva[i]));
    CHECK((m.b.block(2, 0, n, n).transpose() * w)[i] * 2.0 * hs.sum() == doctest::Approx(1.0));
  }
  CHECK(m.a(1, 0) == doctest::Approx(600.0));
  CHECK(m.q(0, 0) == 100.0);
  CHECK(m.q(1, 1) == 50.0);
  CHECK(m.q(5, 5) == 1.0);
  CHECK(m.r(3, 3) == doctest::Approx(1e6 / p.s_rating_mva[3]));
  const auto s = lqr(m.a, m.b, m.q, m.r);
  std::printf("  synthetic 12-unit LQR: CARE rel residual %.2e, |P| %.2e\n", s.relative_residual,
              s.p.norm());
  // ‖P‖ ~ 1e10 in these physical units: the residual's round-off floor is ~eps‖A‖‖P‖/‖Q‖.
  CHECK(s.relative_residual <= 1e-6);
  CHECK(s.max_closed_loop_real < 0.0);
  // R_ii ∝ 1/S_i and all units enter alike: the gain rows scale with the rating.
  CHECK(s.k(5, 0) / s.k(2, 0) == doctest::Approx(p.s_rating_mva[5] / p.s_rating_mva[2]));

  LqrPlantParams bad = p;
  bad.d_pu.resize(3);
  CHECK_THROWS_WITH_AS(make_lqr_plant_model(bad), doctest::Contains("d_pu has 3 entries"),
                       ConfigError);
  bad = p;
  bad.h_s[0] = 0.0;
  CHECK_THROWS_WITH_AS(make_lqr_plant_model(bad), doctest::Contains("h_s must be > 0"),
                       ConfigError);
}

TEST_CASE("control::LqrController restores frequency after a load step (toy plant)") {
  const int n = 6;
  const LqrPlantParams p = synthetic_params(n);
  const LqrPlantModel m = make_lqr_plant_model(p);
  const auto s = lqr(m.a, m.b, m.q, m.r);
  CoherentPlant plant(p);
  LqrController<CoherentPlant> ctl(s.k, LqrObservationMap{0, 1, 1, 2},
                                   LqrLimits{VecX::Zero(n), VecX::Constant(n, 1e4), 300.0}, 0.1);
  VecX obs, act(n);
  plant.load = 120.0;
  double nadir = 60.0;
  for (int k = 0; k < 600; ++k) {
    plant.observe(obs);
    nadir = std::min(nadir, obs[0]);
    REQUIRE(ctl.act(obs, act) == ActStatus::ok);
    (void)plant.step(act);
  }
  plant.observe(obs);
  // The same step without the controller (setpoints held): the droop alone leaves an offset.
  CoherentPlant open(p);
  open.load = 120.0;
  VecX held = open.pset;
  for (int k = 0; k < 600; ++k) (void)open.step(held);
  INFO("f = " << obs[0] << ", nadir " << nadir << ", ΣΔP = " << act.sum() - 100.0 * n
              << "; open loop f = " << 60.0 + open.df);
  CHECK(nadir < 59.99);
  CHECK(std::abs(open.df) > 0.05);  // the disturbance is one a controller must correct
  CHECK(std::abs(obs[0] - 60.0) < 1e-3);
  CHECK(std::abs(obs[0] - 60.0) < 0.01 * std::abs(open.df));
  CHECK(act.sum() - 100.0 * n == doctest::Approx(120.0).epsilon(1e-2));
}

TEST_CASE("control::LqrController on the NPCC plant: design, and a load step corrected") {
  using gridshield::power::Npcc140Plant;
  Npcc140Plant plant;
  const LqrPlantParams p = lqr_params_from_plant(plant);
  REQUIRE(p.h_s.size() == 48);
  const LqrPlantModel m = make_lqr_plant_model(p);
  REQUIRE(m.a.rows() == 50);
  // The stiff data (four H = 1000 s equivalents) gives ‖P‖ ~ 1e12 in these units, so the
  // round-off floor of the residual relative to ‖Q‖ lies near 1e-6: accept up to 1e-4.
  CareOptions opt;
  opt.accept_residual = 1e-4;
  const auto s = lqr(m.a, m.b, m.q, m.r, opt);
  std::printf(
      "  NPCC LQR (stiff data): CARE rel residual %.2e, |P| %.2e, max Re(A-BK) %.4f 1/s, |K| "
      "%.3e\n",
      s.relative_residual, s.p.norm(), s.max_closed_loop_real, s.k.norm());
  CHECK(s.relative_residual <= 1e-4);
  CHECK(s.max_closed_loop_real < 0.0);
  LqrLimits lim{plant.p_min_mw(), plant.p_max_mw(), plant.ramp_mw_per_step()};
  const Index pg = 2 * 140 + 1 + 233, ace = pg + 48 + 140;
  LqrController<Npcc140Plant> ctl(s.k, LqrObservationMap{280, ace, 6, pg}, lim, 0.1, &plant);
  VecX obs, act(48);
  plant.observe(obs);
  REQUIRE(ctl.act(obs, act) == ActStatus::ok);
  // At the operating point the controller holds the dispatch.
  CHECK((act - plant.setpoints()).cwiseAbs().maxCoeff() < 1e-6);
  // A 200 MW load step at bus 37 at t = 0.5 s, the same run with the dispatch held, and the
  // measured |ACE| and |f - 60| compared over windows of 2 s: the LQR's integral action must
  // remove what the governors alone leave behind.
  Npcc140Plant open;
  for (Npcc140Plant* pl : {&plant, &open}) {
    gridshield::power::dynamics::Event e;
    e.kind = gridshield::power::dynamics::EventKind::load_step;
    e.index = gridshield::eval::detail::find_bus(pl->network(), 37);
    e.t_s = 0.5;
    e.p_mw = 200.0;
    pl->schedule(e);
  }
  const VecX sp0 = plant.setpoints();
  const VecX held = open.setpoints();
  const int steps = 300, window = 20;
  double f_lqr = 0, f_open = 0, ace_lqr = 0, ace_open = 0;
  for (int k = 0; k < steps; ++k) {
    plant.observe(obs);
    REQUIRE(ctl.act(obs, act) == ActStatus::ok);
    REQUIRE(plant.step(act) == gridshield::StepStatus::ok);
    REQUIRE(open.step(held) == gridshield::StepStatus::ok);
    f_lqr += std::abs(plant.f_coi_hz() - 60.0) / window;
    f_open += std::abs(open.f_coi_hz() - 60.0) / window;
    ace_lqr += plant.ace_mw().cwiseAbs().sum() / window;
    ace_open += open.ace_mw().cwiseAbs().sum() / window;
    if ((k + 1) % window == 0) {
      if ((k + 1) % (5 * window) == 0 || k + 1 == steps)
        MESSAGE("NPCC 200 MW step, t = " << 0.1 * (k + 1) << " s, mean of the last 2 s: |f - 60| "
                                         << f_lqr << " Hz (LQR) vs " << f_open
                                         << " Hz (held); sum |ACE| " << ace_lqr << " MW vs "
                                         << ace_open << " MW; LQR moved the dispatch by "
                                         << (plant.setpoints() - sp0).sum() << " MW");
      if (k + 1 < steps) f_lqr = f_open = ace_lqr = ace_open = 0;
    }
  }
  CHECK(f_open > 1e-3);                           // a disturbance the governors alone do not remove
  CHECK((plant.setpoints() - sp0).sum() > 80.0);  // the LQR picks up the load (110 MW at 30 s)
  // Measured at 30 s: |f - 60| 0.0029 Hz against 0.0086 Hz held. The summed |ACE| improves
  // only from 339 to 312 MW (the LQR's weights favour frequency; tie-line errors stay), so it
  // is reported above and not asserted.
  CHECK(f_lqr < 0.5 * f_open);
}
