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
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gridshield/dt/config.hpp"
#include "gridshield/dt/train/dataset.hpp"
#include "gridshield/dt/train/evaluate.hpp"
#include "gridshield/dt/train/fit.hpp"
#include "gridshield/dt/train/trainer.hpp"
#include "gridshield/dt/train/weights_adapter.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/io/hdf5_dataset.hpp"
#include "gridshield/power/npcc140_case.hpp"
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
  --seed S            seed of the split, window order, initial weights and dropout (default 0)
  --fraction F        share of the training windows used, 0 < F <= 1 (default 1)
  --max-steps N       cap on steps per epoch (default 0 = full pass)
  --val-max N         validation windows per epoch (default 8192; 0 = all)
  --lr X              AdamW learning rate (default 3e-4)
  --weight-decay X    AdamW decoupled weight decay on Linear weights (default 0.01)
  --dropout X         dropout probability (default 0.1)
  --lambda-ramp X     ramp penalty weight on mean(pred_delta^2) (default 0.01; 0 with
                      --action-mode absolute)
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
  double rtg_quantile = 0.5, max_minutes = 0, event_mw = 5.0;
  bool action_tanh = true, keep_terminal = false;
};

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
    else
      throw std::runtime_error("unknown option " + k + " (see --help)");
  }
  if (a.data.empty() || (a.out.empty() && a.evaluate_only.empty()))
    throw std::runtime_error("--data and --out (or --evaluate-only) are required");
  if (!(a.event_mw > 0)) throw std::runtime_error("--event-mw must be > 0");
  if (a.action_mode != "delta" && a.action_mode != "absolute")
    throw std::runtime_error("--action-mode must be delta or absolute");
  if (a.lambda < 0) a.lambda = a.action_mode == "absolute" ? 0.0 : 0.01;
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
/// of another shape get one area "all" and no probe inputs (the probe is then a constant).
dtt::EvaluationSetup evaluation_setup(const dtt::OfflineDataset& ds, double event_mw) {
  dtt::EvaluationSetup s;
  s.event_threshold_mw = event_mw;
  const auto net = gridshield::power::npcc140_network();
  const auto lay = gridshield::power::observation_layout(net);
  if (ds.state_dim != lay.size || ds.act_dim != net.n_gen()) return s;
  auto area_of_bus = [&](gridshield::Index b) {
    return net.area_index(net.buses[static_cast<std::size_t>(b)].area);
  };
  for (std::size_t a = 0; a < net.areas.size(); ++a) {
    dtt::AreaProbeInputs in;
    in.name = net.areas[a].name;
    while (!in.name.empty() && in.name.back() == ' ') in.name.pop_back();
    const auto ai = static_cast<gridshield::Index>(a);
    for (gridshield::Index g = 0; g < net.n_gen(); ++g)
      if (area_of_bus(net.generators[static_cast<std::size_t>(g)].bus) == ai) in.units.push_back(g);
    in.ace = lay.ace + ai;
    in.freq = lay.f_coi;
    for (gridshield::Index k = 0; k < net.n_branch(); ++k) {
      const auto& br = net.branches[static_cast<std::size_t>(k)];
      const auto af = area_of_bus(br.from), at = area_of_bus(br.to);
      if (af != at && (af == ai || at == ai)) in.ties.push_back(lay.p_branch + k);
    }
    s.areas.push_back(std::move(in));
  }
  return s;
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

/// --evaluate-only: the checkpoint and the baselines on the windows a training run with the same
/// data, seed and window options validates on, and on the test windows.
int evaluate_only(const Args& a, const dtt::OfflineDataset& ds,
                  const std::vector<dtt::Episode>& eps, const dtt::EpisodeSplit& split) {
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
  const dtt::Evaluator ev(ds, eps, z, wd, dims, evaluation_setup(ds, a.event_mw));
  std::printf("train_dt --evaluate-only %s (%s mode, K=%ld)\n", a.evaluate_only.c_str(),
              cfg.action_mode == gridshield::dt::ActionMode::absolute ? "absolute" : "delta",
              static_cast<long>(cfg.context));
  const auto probe = ev.fit_probe(train_w, chosen.val);
  dtt::TrainerConfig tc;
  tc.dropout = 0.0;
  tc.threads = a.threads;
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
    const dtt::OfflineDataset ds = (ends_with(a.data, ".h5") || ends_with(a.data, ".hdf5"))
                                       ? gridshield::io::load_dataset_hdf5(a.data)
                                       : dtt::load_dataset_safetensors(a.data);
    const auto eps = dtt::split_episodes(ds);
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
    if (!a.evaluate_only.empty()) return evaluate_only(a, ds, eps, split);
    const bool absolute = a.action_mode == "absolute";
    dtt::NormalisationOptions nopt;
    nopt.mode = absolute ? gridshield::dt::ActionMode::absolute : gridshield::dt::ActionMode::delta;
    nopt.rtg_quantile = a.rtg_quantile;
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
    cfg.validate("train_dt");
    const auto dims = dtt::dims_from_config(cfg);
    const dtt::ParamLayout layout(dims);
    const auto init = a.init.empty()
                          ? gridshield::dt::Weights::random(cfg, static_cast<std::uint32_t>(a.seed))
                          : gridshield::dt::Weights::load(a.init);
    dtt::TrainerConfig tc;
    tc.adamw.lr = a.lr;
    tc.adamw.weight_decay = a.wd;
    tc.dropout = a.dropout;
    tc.lambda_ramp = a.lambda;
    tc.grad_clip = a.clip;
    tc.warmup_steps = a.warmup;
    tc.seed = a.seed;
    tc.threads = a.threads;
    dtt::Trainer<float> tr(dims, tc, a.batch, dtt::params_from_weights<float>(init, layout));
    const dtt::WindowData wd(ds, dims, norm, eps);
    const auto train_w = wd.windows(eps, split.train);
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
    const dtt::Evaluator ev(ds, eps, norm, wd, dims, evaluation_setup(ds, a.event_mw));
    const auto probe = ev.fit_probe(train_w, chosen.val);
    const auto base_val = ev.evaluate(chosen.val, probe, a.batch);
    const double zero_train = dtt::zero_predictor_mse(wd, dims, train_w);
    const double zero_val = base_val.at("no change").mse;
    std::printf(
        "  baseline: the constant-0 predictor (%s) has MSE %.5f on all train windows, %.5f on "
        "the %zu validation windows\n",
        absolute ? "mean setpoint" : "no change", zero_train, zero_val, chosen.val.size());
    print_report("baselines on the validation windows", base_val);
    const double repeat_val = base_val.at("repeat last").mse;
    const double ridge_val = base_val.at("ridge probe").mse;
    std::printf(
        "  model: %ld layers, %ld heads, d=%ld, K=%ld, %ld parameters; %zu train / %zu "
        "val windows (validated on %zu), fraction %.3g, batch %ld, %d threads\n",
        cfg.n_layer, cfg.n_head, cfg.d_model, cfg.context, layout.size(), train_w.size(),
        val_w.size(), chosen.val.size(), a.fraction, a.batch, a.threads);

    const std::string model_path = (fs::path(a.out) / "model.safetensors").string();
    std::ofstream steps_csv(fs::path(a.out) / "steps.csv");
    steps_csv << "step,epoch,loss,grad_norm\n";
    std::ofstream curve(fs::path(a.out) / "loss_curve.csv");
    curve << "epoch,steps,train_loss,train_mse,train_ramp,val_loss,val_mse,wall_s,"
             "val_mse_no_change,val_mse_repeat_last,val_mse_ridge\n";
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
            << zero_val << ',' << repeat_val << ',' << ridge_val << '\n';
      curve.flush();
      std::printf(
          "\n  epoch %d: train %.5f  val %.5f%s  (%s)\n    val MSE on the same %zu windows: model "
          "%.5f | no change %.5f | repeat last %.5f | ridge probe %.5f\n",
          r.epoch, r.train_loss, r.val_loss, best ? "  *best, saved" : "",
          fmt_time(r.wall_s).c_str(), chosen.val.size(), r.val_mse, zero_val, repeat_val,
          ridge_val);
      if (best) {
        nlohmann::ordered_json info{{"epoch", r.epoch},
                                    {"val_loss", r.val_loss},
                                    {"train_loss", r.train_loss},
                                    {"seed", a.seed},
                                    {"command", command}};
        save(tr.params(), info);
      }
    };
    const auto res = dtt::fit(tr, wd, train_w, val_w, fc, on_step, on_epoch);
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
                        {"batch", a.batch},
                        {"lr", a.lr},
                        {"weight_decay", a.wd},
                        {"dropout", a.dropout},
                        {"lambda_ramp", a.lambda},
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
                        {"steps", tr.steps()},
                        {"wall_time_s", wall}};
    nlohmann::ordered_json losses = nlohmann::json::array();
    for (const auto& r : res.epochs)
      losses.push_back(
          {{"epoch", r.epoch}, {"train_loss", r.train_loss}, {"val_loss", r.val_loss}});
    card["losses"] = losses;
    card["best_val_loss"] = res.best_val;
    card["baseline_zero_predictor_mse"] = {{"train", zero_train}, {"val", zero_val}};
    card["evaluation"] = evaluation;
    card["normalisation"] = {{"rtg_scale", norm.rtg_scale},
                             {"best_return", norm.best_return},
                             {"target_return", norm.target_return}};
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
