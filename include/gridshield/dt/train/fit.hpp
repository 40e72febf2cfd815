// SPDX-License-Identifier: MIT
// dt::train::fit: epochs over shuffled windows, validation, early stopping (docs/dt.md#training).
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include "gridshield/core/error.hpp"
#include "gridshield/dt/train/dataset.hpp"
#include "gridshield/dt/train/trainer.hpp"

namespace gridshield::dt::train {

/// @brief Loop settings of fit().
struct FitConfig {
  int max_epochs = 50;    ///< upper bound; early stopping usually ends sooner
  int patience = 5;       ///< stop after this many epochs without a new best val loss
  Index batch = 64;       ///< windows per optimiser step
  double fraction = 1.0;  ///< share of the training windows used (a fixed random subset)
  Index val_max = 8192;   ///< validation windows evaluated per epoch (fixed subset); 0 = all
  Index max_steps_per_epoch = 0;  ///< 0 = a full pass over the (fractional) training windows
  std::uint64_t seed = 0;         ///< window subset and per-epoch shuffles
  /// Wall-clock budget, s (0 = none): when it runs out the current epoch ends early, is
  /// validated and recorded, and fit() returns with FitResult::stopped_by_budget.
  double max_wall_s = 0;
};

/// One line of the loss curve.
struct EpochRecord {
  int epoch = 0;
  long steps = 0;         ///< optimiser steps so far
  double train_loss = 0;  ///< mean batch loss of the epoch (dropout on)
  double train_mse = 0;
  double train_ramp = 0;
  double train_churn = 0;  ///< the churn penalty's part of train_loss (ops/loss.hpp)
  double val_loss = 0;     ///< loss on the validation windows (dropout off)
  double val_mse = 0;
  double val_churn = 0;  ///< the churn penalty's part of val_loss
  /// What the checkpoint is selected on (lower is better): val_loss, or the caller's score
  /// (e.g. closed-loop control on held-out episodes, train_dt --select-closed-loop).
  double score = 0;
  double wall_s = 0;  ///< since fit() started
};

/// What the progress callback sees after every step.
struct StepProgress {
  int epoch = 0;
  long step_in_epoch = 0, steps_per_epoch = 0, global_step = 0;
  double loss = 0, grad_norm = 0, seq_per_s = 0, epoch_eta_s = 0;
};

struct FitResult {
  std::vector<EpochRecord> epochs;
  int best_epoch = -1;
  double best_val = 0;             ///< validation loss of the chosen epoch
  double best_score = 0;           ///< its selection score (= best_val without a selector)
  std::vector<float> best_params;  ///< parameters of the chosen (lowest-score) epoch
  bool stopped_early = false;
  bool stopped_by_budget = false;
  double wall_s = 0;
  Index train_windows = 0, val_windows = 0;
  std::vector<Index> val_window_starts;  ///< the validation windows (select_fit_windows().val)
};

/// The training and validation windows fit() actually uses (select_fit_windows()).
struct FitWindows {
  std::vector<Index> train;  ///< the fraction's subset, in the order of the first shuffle
  std::vector<Index> val;    ///< at most val_max windows: the ones every epoch is validated on
};

/// @brief The window subsets of fit(): shuffles `train_windows` with `seed`, keeps
///        ceil(fraction · n) of them, then shuffles `val_windows` with the same generator and
///        keeps the first val_max (0 = all). fit() calls exactly this, so a caller that needs
///        the validation windows (to evaluate baselines on the same ones, evaluate.hpp) gets
///        the very windows the model is validated on.
/// @throws ConfigError when fraction is outside (0, 1] or a list is empty.
inline FitWindows select_fit_windows(std::vector<Index> train_windows,
                                     std::vector<Index> val_windows, const FitConfig& cfg) {
  if (!(cfg.fraction > 0.0 && cfg.fraction <= 1.0))
    throw ConfigError("dt::train::fit: fraction must be in (0, 1]");
  if (train_windows.empty()) throw ConfigError("dt::train::fit: no training windows");
  if (val_windows.empty()) throw ConfigError("dt::train::fit: no validation windows");
  std::mt19937_64 rng(cfg.seed);
  std::shuffle(train_windows.begin(), train_windows.end(), rng);
  train_windows.resize(static_cast<std::size_t>(
      std::max<double>(1.0, std::ceil(cfg.fraction * static_cast<double>(train_windows.size())))));
  std::shuffle(val_windows.begin(), val_windows.end(), rng);
  if (cfg.val_max > 0 && static_cast<Index>(val_windows.size()) > cfg.val_max)
    val_windows.resize(static_cast<std::size_t>(cfg.val_max));
  return {std::move(train_windows), std::move(val_windows)};
}

/// @brief Mean loss over `windows` (dropout off), in batches of the trainer's capacity.
inline LossParts evaluate_windows(Trainer<float>& tr, const WindowData& data,
                                  const std::vector<Index>& windows, Index batch) {
  Batch<float> b(tr.dims(), batch);
  LossParts sum;
  Index done = 0;
  for (std::size_t i = 0; i < windows.size(); i += static_cast<std::size_t>(batch)) {
    const Index n = std::min<Index>(batch, static_cast<Index>(windows.size() - i));
    data.fill(b, windows.data() + i, n);
    const auto l = tr.evaluate(b.view());
    sum.mse += l.mse * static_cast<double>(n);
    sum.ramp += l.ramp * static_cast<double>(n);
    sum.churn += l.churn * static_cast<double>(n);
    sum.total += l.total * static_cast<double>(n);
    done += n;
  }
  if (done > 0) {
    sum.mse /= static_cast<double>(done);
    sum.ramp /= static_cast<double>(done);
    sum.churn /= static_cast<double>(done);
    sum.total /= static_cast<double>(done);
  }
  return sum;
}

/// @brief Trains until max_epochs or early stopping. on_step(const StepProgress&) runs after
///        every step, on_epoch(const EpochRecord&, bool is_best) after every epoch (callers print
///        and save checkpoints there: the library itself does no I/O). `score(const
///        EpochRecord&)` (after validation, with the trainer holding the epoch's parameters)
///        gives the number the checkpoint is selected and early-stopped on, lower is better;
///        NaN counts as worse than any number. The overload without it selects on val_loss.
template <class OnStep, class OnEpoch, class Score>
FitResult fit(Trainer<float>& tr, const WindowData& data, std::vector<Index> all_train,
              std::vector<Index> all_val, const FitConfig& cfg, OnStep&& on_step,
              OnEpoch&& on_epoch, Score&& score) {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  auto chosen = select_fit_windows(std::move(all_train), std::move(all_val), cfg);
  std::vector<Index>& train_windows = chosen.train;
  const std::vector<Index>& val_windows = chosen.val;
  FitResult res;
  res.val_window_starts = val_windows;
  res.train_windows = static_cast<Index>(train_windows.size());
  res.val_windows = static_cast<Index>(val_windows.size());
  long steps_per_epoch =
      static_cast<long>(train_windows.size() / static_cast<std::size_t>(cfg.batch));
  if (steps_per_epoch == 0) steps_per_epoch = 1;
  if (cfg.max_steps_per_epoch > 0)
    steps_per_epoch = std::min<long>(steps_per_epoch, cfg.max_steps_per_epoch);
  Batch<float> b(tr.dims(), cfg.batch);
  int bad = 0;
  for (int epoch = 1; epoch <= cfg.max_epochs; ++epoch) {
    std::mt19937_64 erng(cfg.seed * 1000003ULL + static_cast<std::uint64_t>(epoch));
    std::shuffle(train_windows.begin(), train_windows.end(), erng);
    LossParts acc;
    const auto te = clock::now();
    long done = 0;
    for (long s = 0; s < steps_per_epoch; ++s) {
      if (cfg.max_wall_s > 0 &&
          std::chrono::duration<double>(clock::now() - t0).count() > cfg.max_wall_s) {
        res.stopped_by_budget = true;
        break;
      }
      const std::size_t off = (static_cast<std::size_t>(s) * static_cast<std::size_t>(cfg.batch)) %
                              train_windows.size();
      const Index n = std::min<Index>(cfg.batch, static_cast<Index>(train_windows.size() - off));
      data.fill(b, train_windows.data() + off, n);
      const auto l = tr.step(b.view());
      acc.total += l.total;
      acc.mse += l.mse;
      acc.ramp += l.ramp;
      acc.churn += l.churn;
      ++done;
      StepProgress p;
      p.epoch = epoch;
      p.step_in_epoch = s + 1;
      p.steps_per_epoch = steps_per_epoch;
      p.global_step = tr.steps();
      p.loss = l.total;
      p.grad_norm = tr.last_grad_norm();
      const double el = std::chrono::duration<double>(clock::now() - te).count();
      p.seq_per_s = el > 0 ? static_cast<double>((s + 1) * cfg.batch) / el : 0;
      p.epoch_eta_s =
          el / static_cast<double>(s + 1) * static_cast<double>(steps_per_epoch - s - 1);
      on_step(p);
    }
    if (done == 0) break;  // the budget ran out before this epoch began
    EpochRecord r;
    r.epoch = epoch;
    r.steps = tr.steps();
    r.train_loss = acc.total / static_cast<double>(done);
    r.train_mse = acc.mse / static_cast<double>(done);
    r.train_ramp = acc.ramp / static_cast<double>(done);
    r.train_churn = acc.churn / static_cast<double>(done);
    const auto v = evaluate_windows(tr, data, val_windows, cfg.batch);
    r.val_loss = v.total;
    r.val_mse = v.mse;
    r.val_churn = v.churn;
    r.score = score(static_cast<const EpochRecord&>(r));
    if (std::isnan(r.score)) r.score = std::numeric_limits<double>::infinity();
    r.wall_s = std::chrono::duration<double>(clock::now() - t0).count();
    res.epochs.push_back(r);
    const bool best = res.best_epoch < 0 || r.score < res.best_score;
    if (best) {
      res.best_epoch = epoch;
      res.best_val = r.val_loss;
      res.best_score = r.score;
      res.best_params.assign(tr.params().begin(), tr.params().end());
      bad = 0;
    } else {
      ++bad;
    }
    on_epoch(r, best);
    if (res.stopped_by_budget) break;
    if (bad >= cfg.patience) {
      res.stopped_early = true;
      break;
    }
  }
  res.wall_s = std::chrono::duration<double>(clock::now() - t0).count();
  return res;
}

template <class OnStep, class OnEpoch>
FitResult fit(Trainer<float>& tr, const WindowData& data, std::vector<Index> all_train,
              std::vector<Index> all_val, const FitConfig& cfg, OnStep&& on_step,
              OnEpoch&& on_epoch) {
  return fit(tr, data, std::move(all_train), std::move(all_val), cfg, std::forward<OnStep>(on_step),
             std::forward<OnEpoch>(on_epoch), [](const EpochRecord& r) { return r.val_loss; });
}

}  // namespace gridshield::dt::train
