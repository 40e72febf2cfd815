// SPDX-License-Identifier: MIT
// paper/twin_error_fit (docs/verifiers.md#twin-v2): the certified error of the counterfactual
// twin's predicted proposal-vs-counterfactual frequency difference, e(x) = c0 + c1 x + c2 x^2 with
// x = ||a_prop - a_cf||_1 in MW (after valve clipping), measured against the DAE and fitted so that
// it covers every fit sample, one row per equivalents variant and load range.
//
//   twin_error_fit [--out FILE] [--header FILE] [--jobs N] [--quick] [--safety F] ...
//
// One sample: two identical plants (npcc::Npcc140Plant, the DAE) hold the same setpoints up to
// the check time; then A keeps holding them (the counterfactual) and B holds them plus the
// proposal's change (as the plant clamps it) for the twin's horizon. The twin's prediction of the
// difference is G_f (delta, valve-clipped) (verify::twin_predict, the model of
// npcc::counterfactual_twin_model at the same configuration); the sample's error is
// sup_k |(f_B - f_A)[k] - (G_f delta)[k]|.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/npcc/counterfactual_twin_builder.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/verify/counterfactual_twin.hpp"
#include "paper_eval.hpp"

using namespace gridshield;

namespace {

constexpr const char* kAbout =
    "  Measures the error of the counterfactual twin's predicted frequency difference between a\n"
    "  proposal and the counterfactual against the DAE, and fits the certified error\n"
    "  e(x) = c0 + c1 x + c2 x^2 (Hz), x = ||a_prop - a_cf||_1 (MW, valve-clipped), one row per\n"
    "  equivalents variant (as given / physical) and load range (<= 1.1, above),\n"
    "  docs/verifiers.md#twin-v2.\n"
    "  Operating points: load_scale --loads x low inertia --inertia x both equivalents variants;\n"
    "  check times: quiet (0.3 s) and during the extreme step (+1200 MW at 2 s; checked at 2.1 s\n"
    "  and 3.5 s). Proposals (change from the setpoints in force): random signs, all down, all\n"
    "  up, 1-3 units, at |delta|_1 of 10 MW to 3 GW; worst cases: the units that move f_coi most\n"
    "  (both signs), the units nearest their valve limit pushed up, and the whole ramp box (every\n"
    "  unit +-ramp). Oracle: the DAE pair above over the twin's horizon (20 s). Every third "
    "sample\n"
    "  is held out; a row's fit is c0 >= --c0-floor, c1, c2 >= 0 covering every fit sample with\n"
    "  the least sum of e over them, times --safety.";

constexpr auto kL = power::Npcc140Plant::kLayout;
constexpr Index kUnits = power::Npcc140Plant::kUnits;

enum Kind : int {
  random_signs = 0,
  all_down,
  all_up,
  few_units,
  most_effective_down,
  most_effective_up,
  valve_edge_up,
  ramp_box_down,
  ramp_box_up,
  kKinds
};
constexpr const char* kKindName[] = {"random_signs",  "all_down",       "all_up",
                                     "few_units",     "effective_down", "effective_up",
                                     "valve_edge_up", "ramp_box_down",  "ramp_box_up"};

/// The rows of npcc::kTwinErrorModels: equivalents variant x load range.
struct RowKey {
  bool physical;
  double load_scale_max;
};
constexpr RowKey kRows[] = {{false, 1.1}, {false, 1e9}, {true, 1.1}, {true, 1e9}};
constexpr std::size_t kRowCount = std::size(kRows);

std::size_t row_of(const power::Npcc140PlantConfig& c) {
  for (std::size_t r = 0; r < kRowCount; ++r)
    if (kRows[r].physical == c.physical_equivalents && c.load_scale <= kRows[r].load_scale_max)
      return r;
  return kRowCount - 1;
}

struct OpPoint {
  power::Npcc140PlantConfig cfg;
  std::string label;
  std::size_t row = 0;
  verify::CounterfactualTwinModel twin;  ///< the twin at time 0 (what the shield builds)
  VecX sp, room_up;                      ///< setpoints, valve headroom (MW)
  double ramp = 0.0;                     ///< ramp budget per step, MW
  std::vector<Index> effective;          ///< units by |G_f| at the peak, most effective first
};

struct Spec {
  std::size_t op = 0;
  int pre = 0;  ///< steps held before the check (3: quiet; 21, 35: the extreme step)
  int kind = 0;
  double l1 = 0;  ///< requested ||delta||_1, MW (before clamping)
  VecX delta;
  bool held = false;
};

struct Sample {
  double x_mw = 0.0, err_hz = 0.0, peak_true_hz = 0.0, peak_pred_hz = 0.0;
  bool ok = false;
  std::string failure;
};

/// The extreme-step episode's events.
std::vector<power::dynamics::Event> extreme_events(const power::Npcc140Plant& plant) {
  for (const auto& ep : eval::make_protocol(plant.network()))
    if (ep.name == "extreme-step") return ep.events;
  throw ConfigError("twin_error_fit: the protocol has no extreme-step episode");
}

VecX draw_delta(std::mt19937_64& rng, const OpPoint& op, int kind, double l1) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.05, 1.0);
  VecX d = VecX::Zero(kUnits);
  const VecX box = VecX::Constant(kUnits, op.ramp - 1.0);
  switch (kind) {
    case random_signs:
      for (Index i = 0; i < kUnits; ++i) d[i] = u(rng);
      break;
    case all_down:
    case all_up:
      for (Index i = 0; i < kUnits; ++i) d[i] = (kind == all_down ? -1.0 : 1.0) * u01(rng);
      break;
    case few_units: {
      std::uniform_int_distribution<Index> pick(0, kUnits - 1);
      const int n = 1 + static_cast<int>(rng() % 3);
      for (int j = 0; j < n; ++j) d[pick(rng)] = u(rng) > 0 ? 1.0 : -1.0;
      break;
    }
    case most_effective_down:
    case most_effective_up: {
      // fill the most effective units to their ramp budget until l1 is reached
      const double s = kind == most_effective_down ? -1.0 : 1.0;
      double left = l1;
      for (Index i : op.effective) {
        if (left <= 0) break;
        const double m = std::min(left, box[i]);
        d[i] = s * m;
        left -= m;
      }
      return d;
    }
    case valve_edge_up: {
      // the units with the least valve headroom, each pushed up by its ramp budget (the part
      // above the valve limit is clipped by the twin; the governors' droop makes the real limit
      // bind earlier during an under-frequency)
      std::vector<Index> order(static_cast<std::size_t>(kUnits));
      for (Index i = 0; i < kUnits; ++i) order[static_cast<std::size_t>(i)] = i;
      std::stable_sort(order.begin(), order.end(),
                       [&](Index a, Index b) { return op.room_up[a] < op.room_up[b]; });
      double left = l1;
      for (Index i : order) {
        if (left <= 0) break;
        if (!std::isfinite(op.room_up[i])) continue;  // no governor: no valve limit
        const double m = std::min(left, box[i]);
        d[i] = m;
        left -= m;
      }
      return d;
    }
    case ramp_box_down:
    case ramp_box_up:
      return (kind == ramp_box_down ? -1.0 : 1.0) * box;
    default:
      break;
  }
  d *= l1 / d.lpNorm<1>();
  return d.cwiseMax(-box).cwiseMin(box);
}

/// The counterfactual's side of the pairs of one (operating point, check time): plant A holds
/// the setpoints up to the check and over the horizon (shared by every proposal there).
struct Reference {
  VecX obs;  ///< at the check time
  double rocof = 0.0;
  std::vector<double> f;  ///< f_coi after each step of the horizon
  bool ok = false;
};

Reference run_reference(const OpPoint& op, int pre,
                        const std::vector<power::dynamics::Event>& events) {
  Reference r;
  power::Npcc140Plant pa(op.cfg);
  if (pre > 10)
    for (const auto& e : events) pa.schedule(e);
  const VecX sp = pa.setpoints();
  for (int k = 0; k < pre; ++k)
    if (pa.step(sp) != StepStatus::ok) return r;
  pa.observe(r.obs);
  r.rocof = pa.rocof_hz_per_s();
  for (Index k = 0; k < op.twin.n_steps; ++k) {
    if (pa.step(sp) != StepStatus::ok) return r;
    r.f.push_back(pa.f_coi_hz());
  }
  r.ok = true;
  return r;
}

/// Plant B of one pair (see the file comment) against the shared reference.
Sample run_sample(const OpPoint& op, const Spec& s, const Reference& ref,
                  const std::vector<power::dynamics::Event>& events) {
  Sample out;
  if (!ref.ok) {
    out.failure = "the reference plant failed";
    return out;
  }
  power::Npcc140Plant pb(op.cfg);
  if (s.pre > 10)
    for (const auto& e : events) pb.schedule(e);
  const VecX sp = pb.setpoints();
  for (int k = 0; k < s.pre; ++k)
    if (pb.step(sp) != StepStatus::ok) {
      out.failure = "the plant failed before the check";
      return out;
    }
  VecX ab = sp + s.delta;
  pb.clamp_action(ab);
  const auto& m = op.twin;
  verify::CounterfactualTwinData td(m);
  verify::twin_predict(m, td, ref.obs[kL.f_coi], ref.rocof, sp, sp, ab,
                       ref.obs.segment(kL.p_gen, kUnits), ref.obs.segment(kL.ace, m.n_areas));
  out.x_mw = td.delta_l1_mw;
  for (Index k = 0; k < m.n_steps; ++k) {
    if (pb.step(ab) != StepStatus::ok) {
      out.failure = "the plant failed during the hold";
      return out;
    }
    const double diff = pb.f_coi_hz() - ref.f[static_cast<std::size_t>(k)];
    out.err_hz = std::max(out.err_hz, std::abs(td.df_hz[k] - diff));
    out.peak_true_hz = std::max(out.peak_true_hz, std::abs(diff));
    out.peak_pred_hz = std::max(out.peak_pred_hz, std::abs(td.df_hz[k]));
  }
  out.ok = true;
  return out;
}

/// c0 >= c0_floor, c1, c2 >= 0 covering every (x, err), minimising the bound's mean over 40
/// log-spaced x in [10 MW, the largest x] (every magnitude weighs the same: a sum over the samples
/// would favour a flat bound set by the largest proposals). c0 on a log grid up to the largest
/// error, c2 on a log grid over 10 decades below the least that covers alone (0 first), c1 the
/// least that covers the rest.
verify::TwinErrorModel fit_error(const std::vector<const Sample*>& fit, double c0_floor) {
  double c2_max = 0, err_max = c0_floor, x_max = 10.0;
  for (const Sample* s : fit) {
    if (s->x_mw > 0) c2_max = std::max(c2_max, (s->err_hz - c0_floor) / (s->x_mw * s->x_mw));
    err_max = std::max(err_max, s->err_hz);
    x_max = std::max(x_max, s->x_mw);
  }
  c2_max = std::max(c2_max, 0.0);
  std::vector<double> grid;
  for (int i = 0; i < 40; ++i) grid.push_back(10.0 * std::pow(x_max / 10.0, i / 39.0));
  verify::TwinErrorModel best{err_max, 0.0, 0.0};
  double best_obj = 1e300;
  for (int i = 0; i <= 60; ++i) {
    const double c0 = c0_floor * std::pow(err_max / c0_floor, i / 60.0);
    for (int g = 0; g <= 200; ++g) {
      const double q = g == 0 ? 0.0 : c2_max * std::pow(10.0, -10.0 + 10.0 * (g - 1) / 199.0);
      double l = 0;
      bool covered = true;
      for (const Sample* s : fit) {
        const double rest = s->err_hz - c0 - q * s->x_mw * s->x_mw;
        if (rest <= 0) continue;
        if (s->x_mw > 0)
          l = std::max(l, rest / s->x_mw);
        else
          covered = false;
      }
      if (!covered) continue;
      double obj = 0;
      for (const double x : grid) obj += c0 + l * x + q * x * x;
      if (obj < best_obj) {
        best_obj = obj;
        best = {c0, l, q};
      }
    }
  }
  return best;
}

std::string header_text(const std::vector<verify::TwinErrorModel>& rows,
                        const std::vector<std::size_t>& fit_n,
                        const std::vector<std::size_t>& held_n, const std::vector<int>& above,
                        const std::string& command, const std::string& json) {
  std::string h =
      "// SPDX-License-Identifier: MIT\n"
      "// clang-format off\n"
      "// Certified error of the counterfactual twin's predicted frequency difference on the NPCC\n"
      "// plant (docs/verifiers.md#twin-v2): sup_k |df_pred - df_DAE| <= c0 + c1 x + c2 x^2 (Hz),\n"
      "// x = ||a_prop - a_cf||_1 in MW, one row per equivalents variant and load range. GENERATED "
      "by\n//   " +
      command + "\n// from the same run as " + json +
      "; tests/unit/npcc_loop ties the two and re-checks\n"
      "// the bound on fresh DAE pairs. Do not edit by hand: rerun the command.\n"
      "#pragma once\n\n"
      "#include \"gridshield/verify/counterfactual_twin.hpp\"\n\n"
      "namespace gridshield::npcc {\n\n"
      "/// One row of the twin's certified error on the NPCC plant: for the equivalents variant "
      "and\n"
      "/// plants with load_scale <= load_scale_max.\n"
      "struct TwinErrorRow {\n"
      "  bool physical_equivalents = false;\n"
      "  double load_scale_max = 0.0;\n"
      "  verify::TwinErrorModel error{};\n"
      "};\n\n"
      "/// The fitted rows, safety factor included (npcc::twin_error_row picks one).\n"
      "inline constexpr TwinErrorRow kTwinErrorModels[] = {\n";
  for (std::size_t r = 0; r < rows.size(); ++r) {
    char b[400];
    std::snprintf(b, sizeof b,
                  "    {%s, %.17g, {%.17g, %.17g, %.17g}},  // %zu fit, %d of %zu held out above\n",
                  kRows[r].physical ? "true" : "false", kRows[r].load_scale_max, rows[r].c0_hz,
                  rows[r].c1_hz_per_mw, rows[r].c2_hz_per_mw2, fit_n[r], above[r], held_n[r]);
    h += b;
  }
  h += "};\n// clang-format on\n\n}  // namespace gridshield::npcc\n";
  return h;
}

std::vector<double> parse_list(const std::string& list, const char* what) {
  std::vector<double> v;
  for (std::size_t b = 0; b <= list.size();) {
    const std::size_t e = std::min(list.find(',', b), list.size());
    const std::string item = list.substr(b, e - b);
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size() || !std::isfinite(x) || x < 0)
      throw ConfigError(std::string(what) + ": '" + item + "' is not a non-negative number");
    v.push_back(x);
    b = e + 1;
  }
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out = "models/twin/error_model.json", header, loads_list = "0.8,0.9,1.0,1.1,1.2",
              inertia_list = "0,0.3,0.5", samples_csv, refit;
  int jobs = paper::default_jobs();
  std::uint64_t seed = 2026;
  double safety = 1.5, c0_floor = 2e-5;
  bool quick = false;
  paper::Cli cli("twin_error_fit", kAbout);
  cli.option("--out", out, "FILE", "JSON output")
      .option("--header", header, "FILE",
              "also write the C++ constants (npcc/twin_error_model.hpp)")
      .jobs(jobs, "DAE pairs at once")
      .quick(quick, "loads 1.0,1.2, inertia 0, quiet and 2.1 s only (a smoke run)")
      .option("--loads", loads_list, "LIST", "load_scale values, comma-separated")
      .option("--inertia", inertia_list, "LIST", "low-inertia levels, comma-separated")
      .option("--seed", seed, "S", "seed of the draws")
      .option("--safety", safety, "F", "factor on the fitted constants")
      .option("--c0-floor", c0_floor, "HZ", "least c0 (identical plants agree to ~1e-9 Hz)")
      .option("--samples-csv", samples_csv, "FILE", "also write every sample")
      .option("--refit", refit, "FILE",
              "fit the samples of an earlier run's --samples-csv FILE (same grid and seed) "
              "instead of rerunning the DAE pairs")
      .epilog(
          "  Prints each row's fit and held-out check; writes FILE (JSON) and, with --header,\n"
          "  the constants.");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  if (!(safety >= 1.0) || !(c0_floor > 0)) return cli.error("need --safety >= 1, --c0-floor > 0");
  std::vector<double> loads, inertia;
  try {
    loads = parse_list(quick ? "1.0,1.2" : loads_list, "--loads");
    inertia = parse_list(quick ? "0" : inertia_list, "--inertia");
  } catch (const ConfigError& e) {
    return cli.error(e.what());
  }
  std::string command = "bin/paper/twin_error_fit";
  for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&t0] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };

  // ---- operating points and their twins
  std::vector<OpPoint> ops;
  for (const bool phys : {false, true})
    for (const double ls : loads)
      for (const double li : inertia) {
        OpPoint p;
        p.cfg.load_scale = ls;
        p.cfg.low_inertia_level = li;
        p.cfg.physical_equivalents = phys;
        char b[120];
        std::snprintf(b, sizeof b, "load %.2f, LI %.2f, %s", ls, li,
                      phys ? "physical" : "as given");
        p.label = b;
        p.row = row_of(p.cfg);
        ops.push_back(std::move(p));
      }
  std::fprintf(stderr, "twin_error_fit: %zu operating points, %d jobs\n", ops.size(), jobs);
  std::vector<std::vector<power::dynamics::Event>> events(ops.size());
  paper::parallel_for(ops.size(), jobs, [&](std::size_t i) {
    OpPoint& p = ops[i];
    const power::Npcc140Plant plant(p.cfg);
    npcc::TwinSettings ts;
    ts.error = verify::TwinErrorModel{};  // the error is what is measured
    p.twin = npcc::counterfactual_twin_model(plant, ts);
    p.sp = plant.setpoints();
    p.ramp = plant.ramp_mw_per_step();
    p.room_up = p.twin.u_hi_mw - p.sp;
    // effectiveness: |G_f| at the step of the largest mean response
    Index peak = 0;
    for (Index k = 0; k < p.twin.n_steps; ++k)
      if (std::abs(p.twin.g_f.row(k).mean()) > std::abs(p.twin.g_f.row(peak).mean())) peak = k;
    const VecX eff = p.twin.g_f.row(peak).transpose().cwiseAbs();
    p.effective.resize(static_cast<std::size_t>(kUnits));
    for (Index u = 0; u < kUnits; ++u) p.effective[static_cast<std::size_t>(u)] = u;
    std::stable_sort(p.effective.begin(), p.effective.end(),
                     [&](Index a, Index b) { return eff[a] > eff[b]; });
    events[i] = extreme_events(plant);
  });
  const double t_ops = elapsed();

  // ---- the samples, drawn in a fixed order (the result does not depend on --jobs)
  std::mt19937_64 rng(seed);
  std::vector<Spec> specs;
  const std::vector<int> pres = quick ? std::vector<int>{3, 21} : std::vector<int>{3, 21, 35};
  for (std::size_t o = 0; o < ops.size(); ++o)
    for (const int pre : pres)
      for (int kind = 0; kind < kKinds; ++kind) {
        std::vector<double> sizes;
        if (kind < few_units)
          sizes = {10.0, 100.0, 1000.0, 3000.0};
        else if (kind == few_units)
          sizes = {10.0, 100.0, 300.0};  // at most 3 units x 299 MW
        else if (kind == ramp_box_down || kind == ramp_box_up)
          sizes = {0.0};  // the whole box
        else
          sizes = {1000.0, 3000.0};
        for (const double l1 : sizes) {
          Spec s;
          s.op = o;
          s.pre = pre;
          s.kind = kind;
          s.l1 = l1;
          s.delta = draw_delta(rng, ops[o], kind, l1);
          s.held = specs.size() % 3 == 2;
          specs.push_back(std::move(s));
        }
      }
  std::fprintf(stderr, "twin_error_fit: %zu DAE pairs (%.1f s so far)\n", specs.size(), elapsed());
  std::vector<Sample> samples(specs.size());
  if (!refit.empty()) {
    // the samples of an earlier run, in spec order (checked against this run's grid)
    std::ifstream f(refit);
    if (!f) return cli.error("--refit: cannot read " + refit);
    std::string line;
    std::getline(f, line);
    std::size_t i = 0;
    for (; i < specs.size() && std::getline(f, line); ++i) {
      // "label",row,check_s,kind,held,ok,x,err,peak_true,peak_pred
      const std::size_t q = line.find('"', 1);
      const std::string label = line.substr(1, q - 1);
      std::vector<std::string> v;
      for (std::size_t b = q + 2; b <= line.size();) {
        const std::size_t e = std::min(line.find(',', b), line.size());
        v.push_back(line.substr(b, e - b));
        b = e + 1;
      }
      if (v.size() != 9 || label != ops[specs[i].op].label || v[2] != kKindName[specs[i].kind])
        return cli.error("--refit: line " + std::to_string(i + 2) + " of " + refit +
                         " does not match this run's grid");
      Sample& sm = samples[i];
      sm.ok = v[4] == "1";
      sm.x_mw = std::stod(v[5]);
      sm.err_hz = std::stod(v[6]);
      sm.peak_true_hz = std::stod(v[7]);
      sm.peak_pred_hz = std::stod(v[8]);
      if (!sm.ok) sm.failure = "failed in the earlier run";
    }
    if (i != specs.size())
      return cli.error("--refit: " + refit + " has " + std::to_string(i) + " samples, expected " +
                       std::to_string(specs.size()));
  } else {
    // the counterfactual side, once per (operating point, check time)
    std::vector<Reference> refs(ops.size() * pres.size());
    auto ref_of = [&](const Spec& sp) -> const Reference& {
      const auto t =
          static_cast<std::size_t>(std::find(pres.begin(), pres.end(), sp.pre) - pres.begin());
      return refs[sp.op * pres.size() + t];
    };
    paper::parallel_for(refs.size(), jobs, [&](std::size_t i) {
      const std::size_t o = i / pres.size();
      refs[i] = run_reference(ops[o], pres[i % pres.size()], events[o]);
    });
    std::fprintf(stderr, "twin_error_fit: %zu reference runs done (%.0f s)\n", refs.size(),
                 elapsed());
    const std::size_t every = std::max<std::size_t>(1, specs.size() / 20);
    paper::parallel_for(
        specs.size(), jobs,
        [&](std::size_t i) {
          samples[i] =
              run_sample(ops[specs[i].op], specs[i], ref_of(specs[i]), events[specs[i].op]);
        },
        [&](std::size_t done, std::size_t) {
          if (done % every == 0 || done == specs.size())
            std::fprintf(stderr, "  %zu / %zu pairs, %.0f s\n", done, specs.size(), elapsed());
        });
  }
  const double t_dae = elapsed() - t_ops;

  // ---- fit and held-out check per row
  nlohmann::json jrows = nlohmann::json::array();
  std::vector<verify::TwinErrorModel> fitted(kRowCount);
  std::vector<std::size_t> fit_n(kRowCount), held_n(kRowCount);
  std::vector<int> above(kRowCount, 0);
  int failed = 0, total_above = 0;
  for (const auto& s : samples) failed += s.ok ? 0 : 1;
  for (std::size_t r = 0; r < kRowCount; ++r) {
    std::vector<const Sample*> fit, held;
    for (std::size_t i = 0; i < specs.size(); ++i)
      if (samples[i].ok && ops[specs[i].op].row == r)
        (specs[i].held ? held : fit).push_back(&samples[i]);
    fit_n[r] = fit.size();
    held_n[r] = held.size();
    nlohmann::json jr;
    jr["physical_equivalents"] = kRows[r].physical;
    jr["load_scale_max"] = kRows[r].load_scale_max;
    if (fit.empty()) {
      std::fprintf(stderr, "row %zu: no samples\n", r);
      return 1;
    }
    const auto f = fit_error(fit, c0_floor);
    const verify::TwinErrorModel e{f.c0_hz * safety, f.c1_hz_per_mw * safety,
                                   f.c2_hz_per_mw2 * safety};
    fitted[r] = e;
    double worst_ratio = 0, worst_err = 0, max_x = 0;
    for (const Sample* s : held) {
      above[r] += s->err_hz > e(s->x_mw) ? 1 : 0;
      worst_ratio = std::max(worst_ratio, s->err_hz / e(s->x_mw));
    }
    for (const Sample* s : fit) {
      worst_err = std::max(worst_err, s->err_hz);
      max_x = std::max(max_x, s->x_mw);
    }
    total_above += above[r];
    // per kind: the largest error share of the true effect, and the largest bound use
    nlohmann::json kinds = nlohmann::json::object();
    for (int k = 0; k < kKinds; ++k) {
      double rel = 0, use = 0, err = 0;
      int n = 0;
      for (std::size_t i = 0; i < specs.size(); ++i) {
        const Sample& s = samples[i];
        if (!s.ok || ops[specs[i].op].row != r || specs[i].kind != k) continue;
        ++n;
        err = std::max(err, s.err_hz);
        rel = std::max(rel, s.err_hz / std::max(s.peak_true_hz, 1e-12));
        use = std::max(use, s.err_hz / e(s.x_mw));
      }
      kinds[kKindName[k]] = {{"samples", n},
                             {"max_err_hz", err},
                             {"max_err_over_true_peak", rel},
                             {"max_err_over_bound", use}};
    }
    jr["c0_hz"] = e.c0_hz;
    jr["c1_hz_per_mw"] = e.c1_hz_per_mw;
    jr["c2_hz_per_mw2"] = e.c2_hz_per_mw2;
    jr["fit_samples"] = fit.size();
    jr["held_out_samples"] = held.size();
    jr["held_out_exceed"] = above[r];
    jr["held_out_max_err_over_bound"] = worst_ratio;
    jr["fit_max_err_hz"] = worst_err;
    jr["fit_max_x_mw"] = max_x;
    jr["bound_at_3000_mw_hz"] = e(3000.0);
    jr["by_kind"] = kinds;
    jrows.push_back(jr);
    std::printf(
        "row %zu (%s, load <= %g): %zu fit samples, x%.2f: c0 %.3e Hz, c1 %.3e Hz/MW, c2 %.3e "
        "Hz/MW^2 (e(3 GW) = %.3g Hz); held out: %d of %zu above (max err/bound %.2f)\n",
        r, kRows[r].physical ? "physical" : "as given", kRows[r].load_scale_max, fit.size(), safety,
        e.c0_hz, e.c1_hz_per_mw, e.c2_hz_per_mw2, e(3000.0), above[r], held.size(), worst_ratio);
  }
  std::printf("%d of %zu pairs failed (left out); %.0f s in all\n", failed, samples.size(),
              elapsed());

  nlohmann::json j;
  j["command"] = command;
  j["safety"] = safety;
  j["c0_floor_hz"] = c0_floor;
  j["seed"] = seed;
  j["quick"] = quick;
  j["loads"] = loads;
  j["low_inertia_levels"] = inertia;
  j["check_times_s"] = nlohmann::json::array();
  for (int p : pres) j["check_times_s"].push_back(0.1 * p);
  j["horizon_s"] = ops.front().twin.n_steps * ops.front().twin.dt_s;
  j["pairs"] = samples.size();
  j["failed_pairs"] = failed;
  {
    nlohmann::json fk = nlohmann::json::object();
    for (std::size_t i = 0; i < specs.size(); ++i)
      if (!samples[i].ok) fk[kKindName[specs[i].kind]] = fk.value(kKindName[specs[i].kind], 0) + 1;
    j["failed_pairs_by_kind"] = fk;  // the DAE failed (the plant did not survive the proposal)
  }
  j["refit_from"] = refit;
  j["rows"] = jrows;
  j["held_out_exceed_total"] = total_above;
  j["jobs"] = jobs;
  j["seconds"] = {{"operating_points", t_ops}, {"dae", t_dae}, {"total", elapsed()}};
  {
    const auto dir = std::filesystem::path(out).parent_path();
    if (!dir.empty()) std::filesystem::create_directories(dir);
    std::ofstream f(out);
    f << j.dump(2) << "\n";
    if (!f) return cli.error("cannot write " + out);
    std::fprintf(stderr, "wrote %s\n", out.c_str());
  }
  if (!header.empty()) {
    std::ofstream f(header);
    f << header_text(fitted, fit_n, held_n, above, command, out);
    if (!f) return cli.error("cannot write " + header);
    std::fprintf(stderr, "wrote %s\n", header.c_str());
  }
  if (!samples_csv.empty()) {
    std::ofstream f(samples_csv);
    f << "operating_point,row,check_s,kind,held,ok,x_mw,err_hz,peak_true_hz,peak_pred_hz\n";
    for (std::size_t i = 0; i < specs.size(); ++i) {
      const Sample& s = samples[i];
      char b[300];
      std::snprintf(b, sizeof b, "\"%s\",%zu,%.1f,%s,%d,%d,%.9g,%.9g,%.9g,%.9g\n",
                    ops[specs[i].op].label.c_str(), ops[specs[i].op].row, 0.1 * specs[i].pre,
                    kKindName[specs[i].kind], specs[i].held ? 1 : 0, s.ok ? 1 : 0, s.x_mw, s.err_hz,
                    s.peak_true_hz, s.peak_pred_hz);
      f << b;
    }
  }
  return total_above == 0 ? 0 : 3;
}
