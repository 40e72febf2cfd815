// SPDX-License-Identifier: MIT
// paper/dt_moves (docs/dt.md#fourth-measurement-the-shipped-residual-dt): how far a controller
// moves the dispatch from one step to the next, alone and under the default shield, and how
// large the proposals the shield refuses are. The CVU's materiality test bounds what one step
// may do to an element already outside its normal band, so a policy whose proposals jump by
// tens of MW per step is refused where the tuned AGC's sub-MW steps pass.
//
// For each of the first --episodes protocol episodes (seed 31415, 30 % low inertia) it runs the
// tuned AGC under the shield, the DT (--model; default the shipped residual DT) alone and the DT
// under the shield, and prints the distribution of |proposal - last applied action|_1 (MW) per
// step: all steps, the accepted ones and the refused ones.
//
//   dt_moves [--model FILE] [--episodes N] [--physical] [--residual-step MW]
#include <algorithm>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

#include "cli.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/eval/statistics.hpp"
#include "gridshield/npcc/dt_policy.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "paper_common.hpp"

using namespace gridshield;

namespace {

/// Per-step moves (MW, 1-norm against the last applied action), split by the shield's verdict.
struct Moves {
  std::vector<double> all, accepted, refused;
};

double quantile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return eval::quantile_sorted(std::span<const double>(v), p);
}

void print(const char* name, const Moves& m) {
  std::printf("| %s | %zu | %.2f | %.2f | %.2f | %zu | %.2f | %.2f |\n", name, m.all.size(),
              quantile(m.all, 0.5), quantile(m.all, 0.9), quantile(m.all, 0.99), m.refused.size(),
              quantile(m.refused, 0.5), quantile(m.accepted, 0.5));
}

/// `make_policy(plant, reward)` under the default shield on `ep`; the certified CVU refreshed
/// between steps as in paper/results_table.
template <class MakePolicy>
void shielded(const power::Npcc140PlantConfig& cfg, const eval::EpisodeSpec& ep,
              MakePolicy&& make_policy, Moves& m) {
  power::Npcc140Plant plant(cfg);
  const auto reward = npcc::make_reward_model(plant);
  npcc::ShieldSettings ss;
  auto shield = npcc::make_shield(plant, make_policy(plant, reward), ss);
  npcc::ShieldRefresher refresher(plant, ss);
  VecX last = plant.setpoints();
  eval::run_episode(plant, shield, ep, 0.1, [&](const power::Npcc140Plant& p) {
    const auto& r = shield.record();
    const double move = (r.proposal - last).cwiseAbs().sum();
    m.all.push_back(move);
    (r.actor == Actor::fallback ? m.refused : m.accepted).push_back(move);
    last = r.final_action;
    refresher.maybe_refresh(shield, p);
  });
}

/// Forwards to a controller and records each proposal's move against the previous proposal
/// (alone, every proposal is what acts).
template <class C>
struct MoveRecorder {
  C& inner;
  Moves& m;
  VecX last;
  void reset() noexcept { inner.reset(); }
  ActStatus act(const VecX& obs, VecX& out) noexcept {
    const ActStatus st = inner.act(obs, out);
    if (st != ActStatus::ok) return st;
    const double move = (out - last).cwiseAbs().sum();
    m.all.push_back(move);
    m.accepted.push_back(move);
    last = out;
    return st;
  }
};

/// The DT alone on `ep` (the same episode loop as the shielded runs, eval::run_episode).
void alone(const power::Npcc140PlantConfig& cfg, const eval::EpisodeSpec& ep,
           const std::shared_ptr<const dt::Weights>& w, const npcc::DtSettings& ds, Moves& m) {
  power::Npcc140Plant plant(cfg);
  const auto reward = npcc::make_reward_model(plant);
  auto dtc = npcc::make_dt_controller(plant, w, reward, ds);
  MoveRecorder<decltype(dtc)> rec{dtc, m, plant.setpoints()};
  eval::run_episode(plant, rec, ep, 0.1);
}

}  // namespace

int main(int argc, char** argv) {
  std::string model;
  int episodes = 4;
  bool physical = false;
  npcc::DtSettings ds;
  paper::Cli cli("dt_moves",
                 "  per-step dispatch moves of the tuned AGC and a DT, alone and under the\n"
                 "  default shield (docs/dt.md#fourth-measurement-the-shipped-residual-dt)");
  cli.option("--model", model, "FILE", "DT checkpoint of any formulation")
      .option("--episodes", episodes, "N", "first N protocol episodes", 1, 22)
      .physical(physical)
      .option("--residual-step", ds.residual_step_mw, "MW",
              "npcc::DtSettings::residual_step_mw of an area-residual DT (default no limit)");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  try {
    model = paper::dt_model_path(model, "residual");
    const auto w = npcc::load_dt_weights(model);
    power::Npcc140PlantConfig cfg;
    cfg.low_inertia_level = 0.3;
    cfg.physical_equivalents = physical;
    const auto eps = eval::make_protocol(power::Npcc140Plant(cfg).network());
    Moves agc, dt_alone, dt_shield;
    for (int k = 0; k < episodes; ++k) {
      const auto& ep = eps[static_cast<std::size_t>(k)];
      shielded(
          cfg, ep,
          [](const power::Npcc140Plant& p, const data::RewardModel&) {
            return npcc::make_fallback(p);
          },
          agc);
      alone(cfg, ep, w, ds, dt_alone);
      shielded(
          cfg, ep,
          [&w, &ds](const power::Npcc140Plant& p, const data::RewardModel& reward) {
            return npcc::make_dt_controller(p, w, reward, ds);
          },
          dt_shield);
    }
    std::printf("DT model: %s; %d protocol episodes, %s, 30 %% low inertia\n\n", model.c_str(),
                episodes, physical ? "physical inertia" : "as given");
    std::printf(
        "| controller | steps | move p50 MW | p90 | p99 | refused | refused p50 | accepted p50 "
        "|\n|---|---|---|---|---|---|---|---|\n");
    print("AGC (tuned) + shield", agc);
    print("DT alone", dt_alone);
    print("DT + shield", dt_shield);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dt_moves: %s\n", e.what());
    return 1;
  }
  return 0;
}
