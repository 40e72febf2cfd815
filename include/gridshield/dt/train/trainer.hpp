// SPDX-License-Identifier: MIT
// dt::train::Trainer: one optimiser step = threaded forward/backward, clipping, AdamW.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <thread>
#include <vector>

#include "gridshield/core/error.hpp"
#include "gridshield/dt/train/adamw.hpp"
#include "gridshield/dt/train/model.hpp"
#include "gridshield/dt/train/params.hpp"

namespace gridshield::dt::train {

/// @brief Training hyper-parameters (defaults of docs/dt.md#training).
struct TrainerConfig {
  AdamWConfig adamw;     ///< lr 3e-4, weight decay 0.01 on Linear weights
  double dropout = 0.1;  ///< all four GPT-2 dropout sites
  /// λ_ramp of the loss: weight of mean(Δâ²), the predicted normalised delta (ops/loss.hpp).
  double lambda_ramp = 0.01;
  double grad_clip = 0.25;  ///< max global L2 norm (the reference DT's 0.25); ≤ 0 = off
  long warmup_steps = 0;    ///< linear LR warm-up: lr·min(1, (t+1)/warmup); 0 = none
  /// Cosine decay after the warm-up over decay_steps optimiser steps (0 = constant LR):
  /// lr·(m + (1 − m)·½(1 + cos(π·min(1, (t − warmup)/decay_steps)))), m = lr_min_ratio.
  long decay_steps = 0;
  double lr_min_ratio = 0.1;  ///< m, the floor of the cosine as a share of lr
  /// δ > 0: Huber data term h_δ (ops/loss.hpp) instead of the MSE; 0 = MSE.
  double huber_delta = 0.0;
  /// λ_churn: weight of the mean squared change of Δâ between adjacent tokens of a window
  /// (ops/loss.hpp churn_loss_forward, docs/dt.md#churn); 0 = off (the loss of the paper).
  double lambda_churn = 0.0;
  /// true: the churn penalty acts on the change of the error Δâ − Δa between adjacent tokens
  /// (changes the data make are free), false: on the change of Δâ itself.
  bool churn_of_error = false;
  std::uint64_t seed = 0;  ///< dropout masks (weights are initialised by the caller)
  int threads = 1;         ///< the batch is split into this many contiguous parts
  /// The Linear layers' matrix kernel (ops/gemm.hpp). Gemm::avx512 is the faster
  /// (docs/dt.md#training-kernels); Eigen's stays the default, the kernel the shipped checkpoints
  /// were trained with (the two differ by summation order).
  Gemm gemm = Gemm::eigen;
};

/// @brief Owns parameters, gradients, AdamW moments and per-thread activations.
///
/// Determinism: dropout masks depend only on (seed, step, site, global sequence index), so
/// they do not depend on the thread count; each thread accumulates its part of the batch in
/// its own gradient buffer and the buffers are added in thread order 1, 2, … into buffer 0.
/// A given thread count therefore reproduces bit for bit; different counts differ only by
/// float summation order.
template <class S>
class Trainer {
 public:
  Trainer(const NetDims& dims, TrainerConfig cfg, Index batch_capacity,
          const std::vector<S>& params)
      : dims_(dims), cfg_(cfg), layout_(dims), params_(params.begin(), params.end()) {
    if (static_cast<Index>(params_.size()) != layout_.size())
      throw ConfigError("dt::train::Trainer: got " + std::to_string(params_.size()) +
                        " parameters, layout needs " + std::to_string(layout_.size()));
    if (cfg_.threads < 1) throw ConfigError("dt::train::Trainer: threads must be >= 1");
    if (!(cfg_.dropout >= 0.0 && cfg_.dropout < 1.0))
      throw ConfigError("dt::train::Trainer: dropout must be in [0, 1)");
    if (batch_capacity < 1) throw ConfigError("dt::train::Trainer: batch capacity must be >= 1");
    if (cfg_.decay_steps < 0 || !(cfg_.lr_min_ratio >= 0.0 && cfg_.lr_min_ratio <= 1.0))
      throw ConfigError("dt::train::Trainer: decay_steps must be >= 0, lr_min_ratio in [0, 1]");
    if (!(cfg_.huber_delta >= 0.0) || !std::isfinite(cfg_.huber_delta))
      throw ConfigError("dt::train::Trainer: huber_delta must be finite and >= 0");
    if (!(cfg_.lambda_churn >= 0.0) || !std::isfinite(cfg_.lambda_churn))
      throw ConfigError("dt::train::Trainer: lambda_churn must be finite and >= 0");
    capacity_ = batch_capacity;
    const Index per = (batch_capacity + cfg_.threads - 1) / cfg_.threads;
    for (int t = 0; t < cfg_.threads; ++t) {
      acts_.emplace_back(dims_, per, cfg_.dropout > 0);
      acts_.back().gemm = cfg_.gemm;
      grads_.emplace_back(layout_.size(), S(0));
    }
    opt_ = AdamW<S>(layout_, cfg_.adamw);
  }

  // Trainer holds a pointer to its own layout inside opt_: not copyable or movable.
  Trainer(const Trainer&) = delete;
  Trainer& operator=(const Trainer&) = delete;

  /// @brief Forward + backward of one batch into grads() (zeroed first), without updating.
  /// @param train true: dropout on (masks of optimiser step steps()); false: evaluation mode.
  LossParts compute_gradients(const BatchView<S>& batch, bool train = true) {
    return run(batch, train, true);
  }

  /// @brief Loss of a batch with dropout off and no gradient (validation).
  LossParts evaluate(const BatchView<S>& batch) { return run(batch, false, false); }

  /// @brief evaluate() that also copies the predictions Δâ out (evaluate.hpp).
  /// @param[out] pred (B, K, A) row-major, B = batch.count.
  LossParts predict(const BatchView<S>& batch, S* pred) {
    const LossParts l = run(batch, false, false);
    const Index nt = std::min<Index>(cfg_.threads, batch.count);
    const Index row = dims_.context * dims_.act_dim;
    for (Index t = 0; t < nt; ++t) {
      const Index b0 = batch.count * t / nt, b1 = batch.count * (t + 1) / nt;
      std::copy_n(acts_[static_cast<std::size_t>(t)].pred.data(), (b1 - b0) * row, pred + b0 * row);
    }
    return l;
  }

  /// @brief One optimiser step on `batch`: gradients, global-norm clipping, AdamW.
  /// @return the loss of the batch before the update.
  /// @brief The learning rate of optimiser step t (0-based): warm-up, then the cosine decay.
  double learning_rate(long t) const noexcept {
    double lr = cfg_.adamw.lr;
    if (cfg_.warmup_steps > 0)
      lr *= std::min(1.0, static_cast<double>(t + 1) / static_cast<double>(cfg_.warmup_steps));
    if (cfg_.decay_steps > 0) {
      const double u = std::clamp(
          static_cast<double>(t - cfg_.warmup_steps) / static_cast<double>(cfg_.decay_steps), 0.0,
          1.0);
      const double pi = 3.14159265358979323846;
      lr *= cfg_.lr_min_ratio + (1.0 - cfg_.lr_min_ratio) * 0.5 * (1.0 + std::cos(pi * u));
    }
    return lr;
  }

  LossParts step(const BatchView<S>& batch) {
    const LossParts l = run(batch, true, true);
    const double lr = learning_rate(opt_.steps());
    // clip + AdamW over element ranges in parallel; the squared-norm partials are added in
    // range order, so the result depends on the thread count only.
    const int nt = cfg_.threads;
    const Index P = layout_.size();
    std::vector<double> sq(static_cast<std::size_t>(nt), 0.0);
    parallel(nt, [&](int t) {
      const Index lo = P * t / nt, hi = P * (t + 1) / nt;
      double s = 0;
      const S* g = grads_[0].data();
      for (Index i = lo; i < hi; ++i) s += static_cast<double>(g[i]) * static_cast<double>(g[i]);
      sq[static_cast<std::size_t>(t)] = s;
    });
    double total = 0;
    for (double s : sq) total += s;
    grad_norm_ = std::sqrt(total);
    const double coef = cfg_.grad_clip > 0 ? cfg_.grad_clip / (grad_norm_ + 1e-6) : 1.0;
    const S c = static_cast<S>(coef);
    opt_.begin_step();
    parallel(nt, [&](int t) {
      const Index lo = P * t / nt, hi = P * (t + 1) / nt;
      if (coef < 1.0)  // torch.nn.utils.clip_grad_norm_
        for (Index i = lo; i < hi; ++i) grads_[0][i] *= c;
      opt_.update_range(params_.data(), grads_[0].data(), lr, lo, hi);
    });
    return l;
  }

  const NetDims& dims() const noexcept { return dims_; }
  const TrainerConfig& config() const noexcept { return cfg_; }
  const ParamLayout& layout() const noexcept { return layout_; }
  const AlignedVector<S>& params() const noexcept { return params_; }
  AlignedVector<S>& params_mut() noexcept { return params_; }
  /// Gradient of the last compute_gradients/step (after clipping, for step).
  const AlignedVector<S>& grads() const noexcept { return grads_[0]; }
  double last_grad_norm() const noexcept { return grad_norm_; }
  long steps() const noexcept { return opt_.steps(); }
  const AdamW<S>& optimiser() const noexcept { return opt_; }

 private:
  LossParts run(const BatchView<S>& batch, bool train, bool backward) {
    if (batch.count < 1 || batch.count > capacity_)
      throw ConfigError("dt::train::Trainer: batch of " + std::to_string(batch.count) +
                        " windows, capacity " + std::to_string(capacity_));
    const Index count = batch.count * dims_.context * dims_.act_dim;
    const int nt = std::min<Index>(cfg_.threads, batch.count);
    std::vector<LossParts> parts(static_cast<std::size_t>(nt));
    auto work = [&](int t) {
      const Index b0 = batch.count * t / nt, b1 = batch.count * (t + 1) / nt;
      const auto sub = batch.slice(b0, b1 - b0, dims_);
      DropoutCtx ctx;
      ctx.p = train ? cfg_.dropout : 0.0;
      ctx.seed = cfg_.seed;
      ctx.step = static_cast<std::uint64_t>(opt_.steps());
      ctx.first_sequence = b0;
      const auto w = bind_tensors<const S>(layout_, dims_, params_.data());
      parts[t] = train_forward(dims_, w, acts_[t], sub, ctx, count, cfg_.lambda_ramp,
                               cfg_.huber_delta, cfg_.lambda_churn, cfg_.churn_of_error);
      if (backward) {
        std::fill(grads_[t].begin(), grads_[t].end(), S(0));
        auto g = bind_tensors<S>(layout_, dims_, grads_[t].data());
        train_backward(dims_, w, acts_[t], sub, g, count, cfg_.lambda_ramp, cfg_.huber_delta,
                       cfg_.lambda_churn, cfg_.churn_of_error);
      }
    };
    parallel(nt, work);
    if (backward && nt > 1) {
      // g0 += g1 + … in a fixed order per element; elements split over the threads
      const Index P = layout_.size();
      parallel(nt, [&](int t) {
        const Index lo = P * t / nt, hi = P * (t + 1) / nt;
        for (int u = 1; u < nt; ++u)
          for (Index i = lo; i < hi; ++i) grads_[0][i] += grads_[u][i];
      });
    }
    LossParts sum;
    for (const auto& p : parts) {
      sum.mse += p.mse;
      sum.ramp += p.ramp;
      sum.huber += p.huber;
      sum.churn += p.churn;
      sum.total += p.total;
    }
    return sum;
  }

  /// Runs fn(0..n−1), fn(0) on the calling thread.
  template <class F>
  static void parallel(int n, F&& fn) {
    std::vector<std::thread> pool;
    for (int t = 1; t < n; ++t) pool.emplace_back(fn, t);
    fn(0);
    for (auto& th : pool) th.join();
  }

  NetDims dims_;
  TrainerConfig cfg_;
  ParamLayout layout_;
  AlignedVector<S> params_;
  Index capacity_ = 0;
  std::vector<Activations<S>> acts_;
  std::vector<AlignedVector<S>> grads_;
  AdamW<S> opt_;
  double grad_norm_ = 0;
};

}  // namespace gridshield::dt::train
