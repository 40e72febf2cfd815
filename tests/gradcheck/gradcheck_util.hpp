// SPDX-License-Identifier: MIT
// Central-difference gradient checking helpers shared by the tests/gradcheck files.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

namespace gradcheck {

/// Tolerance of every double-precision gradient check (relative error ≤ 1e-6; docs/dt.md#training).
inline constexpr double kTolF64Grad = 1e-6;
/// Central-difference step: truncation ~h², round-off ~1e-16/h, both far below the tolerance.
inline constexpr double kStep = 1e-5;

struct Result {
  double max_rel = 0;   ///< max_i |a_i − n_i| / max(|a_i|, |n_i|, floor), floor = 1e-3·max|n|
  double norm_rel = 0;  ///< ‖a − n‖ / ‖n‖
  std::size_t worst = 0;
};

inline std::vector<double> random_vec(std::size_t n, std::mt19937_64& rng, double scale = 1.0) {
  std::normal_distribution<double> nd(0.0, scale);
  std::vector<double> v(n);
  for (auto& x : v) x = nd(rng);
  return v;
}

/// Compares an analytic gradient with central differences of `loss` w.r.t. x[idx] for every
/// idx in `indices` (all of x when empty). `loss` must read x.
template <class F>
Result check(std::vector<double>& x, const std::vector<double>& analytic, F&& loss,
             std::vector<std::size_t> indices = {}) {
  if (indices.empty())
    for (std::size_t i = 0; i < x.size(); ++i) indices.push_back(i);
  std::vector<double> num(indices.size()), ana(indices.size());
  for (std::size_t k = 0; k < indices.size(); ++k) {
    const std::size_t i = indices[k];
    const double x0 = x[i];
    x[i] = x0 + kStep;
    const double lp = loss();
    x[i] = x0 - kStep;
    const double lm = loss();
    x[i] = x0;
    num[k] = (lp - lm) / (2 * kStep);
    ana[k] = analytic[i];
  }
  double nmax = 0, diff2 = 0, n2 = 0;
  for (std::size_t k = 0; k < num.size(); ++k) {
    nmax = std::max(nmax, std::abs(num[k]));
    diff2 += (ana[k] - num[k]) * (ana[k] - num[k]);
    n2 += num[k] * num[k];
  }
  Result r;
  const double floor = std::max(1e-3 * nmax, 1e-300);
  for (std::size_t k = 0; k < num.size(); ++k) {
    const double rel =
        std::abs(ana[k] - num[k]) / std::max({std::abs(ana[k]), std::abs(num[k]), floor});
    if (rel > r.max_rel) {
      r.max_rel = rel;
      r.worst = indices[k];
    }
  }
  r.norm_rel = n2 > 0 ? std::sqrt(diff2 / n2) : std::sqrt(diff2);
  return r;
}

inline void report(const std::string& label, const Result& r) {
  std::printf("[gradcheck] %-40s max_rel %.3e  norm_rel %.3e\n", label.c_str(), r.max_rel,
              r.norm_rel);
}

/// Σ r_i·y_i: the scalar whose gradient w.r.t. y is r (a random "upstream" gradient).
inline double dot(const std::vector<double>& r, const std::vector<double>& y) {
  double s = 0;
  for (std::size_t i = 0; i < r.size(); ++i) s += r[i] * y[i];
  return s;
}

/// Subtracts a known pre-fill from an accumulated gradient (checks the ACCUMULATE contract).
inline std::vector<double> minus(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> r(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) r[i] = a[i] - b[i];
  return r;
}

}  // namespace gradcheck

#define GRADCHECK_EXPECT(label, res)                          \
  do {                                                        \
    const auto r_ = (res);                                    \
    const std::string l_ = (label);                           \
    gradcheck::report(l_, r_);                                \
    CHECK_MESSAGE(r_.max_rel <= gradcheck::kTolF64Grad, l_);  \
    CHECK_MESSAGE(r_.norm_rel <= gradcheck::kTolF64Grad, l_); \
  } while (0)
