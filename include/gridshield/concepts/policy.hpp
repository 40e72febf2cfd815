// SPDX-License-Identifier: MIT
// The PolicyFor and FallbackFor concepts: who proposes an action for a plant.
#pragma once

#include <concepts>

#include "gridshield/concepts/plant.hpp"
#include "gridshield/core/status.hpp"

namespace gridshield {

/// @brief A policy usable with plant `P`: proposes an action from an observation.
///
/// A type `Pi` satisfies `PolicyFor<Pi, P>` if:
///  1. `P` satisfies `Plant`;
///  2. `pi.act(obs, out)` writes a proposed action into `out` (already sized to
///     `action_dim()`), is `noexcept`, and returns an `ActStatus`;
///  3. `pi.reset()` returns the policy to its initial state (start of an episode), `noexcept`.
/// Optional hook, called by the shield when present:
///  4. `pi.on_applied(action)` (`noexcept`) is told the action the plant actually received
///     after the shield's decision, so a policy that conditions on its own history (the
///     Decision Transformer) sees the executed action, not its rejected proposal.
/// Semantic requirements: `act` neither allocates nor throws after construction; a policy
/// that cannot produce a finite action returns a non-OK status instead of NaN.
template <class Pi, class P>
concept PolicyFor = Plant<P> &&
    requires(Pi& pi, const typename P::Observation& obs, typename P::Action& out) {
  { pi.act(obs, out) }
  noexcept->std::same_as<ActStatus>;
  { pi.reset() }
  noexcept;
};

namespace detail {
template <class F>
concept DeclaresFallback = requires {
  { F::is_fallback } -> std::convertible_to<bool>;
}
&&static_cast<bool>(F::is_fallback);
}  // namespace detail

/// @brief The deterministic controller that acts when a verifier rejects.
///
/// A type `F` satisfies `FallbackFor<F, P>` if:
///  1. it satisfies `PolicyFor<F, P>`;
///  2. it opts in with `static constexpr bool is_fallback = true`, a promise that `act` is
///     deterministic (same state and observation, same action) and needs no verification.
/// The shield calls the fallback's `act` on every step, so that its internal state (PID
/// integrators) tracks the plant and a hand-over is bumpless; its output is used only when
/// the policy's proposal is rejected, and it is always clipped with `Plant::clamp_action`.
template <class F, class P>
concept FallbackFor = PolicyFor<F, P> && detail::DeclaresFallback<F>;

}  // namespace gridshield
