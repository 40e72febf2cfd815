// SPDX-License-Identifier: MIT
// dt::DtPolicy: the Decision Transformer as a gridshield Policy (history, prompt, action deltas).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include <Eigen/Core>

#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/dt/forward.hpp"
#include "gridshield/dt/parallel.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/dt/workspace.hpp"

namespace gridshield::dt {

/// @brief Reward of one step, r_t = f(s_t, a_t): the observation the policy acted on and the
/// action the plant actually received. Must be noexcept and allocation-free; `user` is
/// DtPolicy::Options::reward_user. The return-to-go prompt falls by r_t after each step.
using RewardFn = double (*)(const Eigen::VectorXd& observation, const Eigen::VectorXd& applied,
                            void* user) noexcept;

/// @brief A Decision Transformer policy over Eigen::VectorXd observations and actions.
///
/// Per decision t (docs/dt.md#policy):
///  1. the observation s_t (dim S = state_dim) is normalised, ŝ = (s - norm.state_mean) /
///     norm.state_std, and appended to a ring of the last K (R̂, ŝ, â) tokens with
///     R̂_t = (target_return - Σ_{τ<t} r_τ) / rtg_scale and timestep min(t, max_timestep-1);
///  2. dt::forward_decision gives the normalised delta Δâ_t at the last state token;
///  3. Δa = norm.action_scale ⊙ Δâ (denormalise), then EMA smoothing
///     d_t = α Δa + (1-α) d_{t-1}, then the ramp clip |d_t| ≤ ramp_limit (per unit);
///  4. the proposal is a_t = a_applied + d_t, the last applied dispatch plus the delta.
/// With Config::action_mode = absolute the head gives normalised setpoints instead: step 3
/// starts from Δa = norm.action_mean + norm.action_scale ⊙ â − a_applied (so smoothing and the
/// ramp clip still act on the change), and the action token is (a − action_mean) / action_scale.
/// After the shield's decision, on_applied(a) records what the plant really got: the action
/// token of step t becomes (a - a_applied) / action_scale, the EMA state becomes that applied
/// delta, r_t = reward(s_t, a) is subtracted from the prompt, and a_applied = a. If on_applied
/// is not called before the next act(), the proposal is taken as applied.
/// When the model records the range of its training returns-to-go (config rtg_min / rtg_max,
/// docs/dt.md#prompt), the prompt starts clamped into it and stays there after every reward.
///
/// act() is noexcept and allocation-free after construction; it returns
/// ActStatus::invalid_observation (size or NaN/Inf; nothing recorded) or
/// ActStatus::non_finite_output (the network or the arithmetic produced NaN/Inf).
class DtPolicy {
 public:
  using Observation = Eigen::VectorXd;
  using Action = Eigen::VectorXd;

  /// Behaviour settings (all validated by the constructor).
  struct Options {
    /// Return to ask for at t = 0, reward units; NaN = the model's config.target_return.
    double target_return = std::numeric_limits<double>::quiet_NaN();
    /// EMA weight α ∈ (0, 1] of the newest delta; 1 = no smoothing.
    double ema_alpha = 1.0;
    /// Per-unit bound on |delta| per decision, action units (dim A); empty = no clip.
    Eigen::VectorXd ramp_limit;
    /// Dispatch before the first decision (dim A); empty = zeros.
    Eigen::VectorXd initial_action;
    /// Context (timesteps) fed to the network; 0 = the model's trained context.
    Index context = 0;
    /// Threads for the forward pass: 1 or 2 (dt::ParallelForward).
    int threads = 1;
    /// Optional reward r_t = reward(s_t, a_t); without it feed rewards with add_reward().
    RewardFn reward = nullptr;
    void* reward_user = nullptr;
  };

  /// @throws ConfigError when an option does not fit the model (names the option).
  DtPolicy(std::shared_ptr<const Weights> weights, Options opt)
      : w_(std::move(weights)), opt_(std::move(opt)) {
    if (!w_) throw ConfigError("dt::DtPolicy: no weights");
    const Config& c = w_->config();
    const Index A = c.act_dim, S = c.state_dim;
    if (std::isnan(opt_.target_return)) opt_.target_return = c.target_return;
    if (!std::isfinite(opt_.target_return))
      throw ConfigError("dt::DtPolicy: option 'target_return' must be finite");
    // A model that recorded its training range (docs/dt.md#prompt) is never prompted outside it.
    opt_.target_return = clamp_rtg(opt_.target_return);
    if (!(opt_.ema_alpha > 0.0 && opt_.ema_alpha <= 1.0))
      throw ConfigError("dt::DtPolicy: option 'ema_alpha' must be in (0, 1], got " +
                        std::to_string(opt_.ema_alpha));
    if (opt_.ramp_limit.size() != 0 &&
        (opt_.ramp_limit.size() != A || !(opt_.ramp_limit.array() >= 0.0).all()))
      throw ConfigError(
          "dt::DtPolicy: option 'ramp_limit' must have act_dim = " + std::to_string(A) +
          " non-negative entries, got size " + std::to_string(opt_.ramp_limit.size()));
    if (opt_.initial_action.size() == 0) opt_.initial_action = Eigen::VectorXd::Zero(A);
    if (opt_.initial_action.size() != A || !opt_.initial_action.allFinite())
      throw ConfigError("dt::DtPolicy: option 'initial_action' must have act_dim = " +
                        std::to_string(A) + " finite entries");
    if (opt_.context < 0) throw ConfigError("dt::DtPolicy: option 'context' must be >= 0");
    K_ = opt_.context > 0 ? opt_.context : c.context;
    par_ = std::make_unique<ParallelForward>(opt_.threads);
    ws_ = Workspace(*w_, K_);
    // Each ring entry is stored twice (slots i and i + K) so the newest K entries are always
    // one contiguous window, oldest first, without copying.
    rtg_.setZero(2 * K_);
    states_.setZero(2 * K_ * S);
    actions_.setZero(2 * K_ * A);
    ts_.assign(static_cast<std::size_t>(2 * K_), 0);
    obs_ = Eigen::VectorXd::Zero(S);
    applied_ = opt_.initial_action;
    proposal_ = applied_;
    ema_ = Eigen::VectorXd::Zero(A);
    delta_ = Eigen::VectorXd::Zero(A);
    token_ = Eigen::VectorXf::Zero(A);
    reset();
  }
  DtPolicy(Weights weights, Options opt)
      : DtPolicy(std::make_shared<const Weights>(std::move(weights)), std::move(opt)) {}

  /// Start of an episode: empty history, full prompt, dispatch = Options::initial_action.
  void reset() noexcept { reset_to(opt_.initial_action); }
  /// As reset(), with the plant's current dispatch (dim A; ignored if the size is wrong).
  void reset_to(const Eigen::VectorXd& dispatch) noexcept {
    t_ = 0;
    count_ = 0;
    head_ = -1;
    rtg_value_ = opt_.target_return;
    if (dispatch.size() == applied_.size()) applied_ = dispatch;
    proposal_ = applied_;
    ema_.setZero();
    pending_ = false;
  }

  /// @brief Proposes the next dispatch (dim A) for observation `obs` (dim S).
  /// @note noexcept, allocation-free.
  [[nodiscard]] ActStatus act(const Observation& obs, Action& out) noexcept {
    const Config& c = w_->config();
    const Index S = c.state_dim, A = c.act_dim;
    if (obs.size() != S || !obs.allFinite()) return ActStatus::invalid_observation;
    if (out.size() != A) return ActStatus::failed;
    if (pending_) on_applied(proposal_);

    // 1. Append (R̂_t, ŝ_t, â_t = 0) at timestep t.
    head_ = (head_ + 1) % K_;
    count_ = std::min(count_ + 1, K_);
    const float rhat = static_cast<float>(rtg_value_ / c.rtg_scale);
    const std::int64_t ts = std::min<std::int64_t>(t_, c.max_timestep - 1);
    obs_ = obs;
    for (const Index slot : {head_, head_ + K_}) {
      rtg_[slot] = rhat;
      ts_[static_cast<std::size_t>(slot)] = ts;
      Eigen::Map<Eigen::VectorXf> s(states_.data() + slot * S, S);
      s = ((obs.cast<float>() - w_->state_mean()).array() / w_->state_std().array()).matrix();
      Eigen::Map<Eigen::VectorXf>(actions_.data() + slot * A, A).setZero();
    }
    ++t_;
    pending_ = true;  // the step exists from now on; its action comes from on_applied
    proposal_ = applied_;

    // 2. The network's normalised delta at the last state token.
    const Window win = window();
    const auto dhat = par_->forward_decision(*w_, ws_, win);
    if (!dhat.allFinite()) return ActStatus::non_finite_output;

    // 3. Denormalise, smooth, clip; 4. integrate.
    delta_ = (dhat.cast<double>().array() * w_->action_scale().cast<double>().array()).matrix();
    if (c.action_mode == ActionMode::absolute)  // the head gives setpoints, not changes
      delta_ += w_->action_mean().cast<double>() - applied_;
    delta_ = opt_.ema_alpha * delta_ + (1.0 - opt_.ema_alpha) * ema_;
    if (opt_.ramp_limit.size() != 0)
      delta_ = delta_.cwiseMax(-opt_.ramp_limit).cwiseMin(opt_.ramp_limit);
    out = applied_ + delta_;
    if (!out.allFinite()) return ActStatus::non_finite_output;
    proposal_ = out;
    return ActStatus::ok;
  }

  /// @brief The shield's hook: `applied` (dim A) is what the plant received this step.
  /// Records the action token, the reward and the new dispatch. No-op outside a step or
  /// for a wrong-sized or non-finite action (the proposal is then kept as applied).
  /// @note noexcept, allocation-free.
  void on_applied(const Action& applied) noexcept {
    if (!pending_) return;
    pending_ = false;
    const Eigen::VectorXd& a =
        (applied.size() == applied_.size() && applied.allFinite()) ? applied : proposal_;
    const Config& c = w_->config();
    const Index A = c.act_dim;
    delta_ = a - applied_;
    if (c.action_mode == ActionMode::absolute)
      token_ =
          ((a.cast<float>() - w_->action_mean()).array() / w_->action_scale().array()).matrix();
    else
      token_ = (delta_.cast<float>().array() / w_->action_scale().array()).matrix();
    for (const Index slot : {head_, head_ + K_})
      Eigen::Map<Eigen::VectorXf>(actions_.data() + slot * A, A) = token_;
    ema_ = delta_;
    if (opt_.reward != nullptr) {
      const double r = opt_.reward(obs_, a, opt_.reward_user);
      if (std::isfinite(r)) rtg_value_ = clamp_rtg(rtg_value_ - r);
    }
    applied_ = a;
  }

  /// Feeds a reward received from outside (reward units); lowers the prompt by r.
  void add_reward(double r) noexcept {
    if (std::isfinite(r)) rtg_value_ = clamp_rtg(rtg_value_ - r);
  }

  /// v clamped into the model's [rtg_min, rtg_max] (Config::has_rtg_range), else v.
  double clamp_rtg(double v) const noexcept {
    const Config& c = w_->config();
    return c.has_rtg_range() ? std::clamp(v, c.rtg_min, c.rtg_max) : v;
  }

  /// The window the next forward pass reads (the newest history_length() steps).
  Window window() const noexcept {
    const Config& c = w_->config();
    const Index first = head_ + K_ - count_ + 1;  // oldest entry, in the doubled ring
    return {rtg_.data() + first, states_.data() + first * c.state_dim,
            actions_.data() + first * c.act_dim, ts_.data() + first, count_};
  }
  /// Remaining return to ask for (reward units, before rtg_scale).
  double return_to_go() const noexcept { return rtg_value_; }
  /// Steps in the window (≤ context).
  Index history_length() const noexcept { return count_; }
  /// Decisions since reset().
  std::int64_t step_count() const noexcept { return t_; }
  /// The dispatch the next delta is added to.
  const Eigen::VectorXd& last_applied() const noexcept { return applied_; }
  const Options& options() const noexcept { return opt_; }
  const Weights& weights() const noexcept { return *w_; }
  Index context() const noexcept { return K_; }

 private:
  std::shared_ptr<const Weights> w_;
  Options opt_;
  Index K_ = 0;
  std::unique_ptr<ParallelForward> par_;
  Workspace ws_;
  Eigen::VectorXf rtg_, states_, actions_;  // doubled ring: (2K), (2K, S), (2K, A)
  std::vector<std::int64_t> ts_;            // (2K)
  Eigen::VectorXd obs_, applied_, proposal_, ema_, delta_;
  Eigen::VectorXf token_;
  double rtg_value_ = 0.0;
  std::int64_t t_ = 0;
  Index count_ = 0, head_ = -1;
  bool pending_ = false;
};

}  // namespace gridshield::dt
