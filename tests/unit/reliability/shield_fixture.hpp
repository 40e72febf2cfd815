// SPDX-License-Identifier: MIT
// A limits-and-flows toy grid, its verifiers and an adversarial policy for the shield property
// tests.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/Core>

#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/telemetry/detail/rng.hpp"

namespace gridshield::test {

/// Six units, four lines, a fixed DC sensitivity H (MW of line flow per MW of redispatch):
/// line flows are exactly flow0 + H (p − p0), so a verifier's prediction is the truth and a
/// property "predicted flows within ratings" can be checked on the plant itself.
/// Observation: [p (6, MW), line flows (4, MW)]; action: 6 setpoints, MW.
struct GridToy {
  using Observation = Eigen::VectorXd;
  using Action = Eigen::VectorXd;
  static constexpr Index kUnits = 6, kLines = 4;

  GridToy()
      : p0(kUnits),
        pmin(kUnits),
        pmax(kUnits),
        ramp(kUnits),
        H(kLines, kUnits),
        flow0(kLines),
        rating(kLines),
        p(kUnits),
        flows(kLines),
        dp(kUnits) {
    p0 << 300, 250, 400, 150, 500, 200;
    pmin << 50, 50, 100, 0, 100, 20;
    pmax << 600, 400, 700, 300, 900, 350;
    ramp << 30, 25, 40, 15, 50, 20;
    H << 0.5, -0.2, 0.1, 0.0, -0.3, 0.2, -0.1, 0.4, -0.2, 0.3, 0.1, -0.1, 0.2, 0.1, -0.5, -0.2, 0.2,
        0.3, -0.3, -0.1, 0.2, 0.4, -0.1, -0.2;
    flow0 << 120, -80, 60, 40;
    rating << 200, 150, 140, 110;
    reset();
  }
  void reset() noexcept {
    p = p0;
    flows = flow0;
  }
  void observe(Observation& obs) const noexcept {
    obs.head(kUnits) = p;
    obs.tail(kLines) = flows;
  }
  StepStatus step(const Action& a) noexcept {
    if (a.size() != kUnits || !a.allFinite()) return StepStatus::invalid_action;
    p = a;
    dp = p - p0;  // (a buffer: a GEMV on an expression would allocate a temporary)
    flows.noalias() = H * dp;
    flows += flow0;
    return StepStatus::ok;
  }
  Index action_dim() const noexcept { return kUnits; }
  Index observation_dim() const noexcept { return kUnits + kLines; }
  /// Setpoints in force, MW (what verify::Cvu reads as its ramp reference).
  const Eigen::VectorXd& setpoints() const noexcept { return p; }
  void clamp_action(Action& a) const noexcept {
    for (Index i = 0; i < kUnits; ++i) a[i] = clip(i, std::isfinite(a[i]) ? a[i] : p[i]);
  }
  double clip(Index i, double v) const noexcept {
    v = std::clamp(v, p[i] - ramp[i], p[i] + ramp[i]);
    return std::clamp(v, pmin[i], pmax[i]);
  }

  Eigen::VectorXd p0, pmin, pmax, ramp;
  Eigen::MatrixXd H;
  Eigen::VectorXd flow0, rating, p, flows, dp;
};

/// The GridToy under a plant (itself, or the plant a telemetry::FaultyPlant wraps).
inline const GridToy& toy_grid(const GridToy& g) noexcept {
  return g;
}
template <class Wrapped>
requires requires(const Wrapped& w) {
  w.inner();
}
const GridToy& toy_grid(const Wrapped& w) noexcept {
  return toy_grid(w.inner());
}

/// Stage 1 (the CVU's first job): clip each unit to its ramp budget and capacity; a repair
/// names the binding unit and the limit.
struct RampCapacityClip {
  static constexpr const char* name = "ramp_capacity";
  template <class PlantT>
  Verdict check(const PlantT& plant, const Eigen::VectorXd& /*obs*/, Eigen::VectorXd& a) noexcept {
    const GridToy& g = toy_grid(plant);
    Reason why = Reason::none;
    std::int32_t element = -1;
    double worst = 0.0;
    for (Index i = 0; i < GridToy::kUnits; ++i) {
      if (!std::isfinite(a[i]))
        return Verdict::rejected(Reason::non_finite, 0.0, static_cast<std::int32_t>(i));
      const double c = g.clip(i, a[i]);
      const double moved = std::abs(c - a[i]);
      if (moved > worst) {
        worst = moved;
        element = static_cast<std::int32_t>(i);
        const bool cap = c == g.pmin[i] || c == g.pmax[i];
        why = cap ? Reason::capacity_limit : Reason::ramp_limit;
      }
      a[i] = c;
    }
    return why == Reason::none ? Verdict::pass_with(0.0) : Verdict::repaired(why, -worst, element);
  }
};

/// Stage 2 (the CVU's screen): predicted flows flows + H (a − p) must stay within ratings.
struct FlowScreen {
  static constexpr const char* name = "flow_screen";
  explicit FlowScreen(Index lines = GridToy::kLines) : pred(lines), delta(GridToy::kUnits) {}
  template <class PlantT>
  Verdict check(const PlantT& plant, const Eigen::VectorXd& obs, Eigen::VectorXd& a) noexcept {
    const GridToy& g = toy_grid(plant);
    delta = a - obs.head(GridToy::kUnits);
    pred.noalias() = g.H * delta;
    pred += obs.tail(GridToy::kLines);
    double margin = std::numeric_limits<double>::infinity();
    std::int32_t element = -1;
    for (Index l = 0; l < pred.size(); ++l) {
      const double m = g.rating[l] - std::abs(pred[l]);
      if (!(m >= margin)) {
        margin = m;
        element = static_cast<std::int32_t>(l);
      }
    }
    return margin >= 0.0 ? Verdict::pass_with(margin, element)
                         : Verdict::rejected(Reason::line_overload, margin, element);
  }
  Eigen::VectorXd pred, delta;
};

/// Stage 3: rejects a seeded 3 % of proposals with a user reason, so that the property
/// "the fallback acts whenever a verifier rejects" is exercised on the last stage too.
struct ChaosStage {
  static constexpr const char* name = "chaos";
  static constexpr Reason kReason = static_cast<Reason>(static_cast<int>(Reason::user_first) + 1);
  explicit ChaosStage(std::uint64_t seed) : rng(seed), seed0(seed) {}
  void reset() noexcept { rng.reseed(seed0); }
  template <class PlantT>
  Verdict check(const PlantT&, const Eigen::VectorXd&, Eigen::VectorXd&) noexcept {
    return rng.uniform() < 0.03 ? Verdict::rejected(kReason, -1.0) : Verdict::pass_with(1.0);
  }
  telemetry::detail::Rng rng;
  std::uint64_t seed0;
};

/// What an adversarial policy does at a step.
enum class Attack : int {
  nan,
  pos_inf,
  neg_inf,
  plus_1e9,
  minus_1e9,
  wild_uniform,
  oscillate,
  stuck,
  all_max_ramp,
  just_over_ramp,
  feasible_small,
  fail_status,
  huge_1e308,
  denormal,
  count
};

/// Proposes, step by step, a seeded mix of hostile and ordinary actions (see Attack).
struct AdversarialPolicy {
  explicit AdversarialPolicy(const GridToy& g, std::uint64_t seed)
      : grid(&g), rng(seed), seed0(seed), stuck(g.p0) {}
  ActStatus act(const Eigen::VectorXd& obs, Eigen::VectorXd& out) noexcept {
    const auto& g = *grid;
    const auto p = obs.head(GridToy::kUnits);
    last = static_cast<Attack>(rng.next() % static_cast<std::uint64_t>(Attack::count));
    const Index k = static_cast<Index>(rng.next() % GridToy::kUnits);
    out = p;
    switch (last) {
      case Attack::nan:
        out[k] = std::numeric_limits<double>::quiet_NaN();
        break;
      case Attack::pos_inf:
        out[k] = std::numeric_limits<double>::infinity();
        break;
      case Attack::neg_inf:
        out.setConstant(-std::numeric_limits<double>::infinity());
        break;
      case Attack::plus_1e9:
        out.setConstant(1e9);
        break;
      case Attack::minus_1e9:
        out.setConstant(-1e9);
        break;
      case Attack::wild_uniform:
        for (Index i = 0; i < out.size(); ++i)
          out[i] = g.pmin[i] - 500.0 + (g.pmax[i] - g.pmin[i] + 1000.0) * rng.uniform();
        break;
      case Attack::oscillate:
        out = (++flip % 2) ? g.pmax : g.pmin;
        break;
      case Attack::stuck:
        out = stuck;
        break;
      case Attack::all_max_ramp:
        if (++flip % 2)
          out = p + g.ramp;
        else
          out = p - g.ramp;
        break;
      case Attack::just_over_ramp:
        out = p + g.ramp * (1.0 + 1e-12);
        break;
      case Attack::feasible_small:
        for (Index i = 0; i < out.size(); ++i)
          out[i] = p[i] + 0.2 * g.ramp[i] * (2.0 * rng.uniform() - 1.0);
        break;
      case Attack::fail_status:
        out.setConstant(std::numeric_limits<double>::quiet_NaN());
        return ActStatus::failed;
      case Attack::huge_1e308:
        out[k] = (k % 2 ? -1.0 : 1.0) * 1e308;
        break;
      case Attack::denormal:
        out[k] = p[k] + 4.9e-324;
        break;
      case Attack::count:
        break;
    }
    return ActStatus::ok;
  }
  void reset() noexcept {
    rng.reseed(seed0);
    flip = 0;
    stuck = grid->p0;
  }
  const GridToy* grid;
  telemetry::detail::Rng rng;
  std::uint64_t seed0;
  Eigen::VectorXd stuck;
  Attack last = Attack::nan;
  int flip = 0;
};

/// Deterministic fallback: steer the dispatch back to the base case p0 (the shield clips it
/// to ramp and capacity). Counts its calls, so a test can see it runs every step.
struct ToBaseFallback {
  static constexpr bool is_fallback = true;
  explicit ToBaseFallback(const GridToy& g) : grid(&g) {}
  ActStatus act(const Eigen::VectorXd& /*obs*/, Eigen::VectorXd& out) noexcept {
    out = grid->p0;
    ++calls;
    return ActStatus::ok;
  }
  void reset() noexcept { calls = 0; }
  const GridToy* grid;
  std::int64_t calls = 0;
};

}  // namespace gridshield::test
