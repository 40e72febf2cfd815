// SPDX-License-Identifier: MIT
// eval::run_episode: drive any controller on a frequency-control plant and record a trace.
//
// The runner is the glue between a plant (the built-in Npcc140Plant or a user's plant with the
// same measurement accessors), a controller (any PolicyFor<Plant>, a ShieldedController
// included) and an episode of the protocol. Each control step it observes, asks the
// controller for an action, steps the plant, and records what the metrics need: f_coi, ACE per
// area, the net interchange per area, the executed setpoints and, for a ShieldedController,
// who acted and which stage rejected, with the per-stage timings.
// Recording allocates (the trace grows), so the runner is a tool for evaluation, not for a
// real-time loop; the controller and plant steps it calls stay allocation-free.
#pragma once

#include <cmath>
#include <concepts>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "gridshield/concepts/plant.hpp"
#include "gridshield/concepts/policy.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/eval/protocol.hpp"

namespace gridshield::eval {

/// @brief What the runner needs of a plant beyond `Plant`: frequency, ACE and interchange.
///
/// A type `P` satisfies `FrequencyPlant` if it is a `Plant` and:
///  1. `cp.f_coi_hz()` is the centre-of-inertia frequency, Hz;
///  2. `cp.ace_mw()` is the area control error per area (MW, an Eigen vector);
///  3. `cp.tie_flow_mw()` is the net interchange per area (MW, export positive);
///  4. `cp.setpoints()` is the last applied action (MW);
///  5. `p.schedule(event)` schedules a `power::dynamics::Event` (set-up time, may throw).
template <class P>
concept FrequencyPlant = Plant<P> && requires(P& p, const P& cp, const power::dynamics::Event& e) {
  { cp.f_coi_hz() } -> std::convertible_to<double>;
  { cp.ace_mw().size() } -> std::convertible_to<Index>;
  { cp.tie_flow_mw().size() } -> std::convertible_to<Index>;
  { cp.setpoints().size() } -> std::convertible_to<Index>;
  p.schedule(e);
};

/// @brief Everything recorded over one episode. Rows are control steps.
struct EpisodeTrace {
  std::string name;
  double dt_s = 0.1;                      ///< control period, s
  int steps = 0;                          ///< control steps run (may stop early on a plant failure)
  std::vector<double> f_coi_hz;           ///< steps + 1 samples: t = 0, dt, ..., steps dt
  MatX ace_mw;                            ///< (steps + 1) x areas, MW
  MatX tie_mw;                            ///< (steps + 1) x areas, net interchange, MW
  MatX dispatch_mw;                       ///< steps x units: setpoints the plant applied, MW
  std::vector<std::uint8_t> fallback;     ///< per step: 1 when the fallback's action was used
  std::vector<std::int8_t> reject_stage;  ///< per step: index of the rejecting verifier or -1
  std::vector<std::uint8_t> repaired;     ///< per step: 1 when a verifier repaired the proposal
  std::vector<std::int64_t> policy_ns;    ///< per step: the policy's act() time (shield only)
  std::vector<std::int64_t> shield_ns;    ///< per step: the whole step minus the policy's act()
  std::vector<std::int64_t> total_ns;     ///< per step: the controller's whole step, ns
  int plant_failures = 0;                 ///< steps whose StepStatus was not ok/islanded
  int policy_failures = 0;                ///< steps whose controller returned a non-OK ActStatus
  StepStatus last_failure = StepStatus::ok;
  /// The plant's report of its first collapse (loss of synchronism, voltage or frequency
  /// collapse, solver failure; docs/plant.md#collapse) when the plant has one; empty otherwise.
  std::string collapse;
};

namespace detail {
template <class C>
concept HasRecord = requires(const C& c) {
  c.record().actor;
  c.record().rejecting_stage;
  c.record().policy_ns;
  c.record().total_ns;
};
/// The default between-steps hook: nothing.
struct NoHook {
  template <class P>
  void operator()(const P&) const noexcept {}
};
}  // namespace detail

/// @brief Run `spec` on `plant` with `controller` and return the trace.
///
/// `plant` must be freshly constructed (time 0) or otherwise positioned where the episode
/// starts; the episode's events are scheduled relative to the plant's current time. The
/// controller is `reset()` first. A plant step that fails (not_converged, failed) is counted
/// and the episode goes on from the held state; three failures in a row end it.
/// `after_step(plant)` runs after every plant step, outside the controller's timed step: the
/// place for maintenance that allocates, e.g. re-linearising a verifier (npcc::CvuRefresher).
/// @throws ConfigError from scheduling an event out of range.
template <FrequencyPlant P, PolicyFor<P> C, class Hook = detail::NoHook>
EpisodeTrace run_episode(P& plant, C& controller, const EpisodeSpec& spec, double dt_s = 0.1,
                         Hook&& after_step = {}) {
  const double t0 = [&] {
    if constexpr (requires { plant.time_s(); }) return plant.time_s();
    return 0.0;
  }();
  for (auto e : spec.events) {
    e.t_s += t0;
    plant.schedule(e);
  }
  controller.reset();

  EpisodeTrace tr;
  tr.name = spec.name;
  tr.dt_s = dt_s;
  const Index n_areas = plant.ace_mw().size();
  const Index n_units = plant.action_dim();
  tr.f_coi_hz.reserve(static_cast<std::size_t>(spec.steps) + 1);
  tr.ace_mw.setZero(spec.steps + 1, n_areas);
  tr.tie_mw.setZero(spec.steps + 1, n_areas);
  tr.dispatch_mw.setZero(spec.steps, n_units);

  typename P::Observation obs;
  typename P::Action act;
  if constexpr (requires { obs.resize(Index{}); }) {
    obs.resize(plant.observation_dim());
    act.resize(n_units);
  }
  auto sample = [&](int row) {
    tr.f_coi_hz.push_back(plant.f_coi_hz());
    for (Index a = 0; a < n_areas; ++a) {
      tr.ace_mw(row, a) = plant.ace_mw()[a];
      tr.tie_mw(row, a) = plant.tie_flow_mw()[a];
    }
  };
  sample(0);
  int consecutive_failures = 0;
  for (int k = 0; k < spec.steps; ++k) {
    plant.observe(obs);
    act = plant.setpoints();
    const ActStatus as = controller.act(obs, act);
    if (as != ActStatus::ok) {
      ++tr.policy_failures;
      act = plant.setpoints();  // a bare policy that fails holds the dispatch
    }
    std::uint8_t fb = 0, rep = 0;
    std::int8_t stage = -1;
    std::int64_t pol_ns = 0, tot_ns = 0;
    if constexpr (detail::HasRecord<C>) {
      const auto& rec = controller.record();
      fb = rec.actor == decltype(rec.actor)::fallback;
      rep = rec.actor == decltype(rec.actor)::policy_repaired;
      stage = static_cast<std::int8_t>(rec.rejecting_stage);
      pol_ns = rec.policy_ns;
      tot_ns = rec.total_ns;
    }
    const StepStatus st = plant.step(act);
    after_step(std::as_const(plant));
    if (st != StepStatus::ok && st != StepStatus::islanded) {
      ++tr.plant_failures;
      tr.last_failure = st;
      if (++consecutive_failures >= 3) break;
    } else {
      consecutive_failures = 0;
    }
    tr.dispatch_mw.row(k) = plant.setpoints().transpose();
    tr.fallback.push_back(fb);
    tr.repaired.push_back(rep);
    tr.reject_stage.push_back(stage);
    tr.policy_ns.push_back(pol_ns);
    tr.shield_ns.push_back(tot_ns - pol_ns);
    tr.total_ns.push_back(tot_ns);
    ++tr.steps;
    sample(tr.steps);
  }
  if constexpr (requires {
                  plant.collapse().kind;
                  { plant.collapse_report() } -> std::convertible_to<std::string>;
                }) {
    if (plant.collapse().kind != decltype(plant.collapse().kind){})
      tr.collapse = plant.collapse_report();
  }
  if (tr.steps < spec.steps) {  // ended early: keep the matrices consistent with `steps`
    tr.ace_mw.conservativeResize(tr.steps + 1, n_areas);
    tr.tie_mw.conservativeResize(tr.steps + 1, n_areas);
    tr.dispatch_mw.conservativeResize(tr.steps, n_units);
  }
  return tr;
}

}  // namespace gridshield::eval
