// SPDX-License-Identifier: MIT
// The modal screen (stage 3, docs/verifiers.md#modal) of the NPCC plant allocates nothing per
// check, in both forms, nor per sample (a step an earlier stage refused), on its own and as the
// third stage of a shield.
#include <doctest/doctest.h>

#include <random>

#include "gridshield/core/no_alloc.hpp"
#include "gridshield/npcc/modal_screen_builder.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/shield/shielded_controller.hpp"

GRIDSHIELD_DEFINE_COUNTING_NEW

using namespace gridshield;

TEST_CASE("verify::ModalScreen::check on NPCC allocates nothing") {
  power::Npcc140Plant plant;
  control::PidAgc fb = npcc::make_fallback(plant);
  verify::ModalScreen modal = npcc::make_modal_screen(plant, fb);
  Eigen::VectorXd obs(708), a(48), cf(48);
  plant.observe(obs);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> nd(0.0, 50.0);
  for (Index k = 0; k < 6; ++k) obs[power::Npcc140Plant::kLayout.ace + k] = nd(rng);
  cf = plant.setpoints();
  long long during = 0;
  int rejects = 0;
  for (int k = 0; k < 100; ++k) {
    for (Index i = 0; i < 48; ++i) a[i] = cf[i] + 0.01 * nd(rng);
    obs[power::Npcc140Plant::kLayout.ace + k % 6] = nd(rng);
    NoAllocGuard guard;
    const Verdict v1 = modal.check(plant, obs, a, cf);
    const Verdict v2 = modal.check(plant, obs, a);
    modal.sample(plant, obs, a, cf);  // what the shield calls when an earlier stage refused
    during += guard.count();
    rejects += (v1.accepted() ? 0 : 1) + (v2.accepted() ? 0 : 1);
  }
  CHECK(during == 0);
  MESSAGE("rejects " << rejects);
}

namespace {
/// Runs `warm` shield steps on the plant, then `timed` more under a NoAllocGuard, calling
/// `after(record)` after each timed step; returns the allocations counted during those steps.
template <class Shield, class After>
long long timed_shield_steps(power::Npcc140Plant& plant, Shield& shield, int warm, int timed,
                             After&& after) {
  Eigen::VectorXd obs(708), act(48);
  for (int k = 0; k < warm; ++k) {
    plant.observe(obs);
    (void)shield.step(obs, act);
    REQUIRE(plant.step(act) == StepStatus::ok);
  }
  long long during = 0;
  for (int k = 0; k < timed; ++k) {
    plant.observe(obs);
    {
      NoAllocGuard guard;
      (void)shield.step(obs, act);
      during += guard.count();
    }
    after(shield.record());
    REQUIRE(plant.step(act) == StepStatus::ok);
  }
  return during;
}
}  // namespace

TEST_CASE(
    "ShieldedController<..., CertifiedCvu, CounterfactualTwin, ModalScreen>::step "
    "allocates nothing") {
  power::Npcc140Plant plant;
  control::PidAgc fb = npcc::make_fallback(plant);
  ShieldedController<power::Npcc140Plant, control::PidAgc, control::PidAgc, verify::CertifiedCvu,
                     verify::CounterfactualTwin, verify::ModalScreen>
      shield(plant, fb, fb, npcc::make_certified_cvu(plant), npcc::make_counterfactual_twin(plant),
             npcc::make_modal_screen(plant, fb));
  const long long during =
      timed_shield_steps(plant, shield, 5, 20, [](const auto& r) { CHECK(r.stages_run == 3); });
  CHECK(during == 0);
}

namespace {
/// Proposes the setpoints in force with 400 MW moved from unit 1 to unit 0 on every other step:
/// the CVU refuses such steps, so the shield shows them to stage 3 through `sample`.
struct SwingPolicy {
  const power::Npcc140Plant* plant;
  int k = 0;
  static constexpr const char* name = "swing";
  ActStatus act(const VecX&, VecX& out) noexcept {
    out = plant->setpoints();
    if (k++ % 2 == 0) {
      out[0] += 400.0;
      out[1] -= 400.0;
    }
    return ActStatus::ok;
  }
  void reset() noexcept { k = 0; }
};
}  // namespace

TEST_CASE(
    "A shield's steps that stage 3 only samples (an earlier stage refused) allocate nothing") {
  power::Npcc140Plant plant;
  control::PidAgc fb = npcc::make_fallback(plant);
  ShieldedController<power::Npcc140Plant, SwingPolicy, control::PidAgc, verify::CertifiedCvu,
                     verify::CounterfactualTwin, verify::ModalScreen>
      shield(plant, SwingPolicy{&plant}, fb, npcc::make_certified_cvu(plant),
             npcc::make_counterfactual_twin(plant), npcc::make_modal_screen(plant, fb));
  int unreached = 0;
  const long long during = timed_shield_steps(plant, shield, 4, 20, [&](const auto& r) {
    if (r.stages_run < 3) ++unreached;
  });
  MESSAGE("steps on which stage 3 was only sampled: " << unreached << " of 20");
  CHECK(unreached >= 5);  // the path under test was taken
  CHECK(during == 0);
}
