// SPDX-License-Identifier: MIT
// dt::probe_outputs and dt::load_checked: refuse, at load time, a model whose outputs are NaN/Inf.
//
// Weights::load already refuses non-finite parameters, but finite parameters can still make the
// network overflow (a LayerNorm gain or head weight of 1e38 is a valid float; its products are
// not). Such a model would make every act() return non_finite_output, i.e. silently run on the
// fallback for the whole episode. The probe runs the network once on a few deterministic
// windows at full context and throws before the model is ever handed to a policy.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/dt/config.hpp"
#include "gridshield/dt/forward.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/dt/workspace.hpp"

namespace gridshield::dt {

/// @brief What probe_outputs feeds the network.
///
/// Windows (each K = `context` timesteps, so every prefix length 1..K is covered by causality:
/// row k of the full pass is the decision on the first k+1 steps):
///  - "mean state": normalised states 0 (the normalisation's mean), zero action tokens,
///    return-to-go = target_return / rtg_scale, timesteps 0..K-1;
///  - "zero observation": raw observation 0, i.e. normalised -mean/std, return-to-go 0,
///    the last K rows of the timestep table;
///  - `random_windows` seeded windows: normalised states N(0, state_sigma²), action tokens
///    U(-1, 1), return-to-go uniform between 0 and 2·target_return/rtg_scale (±1 if that is 0),
///    a random run of consecutive timesteps.
struct ProbeOptions {
  Index random_windows = 3;        ///< seeded random windows besides the two fixed ones
  std::uint32_t seed = 20240613u;  ///< seed of the random windows (deterministic probe)
  double state_sigma = 3.0;        ///< std of the random normalised states (3σ covers most data)
  Index context = 0;               ///< K of the probe windows; 0 = the model's trained context
};

/// @brief What a passed probe saw.
struct ProbeReport {
  Index windows = 0;            ///< windows run
  Index outputs_checked = 0;    ///< head outputs checked (windows · K · A)
  double max_abs_output = 0.0;  ///< largest |denormalised action| seen (action units)
};

/// @brief Runs `w` on the ProbeOptions windows and checks every head output, raw and
/// denormalised in double as DtPolicy does (norm.action_scale ⊙ out, + norm.action_mean in
/// absolute mode), is finite.
/// @param source the model's file name (or another description) for the error message.
/// @throws LoadError naming `source`, the window, the step and the action index of the first
///         non-finite output; ConfigError when the options are unusable or `w` is stale
///         (params_mut() without repack()).
/// @note Allocates (a Workspace); for load time, not the hot path. Deterministic.
inline ProbeReport probe_outputs(const Weights& w, const std::string& source,
                                 const ProbeOptions& opt = {}) {
  const Config& c = w.config();
  if (w.params().empty()) throw ConfigError("dt::probe_outputs: " + source + ": empty weights");
  if (w.packed_stale())
    throw ConfigError("dt::probe_outputs: " + source + ": weights changed without repack()");
  if (opt.random_windows < 0 || opt.context < 0 || !(opt.state_sigma >= 0.0) ||
      !std::isfinite(opt.state_sigma))
    throw ConfigError(
        "dt::probe_outputs: random_windows and context must be >= 0, "
        "state_sigma finite and >= 0");
  const Index K = opt.context > 0 ? opt.context : c.context;
  const Index S = c.state_dim, A = c.act_dim;
  Workspace ws(w, K);
  std::vector<float> rtg(static_cast<std::size_t>(K)), states(static_cast<std::size_t>(K * S)),
      actions(static_cast<std::size_t>(K * A));
  std::vector<std::int64_t> ts(static_cast<std::size_t>(K));
  const double target = c.target_return / c.rtg_scale;
  const Eigen::VectorXf& scale = w.action_scale();
  const Eigen::VectorXf& offset = w.action_mean();
  const bool absolute = c.action_mode == ActionMode::absolute;
  ProbeReport rep;

  auto set_timesteps = [&](std::int64_t first) {
    for (Index k = 0; k < K; ++k)
      ts[static_cast<std::size_t>(k)] = std::clamp<std::int64_t>(first + k, 0, c.max_timestep - 1);
  };
  auto run = [&](const std::string& name) {
    const Window win{rtg.data(), states.data(), actions.data(), ts.data(), K};
    const auto out = forward(w, ws, win);
    for (Index k = 0; k < K; ++k)
      for (Index j = 0; j < A; ++j) {
        const float raw = out(k, j);
        const double act =
            static_cast<double>(scale[j]) * raw + (absolute ? static_cast<double>(offset[j]) : 0.0);
        if (!std::isfinite(raw) || !std::isfinite(act))
          throw LoadError(source +
                          ": model refused, its output is not finite on the load probe "
                          "(window '" +
                          name + "', K = " + std::to_string(K) + ", step " + std::to_string(k) +
                          ", action " + std::to_string(j) + ": head " + std::to_string(raw) +
                          ", action " + std::to_string(act) +
                          "); a parameter overflows the network (e.g. a huge LayerNorm gain or "
                          "head weight)");
        rep.max_abs_output = std::max(rep.max_abs_output, std::abs(act));
      }
    ++rep.windows;
    rep.outputs_checked += K * A;
  };

  // The normalisation's mean state, at the start of an episode with the default prompt.
  std::fill(rtg.begin(), rtg.end(), static_cast<float>(target));
  std::fill(states.begin(), states.end(), 0.0f);
  std::fill(actions.begin(), actions.end(), 0.0f);
  set_timesteps(0);
  run("mean state");

  // An all-zero raw observation (a dead telemetry frame), late in an episode, prompt used up.
  const Eigen::VectorXf zero_obs = (-w.state_mean().array() / w.state_std().array()).matrix();
  for (Index k = 0; k < K; ++k)
    std::copy(zero_obs.data(), zero_obs.data() + S, states.data() + k * S);
  std::fill(rtg.begin(), rtg.end(), 0.0f);
  set_timesteps(c.max_timestep - K);
  run("zero observation");

  std::mt19937 rng(opt.seed);
  std::normal_distribution<float> ns(0.0f, static_cast<float>(opt.state_sigma));
  std::uniform_real_distribution<float> ua(-1.0f, 1.0f);
  const double rtg_hi = target != 0.0 ? 2.0 * target : 1.0, rtg_lo = target != 0.0 ? 0.0 : -1.0;
  std::uniform_real_distribution<double> ur(std::min(rtg_lo, rtg_hi), std::max(rtg_lo, rtg_hi));
  std::uniform_int_distribution<std::int64_t> ut(0, std::max<std::int64_t>(0, c.max_timestep - K));
  for (Index r = 0; r < opt.random_windows; ++r) {
    for (auto& v : states) v = ns(rng);
    for (auto& v : actions) v = ua(rng);
    for (auto& v : rtg) v = static_cast<float>(ur(rng));
    set_timesteps(ut(rng));
    run("random " + std::to_string(r) + " (seed " + std::to_string(opt.seed) + ")");
  }
  return rep;
}

/// @brief Weights::load(path) followed by probe_outputs(w, path, opt): a model that loads but
/// cannot produce finite actions is refused at load, naming the file.
/// @throws LoadError / ConfigError as Weights::load and probe_outputs.
inline Weights load_checked(const std::string& path, const ProbeOptions& opt = {}) {
  Weights w = Weights::load(path);
  probe_outputs(w, path, opt);
  return w;
}

}  // namespace gridshield::dt
