// SPDX-License-Identifier: MIT
// Npcc140Plant on the real NPCC case: flat run, power balance, dimensions, inertia rule, events.
#include <doctest/doctest.h>

#include <cmath>

#include "gridshield/concepts/plant.hpp"
#include "gridshield/npcc/plant.hpp"

using namespace gridshield;
using namespace gridshield::power;

static_assert(Plant<Npcc140Plant>);

namespace {

// Full-network power balance from the reconstructed bus voltages (the solver works on the
// reduced network, so this is an independent check): sum of unit terminal power = loads +
// shunts + branch losses, and KCL at every non-generator bus.
double balance_error_mw(const Npcc140Plant& p) {
  const auto& net = p.network();
  const auto& v = p.bus_voltages();
  const auto& ly = p.dae().load_admittance();
  VecX obs;
  p.observe(obs);
  double gen = obs.segment(2 * 140 + 1 + 233, 48).sum();
  double load = 0.0, shunt = 0.0, loss = 0.0;
  for (Index i = 0; i < 140; ++i) {
    load += std::norm(v[i]) * ly[static_cast<std::size_t>(i)].real() * net.base_mva;
    shunt += std::norm(v[i]) * net.buses[static_cast<std::size_t>(i)].shunt_g_mw;
  }
  const auto& on = p.dae().branch_status();
  for (Index k = 0; k < 233; ++k) {
    if (!on[static_cast<std::size_t>(k)]) continue;
    const auto& b = p.dae().grid().branches[static_cast<std::size_t>(k)];
    const auto vf = v[b.from], vt = v[b.to];
    loss += ((vf * std::conj(b.yff * vf + b.yft * vt)) + (vt * std::conj(b.ytf * vf + b.ytt * vt)))
                .real() *
            net.base_mva;
  }
  return std::abs(gen - load - shunt - loss);
}

}  // namespace

TEST_CASE("Npcc140Plant flat run without events stays flat for 20 s") {
  Npcc140Plant p;
  CHECK(p.observation_dim() == 708);
  CHECK(p.action_dim() == 48);
  VecX obs0, obs;
  p.observe(obs0);
  const VecX v0 = obs0.head(140);
  VecX a = p.setpoints();
  double max_dw = 0, max_dv = 0, max_bal = 0;
  for (int k = 0; k < 200; ++k) {
    REQUIRE(p.step(a) == StepStatus::ok);
    p.observe(obs);
    max_dw = std::max(max_dw, (p.unit_speed_pu().array() - 1.0).abs().maxCoeff());
    max_dv = std::max(max_dv, (obs.head(140) - v0).cwiseAbs().maxCoeff());
    max_bal = std::max(max_bal, balance_error_mw(p));
  }
  MESSAGE("flat run 20 s: max |dw| = " << max_dw << " p.u., max |dV| = " << max_dv
                                       << " p.u., max balance error = " << max_bal << " MW");
  CHECK(max_dw < 1e-6);
  CHECK(max_dv < 1e-5);
  CHECK(max_bal < 1e-6);
  CHECK(std::abs(p.f_coi_hz() - 60.0) < 1e-6 * 60);
  CHECK(p.ace_mw().cwiseAbs().maxCoeff() < 1e-3);
  // initial voltages equal the solved power flow
  for (Index i = 0; i < 140; ++i)
    CHECK(obs0[i] == doctest::Approx(std::abs(p.power_flow().v[i])).epsilon(1e-9));
}

TEST_CASE("Npcc140Plant load step: frequency falls, balance holds at every step, ACE sign") {
  Npcc140PlantConfig cfg;
  cfg.physical_equivalents = true;
  Npcc140Plant p(cfg);
  const Index bus = p.network().bus_index(29);
  REQUIRE(bus >= 0);
  p.schedule({0.5, dynamics::EventKind::load_step, bus, 300.0, 0.0});
  VecX a = p.setpoints();
  double fmin = 60.0, max_bal = 0.0;
  for (int k = 0; k < 50; ++k) {
    const StepStatus st = p.step(a);
    REQUIRE(st == StepStatus::ok);
    fmin = std::min(fmin, p.f_coi_hz());
    max_bal = std::max(max_bal, balance_error_mw(p));
  }
  MESSAGE("300 MW at bus 29 (physical equivalents): nadir " << fmin << " Hz, balance " << max_bal);
  CHECK(fmin < 60.0 - 1e-3);
  CHECK(max_bal < 1e-5);  // MW, out of ~28 GW: the Newton tolerance, not a model error
  // the area of bus 29 (NEPOOL) is short: its ACE must be negative
  CHECK(p.ace_mw()[p.bus_area()[static_cast<std::size_t>(bus)]] < 0.0);
}

TEST_CASE("Npcc140Plant low-inertia rule follows docs/plant.md#low-inertia exactly") {
  Npcc140PlantConfig cfg;
  cfg.low_inertia_level = 0.30;
  Npcc140Plant p(cfg);
  CHECK(p.low_inertia_units().size() == 14);
  const auto& u = p.dae().units();
  for (Index k : p.low_inertia_units()) {
    const double h0 = u[static_cast<std::size_t>(k)].h_data_s;
    CHECK(u[static_cast<std::size_t>(k)].h_s == doctest::Approx(std::max(0.1 * h0, 0.05)));
  }
  // the reduced units are the 14 largest by MBASE
  double smallest_reduced = 1e9, largest_kept = 0;
  std::vector<bool> red(48, false);
  for (Index k : p.low_inertia_units()) red[static_cast<std::size_t>(k)] = true;
  for (Index k = 0; k < 48; ++k) {
    if (red[static_cast<std::size_t>(k)])
      smallest_reduced = std::min(smallest_reduced, p.unit_rating_mva()[k]);
    else
      largest_kept = std::max(largest_kept, p.unit_rating_mva()[k]);
  }
  CHECK(smallest_reduced >= largest_kept);
  CHECK(p.inertia_after().h_sys_genrou_s < p.inertia_before().h_sys_genrou_s);
  MESSAGE("H_sys all " << p.inertia_before().h_sys_all_s << " -> " << p.inertia_after().h_sys_all_s
                       << " s; GENROU " << p.inertia_before().h_sys_genrou_s << " -> "
                       << p.inertia_after().h_sys_genrou_s << " s");
}

TEST_CASE("Npcc140Plant rejects bad actions and clamps to capacity and ramp") {
  Npcc140Plant p;
  VecX bad = VecX::Zero(47);
  CHECK(p.step(bad) == StepStatus::invalid_action);
  VecX nan = p.setpoints();
  nan[3] = std::nan("");
  CHECK(p.step(nan) == StepStatus::invalid_action);
  VecX a = p.setpoints();
  a[0] += 1000.0;
  a[1] -= 1000.0;
  p.clamp_action(a);
  CHECK(a[0] <= p.setpoints()[0] + 300.0 + 1e-12);
  CHECK(a[0] <= p.p_max_mw()[0] + 1e-12);
  CHECK(a[1] >= p.setpoints()[1] - 300.0 - 1e-12);
  CHECK(a[1] >= p.p_min_mw()[1] - 1e-12);
}

TEST_CASE("Npcc140Plant islanding: tripping a unit's only branch reports islanded, no crash") {
  Npcc140Plant p;
  // find a generator bus with a single branch
  const auto& net = p.network();
  Index radial = -1;
  for (const auto& g : net.generators) {
    int deg = 0;
    Index last = -1;
    for (Index k = 0; k < net.n_branch(); ++k) {
      const auto& b = net.branches[static_cast<std::size_t>(k)];
      if (b.from == g.bus || b.to == g.bus) {
        ++deg;
        last = k;
      }
    }
    if (deg == 1) {
      radial = last;
      break;
    }
  }
  REQUIRE(radial >= 0);
  p.schedule({0.2, dynamics::EventKind::branch_trip, radial});
  VecX a = p.setpoints();
  StepStatus st = StepStatus::ok;
  for (int k = 0; k < 10; ++k) st = p.step(a);
  CHECK(st == StepStatus::islanded);
  CHECK(p.dae().n_islands() == 2);
  VecX obs;
  p.observe(obs);
  CHECK(obs.allFinite());
}
