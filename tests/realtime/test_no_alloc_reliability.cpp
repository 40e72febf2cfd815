// SPDX-License-Identifier: MIT
// No heap allocation in the telemetry fault pipeline, the observation guard and HoldingFallback.
#include <doctest/doctest.h>

#include <limits>

#include "gridshield/core/no_alloc.hpp"
#include "gridshield/telemetry/faulty_plant.hpp"
#include "gridshield/telemetry/holding_fallback.hpp"
#include "gridshield/telemetry/observation_guard.hpp"
#include "../unit/reliability/toy_plants.hpp"

GRIDSHIELD_DEFINE_COUNTING_NEW

using namespace gridshield;
using namespace gridshield::telemetry;

TEST_CASE("telemetry: FaultyPlant step/observe, GuardVerifier and HoldingFallback do not allocate") {
  using FP = FaultyPlant<test::ToyAreaPlant, Delay, GaussianNoise, Dropout, Stale, NanBurst>;
  FP plant(test::ToyAreaPlant{}, Delay(3), GaussianNoise(0.01, 1), Dropout(0.2, 2),
           Stale(200, 50), NanBurst(400, 20, 100));
  HoldingConfig cfg;
  cfg.guard.frozen_steps = 5;
  cfg.hold_steps = 10;
  GuardVerifier<FP> verifier(3, cfg.guard);
  HoldingFallback<FP, test::ToyIntegralFallback> fb(test::ToyIntegralFallback{}, 3, 2, cfg);
  ObservationGuard guard(3, cfg.guard);
  VecX obs(3), proposal(2), fa(2);
  int faulty = 0, held = 0;
  // Sanity check that the counter works in this binary, so a zero below means something.
  {
    NoAllocGuard probe;
    VecX* leak = new VecX(4);
    delete leak;
    REQUIRE(probe.count() >= 1);
  }
  {
    NoAllocGuard g;
    for (int k = 0; k < 1000; ++k) {
      plant.observe(obs);
      proposal.setConstant(k % 7 == 0 ? std::numeric_limits<double>::quiet_NaN() : 52.0);
      const Verdict d = verifier.check(plant, obs, proposal);
      const ActStatus s = fb.act(obs, fa);
      faulty += guard.update(obs).ok() ? 0 : 1;
      held += fb.mode() == HoldMode::holding ? 1 : 0;
      VecX& exec = (d.accepted() && proposal.allFinite() && s == ActStatus::ok) ? proposal : fa;
      plant.clamp_action(exec);
      (void)plant.step(exec);
      fb.on_applied(exec);
    }
    CHECK(g.count() == 0);
  }
  CHECK(faulty > 0);  // the faults were live during the measured loop
  CHECK(held > 0);
}
