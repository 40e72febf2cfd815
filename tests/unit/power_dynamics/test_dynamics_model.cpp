// SPDX-License-Identifier: MIT
// DynamicsModel / DynamicsData and the free functions: a data starts at the model's equilibrium,
// datas of one model are independent, the reduction satisfies KCL on the full network after an
// event, and DaeSystem forwards to the same functions (trajectories and holds equal).
#include <doctest/doctest.h>

#include <cmath>
#include <complex>
#include <cstdint>

#include "gridshield/npcc/plant.hpp"
#include "gridshield/power/dynamics/dae.hpp"
#include "gridshield/power/dynamics/dae_eval.hpp"
#include "gridshield/power/dynamics/dae_events.hpp"
#include "gridshield/power/dynamics/dynamics_data.hpp"
#include "gridshield/power/dynamics/dynamics_model.hpp"
#include "gridshield/power/dynamics/trapezoid.hpp"
#include "smib_fixture.hpp"

namespace test_dynamics_model {

namespace gd = gridshield::power::dynamics;
using gridshield::Index;
using gridshield::VecX;

double max_abs_f(const gd::DynamicsModel& m, const gd::DynamicsData& d) {
  VecX f(m.n_states());
  gd::VecC inj(m.n_gen_bus());
  gd::eval_f(m, d, d.x, d.y, f, inj);
  return f.cwiseAbs().maxCoeff();
}

double max_abs_g(const gd::DynamicsModel& m, const gd::DynamicsData& d) {
  VecX f(m.n_states()), g(2 * m.n_gen_bus());
  gd::VecC inj(m.n_gen_bus());
  gd::eval_f(m, d, d.x, d.y, f, inj);
  gd::eval_g(m, d, d.y, inj, g);
  return g.cwiseAbs().maxCoeff();
}

TEST_CASE("DynamicsData(model) starts at the model's equilibrium and is compatible with it") {
  const gd::DynamicsModel m(smib::grid_two_units(0.4),
                            gridshield::power::parse_dyr(smib::kLimitedUnitsDyr));
  const gd::DynamicsData d(m);
  CHECK(gd::is_compatible(m, d));
  CHECK_FALSE(gd::is_compatible(m, gd::DynamicsData{}));
  CHECK(m.n_units() == 3);
  CHECK(d.x == m.x0);
  CHECK(d.y == m.y0);
  // every derivative zero and the network equations solved at the initial point
  CHECK(max_abs_f(m, d) < 1e-10);
  // g is a current mismatch: round-off relative to the largest admittance (the stiff infinite
  // bus, ~1e4 p.u.)
  CHECK(max_abs_g(m, d) < 1e-14 * m.reduction0.y_red_real.cwiseAbs().maxCoeff());
}

TEST_CASE("DynamicsData: two datas of one model are independent simulations") {
  const gd::DynamicsModel m(smib::grid_two_units(0.4),
                            gridshield::power::parse_dyr(smib::kLimitedUnitsDyr));
  gd::DynamicsData a(m), b(m);
  gd::TrapezoidSolver sa(m, a), sb(m, b);
  gd::add_load(m, a, 0, 60.0, 40.0);  // an event on a only
  gd::solve_algebraic(m, a, a.x, a.y);
  sa.restart();
  CHECK(a.topology_version == b.topology_version + 1);
  CHECK(a.load_y[0] != b.load_y[0]);
  CHECK(b.load_y == m.load_y0);
  CHECK(b.reduction.y_red == m.reduction0.y_red);
  for (int k = 0; k < 120; ++k) {
    REQUIRE(sa.step(1.0 / 60.0) == gd::TrapStatus::ok);
    REQUIRE(sb.step(1.0 / 60.0) == gd::TrapStatus::ok);
  }
  // a moved away from the initial point, b stayed flat
  CHECK((a.x - m.x0).cwiseAbs().maxCoeff() > 1e-3);
  CHECK((b.x - m.x0).cwiseAbs().maxCoeff() < 1e-9);
  CHECK(max_abs_f(m, b) < 1e-9);
}

TEST_CASE("DaeSystem forwards to the free functions: same trajectory, holds and references") {
  const auto grid = smib::grid_two_units(0.4);
  const auto dyr = gridshield::power::parse_dyr(smib::kLimitedUnitsDyr);
  gd::DaeSystem sys(grid, dyr);
  gd::TrapezoidSolver ts(sys);
  const gd::DynamicsModel m(grid, dyr);
  gd::DynamicsData d(m);
  gd::TrapezoidSolver tf(m, d);
  sys.add_load(0, 60.0, 40.0);
  sys.solve_algebraic(sys.x(), sys.y_mut());
  ts.restart();
  gd::add_load(m, d, 0, 60.0, 40.0);
  gd::solve_algebraic(m, d, d.x, d.y);
  tf.restart();
  std::uint8_t seen = 0;
  bool same_holds = true;
  for (int k = 0; k < 600; ++k) {
    if (k == 300) {
      sys.set_unit_reference(0, sys.units()[0].p_ref + 0.2);
      gd::set_unit_reference(m, d, 0, d.units[0].p_ref + 0.2);
    }
    REQUIRE(ts.step(1.0 / 60.0) == gd::TrapStatus::ok);
    REQUIRE(tf.step(1.0 / 60.0) == gd::TrapStatus::ok);
    for (std::size_t u = 0; u < d.units.size(); ++u) {
      same_holds = same_holds && sys.units()[u].hold == d.units[u].hold &&
                   sys.data().units[u].hold == d.units[u].hold;
      seen = static_cast<std::uint8_t>(seen | d.units[u].hold);
    }
  }
  CHECK(seen == 3);  // an exciter limit and a valve limit held at some step
  CHECK(same_holds);
  CHECK(sys.x() == d.x);
  CHECK(sys.y() == d.y);
  CHECK(sys.units()[0].p_ref == d.units[0].p_ref);
  CHECK(sys.unit_pm(0, sys.x().data()) == gd::unit_pm(m, 0, d.x.data()));
  // the DaeSystem accessors read its own model and data
  CHECK(&sys.grid() == &sys.model().grid);
  CHECK(&sys.x() == &sys.data().x);
  CHECK(&sys.y_red_real() == &sys.data().reduction.y_red_real);
}

// KCL on the full network, stamped here from the grid (not from the reduction): at every bus,
// (Y_aug V)_i = I_N,i, the Norton injections of the in-service units (0 at other buses).
double kcl_error(const gd::DynamicsModel& m, const gd::DynamicsData& d) {
  const auto& g = m.grid;
  const Index nb = m.n_bus();
  gd::VecC v(nb);
  gd::bus_voltages(m, d, d.y, v);
  gd::VecC r = gd::VecC::Zero(nb);
  for (Index i = 0; i < nb; ++i)
    r[i] = (g.shunt_pu[static_cast<std::size_t>(i)] + d.load_y[static_cast<std::size_t>(i)]) * v[i];
  for (std::size_t k = 0; k < g.branches.size(); ++k) {
    if (!d.branch_on[k]) continue;
    const auto& b = g.branches[k];
    r[b.from] += b.yff * v[b.from] + b.yft * v[b.to];
    r[b.to] += b.ytf * v[b.from] + b.ytt * v[b.to];
  }
  for (std::size_t u = 0; u < m.units.size(); ++u) {
    if (!d.units[u].in_service) continue;
    const auto& un = m.units[u];
    const Index bus = m.gen_buses[static_cast<std::size_t>(un.gbus)];
    const gd::Complex e = gd::unit_source(m, un, d.x.data() + un.off);
    r[bus] += un.y_sys * v[bus] - e * un.y_sys;  // Norton admittance in, source current out
  }
  double worst = 0.0;
  for (Index i = 0; i < nb; ++i)
    if (d.reduction.alive[static_cast<std::size_t>(i)]) worst = std::max(worst, std::abs(r[i]));
  return worst;
}

TEST_CASE(
    "set_branch, set_unit_in_service, add_load: the rebuilt reduction solves the full network") {
  const gridshield::power::Npcc140Plant plant;
  const gd::DynamicsModel& m = plant.dae().model();
  gd::DynamicsData d(m);
  CHECK(kcl_error(m, d) < 1e-11);
  gd::set_branch(m, d, 0, false);
  gd::solve_algebraic(m, d, d.x, d.y);
  CHECK(d.topology_version == 1);
  CHECK(kcl_error(m, d) < 1e-11);
  gd::set_unit_in_service(m, d, 5, false);
  gd::add_load(m, d, 28, 200.0, 50.0);
  gd::solve_algebraic(m, d, d.x, d.y);
  CHECK(d.topology_version == 3);
  CHECK(d.parameter_version == 1);
  CHECK(kcl_error(m, d) < 1e-11);
  CHECK(d.reduction.n_islands == 1);
  // the model and the plant's own data are untouched
  CHECK(plant.dae().branch_status()[0] == 1);
  CHECK(m.branch_on0[0] == 1);
  CHECK(plant.dae().units()[5].in_service);
}

}  // namespace test_dynamics_model
