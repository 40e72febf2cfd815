// SPDX-License-Identifier: MIT
// Box-constrained convex QP, min ½zᵀHz + gᵀz s.t. lo ≤ z ≤ hi, by projected Newton (for MPC).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"

namespace gridshield::control {

/// @brief Stopping rule of `BoxQpSolver` (docs/controllers.md#box-constrained-qp).
struct BoxQpOptions {
  /// Newton steps at most per `solve`; 0 only evaluates the KKT residual of the (projected)
  /// warm start. A step either reaches the minimiser of the current face or adds at least one
  /// bound to it, so the count is bounded by the number of faces visited; on random problems
  /// of n = 300 with half the bounds active a cold start takes 5-20 steps, a warm start 0-2.
  int max_iter = 100;
  /// Converged when kkt_residual ≤ tol · max(1, ‖g‖∞, ‖H‖∞‖z‖∞). The scale is the size of the
  /// terms that make up Hz + g, so the test sits a fixed factor above the round-off floor of
  /// the gradient whatever the units of the problem; tol below ~1e-14 is not reachable.
  double tol = 1e-10;
};

/// @brief How a `BoxQpSolver::solve` ended.
enum class BoxQpStatus : std::uint8_t {
  converged = 0,  ///< kkt_residual met the tolerance of BoxQpOptions::tol
  max_iter,       ///< BoxQpOptions::max_iter Newton steps taken without meeting it
  stalled,        ///< no step decreased the objective (round-off floor above tol); z is the last
                  ///< iterate, its kkt_residual says how good it is
  invalid_input,  ///< wrong sizes, NaN/Inf in g or z, NaN bounds, lo > hi, lo = +∞, hi = −∞, or
                  ///< no Hessian set; z was not touched
};

/// @brief The library's name of a status, stable for logs ("max_iter").
constexpr std::string_view to_string(BoxQpStatus s) noexcept {
  switch (s) {
    case BoxQpStatus::converged:
      return "converged";
    case BoxQpStatus::max_iter:
      return "max_iter";
    case BoxQpStatus::stalled:
      return "stalled";
    case BoxQpStatus::invalid_input:
      return "invalid_input";
  }
  return "unknown";
}

/// @brief Outcome of one `BoxQpSolver::solve`.
struct BoxQpResult {
  BoxQpStatus status = BoxQpStatus::invalid_input;
  int iterations = 0;  ///< Newton steps taken (0: the warm start already met the tolerance)
  /// ‖z − clamp(z − (Hz + g), lo, hi)‖∞ at the returned z: the projected-gradient norm, zero
  /// exactly at the KKT point. Per variable it is |∂f/∂z_i|, or the
  /// distance from z_i to the bound that −∂f/∂z_i points at where that is shorter. NaN for
  /// invalid_input.
  double kkt_residual = std::numeric_limits<double>::quiet_NaN();
  /// Cholesky factorisations (of a free block H_FF or a Schur complement (H⁻¹)_AA) made by
  /// this solve; 0 when every step found its factor kept from before.
  int factorizations = 0;
};

/// @brief Solver of min ½zᵀHz + gᵀz s.t. lo ≤ z ≤ hi with H symmetric positive definite.
///
/// The method is a projected Newton method with an exact search along the projection arc
/// (docs/controllers.md#box-constrained-qp). Like Bertsekas's projected Newton it changes any
/// number of bounds per step: a cold start with a hundred active bounds takes a handful of
/// steps where a one-bound-at-a-time primal active-set method takes a hundred. Unlike it, a
/// bound is not released on the sign of the gradient alone: releasing at every step made the
/// free set flip back and forth for 40-200 steps on ill-conditioned H (cond 1e8). A bound
/// met by the last step is kept for the next one, and after kStrictHoldAfter steps every bound
/// is kept until the minimiser of its face is reached, as in an active-set method; the
/// objective then falls strictly from one face minimiser to the next, so no face comes back
/// and the method terminates.
///
/// Each step of `solve` (grad = Hz + g throughout; z starts as the projected warm start):
///  1. stop if kkt_residual ≤ tol · scale (see BoxQpOptions::tol), or after max_iter steps;
///  2. the active set A: variables with lo = hi, and variables on a bound whose gradient
///     points out of the box; unless the last step reached the minimiser of its face, also
///     the bounds that step met and, after kStrictHoldAfter steps, all bounds; F is the rest;
///  3. the Newton direction of the face, d_F = −H_FF⁻¹ grad_F, d_A = 0: from a Cholesky
///     factor of H_FF, or, when few bounds are active, of the Schur complement (H⁻¹)_AA
///     (see `direction`), whichever costs fewer flops;
///  4. z ← clamp(z + t d, lo, hi) with t the first local minimiser of the objective along
///     that path (piecewise quadratic in t: exact, walking the breakpoints in order, O(n) each).
///     If no bound is met before t = 1 this is the face minimiser; otherwise the bounds met
///     join A. A step that cannot decrease the objective releases bounds, or, if none can be
///     released, ends the solve as `stalled`.
///
/// What H being fixed buys (MPC: only g and the bounds change from step to step):
/// `set_hessian` factors H and forms H⁻¹ once. The factor serves every step with no active
/// bound; H⁻¹ turns a step with k active bounds into a k×k factorisation instead of an
/// (n−k)×(n−k) one, which is what an MPC with a few saturated inputs needs. The last block
/// factor is kept between solves, so a warm start whose active set has not changed costs
/// matrix-vector products only, O(n²).
///
/// Owns every buffer (sized for n at construction, 4n² doubles plus O(n)); references nothing.
/// Not thread-safe: one solver per thread.
class BoxQpSolver {
 public:
  /// Steps after which bounds are released only at a face minimiser. Before that, releasing
  /// early saves steps on well-conditioned H (6 instead of 11 for n = 300, cond 1e2); after
  /// it, termination is guaranteed.
  static constexpr int kStrictHoldAfter = 10;

  /// @brief Allocates all storage for problems of dimension n; `set_hessian` must follow.
  /// @param[in] n number of variables, ≥ 1
  /// @param[in] options checked here
  /// @throws ConfigError naming the field of `options` that is out of range, or n < 1
  explicit BoxQpSolver(Index n, const BoxQpOptions& options = {})
      : n_(check_size(n)), options_(check_options(options)) {
    h_.resize(n_, n_);
    h_inv_.resize(n_, n_);
    l_full_.resize(n_, n_);
    l_block_.resize(n_, n_);
    for (VecX* v : {&h_diag_, &z_, &z_trial_, &grad_, &p_, &d_, &hd_, &gx_, &rhs_, &mu_, &break_t_})
      v->resize(n_);
    free_.resize(n_);
    bound_.resize(n_);
    cached_set_.resize(n_);
    order_.resize(n_);
    active_.resize(n_);
    just_met_.setConstant(n_, false);
  }

  /// @brief Allocates for H's dimension and sets H.
  /// @throws ConfigError as the other constructor and as `set_hessian`
  explicit BoxQpSolver(const Eigen::Ref<const MatX>& h, const BoxQpOptions& options = {})
      : BoxQpSolver(h.rows(), options) {
    set_hessian(h);
  }

  /// @brief Sets H (n×n, symmetric positive definite), factors it and forms H⁻¹ in the storage
  /// made at construction; forgets the kept block factor. H is stored as ½(H + Hᵀ).
  /// @param[in] h n×n, symmetric to within 1e-12 ‖H‖_max, finite, positive definite; pass a
  ///            column-major MatX (or a block of one): anything else is copied into a
  ///            temporary by the Ref
  /// @throws ConfigError naming what is wrong (size, non-finite entry, asymmetry, not positive
  ///         definite); the solver then has no Hessian and `solve` returns invalid_input
  /// @note Set-up time: O(n³) (about 4n³/3 flops), allocation-free, not noexcept.
  void set_hessian(const Eigen::Ref<const MatX>& h) {
    has_hessian_ = false;
    cached_kind_ = Factor::none;
    if (h.rows() != n_ || h.cols() != n_) {
      throw ConfigError("BoxQpSolver::set_hessian: H is " + std::to_string(h.rows()) + "x" +
                        std::to_string(h.cols()) + ", expected " + std::to_string(n_) + "x" +
                        std::to_string(n_) + " (the n of the constructor)");
    }
    double max_abs = 0.0;
    for (Index j = 0; j < n_; ++j) {
      for (Index i = 0; i < n_; ++i) {
        if (!std::isfinite(h(i, j))) {
          throw ConfigError("BoxQpSolver::set_hessian: H(" + std::to_string(i) + ", " +
                            std::to_string(j) + ") is not finite");
        }
        max_abs = std::max(max_abs, std::abs(h(i, j)));
      }
    }
    for (Index j = 0; j < n_; ++j) {
      for (Index i = j + 1; i < n_; ++i) {
        if (std::abs(h(i, j) - h(j, i)) > 1e-12 * max_abs) {
          std::ostringstream os;
          os.precision(17);
          os << "BoxQpSolver::set_hessian: H is not symmetric: H(" << i << ", " << j
             << ") = " << h(i, j) << " but H(" << j << ", " << i << ") = " << h(j, i);
          throw ConfigError(os.str());
        }
      }
    }
    // The products use all of H and the factor reads the lower triangle only: symmetrising
    // keeps the two consistent. Through l_full_, so that h may be `hessian()` itself.
    l_full_ = h.transpose();
    l_full_ += h;
    l_full_ *= 0.5;
    h_ = l_full_;
    Eigen::Ref<MatX> full(l_full_);
    const Eigen::LLT<Eigen::Ref<MatX>> llt(full);  // in place: no allocation
    if (llt.info() != Eigen::Success) {
      throw ConfigError(
          "BoxQpSolver::set_hessian: H is not positive definite (its Cholesky factorisation "
          "failed)");
    }
    // H⁻¹ column by column with vector triangular solves: a matrix right-hand side would make
    // Eigen's blocked solver take heap panels at this size. L y = e_j has y = 0 above j.
    for (Index j = 0; j < n_; ++j) {
      Eigen::Block<MatX, Eigen::Dynamic, 1, true> col = h_inv_.col(j);
      col.setZero();
      col[j] = 1.0;
      Eigen::VectorBlock<Eigen::Block<MatX, Eigen::Dynamic, 1, true>> tail = col.tail(n_ - j);
      l_full_.bottomRightCorner(n_ - j, n_ - j).triangularView<Eigen::Lower>().solveInPlace(tail);
      l_full_.transpose().triangularView<Eigen::Upper>().solveInPlace(col);
    }
    // Symmetric only to round-off after the solves; the Schur block reads the lower triangle
    // and the products all of it, so make them agree.
    for (Index j = 0; j < n_; ++j)
      for (Index i = j + 1; i < n_; ++i)
        h_inv_(i, j) = h_inv_(j, i) = 0.5 * (h_inv_(i, j) + h_inv_(j, i));
    h_diag_ = h_.diagonal();
    h_norm_inf_ = 0.0;
    for (Index i = 0; i < n_; ++i) h_norm_inf_ = std::max(h_norm_inf_, h_.col(i).lpNorm<1>());
    has_hessian_ = true;
  }

  /// @brief Minimises ½zᵀHz + gᵀz over lo ≤ z ≤ hi from the warm start z_inout.
  /// @param[in] g linear term, n values, finite
  /// @param[in] lo lower bounds, n values, −∞ allowed, not NaN, not +∞
  /// @param[in] hi upper bounds, n values, +∞ allowed, not NaN, not −∞, hi ≥ lo (equal fixes
  ///            the variable)
  /// @param[in,out] z_inout n values: in, the warm start (any finite point; it is projected
  ///            onto the box first); out, the solution, inside the box exactly (a variable on
  ///            a bound equals it). Untouched when the status is invalid_input.
  /// @return status, Newton steps, KKT residual at the returned z, factorisations made
  /// @note noexcept, allocation-free for VecX arguments or blocks of them (an expression
  ///       would be evaluated into a temporary by the Ref). Eigen's blocked Cholesky keeps its
  ///       panels on the stack below EIGEN_STACK_ALLOCATION_LIMIT, which holds for n up to a
  ///       few hundred (tested at 300). Cost per step: two or three matrix-vector products,
  ///       O(n²), plus min(|F|, |A|)³/3 when the active set differs from the last factored
  ///       one.
  [[nodiscard]] BoxQpResult solve(const Eigen::Ref<const VecX>& g, const Eigen::Ref<const VecX>& lo,
                                  const Eigen::Ref<const VecX>& hi,
                                  Eigen::Ref<VecX> z_inout) noexcept {
    BoxQpResult res;
    if (!valid_input(g, lo, hi, z_inout)) return res;
    const double g_norm = g.lpNorm<Eigen::Infinity>();
    z_ = z_inout.cwiseMax(lo).cwiseMin(hi);
    bool release = true;
    for (int it = 0;;) {
      grad_.noalias() = h_ * z_;
      grad_ += g;
      const double r = kkt_residual(lo, hi);
      res.iterations = it;
      res.kkt_residual = r;
      const double scale = std::max({1.0, g_norm, h_norm_inf_ * z_.lpNorm<Eigen::Infinity>()});
      if (r <= options_.tol * scale) {
        res.status = BoxQpStatus::converged;
        break;
      }
      if (it >= options_.max_iter) {
        res.status = BoxQpStatus::max_iter;
        break;
      }
      direction(partition(lo, hi, release, it >= kStrictHoldAfter), res.factorizations);
      const ArcStep step = arc_search(lo, hi);
      if (!step.moved) {
        // The face is minimised as far as round-off allows: free the bounds whose multiplier
        // has the wrong sign, or give up if that was done already.
        if (release) {
          res.status = BoxQpStatus::stalled;
          break;
        }
        release = true;
        continue;
      }
      ++it;
      release = step.reached_face_minimum;
    }
    z_inout = z_;
    return res;
  }

  /// Number of variables n.
  [[nodiscard]] Index size() const noexcept { return n_; }
  /// Whether a Hessian has been set (solve returns invalid_input until then).
  [[nodiscard]] bool has_hessian() const noexcept { return has_hessian_; }
  /// The options given at construction.
  [[nodiscard]] const BoxQpOptions& options() const noexcept { return options_; }
  /// ½(H + Hᵀ) of the last `set_hessian`, n×n.
  [[nodiscard]] const MatX& hessian() const noexcept { return h_; }

 private:
  struct ArcStep {
    bool moved;                 // z changed
    bool reached_face_minimum;  // no bound was met before the minimiser along d
  };

  static Index check_size(Index n) {
    if (n < 1) throw ConfigError("BoxQpSolver: n must be >= 1, got " + std::to_string(n));
    return n;
  }

  static const BoxQpOptions& check_options(const BoxQpOptions& o) {
    if (o.max_iter < 0) {
      throw ConfigError("BoxQpOptions.max_iter must be >= 0, got " + std::to_string(o.max_iter));
    }
    if (!(o.tol > 0.0) || !std::isfinite(o.tol)) {
      std::ostringstream os;
      os << "BoxQpOptions.tol must be positive and finite, got " << o.tol;
      throw ConfigError(os.str());
    }
    return o;
  }

  bool valid_input(const Eigen::Ref<const VecX>& g, const Eigen::Ref<const VecX>& lo,
                   const Eigen::Ref<const VecX>& hi, const Eigen::Ref<VecX>& z) const noexcept {
    if (!has_hessian_) return false;
    if (g.size() != n_ || lo.size() != n_ || hi.size() != n_ || z.size() != n_) return false;
    constexpr double inf = std::numeric_limits<double>::infinity();
    for (Index i = 0; i < n_; ++i) {
      // The comparison is false for NaN, so a NaN bound fails `lo <= hi`.
      if (!std::isfinite(g[i]) || !std::isfinite(z[i]) || !(lo[i] <= hi[i]) || lo[i] == inf ||
          hi[i] == -inf)
        return false;
    }
    return true;
  }

  /// ‖z − clamp(z − grad)‖∞ of the current iterate (grad_ up to date).
  double kkt_residual(const Eigen::Ref<const VecX>& lo,
                      const Eigen::Ref<const VecX>& hi) const noexcept {
    double r = 0.0;
    for (Index i = 0; i < n_; ++i) {
      const double projected = std::clamp(z_[i] - grad_[i], lo[i], hi[i]);
      r = std::max(r, std::abs(z_[i] - projected));
    }
    return r;
  }

  /// Fills active_, free_ (the m free indices, ascending) and bound_ (the n − m others);
  /// returns m.
  /// `release`: the last step reached its face minimiser (or this is the first step);
  /// `strict`: keep every bound unless `release`.
  Index partition(const Eigen::Ref<const VecX>& lo, const Eigen::Ref<const VecX>& hi, bool release,
                  bool strict) noexcept {
    Index m = 0, na = 0;
    for (Index i = 0; i < n_; ++i) {
      const bool fixed = lo[i] == hi[i];
      const bool hold = !release && (strict || just_met_[i]);
      // z_ is clamped, so a variable on a bound equals it exactly.
      const bool at_lo = z_[i] == lo[i] && (hold || grad_[i] > 0.0);
      const bool at_hi = z_[i] == hi[i] && (hold || grad_[i] < 0.0);
      active_[i] = fixed || at_lo || at_hi;
      if (active_[i])
        bound_[na++] = i;
      else
        free_[m++] = i;
    }
    return m;
  }

  /// p_ = the face's Newton direction, −H_FF⁻¹ grad_F on F and 0 on A, for the partition of
  /// `partition` (m free variables). Two ways to the same vector, whichever is cheaper:
  /// the Cholesky factor of H_FF (|F|³/3), or, when few bounds are active, the Schur
  /// complement of the precomputed H⁻¹: with S = (H⁻¹)_AA, μ = S⁻¹ (H⁻¹ r)_A and
  /// p = H⁻¹ r − (H⁻¹)_{:,A} μ, where r = −grad on F and 0 on A, p_A = 0 and H_FF p_F = r_F
  /// (|A|³/3 + O(n²)). Either factor is kept for the next call with the same set.
  void direction(Index m, int& factorizations) noexcept {
    p_.setZero();
    if (m == 0) return;
    if (m == n_) {
      solve_free_block(l_full_, m);
      return;
    }
    const Index na = n_ - m;
    const double nd = double(n_), md = double(m), ad = double(na);
    const double direct =
        (cached(Factor::free_block, free_, m) ? 0.0 : md * md * md / 3.0) + md * md;
    const double schur =
        (cached(Factor::schur, bound_, na) ? 0.0 : ad * ad * ad / 3.0) + nd * nd + 2.0 * nd * ad;
    if (schur < direct && schur_direction(na, factorizations)) return;
    if (!cached(Factor::free_block, free_, m)) {
      // Gather the lower triangle of H_FF into the top-left m×m of l_block_ and factor in
      // place (LLT<Ref> writes L over it: no allocation).
      for (Index j = 0; j < m; ++j) {
        const Index cj = free_[j];
        for (Index i = j; i < m; ++i) l_block_(i, j) = h_(free_[i], cj);
      }
      ++factorizations;
      if (!factor_block(m)) {
        // A principal block of a positive definite H is positive definite; this is round-off
        // at the edge of what double can factor. A diagonally scaled gradient step still
        // descends, and the exact arc search makes the most of it.
        for (Index k = 0; k < m; ++k) p_[free_[k]] = -grad_[free_[k]] / h_diag_[free_[k]];
        return;
      }
      remember(Factor::free_block, free_, m);
    }
    solve_free_block(l_block_, m);
  }

  /// p_F from a lower Cholesky factor of H_FF held in the top-left m×m of l.
  void solve_free_block(const MatX& l, Index m) noexcept {
    Eigen::VectorBlock<VecX> r = rhs_.head(m);
    for (Index k = 0; k < m; ++k) r[k] = -grad_[free_[k]];
    l.topLeftCorner(m, m).triangularView<Eigen::Lower>().solveInPlace(r);
    l.topLeftCorner(m, m).transpose().triangularView<Eigen::Upper>().solveInPlace(r);
    for (Index k = 0; k < m; ++k) p_[free_[k]] = r[k];
  }

  /// The Schur-complement form of `direction`; false (p_ untouched) if S does not factor.
  bool schur_direction(Index na, int& factorizations) noexcept {
    if (!cached(Factor::schur, bound_, na)) {
      for (Index j = 0; j < na; ++j) {
        const Index cj = bound_[j];
        for (Index i = j; i < na; ++i) l_block_(i, j) = h_inv_(bound_[i], cj);
      }
      ++factorizations;
      if (!factor_block(na)) return false;
      remember(Factor::schur, bound_, na);
    }
    for (Index i = 0; i < n_; ++i) rhs_[i] = active_[i] ? 0.0 : -grad_[i];
    p_.noalias() = h_inv_ * rhs_;
    Eigen::VectorBlock<VecX> mu = mu_.head(na);
    for (Index k = 0; k < na; ++k) mu[k] = p_[bound_[k]];
    l_block_.topLeftCorner(na, na).triangularView<Eigen::Lower>().solveInPlace(mu);
    l_block_.topLeftCorner(na, na).transpose().triangularView<Eigen::Upper>().solveInPlace(mu);
    for (Index k = 0; k < na; ++k) p_ -= mu[k] * h_inv_.col(bound_[k]);
    // Zero in exact arithmetic; exactly zero so that the bounds stay where they are.
    for (Index k = 0; k < na; ++k) p_[bound_[k]] = 0.0;
    return true;
  }

  /// Cholesky of the top-left k×k lower triangle of l_block_, in place; false if not PD.
  bool factor_block(Index k) noexcept {
    Eigen::Ref<MatX> block(l_block_.topLeftCorner(k, k));
    const Eigen::LLT<Eigen::Ref<MatX>> llt(block);
    if (llt.info() == Eigen::Success) return true;
    cached_kind_ = Factor::none;
    return false;
  }

  using IndexVec = Eigen::Matrix<Index, Eigen::Dynamic, 1>;

  bool cached(int kind, const IndexVec& set, Index k) const noexcept {
    return cached_kind_ == kind && cached_k_ == k &&
           (cached_set_.head(k).array() == set.head(k).array()).all();
  }

  void remember(int kind, const IndexVec& set, Index k) noexcept {
    cached_kind_ = kind;
    cached_k_ = k;
    cached_set_.head(k) = set.head(k);
  }

  /// Minimises φ(t) = f(clamp(z + t p)) to its first local minimiser, t ≥ 0. Between
  /// breakpoints (where a variable reaches its bound and leaves the direction) φ is the
  /// quadratic φ(t₀ + s) = φ(t₀) + s φ' + ½ s² φ'', φ' = ∇f·d, φ'' = dᵀHd with d the direction
  /// less the variables already stopped; each breakpoint updates ∇f and Hd in O(n).
  ArcStep arc_search(const Eigen::Ref<const VecX>& lo, const Eigen::Ref<const VecX>& hi) noexcept {
    constexpr double inf = std::numeric_limits<double>::infinity();
    Index nb = 0;
    for (Index i = 0; i < n_; ++i) {
      const double pi = p_[i];
      double t;
      if (pi < 0.0 && lo[i] > -inf)
        t = (lo[i] - z_[i]) / pi;
      else if (pi > 0.0 && hi[i] < inf)
        t = (hi[i] - z_[i]) / pi;
      else
        continue;
      break_t_[i] = std::max(t, 0.0);
      order_[nb++] = i;
    }
    std::sort(order_.data(), order_.data() + nb,
              [this](Index a, Index b) { return break_t_[a] < break_t_[b]; });  // in place
    just_met_.setConstant(false);
    d_ = p_;
    hd_.noalias() = h_ * d_;
    gx_ = grad_;
    double dphi = gx_.dot(d_), d2phi = d_.dot(hd_);
    double t = 0.0;
    bool met_bound = false;
    for (Index k = 0; dphi < 0.0 && d2phi > 0.0; ++k) {
      const double t_next = k < nb ? break_t_[order_[k]] : inf;
      const double s = -dphi / d2phi;
      if (t + s <= t_next) {
        t += s;
        break;
      }
      const double dt = t_next - t;
      gx_ += dt * hd_;
      t = t_next;
      const Index i = order_[k];
      hd_ -= d_[i] * h_.col(i);
      d_[i] = 0.0;
      just_met_[i] = true;
      dphi = gx_.dot(d_);
      d2phi = d_.dot(hd_);
      met_bound = true;
    }
    if (!(t > 0.0)) return {false, !met_bound};
    z_trial_ = (z_ + t * p_).cwiseMax(lo).cwiseMin(hi);
    const bool moved = (z_trial_.array() != z_.array()).any();
    z_.swap(z_trial_);
    return {moved, !met_bound};
  }

  /// What l_block_ holds: nothing, the factor of H_FF, or the factor of (H⁻¹)_AA.
  struct Factor {
    static constexpr int none = 0, free_block = 1, schur = 2;
  };

  Index n_;
  BoxQpOptions options_;
  MatX h_;        // (n, n) ½(H + Hᵀ)
  MatX h_inv_;    // (n, n) H⁻¹
  MatX l_full_;   // (n, n) Cholesky factor of H, lower triangle
  MatX l_block_;  // (n, n) top-left k×k: the factor named by cached_kind_ for cached_set_
  VecX h_diag_;   // (n) diag(H), for the fallback direction
  double h_norm_inf_ = 0.0;
  bool has_hessian_ = false;
  VecX z_, z_trial_, grad_;  // (n) iterate, next iterate, Hz + g
  VecX p_, d_, hd_, gx_;     // (n) direction; along the arc: what is left of it, H d, ∇f
  VecX rhs_, mu_;            // (n) right-hand sides of the two block solves
  VecX break_t_;             // (n) breakpoint of each variable along the arc
  IndexVec free_;            // (n) head(m): free indices, ascending
  IndexVec bound_;           // (n) head(n − m): active indices, ascending
  IndexVec cached_set_;      // (n) head(cached_k_): the set l_block_ was factored for
  IndexVec order_;           // (n) head(nb): breakpoints, sorted
  int cached_kind_ = Factor::none;
  Index cached_k_ = 0;
  Eigen::Matrix<bool, Eigen::Dynamic, 1> active_;    // (n) in A this step
  Eigen::Matrix<bool, Eigen::Dynamic, 1> just_met_;  // (n) stopped by the last arc search
};

}  // namespace gridshield::control
