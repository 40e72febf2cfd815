// SPDX-License-Identifier: MIT
// The CVU and swing-twin builders on the real NPCC 140-bus plant and its AC PTDF.
#include <doctest/doctest.h>

#include <cstdio>

#include "gridshield/concepts/verifier.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/power/ptdf.hpp"
#include "gridshield/verify/cvu.hpp"
#include "gridshield/verify/swing_twin.hpp"

using gridshield::VecX;
using gridshield::VerdictKind;
using gridshield::power::Npcc140Plant;
using namespace gridshield::verify;

static_assert(gridshield::VerifierFor<Cvu, Npcc140Plant>);
static_assert(gridshield::VerifierFor<SwingTwin, Npcc140Plant>);

TEST_CASE("verify builders from the NPCC plant: twin inertia, CVU on the base case") {
  Npcc140Plant plant;
  const SwingModel sm = swing_model_from_plant(plant);
  // the plant computes H_sys on its own (InertiaSummary): the twin must agree
  CHECK(sm.h_sys_s == doctest::Approx(plant.inertia_after().h_sys_all_s).epsilon(1e-12));
  CHECK(sm.s_sys_mva == doctest::Approx(plant.inertia_after().s_all_mva).epsilon(1e-12));
  std::printf(
      "  NPCC twin (stiff data): H_sys %.3f s, D_sys %.3f pu, K_gov %.3f pu, T_gov %.3f s, S %.0f "
      "MVA\n",
      sm.h_sys_s, sm.d_sys_pu, sm.gov_gain_pu, sm.t_gov_s, sm.s_sys_mva);
  SwingTwin twin(sm);
  VecX obs, a;
  plant.observe(obs);
  a = plant.setpoints();
  auto v = twin.check(plant, obs, a);
  CHECK(v.kind == VerdictKind::pass);
  CHECK(v.margin == doctest::Approx(obs[280] - 59.4).epsilon(1e-9));

  gridshield::power::PowerFlowData pf = plant.power_flow();
  gridshield::power::PtdfData ptdf(plant.network());
  REQUIRE(gridshield::power::compute_ptdf(plant.network(), pf, ptdf));
  Cvu cvu(cvu_model_from_plant(plant, ptdf, 10.24));
  CHECK(cvu.model().ha.rows() == 233);
  CHECK(cvu.model().ha.cols() == 48);
  v = cvu.check(plant, obs, a);
  std::printf("  NPCC CVU base case: %s, binding branch %d, headroom %.1f MW, V margin %.4f pu\n",
              std::string(gridshield::to_string(v.kind)).c_str(), v.element,
              cvu.data().line_headroom_mw, cvu.data().voltage_margin_pu);
  CHECK(v.accepted());
  // +400 MW asked on unit 0: repaired to the 300 MW ramp (or capacity) and screened
  a = plant.setpoints();
  a[0] += 400.0;
  v = cvu.check(plant, obs, a);
  CHECK(v.kind != VerdictKind::pass);
  CHECK(a[0] - plant.setpoints()[0] <= 300.0 + 1e-9);
  // the prediction is measured flow + H·A·Δa
  const VecX pred = obs.segment(281, 233) + cvu.model().ha * (a - plant.setpoints());
  CHECK((pred - cvu.data().flow_mw).cwiseAbs().maxCoeff() < 1e-9);
}
