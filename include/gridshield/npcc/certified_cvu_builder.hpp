// SPDX-License-Identifier: MIT
// The certified CVU of the NPCC shield (docs/verifiers.md#certified-cvu): its settings, its
// model built from the live plant (power/quasi_static.hpp) and its refresh on topology events
// and load drift (docs/verifiers.md#refresh).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "gridshield/core/error.hpp"
#include "gridshield/npcc/cvu_error_model.hpp"
#include "gridshield/npcc/cvu_step_error_model.hpp"
#include "gridshield/npcc/operating_point_watch.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/power/quasi_static.hpp"
#include "gridshield/power/settled_sensitivity.hpp"
#include "gridshield/verify/certified_cvu.hpp"
#include "gridshield/verify/cvu.hpp"
#include "gridshield/verify/cvu_error_bands.hpp"

namespace gridshield::npcc {

/// Where the certified CVU's sensitivities come from (docs/verifiers.md#settled-sensitivity).
enum class CvuSensitivity : std::uint8_t {
  /// The quasi-static network model (power/quasi_static.hpp): AVR buses held at their voltage,
  /// machines without an exciter behind X'd.
  quasi_static,
  /// The quasi-static model, except the voltage rows it holds at zero (the buses of AVR units,
  /// PV in the model) from the plant's settled response: IEEEX1 is a proportional regulator and
  /// lets its bus move, which the zero row cannot predict (docs/verifiers.md#hybrid). The
  /// default: the committed certified error (npcc/cvu_error_model.hpp) was fitted for it.
  hybrid,
  /// The plant's own settled response: the DAE linearised at the live state
  /// (power/settled_sensitivity.hpp), exact to first order for the plant, with the plant's own
  /// shares of an imbalance. About 20 times dearer to refresh (~25 ms); its certified error is
  /// not fitted yet (docs/verifiers.md#settled-sensitivity says what was measured).
  dae_settled,
};

namespace detail {
/// One committed error model: its constants and per-element scales.
template <std::size_t N>
verify::CvuErrorModel cvu_error_of(const CvuErrorConstants& c, const std::array<double, N>& scale) {
  verify::CvuErrorModel e{c.flow_c1,  c.flow_c2,     c.voltage_c1, c.voltage_c2,
                          c.flow_rel, c.voltage_rel, VecX()};
  e.scale = Eigen::Map<const VecX>(scale.data(), static_cast<Index>(N));
  return e;
}

/// One committed set of load bands: each band's constants and per-element scales.
template <std::size_t N, std::size_t B>
verify::CvuErrorBands cvu_error_bands_of(const std::array<CvuErrorBandConstants, B>& bands,
                                         const std::array<std::array<double, N>, B>& scales,
                                         std::size_t branches) {
  verify::CvuErrorBands b;
  b.branches = static_cast<Index>(branches);
  for (std::size_t i = 0; i < B; ++i)
    b.bands.push_back(
        {bands[i].level_lo, bands[i].level_hi, cvu_error_of(bands[i].error, scales[i])});
  return b;
}
}  // namespace detail

/// The committed certified error (npcc/cvu_error_model.hpp, models/cvu/error_model.json): the
/// global constants and the per-element scales of the NPCC case
/// (docs/verifiers.md#certified-error).
inline verify::CvuErrorModel committed_cvu_error() {
  static_assert(kCvuErrorBranches == static_cast<std::size_t>(power::Npcc140Plant::kBranches) &&
                    kCvuErrorBuses == static_cast<std::size_t>(power::Npcc140Plant::kBuses),
                "npcc/cvu_error_model.hpp was fitted for another case: rerun paper/cvu_error_fit");
  return detail::cvu_error_of(kCvuErrorModel, kCvuErrorScale);
}

/// The committed load bands of the certified error (npcc/cvu_error_model.hpp,
/// docs/verifiers.md#load-bands): one model per load level the fit sampled.
inline verify::CvuErrorBands committed_cvu_error_bands() {
  return detail::cvu_error_bands_of(kCvuErrorBands, kCvuErrorBandScale, kCvuErrorBranches);
}

/// The committed certified error of a step's prediction (npcc/cvu_step_error_model.hpp,
/// models/cvu/step_error_model.json, docs/verifiers.md#step-error): what the materiality test
/// adds to the step's predicted change.
inline verify::CvuErrorModel committed_cvu_step_error() {
  static_assert(
      kCvuStepErrorBranches == static_cast<std::size_t>(power::Npcc140Plant::kBranches) &&
          kCvuStepErrorBuses == static_cast<std::size_t>(power::Npcc140Plant::kBuses),
      "npcc/cvu_step_error_model.hpp was fitted for another case: rerun paper/cvu_error_fit");
  return detail::cvu_error_of(kCvuStepErrorModel, kCvuStepErrorScale);
}

/// Its load bands (docs/verifiers.md#load-bands).
inline verify::CvuErrorBands committed_cvu_step_error_bands() {
  return detail::cvu_error_bands_of(kCvuStepErrorBands, kCvuStepErrorBandScale,
                                    kCvuStepErrorBranches);
}

/// Settings of the certified CVU; every constant is documented in docs/verifiers.md#certified-cvu.
struct CvuSettings {
  /// Normal rating = this fraction of the branch rating. The NPCC rules' ratings are emergency
  /// ratings (docs/npcc-data.md#ratings), which the emergency band uses as they are.
  double line_normal_fraction = 0.90;
  double v_normal_lo = 0.95, v_normal_hi = 1.05;        ///< normal voltage band, p.u.
  double v_emergency_lo = 0.90, v_emergency_hi = 1.10;  ///< emergency voltage band, p.u.
  /// Certified error of the prediction: the committed output of `paper/cvu_error_fit`
  /// (npcc/cvu_error_model.hpp, models/cvu/error_model.json), per element. Clear `error.scale`
  /// for the global form.
  verify::CvuErrorModel error = committed_cvu_error();
  /// The same error fitted per load band (docs/verifiers.md#load-bands): at each linearisation
  /// the CVU takes the bands that meet its load level (npcc::load_level) widened by
  /// `refresh_load_drift_mw`, and `error` where the bands do not reach. Clear `bands` to use
  /// `error` at every level.
  verify::CvuErrorBands error_bands = committed_cvu_error_bands();
  /// Certified error of the step's prediction, which the materiality test uses
  /// (docs/verifiers.md#step-error): the committed output of `paper/cvu_error_fit` on the step
  /// claim (npcc/cvu_step_error_model.hpp, models/cvu/step_error_model.json), with its load
  /// bands chosen as for `error`. `separate_step_error = false`: `error` bounds the step too.
  bool separate_step_error = true;
  /// The largest step (‖ΔP‖₁, MW) `step_error` bounds: the largest its fit drew. A larger step
  /// is bounded by `error`.
  double step_error_max_mw = kCvuStepErrorMaxMw;
  verify::CvuErrorModel step_error = committed_cvu_step_error();
  verify::CvuErrorBands step_error_bands = committed_cvu_step_error_bands();
  /// Measurement uncertainty. The plant reports exact values; a deployment sets its telemetry's.
  double u_flow_mw = 0.0, u_voltage_pu = 0.0;
  /// Materiality per step: an element outside its normal band may worsen by at most this.
  double tau_flow_mw = 1.0, tau_voltage_pu = 1e-3;
  /// Budget: what an element may worsen in all, from leaving its normal band until it returns.
  double budget_flow_mw = 10.0, budget_voltage_pu = 5e-3;
  /// Repair by projection (docs/verifiers.md#repair): corrections tried before the fallback
  /// acts, and the share of the area redispatch a repair must keep.
  int repair_iterations = 6;
  double repair_min_kept = 0.5;
  /// Stop repairing when no correction can pass (verify::CertifiedCvuModel::repair_early_stop).
  bool repair_early_stop = true;
  /// Shrunk proposals tried after the corrections (verify::CertifiedCvuModel::repair_shrink).
  int repair_shrink = 0;
  double repair_shrink_min = 0.5;
  /// The model behind the sensitivities, and the quasi-static model's options (its shares of
  /// frequency response and valve limits are used with either source).
  CvuSensitivity sensitivity = CvuSensitivity::hybrid;
  power::QuasiStaticOptions model{};
  /// Re-linearise when the loads moved by more than this since the last linearisation
  /// (Σ |ΔP_load|, MW), besides every topology change.
  double refresh_load_drift_mw = 150.0;
};

/// @brief The certified CVU's model at the plant's present state.
/// @throws ConfigError (islanded network, bad settings), ConvergenceError (singular model).
/// @brief The linear part of the certified CVU at the plant's present state: sensitivities per
/// MW of setpoint change (columns: units), the shared imbalance per MW (lambda_mw), the units'
/// shares of frequency response and the range their governors carry them (valve limits, MW;
/// unbounded for a unit without a governor, whose damping share no valve limits). The one place the
/// CVU's linear model is formed: the builder and `paper/cvu_error_fit` both use it.
struct CvuLinearModel {
  power::QuasiStaticModel qs;  ///< the quasi-static model (shares, valve limits, topology)
  MatX s_from, s_to, s_v;      ///< L×n, L×n MW/MW; N×n p.u./MW
  VecX lambda_mw, share, p_lo_mw, p_hi_mw;
  Index settled_rows = 0;  ///< hybrid: voltage rows taken from the settled response
};

/// @throws ConfigError (islanded network), ConvergenceError (singular model).
inline CvuLinearModel cvu_linear_model(const power::Npcc140Plant& plant,
                                       const CvuSettings& s = {}) {
  CvuLinearModel r;
  r.qs = power::quasi_static_from_dae(plant.dae(), s.model);
  const power::QuasiStaticModel& qm = r.qs;
  const Index n = qm.n_units();
  r.share.resize(n);
  r.p_lo_mw.resize(n);
  r.p_hi_mw.resize(n);
  // What the units deliver and how far their governors carry them: the valve limits (the
  // capacity box applies to the setpoints, before). A unit without a governor has none: its
  // share of an imbalance is machine damping (output = Pm − D Δω), which the plant does not
  // stop at capacity, nor does the quasi-static model. Bounding it by capacity made the CVU
  // drop the shares of ungoverned units dispatched at capacity (load 1.1-1.2: 0.05 MW/MW of
  // linear flow error, docs/verifiers.md#settled-change).
  for (Index u = 0; u < n; ++u) {
    const auto& qu = qm.units[static_cast<std::size_t>(u)];
    r.p_hi_mw[u] = qu.p_hi_pu * qm.base_mva;
    r.p_lo_mw[u] = std::min(qu.p_lo_pu * qm.base_mva, r.p_hi_mw[u]);
    r.share[u] = qu.in_service ? qu.weight : 0.0;
  }
  if (s.sensitivity != CvuSensitivity::dae_settled) {
    power::QuasiStaticSensitivity q = power::quasi_static_sensitivity(qm);
    r.s_from = std::move(q.p_from_mw);
    r.s_to = std::move(q.p_to_mw);
    r.s_v = std::move(q.vm_pu);
    r.lambda_mw = std::move(q.lambda_mw);
    if (s.sensitivity == CvuSensitivity::hybrid) {
      // the rows the model holds at zero: a live bus whose voltage no unit moves in the model
      std::vector<Index> held;
      for (Index i = 0; i < r.s_v.rows(); ++i)
        if (qm.live[static_cast<std::size_t>(i)] && r.s_v.row(i).lpNorm<Eigen::Infinity>() <= 1e-15)
          held.push_back(i);
      if (!held.empty()) {
        const power::SettledSensitivity d = power::settled_sensitivity(plant.dae());
        for (Index i : held) r.s_v.row(i) = d.vm_pu.row(i);
      }
      r.settled_rows = static_cast<Index>(held.size());
    }
    return r;
  }
  power::SettledSensitivity d = power::settled_sensitivity(plant.dae());
  r.s_from = std::move(d.p_from_mw);
  r.s_to = std::move(d.p_to_mw);
  r.s_v = std::move(d.vm_pu);
  const power::SettledShares sh = power::settled_shares(d);
  r.share = sh.share;
  r.lambda_mw = sh.lambda_mw;
  return r;
}

namespace detail {
/// The error of `bands` at the plant's load level ± the drift a refresh allows, else `all`.
inline verify::CvuErrorModel cvu_error_for(const power::Npcc140Plant& plant,
                                           const verify::CvuErrorBands& bands,
                                           const verify::CvuErrorModel& all, double drift_mw) {
  if (bands.empty()) return all;
  verify::validate(bands, power::Npcc140Plant::kBranches, power::Npcc140Plant::kBuses);
  const double level = load_level(plant), scheduled = scheduled_load_mw(plant);
  const double d = scheduled > 0 ? drift_mw / scheduled : 0.0;
  return verify::error_for_load(bands, level - d, level + d, all);
}
}  // namespace detail

/// @brief The certified error the CVU uses at the plant's present load level
/// (docs/verifiers.md#load-bands): the load bands that meet [L - d, L + d], L =
/// npcc::load_level, d = refresh_load_drift_mw over the scheduled load (the most the level may
/// move before the next refresh), else `s.error`. @throws ConfigError on invalid bands.
inline verify::CvuErrorModel cvu_error_at(const power::Npcc140Plant& plant, const CvuSettings& s) {
  return detail::cvu_error_for(plant, s.error_bands, s.error, s.refresh_load_drift_mw);
}

/// @brief The same for the step's error (`step_error_bands`, `step_error`;
/// docs/verifiers.md#step-error). @throws ConfigError on invalid bands.
inline verify::CvuErrorModel cvu_step_error_at(const power::Npcc140Plant& plant,
                                               const CvuSettings& s) {
  return detail::cvu_error_for(plant, s.step_error_bands, s.step_error, s.refresh_load_drift_mw);
}

inline verify::CertifiedCvuModel certified_cvu_model(const power::Npcc140Plant& plant,
                                                     const CvuSettings& s = {}) {
  CvuLinearModel lin = cvu_linear_model(plant, s);
  const power::QuasiStaticModel& qm = lin.qs;
  verify::CertifiedCvuModel m;
  m.s_from = std::move(lin.s_from);
  m.s_to = std::move(lin.s_to);
  m.s_v = std::move(lin.s_v);
  m.base_mva = qm.base_mva;
  for (const auto& b : qm.branches) m.branches.push_back({b.from, b.to, b.ytf, b.ytt, b.on});
  m.bus_screened = qm.live;
  m.rate_emergency_mw = verify::screening_ratings_mw(plant.network());
  m.rate_normal_mw = s.line_normal_fraction * m.rate_emergency_mw;
  m.v_normal_lo = s.v_normal_lo;
  m.v_normal_hi = s.v_normal_hi;
  m.v_emergency_lo = s.v_emergency_lo;
  m.v_emergency_hi = s.v_emergency_hi;
  m.error = cvu_error_at(plant, s);
  m.separate_step_error = s.separate_step_error;
  m.step_error_max_mw = s.step_error_max_mw;
  if (s.separate_step_error) m.step_error = cvu_step_error_at(plant, s);
  m.u_flow_mw = s.u_flow_mw;
  m.u_voltage_pu = s.u_voltage_pu;
  m.tau_flow_mw = s.tau_flow_mw;
  m.tau_voltage_pu = s.tau_voltage_pu;
  m.budget_flow_mw = s.budget_flow_mw;
  m.budget_voltage_pu = s.budget_voltage_pu;
  m.p_min_mw = plant.p_min_mw();
  m.p_max_mw = plant.p_max_mw();
  m.ramp_mw_per_step = plant.ramp_mw_per_step();
  m.repair_iterations = s.repair_iterations;
  m.repair_min_kept = s.repair_min_kept;
  m.repair_early_stop = s.repair_early_stop;
  m.repair_shrink = s.repair_shrink;
  m.repair_shrink_min = s.repair_shrink_min;
  m.unit_area = plant.unit_area();
  m.p_lo_mw = std::move(lin.p_lo_mw);
  m.p_hi_mw = std::move(lin.p_hi_mw);
  m.share = std::move(lin.share);
  m.lambda_mw = std::move(lin.lambda_mw);
  constexpr auto L = power::Npcc140Plant::kLayout;
  m.v_offset = L.v;
  m.theta_offset = L.theta;
  m.p_branch_offset = L.p_branch;
  m.p_gen_offset = L.p_gen;
  validate(m);
  return m;
}

/// @brief Stage 1 of the default shield: the certified CVU at the plant's present state.
inline verify::CertifiedCvu make_certified_cvu(const power::Npcc140Plant& plant,
                                               const CvuSettings& s = {}) {
  return verify::CertifiedCvu(certified_cvu_model(plant, s));
}

/// @brief Keeps a shield's certified CVU linearised at the live plant
/// (docs/verifiers.md#refresh): call `maybe_refresh` between steps (it allocates when it
/// refreshes; not for the hot path). It re-linearises after every change of branch or unit
/// status and when the loads (their admittances) drifted by more than
/// `CvuSettings::refresh_load_drift_mw`.
class CvuRefresher {
 public:
  CvuRefresher(const power::Npcc140Plant& plant, CvuSettings s) : s_(std::move(s)), watch_(plant) {}

  /// @return true when the CVU was re-linearised. A model that cannot be formed (an islanded
  /// network) keeps the previous one and counts a failure.
  template <class Cvu>
  bool maybe_refresh(Cvu& cvu, const power::Npcc140Plant& plant) {
    if (!needs_refresh(plant)) return false;
    watch_.remember(plant);
    try {
      cvu.refresh(certified_cvu_model(plant, s_));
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
  CvuSettings s_;
  OperatingPointWatch watch_;
  int refreshes_ = 0, failures_ = 0;
};

}  // namespace gridshield::npcc
