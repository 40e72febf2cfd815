// SPDX-License-Identifier: MIT
// Regression tests for the defects the fuzz targets found (tests/fuzz/), one case per finding.
#include <doctest/doctest.h>

#include <cstdint>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "gridshield/core/error.hpp"
#include "gridshield/shield/audit_log.hpp"
#include "gridshield/shield/decision_record.hpp"

using Record = gridshield::DecisionRecord<Eigen::VectorXd, 2>;

namespace {
nlohmann::json valid_record_json() {
  Record r(3);
  r.step = 12;
  r.stages_run = 2;
  return r;  // via the library's to_json
}
}  // namespace

TEST_CASE("from_json(DecisionRecord) refuses a float in an integer field (fuzz_json finding)") {
  // Found by fuzz_json (UBSan): "step": 1e300 reached nlohmann's get<int64_t>, a float-to-int
  // conversion out of range, which is undefined behaviour. Now every integer field is
  // checked first and the error names it.
  Record r(3);
  auto j = valid_record_json();
  REQUIRE_NOTHROW(gridshield::from_json(j, r));
  CHECK(r.step == 12);
  for (const char* field :
       {"step", "start_ns", "fallback_reason_code", "rejecting_stage", "stages_run"}) {
    CAPTURE(field);
    for (double bad : {1e300, -1e300, 1.5}) {
      j = valid_record_json();
      j[field] = bad;
      CHECK_THROWS_WITH_AS(gridshield::from_json(j, r),
                           ("[gridshield.load_error] decision record: field '" +
                            std::string(field) + "' is not an integer")
                               .c_str(),
                           gridshield::LoadError);
    }
  }
  j = valid_record_json();
  j["stages"][1]["ns"] = 1e300;
  CHECK_THROWS_WITH_AS(gridshield::from_json(j, r),
                       "[gridshield.load_error] decision record: field 'ns' is not an integer",
                       gridshield::LoadError);
  j = valid_record_json();
  j["ns"]["total"] = -1e300;
  CHECK_THROWS_AS(gridshield::from_json(j, r), gridshield::LoadError);
}
