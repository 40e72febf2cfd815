// SPDX-License-Identifier: MIT
// PsseDynamicPlant on a case other than NPCC (the hand-made Kundur two-area case of
// tests/data/power/cases/kundur_two_area_handmade): sizes from the case, a flat start stays flat,
// and a setpoint step settles where the governors' droop puts it (docs/plant.md#any-case);
// NPCC read from its files behaves as the embedded NPCC plant; bad input is refused by name.
#include <doctest/doctest.h>

#include <cmath>
#include <complex>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>

#include "gridshield/npcc/plant.hpp"
#include "gridshield/power/psse_dynamic_plant.hpp"
#include "network_fixture.hpp"
#include "test_tmp.hpp"

namespace test_psse_dynamic_plant {

using gridshield::Index;
using gridshield::StepStatus;
namespace power = gridshield::power;

const std::string kKundur =
    std::string(GRIDSHIELD_TEST_DATA_DIR) + "/power/cases/kundur_two_area_handmade/kundur_two_area";

// Active losses of every in-service branch at the plant's bus voltages, MW.
double branch_losses_mw(const power::PsseDynamicPlant& p) {
  double sum = 0.0;
  for (Index k = 0; k < p.n_branch(); ++k) {
    const power::Branch& br = p.network().branches[static_cast<std::size_t>(k)];
    const power::BranchAdmittance y = power::branch_admittance(br);
    const auto vf = p.bus_voltages()[br.from], vt = p.bus_voltages()[br.to];
    sum +=
        (vf * std::conj(y.yff * vf + y.yft * vt) + vt * std::conj(y.ytf * vf + y.ytt * vt)).real();
  }
  return sum * p.network().base_mva;
}

TEST_CASE("PsseDynamicPlant: the Kundur two-area case, sized from its files") {
  power::PsseDynamicPlant plant(kKundur + ".raw", kKundur + ".dyr");
  CHECK(plant.n_bus() == 11);
  CHECK(plant.n_branch() == 12);  // 8 line circuits + 4 step-up transformers
  CHECK(plant.n_unit() == 4);
  CHECK(plant.n_area() == 2);
  CHECK(plant.observation_dim() == 2 * 11 + 1 + 12 + 4 + 11 + 2);
  CHECK(plant.action_dim() == 4);
  CHECK(plant.tie_branches().size() == 2);  // the two 8-9 circuits cross from area 1 to 2
  for (Index k = 0; k < 4; ++k) CHECK(plant.unit_governed(k));
  // flat start stays flat for 10 s
  const Eigen::VectorXd a = plant.setpoints();
  for (int k = 0; k < 100; ++k) REQUIRE(plant.step(a) == StepStatus::ok);
  CHECK(std::abs(plant.f_coi_hz() - 60.0) < 1e-6);
  for (Index a_i = 0; a_i < 2; ++a_i) CHECK(std::abs(plant.ace_mw()[a_i]) < 1e-3);
}

TEST_CASE("PsseDynamicPlant: a setpoint step settles on the droop line of the governors") {
  // Four TGOV1 units, R = 0.05 on 900 MVA, no turbine damping: in steady state every unit's
  // mechanical power moves by -(df/f0) MBASE / R, so the system's stiffness is
  // 4 * 900 / 0.05 / 60 = 1200 MW/Hz, and a +50 MW setpoint on G1 raises the frequency by
  // (50 MW - the change of total mechanical power) / 1200 MW/Hz. The loads are admittances, so
  // the total moves with the load-bus voltages; generation must follow the load.
  power::PsseDynamicPlant plant(kKundur + ".raw", kKundur + ".dyr");
  Eigen::VectorXd obs;
  plant.observe(obs);
  const power::ObservationLayout& L = plant.layout();
  const double gen0 = obs.segment(L.p_gen, 4).sum();
  const double load0 = obs.segment(L.p_load, 11).sum();
  const Eigen::VectorXd pm0 = plant.unit_pm_mw();
  const double loss0 = branch_losses_mw(plant);
  Eigen::VectorXd a = plant.setpoints();
  a[0] += 50.0;
  for (int k = 0; k < 900; ++k) REQUIRE(plant.step(a) == StepStatus::ok);  // 90 s
  plant.observe(obs);
  const double df = plant.f_coi_hz() - 60.0;
  const double dpm = (plant.unit_pm_mw() - pm0).sum();
  CHECK(df > 0.0);
  CHECK(df == doctest::Approx((50.0 - dpm) / 1200.0).epsilon(0.01));
  for (Index k = 1; k < 4; ++k)  // each unit on its droop line (no TGOV1 limit reached)
    CHECK(plant.unit_pm_mw()[k] - pm0[k] ==
          doctest::Approx(-df / 60.0 * 900.0 / 0.05).epsilon(0.01));
  // generation follows the load and the losses of the branches (the fixed shunts are
  // capacitors without conductance); mechanical power also covers the stator losses
  const double dgen = obs.segment(L.p_gen, 4).sum() - gen0;
  const double dload = obs.segment(L.p_load, 11).sum() - load0;
  const double dloss = branch_losses_mw(plant) - loss0;
  CHECK(dgen == doctest::Approx(dload + dloss).epsilon(1e-6));
  CHECK(std::abs(dgen - dpm) < 1.5);
  // the exporting area's ACE rises, the importing area's falls
  CHECK(plant.ace_mw()[0] > 10.0);
  CHECK(plant.ace_mw()[1] < -10.0);
  MESSAGE("df " << df << " Hz, d(mech) " << dpm << " MW, d(gen) " << dgen << " MW, d(load) "
                << dload << " MW, d(losses) " << dloss << " MW, ACE "
                << plant.ace_mw().transpose());
}

TEST_CASE("PsseDynamicPlant: NPCC read from its files steps as the embedded NPCC plant") {
  const std::string dir = GRIDSHIELD_MODELS_DIR "/npcc140/";
  power::PsseDynamicPlant generic(dir + "npcc.raw", dir + "npcc_full.dyr");
  power::Npcc140Plant npcc;
  REQUIRE(generic.observation_dim() == power::Npcc140Plant::kObservationDim);
  power::dynamics::Event e;
  e.t_s = 0.5;
  e.kind = power::dynamics::EventKind::load_step;
  e.index = 60;
  e.p_mw = 300.0;
  generic.schedule(e);
  npcc.schedule(e);
  Eigen::VectorXd og, on;
  for (int k = 0; k < 20; ++k) {
    REQUIRE(generic.step(generic.setpoints()) == StepStatus::ok);
    REQUIRE(npcc.step(npcc.setpoints()) == StepStatus::ok);
  }
  generic.observe(og);
  npcc.observe(on);
  CHECK((og - on).cwiseAbs().maxCoeff() == 0.0);  // the rules change limits, not the dynamics
  CHECK(generic.f_coi_hz() < 60.0 - 1e-3);
}

TEST_CASE(
    "PsseDynamicPlant names a collapse: loss of synchronism on NPCC, none after a survived trip") {
  // Bus 85 left with its two lines to 105 only (docs/plant.md#collapse): unit 86/1 (1650 MW)
  // cannot export its output and pulls out of step about 0.6 s after the trips.
  power::Npcc140Plant npcc;
  const power::Network& net = npcc.network();
  for (const auto& [a, b] : {std::pair{85, 88}, std::pair{85, 112}, std::pair{85, 87}})
    for (const Index k : network_fixture::branches_between(net, a, b))
      npcc.schedule({1.0, power::dynamics::EventKind::branch_trip, k});
  Index u86 = -1;
  for (Index k = 0; k < net.n_gen(); ++k)
    if (net.generators[static_cast<std::size_t>(k)].bus_number == 86) u86 = k;
  REQUIRE(u86 >= 0);
  for (int k = 0; k < 10; ++k) (void)npcc.step(npcc.setpoints());
  CHECK(npcc.collapse().kind == power::dynamics::CollapseKind::none);
  for (int k = 0; k < 10; ++k) (void)npcc.step(npcc.setpoints());
  REQUIRE(npcc.collapse().kind == power::dynamics::CollapseKind::loss_of_synchronism);
  CHECK(npcc.collapse().t_s > 1.3);
  CHECK(npcc.collapse().t_s < 1.9);
  CHECK(npcc.collapse().element[0] == u86);
  CHECK(npcc.collapse_report().find("86/1") != std::string::npos);
  // Kundur: one of the two 7-8 circuits tripped is survived
  power::PsseDynamicPlant kundur(kKundur + ".raw", kKundur + ".dyr");
  const Index k78 = kundur.network().find_branch(7, 8, "1");
  REQUIRE(k78 >= 0);
  kundur.schedule({1.0, power::dynamics::EventKind::branch_trip, k78});
  for (int k = 0; k < 100; ++k) REQUIRE(kundur.step(kundur.setpoints()) == StepStatus::ok);
  CHECK(kundur.collapse().kind == power::dynamics::CollapseKind::none);
}

TEST_CASE("PsseDynamicPlant: bad input is refused by name") {
  // a unit without a machine record
  std::ifstream in(kKundur + ".dyr");
  std::stringstream kept;
  std::string line;
  bool skip = false;
  while (std::getline(in, line)) {
    if (line.find("4 'GENROU'") != std::string::npos) skip = true;
    if (!skip) kept << line << "\n";
    if (skip && line.find('/') != std::string::npos) skip = false;
  }
  const std::string dyr = gridshield::testing::tmp_file("psse_dynamic_plant_no_g4.dyr");
  std::ofstream(dyr) << kept.str();
  try {
    power::PsseDynamicPlant p(kKundur + ".raw", dyr);
    FAIL("a unit without a machine model was accepted");
  } catch (const gridshield::ConfigError& err) {
    CHECK(std::string(err.what()).find("bus 4") != std::string::npos);
  }
  CHECK_THROWS_AS(
      power::PsseDynamicPlant(gridshield::testing::tmp_file("psse_dynamic_plant_missing.raw"),
                              kKundur + ".dyr"),
      gridshield::LoadError);
  power::PsseDynamicPlantConfig cfg;
  cfg.low_inertia_level = 1.5;
  CHECK_THROWS_WITH_AS(power::PsseDynamicPlant(kKundur + ".raw", kKundur + ".dyr", cfg),
                       doctest::Contains("low_inertia_level"), gridshield::ConfigError);
  // the NPCC plant keeps the study's four levels
  power::Npcc140PlantConfig npcc_cfg;
  npcc_cfg.low_inertia_level = 0.2;
  CHECK_THROWS_AS(power::Npcc140Plant{npcc_cfg}, gridshield::ConfigError);
}

}  // namespace test_psse_dynamic_plant
