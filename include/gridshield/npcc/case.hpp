// SPDX-License-Identifier: MIT
// The built-in NPCC 140-bus case: embedded RAW/DYR text and the ready-to-use Network.
#pragma once

#include <string>
#include <string_view>

#include "gridshield/npcc/data/npcc140_dyr.hpp"
#include "gridshield/npcc/data/npcc140_raw.hpp"
#include "gridshield/npcc/rules.hpp"
#include "gridshield/power/io/psse_raw.hpp"
#include "gridshield/power/network.hpp"

namespace gridshield::power {

/// Source name the embedded case reports in Network::source and in error messages.
inline constexpr std::string_view kNpcc140SourceName = "embedded:models/npcc140/npcc.raw";

/// @brief The embedded npcc.raw text (identical to models/npcc140/npcc.raw).
constexpr std::string_view npcc140_raw_text() noexcept {
  return data::kNpcc140Raw;
}

/// @brief The embedded npcc_full.dyr text (identical to models/npcc140/npcc_full.dyr).
constexpr std::string_view npcc140_dyr_text() noexcept {
  return data::kNpcc140Dyr;
}

/// @brief The embedded raw records (parse_raw of npcc140_raw_text()).
inline RawCase npcc140_raw_case() {
  return parse_raw(npcc140_raw_text(), std::string(kNpcc140SourceName));
}

/// @brief The NPCC 140-bus network with the §2 rules applied (ratings, Pmax, Pmin, costs).
///
/// 140 buses, 206 lines + 27 transformers = 233 branches, 48 generators, 6 areas. Built once
/// (thread-safe static) and returned by copy, so callers may own and modify their copy.
/// @throws ConvergenceError only if the embedded data were broken (the rules need a base case)
inline Network npcc140_network() {
  static const Network net = npcc140::apply_rules(make_network(npcc140_raw_case()));
  return net;
}

/// @brief Any raw file with the NPCC rules applied (e.g. a modified copy of the case).
inline Network npcc140_network_from_file(const std::string& raw_path,
                                         const RawReadOptions& opts = {}) {
  return npcc140::apply_rules(make_network(read_raw(raw_path, opts)));
}

}  // namespace gridshield::power
