// SPDX-License-Identifier: MIT
// power::QuasiStaticModel: the network as the dynamic plant settles it after a setpoint change
// (docs/verifiers.md#quasi-static-model), its solution and its sensitivities.
//
// The static power flow is a poor model of what the plant does seconds after a redispatch:
// loads are constant admittances there, only units with an AVR hold their terminal voltage,
// machines without one sit behind a reactance, and an imbalance is taken by every unit's
// frequency response (droop, turbine and machine damping), not by a slack bus. This model keeps
// those four facts and nothing else:
//   * Y: branches in service (pi models), bus shunts and the loads' admittances, as the DAE's
//     network (system base);
//   * unit u at bus i delivers P_u = p_u + w_u λ, with w the units' shares of
//     frequency response (Σ w = 1) and λ one scalar per system, the imbalance;
//   * bus i with a unit that has an AVR: |V_i| = V_set,i (a PV bus without a reactive limit;
//     the plant's exciters have none either);
//   * a unit without an AVR: internal EMF of constant magnitude E_u behind reactance x_u
//     (GENCLS: its source reactance; GENROU: X'd), so at fixed P it delivers
//     Q_u(V, P) = (sqrt(E² V² − P² x²) − V²) / x;
//   * one reference angle.
// The live operating point (the plant's bus voltages and unit outputs) solves these equations
// exactly with λ = 0, so a linearisation there is a linearisation of the live plant.
#pragma once

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/dynamics/dae.hpp"
#include "gridshield/power/ybus.hpp"

namespace gridshield::power {

/// How a unit supports its bus voltage in the quasi-static model.
enum class VoltageSupport : std::uint8_t {
  regulated,         ///< an AVR holds |V| of its bus
  behind_reactance,  ///< constant |E| behind x (no exciter)
  fixed_q,           ///< constant Q (e.g. at a reactive limit)
};

/// One unit of the quasi-static model (system base, p.u.).
struct QuasiStaticUnit {
  Index bus = 0;
  VoltageSupport support = VoltageSupport::regulated;
  double x_pu = 0.0;    ///< reactance behind which E sits (behind_reactance), system base
  double e_pu = 0.0;    ///< |E| (behind_reactance)
  double q_pu = 0.0;    ///< Q at the operating point (fixed_q: held)
  double p_pu = 0.0;    ///< P at the operating point
  double weight = 0.0;  ///< share of an imbalance, Σ = 1 over in-service units
  /// Output range the unit's prime mover allows (TGOV1 valve limits), p.u.: P = clamp(p + w λ).
  double p_lo_pu = -std::numeric_limits<double>::infinity();
  double p_hi_pu = std::numeric_limits<double>::infinity();
  bool in_service = true;
};

/// One branch: pi-model admittances (system base) and its status.
struct QuasiStaticBranch {
  Index from = 0, to = 0;
  Complex yff, yft, ytf, ytt;
  bool on = true;
};

/// @brief The quasi-static network model and its operating point (the Model).
struct QuasiStaticModel {
  double base_mva = 100.0;
  Eigen::MatrixXcd y;  ///< n×n bus admittance incl. shunts and loads
  std::vector<QuasiStaticBranch> branches;
  std::vector<QuasiStaticUnit> units;
  std::vector<std::uint8_t> live;       ///< per bus: 1 = energised
  std::vector<std::uint8_t> regulated;  ///< per bus: 1 = |V| held by an AVR
  Index ref_bus = 0;                    ///< angle reference
  VecX vm, va;                          ///< operating point, p.u. and rad
  [[nodiscard]] Index n_bus() const noexcept { return static_cast<Index>(vm.size()); }
  [[nodiscard]] Index n_units() const noexcept { return static_cast<Index>(units.size()); }
  [[nodiscard]] Index n_branches() const noexcept { return static_cast<Index>(branches.size()); }
  [[nodiscard]] Index n_vars() const noexcept { return 2 * n_bus() + 1; }
};

/// @brief Sensitivities of the settled network to unit setpoints at the operating point.
/// Column u: the change when unit u's setpoint rises by 1 MW and the imbalance is shared by w.
struct QuasiStaticSensitivity {
  MatX p_from_mw;  ///< L×n, MW/MW: active power into branch k at its from end
  MatX p_to_mw;    ///< L×n, MW/MW: at its to end
  MatX vm_pu;      ///< N×n, p.u./MW
  VecX lambda_mw;  ///< n, MW/MW: change of the shared imbalance (−1 for a lossless grid)
};

namespace detail {

/// Q of a unit behind reactance at |V| = v and P = p (p.u.); false when no such angle exists
/// (E V < P x: the unit cannot deliver P, loss of synchronism in the static picture).
inline bool qs_behind_q(const QuasiStaticUnit& u, double v, double p, double& q, double& dq_dv,
                        double& dq_dp) noexcept {
  const double r2 = u.e_pu * u.e_pu * v * v - p * p * u.x_pu * u.x_pu;
  if (!(r2 > 0.0)) return false;
  const double r = std::sqrt(r2);
  q = (r - v * v) / u.x_pu;
  dq_dv = (u.e_pu * u.e_pu * v / r - 2.0 * v) / u.x_pu;
  dq_dp = -p * u.x_pu / r;
  return true;
}

/// Output of a unit with setpoint-side value p and imbalance λ, and whether it is at a limit.
inline double qs_output(const QuasiStaticUnit& u, double p, double lam, bool& at_limit) noexcept {
  const double raw = p + u.weight * lam;
  const double out = std::clamp(raw, u.p_lo_pu, u.p_hi_pu);
  at_limit = out != raw;
  return out;
}

inline Eigen::VectorXcd qs_voltage(const VecX& vm, const VecX& va) {
  Eigen::VectorXcd v(vm.size());
  for (Index i = 0; i < vm.size(); ++i) v[i] = std::polar(vm[i], va[i]);
  return v;
}

}  // namespace detail

/// @brief Residual F(z; p) of the model at z = [va (n); vm (n); λ] with unit outputs p (p.u.,
/// n_units). Rows: P balance per bus, then Q balance (or |V| − V_set, or vm for a dead bus), then
/// the reference angle. @return false when a unit behind reactance cannot deliver its P.
inline bool quasi_static_residual(const QuasiStaticModel& m, const VecX& z, const VecX& p,
                                  VecX& f) {
  const Index n = m.n_bus();
  const VecX va = z.head(n), vm = z.segment(n, n);
  const double lam = z[2 * n];
  const Eigen::VectorXcd v = detail::qs_voltage(vm, va);
  const Eigen::VectorXcd s = v.cwiseProduct((m.y * v).conjugate());
  f.resize(m.n_vars());
  for (Index i = 0; i < n; ++i) {
    f[i] = -s[i].real();
    f[n + i] = m.regulated[static_cast<std::size_t>(i)] ? 0.0 : -s[i].imag();
  }
  for (Index u = 0; u < m.n_units(); ++u) {
    const QuasiStaticUnit& un = m.units[static_cast<std::size_t>(u)];
    if (!un.in_service) continue;
    bool sat;
    const double pu = detail::qs_output(un, p[u], lam, sat);
    f[un.bus] += pu;
    if (m.regulated[static_cast<std::size_t>(un.bus)]) continue;
    if (un.support == VoltageSupport::behind_reactance) {
      double q, a, b;
      if (!detail::qs_behind_q(un, vm[un.bus], pu, q, a, b)) return false;
      f[n + un.bus] += q;
    } else {
      f[n + un.bus] += un.q_pu;
    }
  }
  for (Index i = 0; i < n; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    if (!m.live[ui]) {
      f[i] = va[i];
      f[n + i] = vm[i];
    } else if (m.regulated[ui]) {
      f[n + i] = vm[i] - m.vm[i];
    }
  }
  f[2 * n] = va[m.ref_bus] - m.va[m.ref_bus];
  return true;
}

/// @brief Jacobian ∂F/∂z (dense) and ∂F/∂p (n_vars × n_units) at z with outputs p.
/// @return false as quasi_static_residual.
inline bool quasi_static_jacobian(const QuasiStaticModel& m, const VecX& z, const VecX& p, MatX& j,
                                  MatX& jp) {
  const Index n = m.n_bus(), nv = m.n_vars();
  const VecX va = z.head(n), vm = z.segment(n, n);
  const double lam = z[2 * n];
  const Eigen::VectorXcd v = detail::qs_voltage(vm, va);
  const Eigen::VectorXcd cur = m.y * v;
  // MATPOWER's dSbus/dVa and dSbus/dVm in dense form (network injections S = V conj(Y V))
  Eigen::MatrixXcd ds_dva(n, n), ds_dvm(n, n);
  const std::complex<double> jj(0.0, 1.0);
  for (Index c = 0; c < n; ++c) {
    const std::complex<double> vn = vm[c] > 0 ? v[c] / vm[c] : std::complex<double>(0.0);
    for (Index r = 0; r < n; ++r) {
      const std::complex<double> yrc = m.y(r, c);
      ds_dva(r, c) = -jj * v[r] * std::conj(yrc * v[c]);
      ds_dvm(r, c) = v[r] * std::conj(yrc * vn);
    }
    ds_dva(c, c) += jj * v[c] * std::conj(cur[c]);
    ds_dvm(c, c) += std::conj(cur[c]) * vn;
  }
  j.setZero(nv, nv);
  jp.setZero(nv, m.n_units());
  j.block(0, 0, n, n) = -ds_dva.real();
  j.block(0, n, n, n) = -ds_dvm.real();
  j.block(n, 0, n, n) = -ds_dva.imag();
  j.block(n, n, n, n) = -ds_dvm.imag();
  for (Index u = 0; u < m.n_units(); ++u) {
    const QuasiStaticUnit& un = m.units[static_cast<std::size_t>(u)];
    if (!un.in_service) continue;
    bool sat;
    const double pu = detail::qs_output(un, p[u], lam, sat);
    const double dpu = sat ? 0.0 : 1.0;  // ∂P_u/∂p_u = ∂P_u/∂(w λ)
    j(un.bus, 2 * n) += dpu * un.weight;
    jp(un.bus, u) += dpu;
    if (m.regulated[static_cast<std::size_t>(un.bus)] ||
        un.support != VoltageSupport::behind_reactance)
      continue;
    double q, dq_dv, dq_dp;
    if (!detail::qs_behind_q(un, vm[un.bus], pu, q, dq_dv, dq_dp)) return false;
    j(n + un.bus, n + un.bus) += dq_dv;
    j(n + un.bus, 2 * n) += dq_dp * dpu * un.weight;
    jp(n + un.bus, u) += dq_dp * dpu;
  }
  for (Index i = 0; i < n; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    if (!m.live[ui]) {
      j.row(i).setZero();
      j.row(n + i).setZero();
      jp.row(i).setZero();
      jp.row(n + i).setZero();
      j(i, i) = 1.0;
      j(n + i, n + i) = 1.0;
    } else if (m.regulated[ui]) {
      j.row(n + i).setZero();
      jp.row(n + i).setZero();
      j(n + i, n + i) = 1.0;
    }
  }
  j(2 * n, m.ref_bus) = 1.0;
  return true;
}

/// The operating point as z = [va; vm; 0].
inline VecX quasi_static_point(const QuasiStaticModel& m) {
  VecX z(m.n_vars());
  z << m.va, m.vm, 0.0;
  return z;
}

/// Unit outputs at the operating point, p.u.
inline VecX quasi_static_outputs(const QuasiStaticModel& m) {
  VecX p(m.n_units());
  for (Index u = 0; u < m.n_units(); ++u) p[u] = m.units[static_cast<std::size_t>(u)].p_pu;
  return p;
}

/// Complex power into each branch at its from and to ends (p.u.) for voltages v.
inline void quasi_static_branch_flows(const QuasiStaticModel& m, const Eigen::VectorXcd& v,
                                      Eigen::VectorXcd& s_from, Eigen::VectorXcd& s_to) {
  s_from.setZero(m.n_branches());
  s_to.setZero(m.n_branches());
  for (Index k = 0; k < m.n_branches(); ++k) {
    const QuasiStaticBranch& b = m.branches[static_cast<std::size_t>(k)];
    if (!b.on) continue;
    const Complex vf = v[b.from], vt = v[b.to];
    s_from[k] = vf * std::conj(b.yff * vf + b.yft * vt);
    s_to[k] = vt * std::conj(b.ytf * vf + b.ytt * vt);
  }
}

/// @brief Sensitivities at the operating point (see QuasiStaticSensitivity).
/// @throws ConvergenceError when the Jacobian is singular or a unit cannot deliver its output.
inline QuasiStaticSensitivity quasi_static_sensitivity(const QuasiStaticModel& m) {
  const Index n = m.n_bus(), nu = m.n_units(), nl = m.n_branches();
  const VecX z = quasi_static_point(m), p = quasi_static_outputs(m);
  MatX j, jp;
  if (!quasi_static_jacobian(m, z, p, j, jp))
    throw ConvergenceError("quasi_static_sensitivity: a unit cannot deliver its output");
  const MatX rhs = -jp / m.base_mva;  // per MW of unit output
  const MatX dz = j.partialPivLu().solve(rhs);
  if (!dz.allFinite() || (j * dz - rhs).lpNorm<Eigen::Infinity>() > 1e-8)
    throw ConvergenceError("quasi_static_sensitivity: singular Jacobian");
  QuasiStaticSensitivity s;
  s.vm_pu = dz.middleRows(n, n);
  s.lambda_mw = dz.row(2 * n).transpose() * m.base_mva;
  s.p_from_mw.setZero(nl, nu);
  s.p_to_mw.setZero(nl, nu);
  const Eigen::VectorXcd v = detail::qs_voltage(m.vm, m.va);
  for (Index k = 0; k < nl; ++k) {
    const QuasiStaticBranch& b = m.branches[static_cast<std::size_t>(k)];
    if (!b.on || !m.live[static_cast<std::size_t>(b.from)]) continue;
    const Complex vf = v[b.from], vt = v[b.to];
    const Complex i_f = b.yff * vf + b.yft * vt, i_t = b.ytf * vf + b.ytt * vt;
    for (Index u = 0; u < nu; ++u) {
      // dV = V (j dθ + dVm / Vm)
      const Complex dvf = vf * Complex(dz(n + b.from, u) / m.vm[b.from], dz(b.from, u));
      const Complex dvt = vt * Complex(dz(n + b.to, u) / m.vm[b.to], dz(b.to, u));
      const Complex dsf = dvf * std::conj(i_f) + vf * std::conj(b.yff * dvf + b.yft * dvt);
      const Complex dst = dvt * std::conj(i_t) + vt * std::conj(b.ytf * dvf + b.ytt * dvt);
      s.p_from_mw(k, u) = dsf.real() * m.base_mva;
      s.p_to_mw(k, u) = dst.real() * m.base_mva;
    }
  }
  return s;
}

/// @brief The settled network after unit outputs change by `dp_mw` (MW, n_units) from the
/// operating point: Newton's method on the residual (the oracle of docs/verifiers.md#oracle).
struct QuasiStaticSolution {
  bool converged = false;
  int iterations = 0;
  VecX vm, va;
  double lambda_mw = 0.0;         ///< imbalance taken by the units' frequency response, MW
  Eigen::VectorXcd s_from, s_to;  ///< branch end powers, p.u.
};

namespace detail {
/// Iterates `step(z, f)` (which updates z from the residual f, false when it cannot) from z
/// until the residual is below `tol`; the solution filled when it converged.
template <class Step>
QuasiStaticSolution qs_iterate(const QuasiStaticModel& m, const VecX& p, VecX z, int max_iter,
                               double tol, Step&& step) {
  const Index n = m.n_bus();
  QuasiStaticSolution r;
  VecX f;
  for (int it = 0; it <= max_iter; ++it) {
    if (!quasi_static_residual(m, z, p, f) || !f.allFinite()) return r;
    if (f.lpNorm<Eigen::Infinity>() < tol) {
      r.converged = true;
      r.iterations = it;
      r.va = z.head(n);
      r.vm = z.segment(n, n);
      r.lambda_mw = z[2 * n] * m.base_mva;
      quasi_static_branch_flows(m, qs_voltage(r.vm, r.va), r.s_from, r.s_to);
      return r;
    }
    if (it == max_iter || !step(z, f)) return r;
  }
  return r;
}
}  // namespace detail

inline QuasiStaticSolution quasi_static_solve(const QuasiStaticModel& m, const VecX& dp_mw,
                                              int max_iter = 20, double tol = 1e-10) {
  const VecX p = quasi_static_outputs(m) + dp_mw / m.base_mva;
  MatX j, jp;
  return detail::qs_iterate(m, p, quasi_static_point(m), max_iter, tol,
                            [&](VecX& z, const VecX& f) {
                              if (!quasi_static_jacobian(m, z, p, j, jp)) return false;
                              const VecX dz = j.partialPivLu().solve(-f);
                              if (!dz.allFinite()) return false;
                              z += dz;
                              return true;
                            });
}

/// @brief quasi_static_solve for many changes from one operating point: the chord method
/// (Newton with the Jacobian factorised once at the operating point), falling back to
/// quasi_static_solve when it does not converge in `max_chord` iterations. Same answers to
/// `tol`, several times faster for the small and medium changes the oracle tests sample.
class QuasiStaticOracle {
 public:
  explicit QuasiStaticOracle(QuasiStaticModel m) : m_(std::move(m)) {
    MatX j, jp;
    if (!quasi_static_jacobian(m_, quasi_static_point(m_), quasi_static_outputs(m_), j, jp))
      throw ConvergenceError("QuasiStaticOracle: a unit cannot deliver its output");
    lu_.compute(j);
  }
  [[nodiscard]] QuasiStaticSolution solve(const VecX& dp_mw, int max_chord = 40,
                                          double tol = 1e-10) const {
    const VecX p = quasi_static_outputs(m_) + dp_mw / m_.base_mva;
    QuasiStaticSolution r = detail::qs_iterate(m_, p, quasi_static_point(m_), max_chord, tol,
                                               [&](VecX& z, const VecX& f) {
                                                 z -= lu_.solve(f);
                                                 return true;
                                               });
    return r.converged ? r : quasi_static_solve(m_, dp_mw, 30, tol);
  }
  [[nodiscard]] const QuasiStaticModel& model() const noexcept { return m_; }

 private:
  QuasiStaticModel m_;
  Eigen::PartialPivLU<MatX> lu_;
};

/// @brief Options of quasi_static_from_dae.
struct QuasiStaticOptions {
  /// Units without an exciter: X'd of GENROU / the source reactance of GENCLS.
  /// (true: behind that reactance; false: treat them as regulated, the static power flow's
  /// PV assumption — what the first CVU did.)
  bool unexcited_behind_reactance = true;
};

/// @brief The quasi-static model of a DAE at its present state (x, y): the live network (branch
/// status, load admittances), the live bus voltages and unit outputs, AVRs from the dynamic
/// data and frequency-response shares w_u ∝ MBASE (1/R + Dt + D)
/// (docs/verifiers.md#quasi-static-model).
/// @throws ConfigError when the energised network is split into islands (one imbalance per
/// system is modelled), or when the DAE has loads with constant-power or constant-current
/// shares (the model's loads are admittances).
inline QuasiStaticModel quasi_static_from_dae(const dynamics::DaeSystem& sys,
                                              const QuasiStaticOptions& o = {}) {
  if (sys.n_loads() > 0)
    throw ConfigError("quasi_static_from_dae: the DAE has " + std::to_string(sys.n_loads()) +
                      " loads with constant-power or constant-current shares; the quasi-static "
                      "model takes constant-impedance loads only");
  if (sys.n_islands() > 1)
    throw ConfigError("quasi_static_from_dae: the network is split into " +
                      std::to_string(sys.n_islands()) +
                      " energised islands; the model has one shared imbalance");
  const auto& g = sys.grid();
  const Index n = sys.n_bus();
  QuasiStaticModel m;
  m.base_mva = g.base_mva;
  m.y = Eigen::MatrixXcd::Zero(n, n);
  const auto& on = sys.branch_status();
  for (std::size_t k = 0; k < g.branches.size(); ++k) {
    const auto& b = g.branches[k];
    QuasiStaticBranch qb{b.from, b.to, b.yff, b.yft, b.ytf, b.ytt, on[k] != 0};
    m.branches.push_back(qb);
    if (!qb.on) continue;
    m.y(b.from, b.from) += b.yff;
    m.y(b.from, b.to) += b.yft;
    m.y(b.to, b.from) += b.ytf;
    m.y(b.to, b.to) += b.ytt;
  }
  for (Index i = 0; i < n; ++i)
    m.y(i, i) += g.shunt_pu[static_cast<std::size_t>(i)] +
                 sys.load_admittance()[static_cast<std::size_t>(i)];
  m.live = sys.bus_alive();
  dynamics::DaeSystem::VecC vb(n);
  sys.bus_voltages(sys.y(), vb);
  m.vm.resize(n);
  m.va.resize(n);
  for (Index i = 0; i < n; ++i) {
    m.vm[i] = m.live[static_cast<std::size_t>(i)] ? std::abs(vb[i]) : 0.0;
    m.va[i] = m.live[static_cast<std::size_t>(i)] ? std::arg(vb[i]) : 0.0;
  }
  m.regulated.assign(static_cast<std::size_t>(n), 0);
  double wsum = 0.0;
  for (Index u = 0; u < sys.n_units(); ++u) {
    const auto& un = sys.units()[static_cast<std::size_t>(u)];
    QuasiStaticUnit q;
    q.bus = g.gens[static_cast<std::size_t>(un.gen)].bus;
    q.in_service = un.in_service && m.live[static_cast<std::size_t>(q.bus)];
    if (q.in_service) {
      dynamics::Complex v, i;
      sys.unit_current(u, sys.x(), sys.y(), v, i);
      const dynamics::Complex s = v * std::conj(i) * (un.mbase_mva / g.base_mva);
      q.p_pu = s.real();
      q.q_pu = s.imag();
      double k = un.d_pu;
      if (un.governor >= 0) {
        const auto& gv = sys.tgov1()[static_cast<std::size_t>(un.governor)];
        k += (gv.r_pu > 0 ? 1.0 / gv.r_pu : 0.0) + gv.dt_pu;
      }
      q.weight = un.mbase_mva * k;
      if (un.governor >= 0) {
        // effective limits: widened at initialisation where the dispatch violates the data
        const auto& gc = sys.tgov1_const()[static_cast<std::size_t>(un.governor)];
        // the live output may sit a rounding error outside the widened limits: it is feasible
        q.p_lo_pu = std::min(gc.vmin * un.mbase_mva / g.base_mva, q.p_pu);
        q.p_hi_pu = std::max(gc.vmax * un.mbase_mva / g.base_mva, q.p_pu);
        // a unit at its valve limit takes no share of an imbalance (in either direction: the
        // linear model has one share per unit)
        if (q.p_pu >= q.p_hi_pu - 1e-9 || q.p_pu <= q.p_lo_pu + 1e-9) q.weight = 0.0;
      }
      wsum += q.weight;
      const double x_mbase = un.kind == dynamics::MachineKind::genrou
                                 ? sys.genrou()[static_cast<std::size_t>(un.machine)].xd
                                 : std::abs(un.z_mach.imag());
      q.x_pu = x_mbase * g.base_mva / un.mbase_mva;
      if (un.exciter >= 0 || !o.unexcited_behind_reactance || !(q.x_pu > 0)) {
        q.support = VoltageSupport::regulated;
        m.regulated[static_cast<std::size_t>(q.bus)] = 1;
      } else {
        q.support = VoltageSupport::behind_reactance;
        // E = V + j x I with I = conj(S / V) (system base)
        const dynamics::Complex vt = vb[q.bus];
        const dynamics::Complex e = vt + dynamics::Complex(0.0, q.x_pu) * std::conj(s / vt);
        q.e_pu = std::abs(e);
      }
    }
    m.units.push_back(q);
  }
  if (!(wsum > 0))
    throw ConfigError("quasi_static_from_dae: no in-service unit has a frequency response");
  for (auto& q : m.units) q.weight = q.in_service ? q.weight / wsum : 0.0;
  m.ref_bus = -1;
  for (const auto& q : m.units)
    if (q.in_service && m.regulated[static_cast<std::size_t>(q.bus)]) {
      m.ref_bus = q.bus;
      break;
    }
  if (m.ref_bus < 0)
    for (const auto& q : m.units)
      if (q.in_service) {
        m.ref_bus = q.bus;
        break;
      }
  return m;
}

}  // namespace gridshield::power
