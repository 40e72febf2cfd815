// SPDX-License-Identifier: MIT
// The deterministic rules that give the NPCC case the ratings, capacities and costs its data lacks.
//
// The raw file has RATEA = 0 on every branch, PT = 9999 on every unit and no cost curves
// (docs/npcc-data.md#derived-rules). These rules, one table each, fill them in;
// models/npcc140/ratings.md documents the same tables and `npcc_powerflow --rules` prints the
// values they produce. Changing a number here changes the case: keep ratings.md in step.
#pragma once

#include <algorithm>
#include <cmath>
#include <span>
#include <string>
#include <string_view>

#include "gridshield/core/error.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/powerflow.hpp"

namespace gridshield::power::npcc140 {

/// @brief Rule 1 row: the emergency rating of a branch by its voltage class.
struct RatingClass {
  double kv_above;         ///< class applies when the branch's highest base kV > kv_above
  double rating_mw;        ///< emergency rating before the base-case raise, MW
  std::string_view label;  ///< for tables
};

/// Rule 1, line and transformer ratings by the higher base kV of the two ends. All within the
/// paper's 600-1400 MW range of NPCC emergency ratings.
inline constexpr RatingClass kRatingClasses[] = {
    {400.0, 1400.0, "500 kV"},
    {300.0, 1200.0, "345 kV"},
    {150.0, 900.0, "220-230 kV"},
    {0.0, 600.0, "115-138 kV and below"},
};

/// Rule 1, raise: the rating is raised where needed so the base case loads no branch above
/// this fraction (|P| at the more loaded end / rating), rounded up to kRatingStepMw.
inline constexpr double kMaxBaseLoading = 0.80;
inline constexpr double kRatingStepMw = 50.0;

/// Rule 2, capacity: Pmax = max(MBASE, kPmaxHeadroom * PG), rounded up to kPmaxStepMw. MBASE
/// alone is no capacity for the 21 external equivalents (MBASE = 100 while producing up to
/// 2330 MW), hence the dispatch term.
inline constexpr double kPmaxHeadroom = 1.15;
inline constexpr double kPmaxStepMw = 10.0;

/// Rule 3, minimum stable output: Pmin = min(kPminFraction * Pmax, PG).
inline constexpr double kPminFraction = 0.25;

/// @brief Rule 4 row: quadratic cost C(P) = alpha + beta P + gamma P^2 by unit size (Pmax).
struct CostClass {
  double pmax_below_mw;   ///< class applies when Pmax < this value
  double alpha_per_h;     ///< $/h
  double beta_per_mwh;    ///< $/MWh
  double gamma_per_mw2h;  ///< $/MW^2 h
  std::string_view label;
};

/// Rule 4: larger units are cheaper at the margin (base-load), smaller ones are peakers.
inline constexpr CostClass kCostClasses[] = {
    {250.0, 200.0, 45.0, 0.0200, "Pmax < 250 MW (peaking)"},
    {600.0, 400.0, 32.0, 0.0100, "250 <= Pmax < 600 MW (mid-merit)"},
    {1200.0, 700.0, 24.0, 0.0050, "600 <= Pmax < 1200 MW (large)"},
    {1.0e300, 1000.0, 18.0, 0.0025, "Pmax >= 1200 MW (base-load, equivalents)"},
};

/// @brief Rule 1 before the raise: the class rating for a branch between buses of kv_a, kv_b.
inline constexpr double class_rating_mw(double kv_a, double kv_b) noexcept {
  const double kv = kv_a > kv_b ? kv_a : kv_b;
  for (const RatingClass& c : kRatingClasses)
    if (kv > c.kv_above) return c.rating_mw;
  return kRatingClasses[std::size(kRatingClasses) - 1].rating_mw;
}

/// @brief Rule 1 with the raise, given the base-case |P| at the more loaded end (MW).
inline double branch_rating_mw(double kv_a, double kv_b, double base_flow_mw) noexcept {
  const double cls = class_rating_mw(kv_a, kv_b);
  const double need =
      std::ceil(std::fabs(base_flow_mw) / kMaxBaseLoading / kRatingStepMw - 1e-9) * kRatingStepMw;
  return std::max(cls, need);
}

/// @brief Rule 2.
inline double unit_pmax_mw(double mbase_mva, double pg_mw) noexcept {
  const double p = std::max(mbase_mva, kPmaxHeadroom * std::max(pg_mw, 0.0));
  return std::ceil(p / kPmaxStepMw - 1e-9) * kPmaxStepMw;
}

/// @brief Rule 3.
inline double unit_pmin_mw(double pmax_mw, double pg_mw) noexcept {
  return std::max(0.0, std::min(kPminFraction * pmax_mw, pg_mw));
}

/// @brief Rule 4: the cost class of a unit of capacity pmax_mw.
inline const CostClass& unit_cost_class(double pmax_mw) noexcept {
  for (const CostClass& c : kCostClasses)
    if (pmax_mw < c.pmax_below_mw) return c;
  return kCostClasses[std::size(kCostClasses) - 1];
}

/// @brief Applies rules 1-4 to a network built from the NPCC raw data.
/// @param[in] net  network straight from make_network (raw dispatch, no ratings)
/// @return the same network with rating_mw, p_max_mw, p_min_mw and cost set
/// @throws ConvergenceError if the base-case power flow (needed by rule 1) fails
inline Network apply_rules(Network net) {
  for (Generator& g : net.generators) {
    g.p_max_mw = unit_pmax_mw(g.mbase_mva, g.p_mw);
    g.p_min_mw = unit_pmin_mw(g.p_max_mw, g.p_mw);
    const CostClass& c = unit_cost_class(g.p_max_mw);
    g.cost_alpha = c.alpha_per_h;
    g.cost_beta = c.beta_per_mwh;
    g.cost_gamma = c.gamma_per_mw2h;
  }
  const PowerFlowModel model(net);
  PowerFlowData pf(model);
  PowerFlowOptions opt;
  opt.flat_start = true;
  const PowerFlowResult& r = solve_power_flow(model, pf, opt);
  if (!r.converged)
    throw ConvergenceError(net.source +
                           ": base-case power flow for the rating rule did not converge (" +
                           std::string(to_string(r.outcome)) + ")");
  for (std::size_t k = 0; k < net.branches.size(); ++k) {
    Branch& b = net.branches[k];
    const double flow = std::max(std::fabs(pf.p_from_mw[static_cast<Index>(k)]),
                                 std::fabs(pf.p_to_mw[static_cast<Index>(k)]));
    b.rating_mw = branch_rating_mw(net.buses[static_cast<std::size_t>(b.from)].base_kv,
                                   net.buses[static_cast<std::size_t>(b.to)].base_kv, flow);
  }
  net.notes.push_back("ratings, capacities, Pmin and costs set by the NPCC rules (npcc/rules.hpp)");
  return net;
}

}  // namespace gridshield::power::npcc140
