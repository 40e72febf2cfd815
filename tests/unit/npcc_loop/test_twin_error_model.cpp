// SPDX-License-Identifier: MIT
// The counterfactual twin's certified error (npcc/twin_error_model.hpp against
// models/twin/error_model.json, both written by paper/twin_error_fit, docs/verifiers.md#twin-v2):
// the header equals the JSON, the builder picks the row of the plant's configuration, and the
// bound holds on a few fresh DAE pairs at operating points and proposals the fit did not draw.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gridshield/eval/protocol.hpp"
#include "gridshield/npcc/counterfactual_twin_builder.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/twin_error_model.hpp"

// tests/CMakeLists.txt defines it; the fallback lets a lone syntax check from the source root
// compile this file.
#ifndef GRIDSHIELD_MODELS_DIR
#define GRIDSHIELD_MODELS_DIR "models"
#endif

// A named namespace: the unity build puts every file of this folder into one unit.
namespace twin_error_test {
using namespace gridshield;
using power::Npcc140Plant;
constexpr auto kL = Npcc140Plant::kLayout;

/// sup_k |(f_B - f_A)[k] - (G_f delta)[k]| of one DAE pair (twin_error_fit's sample): A holds the
/// setpoints, B the setpoints plus `delta` (as the plant clamps it) from the check on, `pre`
/// steps after the start (the extreme step's events when `extreme`). Returns the error and sets
/// `x` = ||delta||_1 after valve clipping.
double pair_error(const power::Npcc140PlantConfig& cfg, bool extreme, int pre, const VecX& delta,
                  double& x) {
  Npcc140Plant pa(cfg), pb(cfg);
  if (extreme)
    for (const auto& ep : eval::make_protocol(pa.network()))
      if (ep.name == "extreme-step")
        for (const auto& e : ep.events) {
          pa.schedule(e);
          pb.schedule(e);
        }
  const VecX sp = pa.setpoints();
  for (int k = 0; k < pre; ++k) {
    REQUIRE(pa.step(sp) == StepStatus::ok);
    REQUIRE(pb.step(sp) == StepStatus::ok);
  }
  VecX ab = sp + delta;
  pb.clamp_action(ab);
  const auto m = npcc::counterfactual_twin_model(pa);
  verify::CounterfactualTwinData td(m);
  VecX obs;
  pa.observe(obs);
  verify::twin_predict(m, td, obs[kL.f_coi], pa.rocof_hz_per_s(), sp, sp, ab,
                       obs.segment(kL.p_gen, Npcc140Plant::kUnits), obs.segment(kL.ace, m.n_areas));
  x = td.delta_l1_mw;
  double err = 0.0;
  for (Index k = 0; k < m.n_steps; ++k) {
    REQUIRE(pa.step(sp) == StepStatus::ok);
    REQUIRE(pb.step(ab) == StepStatus::ok);
    err = std::max(err, std::abs(td.df_hz[k] - (pb.f_coi_hz() - pa.f_coi_hz())));
  }
  return err;
}
}  // namespace twin_error_test

using namespace gridshield;

TEST_CASE("twin error model: the header equals the committed JSON") {
  std::ifstream f(std::string(GRIDSHIELD_MODELS_DIR) + "/twin/error_model.json");
  REQUIRE(f.good());
  const auto j = nlohmann::json::parse(f);
  const auto& rows = j.at("rows");
  REQUIRE(rows.size() == std::size(npcc::kTwinErrorModels));
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const auto& jr = rows[r];
    const auto& k = npcc::kTwinErrorModels[r];
    CAPTURE(r);
    CHECK(jr.at("physical_equivalents").get<bool>() == k.physical_equivalents);
    CHECK(jr.at("load_scale_max").get<double>() == doctest::Approx(k.load_scale_max));
    CHECK(jr.at("c0_hz").get<double>() == doctest::Approx(k.error.c0_hz).epsilon(1e-12));
    CHECK(jr.at("c1_hz_per_mw").get<double>() ==
          doctest::Approx(k.error.c1_hz_per_mw).epsilon(1e-12));
    CHECK(jr.at("c2_hz_per_mw2").get<double>() ==
          doctest::Approx(k.error.c2_hz_per_mw2).epsilon(1e-12));
    // a bound, not a fit: non-negative, positive somewhere, fitted on samples
    CHECK(k.error.c0_hz > 0.0);
    CHECK(k.error.c1_hz_per_mw >= 0.0);
    CHECK(k.error.c2_hz_per_mw2 >= 0.0);
    CHECK(jr.at("fit_samples").get<int>() > 20);
    CHECK(jr.at("held_out_samples").get<int>() > 10);
  }
  CHECK(j.at("safety").get<double>() >= 1.0);
  CHECK(j.at("quick").get<bool>() == false);  // the committed constants come from a full run
  // pairs whose DAE did not survive the proposal are left out of the fit: only large drops
  for (const auto& item : j.at("failed_pairs_by_kind").items()) {
    const std::string kind = item.key();  // a named copy: clang 14 cannot capture a binding
    CAPTURE(kind);
    CHECK((kind == "ramp_box_down" || kind == "effective_down" || kind == "all_down"));
  }
  CHECK(j.at("held_out_exceed_total").get<int>() == 0);
}

TEST_CASE("twin error model: the builder uses the row of the plant's configuration") {
  struct Case {
    bool physical;
    double load;
  };
  for (const Case c :
       {Case{false, 0.8}, Case{false, 1.1}, Case{false, 1.2}, Case{true, 1.0}, Case{true, 1.2}}) {
    power::Npcc140PlantConfig cfg;
    cfg.physical_equivalents = c.physical;
    cfg.load_scale = c.load;
    const std::size_t r = npcc::twin_error_row(cfg);
    CAPTURE(c.physical);
    CAPTURE(c.load);
    REQUIRE(r < std::size(npcc::kTwinErrorModels));
    const auto& row = npcc::kTwinErrorModels[r];
    CHECK(row.physical_equivalents == c.physical);
    CHECK(c.load <= row.load_scale_max);
    for (std::size_t q = 0; q < r; ++q)  // the first row that covers it
      CHECK(!(npcc::kTwinErrorModels[q].physical_equivalents == c.physical &&
              c.load <= npcc::kTwinErrorModels[q].load_scale_max));
  }
  const Npcc140Plant plant;
  const auto m = npcc::counterfactual_twin_model(plant);
  const auto& e = npcc::kTwinErrorModels[npcc::twin_error_row(plant.config())].error;
  CHECK(m.error.c0_hz == e.c0_hz);
  CHECK(m.error.c1_hz_per_mw == e.c1_hz_per_mw);
  CHECK(m.error.c2_hz_per_mw2 == e.c2_hz_per_mw2);
}

TEST_CASE("twin error model: fresh DAE pairs off the fit's grid stay under the bound") {
  // load 0.95 / 1.05 and low inertia 0.15 are not on twin_error_fit's grid; 2.6 s is not one of
  // its check times; the proposal sizes are not among its sizes
  struct Case {
    bool physical;
    double load, inertia;
    bool extreme;
    int pre;
    double l1_mw;  ///< spread over every unit in proportion to its index (one sign)
    double sign;
  };
  int checked = 0;
  for (const Case c : {Case{false, 0.95, 0.15, false, 4, 700.0, 1.0},
                       Case{false, 1.05, 0.15, true, 26, 2200.0, -1.0},
                       Case{true, 0.95, 0.0, true, 26, 1500.0, -1.0},
                       Case{true, 1.05, 0.15, false, 4, 400.0, 1.0}}) {
    power::Npcc140PlantConfig cfg;
    cfg.physical_equivalents = c.physical;
    cfg.load_scale = c.load;
    cfg.low_inertia_level = c.inertia;
    VecX d(Npcc140Plant::kUnits);
    for (Index i = 0; i < d.size(); ++i) d[i] = 1.0 + static_cast<double>(i % 7);
    d *= c.sign * c.l1_mw / d.sum();
    d = d.cwiseMin(299.0).cwiseMax(-299.0);
    double x = 0.0;
    const double err = twin_error_test::pair_error(cfg, c.extreme, c.pre, d, x);
    const auto& e = npcc::kTwinErrorModels[npcc::twin_error_row(cfg)].error;
    MESSAGE("physical " << c.physical << ", load " << c.load << ", LI " << c.inertia
                        << std::string(c.extreme ? ", extreme step" : ", quiet") << ": |d|_1 = "
                        << x << " MW, error " << err << " Hz, bound " << e(x) << " Hz");
    CHECK(x > 0.5 * c.l1_mw);
    CHECK(err <= e(x));
    CHECK(err > 0.0);  // the pair is not trivially exact
    ++checked;
  }
  CHECK(checked == 4);
}
