// SPDX-License-Identifier: MIT
// Static N-1 contingency analysis: outage power flows, islanding, and a load-ability limit by
// continuation when no AC solution exists.
//
// An outage is never answered with "diverged" alone. Each result is one of:
//  * solved (one island): flows, worst loading, voltage range;
//  * solved on islands: each island with a generator gets its own slack, buses without one are
//    dropped and their load reported lost;
//  * no AC solution at base load: then the load (and the non-slack dispatch with it) is scaled
//    by lambda, and continuation (step down from 100 %, then bisection with warm starts from the
//    last solved point) finds the largest lambda with a solution: "feasible up to N % of base
//    load".
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>

#include "gridshield/core/config.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/powerflow.hpp"

namespace gridshield::power {

/// @brief One outage.
struct Contingency {
  enum class Kind : std::uint8_t { branch, generator };
  Kind kind = Kind::branch;
  Index index = 0;    ///< branch index or generator index
  std::string label;  ///< e.g. "line 29-37 (1)" or "unit 86 '1'"
};

/// @brief Settings of the contingency study.
struct ContingencyOptions {
  PowerFlowOptions pf;  ///< power-flow settings for every solve
  bool redistribute_lost_generation =
      true;                         ///< a tripped unit's MW go to the other units pro rata p_max_mw
  double continuation_step = 0.05;  ///< load-scale step when stepping down, fraction of base
  double continuation_tolerance = 0.001;  ///< bisection stops at this width, fraction of base
};

/// @brief Outcome of one outage.
struct ContingencyResult {
  Contingency contingency;
  bool converged = false;  ///< AC solution at 100 % load
  PowerFlowOutcome outcome = PowerFlowOutcome::max_iterations;
  int iterations = 0;  ///< Newton iterations of the outage solve
  bool flat_start_needed = false;
  int n_islands = 1;
  int n_live_islands = 1;
  Index n_dead_buses = 0;
  double lost_load_mw = 0.0;
  double worst_loading = 0.0;  ///< max |P| / rating over rated in-service branches (fraction)
  Index worst_branch = -1;
  double min_vm_pu = 0.0, max_vm_pu = 0.0;  ///< over live buses
  double loadability =
      std::numeric_limits<double>::quiet_NaN();  ///< largest solvable load scale (no-solution case)
  std::string verdict;                           ///< one sentence, never just "diverged"
};

namespace detail {
inline void contingency_metrics(const Network& net, const PowerFlowData& d, ContingencyResult& r) {
  r.worst_loading = 0.0;
  r.worst_branch = -1;
  for (Index k = 0; k < net.n_branch(); ++k) {
    const double rating = net.branches[static_cast<std::size_t>(k)].rating_mw;
    if (!(rating > 0.0) || !d.branch_in_service[static_cast<std::size_t>(k)]) continue;
    const double l = std::max(std::fabs(d.p_from_mw[k]), std::fabs(d.p_to_mw[k])) / rating;
    if (l > r.worst_loading) {
      r.worst_loading = l;
      r.worst_branch = k;
    }
  }
  r.min_vm_pu = std::numeric_limits<double>::infinity();
  r.max_vm_pu = 0.0;
  for (Index i = 0; i < net.n_bus(); ++i) {
    if (d.bus_type[static_cast<std::size_t>(i)] == BusType::isolated) continue;
    r.min_vm_pu = std::min(r.min_vm_pu, d.vm_pu[i]);
    r.max_vm_pu = std::max(r.max_vm_pu, d.vm_pu[i]);
  }
}

/// Sets load scale lambda and scales the non-slack dispatch with it (from the saved base).
inline void apply_load_scale(PowerFlowData& d, const VecX& p_set_base, double lambda) {
  d.load_scale = lambda;
  d.gen_p_set_mw = lambda * p_set_base;
}
}  // namespace detail

/// @brief Load-ability limit by continuation on the load scale (load and dispatch scaled together).
/// @param[in] m      the power-flow model `d` was sized for
/// @param[in,out] d  operating point (outage applied); on return holds the solution at the limit
/// @return largest lambda in [0, 1] with an AC solution, to opt.continuation_tolerance; 0 if none
inline double find_loadability_limit(const PowerFlowModel& m, PowerFlowData& d,
                                     const ContingencyOptions& opt) {
  const VecX p_base = d.gen_p_set_mw;
  double lo = -1.0, hi = 1.0;
  PowerFlowOptions pf = opt.pf;
  pf.flat_start = true;
  // step down from 100 % until a solution appears
  for (double lam = 1.0 - opt.continuation_step; lam > 1e-9; lam -= opt.continuation_step) {
    detail::apply_load_scale(d, p_base, lam);
    if (solve_power_flow(m, d, pf).converged) {
      lo = lam;
      break;
    }
    hi = lam;
  }
  if (lo < 0.0) {
    detail::apply_load_scale(d, p_base, 1.0);
    return 0.0;
  }
  // bisection, each solve warm-started from the last solved point (natural-parameter continuation)
  VecX va_lo = d.va_rad, vm_lo = d.vm_pu;
  pf.flat_start = false;
  pf.flat_start_retry = false;
  while (hi - lo > opt.continuation_tolerance) {
    const double mid = 0.5 * (lo + hi);
    detail::apply_load_scale(d, p_base, mid);
    d.va_rad = va_lo;
    d.vm_pu = vm_lo;
    if (solve_power_flow(m, d, pf).converged) {
      lo = mid;
      va_lo = d.va_rad;
      vm_lo = d.vm_pu;
    } else {
      hi = mid;
    }
  }
  detail::apply_load_scale(d, p_base, lo);
  d.va_rad = va_lo;
  d.vm_pu = vm_lo;
  (void)solve_power_flow(m, d, pf);
  d.gen_p_set_mw = p_base;
  return lo;
}

/// @brief Solves one outage from a solved base case.
/// @param[in] m    the power-flow model `base` was sized for
/// @param[in] base a PowerFlowData with a converged base case (its operating point is copied)
inline ContingencyResult run_contingency(const PowerFlowModel& m, const PowerFlowData& base,
                                         const Contingency& c, const ContingencyOptions& opt = {}) {
  const Network& net = m.net;
  ContingencyResult r;
  r.contingency = c;
  PowerFlowData d = base;
  if (c.kind == Contingency::Kind::branch) {
    d.branch_in_service[static_cast<std::size_t>(c.index)] = 0;
  } else {
    const auto g = static_cast<std::size_t>(c.index);
    d.gen_in_service[g] = 0;
    if (opt.redistribute_lost_generation) {
      const double lost = d.gen_p_mw[c.index];
      double cap = 0.0;
      for (std::size_t k = 0; k < net.generators.size(); ++k)
        if (d.gen_in_service[k]) cap += net.generators[k].p_max_mw;
      if (cap > 0.0)
        for (std::size_t k = 0; k < net.generators.size(); ++k)
          if (d.gen_in_service[k])
            d.gen_p_set_mw[static_cast<Index>(k)] += lost * net.generators[k].p_max_mw / cap;
    }
  }
  const PowerFlowResult& pr = solve_power_flow(m, d, opt.pf);
  r.outcome = pr.outcome;
  r.converged = pr.converged;
  r.iterations = pr.iterations;
  r.flat_start_needed = pr.used_flat_start;
  r.n_islands = pr.n_islands;
  r.n_live_islands = pr.n_live_islands;
  r.n_dead_buses = pr.n_dead_buses;
  r.lost_load_mw = pr.lost_load_mw;
  if (pr.converged) {
    detail::contingency_metrics(net, d, r);
    if (pr.n_islands > 1)
      r.verdict = "solved on " + std::to_string(pr.n_live_islands) + " live island(s) of " +
                  std::to_string(pr.n_islands) + ", " + std::to_string(pr.n_dead_buses) +
                  " bus(es) dropped, " +
                  std::to_string(static_cast<long>(std::lround(pr.lost_load_mw))) + " MW load lost";
    else
      r.verdict = "solved";
    return r;
  }
  if (pr.outcome == PowerFlowOutcome::no_live_island) {
    r.verdict = "no island keeps a generator: whole system lost";
    return r;
  }
  const double lam = find_loadability_limit(m, d, opt);
  r.loadability = lam;
  if (lam > 0.0) {
    detail::contingency_metrics(net, d, r);
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "no AC solution at base load (%s); feasible up to %.1f %% of base load",
                  std::string(to_string(r.outcome)).c_str(), 100.0 * lam);
    r.verdict = buf;
  } else {
    r.verdict = "no AC solution at any load scale down to " +
                std::to_string(static_cast<int>(std::lround(100.0 * opt.continuation_step))) + " %";
  }
  return r;
}

/// @brief As find_loadability_limit(const PowerFlowModel&, ...) with the model that `d` owns
///        (PowerFlowData(const Network&); `net` is the network it was built from).
inline double find_loadability_limit(const Network& net, PowerFlowData& d,
                                     const ContingencyOptions& opt) {
  GRIDSHIELD_ASSERT(d.owned_model() != nullptr && is_compatible(net, d));
  return find_loadability_limit(*d.owned_model(), d, opt);
}

/// @brief As run_contingency(const PowerFlowModel&, ...) with the model that `base` owns
///        (PowerFlowData(const Network&); `net` is the network it was built from).
inline ContingencyResult run_contingency(const Network& net, const PowerFlowData& base,
                                         const Contingency& c, const ContingencyOptions& opt = {}) {
  GRIDSHIELD_ASSERT(base.owned_model() != nullptr && is_compatible(net, base));
  return run_contingency(*base.owned_model(), base, c, opt);
}

}  // namespace gridshield::power
