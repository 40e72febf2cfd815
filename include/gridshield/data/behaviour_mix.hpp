// SPDX-License-Identifier: MIT
// data::MixBehaviour: the behaviour mix of docs/dataset.md#behaviour-mix — per episode one of
// the legacy PID + OU behaviour, the tuned AGC, a random-gain AGC certified on the episode's
// plant, the LQR for ACE or the MPC expert, optionally with OU exploration noise — and the
// tuned AGC the generator runs in shadow as the reference controller (infos/reference_action).
//
// Every controller is built on the episode's own plant (after its load scale, inertia and
// damping draws), so the experts are experts of the plant they drive: the LQR's gain is solved
// and the MPC linearised there, and a random AGC is kept only when npcc::certify_linear passes
// on that plant (npcc/certify_fallback.hpp, docs/controllers.md#certificate). A random AGC
// draws (kp, ki, T_f) log-uniformly inside RandomAgcConfig's ranges, up to `max_tries` times;
// when no draw passes, the episode runs the tuned AGC and is recorded as tuned_agc.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

#include <Eigen/Core>

#include "gridshield/control/care.hpp"
#include "gridshield/control/lqr.hpp"
#include "gridshield/control/lqr_ace.hpp"
#include "gridshield/control/pid_agc.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/data/behaviour.hpp"
#include "gridshield/npcc/certify_fallback.hpp"
#include "gridshield/npcc/mpc.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/npcc/small_signal_loop.hpp"
#include "gridshield/power/observation_layout.hpp"

namespace gridshield::data {

/// Which controller produced an episode; the integer is `episodes/behaviour` in the file.
enum class BehaviourKind : std::uint8_t {
  pid_ou = 0,      ///< the paper's PID with random gains + OU noise (the legacy behaviour)
  tuned_agc = 1,   ///< npcc::tuned_agc_config of the episode's plant
  random_agc = 2,  ///< incremental PI on filtered ACE with random gains, certified
  lqr_ace = 3,     ///< control::LqrAceController solved on the episode's plant
  mpc = 4,         ///< npcc::MpcController linearised on the episode's plant
};
inline constexpr int kBehaviourKinds = 5;
inline constexpr std::array<const char*, kBehaviourKinds> kBehaviourNames{
    {"pid_ou", "tuned_agc", "random_agc", "lqr_ace", "mpc"}};

inline const char* to_string(BehaviourKind k) noexcept {
  return kBehaviourNames[static_cast<std::size_t>(k)];
}
/// The kind named `s` (as kBehaviourNames), or nullopt.
inline std::optional<BehaviourKind> behaviour_from_string(std::string_view s) noexcept {
  for (int k = 0; k < kBehaviourKinds; ++k)
    if (s == kBehaviourNames[static_cast<std::size_t>(k)]) return static_cast<BehaviourKind>(k);
  return std::nullopt;
}
/// "0 pid_ou, 1 tuned_agc, 2 random_agc, 3 lqr_ace, 4 mpc": the code map of the file's root
/// attribute `episodes.behaviour_codes`.
inline std::string behaviour_code_map() {
  std::string s;
  for (int k = 0; k < kBehaviourKinds; ++k)
    s += (k ? ", " : "") + std::to_string(k) + " " + kBehaviourNames[static_cast<std::size_t>(k)];
  return s;
}

/// Ranges of the random-gain AGC (log-uniform draws) and its certificate.
struct RandomAgcConfig {
  double kp_lo = 0.02, kp_hi = 1.5;             ///< MW/MW on the filtered ACE
  double ki_lo = 0.02, ki_hi = 1.0;             ///< 1/s on its integral
  double filter_lo_s = 0.1, filter_hi_s = 5.0;  ///< ACE filter T_f, s
  int max_tries = 8;                            ///< draws before falling back to the tuned AGC
  npcc::CertifyOptions certify{.recovery = false};
};

/// @brief The tuned AGC of `plant`'s variant (npcc::tuned_agc_config: gains of
/// npcc/tuned_agc.hpp, frequency response bias of this plant), not certified here: the
/// generator's reference controller and its tuned_agc behaviour.
inline control::PidAgcModel tuned_agc_model(const power::Npcc140Plant& plant) {
  return control::pid_agc_model_from_plant(plant, npcc::tuned_agc_config(plant));
}

/// @brief One behaviour policy of the mix (satisfies PolicyFor<Npcc140Plant>): a controller
/// plus, optionally, OU exploration noise a += s ⊙ x (data::OuNoise, s = kappa S_i MW, as
/// OuPidBehaviour). act(), on_applied() and reset() are noexcept and allocation-free.
class MixBehaviour {
 public:
  using Observation = VecX;
  using Action = VecX;
  using Lqr = control::LqrAceController<power::Npcc140Plant>;
  using Controller = std::variant<OuPidBehaviour, control::PidAgc, Lqr, npcc::MpcController>;
  static constexpr const char* name = "mix";

  /// @param noise OU settings of the exploration noise, or nullopt for none.
  MixBehaviour(Controller c, const VecX& rating_mva, const std::optional<OuConfig>& noise)
      : c_(std::move(c)) {
    if (noise) {
      noise_.emplace(rating_mva.size(), noise->theta, noise->sigma, noise->seed);
      scale_mw_ = noise->kappa * rating_mva;
      if (!(noise->kappa > 0.0) || !scale_mw_.allFinite())
        throw ConfigError("data::OuConfig.kappa and the ratings must be positive and finite");
    }
  }

  /// @brief The controller's setpoints plus the noise, MW. noexcept, allocation-free.
  ActStatus act(const VecX& obs, VecX& out) noexcept {
    const ActStatus st = std::visit([&](auto& c) noexcept { return c.act(obs, out); }, c_);
    if (st != ActStatus::ok) return st;
    if (noise_) out.noalias() += scale_mw_.cwiseProduct(noise_->step());
    return ActStatus::ok;
  }
  /// The setpoints the plant applied (the controllers' bumpless tracking / ramp reference).
  void on_applied(const VecX& applied) noexcept {
    std::visit([&](auto& c) noexcept { c.on_applied(applied); }, c_);
  }
  void reset() noexcept {
    std::visit([](auto& c) noexcept { c.reset(); }, c_);
    if (noise_) noise_->reset();
  }
  [[nodiscard]] bool noisy() const noexcept { return noise_.has_value(); }
  [[nodiscard]] const Controller& controller() const noexcept { return c_; }

 private:
  Controller c_;
  std::optional<OuNoise> noise_;
  VecX scale_mw_;
};

/// What make_mix_behaviour built (the episode's columns in the file).
struct BuiltBehaviour {
  BehaviourKind kind = BehaviourKind::pid_ou;  ///< after a failed random-AGC search: tuned_agc
  double agc_kp = std::numeric_limits<double>::quiet_NaN();  ///< AGC behaviours only
  double agc_ki = std::numeric_limits<double>::quiet_NaN();
  double agc_filter_s = std::numeric_limits<double>::quiet_NaN();
  int certify_tries = 0;  ///< random-AGC draws certified (0 for the other kinds)
};

/// @brief The behaviour `kind` on `plant` (at its initial point, before any event).
/// @param pid_gains (kp, ki, kd) of the pid_ou behaviour; @param ou its OU noise (always on)
///        and the exploration noise of the others when `noise`; @param seed the random AGC's
///        draws. @param[out] info what was built.
/// @throws ConfigError / ConvergenceError from a controller's construction (CARE, MPC model).
inline MixBehaviour make_mix_behaviour(BehaviourKind kind, bool noise,
                                       const power::Npcc140Plant& plant,
                                       const std::array<double, 3>& pid_gains, const OuConfig& ou,
                                       const RandomAgcConfig& rc, std::uint64_t seed,
                                       BuiltBehaviour& info) {
  info = BuiltBehaviour{};
  info.kind = kind;
  const std::optional<OuConfig> extra = noise ? std::optional<OuConfig>(ou) : std::nullopt;
  const auto agc_info = [&](const control::PidAgcModel& m) {
    info.agc_kp = m.kp;
    info.agc_ki = m.ki;
    info.agc_filter_s = m.filter_s;
  };
  switch (kind) {
    case BehaviourKind::pid_ou:
      return MixBehaviour(OuPidBehaviour(control::pid_agc_model_from_plant(
                                             plant, pid_gains[0], pid_gains[1], pid_gains[2]),
                                         plant.unit_rating_mva(), ou),
                          plant.unit_rating_mva(), std::nullopt);
    case BehaviourKind::random_agc: {
      const npcc::LinearPlant lp = npcc::linearise_plant(plant);
      const npcc::SampledPlant sp = npcc::sample_plant(lp, plant.config().control_period_s);
      const npcc::OpenLoopBand ol = npcc::open_loop_band(lp, sp, rc.certify);
      std::mt19937_64 r(seed);
      auto log_uniform = [&](double lo, double hi) {
        const double u = static_cast<double>(r() >> 11) * (1.0 / 9007199254740992.0);
        return std::exp(std::log(lo) + u * (std::log(hi) - std::log(lo)));
      };
      control::AgcConfig cfg = npcc::tuned_agc_config(plant);
      cfg.preset = "random";
      for (int k = 0; k < rc.max_tries; ++k) {
        cfg.kp = log_uniform(rc.kp_lo, rc.kp_hi);
        cfg.ki = log_uniform(rc.ki_lo, rc.ki_hi);
        cfg.filter_s = log_uniform(rc.filter_lo_s, rc.filter_hi_s);
        control::PidAgcModel m = control::pid_agc_model_from_plant(plant, cfg);
        info.certify_tries = k + 1;
        if (npcc::certify_linear(lp, sp, ol, m, rc.certify).passed) {
          agc_info(m);
          return MixBehaviour(control::PidAgc(std::move(m)), plant.unit_rating_mva(), extra);
        }
      }
      info.kind = BehaviourKind::tuned_agc;  // no draw passed: documented fallback
      [[fallthrough]];
    }
    case BehaviourKind::tuned_agc: {
      control::PidAgcModel m = tuned_agc_model(plant);
      agc_info(m);
      return MixBehaviour(control::PidAgc(std::move(m)), plant.unit_rating_mva(), extra);
    }
    case BehaviourKind::lqr_ace: {
      // as the evaluation builds it (examples/paper/results_table.cpp): the plant's own bias,
      // default weights, the CARE residual the stiff NPCC data need
      const control::LqrAceParams prm = control::lqr_ace_params_from_plant(plant);
      control::CareOptions care;
      care.accept_residual = 1e-4;
      const control::LqrSolution s = control::lqr_ace(control::make_lqr_ace_model(prm), care);
      constexpr auto l =
          power::observation_layout(power::Npcc140Plant::kBuses, power::Npcc140Plant::kBranches,
                                    power::Npcc140Plant::kUnits, power::Npcc140Plant::kAreas);
      return MixBehaviour(
          MixBehaviour::Lqr(
              s.k, prm.unit_area, control::LqrObservationMap{l.f_coi, l.ace, l.n_area, l.p_gen},
              control::LqrLimits{plant.p_min_mw(), plant.p_max_mw(), plant.ramp_mw_per_step()},
              plant.config().control_period_s, &plant),
          plant.unit_rating_mva(), extra);
    }
    case BehaviourKind::mpc:
      return MixBehaviour(npcc::MpcController(plant, tuned_agc_model(plant)),
                          plant.unit_rating_mva(), extra);
  }
  throw ConfigError("data::make_mix_behaviour: unknown behaviour kind " +
                    std::to_string(static_cast<int>(kind)));
}

}  // namespace gridshield::data
