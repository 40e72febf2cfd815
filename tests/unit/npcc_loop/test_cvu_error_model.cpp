// SPDX-License-Identifier: MIT
// The CVU's certified error (npcc/cvu_error_model.hpp against models/cvu/error_model.json, both
// written by paper/cvu_error_fit, docs/verifiers.md#certified-error), re-checked on fresh samples
// of the AC oracle, and the invariants of the quasi-static model it is measured on
// (power/quasi_static.hpp, docs/verifiers.md#quasi-static-model).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gridshield/npcc/certified_cvu_builder.hpp"
#include "gridshield/npcc/cvu_error_model.hpp"
#include "gridshield/npcc/cvu_step_error_model.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/power/quasi_static.hpp"
#include "gridshield/verify/certified_cvu.hpp"

using namespace gridshield;

// tests/CMakeLists.txt defines it; the fallback lets a lone syntax check from the source root
// compile this file.
#ifndef GRIDSHIELD_MODELS_DIR
#define GRIDSHIELD_MODELS_DIR "models"
#endif

// A named namespace: the unity build puts every file of this folder into one unit.
namespace cvu_error_test {

constexpr Index kUnits = power::Npcc140Plant::kUnits;

/// Holds the setpoints for `seconds`, as cvu_error_fit settles an operating point before
/// sampling.
void hold(power::Npcc140Plant& plant, double seconds) {
  const VecX sp = plant.setpoints();
  const auto steps = static_cast<int>(std::lround(seconds / plant.config().control_period_s));
  for (int k = 0; k < steps; ++k) REQUIRE(plant.step(sp) == StepStatus::ok);
}

/// The model at the live state with cvu_error_fit's one adjustment: a unit's valve limits
/// include the output it delivers (a unit held at a limit may report 1e-14 p.u. above it; the
/// library does the same now, see the last case below).
power::QuasiStaticModel live_model(const power::Npcc140Plant& plant) {
  auto m = power::quasi_static_from_dae(plant.dae());
  for (auto& q : m.units) {
    q.p_hi_pu = std::max(q.p_hi_pu, q.p_pu);
    q.p_lo_pu = std::min(q.p_lo_pu, q.p_pu);
  }
  return m;
}

VecX measured_generation(const power::Npcc140Plant& plant) {
  VecX obs;
  plant.observe(obs);
  return obs.segment(power::Npcc140Plant::kLayout.p_gen, kUnits);
}

/// Branch end flows (MW) of the model at its own operating point.
void base_flows(const power::QuasiStaticModel& m, VecX& pf, VecX& pt) {
  Eigen::VectorXcd v(m.n_bus());
  for (Index i = 0; i < m.n_bus(); ++i) v[i] = std::polar(m.vm[i], m.va[i]);
  Eigen::VectorXcd sf, st;
  power::quasi_static_branch_flows(m, v, sf, st);
  pf = sf.real() * m.base_mva;
  pt = st.real() * m.base_mva;
}

/// The units' settled output change for `delta` as the CVU computes it
/// (verify::settled_output_change with the model's shares and valve limits); false when the
/// units' ranges cannot take the imbalance.
bool settled_change(const power::QuasiStaticModel& m, const power::QuasiStaticSensitivity& s,
                    const VecX& delta, VecX& net) {
  VecX share(kUnits), lo(kUnits), hi(kUnits);
  for (Index u = 0; u < kUnits; ++u) {
    const auto& q = m.units[static_cast<std::size_t>(u)];
    share[u] = q.in_service ? q.weight : 0.0;
    lo[u] = q.p_lo_pu * m.base_mva;
    hi[u] = q.p_hi_pu * m.base_mva;
  }
  net.resize(kUnits);
  const VecX p = power::quasi_static_outputs(m) * m.base_mva;
  return verify::settled_output_change(delta, p, share, s.lambda_mw, lo, hi, net);
}

/// Per element (from ends, to ends, buses) |s net - true| - rel |s net| (what
/// scale_k (c1 x + c2 x^2) must cover) for the re-solved model, NaN for an element out of
/// service or not energised; false when the oracle does not converge. With `hold` (the model
/// re-solved for holding the setpoints in force) the truth is the step's, the re-solved change
/// less the hold's, and `net` is the step's settled change (docs/verifiers.md#step-error).
bool ac_errors(const power::QuasiStaticModel& m, const power::QuasiStaticSensitivity& s,
               const VecX& delta, const VecX& net, double rel_f, double rel_v, VecX& res,
               const power::QuasiStaticSolution* hold = nullptr) {
  const auto r = power::quasi_static_solve(m, delta);
  if (!r.converged) return false;
  VecX pf0, pt0;
  base_flows(m, pf0, pt0);
  if (hold) {
    pf0 = hold->s_from.real() * m.base_mva;
    pt0 = hold->s_to.real() * m.base_mva;
  }
  const VecX& vm0 = hold ? hold->vm : m.vm;
  const VecX pf = s.p_from_mw * net, pt = s.p_to_mw * net, pv = s.vm_pu * net;
  // the relative term's base, Σ_u |s_ku| |ΔP_u| (docs/verifiers.md#certified-error)
  const VecX an = net.cwiseAbs();
  const VecX af = s.p_from_mw.cwiseAbs() * an, at = s.p_to_mw.cwiseAbs() * an,
             av = s.vm_pu.cwiseAbs() * an;
  const Index l = m.n_branches();
  res.setConstant(2 * l + m.n_bus(), std::nan(""));
  for (Index k = 0; k < l; ++k) {
    if (!m.branches[static_cast<std::size_t>(k)].on) continue;
    res[k] = std::abs(pf[k] - (r.s_from[k].real() * m.base_mva - pf0[k])) - rel_f * af[k];
    res[l + k] = std::abs(pt[k] - (r.s_to[k].real() * m.base_mva - pt0[k])) - rel_f * at[k];
  }
  for (Index i = 0; i < m.n_bus(); ++i)
    if (m.live[static_cast<std::size_t>(i)])
      res[2 * l + i] = std::abs(pv[i] - (r.vm[i] - vm0[i])) - rel_v * av[i];
  return true;
}

double bound(double c1, double c2, double x) {
  return c1 * x + c2 * x * x;
}

}  // namespace cvu_error_test

using namespace cvu_error_test;

namespace cvu_error_test {

/// One generated model against the JSON of the same run: `k` its constants, `scale` its
/// per-element scales, `bands` / `band_scale` its load bands, `max_mw` its range, `shipped` and
/// `shipped_bands` what npcc::CvuSettings carries.
template <class Scale, class Bands, class BandScale>
void header_equals_json(const std::string& file, const npcc::CvuErrorConstants& k,
                        const Scale& scale, const Bands& bands, const BandScale& band_scale,
                        double max_mw, const verify::CvuErrorModel& shipped,
                        const verify::CvuErrorBands& shipped_bands, const char* dae_error,
                        const char* ac_error) {
  std::ifstream f(std::string(GRIDSHIELD_MODELS_DIR) + "/cvu/" + file);
  REQUIRE(f.good());
  const auto j = nlohmann::json::parse(f);
  // the claim the fit measured (docs/verifiers.md#dae-claims)
  CHECK(j.at("dae_error").get<std::string>() == dae_error);
  CHECK(j.at("ac_error").get<std::string>() == ac_error);
  CHECK(j.at("x_range_mw").at(1).get<double>() == doctest::Approx(max_mw).epsilon(1e-12));
  CHECK(j.at("flow_c1_mw_per_mw").get<double>() == doctest::Approx(k.flow_c1).epsilon(1e-12));
  CHECK(j.at("flow_c2_mw_per_mw2").get<double>() == doctest::Approx(k.flow_c2).epsilon(1e-12));
  CHECK(j.at("voltage_c1_pu_per_mw").get<double>() == doctest::Approx(k.voltage_c1).epsilon(1e-12));
  CHECK(j.at("voltage_c2_pu_per_mw2").get<double>() ==
        doctest::Approx(k.voltage_c2).epsilon(1e-12));
  CHECK(j.at("flow_rel").get<double>() == doctest::Approx(k.flow_rel).epsilon(1e-12));
  CHECK(j.at("voltage_rel").get<double>() == doctest::Approx(k.voltage_rel).epsilon(1e-12));
  CHECK(k.flow_rel >= 0.0);
  CHECK(k.voltage_rel >= 0.0);
  CHECK(j.at("safety").get<double>() >= 1.0);
  // a bound, not a fit: positive where errors exist, and what its own run held out stays under it
  CHECK(k.flow_c1 + k.flow_c2 > 0.0);
  CHECK(k.voltage_c1 + k.voltage_c2 > 0.0);
  CHECK(k.flow_c1 >= 0.0);
  CHECK(k.flow_c2 >= 0.0);
  CHECK(k.voltage_c1 >= 0.0);
  CHECK(k.voltage_c2 >= 0.0);
  // the global bound covers every held-out sample of its run
  for (const char* o : {"ac", "dae"}) {
    CAPTURE(o);
    CHECK(j.at("held_out").at(o).at("flow_exceed").get<int>() == 0);
    CHECK(j.at("held_out").at(o).at("voltage_exceed").get<int>() == 0);
  }
  // per element: the header's scales are the JSON's, sized for this case, in [0, 1]
  const auto& pe = j.at("per_element");
  CHECK(pe.at("branches").get<Index>() == power::Npcc140Plant::kBranches);
  CHECK(pe.at("buses").get<Index>() == power::Npcc140Plant::kBuses);
  const auto sc = pe.at("scale").get<std::vector<double>>();
  REQUIRE(sc.size() == scale.size());
  int differ = 0, outside = 0;
  for (std::size_t e = 0; e < sc.size(); ++e) {
    differ += sc[e] != doctest::Approx(scale[e]).epsilon(1e-12) ? 1 : 0;
    outside += scale[e] >= 0.0 && scale[e] <= 1.0 ? 0 : 1;
  }
  CHECK(differ == 0);
  CHECK(outside == 0);
  // the shipped settings carry the scales
  REQUIRE(shipped.scale.size() == static_cast<Index>(sc.size()));
  CHECK(shipped.scale[0] == scale[0]);
  CHECK(shipped.flow_c1 == k.flow_c1);
  // load bands (docs/verifiers.md#load-bands): the header's are the JSON's, in level order and
  // not overlapping (a band's constants may exceed the all-level fit's: its own optimum of c1
  // against c2 on fewer samples)
  const auto& jb = j.at("load_bands").at("bands");
  REQUIRE(jb.size() == bands.size());
  REQUIRE(shipped_bands.bands.size() == jb.size());
  CHECK(jb.size() >= 3);
  for (std::size_t b = 0; b < jb.size(); ++b) {
    CAPTURE(b);
    const auto& c = bands[b];
    CHECK(jb[b].at("level_lo").get<double>() == doctest::Approx(c.level_lo).epsilon(1e-12));
    CHECK(jb[b].at("level_hi").get<double>() == doctest::Approx(c.level_hi).epsilon(1e-12));
    CHECK(jb[b].at("flow_c1_mw_per_mw").get<double>() ==
          doctest::Approx(c.error.flow_c1).epsilon(1e-12));
    CHECK(jb[b].at("voltage_c1_pu_per_mw").get<double>() ==
          doctest::Approx(c.error.voltage_c1).epsilon(1e-12));
    CHECK(jb[b].at("flow_rel").get<double>() == doctest::Approx(c.error.flow_rel).epsilon(1e-12));
    CHECK(c.level_lo <= c.level_hi);
    if (b > 0) CHECK(bands[b - 1].level_hi < c.level_lo);
    const auto bs = jb[b].at("scale").get<std::vector<double>>();
    REQUIRE(bs.size() == band_scale[b].size());
    int bd = 0;
    for (std::size_t e = 0; e < bs.size(); ++e)
      bd += bs[e] != doctest::Approx(band_scale[b][e]).epsilon(1e-12) ? 1 : 0;
    CHECK(bd == 0);
  }
}

}  // namespace cvu_error_test

TEST_CASE("CVU error model: the header equals the committed JSON") {
  static_assert(npcc::kCvuErrorBranches ==
                static_cast<std::size_t>(power::Npcc140Plant::kBranches));
  static_assert(npcc::kCvuErrorBuses == static_cast<std::size_t>(power::Npcc140Plant::kBuses));
  const npcc::CvuSettings cs;
  header_equals_json("error_model.json", npcc::kCvuErrorModel, npcc::kCvuErrorScale,
                     npcc::kCvuErrorBands, npcc::kCvuErrorBandScale, npcc::kCvuErrorMaxMw, cs.error,
                     cs.error_bands, "pair", "whole");
}

TEST_CASE("CVU step error model: the header equals the committed JSON") {
  static_assert(npcc::kCvuStepErrorBranches ==
                static_cast<std::size_t>(power::Npcc140Plant::kBranches));
  static_assert(npcc::kCvuStepErrorBuses == static_cast<std::size_t>(power::Npcc140Plant::kBuses));
  const npcc::CvuSettings cs;
  CHECK(cs.separate_step_error);
  CHECK(cs.step_error_max_mw == npcc::kCvuStepErrorMaxMw);
  header_equals_json("step_error_model.json", npcc::kCvuStepErrorModel, npcc::kCvuStepErrorScale,
                     npcc::kCvuStepErrorBands, npcc::kCvuStepErrorBandScale,
                     npcc::kCvuStepErrorMaxMw, cs.step_error, cs.step_error_bands, "step", "step");
}

// Every held-out sample under every element's own bound (a_k scales the global one), of the
// all-level model and of each load band, for both committed models (the whole prediction's and
// the step's, docs/verifiers.md#step-error). Not met by the committed fits
// (docs/verifiers.md#certified-error, #load-bands); reported until a sharper per-element rule
// meets it.
TEST_CASE("CVU error model: held-out samples under every element's own bound (target)" *
          doctest::may_fail()) {
  for (const char* file : {"error_model.json", "step_error_model.json"}) {
    CAPTURE(file);
    std::ifstream f(std::string(GRIDSHIELD_MODELS_DIR) + "/cvu/" + file);
    REQUIRE(f.good());
    const auto j = nlohmann::json::parse(f);
    std::printf("  %s:\n", file);
    const auto& h = j.at("per_element").at("held_out");
    for (const char* o : {"ac", "dae"}) {
      std::printf(
          "  held out, %s: %d of %d samples over an element's bound (%lld of %lld "
          "element-samples), largest ratio flows %.3f, voltages %.3f\n",
          o, h.at(o).at("samples_exceed").get<int>(), h.at(o).at("samples").get<int>(),
          h.at(o).at("element_samples_exceed").get<long long>(),
          h.at(o).at("element_samples").get<long long>(),
          h.at(o).at("flow_max_ratio").get<double>(),
          h.at(o).at("voltage_max_ratio").get<double>());
      CHECK(h.at(o).at("samples_exceed").get<int>() == 0);
    }
    for (const auto& b : j.at("load_bands").at("bands")) {
      std::printf(
          "  held out, load band %.4f-%.4f: %d of %d samples over an element's bound, largest "
          "ratio flows %.3f, voltages %.3f\n",
          b.at("level_lo").get<double>(), b.at("level_hi").get<double>(),
          b.at("held_out_samples_exceed").get<int>(), b.at("held_out_samples").get<int>(),
          b.at("held_out_flow_max_ratio").get<double>(),
          b.at("held_out_voltage_max_ratio").get<double>());
      CHECK(b.at("held_out_samples_exceed").get<int>() == 0);
    }
  }
}

// Both claims (docs/verifiers.md#step-error): the whole prediction from the measured outputs
// against its model, and the step from the setpoints in force against the step's model (within
// the largest step its fit drew).
TEST_CASE(
    "CVU error model: fresh AC-oracle samples at load 0.9 and 1.1 stay under every element's "
    "bound") {
  for (const bool step : {false, true}) {
    CAPTURE(step);
    const auto nl = static_cast<Index>(npcc::kCvuErrorBranches);
    const double max_mw = step ? npcc::kCvuStepErrorMaxMw : npcc::kCvuErrorMaxMw;
    double worst_f = 0.0, worst_v = 0.0;  // largest residual / own bound
    std::mt19937_64 rng(step ? 0xC0FFEF : 0xC0FFEE);
    auto uniform = [&rng] { return (static_cast<double>(rng() >> 11) + 0.5) * 0x1.0p-53; };
    auto normal = [&] {
      return std::sqrt(-2.0 * std::log(uniform())) *
             std::cos(2.0 * 3.14159265358979323846 * uniform());
    };
    int checked = 0;
    for (const double load : {0.9, 1.1}) {
      power::Npcc140PlantConfig cfg;
      cfg.load_scale = load;
      power::Npcc140Plant plant(cfg);
      hold(plant, 30.0);
      // the error the CVU applies here: its load bands' (docs/verifiers.md#load-bands)
      const verify::CvuErrorModel k = step ? npcc::cvu_step_error_at(plant, npcc::CvuSettings{})
                                           : npcc::cvu_error_at(plant, npcc::CvuSettings{});
      const auto m = live_model(plant);
      // the CVU's own rows (the default hybrid: AVR buses from the settled response)
      const npcc::CvuLinearModel lin = npcc::cvu_linear_model(plant);
      power::QuasiStaticSensitivity s;
      s.p_from_mw = lin.s_from;
      s.p_to_mw = lin.s_to;
      s.vm_pu = lin.s_v;
      s.lambda_mw = lin.lambda_mw;
      const VecX p_meas = measured_generation(plant), sp = plant.setpoints();
      // the box cvu_error_fit clips to: capacity and valve limits within the ramp budget
      VecX lo(kUnits), hi(kUnits);
      for (Index u = 0; u < kUnits; ++u) {
        const auto& q = m.units[static_cast<std::size_t>(u)];
        lo[u] = std::max(
            {plant.p_min_mw()[u], q.p_lo_pu * m.base_mva, sp[u] - plant.ramp_mw_per_step()});
        hi[u] = std::min(
            {plant.p_max_mw()[u], q.p_hi_pu * m.base_mva, sp[u] + plant.ramp_mw_per_step()});
        if (lo[u] > hi[u]) lo[u] = hi[u] = sp[u];
      }
      // the step's claim: against holding the setpoints in force
      const power::QuasiStaticSolution hold = power::quasi_static_solve(m, sp - p_meas);
      REQUIRE(hold.converged);
      VecX net_hold;
      REQUIRE(settled_change(m, s, sp - p_meas, net_hold));
      for (int i = 0; i < 30; ++i) {
        const int kind = i % 3;  // unbalanced, balanced, aligned with one branch's from-end row
        const double target = std::pow(max_mw, uniform());
        VecX d = VecX::Zero(kUnits);
        if (kind == 2) {
          const auto br = static_cast<Index>(uniform() * static_cast<double>(m.n_branches()));
          const VecX row = s.p_from_mw.row(br).transpose();
          std::vector<Index> order(static_cast<std::size_t>(kUnits));
          for (Index u = 0; u < kUnits; ++u) order[static_cast<std::size_t>(u)] = u;
          std::stable_sort(order.begin(), order.end(),
                           [&](Index a, Index b) { return std::abs(row[a]) > std::abs(row[b]); });
          const double sign = uniform() < 0.5 ? -1.0 : 1.0;
          for (std::size_t t = 0; t < 1 + static_cast<std::size_t>(uniform() * 6); ++t)
            d[order[t]] = sign * row[order[t]];
        } else {
          for (Index u = 0; u < kUnits; ++u) d[u] = normal();
          if (kind == 1) d.array() -= d.mean();
        }
        if (d.lpNorm<1>() > 0) d *= target / d.lpNorm<1>();
        const VecX proposal = (sp + d).cwiseMax(lo).cwiseMin(hi);
        const VecX delta = proposal - p_meas;
        VecX net;
        if (!settled_change(m, s, delta, net)) continue;  // the CVU rejects these
        if (step) net -= net_hold;
        const double x = net.lpNorm<1>();
        if (x < 1.0 || x > max_mw) continue;  // the bound is fitted on [1, max_mw] MW
        VecX res;
        // cvu_error_fit skips those that do not converge too
        if (!ac_errors(m, s, delta, net, k.flow_rel, k.voltage_rel, res, step ? &hold : nullptr))
          continue;
        CAPTURE(load);
        CAPTURE(kind);
        CAPTURE(x);
        int over = 0;
        for (Index e = 0; e < res.size(); ++e) {
          if (std::isnan(res[e])) continue;
          const bool flow = e < 2 * nl;
          const double b = k.scale_of(e) * (flow ? bound(k.flow_c1, k.flow_c2, x)
                                                 : bound(k.voltage_c1, k.voltage_c2, x));
          // the global bound covers the element too (the scale is at most 1)
          over += res[e] > b ? 1 : 0;
          if (b > 0) (flow ? worst_f : worst_v) = std::max(flow ? worst_f : worst_v, res[e] / b);
        }
        CHECK(over == 0);
        ++checked;
      }
    }
    std::printf(
        "  per-element re-check (%s): %d samples, largest residual / own bound %.3f (flows), "
        "%.3f (voltages)\n",
        step ? "step" : "whole", checked, worst_f, worst_v);
    CHECK(checked >= 40);
  }
}

TEST_CASE("quasi-static model: residual, Jacobian, sensitivities and the zero change") {
  power::Npcc140Plant plant;
  const auto m = live_model(plant);
  const Index n = m.n_bus();
  const VecX z0 = power::quasi_static_point(m), p0 = power::quasi_static_outputs(m);

  // the live state solves the model with lambda = 0 (docs/verifiers.md#quasi-static-model)
  VecX f;
  REQUIRE(power::quasi_static_residual(m, z0, p0, f));
  CHECK(f.lpNorm<Eigen::Infinity>() < 1e-9);

  // analytic Jacobians against central differences at a perturbed point; the outputs stay clear
  // of the valve limits there, where P = clamp(p + w lambda) has a kink
  std::mt19937_64 rng(4242);
  std::uniform_real_distribution<double> jitter(-1.0, 1.0);
  VecX z = z0, p = p0;
  for (Index i = 0; i < n; ++i)
    if (m.live[static_cast<std::size_t>(i)]) {
      z[i] += 1e-3 * jitter(rng);
      z[n + i] += 1e-3 * jitter(rng);
    }
  z[2 * n] = 0.02;
  for (Index u = 0; u < m.n_units(); ++u) {
    const auto& q = m.units[static_cast<std::size_t>(u)];
    p[u] = std::clamp(p[u] + 1e-3 * jitter(rng), q.p_lo_pu + 0.01 - q.weight * z[2 * n],
                      q.p_hi_pu - 0.01 - q.weight * z[2 * n]);
  }
  MatX j, jp;
  REQUIRE(power::quasi_static_jacobian(m, z, p, j, jp));
  constexpr double h = 1e-6;
  MatX jfd(j.rows(), j.cols()), jpfd(jp.rows(), jp.cols());
  VecX fp, fm;
  for (Index c = 0; c < z.size(); ++c) {
    VecX zp = z, zm = z;
    zp[c] += h;
    zm[c] -= h;
    REQUIRE(power::quasi_static_residual(m, zp, p, fp));
    REQUIRE(power::quasi_static_residual(m, zm, p, fm));
    jfd.col(c) = (fp - fm) / (2 * h);
  }
  for (Index u = 0; u < p.size(); ++u) {
    VecX pp = p, pm = p;
    pp[u] += h;
    pm[u] -= h;
    REQUIRE(power::quasi_static_residual(m, z, pp, fp));
    REQUIRE(power::quasi_static_residual(m, z, pm, fm));
    jpfd.col(u) = (fp - fm) / (2 * h);
  }
  CHECK((j - jfd).lpNorm<Eigen::Infinity>() <= 1e-5 * j.lpNorm<Eigen::Infinity>());
  CHECK((jp - jpfd).lpNorm<Eigen::Infinity>() <= 1e-5 * jp.lpNorm<Eigen::Infinity>());

  // the sensitivities are the re-solved model's response to 1 MW, unit by unit: the central
  // difference of +-1 MW cancels the second-order term, which for a unit behind reactance is a
  // few 1e-3 of its column on its own (docs/verifiers.md#certified-error measures that part)
  const auto s = power::quasi_static_sensitivity(m);
  VecX pf0, pt0;
  base_flows(m, pf0, pt0);
  auto rel = [](const VecX& got, const VecX& want) {
    return (got - want).lpNorm<Eigen::Infinity>() / want.lpNorm<Eigen::Infinity>();
  };
  for (Index u = 0; u < m.n_units(); ++u) {
    if (!m.units[static_cast<std::size_t>(u)].in_service) continue;
    VecX dp = VecX::Zero(m.n_units());
    dp[u] = 1.0;
    const auto up = power::quasi_static_solve(m, dp), down = power::quasi_static_solve(m, -dp);
    REQUIRE(up.converged);
    REQUIRE(down.converged);
    CAPTURE(u);
    CHECK(rel(0.5 * (up.s_from - down.s_from).real() * m.base_mva, s.p_from_mw.col(u)) <= 1e-3);
    CHECK(rel(0.5 * (up.s_to - down.s_to).real() * m.base_mva, s.p_to_mw.col(u)) <= 1e-3);
    CHECK(rel(0.5 * (up.vm - down.vm), s.vm_pu.col(u)) <= 1e-3);
    CHECK(0.5 * (up.lambda_mw - down.lambda_mw) == doctest::Approx(s.lambda_mw[u]).epsilon(1e-3));
  }

  // a balanced change that moves no unit (delta = 0) changes nothing
  const auto r0 = power::quasi_static_solve(m, VecX::Zero(m.n_units()));
  REQUIRE(r0.converged);
  CHECK((r0.vm - m.vm).lpNorm<Eigen::Infinity>() < 1e-9);
  CHECK((r0.va - m.va).lpNorm<Eigen::Infinity>() < 1e-9);
  CHECK(std::abs(r0.lambda_mw) < 1e-7);
  CHECK((r0.s_from.real() * m.base_mva - pf0).lpNorm<Eigen::Infinity>() < 1e-6);
  CHECK((r0.s_to.real() * m.base_mva - pt0).lpNorm<Eigen::Infinity>() < 1e-6);
}

// A defect found by cvu_error_fit, fixed in quasi_static_from_dae: at load_scale 1.2 some units
// sit at a valve limit widened to their initial valve position and report an output 1e-14 p.u.
// above it; qs_output called them saturated and quasi_static_sensitivity gave them a zero column,
// although a setpoint decrease moves them. The limits now include the output delivered.
TEST_CASE("quasi-static model: a unit held at its valve limit keeps its sensitivities") {
  power::Npcc140PlantConfig cfg;
  cfg.load_scale = 1.2;
  const power::Npcc140Plant plant(cfg);
  const auto m = power::quasi_static_from_dae(plant.dae());
  const auto s = power::quasi_static_sensitivity(m);
  for (Index u = 0; u < m.n_units(); ++u) {
    const auto& q = m.units[static_cast<std::size_t>(u)];
    if (!q.in_service || q.p_pu < q.p_hi_pu - 1e-9) continue;
    constexpr double h = 0.01;  // MW, down: the feasible direction at an upper limit
    VecX dp = VecX::Zero(m.n_units());
    dp[u] = -h;
    const auto r = power::quasi_static_solve(m, dp);
    REQUIRE(r.converged);
    CAPTURE(u);
    CHECK(-r.lambda_mw / h == doctest::Approx(s.lambda_mw[u]).epsilon(1e-2));
  }
}
