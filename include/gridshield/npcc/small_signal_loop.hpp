// SPDX-License-Identifier: MIT
// npcc small-signal analysis of the sampled closed loop: the linearised NPCC plant with its
// setpoint inputs and measured outputs, its exact zero-order-hold discretisation over one
// control period, the closed-loop maps with the PID/AGC and the LQR in the loop, and the modes
// (eigenvalue, frequency, damping, participation by area) of any such map
// (docs/evaluation.md#damping).
//
// Linear plant at the operating point (x0, y0) of `plant.dae()`:
//   dx/dt = A x + B u,   A = f_x - f_y g_y^{-1} g_x (power::state_matrix),
//   B = df/dP_ref per MW of setpoint (a unit's setpoint moves its TGOV1 reference or its Pm-lag
//   target by 1/MBASE p.u. per MW, as Npcc140Plant::step does),
//   outputs f_coi, area frequencies, net interchange per area, with y eliminated through
//   g(x, y) = 0 (y = Y_red^{-1} I_N(x)): C = d m(x, y(x)) / dx by central differences.
// The plant holds a setpoint for the whole control period (dt = 0.1 s), so the sampled plant is
// x_{k+1} = Phi x_k + Gamma u_k with Phi = e^{A dt}, Gamma = int_0^dt e^{A s} ds B, both read
// from the exponential of [[A, B], [0, 0]] dt (exact ZOH; the plant's trapezoidal rule at
// h = 1/60 s differs from it by a relative phase error of order (lambda h)^2/12, 0.3 % at 2.5 Hz).
// Controller laws in the loop are the small-signal (unclipped) forms of control::PidAgc and
// control::LqrController; their memories (integrators, previous ACE) become extra states.
// The eigenvalues mu of the sampled map give lambda = ln(mu)/dt + j 2 pi m/dt; the branch m is
// chosen so that Im lambda is closest to the Rayleigh quotient v_x^H A v_x / v_x^H v_x of the
// plant part of the eigenvector, which un-aliases modes above the 5 Hz Nyquist frequency (applied
// when the plant part holds at least a quarter of the unit-norm eigenvector; modes living in the
// controller's memories keep the principal branch).
// Participation factors p_k = |w_k v_k| (W = V^{-1}) are summed by area over the rotor-angle
// and speed states: a mode is electromechanical when those states carry >= 30 % of its
// participation, inter-area when its second-largest area carries >= 20 % of that part.
#pragma once

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/MatrixFunctions>

#include "gridshield/control/pid_agc.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/power/dynamics/dae.hpp"
#include "gridshield/power/small_signal.hpp"

namespace gridshield::npcc {

/// The linearised plant with inputs and outputs (see the file comment).
struct LinearPlant {
  MatX a;                         ///< nx x nx, 1/s
  MatX b;                         ///< nx x 48, state rate per MW of setpoint
  MatX c_f;                       ///< 1 x nx, Delta f_coi (Hz) per state unit
  MatX c_area_f;                  ///< 6 x nx, Delta area frequency (Hz)
  MatX c_tie;                     ///< 6 x nx, Delta net interchange per area (MW, export positive)
  MatX c_ace;                     ///< 6 x nx, Delta ACE_a = Delta tie_a - 10 B_a Delta f_coi (MW)
  MatX e_omega;                   ///< 48 x nx, selects the speed deviation of each unit (p.u.)
  std::vector<Index> state_area;  ///< area (0..5) of each state
  std::vector<std::uint8_t> state_em;  ///< 1 for rotor-angle and speed states
  std::vector<std::string> state_names;
  std::vector<std::string> area_names;  ///< 6, trimmed
};

/// Measurements the linearisation differentiates: [f_coi; f_area (6); tie (6)].
inline VecX loop_measurements(const power::Npcc140Plant& plant,
                              const power::dynamics::DaeSystem& sys, const VecX& x, const VecX& y) {
  const Index na = power::Npcc140Plant::kAreas;
  VecX m = VecX::Zero(1 + 2 * na);
  double num = 0, den = 0;
  VecX an = VecX::Zero(na), ad = VecX::Zero(na);
  for (Index k = 0; k < sys.n_units(); ++k) {
    const auto& un = sys.units()[static_cast<std::size_t>(k)];
    if (!un.in_service) continue;
    const double w = un.h_s * un.mbase_mva;
    num += w * x[un.off + 1];
    den += w;
    const Index a = plant.unit_area()[static_cast<std::size_t>(k)];
    an[a] += w * x[un.off + 1];
    ad[a] += w;
  }
  const double f0 = sys.grid().f_hz;
  m[0] = f0 * (1.0 + num / den);
  for (Index a = 0; a < na; ++a) m[1 + a] = f0 * (1.0 + (ad[a] > 0 ? an[a] / ad[a] : 0.0));
  power::dynamics::DaeSystem::VecC v(sys.n_bus());
  sys.bus_voltages(y, v);
  const double base = plant.network().base_mva;
  const auto& on = sys.branch_status();
  for (std::size_t k = 0; k < sys.grid().branches.size(); ++k) {
    if (!on[k]) continue;
    const auto& b = sys.grid().branches[k];
    const Index af = plant.bus_area()[static_cast<std::size_t>(b.from)];
    const Index at = plant.bus_area()[static_cast<std::size_t>(b.to)];
    if (af == at) continue;
    const auto vf = v[b.from], vt = v[b.to];
    m[1 + na + af] += (vf * std::conj(b.yff * vf + b.yft * vt)).real() * base;
    m[1 + na + at] += (vt * std::conj(b.ytf * vf + b.ytt * vt)).real() * base;
  }
  return m;
}

/// @brief Linearise `plant` at its current DAE point (normally the initial one).
/// @throws ConfigError when the plant has no units or a derivative is not finite.
inline LinearPlant linearise_plant(const power::Npcc140Plant& plant, double eps = 1e-6) {
  const auto& sys0 = plant.dae();
  power::dynamics::DaeSystem sys = sys0;  // a copy: solve_algebraic and references are mutated
  const VecX x0 = sys0.x(), y0 = sys0.y();
  const Index nx = sys.n_states(), nu = sys.n_units(), na = power::Npcc140Plant::kAreas;
  LinearPlant lp;
  lp.a = power::state_matrix(sys0, x0, y0, eps);
  lp.state_names = sys0.state_names();
  // B: df/dP_ref, per MW
  lp.b = MatX::Zero(nx, nu);
  VecX fp(nx), fm(nx);
  power::dynamics::DaeSystem::VecC inj(sys.n_gen_bus());
  for (Index u = 0; u < nu; ++u) {
    const auto& un = sys.units()[static_cast<std::size_t>(u)];
    const double r0 = un.p_ref, d = eps * std::max(1.0, std::abs(r0));
    sys.set_unit_reference(u, r0 + d);
    sys.eval_f(x0, y0, fp, inj);
    sys.set_unit_reference(u, r0 - d);
    sys.eval_f(x0, y0, fm, inj);
    sys.set_unit_reference(u, r0);
    lp.b.col(u) = (fp - fm) / (2 * d) / un.mbase_mva;
  }
  // C: outputs through y(x)
  MatX c(1 + 2 * na, nx);
  VecX xp = x0, yp = y0;
  for (Index k = 0; k < nx; ++k) {
    const double d = eps * std::max(1.0, std::abs(x0[k]));
    xp[k] = x0[k] + d;
    sys.solve_algebraic(xp, yp);
    const VecX mp = loop_measurements(plant, sys, xp, yp);
    xp[k] = x0[k] - d;
    sys.solve_algebraic(xp, yp);
    const VecX mm = loop_measurements(plant, sys, xp, yp);
    xp[k] = x0[k];
    c.col(k) = (mp - mm) / (2 * d);
  }
  if (!lp.a.allFinite() || !lp.b.allFinite() || !c.allFinite())
    throw ConfigError("npcc::linearise_plant: a derivative is not finite");
  lp.c_f = c.topRows(1);
  lp.c_area_f = c.middleRows(1, na);
  lp.c_tie = c.bottomRows(na);
  const double bias = plant.config().ace_bias_mw_per_0p1hz;
  const MatX ones = MatX::Ones(na, 1);
  lp.c_ace = lp.c_tie - (10.0 * bias) * (ones * lp.c_f);
  lp.e_omega = MatX::Zero(nu, nx);
  lp.state_area.assign(static_cast<std::size_t>(nx), 0);
  lp.state_em.assign(static_cast<std::size_t>(nx), 0);
  for (Index u = 0; u < nu; ++u) {
    const auto& un = sys.units()[static_cast<std::size_t>(u)];
    lp.e_omega(u, un.off + 1) = 1.0;
    for (int s = 0; s < un.n; ++s) {
      const auto k = static_cast<std::size_t>(un.off + s);
      lp.state_area[k] = plant.unit_area()[static_cast<std::size_t>(u)];
      const std::string& nm = lp.state_names[k];
      const auto ends = [&](const char* t) {
        const std::string suf(t);
        return nm.size() >= suf.size() && nm.compare(nm.size() - suf.size(), suf.size(), suf) == 0;
      };
      lp.state_em[k] = (ends(".delta") || ends(".dw")) ? 1 : 0;
    }
  }
  for (const auto& ar : plant.network().areas) {
    std::string s = ar.name;
    while (!s.empty() && s.back() == ' ') s.pop_back();
    lp.area_names.push_back(s);
  }
  return lp;
}

/// The plant sampled with a zero-order hold over `dt_s`.
struct SampledPlant {
  MatX phi;    ///< nx x nx
  MatX gamma;  ///< nx x 48
  double dt_s = 0.1;
};

/// @brief Exact ZOH discretisation: exp([[A, B], [0, 0]] dt) = [[Phi, Gamma], [0, I]].
inline SampledPlant sample_plant(const LinearPlant& lp, double dt_s) {
  const Index nx = lp.a.rows(), nu = lp.b.cols();
  MatX m = MatX::Zero(nx + nu, nx + nu);
  m.topLeftCorner(nx, nx) = lp.a * dt_s;
  m.topRightCorner(nx, nu) = lp.b * dt_s;
  const MatX e = m.exp();
  SampledPlant sp;
  sp.phi = e.topLeftCorner(nx, nx);
  sp.gamma = e.topRightCorner(nx, nu);
  sp.dt_s = dt_s;
  return sp;
}

/// A sampled closed loop: x_{k+1} = phi x_k, the first n_plant states being the plant's.
struct SampledLoop {
  std::string name;
  MatX phi;
  Index n_plant = 0;
  double dt_s = 0.1;
};

/// @brief The plant with its setpoints held (no secondary control).
inline SampledLoop open_loop(const SampledPlant& sp) {
  return SampledLoop{"open loop", sp.phi, sp.phi.rows(), sp.dt_s};
}

/// @brief The AGC in the loop (control::pid_agc_act without clips or deadband, after its first
/// step): either law, either bias, any filter. `sp` must be sampled at the AGC's cycle
/// N dt (sample_plant(lp, N dt)): the setpoints are held between its acts.
///
/// Controller states: ē_{k-1} (filtered ACE, 6, MW) and I_{k-1} (its integral, 6, MW s). With
/// e_k = C_e x_k (C_e = C_ace re-biased: row a plus rebias_a C_f), T = N dt, α the filter gain:
///   ē_k = (1 - α) ē_{k-1} + α e_k,   I_k = I_{k-1} + T ē_k,
///   u_k = -P [kp ē_k + ki I_k + kd (ē_k - ē_{k-1}) / T]
/// where P (48 x 6) holds the participation factors. The incremental law sums its increments to
/// the same u_k (plus the constant dispatch it started from), so both laws have this map.
inline SampledLoop agc_loop(const LinearPlant& lp, const SampledPlant& sp,
                            const control::PidAgcModel& m) {
  const Index nx = sp.phi.rows(), nu = sp.gamma.cols(), na = m.n_areas;
  if (nu != m.p_min_mw.size() || lp.c_ace.rows() != na)
    throw ConfigError("npcc::agc_loop: the AGC model does not fit the plant");
  const double t = sp.dt_s, al = m.filter_gain;
  if (std::abs(t - m.cycle_steps * m.dt_s) > 1e-9)
    throw ConfigError("npcc::agc_loop: sample the plant at the AGC cycle (" +
                      std::to_string(m.cycle_steps * m.dt_s) + " s), not " + std::to_string(t) +
                      " s");
  MatX ce = lp.c_ace;
  if (m.rebias_mw_per_hz.size() == na)
    for (Index a = 0; a < na; ++a) ce.row(a) += m.rebias_mw_per_hz[a] * lp.c_f.row(0);
  MatX p = MatX::Zero(nu, na);
  for (Index i = 0; i < nu; ++i)
    p(i, m.unit_area[static_cast<std::size_t>(i)]) = m.participation[i];
  const MatX gp = sp.gamma * p;                 // nx x na
  const double g = m.kp + m.ki * t + m.kd / t;  // gain on ē_k
  SampledLoop l;
  l.name = m.law == control::AgcLaw::position && m.filter_s == 0 ? "PID/AGC" : "AGC";
  l.n_plant = nx;
  l.dt_s = t;
  l.phi = MatX::Zero(nx + 2 * na, nx + 2 * na);
  l.phi.topLeftCorner(nx, nx) = sp.phi - (g * al) * gp * ce;
  l.phi.block(0, nx, nx, na) = -(g * (1.0 - al) - m.kd / t) * gp;
  l.phi.block(0, nx + na, nx, na) = -m.ki * gp;
  l.phi.block(nx, 0, na, nx) = al * ce;
  l.phi.block(nx, nx, na, na) = (1.0 - al) * MatX::Identity(na, na);
  l.phi.block(nx + na, 0, na, nx) = (t * al) * ce;
  l.phi.block(nx + na, nx, na, na) = (t * (1.0 - al)) * MatX::Identity(na, na);
  l.phi.block(nx + na, nx + na, na, na) = MatX::Identity(na, na);
  return l;
}

/// @brief The paper's PID/AGC in the loop: agc_loop (its states: ACE_{k-1} and I_{k-1}).
inline SampledLoop pid_loop(const LinearPlant& lp, const SampledPlant& sp,
                            const control::PidAgcModel& m) {
  return agc_loop(lp, sp, m);
}

/// @brief LQR in the loop (control::LqrController without clips, with measured unit speeds).
///
/// Controller state: S_{k-1} = integral of sum ACE (MW s). With S_k = S_{k-1} + dt 1^T C_ace x_k:
///   u_k = -K [C_f x_k; S_k; E_omega x_k],  K = [K_f, K_S, K_omega] (48 x 50).
inline SampledLoop lqr_loop(const LinearPlant& lp, const SampledPlant& sp, const MatX& k) {
  const Index nx = sp.phi.rows(), nu = sp.gamma.cols();
  if (k.rows() != nu || k.cols() != nu + 2)
    throw ConfigError("npcc::lqr_loop: the gain must be 48 x 50");
  const double dt = sp.dt_s;
  const MatX sum_ace = MatX::Ones(1, lp.c_ace.rows()) * lp.c_ace;  // 1 x nx
  const MatX kx = k.col(0) * lp.c_f + dt * k.col(1) * sum_ace + k.rightCols(nu) * lp.e_omega;
  SampledLoop l;
  l.name = "LQR";
  l.n_plant = nx;
  l.dt_s = dt;
  l.phi = MatX::Zero(nx + 1, nx + 1);
  l.phi.topLeftCorner(nx, nx) = sp.phi - sp.gamma * kx;
  l.phi.block(0, nx, nx, 1) = -sp.gamma * k.col(1);
  l.phi.block(nx, 0, 1, nx) = dt * sum_ace;
  l.phi(nx, nx) = 1.0;
  return l;
}

/// One mode of a sampled loop.
struct LoopMode {
  std::complex<double> mu;         ///< eigenvalue of the sampled map
  std::complex<double> lambda;     ///< continuous equivalent (un-aliased), 1/s
  double freq_hz = 0.0;            ///< |Im lambda| / 2pi
  double damping_ratio = 1.0;      ///< -Re lambda / |lambda|
  double em_share = 0.0;           ///< participation of rotor-angle and speed states (fraction)
  std::vector<double> area_share;  ///< per area, of the electromechanical participation
  Index area1 = -1, area2 = -1;    ///< the two areas with the largest shares
  bool electromechanical = false;
  bool inter_area = false;
  Index top_state = -1;  ///< the most participating state (plant state index)
};

/// @brief Every mode of `loop` (one per conjugate pair: Im lambda >= 0).
inline std::vector<LoopMode> loop_modes(const SampledLoop& loop, const LinearPlant& lp,
                                        double em_threshold = 0.30, double inter_threshold = 0.20) {
  Eigen::EigenSolver<MatX> es(loop.phi, true);
  if (es.info() != Eigen::Success)
    throw ConfigError("npcc::loop_modes: eigen decomposition failed");
  const Eigen::VectorXcd mu = es.eigenvalues();
  const Eigen::MatrixXcd v = es.eigenvectors();
  const Eigen::MatrixXcd w = v.inverse();
  const Index n = loop.phi.rows(), nx = loop.n_plant;
  const Index na = static_cast<Index>(lp.area_names.size());
  const double dt = loop.dt_s, two_pi = 2.0 * std::numbers::pi;
  const Eigen::MatrixXcd ac = lp.a.cast<std::complex<double>>();
  std::vector<LoopMode> out;
  for (Index i = 0; i < n; ++i) {
    LoopMode md;
    md.mu = mu[i];
    if (std::abs(mu[i]) < 1e-300) continue;
    std::complex<double> lam = std::log(mu[i]) / dt;
    const Eigen::VectorXcd vx = v.col(i).head(nx);
    const double vn = vx.squaredNorm();
    if (vn >= 0.25) {  // eigenvectors have unit norm: the plant carries most of this mode
      const std::complex<double> rq = vx.dot(ac * vx) / vn;  // v^H A v / v^H v
      const double period = two_pi / dt;
      const double m = std::round((rq.imag() - lam.imag()) / period);
      lam += std::complex<double>(0.0, m * period);
    }
    if (lam.imag() < -1e-9) continue;  // the conjugate represents the pair
    md.lambda = lam;
    md.freq_hz = std::abs(lam.imag()) / two_pi;
    const double mag = std::abs(lam);
    md.damping_ratio = mag > 1e-12 ? -lam.real() / mag : 1.0;
    double total = 0.0, em = 0.0, best = -1.0;
    md.area_share.assign(static_cast<std::size_t>(na), 0.0);
    for (Index k = 0; k < n; ++k) {
      const double p = std::abs(w(i, k) * v(k, i));
      total += p;
      if (k >= nx) continue;
      if (p > best) {
        best = p;
        md.top_state = k;
      }
      if (lp.state_em[static_cast<std::size_t>(k)]) {
        em += p;
        md.area_share[static_cast<std::size_t>(lp.state_area[static_cast<std::size_t>(k)])] += p;
      }
    }
    md.em_share = total > 0 ? em / total : 0.0;
    if (em > 0)
      for (auto& s : md.area_share) s /= em;
    std::vector<Index> order(static_cast<std::size_t>(na));
    for (Index a = 0; a < na; ++a) order[static_cast<std::size_t>(a)] = a;
    std::sort(order.begin(), order.end(), [&](Index a, Index b) {
      return md.area_share[static_cast<std::size_t>(a)] >
             md.area_share[static_cast<std::size_t>(b)];
    });
    md.area1 = order[0];
    md.area2 = na > 1 ? order[1] : -1;
    md.electromechanical = md.em_share >= em_threshold;
    md.inter_area = md.electromechanical && md.area2 >= 0 &&
                    md.area_share[static_cast<std::size_t>(md.area2)] >= inter_threshold;
    out.push_back(std::move(md));
  }
  std::sort(out.begin(), out.end(), [](const LoopMode& a, const LoopMode& b) {
    return a.freq_hz != b.freq_hz ? a.freq_hz < b.freq_hz : a.lambda.real() < b.lambda.real();
  });
  return out;
}

/// Summary of a loop's electromechanical band.
struct DampingSummary {
  const LoopMode* dominant = nullptr;      ///< least-damped inter-area mode in the band
  const LoopMode* least_damped = nullptr;  ///< least-damped electromechanical mode in the band
  double max_real = 0.0;                   ///< max Re lambda over all modes, 1/s
  int band_modes = 0;                      ///< electromechanical modes in the band
};

/// @brief Dominant (least-damped inter-area) and least-damped modes with f in [f_lo, f_hi].
inline DampingSummary summarise_damping(const std::vector<LoopMode>& modes, double f_lo_hz = 0.1,
                                        double f_hi_hz = 2.5) {
  DampingSummary s;
  s.max_real = -1e300;
  for (const auto& m : modes) {
    s.max_real = std::max(s.max_real, m.lambda.real());
    if (!(m.freq_hz >= f_lo_hz && m.freq_hz <= f_hi_hz) || !m.electromechanical) continue;
    ++s.band_modes;
    if (!s.least_damped || m.damping_ratio < s.least_damped->damping_ratio) s.least_damped = &m;
    if (m.inter_area && (!s.dominant || m.damping_ratio < s.dominant->damping_ratio))
      s.dominant = &m;
  }
  return s;
}

}  // namespace gridshield::npcc
