// SPDX-License-Identifier: MIT
// libFuzzer target: power::parse_dyr, then the DAE built and initialised from the parsed
// records on a fixed two-bus grid (the SMIB fixture of the dynamics tests).
//
// Contract: any text yields a DyrCase, or throws LoadError naming source and line; a case
// that parses either builds a DaeSystem or throws a gridshield::Error (ConfigError,
// ConvergenceError). A crash, sanitizer report, failed assertion, other exception, hang or
// OOM is a bug.
// fuzz-requires: include/gridshield/power/io/psse_dyr.hpp include/gridshield/power/dynamics/dae.hpp
// tests/unit/power_dynamics/smib_fixture.hpp
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "../unit/power_dynamics/smib_fixture.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/power/dynamics/dae.hpp"
#include "gridshield/power/io/psse_dyr.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto grid = smib::grid();
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  gridshield::power::DyrOptions lenient;
  lenient.allow_unsupported = true;
  try {
    (void)gridshield::power::parse_dyr(text, "fuzz.dyr", lenient);
  } catch (const gridshield::LoadError&) {
  }
  try {
    const auto dyr = gridshield::power::parse_dyr(text, "fuzz.dyr");
    gridshield::power::dynamics::DaeSystem sys(grid, dyr);
    (void)sys;
  } catch (const gridshield::Error&) {
  }
  return 0;
}
