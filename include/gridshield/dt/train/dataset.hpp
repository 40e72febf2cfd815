// SPDX-License-Identifier: MIT
// Offline dataset (D4RL layout) → normalised DT training windows: episodes, splits, batches.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/dt/config.hpp"
#include "gridshield/dt/train/model.hpp"
#include "gridshield/io/safetensors.hpp"

namespace gridshield::dt::train {

/// @brief A D4RL-layout offline dataset held in memory (docs/dataset.md#file-layout): N steps,
/// row-major.
struct OfflineDataset {
  Index steps = 0;                      ///< N
  Index state_dim = 0;                  ///< S
  Index act_dim = 0;                    ///< A
  std::vector<float> observations;      ///< (N, S) raw observations s_t
  std::vector<float> actions;           ///< (N, A) applied absolute setpoints a_t, MW
  std::vector<float> rewards;           ///< (N) r_t
  std::vector<std::uint8_t> terminals;  ///< (N) 1 = episode ended in a terminal state
  std::vector<std::uint8_t> timeouts;   ///< (N) 1 = episode truncated after this step
  /// (N, A) MW, optional (empty = not recorded): the reference controller's setpoints (the tuned
  /// AGC run in shadow, docs/dataset.md), the base of ActionSpace::area_residual.
  std::vector<float> reference_actions;
  /// (N), optional: the reward the reference controller (the tuned AGC alone, noise-free) earns
  /// at the same step of the same episode (gen_dataset --reference-rewards), the base of
  /// RtgMode::relative (docs/dt.md#relative-return-to-go).
  std::vector<float> reference_rewards;
  /// (N), optional (empty = every step on the variant the trainer is told): 1 where the step
  /// ran on the physical-inertia plant variant (gen_dataset --physical-fraction,
  /// `infos/physical_equivalents`), 0 on the data as given. It picks the plant whose tuned AGC
  /// train_dt replays for each episode's reference actions.
  std::vector<std::uint8_t> physical_equivalents;
  std::string source;  ///< file it came from (for messages and model cards)

  /// @throws LoadError on inconsistent sizes or non-finite values (naming the tensor and index).
  void validate() const {
    auto need = [&](const char* name, std::size_t got, Index want) {
      if (got != static_cast<std::size_t>(want))
        throw LoadError(source + ": tensor '" + name + "' has " + std::to_string(got) +
                        " values, expected " + std::to_string(want));
    };
    if (steps < 1 || state_dim < 1 || act_dim < 1)
      throw LoadError(source + ": empty dataset (steps, state or action dimension is 0)");
    need("observations", observations.size(), steps * state_dim);
    need("actions", actions.size(), steps * act_dim);
    need("rewards", rewards.size(), steps);
    need("terminals", terminals.size(), steps);
    need("timeouts", timeouts.size(), steps);
    auto finite = [&](const char* name, const std::vector<float>& v) {
      for (std::size_t i = 0; i < v.size(); ++i)
        if (!std::isfinite(v[i]))
          throw LoadError(source + ": tensor '" + name + "' has a non-finite value at flat index " +
                          std::to_string(i));
    };
    finite("observations", observations);
    finite("actions", actions);
    finite("rewards", rewards);
    if (!reference_actions.empty()) {
      need("reference_actions", reference_actions.size(), steps * act_dim);
      finite("reference_actions", reference_actions);
    }
    if (!reference_rewards.empty()) {
      need("reference_rewards", reference_rewards.size(), steps);
      finite("reference_rewards", reference_rewards);
    }
    if (!physical_equivalents.empty())
      need("infos/physical_equivalents", physical_equivalents.size(), steps);
  }
};

/// @brief RtgMode::relative (docs/dt.md#relative-return-to-go): every reward r_t becomes
///        r_t − r^ref_t, so each return-to-go, episode return, rtg_scale, training range and
///        held-out prompt computed from the rewards afterwards is relative to the reference
///        controller on the same disturbance. With the reference itself as the behaviour every
///        relative return-to-go is exactly 0.
/// @throws ConfigError naming the file when it has no reference rewards.
inline void make_rewards_relative(OfflineDataset& d) {
  if (d.reference_rewards.size() != static_cast<std::size_t>(d.steps))
    throw ConfigError(d.source +
                      ": --rtg relative needs the reference controller's rewards "
                      "(infos/reference_reward, gen_dataset --reference-rewards); the file has "
                      "none");
  for (std::size_t t = 0; t < d.rewards.size(); ++t) d.rewards[t] -= d.reference_rewards[t];
}

namespace detail {
inline std::vector<std::uint8_t> flags_from(const io::SafetensorsFile& f, const std::string& name) {
  const auto& info = f.info(name);
  std::vector<std::uint8_t> out(static_cast<std::size_t>(info.numel()));
  const auto b = f.bytes(name);
  switch (info.dtype) {
    case io::DType::U8:
    case io::DType::BOOL:
    case io::DType::I8:
      for (std::size_t i = 0; i < out.size(); ++i) out[i] = static_cast<std::uint8_t>(b[i]) != 0;
      break;
    case io::DType::F32: {
      const auto v = f.to_vector<float>(name);
      for (std::size_t i = 0; i < out.size(); ++i) out[i] = v[i] != 0.0f;
      break;
    }
    case io::DType::I64: {
      const auto v = f.to_vector<std::int64_t>(name);
      for (std::size_t i = 0; i < out.size(); ++i) out[i] = v[i] != 0;
      break;
    }
    default:
      throw LoadError(f.path() + ": tensor '" + name + "' has dtype " +
                      std::string(io::to_string(info.dtype)) +
                      ", expected BOOL, U8, I8, I64 or F32");
  }
  return out;
}
inline std::vector<float> floats_from(const io::SafetensorsFile& f, const std::string& name) {
  if (f.info(name).dtype == io::DType::F64) {
    const auto v = f.to_vector<double>(name);
    return std::vector<float>(v.begin(), v.end());
  }
  return f.to_vector<float>(name);
}
}  // namespace detail

/// @brief Reads the safetensors form of the dataset: tensors `observations` (N, S),
///        `actions` (N, A), `rewards` (N) or (N, 1) in F32/F64, `terminals` and `timeouts` (N)
///        in BOOL/U8/I8/I64/F32 — the D4RL keys, so the HDF5 and safetensors forms match — and
///        the optional reference controller's setpoints (N, A) F32/F64, `infos/reference_action`
///        as gen_dataset writes it (or `reference_actions`), and its rewards (N),
///        `infos/reference_reward` (or `reference_rewards`), and the plant variant of every step
///        (N), `infos/physical_equivalents` in BOOL/U8/I8/I64/F32.
/// @throws LoadError naming the file and tensor.
inline OfflineDataset load_dataset_safetensors(const std::string& path) {
  const auto f = io::SafetensorsFile::read(path);
  OfflineDataset d;
  d.source = path;
  const auto& obs = f.info("observations");
  const auto& act = f.info("actions");
  if (obs.shape.size() != 2)
    throw LoadError(path + ": tensor 'observations' has shape " + io::shape_string(obs.shape) +
                    ", expected [N, S]");
  if (act.shape.size() != 2 || act.shape[0] != obs.shape[0])
    throw LoadError(path + ": tensor 'actions' has shape " + io::shape_string(act.shape) +
                    ", expected [" + std::to_string(obs.shape[0]) + ", A]");
  d.steps = obs.shape[0];
  d.state_dim = obs.shape[1];
  d.act_dim = act.shape[1];
  d.observations = detail::floats_from(f, "observations");
  d.actions = detail::floats_from(f, "actions");
  d.rewards = detail::floats_from(f, "rewards");
  d.terminals = detail::flags_from(f, "terminals");
  d.timeouts = detail::flags_from(f, "timeouts");
  // gen_dataset writes the reference under infos/ (docs/dataset.md#file-layout)
  for (const char* name : {"infos/reference_action", "reference_actions"}) {
    if (!f.contains(name)) continue;
    const auto& ri = f.info(name);
    if (ri.shape.size() != 2 || ri.shape[0] != d.steps || ri.shape[1] != d.act_dim)
      throw LoadError(path + ": tensor '" + name + "' has shape " + io::shape_string(ri.shape) +
                      ", expected [" + std::to_string(d.steps) + ", " + std::to_string(d.act_dim) +
                      "] (the shape of 'actions')");
    d.reference_actions = detail::floats_from(f, name);
    break;
  }
  for (const char* name : {"infos/reference_reward", "reference_rewards"}) {
    if (!f.contains(name)) continue;
    const auto& ri = f.info(name);
    if (ri.numel() != d.steps)
      throw LoadError(path + ": tensor '" + name + "' has shape " + io::shape_string(ri.shape) +
                      ", expected [" + std::to_string(d.steps) + "] (one per step)");
    d.reference_rewards = detail::floats_from(f, name);
    break;
  }
  if (f.contains("infos/physical_equivalents"))
    d.physical_equivalents = detail::flags_from(f, "infos/physical_equivalents");
  d.validate();
  return d;
}

/// @brief Steps [begin, end) of one episode.
struct Episode {
  Index begin = 0, end = 0;
  Index length() const noexcept { return end - begin; }
};

/// @brief Episodes end after a step with terminals or timeouts set (and at the last step).
inline std::vector<Episode> split_episodes(const OfflineDataset& d) {
  std::vector<Episode> eps;
  Index b = 0;
  for (Index t = 0; t < d.steps; ++t)
    if (d.terminals[t] || d.timeouts[t] || t + 1 == d.steps) {
      eps.push_back({b, t + 1});
      b = t + 1;
    }
  return eps;
}

/// @brief Episode indices of the train / validation / test parts (docs/dataset.md#splits:
/// 80/10/10 by episode).
struct EpisodeSplit {
  std::vector<Index> train, val, test;
};

/// @brief Shuffles the episode indices with `seed` and cuts them 80/10/10 (at least one
///        validation episode when there are two or more episodes).
inline EpisodeSplit split_80_10_10(Index n_episodes, std::uint64_t seed) {
  std::vector<Index> idx(static_cast<std::size_t>(n_episodes));
  std::iota(idx.begin(), idx.end(), Index(0));
  std::mt19937_64 rng(seed);
  std::shuffle(idx.begin(), idx.end(), rng);
  Index n_val = n_episodes / 10, n_test = n_episodes / 10;
  if (n_val == 0 && n_episodes >= 2) n_val = 1;
  const Index n_train = n_episodes - n_val - n_test;
  EpisodeSplit s;
  s.train.assign(idx.begin(), idx.begin() + n_train);
  s.val.assign(idx.begin() + n_train, idx.begin() + n_train + n_val);
  s.test.assign(idx.begin() + n_train + n_val, idx.end());
  return s;
}

/// @brief The normalisation fitted on the training episodes (saved with the model).
///
///   state:   s_n = (s − state_mean) / state_std           (per feature; std < 1e-6 → 1)
///   action (ActionMode::delta):
///            Δa_n = (a_t − a_{t−1}) / action_scale        (per generator: 1.1 × the largest
///            |raw delta|; < 1e-6 → 1). The first step of an episode has no previous action:
///            its delta is 0. action_mean = 0. Why the largest and not the standard deviation:
///            the head ends in tanh, so |Δa| can never exceed action_scale; scaled by one
///            standard deviation of the mostly-noise deltas (≈ 11 MW on the NPCC data) the
///            policy could not follow a 300 MW load step as fast as the PID it learns from.
///   action (ActionMode::absolute):
///            a_n = (a_t − action_mean) / action_scale     (action_mean = the mean setpoint,
///            action_scale = 1.1 × the largest |a_t − action_mean| per generator, so every
///            training target lies inside the tanh head's (−1, 1); < 1e-6 → 1).
///   return:  R̂_t = (Σ_{t' ≥ t in the episode} r_t') / rtg_scale, rtg_scale = the
///            `rtg_quantile` quantile of |episode return| over the training episodes (default
///            0.5, the median: the NPCC data's worst episodes have returns 100-300x the median
///            (load steps that overload lines), and scaling by them would squeeze every other
///            prompt into a sliver near 0; typical R̂ lie in [−1, 0], those few far below −1).
///   target_return = best training-episode return + 10 % of its magnitude (the "stitching"
///            prompt above the best return, docs/dt.md#normalisation), reward units; or, with
///            held_out_prompt(), a quantile of the held-out episodes' returns clamped into
///            [rtg_min, rtg_max].
///   rtg_min, rtg_max = the smallest and largest return-to-go of any training step.
/// ActionScaling::quantile replaces "1.1 × the largest |x|" by the `scale_quantile` quantile of
/// |x| over the training steps (per output; docs/dt.md#normalisation): rare load-step spikes then
/// no longer squeeze the typical target into a sliver near 0. zero_action_mean keeps
/// action_mean = 0 in absolute mode (the area residual, whose 0 is the reference AGC).
struct Normalisation {
  Eigen::VectorXf state_mean, state_std, action_scale, action_mean;
  ActionMode mode = ActionMode::delta;
  double rtg_scale = 1.0;
  double best_return = 0.0;
  double target_return = 0.0;
  double rtg_min = 0.0, rtg_max = 0.0;
};

/// How fit_normalisation() treats actions and returns.
struct NormalisationOptions {
  ActionMode mode = ActionMode::delta;
  double rtg_quantile = 0.5;  ///< in (0, 1]; 1 = the largest |episode return|
  ActionScaling scaling = ActionScaling::max;
  double scale_quantile = 0.99;   ///< with ActionScaling::quantile, in (0, 1]
  bool zero_action_mean = false;  ///< absolute mode: action_mean = 0 (area residuals)
};

namespace detail {
/// Nearest-rank quantile of v (sorted in place): the smallest value with at least q of v at or
/// below it; 0 for an empty v.
inline double nearest_rank(std::vector<double>& v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::min(v.size(), std::max<std::size_t>(rank, 1)) - 1];
}
}  // namespace detail

/// @brief Episodes of `which` whose last step is not flagged terminal (docs/dataset.md#splits:
///        a terminal episode ended because the plant's solver failed; its tail is not
///        behaviour to imitate).
inline std::vector<Index> non_terminal(const OfflineDataset& d, const std::vector<Episode>& eps,
                                       const std::vector<Index>& which) {
  std::vector<Index> out;
  for (Index e : which)
    if (!d.terminals[eps[static_cast<std::size_t>(e)].end - 1]) out.push_back(e);
  return out;
}

inline Normalisation fit_normalisation(const OfflineDataset& d, const std::vector<Episode>& eps,
                                       const std::vector<Index>& train,
                                       const NormalisationOptions& opt = {}) {
  if (!(opt.rtg_quantile > 0.0 && opt.rtg_quantile <= 1.0))
    throw ConfigError("dt::train::fit_normalisation: rtg_quantile must be in (0, 1]");
  if (!(opt.scale_quantile > 0.0 && opt.scale_quantile <= 1.0))
    throw ConfigError("dt::train::fit_normalisation: scale_quantile must be in (0, 1]");
  const Index S = d.state_dim, A = d.act_dim;
  const bool absolute = opt.mode == ActionMode::absolute;
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(S), sq = Eigen::VectorXd::Zero(S);
  Eigen::VectorXd asum = Eigen::VectorXd::Zero(A);
  double n = 0, nd = 0, best = -std::numeric_limits<double>::infinity();
  double rtg_lo = std::numeric_limits<double>::infinity(), rtg_hi = -rtg_lo;
  std::vector<double> abs_ret;
  for (Index e : train) {
    const auto& ep = eps[static_cast<std::size_t>(e)];
    double ret = 0;
    for (Index t = ep.end - 1; t >= ep.begin; --t) {  // the returns-to-go, as WindowData
      ret += d.rewards[t];
      rtg_lo = std::min(rtg_lo, ret);
      rtg_hi = std::max(rtg_hi, ret);
    }
    ret = 0;
    for (Index t = ep.begin; t < ep.end; ++t) {
      Eigen::Map<const Eigen::VectorXf> s(&d.observations[t * S], S);
      sum += s.cast<double>();
      sq += s.cast<double>().cwiseAbs2();
      if (absolute) asum += Eigen::Map<const Eigen::VectorXf>(&d.actions[t * A], A).cast<double>();
      n += 1;
      if (t > ep.begin) nd += 1;
      ret += d.rewards[t];
    }
    abs_ret.push_back(std::abs(ret));
    best = std::max(best, ret);
  }
  if (n < 1) throw ConfigError(d.source + ": the training split has no steps");
  Normalisation z;
  z.mode = opt.mode;
  const Eigen::VectorXd mean = sum / n;
  const Eigen::VectorXd var = (sq / n - mean.cwiseAbs2()).cwiseMax(0.0);
  z.state_mean = mean.cast<float>();
  auto floor1 = [](double v) { return v < 1e-6 ? 1.0 : v; };  // a constant channel keeps scale 1
  z.state_std = var.cwiseSqrt().unaryExpr(floor1).cast<float>();
  // Largest |x(t)| per unit over the training steps t in [ep.begin + skip, ep.end), times
  // 1.1; or (ActionScaling::quantile) the scale_quantile quantile of |x(t)|.
  auto max_abs = [&](Index skip, auto x) {
    Eigen::VectorXd m = Eigen::VectorXd::Zero(A);
    if (opt.scaling == ActionScaling::quantile) {
      std::vector<std::vector<double>> col(static_cast<std::size_t>(A));
      for (Index e : train) {
        const auto& ep = eps[static_cast<std::size_t>(e)];
        for (Index t = ep.begin + skip; t < ep.end; ++t) {
          const Eigen::VectorXd v = x(t);
          for (Index j = 0; j < A; ++j) col[static_cast<std::size_t>(j)].push_back(std::abs(v[j]));
        }
      }
      for (Index j = 0; j < A; ++j)
        m[j] = detail::nearest_rank(col[static_cast<std::size_t>(j)], opt.scale_quantile);
      return m;
    }
    for (Index e : train) {
      const auto& ep = eps[static_cast<std::size_t>(e)];
      for (Index t = ep.begin + skip; t < ep.end; ++t) m = m.cwiseMax(x(t).cwiseAbs());
    }
    return Eigen::VectorXd(1.1 * m);
  };
  auto action = [&](Index t) { return Eigen::Map<const Eigen::VectorXf>(&d.actions[t * A], A); };
  if (absolute) {
    const Eigen::VectorXd am = opt.zero_action_mean ? Eigen::VectorXd(Eigen::VectorXd::Zero(A))
                                                    : Eigen::VectorXd(asum / n);
    const Eigen::VectorXd amax =
        max_abs(0, [&](Index t) { return Eigen::VectorXd(action(t).cast<double>() - am); });
    z.action_mean = am.cast<float>();
    z.action_scale = amax.unaryExpr(floor1).cast<float>();
  } else if (nd >= 1) {
    const Eigen::VectorXd dmax = max_abs(
        1, [&](Index t) { return Eigen::VectorXd((action(t) - action(t - 1)).cast<double>()); });
    z.action_scale = dmax.unaryExpr(floor1).cast<float>();
    z.action_mean = Eigen::VectorXf::Zero(A);
  } else {
    z.action_scale = Eigen::VectorXf::Ones(A);
    z.action_mean = Eigen::VectorXf::Zero(A);
  }
  const double q = detail::nearest_rank(abs_ret, opt.rtg_quantile);
  z.rtg_scale = q > 0 ? q : 1.0;
  z.best_return = best;
  z.target_return = best + 0.1 * std::abs(best);
  z.rtg_min = rtg_lo;
  z.rtg_max = rtg_hi;
  return z;
}

/// @brief The prompt chosen on held-out episodes (docs/dt.md#prompt): the `quantile` quantile
///        (nearest rank) of the returns of the episodes `held_out` (validation episodes, never
///        the training ones), clamped into the training range [z.rtg_min, z.rtg_max] so the
///        model is never asked for a return-to-go it has not seen.
/// @throws ConfigError when held_out is empty or quantile is outside (0, 1].
inline double held_out_prompt(const OfflineDataset& d, const std::vector<Episode>& eps,
                              const std::vector<Index>& held_out, const Normalisation& z,
                              double quantile) {
  if (held_out.empty())
    throw ConfigError(d.source + ": no held-out episodes to choose the prompt on");
  if (!(quantile > 0.0 && quantile <= 1.0))
    throw ConfigError("dt::train::held_out_prompt: quantile must be in (0, 1]");
  std::vector<double> rets;
  for (Index e : held_out) {
    const auto& ep = eps[static_cast<std::size_t>(e)];
    double r = 0;
    for (Index t = ep.begin; t < ep.end; ++t) r += d.rewards[t];
    rets.push_back(r);
  }
  return std::clamp(detail::nearest_rank(rets, quantile), z.rtg_min, z.rtg_max);
}

/// @brief An owning batch of B windows (the storage behind a BatchView).
template <class S>
struct Batch {
  AlignedVector<S> rtg, states, actions, targets;
  AlignedVector<std::int64_t> timesteps;
  Index count = 0;
  Batch() = default;
  Batch(const NetDims& d, Index capacity)
      : rtg(capacity * d.context),
        states(capacity * d.context * d.state_dim),
        actions(capacity * d.context * d.act_dim),
        targets(capacity * d.context * d.act_dim),
        timesteps(capacity * d.context) {}
  BatchView<S> view() const {
    return {rtg.data(), states.data(), actions.data(), timesteps.data(), targets.data(), count};
  }
};

/// @brief The dataset normalised once, plus the window starts of each split.
///
/// A window is K consecutive steps inside one episode (episodes shorter than K contribute
/// none). Tokens of window step k: R̂_k, the normalised state, and as action token the
/// normalised delta Δa_k (or, in ActionMode::absolute, the normalised setpoint) (teacher forcing:
/// state token k sees Δa_0..Δa_{k−1}); the target of state token k is Δa_k. Timestep = step index
/// within the episode, clamped to max_timestep−1.
class WindowData {
 public:
  WindowData(const OfflineDataset& d, const NetDims& dims, const Normalisation& z,
             const std::vector<Episode>& eps)
      : dims_(dims) {
    if (d.state_dim != dims.state_dim || d.act_dim != dims.act_dim)
      throw ConfigError(d.source + ": dataset has state/action dims " +
                        std::to_string(d.state_dim) + "/" + std::to_string(d.act_dim) +
                        ", the model " + std::to_string(dims.state_dim) + "/" +
                        std::to_string(dims.act_dim));
    const Index S = d.state_dim, A = d.act_dim;
    states_.resize(d.observations.size());
    deltas_.assign(d.actions.size(), 0.0f);
    rtg_.resize(static_cast<std::size_t>(d.steps));
    tstep_.resize(static_cast<std::size_t>(d.steps));
    for (Index t = 0; t < d.steps; ++t)
      for (Index j = 0; j < S; ++j)
        states_[t * S + j] = (d.observations[t * S + j] - z.state_mean[j]) / z.state_std[j];
    for (const auto& ep : eps) {
      double acc = 0;
      for (Index t = ep.end - 1; t >= ep.begin; --t) {
        acc += d.rewards[t];
        rtg_[t] = static_cast<float>(acc / z.rtg_scale);
        tstep_[t] = std::min<std::int64_t>(t - ep.begin, dims.max_timestep - 1);
        if (z.mode == ActionMode::absolute)
          for (Index j = 0; j < A; ++j)
            deltas_[t * A + j] = (d.actions[t * A + j] - z.action_mean[j]) / z.action_scale[j];
        else if (t > ep.begin)
          for (Index j = 0; j < A; ++j)
            deltas_[t * A + j] =
                (d.actions[t * A + j] - d.actions[(t - 1) * A + j]) / z.action_scale[j];
      }
    }
  }

  /// Window starts of the given episodes.
  std::vector<Index> windows(const std::vector<Episode>& eps,
                             const std::vector<Index>& which) const {
    std::vector<Index> w;
    for (Index e : which) {
      const auto& ep = eps[static_cast<std::size_t>(e)];
      for (Index s = ep.begin; s + dims_.context <= ep.end; ++s) w.push_back(s);
    }
    return w;
  }

  /// Fills `b` with the windows starting at starts[0..n).
  template <class S>
  void fill(Batch<S>& b, const Index* starts, Index n) const {
    const Index K = dims_.context, Sd = dims_.state_dim, A = dims_.act_dim;
    b.count = n;
    for (Index i = 0; i < n; ++i) {
      const Index s0 = starts[i];
      for (Index k = 0; k < K; ++k) {
        const Index t = s0 + k, r = i * K + k;
        b.rtg[r] = static_cast<S>(rtg_[t]);
        b.timesteps[r] = tstep_[t];
        std::copy_n(&states_[t * Sd], Sd, &b.states[r * Sd]);
        std::copy_n(&deltas_[t * A], A, &b.actions[r * A]);
        std::copy_n(&deltas_[t * A], A, &b.targets[r * A]);
      }
    }
  }

 private:
  NetDims dims_;
  std::vector<float> states_, deltas_, rtg_;
  std::vector<std::int64_t> tstep_;
};

/// @brief The MSE of the constant predictor 0 on `windows` (the mean squared normalised target):
///        the floor a trained model must beat. For delta actions 0 means "no change", the
///        trivial hold-the-dispatch policy; for absolute actions it means "the mean setpoint".
inline double zero_predictor_mse(const WindowData& data, const NetDims& dims,
                                 const std::vector<Index>& windows) {
  Batch<float> b(dims, 1);
  double s = 0;
  const Index n = dims.context * dims.act_dim;
  for (Index w : windows) {
    data.fill(b, &w, 1);
    for (Index k = 0; k < n; ++k) s += static_cast<double>(b.targets[k]) * b.targets[k];
  }
  return windows.empty() ? 0.0 : s / static_cast<double>(n * static_cast<Index>(windows.size()));
}

}  // namespace gridshield::dt::train
