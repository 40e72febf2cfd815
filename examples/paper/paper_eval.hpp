// SPDX-License-Identifier: MIT
// Shared by paper/ablations and paper/n1_closed_loop: PID / DT / shielded-DT episodes on the
// NPCC plant through eval::run_episode, and the SPEC §7 metrics of one trace.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "gridshield/dt/weights.hpp"
#include "gridshield/eval/metrics.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/npcc/dt_policy.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/power/npcc140_plant.hpp"

namespace paper {

using namespace gridshield;

/// The controllers the ablation and N-1 programs compare.
enum class Controller { pid, dt, dt_shield };
inline const char* controller_name(Controller c) {
  switch (c) {
    case Controller::pid: return "PID";
    case Controller::dt: return "DT";
    case Controller::dt_shield: return "DT + shield";
  }
  return "?";
}

/// Metrics of one episode (eval/metrics.hpp). Rates are fractions of the steps.
struct Metrics {
  double nadir_hz = 0, peak_hz = 0, ace_mw_s = 0, energy_hz2_s = 0, rocof_hz_s = 0, cost_usd = 0;
  double intervention = 0, cvu = 0, twin = 0;
  int steps = 0, plant_failures = 0, policy_failures = 0;
};

inline eval::CostCurves cost_curves(const power::Npcc140Plant& plant) {
  eval::CostCurves cc;
  const auto& g = plant.network().generators;
  const Index n = static_cast<Index>(g.size());
  cc.alpha.resize(n);
  cc.beta.resize(n);
  cc.gamma.resize(n);
  for (Index i = 0; i < n; ++i) {
    cc.alpha[i] = g[static_cast<std::size_t>(i)].cost_alpha;
    cc.beta[i] = g[static_cast<std::size_t>(i)].cost_beta;
    cc.gamma[i] = g[static_cast<std::size_t>(i)].cost_gamma;
  }
  return cc;
}

/// @brief The metrics of `tr`; `shielded` tells that stage 0 is the CVU and stage 1 the twin.
inline Metrics measure(const eval::EpisodeTrace& tr, const power::Npcc140Plant& plant,
                       bool shielded) {
  Metrics m;
  const Eigen::Map<const VecX> f(tr.f_coi_hz.data(), static_cast<Index>(tr.f_coi_hz.size()));
  std::vector<std::uint8_t> cvu(tr.reject_stage.size()), twin(tr.reject_stage.size());
  for (std::size_t k = 0; k < cvu.size(); ++k) {
    cvu[k] = shielded && tr.reject_stage[k] == 0;
    twin[k] = shielded && tr.reject_stage[k] == 1;
  }
  const auto iv = eval::intervention_summary(tr.fallback, cvu, twin);
  m.nadir_hz = eval::frequency_nadir_hz(f);
  m.peak_hz = f.maxCoeff();
  m.ace_mw_s = eval::ace_integral_mw_s(tr.ace_mw.bottomRows(tr.steps), tr.dt_s);
  m.energy_hz2_s = eval::spectral_energy_hz2_s(f, tr.dt_s);
  m.rocof_hz_s = eval::max_abs_rocof_hz_per_s(f, tr.dt_s);
  m.cost_usd = eval::dispatch_cost_usd(tr.dispatch_mw, cost_curves(plant), tr.dt_s);
  m.intervention = iv.rate();
  m.cvu = iv.cvu_rate();
  m.twin = iv.twin_rate();
  m.steps = tr.steps;
  m.plant_failures = tr.plant_failures;
  m.policy_failures = tr.policy_failures;
  return m;
}

/// @brief The DT without a shield, told what the plant really applied (after the plant's own
/// capacity/ramp clamp) before each decision, as the shield would tell it.
class UnshieldedDt {
 public:
  using Observation = VecX;
  using Action = VecX;
  UnshieldedDt(dt::DtPolicy policy, const power::Npcc140Plant& plant)
      : policy_(std::move(policy)), plant_(&plant) {}
  ActStatus act(const Observation& obs, Action& out) noexcept {
    if (started_) policy_.on_applied(plant_->setpoints());
    started_ = true;
    return policy_.act(obs, out);
  }
  void reset() noexcept {
    started_ = false;
    policy_.reset();
  }

 private:
  dt::DtPolicy policy_;
  const power::Npcc140Plant* plant_;
  bool started_ = false;
};

/// @brief Episodes of the SPEC §7 protocol for `net`: n = 1 gives random-00, n = 2 random-00 and
/// the tie trip, n >= 3 the first n - 2 random episodes and both stress episodes (n <= 22).
inline std::vector<eval::EpisodeSpec> protocol_subset(const power::Network& net, int n) {
  const auto all = eval::make_protocol(net);
  std::vector<eval::EpisodeSpec> eps;
  if (n <= 1) return {all[0]};
  if (n == 2) return {all[0], all[20]};
  for (int e = 0; e < n - 2 && e < 20; ++e) eps.push_back(all[static_cast<std::size_t>(e)]);
  eps.push_back(all[20]);
  eps.push_back(all[21]);
  return eps;
}

/// @brief Runs `spec` with controller `c` on a fresh plant built from `cfg` (`weights` and
/// `dts` are used by the DT controllers only), control period `dt_s`.
/// @throws whatever the plant or the policy's construction throws (ConfigError, LoadError,
/// ConvergenceError).
inline Metrics run_controller(const power::Npcc140PlantConfig& cfg, const eval::EpisodeSpec& spec,
                              Controller c, const std::shared_ptr<const dt::Weights>& weights,
                              const npcc::DtSettings& dts, double dt_s = 0.1) {
  power::Npcc140Plant plant(cfg);
  if (c == Controller::pid) {
    auto pid = npcc::make_fallback(plant);
    return measure(eval::run_episode(plant, pid, spec, dt_s), plant, false);
  }
  const auto reward = npcc::make_reward_model(plant);
  auto policy = npcc::make_dt_policy(plant, weights, reward, dts);
  if (c == Controller::dt) {
    UnshieldedDt ctl(std::move(policy), plant);
    return measure(eval::run_episode(plant, ctl, spec, dt_s), plant, false);
  }
  auto shield = npcc::make_shield(plant, std::move(policy));
  return measure(eval::run_episode(plant, shield, spec, dt_s), plant, true);
}

/// Mean and std of one field over episodes ("" when there are none).
template <class F>
eval::MeanStd over(const std::vector<Metrics>& v, F field) {
  std::vector<double> x;
  for (const auto& m : v) x.push_back(field(m));
  if (x.empty()) return {};
  return eval::mean_std(x);
}

/// True when the comma-separated `list` contains `item`.
inline bool has_item(const std::string& list, const std::string& item) {
  std::size_t s = 0;
  while (s <= list.size()) {
    const std::size_t e = list.find(',', s);
    if (list.substr(s, e == std::string::npos ? std::string::npos : e - s) == item) return true;
    if (e == std::string::npos) break;
    s = e + 1;
  }
  return false;
}

/// Writes a gnuplot script and runs it when gnuplot is installed; returns true if the PNG was made.
inline bool gnuplot(const std::string& script_path, const std::string& script) {
  if (std::system("command -v gnuplot > /dev/null 2>&1") != 0) return false;
  if (std::FILE* f = std::fopen(script_path.c_str(), "w")) {
    std::fputs(script.c_str(), f);
    std::fclose(f);
  } else {
    return false;
  }
  return std::system(("gnuplot '" + script_path + "' 2>/dev/null").c_str()) == 0;
}

}  // namespace paper
