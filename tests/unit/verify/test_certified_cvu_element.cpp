// SPDX-License-Identifier: MIT
// The per-element rule of the certified CVU (verify::detail::cvu_element,
// docs/verifiers.md#certified-cvu) on hand-made numbers: the adverse change of a step is its
// predicted change towards the nearer band edge plus its certified error, at least 0.
#include <doctest/doctest.h>

#include <limits>

#include "gridshield/verify/certified_cvu.hpp"

using namespace gridshield;

namespace certified_cvu_element_test {

// A voltage above its normal band [0.95, 1.05], inside the emergency band [0.90, 1.10];
// materiality 1 mp.u., budget 5 mp.u., no measurement uncertainty.
verify::detail::CvuElementResult judge(double pred, double step, double spent, double e_step) {
  return verify::detail::cvu_element(pred, step, spent, 0.95, 1.05, 0.90, 1.10, /*e_real=*/0.0,
                                     e_step, /*u=*/0.0, /*tau=*/1e-3, /*budget=*/5e-3,
                                     /*alt_outside_e=*/false);
}

}  // namespace certified_cvu_element_test

using namespace certified_cvu_element_test;

TEST_CASE("certified CVU element: an improvement larger than its error is never refused") {
  // 1.060 p.u., the step lowers it by 3 mp.u. with an error of 2 mp.u. (> tau): it cannot worsen
  const auto r = judge(1.060, -3e-3, 0.0, 2e-3);
  CHECK(r.failed == verify::CvuTest::none);
  CHECK(r.outside);
  CHECK(r.charge == 0.0);
}

TEST_CASE("certified CVU element: an improvement smaller than its error counts the rest") {
  // lowers it by 0.5 mp.u. with an error of 1.2 mp.u.: it may raise it by 0.7 mp.u.
  const auto r = judge(1.060, -0.5e-3, 0.0, 1.2e-3);
  CHECK(r.failed == verify::CvuTest::none);
  CHECK(r.charge == doctest::Approx(0.7e-3).epsilon(1e-12));
  // the same with 4.5 mp.u. of the budget spent: 0.7 more does not fit
  const auto b = judge(1.060, -0.5e-3, 4.5e-3, 1.2e-3);
  CHECK(b.failed == verify::CvuTest::budget);
  CHECK(b.margin == doctest::Approx(5e-3 - 4.5e-3 - 0.7e-3).epsilon(1e-9));
  // lowers it by 0.5 mp.u. with an error of 1.6 mp.u.: it may raise it by 1.1 > tau
  const auto m = judge(1.060, -0.5e-3, 0.0, 1.6e-3);
  CHECK(m.failed == verify::CvuTest::materiality);
  CHECK(m.margin == doctest::Approx(1e-3 - 1.1e-3).epsilon(1e-9));
}

TEST_CASE("certified CVU element: a worsening step is charged its change plus its error") {
  const auto r = judge(1.060, 0.4e-3, 0.0, 0.3e-3);
  CHECK(r.failed == verify::CvuTest::none);
  CHECK(r.charge == doctest::Approx(0.7e-3).epsilon(1e-12));
  const auto m = judge(1.060, 0.8e-3, 0.0, 0.3e-3);
  CHECK(m.failed == verify::CvuTest::materiality);
  // a low voltage: "towards the nearer band edge" is downwards
  const auto low = verify::detail::cvu_element(0.94, 0.8e-3, 0.0, 0.95, 1.05, 0.90, 1.10, 0.0,
                                               0.3e-3, 0.0, 1e-3, 5e-3, false);
  CHECK(low.failed == verify::CvuTest::none);
  CHECK(low.charge == 0.0);  // raised by 0.8 with an error of 0.3: it cannot fall
  // a step that adds nothing (the alternative itself: no change, no error) charges nothing even
  // with the budget spent
  const auto same = judge(1.060, 0.0, 9e-3, 0.0);
  CHECK(same.failed == verify::CvuTest::none);
  CHECK(same.charge == 0.0);
}
