// SPDX-License-Identifier: MIT
// Tests of verify::CvuErrorBands (docs/verifiers.md#load-bands): which bands a load range uses,
// that the combined model bounds every chosen band's e_k at every step size, the all-level model
// outside the bands, and the configuration errors.
#include <doctest/doctest.h>

#include <string>

#include "gridshield/verify/cvu_error_bands.hpp"

using gridshield::ConfigError;
using gridshield::Index;
using gridshield::VecX;
using namespace gridshield::verify;

namespace cvu_error_bands_test {

// one branch (two ends) and one bus: 3 elements
constexpr Index kBranches = 1, kBuses = 1;

CvuErrorModel model(double fc1, double fc2, double vc1, double vc2, VecX scale) {
  CvuErrorModel e{fc1, fc2, vc1, vc2, 1.5, 1.5, std::move(scale)};
  return e;
}

CvuErrorBands two_bands() {
  CvuErrorBands b;
  b.branches = kBranches;
  b.bands.push_back({0.8, 0.9, model(0.1, 0.0, 1e-4, 0.0, VecX::Constant(3, 0.5))});
  VecX s(3);
  s << 1.0, 0.2, 0.3;
  b.bands.push_back({1.0, 1.1, model(0.01, 1e-4, 1e-5, 1e-7, s)});
  return b;
}

/// e_k without the relative part: scale_k (c1 x + c2 x^2).
double part(const CvuErrorModel& e, Index k, double x) {
  return e.scale_of(k) * (k < 2 * kBranches ? e.flow_mw(x) : e.voltage_pu(x));
}

}  // namespace cvu_error_bands_test

using namespace cvu_error_bands_test;

TEST_CASE("CVU error bands: a range inside one band uses that band alone") {
  const CvuErrorBands b = two_bands();
  const CvuErrorModel all = model(1.0, 0.0, 1e-3, 0.0, VecX::Ones(3));
  const CvuErrorModel e = error_for_load(b, 1.02, 1.05, all);
  CHECK(e.flow_c1 == 0.01);
  CHECK(e.voltage_c2 == 1e-7);
  for (Index k = 0; k < 3; ++k) CHECK(e.scale[k] == b.bands[1].error.scale[k]);
}

TEST_CASE("CVU error bands: across two bands or in the gap, the result bounds both") {
  const CvuErrorBands b = two_bands();
  const CvuErrorModel all = model(1.0, 0.0, 1e-3, 0.0, VecX::Ones(3));
  for (const auto& r : {std::pair{0.85, 1.05}, std::pair{0.92, 0.98}}) {
    CAPTURE(r.first);
    const CvuErrorModel e = error_for_load(b, r.first, r.second, all);
    CHECK(e.flow_c1 == 0.1);
    CHECK(e.flow_c2 == 1e-4);
    for (const double x : {1.0, 10.0, 100.0, 1000.0, 3000.0})
      for (Index k = 0; k < 3; ++k)
        for (const auto& band : b.bands) {
          CAPTURE(x);
          CAPTURE(k);
          CHECK(part(e, k, x) >= part(band.error, k, x) * (1.0 - 1e-12));
        }
    // and no more than the larger band's scale: the combination does not inflate a_k
    CHECK(e.scale[0] <= 1.0);
  }
}

TEST_CASE("CVU error bands: outside the levels the bands span, the all-level model") {
  const CvuErrorBands b = two_bands();
  const CvuErrorModel all = model(1.0, 0.0, 1e-3, 0.0, VecX::Ones(3));
  for (const auto& r : {std::pair{0.7, 0.85}, std::pair{1.05, 1.2}, std::pair{1.3, 1.4}}) {
    CAPTURE(r.first);
    const CvuErrorModel e = error_for_load(b, r.first, r.second, all);
    CHECK(e.flow_c1 == 1.0);
    CHECK(e.scale.size() == 3);
  }
  CHECK(error_for_load(CvuErrorBands{}, 1.0, 1.0, all).flow_c1 == 1.0);
}

TEST_CASE("CVU error bands: configuration errors name the band and field") {
  CvuErrorBands b = two_bands();
  CHECK_NOTHROW(validate(b, kBranches, kBuses));
  CHECK_THROWS_AS(validate(b, 2, kBuses), ConfigError);
  CvuErrorBands overlap = two_bands();
  overlap.bands[1].level_lo = 0.85;
  CHECK_THROWS_WITH_AS(validate(overlap, kBranches, kBuses),
                       doctest::Contains("bands[1]: bands must be sorted"), ConfigError);
  CvuErrorBands bad_scale = two_bands();
  bad_scale.bands[0].error.scale = VecX::Ones(2);
  CHECK_THROWS_WITH_AS(validate(bad_scale, kBranches, kBuses),
                       doctest::Contains("bands[0].error.scale"), ConfigError);
  CvuErrorBands negative = two_bands();
  negative.bands[1].error.voltage_c1 = -1.0;
  CHECK_THROWS_WITH_AS(validate(negative, kBranches, kBuses), doctest::Contains("bands[1].error"),
                       ConfigError);
}
