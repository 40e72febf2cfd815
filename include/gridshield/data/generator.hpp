// SPDX-License-Identifier: MIT
// data::generate: the offline dataset of docs/dataset.md — a behaviour mix (by default the
// legacy PID + OU behaviour alone; data/behaviour_mix.hpp) on power::Npcc140Plant in episodes with
// random load steps and ramps and per-episode domain randomisation, D4RL layout, with the tuned
// AGC's setpoints recorded beside every action as the reference (infos/reference_action).
//
// Episodes. The requested steps are cut into episodes of `episode_steps` (400 = 40 s by
// default; the last episode takes the remainder). Episode e draws everything from its own
// std::mt19937_64 seeded with splitmix64(seed ^ splitmix64(e + 1)), in this order:
//   load scale U[0.85, 1.15]; target H_sys U[3, 8] s; damping scale U[0.5, 1.5];
//   kp U[0.3, 0.9], ki U[0.03, 0.2], kd U[0.01, 0.08]; the OU seed (one 64-bit draw);
//   1..3 load steps (uniform count), each at a bus drawn uniformly from the buses with a
//   positive constant-power load, at a time uniform in [1 s, 0.8 T] rounded to 0.1 s (T the
//   episode length), of ±(50..300) MW (sign and size uniform) with the bus's power factor;
// then (the draws above do not depend on anything below, so files of the legacy settings are
// unchanged): the behaviour u ~ U[0, 1) (kind k is the first whose cumulative normalised
// weight exceeds u), the exploration-noise u' ~ U[0, 1) (noise on when u' < the kind's noise
// probability; always on for pid_ou), the behaviour seed (one 64-bit draw: the random AGC's
// gains); then min..max load ramps (uniform count), each at a load bus, of ±load_ramp_mw times
// the load scale over a duration U[load_ramp_s], starting uniform in [first_event_s,
// max(first_event_s, last_event_fraction T - duration)] on the 0.1 s grid, applied as a
// staircase of equal load steps every ramp_step_s (the plant has no ramp event); last, only
// when 0 < physical_fraction < 1, the plant variant u'' ~ U[0, 1) (physical-inertia
// equivalents when u'' < physical_fraction; docs/dataset.md#plant-variants).
// Inertia: the plant is built with the load scale (and the variant), its H_sys over the GENROU
// machines H0 = inertia_after().h_sys_genrou_s is read (by default; `h_sys_over_all_machines`
// uses h_sys_all_s instead), and every H is scaled by inertia_scale = H_target / H0 (H_sys is
// linear in a common scale), so H_sys = H_target exactly; damping is scaled by the damping
// scale (Npcc140Plant::set_inertia_damping_scale). Why GENROU: in the data as given four
// GENCLS equivalents have H = 1000 s, so H_sys over all machines is 25.3 s for the 30 %
// variant and a [3, 8] s target would cut every real machine's H by 3-8x; over GENROU the
// 30 % variant sits inside the range (the paper's 5.2 -> 3.1 s concerns the real fleet).
// Uniform draws use our own 53-bit mapping (not std::uniform_real_distribution) so the draw is
// the same with every standard library.
//
// Step t of an episode records s_t (the observation the behaviour acted on), a_t (the setpoints
// the plant applied: the behaviour's output after Npcc140Plant::clamp_action), r_t =
// reward(s_t, a_t) (data/reward.hpp), the reference a^ref_t: the tuned AGC (tuned_agc_model of
// the episode's plant) run in shadow on the same observations and told the applied setpoints
// after every step (control::PidAgc::on_applied: its incremental law continues from what the
// plant holds, so it is bumpless and a^ref_t - a_{t-1} is the AGC's own increment; when the
// behaviour is the noise-free tuned AGC, a^ref_t = a_t exactly); timeouts = 1 on the last step of
// an episode that ran its length, terminals = 1 on the step after which the plant failed (not
// converged / non-finite), which ends the episode early. Episodes run in parallel on `threads`
// std::threads, each into its own slot of the output arrays, so the result is bit-identical for any
// thread count. Split: dt::train::split_80_10_10(n_episodes, seed) (the same function train_dt
// uses; with train_dt --seed equal to the data seed it reproduces the stored split).
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <functional>
#include <map>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>

#include "gridshield/control/pid_agc.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/data/behaviour.hpp"
#include "gridshield/data/behaviour_mix.hpp"
#include "gridshield/data/reward.hpp"
#include "gridshield/dt/train/dataset.hpp"
#include "gridshield/io/safetensors.hpp"
#include "gridshield/npcc/case.hpp"
#include "gridshield/npcc/frequency_bias.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/power/dynamics/events.hpp"

namespace gridshield::data {

/// A closed range [lo, hi].
struct Range {
  double lo = 0, hi = 0;
};

/// Settings of the generator (defaults of docs/dataset.md).
struct GeneratorConfig {
  std::uint64_t seed = 42;            ///< data seed (the evaluation protocol uses 31415)
  Index total_steps = 432000;         ///< 12 h at 0.1 s
  int episode_steps = 400;            ///< 40 s per episode
  double low_inertia_level = 0.30;    ///< 0, 0.15, 0.30, 0.50 (docs/plant.md#low-inertia)
  bool physical_equivalents = false;  ///< physical-inertia equivalents variant, every episode
  /// Share of the episodes drawn on the physical-inertia variant, the others on the data as
  /// given (docs/dataset.md#plant-variants): 0 = none (unless physical_equivalents), 1 = all.
  double physical_fraction = 0.0;
  Range load_scale{0.85, 1.15};
  Range h_sys_s{3.0, 8.0};               ///< target H_sys (GENROU machines by default), s
  bool h_sys_over_all_machines = false;  ///< target H_sys over all 48 machines instead
  Range damping_scale{0.5, 1.5};
  Range kp{0.3, 0.9}, ki{0.03, 0.2}, kd{0.01, 0.08};
  int min_load_steps = 1, max_load_steps = 3;
  Range load_step_mw{50.0, 300.0};   ///< |ΔP| of one load step
  double first_event_s = 1.0;        ///< earliest load step
  double last_event_fraction = 0.8;  ///< latest load step, fraction of the episode length
  OuConfig ou{};                     ///< theta, sigma, kappa (seed: per episode)
  RewardWeights reward{};
  /// Behaviour mix (docs/dataset.md#behaviour-mix): relative weight of each BehaviourKind
  /// (pid_ou, tuned_agc, random_agc, lqr_ace, mpc); the default is the legacy PID + OU alone.
  std::array<double, kBehaviourKinds> behaviour_weight{{1, 0, 0, 0, 0}};
  /// Probability that an episode of each kind gets OU exploration noise (settings `ou`);
  /// pid_ou always has it.
  std::array<double, kBehaviourKinds> noise_probability{{1, 0.5, 0.5, 0.5, 0.5}};
  RandomAgcConfig random_agc{};
  int min_load_ramps = 0, max_load_ramps = 0;  ///< load ramps per episode (uniform count)
  Range load_ramp_mw{100.0, 400.0};            ///< |ΔP| of one ramp (times the load scale)
  Range load_ramp_s{5.0, 20.0};                ///< duration of one ramp, s
  double ramp_step_s = 0.5;                    ///< staircase step of a ramp, s
  /// Also run the tuned AGC alone (noise-free) on every episode's plant and disturbances and
  /// record its per-step rewards (infos/reference_reward, episodes/reference_*): the base of the
  /// relative return-to-go (docs/dt.md#relative-return-to-go). Costs one AGC run per episode.
  bool reference_rewards = false;
};

/// One load ramp of an episode (applied as a staircase of load steps).
struct LoadRamp {
  Index bus = 0;
  double t_s = 0, duration_s = 0, p_mw = 0, q_mvar = 0;  ///< start, length, total change
};

/// What one episode draws (and the inertia scale found when it ran).
struct EpisodeParams {
  Index index = 0;
  std::uint64_t seed = 0, ou_seed = 0;
  Index begin = 0;  ///< first row in the output (before compaction of early ends)
  int steps = 0;
  double load_scale = 1, h_sys_target_s = 0, damping_scale = 1, kp = 0, ki = 0, kd = 0;
  std::vector<power::dynamics::Event> events;  ///< the load steps
  std::vector<LoadRamp> ramps;
  BehaviourKind behaviour = BehaviourKind::pid_ou;  ///< drawn; tuned_agc after a failed search
  bool exploration_noise = true;
  std::uint64_t behaviour_seed = 0;
  bool physical_equivalents = false;  ///< the episode's plant variant (physical inertia)
  // filled when run
  double agc_kp = 0, agc_ki = 0, agc_filter_s = 0;  ///< the AGC behaviours' gains (else NaN)
  int certify_tries = 0;                            ///< random-AGC draws certified
  double episode_return = 0;                        ///< Σ r_t
  double ace_integral_mw_s = 0;       ///< Σ_t Σ_a |ACE_a(s_t)| dt, observed ACE (paper bias)
  double ace_beta_integral_mw_s = 0;  ///< the same with B_a = the area's frequency response
  double h_sys_base_s = 0;            ///< H_sys of the plant before the inertia scale, s
  double inertia_scale = 1;           ///< H_target / H_sys_base
  double h_sys_s = 0;                 ///< H_sys after the scale (= target), s
  int steps_done = 0;                 ///< < steps when the plant failed (terminal)
  bool terminal = false;
  // GeneratorConfig::reference_rewards: the tuned AGC alone on the same episode
  double reference_return = 0;             ///< Σ_{t < steps_done} r^ref_t (the stored rows)
  double reference_ace_integral_mw_s = 0;  ///< its ACE integral over the same steps
  int reference_steps = 0;                 ///< steps the reference ran (< steps when it failed)
};

/// The dataset in memory (D4RL layout, row-major) plus per-step infos and per-episode tables.
struct Dataset {
  Index steps = 0, state_dim = 0, act_dim = 0;
  std::vector<float> observations, actions, rewards;      ///< (N, S), (N, A) MW, (N)
  std::vector<std::uint8_t> terminals, timeouts;          ///< (N)
  std::vector<std::int32_t> episode_id, step_in_episode;  ///< infos, (N)
  std::vector<std::uint8_t> split;                        ///< infos, (N): 0 train, 1 val, 2 test
  std::vector<float> f_coi_hz;                            ///< infos, (N): f_coi of s_t
  std::vector<float> reward_freq, reward_ace, reward_cost, reward_psi;  ///< infos, (N) terms
  /// infos, (N, A) MW: the reference controller's setpoints (the tuned AGC run in shadow on
  /// the same plant, tracking the applied action) at every step; empty when not recorded.
  /// Residual action spaces learn the behaviour's difference from it (docs/dataset.md).
  std::vector<float> reference_actions;
  /// infos, (N): the reward r^ref_t the tuned AGC alone earns at step t of the same episode
  /// (same plant draws and disturbances; GeneratorConfig::reference_rewards, else empty).
  std::vector<float> reference_rewards;
  std::vector<EpisodeParams> episodes;      ///< in episode order
  std::vector<std::uint8_t> episode_split;  ///< (E)
  std::vector<std::uint8_t> physical;       ///< infos, (N): 1 = physical-inertia variant
  double wall_s = 0;
};

namespace detail {
inline std::uint64_t splitmix64(std::uint64_t x) noexcept {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
inline double u01(std::mt19937_64& r) noexcept {
  return static_cast<double>(r() >> 11) * (1.0 / 9007199254740992.0);
}
inline double uniform(std::mt19937_64& r, Range g) noexcept {
  return g.lo + (g.hi - g.lo) * u01(r);
}
inline int uniform_int(std::mt19937_64& r, int lo, int hi) noexcept {  // [lo, hi]
  const auto n = static_cast<std::uint64_t>(hi - lo + 1);
  return lo + static_cast<int>(r() % n);  // bias < n / 2^64, negligible
}
inline void check_range(const char* name, Range g) {
  if (!(std::isfinite(g.lo) && std::isfinite(g.hi) && g.lo <= g.hi))
    throw ConfigError(std::string("data::GeneratorConfig.") + name + " must be a finite [lo, hi]");
}
}  // namespace detail

/// Per-episode seed derived from the data seed.
inline std::uint64_t episode_seed(std::uint64_t data_seed, Index e) noexcept {
  return detail::splitmix64(data_seed ^ detail::splitmix64(static_cast<std::uint64_t>(e) + 1));
}

/// @brief The plant configuration of the generator's inertia level, the variant `physical`
/// (physical-inertia equivalents) and `load_scale`.
inline power::Npcc140PlantConfig plant_config(const GeneratorConfig& g, double load_scale,
                                              bool physical) {
  power::Npcc140PlantConfig c;
  c.low_inertia_level = g.low_inertia_level;
  c.physical_equivalents = physical;
  c.load_scale = load_scale;
  return c;
}

/// @brief The plant configuration of episode `p` (its variant and load scale).
inline power::Npcc140PlantConfig plant_config(const GeneratorConfig& g, const EpisodeParams& p) {
  return plant_config(g, p.load_scale, p.physical_equivalents);
}

/// @brief Validates `g` and draws every episode (no simulation). See the file comment.
/// @throws ConfigError naming the field.
inline std::vector<EpisodeParams> plan_episodes(const GeneratorConfig& g,
                                                const power::Network& net) {
  if (g.total_steps < 1) throw ConfigError("data::GeneratorConfig.total_steps must be >= 1");
  if (g.episode_steps < 1) throw ConfigError("data::GeneratorConfig.episode_steps must be >= 1");
  detail::check_range("load_scale", g.load_scale);
  detail::check_range("h_sys_s", g.h_sys_s);
  detail::check_range("damping_scale", g.damping_scale);
  detail::check_range("kp", g.kp);
  detail::check_range("ki", g.ki);
  detail::check_range("kd", g.kd);
  detail::check_range("load_step_mw", g.load_step_mw);
  if (!(g.physical_fraction >= 0 && g.physical_fraction <= 1))
    throw ConfigError("data::GeneratorConfig.physical_fraction must lie in [0, 1]");
  if (!(g.load_scale.lo > 0 && g.h_sys_s.lo > 0 && g.damping_scale.lo >= 0 && g.kp.lo >= 0 &&
        g.ki.lo >= 0 && g.kd.lo >= 0))
    throw ConfigError("data::GeneratorConfig: scales, H_sys and gains must be positive");
  if (g.min_load_steps < 0 || g.max_load_steps < g.min_load_steps)
    throw ConfigError("data::GeneratorConfig: need 0 <= min_load_steps <= max_load_steps");
  if (g.min_load_ramps < 0 || g.max_load_ramps < g.min_load_ramps)
    throw ConfigError("data::GeneratorConfig: need 0 <= min_load_ramps <= max_load_ramps");
  detail::check_range("load_ramp_mw", g.load_ramp_mw);
  detail::check_range("load_ramp_s", g.load_ramp_s);
  if (!(g.load_ramp_s.lo >= 0 && g.ramp_step_s > 0 && std::isfinite(g.ramp_step_s)))
    throw ConfigError(
        "data::GeneratorConfig: load_ramp_s must be >= 0 and ramp_step_s finite and > 0");
  double w_sum = 0;
  for (int k = 0; k < kBehaviourKinds; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    const double w = g.behaviour_weight[ku], q = g.noise_probability[ku];
    if (!(std::isfinite(w) && w >= 0))
      throw ConfigError(std::string("data::GeneratorConfig.behaviour_weight[") +
                        kBehaviourNames[ku] + "] must be finite and >= 0");
    if (!(q >= 0 && q <= 1))
      throw ConfigError(std::string("data::GeneratorConfig.noise_probability[") +
                        kBehaviourNames[ku] + "] must lie in [0, 1]");
    w_sum += w;
  }
  if (!(w_sum > 0))
    throw ConfigError("data::GeneratorConfig.behaviour_weight: at least one must be > 0");
  {
    const auto& ra = g.random_agc;
    if (!(ra.kp_lo > 0 && ra.kp_lo <= ra.kp_hi && ra.ki_lo > 0 && ra.ki_lo <= ra.ki_hi &&
          ra.filter_lo_s > 0 && ra.filter_lo_s <= ra.filter_hi_s &&
          std::isfinite(ra.kp_hi + ra.ki_hi + ra.filter_hi_s)))
      throw ConfigError(
          "data::GeneratorConfig.random_agc: the kp, ki and filter ranges must be finite, "
          "positive, lo <= hi");
    if (ra.max_tries < 1)
      throw ConfigError("data::GeneratorConfig.random_agc.max_tries must be >= 1");
  }
  std::vector<Index> load_buses;
  for (std::size_t i = 0; i < net.buses.size(); ++i)
    if (net.buses[i].load_p_mw > 0.0) load_buses.push_back(static_cast<Index>(i));
  if (load_buses.empty()) throw ConfigError("data::plan_episodes: the network has no loads");
  const Index n_ep = (g.total_steps + g.episode_steps - 1) / g.episode_steps;
  std::vector<EpisodeParams> out;
  out.reserve(static_cast<std::size_t>(n_ep));
  for (Index e = 0; e < n_ep; ++e) {
    EpisodeParams p;
    p.index = e;
    p.seed = episode_seed(g.seed, e);
    p.begin = e * g.episode_steps;
    p.steps = static_cast<int>(std::min<Index>(g.episode_steps, g.total_steps - p.begin));
    std::mt19937_64 r(p.seed);
    p.load_scale = detail::uniform(r, g.load_scale);
    p.h_sys_target_s = detail::uniform(r, g.h_sys_s);
    p.damping_scale = detail::uniform(r, g.damping_scale);
    p.kp = detail::uniform(r, g.kp);
    p.ki = detail::uniform(r, g.ki);
    p.kd = detail::uniform(r, g.kd);
    p.ou_seed = r();
    const double t_end = p.steps * 0.1;
    const Range when{
        std::min(g.first_event_s, 0.5 * t_end),
        std::max(std::min(g.first_event_s, 0.5 * t_end), g.last_event_fraction * t_end)};
    const int n = detail::uniform_int(r, g.min_load_steps, g.max_load_steps);
    for (int j = 0; j < n; ++j) {
      const Index bus = load_buses[static_cast<std::size_t>(
          detail::uniform_int(r, 0, static_cast<int>(load_buses.size()) - 1))];
      const double t = std::round(detail::uniform(r, when) * 10.0) / 10.0;
      const double sign = (r() & 1u) ? 1.0 : -1.0;
      const double pmw = sign * detail::uniform(r, g.load_step_mw) * p.load_scale;
      const auto& b = net.buses[static_cast<std::size_t>(bus)];
      power::dynamics::Event ev;
      ev.t_s = t;
      ev.kind = power::dynamics::EventKind::load_step;
      ev.index = bus;
      ev.p_mw = pmw;
      ev.q_mvar = pmw * b.load_q_mvar / b.load_p_mw;
      p.events.push_back(ev);
    }
    std::sort(p.events.begin(), p.events.end(),
              [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
    // behaviour (after the legacy draws, which therefore do not depend on it)
    const double ub = detail::u01(r) * w_sum;
    double cum = 0;
    int kind = kBehaviourKinds - 1;
    while (kind > 0 && g.behaviour_weight[static_cast<std::size_t>(kind)] == 0) --kind;
    for (int k = 0; k < kBehaviourKinds; ++k) {
      cum += g.behaviour_weight[static_cast<std::size_t>(k)];
      if (g.behaviour_weight[static_cast<std::size_t>(k)] > 0 && ub < cum) {
        kind = k;
        break;
      }
    }
    p.behaviour = static_cast<BehaviourKind>(kind);
    const double un = detail::u01(r);
    p.exploration_noise = p.behaviour == BehaviourKind::pid_ou ||
                          un < g.noise_probability[static_cast<std::size_t>(kind)];
    p.behaviour_seed = r();
    // load ramps
    const int nr = detail::uniform_int(r, g.min_load_ramps, g.max_load_ramps);
    for (int j = 0; j < nr; ++j) {
      LoadRamp lr;
      lr.bus = load_buses[static_cast<std::size_t>(
          detail::uniform_int(r, 0, static_cast<int>(load_buses.size()) - 1))];
      lr.duration_s = std::round(detail::uniform(r, g.load_ramp_s) * 10.0) / 10.0;
      const double t_lo = std::min(g.first_event_s, 0.5 * t_end);
      const Range start{t_lo, std::max(t_lo, g.last_event_fraction * t_end - lr.duration_s)};
      lr.t_s = std::round(detail::uniform(r, start) * 10.0) / 10.0;
      const double sign = (r() & 1u) ? 1.0 : -1.0;
      lr.p_mw = sign * detail::uniform(r, g.load_ramp_mw) * p.load_scale;
      const auto& b = net.buses[static_cast<std::size_t>(lr.bus)];
      lr.q_mvar = lr.p_mw * b.load_q_mvar / b.load_p_mw;
      p.ramps.push_back(lr);
    }
    // plant variant, drawn last so that every draw above is the same with or without it
    p.physical_equivalents = g.physical_equivalents || g.physical_fraction >= 1.0 ||
                             (g.physical_fraction > 0.0 && detail::u01(r) < g.physical_fraction);
    out.push_back(std::move(p));
  }
  return out;
}

/// @brief The reward model of the generator on variant `physical`: the network's ratings and
/// costs, cost normalised by the base-case dispatch (load scale 1) of the variant. Each episode
/// then tolerates the voltage and line violations of its own initial operating point
/// (run_generator_episode; data::tolerate_base_case, the CVU's rule): a load level the dispatch
/// cannot change must not dominate the reward.
inline RewardModel reward_model_for(const GeneratorConfig& g, bool physical) {
  const power::Npcc140Plant base(plant_config(g, 1.0, physical));
  return make_reward_model(base.network(), base.setpoints(), g.reward);
}
/// @brief The same for the generator's default variant (GeneratorConfig::physical_equivalents).
inline RewardModel reward_model_for(const GeneratorConfig& g) {
  return reward_model_for(g, g.physical_equivalents);
}

/// @brief The load steps of ramp `lr`: n = max(1, ceil(duration / step_s)) equal steps of
/// p / n (and q / n) at t + j duration / n, j = 0..n-1.
inline std::vector<power::dynamics::Event> ramp_events(const LoadRamp& lr, double step_s) {
  const int n = std::max(1, static_cast<int>(std::ceil(lr.duration_s / step_s - 1e-9)));
  std::vector<power::dynamics::Event> ev(static_cast<std::size_t>(n));
  for (int j = 0; j < n; ++j) {
    auto& e = ev[static_cast<std::size_t>(j)];
    e.t_s = lr.t_s + j * lr.duration_s / n;
    e.kind = power::dynamics::EventKind::load_step;
    e.index = lr.bus;
    e.p_mw = lr.p_mw / n;
    e.q_mvar = lr.q_mvar / n;
  }
  return ev;
}

/// @brief Applies episode `p`'s inertia and damping draws to `plant` (built with
/// plant_config(g, p.load_scale)) and schedules its load steps and ramps; fills p's H_sys fields.
inline void setup_episode_plant(const GeneratorConfig& g, EpisodeParams& p,
                                power::Npcc140Plant& plant) {
  p.h_sys_base_s = g.h_sys_over_all_machines ? plant.inertia_after().h_sys_all_s
                                             : plant.inertia_after().h_sys_genrou_s;
  p.inertia_scale = p.h_sys_target_s / p.h_sys_base_s;
  p.h_sys_s = p.inertia_scale * p.h_sys_base_s;
  plant.set_inertia_damping_scale(p.inertia_scale, p.damping_scale);
  std::vector<power::dynamics::Event> events = p.events;
  for (const auto& lr : p.ramps)
    for (const auto& e : ramp_events(lr, g.ramp_step_s)) events.push_back(e);
  std::stable_sort(events.begin(), events.end(),
                   [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
  for (const auto& ev : events) plant.schedule(ev);
}

/// @brief The reference run of episode `p` (GeneratorConfig::reference_rewards): the tuned AGC
/// alone, noise-free (the `tuned_agc` behaviour without exploration), on a fresh plant with the
/// episode's draws and disturbances, exactly as run_generator_episode runs a behaviour. Writes
/// its reward of step t into `rewards[t]` for t < p.steps (`rewards` sized p.steps by the
/// caller); when the plant fails at step t_f the steps after it repeat r^ref_{t_f} (there is no
/// state to score; episodes/reference_steps tells). Returns the steps it ran.
inline int run_reference_rewards(const GeneratorConfig& g, const RewardModel& rm,
                                 const EpisodeParams& p, std::vector<double>& rewards,
                                 std::vector<double>& ace_abs_mw) {
  using Plant = power::Npcc140Plant;
  Plant plant(plant_config(g, p));
  EpisodeParams q = p;
  setup_episode_plant(g, q, plant);
  control::PidAgc agc(tuned_agc_model(plant));
  agc.reset();
  constexpr auto layout =
      power::observation_layout(Plant::kBuses, Plant::kBranches, Plant::kUnits, Plant::kAreas);
  VecX obs(Plant::kObservationDim), a(Plant::kUnits);
  plant.observe(obs);
  RewardModel erm = rm;
  tolerate_base_case(erm, obs);
  int t = 0;
  for (; t < p.steps; ++t) {
    if (agc.act(obs, a) != ActStatus::ok) a = plant.setpoints();
    plant.clamp_action(a);
    rewards[static_cast<std::size_t>(t)] = reward_terms(erm, obs, a).reward;
    double ace = 0;
    for (Index ar = 0; ar < Plant::kAreas; ++ar) ace += std::abs(obs[layout.ace + ar]);
    ace_abs_mw[static_cast<std::size_t>(t)] = ace;
    const StepStatus st = plant.step(a);
    agc.on_applied(plant.setpoints());
    plant.observe(obs);
    if (st == StepStatus::not_converged || st == StepStatus::invalid_action || !obs.allFinite()) {
      ++t;
      break;
    }
  }
  for (int k = t; k < p.steps; ++k) {
    rewards[static_cast<std::size_t>(k)] = t > 0 ? rewards[static_cast<std::size_t>(t - 1)] : 0.0;
    ace_abs_mw[static_cast<std::size_t>(k)] =
        t > 0 ? ace_abs_mw[static_cast<std::size_t>(t - 1)] : 0.0;
  }
  return t;
}

/// @brief Simulates episode `p` into rows [p.begin, p.begin + p.steps) of `d` (sized by the
/// caller); fills p's run results. Returns the number of rows written.
inline int run_generator_episode(const GeneratorConfig& g, const RewardModel& rm, EpisodeParams& p,
                                 Dataset& d) {
  using Plant = power::Npcc140Plant;
  Plant plant(plant_config(g, p));
  setup_episode_plant(g, p, plant);
  OuConfig ou = g.ou;
  ou.seed = p.ou_seed;
  BuiltBehaviour built;
  MixBehaviour beh = make_mix_behaviour(p.behaviour, p.exploration_noise, plant, {p.kp, p.ki, p.kd},
                                        ou, g.random_agc, p.behaviour_seed, built);
  p.behaviour = built.kind;
  p.agc_kp = built.agc_kp;
  p.agc_ki = built.agc_ki;
  p.agc_filter_s = built.agc_filter_s;
  p.certify_tries = built.certify_tries;
  beh.reset();
  control::PidAgc shadow(tuned_agc_model(plant));  // the reference controller
  // ACE with B_a = the area's frequency response (docs/controllers.md#frequency-bias)
  const VecX rebias_mw_per_hz =
      10.0 * (VecX::Constant(Plant::kAreas, plant.config().ace_bias_mw_per_0p1hz) -
              npcc::frequency_response_bias_mw_per_0p1hz(plant));
  const Index S = Plant::kObservationDim, A = Plant::kUnits;
  constexpr auto layout =
      power::observation_layout(Plant::kBuses, Plant::kBranches, Plant::kUnits, Plant::kAreas);
  const double dt = plant.config().control_period_s;
  VecX obs(S), a(A), ref(A);
  plant.observe(obs);
  RewardModel erm = rm;  // this episode's initial violations tolerated
  tolerate_base_case(erm, obs);
  p.episode_return = p.ace_integral_mw_s = p.ace_beta_integral_mw_s = 0;
  int t = 0;
  for (; t < p.steps; ++t) {
    if (shadow.act(obs, ref) != ActStatus::ok) ref = plant.setpoints();
    if (beh.act(obs, a) != ActStatus::ok) a = plant.setpoints();
    plant.clamp_action(a);
    const RewardTerms rt = reward_terms(erm, obs, a);
    const Index row = p.begin + t;
    for (Index j = 0; j < S; ++j) d.observations[row * S + j] = static_cast<float>(obs[j]);
    for (Index j = 0; j < A; ++j) d.actions[row * A + j] = static_cast<float>(a[j]);
    for (Index j = 0; j < A; ++j) d.reference_actions[row * A + j] = static_cast<float>(ref[j]);
    d.rewards[row] = static_cast<float>(rt.reward);
    d.reward_freq[row] = static_cast<float>(rt.freq);
    d.reward_ace[row] = static_cast<float>(rt.ace);
    d.reward_cost[row] = static_cast<float>(rt.cost);
    d.reward_psi[row] = static_cast<float>(rt.psi);
    d.f_coi_hz[row] = static_cast<float>(obs[rm.f_offset]);
    d.episode_id[row] = static_cast<std::int32_t>(p.index);
    d.step_in_episode[row] = t;
    d.physical[row] = p.physical_equivalents ? 1 : 0;
    d.terminals[row] = 0;
    d.timeouts[row] = 0;
    p.episode_return += rt.reward;
    for (Index ar = 0; ar < Plant::kAreas; ++ar) {
      const double ace = obs[layout.ace + ar];
      p.ace_integral_mw_s += std::abs(ace) * dt;
      p.ace_beta_integral_mw_s +=
          std::abs(ace +
                   rebias_mw_per_hz[ar] * (obs[layout.f_coi] - plant.network().base_freq_hz)) *
          dt;
    }
    const StepStatus st = plant.step(a);
    beh.on_applied(plant.setpoints());
    shadow.on_applied(plant.setpoints());
    plant.observe(obs);
    if (st == StepStatus::not_converged || st == StepStatus::invalid_action || !obs.allFinite()) {
      d.terminals[row] = 1;
      p.terminal = true;
      ++t;
      break;
    }
  }
  p.steps_done = t;
  if (!p.terminal && t > 0) d.timeouts[p.begin + t - 1] = 1;
  if (g.reference_rewards) {
    std::vector<double> rr(static_cast<std::size_t>(p.steps)), ace(rr.size());
    p.reference_steps = run_reference_rewards(g, rm, p, rr, ace);
    p.reference_return = p.reference_ace_integral_mw_s = 0;
    for (int k = 0; k < t; ++k) {
      d.reference_rewards[p.begin + k] = static_cast<float>(rr[static_cast<std::size_t>(k)]);
      p.reference_return += rr[static_cast<std::size_t>(k)];
      p.reference_ace_integral_mw_s += ace[static_cast<std::size_t>(k)] * dt;
    }
  }
  return t;
}

/// Progress report: steps done, steps total, seconds elapsed.
using ProgressFn = std::function<void(Index done, Index total, double elapsed_s)>;

/// @brief Generates the whole dataset with `threads` workers (1 or more); bit-identical for
/// any thread count. `progress` (optional) is called about once a second from this thread.
/// @throws ConfigError / ConvergenceError from the configuration or a plant construction.
inline Dataset generate(const GeneratorConfig& g, int threads = 1,
                        const ProgressFn& progress = {}) {
  using Plant = power::Npcc140Plant;
  const auto t0 = std::chrono::steady_clock::now();
  Dataset d;
  d.episodes = plan_episodes(g, power::npcc140_network());
  // one reward model per plant variant the episodes use (built only where needed)
  bool uses[2] = {false, false};
  for (const auto& p : d.episodes) uses[p.physical_equivalents ? 1 : 0] = true;
  RewardModel rm[2];
  for (int v = 0; v < 2; ++v)
    if (uses[v]) rm[v] = reward_model_for(g, v == 1);
  d.state_dim = Plant::kObservationDim;
  d.act_dim = Plant::kUnits;
  const auto N = static_cast<std::size_t>(g.total_steps);
  d.observations.resize(N * static_cast<std::size_t>(d.state_dim));
  d.actions.resize(N * static_cast<std::size_t>(d.act_dim));
  d.reference_actions.resize(N * static_cast<std::size_t>(d.act_dim));
  if (g.reference_rewards) d.reference_rewards.resize(N);
  d.rewards.resize(N);
  d.terminals.resize(N);
  d.timeouts.resize(N);
  d.episode_id.resize(N);
  d.step_in_episode.resize(N);
  d.physical.resize(N);
  d.f_coi_hz.resize(N);
  d.reward_freq.resize(N);
  d.reward_ace.resize(N);
  d.reward_cost.resize(N);
  d.reward_psi.resize(N);
  std::atomic<std::size_t> next{0};
  std::atomic<Index> done{0};
  std::atomic<bool> stop{false};
  std::exception_ptr err;
  std::mutex err_mu;
  auto worker = [&] {
    for (;;) {
      const std::size_t e = next.fetch_add(1);
      if (e >= d.episodes.size() || stop.load()) return;
      try {
        run_generator_episode(g, rm[d.episodes[e].physical_equivalents ? 1 : 0], d.episodes[e], d);
        done.fetch_add(d.episodes[e].steps);
      } catch (...) {
        std::lock_guard<std::mutex> lk(err_mu);
        if (!err) err = std::current_exception();
        stop = true;
        return;
      }
    }
  };
  const int nt = std::max(1, threads);
  std::vector<std::thread> pool;
  for (int i = 0; i < nt; ++i) pool.emplace_back(worker);
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  if (progress) {
    double last = -1;
    while (done.load() < g.total_steps && !stop.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      const double el = elapsed();
      if (el - last >= 1.0) {
        progress(done.load(), g.total_steps, el);
        last = el;
      }
    }
  }
  for (auto& th : pool) th.join();
  if (err) std::rethrow_exception(err);
  // compact episodes that ended early (in episode order: deterministic)
  const Index S = d.state_dim, A = d.act_dim;
  Index w = 0;
  for (auto& p : d.episodes) {
    if (p.begin != w) {
      auto mv = [&](auto& v, Index width) {
        std::copy_n(v.begin() + p.begin * width, p.steps_done * width, v.begin() + w * width);
      };
      mv(d.observations, S);
      mv(d.actions, A);
      mv(d.reference_actions, A);
      if (!d.reference_rewards.empty()) mv(d.reference_rewards, 1);
      mv(d.rewards, 1);
      mv(d.terminals, 1);
      mv(d.timeouts, 1);
      mv(d.episode_id, 1);
      mv(d.step_in_episode, 1);
      mv(d.physical, 1);
      mv(d.f_coi_hz, 1);
      mv(d.reward_freq, 1);
      mv(d.reward_ace, 1);
      mv(d.reward_cost, 1);
      mv(d.reward_psi, 1);
    }
    p.begin = w;
    w += p.steps_done;
  }
  d.steps = w;
  auto shrink = [&](auto& v, Index width) { v.resize(static_cast<std::size_t>(w * width)); };
  shrink(d.observations, S);
  shrink(d.actions, A);
  shrink(d.reference_actions, A);
  if (!d.reference_rewards.empty()) shrink(d.reference_rewards, 1);
  for (auto* v :
       {&d.rewards, &d.f_coi_hz, &d.reward_freq, &d.reward_ace, &d.reward_cost, &d.reward_psi})
    shrink(*v, 1);
  shrink(d.terminals, 1);
  shrink(d.timeouts, 1);
  shrink(d.episode_id, 1);
  shrink(d.step_in_episode, 1);
  shrink(d.physical, 1);
  // episode-level split, recorded per episode and per step
  const auto sp = dt::train::split_80_10_10(static_cast<Index>(d.episodes.size()), g.seed);
  d.episode_split.assign(d.episodes.size(), 0);
  for (Index e : sp.val) d.episode_split[static_cast<std::size_t>(e)] = 1;
  for (Index e : sp.test) d.episode_split[static_cast<std::size_t>(e)] = 2;
  d.split.resize(static_cast<std::size_t>(w));
  for (Index t = 0; t < w; ++t)
    d.split[static_cast<std::size_t>(t)] =
        d.episode_split[static_cast<std::size_t>(d.episode_id[static_cast<std::size_t>(t)])];
  if (progress) progress(d.steps, g.total_steps, elapsed());
  d.wall_s = elapsed();
  return d;
}

/// One array of the file: name (HDF5 path), element type, shape, contiguous data.
struct ArrayView {
  std::string name;
  io::DType dtype;
  std::vector<std::int64_t> shape;
  std::span<const std::byte> bytes;
};

/// Per-episode columns of the file (`episodes/*`, E entries each).
struct EpisodeColumns {
  std::vector<std::int64_t> begin, length, n_load_steps;
  std::vector<std::uint8_t> terminal, split;
  std::vector<double> load_scale, h_sys_target_s, h_sys_base_s, inertia_scale, damping_scale, kp,
      ki, kd;
  std::vector<std::uint64_t> ou_seed;
  // behaviour mix, ramps and outcomes (docs/dataset.md#file-layout)
  std::vector<std::uint8_t> behaviour, exploration_noise, physical_equivalents;
  std::vector<std::int64_t> n_load_ramps, certify_tries;
  std::vector<double> agc_kp, agc_ki, agc_filter_s, episode_return, ace_integral_mw_s,
      ace_beta_integral_mw_s;
  std::vector<double> reference_return, reference_ace_integral_mw_s;  ///< with reference rewards
  std::vector<std::int64_t> reference_steps;
};
inline EpisodeColumns episode_columns(const Dataset& d) {
  EpisodeColumns c;
  for (std::size_t e = 0; e < d.episodes.size(); ++e) {
    const auto& p = d.episodes[e];
    c.begin.push_back(p.begin);
    c.length.push_back(p.steps_done);
    c.n_load_steps.push_back(static_cast<std::int64_t>(p.events.size()));
    c.terminal.push_back(p.terminal ? 1 : 0);
    c.split.push_back(d.episode_split[e]);
    c.load_scale.push_back(p.load_scale);
    c.h_sys_target_s.push_back(p.h_sys_target_s);
    c.h_sys_base_s.push_back(p.h_sys_base_s);
    c.inertia_scale.push_back(p.inertia_scale);
    c.damping_scale.push_back(p.damping_scale);
    c.kp.push_back(p.kp);
    c.ki.push_back(p.ki);
    c.kd.push_back(p.kd);
    c.ou_seed.push_back(p.ou_seed);
    c.behaviour.push_back(static_cast<std::uint8_t>(p.behaviour));
    c.exploration_noise.push_back(p.exploration_noise ? 1 : 0);
    c.physical_equivalents.push_back(p.physical_equivalents ? 1 : 0);
    c.n_load_ramps.push_back(static_cast<std::int64_t>(p.ramps.size()));
    c.certify_tries.push_back(p.certify_tries);
    c.agc_kp.push_back(p.agc_kp);
    c.agc_ki.push_back(p.agc_ki);
    c.agc_filter_s.push_back(p.agc_filter_s);
    c.episode_return.push_back(p.episode_return);
    c.ace_integral_mw_s.push_back(p.ace_integral_mw_s);
    c.ace_beta_integral_mw_s.push_back(p.ace_beta_integral_mw_s);
    if (!d.reference_rewards.empty()) {
      c.reference_return.push_back(p.reference_return);
      c.reference_ace_integral_mw_s.push_back(p.reference_ace_integral_mw_s);
      c.reference_steps.push_back(p.reference_steps);
    }
  }
  return c;
}

/// @brief Every array of the file, in a fixed order: the D4RL keys at the root, per-step
/// `infos/*` (N; `infos/reference_action` (N, A) only when recorded) and per-episode
/// `episodes/*` (E, from `c`, which must outlive the views).
inline std::vector<ArrayView> array_views(const Dataset& d, const EpisodeColumns& c) {
  std::vector<ArrayView> v;
  const std::int64_t N = d.steps, E = static_cast<std::int64_t>(d.episodes.size());
  auto add = [&](std::string name, io::DType dt, std::vector<std::int64_t> shape, const auto& vec) {
    v.push_back({std::move(name), dt, std::move(shape), std::as_bytes(std::span(vec))});
  };
  add("observations", io::DType::F32, {N, d.state_dim}, d.observations);
  add("actions", io::DType::F32, {N, d.act_dim}, d.actions);
  add("rewards", io::DType::F32, {N}, d.rewards);
  add("terminals", io::DType::U8, {N}, d.terminals);
  add("timeouts", io::DType::U8, {N}, d.timeouts);
  add("infos/episode_id", io::DType::I32, {N}, d.episode_id);
  add("infos/step_in_episode", io::DType::I32, {N}, d.step_in_episode);
  add("infos/split", io::DType::U8, {N}, d.split);
  add("infos/f_coi_hz", io::DType::F32, {N}, d.f_coi_hz);
  if (!d.physical.empty())  // data::generate always records it
    add("infos/physical_equivalents", io::DType::U8, {N}, d.physical);
  add("infos/reward_freq", io::DType::F32, {N}, d.reward_freq);
  add("infos/reward_ace", io::DType::F32, {N}, d.reward_ace);
  add("infos/reward_cost", io::DType::F32, {N}, d.reward_cost);
  add("infos/reward_psi", io::DType::F32, {N}, d.reward_psi);
  if (!d.reference_actions.empty())
    add("infos/reference_action", io::DType::F32, {N, d.act_dim}, d.reference_actions);
  if (!d.reference_rewards.empty())
    add("infos/reference_reward", io::DType::F32, {N}, d.reference_rewards);
  add("episodes/begin", io::DType::I64, {E}, c.begin);
  add("episodes/length", io::DType::I64, {E}, c.length);
  add("episodes/n_load_steps", io::DType::I64, {E}, c.n_load_steps);
  add("episodes/terminal", io::DType::U8, {E}, c.terminal);
  add("episodes/split", io::DType::U8, {E}, c.split);
  add("episodes/load_scale", io::DType::F64, {E}, c.load_scale);
  add("episodes/h_sys_target_s", io::DType::F64, {E}, c.h_sys_target_s);
  add("episodes/h_sys_base_s", io::DType::F64, {E}, c.h_sys_base_s);
  add("episodes/inertia_scale", io::DType::F64, {E}, c.inertia_scale);
  add("episodes/damping_scale", io::DType::F64, {E}, c.damping_scale);
  add("episodes/kp", io::DType::F64, {E}, c.kp);
  add("episodes/ki", io::DType::F64, {E}, c.ki);
  add("episodes/kd", io::DType::F64, {E}, c.kd);
  add("episodes/ou_seed", io::DType::U64, {E}, c.ou_seed);
  add("episodes/behaviour", io::DType::U8, {E}, c.behaviour);
  add("episodes/exploration_noise", io::DType::U8, {E}, c.exploration_noise);
  add("episodes/physical_equivalents", io::DType::U8, {E}, c.physical_equivalents);
  add("episodes/n_load_ramps", io::DType::I64, {E}, c.n_load_ramps);
  add("episodes/certify_tries", io::DType::I64, {E}, c.certify_tries);
  add("episodes/agc_kp", io::DType::F64, {E}, c.agc_kp);
  add("episodes/agc_ki", io::DType::F64, {E}, c.agc_ki);
  add("episodes/agc_filter_s", io::DType::F64, {E}, c.agc_filter_s);
  add("episodes/return", io::DType::F64, {E}, c.episode_return);
  add("episodes/ace_integral_mw_s", io::DType::F64, {E}, c.ace_integral_mw_s);
  add("episodes/ace_beta_integral_mw_s", io::DType::F64, {E}, c.ace_beta_integral_mw_s);
  if (!d.reference_rewards.empty()) {
    add("episodes/reference_return", io::DType::F64, {E}, c.reference_return);
    add("episodes/reference_ace_integral_mw_s", io::DType::F64, {E}, c.reference_ace_integral_mw_s);
    add("episodes/reference_steps", io::DType::I64, {E}, c.reference_steps);
  }
  return v;
}

/// @brief Provenance attributes of the file (strings): seed, variant, settings, reward
/// normalisation; the caller adds git commit and command line.
inline std::map<std::string, std::string> provenance(const GeneratorConfig& g) {
  auto num = [](double x) {
    char b[64];
    for (int prec = 1; prec <= 17; ++prec) {  // shortest text that reads back exactly
      std::snprintf(b, sizeof b, "%.*g", prec, x);
      if (std::strtod(b, nullptr) == x) break;
    }
    return std::string(b);
  };
  auto rng = [&](Range r) { return "[" + num(r.lo) + ", " + num(r.hi) + "]"; };
  std::map<std::string, std::string> m;
  m["format"] = "D4RL (observations, actions, rewards, terminals, timeouts, infos/*, episodes/*)";
  m["generator"] = "gridshield gen_dataset (data/generator.hpp)";
  m["seed"] = std::to_string(g.seed);
  m["total_steps_requested"] = std::to_string(g.total_steps);
  m["episode_steps"] = std::to_string(g.episode_steps);
  m["control_period_s"] = "0.1";
  m["plant"] = "power::Npcc140Plant (NPCC 140-bus, models/npcc140)";
  m["plant.low_inertia_level"] = num(g.low_inertia_level);
  m["plant.physical_equivalents"] = g.physical_equivalents ? "true" : "false";
  m["plant.physical_fraction"] =
      num(g.physical_equivalents ? 1.0 : g.physical_fraction) +
      " (share of episodes drawn on the physical-inertia variant; "
      "infos/physical_equivalents, episodes/physical_equivalents: 1 = that variant)";
  m["randomisation.load_scale"] = rng(g.load_scale);
  m["randomisation.h_sys_s"] =
      rng(g.h_sys_s) + (g.h_sys_over_all_machines ? " over all machines" : " over GENROU machines");
  m["randomisation.damping_scale"] = rng(g.damping_scale);
  m["randomisation.kp"] = rng(g.kp);
  m["randomisation.ki"] = rng(g.ki);
  m["randomisation.kd"] = rng(g.kd);
  m["load_steps.count"] =
      "[" + std::to_string(g.min_load_steps) + ", " + std::to_string(g.max_load_steps) + "]";
  m["load_steps.size_mw"] = rng(g.load_step_mw) + " times the load scale, sign uniform";
  m["behaviour"] =
      "mix of data/behaviour_mix.hpp (behaviour.mix_weights; episodes/behaviour); pid_ou = "
      "PID/AGC (docs/controllers.md#pid-fallback) + OU noise x' = (1-theta) x + "
      "sigma N(0,1), a += kappa S_i x; the others' exploration noise is the same OU";
  m["behaviour.ou_theta"] = num(g.ou.theta);
  m["behaviour.ou_sigma"] = num(g.ou.sigma);
  m["behaviour.ou_kappa_mw_per_mva"] = num(g.ou.kappa);
  m["episodes.behaviour_codes"] = behaviour_code_map();
  {
    std::string w, q;
    for (int k = 0; k < kBehaviourKinds; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      w += std::string(k ? ", " : "") + kBehaviourNames[ku] + " " + num(g.behaviour_weight[ku]);
      q += std::string(k ? ", " : "") + kBehaviourNames[ku] + " " + num(g.noise_probability[ku]);
    }
    m["behaviour.mix_weights"] = w;
    m["behaviour.noise_probability"] = q + " (pid_ou always noisy)";
    const auto& ra = g.random_agc;
    m["behaviour.random_agc"] = "log-uniform kp [" + num(ra.kp_lo) + ", " + num(ra.kp_hi) +
                                "], ki [" + num(ra.ki_lo) + ", " + num(ra.ki_hi) + "] 1/s, T_f [" +
                                num(ra.filter_lo_s) + ", " + num(ra.filter_hi_s) +
                                "] s, certified on the episode's plant, up to " +
                                std::to_string(ra.max_tries) + " draws, else tuned_agc";
    m["reference_action"] =
        "the tuned AGC (npcc::tuned_agc_config of the episode's plant) in shadow, told the "
        "applied setpoints after every step";
    if (g.reference_rewards)
      m["reference_reward"] =
          "the tuned AGC alone (noise-free) on the episode's plant and disturbances: its reward "
          "at every step (infos/reference_reward), episodes/reference_return over the stored "
          "steps";
  }
  m["load_ramps.count"] =
      "[" + std::to_string(g.min_load_ramps) + ", " + std::to_string(g.max_load_ramps) + "]";
  m["load_ramps.size_mw"] = rng(g.load_ramp_mw) + " times the load scale, sign uniform";
  m["load_ramps.duration_s"] =
      rng(g.load_ramp_s) + ", staircase every " + num(g.ramp_step_s) + " s";
  const auto& w = g.reward;
  m["reward"] = "r = -(lf |df|/" + num(w.f_unit_hz) + " Hz + lace sum|ACE|/" + num(w.ace_unit_mw) +
                " MW + lc C_op(a)/C_op(a_base) + lv Psi), Psi = sum max(0,|P_l|-R_l)/" +
                num(w.overload_unit_mw) + " MW + sum max(0,|V-1|-" + num(w.delta_v_pu) + ")/" +
                num(w.v_unit_pu) + " pu";
  m["reward.lambda"] = "(" + num(w.lambda_f) + ", " + num(w.lambda_ace) + ", " + num(w.lambda_c) +
                       ", " + num(w.lambda_v) + ")";
  m["split"] =
      "episode-level 80/10/10: dt::train::split_80_10_10(n_episodes, seed); "
      "infos/split and episodes/split: 0 train, 1 val, 2 test";
  return m;
}

/// @brief Writes `d` as one safetensors file (the same keys as the HDF5 file; attributes go to
/// the metadata). Readable by dt::train::load_dataset_safetensors.
inline void write_dataset_safetensors(const Dataset& d, const std::string& path,
                                      const std::map<std::string, std::string>& attrs) {
  const EpisodeColumns c = episode_columns(d);
  io::SafetensorsWriter w;
  for (const auto& a : array_views(d, c)) w.add(a.name, a.dtype, a.shape, a.bytes);
  for (const auto& [k, v] : attrs) w.set_metadata(k, v);
  w.write(path);
}

}  // namespace gridshield::data
