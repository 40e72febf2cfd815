// SPDX-License-Identifier: MIT
// libFuzzer target: the JSON paths of the library, dt::Config::from_json (the DT config held
// in safetensors __metadata__) and the config's JSON round trip.
//
// Contract: any text yields a validated Config, or throws LoadError / ConfigError; a parsed
// config survives to_json() -> from_json() unchanged.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "gridshield/core/error.hpp"
#include "gridshield/dt/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  gridshield::dt::Config c;
  try {
    c = gridshield::dt::Config::from_json(text, "fuzz.json");
  } catch (const gridshield::LoadError&) {
    return 0;
  } catch (const gridshield::ConfigError&) {
    return 0;
  }
  // A config that was accepted must round-trip exactly through the library's own writer.
  const auto again = gridshield::dt::Config::from_json(c.to_json(), "roundtrip");
  if (again.to_json() != c.to_json()) std::abort();
  return 0;
}
