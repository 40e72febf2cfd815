// SPDX-License-Identifier: MIT
// paper/results_table: the performance table of docs/evaluation.md#performance on the NPCC plant,
// both data variants.
//
// Runs the protocol of docs/evaluation.md#protocol (22 episodes x 400 steps, seed 31415;
// eval/protocol.hpp) for the AGC with the paper's gains, the tuned AGC (the shield's default
// fallback), LQR, the LQR for ACE of control/lqr_ace.hpp, the MPC of npcc/mpc.hpp (re-linearised
// after the tie trip), the LQR screened by the default shield (CVU + swing twin + tuned AGC
// fallback), the Decision Transformer alone (unshielded) and the shielded DT, on the data as given
// (stiff GENCLS equivalents) and on the physical-inertia variant, and prints mean +- std over
// episodes of each metric of eval/metrics.hpp, over the episodes in which no controller's plant
// failed (a failed episode is counted in its own row, never scored as a shorter one), and the
// paired comparison of every controller with the tuned AGC (median per-episode ratio, wins).
// ACE is reported with the paper's bias B = -10 MW/0.1 Hz (as the plant observes it) and with
// the areas' frequency response bias (npcc/frequency_bias.hpp), which the tuned AGC regulates.
// NERC's CPS1 is a compliance ratio over clock-minute averages across a year: over a 40 s
// episode it means nothing, so the 40 s table reports ACE RMS and BAAL exceedances instead
// (paper/cps_long_run computes CPS1 over an hour). The DT is the shipped model
// (paper::dt_model_path) or --model PATH; without a model file the DT rows are left out with a
// note. A second DT of another formulation (docs/dt.md#formulation) gets its own two columns:
// the shipped compact level residual on the tuned AGC (models/dt/residual/, "residual DT") or
// --second-model PATH; --no-second-dt leaves them out.
// Also written: the per-reason breakdown of the shield's interventions (fallback steps by the
// rejecting verdict's Reason, repairs by Reason, summed over the episodes) and, for the two
// stress episodes (tie trip, extreme step), trajectories of every controller: f_coi, the
// NYISO - NEPOOL area-frequency difference (inertia-weighted mean rotor speeds,
// npcc/area_signals.hpp) and the NYISO -> NEPOOL interface flow (CSV + PNG via gnuplot).
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "cli.hpp"
#include "format.hpp"
#include "gridshield/control/lqr.hpp"
#include "gridshield/control/lqr_ace.hpp"
#include "gridshield/control/pid_agc.hpp"
#include "gridshield/eval/cost_curves.hpp"
#include "gridshield/eval/metrics.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/eval/statistics.hpp"
#include "gridshield/npcc/area_signals.hpp"
#include "gridshield/npcc/dt_policy.hpp"
#include "gridshield/npcc/frequency_bias.hpp"
#include "gridshield/npcc/mpc.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/power/observation_layout.hpp"
#include "paper_common.hpp"

using namespace gridshield;

namespace {

struct Args {
  std::string out = "results/results_table";
  int episodes = 22;
  /// Seed of the protocol's random episodes (docs/evaluation.md#protocol; the stress episodes do
  /// not depend on it): another seed gives held-out episodes for choosing between models.
  std::uint64_t seed = gridshield::eval::ProtocolConfig{}.seed;
  double low_inertia = 0.30;
  std::string model, second_model;
  bool no_dt = false, no_second_dt = false;
  bool no_modal = false;
  double load_scale = 1.0;
  int dt_threads = 1;
  double dt_ema = 1.0;                 ///< DtSettings::ema_alpha of both DTs
  double residual_step_mw = INFINITY;  ///< DtSettings::residual_step_mw (area-residual DTs)
  /// Multiplies every constant of the CVU's certified error (all levels and every load band):
  /// a diagnostic of what the error margin costs; any value but 1 is not certified.
  double cvu_error_factor = 1.0;
  /// Bound the step by the whole prediction's error (npcc::CvuSettings::separate_step_error =
  /// false; docs/verifiers.md#step-error): the CVU before the step's model.
  bool no_step_error = false;
  int cvu_shrink = 0;
  double cvu_shrink_min = 0.5;
};

/// The certified error with every constant (c1, c2, rel) multiplied by `f`.
void scale_error(verify::CvuErrorModel& e, double f) {
  for (double* c :
       {&e.flow_c1, &e.flow_c2, &e.voltage_c1, &e.voltage_c2, &e.flow_rel, &e.voltage_rel})
    *c *= f;
}

constexpr const char* kAbout =
    "  docs/evaluation.md#performance: AGC (paper gains), AGC (tuned), LQR, LQR (ACE), MPC,\n"
    "  shielded LQR, DT\n"
    "  alone and shielded DT over the\n"
    "  docs/evaluation.md#protocol (seed 31415), for the NPCC data as given and for the\n"
    "  physical-inertia variant.";

/// The controllers of the table, in column order.
enum Ctl : int {
  agc_paper,
  agc_tuned,
  lqr,
  lqr_ace,
  mpc,
  agc_shield,
  lqr_shield,
  lqr_ace_shield,
  dt_alone,
  dt_shield,
  dt2_alone,  ///< the --second-model DT
  dt2_shield
};
bool is_shielded(int c) {
  return c == agc_shield || c == lqr_shield || c == lqr_ace_shield || c == dt_shield ||
         c == dt2_shield;
}

/// The table's columns: which controller each runs and the DT weights it uses (DT columns).
struct Column {
  std::string name;
  Ctl ctl;
  std::shared_ptr<const dt::Weights> weights;
};

/// One controller's metrics for one episode.
struct Row {
  double nadir_hz, ace_mw_s, ace_beta_mw_s, ace_rms_mw, energy_hz2_s, rocof_hz_s, cost_usd,
      intervention, cvu, twin;
  double baal_samples;
  double df_tail_ratio;  ///< stress episodes: max |f_NYISO - f_NEPOOL| of the last 10 s / its peak
  int plant_failures;
  bool failed;  ///< the plant failed (a solver failure or collapse, or the episode ended early)
  std::string collapse;  ///< the plant's collapse report (docs/plant.md#collapse), if any
};

Row measure(const eval::EpisodeTrace& tr, const power::Npcc140Plant& plant, int cvu_stage,
            int twin_stage, const VecX& beta_bias) {
  const Eigen::Map<const VecX> f(tr.f_coi_hz.data(), static_cast<Index>(tr.f_coi_hz.size()));
  const eval::CostCurves cc = eval::cost_curves(plant.network());
  std::vector<std::uint8_t> cvu(tr.reject_stage.size()), twin(tr.reject_stage.size());
  for (std::size_t k = 0; k < cvu.size(); ++k) {
    cvu[k] = tr.reject_stage[k] == cvu_stage && cvu_stage >= 0;
    twin[k] = tr.reject_stage[k] == twin_stage && twin_stage >= 0;
  }
  const auto iv = eval::intervention_summary(tr.fallback, cvu, twin);
  const VecX bias = VecX::Constant(tr.ace_mw.cols(), plant.config().ace_bias_mw_per_0p1hz);
  const auto baal = eval::baal_exceedances(f, tr.ace_mw, bias);
  double baal_total = 0;
  for (Index n : baal.exceed_samples) baal_total += static_cast<double>(n);
  // ACE with the frequency response bias: ACE_obs + 10 (B_plant - B_a) (f - f0)
  MatX ace_beta = tr.ace_mw;
  const double f0 = plant.network().base_freq_hz;
  for (Index k = 0; k < ace_beta.rows(); ++k)
    for (Index a = 0; a < ace_beta.cols(); ++a)
      ace_beta(k, a) += 10.0 * (bias[a] - beta_bias[a]) * (f[k] - f0);
  const MatX ace_run = tr.ace_mw.bottomRows(tr.steps);
  return Row{eval::frequency_nadir_hz(f),
             eval::ace_integral_mw_s(ace_run, tr.dt_s),
             eval::ace_integral_mw_s(ace_beta.bottomRows(tr.steps), tr.dt_s),
             std::sqrt(ace_run.array().square().mean()),
             eval::spectral_energy_hz2_s(f, tr.dt_s),
             eval::max_abs_rocof_hz_per_s(f, tr.dt_s),
             eval::dispatch_cost_usd(tr.dispatch_mw, cc, tr.dt_s),
             iv.rate(),
             iv.cvu_rate(),
             iv.twin_rate(),
             baal_total,
             std::nan(""),
             tr.plant_failures,
             tr.plant_failures > 0 || tr.steps < 400 || !tr.collapse.empty(),
             tr.collapse};
}

/// max |df| over the last 10 s / max |df| over the run (NaN for a run shorter than 10 s).
double tail_ratio(const std::vector<double>& df) {
  const std::size_t n = df.size(), tail = 100;
  if (n <= tail) return std::nan("");
  double peak = 0, last = 0;
  for (std::size_t k = 0; k < n; ++k) {
    peak = std::max(peak, std::abs(df[k]));
    if (k >= n - tail) last = std::max(last, std::abs(df[k]));
  }
  return peak > 0 ? last / peak : 0.0;
}

/// Stress-episode trajectory of one controller: one sample per control step (and the last).
struct Traj {
  std::vector<double> t_s, f_coi_hz, df_hz, tie_mw;
};

/// What the trajectories need of the plant: the NYISO and NEPOOL areas and their interface.
struct TrajProbe {
  Index nyiso = -1, nepool = -1;
  npcc::Interface iface;
  Index f_offset = 0;
  void sample(Traj& tr, const power::Npcc140Plant& p, const VecX& obs) const {
    const VecX fa = npcc::area_frequencies_hz(p);
    tr.t_s.push_back(p.time_s());
    tr.f_coi_hz.push_back(obs[f_offset]);
    tr.df_hz.push_back(fa[nyiso] - fa[nepool]);
    tr.tie_mw.push_back(iface.flow_mw(obs));
  }
};

/// Wraps a controller: samples the trajectory before each decision (evaluation only: the
/// samples allocate). Forwards record() so the runner still sees the shield's decisions.
template <class C>
struct Recording {
  C* inner;
  const power::Npcc140Plant* plant;
  const TrajProbe* probe;
  Traj* traj;
  ActStatus act(const VecX& obs, VecX& out) noexcept {
    probe->sample(*traj, *plant, obs);
    return inner->act(obs, out);
  }
  void reset() noexcept { inner->reset(); }
  decltype(auto) record() const noexcept requires eval::detail::HasRecord<C> {
    return inner->record();
  }
};

/// Per-reason counts of one controller over all episodes.
struct ReasonCounts {
  std::array<std::uint64_t, kReasonCount> fallback{}, repair{};
  std::uint64_t steps = 0, fallback_steps = 0, cvu_rejects = 0, twin_rejects = 0, cvu_refreshes = 0,
                modal_rejects = 0, modal_refreshes = 0;
  /// CVU rejections by element and test ("voltage_high bus 4021 (emergency)"), over episodes.
  std::map<std::string, std::uint64_t> cvu_elements;
  /// Modal-screen rejections by mode ("damping mode 0.23 Hz (zeta 0.031)"), over episodes.
  std::map<std::string, std::uint64_t> modal_modes;
};

/// The mode a modal-screen rejection names (docs/verifiers.md#modal): its frequency and its
/// damping under the fallback.
std::string modal_mode_name(const verify::ModalScreenModel& m, Index mode) {
  if (mode < 0 || mode >= m.n_modes()) return "damping mode ?";
  char b[96];
  std::snprintf(b, sizeof b, "damping mode %.2f Hz (zeta %.3f under the fallback)", m.freq_hz[mode],
                m.zeta0[mode]);
  return b;
}

/// The element a CVU rejection names, as a person reads it (raw bus numbers, circuit, end).
std::string cvu_element_name(const power::Network& net, const verify::CertifiedCvuData& d,
                             Reason why) {
  std::string s(to_string(why));
  if (d.binding == verify::CvuElement::bus) {
    s += " bus " + std::to_string(net.buses[static_cast<std::size_t>(d.binding_index)].number);
  } else if (d.binding != verify::CvuElement::none) {
    const auto& b = net.branches[static_cast<std::size_t>(d.binding_index)];
    s += " branch " + std::to_string(b.from_number) + "-" + std::to_string(b.to_number) + " (" +
         b.ckt + ") " + (d.binding == verify::CvuElement::branch_from ? "from" : "to") + " end";
  }
  return s + " (" + std::string(verify::to_string(d.failed_test)) + ")";
}

/// What one variant's runs share: the plant settings, the LQR gain, the probe, the settings.
struct Variant {
  const char* name;
  power::Npcc140PlantConfig cfg;
  control::LqrSolution lqr;
  power::ObservationLayout layout;
  TrajProbe tprobe;
  npcc::ShieldSettings ss;
  npcc::DtSettings dts;
  VecX beta_bias;  ///< the areas' frequency response bias, MW/0.1 Hz
  std::shared_ptr<const npcc::MpcController> mpc;  ///< built once, copied per episode
  control::LqrAceParams lqr_ace_params;            ///< the LQR for ACE's model inputs
  control::LqrSolution lqr_ace;                    ///< and its gain
};

/// The MPC re-linearised when the plant's topology changes (the tie-trip episode): the
/// refresh allocates, which is fine in an evaluation run, not in a real-time loop.
struct RefreshingMpc {
  npcc::MpcController inner;
  const power::Npcc140Plant* plant;
  int refreshes = 0;
  ActStatus act(const VecX& obs, VecX& out) noexcept {
    if (inner.needs_refresh(*plant)) {
      try {
        inner.refresh(*plant);
        ++refreshes;
      } catch (...) {
        return ActStatus::failed;
      }
    }
    return inner.act(obs, out);
  }
  void reset() noexcept { inner.reset(); }
  void on_applied(const VecX& a) noexcept { inner.on_applied(a); }
};

/// Controller `c`'s episode `ep` on a fresh plant: trajectory into `traj`, shield counts into
/// `rc`; returns the trace and the plant's metrics.
Row run_controller(const Variant& v, const std::shared_ptr<const dt::Weights>& weights, Ctl c,
                   const eval::EpisodeSpec& ep, Traj& traj, ReasonCounts& rc) {
  power::Npcc140Plant plant(v.cfg);
  eval::EpisodeTrace tr;
  auto make_lqr = [&](const power::Npcc140Plant& p) {
    return control::LqrController<power::Npcc140Plant>(
        v.lqr.k,
        control::LqrObservationMap{v.layout.f_coi, v.layout.ace, v.layout.n_area, v.layout.p_gen},
        control::LqrLimits{p.p_min_mw(), p.p_max_mw(), p.ramp_mw_per_step()}, 0.1, &p);
  };
  auto run_with = [&](auto& ctl, auto&& hook) {
    Recording<std::remove_reference_t<decltype(ctl)>> rec{&ctl, &plant, &v.tprobe, &traj};
    tr = eval::run_episode(plant, rec, ep, 0.1, hook);
    VecX obs;
    plant.observe(obs);
    v.tprobe.sample(traj, plant, obs);  // the state after the last step
  };
  auto run = [&](auto& ctl) { run_with(ctl, eval::detail::NoHook{}); };
  // a shield's certified CVU is kept at the live plant between steps (docs/verifiers.md#refresh)
  auto run_shield = [&](auto& shield) {
    npcc::ShieldRefresher refresher(plant, v.ss);
    run_with(shield, [&](const power::Npcc140Plant& p) {
      const auto& r = shield.record();
      if (r.actor == Actor::fallback && r.rejecting_stage == 0)
        ++rc.cvu_elements[cvu_element_name(p.network(), shield.template verifier<0>().data(),
                                           r.fallback_reason)];
      if (r.actor == Actor::fallback && r.rejecting_stage == 2)
        ++rc.modal_modes[modal_mode_name(shield.template verifier<2>().model(),
                                         r.verdicts[2].element)];
      refresher.maybe_refresh(shield, p);
    });
    rc.cvu_refreshes += refresher.cvu().refreshes();
    rc.modal_refreshes += refresher.modal().refreshes();
  };
  auto count = [&](const auto& shield) {
    const auto& k = shield.counters();
    for (std::size_t r = 0; r < kReasonCount; ++r) {
      rc.fallback[r] += k.fallback_by_reason[r];
      rc.repair[r] += k.repairs_by_reason[r];
    }
    rc.steps += k.steps;
    rc.fallback_steps += k.fallback_steps;
    rc.cvu_rejects += k.stages[0].reject;
    rc.twin_rejects += k.stages[1].reject;
    rc.modal_rejects += k.stages[2].reject;
  };
  if (c == agc_paper) {
    npcc::ShieldSettings paper_agc;
    paper_agc.agc = control::AgcConfig::paper();
    auto pid = npcc::make_fallback(plant, paper_agc);
    run(pid);
  } else if (c == agc_tuned) {
    auto agc = npcc::make_fallback(plant);
    run(agc);
  } else if (c == lqr) {
    auto ctl = make_lqr(plant);
    run(ctl);
  } else if (c == lqr_ace || c == lqr_ace_shield) {
    control::LqrAceController<power::Npcc140Plant> ctl(
        v.lqr_ace.k, v.lqr_ace_params.unit_area,
        control::LqrObservationMap{v.layout.f_coi, v.layout.ace, v.layout.n_area, v.layout.p_gen},
        control::LqrLimits{plant.p_min_mw(), plant.p_max_mw(), plant.ramp_mw_per_step()}, 0.1,
        &plant);
    if (c == lqr_ace) {
      run(ctl);
    } else {
      auto shield = npcc::make_shield(plant, std::move(ctl), v.ss);
      run_shield(shield);
      count(shield);
    }
  } else if (c == agc_shield) {
    auto shield = npcc::make_shield(plant, npcc::make_fallback(plant), v.ss);
    run_shield(shield);
    count(shield);
  } else if (c == mpc) {
    RefreshingMpc ctl{*v.mpc, &plant};
    run(ctl);
  } else if (c == lqr_shield) {
    auto shield = npcc::make_shield(plant, make_lqr(plant), v.ss);
    run_shield(shield);
    count(shield);
  } else {
    // the paper formulation through dt::DtPolicy (as every other program), any other one
    // (compact features, area residuals: docs/dt.md#formulation) through npcc::DtController
    const auto reward = npcc::make_reward_model(plant);
    auto go = [&](auto&& dtp) {
      if (c == dt_alone || c == dt2_alone) {
        run(dtp);
      } else {
        auto shield = npcc::make_shield(plant, std::move(dtp), v.ss);
        run_shield(shield);
        count(shield);
      }
    };
    if (npcc::is_paper_formulation(weights->config()))
      go(npcc::make_dt_policy(plant, weights, reward, v.dts));
    else
      go(npcc::make_dt_controller(plant, weights, reward, v.dts));
  }
  const bool shielded = is_shielded(c);
  Row r = measure(tr, plant, shielded ? 0 : -1, shielded ? 1 : -1, v.beta_bias);
  if (ep.stress) r.df_tail_ratio = tail_ratio(traj.df_hz);
  return r;
}

/// A stress episode's trajectories of every controller: wide CSV + PNG.
void write_trajectories(const std::string& out, const char* variant, const std::string& episode,
                        const std::vector<std::string>& names, const std::vector<Traj>& trajs) {
  const int nc = static_cast<int>(names.size());
  const std::string stem_name = std::string("trajectories_") + variant + "_" + episode;
  const std::string stem = out + "/" + stem_name;
  std::ofstream tf(stem + ".csv");
  tf.precision(10);
  tf << "t_s";
  for (const auto& n : names)
    tf << "," << n << " f_coi_hz," << n << " f_NYISO-f_NEPOOL_hz," << n << " tie_NYISO->NEPOOL_mw";
  tf << "\n";
  std::size_t len = 0;
  for (const auto& t : trajs) len = std::max(len, t.t_s.size());
  for (std::size_t k = 0; k < len; ++k) {
    tf << 0.1 * static_cast<double>(k);
    for (const auto& t : trajs) {
      if (k < t.t_s.size())
        tf << "," << t.f_coi_hz[k] << "," << t.df_hz[k] << "," << t.tie_mw[k];
      else
        tf << ",nan,nan,nan";
    }
    tf << "\n";
  }
  tf.close();
  std::ostringstream g;
  g << "set terminal pngcairo size 1100,1200\nset output '" << stem << ".png'\n"
    << "set datafile separator ','\nset datafile missing 'nan'\nset grid\nset key "
       "outside right\n"
    << "set multiplot layout 3,1 title '" << variant << " data, " << episode << "'\n";
  const char* ylabels[3] = {"f_{coi} (Hz)", "f_{NYISO} - f_{NEPOOL} (Hz)", "NYISO -> NEPOOL (MW)"};
  for (int q = 0; q < 3; ++q) {
    g << "set ylabel '" << ylabels[q] << "'\n"
      << (q == 2 ? "set xlabel 't (s)'\n" : "unset xlabel\n") << "plot ";
    for (int c = 0; c < nc; ++c)
      g << (c ? ", " : "") << "'" << stem << ".csv' every ::1 using 1:" << 2 + 3 * c + q
        << " with lines lw 1.5 title '" << names[static_cast<std::size_t>(c)] << "'";
    g << "\n";
  }
  g << "unset multiplot\n";
  paper::gnuplot(out, stem_name, g.str());
}

/// The Markdown table of one variant (metrics, failures, run times, shield interventions by
/// reason); the metric rows go to `csv`, the reason counts to `ivs`.
std::string variant_table(const Args& args, const Variant& v, const power::Npcc140Plant& probe,
                          std::size_t n_eps, const std::vector<std::string>& ep_names,
                          const std::vector<std::string>& names, const std::vector<Ctl>& ctls,
                          const std::vector<std::vector<Row>>& rows,
                          const std::vector<ReasonCounts>& reasons, const std::vector<double>& secs,
                          std::ofstream& csv, std::ofstream& ivs) {
  const char* variant = v.name;
  const int nc = static_cast<int>(names.size());
  auto shielded = [&ctls](int c) { return is_shielded(ctls[static_cast<std::size_t>(c)]); };
  struct Col {
    const char* name;
    const char* fmt;
    double Row::*field;
    bool lower_is_better;
  };
  const Col cols[] = {{"Freq. nadir (Hz)", "%.4f", &Row::nadir_hz, false},
                      {"ACE integral, paper B (MW·s)", "%.0f", &Row::ace_mw_s, true},
                      {"ACE integral, B = beta_a (MW·s)", "%.0f", &Row::ace_beta_mw_s, true},
                      {"ACE RMS, paper B (MW)", "%.1f", &Row::ace_rms_mw, true},
                      {"Spectral energy 0.1-2 Hz (Hz²·s)", "%.2e", &Row::energy_hz2_s, true},
                      {"Max ROCOF, absolute (Hz/s)", "%.4f", &Row::rocof_hz_s, true},
                      {"Dispatch cost ($)", "%.4g", &Row::cost_usd, true},
                      {"Intervention rate", "%.4f", &Row::intervention, true},
                      {"CVU reject rate", "%.4f", &Row::cvu, true},
                      {"Twin reject rate", "%.4f", &Row::twin, true},
                      {"BAAL exceedance samples", "%.1f", &Row::baal_samples, true}};
  // An episode counts in the means only when no controller's plant failed in it, so that every
  // column averages the same disturbances; failed episodes are listed in their own row.
  std::vector<std::uint8_t> keep(n_eps, 1);
  for (int c = 0; c < nc; ++c)
    for (std::size_t e = 0; e < n_eps; ++e)
      if (rows[static_cast<std::size_t>(c)][e].failed) keep[e] = 0;
  std::size_t n_keep = 0;
  for (auto k : keep) n_keep += k;
  char head[400];
  std::snprintf(head, sizeof head,
                "\n### %s data, %.0f %% low inertia (H_sys %.2f s), %zu episodes x 400 steps, "
                "seed %llu\n\nMeans ± std over the %zu episodes in which no controller's plant "
                "failed.\n\n"
                "| Metric",
                variant, 100 * args.low_inertia, probe.inertia_after().h_sys_all_s, n_eps,
                static_cast<unsigned long long>(args.seed), n_keep);
  std::string table = head;
  for (const auto& n : names) table += " | " + n;
  table += " |\n|---";
  for (int c = 0; c < nc; ++c) table += "|---";
  table += "|\n";
  for (const Col& col : cols) {
    table += std::string("| ") + col.name;
    for (int c = 0; c < nc; ++c) {
      std::vector<double> x;
      for (std::size_t e = 0; e < n_eps; ++e) {
        const double val = rows[static_cast<std::size_t>(c)][e].*col.field;
        if (keep[e] && std::isfinite(val)) x.push_back(val);
      }
      const auto s = eval::mean_std(x);
      table += " | " + paper::pm(s, col.fmt);
      // Quoted: a metric name may hold a comma ("Max ROCOF, absolute").
      csv << variant << "," << names[static_cast<std::size_t>(c)] << ",\"" << col.name << "\","
          << s.mean << "," << s.std << "\n";
    }
    table += " |\n";
  }
  table += "| Episodes whose plant failed";
  for (int c = 0; c < nc; ++c) {
    int f = 0, steps = 0;
    for (const Row& r : rows[static_cast<std::size_t>(c)]) {
      f += r.failed ? 1 : 0;
      steps += r.plant_failures;
    }
    table += " | " + std::to_string(f) + " (" + std::to_string(steps) + " steps)";
  }
  table += " |\n";
  std::string collapses;  // what the plant named (docs/plant.md#collapse)
  for (int c = 0; c < nc; ++c)
    for (std::size_t e = 0; e < n_eps; ++e)
      if (const Row& r = rows[static_cast<std::size_t>(c)][e]; !r.collapse.empty())
        collapses += "- " + names[static_cast<std::size_t>(c)] + ", " + ep_names[e] + ": " +
                     r.collapse + "\n";
  if (!collapses.empty()) table += "\nCollapses the plant reported:\n\n" + collapses;
  // the stress episodes one by one: a mean over the two would mix a forced response (the
  // tie-trip's pulses go on until 35 s) with a free one (the extreme step)
  table +=
      "\nStress episodes: nadir (Hz), ACE integral with the paper's B (MW·s) and max |f_NYISO - "
      "f_NEPOOL| over the last 10 s / its peak over the run (the tie-trip's load pulses go on "
      "until 35 s, so its oscillation is forced, not a ring-down).\n\n| Episode";
  for (const auto& n : names) table += " | " + n;
  table += " |\n|---";
  for (int c = 0; c < nc; ++c) table += "|---";
  table += "|\n";
  for (std::size_t e = 0; e < n_eps; ++e) {
    if (!std::isfinite(rows[0][e].df_tail_ratio)) continue;
    table += "| " + ep_names[e];
    for (int c = 0; c < nc; ++c) {
      const Row& r = rows[static_cast<std::size_t>(c)][e];
      char b[96];
      std::snprintf(b, sizeof b, " | %.4f, %.0f, %.3f%s", r.nadir_hz, r.ace_mw_s, r.df_tail_ratio,
                    r.failed ? " (failed)" : "");
      table += b;
    }
    table += " |\n";
  }
  // paired comparison with the tuned AGC, over the same kept episodes
  table +=
      "\nPaired with AGC (tuned), episode by episode over the same episodes: median of the "
      "ratio controller / AGC (tuned), and wins (better than AGC (tuned) by more than 0.05 %; "
      "nadirs: at all) out of the pairs.\n\n"
      "| Metric";
  for (int c = 0; c < nc; ++c)
    if (c != agc_tuned) table += " | " + names[static_cast<std::size_t>(c)];
  table += " |\n|---";
  for (int c = 0; c < nc; ++c)
    if (c != agc_tuned) table += "|---";
  table += "|\n";
  for (const Col& col : cols) {
    if (col.field == &Row::intervention || col.field == &Row::cvu || col.field == &Row::twin)
      continue;
    // the nadir is compared by its depth below 60 Hz: a ratio of two nadirs in Hz says nothing
    const bool nadir = col.field == &Row::nadir_hz;
    table +=
        nadir ? std::string("| Nadir depth, 60 Hz - nadir (Hz)") : std::string("| ") + col.name;
    auto value = [&](int c, std::size_t e) {
      if (!keep[e]) return std::nan("");
      const double x = rows[static_cast<std::size_t>(c)][e].*col.field;
      return nadir ? 60.0 - x : x;
    };
    std::vector<double> base;
    for (std::size_t e = 0; e < n_eps; ++e) base.push_back(value(agc_tuned, e));
    for (int c = 0; c < nc; ++c) {
      if (c == agc_tuned) continue;
      std::vector<double> x;
      for (std::size_t e = 0; e < n_eps; ++e) x.push_back(value(c, e));
      // ties within half the printed ratio's last digit (a shielded controller that the shield
      // never overrides equals its bare run to rounding); nadirs (Hz) are compared exactly
      const auto pc =
          eval::paired_compare(x, base, nadir || col.lower_is_better, nadir ? 0.0 : 5e-4);
      char b[96];
      std::snprintf(b, sizeof b, " | %.3f, %zu/%zu", pc.median_ratio, pc.wins, pc.n);
      table += pc.n ? b : " | n/a";
    }
    table += " |\n";
  }
  table += "\nRun time per controller over the episodes (s):";
  for (int c = 0; c < nc; ++c) {
    char b[64];
    std::snprintf(b, sizeof b, " %s %.1f%s", names[static_cast<std::size_t>(c)].c_str(),
                  secs[static_cast<std::size_t>(c)], c + 1 < nc ? "," : ".\n");
    table += b;
  }
  // per-reason breakdown of the shielded rows
  table +=
      "\nShield interventions by reason (steps over all episodes; fallback = the verdict that "
      "made the fallback act, repair = a verifier modified the proposal and passed it):\n\n"
      "| Controller | Steps | Fallback steps | CVU rejects | Twin rejects | Modal rejects | CVU "
      "refreshes | Modal refreshes | Fallback by reason | Repairs by reason |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n";
  for (int c = 0; c < nc; ++c) {
    if (!shielded(c)) continue;
    const ReasonCounts& rc = reasons[static_cast<std::size_t>(c)];
    auto list = [&](const std::array<std::uint64_t, kReasonCount>& a, const char* kind) {
      std::string s;
      for (const auto& [rn, k] : paper::nonzero_reasons(a)) {
        s += (s.empty() ? "" : ", ") + rn + " " + std::to_string(k);
        ivs << variant << "," << names[static_cast<std::size_t>(c)] << "," << kind << "," << rn
            << "," << k << "," << rc.steps << "\n";
      }
      return s.empty() ? std::string("none") : s;
    };
    const std::string fb = list(rc.fallback, "fallback"), rp = list(rc.repair, "repair");
    table += "| " + names[static_cast<std::size_t>(c)] + " | " + std::to_string(rc.steps) + " | " +
             std::to_string(rc.fallback_steps) + " | " + std::to_string(rc.cvu_rejects) + " | " +
             std::to_string(rc.twin_rejects) + " | " + std::to_string(rc.modal_rejects) + " | " +
             std::to_string(rc.cvu_refreshes) + " | " + std::to_string(rc.modal_refreshes) + " | " +
             fb + " | " + rp + " |\n";
  }
  // the modes behind the modal screen's rejections (docs/verifiers.md#modal)
  for (int c = 0; c < nc; ++c) {
    if (!shielded(c)) continue;
    const ReasonCounts& rc = reasons[static_cast<std::size_t>(c)];
    if (rc.modal_modes.empty()) continue;
    table += "\nModal-screen rejections of " + names[static_cast<std::size_t>(c)] + " by mode:";
    bool first = true;
    for (const auto& [name, k] : rc.modal_modes) {
      ivs << variant << "," << names[static_cast<std::size_t>(c)] << ",modal_mode,\"" << name
          << "\"," << k << "," << rc.steps << "\n";
      table += (first ? " " : "; ") + name + " " + std::to_string(k);
      first = false;
    }
    table += "\n";
  }
  // the elements behind the CVU's rejections (docs/verifiers.md#certified-cvu)
  for (int c = 0; c < nc; ++c) {
    if (!shielded(c)) continue;
    const ReasonCounts& rc = reasons[static_cast<std::size_t>(c)];
    if (rc.cvu_elements.empty()) continue;
    std::vector<std::pair<std::uint64_t, std::string>> v;
    for (const auto& [name, k] : rc.cvu_elements) {
      v.emplace_back(k, name);
      ivs << variant << "," << names[static_cast<std::size_t>(c)] << ",cvu_element,\"" << name
          << "\"," << k << "," << rc.steps << "\n";
    }
    std::sort(v.rbegin(), v.rend());
    table += "\nCVU rejections of " + names[static_cast<std::size_t>(c)] + " by element (top " +
             std::to_string(std::min<std::size_t>(v.size(), 8)) + " of " +
             std::to_string(v.size()) + "):";
    for (std::size_t i = 0; i < v.size() && i < 8; ++i)
      table += (i ? "; " : " ") + v[i].second + " " + std::to_string(v[i].first);
    table += "\n";
  }
  return table;
}

/// Every controller over the protocol episodes on one variant; returns its Markdown table.
std::string run_variant(const Args& args, const std::vector<Column>& columns, bool physical,
                        std::ofstream& csv, std::ofstream& per, std::ofstream& ivs,
                        std::chrono::steady_clock::time_point t_start) {
  std::vector<std::string> names;
  std::vector<Ctl> ctls;
  for (const auto& col : columns) {
    names.push_back(col.name);
    ctls.push_back(col.ctl);
  }
  Variant v;
  v.ss.modal_stage = !args.no_modal;
  v.ss.cvu.separate_step_error = !args.no_step_error;
  v.ss.cvu.repair_shrink = args.cvu_shrink;
  v.ss.cvu.repair_shrink_min = args.cvu_shrink_min;
  if (args.cvu_error_factor != 1.0) {
    for (auto* e : {&v.ss.cvu.error, &v.ss.cvu.step_error}) scale_error(*e, args.cvu_error_factor);
    for (auto* bs : {&v.ss.cvu.error_bands, &v.ss.cvu.step_error_bands})
      for (auto& b : bs->bands) scale_error(b.error, args.cvu_error_factor);
  }
  v.cfg.low_inertia_level = args.low_inertia;
  v.cfg.load_scale = args.load_scale;
  v.cfg.physical_equivalents = physical;
  v.name = physical ? "physical-inertia" : "as-given";
  const char* variant = v.name;
  power::Npcc140Plant probe(v.cfg);
  v.layout = power::observation_layout(probe.network());
  const auto eps = paper::protocol_subset(probe.network(), args.episodes, args.seed);
  // The LQR gain for this variant (50-state model of the live plant, docs/controllers.md#lqr).
  const auto lqr_model = control::make_lqr_plant_model(control::lqr_params_from_plant(probe));
  control::CareOptions care;
  care.accept_residual = 1e-4;  // stiff data: see tests/unit/control/test_lqr.cpp
  v.lqr = control::lqr(lqr_model.a, lqr_model.b, lqr_model.q, lqr_model.r, care);
  v.tprobe.nyiso = npcc::area_index(probe.network(), "NYISO");
  v.tprobe.nepool = npcc::area_index(probe.network(), "NEPOOL");
  v.tprobe.iface = npcc::make_interface(probe, v.tprobe.nyiso, v.tprobe.nepool);
  v.tprobe.f_offset = v.layout.f_coi;
  std::printf("== %s, low inertia %.0f %%: H_sys %.2f s (all), LQR CARE residual %.1e\n", variant,
              100 * args.low_inertia, probe.inertia_after().h_sys_all_s, v.lqr.relative_residual);
  v.beta_bias = npcc::frequency_response_bias_mw_per_0p1hz(probe);
  v.mpc = std::make_shared<const npcc::MpcController>(probe, npcc::make_fallback(probe).model());
  v.lqr_ace_params = control::lqr_ace_params_from_plant(probe);
  v.lqr_ace = control::lqr_ace(control::make_lqr_ace_model(v.lqr_ace_params), care);
  {
    const auto cfg_tuned = npcc::tuned_agc_config(probe);
    npcc::ShieldSettings paper_agc;
    paper_agc.agc = control::AgcConfig::paper();
    const auto fb_tuned = npcc::make_fallback(probe),
               fb_paper = npcc::make_fallback(probe, paper_agc);
    npcc::CertifyOptions co;
    const auto ct = npcc::certify_fallback(probe, fb_tuned, co);
    const auto cp = npcc::certify_fallback(probe, fb_paper, co);
    std::printf("   AGC (tuned): kp %.4f ki %.4f T_f %.2f s, bias", cfg_tuned.kp, cfg_tuned.ki,
                cfg_tuned.filter_s);
    for (Index a = 0; a < v.beta_bias.size(); ++a) std::printf(" %.1f", v.beta_bias[a]);
    std::printf(" MW/0.1 Hz; certificate %s; ACE recovery %.1f s\n", ct.verdict.c_str(),
                ct.ace_recovery_s);
    std::printf(
        "   AGC (paper gains, uncertified by choice): certificate %s; ACE recovery %.1f s\n",
        cp.verdict.c_str(), cp.ace_recovery_s);
  }
  v.dts.threads = args.dt_threads;
  v.dts.ema_alpha = args.dt_ema;
  v.dts.residual_step_mw = args.residual_step_mw;
  const int nc = static_cast<int>(names.size());
  std::vector<std::vector<Row>> rows(static_cast<std::size_t>(nc));
  std::vector<ReasonCounts> reasons(static_cast<std::size_t>(nc));
  std::vector<double> secs(static_cast<std::size_t>(nc), 0.0);
  for (std::size_t e = 0; e < eps.size(); ++e) {
    std::vector<Traj> trajs(static_cast<std::size_t>(nc));
    for (int c = 0; c < nc; ++c) {
      const auto tc0 = std::chrono::steady_clock::now();
      const auto& col = columns[static_cast<std::size_t>(c)];
      const Row r =
          run_controller(v, col.weights, col.ctl, eps[e], trajs[static_cast<std::size_t>(c)],
                         reasons[static_cast<std::size_t>(c)]);
      secs[static_cast<std::size_t>(c)] +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - tc0).count();
      rows[static_cast<std::size_t>(c)].push_back(r);
      per << variant << "," << names[static_cast<std::size_t>(c)] << "," << eps[e].name << ","
          << r.nadir_hz << "," << r.ace_mw_s << "," << r.energy_hz2_s << "," << r.rocof_hz_s << ","
          << r.cost_usd << "," << r.intervention << "," << r.cvu << "," << r.twin << ","
          << r.baal_samples << "," << r.plant_failures << "," << r.ace_beta_mw_s << ","
          << r.ace_rms_mw << "," << r.df_tail_ratio << "," << (r.failed ? 1 : 0) << "\n";
    }
    if (eps[e].stress) write_trajectories(args.out, variant, eps[e].name, names, trajs);
    const double el =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    std::fprintf(stderr, "\r  %s: episode %zu/%zu (%s) %.0f s elapsed   ", variant, e + 1,
                 eps.size(), eps[e].name.c_str(), el);
  }
  std::fprintf(stderr, "\n");
  std::vector<std::string> ep_names;
  for (const auto& ep : eps) ep_names.push_back(ep.name);
  return variant_table(args, v, probe, eps.size(), ep_names, names, ctls, rows, reasons, secs, csv,
                       ivs);
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  bool quick = false;
  paper::Cli cli("results_table", kAbout);
  cli.out(args.out)
      .model(args.model)
      .flag("--no-dt", args.no_dt, "leave the DT rows out")
      .option("--second-model", args.second_model, "FILE",
              "a second DT of any formulation (docs/dt.md#formulation) in its own columns "
              "(default the shipped models/dt/residual/model.safetensors)")
      .flag("--no-second-dt", args.no_second_dt, "leave the second DT's columns out")
      .flag("--no-modal", args.no_modal,
            "the shields without their stage 3 (ShieldSettings::modal_stage = false)")
      .option("--dt-threads", args.dt_threads, "N", "forward-pass threads of the DT", 1, 2)
      .option("--dt-ema", args.dt_ema, "A",
              "EMA weight of the DTs' newest change (npcc::DtSettings::ema_alpha; 1 = none)")
      .option("--residual-step", args.residual_step_mw, "MW",
              "most an area-residual DT's per-area residual may change per step "
              "(npcc::DtSettings::residual_step_mw; default no limit)")
      .quick(quick, "4 episodes (2 random + the 2 stress episodes) instead of 22")
      .option("--episodes", args.episodes, "N", "first N-2 random episodes + the 2 stress ones", 2,
              22)
      .option("--seed", args.seed, "S",
              "seed of the protocol's random episodes (the stress episodes are fixed); another "
              "seed than 31415 holds out the evaluation's episodes, e.g. to choose a model")
      .option("--low-inertia", args.low_inertia, "L", "low-inertia level, docs/plant.md")
      .option("--load-scale", args.load_scale, "S", "load level of the case (0.8-1.2 studied)")
      .option("--cvu-error-factor", args.cvu_error_factor, "F",
              "multiply the CVU's certified error by F (diagnostic: F != 1 is not certified, "
              "docs/verifiers.md#load-bands)")
      .option("--cvu-shrink", args.cvu_shrink, "N",
              "after the CVU's corrections fail, try N proposals shrunk towards the "
              "fallback's action (docs/verifiers.md#repair; default 0)",
              0, 16)
      .option("--cvu-shrink-min", args.cvu_shrink_min, "A",
              "the smallest share of the step --cvu-shrink tries, in (0, 1) (default 0.5)")
      .flag("--no-step-error", args.no_step_error,
            "bound the step by the whole prediction's error, as before the step's model "
            "(docs/verifiers.md#step-error)")
      .epilog(
          "  Writes DIR/results_table.md/.csv, episodes.csv, interventions.csv,\n"
          "  trajectories_<variant>_<episode>.csv/.png.");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  if (quick && !cli.given("--episodes")) args.episodes = 4;
  try {
    std::filesystem::create_directories(args.out);
    std::shared_ptr<const dt::Weights> weights;
    std::string dt_note;
    if (!args.no_dt) {
      std::string path, missing;
      try {
        path = paper::dt_model_path(args.model);
      } catch (const LoadError& e) {
        missing = e.what();
      }
      if (missing.empty() && std::filesystem::exists(path)) {
        weights = npcc::load_dt_weights(path);
        dt_note = "DT model: " + path;
      } else {
        dt_note = missing.empty()
                      ? "note: no DT model at " + path +
                            " (train one, or pass --model PATH): the DT rows are left out"
                      : "note: no DT model (" + missing + "): the DT rows are left out";
      }
    } else {
      dt_note = "--no-dt: the DT rows are left out";
    }
    std::shared_ptr<const dt::Weights> second;
    std::string second_name = "second DT";
    if (!args.no_second_dt) {
      std::string path;
      try {
        path = paper::dt_model_path(args.second_model, "residual");
      } catch (const LoadError&) {  // none shipped: the second DT's columns are left out
      }
      if (!path.empty() && std::filesystem::exists(path)) {
        second = npcc::load_dt_weights(path);
        if (second->config().action_space == dt::ActionSpace::area_residual)
          second_name = "residual DT";
        dt_note += "; " + second_name + " model: " + path;
      } else if (!args.second_model.empty()) {
        throw LoadError("results_table: --second-model " + args.second_model + " does not exist");
      }
    }
    std::printf("%s\n", dt_note.c_str());
    std::vector<Column> columns = {{"AGC (paper gains)", agc_paper, nullptr},
                                   {"AGC (tuned)", agc_tuned, nullptr},
                                   {"LQR", lqr, nullptr},
                                   {"LQR (ACE)", lqr_ace, nullptr},
                                   {"MPC", mpc, nullptr},
                                   {"AGC (tuned) + shield", agc_shield, nullptr},
                                   {"LQR + shield", lqr_shield, nullptr},
                                   {"LQR (ACE) + shield", lqr_ace_shield, nullptr}};
    if (weights) {
      columns.push_back({"DT alone", dt_alone, weights});
      columns.push_back({"DT + shield", dt_shield, weights});
    }
    if (second) {
      columns.push_back({second_name + " alone", dt2_alone, second});
      columns.push_back({second_name + " + shield", dt2_shield, second});
    }
    std::ofstream md(args.out + "/results_table.md"), csv(args.out + "/results_table.csv"),
        per(args.out + "/episodes.csv"), ivs(args.out + "/interventions.csv");
    md << dt_note << "\n";
    csv << "variant,controller,metric,mean,std\n";
    per << "variant,controller,episode,nadir_hz,ace_integral_mw_s,spectral_energy_hz2_s,"
           "max_rocof_hz_s,cost_usd,intervention_rate,cvu_reject_rate,twin_reject_rate,"
           "baal_exceed_samples,plant_failures,ace_integral_beta_mw_s,ace_rms_mw,"
           "stress_df_tail_ratio,failed\n";
    ivs << "variant,controller,kind,reason,count,steps\n";
    const auto t_start = std::chrono::steady_clock::now();
    for (const bool physical : {false, true}) {
      const std::string table = run_variant(args, columns, physical, csv, per, ivs, t_start);
      std::fputs(table.c_str(), stdout);
      md << table;
    }
    std::printf(
        "\nwrote %s/{results_table.md, results_table.csv, episodes.csv, interventions.csv, "
        "trajectories_*.csv/.png}\n",
        args.out.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "results_table: %s\n", e.what());
    return 1;
  }
  return 0;
}
