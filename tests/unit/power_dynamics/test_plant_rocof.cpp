// SPDX-License-Identifier: MIT
// Npcc140Plant::rocof_hz_per_s: zero on a flat start, and right after a load step the inertial
// response of the swing equation, dΔf/dt = −ΔP f0 / (2 Σ H_i MBASE_i), before governors act.
#include <doctest/doctest.h>

#include <cmath>

#include "gridshield/npcc/plant.hpp"

using namespace gridshield;

TEST_CASE("Npcc140Plant reports the measured ROCOF: flat start, and the inertial response") {
  power::Npcc140Plant plant;
  CHECK(plant.rocof_hz_per_s() == 0.0);
  REQUIRE(plant.step(plant.setpoints()) == StepStatus::ok);
  CHECK(std::abs(plant.rocof_hz_per_s()) < 1e-6);
  const double f_before = plant.f_coi_hz();
  power::dynamics::Event e;
  e.t_s = plant.time_s();
  e.kind = power::dynamics::EventKind::load_step;
  e.index = 60;
  e.p_mw = 500.0;
  plant.schedule(e);
  double hm = 0.0;
  for (const auto& u : plant.dae().units()) hm += u.h_s * u.mbase_mva;
  REQUIRE(plant.advance_one_step() == StepStatus::ok);  // one integration step, h = 1/60 s
  const double expected = -500.0 * 60.0 / (2.0 * hm);
  CHECK(plant.rocof_hz_per_s() ==
        doctest::Approx((plant.f_coi_hz() - f_before) / plant.h_s()).epsilon(1e-9));
  CHECK(plant.rocof_hz_per_s() < 0.0);
  // the load is an admittance: 500 MW at the bus voltage after the step, not exactly 500 MW
  CHECK(plant.rocof_hz_per_s() == doctest::Approx(expected).epsilon(0.25));
}
