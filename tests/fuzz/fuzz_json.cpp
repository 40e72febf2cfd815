// SPDX-License-Identifier: MIT
// libFuzzer target: the library's JSON readers: dt::Config::from_json (the DT config held in
// safetensors __metadata__) and gridshield::from_json for a DecisionRecord (audit-log lines).
//
// Contract: any text yields a validated value or throws LoadError / ConfigError; an accepted
// config survives to_json() -> from_json() unchanged; a crash, a sanitizer report (UBSan
// includes float-to-int overflow), another exception type, a hang or OOM is a bug.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "gridshield/core/error.hpp"
#include "gridshield/dt/config.hpp"
#include "gridshield/shield/audit_log.hpp"
#include "gridshield/shield/decision_record.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto c = gridshield::dt::Config::from_json(text, "fuzz.json");
    // A config that was accepted must round-trip exactly through the library's own writer.
    const auto again = gridshield::dt::Config::from_json(c.to_json(), "roundtrip");
    if (again.to_json() != c.to_json()) std::abort();
  } catch (const gridshield::LoadError&) {
  } catch (const gridshield::ConfigError&) {
  }
  // The audit log's reader takes an already parsed JSON value (one log line).
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {
    return 0;
  }
  try {
    gridshield::DecisionRecord<Eigen::VectorXd, 2> r(3);
    gridshield::from_json(j, r);
  } catch (const gridshield::LoadError&) {
  }
  return 0;
}
