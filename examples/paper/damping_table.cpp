// SPDX-License-Identifier: MIT
// paper/damping_table: closed-loop small-signal damping of the NPCC plant
// (docs/evaluation.md#damping).
//
//   damping_table [--out DIR] [--quick] [--model PATH | --no-dt] [--pulse-mw P]
//
// For each data variant (as given; physical-inertia equivalents) and operating point (base
// case; 30 % low inertia) and each controller (open loop = setpoints held, the AGC with the
// paper's gains, the tuned AGC of the variant (the shield's default fallback), LQR, the
// MPC of npcc/mpc.hpp and the Decision Transformer as black boxes) it reports the
// electromechanical modes in 0.1-2.5 Hz.
//
// Method 1, linearisation of the sampled closed loop (open loop, both AGCs, LQR;
// npcc/small_signal_loop.hpp): the DAE is linearised at the initial point (A = f_x -
// f_y g_y^{-1} g_x, B = df/dP_ref, outputs f_coi / area frequencies / tie flows through
// y(x)), sampled exactly with a zero-order hold over the control period dt = 0.1 s
// (Phi = e^{A dt}), and closed with the unclipped PID or LQR law, whose memories become states.
// The eigenvalues mu of x_{k+1} = Phi_cl x_k give lambda = ln(mu)/dt (un-aliased with the
// plant-part Rayleigh quotient), f = |Im lambda|/2pi, zeta = -Re lambda/|lambda|.
// "Dominant" = the least-damped inter-area electromechanical mode of the band (rotor angle and
// speed states carry >= 30 % of its participation, the second area >= 20 % of that);
// "least damped" = the least-damped electromechanical mode of the band, local or not.
//
// Method 2, ring-down identification (every controller; the only one for the MPC, whose model
// state is thousands of step-response samples, and for the DT, whose
// history-dependent nonlinear policy has no state-space form): the nonlinear plant runs with
// the controller in the loop, once undisturbed and once with a load pulse of P MW (default
// 100) for one control period at bus 37 (NEW SEATHED, the NYISO end of the 29-37 tie) at
// t = 1 s; the difference of the two runs (which removes any drift the policy causes by itself)
// in the six area frequencies and the six net interchanges, each channel scaled to unit RMS,
// sampled every 0.1 s from t = 1.2 s for 20 s, is fitted by the multi-channel matrix pencil
// (eval/matrix_pencil.hpp). Reported: the most energetic band mode. For open loop, AGCs and LQR
// the linear mode nearest to it is printed beside it as a cross-check of the linearisation.
//
// Writes DIR/damping_table.md, DIR/damping_table.csv (one line per variant, case, controller
// and method), DIR/eig_<variant>_<case>.csv (every mode of each linearised loop) and
// DIR/eig_<variant>_<case>.png (band modes on the complex plane, gnuplot; a missing gnuplot
// only skips the PNG). The DT is the shipped model (paper::dt_model_path(""))
// or
// --model PATH; without a model file the DT column is skipped with a note.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cli.hpp"
#include "gridshield/control/lqr.hpp"
#include "gridshield/control/lqr_ace.hpp"
#include "gridshield/control/pid_agc.hpp"
#include "gridshield/eval/matrix_pencil.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/npcc/area_signals.hpp"
#include "gridshield/npcc/dt_policy.hpp"
#include "gridshield/npcc/lqr_ace_loop.hpp"
#include "gridshield/npcc/mpc.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/npcc/small_signal_loop.hpp"
#include "gridshield/power/observation_layout.hpp"
#include "paper_common.hpp"

using namespace gridshield;

namespace {

struct Args {
  std::string out = "results/damping_table";
  bool quick = false;
  bool no_dt = false;
  std::string model;
  double pulse_mw = 100.0;
  int ring_samples = 200;
};

constexpr const char* kAbout =
    "  damping table (docs/evaluation.md#damping): open loop, AGC with the paper's gains, the\n"
    "  tuned AGC, LQR (sampled closed-loop\n"
    "  linearisation and\n"
    "  ring-down fit) and the Decision Transformer (ring-down fit), base case and 30 % low\n"
    "  inertia, NPCC data as given and physical-inertia equivalents.";

/// Holds the setpoints (the open loop).
struct Hold {
  void reset() noexcept {}
  ActStatus act(const VecX&, VecX&) noexcept { return ActStatus::ok; }
};

/// Area frequencies (Hz) and net interchanges (MW) of the plant now: 12 values.
VecX area_signals(const power::Npcc140Plant& p) {
  const Index na = power::Npcc140Plant::kAreas;
  VecX s(2 * na);
  s.head(na) = npcc::area_frequencies_hz(p);
  s.tail(na) = p.tie_flow_mw();
  return s;
}

template <class Ctl>
MatX record(power::Npcc140Plant& plant, Ctl& ctl, int steps) {
  ctl.reset();
  MatX y(steps, 2 * power::Npcc140Plant::kAreas);
  VecX obs(plant.observation_dim()), act(plant.action_dim());
  for (int k = 0; k < steps; ++k) {
    plant.observe(obs);
    act = plant.setpoints();
    if (ctl.act(obs, act) != ActStatus::ok) act = plant.setpoints();
    (void)plant.step(act);
    if constexpr (requires { ctl.on_applied(plant.setpoints()); })
      ctl.on_applied(plant.setpoints());
    y.row(k) = area_signals(plant).transpose();
  }
  return y;
}

/// Ring-down: pulsed minus undisturbed run, from t = 1.2 s, `n` samples, scaled channels.
template <class WithCtl>
MatX ringdown(const power::Npcc140PlantConfig& cfg, double pulse_mw, int n, WithCtl with_ctl) {
  const int first = 11, steps = first + n;  // row k is t = 0.1 (k + 1)
  MatX runs[2];
  for (int pass = 0; pass < 2; ++pass) {
    power::Npcc140Plant plant(cfg);
    if (pass == 1) {
      const Index bus = eval::detail::find_bus(plant.network(), 37);
      power::dynamics::Event e;
      e.kind = power::dynamics::EventKind::load_step;
      e.index = bus;
      e.t_s = 1.0;
      e.p_mw = pulse_mw;
      plant.schedule(e);
      e.t_s = 1.1;
      e.p_mw = -pulse_mw;
      plant.schedule(e);
    }
    runs[pass] = with_ctl(plant, steps);
  }
  MatX d = (runs[1] - runs[0]).bottomRows(n);
  for (Index c = 0; c < d.cols(); ++c) {
    const double rms = d.col(c).norm() / std::sqrt(static_cast<double>(n));
    if (rms > 1e-15)
      d.col(c) /= rms;
    else
      d.col(c).setZero();
  }
  return d;
}

struct Result {
  std::string variant, case_name, controller;
  bool have_lin = false;
  npcc::LoopMode dom, least;
  bool have_dom = false, have_least = false;
  int band_modes = 0;
  double max_real = 0.0;
  bool have_ring = false;
  eval::PencilMode ring;
  double ring_residual = 0.0;
  int ring_order = 0;
  bool have_nearest = false;
  npcc::LoopMode nearest;
};

std::string cell(bool ok, double zeta, double f) {
  if (!ok) return "—";
  char b[64];
  std::snprintf(b, sizeof b, "%.4f (%.3f Hz)", zeta, f);
  return b;
}

/// The DT of the ring-downs (none with --no-dt or without a model file), and the note saying
/// which.
std::shared_ptr<const dt::Weights> load_dt(const Args& args, std::string& dt_note) {
  if (args.no_dt) {
    dt_note = "--no-dt: the DT column is skipped";
    return nullptr;
  }
  std::string path;
  try {
    path = paper::dt_model_path(args.model);
  } catch (const LoadError& e) {
    dt_note = std::string("no DT model (") + e.what() + "): the DT column is skipped";
    return nullptr;
  }
  if (!std::filesystem::exists(path)) {
    dt_note = "no DT model at " + path + ": the DT column is skipped";
    return nullptr;
  }
  dt_note = "DT model: " + path;
  return npcc::load_dt_weights(path);
}

/// Writes every mode of each linearised loop to `stem`.csv; returns the modes per loop.
std::vector<std::vector<npcc::LoopMode>> linear_modes(const std::vector<npcc::SampledLoop>& loops,
                                                      const npcc::LinearPlant& lp,
                                                      const std::string& stem) {
  std::vector<std::vector<npcc::LoopMode>> modes;
  std::ofstream ecsv(stem + ".csv");
  ecsv << "loop,real_per_s,imag_rad_s,freq_hz,damping_ratio,em_share,inter_area,area1,area2,"
          "top_state\n";
  ecsv.precision(10);
  for (const auto& l : loops) {
    modes.push_back(npcc::loop_modes(l, lp));
    for (const auto& m : modes.back())
      ecsv << l.name << "," << m.lambda.real() << "," << m.lambda.imag() << "," << m.freq_hz << ","
           << m.damping_ratio << "," << m.em_share << "," << (m.inter_area ? 1 : 0) << ","
           << lp.area_names[static_cast<std::size_t>(m.area1)] << ","
           << (m.area2 >= 0 ? lp.area_names[static_cast<std::size_t>(m.area2)] : "") << ","
           << (m.top_state >= 0 ? lp.state_names[static_cast<std::size_t>(m.top_state)] : "")
           << "\n";
  }
  return modes;
}

/// Ring-downs of open loop, PID/AGC, LQR and (with `weights`) the DT; an empty matrix for none.
std::vector<MatX> ringdowns(const Args& args, const power::Npcc140PlantConfig& cfg,
                            const power::ObservationLayout& layout, const MatX& lqr_k,
                            const MatX& lqr_ace_k, const std::vector<Index>& unit_area,
                            const std::shared_ptr<const dt::Weights>& weights) {
  const int n = args.ring_samples;
  const Index ppg = layout.p_gen, pace = layout.ace;
  std::vector<MatX> rings(7);
  rings[0] = ringdown(cfg, args.pulse_mw, n, [&](power::Npcc140Plant& p, int steps) {
    Hold h;
    return record(p, h, steps);
  });
  rings[1] = ringdown(cfg, args.pulse_mw, n, [&](power::Npcc140Plant& p, int steps) {
    npcc::ShieldSettings paper_gains;
    paper_gains.agc = control::AgcConfig::paper();
    auto c = npcc::make_fallback(p, paper_gains);
    return record(p, c, steps);
  });
  rings[2] = ringdown(cfg, args.pulse_mw, n, [&](power::Npcc140Plant& p, int steps) {
    auto c = npcc::make_fallback(p);  // the tuned, certified AGC of the variant
    return record(p, c, steps);
  });
  rings[3] = ringdown(cfg, args.pulse_mw, n, [&](power::Npcc140Plant& p, int steps) {
    control::LqrController<power::Npcc140Plant> c(
        lqr_k, control::LqrObservationMap{layout.f_coi, pace, layout.n_area, ppg},
        control::LqrLimits{p.p_min_mw(), p.p_max_mw(), p.ramp_mw_per_step()},
        p.config().control_period_s, &p);
    return record(p, c, steps);
  });
  rings[4] = ringdown(cfg, args.pulse_mw, n, [&](power::Npcc140Plant& p, int steps) {
    control::LqrAceController<power::Npcc140Plant> c(
        lqr_ace_k, unit_area, control::LqrObservationMap{layout.f_coi, pace, layout.n_area, ppg},
        control::LqrLimits{p.p_min_mw(), p.p_max_mw(), p.ramp_mw_per_step()},
        p.config().control_period_s, &p);
    return record(p, c, steps);
  });
  {
    power::Npcc140Plant probe(cfg);
    const npcc::MpcController proto(probe, npcc::make_fallback(probe).model());
    rings[5] = ringdown(cfg, args.pulse_mw, n, [&](power::Npcc140Plant& p, int steps) {
      npcc::MpcController c = proto;
      return record(p, c, steps);
    });
  }
  if (weights) {
    rings[6] = ringdown(cfg, args.pulse_mw, n, [&](power::Npcc140Plant& p, int steps) {
      const auto reward = npcc::make_reward_model(p);
      auto c = npcc::make_dt_policy(p, weights, reward);
      return record(p, c, steps);
    });
  }
  return rings;
}

constexpr const char* kControllers[7] = {
    "open loop", "AGC (paper gains)", "AGC (tuned)", "LQR", "LQR (ACE)", "MPC", "DT"};
constexpr int kLinear = 5;  ///< the controllers before the MPC have a linearised loop

/// Controller `c`'s result from its linear modes (c < kLinear) and its ring-down; CSV lines and the
/// console line.
Result controller_result(int c, const std::string& variant, const std::string& case_name,
                         const std::vector<std::vector<npcc::LoopMode>>& modes, const MatX& ring,
                         const npcc::LinearPlant& lp, bool have_dt, std::ofstream& csv) {
  const char* const* names = kControllers;
  Result r;
  r.variant = variant;
  r.case_name = case_name;
  r.controller = names[c];
  if (c < kLinear) {
    const auto s = npcc::summarise_damping(modes[static_cast<std::size_t>(c)]);
    r.have_lin = true;
    r.band_modes = s.band_modes;
    r.max_real = s.max_real;
    if (s.dominant) {
      r.dom = *s.dominant;
      r.have_dom = true;
    }
    if (s.least_damped) {
      r.least = *s.least_damped;
      r.have_least = true;
    }
  }
  if (ring.size() > 0) {
    const auto fit = eval::matrix_pencil(ring, 0.1);
    if (const auto* d = fit.dominant(0.1, 2.5)) {
      r.have_ring = true;
      r.ring = *d;
      r.ring_residual = fit.relative_residual;
      r.ring_order = fit.order;
      if (c < kLinear) {
        double best = 1e300;
        for (const auto& m : modes[static_cast<std::size_t>(c)]) {
          const double dist = std::abs(m.lambda - d->lambda);
          if (dist < best) {
            best = dist;
            r.nearest = m;
            r.have_nearest = true;
          }
        }
      }
    }
  }
  auto area_pair = [&](const npcc::LoopMode& m) {
    return lp.area_names[static_cast<std::size_t>(m.area1)] + "-" +
           (m.area2 >= 0 ? lp.area_names[static_cast<std::size_t>(m.area2)] : std::string());
  };
  auto line = [&](const char* method, double f, double z, std::complex<double> lam,
                  const std::string& areas, int order, double resid) {
    csv << variant << "," << case_name << "," << names[c] << "," << method << "," << f << "," << z
        << "," << lam.real() << "," << lam.imag() << "," << areas << "," << r.band_modes << ","
        << r.max_real << "," << order << "," << resid << "\n";
  };
  if (r.have_dom)
    line("linear-dominant-inter-area", r.dom.freq_hz, r.dom.damping_ratio, r.dom.lambda,
         area_pair(r.dom), 0, 0);
  if (r.have_least)
    line("linear-least-damped", r.least.freq_hz, r.least.damping_ratio, r.least.lambda,
         area_pair(r.least), 0, 0);
  if (r.have_ring)
    line("ringdown-dominant", r.ring.freq_hz, r.ring.damping_ratio, r.ring.lambda, "", r.ring_order,
         r.ring_residual);
  if (r.have_nearest)
    line("linear-nearest-to-ringdown", r.nearest.freq_hz, r.nearest.damping_ratio, r.nearest.lambda,
         area_pair(r.nearest), 0, 0);
  std::printf("  %-17s", names[c]);
  if (r.have_lin)
    std::printf(" lin: dominant inter-area %s [%s], least damped %s; max Re %.2e |",
                cell(r.have_dom, r.dom.damping_ratio, r.dom.freq_hz).c_str(),
                r.have_dom ? area_pair(r.dom).c_str() : "",
                cell(r.have_least, r.least.damping_ratio, r.least.freq_hz).c_str(), r.max_real);
  if (r.have_ring)
    std::printf(" ring-down %s (order %d, resid %.1e)",
                cell(true, r.ring.damping_ratio, r.ring.freq_hz).c_str(), r.ring_order,
                r.ring_residual);
  if (r.have_nearest)
    std::printf(", nearest linear %s",
                cell(true, r.nearest.damping_ratio, r.nearest.freq_hz).c_str());
  if (c == kLinear + 1 && !have_dt) std::printf(" skipped (no model)");  // the DT
  std::printf("\n");
  return r;
}

/// PNG of the band modes of the three linearised loops (`stem`.csv), when gnuplot is there.
void plot_modes(const std::string& stem, const std::string& variant, const std::string& case_name) {
  if (std::system("command -v gnuplot > /dev/null 2>&1") != 0) return;
  const std::string gp = stem + ".gp", png = stem + ".png";
  std::ofstream g(gp);
  g << "set terminal pngcairo size 1100,800\nset output '" << png << "'\n"
    << "set datafile separator ','\nset title 'NPCC sampled closed loop, " << variant << ", "
    << case_name << ": modes 0.1-2.5 Hz'\nset xlabel 'Re {/Symbol l} (1/s)'\n"
    << "set ylabel 'Im {/Symbol l} (rad/s)'\nset grid\nset xrange [-3:0.5]\nset yrange "
       "[0:16.5]\n"
    << "set key top left\n"
    << "band(f) = (f >= 0.1 && f <= 2.5)\n"
    << "plot '" << stem << ".csv' using ((strcol(1) eq 'open loop' && band($4)) ? $2 : 1/0):3 "
    << "with points pt 6 ps 1.6 title 'open loop', "
    << "'' using ((strcol(1) eq 'PID/AGC' && band($4)) ? $2 : 1/0):3 with points pt 2 ps "
       "1.3 "
    << "title 'AGC (paper gains)', '' using ((strcol(1) eq 'AGC' && band($4)) ? $2 : 1/0):3 "
    << "with points pt 8 ps 1.2 title 'AGC (tuned)', '' using ((strcol(1) eq 'LQR' && band($4)) ? "
       "$2 : 1/0):3 with "
       "points "
    << "pt 4 ps 1.1 title 'LQR', "
    << "for [z in '0.05 0.1'] (x<0 ? -x*sqrt(1-z**2)/z : 1/0) with lines dt 2 lc 'gray' "
       "notitle\n";
  g.close();
  if (std::system(("gnuplot '" + gp + "' 2>/dev/null").c_str()) == 0)
    std::printf("  wrote %s\n", png.c_str());
  else
    std::printf("  gnuplot failed; no PNG\n");
}

/// One variant and operating point: linearised loops, ring-downs, one Result per controller.
void study_case(const Args& args, const std::shared_ptr<const dt::Weights>& weights, bool physical,
                double low, std::ofstream& csv, std::vector<Result>& results) {
  const std::string variant = physical ? "physical-inertia" : "as-given";
  const std::string case_name = low > 0 ? "low-inertia-30" : "base";
  power::Npcc140PlantConfig cfg;
  cfg.physical_equivalents = physical;
  cfg.low_inertia_level = low;
  power::Npcc140Plant probe(cfg);
  const auto layout = power::observation_layout(probe.network());
  std::printf("\n== %s, %s: H_sys %.2f s (all), %.2f s (GENROU), %ld states\n", variant.c_str(),
              case_name.c_str(), probe.inertia_after().h_sys_all_s,
              probe.inertia_after().h_sys_genrou_s, static_cast<long>(probe.dae().n_states()));
  const npcc::LinearPlant lp = npcc::linearise_plant(probe);
  const npcc::SampledPlant sp = npcc::sample_plant(lp, probe.config().control_period_s);
  npcc::ShieldSettings paper_gains;
  paper_gains.agc = control::AgcConfig::paper();
  const auto pid_model = npcc::make_fallback(probe, paper_gains).model();
  const auto tuned_model = npcc::make_fallback(probe).model();  // certified: cycle 1, dt 0.1 s
  const auto lqr_model = control::make_lqr_plant_model(control::lqr_params_from_plant(probe));
  control::CareOptions care;
  care.accept_residual = 1e-4;  // stiff data: see tests/unit/control/test_lqr.cpp
  const auto lqr = control::lqr(lqr_model.a, lqr_model.b, lqr_model.q, lqr_model.r, care);
  const auto lqr_ace_params = control::lqr_ace_params_from_plant(probe);
  const auto lqr_ace = control::lqr_ace(control::make_lqr_ace_model(lqr_ace_params), care);
  const std::vector<npcc::SampledLoop> loops = {
      npcc::open_loop(sp), npcc::pid_loop(lp, sp, pid_model), npcc::agc_loop(lp, sp, tuned_model),
      npcc::lqr_loop(lp, sp, lqr.k), npcc::lqr_ace_loop(lp, sp, lqr_ace.k)};
  const std::string stem = args.out + "/eig_" + variant + "_" + case_name;
  const auto modes = linear_modes(loops, lp, stem);
  const auto rings =
      ringdowns(args, cfg, layout, lqr.k, lqr_ace.k, lqr_ace_params.unit_area, weights);
  for (int c = 0; c < 7; ++c)
    results.push_back(controller_result(c, variant, case_name, modes,
                                        rings[static_cast<std::size_t>(c)], lp, weights != nullptr,
                                        csv));
  plot_modes(stem, variant, case_name);
}

/// The Markdown table of one variant.
std::string variant_table(const Args& args, const std::string& variant,
                          const std::vector<Result>& results) {
  std::string md = "\n## " + variant +
                   " data\n\n"
                   "Cells: damping ratio ζ (frequency). Linear = sampled closed-loop eigenvalues "
                   "(dt = "
                   "0.1 s); "
                   "ring-down = most energetic 0.1-2.5 Hz mode of the matrix-pencil fit after a " +
                   std::to_string(static_cast<int>(args.pulse_mw)) +
                   " MW, 0.1 s load pulse at bus 37.\n\n"
                   "| Controller | Base: dominant inter-area (linear) | Base: least damped "
                   "(linear) | "
                   "Base: ring-down "
                   "| 30 % low H: dominant inter-area (linear) | 30 % low H: least damped "
                   "(linear) | 30 % "
                   "low H: ring-down |\n"
                   "|---|---|---|---|---|---|---|\n";
  for (const char* ctl : kControllers) {
    md += std::string("| ") + ctl;
    for (const char* cs : {"base", "low-inertia-30"}) {
      const Result* r = nullptr;
      for (const auto& x : results)
        if (x.variant == variant && x.case_name == cs && x.controller == ctl) r = &x;
      if (!r) {
        md += " | — | — | —";
        continue;
      }
      md += " | " + cell(r->have_dom, r->dom.damping_ratio, r->dom.freq_hz) + " | " +
            cell(r->have_least, r->least.damping_ratio, r->least.freq_hz) + " | " +
            cell(r->have_ring, r->ring.damping_ratio, r->ring.freq_hz);
    }
    md += " |\n";
  }
  return md;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  paper::Cli cli("damping_table", kAbout);
  cli.out(args.out)
      .quick(args.quick, "data-as-given variant only, 12 s ring-downs")
      .model(args.model)
      .flag("--no-dt", args.no_dt, "skip the DT")
      .option("--pulse-mw", args.pulse_mw, "P", "ring-down load pulse at bus 37, MW for 0.1 s");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  if (args.quick) args.ring_samples = 120;
  try {
    std::filesystem::create_directories(args.out);
    std::string dt_note;
    const auto weights = load_dt(args, dt_note);
    std::printf("%s\n", dt_note.c_str());
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<Result> results;
    std::ofstream csv(args.out + "/damping_table.csv");
    csv << "variant,case,controller,method,freq_hz,damping_ratio,real_per_s,imag_rad_s,areas,"
           "band_modes,max_real_per_s,fit_order,fit_residual\n";
    csv.precision(8);
    std::string md =
        "# Closed-loop small-signal damping (docs/evaluation.md#damping)\n\n" + dt_note + "\n";
    std::vector<bool> variants = {false, true};
    if (args.quick) variants = {false};
    for (const bool physical : variants) {
      const std::string variant = physical ? "physical-inertia" : "as-given";
      for (const double low : {0.0, 0.30}) {
        study_case(args, weights, physical, low, csv, results);
        const double el =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::fprintf(stderr, "  [%s %s done, %.0f s elapsed]\n", variant.c_str(),
                     low > 0 ? "low-inertia-30" : "base", el);
      }
      md += variant_table(args, variant, results);
    }
    std::ofstream(args.out + "/damping_table.md") << md;
    std::printf("\n%s\nwrote %s/{damping_table.md, damping_table.csv, eig_*.csv, eig_*.png}\n",
                md.c_str(), args.out.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "damping_table: %s\n", e.what());
    return 1;
  }
  return 0;
}
