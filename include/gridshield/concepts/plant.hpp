// SPDX-License-Identifier: MIT
// The Plant concept: the system the shield controls, simulated or real.
#pragma once

#include <concepts>

#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"

namespace gridshield {

/// @brief A system the shield controls: the built-in NPCC plant, a user's model, or a real
/// process behind a driver.
///
/// A type `P` satisfies `Plant` if:
///  1. it names `P::Observation` and `P::Action`, Eigen column vectors (fixed or dynamic size);
///  2. `cp.observe(obs)` writes the current measurements into `obs` and is `noexcept`;
///  3. `p.step(action)` applies `action` for one control period, is `noexcept`, and returns a
///     `StepStatus` (a failed solve is a status, never an exception);
///  4. `cp.action_dim()` and `cp.observation_dim()` report the sizes, `noexcept`;
///  5. `cp.clamp_action(action)` clips an action in place to the plant's hard limits as they
///     stand now (capacity, and ramp relative to the last applied action), `noexcept`;
///     the shield applies it to every fallback action.
/// Semantic requirements (not checkable by the compiler, checked by tests): `observe`,
/// `clamp_action` and `step` do not throw; `observe` and `clamp_action` do not allocate;
/// `step` should not allocate after construction (a simulator documents where it does).
/// @see PolicyFor, VerifierFor, ShieldedController
template <class P>
concept Plant = requires(P& p, const P& cp, typename P::Observation& obs,
                         typename P::Action& act_mut, const typename P::Action& act) {
  typename P::Observation;
  typename P::Action;
  { cp.observe(obs) }
  noexcept;
  { p.step(act) }
  noexcept->std::same_as<StepStatus>;
  { cp.action_dim() }
  noexcept->std::convertible_to<Index>;
  { cp.observation_dim() }
  noexcept->std::convertible_to<Index>;
  { cp.clamp_action(act_mut) }
  noexcept;
};

}  // namespace gridshield
