// SPDX-License-Identifier: MIT
// Tests of the telemetry faults and FaultyPlant on deterministic toy plants.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "gridshield/concepts/plant.hpp"
#include "gridshield/telemetry/faults.hpp"
#include "gridshield/telemetry/faulty_plant.hpp"
#include "toy_plants.hpp"

using namespace gridshield;
using namespace gridshield::telemetry;
using gridshield::test::CounterPlant;

static_assert(Plant<FaultyPlant<CounterPlant, Delay>>);
static_assert(Plant<FaultyPlant<CounterPlant&, Delay, GaussianNoise, Dropout, Stale, NanBurst>>);
static_assert(Plant<FaultyPlant<CounterPlant>>, "no faults: a transparent wrapper");

namespace {
// The step whose measurement channel 0 shows (CounterPlant encodes it).
double seen_step(const VecX& obs) {
  return obs[0];
}

template <class FP>
VecX observe(const FP& p) {
  VecX o(p.observation_dim());
  p.observe(o);
  return o;
}
const VecX kAction = VecX::Zero(2);
}  // namespace

TEST_CASE("telemetry::FaultyPlant without faults is transparent and forwards the Plant API") {
  CounterPlant inner(3);
  auto p = make_faulty(inner);
  for (int k = 0; k < 5; ++k) {
    CHECK(observe(p) == p.true_observation());
    CHECK(seen_step(observe(p)) == k);
    CHECK(p.step(kAction) == StepStatus::ok);
  }
  CHECK(inner.k_ == 5);  // bound by reference: the caller's plant moved
  CHECK(p.action_dim() == 2);
  CHECK(p.observation_dim() == 3);
  VecX a(2);
  a << 7.0, -7.0;
  p.clamp_action(a);
  CHECK(a[0] == 1.0);
  CHECK(a[1] == -1.0);
}

TEST_CASE("telemetry::Delay shows the measurement of step k - n, the first one until then") {
  for (Index n : {0, 1, 3, 7}) {
    CAPTURE(n);
    FaultyPlant<CounterPlant, Delay> p(CounterPlant(4), Delay(n));
    for (int k = 0; k < 20; ++k) {
      const VecX o = observe(p);
      CHECK(seen_step(o) == std::max<std::int64_t>(0, k - n));
      CHECK(o[3] == 3000.0 + std::max<std::int64_t>(0, k - n));  // every channel delayed alike
      CHECK(p.true_observation()[0] == k);
      (void)p.step(kAction);
    }
  }
}

TEST_CASE("telemetry::Delay on a channel range leaves the other channels current") {
  FaultyPlant<CounterPlant, Delay> p(CounterPlant(4), Delay(2, {1, 2}));
  for (int i = 0; i < 6; ++i) (void)p.step(kAction);
  const VecX o = observe(p);  // k = 6
  CHECK(o[0] == 6.0);
  CHECK(o[1] == 1004.0);
  CHECK(o[2] == 2004.0);
  CHECK(o[3] == 3006.0);
}

TEST_CASE("telemetry::GaussianNoise is reproducible from its seed and has the stated sigma") {
  const double sigma = 0.25;
  auto run = [&](std::uint64_t seed, int steps) {
    FaultyPlant<CounterPlant, GaussianNoise> p(CounterPlant(8), GaussianNoise(sigma, seed));
    std::vector<double> err;
    for (int k = 0; k < steps; ++k) {
      const VecX d = observe(p) - p.true_observation();
      for (Index i = 0; i < d.size(); ++i) err.push_back(d[i]);
      (void)p.step(kAction);
    }
    return err;
  };
  const auto a = run(42, 2500), b = run(42, 2500), c = run(43, 2500);
  CHECK(a == b);  // bit-identical
  CHECK(a != c);
  double mean = 0, sq = 0;
  for (double e : a) mean += e;
  mean /= static_cast<double>(a.size());
  for (double e : a) sq += (e - mean) * (e - mean);
  const double sd = std::sqrt(sq / static_cast<double>(a.size() - 1));
  // 20000 samples: the standard error of the mean is sigma/141, of the sd about sigma/200.
  CHECK(std::abs(mean) < 4.0 * sigma / std::sqrt(20000.0));
  CHECK(sd == doctest::Approx(sigma).epsilon(0.03));

  SUBCASE("refresh() restarts the same stream") {
    FaultyPlant<CounterPlant, GaussianNoise> p(CounterPlant(2), GaussianNoise(sigma, 5));
    const VecX first = observe(p) - p.true_observation();
    (void)p.step(kAction);
    p.inner().reset();
    p.refresh();
    CHECK((observe(p) - p.true_observation()) == first);
  }
  SUBCASE("a channel range keeps the other channels exact") {
    FaultyPlant<CounterPlant, GaussianNoise> p(CounterPlant(4), GaussianNoise(1.0, 1, {2, 1}));
    const VecX d = observe(p) - p.true_observation();
    CHECK(d[0] == 0.0);
    CHECK(d[1] == 0.0);
    CHECK(d[2] != 0.0);
    CHECK(d[3] == 0.0);
  }
}

TEST_CASE("telemetry::Dropout loses channels at the stated rate and holds or marks them") {
  SUBCASE("p = 0 is the identity, p = 1 holds the first measurement for ever") {
    FaultyPlant<CounterPlant, Dropout> none(CounterPlant(3), Dropout(0.0, 1));
    FaultyPlant<CounterPlant, Dropout> all(CounterPlant(3), Dropout(1.0, 1));
    for (int k = 0; k < 10; ++k) {
      CHECK(observe(none) == none.true_observation());
      CHECK(seen_step(observe(all)) == 0.0);
      (void)none.step(kAction);
      (void)all.step(kAction);
    }
  }
  SUBCASE("hold_last: a dropped value equals the last delivered one; the rate matches p") {
    const double p_drop = 0.3;
    FaultyPlant<CounterPlant, Dropout> p(CounterPlant(10), Dropout(p_drop, 9));
    VecX prev = observe(p);
    std::int64_t held = 0, total = 0;
    for (int k = 1; k <= 2000; ++k) {
      (void)p.step(kAction);
      const VecX o = observe(p);
      for (Index i = 0; i < o.size(); ++i) {
        const bool fresh = o[i] == p.true_observation()[i];
        CHECK((fresh || o[i] == prev[i]));
        held += fresh ? 0 : 1;
        ++total;
      }
      prev = o;
    }
    CHECK(held == p.fault<0>().dropped_total());
    const double rate = static_cast<double>(held) / static_cast<double>(total);
    // 20000 Bernoulli draws: sd of the rate is 0.0032.
    CHECK(rate == doctest::Approx(p_drop).epsilon(0.05));
  }
  SUBCASE("mark_nan: dropped channels read NaN") {
    FaultyPlant<CounterPlant, Dropout> p(CounterPlant(10), Dropout(0.5, 3, DropMode::mark_nan));
    std::int64_t nans = 0;
    for (int k = 0; k < 100; ++k) {
      if (k > 0) (void)p.step(kAction);
      const VecX o = observe(p);
      for (Index i = 0; i < o.size(); ++i) {
        if (std::isnan(o[i]))
          ++nans;
        else
          CHECK(o[i] == p.true_observation()[i]);
      }
    }
    CHECK(nans == p.fault<0>().dropped_total());
    CHECK(nans > 400);
    CHECK(nans < 600);
  }
}

TEST_CASE("telemetry::Stale freezes the channels from start for duration steps") {
  FaultyPlant<CounterPlant, Stale> p(CounterPlant(3), Stale(4, 5, {0, 2}));
  for (int k = 0; k < 15; ++k) {
    const VecX o = observe(p);
    const double expect = (k >= 4 && k < 9) ? 4.0 : static_cast<double>(k);
    CHECK(o[0] == expect);
    CHECK(o[1] == 1000.0 + expect);
    CHECK(o[2] == 2000.0 + k);  // outside the range: live
    (void)p.step(kAction);
  }
  FaultyPlant<CounterPlant, Stale> f(CounterPlant(2), Stale(2, Stale::forever));
  for (int k = 0; k < 50; ++k) (void)f.step(kAction);
  CHECK(seen_step(observe(f)) == 2.0);
}

TEST_CASE("telemetry::NanBurst corrupts exactly the burst steps, periodically if asked") {
  FaultyPlant<CounterPlant, NanBurst> p(CounterPlant(3), NanBurst(3, 2, 10, {1, 1}));
  for (int k = 0; k < 40; ++k) {
    const VecX o = observe(p);
    const bool burst = k >= 3 && (k - 3) % 10 < 2;
    CAPTURE(k);
    CHECK(std::isnan(o[1]) == burst);
    CHECK(o[0] == k);
    CHECK(o[2] == 2000.0 + k);
    (void)p.step(kAction);
  }
  FaultyPlant<CounterPlant, NanBurst> inf(
      CounterPlant(2), NanBurst(0, 1, 0, {}, std::numeric_limits<double>::infinity()));
  CHECK(std::isinf(observe(inf)[0]));
  (void)inf.step(kAction);
  CHECK(observe(inf).allFinite());
}

TEST_CASE("telemetry::FaultyPlant applies its faults left to right") {
  // Delay then corrupt: the NaN appears at step 5. Corrupt then delay: it arrives at step 7.
  FaultyPlant<CounterPlant, Delay, NanBurst> dn(CounterPlant(1), Delay(2), NanBurst(5, 1));
  FaultyPlant<CounterPlant, NanBurst, Delay> nd(CounterPlant(1), NanBurst(5, 1), Delay(2));
  for (int k = 0; k < 12; ++k) {
    CAPTURE(k);
    CHECK(std::isnan(observe(dn)[0]) == (k == 5));
    CHECK(std::isnan(observe(nd)[0]) == (k == 7));
    (void)dn.step(kAction);
    (void)nd.step(kAction);
  }
}

TEST_CASE("telemetry::FaultyPlant::observe is idempotent within a step") {
  FaultyPlant<CounterPlant, GaussianNoise, Dropout> p(CounterPlant(5), GaussianNoise(1.0, 2),
                                                      Dropout(0.5, 3));
  (void)p.step(kAction);
  const VecX a = observe(p), b = observe(p);
  CHECK(a == b);
  CHECK(p.step_index() == 1);
}

TEST_CASE("telemetry faults refuse bad parameters with a ConfigError naming the fault") {
  CHECK_THROWS_WITH_AS(Delay(-1),
                       "[gridshield.config_error] telemetry::Delay: steps must be >= 0, got -1",
                       ConfigError);
  CHECK_THROWS_AS(GaussianNoise(-1.0, 0), ConfigError);
  CHECK_THROWS_AS(GaussianNoise(std::numeric_limits<double>::quiet_NaN(), 0), ConfigError);
  CHECK_THROWS_AS(GaussianNoise(std::numeric_limits<double>::infinity(), 0), ConfigError);
  CHECK_THROWS_AS(Dropout(1.5, 0), ConfigError);
  CHECK_THROWS_AS(Dropout(std::numeric_limits<double>::quiet_NaN(), 0), ConfigError);
  CHECK_THROWS_AS(Stale(-1, 3), ConfigError);
  CHECK_THROWS_AS(Stale(0, 0), ConfigError);
  CHECK_THROWS_AS(NanBurst(0, 0), ConfigError);
  CHECK_THROWS_AS(NanBurst(0, 5, 3), ConfigError);
  using FP = FaultyPlant<CounterPlant, Delay>;
  CHECK_THROWS_WITH_AS(FP(CounterPlant(4), Delay(1, {3, 2})),
                       doctest::Contains("telemetry::delay: channel range [3, +2) does not fit an "
                                         "observation of 4 values"),
                       ConfigError);
  CHECK_THROWS_AS(FP(CounterPlant(4), Delay(1, {5, -1})), ConfigError);
  CHECK_NOTHROW(FP(CounterPlant(4), Delay(1, {4, -1})));  // an empty range at the end is fine
}
