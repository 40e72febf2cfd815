// SPDX-License-Identifier: MIT
// Voltage-dependent loads in the time domain (dynamics/loads.hpp, docs/plant.md#network-and-loads):
// the break curve and the load current's Jacobian against finite differences, the algebraic
// Jacobian g_y against finite differences of g, a flat start with constant-power loads (Kundur,
// NPCC), the constant-power part drawing exactly its power through a disturbance (from the
// network side), the closed-form PV-curve roots of a radial case, the sign of the P-versus-Z
// difference after a load step, a load step past the nose reported as a voltage collapse, and
// bad configuration refused by field name.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <string>
#include <vector>

#include "gridshield/npcc/case.hpp"
#include "gridshield/power/dynamics/collapse.hpp"
#include "gridshield/power/dynamics/dae.hpp"
#include "gridshield/power/dynamics/loads.hpp"
#include "gridshield/power/dynamics/trapezoid.hpp"
#include "gridshield/power/io/psse_dyr.hpp"
#include "gridshield/power/psse_dynamic_plant.hpp"
#include "gridshield/power/small_signal.hpp"
#include "network_fixture.hpp"

namespace test_loads {

using gridshield::Index;
using gridshield::MatX;
using gridshield::StepStatus;
using gridshield::VecX;
namespace power = gridshield::power;
namespace dyn = gridshield::power::dynamics;
using dyn::Complex;

const std::string kKundur =
    std::string(GRIDSHIELD_TEST_DATA_DIR) + "/power/cases/kundur_two_area_handmade/kundur_two_area";

dyn::LoadModel constant_power() {
  dyn::LoadModel m;
  m.p_power = 1.0;
  m.q_power = 1.0;
  return m;
}

dyn::LoadModel zip_mix() {
  dyn::LoadModel m;
  m.p_power = 0.5;
  m.p_current = 0.3;
  m.q_power = 0.6;
  m.q_current = 0.2;
  return m;
}

power::PsseDynamicPlantConfig kundur_config(const dyn::LoadModel& lm) {
  power::PsseDynamicPlantConfig c;
  c.h_s = 1.0 / 120.0;
  c.loads = lm;
  return c;
}

/// The power the network delivers into bus i, minus what its constant-impedance part draws:
/// what the nonlinear part of its load draws, from the network side (branches, shunt, Z load).
Complex delivered_to_nonlinear(const power::PsseDynamicPlant& p, Index i) {
  const auto& sys = p.dae();
  const auto& g = sys.grid();
  const auto& v = p.bus_voltages();
  Complex inj = (g.shunt_pu[static_cast<std::size_t>(i)] +
                 sys.load_admittance()[static_cast<std::size_t>(i)]) *
                v[i];
  for (std::size_t k = 0; k < g.branches.size(); ++k) {
    if (!sys.branch_status()[k]) continue;
    const auto& b = g.branches[k];
    if (b.from == i) inj += b.yff * v[b.from] + b.yft * v[b.to];
    if (b.to == i) inj += b.ytf * v[b.from] + b.ytt * v[b.to];
  }
  return -v[i] * std::conj(inj);  // consumption positive (no unit at the load buses used here)
}

/// A radial case: a GENCLS source (H huge) at bus 1 feeding a load P + jQ at bus 2 over a
/// reactance x_line; bus 2 at v2 in the flow.
struct Radial {
  static constexpr double kX = 0.3, kXs = 0.2, kP = 0.6, kQ = 0.2, kV2 = 0.95;
  dyn::GridData grid() const {
    dyn::GridData g;
    g.bus_number = {1, 2};
    g.bus_area = {1, 1};
    g.shunt_pu = {Complex{}, Complex{}};
    g.load_s_pu = {Complex{}, Complex(kP, kQ)};
    const Complex v2(kV2, 0.0);
    const Complex i = std::conj(Complex(kP, kQ) / v2);  // bus 1 -> bus 2
    const Complex v1 = v2 + Complex(0.0, kX) * i;
    g.v_pu = {v1, v2};
    dyn::GridBranch b;
    b.from = 0;
    b.to = 1;
    const Complex y = 1.0 / Complex(0.0, kX);
    b.yff = y;
    b.yft = -y;
    b.ytf = -y;
    b.ytt = y;
    g.branches = {b};
    dyn::GridGen g1;
    g1.bus = 0;
    g1.bus_number = 1;
    g1.id = "1";
    g1.mbase_mva = 100.0;
    g1.z_source_pu = Complex(0.0, kXs);
    g1.s_pu = v1 * std::conj(i);
    g.gens = {g1};
    return g;
  }
  static power::DyrCase dyr() { return gridshield::power::parse_dyr("1 'GENCLS' 1 1.0E6 0.0 /\n"); }
};

/// |V| at the load of a source E behind reactance x drawing constant P + jQ: the upper root of
/// V^4 + (2 Q x - E^2) V^2 + x^2 (P^2 + Q^2) = 0 (NaN past the nose).
double pv_root_power(double e, double x, double p, double q) {
  const double b = e * e - 2.0 * q * x, disc = b * b - 4.0 * x * x * (p * p + q * q);
  return disc < 0 ? std::numeric_limits<double>::quiet_NaN()
                  : std::sqrt(0.5 * (b + std::sqrt(disc)));
}

/// Same for a constant-current load whose power is (p, q) |V| / v0: V^2 + 2 kq x V + x^2 (kp^2 +
/// kq^2) - E^2 = 0 with kp = p / v0, kq = q / v0.
double pv_root_current(double e, double x, double p, double q, double v0) {
  const double kp = p / v0, kq = q / v0;
  return -kq * x + std::sqrt(kq * kq * x * x + e * e - x * x * (kp * kp + kq * kq));
}

}  // namespace test_loads

TEST_CASE("loads: the break curve is C1 and the load current's Jacobian matches differences") {
  using namespace test_loads;
  for (const double b : {0.7, 0.5}) {  // k continuous with continuous slope at B and B/2
    for (const double v0 : {b, 0.5 * b}) {
      double k1, d1, k2, d2;
      dyn::load_break_factor(v0 - 1e-9, b, k1, d1);
      dyn::load_break_factor(v0 + 1e-9, b, k2, d2);
      CHECK(std::abs(k1 - k2) < 1e-8);
      CHECK(std::abs(d1 - d2) < 1e-7);
    }
    double k, d;
    dyn::load_break_factor(0.0, b, k, d);
    CHECK(k == 0.0);
  }
  dyn::LoadModel lm = zip_mix();
  const Complex sp(0.8, 0.3), si(0.4, -0.1);
  const double v0 = 0.97;
  for (const double vm : {1.05, 0.9, 0.6, 0.4, 0.3, 0.2, 0.05}) {
    const Complex v = std::polar(vm, 0.4);
    double j[4];
    const Complex i = dyn::load_current(lm, sp, si, v0, v, j);
    // above both breaks: the parts draw exactly s_p and s_i |V| / v0
    if (vm >= lm.pq_break_pu) {
      const Complex s = v * std::conj(i);
      const Complex want = sp + si * vm / v0;
      CHECK(std::abs(s - want) < 1e-14);
    }
    const double h = 1e-7;
    for (int c = 0; c < 2; ++c) {
      const Complex dv = c == 0 ? Complex(h, 0.0) : Complex(0.0, h);
      const Complex di = (dyn::load_current(lm, sp, si, v0, v + dv, nullptr) -
                          dyn::load_current(lm, sp, si, v0, v - dv, nullptr)) /
                         (2.0 * h);
      CHECK(std::abs(j[c] - di.real()) < 1e-6);
      CHECK(std::abs(j[2 + c] - di.imag()) < 1e-6);
    }
  }
}

TEST_CASE("loads: g_y with ZIP loads equals the finite differences of g (Kundur after a trip)") {
  using namespace test_loads;
  power::PsseDynamicPlant plant(kKundur + ".raw", kKundur + ".dyr", kundur_config(zip_mix()));
  const auto& sys = plant.dae();
  REQUIRE(sys.n_loads() == 2);  // buses 7 and 9
  CHECK(sys.n_gen_bus() == 6);  // four generator buses + the two load buses
  plant.schedule({0.5, dyn::EventKind::branch_trip, plant.network().find_branch(7, 8, "1")});
  for (int k = 0; k < 10; ++k) REQUIRE(plant.step(plant.setpoints()) == StepStatus::ok);
  const VecX x = sys.x(), y = sys.y();
  const MatX gy = sys.algebraic_jacobian(y);
  const Index ny = y.size();
  VecX f(sys.n_states()), gp(ny), gm(ny);
  dyn::DaeSystem::VecC inj(sys.n_gen_bus());
  sys.eval_f(x, y, f, inj);
  double worst = 0.0;
  VecX yp = y;
  for (Index c = 0; c < ny; ++c) {
    const double h = 1e-6;
    yp[c] = y[c] + h;
    sys.eval_g(yp, inj, gp);
    yp[c] = y[c] - h;
    sys.eval_g(yp, inj, gm);
    yp[c] = y[c];
    worst = std::max(worst, ((gp - gm) / (2 * h) - gy.col(c)).cwiseAbs().maxCoeff());
  }
  CHECK(worst < 1e-6 * gy.cwiseAbs().maxCoeff());
  // the load blocks are really there (g_y differs from Y_red's real form at the load buses)
  CHECK((gy - sys.y_red_real()).cwiseAbs().maxCoeff() > 0.1);
  // and the small-signal state matrix uses them: with P loads it differs from the Z one
  power::PsseDynamicPlant z(kKundur + ".raw", kKundur + ".dyr", kundur_config({}));
  power::PsseDynamicPlant p(kKundur + ".raw", kKundur + ".dyr", kundur_config(constant_power()));
  const MatX az = power::state_matrix(z.dae(), z.dae().x(), z.dae().y());
  const MatX ap = power::state_matrix(p.dae(), p.dae().x(), p.dae().y());
  CHECK((az - ap).cwiseAbs().maxCoeff() > 1e-3);
}

TEST_CASE("loads: a flat start stays flat with constant-power loads (Kundur and NPCC)") {
  using namespace test_loads;
  {
    power::PsseDynamicPlant plant(kKundur + ".raw", kKundur + ".dyr",
                                  kundur_config(constant_power()));
    const auto v0 = plant.bus_voltages();
    double dv = 0.0, dw = 0.0;
    for (int k = 0; k < 50; ++k) {  // 5 s
      REQUIRE(plant.step(plant.setpoints()) == StepStatus::ok);
      dv = std::max(dv, (plant.bus_voltages() - v0).cwiseAbs().maxCoeff());
      dw = std::max(dw, (plant.unit_speed_pu().array() - 1.0).abs().maxCoeff());
    }
    MESSAGE("Kundur, P loads, 5 s at rest: max |dV| " << dv << " p.u., max |w - 1| " << dw);
    CHECK(dv < 1e-9);
    CHECK(dw < 1e-9);
  }
  {
    power::PsseDynamicPlantConfig c;
    c.loads = constant_power();
    power::PsseDynamicPlant plant(
        power::npcc140_network(), power::npcc140_raw_case(),
        power::parse_dyr(power::npcc140_dyr_text(), "embedded:models/npcc140/npcc_full.dyr"), c);
    CHECK(plant.dae().n_loads() > 0);
    const auto v0 = plant.bus_voltages();
    double dv = 0.0, dw = 0.0;
    for (int k = 0; k < 20; ++k) {  // 2 s
      REQUIRE(plant.step(plant.setpoints()) == StepStatus::ok);
      dv = std::max(dv, (plant.bus_voltages() - v0).cwiseAbs().maxCoeff());
      dw = std::max(dw, (plant.unit_speed_pu().array() - 1.0).abs().maxCoeff());
    }
    MESSAGE("NPCC, P loads (" << plant.dae().n_loads() << " loads kept), 2 s at rest: max |dV| "
                              << dv << " p.u., max |w - 1| " << dw);
    CHECK(dv < 1e-7);
    CHECK(dw < 1e-8);
  }
}

TEST_CASE("loads: through a tie trip the constant-power part draws exactly its power") {
  using namespace test_loads;
  for (const bool mix : {false, true}) {
    const dyn::LoadModel lm = mix ? zip_mix() : constant_power();
    power::PsseDynamicPlant plant(kKundur + ".raw", kKundur + ".dyr", kundur_config(lm));
    const auto& sys = plant.dae();
    for (const Index k : network_fixture::branches_between(plant.network(), 7, 8)) {
      plant.schedule({1.0, dyn::EventKind::branch_trip, k});
      break;  // one of the two circuits
    }
    double worst = 0.0, v_lo = 2.0, swing = 0.0;
    for (int k = 0; k < 50; ++k) {
      REQUIRE(plant.step(plant.setpoints()) == StepStatus::ok);
      for (Index l = 0; l < sys.n_loads(); ++l) {
        const Index i = sys.model().load_bus[static_cast<std::size_t>(l)];
        const double vm = std::abs(plant.bus_voltages()[i]);
        v_lo = std::min(v_lo, vm);
        REQUIRE(vm >= lm.pq_break_pu);
        const Complex want = sys.load_power_part()[static_cast<std::size_t>(l)] +
                             sys.load_current_part()[static_cast<std::size_t>(l)] * vm /
                                 sys.model().load_v0[static_cast<std::size_t>(l)];
        worst = std::max(worst, std::abs(delivered_to_nonlinear(plant, i) - want));
      }
      swing = std::max(swing, std::abs(plant.unit_speed_pu()[0] - plant.unit_speed_pu()[2]));
    }
    MESSAGE((mix ? "ZIP mix" : "P loads")
            << ": worst |S_network - S_model| " << worst << " p.u., lowest load voltage " << v_lo);
    CHECK(swing > 1e-4);  // the trip does disturb the system
    CHECK(worst < 1e-9);
    // the constant-power part is what the case's flow had at the start
    for (Index l = 0; l < sys.n_loads(); ++l) {
      const Index i = sys.model().load_bus[static_cast<std::size_t>(l)];
      const Complex s0 = sys.grid().load_s_pu[static_cast<std::size_t>(i)];
      CHECK(std::abs(sys.load_power_part()[static_cast<std::size_t>(l)] -
                     Complex(lm.p_power * s0.real(), lm.q_power * s0.imag())) < 1e-15);
    }
  }
}

TEST_CASE("loads: a radial constant-power or constant-current load sits on its PV-curve root") {
  using namespace test_loads;
  const Radial r;
  for (const bool current : {false, true}) {
    dyn::LoadModel lm;
    (current ? lm.p_current : lm.p_power) = 1.0;
    (current ? lm.q_current : lm.q_power) = 1.0;
    dyn::DaeSystem sys(r.grid(), Radial::dyr(), lm);
    REQUIRE(sys.n_loads() == 1);
    const double e = std::abs(sys.unit_source(sys.units()[0], sys.x().data()));
    const double x = Radial::kX + Radial::kXs;
    dyn::TrapezoidSolver solver(sys);
    VecX v(2);
    auto v2 = [&]() {
      dyn::DaeSystem::VecC vb(2);
      sys.bus_voltages(sys.y(), vb);
      return std::abs(vb[1]);
    };
    // at rest: the flow's voltage, which is the root for the flow's load
    const double root0 = current ? pv_root_current(e, x, Radial::kP, Radial::kQ, Radial::kV2)
                                 : pv_root_power(e, x, Radial::kP, Radial::kQ);
    CHECK(std::abs(root0 - Radial::kV2) < 1e-12);
    CHECK(std::abs(v2() - Radial::kV2) < 1e-12);
    // a load step of 0.2 + j0.05 p.u. (split by the same model)
    sys.add_load(1, 20.0, 5.0);
    REQUIRE(sys.solve_algebraic(sys.x(), sys.y_mut()));
    solver.restart();
    const double p1 = Radial::kP + 0.2, q1 = Radial::kQ + 0.05;
    const double root1 =
        current ? pv_root_current(e, x, p1, q1, Radial::kV2) : pv_root_power(e, x, p1, q1);
    MESSAGE((current ? "I" : "P") << " load: |V2| after the step " << v2() << ", closed form "
                                  << root1);
    CHECK(std::abs(v2() - root1) < 1e-10);
    for (int k = 0; k < 120; ++k) REQUIRE(solver.step(1.0 / 120.0) == dyn::TrapStatus::ok);
    CHECK(std::abs(v2() - root1) < 1e-9);  // |E| fixed: the angle moves, the root does not
  }
}

TEST_CASE("loads: after a load step constant-power loads draw more and sag deeper than Z loads") {
  using namespace test_loads;
  power::PsseDynamicPlant z(kKundur + ".raw", kKundur + ".dyr", kundur_config({}));
  power::PsseDynamicPlant p(kKundur + ".raw", kKundur + ".dyr", kundur_config(constant_power()));
  const Index b7 = z.network().bus_index(7);
  for (auto* pl : {&z, &p}) pl->schedule({1.0, dyn::EventKind::load_step, b7, 200.0, 20.0});
  Eigen::VectorXd oz, op;
  bool f_lower = true, v_lower = true;
  double p_load_p = 0.0, p_load_z = 0.0;
  for (int k = 0; k < 40; ++k) {
    REQUIRE(z.step(z.setpoints()) == StepStatus::ok);
    REQUIRE(p.step(p.setpoints()) == StepStatus::ok);
    if (k < 10) continue;  // from 1.1 s on
    z.observe(oz);
    p.observe(op);
    p_load_z = oz[z.layout().p_load + b7];
    p_load_p = op[p.layout().p_load + b7];
    // more power drawn: the frequency falls further, throughout
    f_lower = f_lower && p.f_coi_hz() < z.f_coi_hz();
    // the network's first response sags bus 7 further; later the inter-area swing (stronger
    // with P loads) moves the voltages both ways, so only the first 0.2 s are compared
    if (k < 12)
      v_lower = v_lower && std::abs(p.bus_voltages()[b7]) < std::abs(z.bus_voltages()[b7]);
  }
  MESSAGE("bus 7 load at 4 s: P loads " << p_load_p << " MW, Z loads " << p_load_z << " MW");
  CHECK(std::abs(p_load_p - (967.0 + 200.0)) < 1e-6);  // constant power: exactly the demand
  CHECK(p_load_z < 967.0 + 200.0 - 1.0);               // the admittance draws less as V sags
  CHECK(f_lower);
  CHECK(v_lower);
}

TEST_CASE("loads: a load step past the nose of a weak radial bus is a voltage collapse") {
  using namespace test_loads;
  const Radial r;
  for (const double brk : {0.7, 0.05}) {
    dyn::LoadModel lm = constant_power();
    lm.pq_break_pu = brk;
    dyn::DaeSystem sys(r.grid(), Radial::dyr(), lm);
    const double e = std::abs(sys.unit_source(sys.units()[0], sys.x().data()));
    const double x = Radial::kX + Radial::kXs;
    REQUIRE(std::isnan(pv_root_power(e, x, Radial::kP + 0.6, Radial::kQ)));  // past the nose
    dyn::TrapezoidSolver solver(sys);
    dyn::CollapseMonitor mon(sys);
    double t = 0.0;
    for (int k = 0; k < 12; ++k) {
      REQUIRE(solver.step(1.0 / 120.0) == dyn::TrapStatus::ok);
      t += 1.0 / 120.0;
    }
    CHECK(mon.step(sys, t, false, solver.stats()) == dyn::CollapseKind::none);
    sys.add_load(1, 60.0, 0.0);
    const bool solved = sys.solve_algebraic(sys.x(), sys.y_mut());
    solver.restart();
    for (int k = 0; k < 600 && !mon.collapsed(); ++k) {
      const bool failed = solver.step(1.0 / 120.0) != dyn::TrapStatus::ok;
      if (!failed) t += 1.0 / 120.0;
      (void)mon.step(sys, t, failed, solver.stats());
    }
    MESSAGE("break " << brk << ": network solved after the step: " << solved << "; "
                     << mon.describe());
    REQUIRE(mon.event().kind == dyn::CollapseKind::voltage_collapse);
    CHECK(mon.describe().find("voltage collapse") != std::string::npos);
    CHECK(mon.event().element[0] == 1);  // the load bus
    if (!solved) {  // no low-voltage solution the Newton reaches: named at the solver failure
      CHECK(mon.event().no_network_solution);
      CHECK(mon.describe().find("nose of the PV curve") != std::string::npos);
    }
  }
}

TEST_CASE("loads: on Kundur a load step past the nose collapses with P loads, not with Z loads") {
  // One 7-8 circuit out at 0.5 s, then 100 MW + 10 Mvar more at bus 9 at 0.7 s: the network
  // equations at fixed machine states still solve at the step, but lose their solution within
  // a few ms as the machines' fluxes move (the trapezoidal step fails at every substep).
  using namespace test_loads;
  for (const bool p_loads : {false, true}) {
    power::PsseDynamicPlant plant(kKundur + ".raw", kKundur + ".dyr",
                                  kundur_config(p_loads ? constant_power() : dyn::LoadModel{}));
    plant.schedule({0.5, dyn::EventKind::branch_trip, plant.network().find_branch(7, 8, "1")});
    plant.schedule({0.7, dyn::EventKind::load_step, plant.network().bus_index(9), 100.0, 10.0});
    for (int k = 0; k < 30 && plant.collapse().kind == dyn::CollapseKind::none; ++k)
      (void)plant.step(plant.setpoints());
    MESSAGE((p_loads ? "P loads: " : "Z loads: ") << plant.collapse_report());
    if (!p_loads) {
      CHECK(plant.collapse().kind == dyn::CollapseKind::none);
      continue;
    }
    REQUIRE(plant.collapse().kind == dyn::CollapseKind::voltage_collapse);
    CHECK(plant.collapse().solver_failed);
    CHECK(plant.collapse().no_network_solution);
    CHECK(plant.collapse().t_s == doctest::Approx(0.7));
    CHECK(plant.collapse_report().find("nose of the PV curve") != std::string::npos);
    // the loads named are the case's two load buses, 7 and 9
    CHECK(plant.collapse().n_total == 2);
  }
}

TEST_CASE("loads: a bus without load in extra_buses takes a constant-power load step") {
  using namespace test_loads;
  dyn::LoadModel lm = constant_power();
  lm.extra_buses = {power::PsseDynamicPlant(kKundur + ".raw", kKundur + ".dyr")
                        .network()
                        .bus_index(8)};  // bus 8: the tie midpoint, no load
  power::PsseDynamicPlant plant(kKundur + ".raw", kKundur + ".dyr", kundur_config(lm));
  const Index b8 = plant.network().bus_index(8);
  CHECK(plant.dae().n_loads() == 3);
  CHECK(plant.dae().n_gen_bus() == 7);
  plant.schedule({0.5, dyn::EventKind::load_step, b8, 50.0, 5.0});
  double worst = 0.0;
  for (int k = 0; k < 20; ++k) {
    REQUIRE(plant.step(plant.setpoints()) == StepStatus::ok);
    const Complex want = k < 4 ? Complex{} : Complex(0.5, 0.05);  // applied at t = 0.5 s
    worst = std::max(worst, std::abs(delivered_to_nonlinear(plant, b8) - want));
  }
  CHECK(worst < 1e-9);
  lm.extra_buses = {99};
  CHECK_THROWS_WITH_AS(
      power::PsseDynamicPlant(kKundur + ".raw", kKundur + ".dyr", kundur_config(lm)),
      doctest::Contains("LoadModel.extra_buses"), gridshield::ConfigError);
}

TEST_CASE("loads: a bad load model is refused naming the field") {
  using namespace test_loads;
  auto refuses = [&](dyn::LoadModel lm, const std::string& field) {
    try {
      power::PsseDynamicPlant plant(kKundur + ".raw", kKundur + ".dyr", kundur_config(lm));
      FAIL("accepted a bad " << field);
    } catch (const gridshield::ConfigError& e) {
      const std::string what = e.what();
      INFO(what);
      CHECK(what.find("PsseDynamicPlantConfig.loads." + field) != std::string::npos);
    }
  };
  dyn::LoadModel lm;
  lm.p_power = 1.2;
  refuses(lm, "p_power");
  lm = {};
  lm.q_current = -0.1;
  refuses(lm, "q_current");
  lm = {};
  lm.p_current = std::numeric_limits<double>::quiet_NaN();
  refuses(lm, "p_current");
  lm = {};
  lm.p_power = 0.6;
  lm.p_current = 0.5;
  refuses(lm, "p_power + p_current");
  lm = {};
  lm.q_power = 0.7;
  lm.q_current = 0.4;
  refuses(lm, "q_power + q_current");
  lm = {};
  lm.pq_break_pu = 0.0;
  refuses(lm, "pq_break_pu");
  lm = {};
  lm.i_break_pu = std::numeric_limits<double>::quiet_NaN();
  refuses(lm, "i_break_pu");
  // a constant-power load step at a bus without load (bus 8) is refused by name, at schedule
  power::PsseDynamicPlant plant(kKundur + ".raw", kKundur + ".dyr",
                                kundur_config(constant_power()));
  CHECK_THROWS_WITH_AS(
      plant.schedule({1.0, dyn::EventKind::load_step, plant.network().bus_index(8), 50.0, 0.0}),
      doctest::Contains("bus 8"), gridshield::ConfigError);
}
