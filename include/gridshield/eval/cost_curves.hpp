// SPDX-License-Identifier: MIT
// eval::cost_curves: the per-unit quadratic cost curves of a Network, for dispatch_cost_usd().
//
// A separate header so that eval/metrics.hpp stays free of the power-system model.
#pragma once

#include <cstddef>

#include "gridshield/core/types.hpp"
#include "gridshield/eval/metrics.hpp"
#include "gridshield/power/network.hpp"

namespace gridshield::eval {

/// @brief The cost curves C_i(P) = α_i + β_i P + γ_i P² of every generator of `net`, in the
/// order of net.generators (the order of the plant's setpoints and of EpisodeTrace::dispatch_mw).
inline CostCurves cost_curves(const power::Network& net) {
  const auto& g = net.generators;
  const Index n = static_cast<Index>(g.size());
  CostCurves cc;
  cc.alpha.resize(n);
  cc.beta.resize(n);
  cc.gamma.resize(n);
  for (Index i = 0; i < n; ++i) {
    const auto& u = g[static_cast<std::size_t>(i)];
    cc.alpha[i] = u.cost_alpha;
    cc.beta[i] = u.cost_beta;
    cc.gamma[i] = u.cost_gamma;
  }
  return cc;
}

}  // namespace gridshield::eval
