// SPDX-License-Identifier: MIT
// The per-element rule of the certified CVU (verify::detail::cvu_element,
// docs/verifiers.md#certified-cvu) on hand-made numbers: the adverse change of a step is its
// predicted change towards the nearer band edge plus its certified error, at least 0; the budget
// holds the worst settled value to T past the value at which the element left N.
#include <doctest/doctest.h>

#include <limits>

#include "gridshield/verify/certified_cvu.hpp"

using namespace gridshield;

namespace certified_cvu_element_test {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A voltage above its normal band [0.95, 1.05], inside the emergency band [0.90, 1.10];
// materiality 1 mp.u., budget 5 mp.u., no measurement uncertainty, no error on the prediction
// itself unless given; the alternative's error equal to the step's.
verify::detail::CvuElementResult judge(double pred, double step, double ref, double e_step,
                                       double e_real = 0.0) {
  return verify::detail::cvu_element(pred, step, ref, 0.95, 1.05, 0.90, 1.10, e_real, e_step,
                                     /*e_alt=*/e_real, /*u=*/0.0, /*tau=*/1e-3, /*budget=*/5e-3,
                                     /*alt_outside_e=*/false);
}

TEST_CASE("certified CVU element: an improvement larger than its error is never refused") {
  // 1.060 p.u., the step lowers it by 3 mp.u. with an error of 2 mp.u. (> tau): it cannot worsen
  const auto r = judge(1.060, -3e-3, 1.058, 2e-3);
  CHECK(r.failed == verify::CvuTest::none);
  CHECK(r.outside);
}

TEST_CASE("certified CVU element: an improvement smaller than its error counts the rest") {
  // lowers it by 0.5 mp.u. with an error of 1.2 mp.u.: it may raise it by 0.7 mp.u. <= tau
  CHECK(judge(1.060, -0.5e-3, 1.058, 1.2e-3).failed == verify::CvuTest::none);
  // with an error of 1.6 mp.u.: it may raise it by 1.1 > tau
  const auto m = judge(1.060, -0.5e-3, 1.058, 1.6e-3);
  CHECK(m.failed == verify::CvuTest::materiality);
  CHECK(m.margin == doctest::Approx(1e-3 - 1.1e-3).epsilon(1e-9));
}

TEST_CASE("certified CVU element: the budget judges the settled value against where it left N") {
  // left N at 1.052; predicted 1.056 with an error of 0.5 mp.u.: 4.5 mp.u. past, within 5
  const auto a = judge(1.056, 0.2e-3, 1.052, 0.1e-3, 0.5e-3);
  CHECK(a.failed == verify::CvuTest::none);
  CHECK(a.worsened == doctest::Approx(4.5e-3).epsilon(1e-9));
  // predicted 1.057 (+0.2 this step): 5.5 mp.u. past, and holding (1.0568 + 0.5) is 5.3 past too,
  // so rejecting would not keep the budget: judged by the step alone, which is within tau
  CHECK(judge(1.057, 0.2e-3, 1.052, 0.1e-3, 0.5e-3).failed == verify::CvuTest::none);
  // predicted 1.057 with this step adding 0.8: holding settles at 1.0562 + 0.5 = 4.7 past, in
  // the budget, so the proposal (5.5 past) is refused
  const auto b = judge(1.057, 0.8e-3, 1.052, 0.1e-3, 0.5e-3);
  CHECK(b.failed == verify::CvuTest::budget);
  CHECK(b.margin == doctest::Approx(5e-3 - 5.5e-3).epsilon(1e-9));
  // an element inside N now (no reference) is judged against the band edge: 1.0544 + 0.5 past
  // 1.05 is 4.9 mp.u., inside
  CHECK(judge(1.0544, 0.9e-3, kNaN, 0.0, 0.5e-3).failed == verify::CvuTest::none);
  CHECK(judge(1.0546, 0.9e-3, kNaN, 0.0, 0.5e-3).failed == verify::CvuTest::budget);
}

TEST_CASE("certified CVU element: a low voltage worsens downwards") {
  // 0.94 p.u. raised by 0.8 mp.u. with an error of 0.3: it cannot fall
  const auto low = verify::detail::cvu_element(0.94, 0.8e-3, 0.942, 0.95, 1.05, 0.90, 1.10, 0.0,
                                               0.3e-3, 0.0, 0.0, 1e-3, 5e-3, false);
  CHECK(low.failed == verify::CvuTest::none);
  CHECK(low.worsened == doctest::Approx(2e-3).epsilon(1e-9));  // 0.942 − 0.940
  // lowered by 1.2 mp.u.: materiality
  const auto fall = verify::detail::cvu_element(0.94, -1.2e-3, 0.942, 0.95, 1.05, 0.90, 1.10, 0.0,
                                                0.0, 0.0, 0.0, 1e-3, 5e-3, false);
  CHECK(fall.failed == verify::CvuTest::materiality);
}

}  // namespace certified_cvu_element_test
