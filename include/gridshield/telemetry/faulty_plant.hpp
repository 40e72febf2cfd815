// SPDX-License-Identifier: MIT
// FaultyPlant: a Plant wrapper whose observe() returns measurements passed through telemetry
// faults.
#pragma once

#include <cstdint>
#include <tuple>
#include <type_traits>
#include <utility>

#include <Eigen/Core>

#include "gridshield/concepts/plant.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/telemetry/faults.hpp"

namespace gridshield::telemetry {

/// @brief Wraps plant `P` so that the controller sees its measurements through `Faults...`,
/// applied left to right (so `FaultyPlant<P, Delay, NanBurst>` delays first, then corrupts
/// what arrives). The wrapper satisfies `Plant` itself.
///
/// `P` may be a plant type (the wrapper owns the plant, moved in) or an lvalue reference to
/// one (the wrapper drives a plant that the caller owns and keeps alive), see make_faulty().
///
/// Timing: the faulted observation is computed once per control step, in `step()` (and at
/// construction and `refresh()` for step 0), and `observe()` only copies it out. So
/// `observe()` is `const`, idempotent within a step, and the fault streams advance exactly
/// once per step however often the controller reads; a run is a deterministic function of
/// the fault seeds and the action sequence.
/// @note observe(), step(), clamp_action() are noexcept; observe() and the fault pipeline
///       allocate nothing (step() allocates only if the inner plant's step does).
template <class P, ObservationFault... Faults>
class FaultyPlant {
 public:
  using Inner = std::remove_cvref_t<P>;
  static_assert(Plant<Inner>, "FaultyPlant wraps a type that satisfies gridshield::Plant");
  using Observation = typename Inner::Observation;
  using Action = typename Inner::Action;

  /// @param[in] plant the plant (moved in, or bound by reference when `P` is `X&`)
  /// @param[in] faults the faults, applied in this order
  /// @throws ConfigError when a fault does not fit the plant's observation size
  explicit FaultyPlant(P plant, Faults... faults)
      : plant_(std::forward<P>(plant)), faults_(std::move(faults)...) {
    const Index dim = inner().observation_dim();
    std::apply([dim](auto&... f) { (f.prepare(dim), ...); }, faults_);
    if constexpr (Observation::SizeAtCompileTime == Eigen::Dynamic) inner_obs_.resize(dim);
    raw_.resize(dim);
    faulted_.resize(dim);
    refresh();
  }

  /// The measurements as the controller sees them (faulted), `observation_dim()` values.
  void observe(Observation& obs) const noexcept {
    obs = faulted_.template cast<typename Observation::Scalar>();
  }

  /// Steps the inner plant, then measures and applies the faults for the new step.
  StepStatus step(const Action& action) noexcept {
    const StepStatus s = inner().step(action);
    ++k_;
    measure();
    return s;
  }

  Index action_dim() const noexcept { return inner().action_dim(); }
  Index observation_dim() const noexcept { return inner().observation_dim(); }
  void clamp_action(Action& action) const noexcept { inner().clamp_action(action); }
  /// The inner plant's dispatch in force (MW, one per unit), when it has one. It is the
  /// controller's own last command, not a measurement, so no fault applies; forwarding it lets
  /// setpoint-reading verifiers (verify::Cvu, verify::SwingTwin) screen a faulted plant. The
  /// twin's optional ROCOF reading is deliberately not forwarded: it is a measurement, and
  /// passing it through would bypass the faults (the twin then assumes a steady frequency).
  decltype(auto) setpoints() const noexcept requires requires(const Inner& p) { p.setpoints(); }
  { return inner().setpoints(); }

  /// Restart the faults (seeds, histories, step counter 0) and re-measure: call after
  /// resetting the inner plant for a new episode.
  void refresh() noexcept {
    std::apply([](auto&... f) { (f.reset(), ...); }, faults_);
    k_ = 0;
    measure();
  }

  /// The inner plant's measurements at the current step, before any fault (for metrics:
  /// ACE integral and nadir are scored on the truth, not on what the controller saw).
  const VecX& true_observation() const noexcept { return raw_; }
  /// The faulted measurements at the current step (what observe() returns), as double.
  const VecX& faulted_observation() const noexcept { return faulted_; }
  /// Steps taken since construction or the last refresh().
  std::int64_t step_index() const noexcept { return k_; }

  Inner& inner() noexcept { return plant_; }
  const Inner& inner() const noexcept { return plant_; }
  /// The I-th fault (in application order), e.g. to reseed a GaussianNoise per episode.
  template <std::size_t I>
  auto& fault() noexcept {
    return std::get<I>(faults_);
  }

 private:
  void measure() noexcept {
    inner().observe(inner_obs_);
    raw_ = inner_obs_.template cast<double>();
    faulted_ = raw_;
    std::apply([this](auto&... f) { (f.apply(faulted_, k_), ...); }, faults_);
  }

  P plant_;
  std::tuple<Faults...> faults_;
  Observation inner_obs_;
  VecX raw_;
  VecX faulted_;
  std::int64_t k_ = 0;
};

/// @brief A FaultyPlant that drives `plant` by reference (the caller keeps it alive).
template <Plant P, ObservationFault... Faults>
FaultyPlant<P&, std::decay_t<Faults>...> make_faulty(P& plant, Faults&&... faults) {
  return FaultyPlant<P&, std::decay_t<Faults>...>(plant, std::forward<Faults>(faults)...);
}

}  // namespace gridshield::telemetry
