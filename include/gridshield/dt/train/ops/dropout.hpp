// SPDX-License-Identifier: MIT
// Training op: inverted dropout with a counter-based mask stream, forward and backward.
#pragma once

#include <cstdint>

#include "gridshield/core/types.hpp"

namespace gridshield::dt::train {

/// @brief splitmix64: the stateless mixer behind every random stream in training.
constexpr std::uint64_t splitmix64(std::uint64_t x) noexcept {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

/// @brief A small deterministic stream keyed by (seed, step, site, sequence).
///
/// Keying by the global sequence index (not by thread) makes every dropout mask independent of
/// how the batch is split over threads: only the order of the gradient reduction depends on the
/// thread count.
class MaskStream {
 public:
  MaskStream(std::uint64_t seed, std::uint64_t step, std::uint64_t site,
             std::uint64_t sequence) noexcept
      : state_(splitmix64(splitmix64(splitmix64(seed) ^ step) ^ (site << 20)) ^ sequence) {}
  /// Next 64 random bits.
  std::uint64_t next() noexcept {
    state_ += 0x9E3779B97F4A7C15ULL;
    std::uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }

 private:
  std::uint64_t state_;
};

/// @brief Fills keep (n) with 1 (kept, probability 1 − p) or 0 (dropped).
inline void dropout_mask(std::uint8_t* keep, Index n, double p, MaskStream& rng) noexcept {
  // Compare 24-bit uniforms so float and double training draw identical masks.
  const auto threshold = static_cast<std::uint32_t>(p * 16777216.0);
  Index i = 0;
  for (; i + 1 < n; i += 2) {  // two draws per 64-bit word
    const std::uint64_t r = rng.next();
    keep[i] = static_cast<std::uint32_t>(r >> 40) >= threshold ? 1 : 0;
    keep[i + 1] = static_cast<std::uint32_t>((r >> 8) & 0xFFFFFF) >= threshold ? 1 : 0;
  }
  if (i < n) keep[i] = static_cast<std::uint32_t>(rng.next() >> 40) >= threshold ? 1 : 0;
}

/// @brief out = in · keep / (1 − p) (torch.nn.Dropout in training mode). In-place is allowed.
/// @param[in] keep (n) mask from dropout_mask; p < 1.
template <class S>
void dropout_forward(S* out, const S* in, const std::uint8_t* keep, Index n, S p) noexcept {
  const S scale = S(1) / (S(1) - p);
  for (Index i = 0; i < n; ++i) out[i] = keep[i] ? in[i] * scale : S(0);
}

/// @brief Backward of dropout_forward: din += dout · keep / (1 − p) (ACCUMULATES).
template <class S>
void dropout_backward(S* din, const S* dout, const std::uint8_t* keep, Index n, S p) noexcept {
  const S scale = S(1) / (S(1) - p);
  for (Index i = 0; i < n; ++i)
    if (keep[i]) din[i] += dout[i] * scale;
}

}  // namespace gridshield::dt::train
