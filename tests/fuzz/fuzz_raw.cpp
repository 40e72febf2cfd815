// SPDX-License-Identifier: MIT
// libFuzzer target: power::parse_raw (PSS/E RAW v32/33) and power::make_network on its result.
//
// Contract: any text yields a RawCase (and a Network), or throws LoadError / ConfigError
// naming the source; a crash, sanitizer report, other exception, hang or OOM is a bug.
// fuzz-requires: include/gridshield/power/io/psse_raw.hpp include/gridshield/power/network.hpp
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "gridshield/core/error.hpp"
#include "gridshield/power/io/psse_raw.hpp"
#include "gridshield/power/network.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const auto rc = gridshield::power::parse_raw(text, "fuzz.raw");
    const auto net = gridshield::power::make_network(rc);
    (void)net;
  } catch (const gridshield::LoadError&) {
  } catch (const gridshield::ConfigError&) {
  }
  return 0;
}
