// SPDX-License-Identifier: MIT
// verify::CvuErrorBands: the certified CVU's error model indexed by the system load level
// (docs/verifiers.md#load-bands).
//
// The linear prediction's error grows with how stressed the network is: on the NPCC case the
// AC oracle's largest error per MW at 1.2x load is about ten times that at 1.0x (reactive limits
// and the network's curvature near its loadability limit). One bound fitted over every load level
// therefore charges the nominal operating point for the heaviest one. A band is a bound fitted
// only on the operating points whose load level lies in [level_lo, level_hi]; the CVU uses, at
// a load level L, the bands that can hold over the time its linearisation is kept (L within the
// refresh's load drift), combined by their element-wise maximum, and the all-level bound where
// no band was fitted.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/verify/certified_cvu.hpp"

namespace gridshield::verify {

/// @brief One load band: the certified error fitted on the operating points whose load level
/// (total load over the case's, docs/verifiers.md#load-bands) lay in [level_lo, level_hi].
struct CvuErrorBand {
  double level_lo = 0.0, level_hi = 0.0;
  CvuErrorModel error;
};

/// @brief Error models per load band; `bands` sorted by level_lo and not overlapping.
struct CvuErrorBands {
  std::vector<CvuErrorBand> bands;
  Index branches = 0;  ///< L of the case: the first 2L scales are flows, the rest voltages
  [[nodiscard]] bool empty() const noexcept { return bands.empty(); }
};

/// @brief Validates bands against a case of L branches and N buses.
/// @throws ConfigError naming the band and field.
inline void validate(const CvuErrorBands& b, Index branches, Index buses) {
  const Index elements = 2 * branches + buses;
  if (!b.empty() && b.branches != branches)
    throw ConfigError("CvuErrorBands.branches is " + std::to_string(b.branches) +
                      ", the case has " + std::to_string(branches) + " branches");
  for (std::size_t i = 0; i < b.bands.size(); ++i) {
    const auto& x = b.bands[i];
    const std::string w = "CvuErrorBands.bands[" + std::to_string(i) + "]";
    if (!(std::isfinite(x.level_lo) && std::isfinite(x.level_hi) && x.level_lo > 0 &&
          x.level_lo <= x.level_hi))
      throw ConfigError(w + ": level_lo, level_hi must be finite with 0 < level_lo <= level_hi");
    if (i > 0 && !(b.bands[i - 1].level_hi < x.level_lo))
      throw ConfigError(w + ": bands must be sorted by level and must not overlap");
    if (!error_constants_valid(x.error))
      throw ConfigError(w + ".error: constants must be finite and >= 0");
    if (!error_scale_valid(x.error, elements, false))
      throw ConfigError(w + ".error.scale must have 2L + N = " + std::to_string(elements) +
                        " finite entries >= 0");
  }
}

/// @brief The error model for load levels in [lo, hi]: the element-wise maximum of the bands
/// that meet [lo, hi], or, where [lo, hi] falls between two bands, of those two. Each constant is
/// the largest of the chosen bands' and each a_k the largest of the bands' a_k rescaled to those
/// constants, so the result bounds every chosen band's e_k at every step size. Returns `all_levels`
/// when [lo, hi] is not inside the levels the bands span (the fit saw no operating point there) or
/// there are no bands. Allocates: set-up and refresh only.
[[nodiscard]] inline CvuErrorModel error_for_load(const CvuErrorBands& b, double lo, double hi,
                                                  const CvuErrorModel& all_levels) {
  if (b.empty() || !(lo <= hi) || lo < b.bands.front().level_lo || hi > b.bands.back().level_hi)
    return all_levels;
  std::vector<const CvuErrorBand*> use;
  for (const auto& x : b.bands)
    if (x.level_hi >= lo && x.level_lo <= hi) use.push_back(&x);
  if (use.empty())  // [lo, hi] lies in a gap: the bands on either side
    for (std::size_t i = 0; i + 1 < b.bands.size(); ++i)
      if (b.bands[i].level_hi < lo && b.bands[i + 1].level_lo > hi)
        use = {&b.bands[i], &b.bands[i + 1]};
  CvuErrorModel r = use.front()->error;
  for (const CvuErrorBand* x : use) {
    const auto& e = x->error;
    r.flow_c1 = std::max(r.flow_c1, e.flow_c1);
    r.flow_c2 = std::max(r.flow_c2, e.flow_c2);
    r.voltage_c1 = std::max(r.voltage_c1, e.voltage_c1);
    r.voltage_c2 = std::max(r.voltage_c2, e.voltage_c2);
    r.flow_rel = std::max(r.flow_rel, e.flow_rel);
    r.voltage_rel = std::max(r.voltage_rel, e.voltage_rel);
  }
  // a_k (c1 x + c2 x^2) >= a_kb (c1_b x + c2_b x^2) for every x >= 0 when a_k c1 >= a_kb c1_b
  // and a_k c2 >= a_kb c2_b: a_k = max_b a_kb max(c1_b / c1, c2_b / c2), per kind (<= a_kb)
  const Index ne = r.scale.size(), l = b.branches;
  VecX s = VecX::Zero(ne);
  auto ratio = [](double a, double c) { return c > 0 ? a / c : 0.0; };
  for (const CvuErrorBand* x : use) {
    const auto& e = x->error;
    const double kf = std::max(ratio(e.flow_c1, r.flow_c1), ratio(e.flow_c2, r.flow_c2));
    const double kv =
        std::max(ratio(e.voltage_c1, r.voltage_c1), ratio(e.voltage_c2, r.voltage_c2));
    s.head(2 * l) = s.head(2 * l).cwiseMax(kf * e.scale.head(2 * l));
    s.tail(ne - 2 * l) = s.tail(ne - 2 * l).cwiseMax(kv * e.scale.tail(ne - 2 * l));
  }
  r.scale = s;
  return r;
}

}  // namespace gridshield::verify
