// gridshield: needs-hdf5
// SPDX-License-Identifier: MIT
// gen_dataset: the offline dataset of docs/dataset.md (a behaviour mix, by default PID + OU alone;
// domain randomisation; random load steps and ramps on the NPCC 140-bus plant; the tuned AGC's
// reference actions) as D4RL-layout HDF5 or safetensors, with per-behaviour outcome statistics.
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
  --physical-fraction F  share of the episodes on the physical-inertia variant, drawn per
                       episode, the others as given (default 0; infos/physical_equivalents
                       and episodes/physical_equivalents record it; train_dt replays each
                       episode's own variant)
  --h-sys-all          H_sys target over all 48 machines (default: GENROU machines; the
                       GENCLS equivalents with H = 1000 s dominate the all-machine figure)
  --behaviours LIST    behaviour mix, NAME:WEIGHT[:NOISE_PROB],... with NAME one of pid_ou,
                       tuned_agc, random_agc, lqr_ace, mpc (default pid_ou:1, the legacy
                       behaviour; NOISE_PROB, the probability of OU exploration noise, default
                       0.5; pid_ou always has it); e.g. mpc:1,lqr_ace:1,tuned_agc:1,random_agc:1
  --random-agc KP_LO:KP_HI:KI_LO:KI_HI:TF_LO:TF_HI
                       log-uniform ranges of the random AGC (default 0.02:1.5:0.02:1:0.1:5);
                       every draw is certified on the episode's plant
  --load-steps MIN:MAX load steps per episode (default 1:3)
  --load-step-mw LO:HI size of one load step, MW, times the load scale (default 50:300)
  --ramps MIN:MAX      load ramps per episode (default 0:0)
  --ramp-mw LO:HI      total change of one ramp, MW, times the load scale (default 100:400)
  --ramp-s LO:HI       duration of one ramp, s (default 5:20), a staircase every 0.5 s
  --reference-rewards  also run the tuned AGC alone on every episode (same draws and
                       disturbances) and record its per-step rewards (infos/reference_reward,
                       episodes/reference_return, ...): the relative return-to-go of
                       train_dt --rtg relative (docs/dt.md#relative-return-to-go)
  --gzip L             HDF5 deflate level 0..9 (default 0 = uncompressed)
  --csv PATH           per-episode table (parameters, return, steps) as CSV
  --quiet              no progress line
  --help               this text

Episodes of --episode-steps draw load scale U[0.85,1.15], a target H_sys U[3,8] s over GENROU (hit
exactly by a common inertia scale), damping scale U[0.5,1.5], kp U[0.3,0.9], ki U[0.03,0.2],
kd U[0.01,0.08] and 1-3 load steps of +-(50..300) MW; rewards per data/reward.hpp. Every step
also records the tuned AGC's setpoints (infos/reference_action); every episode its behaviour
(episodes/behaviour, codes in the root attribute episodes.behaviour_codes).
)";

/// "LO:HI" (or more fields) as numbers; throws naming the option.
std::vector<double> split_numbers(const std::string& opt, const std::string& v, std::size_t n) {
  std::vector<double> out;
  std::size_t b = 0;
  while (true) {
    const std::size_t e = v.find(':', b);
    const std::string tok = v.substr(b, e == std::string::npos ? std::string::npos : e - b);
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(tok, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != tok.size())
      throw gridshield::ConfigError(opt + ": '" + tok + "' is not a number");
    out.push_back(x);
    if (e == std::string::npos) break;
    b = e + 1;
  }
  if (out.size() != n)
    throw gridshield::ConfigError(opt + " needs " + std::to_string(n) +
                                  " numbers separated by ':', got '" + v + "'");
  return out;
}

/// --behaviours NAME:WEIGHT[:NOISE],...
void parse_behaviours(const std::string& v, gridshield::data::GeneratorConfig& g) {
  using namespace gridshield;
  g.behaviour_weight.fill(0.0);
  std::size_t b = 0;
  while (b <= v.size()) {
    const std::size_t e = v.find(',', b);
    const std::string item = v.substr(b, e == std::string::npos ? std::string::npos : e - b);
    const std::size_t c = item.find(':');
    const auto kind = data::behaviour_from_string(item.substr(0, c));
    if (!kind)
      throw ConfigError("--behaviours: unknown behaviour '" + item.substr(0, c) +
                        "' (pid_ou, tuned_agc, random_agc, lqr_ace, mpc)");
    const auto k = static_cast<std::size_t>(*kind);
    const std::string rest = c == std::string::npos ? "1" : item.substr(c + 1);
    const auto nums =
        split_numbers("--behaviours " + item, rest, rest.find(':') == std::string::npos ? 1 : 2);
    g.behaviour_weight[k] = nums[0];
    if (nums.size() == 2) g.noise_probability[k] = nums[1];
    if (e == std::string::npos) break;
    b = e + 1;
  }
}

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
      else if (k == "--physical-fraction")
        g.physical_fraction = std::stod(need(i));
      else if (k == "--h-sys-all")
        g.h_sys_over_all_machines = true;
      else if (k == "--behaviours")
        parse_behaviours(need(i), g);
      else if (k == "--random-agc") {
        const auto v = split_numbers(k, need(i), 6);
        g.random_agc.kp_lo = v[0];
        g.random_agc.kp_hi = v[1];
        g.random_agc.ki_lo = v[2];
        g.random_agc.ki_hi = v[3];
        g.random_agc.filter_lo_s = v[4];
        g.random_agc.filter_hi_s = v[5];
      } else if (k == "--load-steps") {
        const auto v = split_numbers(k, need(i), 2);
        g.min_load_steps = static_cast<int>(v[0]);
        g.max_load_steps = static_cast<int>(v[1]);
      } else if (k == "--load-step-mw") {
        const auto v = split_numbers(k, need(i), 2);
        g.load_step_mw = {v[0], v[1]};
      } else if (k == "--ramps") {
        const auto v = split_numbers(k, need(i), 2);
        g.min_load_ramps = static_cast<int>(v[0]);
        g.max_load_ramps = static_cast<int>(v[1]);
      } else if (k == "--ramp-mw") {
        const auto v = split_numbers(k, need(i), 2);
        g.load_ramp_mw = {v[0], v[1]};
      } else if (k == "--ramp-s") {
        const auto v = split_numbers(k, need(i), 2);
        g.load_ramp_s = {v[0], v[1]};
      } else if (k == "--reference-rewards")
        g.reference_rewards = true;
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

    char share[96] = "";
    if (g.physical_equivalents)
      std::snprintf(share, sizeof share, ", physical equivalents");
    else if (g.physical_fraction > 0)
      std::snprintf(share, sizeof share, ", physical-inertia variant on %.0f %% of the episodes",
                    100.0 * g.physical_fraction);
    std::printf(
        "gen_dataset: %lld steps (%.2f h) in episodes of %d, seed %llu, %d thread(s), "
        "low inertia %.2f%s -> %s (%s)\n",
        static_cast<long long>(g.total_steps), g.total_steps / 36000.0, g.episode_steps,
        static_cast<unsigned long long>(g.seed), threads, g.low_inertia_level, share, out.c_str(),
        format.c_str());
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
    std::printf("at this rate 432,000 steps (the 12 h dataset) would take %.0f s (%.1f h)\n",
                432000.0 * d.wall_s / n, 432000.0 * d.wall_s / n / 3600.0);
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
    // per behaviour: episodes, return and ACE integrals (mean, min, max), full-length episodes
    std::printf(
        "per behaviour (full-length episodes; ACE integral = sum_t sum_a |ACE_a| dt, MW s, with "
        "the observed (paper) bias and with B_a = beta_a):\n");
    std::printf("  %-11s %5s %5s | %-29s | %-29s | %-29s\n", "behaviour", "eps", "noisy",
                "return mean [min, max]", "ACE paper B mean [min, max]",
                "ACE B=beta mean [min, max]");
    for (int k = 0; k < data::kBehaviourKinds; ++k) {
      int n_ep = 0, n_noisy = 0, n_early = 0;
      double st[3][3] = {{0, 1e300, -1e300}, {0, 1e300, -1e300}, {0, 1e300, -1e300}};
      for (const auto& p : d.episodes) {
        if (static_cast<int>(p.behaviour) != k) continue;
        if (p.terminal || p.steps_done != p.steps) {
          ++n_early;
          continue;
        }
        ++n_ep;
        n_noisy += p.exploration_noise;
        const double v[3] = {p.episode_return, p.ace_integral_mw_s, p.ace_beta_integral_mw_s};
        for (int j = 0; j < 3; ++j) {
          st[j][0] += v[j];
          st[j][1] = std::min(st[j][1], v[j]);
          st[j][2] = std::max(st[j][2], v[j]);
        }
      }
      if (n_ep == 0 && n_early == 0) continue;
      char cell[3][64] = {"--", "--", "--"};
      for (int j = 0; j < 3 && n_ep > 0; ++j)
        std::snprintf(cell[j], sizeof cell[j], "%.1f [%.1f, %.1f]", st[j][0] / n_ep, st[j][1],
                      st[j][2]);
      std::printf("  %-11s %5d %5d | %-29s | %-29s | %-29s%s\n",
                  data::kBehaviourNames[static_cast<std::size_t>(k)], n_ep, n_noisy, cell[0],
                  cell[1], cell[2],
                  n_early ? (" (+" + std::to_string(n_early) + " ended early)").c_str() : "");
    }
    if (!d.reference_rewards.empty()) {
      // paired against the tuned AGC alone on the same episode (full-length episodes)
      std::printf(
          "against the tuned AGC alone on the same episodes (--reference-rewards; full-length "
          "episodes): return - reference return, and ACE integral / reference ACE integral, "
          "median [min, max]:\n");
      for (int k = 0; k < data::kBehaviourKinds; ++k) {
        std::vector<double> dr, ratio;
        for (const auto& p : d.episodes) {
          if (static_cast<int>(p.behaviour) != k || p.terminal || p.steps_done != p.steps) continue;
          dr.push_back(p.episode_return - p.reference_return);
          if (p.reference_ace_integral_mw_s > 0)
            ratio.push_back(p.ace_integral_mw_s / p.reference_ace_integral_mw_s);
        }
        if (dr.empty()) continue;
        std::sort(dr.begin(), dr.end());
        std::sort(ratio.begin(), ratio.end());
        std::printf("  %-11s %5zu | relative return %.2f [%.2f, %.2f]",
                    data::kBehaviourNames[static_cast<std::size_t>(k)], dr.size(),
                    dr[dr.size() / 2], dr.front(), dr.back());
        if (!ratio.empty())
          std::printf(" | ACE ratio %.3f [%.3f, %.3f]", ratio[ratio.size() / 2], ratio.front(),
                      ratio.back());
        std::printf("\n");
      }
    }
    std::printf("git %s\n", attrs["git_commit"].c_str());
    if (!csv.empty()) {
      std::ofstream f(csv);
      if (!f) throw LoadError(csv + ": cannot open for writing");
      f << "episode,split,steps,terminal,load_scale,h_sys_target_s,h_sys_base_s,inertia_scale,"
           "damping_scale,kp,ki,kd,n_load_steps,return,behaviour,exploration_noise,agc_kp,agc_ki,"
           "agc_filter_s,certify_tries,n_load_ramps,ace_integral_mw_s,ace_beta_integral_mw_s,"
           "physical_equivalents\n";
      for (std::size_t e = 0; e < d.episodes.size(); ++e) {
        const auto& p = d.episodes[e];
        f << e << ',' << int(d.episode_split[e]) << ',' << p.steps_done << ',' << p.terminal << ','
          << p.load_scale << ',' << p.h_sys_target_s << ',' << p.h_sys_base_s << ','
          << p.inertia_scale << ',' << p.damping_scale << ',' << p.kp << ',' << p.ki << ',' << p.kd
          << ',' << p.events.size() << ',' << ret[e] << ',' << data::to_string(p.behaviour) << ','
          << p.exploration_noise << ',' << p.agc_kp << ',' << p.agc_ki << ',' << p.agc_filter_s
          << ',' << p.certify_tries << ',' << p.ramps.size() << ',' << p.ace_integral_mw_s << ','
          << p.ace_beta_integral_mw_s << ',' << p.physical_equivalents << '\n';
      }
      std::printf("wrote %s\n", csv.c_str());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gen_dataset: %s\n", e.what());
    return 1;
  }
  return 0;
}
