// gridshield: needs-hdf5
// SPDX-License-Identifier: MIT
// gen_dataset: the offline dataset of docs/dataset.md (PID + OU behaviour, domain randomisation,
// random load steps on the NPCC 140-bus plant) as D4RL-layout HDF5 or safetensors.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "gridshield/data/generator.hpp"
#include "gridshield/io/hdf5_dataset_writer.hpp"

namespace {

const char* kHelp = R"(gen_dataset: offline dataset of docs/dataset.md on the NPCC 140-bus plant.

usage: gen_dataset [options]
  --out PATH           output file (default npcc_12h.h5)
  --format F           hdf5 | safetensors (default: from the extension, .safetensors or .st
                       = safetensors, else hdf5)
  --steps N            total control steps of 0.1 s (default 432000 = 12 h)
  --hours H            total length in hours (alternative to --steps)
  --episode-steps N    steps per episode (default 400 = 40 s)
  --seed S             data seed (default 42; the evaluation protocol uses 31415)
  --ou-sigma X         OU increment std per step in normalised action units (default 0.2)
  --ou-kappa K         normalised action unit, MW per MVA of rating (default 0.05 = 5 %)
  --threads T          worker threads (default 2); the data do not depend on T
  --low-inertia L      plant variant: 0, 0.15, 0.30 (default) or 0.50
  --physical           physical-inertia equivalents variant (default: the data as given)
  --h-sys-all          H_sys target over all 48 machines (default: GENROU machines; the
                       GENCLS equivalents with H = 1000 s dominate the all-machine figure)
  --gzip L             HDF5 deflate level 0..9 (default 0 = uncompressed)
  --csv PATH           per-episode table (parameters, return, steps) as CSV
  --quiet              no progress line
  --help               this text

Episodes of --episode-steps draw load scale U[0.85,1.15], a target H_sys U[3,8] s over GENROU (hit
exactly by a common inertia scale), damping scale U[0.5,1.5], kp U[0.3,0.9], ki U[0.03,0.2],
kd U[0.01,0.08] and 1-3 load steps of +-(50..300) MW; rewards per data/reward.hpp.
)";

std::string git_commit() {
#ifdef GRIDSHIELD_SOURCE_DIR
  const std::string cmd =
      std::string("git -C '") + GRIDSHIELD_SOURCE_DIR + "' rev-parse HEAD 2>/dev/null";
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char buf[128] = {0};
    std::string s;
    if (std::fgets(buf, sizeof buf, p)) s = buf;
    const int rc = pclose(p);
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
    if (rc == 0 && !s.empty()) {
      const std::string dcmd = std::string("git -C '") + GRIDSHIELD_SOURCE_DIR +
                               "' diff --quiet HEAD -- include examples 2>/dev/null";
      if (std::system(dcmd.c_str()) != 0) s += "-dirty";
      return s;
    }
  }
#endif
  return "unknown";
}

std::string fmt_time(double s) {
  if (!(s >= 0) || s > 1e7) return "--";
  char b[32];
  const int m = static_cast<int>(s) / 60;
  std::snprintf(b, sizeof b, "%dm%02ds", m, static_cast<int>(s) - 60 * m);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace gridshield;
  data::GeneratorConfig g;
  std::string out = "npcc_12h.h5", format, csv;
  int threads = 2, gzip = 0;
  bool quiet = false;
  std::string cmdline;
  for (int i = 0; i < argc; ++i) cmdline += (i ? " " : "") + std::string(argv[i]);
  try {
    auto need = [&](int& i) -> std::string {
      if (i + 1 >= argc) throw ConfigError(std::string(argv[i]) + " needs a value");
      return argv[++i];
    };
    for (int i = 1; i < argc; ++i) {
      const std::string k = argv[i];
      if (k == "--help" || k == "-h") {
        std::cout << kHelp;
        return 0;
      } else if (k == "--out")
        out = need(i);
      else if (k == "--format")
        format = need(i);
      else if (k == "--steps")
        g.total_steps = std::stoll(need(i));
      else if (k == "--hours")
        g.total_steps = std::llround(std::stod(need(i)) * 36000.0);
      else if (k == "--episode-steps")
        g.episode_steps = std::stoi(need(i));
      else if (k == "--seed")
        g.seed = std::stoull(need(i));
      else if (k == "--ou-sigma")
        g.ou.sigma = std::stod(need(i));
      else if (k == "--ou-kappa")
        g.ou.kappa = std::stod(need(i));
      else if (k == "--threads")
        threads = std::stoi(need(i));
      else if (k == "--low-inertia")
        g.low_inertia_level = std::stod(need(i));
      else if (k == "--physical")
        g.physical_equivalents = true;
      else if (k == "--h-sys-all")
        g.h_sys_over_all_machines = true;
      else if (k == "--gzip")
        gzip = std::stoi(need(i));
      else if (k == "--csv")
        csv = need(i);
      else if (k == "--quiet")
        quiet = true;
      else
        throw ConfigError("unknown option '" + k + "' (see --help)");
    }
    if (format.empty()) {
      const auto ends = [&](const std::string& x) {
        return out.size() >= x.size() && out.compare(out.size() - x.size(), x.size(), x) == 0;
      };
      format = ends(".safetensors") || ends(".st") ? "safetensors" : "hdf5";
    }
    if (format != "hdf5" && format != "safetensors")
      throw ConfigError("--format must be hdf5 or safetensors, not '" + format + "'");
    if (threads < 1 || threads > 64) throw ConfigError("--threads must be in 1..64");
    if (gzip < 0 || gzip > 9) throw ConfigError("--gzip must be in 0..9");

    std::printf(
        "gen_dataset: %lld steps (%.2f h) in episodes of %d, seed %llu, %d thread(s), "
        "low inertia %.2f%s -> %s (%s)\n",
        static_cast<long long>(g.total_steps), g.total_steps / 36000.0, g.episode_steps,
        static_cast<unsigned long long>(g.seed), threads, g.low_inertia_level,
        g.physical_equivalents ? ", physical equivalents" : "", out.c_str(), format.c_str());
    data::ProgressFn prog;
    if (!quiet)
      prog = [](Index done, Index total, double el) {
        const double rate = el > 0 ? done / el : 0;
        const double eta = rate > 0 ? (total - done) / rate : -1;
        std::fprintf(stderr, "\r  %lld/%lld steps (%5.1f %%)  %7.0f steps/s  elapsed %s  ETA %s   ",
                     static_cast<long long>(done), static_cast<long long>(total),
                     100.0 * done / std::max<Index>(total, 1), rate, fmt_time(el).c_str(),
                     fmt_time(eta).c_str());
        std::fflush(stderr);
      };
    const data::Dataset d = data::generate(g, threads, prog);
    if (!quiet) std::fprintf(stderr, "\n");

    auto attrs = data::provenance(g);
    attrs["git_commit"] = git_commit();
    attrs["command_line"] = cmdline;
    attrs["threads"] = std::to_string(threads);
    attrs["steps"] = std::to_string(d.steps);
    attrs["episodes"] = std::to_string(d.episodes.size());
    attrs["generation_wall_s"] = std::to_string(d.wall_s);
    const auto tw = std::chrono::steady_clock::now();
    if (format == "hdf5")
      io::write_dataset_hdf5(d, out, attrs, gzip);
    else
      data::write_dataset_safetensors(d, out, attrs);
    const double write_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - tw).count();

    // summary
    Index n_term = 0, split_n[3] = {0, 0, 0};
    double rmin = std::numeric_limits<double>::infinity(), rmax = -rmin, rsum = 0, rsq = 0;
    double tf = 0, ta = 0, tc = 0, tp = 0, fmax = 0;
    for (Index t = 0; t < d.steps; ++t) {
      const double r = d.rewards[t];
      rmin = std::min(rmin, r);
      rmax = std::max(rmax, r);
      rsum += r;
      rsq += r * r;
      tf += d.reward_freq[t];
      ta += d.reward_ace[t];
      tc += d.reward_cost[t];
      tp += d.reward_psi[t];
      fmax = std::max(fmax, std::abs(d.f_coi_hz[t] - 60.0));
    }
    std::vector<double> ret(d.episodes.size(), 0.0);
    for (Index t = 0; t < d.steps; ++t)
      ret[static_cast<std::size_t>(d.episode_id[t])] += d.rewards[t];
    for (std::size_t e = 0; e < d.episodes.size(); ++e) {
      n_term += d.episodes[e].terminal ? 1 : 0;
      ++split_n[d.episode_split[e]];
    }
    const double n = static_cast<double>(d.steps);
    const double mean = rsum / n, sd = std::sqrt(std::max(0.0, rsq / n - mean * mean));
    std::vector<double> rs = ret;
    std::sort(rs.begin(), rs.end());
    std::printf(
        "generated %lld steps in %zu episodes (%lld ended early) in %.1f s (%.0f steps/s); "
        "written in %.1f s\n",
        static_cast<long long>(d.steps), d.episodes.size(), static_cast<long long>(n_term),
        d.wall_s, n / d.wall_s, write_s);
    std::printf("split (episodes): train %lld, val %lld, test %lld\n",
                static_cast<long long>(split_n[0]), static_cast<long long>(split_n[1]),
                static_cast<long long>(split_n[2]));
    std::printf("reward per step: mean %.4f, std %.4f, min %.4f, max %.4f\n", mean, sd, rmin, rmax);
    std::printf(
        "mean terms per step: freq %.4f, ace %.4f, cost %.4f, psi %.4f "
        "(weighted: %.4f, %.4f, %.4f, %.4f); max |f - 60| %.4f Hz\n",
        tf / n, ta / n, tc / n, tp / n, g.reward.lambda_f * tf / n, g.reward.lambda_ace * ta / n,
        g.reward.lambda_c * tc / n, g.reward.lambda_v * tp / n, fmax);
    if (!rs.empty())
      std::printf("episode return: min %.2f, median %.2f, max %.2f\n", rs.front(),
                  rs[rs.size() / 2], rs.back());
    std::printf("git %s\n", attrs["git_commit"].c_str());
    if (!csv.empty()) {
      std::ofstream f(csv);
      if (!f) throw LoadError(csv + ": cannot open for writing");
      f << "episode,split,steps,terminal,load_scale,h_sys_target_s,h_sys_base_s,inertia_scale,"
           "damping_scale,kp,ki,kd,n_load_steps,return\n";
      for (std::size_t e = 0; e < d.episodes.size(); ++e) {
        const auto& p = d.episodes[e];
        f << e << ',' << int(d.episode_split[e]) << ',' << p.steps_done << ',' << p.terminal << ','
          << p.load_scale << ',' << p.h_sys_target_s << ',' << p.h_sys_base_s << ','
          << p.inertia_scale << ',' << p.damping_scale << ',' << p.kp << ',' << p.ki << ',' << p.kd
          << ',' << p.events.size() << ',' << ret[e] << '\n';
      }
      std::printf("wrote %s\n", csv.c_str());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gen_dataset: %s\n", e.what());
    return 1;
  }
  return 0;
}
