// SPDX-License-Identifier: MIT
// The LQR for ACE (control/lqr_ace.hpp, docs/controllers.md#lqr-for-ace) on the NPCC plant:
// the gain, the sampled closed loop (npcc/lqr_ace_loop.hpp) against the open loop, and a load
// step in NYISO that every area's ACE must recover from.
#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <string>

#include "gridshield/control/lqr_ace.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/npcc/lqr_ace_loop.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/small_signal_loop.hpp"

namespace lqr_ace_npcc_test {

using namespace gridshield;

/// The default design on the default plant; the stiff data (four H = 1000 s equivalents) is why
/// the residual is accepted up to 1e-4, as examples/paper/results_table.cpp does for the LQR.
struct AceDesign {
  control::LqrAceParams params;
  control::LqrSolution lqr;
};

const AceDesign& ace_design() {
  static const AceDesign d = [] {
    const power::Npcc140Plant plant;
    AceDesign out;
    out.params = control::lqr_ace_params_from_plant(plant);
    control::CareOptions care;
    care.accept_residual = 1e-4;
    out.lqr = control::lqr_ace(control::make_lqr_ace_model(out.params), care);
    return out;
  }();
  return d;
}

/// Eigenvalues of a sampled map outside the unit circle (|mu| > 1 + 1e-5), and the largest |mu|.
struct UnitCircleCount {
  int outside = 0;
  double max_abs = 0.0;
};

UnitCircleCount count_outside(const MatX& phi) {
  Eigen::EigenSolver<MatX> es(phi, false);
  REQUIRE(es.info() == Eigen::Success);
  UnitCircleCount c;
  for (Index i = 0; i < es.eigenvalues().size(); ++i) {
    const double m = std::abs(es.eigenvalues()[i]);
    c.max_abs = std::max(c.max_abs, m);
    if (m > 1.0 + 1e-5) ++c.outside;
  }
  return c;
}

/// The bus of the protocol's "extreme-step" episode: the largest load bus of NYISO.
Index nyiso_largest_load_bus(const power::Network& net) {
  eval::ProtocolConfig cfg;
  cfg.random_episodes = 0;
  for (const auto& ep : eval::make_protocol(net, cfg))
    if (ep.name == "extreme-step") return ep.events.front().index;
  FAIL("the protocol has no extreme-step episode");
  return -1;
}

}  // namespace lqr_ace_npcc_test

TEST_CASE("LQR for ACE on NPCC: the gain, and the sampled closed loop adds no unstable mode") {
  using namespace lqr_ace_npcc_test;
  const AceDesign& d = ace_design();
  const Index n = 48, m = 6;
  REQUIRE(d.lqr.k.rows() == n);
  REQUIRE(d.lqr.k.cols() == n + m + 1);
  CHECK(d.lqr.relative_residual <= 1e-4);
  CHECK(d.lqr.max_closed_loop_real < 0.0);
  // Each area's own units answer its ACE integral (summed gain, 1/s).
  std::string own;
  for (Index a = 0; a < m; ++a) {
    double k_own = 0.0;
    for (Index j = 0; j < n; ++j)
      if (d.params.unit_area[static_cast<std::size_t>(j)] == a) k_own += d.lqr.k(j, 1 + a);
    CHECK(k_own > 0.0);
    own += " " + std::to_string(k_own);
  }

  const power::Npcc140Plant plant;
  const npcc::LinearPlant lp = npcc::linearise_plant(plant);
  const npcc::SampledPlant sp = npcc::sample_plant(lp, 0.1);
  const npcc::SampledLoop loop = npcc::lqr_ace_loop(lp, sp, d.lqr.k);
  CHECK(loop.name == "LQR-ACE");
  CHECK(loop.phi.rows() == sp.phi.rows() + m);
  const UnitCircleCount open = count_outside(npcc::open_loop(sp).phi);
  const UnitCircleCount closed = count_outside(loop.phi);
  MESSAGE("NPCC LQR for ACE: CARE rel residual (scaled) "
          << d.lqr.relative_residual << ", max Re(A - BK) " << d.lqr.max_closed_loop_real
          << " 1/s, own-area integral gains" << own << " 1/s; sampled loop: " << closed.outside
          << " |mu| > 1 + 1e-5 (open loop " << open.outside << "), max |mu| " << closed.max_abs
          << " (open loop " << open.max_abs << ")");
  CHECK(closed.outside <= open.outside);
  CHECK(closed.max_abs <= open.max_abs + 1e-6);
  // summarise_damping points into the mode lists: they must outlive it.
  const auto modes = npcc::loop_modes(loop, lp);
  const auto modes_open = npcc::loop_modes(npcc::open_loop(sp), lp);
  const auto damping = npcc::summarise_damping(modes);
  const auto damping_open = npcc::summarise_damping(modes_open);
  REQUIRE(damping.least_damped != nullptr);
  REQUIRE(damping_open.least_damped != nullptr);
  MESSAGE("least-damped band mode: " << damping.least_damped->freq_hz << " Hz, zeta "
                                     << damping.least_damped->damping_ratio << " (open loop "
                                     << damping_open.least_damped->freq_hz << " Hz, zeta "
                                     << damping_open.least_damped->damping_ratio << ")");
  CHECK(damping.least_damped->damping_ratio >=
        damping_open.least_damped->damping_ratio - 1e-3);  // takes no damping away

  CHECK_THROWS_WITH_AS(npcc::lqr_ace_loop(lp, sp, MatX::Zero(48, 50)),
                       doctest::Contains("the gain is 48 x 50, expected 48 x 55"), ConfigError);
  CHECK_THROWS_WITH_AS(npcc::lqr_ace_loop(lp, sp, d.lqr.k, VecX::Zero(2)),
                       doctest::Contains("rebias_mw_per_hz has 2 entries, expected 0 or 6"),
                       ConfigError);
}

TEST_CASE("LQR for ACE on NPCC: a 150 MW load step in NYISO, every area's ACE recovers") {
  using namespace lqr_ace_npcc_test;
  const AceDesign& d = ace_design();
  power::Npcc140Plant plant;
  const Index bus = nyiso_largest_load_bus(plant.network());
  const double p_mw = 150.0;
  plant.schedule(
      eval::detail::load_step(1.0, bus, p_mw, eval::load_step_q_mvar(plant.network(), p_mw)));
  const auto& layout = power::Npcc140Plant::kLayout;
  control::LqrAceController<power::Npcc140Plant> ctl(
      d.lqr.k, d.params.unit_area,
      control::LqrObservationMap{layout.f_coi, layout.ace, layout.n_area, layout.p_gen},
      control::LqrLimits{plant.p_min_mw(), plant.p_max_mw(), plant.ramp_mw_per_step()}, 0.1,
      &plant);
  const VecX sp0 = plant.setpoints();
  VecX obs, act(48), peak = VecX::Zero(6);
  double nadir = 60.0;
  for (int k = 0; k < 400; ++k) {  // 40 s
    plant.observe(obs);
    REQUIRE(ctl.act(obs, act) == ActStatus::ok);
    REQUIRE(plant.step(act) == StepStatus::ok);
    peak = peak.cwiseMax(plant.ace_mw().cwiseAbs());
    nadir = std::min(nadir, plant.f_coi_hz());
  }
  const VecX ace = plant.ace_mw();
  VecX moved = VecX::Zero(6);
  for (Index j = 0; j < 48; ++j)
    moved[plant.unit_area()[static_cast<std::size_t>(j)]] += plant.setpoints()[j] - sp0[j];
  const Index nyiso = plant.bus_area()[static_cast<std::size_t>(bus)];
  const std::string& area_name = plant.network().areas[static_cast<std::size_t>(nyiso)].name;
  REQUIRE(area_name.substr(0, area_name.find_last_not_of(' ') + 1) == "NYISO");
  MESSAGE("NPCC +150 MW at bus " << plant.network().buses[static_cast<std::size_t>(bus)].number
                                 << " (NYISO): nadir " << nadir << " Hz, f(40 s) "
                                 << plant.f_coi_hz() << " Hz; |ACE| at 40 s "
                                 << ace.cwiseAbs().transpose() << " MW, peaks " << peak.transpose()
                                 << " MW; setpoints moved by area " << moved.transpose() << " MW");
  CHECK(nadir < 59.999);  // the step disturbed the frequency
  for (Index a = 0; a < 6; ++a) {
    INFO("area " << a);
    CHECK(peak[a] > 1.0);
    CHECK(std::abs(ace[a]) < 0.2 * peak[a]);
  }
  // The area of the step picks it up; the others return to their schedules.
  CHECK(moved[nyiso] > 0.8 * p_mw);
  for (Index a = 0; a < 6; ++a)
    if (a != nyiso) CHECK(std::abs(moved[a]) < 0.05 * p_mw);
}
