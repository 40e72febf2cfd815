// SPDX-License-Identifier: MIT
// Shared by paper/ablations and paper/n1_closed_loop: PID / DT / shielded-DT episodes on the
// NPCC plant through eval::run_episode, and the metrics of docs/evaluation.md#metrics of one trace.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "gridshield/dt/weights.hpp"
#include "gridshield/eval/cost_curves.hpp"
#include "gridshield/eval/metrics.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/npcc/dt_policy.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "paper_common.hpp"

namespace paper {

using namespace gridshield;

/// The controllers the ablation and N-1 programs compare.
enum class Controller { pid, dt, dt_shield };
inline const char* controller_name(Controller c) {
  switch (c) {
    case Controller::pid:
      return "PID";
    case Controller::dt:
      return "DT";
    case Controller::dt_shield:
      return "DT + shield";
  }
  return "?";
}

/// Metrics of one episode (eval/metrics.hpp). Rates are fractions of the steps.
struct Metrics {
  double nadir_hz = 0, peak_hz = 0, ace_mw_s = 0, energy_hz2_s = 0, rocof_hz_s = 0, cost_usd = 0;
  double intervention = 0, cvu = 0, twin = 0;
  int steps = 0, plant_failures = 0, policy_failures = 0;
  /// Shielded runs: fallback steps by the verdict's reason (ShieldCounters::fallback_by_reason).
  std::array<std::uint64_t, kReasonCount> fallback_by_reason{};
};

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
  m.cost_usd = eval::dispatch_cost_usd(tr.dispatch_mw, eval::cost_curves(plant.network()), tr.dt_s);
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
  npcc::ShieldRefresher refresher(plant, npcc::ShieldSettings{});
  Metrics m = measure(
      eval::run_episode(plant, shield, spec, dt_s,
                        [&](const power::Npcc140Plant& p) { refresher.maybe_refresh(shield, p); }),
      plant, true);
  m.fallback_by_reason = shield.counters().fallback_by_reason;
  return m;
}

/// @brief Calls fn(i) for i in [0, n) on `jobs` threads (the caller's among them), each index
/// once. `after(done, i)` is called under a lock when fn(i) returns or throws.
/// @throws the exception of the lowest failing index, after every thread has joined.
inline void parallel_for(std::size_t n, int jobs, const std::function<void(std::size_t)>& fn,
                         const std::function<void(std::size_t, std::size_t)>& after = {}) {
  std::vector<std::exception_ptr> err(n);
  std::atomic<std::size_t> next{0};
  std::size_t done = 0;
  std::mutex m;
  auto worker = [&] {
    for (std::size_t i; (i = next.fetch_add(1)) < n;) {
      try {
        fn(i);
      } catch (...) {
        err[i] = std::current_exception();
      }
      const std::lock_guard<std::mutex> lock(m);
      ++done;
      if (after) after(done, i);
    }
  };
  const std::size_t t_n = std::min<std::size_t>(static_cast<std::size_t>(std::max(1, jobs)), n);
  std::vector<std::thread> pool;
  for (std::size_t t = 1; t < t_n; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  for (const auto& e : err)
    if (e) std::rethrow_exception(e);
}

/// One run_controller() call: the plant, the episode, the controller and its settings.
struct Cell {
  power::Npcc140PlantConfig cfg;
  eval::EpisodeSpec spec;
  Controller controller = Controller::pid;
  std::shared_ptr<const dt::Weights> weights;
  npcc::DtSettings dts;
  double dt_s = 0.1;
  std::string label;  ///< for the progress line
};

/// @brief Runs every cell with run_controller() on `jobs` threads and returns the metrics in
/// the cells' order. Each cell builds its own plant and policy and only reads the shared weights,
/// so the results are the same for any `jobs` (the 2-core full ablation run halves its time).
/// `progress(done, total, label)` is called under a lock after each cell.
/// @throws as parallel_for().
inline std::vector<Metrics> run_cells(
    const std::vector<Cell>& cells, int jobs,
    const std::function<void(std::size_t, std::size_t, const std::string&)>& progress = {}) {
  std::vector<Metrics> out(cells.size());
  parallel_for(
      cells.size(), jobs,
      [&](std::size_t i) {
        const Cell& c = cells[i];
        out[i] = run_controller(c.cfg, c.spec, c.controller, c.weights, c.dts, c.dt_s);
      },
      [&](std::size_t done, std::size_t i) {
        if (progress) progress(done, cells.size(), cells[i].label);
      });
  return out;
}

/// Default worker count of parallel_for() / run_cells(): the machine's hardware threads (at least
/// 1).
inline int default_jobs() {
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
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

}  // namespace paper
