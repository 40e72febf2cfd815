// SPDX-License-Identifier: MIT
// The AGC fallback's certificate (npcc/certify_fallback.hpp), the tuned gains it guards
// (npcc/tuned_agc.hpp against models/agc/tuned.json) and the frequency response bias
// (npcc/frequency_bias.hpp) against the DAE's own steady state.
#include <doctest/doctest.h>

#include <cmath>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "gridshield/control/pid_agc.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/npcc/certify_fallback.hpp"
#include "gridshield/npcc/frequency_bias.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "gridshield/npcc/tuned_agc.hpp"

using namespace gridshield;

namespace {
power::Npcc140PlantConfig variant(bool physical, double low_inertia) {
  power::Npcc140PlantConfig c;
  c.physical_equivalents = physical;
  c.low_inertia_level = low_inertia;
  return c;
}
npcc::ShieldSettings paper_settings(bool certify) {
  npcc::ShieldSettings s;
  s.agc = control::AgcConfig::paper();
  s.agc->certify = certify;
  return s;
}
}  // namespace

TEST_CASE("certify_fallback: the paper's gains take damping away on the base case as given") {
  const power::Npcc140Plant plant(variant(false, 0.0));
  const auto fb = npcc::make_fallback(plant, paper_settings(false));  // opted out: no throw
  npcc::CertifyOptions o;
  o.recovery = false;
  const auto c = npcc::certify_fallback(plant, fb, o);
  INFO(c.verdict);
  CHECK_FALSE(c.passed);
  CHECK(c.closed_unstable > c.open_unstable);  // a band mode with Re lambda > 0
  CHECK(c.worst.zeta < 0.0);
  CHECK(c.worst.freq_hz > 0.6);
  CHECK(c.worst.freq_hz < 0.9);
  CHECK(c.required_zeta == doctest::Approx(std::min(0.03, c.open_worst.zeta) - 0.002));
  // the builder refuses it unless the caller opts out, naming the mode
  CHECK_THROWS_WITH_AS(npcc::make_fallback(plant, paper_settings(true)),
                       doctest::Contains("takes damping away: fails"), ConfigError);
}

TEST_CASE("tuned AGC: the table equals the committed JSON and every variant's gains pass") {
  std::ifstream f(std::string(GRIDSHIELD_MODELS_DIR) + "/agc/tuned.json");
  REQUIRE(f.good());
  const auto j = nlohmann::json::parse(f);
  REQUIRE(j.at("variants").size() == npcc::kTunedAgc.size());
  npcc::CertifyOptions o;
  o.recovery = false;
  for (std::size_t i = 0; i < npcc::kTunedAgc.size(); ++i) {
    const auto& g = npcc::kTunedAgc[i];
    const auto& e = j["variants"][i];
    CAPTURE(e.at("name").get<std::string>());
    CHECK(e.at("physical_equivalents").get<bool>() == g.physical_equivalents);
    CHECK(e.at("low_inertia_level").get<double>() == doctest::Approx(g.low_inertia_level));
    CHECK(e.at("kp").get<double>() == doctest::Approx(g.kp).epsilon(1e-12));
    CHECK(e.at("ki").get<double>() == doctest::Approx(g.ki).epsilon(1e-12));
    CHECK(e.at("filter_s").get<double>() == doctest::Approx(g.filter_s).epsilon(1e-12));
    const power::Npcc140Plant plant(variant(g.physical_equivalents, g.low_inertia_level));
    const auto cfg = npcc::tuned_agc_config(plant);
    CHECK(cfg.kp == g.kp);
    const control::PidAgc fb(control::pid_agc_model_from_plant(plant, cfg));
    const auto c = npcc::certify_fallback(plant, fb, o);
    INFO(c.verdict);
    CHECK(c.passed);
    CHECK(c.closed_unstable <= c.open_unstable);
    CHECK(e.at("certificate").at("passed").get<bool>());
  }
}

TEST_CASE("make_shield's default fallback is the tuned, certified AGC of the plant's variant") {
  const power::Npcc140Plant plant(variant(true, 0.30));
  const auto fb = npcc::make_fallback(plant);
  const auto cfg = npcc::tuned_agc_config(plant);
  CHECK(fb.model().law == control::AgcLaw::incremental);
  CHECK(fb.model().kp == cfg.kp);
  CHECK(fb.model().ki == cfg.ki);
  CHECK(fb.model().rebias_mw_per_hz.size() == 6);
  // the full certificate's recovery run: the tuned AGC restores ACE after the reference step;
  // the paper's gains do not on this variant (their loop is unstable)
  const auto c = npcc::certify_fallback(plant, fb);
  INFO(c.verdict);
  CHECK(c.passed);
  CHECK(c.recovery_plant_failures == 0);
  CHECK(std::isfinite(c.ace_recovery_s));
  CHECK(c.ace_recovery_s < 40.0);
  const auto p = npcc::certify_fallback(plant, npcc::make_fallback(plant, paper_settings(false)));
  CHECK_FALSE(p.passed);
}

TEST_CASE("frequency response bias: the open loop settles at -dP / sum beta after a load step") {
  for (const bool physical : {false, true}) {
    power::Npcc140Plant plant(variant(physical, 0.0));
    const VecX beta = npcc::area_frequency_response_mw_per_hz(plant);
    CHECK((beta.array() > 0).all());
    CHECK(npcc::frequency_response_bias_mw_per_0p1hz(plant)[0] == doctest::Approx(-0.1 * beta[0]));
    power::dynamics::Event e;
    e.kind = power::dynamics::EventKind::load_step;
    e.index = npcc::detail::reference_step_bus(plant.network());
    e.t_s = 0.5;
    e.p_mw = 100.0;
    e.q_mvar = eval::load_step_q_mvar(plant.network(), 100.0);
    plant.schedule(e);
    const VecX hold = plant.setpoints();
    for (int k = 0; k < 900; ++k) REQUIRE(plant.step(hold) == StepStatus::ok);  // 90 s
    const double df = plant.f_coi_hz() - 60.0, pred = -100.0 / beta.sum();
    INFO("physical " << physical << ": settled df " << df << " Hz, -dP/beta " << pred << " Hz");
    // loads are constant admittances: the consumed step moves with |V|^2 (a few per cent)
    CHECK(df == doctest::Approx(pred).epsilon(0.15));
  }
}
