// SPDX-License-Identifier: MIT
// dt::train evaluation: the model and its baselines on ONE fixed set of windows, with the same
// metrics (docs/dt.md#measuring-learning): normalised and MW² MSE, MSE in event windows, per-area
// R² of the area ΔP; baselines "no change", "repeat the last action" and a ridge probe of the
// area ΔP on [ACE, ΔACE, ∫ACE, Δf, tie flows].
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/dt/train/dataset.hpp"
#include "gridshield/dt/train/model.hpp"

namespace gridshield::dt::train {

/// @brief Where the ridge probe of one area reads its inputs (observation columns of the raw
///        dataset) and which action columns make up the area's ΔP.
struct AreaProbeInputs {
  std::string name;
  std::vector<Index> units;  ///< action columns of the area's units (ΔP_area = Σ their Δa)
  Index ace = -1;            ///< observation column of the area's ACE, MW (-1: none)
  Index freq = -1;           ///< observation column of the frequency (f_coi), Hz (-1: none)
  std::vector<Index> ties;   ///< observation columns of the area's tie-branch flows, MW
};

/// @brief What evaluate() needs beyond the data: the areas (a partition of the action columns;
///        empty = one area "all" with every unit and no probe inputs) and the event threshold.
struct EvaluationSetup {
  std::vector<AreaProbeInputs> areas;
  /// A window is an EVENT window when some unit's applied setpoint changes by more than this
  /// between two consecutive steps t−1, t of one episode with t inside the window
  /// (|a_t,u − a_{t−1},u| > threshold, MW): a load step and the reaction to it.
  double event_threshold_mw = 5.0;
};

/// The same metrics for every predictor (model or baseline) on the same windows.
struct PredictorMetrics {
  std::string name;
  double mse = 0;  ///< mean (Δâ − Δa)² over all unit-steps, normalised (the loss's MSE part)
  double mse_mw2 = 0;  ///< the same in physical units: mean ((Δâ − Δa) · action_scale)², MW²
  double event_mse = std::numeric_limits<double>::quiet_NaN();      ///< normalised, event windows
  double event_mse_mw2 = std::numeric_limits<double>::quiet_NaN();  ///< MW², event windows
  double quiet_mse = std::numeric_limits<double>::quiet_NaN();      ///< normalised, the others
  /// Per area: R² = 1 − Σ(ΔP̂ − ΔP)² / Σ(ΔP − mean ΔP)² of the area ΔP (MW) over every window
  /// step; NaN where the target does not vary.
  std::vector<double> area_r2;
  std::vector<double> area_mse_mw2;  ///< per area: mean (ΔP̂ − ΔP)², MW²
};

/// @brief The result of evaluate(): one row per predictor, all on the windows described here.
struct EvaluationReport {
  Index windows = 0;        ///< windows evaluated
  Index event_windows = 0;  ///< of which event windows
  Index unit_steps = 0;     ///< windows · K · A
  double event_threshold_mw = 0;
  std::uint64_t window_hash = 0;  ///< FNV-1a of the window starts in order (identity check)
  std::vector<std::string> area_names;
  std::vector<PredictorMetrics> predictors;

  /// @throws ConfigError when no predictor has that name.
  const PredictorMetrics& at(const std::string& name) const {
    for (const auto& p : predictors)
      if (p.name == name) return p;
    throw ConfigError("dt::train::EvaluationReport: no predictor '" + name + "'");
  }
};

/// @brief The fitted ridge probe: per area, W (p × |units|) mapping the feature row
///        [1, ACE, ΔACE, ∫ACE, Δf, tie flows…] to each unit's Δa in MW (their sum is the ridge
///        regression of the area ΔP, since ridge is linear in the target).
struct RidgeProbe {
  std::vector<Eigen::MatrixXd> w;   ///< per area
  std::vector<double> lambda;       ///< per area, the chosen λ (on standardised features)
  std::vector<double> val_mse_mw2;  ///< per area, validation MSE of ΔP at the chosen λ
  std::vector<Index> features;      ///< per area, p (with the intercept)
  Index train_samples = 0;          ///< window steps the probe was fitted on
  bool empty() const noexcept { return w.empty(); }
};

/// Marks "no model": evaluate() then reports the baselines only.
struct NoModel {};

/// FNV-1a over the window starts (EvaluationReport::window_hash).
inline std::uint64_t hash_windows(const std::vector<Index>& windows) noexcept {
  std::uint64_t h = 1469598103934665603ULL;
  for (Index w : windows) {
    auto v = static_cast<std::uint64_t>(w);
    for (int b = 0; b < 8; ++b) {
      h ^= (v >> (8 * b)) & 0xffU;
      h *= 1099511628211ULL;
    }
  }
  return h;
}

/// @brief Evaluates a model and the baselines on windows of one WindowData (docs/dt.md#measuring-
///        learning). Holds references: the dataset, episodes, normalisation and windows must
///        outlive it.
class Evaluator {
 public:
  /// The ridge λ grid (relative: the penalty is λ · n · var_j on feature j, i.e. λ on
  /// standardised features with the loss averaged over the n samples).
  static constexpr double kLambdas[] = {1e-8, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0};

  Evaluator(const OfflineDataset& d, const std::vector<Episode>& eps, const Normalisation& z,
            const WindowData& wd, const NetDims& dims, EvaluationSetup setup)
      : d_(d), z_(z), wd_(wd), dims_(dims), setup_(std::move(setup)) {
    if (d.act_dim != dims.act_dim || d.state_dim != dims.state_dim)
      throw ConfigError("dt::train::Evaluator: dataset and model dimensions differ");
    if (setup_.areas.empty()) {
      AreaProbeInputs all;
      all.name = "all";
      for (Index u = 0; u < dims.act_dim; ++u) all.units.push_back(u);
      setup_.areas.push_back(std::move(all));
    }
    for (const auto& a : setup_.areas) {
      for (Index u : a.units)
        if (u < 0 || u >= dims.act_dim)
          throw ConfigError("dt::train::Evaluator: area '" + a.name + "' has unit column " +
                            std::to_string(u) + " outside [0, " + std::to_string(dims.act_dim) +
                            ")");
      auto bad_col = [&](Index c) { return c < -1 || c >= dims.state_dim; };
      bool bad = bad_col(a.ace) || bad_col(a.freq);
      for (Index c : a.ties) bad = bad || c < 0 || c >= dims.state_dim;
      if (bad)
        throw ConfigError("dt::train::Evaluator: area '" + a.name +
                          "' reads an observation column outside the state");
    }
    big_step_.assign(static_cast<std::size_t>(d.steps), 0);
    const Index A = d.act_dim;
    for (const auto& ep : eps)
      for (Index t = ep.begin + 1; t < ep.end; ++t)
        for (Index u = 0; u < A; ++u)
          if (std::abs(static_cast<double>(d.actions[t * A + u]) - d.actions[(t - 1) * A + u]) >
              setup_.event_threshold_mw) {
            big_step_[static_cast<std::size_t>(t)] = 1;
            break;
          }
  }

  const EvaluationSetup& setup() const noexcept { return setup_; }

  /// True when the window starting at `start` is an event window (EvaluationSetup).
  bool is_event(Index start) const noexcept {
    for (Index t = start; t < start + dims_.context; ++t)
      if (big_step_[static_cast<std::size_t>(t)]) return true;
    return false;
  }

  /// @brief The probe's feature rows of area `area` for the window at `start`: (K × p), row k =
  ///        [1, ACE_t, ACE_t − ACE_{t−1} (0 at k = 0), Σ_{j ≤ k} ACE_{start+j} (MW·step),
  ///        f_t, tie flows at t…], t = start + k: only what the window shows the model.
  Eigen::MatrixXd features(Index start, std::size_t area) const {
    const auto& a = setup_.areas[area];
    const Index K = dims_.context, S = d_.state_dim;
    const Index p = n_features(a);
    Eigen::MatrixXd x(K, p);
    double integral = 0, prev = 0;
    for (Index k = 0; k < K; ++k) {
      const float* s = &d_.observations[(start + k) * S];
      Index c = 0;
      x(k, c++) = 1.0;
      if (a.ace >= 0) {
        const double ace = s[a.ace];
        integral += ace;
        x(k, c++) = ace;
        x(k, c++) = k == 0 ? 0.0 : ace - prev;
        x(k, c++) = integral;
        prev = ace;
      }
      if (a.freq >= 0) x(k, c++) = s[a.freq];
      for (Index col : a.ties) x(k, c++) = s[col];
    }
    return x;
  }

  /// @brief Fits the ridge probe: per area, the closed-form ridge regression of every unit's Δa
  ///        (MW) on features() over non-overlapping training windows (the sorted `train`
  ///        starts, each taken when it begins at least K steps after the last one taken, so each
  ///        step counts once); λ from kLambdas minimising the MSE of the area ΔP on all steps of
  ///        the `val` windows. Areas without probe inputs get the intercept only.
  RidgeProbe fit_probe(std::vector<Index> train, const std::vector<Index>& val) const {
    if (train.empty() || val.empty())
      throw ConfigError("dt::train::Evaluator::fit_probe: no training or validation windows");
    std::sort(train.begin(), train.end());
    std::vector<Index> tiles;
    for (Index w : train)
      if (tiles.empty() || w >= tiles.back() + dims_.context) tiles.push_back(w);
    RidgeProbe probe;
    probe.train_samples = static_cast<Index>(tiles.size()) * dims_.context;
    for (std::size_t ai = 0; ai < setup_.areas.size(); ++ai) {
      const auto& a = setup_.areas[ai];
      const Index p = n_features(a), U = static_cast<Index>(a.units.size());
      Eigen::MatrixXd g = Eigen::MatrixXd::Zero(p, p), b = Eigen::MatrixXd::Zero(p, U);
      for (Index w : tiles) {
        const Eigen::MatrixXd x = features(w, ai);
        g.noalias() += x.transpose() * x;
        b.noalias() += x.transpose() * targets_mw(w, a);
      }
      Eigen::MatrixXd gv = Eigen::MatrixXd::Zero(p, p);
      Eigen::VectorXd bv = Eigen::VectorXd::Zero(p);
      double cv = 0;
      for (Index w : val) {
        const Eigen::MatrixXd x = features(w, ai);
        const Eigen::VectorXd y = targets_mw(w, a).rowwise().sum();
        gv.noalias() += x.transpose() * x;
        bv.noalias() += x.transpose() * y;
        cv += y.squaredNorm();
      }
      const double n = static_cast<double>(probe.train_samples);
      const double nv = static_cast<double>(val.size()) * static_cast<double>(dims_.context);
      Eigen::VectorXd var = Eigen::VectorXd::Zero(p);  // intercept (column 0) not penalised
      for (Index j = 1; j < p; ++j) {
        const double m = g(0, j) / n;
        var[j] = std::max(g(j, j) / n - m * m, 0.0) + 1e-12;
      }
      double best = std::numeric_limits<double>::infinity(), best_l = 0;
      Eigen::MatrixXd best_w = Eigen::MatrixXd::Zero(p, U);
      for (double lam : kLambdas) {
        Eigen::MatrixXd h = g;
        h.diagonal() += lam * n * var;
        h(0, 0) += 1e-12 * n;
        const Eigen::MatrixXd wl = h.ldlt().solve(b);
        const Eigen::VectorXd ws = wl.rowwise().sum();
        const double mse = (ws.dot(gv * ws) - 2.0 * ws.dot(bv) + cv) / nv;
        if (wl.allFinite() && mse < best) {
          best = mse;
          best_l = lam;
          best_w = wl;
        }
      }
      probe.w.push_back(std::move(best_w));
      probe.lambda.push_back(best_l);
      probe.val_mse_mw2.push_back(best);
      probe.features.push_back(p);
    }
    return probe;
  }

  /// @brief The model and the baselines on exactly `windows`, in batches of `batch`.
  /// @param model a callable (const BatchView<float>&, float* pred) writing Δâ (B, K, A), e.g.
  ///        a Trainer's predict(); NoModel{} for the baselines only.
  /// @param probe a fitted probe, or an empty one (no ridge row).
  /// Rows, in order: "model" (unless NoModel), "no change" (Δâ = 0: hold the dispatch; in
  /// absolute mode the mean setpoint), "repeat last" (Δâ_k = Δa_{k−1} of the window, 0 at
  /// k = 0), "ridge probe" (unless the probe is empty).
  template <class Model>
  EvaluationReport evaluate(const std::vector<Index>& windows, const RidgeProbe& probe,
                            Model&& model, Index batch = 64) const {
    constexpr bool has_model = !std::is_same_v<std::decay_t<Model>, NoModel>;
    if (windows.empty()) throw ConfigError("dt::train::Evaluator::evaluate: no windows");
    if (batch < 1) throw ConfigError("dt::train::Evaluator::evaluate: batch must be >= 1");
    const Index K = dims_.context, A = dims_.act_dim, row = K * A;
    const std::size_t na = setup_.areas.size();
    std::vector<std::string> names;
    if constexpr (has_model) names.push_back("model");
    names.push_back("no change");
    names.push_back("repeat last");
    if (!probe.empty()) names.push_back("ridge probe");
    const std::size_t np = names.size();
    std::vector<Acc> acc(np, Acc(na));
    EvaluationReport rep;
    rep.windows = static_cast<Index>(windows.size());
    rep.unit_steps = rep.windows * row;
    rep.event_threshold_mw = setup_.event_threshold_mw;
    rep.window_hash = hash_windows(windows);
    for (const auto& a : setup_.areas) rep.area_names.push_back(a.name);
    Batch<float> b(dims_, batch);
    std::vector<float> pred(static_cast<std::size_t>(batch * row) * np);
    std::vector<double> dp(na), dp_hat(na);
    for (std::size_t i0 = 0; i0 < windows.size(); i0 += static_cast<std::size_t>(batch)) {
      const Index n = std::min<Index>(batch, static_cast<Index>(windows.size() - i0));
      wd_.fill(b, windows.data() + i0, n);
      auto slot = [&](std::size_t k) {
        return pred.data() + k * static_cast<std::size_t>(n * row);
      };
      std::size_t k = 0;
      if constexpr (has_model) model(b.view(), slot(k++));
      std::fill_n(slot(k++), n * row, 0.0f);  // no change
      float* rep_last = slot(k++);
      for (Index i = 0; i < n; ++i) {
        std::fill_n(rep_last + i * row, A, 0.0f);
        std::copy_n(&b.actions[i * row], (K - 1) * A, rep_last + i * row + A);
      }
      if (!probe.empty()) {
        float* rp = slot(k++);
        for (Index i = 0; i < n; ++i)
          for (std::size_t ai = 0; ai < na; ++ai) {
            const auto& a = setup_.areas[ai];
            const Eigen::MatrixXd y = features(windows[i0 + static_cast<std::size_t>(i)], ai) *
                                      probe.w[ai];  // (K × |units|), MW
            for (Index kk = 0; kk < K; ++kk)
              for (std::size_t j = 0; j < a.units.size(); ++j) {
                const Index u = a.units[j];
                rp[i * row + kk * A + u] =
                    static_cast<float>(y(kk, static_cast<Index>(j)) / z_.action_scale[u]);
              }
          }
      }
      for (Index i = 0; i < n; ++i) {
        const bool ev = is_event(windows[i0 + static_cast<std::size_t>(i)]);
        if (ev) ++rep.event_windows;
        const float* tgt = &b.targets[i * row];
        for (std::size_t q = 0; q < np; ++q) {
          const float* ph = slot(q) + i * row;
          Acc& c = acc[q];
          double se = 0, se_mw = 0;
          for (Index kk = 0; kk < K; ++kk) {
            std::fill(dp.begin(), dp.end(), 0.0);
            std::fill(dp_hat.begin(), dp_hat.end(), 0.0);
            for (Index u = 0; u < A; ++u) {
              const double e = static_cast<double>(ph[kk * A + u]) - tgt[kk * A + u];
              const double s = z_.action_scale[u];
              se += e * e;
              se_mw += e * e * s * s;
            }
            for (std::size_t ai = 0; ai < na; ++ai) {
              for (Index u : setup_.areas[ai].units) {
                const double s = z_.action_scale[u];
                dp[ai] += static_cast<double>(tgt[kk * A + u]) * s;
                dp_hat[ai] += static_cast<double>(ph[kk * A + u]) * s;
              }
              c.sy[ai] += dp[ai];
              c.syy[ai] += dp[ai] * dp[ai];
              c.sres[ai] += (dp_hat[ai] - dp[ai]) * (dp_hat[ai] - dp[ai]);
            }
          }
          c.se += se;
          c.se_mw += se_mw;
          (ev ? c.ev_se : c.quiet_se) += se;
          if (ev) c.ev_se_mw += se_mw;
        }
      }
    }
    const double m = static_cast<double>(rep.unit_steps);
    const double m_ev = static_cast<double>(rep.event_windows * row);
    const double m_quiet = m - m_ev;
    const double ns = static_cast<double>(rep.windows * K);
    for (std::size_t q = 0; q < np; ++q) {
      PredictorMetrics pm;
      pm.name = names[q];
      const Acc& c = acc[q];
      pm.mse = c.se / m;
      pm.mse_mw2 = c.se_mw / m;
      if (m_ev > 0) {
        pm.event_mse = c.ev_se / m_ev;
        pm.event_mse_mw2 = c.ev_se_mw / m_ev;
      }
      if (m_quiet > 0) pm.quiet_mse = c.quiet_se / m_quiet;
      for (std::size_t ai = 0; ai < na; ++ai) {
        const double sst = c.syy[ai] - c.sy[ai] * c.sy[ai] / ns;
        pm.area_r2.push_back(sst > 1e-12 * std::max(1.0, c.syy[ai])
                                 ? 1.0 - c.sres[ai] / sst
                                 : std::numeric_limits<double>::quiet_NaN());
        pm.area_mse_mw2.push_back(c.sres[ai] / ns);
      }
      rep.predictors.push_back(std::move(pm));
    }
    return rep;
  }

  /// The baselines only (no "model" row).
  EvaluationReport evaluate(const std::vector<Index>& windows, const RidgeProbe& probe,
                            Index batch = 64) const {
    return evaluate(windows, probe, NoModel{}, batch);
  }

 private:
  struct Acc {
    double se = 0, se_mw = 0, ev_se = 0, ev_se_mw = 0, quiet_se = 0;
    std::vector<double> sy, syy, sres;
    explicit Acc(std::size_t na) : sy(na, 0.0), syy(na, 0.0), sres(na, 0.0) {}
  };

  static Index n_features(const AreaProbeInputs& a) noexcept {
    return 1 + (a.ace >= 0 ? 3 : 0) + (a.freq >= 0 ? 1 : 0) + static_cast<Index>(a.ties.size());
  }

  /// (K × |units|) the area's unit targets of the window, MW (normalised target × scale).
  Eigen::MatrixXd targets_mw(Index start, const AreaProbeInputs& a) const {
    Batch<float> b(dims_, 1);
    wd_.fill(b, &start, 1);
    const Index K = dims_.context, A = dims_.act_dim;
    Eigen::MatrixXd y(K, static_cast<Index>(a.units.size()));
    for (Index k = 0; k < K; ++k)
      for (std::size_t j = 0; j < a.units.size(); ++j) {
        const Index u = a.units[j];
        y(k, static_cast<Index>(j)) =
            static_cast<double>(b.targets[k * A + u]) * z_.action_scale[u];
      }
    return y;
  }

  const OfflineDataset& d_;
  const Normalisation& z_;
  const WindowData& wd_;
  NetDims dims_;
  EvaluationSetup setup_;
  std::vector<std::uint8_t> big_step_;
};

}  // namespace gridshield::dt::train
