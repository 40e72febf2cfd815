// SPDX-License-Identifier: MIT
// Implicit trapezoidal integration of the power-system DAE with a "very dishonest" Newton.
//
// Each step solves, for (x1, y1),
//     x1 - x0 - h/2 (f(x1, y1) + f(x0, y0)) = 0,     g(x1, y1) = 0,
// by Newton with a Jacobian kept across iterations and steps: it is refreshed only when a
// step needs more than `max_iter_before_refresh` iterations, when a step fails to converge, when
// h changes, or after an event (topology or parameter version changed). The Newton matrix
//     [ I - h/2 F_x   -h/2 F_y ]
//     [     g_x          g_y   ]
// is block-diagonal over units in F_x (unit blocks <= 17 states, numerical derivatives), F_y
// couples a unit to its bus voltage, and g_y = Y_red (plus the nonlinear loads' 2x2 blocks
// at the refresh point, frozen like the rest of the matrix); it is solved through the Schur
// complement onto y, S = g_y + h/2 g_x A^{-1} F_y (dense, 2 n_genbus). At each refresh the
// unit blocks A and S are inverted explicitly (sizes <= 17 and 2 n_genbus = 92 for NPCC), so
// an iteration is a handful of small dense mat-vecs. All matrices live in
// this object: step() allocates nothing. It integrates one DynamicsData of a DynamicsModel
// through the free functions of dae_eval.hpp, or the data of a DaeSystem.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "gridshield/power/dynamics/dae.hpp"
#include "gridshield/power/dynamics/dae_eval.hpp"
#include "gridshield/power/dynamics/dynamics_data.hpp"
#include "gridshield/power/dynamics/dynamics_model.hpp"
#include "gridshield/power/dynamics/unit.hpp"

namespace gridshield::power::dynamics {

/// Outcome of one integration step.
enum class TrapStatus : std::uint8_t { ok = 0, not_converged };

/// Newton options of the trapezoidal solver.
struct TrapOptions {
  double tol = 1e-8;                ///< max |update| of x and y at convergence
  int max_iter = 12;                ///< iterations before giving up (then refresh + retry)
  int max_iter_before_refresh = 5;  ///< a step that needs more refreshes the Jacobian
};

/// Counters for tests and benchmarks.
struct TrapStats {
  long steps = 0;
  long iterations = 0;
  long refreshes = 0;
  long failures = 0;
};

/// @brief Trapezoidal DAE solver bound to one DynamicsData (of a DynamicsModel) or to one
/// DaeSystem. It references them (they must outlive it and stay in place) and owns every
/// matrix of the Newton method.
class TrapezoidSolver {
 public:
  using Options = TrapOptions;

  TrapezoidSolver() = default;
  /// @brief Integrate `data` of `model`; step() advances data.x and data.y.
  TrapezoidSolver(const DynamicsModel& model, DynamicsData& data, TrapOptions opt = TrapOptions{})
      : model_(&model), data_(&data), opt_(opt) {
    allocate();
  }
  /// @brief Integrate the data of `sys` (whose units() then follow the limiter holds).
  explicit TrapezoidSolver(DaeSystem& sys, TrapOptions opt = TrapOptions{})
      : model_(&sys.model_), data_(&sys.data_), sys_(&sys), opt_(opt) {
    allocate();
  }

  /// @brief Re-evaluate f at the current point (after an event or a state change); the next
  /// step starts the trapezoidal rule afresh from (x, y).
  void restart() noexcept {
    eval_f(*model_, *data_, data_->x, data_->y, f0_, inj_);
    valid_ = false;
  }

  /// @brief Advance by h (s). A step whose Newton fails even with a fresh Jacobian is retried
  /// as two half steps (down to h/8). On failure the state is left where the last successful
  /// sub-step ended.
  TrapStatus step(double h) noexcept { return step_split(h, 0); }

  [[nodiscard]] const TrapStats& stats() const noexcept { return stats_; }
  /// Derivatives at the current point (valid after a step or restart()).
  [[nodiscard]] const VecX& f_now() const noexcept { return f0_; }

 private:
  void allocate() {
    const DynamicsModel& m = *model_;
    const Index nx = m.n_states(), ng = m.n_gen_bus(), nu = m.n_units();
    f0_ = VecX::Zero(nx);
    f1_ = VecX::Zero(nx);
    rx_ = VecX::Zero(nx);
    z_ = VecX::Zero(nx);
    x1_ = VecX::Zero(nx);
    y1_ = VecX::Zero(2 * ng);
    rg_ = VecX::Zero(2 * ng);
    rhs_ = VecX::Zero(2 * ng);
    dy_ = VecX::Zero(2 * ng);
    inj_ = VecC::Zero(ng);
    s_ = MatX::Zero(2 * ng, 2 * ng);
    slu_ = Eigen::PartialPivLU<MatX>(2 * ng);
    sinv_ = MatX::Zero(2 * ng, 2 * ng);
    ident_ = MatX::Identity(2 * ng, 2 * ng);
    ainv_.resize(static_cast<std::size_t>(nu));
    ablk_.resize(static_cast<std::size_t>(nu));
    alu_.resize(static_cast<std::size_t>(nu));
    fy_.resize(static_cast<std::size_t>(nu));
    nxb_.resize(static_cast<std::size_t>(nu));
    m_.resize(static_cast<std::size_t>(nu));
    for (Index u = 0; u < nu; ++u) {
      const int n = m.units[static_cast<std::size_t>(u)].n;
      ablk_[static_cast<std::size_t>(u)] = MatU::Zero(n, n);
      alu_[static_cast<std::size_t>(u)] = Eigen::PartialPivLU<MatU>(n);
      ainv_[static_cast<std::size_t>(u)] = MatU::Zero(n, n);
      fy_[static_cast<std::size_t>(u)] = MatU2::Zero(n, 2);
      nxb_[static_cast<std::size_t>(u)] = Mat2U::Zero(2, n);
      m_[static_cast<std::size_t>(u)] = MatU2::Zero(n, 2);
    }
    restart();
  }

  TrapStatus step_split(double h, int depth) noexcept {
    const DynamicsModel& m = *model_;
    DynamicsData& d = *data_;
    const bool holds_changed = update_limit_holds(m, d, d.x, d.y);
    if (sys_ != nullptr) sys_->sync_holds();  // the facade's units() show the holds
    if (holds_changed) {
      eval_f(m, d, d.x, d.y, f0_, inj_);  // f0 with the limiter decisions of this step
      valid_ = false;
    }
    if (!valid_ || h != h_ || topo_ != d.topology_version || par_ != d.parameter_version) {
      h_ = h;
      refresh(d.x, d.y);
    }
    TrapStatus st = attempt();
    if (st != TrapStatus::ok) {
      refresh(d.x, d.y);  // honest Jacobian at the start point, then retry once
      st = attempt();
    }
    if (st != TrapStatus::ok) {
      if (depth >= 3) {
        ++stats_.failures;
        return st;
      }
      if (step_split(0.5 * h, depth + 1) != TrapStatus::ok) return TrapStatus::not_converged;
      return step_split(0.5 * h, depth + 1);
    }
    d.x = x1_;
    d.y = y1_;
    if (clamp_limits(m, d, d.x, d.y)) {
      eval_f(m, d, d.x, d.y, f0_, inj_);
    } else {
      f0_ = f1_;
    }
    ++stats_.steps;
    return TrapStatus::ok;
  }

  TrapStatus attempt() noexcept {
    const DynamicsModel& m = *model_;
    const DynamicsData& d = *data_;
    const double hh = 0.5 * h_;
    x1_ = d.x;
    y1_ = d.y;
    // No explicit predictor: the subtransient time constants (T''do = 0.03 s) are shorter
    // than h, so an Euler predictor overshoots right after events; x0 is the safer start.
    for (int it = 0; it < opt_.max_iter; ++it) {
      eval_f(m, d, x1_, y1_, f1_, inj_);
      eval_g(m, d, y1_, inj_, rg_);
      rx_ = x1_ - d.x;
      rx_.noalias() -= hh * (f1_ + f0_);
      // z_u = A_u^{-1} r_x,u ; rhs = -r_g + sum g_x,u z_u
      rhs_ = -rg_;
      for (std::size_t u = 0; u < m.units.size(); ++u) {
        const UnitModel& un = m.units[u];
        auto zu = z_.segment(un.off, un.n);
        zu.noalias() = ainv_[u] * rx_.segment(un.off, un.n);
        rhs_.segment<2>(2 * un.gbus).noalias() += nxb_[u] * zu;
      }
      dy_.noalias() = sinv_ * rhs_;
      double dmax = dy_.cwiseAbs().maxCoeff();
      y1_ += dy_;
      for (std::size_t u = 0; u < m.units.size(); ++u) {
        const UnitModel& un = m.units[u];
        auto dx = z_.segment(un.off, un.n);
        dx = -dx;
        dx.noalias() += hh * (m_[u] * dy_.segment<2>(2 * un.gbus));
      }
      dmax = std::max(dmax, z_.cwiseAbs().maxCoeff());
      x1_ += z_;
      ++stats_.iterations;
      if (!std::isfinite(dmax)) return TrapStatus::not_converged;
      if (dmax < opt_.tol) {
        // f1_ must match the accepted point
        eval_f(m, d, x1_, y1_, f1_, inj_);
        if (it + 1 > opt_.max_iter_before_refresh) valid_ = false;
        return TrapStatus::ok;
      }
    }
    return TrapStatus::not_converged;
  }

  /// Numerical unit Jacobians at (x, y), block LUs and the Schur complement.
  void refresh(const VecX& x, const VecX& y) noexcept {
    const DynamicsModel& md = *model_;
    const DynamicsData& d = *data_;
    const double hh = 0.5 * h_;
    s_ = d.reduction.y_red_real;
    add_load_jacobian(md, d, y, s_);  // nonlinear loads' blocks at y (none: nothing added)
    double fb[kMaxUnitStates], fp[kMaxUnitStates], xp[kMaxUnitStates];
    for (std::size_t u = 0; u < md.units.size(); ++u) {
      const UnitModel& un = md.units[u];
      const UnitState& us = d.units[u];
      const int n = un.n;
      const double* xu = x.data() + un.off;
      const Complex v = gen_bus_voltage(y, un.gbus);
      Complex inb, imb, inp, imp;
      unit_eval(md, un, us, xu, v, fb, inb, imb);
      auto& a = ablk_[u];
      auto& fy = fy_[u];
      auto& nx = nxb_[u];
      for (int k = 0; k < n; ++k) xp[k] = xu[k];
      for (int k = 0; k < n; ++k) {
        const double d = 1e-7 * std::max(1.0, std::abs(xu[k]));
        xp[k] = xu[k] + d;
        unit_eval(md, un, us, xp, v, fp, inp, imp);
        xp[k] = xu[k];
        for (int m = 0; m < n; ++m) a(m, k) = -hh * (fp[m] - fb[m]) / d;
        nx(0, k) = -(inp.real() - inb.real()) / d;  // g = Yred y - I_N  =>  g_x = -dI_N/dx
        nx(1, k) = -(inp.imag() - inb.imag()) / d;
      }
      for (int k = 0; k < n; ++k) a(k, k) += 1.0;
      for (int c = 0; c < 2; ++c) {
        const double d = 1e-7;
        const Complex vp = c == 0 ? v + Complex(d, 0.0) : v + Complex(0.0, d);
        unit_eval(md, un, us, xu, vp, fp, inp, imp);
        for (int m = 0; m < n; ++m) fy(m, c) = (fp[m] - fb[m]) / d;
      }
      alu_[u].compute(a);
      // explicit inverses: small dense mat-vecs beat triangular solves at these sizes
      ainv_[u] = alu_[u].inverse();
      m_[u].noalias() = ainv_[u] * fy;
      // Schur complement: S = g_y + (h/2) g_x A^{-1} F_y (a 2x2 block per unit at its bus)
      s_.block<2, 2>(2 * un.gbus, 2 * un.gbus).noalias() += hh * (nx * m_[u]);
    }
    slu_.compute(s_);
    sinv_ = slu_.solve(ident_);
    valid_ = true;
    topo_ = d.topology_version;
    par_ = d.parameter_version;
    ++stats_.refreshes;
  }

  const DynamicsModel* model_ = nullptr;
  DynamicsData* data_ = nullptr;
  DaeSystem* sys_ = nullptr;  ///< set when bound to a DaeSystem (its units() view)
  Options opt_;
  double h_ = 0.0;
  bool valid_ = false;
  long topo_ = -1, par_ = -1;
  VecX f0_, f1_, rx_, z_, x1_, y1_, rg_, rhs_, dy_;
  VecC inj_;
  MatX s_, sinv_, ident_;
  Eigen::PartialPivLU<MatX> slu_;
  std::vector<MatU> ablk_, ainv_;
  std::vector<Eigen::PartialPivLU<MatU>> alu_;
  std::vector<MatU2> fy_, m_;
  std::vector<Mat2U> nxb_;
  TrapStats stats_;
};

}  // namespace gridshield::power::dynamics
