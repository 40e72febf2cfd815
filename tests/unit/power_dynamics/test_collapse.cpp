// SPDX-License-Identifier: MIT
// CollapseMonitor on the NPCC plant: a real loss of synchronism, a fast and a slow real voltage
// collapse, large disturbances that are survived (no false report), and hand-made states for
// every branch of the classifier. Times, units and buses are checked against the raw
// trajectories (rotor angles, bus voltages) the tests record themselves.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "gridshield/npcc/plant.hpp"
#include "gridshield/power/dynamics/collapse.hpp"
#include "network_fixture.hpp"

namespace test_collapse {

namespace gs = gridshield;
namespace pw = gridshield::power;
namespace dyn = gridshield::power::dynamics;
using gs::Index;

constexpr double kDeg = 180.0 / std::numbers::pi;

/// Rotor angle of unit u minus the H*MBASE-weighted mean of the in-service units, deg (the
/// tests' own centre of inertia, over the whole system: the cases using it stay one island).
double coi_angle_deg(const dyn::DaeSystem& d, Index u) {
  double num = 0.0, den = 0.0;
  for (const dyn::Unit& un : d.units())
    if (un.in_service) {
      num += un.h_s * un.mbase_mva * d.x()[un.off];
      den += un.h_s * un.mbase_mva;
    }
  return (d.x()[d.units()[static_cast<std::size_t>(u)].off] - num / den) * kDeg;
}

/// Units whose |coi_angle_deg| exceeds `limit_deg`.
int units_beyond(const dyn::DaeSystem& d, double limit_deg) {
  int n = 0;
  for (Index u = 0; u < d.n_units(); ++u)
    if (d.units()[static_cast<std::size_t>(u)].in_service &&
        std::abs(coi_angle_deg(d, u)) > limit_deg)
      ++n;
  return n;
}

using network_fixture::branches_between;

/// Trip every branch between each pair at t_s.
void trip_pairs(pw::Npcc140Plant& p, const std::vector<std::pair<int, int>>& pairs, double t_s) {
  for (const auto& [a, b] : pairs)
    for (const Index k : branches_between(p.network(), a, b))
      p.schedule({t_s, dyn::EventKind::branch_trip, k});
}

/// Generator-order index of the unit at RAW bus `bus` with id "1".
Index unit_at(const pw::Npcc140Plant& p, int bus) {
  const auto& gens = p.network().generators;
  for (std::size_t k = 0; k < gens.size(); ++k)
    if (gens[k].bus_number == bus && gens[k].id == "1") return static_cast<Index>(k);
  return -1;
}

double v_at(const pw::Npcc140Plant& p, int bus) {
  return std::abs(p.bus_voltages()[p.network().bus_index(bus)]);
}

/// One control step and one monitor call, as the plant will make them.
dyn::CollapseKind step_and_watch(pw::Npcc140Plant& p, dyn::CollapseMonitor& m,
                                 gs::StepStatus* status = nullptr) {
  const gs::VecX a = p.setpoints();
  const gs::StepStatus st = p.step(a);
  if (status) *status = st;
  return m.step(p.dae(), p.bus_voltages(), p.time_s(), st == gs::StepStatus::not_converged,
                p.solver_stats());
}

bool near(double a, double b) {
  return std::abs(a - b) < 1e-9;
}

/// The tests' own clock of one envelope level: per bus, the first call of the current run of
/// calls below `v_pu` (-1 when above).
struct BelowClock {
  double v_pu, hold_s;
  std::vector<double> since;
  BelowClock(double v, double h, Index n_bus)
      : v_pu(v), hold_s(h), since(static_cast<std::size_t>(n_bus), -1.0) {}
  /// Update with the plant's voltages at time t; returns the RAW numbers of the buses whose
  /// run has lasted hold_s, and the earliest start among them in `first`.
  std::vector<int> update(const pw::Npcc140Plant& p, double t, double& first) {
    std::vector<int> out;
    first = t;
    for (Index i = 0; i < static_cast<Index>(since.size()); ++i) {
      double& s = since[static_cast<std::size_t>(i)];
      s = std::abs(p.bus_voltages()[i]) < v_pu ? (s < 0 ? t : s) : -1.0;
      if (s >= 0 && t - s >= hold_s - 1e-9) {
        out.push_back(p.dae().grid().bus_number[static_cast<std::size_t>(i)]);
        first = std::min(first, s);
      }
    }
    return out;
  }
};

TEST_CASE("CollapseMonitor: unit 86/1 loses synchronism when bus 85 keeps only its lines to 105") {
  // Unit 86/1 (1650 MW, the largest) exports through bus 85. Tripping 85-88 (x2), 85-112 (x2)
  // and 85-87 at t = 1 s leaves the two 85-105 lines, whose transfer limit is below its output:
  // the rotor runs away and slips poles. The solver never fails; the plant reports `ok`.
  pw::Npcc140Plant p;
  trip_pairs(p, {{85, 88}, {85, 112}, {85, 87}}, 1.0);
  dyn::CollapseMonitor mon(p.dae());
  const Index u86 = unit_at(p, 86);
  REQUIRE(u86 >= 0);
  double t_raw = -1.0;  // first control step at which some unit is beyond 180 deg of the COI
  int n_raw = 0;
  double angle_raw = 0.0;
  double t_event = -1.0;
  while (p.time_s() < 4.0 - 1e-9) {
    gs::StepStatus st{};
    const dyn::CollapseKind k = step_and_watch(p, mon, &st);
    CHECK(st == gs::StepStatus::ok);
    if (t_raw < 0 && units_beyond(p.dae(), 180.0) > 0) {
      t_raw = p.time_s();
      n_raw = units_beyond(p.dae(), 180.0);
      angle_raw = coi_angle_deg(p.dae(), u86);
    }
    if (t_event < 0 && k != dyn::CollapseKind::none) t_event = p.time_s();
  }
  // observed on the raw trajectory: 160.9 deg at t = 1.5 s, 213.8 deg at 1.6 s, unit 86/1 alone
  CHECK(near(t_raw, 1.6));
  CHECK(n_raw == 1);
  CHECK(angle_raw == doctest::Approx(213.8).epsilon(1e-3));
  const dyn::CollapseEvent& ev = mon.event();
  CHECK(ev.kind == dyn::CollapseKind::loss_of_synchronism);
  CHECK(near(t_event, t_raw));
  CHECK(near(ev.t_s, t_raw));
  CHECK(ev.n_total == n_raw);
  REQUIRE(ev.n_named == 1);
  CHECK(ev.element[0] == u86);
  CHECK(ev.value[0] == doctest::Approx(angle_raw).epsilon(1e-9));
  CHECK_FALSE(ev.solver_failed);
  const std::string text = mon.describe();
  MESSAGE(text);
  CHECK(text.rfind(
            "loss of synchronism at t = 1.60 s: unit 86/1 (bus/id) beyond 180 deg of the centre "
            "of inertia (213.8 deg)",
            0) == 0);
  // a real loss of synchronism: by t = 4 s the rotor has slipped more than 3 poles
  CHECK(coi_angle_deg(p.dae(), u86) > 3 * 360.0);
}

TEST_CASE("CollapseMonitor: 3000 Mvar at bus 105 is a voltage collapse, then 86/1 is lost") {
  pw::Npcc140Plant p;
  p.schedule({1.0, dyn::EventKind::load_step, p.network().bus_index(105), 0.0, 3000.0});
  dyn::CollapseMonitor mon(p.dae());
  const Index u86 = unit_at(p, 86);
  // raw: the first time some bus has been below 0.65 p.u. (the envelope level with a 0.3 s
  // hold) on every call for 0.3 s
  BelowClock below(0.65, 0.30, p.dae().n_bus());
  double t_raw = -1.0, since_raw = -1.0;
  std::vector<int> buses_raw;
  double v105_at_event = 0.0, t_los_raw = -1.0;
  while (p.time_s() < 6.0 - 1e-9) {
    step_and_watch(p, mon);
    const double t = p.time_s();
    double first = t;
    const std::vector<int> held = below.update(p, t, first);
    if (t_raw < 0 && !held.empty()) {
      t_raw = t;
      since_raw = first;
      buses_raw = held;
      v105_at_event = v_at(p, 105);
    }
    if (t_los_raw < 0 && std::abs(coi_angle_deg(p.dae(), u86)) > 180.0) t_los_raw = t;
  }
  // observed: V105 = 0.644 p.u. at 1.0 s (the step), 0.628, 0.615, 0.600 at 1.1 to 1.3 s; no
  // other bus below 0.65 p.u. then; no bus below 0.45 p.u. before 4.5 s
  CHECK(near(t_raw, 1.3));
  CHECK(near(since_raw, 1.0));
  REQUIRE(buses_raw.size() == 1);
  CHECK(buses_raw[0] == 105);
  CHECK(v105_at_event == doctest::Approx(0.6001).epsilon(1e-3));
  const dyn::CollapseEvent& ev = mon.event();
  CHECK(ev.kind == dyn::CollapseKind::voltage_collapse);
  CHECK(near(ev.t_s, t_raw));
  CHECK(near(ev.since_s, since_raw));
  CHECK(ev.limit == 0.65);
  CHECK(ev.hold_s == 0.30);
  REQUIRE(ev.n_named == 1);
  CHECK(p.dae().grid().bus_number[static_cast<std::size_t>(ev.element[0])] == 105);
  CHECK(ev.value[0] == doctest::Approx(v105_at_event).epsilon(1e-12));
  const std::string text = mon.describe();
  MESSAGE(text);
  CHECK(text.rfind("voltage collapse at t = 1.30 s: bus 105 (0.600 p.u.) below 0.65 p.u. for "
                   "0.30 s (since t = 1.00 s",
                   0) == 0);
  // a real collapse: the voltage keeps falling as the exciters saturate (0.51 p.u. at 4 s)
  // and unit 86/1 falls out of step about 4 s later; the first event stays the one reported
  CHECK(v_at(p, 105) < v105_at_event - 0.05);
  CHECK(t_los_raw > 4.5);
  CHECK(t_los_raw < 6.0);
  CHECK(mon.event().kind == dyn::CollapseKind::voltage_collapse);
  CHECK(near(mon.event().t_s, 1.3));
}

TEST_CASE("CollapseMonitor: the New England island short of 1500 MW collapses slowly (bus 35)") {
  // Trip the two ties of area 1 (29-37, 35-73) and units 24/1 and 26/1 at t = 1 s: the island
  // keeps its frequency (constant-impedance loads shed themselves as the voltage falls), and
  // its voltages sag as its exciters reach their limits. Bus 35 crosses 0.75 p.u. at 10.1 s.
  pw::Npcc140Plant p;
  trip_pairs(p, {{29, 37}, {35, 73}}, 1.0);
  p.schedule({1.0, dyn::EventKind::unit_trip, unit_at(p, 24)});
  p.schedule({1.0, dyn::EventKind::unit_trip, unit_at(p, 26)});
  dyn::CollapseMonitor mon(p.dae());
  double first_below = -1.0, t_event = -1.0;
  bool stayed_below = true;
  int worst_at_event = -1;
  BelowClock below(0.75, 2.0, p.dae().n_bus());
  std::vector<int> held_at_event;
  while (p.time_s() < 12.5 - 1e-9) {
    const dyn::CollapseKind k = step_and_watch(p, mon);
    double first = 0.0;
    const std::vector<int> held = below.update(p, p.time_s(), first);
    const double v35 = v_at(p, 35);
    if (first_below < 0 && v35 < 0.75) first_below = p.time_s();
    if (first_below >= 0 && t_event < 0) stayed_below = stayed_below && v35 < 0.75;
    if (t_event < 0 && k != dyn::CollapseKind::none) {
      t_event = p.time_s();
      held_at_event = held;
      double vmin = 2.0;
      for (Index i = 0; i < p.dae().n_bus(); ++i)
        if (p.dae().bus_alive()[static_cast<std::size_t>(i)] &&
            std::abs(p.bus_voltages()[i]) < vmin) {
          vmin = std::abs(p.bus_voltages()[i]);
          worst_at_event = p.dae().grid().bus_number[static_cast<std::size_t>(i)];
        }
    }
  }
  CHECK(near(first_below, 10.1));  // observed: 0.7503 p.u. at 10.0 s, 0.7486 at 10.1 s
  CHECK(stayed_below);
  CHECK(worst_at_event == 35);
  REQUIRE(held_at_event.size() == 1);  // eleven more buses are below 0.75 p.u., for less long
  CHECK(held_at_event[0] == 35);
  const dyn::CollapseEvent& ev = mon.event();
  CHECK(ev.kind == dyn::CollapseKind::voltage_collapse);
  CHECK(near(ev.t_s, first_below + 2.0));  // the 0.75 p.u. level holds 2 s
  CHECK(near(ev.since_s, first_below));
  CHECK(ev.limit == 0.75);
  CHECK(ev.n_total == 1);
  CHECK(p.dae().grid().bus_number[static_cast<std::size_t>(ev.element[0])] == 35);
  MESSAGE(mon.describe());
  CHECK(mon.describe().rfind("voltage collapse at t = 12.10 s: bus 35 (0.695 p.u.) below 0.75 "
                             "p.u. for 2.00 s (since t = 10.10 s",
                             0) == 0);
}

TEST_CASE("CollapseMonitor: large disturbances that are survived raise nothing") {
  SUBCASE("bus 85 keeps 85-87 and its lines to 105: unit 86/1 swings to about 80 deg") {
    pw::Npcc140Plant p;
    trip_pairs(p, {{85, 88}, {85, 112}}, 1.0);
    dyn::CollapseMonitor mon(p.dae());
    const Index u86 = unit_at(p, 86);
    double max_angle = 0.0, v_min = 2.0;
    while (p.time_s() < 10.0 - 1e-9) {
      CHECK(step_and_watch(p, mon) == dyn::CollapseKind::none);
      max_angle = std::max(max_angle, std::abs(coi_angle_deg(p.dae(), u86)));
      for (Index i = 0; i < p.dae().n_bus(); ++i)
        v_min = std::min(v_min, std::abs(p.bus_voltages()[i]));
    }
    MESSAGE("largest angle of 86/1 from the COI " << max_angle << " deg, lowest V " << v_min);
    CHECK(max_angle > 75.0);  // a large swing (53.7 deg before)
    CHECK(max_angle < 180.0);
    CHECK(v_min > 0.8);
    CHECK_FALSE(mon.collapsed());
    CHECK(mon.describe() == "no collapse");
  }
  SUBCASE("low inertia 50 %: loss of unit 86/1 (1650 MW)") {
    pw::Npcc140PlantConfig cfg;
    cfg.low_inertia_level = 0.5;
    pw::Npcc140Plant p(cfg);
    p.schedule({1.0, dyn::EventKind::unit_trip, unit_at(p, 86)});
    dyn::CollapseMonitor mon(p.dae());
    double f_min = 60.0;
    while (p.time_s() < 10.0 - 1e-9) {
      CHECK(step_and_watch(p, mon) == dyn::CollapseKind::none);
      f_min = std::min(f_min, p.f_coi_hz());
    }
    CHECK(f_min < 59.95);  // a real frequency dip (observed 59.90 Hz)
    CHECK_FALSE(mon.collapsed());
  }
  SUBCASE("New England islanded with 1000 MW more load: its own frequency, no false slip") {
    pw::Npcc140Plant p;
    trip_pairs(p, {{29, 37}, {35, 73}}, 1.0);
    p.schedule({1.0, dyn::EventKind::load_step, p.network().bus_index(16), 1000.0, 0.0});
    dyn::CollapseMonitor mon(p.dae());
    gs::StepStatus st{};
    int beyond_global = 0;
    while (p.time_s() < 10.0 - 1e-9) {
      CHECK(step_and_watch(p, mon, &st) == dyn::CollapseKind::none);
      beyond_global = std::max(beyond_global, units_beyond(p.dae(), 180.0));
    }
    CHECK(st == gs::StepStatus::islanded);
    // the island drifts against the rest, so against one system-wide centre of inertia its nine
    // units are beyond 180 deg: the per-island centre of inertia is what keeps this quiet
    CHECK(beyond_global == 9);
    CHECK(mon.data().last_max_angle_deg < 90.0);
    CHECK_FALSE(mon.collapsed());
  }
}

// ------------------------------------------------------------------ hand-made states

/// A copy of the NPCC DAE at its initial point and flat 1 p.u. voltages.
struct Synthetic {
  pw::Npcc140Plant plant;
  dyn::DaeSystem sys = plant.dae();
  dyn::DaeSystem::VecC v = dyn::DaeSystem::VecC::Constant(sys.n_bus(), dyn::Complex(1.0, 0.0));
  dyn::TrapStats stats{};
};

TEST_CASE("CollapseMonitor classifies hand-made states") {
  Synthetic s;
  const Index u86 = unit_at(s.plant, 86);
  SUBCASE("initial point: nothing") {
    dyn::CollapseMonitor m(s.sys);
    CHECK(m.step(s.sys, 0.0, false, s.stats) == dyn::CollapseKind::none);
    CHECK(m.data().last_max_angle_deg == doctest::Approx(53.7).epsilon(2e-3));
  }
  SUBCASE("one rotor 200 deg ahead: loss of synchronism, angle from the centre of inertia") {
    s.sys.x_mut()[s.sys.units()[static_cast<std::size_t>(u86)].off] += 200.0 / kDeg;
    dyn::CollapseMonitor m(s.sys);
    CHECK(m.step(s.sys, s.v, 2.5, false, s.stats) == dyn::CollapseKind::loss_of_synchronism);
    CHECK(m.event().n_total == 1);
    CHECK(m.event().element[0] == u86);
    CHECK(m.event().value[0] == doctest::Approx(coi_angle_deg(s.sys, u86)).epsilon(1e-12));
    CHECK(m.describe().rfind("loss of synchronism at t = 2.50 s: unit 86/1 (bus/id)", 0) == 0);
  }
  SUBCASE("the envelope: 0.60 p.u. is collapsed after 0.3 s, a recovery restarts the clock") {
    const Index b = s.plant.network().bus_index(105);
    dyn::CollapseMonitor m(s.sys);
    const double v_run[] = {0.60, 0.60, 0.70, 0.60, 0.60, 0.60, 0.60};
    dyn::CollapseKind k = dyn::CollapseKind::none;
    int call = 0;
    for (; call < 7 && k == dyn::CollapseKind::none; ++call) {
      s.v[b] = v_run[call];
      k = m.step(s.sys, s.v, 0.1 * call, false, s.stats);
    }
    CHECK(k == dyn::CollapseKind::voltage_collapse);
    CHECK(call == 7);  // below from the 4th call (t = 0.3 s) to the 7th (t = 0.6 s)
    CHECK(near(m.event().t_s, 0.6));
    CHECK(near(m.event().since_s, 0.3));
    CHECK(m.event().limit == 0.65);
    CHECK(m.describe() ==
          "voltage collapse at t = 0.60 s: bus 105 (0.600 p.u.) below 0.65 p.u. for 0.30 s "
          "(since t = 0.30 s; envelope hold 0.30 s)");
  }
  SUBCASE("the deepest level wins: 0.40 p.u. for 0.2 s") {
    const Index b1 = s.plant.network().bus_index(105), b2 = s.plant.network().bus_index(113);
    dyn::CollapseMonitor m(s.sys);
    s.v[b1] = 0.40;
    s.v[b2] = 0.42;
    CHECK(m.step(s.sys, s.v, 0.0, false, s.stats) == dyn::CollapseKind::none);
    CHECK(m.step(s.sys, s.v, 0.1, false, s.stats) == dyn::CollapseKind::none);
    CHECK(m.step(s.sys, s.v, 0.2, false, s.stats) == dyn::CollapseKind::voltage_collapse);
    CHECK(m.event().limit == 0.45);
    CHECK(m.event().n_total == 2);
    CHECK(m.event().element[0] == b1);  // worst first
    CHECK(m.event().element[1] == b2);
  }
  SUBCASE("frequency outside [57.8, 61.8] Hz") {
    for (const dyn::Unit& un : s.sys.units()) s.sys.x_mut()[un.off + 1] = -0.04;  // 57.6 Hz
    dyn::CollapseMonitor m(s.sys);
    CHECK(m.step(s.sys, s.v, 7.0, false, s.stats) == dyn::CollapseKind::frequency_collapse);
    CHECK(m.event().n_total == 48);
    CHECK(m.event().value[0] == doctest::Approx(57.6).epsilon(1e-12));
    CHECK(m.describe() ==
          "frequency collapse at t = 7.00 s: f_coi = 57.600 Hz below 57.8 Hz in "
          "the island of all 48 units");
    for (const dyn::Unit& un : s.sys.units()) s.sys.x_mut()[un.off + 1] = 0.031;  // 61.86 Hz
    dyn::CollapseMonitor m2(s.sys);
    CHECK(m2.step(s.sys, s.v, 7.0, false, s.stats) == dyn::CollapseKind::frequency_collapse);
    CHECK(m2.event().limit == 61.8);
  }
  SUBCASE("a failure the state does not explain is a solver failure, with the solver's counts") {
    dyn::CollapseMonitor m(s.sys);
    s.stats = {100, 400, 7, 0};
    CHECK(m.step(s.sys, s.v, 1.0, false, s.stats) == dyn::CollapseKind::none);
    s.stats = {105, 436, 9, 1};
    CHECK(m.step(s.sys, s.v, 1.1, true, s.stats) == dyn::CollapseKind::solver_failure);
    CHECK(m.event().iterations_step == 36);
    CHECK(m.event().failures_step == 1);
    CHECK(m.event().residual_pu < 1e-6);  // the held state solves the network equations
    MESSAGE(m.describe());
    CHECK(m.describe().find("Newton did not converge: 36 iterations and 1 failed steps since the "
                            "previous call (436 iterations, 9 Jacobian refreshes, 1 failures") !=
          std::string::npos);
  }
  SUBCASE("a failure with sagging voltages is a voltage collapse") {
    dyn::CollapseMonitor m(s.sys);
    s.v[s.plant.network().bus_index(113)] = 0.72;  // inside the 2 s hold of the 0.75 level
    CHECK(m.step(s.sys, s.v, 1.0, false, s.stats) == dyn::CollapseKind::none);
    CHECK(m.step(s.sys, s.v, 1.1, true, s.stats) == dyn::CollapseKind::voltage_collapse);
    CHECK(m.event().sag_at_failure);
    CHECK(near(m.event().since_s, 1.0));
    CHECK(m.describe() ==
          "voltage collapse at t = 1.10 s: bus 113 (0.720 p.u.) below 0.75 p.u. "
          "when the solver failed");
  }
  SUBCASE("loss of synchronism outranks the voltage dip it causes; the first event is kept") {
    s.v[s.plant.network().bus_index(105)] = 0.3;
    dyn::CollapseMonitor m(s.sys);
    CHECK(m.step(s.sys, s.v, 0.0, false, s.stats) == dyn::CollapseKind::none);  // dip: hold
    s.sys.x_mut()[s.sys.units()[static_cast<std::size_t>(u86)].off] += 250.0 / kDeg;
    CHECK(m.step(s.sys, s.v, 0.2, true, s.stats) == dyn::CollapseKind::loss_of_synchronism);
    CHECK(m.event().solver_failed);
    s.sys.x_mut()[s.sys.units()[static_cast<std::size_t>(u86)].off] -= 250.0 / kDeg;
    CHECK(m.step(s.sys, s.v, 0.3, false, s.stats) == dyn::CollapseKind::loss_of_synchronism);
    CHECK(near(m.event().t_s, 0.2));
    m.reset();
    CHECK_FALSE(m.collapsed());
  }
  SUBCASE("a non-finite state is a solver failure") {
    s.sys.x_mut()[s.sys.units()[3].off] = std::numeric_limits<double>::quiet_NaN();
    dyn::CollapseMonitor m(s.sys);
    CHECK(m.step(s.sys, s.v, 0.5, false, s.stats) == dyn::CollapseKind::solver_failure);
    CHECK(m.event().non_finite);
  }
  SUBCASE("islands: each has its own centre of inertia") {
    // New England (area 1) cut off at 29-37 and 35-73: its nine units move together by 250 deg
    // (no slip); then one of them alone (a slip inside the island)
    for (const auto& [a, b] : std::vector<std::pair<int, int>>{{29, 37}, {35, 73}})
      for (const Index k : branches_between(s.plant.network(), a, b)) s.sys.set_branch(k, false);
    REQUIRE(s.sys.n_islands() == 2);
    std::vector<Index> ne;
    for (Index u = 0; u < s.sys.n_units(); ++u)
      if (s.plant.unit_area()[static_cast<std::size_t>(u)] == 0) ne.push_back(u);
    REQUIRE(ne.size() == 9);
    for (const Index u : ne) s.sys.x_mut()[s.sys.units()[static_cast<std::size_t>(u)].off] += 4.4;
    dyn::CollapseMonitor m(s.sys);
    CHECK(m.step(s.sys, s.v, 0.0, false, s.stats) == dyn::CollapseKind::none);
    CHECK(m.data().last_max_angle_deg < 90.0);
    const Index one = ne[4];
    s.sys.x_mut()[s.sys.units()[static_cast<std::size_t>(one)].off] += 5.0;
    CHECK(m.step(s.sys, s.v, 0.1, false, s.stats) == dyn::CollapseKind::loss_of_synchronism);
    CHECK(m.event().element[0] == one);
  }
}

TEST_CASE("CollapseLimits::validate names the field") {
  dyn::CollapseLimits lim;
  lim.v_tiers[1].v_pu = 0.4;
  CHECK_THROWS_WITH_AS(lim.validate(),
                       "[gridshield.config_error] CollapseLimits.v_tiers[1].v_pu = 0.400000: must "
                       "exceed the level before it",
                       gs::ConfigError);
  dyn::CollapseLimits lim2;
  lim2.angle_limit_deg = 0.0;
  CHECK_THROWS_AS(dyn::CollapseModel(pw::Npcc140Plant().dae(), lim2), gs::ConfigError);
}

}  // namespace test_collapse
