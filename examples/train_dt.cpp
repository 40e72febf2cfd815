// gridshield: needs-hdf5
// SPDX-License-Identifier: MIT
// train_dt: trains the Decision Transformer (docs/dt.md#training) on an offline dataset
// (docs/dataset.md).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gridshield/dt/config.hpp"
#include "gridshield/dt/train/dataset.hpp"
#include "gridshield/dt/train/fit.hpp"
#include "gridshield/dt/train/trainer.hpp"
#include "gridshield/dt/train/weights_adapter.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/io/hdf5_dataset.hpp"

namespace dtt = gridshield::dt::train;
namespace fs = std::filesystem;

namespace {

const char* kUsage =
    R"(train_dt: train the Decision Transformer (docs/dt.md#training) on an offline dataset.

usage: train_dt --data FILE --out DIR [options]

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
  --help              this text
)";

struct Args {
  std::string data, out, init, activation = "gelu_tanh", action_mode = "delta";
  int epochs = 50, patience = 5, threads = 2;
  long batch = 64, max_steps = 0, val_max = 8192, layers = 6, heads = 8, d_model = 256,
       context = 32, max_timestep = 4096, warmup = 0;
  std::uint64_t seed = 0;
  double fraction = 1.0, lr = 3e-4, wd = 0.01, dropout = 0.1, lambda = -1, clip = 0.25;
  double rtg_quantile = 0.5, max_minutes = 0;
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
    else
      throw std::runtime_error("unknown option " + k + " (see --help)");
  }
  if (a.data.empty() || a.out.empty()) throw std::runtime_error("--data and --out are required");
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

}  // namespace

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
    const double zero_train = dtt::zero_predictor_mse(wd, dims, train_w);
    const double zero_val = dtt::zero_predictor_mse(wd, dims, val_w);
    std::printf("  baseline: the constant-0 predictor (%s) has MSE %.5f on train, %.5f on val\n",
                absolute ? "mean setpoint" : "no change", zero_train, zero_val);
    std::printf(
        "  model: %ld layers, %ld heads, d=%ld, K=%ld, %ld parameters; %zu train / %zu "
        "val windows, fraction %.3g, batch %ld, %d threads\n",
        cfg.n_layer, cfg.n_head, cfg.d_model, cfg.context, layout.size(), train_w.size(),
        val_w.size(), a.fraction, a.batch, a.threads);

    dtt::FitConfig fc;
    fc.max_epochs = a.epochs;
    fc.patience = a.patience;
    fc.batch = a.batch;
    fc.fraction = a.fraction;
    fc.val_max = a.val_max;
    fc.max_steps_per_epoch = a.max_steps;
    fc.seed = a.seed;
    fc.max_wall_s = 60.0 * a.max_minutes;

    const std::string model_path = (fs::path(a.out) / "model.safetensors").string();
    std::ofstream steps_csv(fs::path(a.out) / "steps.csv");
    steps_csv << "step,epoch,loss,grad_norm\n";
    std::ofstream curve(fs::path(a.out) / "loss_curve.csv");
    curve << "epoch,steps,train_loss,train_mse,train_ramp,val_loss,val_mse,wall_s\n";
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
            << r.train_ramp << ',' << r.val_loss << ',' << r.val_mse << ',' << r.wall_s << '\n';
      curve.flush();
      std::printf("\n  epoch %d: train %.5f  val %.5f%s  (%s)\n", r.epoch, r.train_loss, r.val_loss,
                  best ? "  *best, saved" : "", fmt_time(r.wall_s).c_str());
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
