// SPDX-License-Identifier: MIT
// data/reward.hpp: every term of the reward of docs/dataset.md#reward on hand-made observations,
// the hinge thresholds, the cost normalisation against the network's cost curves, the DtPolicy
// adapter.
#include <doctest/doctest.h>

#include <cmath>

#include "gridshield/data/reward.hpp"
#include "gridshield/npcc/plant.hpp"

using namespace gridshield;

namespace {
struct Fixture {
  power::Npcc140Plant plant{};
  data::RewardModel m = data::make_reward_model(plant.network(), plant.setpoints());
  VecX calm() const {  // f = 60 Hz, ACE 0, flows 0, V = 1: only the cost term remains
    VecX o = VecX::Zero(power::Npcc140Plant::kObservationDim);
    o.head(140).setOnes();
    o[280] = 60.0;
    return o;
  }
};
const Fixture& fx() {
  static const Fixture f;
  return f;
}
}  // namespace

TEST_CASE("reward: layout matches the observation of docs/observation.md#layout") {
  const auto& m = fx().m;
  CHECK(m.f_offset == 280);
  CHECK(m.branch_offset == 281);
  CHECK(m.ace_offset == 702);
  CHECK(m.n_area == 6);
  CHECK(m.f_nom_hz == 60.0);
  // the plant's own observation agrees with the offsets
  VecX o;
  fx().plant.observe(o);
  CHECK(o[m.f_offset] == doctest::Approx(fx().plant.f_coi_hz()));
  CHECK(o[m.ace_offset + 3] == doctest::Approx(fx().plant.ace_mw()[3]));
}

TEST_CASE("reward: base case has cost term 1 and no other term") {
  const auto& f = fx();
  const auto t = data::reward_terms(f.m, f.calm(), f.plant.setpoints());
  CHECK(t.freq == 0.0);
  CHECK(t.ace == 0.0);
  CHECK(t.psi == 0.0);
  CHECK(t.cost == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(t.reward == doctest::Approx(-0.1).epsilon(1e-12));
}

TEST_CASE("reward: frequency term in 10 mHz, sign-symmetric") {
  const auto& f = fx();
  VecX o = f.calm();
  o[280] = 60.03;
  auto t = data::reward_terms(f.m, o, f.plant.setpoints());
  CHECK(t.freq == doctest::Approx(3.0));
  CHECK(t.reward == doctest::Approx(-3.1));
  o[280] = 59.97;
  CHECK(data::reward_terms(f.m, o, f.plant.setpoints()).freq == doctest::Approx(3.0));
}

TEST_CASE("reward: ACE term sums |ACE_a| in 100 MW") {
  const auto& f = fx();
  VecX o = f.calm();
  o.segment(702, 6) << 50, -50, 25, -25, 0, 100;
  const auto t = data::reward_terms(f.m, o, f.plant.setpoints());
  CHECK(t.ace == doctest::Approx(2.5));
  CHECK(t.reward == doctest::Approx(-2.6));
}

TEST_CASE("reward: line-overload hinge on |P| above the rating, 100 MW units, weight 10") {
  const auto& f = fx();
  Index l = -1;
  for (Index k = 0; k < 233; ++k)
    if (f.m.rating_mw[k] > 0) {
      l = k;
      break;
    }
  REQUIRE(l >= 0);
  const double R = f.plant.network().branches[static_cast<std::size_t>(l)].rating_mw;
  VecX o = f.calm();
  o[281 + l] = R;  // exactly at the rating: no penalty
  CHECK(data::reward_terms(f.m, o, f.plant.setpoints()).psi == 0.0);
  o[281 + l] = R - 1.0;
  CHECK(data::reward_terms(f.m, o, f.plant.setpoints()).psi == 0.0);
  o[281 + l] = R + 50.0;
  auto t = data::reward_terms(f.m, o, f.plant.setpoints());
  CHECK(t.psi_line == doctest::Approx(0.5));
  CHECK(t.reward == doctest::Approx(-0.1 - 5.0));
  o[281 + l] = -(R + 50.0);  // reverse flow counts the same
  CHECK(data::reward_terms(f.m, o, f.plant.setpoints()).psi_line == doctest::Approx(0.5));
  // an unrated branch is never penalised
  data::RewardModel m2 = f.m;
  m2.line_limit_mw[l] = 0.0;
  o[281 + l] = 1e4;
  CHECK(data::reward_terms(m2, o, f.plant.setpoints()).psi == 0.0);
}

TEST_CASE("reward: voltage hinge beyond |V - 1| = 0.05, 0.01 p.u. units") {
  const auto& f = fx();
  VecX o = f.calm();
  o[7] = 1.05;
  o[8] = 0.95;
  o[9] = 1.0499;
  CHECK(data::reward_terms(f.m, o, f.plant.setpoints()).psi == doctest::Approx(0.0).epsilon(1e-12));
  o[7] = 1.07;  // 0.02 over
  o[8] = 0.93;  // 0.02 under
  const auto t = data::reward_terms(f.m, o, f.plant.setpoints());
  CHECK(t.psi_volt == doctest::Approx(4.0));
  CHECK(t.psi_line == 0.0);
  CHECK(t.reward == doctest::Approx(-0.1 - 40.0));
}

TEST_CASE("reward: cost term follows the network's quadratic cost curves") {
  const auto& f = fx();
  const VecX a0 = f.plant.setpoints();
  VecX a = a0;
  a[0] += 10.0;
  const auto& g = f.plant.network().generators[0];
  double c0 = 0;  // independent sum over the raw cost curves
  for (Index i = 0; i < 48; ++i) {
    const auto& gi = f.plant.network().generators[static_cast<std::size_t>(i)];
    c0 += gi.cost_alpha + gi.cost_beta * a0[i] + gi.cost_gamma * a0[i] * a0[i];
  }
  const double dc = g.cost_beta * 10.0 + g.cost_gamma * (2.0 * a0[0] * 10.0 + 100.0);
  CHECK(f.m.base_cost_per_h == doctest::Approx(c0));
  CHECK(data::reward_terms(f.m, f.calm(), a).cost == doctest::Approx((c0 + dc) / c0));
  // frequency dominates cost: 10 mHz weighs more than a 100 % cost change
  CHECK(f.m.w.lambda_f * 1.0 > f.m.w.lambda_c * 1.0);
}

TEST_CASE("reward: DtPolicy adapter and bad sizes") {
  const auto& f = fx();
  VecX o = f.calm();
  o[280] = 60.01;
  const VecX a = f.plant.setpoints();
  CHECK(data::reward_fn(o, a, const_cast<data::RewardModel*>(&f.m)) == data::reward(f.m, o, a));
  CHECK(std::isnan(data::reward(f.m, o.head(100), a)));
  CHECK(std::isnan(data::reward(f.m, o, a.head(3))));
  CHECK_THROWS_AS(data::make_reward_model(f.plant.network(), a.head(3)), ConfigError);
}

TEST_CASE("reward: tolerate_base_case removes the base case's own violations, not new ones") {
  const auto& f = fx();
  VecX base;
  f.plant.observe(base);
  data::RewardModel m = f.m;
  // The NPCC base case has buses outside 0.95-1.05 p.u.: Psi is positive before.
  const auto before = data::reward_terms(m, base, f.plant.setpoints());
  REQUIRE(before.psi_volt > 0.0);
  const Index raised = data::tolerate_base_case(m, base);
  CHECK(raised > 0);
  const auto after = data::reward_terms(m, base, f.plant.setpoints());
  CHECK(after.psi == 0.0);
  // A bus pushed 0.02 p.u. further from 1 than its base value is charged 0.02 / 0.01 = 2.
  Index worst = 0;
  for (Index b = 0; b < 140; ++b)
    if (std::abs(base[b] - 1.0) > std::abs(base[worst] - 1.0)) worst = b;
  VecX worse = base;
  worse[worst] += (base[worst] >= 1.0 ? 0.02 : -0.02);
  CHECK(data::reward_terms(m, worse, f.plant.setpoints()).psi_volt == doctest::Approx(2.0));
  // A bus inside the band that leaves it is charged as before (hinge at delta_v).
  Index inside = 0;
  while (std::abs(base[inside] - 1.0) > 0.04) ++inside;
  VecX out = base;
  out[inside] = 1.07;
  CHECK(data::reward_terms(m, out, f.plant.setpoints()).psi_volt == doctest::Approx(2.0));
  CHECK_THROWS_AS(data::tolerate_base_case(m, base.head(10)), ConfigError);
}
