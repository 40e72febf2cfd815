// SPDX-License-Identifier: MIT
// The evaluation protocol of docs/evaluation.md#protocol: 22 deterministic episodes of 400 control
// steps.
//
// The paper fixes the count (20 random load-step episodes + 2 stress episodes), the length
// (400 steps of 0.1 s) and the seed (31415), but not the draw. Ours, documented here and in
// the README, is:
//  * random episode e (0..19): 1 to 3 load steps; each at a bus drawn uniformly from the
//    buses with a positive constant-power load, at a time uniform in [2, 30] s (rounded to
//    the 0.1 s control grid), of +-(50..300) MW (sign and size uniform), with a reactive
//    part at the system's average load power factor (load_step_q_mvar: q = p * sum Q_load /
//    sum P_load, never more than 0.5 Mvar per MW). Until December 2026 it was the bus's own
//    power factor, and bus 92 (10 MW, 320 Mvar) turned -247 MW into -7,894 Mvar and collapsed
//    the plant under every controller; the draw itself (buses, times, sizes) is unchanged;
//  * "tie-trip": the 345 kV tie between bus 29 (NORTHFIELD, NEPOOL) and bus 37 (NEW SEATHED,
//    NYISO) trips at t = 2 s; from t = 5 s a load at bus 37 pulses +260 MW / -260 MW
//    alternately every 5 s (steps at 5, 10, 15... s, each step 520 MW so the load swings
//    between +260 and -260 MW about its base);
//  * "extreme-step": +1200 MW at the largest load bus of NYISO at t = 2 s (about 4 % of the
//    system load, four times the largest random step).
// The draw uses std::mt19937_64 with std::uniform_*_distribution of libstdc++, so it is
// reproducible for a given standard library; `describe()` prints it for the report.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/dynamics/events.hpp"
#include "gridshield/power/network.hpp"

namespace gridshield::eval {

/// One evaluation episode: a name, a kind and its scheduled events.
struct EpisodeSpec {
  std::string name;                            ///< "random-07", "tie-trip", "extreme-step"
  bool stress = false;                         ///< one of the two stress episodes
  int steps = 400;                             ///< control steps of 0.1 s
  std::vector<power::dynamics::Event> events;  ///< in time order
};

/// Settings of the protocol (defaults: docs/evaluation.md#protocol).
struct ProtocolConfig {
  std::uint64_t seed = 31415;
  int random_episodes = 20;
  int steps = 400;
  double min_step_mw = 50.0, max_step_mw = 300.0;
  int max_steps_per_episode = 3;
  double first_event_s = 2.0, last_event_s = 30.0;
  double pulse_mw = 260.0;
  double pulse_period_s = 5.0;
  double extreme_step_mw = 1200.0;
  bool include_stress = true;
  double max_q_per_mw = 0.5;  ///< cap on |Q/P| of a load step (load_step_q_mvar)
};

/// @brief Reactive part of a load step of `p_mw` at the system's average load power factor:
/// p * sum Q_load / sum P_load over the buses with a positive load, the ratio clipped to
/// +-max_q_per_mw (docs/evaluation.md#protocol).
inline double load_step_q_mvar(const power::Network& net, double p_mw, double max_q_per_mw = 0.5) {
  double sp = 0.0, sq = 0.0;
  for (const auto& b : net.buses)
    if (b.load_p_mw > 0.0) {
      sp += b.load_p_mw;
      sq += b.load_q_mvar;
    }
  const double r = sp > 0 ? std::clamp(sq / sp, -max_q_per_mw, max_q_per_mw) : 0.0;
  return p_mw * r;
}

namespace detail {
inline Index find_bus(const power::Network& net, int number) {
  for (std::size_t i = 0; i < net.buses.size(); ++i)
    if (net.buses[i].number == number) return static_cast<Index>(i);
  throw ConfigError("eval protocol: bus " + std::to_string(number) + " is not in the network");
}
inline Index find_branch(const power::Network& net, int a, int b) {
  for (std::size_t k = 0; k < net.branches.size(); ++k) {
    const auto& br = net.branches[k];
    if ((br.from_number == a && br.to_number == b) || (br.from_number == b && br.to_number == a))
      return static_cast<Index>(k);
  }
  throw ConfigError("eval protocol: no branch between buses " + std::to_string(a) + " and " +
                    std::to_string(b));
}
inline power::dynamics::Event load_step(double t_s, Index bus, double p_mw, double q_mvar) {
  power::dynamics::Event e;
  e.t_s = t_s;
  e.kind = power::dynamics::EventKind::load_step;
  e.index = bus;
  e.p_mw = p_mw;
  e.q_mvar = q_mvar;
  return e;
}
}  // namespace detail

/// @brief The bus with the largest load in the area named `area` (trailing blanks of the RAW
/// name ignored), or in the whole network when no area has that name.
inline Index largest_load_bus(const power::Network& net, const std::string& area) {
  int number = -1;
  for (const auto& a : net.areas) {
    const auto end = a.name.find_last_not_of(' ');
    if (end != std::string::npos && a.name.substr(0, end + 1) == area) number = a.number;
  }
  Index best = -1;
  double best_p = -1.0;
  for (std::size_t i = 0; i < net.buses.size(); ++i) {
    const auto& b = net.buses[i];
    if ((number < 0 || b.area == number) && b.load_p_mw > best_p) {
      best_p = b.load_p_mw;
      best = static_cast<Index>(i);
    }
  }
  return best;
}

/// @brief Index of the bus-29 - bus-37 tie (the paper's "branch 120") in `net.branches`.
inline Index tie_29_37(const power::Network& net) {
  return detail::find_branch(net, 29, 37);
}

/// @brief The episodes of docs/evaluation.md#protocol for `net` (20 random + 2 stress by default).
/// @throws ConfigError if the network lacks the buses or the tie the stress episodes need.
inline std::vector<EpisodeSpec> make_protocol(const power::Network& net,
                                              const ProtocolConfig& cfg = {}) {
  std::vector<Index> load_buses;
  for (std::size_t i = 0; i < net.buses.size(); ++i)
    if (net.buses[i].load_p_mw > 0.0) load_buses.push_back(static_cast<Index>(i));
  if (load_buses.empty()) throw ConfigError("eval protocol: the network has no loads");

  std::mt19937_64 rng(cfg.seed);
  std::uniform_int_distribution<int> n_steps(1, cfg.max_steps_per_episode);
  std::uniform_int_distribution<std::size_t> pick(0, load_buses.size() - 1);
  std::uniform_real_distribution<double> when(cfg.first_event_s, cfg.last_event_s);
  std::uniform_real_distribution<double> size(cfg.min_step_mw, cfg.max_step_mw);
  std::bernoulli_distribution up(0.5);

  std::vector<EpisodeSpec> out;
  for (int e = 0; e < cfg.random_episodes; ++e) {
    EpisodeSpec ep;
    char name[32];
    std::snprintf(name, sizeof name, "random-%02d", e);
    ep.name = name;
    ep.steps = cfg.steps;
    const int n = n_steps(rng);
    for (int j = 0; j < n; ++j) {
      const Index bus = load_buses[pick(rng)];
      const double t = std::round(when(rng) * 10.0) / 10.0;
      const double p = (up(rng) ? 1.0 : -1.0) * size(rng);
      ep.events.push_back(detail::load_step(t, bus, p, load_step_q_mvar(net, p, cfg.max_q_per_mw)));
    }
    std::sort(ep.events.begin(), ep.events.end(),
              [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
    out.push_back(std::move(ep));
  }
  if (!cfg.include_stress) return out;

  const double horizon_s = cfg.steps * 0.1;
  {  // tie trip + alternating pulses at the NYISO end of the tie
    EpisodeSpec ep;
    ep.name = "tie-trip";
    ep.stress = true;
    ep.steps = cfg.steps;
    power::dynamics::Event trip;
    trip.t_s = 2.0;
    trip.kind = power::dynamics::EventKind::branch_trip;
    trip.index = tie_29_37(net);
    ep.events.push_back(trip);
    const Index bus37 = detail::find_bus(net, 37);
    double level = 0.0;
    int k = 0;
    for (double t = cfg.pulse_period_s; t < horizon_s - 1e-9; t += cfg.pulse_period_s, ++k) {
      const double target = (k % 2 == 0) ? cfg.pulse_mw : -cfg.pulse_mw;
      ep.events.push_back(detail::load_step(t, bus37, target - level, 0.0));
      level = target;
    }
    out.push_back(std::move(ep));
  }
  {  // extreme load step at NYISO's largest load bus
    const Index best = largest_load_bus(net, "NYISO");
    EpisodeSpec ep;
    ep.name = "extreme-step";
    ep.stress = true;
    ep.steps = cfg.steps;
    ep.events.push_back(
        detail::load_step(2.0, best, cfg.extreme_step_mw,
                          load_step_q_mvar(net, cfg.extreme_step_mw, cfg.max_q_per_mw)));
    out.push_back(std::move(ep));
  }
  return out;
}

/// @brief One line per episode and event, for reports ("random-03: t=12.3 s bus 21 +140.2 MW").
inline std::string describe(const power::Network& net, const std::vector<EpisodeSpec>& eps) {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(1);
  for (const auto& ep : eps) {
    os << ep.name << ":";
    for (const auto& e : ep.events) {
      os << " [t=" << e.t_s << " s ";
      switch (e.kind) {
        case power::dynamics::EventKind::load_step:
          os << "load bus " << net.buses[static_cast<std::size_t>(e.index)].number << " "
             << (e.p_mw >= 0 ? "+" : "") << e.p_mw << " MW";
          break;
        case power::dynamics::EventKind::branch_trip: {
          const auto& br = net.branches[static_cast<std::size_t>(e.index)];
          os << "trip " << br.from_number << "-" << br.to_number;
          break;
        }
        default:
          os << "event";
          break;
      }
      os << "]";
    }
    os << "\n";
  }
  return os.str();
}

}  // namespace gridshield::eval
