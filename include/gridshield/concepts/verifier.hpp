// SPDX-License-Identifier: MIT
// The VerifierFor concept: one stage of the shield's screening chain.
#pragma once

#include <concepts>

#include "gridshield/concepts/plant.hpp"
#include "gridshield/core/status.hpp"

namespace gridshield {

/// @brief One stage of the screening chain for plant `P`.
///
/// A type `V` satisfies `VerifierFor<V, P>` if:
///  1. `P` satisfies `Plant`;
///  2. `v.check(plant, obs, action)` inspects the proposed `action` given the plant and the
///     observation the proposal was made from, may repair `action` in place (then returns a
///     `Verdict` of kind `repair`), and returns a `Verdict`; it is `noexcept`;
///  3. `V::name` is a `static constexpr` string naming the stage in records and logs
///     (e.g. "cvu").
/// Semantic requirements: `check` neither allocates nor throws after construction; a repair
/// leaves an action that the same verifier would pass; a verifier that rejects leaves
/// `action` as it found it or repaired, never with non-finite entries.
template <class V, class P>
concept VerifierFor = Plant<P> &&
    requires(V& v, const P& plant, const typename P::Observation& obs, typename P::Action& action) {
  { v.check(plant, obs, action) }
  noexcept->std::same_as<Verdict>;
  { V::name } -> std::convertible_to<const char*>;
};

}  // namespace gridshield
