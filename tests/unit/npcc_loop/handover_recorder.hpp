// SPDX-License-Identifier: MIT
// Test support: records the action a shield hands to the NPCC plant (after its verifier chain,
// before the plant's own clamp), so limits are checked on the shield and not on the plant.
#pragma once

#include <algorithm>
#include <cmath>

#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/npcc/plant.hpp"

namespace gridshield::testing {

/// @brief A PolicyFor<Npcc140Plant> that forwards to `shield` and keeps, per step, the
/// setpoints in force, the policy's raw proposal and the action the shield returned.
template <class Shield>
struct HandoverRecorder {
  Shield& shield;
  const power::Npcc140Plant& plant;
  MatX in_force, proposed, handed;  // steps x units, MW
  int rows = 0;

  HandoverRecorder(Shield& s, const power::Npcc140Plant& p, int max_steps)
      : shield(s),
        plant(p),
        in_force(MatX::Zero(max_steps, p.action_dim())),
        proposed(MatX::Zero(max_steps, p.action_dim())),
        handed(MatX::Zero(max_steps, p.action_dim())) {}

  ActStatus act(const VecX& obs, VecX& out) noexcept {
    const ActStatus st = shield.act(obs, out);
    if (rows < handed.rows() && out.size() == handed.cols()) {
      in_force.row(rows) = plant.setpoints().transpose();
      proposed.row(rows) = shield.record().proposal.transpose();
      handed.row(rows) = out.transpose();
      ++rows;
    }
    return st;
  }
  void reset() noexcept {
    shield.reset();
    rows = 0;
  }
  const auto& record() const noexcept { return shield.record(); }
};

/// Per-step limit violations of a recorded episode: capacity and ramp of the action the
/// shield handed over, and how often the raw proposal itself was outside either limit.
struct HandoverViolations {
  long long capacity = 0, ramp = 0;  // handed actions (must be 0)
  long long proposed_outside = 0;    // raw proposals outside capacity or ramp
};

template <class Recorder>
HandoverViolations handover_violations(const Recorder& r, double tol_mw = 1e-9) {
  HandoverViolations v;
  const VecX& lo = r.plant.p_min_mw();
  const VecX& hi = r.plant.p_max_mw();
  const double ramp = r.plant.ramp_mw_per_step();
  for (int k = 0; k < r.rows; ++k) {
    bool outside = false;
    for (Index i = 0; i < r.handed.cols(); ++i) {
      const double a = r.handed(k, i), p = r.proposed(k, i), sp = r.in_force(k, i);
      if (!(a >= lo[i] - tol_mw && a <= hi[i] + tol_mw)) ++v.capacity;
      if (!(std::abs(a - sp) <= ramp + tol_mw)) ++v.ramp;
      outside =
          outside || p < lo[i] - tol_mw || p > hi[i] + tol_mw || std::abs(p - sp) > ramp + tol_mw;
    }
    v.proposed_outside += outside ? 1 : 0;
  }
  return v;
}

}  // namespace gridshield::testing
