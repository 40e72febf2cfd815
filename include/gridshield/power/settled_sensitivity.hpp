// SPDX-License-Identifier: MIT
// power::settled_sensitivity: where the dynamic plant itself settles after a setpoint change,
// to first order, from the DAE's own equations (docs/verifiers.md#settled-sensitivity).
//
// The quasi-static model (power/quasi_static.hpp) rebuilds the settled network from four
// facts. What it leaves out is the plant's own steady state: an AVR with a finite gain and a
// negative KE lets its terminal voltage move, GENROU's saturation and its two axes shape the
// reactive output, loads at the live voltages, the governors' droop with the damping terms.
// Measured on NPCC against held DAE pairs, that left-out part is 2-5x the quasi-static model's
// own nonlinearity (docs/verifiers.md#certified-error). Linearising the DAE at the live state
// and asking for its steady state keeps all of it, by construction.
//
// The steady state of a plant whose frequency settles off nominal is a uniform rotation: every
// rotor angle advances at the same rate c, every other state stands still, the network is
// solved. So for the change (dx, dy, c) caused by a change dp of the units' references:
//   rows of f that are not rotor angles:  fx dx + fy dy = −f_p dp
//   rotor-angle rows of in-service units: fx dx + fy dy − c = 0 (uniform rotation)
//   network rows:                         gx dx + gy dy = 0
//   one reference angle:                  dδ_ref = 0
// A state that is frozen (a unit out of service, a limiter that holds) keeps dx = 0. The bus
// voltages, branch end flows and unit outputs then follow by a central difference along
// (dx, dy), so they are the plant's own output functions, not a second model of them.
#pragma once

#include <algorithm>
#include <cmath>
#include <complex>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/dae_jacobian.hpp"
#include "gridshield/power/dynamics/dae.hpp"

namespace gridshield::power {

/// @brief First-order change of the plant's settled state per MW of setpoint change.
/// Column u: unit u's setpoint (its governor reference, or the Pm-lag target of an ungoverned
/// unit) rises by 1 MW, every other held.
struct SettledSensitivity {
  MatX p_from_mw;  ///< L×n, MW/MW: active power into branch k at its from end
  MatX p_to_mw;    ///< L×n, MW/MW: at its to end
  MatX vm_pu;      ///< N×n, p.u./MW: bus voltage magnitudes (dead buses 0)
  MatX output_mw;  ///< n×n, MW/MW: the units' electrical output
  VecX freq_pu;    ///< n, p.u./MW: the settled frequency deviation
};

/// Options of settled_sensitivity.
struct SettledSensitivityOptions {
  double jacobian_eps = 1e-6;   ///< relative step of the finite-difference Jacobian
  double output_step_mw = 0.1;  ///< setpoint change of the central difference of the outputs
};

namespace detail {

/// Branch end flows (MW) and bus magnitudes from bus voltages.
inline void settled_outputs(const dynamics::DaeSystem& sys, const VecX& x, const VecX& y,
                            dynamics::DaeSystem::VecC& vb, VecX& pf, VecX& pt, VecX& vm, VecX& pe) {
  const auto& g = sys.grid();
  const auto& on = sys.branch_status();
  sys.bus_voltages(y, vb);
  const Index l = static_cast<Index>(g.branches.size());
  for (Index k = 0; k < l; ++k) {
    const auto& b = g.branches[static_cast<std::size_t>(k)];
    if (!on[static_cast<std::size_t>(k)]) {
      pf[k] = pt[k] = 0.0;
      continue;
    }
    const dynamics::Complex vf = vb[b.from], vt = vb[b.to];
    pf[k] = (vf * std::conj(b.yff * vf + b.yft * vt)).real() * g.base_mva;
    pt[k] = (vt * std::conj(b.ytf * vf + b.ytt * vt)).real() * g.base_mva;
  }
  for (Index i = 0; i < vm.size(); ++i) vm[i] = std::abs(vb[i]);
  for (Index u = 0; u < sys.n_units(); ++u) {
    dynamics::Complex v, i;
    sys.unit_current(u, x, y, v, i);
    pe[u] = (v * std::conj(i)).real() * sys.units()[static_cast<std::size_t>(u)].mbase_mva;
  }
}

}  // namespace detail

/// @brief The plant's settled response to setpoint changes at its state (x, y), with its
/// present limiter holds (a held limiter stays where it is). Not for the hot path: it copies
/// the DAE and factorises a dense matrix of n_states + 2 n_gen_bus + 1 rows.
/// @throws ConvergenceError when the steady-state equations are singular (no unit in service,
/// or no equilibrium to first order).
inline SettledSensitivity settled_sensitivity(const dynamics::DaeSystem& sys, const VecX& x,
                                              const VecX& y,
                                              const SettledSensitivityOptions& o = {}) {
  using VecC = dynamics::DaeSystem::VecC;
  const Index nx = sys.n_states(), ny = 2 * sys.n_gen_bus(), nu = sys.n_units();
  const Index nz = nx + ny + 1;
  const auto& units = sys.units();
  MatX j = MatX::Zero(nz, nz);
  {
    const DaeJacobian d = dae_jacobian(sys, x, y, o.jacobian_eps);
    j.block(0, 0, nx, nx) = d.fx;
    j.block(0, nx, nx, ny) = d.fy;
    j.block(nx, 0, ny, nx) = d.gx;
    j.block(nx, nx, ny, ny) = d.gy;
  }
  VecX fp(nx), fm(nx);
  VecC inj(sys.n_gen_bus());
  // right-hand sides: −∂f/∂p per MW of each unit's setpoint (references are p.u. of MBASE)
  MatX rhs = MatX::Zero(nz, nu);
  {
    dynamics::DaeSystem s = sys;
    for (Index u = 0; u < nu; ++u) {
      const auto& un = units[static_cast<std::size_t>(u)];
      if (!un.in_service) continue;
      const double d = 1.0 / un.mbase_mva;  // 1 MW
      s.set_unit_reference(u, un.p_ref + d);
      s.eval_f(x, y, fp, inj);
      s.set_unit_reference(u, un.p_ref - d);
      s.eval_f(x, y, fm, inj);
      s.set_unit_reference(u, un.p_ref);
      rhs.col(u).head(nx) = -(fp - fm) / 2.0;
    }
  }
  // rotor angles rotate together; frozen states stay; one reference angle
  Index ref = -1;
  for (Index u = 0; u < nu; ++u) {
    const auto& un = units[static_cast<std::size_t>(u)];
    if (!un.in_service) {
      for (int k = 0; k < un.n; ++k) {
        j.row(un.off + k).setZero();
        rhs.row(un.off + k).setZero();
        j(un.off + k, un.off + k) = 1.0;
      }
      continue;
    }
    j(un.off, nz - 1) = -1.0;  // state 0 of every machine model is its rotor angle
    if (ref < 0) ref = un.off;
  }
  if (ref < 0) throw ConvergenceError("settled_sensitivity: no unit is in service");
  for (Index r = 0; r < nx; ++r)
    if (j.row(r).head(nx + ny).lpNorm<Eigen::Infinity>() == 0.0 && rhs.row(r).isZero()) {
      j.row(r).setZero();  // a frozen state (a limiter that holds)
      j(r, r) = 1.0;
    }
  j.row(nz - 1).setZero();
  j(nz - 1, ref) = 1.0;
  const Eigen::PartialPivLU<MatX> lu(j);
  const MatX dz = lu.solve(rhs);
  if (!dz.allFinite() || (j * dz - rhs).lpNorm<Eigen::Infinity>() > 1e-8 * (1.0 + dz.norm()))
    throw ConvergenceError("settled_sensitivity: the steady-state equations are singular");

  const auto& g = sys.grid();
  const Index l = static_cast<Index>(g.branches.size()), nb = sys.n_bus();
  SettledSensitivity out;
  out.p_from_mw.setZero(l, nu);
  out.p_to_mw.setZero(l, nu);
  out.vm_pu.setZero(nb, nu);
  out.output_mw.setZero(nu, nu);
  out.freq_pu.setZero(nu);
  VecC vb(nb);
  VecX pf1(l), pt1(l), vm1(nb), pe1(nu), pf2(l), pt2(l), vm2(nb), pe2(nu);
  const double h = o.output_step_mw;
  for (Index u = 0; u < nu; ++u) {
    if (!units[static_cast<std::size_t>(u)].in_service) continue;
    const VecX xp = x + h * dz.col(u).head(nx), xm = x - h * dz.col(u).head(nx);
    const VecX yp = y + h * dz.col(u).segment(nx, ny), ym = y - h * dz.col(u).segment(nx, ny);
    detail::settled_outputs(sys, xp, yp, vb, pf1, pt1, vm1, pe1);
    detail::settled_outputs(sys, xm, ym, vb, pf2, pt2, vm2, pe2);
    out.p_from_mw.col(u) = (pf1 - pf2) / (2 * h);
    out.p_to_mw.col(u) = (pt1 - pt2) / (2 * h);
    out.vm_pu.col(u) = (vm1 - vm2) / (2 * h);
    out.output_mw.col(u) = (pe1 - pe2) / (2 * h);
    out.freq_pu[u] = dz(nz - 1, u) / sys.w0();
  }
  const auto& alive = sys.bus_alive();
  for (Index i = 0; i < nb; ++i)
    if (!alive[static_cast<std::size_t>(i)]) out.vm_pu.row(i).setZero();
  return out;
}

/// @brief How the plant shares an imbalance, read off a SettledSensitivity.
/// At a steady state every unit sees one frequency, so unit v's output moves by its own setpoint
/// change less k_v Δf: output_mw − I = −k fᵀ (rank one), k_v its droop and damping in MW per
/// p.u. of frequency. Then, as verify::settled_output_change models it, a change Δ settles to
/// Δ + w λ0 with w = k / Σk and λ0 = lambda_mw · Δ, lambda_mw = −Σk f.
struct SettledShares {
  VecX share;                      ///< w, Σ = 1 over units that respond
  VecX lambda_mw;                  ///< MW of shared imbalance per MW of each unit's setpoint change
  VecX k_mw_pu;                    ///< k, MW per p.u. of frequency
  double rank_one_residual = 0.0;  ///< max |output_mw − I + k fᵀ|, MW/MW (0 for one frequency)
};

inline SettledShares settled_shares(const SettledSensitivity& s) {
  const Index n = s.output_mw.cols();
  SettledShares r;
  r.k_mw_pu.setZero(n);
  // k_v from every other unit's column at once: −Σ_u≠v M_vu / Σ_u≠v f_u
  const double fsum = s.freq_pu.sum();
  for (Index v = 0; v < n; ++v) {
    const double fo = fsum - s.freq_pu[v];
    if (fo > 0) r.k_mw_pu[v] = std::max(0.0, -(s.output_mw.row(v).sum() - s.output_mw(v, v)) / fo);
  }
  const double ksum = r.k_mw_pu.sum();
  r.share = ksum > 0 ? VecX(r.k_mw_pu / ksum) : VecX::Zero(n);
  r.lambda_mw = -ksum * s.freq_pu;
  MatX res = s.output_mw + r.k_mw_pu * s.freq_pu.transpose();
  for (Index u = 0; u < n; ++u)
    if (s.freq_pu[u] != 0.0) res(u, u) -= 1.0;
  r.rank_one_residual = res.lpNorm<Eigen::Infinity>();
  return r;
}

/// settled_sensitivity at the DAE's own state.
inline SettledSensitivity settled_sensitivity(const dynamics::DaeSystem& sys,
                                              const SettledSensitivityOptions& o = {}) {
  return settled_sensitivity(sys, sys.x(), sys.y(), o);
}

}  // namespace gridshield::power
