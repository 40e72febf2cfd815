// gridshield: needs-hdf5
// SPDX-License-Identifier: MIT
// paper/figures: the paper's figures with our data: ramp KDE/CDF, training curve, eigenvalue plane.
//
//  (a) Per-unit ramps x = (a_t - a_{t-1}) / ramp budget (the plant's 300 MW per control step,
//      so x = ±1 is the edge of the safety envelope) in the offline dataset (`--data FILE`,
//      D4RL HDF5: the `actions` of consecutive steps within an episode) and in the dispatch the
//      shielded delta DT executed over the protocol of docs/evaluation.md#protocol. Gaussian KDE of
//      the signed ramp, zoomed to ±`--kde-zoom-mw` (the paper's ±10 MW), and the empirical CDF of
//      |x| (eval/statistics.hpp). Without a dataset the DT's curves are drawn alone, with a note.
//  (b) Training curve: models/dt/<variant>/loss_curve.csv (train and validation loss per
//      epoch, written by train_dt) for the delta and absolute variants.
//  (c) Eigenvalue plane of the open-loop plant (power/small_signal.hpp: A = f_x - f_y g_y^-1
//      g_x at the initial operating point), base case and 30 % low inertia, 0.1-2.5 Hz band.
#include <hdf5.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "format.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/eval/statistics.hpp"
#include "gridshield/io/hdf5_dataset.hpp"
#include "gridshield/npcc/dt_policy.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/power/small_signal.hpp"
#include "stage_probe.hpp"

using namespace gridshield;
namespace fs = std::filesystem;

namespace {

struct Args {
  std::string out = "results/figures";
  std::string data;    // D4RL HDF5 dataset; empty: the DT's curves alone
  std::string models;  // empty: the shipped models (paper::models_dir)
  int episodes = 22;
  int steps = 400;
  double zoom_mw = 10.0;
  double low_inertia = 0.30;
  bool physical = false;
  bool skip_dt = false;
};

constexpr const char* kAbout =
    "  (a) KDE and CDF of per-unit ramps (change per step / 300 MW ramp budget): offline\n"
    "      dataset vs the shielded delta DT's executed dispatch over the episodes of\n"
    "      docs/evaluation.md#protocol;\n"
    "  (b) training curve from models/dt/<variant>/loss_curve.csv;\n"
    "  (c) open-loop eigenvalue plane, base case and 30 % low inertia.";

using paper::fmt;

/// Signed ramps / budget between consecutive steps of each episode of a D4RL HDF5 dataset.
/// Reads only `actions`, `terminals` and `timeouts` (the observations of a 12 h dataset are
/// 1.2 GB and not needed here), with the dataset reader's own helpers.
std::vector<double> dataset_ramps(const std::string& path, double budget_mw, Index& units,
                                  Index& steps, Index& episodes) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  io::detail::H5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) throw LoadError(path + ": cannot open as HDF5");
  std::vector<hsize_t> sa;
  const auto a = io::detail::h5_floats(path, file.get(), "actions", sa);
  if (sa.size() != 2) throw LoadError(path + ": dataset 'actions' is not [N, A]");
  const auto term = io::detail::h5_flags(path, file.get(), "terminals");
  const auto tout = io::detail::h5_flags(path, file.get(), "timeouts");
  const auto n = static_cast<std::size_t>(sa[0]), m = static_cast<std::size_t>(sa[1]);
  if (term.size() != n || tout.size() != n)
    throw LoadError(path + ": 'terminals'/'timeouts' do not have " + std::to_string(n) +
                    " entries");
  units = static_cast<Index>(m);
  steps = static_cast<Index>(n);
  episodes = 0;
  std::vector<double> out;
  out.reserve(n * m);
  bool first = true;
  for (std::size_t t = 0; t < n; ++t) {
    if (first) ++episodes;
    if (!first) {
      for (std::size_t i = 0; i < m; ++i) {
        const double d =
            static_cast<double>(a[t * m + i]) - static_cast<double>(a[(t - 1) * m + i]);
        if (!std::isfinite(d))
          throw LoadError(path + ": non-finite action at step " + std::to_string(t));
        out.push_back(d / budget_mw);
      }
    }
    first = term[t] != 0 || tout[t] != 0;  // the next step starts a new episode
  }
  return out;
}

/// Ramps of the shielded delta DT's executed dispatch over the protocol (per unit and step).
std::vector<double> dt_ramps(const Args& args, const std::string& models,
                             const power::Npcc140PlantConfig& cfg, double budget_mw,
                             double& fallback_share, std::string& model_path) {
  model_path = npcc::default_dt_model_path("delta", models);
  const auto weights = npcc::load_dt_weights(model_path);
  power::Npcc140Plant probe(cfg);
  auto eps = paper::protocol_subset(probe.network(), args.episodes);
  std::vector<double> out;
  std::size_t fb = 0, total = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t e = 0; e < eps.size(); ++e) {
    eps[e].steps = args.steps;
    power::Npcc140Plant plant(cfg);
    const VecX sp0 = plant.setpoints();
    const auto reward = npcc::make_reward_model(plant);
    auto shield = npcc::make_shield(plant, npcc::make_dt_policy(plant, weights, reward));
    const auto tr = eval::run_episode(plant, shield, eps[e]);
    for (int k = 0; k < tr.steps; ++k)
      for (Index i = 0; i < tr.dispatch_mw.cols(); ++i) {
        const double prev = k == 0 ? sp0[i] : tr.dispatch_mw(k - 1, i);
        out.push_back((tr.dispatch_mw(k, i) - prev) / budget_mw);
      }
    for (auto f : tr.fallback) fb += f;
    total += tr.fallback.size();
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::fprintf(stderr, "\r  (a) DT episode %zu/%zu (%s) %.0f s elapsed     ", e + 1, eps.size(),
                 eps[e].name.c_str(), el);
  }
  std::fprintf(stderr, "\n");
  fallback_share = total ? static_cast<double>(fb) / static_cast<double>(total) : 0.0;
  return out;
}

/// KDE on [-zoom, zoom] with a grid fine enough for the bandwidth (binned), and the CDF of |x|
/// on a log grid; written as columns of DIR/ramps_<stem>.csv. Returns the Markdown row.
struct RampCurves {
  eval::Density kde;
  std::vector<double> cdf_x, cdf;
  std::vector<double> abs_sorted;
};

RampCurves ramp_curves(const std::vector<double>& x, double zoom) {
  RampCurves r;
  const double h = eval::silverman_bandwidth(x);
  // at least 4 grid steps per bandwidth, so the linear binning is accurate (<= 200001 points)
  const auto points =
      static_cast<std::size_t>(std::clamp(std::ceil(2 * zoom / h * 4.0) + 1, 801.0, 200001.0));
  r.kde = eval::kde_gaussian(x, -zoom, zoom, points, h, true);
  r.abs_sorted.reserve(x.size());
  for (double v : x) r.abs_sorted.push_back(std::abs(v));
  std::sort(r.abs_sorted.begin(), r.abs_sorted.end());
  for (int i = 0; i <= 240; ++i) r.cdf_x.push_back(std::pow(10.0, -6.0 + 6.5 * i / 240.0));
  r.cdf = eval::ecdf_at(r.abs_sorted, r.cdf_x);
  return r;
}

/// Reads a train_dt loss_curve.csv: epoch, train_loss, val_loss columns by header name.
bool read_loss_curve(const fs::path& p, std::vector<double>& ep, std::vector<double>& tr,
                     std::vector<double>& va) {
  std::ifstream in(p);
  if (!in) return false;
  std::string line;
  if (!std::getline(in, line)) throw LoadError(p.string() + ": empty file");
  std::vector<std::string> cols;
  {
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cols.push_back(c);
  }
  auto col = [&](const char* name) {
    const auto it = std::find(cols.begin(), cols.end(), name);
    if (it == cols.end()) throw LoadError(p.string() + ": no column '" + name + "' in the header");
    return static_cast<std::size_t>(it - cols.begin());
  };
  const std::size_t ce = col("epoch"), ct = col("train_loss"), cv = col("val_loss");
  int lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
    if (f.size() < cols.size())
      throw LoadError(p.string() + ":" + std::to_string(lineno) + ": " + std::to_string(f.size()) +
                      " fields, expected " + std::to_string(cols.size()));
    try {
      ep.push_back(std::stod(f[ce]));
      tr.push_back(std::stod(f[ct]));
      va.push_back(std::stod(f[cv]));
    } catch (const std::exception&) {
      throw LoadError(p.string() + ":" + std::to_string(lineno) + ": not a number");
    }
  }
  return true;
}

/// (a) The ramp KDE and CDF of the dataset and of the shielded DT: CSVs, PNGs, the Markdown.
std::string ramps_section(const Args& args, const std::string& models,
                          const power::Npcc140PlantConfig& cfg, double budget) {
  std::string md;
  const double zoom = args.zoom_mw / budget;
  // ---- (a) ramps ----------------------------------------------------------------------
  md += "### (a) Per-unit ramps: offline dataset vs the shielded delta DT\n\n";
  md += "x = change of a unit's setpoint per control step / ramp budget (" + fmt("%.0f", budget) +
        " MW), so |x| = 1 is the edge of the envelope. KDE: Gaussian, Silverman bandwidth, "
        "linear binning, window ±" +
        fmt("%g", args.zoom_mw) +
        " MW, normalised by all samples (the mass outside the window is reported).\n\n";
  struct Series {
    std::string name, stem;
    std::vector<double> x;
  };
  std::vector<Series> series;
  if (args.data.empty() || !fs::exists(args.data)) {
    const std::string why = args.data.empty() ? "no --data given" : "no file " + args.data;
    md += "Dataset: skipped (" + why + "); the DT's curves are shown alone.\n\n";
    std::fprintf(stderr, "note: (a) dataset skipped: %s\n", why.c_str());
  } else {
    Index u = 0, n = 0, ne = 0;
    std::fprintf(stderr, "  (a) reading %s...\n", args.data.c_str());
    auto x = dataset_ramps(args.data, budget, u, n, ne);
    md += "Dataset " + args.data + ": " + std::to_string(n) + " steps, " + std::to_string(ne) +
          " episodes, " + std::to_string(u) + " units, " + std::to_string(x.size()) + " ramps.\n\n";
    series.push_back({"dataset (PID + OU behaviour)", "dataset", std::move(x)});
  }
  if (!args.skip_dt) {
    double fb = 0;
    std::string mp;
    auto x = dt_ramps(args, models, cfg, budget, fb, mp);
    md += "DT: " + mp + ", shielded, " + std::to_string(args.episodes) + " protocol episodes x " +
          std::to_string(args.steps) + " steps, executed dispatch (fallback acted on " +
          fmt("%.1f", 100 * fb) + " % of steps), " + std::to_string(x.size()) + " ramps.\n\n";
    series.push_back({"shielded delta DT (executed)", "dt", std::move(x)});
  }
  if (!series.empty()) {
    md += "| Series | samples | bandwidth (MW) | mass in ±" + fmt("%g", args.zoom_mw) +
          " MW | |Δ| ≤ 1 MW | ≤ 10 MW | ≤ 100 MW | ≤ budget | median |Δ| (MW) | p99 |Δ| (MW) | "
          "max |Δ| (MW) |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|\n";
    std::string plot_kde, plot_cdf;
    for (const auto& s : series) {
      if (s.x.size() < 2) {
        md += "| " + s.name + " | " + std::to_string(s.x.size()) + " | too few samples |\n";
        continue;
      }
      const auto c = ramp_curves(s.x, zoom);
      {
        std::ofstream f(args.out + "/ramps_kde_" + s.stem + ".csv");
        f << "x_per_budget,x_mw,density_per_budget\n";
        for (std::size_t i = 0; i < c.kde.x.size(); ++i)
          f << c.kde.x[i] << "," << c.kde.x[i] * budget << "," << c.kde.density[i] << "\n";
      }
      {
        std::ofstream f(args.out + "/ramps_cdf_" + s.stem + ".csv");
        f << "abs_x_per_budget,abs_x_mw,cdf\n";
        for (std::size_t i = 0; i < c.cdf_x.size(); ++i)
          f << c.cdf_x[i] << "," << c.cdf_x[i] * budget << "," << c.cdf[i] << "\n";
      }
      const std::span<const double> as(c.abs_sorted);
      const std::vector<double> at{1.0 / budget, 10.0 / budget, 100.0 / budget, 1.0};
      const auto F = eval::ecdf_at(as, at);
      md += "| " + s.name + " | " + std::to_string(s.x.size()) + " | " +
            fmt("%.3g", c.kde.bandwidth * budget) + " | " + fmt("%.3f", c.kde.mass_inside) + " | " +
            fmt("%.4f", F[0]) + " | " + fmt("%.4f", F[1]) + " | " + fmt("%.4f", F[2]) + " | " +
            fmt("%.4f", F[3]) + " | " + fmt("%.3g", eval::quantile_sorted(as, 0.5) * budget) +
            " | " + fmt("%.3g", eval::quantile_sorted(as, 0.99) * budget) + " | " +
            fmt("%.3g", as.back() * budget) + " |\n";
      plot_kde += std::string(plot_kde.empty() ? "" : ", ") + "'" + args.out + "/ramps_kde_" +
                  s.stem + ".csv' using 2:3 with lines lw 2 title '" + s.name + "'";
      plot_cdf += std::string(plot_cdf.empty() ? "" : ", ") + "'" + args.out + "/ramps_cdf_" +
                  s.stem + ".csv' using 2:3 with lines lw 2 title '" + s.name + "'";
    }
    if (!plot_kde.empty()) {
      paper::gnuplot(
          args.out, "ramps_kde",
          "set terminal pngcairo size 900,550\nset output '" + args.out +
              "/ramps_kde.png'\nset datafile separator ','\nset key autotitle columnhead\n"
              "set xlabel 'setpoint change per step (MW; budget ±" +
              fmt("%.0f", budget) +
              " MW)'\nset ylabel 'density (per unit of the budget)'\nset grid\n"
              "set title 'KDE of per-unit ramps, zoomed to ±" +
              fmt("%g", args.zoom_mw) + " MW'\nplot " + plot_kde + "\n");
      paper::gnuplot(args.out, "ramps_cdf",
                     "set terminal pngcairo size 900,550\nset output '" + args.out +
                         "/ramps_cdf.png'\nset datafile separator ','\nset key autotitle "
                         "columnhead\nset logscale x\n"
                         "set xlabel '|setpoint change| per step (MW)'\nset ylabel 'CDF'\n"
                         "set yrange [0:1.02]\nset grid\nset key left top\n"
                         "set arrow from " +
                         fmt("%g", budget) + ",0 to " + fmt("%g", budget) +
                         ",1.02 nohead dt 2 lc 'red'\n"
                         "set title 'CDF of |per-unit ramp| (dashed: ramp budget)'\nplot " +
                         plot_cdf + "\n");
    }
  }

  return md;
}

/// (b) The training curves of the shipped DT variants (their loss_curve.csv).
std::string training_section(const Args& args, const std::string& models) {
  std::string md;
  // ---- (b) training curve -------------------------------------------------------------
  md += "\n### (b) Training curve\n\n";
  std::string plot_loss;
  {
    std::ofstream all(args.out + "/training_curve.csv");
    all << "variant,epoch,train_loss,val_loss\n";
    for (const std::string v : {"delta", "absolute"}) {
      const fs::path p =
          fs::path(npcc::default_dt_model_path(v, models)).parent_path() / "loss_curve.csv";
      std::vector<double> ep, tr, va;
      if (!read_loss_curve(p, ep, tr, va)) {
        md += "- " + v + ": no " + p.string() + "\n";
        std::fprintf(stderr, "note: (b) no %s\n", p.string().c_str());
        continue;
      }
      md += "- " + v + " (" + p.string() + "): " + std::to_string(ep.size()) + " epochs";
      if (!va.empty()) {
        const auto best = std::min_element(va.begin(), va.end()) - va.begin();
        md += ", best validation loss " + fmt("%.5f", va[static_cast<std::size_t>(best)]) +
              " at epoch " + fmt("%.0f", ep[static_cast<std::size_t>(best)]) +
              "; train/val per epoch: ";
        for (std::size_t k = 0; k < ep.size(); ++k)
          md += (k ? ", " : "") + fmt("%.0f", ep[k]) + ": " + fmt("%.4f", tr[k]) + "/" +
                fmt("%.4f", va[k]);
      }
      md += "\n";
      for (std::size_t k = 0; k < ep.size(); ++k)
        all << v << "," << ep[k] << "," << tr[k] << "," << va[k] << "\n";
      plot_loss += std::string(plot_loss.empty() ? "" : ", ") + "'" + p.string() +
                   "' using 'epoch':'train_loss' with linespoints title '" + v + " train', '" +
                   p.string() + "' using 'epoch':'val_loss' with linespoints title '" + v +
                   " validation'";
    }
  }
  if (!plot_loss.empty())
    paper::gnuplot(
        args.out, "training_curve",
        "set terminal pngcairo size 900,550\nset output '" + args.out +
            "/training_curve.png'\nset datafile separator ','\nset key autotitle columnhead\nset "
            "logscale y\n"
            "set xlabel 'epoch'\nset ylabel 'loss (MSE on normalised action + ramp term)'\n"
            "set grid\nset title 'DT training curve'\nplot " +
            plot_loss + "\n");

  return md;
}

/// (c) The open-loop eigenvalues of the base case and of 30 % low inertia.
std::string eigen_section(const Args& args, const power::Npcc140PlantConfig& cfg) {
  std::string md;
  // ---- (c) eigenvalue plane -----------------------------------------------------------
  md +=
      "\n### (c) Open-loop eigenvalues (0.1-2.5 Hz band)\n\n"
      "| Case | H_sys all (s) | states | modes in band | least-damped mode in band | f (Hz) | ζ "
      "| top participants |\n"
      "|---|---|---|---|---|---|---|---|\n";
  {
    std::ofstream eig(args.out + "/eigenvalues.csv");
    eig << "case,real,imag,freq_hz,damping_ratio,in_band\n";
    eig.precision(10);
    std::string plot_eig;
    for (const double level : {0.0, 0.30}) {
      power::Npcc140PlantConfig c = cfg;
      c.low_inertia_level = level;
      power::Npcc140Plant plant(c);
      std::fprintf(stderr, "  (c) small-signal analysis, low inertia %.0f %%...\n", 100 * level);
      const auto r = power::analyse_small_signal(plant.dae(), plant.dae().x(), plant.dae().y(), 3);
      const std::string name = level == 0 ? "base" : "low_inertia_30";
      const auto band = r.band();
      std::vector<char> in(r.modes.size(), 0);
      for (auto k : band) in[k] = 1;
      for (std::size_t k = 0; k < r.modes.size(); ++k) {
        const auto& m = r.modes[k];
        eig << name << "," << m.lambda.real() << "," << m.lambda.imag() << "," << m.freq_hz << ","
            << m.damping_ratio << "," << int(in[k]) << "\n";
      }
      std::size_t worst = band.empty() ? 0 : band.front();
      for (auto k : band)
        if (r.modes[k].damping_ratio < r.modes[worst].damping_ratio) worst = k;
      std::string parts;
      if (!band.empty())
        for (std::size_t j = 0; j < std::min<std::size_t>(3, r.modes[worst].participation.size());
             ++j)
          parts += (j ? ", " : "") +
                   r.state_names[static_cast<std::size_t>(r.modes[worst].participation[j].first)] +
                   " " + fmt("%.2f", r.modes[worst].participation[j].second);
      md += "| " + std::string(level == 0 ? "base case" : "30 % low inertia") + " | " +
            fmt("%.2f", plant.inertia_after().h_sys_all_s) + " | " +
            std::to_string(r.modes.size()) + " | " + std::to_string(band.size()) + " | " +
            (band.empty() ? std::string("none")
                          : fmt("%.4f", r.modes[worst].lambda.real()) + " ± j" +
                                fmt("%.4f", std::abs(r.modes[worst].lambda.imag()))) +
            " | " + (band.empty() ? "" : fmt("%.4f", r.modes[worst].freq_hz)) + " | " +
            (band.empty() ? "" : fmt("%.4f", r.modes[worst].damping_ratio)) + " | " + parts +
            " |\n";
      plot_eig += std::string(plot_eig.empty() ? "" : ", ") + "'" + args.out +
                  "/eigenvalues.csv' using ((strcol(1) eq '" + name +
                  "' && $6 == 1) ? $2 : 1/0):3 "
                  "with points pt " +
                  (level == 0 ? "1" : "6") + " ps 1.3 title '" +
                  (level == 0 ? "base case" : "30 % low inertia") + "'";
    }
    paper::gnuplot(args.out, "eigenvalues",
                   "set terminal pngcairo size 1000,700\nset output '" + args.out +
                       "/eigenvalues.png'\nset datafile separator ','\nset key autotitle "
                       "columnhead\nset xlabel 'Re λ (1/s)'\n"
                       "set ylabel 'Im λ (rad/s)'\nset grid\nset key left top\n"
                       "set title 'Open-loop electromechanical eigenvalues (0.1-2.5 Hz)'\n"
                       "plot " +
                       plot_eig +
                       ", for [z in '0.02 0.05 0.1'] (x<0 ? -x*sqrt(1-z**2)/z : 1/0) "
                       "with lines dt 2 lc 'gray' notitle\n");
  }

  return md;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  bool quick = false;
  paper::Cli cli("figures", kAbout);
  cli.out(args.out, "ramps_*.csv, training_curve.csv, eigenvalues.csv, *.png, figures.md")
      .quick(quick, "the 2 stress episodes, 100 steps each")
      .option("--data", args.data, "FILE",
              "D4RL HDF5 dataset (gen_dataset); missing: (a) shows the DT alone")
      .option("--episodes", args.episodes, "N", "first N-2 random + 2 stress episodes", 2, 22)
      .option("--steps", args.steps, "N", "control steps per episode", 1, 400)
      .models(args.models)
      .option("--kde-zoom-mw", args.zoom_mw, "MW", "half-width of the KDE window (as the paper)")
      .option("--low-inertia", args.low_inertia, "L", "low-inertia level of the DT runs")
      .physical(args.physical)
      .flag("--no-dt", args.skip_dt, "skip the DT runs in (a)");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  if (quick && !cli.given("--episodes")) args.episodes = 2;
  if (quick && !cli.given("--steps")) args.steps = 100;
  if (!(args.zoom_mw > 0)) return cli.error("--kde-zoom-mw must be > 0");
  try {
    fs::create_directories(args.out);
    const std::string models = paper::models_dir(args.models);
    power::Npcc140PlantConfig cfg;
    cfg.low_inertia_level = args.low_inertia;
    cfg.physical_equivalents = args.physical;
    const double budget = power::Npcc140Plant(cfg).ramp_mw_per_step();
    std::string md = ramps_section(args, models, cfg, budget);
    md += training_section(args, models);
    md += eigen_section(args, cfg);
    std::fputs(md.c_str(), stdout);
    std::ofstream(args.out + "/figures.md") << md;
    std::printf(
        "\nwrote %s/{figures.md, ramps_*.csv, training_curve.csv, eigenvalues.csv, *.png}\n",
        args.out.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "figures: %s\n", e.what());
    return 1;
  }
  return 0;
}
