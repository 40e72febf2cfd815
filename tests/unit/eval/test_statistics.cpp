// SPDX-License-Identifier: MIT
// eval/statistics.hpp against hand-computed quantiles, the Gaussian's closed forms and the CDF's
// defining properties.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "gridshield/eval/statistics.hpp"

using gridshield::ConfigError;
using namespace gridshield::eval;

TEST_CASE("eval::quantile_sorted interpolates between order statistics (numpy's default)") {
  const std::vector<double> a{1, 2, 3, 4};
  const std::span<const double> sa(a);
  CHECK(quantile_sorted(sa, 0.5) == doctest::Approx(2.5));
  CHECK(quantile_sorted(sa, 0.25) == doctest::Approx(1.75));  // numpy.quantile([1,2,3,4], .25)
  CHECK(quantile_sorted(sa, 0.0) == 1.0);
  CHECK(quantile_sorted(sa, 1.0) == 4.0);
  std::vector<std::int64_t> ns(101);
  for (int i = 0; i <= 100; ++i) ns[static_cast<std::size_t>(i)] = 10 * i;
  CHECK(quantile_sorted(std::span<const std::int64_t>(ns), 0.99) == doctest::Approx(990.0));
  CHECK(quantile_sorted(std::span<const std::int64_t>(ns), 0.995) == doctest::Approx(995.0));
  CHECK_THROWS_AS(quantile_sorted(std::span<const double>(), 0.5), ConfigError);
  CHECK_THROWS_AS(quantile_sorted(sa, 1.5), ConfigError);
  CHECK_THROWS_AS(quantile_sorted(sa, std::numeric_limits<double>::quiet_NaN()), ConfigError);

  const std::vector<std::int64_t> unsorted{40, 10, 30, 20, 1000};
  const auto s = summarize(std::span<const std::int64_t>(unsorted));
  CHECK(s.n == 5);
  CHECK(s.min == 10);
  CHECK(s.median == 30);
  CHECK(s.max == 1000);
  CHECK(s.mean == doctest::Approx(220.0));
  CHECK(s.p99 == doctest::Approx(40 + 0.96 * 960));  // pos 3.96 between 40 and 1000
  CHECK(summarize(std::span<const double>()).n == 0);
}

TEST_CASE("eval::silverman_bandwidth follows 0.9 min(sd, IQR/1.34) n^-1/5") {
  const std::vector<double> a{1, 2, 3, 4, 5};
  // sd = sqrt(2.5) = 1.581; IQR = 4 - 2 = 2 -> 1.4925 is the smaller spread
  const double expect = 0.9 * (2.0 / 1.34) * std::pow(5.0, -0.2);
  CHECK(silverman_bandwidth(a) == doctest::Approx(expect).epsilon(1e-12));
  const std::vector<double> atom{0, 0, 0, 0, 0, 0, 0, 0, 1, -1};  // IQR 0: falls back to sd
  double ss = 2.0;
  const double sd = std::sqrt(ss / 9.0);
  CHECK(silverman_bandwidth(atom) == doctest::Approx(0.9 * sd * std::pow(10.0, -0.2)));
  CHECK_THROWS_AS(silverman_bandwidth(std::vector<double>{1.0}), ConfigError);
}

TEST_CASE("eval::kde_gaussian of two coincident samples is the Gaussian pdf") {
  const std::vector<double> s{0.5, 0.5};
  const double h = 0.3;
  const auto d = kde_gaussian(s, -2.0, 3.0, 101, h);
  for (std::size_t i = 0; i < d.x.size(); ++i) {
    const double z = (d.x[i] - 0.5) / h;
    const double pdf = std::exp(-0.5 * z * z) / (h * std::sqrt(2 * std::numbers::pi));
    CHECK(d.density[i] == doctest::Approx(pdf).epsilon(1e-12));
  }
  CHECK(d.mass_inside == 1.0);
}

TEST_CASE("eval::kde_gaussian integrates to 1 and matches N(0, 1 + h^2) for normal data") {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> nd;
  std::vector<double> s(4000);
  for (double& v : s) v = nd(rng);
  const auto exact = kde_gaussian(s, -8.0, 8.0, 321);
  CHECK(exact.bandwidth == doctest::Approx(silverman_bandwidth(s)));
  CHECK(integrate(exact) == doctest::Approx(1.0).epsilon(1e-6));
  // E[KDE(0)] = pdf of N(0, 1 + h^2) at 0; the sampling error at n = 4000 is about 1 %.
  const double h = exact.bandwidth;
  const double expect0 = 1.0 / std::sqrt(2 * std::numbers::pi * (1 + h * h));
  CHECK(exact.density[160] == doctest::Approx(expect0).epsilon(0.04));
  for (double v : exact.density) CHECK(v >= 0.0);

  // The binned form agrees with the exact sum on a grid finer than the bandwidth.
  const auto binned = kde_gaussian(s, -8.0, 8.0, 321, 0.0, true);
  CHECK(integrate(binned) == doctest::Approx(1.0).epsilon(1e-6));
  double worst = 0;
  for (std::size_t i = 0; i < exact.x.size(); ++i)
    worst = std::max(worst, std::abs(binned.density[i] - exact.density[i]));
  CHECK(worst < 2e-3 * expect0);

  // A grid that misses part of the sample reports it and loses that mass.
  const auto half = kde_gaussian(s, 0.0, 8.0, 161, h, true);
  CHECK(half.mass_inside == doctest::Approx(0.5).epsilon(0.05));
  CHECK(integrate(half) == doctest::Approx(half.mass_inside).epsilon(0.02));
}

TEST_CASE("eval::kde_gaussian rejects bad input") {
  const std::vector<double> ok{0, 1, 2};
  CHECK_THROWS_AS(kde_gaussian(std::vector<double>{1.0}, 0, 1, 10), ConfigError);
  CHECK_THROWS_AS(kde_gaussian(ok, 1, 0, 10), ConfigError);
  CHECK_THROWS_AS(kde_gaussian(ok, 0, 1, 1), ConfigError);
  CHECK_THROWS_AS(kde_gaussian(ok, 0, 1, 10, -1.0), ConfigError);
  const std::vector<double> bad{0, std::numeric_limits<double>::quiet_NaN(), 2};
  CHECK_THROWS_AS(kde_gaussian(bad, 0, 1, 10), ConfigError);
}

TEST_CASE("eval::ecdf_at is monotone, 0 below the sample, 1 at its maximum, counts ties") {
  const std::vector<double> s{1, 2, 2, 3};
  const std::vector<double> at{0.0, 1.0, 1.5, 2.0, 2.5, 3.0, 10.0};
  const auto f = ecdf_at(s, at);
  const std::vector<double> expect{0.0, 0.25, 0.25, 0.75, 0.75, 1.0, 1.0};
  REQUIRE(f.size() == expect.size());
  for (std::size_t i = 0; i < f.size(); ++i) CHECK(f[i] == expect[i]);

  std::mt19937_64 rng(9);
  std::exponential_distribution<double> ex(2.0);
  std::vector<double> r(5000);
  for (double& v : r) v = ex(rng);
  std::sort(r.begin(), r.end());
  std::vector<double> grid;
  for (int i = 0; i <= 400; ++i) grid.push_back(0.01 * i);
  const auto F = ecdf_at(r, grid);
  for (std::size_t i = 1; i < F.size(); ++i) CHECK(F[i] >= F[i - 1]);
  CHECK(ecdf_at(r, std::vector<double>{r.back()})[0] == 1.0);
  // Against the exponential's CDF 1 - e^{-2x}: Kolmogorov-Smirnov distance ~ 1/sqrt(n).
  double ks = 0;
  for (std::size_t i = 0; i < grid.size(); ++i)
    ks = std::max(ks, std::abs(F[i] - (1 - std::exp(-2 * grid[i]))));
  CHECK(ks < 0.03);
  CHECK_THROWS_AS(ecdf_at(std::vector<double>{2, 1}, at), ConfigError);
  CHECK_THROWS_AS(ecdf_at(std::vector<double>{}, at), ConfigError);
}

TEST_CASE("eval::paired_compare: median ratio, wins, ties, skipped pairs") {
  const std::vector<double> a = {1.0, 4.0, 3.0, 10.0, std::nan("")};
  const std::vector<double> b = {2.0, 2.0, 3.0, 20.0, 1.0};
  const auto c = gridshield::eval::paired_compare(a, b);
  CHECK(c.n == 4);
  CHECK(c.wins == 2);  // 1 < 2, 10 < 20
  CHECK(c.ties == 1);
  CHECK(c.median_ratio == doctest::Approx(0.75));  // ratios 0.5, 0.5, 1, 2
  const auto h = gridshield::eval::paired_compare(a, b, false);
  CHECK(h.wins == 1);
  CHECK_THROWS_AS(gridshield::eval::paired_compare(a, std::vector<double>{1.0}),
                  gridshield::ConfigError);
}

TEST_CASE("eval::paired_compare: a relative tie tolerance") {
  const std::vector<double> a = {1000.0, 999.0, 1000.4, 5.0};
  const std::vector<double> b = {1000.2, 1000.0, 1000.0, 6.0};
  const auto exact = gridshield::eval::paired_compare(a, b);
  CHECK(exact.wins == 3);  // 1000 < 1000.2, 999 < 1000, 5 < 6
  CHECK(exact.ties == 0);
  const auto tol = gridshield::eval::paired_compare(a, b, true, 5e-4);  // 0.5 in 1000
  CHECK(tol.wins == 2);  // 999 < 1000 and 5 < 6; 1000 vs 1000.2 and 1000.4 vs 1000 are ties
  CHECK(tol.ties == 2);
  CHECK_THROWS_AS(gridshield::eval::paired_compare(a, b, true, -1.0), gridshield::ConfigError);
  CHECK_THROWS_AS(gridshield::eval::paired_compare(a, b, true, std::nan("")),
                  gridshield::ConfigError);
}
