// SPDX-License-Identifier: MIT
// Helpers on a power::Network shared by the tests of this folder: the branches between two buses.
#pragma once

#include <cstddef>
#include <vector>

#include "gridshield/core/types.hpp"
#include "gridshield/power/network.hpp"

namespace network_fixture {

/// Every branch between RAW buses a and b (either direction), branch indices.
inline std::vector<gridshield::Index> branches_between(const gridshield::power::Network& net, int a,
                                                       int b) {
  std::vector<gridshield::Index> out;
  for (std::size_t k = 0; k < net.branches.size(); ++k) {
    const int f = net.buses[static_cast<std::size_t>(net.branches[k].from)].number;
    const int t = net.buses[static_cast<std::size_t>(net.branches[k].to)].number;
    if ((f == a && t == b) || (f == b && t == a)) out.push_back(static_cast<gridshield::Index>(k));
  }
  return out;
}

}  // namespace network_fixture
