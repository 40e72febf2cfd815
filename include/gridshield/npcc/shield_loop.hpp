// SPDX-License-Identifier: MIT
// The default instantiation: any policy on Npcc140Plant, screened by the certified CVU, the
// counterfactual twin and the modal screen, with the AGC fallback
// (docs/controllers.md#npcc-shield): by default the tuned AGC of the plant's variant
// (npcc/tuned_agc.hpp), certified at construction (npcc/certify_fallback.hpp).
//
//   auto shield = npcc::make_shield(plant, my_policy);   // ShieldedController<Npcc140Plant,
//                                                        //   Policy, PidAgc, CertifiedCvu,
//                                                        //   CounterfactualTwin, ModalScreen>
// The CVU's sensitivities come from the live plant at construction
// (npcc/certified_cvu_builder.hpp), the modal screen's from the live plant and the fallback
// (npcc/modal_screen_builder.hpp); keep both fresh with a ShieldRefresher between steps, or call
// `refresh_cvu(shield, plant)` and `refresh_modal(shield, plant)` after a topology change.
#pragma once

#include <cstdio>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <utility>

#include "gridshield/control/pid_agc.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/npcc/certified_cvu_builder.hpp"
#include "gridshield/npcc/certify_fallback.hpp"
#include "gridshield/npcc/counterfactual_twin_builder.hpp"
#include "gridshield/npcc/frequency_bias.hpp"
#include "gridshield/npcc/modal_screen_builder.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/tuned_agc.hpp"
#include "gridshield/power/ptdf.hpp"
#include "gridshield/shield/shielded_controller.hpp"
#include "gridshield/verify/counterfactual_twin.hpp"
#include "gridshield/verify/cvu.hpp"
#include "gridshield/verify/modal_screen.hpp"
#include "gridshield/verify/swing_twin.hpp"

namespace gridshield::npcc {

/// Settings of the default shield.
struct ShieldSettings {
  /// The certified CVU (docs/verifiers.md#certified-cvu).
  CvuSettings cvu{};
  /// PTDF error margin, MW, of the first CVU (verify::Cvu, `make_cvu`), which the stage probes
  /// of the paper programs still use: what `paper/ptdf_error` recommends for the AC PTDF at the
  /// 300 MW ramp budget on the base case (max(1.5 p95, observed max) = 0.90 MW).
  double cvu_margin_mw = 0.90;
  /// The fallback AGC (docs/controllers.md#agc); empty = tuned_agc_config(plant). Use
  /// control::AgcConfig::paper() for the source paper's PID (uncertified).
  std::optional<control::AgcConfig> agc;
  /// The certificate the fallback must pass when `agc->certify` (the recovery run is off here:
  /// it informs, it does not decide).
  CertifyOptions certify{.recovery = false};
  /// The counterfactual twin, stage 2 (docs/verifiers.md#twin-v2).
  TwinSettings twin{};
  /// The modal screen, stage 3 (docs/verifiers.md#modal); false: the stage is built switched
  /// off (`verify::ModalScreen::off()`, every check passes; the shield's type is the same).
  bool modal_stage = true;
  ModalSettings modal{};
};

/// @brief The tuned AGC of the plant's variant: the kTunedAgc entry with the same equivalents
/// and the nearest low-inertia level (npcc/tuned_agc.hpp), incremental PI on filtered ACE, the
/// areas' frequency response bias (npcc/frequency_bias.hpp), certified.
inline control::AgcConfig tuned_agc_config(const power::Npcc140Plant& plant) {
  const auto& cfg = plant.config();
  const TunedAgcGains* best = nullptr;
  for (const auto& g : kTunedAgc)
    if (g.physical_equivalents == cfg.physical_equivalents &&
        (!best || std::abs(g.low_inertia_level - cfg.low_inertia_level) <
                      std::abs(best->low_inertia_level - cfg.low_inertia_level)))
      best = &g;
  control::AgcConfig c;
  c.preset = "tuned";
  if (best) {
    c.kp = best->kp;
    c.ki = best->ki;
    c.filter_s = best->filter_s;
  }
  c.bias_mw_per_0p1hz = frequency_response_bias_mw_per_0p1hz(plant);
  return c;
}

namespace detail {
/// The key of a fresh plant (time 0: the state follows from the configuration) with the AGC
/// model `fb`: plant configuration, topology and the AGC's constants.
inline std::string fresh_plant_key(const power::Npcc140Plant& plant, const control::PidAgc& fb) {
  std::string key;
  char b[64];
  auto add = [&](double v) {
    std::snprintf(b, sizeof b, "%.17g,", v);
    key += b;
  };
  const auto& c = plant.config();
  for (double v :
       {c.h_s, c.control_period_s, c.low_inertia_level, c.physical_equivalents ? 1.0 : 0.0,
        c.load_scale, c.inertia_scale, c.damping_scale, c.ace_bias_mw_per_0p1hz, c.ramp_mw_per_step,
        c.physical_h_s, c.physical_d_pu})
    add(v);
  for (auto on : plant.dae().branch_status()) key += on ? '1' : '0';
  const auto& m = fb.model();
  for (double v : {m.kp, m.ki, m.kd, m.filter_s, static_cast<double>(m.cycle_steps),
                   static_cast<double>(m.law)})
    add(v);
  for (Index a = 0; a < m.rebias_mw_per_hz.size(); ++a) add(m.rebias_mw_per_hz[a]);
  for (Index i = 0; i < m.participation.size(); ++i) add(m.participation[i]);
  return key;
}

/// Certificates of fresh plants, by fresh_plant_key and options: programs build many shields
/// on the same variant, and a certificate costs a linearisation and two eigen-decompositions.
inline FallbackCertificate cached_certificate(const power::Npcc140Plant& plant,
                                              const control::PidAgc& fb, const CertifyOptions& o) {
  if (plant.time_s() != 0.0) return certify_fallback(plant, fb, o);
  std::string key = fresh_plant_key(plant, fb);
  char b[64];
  for (double v :
       {o.f_lo_hz, o.f_hi_hz, o.zeta_floor, o.tolerance, o.rhp_tol_per_s, o.recovery ? 1.0 : 0.0}) {
    std::snprintf(b, sizeof b, "%.17g,", v);
    key += b;
  }
  static std::mutex mu;
  static std::map<std::string, FallbackCertificate> cache;
  {
    const std::lock_guard<std::mutex> l(mu);
    if (const auto it = cache.find(key); it != cache.end()) return it->second;
  }
  FallbackCertificate cert = certify_fallback(plant, fb, o);
  const std::lock_guard<std::mutex> l(mu);
  return cache.emplace(key, std::move(cert)).first->second;
}

/// Modal-screen models of fresh plants, by fresh_plant_key and settings (the same reason: a
/// model costs a linearisation and two eigen-decompositions, ~0.5 s).
inline verify::ModalScreenModel cached_modal_model(const power::Npcc140Plant& plant,
                                                   const control::PidAgc& fb,
                                                   const ModalSettings& s) {
  if (plant.time_s() != 0.0) return modal_screen_model(plant, fb, s);
  std::string key = fresh_plant_key(plant, fb);
  char b[64];
  for (double v : {s.f_lo_hz, s.f_hi_hz, s.zeta_floor, s.error_per_gain2, s.tolerance,
                   s.gain_certified, s.window_s, s.ridge_ace_mw, s.deviation_tol_mw}) {
    std::snprintf(b, sizeof b, "%.17g,", v);
    key += b;
  }
  static std::mutex mu;
  static std::map<std::string, verify::ModalScreenModel> cache;
  {
    const std::lock_guard<std::mutex> l(mu);
    if (const auto it = cache.find(key); it != cache.end()) return it->second;
  }
  verify::ModalScreenModel m = modal_screen_model(plant, fb, s);
  const std::lock_guard<std::mutex> l(mu);
  return cache.emplace(key, std::move(m)).first->second;
}
}  // namespace detail

/// @brief AC PTDF sensitivities at the plant's current power-flow solution.
/// @throws ConvergenceError if the sensitivities cannot be formed (singular Jacobian).
inline power::PtdfData ptdf_at_operating_point(const power::Npcc140Plant& plant) {
  power::PowerFlowData pf = plant.power_flow();
  power::PtdfData ptdf(plant.network());
  if (!power::compute_ptdf(plant.network(), pf, ptdf))
    throw ConvergenceError("npcc::ptdf_at_operating_point: PTDF could not be formed");
  return ptdf;
}

/// @brief The first CVU (verify::Cvu: static AC PTDF at the initial power flow, one band, no
/// certified error), kept for the stage probes and comparisons; the default shield uses
/// make_certified_cvu.
inline verify::Cvu make_cvu(const power::Npcc140Plant& plant, double margin_mw) {
  return verify::Cvu(
      verify::cvu_model_from_plant(plant, ptdf_at_operating_point(plant), margin_mw));
}

/// @brief The paper's aggregate swing twin (docs/verifiers.md#swing-twin) with parameters of the
/// live plant; the default shield's stage 2 is the counterfactual twin (make_counterfactual_twin).
inline verify::SwingTwin make_twin(const power::Npcc140Plant& plant) {
  return verify::SwingTwin(verify::swing_model_from_plant(plant));
}

/// @brief The AGC fallback with the plant's areas, ratings and limits: `s.agc`, or the tuned
/// AGC of the plant's variant. When the configuration asks for it (`certify`, the default for
/// every preset but `paper`), it is certified on the plant (npcc/certify_fallback.hpp).
/// @throws ConfigError naming the offending mode (frequency, zeta, areas) when the certificate
/// fails; ConfigError as control::pid_agc_model_from_plant.
inline control::PidAgc make_fallback(const power::Npcc140Plant& plant,
                                     const ShieldSettings& s = {}) {
  const control::AgcConfig cfg = s.agc ? *s.agc : tuned_agc_config(plant);
  control::PidAgc fb(control::pid_agc_model_from_plant(plant, cfg));
  if (cfg.certify) {
    const FallbackCertificate c = detail::cached_certificate(plant, fb, s.certify);
    if (!c.passed)
      throw ConfigError("npcc::make_fallback: the AGC fallback (preset '" + cfg.preset +
                        "') takes damping away: " + c.verdict +
                        "; fix the gains (npcc::tune_agc) or opt out with AgcConfig::certify = "
                        "false");
  }
  return fb;
}

/// @brief ShieldedController<Npcc140Plant, Policy, PidAgc, CertifiedCvu, CounterfactualTwin,
/// ModalScreen> for `policy`: stage 1 the certified CVU, stage 2 the counterfactual twin, stage 3
/// the modal screen of the fallback's loop (switched off when `!s.modal_stage`).
template <PolicyFor<power::Npcc140Plant> Policy>
auto make_shield(const power::Npcc140Plant& plant, Policy policy, const ShieldSettings& s = {}) {
  control::PidAgc fb = make_fallback(plant, s);
  verify::ModalScreen modal =
      s.modal_stage ? verify::ModalScreen(detail::cached_modal_model(plant, fb, s.modal))
                    : verify::ModalScreen::off();
  return ShieldedController<power::Npcc140Plant, Policy, control::PidAgc, verify::CertifiedCvu,
                            verify::CounterfactualTwin, verify::ModalScreen>(
      plant, std::move(policy), std::move(fb), make_certified_cvu(plant, s.cvu),
      make_counterfactual_twin(plant, s.twin), std::move(modal));
}

/// @brief Re-linearise the shield's certified CVU at the live plant (after a trip, a load step).
/// Allocates; not for the hot path. @throws ConfigError / ConvergenceError as
/// certified_cvu_model (the CVU is unchanged then).
template <class Shield>
void refresh_cvu(Shield& shield, const power::Npcc140Plant& plant, const CvuSettings& s = {}) {
  shield.template verifier<0>().refresh(certified_cvu_model(plant, s));
}

/// @brief Re-linearise the shield's counterfactual twin (stage 2) at the live plant. Allocates;
/// not for the hot path. @throws as counterfactual_twin_model (the twin is unchanged then).
template <class Shield>
void refresh_twin(Shield& shield, const power::Npcc140Plant& plant, const TwinSettings& s = {}) {
  refresh_twin(shield.template verifier<1>(), plant, s);
}

/// @brief Re-linearise the shield's modal screen (stage 3) at the live plant with the shield's
/// fallback, keeping the estimated law. Allocates; not for the hot path. A screen that is
/// switched off stays off. @throws as modal_screen_model (the screen is unchanged then).
template <class Shield>
void refresh_modal(Shield& shield, const power::Npcc140Plant& plant, const ModalSettings& s = {}) {
  auto& modal = shield.template verifier<2>();
  if (modal.enabled()) modal.refresh(modal_screen_model(plant, shield.fallback(), s), true);
}

/// @brief Keeps the re-linearised stages of a default shield at the live plant: the certified
/// CVU (CvuRefresher) and the modal screen (ModalRefresher). Call `maybe_refresh` between steps
/// (docs/verifiers.md#refresh); it allocates when it refreshes.
class ShieldRefresher {
 public:
  ShieldRefresher(const power::Npcc140Plant& plant, const ShieldSettings& s)
      : cvu_(plant, s.cvu), modal_(plant, s.modal) {}
  /// @return true when a stage was re-linearised.
  template <class Shield>
  bool maybe_refresh(Shield& shield, const power::Npcc140Plant& plant) {
    const bool c = cvu_.maybe_refresh(shield.template verifier<0>(), plant);
    const bool m = modal_.maybe_refresh(shield.template verifier<2>(), plant, shield.fallback());
    return c || m;
  }
  [[nodiscard]] const CvuRefresher& cvu() const noexcept { return cvu_; }
  [[nodiscard]] const ModalRefresher& modal() const noexcept { return modal_; }

 private:
  CvuRefresher cvu_;
  ModalRefresher modal_;
};

}  // namespace gridshield::npcc
