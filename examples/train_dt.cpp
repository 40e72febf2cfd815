// gridshield: needs-hdf5
// SPDX-License-Identifier: MIT
// train_dt: trains the Decision Transformer (docs/dt.md#training) on an offline dataset
// (docs/dataset.md).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gridshield/dt/config.hpp"
#include "gridshield/dt/train/dataset.hpp"
#include "gridshield/dt/train/evaluate.hpp"
#include "gridshield/dt/train/fit.hpp"
#include "gridshield/dt/train/formulation.hpp"
#include "gridshield/dt/train/trainer.hpp"
#include "gridshield/dt/train/weights_adapter.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/eval/metrics.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/io/hdf5_dataset.hpp"
#include "gridshield/npcc/case.hpp"
#include "gridshield/npcc/dt_policy.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/power/observation_layout.hpp"

namespace dtt = gridshield::dt::train;
namespace fs = std::filesystem;

namespace {

const char* kUsage =
    R"(train_dt: train the Decision Transformer (docs/dt.md#training) on an offline dataset.

usage: train_dt --data FILE --out DIR [options]
       train_dt --data FILE --evaluate-only MODEL [--out DIR] [--seed S --val-max N ...]

  --data FILE         D4RL-layout dataset: .h5/.hdf5 (HDF5) or .safetensors with the same keys
                      (observations [N,S], actions [N,A], rewards [N], terminals [N], timeouts [N])
  --out DIR           output folder: model.safetensors (best validation loss), loss_curve.csv,
                      steps.csv, loss_curve.png (gnuplot), model_card.json
  --epochs N          maximum epochs (default 50; early stopping usually ends sooner)
  --patience N        early-stopping patience in epochs (default 5)
  --batch B           windows per step (default 64)
  --threads N         worker threads splitting each batch (default 2)
  --gemm K            matrix kernel of the Linear layers: eigen (default: Eigen's GEMM, with
                      which the shipped checkpoints were trained) or avx512 (the register-tile
                      kernel, faster; Eigen's where the build has no AVX-512F; the two differ by
                      summation order; docs/dt.md#training-kernels)
  --seed S            seed of the split, window order, initial weights and dropout (default 0)
  --fraction F        share of the training windows used, 0 < F <= 1 (default 1)
  --max-steps N       cap on steps per epoch (default 0 = full pass)
  --val-max N         validation windows per epoch (default 8192; 0 = all)
  --lr X              AdamW learning rate (default 3e-4)
  --weight-decay X    AdamW decoupled weight decay on Linear weights (default 0.01)
  --dropout X         dropout probability (default 0.1)
  --lambda-ramp X     ramp penalty weight on mean(pred_delta^2) (default 0.01; 0 with
                      --action-mode absolute)
  --lambda-churn X    churn penalty weight on the mean squared change of the prediction
                      between adjacent tokens of a window (default 0 = off; docs/dt.md#churn)
  --churn-of W        prediction (default: the change of the prediction) or error (the change
                      of the prediction's error: the data's own changes are not penalised)
  --action-mode M     delta (default: normalised setpoint changes) or absolute (normalised
                      setpoints, the safety-stack variant of docs/evaluation.md#safety-stack)
  --rtg-quantile Q    quantile of |episode return| used as rtg_scale (default 0.5, the median)
  --keep-terminal     also train on episodes that ended terminal (solver failure); by default
                      they are left out of the training split and the normalisation
  --max-minutes X     wall-clock budget; the epoch running when it ends is validated and the
                      best checkpoint kept (default 0 = none)
  --grad-clip X       global gradient-norm clip (default 0.25; 0 = off)
  --warmup N          linear learning-rate warm-up steps (default 0)
  --layers N --heads N --d-model N --context K --max-timestep N
                      architecture (default 6, 8, 256, 32, 4096: the paper size)
  --activation A      gelu_tanh (default) or gelu_erf
  --no-action-tanh    linear action head
  --init FILE         start from this checkpoint instead of a random initialisation
  --evaluate-only M   train nothing: evaluate checkpoint M (its own normalisation) and the
                      baselines on the validation windows training with the same --data,
                      --seed, --val-max, --fraction and --keep-terminal validates on, and on
                      the test windows; writes DIR/evaluation.json when --out is given
  --event-mw X        event-window threshold: some unit's setpoint changes by more than X MW
                      between two steps of the window (default 5)

Formulation (docs/dt.md#formulation; every choice is recorded in the model's config):
  --action-space S    units (default: one token value per unit) or area_residual (one MW
                      correction per area on top of the tuned AGC; needs the dataset's
                      reference_actions, or --reference-agc; implies --action-mode absolute with
                      action_mean 0)
  --state-features F  full (default: the 708-value observation) or compact (the 44 features of
                      docs/dt.md#compact-features)
  --integral-tau S    leak time constant of the compact features' ACE integral (default 30 s)
  --reference-agc     when the dataset has no reference_actions: compute them here by running
                      the tuned AGC of the --low-inertia level in shadow over each episode's
                      observations, told every applied action (an approximation of what
                      gen_dataset records: one AGC per plant variant for every episode's
                      randomised plant; the episode's variant where the data record it,
                      infos/physical_equivalents, else the data as given)
  --low-inertia L     inertia level of --reference-agc, --residual-mode level and the
                      closed-loop runs (default 0.30, gen_dataset's default)
  --residual-mode M   increment (default: the shadow AGC is told every applied action, the
                      residual corrects its increment) or level (docs/dt.md#level-residual: the
                      shadow AGC runs free, targets = applied - the free AGC's output, computed
                      here by replaying the tuned AGC of the --low-inertia level and the
                      episode's plant variant on each episode's observations; the dataset's
                      reference_actions are not used)
  --action-scaling M  max (default: 1.1 x the largest |target|) or quantile
  --scale-quantile Q  quantile of |target| used by --action-scaling quantile (default 0.99)
  --loss L            mse (default) or huber; --huber-delta X (default 1, normalised units)
  --lr-schedule S     constant (default) or cosine (to --lr-min-ratio x lr, default 0.1, over
                      the run's epochs x steps per epoch after the warm-up)
  --zero-init-head    action head weights and bias start at 0 (the model starts at the baseline:
                      no change, or the AGC with area_residual)
  --prompt P          best (default: best training return + 10 %) or held-out: the
                      --prompt-quantile (default 0.9) quantile of the validation episodes'
                      returns, clamped to the training range; held-out also records rtg_min /
                      rtg_max, and the policy then keeps its prompt inside them
  --closed-loop N     after training (or with --evaluate-only): N random episodes of the
                      evaluation protocol (docs/evaluation.md#protocol, seed 31415) on the
                      --low-inertia plant, the DT alone (npcc::DtController, unshielded) against
                      the tuned AGC, paired: ACE integral, nadir, solver failures (default 0)
  --closed-loop-shield  also the DT in the default shield (npcc::make_shield): ACE, the share
                      of steps the fallback acted
  --rtg R             absolute (default: the remaining episode return) or relative: the
                      remaining return minus the tuned AGC's on the same episode (needs the
                      dataset's infos/reference_reward, gen_dataset --reference-rewards;
                      docs/dt.md#relative-return-to-go); recorded as config keys rtg, rtg_horizon
  --select-closed-loop N  choose the checkpoint (and early-stop) on closed-loop control instead
                      of the validation loss: after every epoch the DT alone runs N random
                      episodes of the protocol generator with --select-seed (default 27182, not
                      the evaluation's 31415) on the --low-inertia plant; score = median over
                      the episodes of its ACE integral / the tuned AGC's (a failed episode
                      counts as infinite); default 0 = select on the validation loss
  --select-variants V auto (default: the plant variants the data hold, infos/physical_equivalents;
                      as given when the file does not record them), given, physical or both:
                      the plants of --select-closed-loop, each running the same N episodes,
                      ratios pooled
  --help              this text

Measuring learning (docs/dt.md#measuring-learning): the model and the baselines "no change",
"repeat last" and a ridge probe of each area's dP on [ACE, dACE, integral of ACE over the window,
f, tie flows] are evaluated on the same windows: MSE (normalised, as the loss), MSE in MW^2,
MSE in event windows and in the others, R^2 of each area's dP. Printed per epoch (validation
MSE) and at the end for the chosen checkpoint (validation and test), and written to
model_card.json ("evaluation").
)";

struct Args {
  std::string data, out, init, activation = "gelu_tanh", action_mode = "delta", evaluate_only;
  int epochs = 50, patience = 5, threads = 2;
  long batch = 64, max_steps = 0, val_max = 8192, layers = 6, heads = 8, d_model = 256,
       context = 32, max_timestep = 4096, warmup = 0;
  std::uint64_t seed = 0;
  double fraction = 1.0, lr = 3e-4, wd = 0.01, dropout = 0.1, lambda = -1, clip = 0.25;
  double lambda_churn = 0.0;
  std::string churn_of = "prediction";
  double rtg_quantile = 0.5, max_minutes = 0, event_mw = 5.0;
  bool action_tanh = true, keep_terminal = false;
  std::string action_space = "units", state_features = "full", action_scaling = "max", loss = "mse",
              lr_schedule = "constant", prompt = "best";
  double integral_tau = 30.0, scale_quantile = 0.99, huber_delta = 1.0, lr_min_ratio = 0.1,
         prompt_quantile = 0.9, low_inertia = 0.30;
  bool zero_init_head = false, reference_agc = false;
  int closed_loop = 0;
  bool closed_loop_shield = false;
  std::string rtg = "absolute", residual_mode = "increment";
  int select_closed_loop = 0;
  std::uint64_t select_seed = 27182;
  std::string select_variants = "auto";
  std::string gemm = "eigen";
};

gridshield::dt::train::Gemm gemm_kernel(const Args& a) {
  return a.gemm == "eigen" ? gridshield::dt::train::Gemm::eigen
                           : gridshield::dt::train::Gemm::avx512;
}

Args parse(int argc, char** argv) {
  Args a;
  auto need = [&](int& i) -> std::string {
    if (i + 1 >= argc) throw std::runtime_error(std::string("missing value after ") + argv[i]);
    return argv[++i];
  };
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (k == "--help" || k == "-h") {
      std::cout << kUsage;
      std::exit(0);
    } else if (k == "--data")
      a.data = need(i);
    else if (k == "--out")
      a.out = need(i);
    else if (k == "--init")
      a.init = need(i);
    else if (k == "--epochs")
      a.epochs = std::stoi(need(i));
    else if (k == "--patience")
      a.patience = std::stoi(need(i));
    else if (k == "--batch")
      a.batch = std::stol(need(i));
    else if (k == "--threads")
      a.threads = std::stoi(need(i));
    else if (k == "--seed")
      a.seed = std::stoull(need(i));
    else if (k == "--fraction")
      a.fraction = std::stod(need(i));
    else if (k == "--max-steps")
      a.max_steps = std::stol(need(i));
    else if (k == "--val-max")
      a.val_max = std::stol(need(i));
    else if (k == "--lr")
      a.lr = std::stod(need(i));
    else if (k == "--weight-decay")
      a.wd = std::stod(need(i));
    else if (k == "--dropout")
      a.dropout = std::stod(need(i));
    else if (k == "--lambda-ramp")
      a.lambda = std::stod(need(i));
    else if (k == "--lambda-churn")
      a.lambda_churn = std::stod(need(i));
    else if (k == "--churn-of")
      a.churn_of = need(i);
    else if (k == "--grad-clip")
      a.clip = std::stod(need(i));
    else if (k == "--warmup")
      a.warmup = std::stol(need(i));
    else if (k == "--layers")
      a.layers = std::stol(need(i));
    else if (k == "--heads")
      a.heads = std::stol(need(i));
    else if (k == "--d-model")
      a.d_model = std::stol(need(i));
    else if (k == "--context")
      a.context = std::stol(need(i));
    else if (k == "--max-timestep")
      a.max_timestep = std::stol(need(i));
    else if (k == "--activation")
      a.activation = need(i);
    else if (k == "--no-action-tanh")
      a.action_tanh = false;
    else if (k == "--action-mode")
      a.action_mode = need(i);
    else if (k == "--rtg-quantile")
      a.rtg_quantile = std::stod(need(i));
    else if (k == "--keep-terminal")
      a.keep_terminal = true;
    else if (k == "--max-minutes")
      a.max_minutes = std::stod(need(i));
    else if (k == "--evaluate-only")
      a.evaluate_only = need(i);
    else if (k == "--event-mw")
      a.event_mw = std::stod(need(i));
    else if (k == "--action-space")
      a.action_space = need(i);
    else if (k == "--state-features")
      a.state_features = need(i);
    else if (k == "--integral-tau")
      a.integral_tau = std::stod(need(i));
    else if (k == "--reference-agc")
      a.reference_agc = true;
    else if (k == "--residual-mode")
      a.residual_mode = need(i);
    else if (k == "--low-inertia")
      a.low_inertia = std::stod(need(i));
    else if (k == "--action-scaling")
      a.action_scaling = need(i);
    else if (k == "--scale-quantile")
      a.scale_quantile = std::stod(need(i));
    else if (k == "--loss")
      a.loss = need(i);
    else if (k == "--gemm")
      a.gemm = need(i);
    else if (k == "--huber-delta")
      a.huber_delta = std::stod(need(i));
    else if (k == "--lr-schedule")
      a.lr_schedule = need(i);
    else if (k == "--lr-min-ratio")
      a.lr_min_ratio = std::stod(need(i));
    else if (k == "--zero-init-head")
      a.zero_init_head = true;
    else if (k == "--prompt")
      a.prompt = need(i);
    else if (k == "--closed-loop")
      a.closed_loop = std::stoi(need(i));
    else if (k == "--closed-loop-shield")
      a.closed_loop_shield = true;
    else if (k == "--prompt-quantile")
      a.prompt_quantile = std::stod(need(i));
    else if (k == "--rtg")
      a.rtg = need(i);
    else if (k == "--select-closed-loop")
      a.select_closed_loop = std::stoi(need(i));
    else if (k == "--select-seed")
      a.select_seed = std::stoull(need(i));
    else if (k == "--select-variants")
      a.select_variants = need(i);
    else
      throw std::runtime_error("unknown option " + k + " (see --help)");
  }
  if (a.data.empty() || (a.out.empty() && a.evaluate_only.empty()))
    throw std::runtime_error("--data and --out (or --evaluate-only) are required");
  if (!(a.event_mw > 0)) throw std::runtime_error("--event-mw must be > 0");
  if (a.action_mode != "delta" && a.action_mode != "absolute")
    throw std::runtime_error("--action-mode must be delta or absolute");
  auto one_of = [](const std::string& v, const char* opt, const char* x, const char* y) {
    if (v != x && v != y)
      throw std::runtime_error(std::string(opt) + " must be " + x + " or " + y + ", got '" + v +
                               "'");
  };
  one_of(a.action_space, "--action-space", "units", "area_residual");
  one_of(a.state_features, "--state-features", "full", "compact");
  one_of(a.action_scaling, "--action-scaling", "max", "quantile");
  one_of(a.loss, "--loss", "mse", "huber");
  one_of(a.gemm, "--gemm", "avx512", "eigen");
  one_of(a.churn_of, "--churn-of", "prediction", "error");
  one_of(a.lr_schedule, "--lr-schedule", "constant", "cosine");
  one_of(a.prompt, "--prompt", "best", "held-out");
  one_of(a.rtg, "--rtg", "absolute", "relative");
  one_of(a.residual_mode, "--residual-mode", "increment", "level");
  if (a.residual_mode == "level" && a.action_space != "area_residual")
    throw std::runtime_error("--residual-mode level needs --action-space area_residual");
  if (a.select_closed_loop < 0) throw std::runtime_error("--select-closed-loop must be >= 0");
  if (a.select_variants != "auto" && a.select_variants != "given" &&
      a.select_variants != "physical" && a.select_variants != "both")
    throw std::runtime_error("--select-variants must be auto, given, physical or both, got '" +
                             a.select_variants + "'");
  if (a.action_space == "area_residual") a.action_mode = "absolute";
  if (a.lambda < 0) a.lambda = a.action_mode == "absolute" ? 0.0 : 0.01;
  if (!(a.lambda_churn >= 0) || !std::isfinite(a.lambda_churn))
    throw std::runtime_error("--lambda-churn must be a finite number >= 0");
  if (a.batch < 1 || a.threads < 1 || a.epochs < 1 || a.patience < 1)
    throw std::runtime_error("--batch, --threads, --epochs and --patience must be >= 1");
  return a;
}

bool ends_with(const std::string& s, const std::string& suf) {
  return s.size() >= suf.size() && s.compare(s.size() - suf.size(), suf.size(), suf) == 0;
}

std::string fmt_time(double s) {
  char buf[32];
  const long t = static_cast<long>(s);
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return buf;
}

/// Areas of the NPCC plant for the evaluation (docs/dt.md#measuring-learning): each area's units,
/// its ACE, f_coi and the flows of the branches with one end in the area and one outside. Data
/// of another shape get one area "all" and no probe inputs (the probe is then a constant). In
/// the compact formulation the probe reads the compact features (ACE_a, f_coi − f0, the area's
/// net export); with area residuals each area's "units" are its one residual column.
dtt::EvaluationSetup evaluation_setup(const dtt::OfflineDataset& ds, double event_mw,
                                      const dtt::Formulation& f) {
  dtt::EvaluationSetup s;
  s.event_threshold_mw = event_mw;
  const auto net = gridshield::power::npcc140_network();
  const auto lay = gridshield::power::observation_layout(net);
  const bool compact = f.state_features == gridshield::dt::StateFeatures::compact;
  const bool residual = f.action_space == gridshield::dt::ActionSpace::area_residual;
  const auto n_areas = static_cast<gridshield::Index>(net.areas.size());
  if (ds.state_dim != (compact ? f.features.size() : lay.size) ||
      ds.act_dim != (residual ? n_areas : net.n_gen()))
    return s;
  auto area_of_bus = [&](gridshield::Index b) {
    return net.area_index(net.buses[static_cast<std::size_t>(b)].area);
  };
  for (std::size_t a = 0; a < net.areas.size(); ++a) {
    dtt::AreaProbeInputs in;
    in.name = net.areas[a].name;
    while (!in.name.empty() && in.name.back() == ' ') in.name.pop_back();
    const auto ai = static_cast<gridshield::Index>(a);
    if (residual)
      in.units.push_back(ai);
    else
      for (gridshield::Index g = 0; g < net.n_gen(); ++g)
        if (area_of_bus(net.generators[static_cast<std::size_t>(g)].bus) == ai)
          in.units.push_back(g);
    if (compact) {
      using Spec = gridshield::dt::CompactFeatureSpec;
      in.ace = Spec::area_column(ai, 0);
      in.freq = f.features.global_column(0);
      in.ties.push_back(Spec::area_column(ai, 4));
    } else {
      in.ace = lay.ace + ai;
      in.freq = lay.f_coi;
      for (gridshield::Index k = 0; k < net.n_branch(); ++k) {
        const auto& br = net.branches[static_cast<std::size_t>(k)];
        const auto af = area_of_bus(br.from), at = area_of_bus(br.to);
        if (af != at && (af == ai || at == ai)) in.ties.push_back(lay.p_branch + k);
      }
    }
    s.areas.push_back(std::move(in));
  }
  return s;
}

/// The plant variant an episode ran on: the physical-inertia equivalents where the data record
/// it (infos/physical_equivalents), else the data as given.
bool episode_is_physical(const dtt::OfflineDataset& d, const dtt::Episode& ep) {
  return !d.physical_equivalents.empty() && ep.length() > 0 &&
         d.physical_equivalents[ep.begin] != 0;
}

/// --reference-agc: the tuned AGC of the `low_inertia` level run in shadow over each episode's
/// observations and told every applied action, as gen_dataset records reference_actions
/// (docs/dataset.md), but with one nominal plant per variant (gen_dataset randomises each
/// episode's): the episode's own variant (episode_is_physical). This is the AGC the DT's
/// controller adds its residual to on that plant (npcc::DtController).
/// `told_applied` false (--residual-mode level, docs/dt.md#level-residual): the AGC runs free,
/// its state driven by the observations only.
void shadow_reference_actions(dtt::OfflineDataset& d, const std::vector<dtt::Episode>& eps,
                              double low_inertia, bool told_applied = true) {
  namespace gs = gridshield;
  // one AGC per variant, built the first time an episode of that variant needs it
  std::optional<gs::control::PidAgc> agcs[2];
  auto agc_of = [&](bool phys) -> gs::control::PidAgc& {
    auto& agc = agcs[phys ? 1 : 0];
    if (agc) return *agc;
    gs::power::Npcc140PlantConfig pc;
    pc.low_inertia_level = low_inertia;
    pc.physical_equivalents = phys;
    const gs::power::Npcc140Plant plant(pc);
    if (d.state_dim != plant.observation_dim() || d.act_dim != plant.action_dim())
      throw gs::ConfigError(d.source + ": --reference-agc needs NPCC observations and actions");
    return agc.emplace(
        gs::control::pid_agc_model_from_plant(plant, gs::npcc::tuned_agc_config(plant)));
  };
  const gs::Index S = d.state_dim, A = d.act_dim;
  d.reference_actions.assign(d.actions.size(), 0.0f);
  gs::VecX obs(S), ref(A), app(A);
  for (const auto& ep : eps) {
    if (ep.length() == 0) continue;
    auto& agc = agc_of(episode_is_physical(d, ep));
    agc.reset();
    for (gs::Index t = ep.begin; t < ep.end; ++t) {
      obs = Eigen::Map<const Eigen::VectorXf>(&d.observations[t * S], S).cast<double>();
      (void)agc.act(obs, ref);
      for (gs::Index u = 0; u < A; ++u) d.reference_actions[t * A + u] = static_cast<float>(ref[u]);
      if (!told_applied) continue;
      app = Eigen::Map<const Eigen::VectorXf>(&d.actions[t * A], A).cast<double>();
      agc.on_applied(app);
    }
  }
}

/// Prints how many episodes the data hold of each plant variant (infos/physical_equivalents).
void print_variants(const dtt::OfflineDataset& d, const std::vector<dtt::Episode>& eps) {
  if (d.physical_equivalents.empty()) {
    std::printf("  plant variant: not recorded in the data, the data as given assumed\n");
    return;
  }
  std::size_t n[2] = {0, 0};
  for (const auto& ep : eps)
    if (ep.length() > 0) ++n[episode_is_physical(d, ep) ? 1 : 0];
  std::printf("  plant variants: %zu episodes as given, %zu on physical inertia\n", n[0], n[1]);
}

/// The formulation of the command line (or of the checkpoint, for --evaluate-only).
dtt::Formulation formulation_of(const gridshield::dt::Config& c) {
  dtt::Formulation f;
  f.action_space = c.action_space;
  f.state_features = c.state_features;
  const auto net = gridshield::power::npcc140_network();
  if (f.state_features == gridshield::dt::StateFeatures::compact)
    f.features = gridshield::npcc::npcc_compact_feature_spec(net, c);
  if (f.action_space == gridshield::dt::ActionSpace::area_residual) {
    f.n_areas = static_cast<gridshield::Index>(net.areas.size());
    for (const auto& g : net.generators)
      f.unit_area.push_back(net.area_index(net.buses[static_cast<std::size_t>(g.bus)].area));
  }
  return f;
}

/// JSON numbers; NaN (undefined R², no event window) becomes null.
nlohmann::ordered_json num(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

nlohmann::ordered_json report_json(const dtt::EvaluationReport& r) {
  nlohmann::ordered_json j;
  j["windows"] = r.windows;
  j["event_windows"] = r.event_windows;
  j["unit_steps"] = r.unit_steps;
  j["event_threshold_mw"] = r.event_threshold_mw;
  j["window_hash"] = r.window_hash;
  j["areas"] = r.area_names;
  nlohmann::ordered_json rows = nlohmann::json::array();
  for (const auto& p : r.predictors) {
    nlohmann::ordered_json row{{"predictor", p.name},
                               {"mse", num(p.mse)},
                               {"mse_mw2", num(p.mse_mw2)},
                               {"event_mse", num(p.event_mse)},
                               {"event_mse_mw2", num(p.event_mse_mw2)},
                               {"quiet_mse", num(p.quiet_mse)}};
    nlohmann::ordered_json r2 = nlohmann::json::array(), amse = nlohmann::json::array();
    for (double v : p.area_r2) r2.push_back(num(v));
    for (double v : p.area_mse_mw2) amse.push_back(num(v));
    row["area_r2"] = r2;
    row["area_dp_mse_mw2"] = amse;
    rows.push_back(row);
  }
  j["predictors"] = rows;
  return j;
}

nlohmann::ordered_json probe_json(const dtt::RidgeProbe& p, const dtt::EvaluationSetup& s) {
  nlohmann::ordered_json areas = nlohmann::json::array();
  for (std::size_t a = 0; a < p.w.size(); ++a)
    areas.push_back({{"area", s.areas[a].name},
                     {"units", s.areas[a].units.size()},
                     {"tie_flows", s.areas[a].ties.size()},
                     {"features", p.features[a]},
                     {"lambda", p.lambda[a]},
                     {"val_dp_mse_mw2", num(p.val_mse_mw2[a])}});
  return {{"features", "[1, ACE, dACE, sum of ACE over the window (MW*step), f_coi, tie flows]"},
          {"train_samples", p.train_samples},
          {"lambda_grid", std::vector<double>(std::begin(dtt::Evaluator::kLambdas),
                                              std::end(dtt::Evaluator::kLambdas))},
          {"areas", areas}};
}

std::string cell(double v, const char* f = "%10.5f") {
  char b[32];
  if (std::isfinite(v))
    std::snprintf(b, sizeof b, f, v);
  else
    std::snprintf(b, sizeof b, "%*s", f[1] == '1' ? 10 : 9, "n/a");
  return b;
}

/// The table of docs/dt.md#measuring-learning.
void print_report(const char* title, const dtt::EvaluationReport& r) {
  std::printf("  %s: %ld windows (%ld event windows: a unit step above %.3g MW), hash %016llx\n",
              title, static_cast<long>(r.windows), static_cast<long>(r.event_windows),
              r.event_threshold_mw, static_cast<unsigned long long>(r.window_hash));
  std::printf("    %-12s %10s %10s %10s %10s", "predictor", "MSE", "MSE MW2", "event MSE",
              "quiet MSE");
  for (const auto& n : r.area_names) std::printf(" %9s", ("R2 " + n.substr(0, 6)).c_str());
  std::printf("\n");
  for (const auto& p : r.predictors) {
    std::printf("    %-12s %s %s %s %s", p.name.c_str(), cell(p.mse).c_str(),
                cell(p.mse_mw2, "%10.4f").c_str(), cell(p.event_mse).c_str(),
                cell(p.quiet_mse).c_str());
    for (double v : p.area_r2) std::printf(" %s", cell(v, "%9.4f").c_str());
    std::printf("\n");
  }
}

/// Test windows of the evaluation: all of them, or a fixed random subset of val_max.
std::vector<gridshield::Index> capped(std::vector<gridshield::Index> w, long max,
                                      std::uint64_t seed) {
  std::mt19937_64 rng(seed + 7919);
  std::shuffle(w.begin(), w.end(), rng);
  if (max > 0 && static_cast<long>(w.size()) > max) w.resize(static_cast<std::size_t>(max));
  return w;
}

}  // namespace

/// The DT without a shield, told what the plant really applied (after the plant's own capacity
/// and ramp clamp) before each decision, as the shield would tell it (as examples/paper do).
class UnshieldedController {
 public:
  using Observation = gridshield::VecX;
  using Action = gridshield::VecX;
  UnshieldedController(gridshield::npcc::DtController c, const gridshield::power::Npcc140Plant& p)
      : c_(std::move(c)), plant_(&p) {}
  gridshield::ActStatus act(const Observation& obs, Action& out) noexcept {
    if (started_) c_.on_applied(plant_->setpoints());
    started_ = true;
    return c_.act(obs, out);
  }
  void reset() noexcept {
    started_ = false;
    c_.reset();
  }

 private:
  gridshield::npcc::DtController c_;
  const gridshield::power::Npcc140Plant* plant_;
  bool started_ = false;
};

/// --closed-loop: the tuned AGC, the DT alone and (with --closed-loop-shield) the DT in the
/// default shield (npcc::make_shield) on the first n random episodes of the protocol, paired per
/// episode (the same plant variant and events for all).
nlohmann::ordered_json closed_loop(const std::string& model_path, int n, double low_inertia,
                                   bool shielded) {
  namespace gs = gridshield;
  const auto weights = gs::npcc::load_dt_weights(model_path);
  gs::power::Npcc140PlantConfig pc;
  pc.low_inertia_level = low_inertia;
  gs::eval::ProtocolConfig proto;
  proto.include_stress = false;
  proto.random_episodes = n;
  const auto specs = gs::eval::make_protocol(gs::power::npcc140_network(), proto);
  const int nc = shielded ? 3 : 2;
  const char* names[3] = {"AGC", "DT", "DT+shield"};
  std::printf("  closed loop (tuned AGC vs DT alone%s, low inertia %.2f, protocol seed %llu):\n",
              shielded ? " and shielded" : "", low_inertia,
              static_cast<unsigned long long>(proto.seed));
  std::printf("    %-10s", "episode");
  for (int c = 0; c < nc; ++c) std::printf(" %11s", (std::string("ACE ") + names[c]).c_str());
  for (int c = 1; c < nc; ++c) std::printf(" %9s", (std::string("r ") + names[c]).c_str());
  std::printf(" %10s %10s%s %6s\n", "nadir AGC", "nadir DT", shielded ? "   interv." : "", "fails");
  nlohmann::ordered_json rows = nlohmann::json::array();
  std::vector<std::vector<double>> ratios(static_cast<std::size_t>(nc));
  std::vector<int> better(static_cast<std::size_t>(nc), 0);
  int fails_total = 0;
  for (const auto& spec : specs) {
    double ace[3] = {0, 0, 0}, nadir[3] = {0, 0, 0}, interv = 0;
    int fails = 0;
    for (int c = 0; c < nc; ++c) {
      gs::power::Npcc140Plant plant(pc);
      gs::eval::EpisodeTrace tr;
      const auto reward = gs::npcc::make_reward_model(plant);
      if (c == 0) {
        gs::control::PidAgc agc(
            gs::control::pid_agc_model_from_plant(plant, gs::npcc::tuned_agc_config(plant)));
        tr = gs::eval::run_episode(plant, agc, spec, 0.1);
      } else if (c == 1) {
        UnshieldedController dt(gs::npcc::make_dt_controller(plant, weights, reward), plant);
        tr = gs::eval::run_episode(plant, dt, spec, 0.1);
      } else {
        auto shield =
            gs::npcc::make_shield(plant, gs::npcc::make_dt_controller(plant, weights, reward));
        gs::npcc::CvuRefresher refresher(plant, gs::npcc::ShieldSettings{}.cvu);
        tr = gs::eval::run_episode(plant, shield, spec, 0.1, [&](const gs::power::Npcc140Plant& p) {
          refresher.maybe_refresh(shield.verifier<0>(), p);
        });
        double fb = 0;
        for (auto f : tr.fallback) fb += f;
        interv = tr.fallback.empty() ? 0.0 : fb / static_cast<double>(tr.fallback.size());
      }
      if (c > 0) fails += tr.plant_failures + tr.policy_failures;
      ace[c] = gs::eval::ace_integral_mw_s(tr.ace_mw, 0.1);
      nadir[c] = gs::eval::frequency_nadir_hz(Eigen::Map<const gs::VecX>(
          tr.f_coi_hz.data(), static_cast<gs::Index>(tr.f_coi_hz.size())));
    }
    nlohmann::ordered_json row{{"episode", spec.name}};
    std::printf("    %-10s", spec.name.c_str());
    for (int c = 0; c < nc; ++c) std::printf(" %11.1f", ace[c]);
    for (int c = 1; c < nc; ++c) {
      const double r = ace[c] / ace[0];
      ratios[static_cast<std::size_t>(c)].push_back(r);
      better[static_cast<std::size_t>(c)] += r < 1.0;
      std::printf(" %9.4f", r);
    }
    std::printf(" %10.4f %10.4f", nadir[0], nadir[1]);
    if (shielded) std::printf(" %9.1f%%", 100.0 * interv);
    std::printf(" %6d\n", fails);
    std::fflush(stdout);
    fails_total += fails;
    for (int c = 0; c < nc; ++c) {
      const std::string k = c == 0 ? "agc" : (c == 1 ? "dt" : "dt_shield");
      row["ace_integral_" + k + "_mw_s"] = ace[c];
      row["nadir_" + k + "_hz"] = nadir[c];
    }
    if (shielded) row["intervention_rate"] = interv;
    row["dt_failures"] = fails;
    rows.push_back(row);
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    if (v.empty()) return 0.0;
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  };
  nlohmann::ordered_json out{
      {"low_inertia", low_inertia}, {"protocol_seed", proto.seed}, {"episodes", rows}};
  for (int c = 1; c < nc; ++c) {
    const std::string k = c == 1 ? "dt" : "dt_shield";
    const double m = median(ratios[static_cast<std::size_t>(c)]);
    std::printf("    %s: median paired ACE ratio %.4f, better than the AGC in %d of %zu\n",
                names[c], m, better[static_cast<std::size_t>(c)],
                ratios[static_cast<std::size_t>(c)].size());
    out["median_ratio_" + k] = m;
    out["better_" + k] = better[static_cast<std::size_t>(c)];
  }
  std::printf("    DT failures (plant or policy) %d\n", fails_total);
  out["dt_failures"] = fails_total;
  return out;
}

/// --select-closed-loop: scores a candidate checkpoint by closed-loop control on held-out
/// episodes (the protocol generator with its own seed, so the evaluation's episodes stay unseen):
/// the DT alone (UnshieldedController) against the tuned AGC, whose ACE integrals are computed
/// once. With several plant variants (--select-variants) every variant runs the same episodes
/// and the ratios are pooled. Score = the median over the episodes of ACE_DT / ACE_AGC; an
/// episode where the DT or the plant failed counts as +inf.
class ClosedLoopSelector {
 public:
  /// `physical`: the plant variants, false = the data as given, true = physical inertia.
  ClosedLoopSelector(int n, std::uint64_t seed, double low_inertia,
                     const std::vector<bool>& physical) {
    namespace gs = gridshield;
    gs::eval::ProtocolConfig proto;
    proto.include_stress = false;
    proto.random_episodes = n;
    proto.seed = seed;
    const auto specs = gs::eval::make_protocol(gs::power::npcc140_network(), proto);
    for (bool phys : physical) {
      gs::power::Npcc140PlantConfig pc;
      pc.low_inertia_level = low_inertia;
      pc.physical_equivalents = phys;
      for (const auto& spec : specs) {
        gs::power::Npcc140Plant plant(pc);
        gs::control::PidAgc agc(
            gs::control::pid_agc_model_from_plant(plant, gs::npcc::tuned_agc_config(plant)));
        const auto tr = gs::eval::run_episode(plant, agc, spec, 0.1);
        agc_ace_.push_back(gs::eval::ace_integral_mw_s(tr.ace_mw, 0.1));
        pcs_.push_back(pc);
        specs_.push_back(spec);
      }
    }
  }
  /// Median paired ratio; `ratios` gets the per-episode ones.
  double score(const std::shared_ptr<const gridshield::dt::Weights>& w,
               std::vector<double>& ratios) const {
    namespace gs = gridshield;
    ratios.clear();
    for (std::size_t e = 0; e < specs_.size(); ++e) {
      gs::power::Npcc140Plant plant(pcs_[e]);
      const auto reward = gs::npcc::make_reward_model(plant);
      UnshieldedController dt(gs::npcc::make_dt_controller(plant, w, reward), plant);
      const auto tr = gs::eval::run_episode(plant, dt, specs_[e], 0.1);
      const double ace = gs::eval::ace_integral_mw_s(tr.ace_mw, 0.1);
      ratios.push_back(tr.plant_failures + tr.policy_failures > 0 || !std::isfinite(ace)
                           ? std::numeric_limits<double>::infinity()
                           : ace / agc_ace_[e]);
    }
    std::vector<double> v = ratios;
    std::sort(v.begin(), v.end());
    if (v.empty()) return 0.0;
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  }

 private:
  std::vector<gridshield::power::Npcc140PlantConfig> pcs_;  ///< per scored episode
  std::vector<gridshield::eval::EpisodeSpec> specs_;
  std::vector<double> agc_ace_;
};

/// --evaluate-only: the checkpoint and the baselines on the windows a training run with the same
/// data, seed and window options validates on, and on the test windows.
int evaluate_only(const Args& a, const dtt::OfflineDataset& ds,
                  const std::vector<dtt::Episode>& eps, const dtt::EpisodeSplit& split,
                  const dtt::Formulation& form) {
  const auto w = gridshield::dt::Weights::load(a.evaluate_only);
  const auto& cfg = w.config();
  const auto dims = dtt::dims_from_config(cfg);
  dtt::Normalisation z;  // the checkpoint's own, as DtPolicy applies it
  z.state_mean = w.state_mean();
  z.state_std = w.state_std();
  z.action_scale = w.action_scale();
  z.action_mean = w.action_mean();
  z.mode = cfg.action_mode;
  z.rtg_scale = cfg.rtg_scale;
  const dtt::WindowData wd(ds, dims, z, eps);
  dtt::FitConfig fc;
  fc.fraction = a.fraction;
  fc.val_max = a.val_max;
  fc.seed = a.seed;
  const auto train_w = wd.windows(eps, split.train);
  const auto chosen = dtt::select_fit_windows(train_w, wd.windows(eps, split.val), fc);
  const auto test_w = capped(wd.windows(eps, split.test), a.val_max, a.seed);
  const dtt::Evaluator ev(ds, eps, z, wd, dims, evaluation_setup(ds, a.event_mw, form));
  std::printf("train_dt --evaluate-only %s (%s mode, K=%ld)\n", a.evaluate_only.c_str(),
              cfg.action_mode == gridshield::dt::ActionMode::absolute ? "absolute" : "delta",
              static_cast<long>(cfg.context));
  const auto probe = ev.fit_probe(train_w, chosen.val);
  dtt::TrainerConfig tc;
  tc.dropout = 0.0;
  tc.threads = a.threads;
  tc.gemm = gemm_kernel(a);
  const dtt::ParamLayout layout(dims);
  dtt::Trainer<float> tr(dims, tc, a.batch, dtt::params_from_weights<float>(w, layout));
  auto model = [&](const dtt::BatchView<float>& b, float* p) { (void)tr.predict(b, p); };
  const auto t0 = std::chrono::steady_clock::now();
  const auto val_rep = ev.evaluate(chosen.val, probe, model, a.batch);
  print_report("validation windows", val_rep);
  nlohmann::ordered_json out;
  out["model"] = a.evaluate_only;
  out["data"] = a.data;
  out["seed"] = a.seed;
  out["val_max"] = a.val_max;
  out["probe"] = probe_json(probe, ev.setup());
  out["val"] = report_json(val_rep);
  if (!test_w.empty()) {
    const auto test_rep = ev.evaluate(test_w, probe, model, a.batch);
    print_report("test windows", test_rep);
    out["test"] = report_json(test_rep);
  }
  std::printf("  (%.0f s)\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  if (a.closed_loop > 0)
    out["closed_loop"] =
        closed_loop(a.evaluate_only, a.closed_loop, a.low_inertia, a.closed_loop_shield);
  if (!a.out.empty()) {
    fs::create_directories(a.out);
    const auto path = fs::path(a.out) / "evaluation.json";
    std::ofstream(path) << out.dump(2) << "\n";
    std::printf("  wrote %s\n", path.string().c_str());
  }
  return 0;
}

int main(int argc, char** argv) {
  std::string command;
  for (int i = 0; i < argc; ++i) command += (i ? " " : "") + std::string(argv[i]);
  Args a;
  try {
    a = parse(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "train_dt: " << e.what() << "\n";
    return 2;
  }
  try {
    const auto t_start = std::chrono::steady_clock::now();
    fs::create_directories(a.out);
    std::printf("train_dt: reading %s\n", a.data.c_str());
    dtt::OfflineDataset raw = (ends_with(a.data, ".h5") || ends_with(a.data, ".hdf5"))
                                  ? gridshield::io::load_dataset_hdf5(a.data)
                                  : dtt::load_dataset_safetensors(a.data);
    const auto eps = dtt::split_episodes(raw);
    // The formulation (docs/dt.md#formulation): the checkpoint's for --evaluate-only.
    gridshield::dt::Config fcfg;
    if (!a.evaluate_only.empty()) {
      fcfg = gridshield::dt::Weights::load(a.evaluate_only).config();
    } else {
      fcfg.action_space = a.action_space == "units" ? gridshield::dt::ActionSpace::units
                                                    : gridshield::dt::ActionSpace::area_residual;
      fcfg.state_features = a.state_features == "full" ? gridshield::dt::StateFeatures::full
                                                       : gridshield::dt::StateFeatures::compact;
      fcfg.ace_integral_tau_s = a.integral_tau;
      if (a.residual_mode == "level") fcfg.residual_mode = gridshield::dt::ResidualMode::level;
    }
    const dtt::Formulation form = formulation_of(fcfg);
    if (fcfg.residual_mode == gridshield::dt::ResidualMode::level) {
      std::printf(
          "  residual_mode level: replaying the free tuned AGC (low inertia %.2f, never told the "
          "applied action) on each episode's observations for the reference actions\n",
          a.low_inertia);
      print_variants(raw, eps);
      shadow_reference_actions(raw, eps, a.low_inertia, false);
    } else if (form.action_space == gridshield::dt::ActionSpace::area_residual &&
               raw.reference_actions.empty() && a.reference_agc) {
      std::printf(
          "  no reference_actions in the data: running the tuned AGC (low inertia %.2f) "
          "in shadow (--reference-agc)\n",
          a.low_inertia);
      shadow_reference_actions(raw, eps, a.low_inertia);
    }
    // docs/dt.md#relative-return-to-go: rewards relative to the tuned AGC on the same episode,
    // before anything (returns-to-go, rtg_scale, range, prompt) is computed from them
    const bool relative = a.evaluate_only.empty() ? a.rtg == "relative"
                                                  : fcfg.rtg == gridshield::dt::RtgMode::relative;
    if (relative) {
      dtt::make_rewards_relative(raw);
      std::printf(
          "  return-to-go relative to the tuned AGC on the same episode (--rtg relative)\n");
    }
    const bool formulated = form.action_space != gridshield::dt::ActionSpace::units ||
                            form.state_features != gridshield::dt::StateFeatures::full;
    const dtt::OfflineDataset ds =
        formulated ? dtt::apply_formulation(raw, eps, form) : std::move(raw);
    if (formulated)
      std::printf("  formulation: action_space %s (A=%ld), state_features %s (S=%ld)\n",
                  a.action_space.c_str(), static_cast<long>(ds.act_dim), a.state_features.c_str(),
                  static_cast<long>(ds.state_dim));
    auto split = dtt::split_80_10_10(static_cast<gridshield::Index>(eps.size()), a.seed);
    const std::size_t n_train_all = split.train.size();
    if (!a.keep_terminal) split.train = dtt::non_terminal(ds, eps, split.train);
    std::printf("  %ld steps, S=%ld, A=%ld, %zu episodes (train %zu / val %zu / test %zu)%s\n",
                ds.steps, ds.state_dim, ds.act_dim, eps.size(), split.train.size(),
                split.val.size(), split.test.size(),
                split.train.size() < n_train_all
                    ? (", " + std::to_string(n_train_all - split.train.size()) +
                       " terminal training episodes left out")
                          .c_str()
                    : "");
    if (!a.evaluate_only.empty()) return evaluate_only(a, ds, eps, split, form);
    const bool absolute = a.action_mode == "absolute";
    const bool residual = a.action_space == "area_residual";
    dtt::NormalisationOptions nopt;
    nopt.mode = absolute ? gridshield::dt::ActionMode::absolute : gridshield::dt::ActionMode::delta;
    nopt.rtg_quantile = a.rtg_quantile;
    nopt.scaling = a.action_scaling == "max" ? gridshield::dt::ActionScaling::max
                                             : gridshield::dt::ActionScaling::quantile;
    nopt.scale_quantile = a.scale_quantile;
    nopt.zero_action_mean = residual;  // the residual's 0 is the AGC
    const auto norm = dtt::fit_normalisation(ds, eps, split.train, nopt);

    gridshield::dt::Config cfg;
    if (!a.init.empty()) {
      cfg = gridshield::dt::Weights::load(a.init).config();
    } else {
      cfg.state_dim = ds.state_dim;
      cfg.act_dim = ds.act_dim;
      cfg.n_layer = a.layers;
      cfg.n_head = a.heads;
      cfg.d_model = a.d_model;
      cfg.context = a.context;
      cfg.max_timestep = a.max_timestep;
      if (a.activation == "gelu_tanh")
        cfg.activation = gridshield::dt::Activation::gelu_tanh;
      else if (a.activation == "gelu_erf")
        cfg.activation = gridshield::dt::Activation::gelu_erf;
      else
        throw gridshield::ConfigError("--activation must be gelu_tanh or gelu_erf");
      cfg.action_tanh = a.action_tanh;
    }
    cfg.rtg_scale = norm.rtg_scale;
    cfg.target_return = norm.target_return;
    cfg.action_mode = nopt.mode;
    cfg.action_space = fcfg.action_space;
    cfg.residual_mode = fcfg.residual_mode;
    cfg.state_features = fcfg.state_features;
    cfg.ace_integral_tau_s = fcfg.ace_integral_tau_s;
    cfg.feature_dt_s = fcfg.feature_dt_s;
    cfg.loss = a.loss == "mse" ? gridshield::dt::LossKind::mse : gridshield::dt::LossKind::huber;
    cfg.huber_delta = a.huber_delta;
    cfg.action_scaling = nopt.scaling;
    cfg.action_scale_quantile = a.scale_quantile;
    cfg.lr_schedule = a.lr_schedule == "cosine" ? gridshield::dt::LrSchedule::cosine
                                                : gridshield::dt::LrSchedule::constant;
    cfg.zero_init_head = a.zero_init_head;
    if (relative) {
      cfg.rtg = gridshield::dt::RtgMode::relative;
      gridshield::Index horizon = 1;  // the training episodes' length
      for (auto e : split.train)
        horizon = std::max(horizon, eps[static_cast<std::size_t>(e)].length());
      cfg.rtg_horizon = horizon;
    }
    if (a.prompt == "held-out") {
      // docs/dt.md#prompt: chosen on the validation episodes, inside the training range
      cfg.target_return = dtt::held_out_prompt(ds, eps, split.val, norm, a.prompt_quantile);
      cfg.rtg_min = norm.rtg_min;
      cfg.rtg_max = norm.rtg_max;
      std::printf(
          "  prompt: %.6g (quantile %.3g of %zu validation returns, training range of "
          "returns-to-go [%.6g, %.6g])\n",
          cfg.target_return, a.prompt_quantile, split.val.size(), norm.rtg_min, norm.rtg_max);
    }
    cfg.validate("train_dt");
    const auto dims = dtt::dims_from_config(cfg);
    const dtt::ParamLayout layout(dims);
    const auto init = a.init.empty()
                          ? gridshield::dt::Weights::random(cfg, static_cast<std::uint32_t>(a.seed))
                          : gridshield::dt::Weights::load(a.init);
    auto init_params = dtt::params_from_weights<float>(init, layout);
    if (a.zero_init_head)  // the initial model outputs exactly the baseline (0)
      for (const char* n : {"predict_action.weight", "predict_action.bias"}) {
        const auto& slot = layout.at(n);
        std::fill_n(init_params.begin() + slot.offset, slot.numel, 0.0f);
      }
    dtt::TrainerConfig tc;
    tc.adamw.lr = a.lr;
    tc.adamw.weight_decay = a.wd;
    tc.dropout = a.dropout;
    tc.lambda_ramp = a.lambda;
    tc.lambda_churn = a.lambda_churn;
    tc.churn_of_error = a.churn_of == "error";
    tc.grad_clip = a.clip;
    tc.warmup_steps = a.warmup;
    tc.seed = a.seed;
    tc.threads = a.threads;
    tc.gemm = gemm_kernel(a);
    tc.huber_delta = a.loss == "huber" ? a.huber_delta : 0.0;
    const dtt::WindowData wd(ds, dims, norm, eps);
    const auto train_w = wd.windows(eps, split.train);
    if (a.lr_schedule == "cosine") {  // the steps fit() will run at most (as fit() counts them)
      long spe = static_cast<long>(
          std::max(1.0, std::ceil(a.fraction * static_cast<double>(train_w.size()))) /
          static_cast<double>(a.batch));
      if (spe == 0) spe = 1;
      if (a.max_steps > 0) spe = std::min(spe, a.max_steps);
      tc.decay_steps = std::max(1L, spe * a.epochs - a.warmup);
      tc.lr_min_ratio = a.lr_min_ratio;
    }
    dtt::Trainer<float> tr(dims, tc, a.batch, init_params);
    const auto val_w = wd.windows(eps, split.val);
    dtt::FitConfig fc;
    fc.max_epochs = a.epochs;
    fc.patience = a.patience;
    fc.batch = a.batch;
    fc.fraction = a.fraction;
    fc.val_max = a.val_max;
    fc.max_steps_per_epoch = a.max_steps;
    fc.seed = a.seed;
    fc.max_wall_s = 60.0 * a.max_minutes;
    // the very windows fit() validates on: every baseline is measured on them
    const auto chosen = dtt::select_fit_windows(train_w, val_w, fc);
    const auto test_w = capped(wd.windows(eps, split.test), a.val_max, a.seed);
    const dtt::Evaluator ev(ds, eps, norm, wd, dims, evaluation_setup(ds, a.event_mw, form));
    const auto probe = ev.fit_probe(train_w, chosen.val);
    const auto base_val = ev.evaluate(chosen.val, probe, a.batch);
    const double zero_train = dtt::zero_predictor_mse(wd, dims, train_w);
    const double zero_val = base_val.at("no change").mse;
    std::printf(
        "  baseline: the constant-0 predictor (%s) has MSE %.5f on all train windows, %.5f on "
        "the %zu validation windows\n",
        residual ? "the reference AGC" : (absolute ? "mean setpoint" : "no change"), zero_train,
        zero_val, chosen.val.size());
    print_report("baselines on the validation windows", base_val);
    const double repeat_val = base_val.at("repeat last").mse;
    const double ridge_val = base_val.at("ridge probe").mse;
    std::printf(
        "  model: %ld layers, %ld heads, d=%ld, K=%ld, %ld parameters; %zu train / %zu "
        "val windows (validated on %zu), fraction %.3g, batch %ld, %d threads\n",
        cfg.n_layer, cfg.n_head, cfg.d_model, cfg.context, layout.size(), train_w.size(),
        val_w.size(), chosen.val.size(), a.fraction, a.batch, a.threads);

    std::optional<ClosedLoopSelector> selector;
    std::string selection_variants;
    if (a.select_closed_loop > 0) {
      // --select-variants auto: every variant the data hold
      bool given = a.select_variants != "physical", phys = a.select_variants != "given";
      if (a.select_variants == "auto") {
        given = raw.physical_equivalents.empty();
        phys = false;
        for (auto v : raw.physical_equivalents) (v ? phys : given) = true;
      }
      std::vector<bool> variants;
      if (given) variants.push_back(false);
      if (phys) variants.push_back(true);
      selector.emplace(a.select_closed_loop, a.select_seed, a.low_inertia, variants);
      std::printf("  checkpoint selection: closed loop on %d episodes (protocol seed %llu) on %s\n",
                  a.select_closed_loop, static_cast<unsigned long long>(a.select_seed),
                  variants.size() == 2 ? "both plant variants (pooled)"
                  : variants[0]        ? "the physical-inertia variant"
                                       : "the data as given");
      selection_variants = variants.size() == 2 ? "both" : variants[0] ? "physical" : "given";
    }
    const std::string model_path = (fs::path(a.out) / "model.safetensors").string();
    std::ofstream steps_csv(fs::path(a.out) / "steps.csv");
    steps_csv << "step,epoch,loss,grad_norm\n";
    std::ofstream curve(fs::path(a.out) / "loss_curve.csv");
    curve << "epoch,steps,train_loss,train_mse,train_ramp,val_loss,val_mse,wall_s,"
             "val_mse_no_change,val_mse_repeat_last,val_mse_ridge,score,train_churn,val_churn\n";
    nlohmann::ordered_json training;
    auto save = [&](const dtt::AlignedVector<float>& params, const nlohmann::ordered_json& info) {
      auto w = dtt::weights_from_params(cfg, layout, params.data());
      w.set_normalisation(norm.state_mean, norm.state_std, norm.action_scale);
      if (absolute) w.set_action_mean(norm.action_mean);
      w.save(model_path, {{"training", info.dump()}});
    };
    auto on_step = [&](const dtt::StepProgress& p) {
      steps_csv << p.global_step << ',' << p.epoch << ',' << p.loss << ',' << p.grad_norm << '\n';
      std::printf("\r  epoch %d step %ld/%ld  loss %.5f  |g| %.3f  %.1f seq/s  ETA(epoch) %s   ",
                  p.epoch, p.step_in_epoch, p.steps_per_epoch, p.loss, p.grad_norm, p.seq_per_s,
                  fmt_time(p.epoch_eta_s).c_str());
      std::fflush(stdout);
    };
    auto on_epoch = [&](const dtt::EpochRecord& r, bool best) {
      curve << r.epoch << ',' << r.steps << ',' << r.train_loss << ',' << r.train_mse << ','
            << r.train_ramp << ',' << r.val_loss << ',' << r.val_mse << ',' << r.wall_s << ','
            << zero_val << ',' << repeat_val << ',' << ridge_val << ',' << r.score << ','
            << r.train_churn << ',' << r.val_churn << '\n';
      curve.flush();
      std::printf(
          "\n  epoch %d: train %.5f  val %.5f%s  (%s)\n    val MSE on the same %zu windows: model "
          "%.5f | no change %.5f | repeat last %.5f | ridge probe %.5f\n",
          r.epoch, r.train_loss, r.val_loss, best ? "  *best, saved" : "",
          fmt_time(r.wall_s).c_str(), chosen.val.size(), r.val_mse, zero_val, repeat_val,
          ridge_val);
      if (a.lambda_churn > 0)
        std::printf("    churn penalty (lambda %.3g): train %.5f  val %.5f\n", a.lambda_churn,
                    r.train_churn, r.val_churn);
      if (selector)
        std::printf(
            "    closed-loop selection score (median ACE DT / AGC, %d episodes, seed %llu): "
            "%.4f%s\n",
            a.select_closed_loop, static_cast<unsigned long long>(a.select_seed), r.score,
            best ? "  *best" : "");
      if (best) {
        nlohmann::ordered_json info{{"epoch", r.epoch}, {"val_loss", r.val_loss},
                                    {"score", r.score}, {"train_loss", r.train_loss},
                                    {"seed", a.seed},   {"command", command}};
        save(tr.params(), info);
      }
    };
    nlohmann::ordered_json selection = nlohmann::json::array();
    auto score = [&](const dtt::EpochRecord& r) {
      if (!selector) return r.val_loss;
      auto w = dtt::weights_from_params(cfg, layout, tr.params().data());
      w.set_normalisation(norm.state_mean, norm.state_std, norm.action_scale);
      if (absolute) w.set_action_mean(norm.action_mean);
      std::vector<double> ratios;
      const double sc =
          selector->score(std::make_shared<const gridshield::dt::Weights>(std::move(w)), ratios);
      nlohmann::ordered_json rr = nlohmann::json::array();
      for (double v : ratios) rr.push_back(num(v));
      selection.push_back({{"epoch", r.epoch}, {"score", num(sc)}, {"ratios", rr}});
      return sc;
    };
    const auto res = dtt::fit(tr, wd, train_w, val_w, fc, on_step, on_epoch, score);
    if (res.val_window_starts != chosen.val)
      throw std::logic_error("fit() validated on other windows than select_fit_windows()");
    // the chosen checkpoint against the baselines, on the validation and the test windows
    tr.params_mut().assign(res.best_params.begin(), res.best_params.end());
    auto model = [&](const dtt::BatchView<float>& b, float* p) { (void)tr.predict(b, p); };
    const auto val_rep = ev.evaluate(chosen.val, probe, model, a.batch);
    std::printf("\n");
    print_report(
        ("checkpoint of epoch " + std::to_string(res.best_epoch) + " on the validation windows")
            .c_str(),
        val_rep);
    nlohmann::ordered_json evaluation;
    evaluation["checkpoint_epoch"] = res.best_epoch;
    evaluation["probe"] = probe_json(probe, ev.setup());
    evaluation["val"] = report_json(val_rep);
    if (!test_w.empty()) {
      const auto test_rep = ev.evaluate(test_w, probe, model, a.batch);
      print_report("test windows", test_rep);
      evaluation["test"] = report_json(test_rep);
    }
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    if (a.closed_loop > 0)
      evaluation["closed_loop"] =
          closed_loop(model_path, a.closed_loop, a.low_inertia, a.closed_loop_shield);

    // loss curve PNG (gnuplot is a program dependency, not a library one)
    const auto png = (fs::path(a.out) / "loss_curve.png").string();
    const auto csv = (fs::path(a.out) / "loss_curve.csv").string();
    const std::string gp = "gnuplot -e \"set terminal png size 800,500; set output '" + png +
                           "'; set datafile separator ','; set key autotitle columnhead; "
                           "set xlabel 'epoch'; set ylabel 'loss'; set logscale y; plot '" +
                           csv +
                           "' using 1:3 with linespoints title 'train', '' using 1:6 with "
                           "linespoints title 'validation'\" 2>/dev/null";
    const bool have_png = std::system(gp.c_str()) == 0;

    nlohmann::ordered_json card;
    card["model"] = model_path;
    card["config"] = nlohmann::json::parse(cfg.to_json());
    card["dataset"] = {{"file", a.data},
                       {"steps", ds.steps},
                       {"episodes", eps.size()},
                       {"train_episodes", split.train.size()},
                       {"val_episodes", split.val.size()},
                       {"test_episodes", split.test.size()},
                       {"train_windows_used", res.train_windows},
                       {"val_windows_used", res.val_windows},
                       {"fraction", a.fraction}};
    card["training"] = {{"command", command},
                        {"seed", a.seed},
                        {"threads", a.threads},
                        {"gemm", a.gemm},
                        {"batch", a.batch},
                        {"lr", a.lr},
                        {"weight_decay", a.wd},
                        {"dropout", a.dropout},
                        {"lambda_ramp", a.lambda},
                        {"lambda_churn", a.lambda_churn},
                        {"churn_of", a.churn_of},
                        {"grad_clip", a.clip},
                        {"warmup_steps", a.warmup},
                        {"patience", a.patience},
                        {"epochs_run", res.epochs.size()},
                        {"best_epoch", res.best_epoch},
                        {"stopped_early", res.stopped_early},
                        {"stopped_by_budget", res.stopped_by_budget},
                        {"max_minutes", a.max_minutes},
                        {"action_mode", a.action_mode},
                        {"rtg_quantile", a.rtg_quantile},
                        {"keep_terminal", a.keep_terminal},
                        {"action_space", a.action_space},
                        {"state_features", a.state_features},
                        {"reference_agc", a.reference_agc},
                        {"residual_mode", a.residual_mode},
                        {"action_scaling", a.action_scaling},
                        {"scale_quantile", a.scale_quantile},
                        {"loss", a.loss},
                        {"huber_delta", a.huber_delta},
                        {"lr_schedule", a.lr_schedule},
                        {"lr_min_ratio", a.lr_min_ratio},
                        {"decay_steps", tc.decay_steps},
                        {"zero_init_head", a.zero_init_head},
                        {"prompt", a.prompt},
                        {"prompt_quantile", a.prompt_quantile},
                        {"rtg", a.rtg},
                        {"select_closed_loop", a.select_closed_loop},
                        {"select_seed", a.select_seed},
                        {"select_variants", selection_variants},
                        {"steps", tr.steps()},
                        {"wall_time_s", wall}};
    nlohmann::ordered_json losses = nlohmann::json::array();
    for (const auto& r : res.epochs)
      losses.push_back(
          {{"epoch", r.epoch}, {"train_loss", r.train_loss}, {"val_loss", r.val_loss}});
    card["losses"] = losses;
    card["best_val_loss"] = res.best_val;
    if (selector) card["closed_loop_selection"] = selection;
    card["baseline_zero_predictor_mse"] = {{"train", zero_train}, {"val", zero_val}};
    card["evaluation"] = evaluation;
    card["normalisation"] = {{"rtg_scale", norm.rtg_scale},
                             {"best_return", norm.best_return},
                             {"target_return", cfg.target_return},
                             {"rtg_min", norm.rtg_min},
                             {"rtg_max", norm.rtg_max}};
    std::ofstream(fs::path(a.out) / "model_card.json") << card.dump(2) << "\n";
    std::printf(
        "train_dt: %zu epochs (%s), best val %.5f at epoch %d, wall %s\n", res.epochs.size(),
        res.stopped_early ? "early stop" : (res.stopped_by_budget ? "time budget" : "epoch limit"),
        res.best_val, res.best_epoch, fmt_time(wall).c_str());
    std::printf("  wrote %s, %s, %s/steps.csv, %s/model_card.json%s\n", model_path.c_str(),
                csv.c_str(), a.out.c_str(), a.out.c_str(),
                have_png ? (", " + png).c_str() : " (gnuplot failed: no PNG)");
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "\ntrain_dt: " << e.what() << "\n";
    return 1;
  }
}
