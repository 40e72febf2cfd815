// SPDX-License-Identifier: MIT
// Evaluation metrics of docs/evaluation.md#metrics on plain trajectories (f_coi, ACE per area,
// dispatch), offline.
#pragma once

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <unsupported/Eigen/FFT>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"

/// Metrics take recorded trajectories sampled every dt_s (the control period): frequency as a
/// vector (T samples, Hz), ACE as a T×n_areas matrix (MW), dispatch as a T×n_units matrix
/// (MW). They allocate and may throw ConfigError on bad input; they are not hot-path code.
namespace gridshield::eval {

namespace detail {
inline void require(bool ok, const std::string& what) {
  if (!ok) throw ConfigError("eval::" + what);
}
}  // namespace detail

/// @brief Frequency nadir: min_t f(t), Hz. @throws ConfigError if empty or non-finite.
inline double frequency_nadir_hz(const Eigen::Ref<const VecX>& f_hz) {
  detail::require(f_hz.size() > 0 && f_hz.allFinite(), "frequency_nadir_hz: empty or non-finite");
  return f_hz.minCoeff();
}

/// @brief ACE integral ∫ Σ_a |ACE_a| dt ≈ Σ_t Σ_a |ACE_a(t)| dt, MW·s (docs/evaluation.md#metrics).
/// Rectangle rule on samples held over each control period (zero-order hold: the plant sees
/// each ACE for dt).
inline double ace_integral_mw_s(const Eigen::Ref<const MatX>& ace_mw, double dt_s) {
  detail::require(dt_s > 0 && ace_mw.allFinite(), "ace_integral_mw_s: dt <= 0 or non-finite");
  return ace_mw.cwiseAbs().sum() * dt_s;
}

/// @brief Spectral energy of Δf = f − f_nominal in the band [f_lo, f_hi] Hz, Hz²·s.
///
/// E_band = (dt/N) Σ_{k: f_lo ≤ |ν_k| ≤ f_hi} |X_k|², X = DFT(Δf) (Eigen FFT, unnormalised
/// forward transform), ν_k = k/(N dt) (negative frequencies for k > N/2 counted too).
/// Window: rectangular (none), no detrending: by Parseval the full band gives exactly
/// Σ Δf² dt, the energy of the sampled signal, so the band energy is its share in
/// [f_lo, f_hi]. With N samples at dt the resolution is 1/(N dt) (0.025 Hz for 400 × 0.1 s);
/// the Nyquist frequency 1/(2dt) = 5 Hz at dt = 0.1 s covers the 2 Hz band edge.
inline double spectral_energy_hz2_s(const Eigen::Ref<const VecX>& f_hz, double dt_s,
                                    double f_nominal_hz = 60.0, double f_lo_hz = 0.1,
                                    double f_hi_hz = 2.0) {
  detail::require(f_hz.size() > 1 && f_hz.allFinite() && dt_s > 0 && f_lo_hz <= f_hi_hz,
                  "spectral_energy_hz2_s: need >= 2 finite samples, dt > 0, f_lo <= f_hi");
  const Index n = f_hz.size();
  std::vector<double> x(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) x[static_cast<std::size_t>(i)] = f_hz[i] - f_nominal_hz;
  std::vector<std::complex<double>> spec;
  Eigen::FFT<double> fft;
  fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);  // k = 0..N/2 of a real signal
  fft.fwd(spec, x);
  const double df = 1.0 / (static_cast<double>(n) * dt_s);
  double e = 0.0;
  for (std::size_t k = 0; k < spec.size(); ++k) {
    const double nu = static_cast<double>(k) * df;
    if (nu < f_lo_hz - 1e-12 || nu > f_hi_hz + 1e-12) continue;
    // k and N − k carry the same energy, except DC and (N even) the Nyquist bin
    const bool single = k == 0 || (n % 2 == 0 && static_cast<Index>(k) == n / 2);
    e += (single ? 1.0 : 2.0) * std::norm(spec[k]);
  }
  return e * dt_s / static_cast<double>(n);
}

/// @brief Maximum |ROCOF|, Hz/s: max_k |f[k+m] − f[k]| / (m dt) with m = max(1,
/// round(window_s / dt)), a difference over a sliding window of window_s (default 0.5 s, the
/// measurement window commonly used for RoCoF relays; window_s ≤ dt gives the one-sample
/// backward difference). Longer windows filter measurement noise and inter-area swings.
inline double max_abs_rocof_hz_per_s(const Eigen::Ref<const VecX>& f_hz, double dt_s,
                                     double window_s = 0.5) {
  detail::require(f_hz.size() > 1 && f_hz.allFinite() && dt_s > 0,
                  "max_abs_rocof_hz_per_s: need >= 2 finite samples and dt > 0");
  const Index m = std::max<Index>(1, static_cast<Index>(std::lround(window_s / dt_s)));
  if (m >= f_hz.size())
    return std::abs(f_hz[f_hz.size() - 1] - f_hz[0]) /
           (static_cast<double>(f_hz.size() - 1) * dt_s);
  double best = 0.0;
  for (Index k = 0; k + m < f_hz.size(); ++k)
    best = std::max(best, std::abs(f_hz[k + m] - f_hz[k]) / (static_cast<double>(m) * dt_s));
  return best;
}

/// @brief Quadratic cost curves per unit: C_i(P) = α_i + β_i P + γ_i P², $/h with P in MW
/// (α $/h, β $/MWh, γ $/MW²h).
struct CostCurves {
  VecX alpha, beta, gamma;
};

/// @brief Dispatch cost over an episode, $: Σ_t Σ_i C_i(P_i(t)) · dt/3600 (each sample held
/// for dt seconds). @param dispatch_mw T×n. @throws ConfigError on size mismatch / NaN.
inline double dispatch_cost_usd(const Eigen::Ref<const MatX>& dispatch_mw, const CostCurves& c,
                                double dt_s) {
  const Index n = dispatch_mw.cols();
  detail::require(c.alpha.size() == n && c.beta.size() == n && c.gamma.size() == n,
                  "dispatch_cost_usd: cost curves need " + std::to_string(n) + " units");
  detail::require(dt_s > 0 && dispatch_mw.allFinite(), "dispatch_cost_usd: dt <= 0 or NaN");
  double usd_h = 0.0;
  for (Index t = 0; t < dispatch_mw.rows(); ++t)
    for (Index i = 0; i < n; ++i) {
      const double p = dispatch_mw(t, i);
      usd_h += c.alpha[i] + c.beta[i] * p + c.gamma[i] * p * p;
    }
  return usd_h * dt_s / 3600.0;
}

/// @brief Who intervened, per step (plain flags recorded by the runner).
struct InterventionSummary {
  Index steps = 0;
  Index fallback_steps = 0;  ///< the fallback acted
  Index cvu_rejects = 0;     ///< stage 1 rejected
  Index twin_rejects = 0;    ///< stage 2 rejected (only steps stage 1 passed reach it)
  Index cvu_repairs = 0;     ///< stage 1 repaired (clipped) and passed
  double rate() const noexcept { return steps ? double(fallback_steps) / double(steps) : 0.0; }
  double cvu_rate() const noexcept { return steps ? double(cvu_rejects) / double(steps) : 0.0; }
  double twin_rate() const noexcept { return steps ? double(twin_rejects) / double(steps) : 0.0; }
};

/// @brief Intervention rate = share of steps where the fallback acted
/// (docs/controllers.md#records), with the
/// CVU / twin split. Each span has one entry per step (non-zero = true).
inline InterventionSummary intervention_summary(std::span<const std::uint8_t> fallback_acted,
                                                std::span<const std::uint8_t> cvu_rejected,
                                                std::span<const std::uint8_t> twin_rejected,
                                                std::span<const std::uint8_t> cvu_repaired = {}) {
  detail::require(cvu_rejected.size() == fallback_acted.size() &&
                      twin_rejected.size() == fallback_acted.size() &&
                      (cvu_repaired.empty() || cvu_repaired.size() == fallback_acted.size()),
                  "intervention_summary: flag arrays differ in length");
  InterventionSummary s;
  s.steps = static_cast<Index>(fallback_acted.size());
  for (std::size_t t = 0; t < fallback_acted.size(); ++t) {
    s.fallback_steps += fallback_acted[t] != 0;
    s.cvu_rejects += cvu_rejected[t] != 0;
    s.twin_rejects += twin_rejected[t] != 0;
    if (!cvu_repaired.empty()) s.cvu_repairs += cvu_repaired[t] != 0;
  }
  return s;
}

/// @brief Mean and sample standard deviation (n − 1 denominator; 0 for one value).
struct MeanStd {
  double mean = 0.0, std = 0.0;
  Index n = 0;
};
inline MeanStd mean_std(std::span<const double> v) {
  detail::require(!v.empty(), "mean_std: no values");
  MeanStd r;
  r.n = static_cast<Index>(v.size());
  for (double x : v) r.mean += x;
  r.mean /= double(v.size());
  double ss = 0.0;
  for (double x : v) ss += (x - r.mean) * (x - r.mean);
  r.std = v.size() > 1 ? std::sqrt(ss / double(v.size() - 1)) : 0.0;
  return r;
}

/// @brief NERC BAL-001-2 constants for a 60 Hz system.
///
/// ε1 = 0.018 Hz is the Eastern Interconnection's CPS1 frequency bound (BAL-001-2,
/// Attachment 1 table; NPCC's New England, New York and Ontario areas are Eastern
/// Interconnection members). FTL (frequency trigger limit) = F_S ± 3 ε1 = 60 ± 0.054 Hz as
/// BAL-001-2 defines it (Attachment 2). The task brief quoted ±0.036 Hz (= 2 ε1): set
/// `ftl_hz` to 0.036 to reproduce that choice; our default follows the standard.
struct NercParams {
  double f_sched_hz = 60.0;
  double epsilon1_hz = 0.018;
  double ftl_hz = 3.0 * 0.018;
  double averaging_s = 60.0;  ///< CPS1 averaging interval: one clock minute
};

/// @brief CPS1 per area, percent (BAL-001-2 R1):
///   for each averaging interval i (clock minute; a trailing partial minute counts with the
///   samples it has): CF_i = (mean ACE_i / (−10 B)) · mean ΔF_i, ΔF = F_A − F_S;
///   CF = mean_i CF_i / ε1²;  CPS1 = (2 − CF) · 100 %.
/// B in MW/0.1 Hz, negative (NERC sign), ACE with the sign of docs/observation.md#ace. A 40 s
/// episode is a single (partial) interval, so CPS1 then reflects the episode average. @return per
/// area.
inline VecX cps1_percent(const Eigen::Ref<const VecX>& f_hz, const Eigen::Ref<const MatX>& ace_mw,
                         double dt_s, const Eigen::Ref<const VecX>& bias_mw_per_0p1hz,
                         const NercParams& np = {}) {
  const Index t_n = f_hz.size(), na = ace_mw.cols();
  detail::require(ace_mw.rows() == t_n && t_n > 0 && dt_s > 0 && bias_mw_per_0p1hz.size() == na,
                  "cps1_percent: ACE must be T x n_areas with one bias per area");
  detail::require((bias_mw_per_0p1hz.array() < 0).all(),
                  "cps1_percent: biases must be negative (NERC sign)");
  const Index per = std::max<Index>(1, static_cast<Index>(std::lround(np.averaging_s / dt_s)));
  VecX cf = VecX::Zero(na);
  Index intervals = 0;
  for (Index s = 0; s < t_n; s += per) {
    const Index len = std::min(per, t_n - s);
    const double df = f_hz.segment(s, len).mean() - np.f_sched_hz;
    for (Index a = 0; a < na; ++a)
      cf[a] += ace_mw.col(a).segment(s, len).mean() / (-10.0 * bias_mw_per_0p1hz[a]) * df;
    ++intervals;
  }
  cf /= static_cast<double>(intervals) * np.epsilon1_hz * np.epsilon1_hz;
  return (2.0 - cf.array()) * 100.0;
}

/// @brief BAAL exceedances per area (BAL-001-2 R2) counted per sample.
///
///   BAAL_low  = −10 B (FTL_low − F_S) (FTL_low − F_S) / (F_A − F_S),  applies when F_A < F_S
///   BAAL_high = −10 B (FTL_high − F_S) (FTL_high − F_S) / (F_A − F_S), applies when F_A > F_S
/// with FTL = F_S ∓ ftl_hz. A sample exceeds when ACE < BAAL_low (F_A < F_S) or
/// ACE > BAAL_high (F_A > F_S); at F_A = F_S the limit is unbounded. The standard's
/// compliance test (30 consecutive clock-minutes over the limit) cannot trigger in a 40 s
/// episode, so we report sample counts and the longest run, in samples.
struct BaalCounts {
  std::vector<Index> exceed_samples;  ///< per area
  std::vector<Index> longest_run;     ///< per area, consecutive samples
};
inline BaalCounts baal_exceedances(const Eigen::Ref<const VecX>& f_hz,
                                   const Eigen::Ref<const MatX>& ace_mw,
                                   const Eigen::Ref<const VecX>& bias_mw_per_0p1hz,
                                   const NercParams& np = {}) {
  const Index t_n = f_hz.size(), na = ace_mw.cols();
  detail::require(ace_mw.rows() == t_n && bias_mw_per_0p1hz.size() == na,
                  "baal_exceedances: ACE must be T x n_areas with one bias per area");
  BaalCounts c;
  c.exceed_samples.assign(static_cast<std::size_t>(na), 0);
  c.longest_run.assign(static_cast<std::size_t>(na), 0);
  std::vector<Index> run(static_cast<std::size_t>(na), 0);
  for (Index t = 0; t < t_n; ++t) {
    const double dfa = f_hz[t] - np.f_sched_hz;
    for (Index a = 0; a < na; ++a) {
      const double k = -10.0 * bias_mw_per_0p1hz[a] * np.ftl_hz * np.ftl_hz;
      bool ex = false;
      if (dfa < 0) ex = ace_mw(t, a) < k / dfa;  // BAAL_low = k / ΔF (negative)
      if (dfa > 0) ex = ace_mw(t, a) > k / dfa;  // BAAL_high = k / ΔF (positive)
      const auto ia = static_cast<std::size_t>(a);
      run[ia] = ex ? run[ia] + 1 : 0;
      c.exceed_samples[ia] += ex;
      c.longest_run[ia] = std::max(c.longest_run[ia], run[ia]);
    }
  }
  return c;
}

}  // namespace gridshield::eval
