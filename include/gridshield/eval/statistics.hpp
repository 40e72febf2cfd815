// SPDX-License-Identifier: MIT
// Sample statistics for the paper programs and benchmarks: quantiles, Gaussian KDE, empirical CDF.
//
// Evaluation-side tools (they allocate and may throw); none of them is on a control hot path.
//  * quantile_sorted: linear interpolation between order statistics (Hyndman & Fan type 7,
//    numpy's default): q = 0 is the minimum, q = 1 the maximum, q = 0.5 the usual median.
//  * kde_gaussian: Gaussian kernel density on an evenly spaced grid, exact (O(N·M)) for small
//    samples and linearly binned (O(N + M·W), W = kernel half-width in grid cells) for the
//    millions of per-unit ramps of an offline dataset. Bandwidth: Silverman's rule of thumb
//    h = 0.9 min(σ, IQR/1.34) N^(-1/5) unless given.
//  * ecdf_at: F(x) = share of samples <= x, at each requested x.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include "gridshield/core/error.hpp"

namespace gridshield::eval {

/// @brief The q-quantile (q in [0, 1]) of an ascending sample, linear interpolation (type 7).
/// @tparam T any arithmetic type (ns counts as std::int64_t, seconds as double...)
/// @throws ConfigError if `sorted` is empty or q is outside [0, 1] or NaN.
template <class T>
double quantile_sorted(std::span<const T> sorted, double q) {
  if (sorted.empty()) throw ConfigError("eval::quantile_sorted: empty sample");
  if (!(q >= 0.0 && q <= 1.0))
    throw ConfigError("eval::quantile_sorted: q = " + std::to_string(q) + " is outside [0, 1]");
  const double pos = q * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  const double w = pos - static_cast<double>(lo);
  return static_cast<double>(sorted[lo]) +
         w * (static_cast<double>(sorted[hi]) - static_cast<double>(sorted[lo]));
}

/// @brief Median, p99 and extremes of a sample (same unit as the sample).
struct QuantileSummary {
  std::size_t n = 0;
  double min = 0, median = 0, p99 = 0, max = 0, mean = 0;
};

/// @brief Sorts a copy of `values` and summarises it. An empty sample gives n = 0, zeros.
template <class T>
QuantileSummary summarize(std::span<const T> values) {
  QuantileSummary s;
  s.n = values.size();
  if (values.empty()) return s;
  std::vector<T> v(values.begin(), values.end());
  std::sort(v.begin(), v.end());
  const std::span<const T> sv(v);
  s.min = static_cast<double>(v.front());
  s.max = static_cast<double>(v.back());
  s.median = quantile_sorted(sv, 0.5);
  s.p99 = quantile_sorted(sv, 0.99);
  double sum = 0;
  for (const T& x : v) sum += static_cast<double>(x);
  s.mean = sum / static_cast<double>(v.size());
  return s;
}

/// @brief Silverman's rule-of-thumb bandwidth 0.9 min(σ, IQR/1.34) N^(-1/5); falls back to
/// σ alone when the IQR is 0 (a sample with a large atom), and to 1e-12 for a constant sample.
/// @throws ConfigError if the sample has fewer than 2 values.
inline double silverman_bandwidth(std::span<const double> samples) {
  const std::size_t n = samples.size();
  if (n < 2) throw ConfigError("eval::silverman_bandwidth: needs at least 2 samples");
  double mean = 0;
  for (double x : samples) mean += x;
  mean /= static_cast<double>(n);
  double ss = 0;
  for (double x : samples) ss += (x - mean) * (x - mean);
  const double sd = std::sqrt(ss / static_cast<double>(n - 1));
  std::vector<double> v(samples.begin(), samples.end());
  std::sort(v.begin(), v.end());
  const std::span<const double> sv(v);
  const double iqr = quantile_sorted(sv, 0.75) - quantile_sorted(sv, 0.25);
  double spread = sd;
  if (iqr > 0) spread = std::min(sd, iqr / 1.34);
  const double h = 0.9 * spread * std::pow(static_cast<double>(n), -0.2);
  return h > 0 ? h : 1e-12;
}

/// @brief A density on an evenly spaced grid.
struct Density {
  std::vector<double> x;        ///< grid points, ascending, evenly spaced
  std::vector<double> density;  ///< estimated density at each x (per unit of x)
  double bandwidth = 0;         ///< kernel standard deviation used
  std::size_t samples = 0;      ///< N
  /// Share of the samples within [x.front(), x.back()] (the rest still shapes the tails
  /// within 5 bandwidths of the grid in the exact form; the binned form drops it).
  double mass_inside = 0;
};

/// @brief Gaussian KDE of `samples` at `points` evenly spaced points on [lo, hi].
/// @param bandwidth kernel standard deviation (> 0), or 0 for Silverman's rule
/// @param binned    true: linear binning onto the grid, then a discrete convolution with the
///                  kernel truncated at 5 bandwidths; needs a grid step below the bandwidth
///                  to be accurate. false: the exact sum over samples at every point.
/// The density is normalised by N (all samples), so it integrates to `mass_inside` (up to the
/// kernel mass beyond the grid ends) — 1 when the grid covers the sample with room to spare.
/// @throws ConfigError on fewer than 2 samples, points < 2, lo >= hi, a negative or NaN
///         bandwidth, or a non-finite sample.
inline Density kde_gaussian(std::span<const double> samples, double lo, double hi,
                            std::size_t points, double bandwidth = 0.0, bool binned = false) {
  if (samples.size() < 2) throw ConfigError("eval::kde_gaussian: needs at least 2 samples");
  if (points < 2 || !(lo < hi))
    throw ConfigError("eval::kde_gaussian: needs points >= 2 and lo < hi");
  if (!(bandwidth >= 0.0)) throw ConfigError("eval::kde_gaussian: bandwidth must be >= 0");
  for (double s : samples)
    if (!std::isfinite(s)) throw ConfigError("eval::kde_gaussian: non-finite sample");
  Density d;
  d.samples = samples.size();
  d.bandwidth = bandwidth > 0 ? bandwidth : silverman_bandwidth(samples);
  const double h = d.bandwidth;
  const double step = (hi - lo) / static_cast<double>(points - 1);
  d.x.resize(points);
  for (std::size_t i = 0; i < points; ++i) d.x[i] = lo + step * static_cast<double>(i);
  d.density.assign(points, 0.0);
  std::size_t inside = 0;
  for (double s : samples) inside += (s >= lo && s <= hi) ? 1 : 0;
  d.mass_inside = static_cast<double>(inside) / static_cast<double>(samples.size());
  const double norm =
      1.0 / (static_cast<double>(samples.size()) * h * std::sqrt(2.0 * std::numbers::pi));
  if (!binned) {
    for (std::size_t i = 0; i < points; ++i) {
      double acc = 0;
      for (double s : samples) {
        const double z = (d.x[i] - s) / h;
        acc += std::exp(-0.5 * z * z);
      }
      d.density[i] = acc * norm;
    }
    return d;
  }
  // Linear binning: each sample splits its unit weight between its two neighbouring points.
  std::vector<double> w(points, 0.0);
  for (double s : samples) {
    if (s < lo || s > hi) continue;
    const double pos = (s - lo) / step;
    auto k = static_cast<std::size_t>(pos);
    if (k >= points - 1) k = points - 2;
    const double f = pos - static_cast<double>(k);
    w[k] += 1.0 - f;
    w[k + 1] += f;
  }
  const auto half = static_cast<std::ptrdiff_t>(std::ceil(5.0 * h / step));
  std::vector<double> kern(static_cast<std::size_t>(2 * half + 1));
  for (std::ptrdiff_t j = -half; j <= half; ++j) {
    const double z = static_cast<double>(j) * step / h;
    kern[static_cast<std::size_t>(j + half)] = std::exp(-0.5 * z * z);
  }
  const auto m = static_cast<std::ptrdiff_t>(points);
  for (std::ptrdiff_t k = 0; k < m; ++k) {
    if (w[static_cast<std::size_t>(k)] == 0.0) continue;
    const std::ptrdiff_t a = std::max<std::ptrdiff_t>(0, k - half);
    const std::ptrdiff_t b = std::min<std::ptrdiff_t>(m - 1, k + half);
    for (std::ptrdiff_t i = a; i <= b; ++i)
      d.density[static_cast<std::size_t>(i)] +=
          w[static_cast<std::size_t>(k)] * kern[static_cast<std::size_t>(i - k + half)];
  }
  for (double& v : d.density) v *= norm;
  return d;
}

/// @brief Trapezoidal integral of a density over its grid (a check that it is normalised).
inline double integrate(const Density& d) {
  double s = 0;
  for (std::size_t i = 1; i < d.x.size(); ++i)
    s += 0.5 * (d.density[i] + d.density[i - 1]) * (d.x[i] - d.x[i - 1]);
  return s;
}

/// @brief Empirical CDF of an ascending sample at each of `at`: the share of samples <= x.
/// @throws ConfigError if `sorted` is empty or not ascending.
inline std::vector<double> ecdf_at(std::span<const double> sorted, std::span<const double> at) {
  if (sorted.empty()) throw ConfigError("eval::ecdf_at: empty sample");
  if (!std::is_sorted(sorted.begin(), sorted.end()))
    throw ConfigError("eval::ecdf_at: the sample must be sorted ascending");
  std::vector<double> out;
  out.reserve(at.size());
  const double n = static_cast<double>(sorted.size());
  for (double x : at) {
    const auto it = std::upper_bound(sorted.begin(), sorted.end(), x);
    out.push_back(static_cast<double>(it - sorted.begin()) / n);
  }
  return out;
}

/// A paired comparison of two controllers over the same episodes
/// (docs/evaluation.md#paired-comparisons).
struct PairedComparison {
  std::size_t n = 0;          ///< pairs compared (both finite)
  double median_ratio = 0.0;  ///< median over pairs of a_i / b_i (NaN when no pair has b_i != 0)
  std::size_t wins = 0;       ///< pairs where a is better than b
  std::size_t ties = 0;       ///< pairs where they are equal
};

/// @brief Compares a_i with b_i pair by pair: the median of a_i / b_i over the pairs with
/// b_i != 0, and how often a is better (lower when `lower_is_better`, else higher). A pair is a
/// tie when |a_i - b_i| <= tie_rel max(|a_i|, |b_i|) (`tie_rel` 0: exactly equal), so that a
/// difference in the last digits (a controller the shield never overrides, run twice) is not
/// counted as a win. Pairs with a non-finite member are skipped.
/// @throws ConfigError when the sizes differ or tie_rel is negative or not finite.
inline PairedComparison paired_compare(std::span<const double> a, std::span<const double> b,
                                       bool lower_is_better = true, double tie_rel = 0.0) {
  if (a.size() != b.size()) throw ConfigError("eval::paired_compare: the samples differ in size");
  if (!(tie_rel >= 0) || !std::isfinite(tie_rel))
    throw ConfigError("eval::paired_compare: tie_rel = " + std::to_string(tie_rel) +
                      " must be finite and >= 0");
  PairedComparison c;
  std::vector<double> ratios;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!std::isfinite(a[i]) || !std::isfinite(b[i])) continue;
    ++c.n;
    if (b[i] != 0.0) ratios.push_back(a[i] / b[i]);
    if (std::abs(a[i] - b[i]) <= tie_rel * std::max(std::abs(a[i]), std::abs(b[i])))
      ++c.ties;
    else if ((a[i] < b[i]) == lower_is_better)
      ++c.wins;
  }
  std::sort(ratios.begin(), ratios.end());
  c.median_ratio =
      ratios.empty() ? std::nan("") : quantile_sorted(std::span<const double>(ratios), 0.5);
  return c;
}

}  // namespace gridshield::eval
