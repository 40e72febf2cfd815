// SPDX-License-Identifier: MIT
// Monotonic nanosecond timestamps for the per-stage timings of a DecisionRecord.
#pragma once

#include <chrono>
#include <cstdint>

namespace gridshield {

/// @brief Nanoseconds from std::chrono::steady_clock (monotonic, not wall time).
/// @note noexcept, allocation-free: a vDSO call on Linux.
inline std::int64_t now_ns() noexcept {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace gridshield
