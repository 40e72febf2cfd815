// SPDX-License-Identifier: MIT
// paper/settled_probe (docs/verifiers.md#load-bands): how far the plant is from its settled
// response after a hold. For a few units, two identical plants are settled; one gets a
// setpoint step of --mw on the unit, the other holds; after each --hold-s the pair's
// difference is compared with the first-order settled response (power::settled_sensitivity),
// element by element. A difference that scales with the step but shrinks with the hold is the
// plant still moving, not a model error; this is what the certified error's DAE oracle
// (paper/cvu_error_fit, --hold-s) sees.
//
//   settled_probe [--mw MW] [--holds LIST] [--load-scale S] [--units LIST] [--bus N]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "cli.hpp"
#include "gridshield/npcc/certified_cvu_builder.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/power/settled_sensitivity.hpp"

using namespace gridshield;

namespace {

constexpr auto kL = power::Npcc140Plant::kLayout;

constexpr const char* kAbout =
    "  For each of --units: a setpoint step of --mw held against an identical plant, compared\n"
    "  after each --holds time with the plant's first-order settled response\n"
    "  (power::settled_sensitivity at the settled state, 30 s after start): the unit's own\n"
    "  output, the worst branch from-end flow and the worst bus voltage error; with --bus, that\n"
    "  bus's voltage change: the settled prediction, the CVU's (its default\n"
    "  hybrid rows on the settled output change it models) and the plant's.";

bool hold(power::Npcc140Plant& p, const VecX& sp, int steps) {
  for (int k = 0; k < steps; ++k)
    if (p.step(sp) != StepStatus::ok) return false;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  double mw = 10.0, load_scale = 1.0;
  int bus_number = 0;
  std::string holds_list = "30,60", units_list = "0,8,16,24,32,40,47";
  paper::Cli cli("settled_probe", kAbout);
  cli.option("--mw", mw, "MW", "setpoint step of the unit")
      .option("--holds", holds_list, "LIST", "hold times after the step, s, comma-separated")
      .option("--load-scale", load_scale, "S", "load level of the case")
      .option("--units", units_list, "LIST", "units stepped, one at a time (0-based)")
      .option("--bus", bus_number, "N", "a bus (number) whose voltage change is printed too");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  std::vector<double> holds;
  std::string bad;
  if (!paper::number_list(holds_list, holds, bad, 0.0))
    return cli.error("--holds: '" + bad + "' is not a positive number");
  std::sort(holds.begin(), holds.end());
  std::vector<double> units_d;
  if (!paper::number_list(units_list, units_d, bad, -1.0))
    return cli.error("--units: '" + bad + "' is not a unit index");
  std::vector<int> units;
  for (double u : units_d) {
    if (u != std::floor(u) || u >= power::Npcc140Plant::kUnits)
      return cli.error("--units: " + std::to_string(u) + " is not a unit index 0-" +
                       std::to_string(power::Npcc140Plant::kUnits - 1));
    units.push_back(static_cast<int>(u));
  }
  Index watch = -1;
  if (bus_number != 0) {
    const power::Npcc140Plant probe{power::Npcc140PlantConfig{}};
    watch = probe.network().bus_index(bus_number);
    if (watch < 0) return cli.error("--bus: no bus " + std::to_string(bus_number) + " in the case");
  }
  if (!(mw != 0 && std::isfinite(mw) && load_scale > 0))
    return cli.error("need --mw != 0 and --load-scale > 0");
  std::printf(
      "# Settled response against the plant held after a %.3g MW step (load %.2f)\n\n"
      "| unit | hold (s) | own output pred / true (MW) | worst flow error (MW): branch, pred, "
      "true | worst voltage error (p.u.): bus, pred, true | --bus: settled, CVU (hybrid), true "
      "(p.u.) |\n|---|---|---|---|---|---|\n",
      mw, load_scale);
  for (const int u : units) {
    power::Npcc140PlantConfig cfg;
    cfg.load_scale = load_scale;
    power::Npcc140Plant base(cfg), test(cfg);
    const VecX sp = base.setpoints();
    const int settle = static_cast<int>(std::lround(30.0 / base.config().control_period_s));
    if (!hold(base, sp, settle) || !hold(test, sp, settle)) {
      std::printf("| %d | | the plant failed while settling | | |\n", u);
      continue;
    }
    const power::SettledSensitivity s = power::settled_sensitivity(test.dae());
    // the CVU's own prediction (default hybrid rows) from the settled output change it models
    const npcc::CvuLinearModel lin = npcc::cvu_linear_model(test);
    VecX o0;
    test.observe(o0);
    const VecX p_meas = o0.segment(kL.p_gen, power::Npcc140Plant::kUnits);
    VecX step = VecX::Zero(power::Npcc140Plant::kUnits), out(step.size());
    step[u] = mw;
    verify::settled_output_change(step, p_meas, lin.share, lin.lambda_mw, lin.p_lo_mw, lin.p_hi_mw,
                                  out);
    VecX a = sp;
    a[u] += mw;
    int done = 0;
    for (const double h : holds) {
      const int to = static_cast<int>(std::lround(h / base.config().control_period_s));
      if (!hold(test, a, to - done) || !hold(base, sp, to - done)) {
        std::printf("| %d | %.0f | the plant failed | | |\n", u, h);
        break;
      }
      done = to;
      VecX ob, ot;
      base.observe(ob);
      test.observe(ot);
      const VecX d = ot - ob;
      const VecX df = d.segment(kL.p_branch, power::Npcc140Plant::kBranches);
      const VecX pf = s.p_from_mw.col(u) * mw;
      const VecX dv = d.segment(kL.v, power::Npcc140Plant::kBuses);
      const VecX pv = s.vm_pu.col(u) * mw;
      Index kf = 0, kv = 0;
      (df - pf).cwiseAbs().maxCoeff(&kf);
      (dv - pv).cwiseAbs().maxCoeff(&kv);
      const auto& net = base.network();
      char w[96] = "";
      if (watch >= 0)
        std::snprintf(w, sizeof w, "%.4g, %.4g, %.4g", pv[watch], lin.s_v.row(watch).dot(out),
                      dv[watch]);
      std::printf(
          "| %d | %.0f | %.4f / %.4f | %.4f: %d-%d, %.4f, %.4f | %.3g: %d, %.4g, %.4g | %s |\n", u,
          h, s.output_mw(u, u) * mw, d[kL.p_gen + u], std::abs(df[kf] - pf[kf]),
          net.branches[static_cast<std::size_t>(kf)].from_number,
          net.branches[static_cast<std::size_t>(kf)].to_number, pf[kf], df[kf],
          std::abs(dv[kv] - pv[kv]), net.buses[static_cast<std::size_t>(kv)].number, pv[kv], dv[kv],
          w);
    }
  }
  return 0;
}
