// SPDX-License-Identifier: MIT
// npcc::tune_agc: gains of the AGC fallback for one NPCC plant configuration
// (docs/controllers.md#tuning).
//
// A Nelder-Mead search (control/nelder_mead.hpp) over (log kp, log ki, log T_f), one value
// shared by all areas, minimises the sum over the reference disturbances of the integral of
// sum_a |e_a| (e the ACE the AGC regulates: with its own frequency bias), each run on the
// nonlinear plant with the AGC's clips, ramps and filter. Points outside the bounds, whose
// linear certificate (npcc/certify_fallback.hpp) fails or passes with less than `zeta_margin`
// to spare, or whose run has a solver failure, get +inf. At the end the winner is certified in
// full (linear test and nonlinear recovery run).
//
// The reference disturbances (not the evaluation protocol's episodes, which stay unseen): for
// each area, a step of `step_mw` at the area's largest load bus, `step_at_s` into a run of
// `horizon_s`, positive in areas 0, 2, 4 and negative in 1, 3, 5, with the reactive part of
// eval::load_step_q_mvar.
#pragma once

#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "gridshield/control/nelder_mead.hpp"
#include "gridshield/control/pid_agc.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/npcc/certify_fallback.hpp"
#include "gridshield/npcc/frequency_bias.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/small_signal_loop.hpp"

namespace gridshield::npcc {

/// Settings of tune_agc.
struct AgcTuningOptions {
  /// Law, deadband, cycle and starting gains; an empty bias is replaced by the plant's
  /// frequency response characteristic when `frequency_response_bias` is set.
  control::AgcConfig start{};
  bool frequency_response_bias = true;
  double step_mw = 150.0, step_at_s = 1.0, horizon_s = 30.0;
  /// Of the certificate's tolerance, how much the winner must keep: zeta >= required + margin
  /// (a band mode the AGC cannot reach sits at exactly the open loop's zeta = required + tol).
  double zeta_margin = 0.001;
  double kp_min = 0.01, kp_max = 2.0, ki_min = 0.002, ki_max = 2.0, tf_min_s = 0.1, tf_max_s = 20.0;
  control::NelderMeadOptions search{120, 1e-3, 0.02};
  CertifyOptions certify{};
  /// Called after every evaluation: (evaluation, kp, ki, T_f, objective or +inf).
  std::function<void(int, double, double, double, double)> progress;
};

/// What tune_agc found.
struct AgcTuningResult {
  control::AgcConfig config;                 ///< the tuned AGC
  double objective_mw_s = 0.0;               ///< its objective
  double start_objective_mw_s = 0.0;         ///< the starting point's
  std::vector<double> per_disturbance_mw_s;  ///< the winner's, per reference disturbance
  FallbackCertificate certificate;           ///< full certificate of the winner
  int evaluations = 0;
  bool converged = false;
  double seconds = 0.0;
};

/// @brief The reference disturbances of the file comment for `net`.
inline std::vector<eval::EpisodeSpec> reference_disturbances(const power::Network& net,
                                                             const AgcTuningOptions& o = {}) {
  std::vector<eval::EpisodeSpec> out;
  for (std::size_t a = 0; a < net.areas.size(); ++a) {
    Index best = -1;
    double best_p = -1.0;
    for (std::size_t i = 0; i < net.buses.size(); ++i) {
      const auto& b = net.buses[i];
      if (b.area == net.areas[a].number && b.load_p_mw > best_p) {
        best_p = b.load_p_mw;
        best = static_cast<Index>(i);
      }
    }
    if (best < 0) continue;
    eval::EpisodeSpec ep;
    ep.name = "ref-area-" + std::to_string(a);
    ep.steps = static_cast<int>(std::lround(o.horizon_s / 0.1));
    power::dynamics::Event e{o.step_at_s, power::dynamics::EventKind::load_step, best};
    e.p_mw = (a % 2 == 0 ? 1.0 : -1.0) * o.step_mw;
    e.q_mvar = eval::load_step_q_mvar(net, e.p_mw);
    ep.events.push_back(e);
    out.push_back(std::move(ep));
  }
  return out;
}

/// @brief Integral of sum_a |e_a| over `tr` (e: the ACE the AGC `m` regulates), MW s.
inline double regulated_ace_integral_mw_s(const eval::EpisodeTrace& tr,
                                          const control::PidAgcModel& m) {
  double s = 0.0;
  for (Index k = 1; k < tr.ace_mw.rows(); ++k)
    for (Index a = 0; a < tr.ace_mw.cols(); ++a) {
      double v = tr.ace_mw(k, a);
      if (m.rebias_mw_per_hz.size() != 0)
        v += m.rebias_mw_per_hz[a] * (tr.f_coi_hz[static_cast<std::size_t>(k)] - m.f0_hz);
      s += std::abs(v) * tr.dt_s;
    }
  return s;
}

/// @brief Tune the AGC for plant configuration `cfg` (see the file comment). Takes about a
/// minute on one core of a 2020s laptop (≈ 100 evaluations of six 30 s runs and a certificate).
/// @throws ConfigError as the plant, the AGC or the linearisation.
inline AgcTuningResult tune_agc(const power::Npcc140PlantConfig& cfg,
                                const AgcTuningOptions& o = {}) {
  const auto t0 = std::chrono::steady_clock::now();
  const power::Npcc140Plant probe(cfg);
  control::AgcConfig base = o.start;
  if (base.bias_mw_per_0p1hz.size() == 0 && o.frequency_response_bias)
    base.bias_mw_per_0p1hz = frequency_response_bias_mw_per_0p1hz(probe);
  const LinearPlant lp = linearise_plant(probe);
  const SampledPlant sp = sample_plant(lp, base.cycle_steps * cfg.control_period_s);
  const OpenLoopBand ol = open_loop_band(lp, sp, o.certify);
  const auto refs = reference_disturbances(probe.network(), o);
  const double inf = std::numeric_limits<double>::infinity();

  auto config_at = [&](const VecX& x) {
    control::AgcConfig c = base;
    c.kp = std::exp(x[0]);
    c.ki = std::exp(x[1]);
    c.filter_s = std::exp(x[2]);
    return c;
  };
  auto runs = [&](const control::AgcConfig& c, std::vector<double>* per) {
    double total = 0.0;
    for (const auto& ep : refs) {
      power::Npcc140Plant plant(cfg);
      control::PidAgc agc(control::pid_agc_model_from_plant(plant, c));
      const eval::EpisodeTrace tr = eval::run_episode(plant, agc, ep, cfg.control_period_s);
      if (tr.plant_failures > 0 || tr.steps < ep.steps) return inf;
      const double v = regulated_ace_integral_mw_s(tr, agc.model());
      if (per) per->push_back(v);
      total += v;
    }
    return total;
  };
  int n_eval = 0;
  auto objective = [&](const VecX& x) {
    const control::AgcConfig c = config_at(x);
    double v = inf;
    const bool in_bounds = c.kp >= o.kp_min && c.kp <= o.kp_max && c.ki >= o.ki_min &&
                           c.ki <= o.ki_max && c.filter_s >= o.tf_min_s && c.filter_s <= o.tf_max_s;
    if (in_bounds) {
      const auto cert =
          certify_linear(lp, sp, ol, control::pid_agc_model_from_plant(probe, c), o.certify);
      if (cert.passed && cert.worst.zeta >= cert.required_zeta + o.zeta_margin)
        v = runs(c, nullptr);
    }
    ++n_eval;
    if (o.progress) o.progress(n_eval, c.kp, c.ki, c.filter_s, v);
    return v;
  };
  VecX x0(3);
  x0 << std::log(base.kp), std::log(base.ki), std::log(std::max(base.filter_s, o.tf_min_s));
  const VecX step = VecX::Constant(3, std::log(2.0));
  const auto nm = control::nelder_mead(objective, x0, step, o.search);

  AgcTuningResult r;
  r.config = config_at(nm.x);
  r.config.preset = "tuned";
  r.config.certify = true;
  r.objective_mw_s = runs(r.config, &r.per_disturbance_mw_s);
  {
    control::AgcConfig s0 = base;
    s0.filter_s = std::exp(x0[2]);
    r.start_objective_mw_s = runs(s0, nullptr);
  }
  r.certificate = certify_fallback(
      probe, control::PidAgc(control::pid_agc_model_from_plant(probe, r.config)), o.certify);
  r.evaluations = n_eval;
  r.converged = nm.converged;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace gridshield::npcc
