// SPDX-License-Identifier: MIT
// The default instantiation: any policy on Npcc140Plant, screened by the certified CVU and the
// counterfactual twin, with the AGC fallback (docs/controllers.md#npcc-shield): by default the
// tuned AGC of the plant's variant (npcc/tuned_agc.hpp), certified at construction
// (npcc/certify_fallback.hpp).
//
//   auto shield = npcc::make_shield(plant, my_policy);   // ShieldedController<Npcc140Plant,
//                                                        //   Policy, PidAgc, CertifiedCvu,
//                                                        //   CounterfactualTwin>
// The CVU's sensitivities come from the live plant at construction
// (npcc/certified_cvu_builder.hpp); keep them fresh with a CvuRefresher between steps, or call
// `refresh_cvu(shield, plant)` after a topology change.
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
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/tuned_agc.hpp"
#include "gridshield/power/ptdf.hpp"
#include "gridshield/shield/shielded_controller.hpp"
#include "gridshield/verify/counterfactual_twin.hpp"
#include "gridshield/verify/cvu.hpp"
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
/// Certificates of fresh plants (time 0: the state follows from the configuration), by plant
/// configuration, topology, AGC model and options: programs build many shields on the same
/// variant, and a certificate costs a linearisation and two eigen-decompositions.
inline FallbackCertificate cached_certificate(const power::Npcc140Plant& plant,
                                              const control::PidAgc& fb, const CertifyOptions& o) {
  if (plant.time_s() != 0.0) return certify_fallback(plant, fb, o);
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
                   static_cast<double>(m.law), o.f_lo_hz, o.f_hi_hz, o.zeta_floor, o.tolerance,
                   o.rhp_tol_per_s, o.recovery ? 1.0 : 0.0})
    add(v);
  for (Index a = 0; a < m.rebias_mw_per_hz.size(); ++a) add(m.rebias_mw_per_hz[a]);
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

/// @brief ShieldedController<Npcc140Plant, Policy, PidAgc, CertifiedCvu, CounterfactualTwin>
/// for `policy`.
template <PolicyFor<power::Npcc140Plant> Policy>
auto make_shield(const power::Npcc140Plant& plant, Policy policy, const ShieldSettings& s = {}) {
  return ShieldedController<power::Npcc140Plant, Policy, control::PidAgc, verify::CertifiedCvu,
                            verify::CounterfactualTwin>(
      plant, std::move(policy), make_fallback(plant, s), make_certified_cvu(plant, s.cvu),
      make_counterfactual_twin(plant, s.twin));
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

}  // namespace gridshield::npcc
