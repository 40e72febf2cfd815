// SPDX-License-Identifier: MIT
// Scheduled disturbance events of the time-domain simulation.
//
// An event takes effect at the first integration-step boundary at or after its time t_s (the
// step grid of the plant, k h); the network reduction is rebuilt, the algebraic variables are
// re-solved at the unchanged differential states, and the trapezoidal rule restarts from the
// post-event derivatives. Applying an event may allocate (it rebuilds the reduced network);
// stepping between events does not.
#pragma once

#include <cstdint>

#include "gridshield/core/types.hpp"

namespace gridshield::power::dynamics {

/// What an event does.
enum class EventKind : std::uint8_t {
  load_step,      ///< add (p_mw, q_mvar) of load at bus `index`, split by the load model
  branch_trip,    ///< take branch `index` out of service
  branch_close,   ///< put branch `index` back in service (reclose)
  unit_trip,      ///< take unit `index` (generator order) out of service
  inertia_scale,  ///< multiply every unit's inertia by `value` (relative to its base)
  damping_scale,  ///< multiply every unit's damping by `value` (relative to its base)
};

/// One scheduled event.
struct Event {
  double t_s = 0.0;  ///< simulation time, s
  EventKind kind = EventKind::load_step;
  Index index = 0;      ///< bus, branch or unit index (0-based, as in the Network)
  double p_mw = 0.0;    ///< load step active part (MW, consumption positive)
  double q_mvar = 0.0;  ///< load step reactive part (Mvar)
  double value = 1.0;   ///< scale factor of inertia/damping events
  bool done = false;    ///< set once applied
};

}  // namespace gridshield::power::dynamics
