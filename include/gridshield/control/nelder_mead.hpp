// SPDX-License-Identifier: MIT
// control::nelder_mead: derivative-free minimisation of a function of a few variables
// (docs/controllers.md#tuning). Used to tune controller gains against simulations, whose
// objective is neither smooth nor cheap to differentiate (clips, ramp limits, deadbands).
//
// The classic simplex method (Nelder and Mead, 1965) with the standard coefficients
// (reflection 1, expansion 2, contraction 1/2, shrink 1/2) and the ordering and tie rules of
// Lagarias et al. (1998). It stops when the simplex's spread of values and its diameter are both
// below their tolerances, or after max_evaluations calls. The function may return +inf for an
// infeasible point (a penalty): the simplex then moves away from it.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <vector>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"

namespace gridshield::control {

/// Settings of nelder_mead.
struct NelderMeadOptions {
  int max_evaluations = 200;
  double f_tol = 1e-6;  ///< stop when max f - min f over the simplex <= f_tol (1 + |min f|)
  double x_tol = 1e-4;  ///< and when every vertex is within x_tol of the best (inf-norm)
};

/// What nelder_mead found.
struct NelderMeadResult {
  VecX x;          ///< the best point
  double f = 0.0;  ///< its value
  int evaluations = 0;
  int iterations = 0;
  bool converged = false;  ///< stopped by the tolerances, not by max_evaluations
};

/// @brief Minimise `f` from `x0` with an initial simplex of x0 and x0 + step_i e_i.
/// `on_eval(x, f)` (optional) sees every evaluation, for progress output.
/// @throws ConfigError when x0 is empty or sizes disagree; whatever `f` throws.
inline NelderMeadResult nelder_mead(const std::function<double(const VecX&)>& f, const VecX& x0,
                                    const VecX& step, const NelderMeadOptions& o = {},
                                    const std::function<void(const VecX&, double)>& on_eval = {}) {
  const Index n = x0.size();
  if (n == 0 || step.size() != n) throw ConfigError("nelder_mead: x0 empty or step size differs");
  NelderMeadResult r;
  auto eval = [&](const VecX& x) {
    double v = f(x);
    if (std::isnan(v)) v = std::numeric_limits<double>::infinity();
    ++r.evaluations;
    if (on_eval) on_eval(x, v);
    return v;
  };
  std::vector<VecX> s(static_cast<std::size_t>(n + 1), x0);
  std::vector<double> fv(static_cast<std::size_t>(n + 1));
  fv[0] = eval(x0);
  for (Index i = 0; i < n; ++i) {
    s[static_cast<std::size_t>(i + 1)][i] += step[i];
    fv[static_cast<std::size_t>(i + 1)] = eval(s[static_cast<std::size_t>(i + 1)]);
  }
  std::vector<std::size_t> ord(static_cast<std::size_t>(n + 1));
  auto sort = [&] {
    std::iota(ord.begin(), ord.end(), std::size_t{0});
    std::stable_sort(ord.begin(), ord.end(),
                     [&](std::size_t a, std::size_t b) { return fv[a] < fv[b]; });
  };
  while (r.evaluations < o.max_evaluations) {
    sort();
    const std::size_t best = ord.front(), worst = ord.back(), second = ord[ord.size() - 2];
    double diam = 0.0;
    for (const auto& v : s) diam = std::max(diam, (v - s[best]).cwiseAbs().maxCoeff());
    if (fv[worst] - fv[best] <= o.f_tol * (1.0 + std::abs(fv[best])) && diam <= o.x_tol) {
      r.converged = true;
      break;
    }
    ++r.iterations;
    VecX c = VecX::Zero(n);
    for (std::size_t i = 0; i < s.size(); ++i)
      if (i != worst) c += s[i];
    c /= static_cast<double>(n);
    const VecX xr = c + (c - s[worst]);
    const double fr = eval(xr);
    if (fr < fv[best]) {
      const VecX xe = c + 2.0 * (c - s[worst]);
      const double fe = eval(xe);
      if (fe < fr) {
        s[worst] = xe;
        fv[worst] = fe;
      } else {
        s[worst] = xr;
        fv[worst] = fr;
      }
      continue;
    }
    if (fr < fv[second]) {
      s[worst] = xr;
      fv[worst] = fr;
      continue;
    }
    const bool outside = fr < fv[worst];
    const VecX xc = outside ? VecX(c + 0.5 * (xr - c)) : VecX(c + 0.5 * (s[worst] - c));
    const double fc = eval(xc);
    if (fc < (outside ? fr : fv[worst])) {
      s[worst] = xc;
      fv[worst] = fc;
      continue;
    }
    for (std::size_t i = 0; i < s.size(); ++i) {  // shrink towards the best
      if (i == best) continue;
      s[i] = s[best] + 0.5 * (s[i] - s[best]);
      fv[i] = eval(s[i]);
    }
  }
  sort();
  r.x = s[ord.front()];
  r.f = fv[ord.front()];
  return r;
}

}  // namespace gridshield::control
