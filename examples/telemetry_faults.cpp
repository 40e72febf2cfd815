// SPDX-License-Identifier: MIT
// Sweeps each telemetry fault over the evaluation protocol of docs/evaluation.md#protocol on the
// NPCC plant: ACE integral, frequency nadir and intervention rate, with and without the telemetry
// guard.
//
// Controllers (modes):
//  - "pid": the PID/AGC proposes on the faulted measurements as they come (the shield only
//    intercepts non-finite observations by holding the last dispatch);
//  - "guarded": adds the telemetry::GuardVerifier stage and the telemetry::HoldingFallback
//    (hold the dispatch for up to hold_steps faulty steps, then PID on the sanitised
//    observation);
//  - "dt": the Decision Transformer (--model, default the shipped models/dt/delta model)
//    behind the default NPCC shield (CVU + swing twin, PID/AGC fallback; npcc/shield_loop.hpp);
//  - "dt_guarded": the same with the guard stage first and the holding fallback.
// The DT modes run when a model is given or shipped. Metrics are scored on the true
// measurements (FaultyPlant::true_observation), not on what the controller saw.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include <filesystem>
#include <memory>

#include "gridshield/control/pid_agc.hpp"
#include "gridshield/dt/probe.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/io/model_search.hpp"
#include "gridshield/npcc/dt_policy.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/shield/shielded_controller.hpp"
#include "gridshield/telemetry/faulty_plant.hpp"
#include "gridshield/telemetry/holding_fallback.hpp"
#include "gridshield/telemetry/observation_guard.hpp"

using namespace gridshield;
using power::Npcc140Plant;

namespace {

constexpr Index kF = Npcc140Plant::kLayout.f_coi;  // f_coi channel (280)
constexpr Index kAce = Npcc140Plant::kLayout.ace;  // ACE channels (702..707)
const telemetry::ChannelRange kAceRange{kAce, Npcc140Plant::kLayout.n_area};

struct Options {
  int episodes = 22;  // 20 random + 2 stress (docs/evaluation.md#protocol)
  int steps = 400;
  std::string out = "telemetry_faults.csv";
  std::string only;  // run one fault only
  bool physical = false;
  Index hold_steps = 10;
  Index frozen_steps = 5;
  std::string model;  // DT weights; empty = the shipped delta model if present
  bool no_dt = false;
  bool quick = false;
};

/// The shipped delta model (io::find_models: beside the program, the install prefix,
/// $GRIDSHIELD_MODELS), or the search's message when there is none.
std::string shipped_dt_model() {
  try {
    return gridshield::io::find_models("dt/delta/model.safetensors").string();
  } catch (const gridshield::LoadError& e) {
    return e.what();
  }
}

void usage() {
  std::cout << "usage: telemetry_faults [--episodes N] [--steps S] [--fault NAME] [--physical]\n"
               "                        [--hold-steps M] [--frozen-steps N] [--out FILE.csv]\n"
               "                        [--model PATH | --no-dt] [--quick]\n"
               "Sweeps telemetry faults (none, delay, noise, dropout, stale_ace, stale_feed,\n"
               "nan_ace) over docs/evaluation.md#protocol (seed 31415) on the NPCC plant with a\n"
               "PID/AGC "
               "controller, unguarded ('pid') and with the telemetry guard + hold ('guarded'),\n"
               "and with the shielded Decision Transformer ('dt': CVU + swing twin + PID/AGC\n"
               "fallback; 'dt_guarded': guard stage and holding fallback added). The DT is\n"
               "--model PATH, default "
            << shipped_dt_model()
            << "\n"
               "(DT modes skipped when that file is absent, or with --no-dt). The model is\n"
               "refused at load if its outputs are non-finite on the dt::probe_outputs windows.\n"
               "--quick: 2 episodes x 100 steps (a smoke run). Writes one CSV row per fault,\n"
               "mode and episode; prints mean +- std.\n";
}

struct EpisodeResult {
  double ace_integral_mws = 0, nadir_hz = 0, intervention = 0;
  int not_converged = 0;
};

// One episode of one controller on one faulted plant.
// After each branch trip of the episode (times in `trips_s`), `on_trip()` is called once the
// plant has passed it (the DT modes recompute the CVU's sensitivities there).
template <class Shield, class FP, class OnTrip>
EpisodeResult run_episode(FP& plant, Shield& shield, int steps, const std::vector<double>& trips_s,
                          OnTrip on_trip) {
  EpisodeResult r;
  r.nadir_hz = plant.true_observation()[kF];
  VecX obs(plant.observation_dim()), act(plant.action_dim());
  std::size_t next_trip = 0;
  for (int k = 0; k < steps; ++k) {
    plant.observe(obs);
    (void)shield.step(obs, act);
    const StepStatus st = plant.step(act);
    if (st == StepStatus::not_converged || st == StepStatus::failed) ++r.not_converged;
    if (next_trip < trips_s.size() && plant.inner().time_s() >= trips_s[next_trip] - 1e-9) {
      on_trip();
      ++next_trip;
    }
    const VecX& truth = plant.true_observation();
    for (Index a = 0; a < 6; ++a) r.ace_integral_mws += std::abs(truth[kAce + a]) * 0.1;
    r.nadir_hz = std::min(r.nadir_hz, truth[kF]);
  }
  r.intervention = shield.intervention_rate();
  return r;
}

struct Row {
  std::string fault, mode;
  std::vector<EpisodeResult> eps;
};

void summarise(const Row& row) {
  auto stat = [&](auto get) {
    double m = 0, s = 0;
    for (const auto& e : row.eps) m += get(e);
    m /= static_cast<double>(row.eps.size());
    for (const auto& e : row.eps) s += (get(e) - m) * (get(e) - m);
    s = row.eps.size() > 1 ? std::sqrt(s / static_cast<double>(row.eps.size() - 1)) : 0.0;
    return std::pair{m, s};
  };
  const auto ace = stat([](const EpisodeResult& e) { return e.ace_integral_mws; });
  const auto nad = stat([](const EpisodeResult& e) { return e.nadir_hz; });
  const auto itv = stat([](const EpisodeResult& e) { return e.intervention; });
  int nc = 0;
  for (const auto& e : row.eps) nc += e.not_converged;
  std::printf(
      "%-11s %-10s ACE integral %11.1f +- %9.1f MW.s   nadir %9.5f +- %7.5f Hz   "
      "intervention %6.3f +- %5.3f   not_converged %d\n",
      row.fault.c_str(), row.mode.c_str(), ace.first, ace.second, nad.first, nad.second, itv.first,
      itv.second, nc);
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "missing value after " << a << "\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      usage();
      return 0;
    } else if (a == "--episodes")
      o.episodes = std::stoi(next());
    else if (a == "--steps")
      o.steps = std::stoi(next());
    else if (a == "--fault")
      o.only = next();
    else if (a == "--physical")
      o.physical = true;
    else if (a == "--hold-steps")
      o.hold_steps = std::stol(next());
    else if (a == "--frozen-steps")
      o.frozen_steps = std::stol(next());
    else if (a == "--out")
      o.out = next();
    else if (a == "--model")
      o.model = next();
    else if (a == "--no-dt")
      o.no_dt = true;
    else if (a == "--quick")
      o.quick = true;
    else {
      std::cerr << "unknown option " << a << "\n";
      usage();
      return 2;
    }
  }
  if (o.quick) {
    o.episodes = std::min(o.episodes, 2);
    o.steps = std::min(o.steps, 100);
  }
  try {
    // The DT: an explicit --model must load; the shipped default is optional.
    std::shared_ptr<const dt::Weights> weights;
    if (!o.no_dt) {
      const bool given = !o.model.empty();
      const std::string path = given ? o.model : shipped_dt_model();
      if (given || std::filesystem::exists(path)) {
        weights = npcc::load_dt_weights(path);
        const auto rep = dt::probe_outputs(*weights, path);
        std::printf(
            "telemetry_faults: DT %s (K = %ld, %ld layers, d_model %ld); load probe: %ld "
            "windows finite, max |action| %.3g MW\n",
            path.c_str(), static_cast<long>(weights->config().context),
            static_cast<long>(weights->config().n_layer),
            static_cast<long>(weights->config().d_model), static_cast<long>(rep.windows),
            rep.max_abs_output);
      } else {
        std::printf("telemetry_faults: no DT model at %s, DT modes skipped\n", path.c_str());
      }
    }
    power::Npcc140PlantConfig cfg;
    cfg.physical_equivalents = o.physical;
    const Npcc140Plant probe(cfg);
    eval::ProtocolConfig pc;
    pc.steps = o.steps;
    auto protocol = eval::make_protocol(probe.network(), pc);
    if (o.episodes < static_cast<int>(protocol.size()))
      protocol.resize(static_cast<std::size_t>(o.episodes));
    std::printf("telemetry_faults: %zu episodes x %d steps, %s equivalents, hold %ld, frozen %ld\n",
                protocol.size(), o.steps, o.physical ? "physical" : "stiff (as in the data)",
                static_cast<long>(o.hold_steps), static_cast<long>(o.frozen_steps));

    telemetry::HoldingConfig hold;
    hold.hold_steps = o.hold_steps;
    hold.guard.frozen_steps = o.frozen_steps;
    // Watch the channels the AGC acts on (ACE) for a hung feed: one frozen ACE is enough.
    hold.guard.stale_channels = kAceRange;
    hold.guard.rule = telemetry::StaleRule::any_channel;

    std::ofstream csv(o.out);
    csv << "fault,mode,episode,ace_integral_mws,nadir_hz,intervention_rate,not_converged\n";
    std::vector<Row> rows;
    const auto t0 = std::chrono::steady_clock::now();

    // Runs every episode for one fault set (a factory, so every episode starts fresh).
    auto sweep = [&](const std::string& name, auto make_faults) {
      if (!o.only.empty() && o.only != name) return;
      std::vector<std::string> modes{"pid", "guarded"};
      if (weights) modes.insert(modes.end(), {"dt", "dt_guarded"});
      for (const std::string& mode : modes) {
        Row row{name, mode, {}};
        for (std::size_t e = 0; e < protocol.size(); ++e) {
          Npcc140Plant inner(cfg);
          std::vector<double> trips_s;
          for (const auto& ev : protocol[e].events) {
            inner.schedule(ev);
            if (ev.kind == power::dynamics::EventKind::branch_trip) trips_s.push_back(ev.t_s);
          }
          std::sort(trips_s.begin(), trips_s.end());
          auto plant = std::apply(
              [&](auto... faults) { return telemetry::make_faulty(inner, std::move(faults)...); },
              make_faults());
          using FP = decltype(plant);
          control::PidAgc pid(control::pid_agc_model_from_plant(inner));
          EpisodeResult r;
          const auto no_refresh = [] {};
          // The CVU stage (index I of the verifier chain) after a trip: sensitivities at the
          // post-trip operating point (as npcc::refresh_cvu); kept if they cannot be formed.
          auto refresh = [&]<std::size_t I>(auto& shield) {
            try {
              const power::PtdfData p = npcc::ptdf_at_operating_point(inner);
              VecX rating(static_cast<Index>(inner.network().branches.size()));
              for (std::size_t k = 0; k < inner.network().branches.size(); ++k) {
                const double rt = inner.network().branches[k].rating_mw;
                rating[static_cast<Index>(k)] = rt > 0 ? rt : 1e12;
              }
              shield.template verifier<I>().refresh_sensitivities(p.ha_ac, p.dv_dp_gen, rating);
            } catch (const Error&) {
            }
          };
          if (mode == "pid") {
            ShieldedController<FP, control::PidAgc, control::PidAgc> shield(plant, pid, pid);
            shield.set_last_applied(inner.setpoints());
            r = run_episode(plant, shield, protocol[e].steps, trips_s, no_refresh);
          } else if (mode == "guarded") {
            telemetry::HoldingFallback<FP, control::PidAgc> fb(pid, plant.observation_dim(),
                                                               plant.action_dim(), hold);
            ShieldedController<FP, control::PidAgc, telemetry::HoldingFallback<FP, control::PidAgc>,
                               telemetry::GuardVerifier<FP>>
                shield(plant, pid, std::move(fb),
                       telemetry::GuardVerifier<FP>(plant.observation_dim(), hold.guard));
            shield.set_last_applied(inner.setpoints());
            r = run_episode(plant, shield, protocol[e].steps, trips_s, no_refresh);
          } else {
            // The reward model must outlive the policy (the prompt falls by it each step).
            const data::RewardModel reward = npcc::make_reward_model(inner);
            dt::DtPolicy policy = npcc::make_dt_policy(inner, weights, reward, npcc::DtSettings{});
            const npcc::ShieldSettings ss;
            control::PidAgc dt_pid = npcc::make_fallback(inner, ss);
            if (mode == "dt") {
              ShieldedController<FP, dt::DtPolicy, control::PidAgc, verify::Cvu, verify::SwingTwin>
                  shield(plant, std::move(policy), std::move(dt_pid),
                         npcc::make_cvu(inner, ss.cvu_margin_mw), npcc::make_twin(inner));
              shield.set_last_applied(inner.setpoints());
              r = run_episode(plant, shield, protocol[e].steps, trips_s,
                              [&] { refresh.template operator()<0>(shield); });
            } else {
              using Fb = telemetry::HoldingFallback<FP, control::PidAgc>;
              Fb fb(std::move(dt_pid), plant.observation_dim(), plant.action_dim(), hold);
              ShieldedController<FP, dt::DtPolicy, Fb, telemetry::GuardVerifier<FP>, verify::Cvu,
                                 verify::SwingTwin>
                  shield(plant, std::move(policy), std::move(fb),
                         telemetry::GuardVerifier<FP>(plant.observation_dim(), hold.guard),
                         npcc::make_cvu(inner, ss.cvu_margin_mw), npcc::make_twin(inner));
              shield.set_last_applied(inner.setpoints());
              r = run_episode(plant, shield, protocol[e].steps, trips_s,
                              [&] { refresh.template operator()<1>(shield); });
            }
          }
          csv << name << ',' << mode << ',' << protocol[e].name << ',' << r.ace_integral_mws << ','
              << r.nadir_hz << ',' << r.intervention << ',' << r.not_converged << '\n';
          row.eps.push_back(r);
          const double el =
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          std::fprintf(stderr, "\r  %-11s %-10s episode %2zu/%zu  (%.0f s)", name.c_str(),
                       mode.c_str(), e + 1, protocol.size(), el);
        }
        std::fprintf(stderr, "\n");
        rows.push_back(row);
      }
    };
    const Index n = Npcc140Plant::kObservationDim;
    sweep("none", [] { return std::tuple<>{}; });
    sweep("delay", [] { return std::tuple{telemetry::Delay(5)}; });  // 0.5 s, every channel
    sweep("noise", [] { return std::tuple{telemetry::GaussianNoise(10.0, 7, kAceRange)}; });
    sweep("dropout", [] { return std::tuple{telemetry::Dropout(0.2, 11)}; });  // 20 %, hold last
    sweep("stale_ace", [] { return std::tuple{telemetry::Stale(50, 50, kAceRange)}; });  // 5-10 s
    sweep("stale_feed", [n] {
      (void)n;
      return std::tuple{telemetry::Stale(100, 20)};
    });  // 10-12 s
    sweep("nan_ace", [] { return std::tuple{telemetry::NanBurst(30, 10, 100, kAceRange)}; });

    std::printf("\nfault       mode       (mean +- std over %zu episodes)\n", protocol.size());
    for (const auto& r : rows) summarise(r);
    std::printf("wrote %s\n", o.out.c_str());
  } catch (const Error& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
  return 0;
}
