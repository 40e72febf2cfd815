// SPDX-License-Identifier: MIT
// Sparse LU without pivoting on a fixed, structurally symmetric pattern (symbolic step once).
//
// Why: the power-flow Jacobian keeps one pattern for the life of a PowerFlowModel, and its
// diagonal dominates (dP/dθ and dQ/dV diagonals, identity rows), so a symmetric fill-reducing
// ordering (AMD on A + A^T) and elimination without row exchanges are safe in practice and
// cost a fraction of a general pivoting LU. factorize() reports a tiny or non-finite pivot
// instead of dividing by it, so the caller can fall back to a pivoting solver.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCore>

#include "gridshield/core/types.hpp"

namespace gridshield::power::detail {

class FixedPatternLu {
 public:
  /// @brief Symbolic analysis of the pattern of `a` (square, compressed); allocates.
  void analyze(const Eigen::SparseMatrix<double>& a) {
    n_ = static_cast<int>(a.rows());
    const auto un = static_cast<std::size_t>(n_);
    Eigen::SparseMatrix<double> pat = a;
    for (Index k = 0; k < pat.nonZeros(); ++k) pat.valuePtr()[k] = 1.0;
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> perm;
    Eigen::AMDOrdering<int>()(pat, perm);
    // Try both readings of the permutation and keep the one with less fill.
    std::vector<int> qa(un), qb(un);
    for (int i = 0; i < n_; ++i) qa[static_cast<std::size_t>(i)] = perm.indices()[i];
    for (int i = 0; i < n_; ++i) qb[static_cast<std::size_t>(perm.indices()[i])] = i;
    std::vector<char> sa, sb;
    const std::size_t fa = symbolic(a, qa, sa), fb = symbolic(a, qb, sb);
    const bool use_a = fa <= fb;
    q_ = use_a ? qa : qb;
    const std::vector<char>& s = use_a ? sa : sb;
    row_start_.assign(un + 1, 0);
    col_.clear();
    diag_.assign(un, 0);
    for (int i = 0; i < n_; ++i) {
      for (int j = 0; j < n_; ++j)
        if (s[static_cast<std::size_t>(i) * un + static_cast<std::size_t>(j)]) {
          if (j == i) diag_[static_cast<std::size_t>(i)] = static_cast<int>(col_.size());
          col_.push_back(j);
        }
      row_start_[static_cast<std::size_t>(i) + 1] = static_cast<int>(col_.size());
    }
    val_.assign(col_.size(), 0.0);
    a_to_lu_.assign(static_cast<std::size_t>(a.nonZeros()), 0);
    for (Index c = 0; c < a.outerSize(); ++c)
      for (Eigen::SparseMatrix<double>::InnerIterator it(a, c); it; ++it) {
        const int r = q_[static_cast<std::size_t>(it.row())], cc = q_[static_cast<std::size_t>(c)];
        const auto b = col_.begin() + row_start_[static_cast<std::size_t>(r)];
        const auto e = col_.begin() + row_start_[static_cast<std::size_t>(r) + 1];
        a_to_lu_[static_cast<std::size_t>(&it.value() - a.valuePtr())] =
            static_cast<int>(std::lower_bound(b, e, cc) - col_.begin());
      }
    col_pos_.assign(un, 0);
    work_.assign(un, 0.0);
    analyzed_ = true;
  }

  [[nodiscard]] bool analyzed() const noexcept { return analyzed_; }
  [[nodiscard]] std::size_t nonzeros() const noexcept { return col_.size(); }

  /// @brief Numeric factorisation of `a` (same pattern as analysed).
  /// @return false on a pivot below 1e-13 of the largest entry, or a non-finite value
  /// @note noexcept, allocation-free.
  bool factorize(const Eigen::SparseMatrix<double>& a) noexcept {
    std::fill(val_.begin(), val_.end(), 0.0);
    const double* av = a.valuePtr();
    double amax = 0.0;
    for (std::size_t k = 0; k < a_to_lu_.size(); ++k) {
      val_[static_cast<std::size_t>(a_to_lu_[k])] = av[k];
      amax = std::max(amax, std::fabs(av[k]));
    }
    const double tiny = 1e-13 * amax;
    for (int i = 0; i < n_; ++i) {
      const int rb = row_start_[static_cast<std::size_t>(i)],
                re = row_start_[static_cast<std::size_t>(i) + 1];
      for (int p = rb; p < re; ++p)
        col_pos_[static_cast<std::size_t>(col_[static_cast<std::size_t>(p)])] = p;
      for (int p = rb; p < diag_[static_cast<std::size_t>(i)]; ++p) {
        const int k = col_[static_cast<std::size_t>(p)];
        const double lik = val_[static_cast<std::size_t>(p)] /
                           val_[static_cast<std::size_t>(diag_[static_cast<std::size_t>(k)])];
        val_[static_cast<std::size_t>(p)] = lik;
        if (lik == 0.0) continue;
        const int ke = row_start_[static_cast<std::size_t>(k) + 1];
        for (int t = diag_[static_cast<std::size_t>(k)] + 1; t < ke; ++t)
          val_[static_cast<std::size_t>(
              col_pos_[static_cast<std::size_t>(col_[static_cast<std::size_t>(t)])])] -=
              lik * val_[static_cast<std::size_t>(t)];
      }
      const double piv = val_[static_cast<std::size_t>(diag_[static_cast<std::size_t>(i)])];
      if (!(std::fabs(piv) > tiny) || !std::isfinite(piv)) return false;
    }
    return true;
  }

  /// @brief Solves A x = b in place (x holds b on entry), length n.
  /// @note noexcept, allocation-free.
  void solve_in_place(double* x) noexcept {
    double* w = work_.data();
    for (int i = 0; i < n_; ++i) w[q_[static_cast<std::size_t>(i)]] = x[i];
    for (int i = 0; i < n_; ++i) {
      double s = w[i];
      for (int p = row_start_[static_cast<std::size_t>(i)]; p < diag_[static_cast<std::size_t>(i)];
           ++p)
        s -= val_[static_cast<std::size_t>(p)] * w[col_[static_cast<std::size_t>(p)]];
      w[i] = s;
    }
    for (int i = n_ - 1; i >= 0; --i) {
      double s = w[i];
      const int d = diag_[static_cast<std::size_t>(i)];
      for (int p = d + 1; p < row_start_[static_cast<std::size_t>(i) + 1]; ++p)
        s -= val_[static_cast<std::size_t>(p)] * w[col_[static_cast<std::size_t>(p)]];
      w[i] = s / val_[static_cast<std::size_t>(d)];
    }
    for (int i = 0; i < n_; ++i) x[i] = w[q_[static_cast<std::size_t>(i)]];
  }

 private:
  // Fill pattern of the permuted A + A^T under elimination without pivoting (dense bool matrix:
  // fine for the few hundred unknowns of a transmission case); returns its number of entries.
  std::size_t symbolic(const Eigen::SparseMatrix<double>& a, const std::vector<int>& q,
                       std::vector<char>& s) const {
    const auto un = static_cast<std::size_t>(n_);
    s.assign(un * un, 0);
    for (std::size_t i = 0; i < un; ++i) s[i * un + i] = 1;
    for (Index c = 0; c < a.outerSize(); ++c)
      for (Eigen::SparseMatrix<double>::InnerIterator it(a, c); it; ++it) {
        const auto r = static_cast<std::size_t>(q[static_cast<std::size_t>(it.row())]);
        const auto cc = static_cast<std::size_t>(q[static_cast<std::size_t>(c)]);
        s[r * un + cc] = 1;
        s[cc * un + r] = 1;
      }
    std::vector<std::size_t> upper;
    for (std::size_t k = 0; k < un; ++k) {
      upper.clear();
      for (std::size_t j = k + 1; j < un; ++j)
        if (s[k * un + j]) upper.push_back(j);
      for (std::size_t i : upper)
        for (std::size_t j : upper) s[i * un + j] = 1;
    }
    std::size_t nnz = 0;
    for (char v : s) nnz += v ? 1 : 0;
    return nnz;
  }

  int n_ = 0;
  bool analyzed_ = false;
  std::vector<int> q_;          ///< new index of old index i
  std::vector<int> row_start_;  ///< CSR of the L+U pattern (permuted indices), columns sorted
  std::vector<int> col_;
  std::vector<int> diag_;     ///< position of the diagonal in each row
  std::vector<double> val_;   ///< L (unit diagonal, strictly lower) and U values
  std::vector<int> a_to_lu_;  ///< value index of A (CSC order) -> position in val_
  std::vector<int> col_pos_;  ///< scratch, n
  std::vector<double> work_;  ///< scratch, n
};

}  // namespace gridshield::power::detail
