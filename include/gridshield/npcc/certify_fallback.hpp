// SPDX-License-Identifier: MIT
// npcc::certify_fallback: does an AGC fallback keep the NPCC plant's damping
// (docs/controllers.md#certificate)?
//
// The sampled closed loop (npcc/small_signal_loop.hpp: the DAE linearised at the plant's current
// point, sampled with a zero-order hold at the AGC cycle, the AGC's unclipped law in the loop) is
// compared with the open loop (setpoints held). The fallback passes when it does not take
// damping away:
//   * every closed-loop mode with 0.1 <= f <= 2.5 Hz has zeta >= min(floor, zeta_open) - tol,
//     where zeta_open is the least damping of the open loop's modes in the same band (defaults
//     floor 0.03, tol 0.002: an AGC need not add damping the plant does not have, e.g. to a
//     local mode it cannot reach, but it must not make any band mode worse than that);
//   * the closed loop has no more eigenvalues with Re lambda > rhp_tol than the open loop.
// Reported beside the verdict: every band mode with zeta and area participation, the spectral
// abscissa (max Re lambda) of both loops, and the ACE recovery time after a reference load step,
// measured on the nonlinear plant (a fresh plant of the same configuration and topology; the step
// at NYISO's largest load bus, 1 s into the run, reactive part by eval::load_step_q_mvar):
// the time after the step from which the sum of the areas' regulated |ACE| (with the AGC's own
// bias) stays within `recovery_band` of its peak (or 1 MW), NaN when it does not within the
// horizon. The deadband, clips and ramp limits are outside the linear certificate; the recovery
// run has them all.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "gridshield/control/pid_agc.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/small_signal_loop.hpp"

namespace gridshield::npcc {

/// Settings of certify_fallback (see the file comment).
struct CertifyOptions {
  double f_lo_hz = 0.1, f_hi_hz = 2.5;  ///< the band whose modes are checked
  double zeta_floor = 0.03;             ///< damping a band mode may always have
  double tolerance = 0.002;             ///< slack on the damping test
  double rhp_tol_per_s = 1e-4;          ///< Re lambda above this counts as unstable, 1/s
  bool recovery = true;                 ///< run the nonlinear recovery test
  double step_mw = 100.0;               ///< reference load step, MW
  double step_at_s = 1.0;               ///< when, s after the start of the run
  double horizon_s = 60.0;              ///< run length, s
  double recovery_band = 0.1;           ///< fraction of the peak |ACE| sum
};

/// One band mode of a certified loop.
struct CertifiedMode {
  double freq_hz = 0.0;
  double zeta = 1.0;
  double re_per_s = 0.0;
  bool electromechanical = false, inter_area = false;
  std::string area1, area2;  ///< the two areas with the largest participation ("" = none)
  double share1 = 0.0, share2 = 0.0;
  /// "0.726 Hz, zeta -0.0215 (NYISO 0.61 / NEPOOL 0.30, inter-area)".
  [[nodiscard]] std::string describe() const {
    char b[200];
    std::snprintf(b, sizeof b, "%.3f Hz, zeta %.4f (%s %.2f / %s %.2f%s)", freq_hz, zeta,
                  area1.c_str(), share1, area2.c_str(), share2,
                  inter_area ? ", inter-area" : (electromechanical ? ", local" : ", control"));
    return b;
  }
};

/// What certify_fallback found.
struct FallbackCertificate {
  std::vector<CertifiedMode> closed_band;  ///< closed-loop modes in the band, by frequency
  std::vector<CertifiedMode> open_band;    ///< open-loop modes in the band
  CertifiedMode worst;                     ///< least-damped closed-loop band mode
  CertifiedMode open_worst;                ///< least-damped open-loop band mode
  CertifiedMode dominant;       ///< least-damped inter-area closed-loop band mode (reported)
  CertifiedMode open_dominant;  ///< the open loop's
  double required_zeta = 0.0;   ///< min(floor, open_worst.zeta) - tolerance
  double closed_abscissa = 0.0, open_abscissa = 0.0;  ///< max Re lambda, 1/s
  int closed_unstable = 0, open_unstable = 0;         ///< eigenvalues with Re > rhp_tol
  double ace_recovery_s = std::numeric_limits<double>::quiet_NaN();
  double ace_peak_mw = 0.0;  ///< peak of the |ACE| sum in the recovery run
  int recovery_plant_failures = 0;
  bool passed = false;
  std::string verdict;  ///< one line: why it passed or failed
};

namespace detail {
inline CertifiedMode certified_mode(const LoopMode& m, const LinearPlant& lp) {
  CertifiedMode c;
  c.freq_hz = m.freq_hz;
  c.zeta = m.damping_ratio;
  c.re_per_s = m.lambda.real();
  c.electromechanical = m.electromechanical;
  c.inter_area = m.inter_area;
  auto name = [&](Index a) {
    return a >= 0 && a < static_cast<Index>(lp.area_names.size())
               ? lp.area_names[static_cast<std::size_t>(a)]
               : std::string();
  };
  c.area1 = name(m.area1);
  c.area2 = name(m.area2);
  if (m.area1 >= 0) c.share1 = m.area_share[static_cast<std::size_t>(m.area1)];
  if (m.area2 >= 0) c.share2 = m.area_share[static_cast<std::size_t>(m.area2)];
  return c;
}
inline void band_modes(const std::vector<LoopMode>& modes, const LinearPlant& lp,
                       const CertifyOptions& o, std::vector<CertifiedMode>& band,
                       CertifiedMode& worst, CertifiedMode& dominant, double& abscissa,
                       int& unstable) {
  abscissa = -std::numeric_limits<double>::infinity();
  unstable = 0;
  worst = CertifiedMode{};
  worst.zeta = std::numeric_limits<double>::infinity();
  dominant = worst;
  for (const auto& m : modes) {
    abscissa = std::max(abscissa, m.lambda.real());
    // a complex pair is listed once (Im >= 0); count both of its eigenvalues
    if (m.lambda.real() > o.rhp_tol_per_s) unstable += m.lambda.imag() > 1e-9 ? 2 : 1;
    if (m.freq_hz < o.f_lo_hz || m.freq_hz > o.f_hi_hz) continue;
    band.push_back(certified_mode(m, lp));
    if (band.back().zeta < worst.zeta) worst = band.back();
    if (band.back().inter_area && band.back().zeta < dominant.zeta) dominant = band.back();
  }
}

/// The NYISO bus with the largest load (the reference step's bus).
inline Index reference_step_bus(const power::Network& net) {
  return eval::largest_load_bus(net, "NYISO");
}

/// The recovery run of the file comment; fills ace_recovery_s, ace_peak_mw and failures.
inline void recovery_run(const power::Npcc140Plant& live, const control::PidAgc& fallback,
                         const CertifyOptions& o, FallbackCertificate& c) {
  power::Npcc140Plant plant(live.config());
  using power::dynamics::Event;
  using power::dynamics::EventKind;
  const auto& on = live.dae().branch_status();
  for (std::size_t k = 0; k < on.size(); ++k)
    if (!on[k]) plant.schedule(Event{0.0, EventKind::branch_trip, static_cast<Index>(k)});
  for (Index u = 0; u < live.action_dim(); ++u)
    if (!live.dae().units()[static_cast<std::size_t>(u)].in_service)
      plant.schedule(Event{0.0, EventKind::unit_trip, u});
  eval::EpisodeSpec spec;
  spec.name = "certify-recovery";
  spec.steps = static_cast<int>(std::lround(o.horizon_s / live.config().control_period_s));
  const Index bus = reference_step_bus(live.network());
  Event e{o.step_at_s, EventKind::load_step, bus};
  e.p_mw = o.step_mw;
  e.q_mvar = eval::load_step_q_mvar(live.network(), o.step_mw);
  spec.events.push_back(e);
  control::PidAgc agc = fallback;
  const eval::EpisodeTrace tr = eval::run_episode(plant, agc, spec, live.config().control_period_s);
  c.recovery_plant_failures = tr.plant_failures;
  const auto& m = agc.model();
  const Index rows = tr.ace_mw.rows();
  VecX sum(rows);
  for (Index k = 0; k < rows; ++k) {
    double s = 0.0;
    for (Index a = 0; a < tr.ace_mw.cols(); ++a) {
      double v = tr.ace_mw(k, a);
      if (m.rebias_mw_per_hz.size() != 0)
        v += m.rebias_mw_per_hz[a] * (tr.f_coi_hz[static_cast<std::size_t>(k)] - m.f0_hz);
      s += std::abs(v);
    }
    sum[k] = s;
  }
  const double dt = tr.dt_s;
  const Index k0 = static_cast<Index>(std::lround(o.step_at_s / dt));
  c.ace_peak_mw = k0 < rows ? sum.tail(rows - k0).maxCoeff() : 0.0;
  const double band = std::max(o.recovery_band * c.ace_peak_mw, 1.0);
  if (tr.steps < spec.steps || rows == 0 || sum[rows - 1] > band) return;  // not recovered
  Index last_out = k0;
  for (Index k = k0; k < rows; ++k)
    if (sum[k] > band) last_out = k;
  c.ace_recovery_s = static_cast<double>(last_out + 1 - k0) * dt;
}
}  // namespace detail

/// The open loop's side of a certificate (computed once when many fallbacks are certified on
/// the same plant, e.g. by tune_agc).
struct OpenLoopBand {
  std::vector<CertifiedMode> band;
  CertifiedMode worst, dominant;
  double abscissa = 0.0;
  int unstable = 0;
};

/// @brief The open loop's band modes, abscissa and unstable count for `sp` (setpoints held).
inline OpenLoopBand open_loop_band(const LinearPlant& lp, const SampledPlant& sp,
                                   const CertifyOptions& o = {}) {
  OpenLoopBand b;
  detail::band_modes(loop_modes(open_loop(sp), lp), lp, o, b.band, b.worst, b.dominant, b.abscissa,
                     b.unstable);
  return b;
}

/// @brief The linear part of the certificate: the AGC `m` closed around `sp` (sampled at its
/// cycle) against the open loop `ol`; no recovery run.
inline FallbackCertificate certify_linear(const LinearPlant& lp, const SampledPlant& sp,
                                          const OpenLoopBand& ol, const control::PidAgcModel& m,
                                          const CertifyOptions& o = {}) {
  FallbackCertificate c;
  c.open_band = ol.band;
  c.open_worst = ol.worst;
  c.open_dominant = ol.dominant;
  c.open_abscissa = ol.abscissa;
  c.open_unstable = ol.unstable;
  detail::band_modes(loop_modes(agc_loop(lp, sp, m), lp), lp, o, c.closed_band, c.worst, c.dominant,
                     c.closed_abscissa, c.closed_unstable);
  c.required_zeta = std::min(o.zeta_floor, c.open_worst.zeta) - o.tolerance;
  const bool damped = c.worst.zeta >= c.required_zeta;
  const bool stable = c.closed_unstable <= c.open_unstable;
  c.passed = damped && stable;
  char b[400];
  if (!stable)
    std::snprintf(b, sizeof b,
                  "fails: %d eigenvalues with Re > %.0e 1/s (open loop %d; abscissa %.4g 1/s); "
                  "least-damped band mode %s, required zeta %.4f",
                  c.closed_unstable, o.rhp_tol_per_s, c.open_unstable, c.closed_abscissa,
                  c.worst.describe().c_str(), c.required_zeta);
  else if (!damped)
    std::snprintf(b, sizeof b, "fails: band mode %s below the required zeta %.4f",
                  c.worst.describe().c_str(), c.required_zeta);
  else
    std::snprintf(b, sizeof b, "passes: least-damped band mode %s >= required zeta %.4f",
                  c.worst.describe().c_str(), c.required_zeta);
  c.verdict = b;
  return c;
}

/// @brief Certificate of `fallback` on `plant` at the plant's current operating point (see the
/// file comment). Allocates and takes about half a second (a 353-state linearisation, two
/// eigen-decompositions and a 60 s nonlinear run): call it at construction, not in a loop.
/// @throws ConfigError when the linearisation or the eigen-decomposition fails.
inline FallbackCertificate certify_fallback(const power::Npcc140Plant& plant,
                                            const control::PidAgc& fallback,
                                            const CertifyOptions& o = {}) {
  const auto& m = fallback.model();
  const LinearPlant lp = linearise_plant(plant);
  const SampledPlant sp = sample_plant(lp, m.cycle_steps * m.dt_s);
  FallbackCertificate c = certify_linear(lp, sp, open_loop_band(lp, sp, o), m, o);
  if (o.recovery) detail::recovery_run(plant, fallback, o, c);
  return c;
}

}  // namespace gridshield::npcc
