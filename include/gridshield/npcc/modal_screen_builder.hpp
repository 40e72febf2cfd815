// SPDX-License-Identifier: MIT
// The modal screen (verify/modal_screen.hpp, docs/verifiers.md#modal) of the live NPCC plant and
// its AGC fallback: the sampled closed loop of npcc/small_signal_loop.hpp (linearise_plant,
// sample_plant, agc_loop) augmented with the policy's deviation from the fallback, one gain per
// area on the area's ACE, and the first-order sensitivity of every band inter-area mode to it.
//
//   auto modal = npcc::make_modal_screen(plant, fallback);
//   ShieldedController<Npcc140Plant, Policy, PidAgc, CertifiedCvu, CounterfactualTwin,
//                      ModalScreen> shield(plant, policy, fallback, cvu, twin, modal);
#pragma once

#include <cmath>
#include <complex>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

#include "gridshield/control/pid_agc.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/npcc/operating_point_watch.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/small_signal_loop.hpp"
#include "gridshield/verify/modal_screen.hpp"

namespace gridshield::npcc {

/// Settings of the NPCC modal screen (docs/verifiers.md#modal).
struct ModalSettings {
  double f_lo_hz = 0.1, f_hi_hz = 2.5;  ///< band of the tracked inter-area modes
  double zeta_floor = 0.03;  ///< floor_i = min(zeta_floor, ζ_i(fallback)) − tolerance − c ‖ĝ‖∞²
                             /// Certified error of the first-order ζ, c in |ζ_pred − ζ_exact| <= c
                             /// ‖ĝ‖∞², measured against
  /// exact eigen-solves for ‖g‖∞ <= gain_certified (test_unit_npcc_loop -tc='*first-order*',
  /// docs/verifiers.md#modal).
  double error_per_gain2 = 3.5;
  double tolerance = 0.002;     ///< margin of the damping test beside the error
  double gain_certified = 0.1;  ///< MW/MW, the range of the error measurement

  double window_s = 5.0;           ///< forgetting: β = 1 − control period / window_s
  double ridge_ace_mw = 5.0;       ///< ridge r = ridge_ace_mw² · window (calls)
  double deviation_tol_mw = 1e-6;  ///< ‖a_prop − a_cf‖_1 at or below this always passes
  /// ModalRefresher: re-linearise when the loads' conductance drifted by more than this (MW, 1-norm
  /// over the loads) since the last model; topology events always re-linearise.
  double refresh_load_drift_mw = 300.0;
};

/// The augmented sampled loop the screen linearises (exposed for tests and reports).
struct ModalLoop {
  LinearPlant lp;
  SampledLoop loop;  ///< Φ: [x; ē; I] (+ S, the accumulated deviation, for the incremental law)
  MatX b_d;          ///< n x 6: the loop's response to the areas' deviations Δ (MW)
  MatX c_d;          ///< 6 x n: the areas' ACE (MW)
};

/// @brief The fallback's sampled closed loop with the policy's deviation as an input
/// (docs/verifiers.md#modal). An area's deviation Δ_a is spread over its units by the fallback's
/// participation factors P (48 x 6). Position law: u_k = u_AGC,k + P Δ_k. Incremental law (the
/// fallback continues from the applied setpoints, so a deviation stays): u_k = u_AGC,k + P S_k,
/// S_k = S_{k−1} + Δ_k, six more states. Allocates (one linearisation).
/// @throws ConfigError when the fallback does not act every control step, or as agc_loop.
inline ModalLoop modal_loop(const power::Npcc140Plant& plant, const control::PidAgc& fallback) {
  const auto& m = fallback.model();
  const double dt = plant.config().control_period_s;
  if (m.cycle_steps != 1)
    throw ConfigError("npcc::modal_loop: the fallback must act every control step (cycle_steps " +
                      std::to_string(m.cycle_steps) + ")");
  ModalLoop ml;
  ml.lp = linearise_plant(plant);
  const SampledPlant sp = sample_plant(ml.lp, dt);
  const SampledLoop agc = agc_loop(ml.lp, sp, m);
  const Index nx = sp.phi.rows(), nu = sp.gamma.cols(), na = m.n_areas, nl = agc.phi.rows();
  MatX p = MatX::Zero(nu, na);
  for (Index i = 0; i < nu; ++i)
    p(i, m.unit_area[static_cast<std::size_t>(i)]) = m.participation[i];
  const MatX gp = sp.gamma * p;  // nx x na
  const bool incremental = m.law == control::AgcLaw::incremental;
  const Index n = incremental ? nl + na : nl;
  ml.loop = agc;
  ml.loop.name = agc.name + " + policy deviation";
  ml.loop.phi = MatX::Zero(n, n);
  ml.loop.phi.topLeftCorner(nl, nl) = agc.phi;
  ml.b_d = MatX::Zero(n, na);
  ml.b_d.topRows(nx) = gp;
  if (incremental) {
    ml.loop.phi.block(0, nl, nx, na) = gp;
    ml.loop.phi.block(nl, nl, na, na) = MatX::Identity(na, na);
    ml.b_d.bottomRows(na) = MatX::Identity(na, na);
  }
  ml.c_d = MatX::Zero(na, n);
  ml.c_d.leftCols(nx) = ml.lp.c_ace;
  return ml;
}

/// @brief The modal screen's model from a ModalLoop: the band inter-area modes (loop_modes'
/// classification) and their sensitivities. Allocates (two eigen-decompositions of the loop).
/// @throws ConfigError naming the field, when no inter-area mode lies in the band, or when the
/// eigen-decomposition fails.
inline verify::ModalScreenModel modal_screen_model(const ModalLoop& ml,
                                                   const ModalSettings& s = {}) {
  auto fail = [](const std::string& w) { throw ConfigError("ModalSettings." + w); };
  if (!(s.f_lo_hz >= 0) || !(s.f_hi_hz > s.f_lo_hz)) fail("f_lo_hz, f_hi_hz: need 0 <= lo < hi");
  if (!std::isfinite(s.zeta_floor)) fail("zeta_floor must be finite");
  if (!(s.error_per_gain2 >= 0) || !std::isfinite(s.error_per_gain2))
    fail("error_per_gain2 must be >= 0");
  if (!(s.tolerance >= 0) || !std::isfinite(s.tolerance)) fail("tolerance must be >= 0");
  if (!(s.gain_certified > 0)) fail("gain_certified must be > 0");
  const double dt = ml.loop.dt_s;
  if (!(s.window_s > dt) || !std::isfinite(s.window_s)) fail("window_s must exceed the period");
  if (!(s.ridge_ace_mw > 0) || !std::isfinite(s.ridge_ace_mw)) fail("ridge_ace_mw must be > 0");
  if (!(s.deviation_tol_mw >= 0)) fail("deviation_tol_mw must be >= 0");

  const std::vector<LoopMode> modes = loop_modes(ml.loop, ml.lp);
  Eigen::EigenSolver<MatX> es(ml.loop.phi, true);
  if (es.info() != Eigen::Success)
    throw ConfigError("npcc::modal_screen_model: eigen decomposition failed");
  const verify::CVec eig = es.eigenvalues();
  const verify::CMat v = es.eigenvectors();
  const verify::CMat w = v.inverse();
  std::vector<Index> idx;
  std::vector<double> branch, freq;
  for (const auto& md : modes) {
    if (!md.inter_area || md.freq_hz < s.f_lo_hz || md.freq_hz > s.f_hi_hz) continue;
    Index best = -1;
    double bd = std::numeric_limits<double>::infinity();
    for (Index i = 0; i < eig.size(); ++i)
      if (const double dd = std::abs(eig[i] - md.mu); dd < bd) {
        bd = dd;
        best = i;
      }
    idx.push_back(best);
    branch.push_back((md.lambda - std::log(eig[best]) / dt).imag());
    freq.push_back(md.freq_hz);
  }
  if (idx.empty()) throw ConfigError("npcc::modal_screen_model: no inter-area mode in the band");

  verify::ModalScreenModel m;
  const Index na = ml.c_d.rows();
  m.n_units = power::Npcc140Plant::kUnits;
  m.n_groups = na;
  m.unit_group.assign(static_cast<std::size_t>(m.n_units), -1);
  m.signal_offset = power::Npcc140Plant::kLayout.ace;
  m.dt_s = dt;
  verify::modal_sensitivities(m, eig, v, w, ml.b_d, ml.c_d, idx);
  const Index nm = m.mu.size();
  m.branch_rad_per_s = Eigen::Map<const VecX>(branch.data(), nm);
  m.freq_hz = Eigen::Map<const VecX>(freq.data(), nm);
  verify::modal_fill_derived(m);
  m.zeta_floor = s.zeta_floor;
  m.margin = s.tolerance;
  m.error_per_gain2 = s.error_per_gain2;
  m.gain_certified = s.gain_certified;
  m.forgetting = 1.0 - dt / s.window_s;
  m.ridge = s.ridge_ace_mw * s.ridge_ace_mw * (s.window_s / dt);
  m.deviation_tol_mw = s.deviation_tol_mw;
  return m;
}

/// @brief The modal screen's model at the live plant with `fallback` in the loop.
/// Allocates (~1 s on NPCC: a linearisation and two eigen-decompositions of ~370 states).
/// @throws as modal_loop and modal_screen_model.
inline verify::ModalScreenModel modal_screen_model(const power::Npcc140Plant& plant,
                                                   const control::PidAgc& fallback,
                                                   const ModalSettings& s = {}) {
  verify::ModalScreenModel m = modal_screen_model(modal_loop(plant, fallback), s);
  const auto& fm = fallback.model();
  for (Index i = 0; i < m.n_units; ++i)
    m.unit_group[static_cast<std::size_t>(i)] = fm.unit_area[static_cast<std::size_t>(i)];
  return m;
}

/// @brief The modal screen (stage 3) of the live plant and fallback.
/// @throws as modal_screen_model.
inline verify::ModalScreen make_modal_screen(const power::Npcc140Plant& plant,
                                             const control::PidAgc& fallback,
                                             const ModalSettings& s = {}) {
  return verify::ModalScreen(modal_screen_model(plant, fallback, s));
}

/// @brief Keeps a modal screen linearised at the live plant (docs/verifiers.md#modal): call
/// `maybe_refresh` between steps (it allocates when it refreshes: a linearisation and two
/// eigen-decompositions, ~0.5 s; not for the hot path). It re-linearises after every change of
/// branch or unit status (the modes and their sensitivities to the gain move with the network)
/// and when the loads' conductance drifted by more than `ModalSettings::refresh_load_drift_mw`.
/// The estimated law of the policy is kept across a refresh. A screen that is switched off
/// (`ModalScreen::off()`) is left off.
class ModalRefresher {
 public:
  ModalRefresher(const power::Npcc140Plant& plant, ModalSettings s)
      : s_(std::move(s)), watch_(plant) {}

  /// @return true when the screen was re-linearised. A model that cannot be formed (an islanded
  /// network, no inter-area mode in the band) keeps the previous one and counts a failure.
  bool maybe_refresh(verify::ModalScreen& modal, const power::Npcc140Plant& plant,
                     const control::PidAgc& fallback) {
    if (!modal.enabled() || !needs_refresh(plant)) return false;
    watch_.remember(plant);
    try {
      modal.refresh(modal_screen_model(plant, fallback, s_), true);
    } catch (const Error&) {
      ++failures_;
      return false;
    }
    ++refreshes_;
    return true;
  }

  [[nodiscard]] bool needs_refresh(const power::Npcc140Plant& plant) const {
    return watch_.moved(plant, s_.refresh_load_drift_mw);
  }

  [[nodiscard]] int refreshes() const noexcept { return refreshes_; }
  [[nodiscard]] int failures() const noexcept { return failures_; }

 private:
  ModalSettings s_;
  OperatingPointWatch watch_;
  int refreshes_ = 0, failures_ = 0;
};

}  // namespace gridshield::npcc
