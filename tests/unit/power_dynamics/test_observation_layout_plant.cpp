// SPDX-License-Identifier: MIT
// Npcc140Plant's observation against power::observation_layout: every block holds its quantity.
//
// The truth is computed outside the plant's observation code: the solved power flow (t = 0),
// the pi-model admittances of the Network's branches applied to the observed voltages, the
// plant's separately stored f_coi, ACE and tie flows, and the admittance a load step adds.
#include <doctest/doctest.h>

#include <cmath>
#include <complex>
#include <numbers>

#include "gridshield/npcc/plant.hpp"
#include "gridshield/power/observation_layout.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace {

using ObsLayoutComplex = std::complex<double>;

// Bus voltage k of `obs` as a phasor, from the layout's V and theta blocks.
ObsLayoutComplex obs_layout_voltage(const ObservationLayout& l, const VecX& obs, Index i) {
  return std::polar(obs[l.v + i], obs[l.theta + i]);
}

// Active flow into branch k at its from end (to end when `to_end`), MW, from the observed
// voltages and the power flow's pi-model admittances of the branch.
double obs_layout_branch_flow_mw(const Npcc140Plant& p, const ObservationLayout& l, const VecX& obs,
                                 Index k, bool to_end) {
  const Branch& br = p.network().branches[static_cast<std::size_t>(k)];
  const BranchAdmittance& y = p.power_flow().branch_y[static_cast<std::size_t>(k)];
  const ObsLayoutComplex vf = obs_layout_voltage(l, obs, br.from);
  const ObsLayoutComplex vt = obs_layout_voltage(l, obs, br.to);
  const ObsLayoutComplex s =
      to_end ? vt * std::conj(y.ytf * vf + y.ytt * vt) : vf * std::conj(y.yff * vf + y.yft * vt);
  return s.real() * p.network().base_mva;
}

}  // namespace

TEST_CASE("Npcc140Plant::kLayout is observation_layout of the plant's network") {
  Npcc140Plant p;
  const ObservationLayout l = observation_layout(p.network());
  constexpr ObservationLayout k = Npcc140Plant::kLayout;
  CHECK(k.v == l.v);
  CHECK(k.theta == l.theta);
  CHECK(k.f_coi == l.f_coi);
  CHECK(k.p_branch == l.p_branch);
  CHECK(k.p_gen == l.p_gen);
  CHECK(k.p_load == l.p_load);
  CHECK(k.ace == l.ace);
  CHECK(k.size == l.size);
  CHECK(p.observation_dim() == l.size);
  VecX obs;
  p.observe(obs);
  CHECK(obs.size() == l.size);
  // the blocks tile the vector in the documented order
  CHECK(l.v == 0);
  CHECK(l.theta == l.v + l.n_bus);
  CHECK(l.f_coi == l.theta + l.n_bus);
  CHECK(l.p_branch == l.f_coi + 1);
  CHECK(l.p_gen == l.p_branch + l.n_branch);
  CHECK(l.p_load == l.p_gen + l.n_gen);
  CHECK(l.ace == l.p_load + l.n_bus);
  CHECK(l.size == l.ace + l.n_area);
}

TEST_CASE("Npcc140Plant observation at t = 0 holds the solved power flow at the layout's offsets") {
  Npcc140Plant p;
  const ObservationLayout l = observation_layout(p.network());
  const PowerFlowData& pf = p.power_flow();
  const Network& net = p.network();
  VecX obs;
  p.observe(obs);
  for (Index i = 0; i < l.n_bus; ++i) {
    CHECK(obs[l.v + i] == doctest::Approx(pf.vm_pu[i]).epsilon(1e-8));
    CHECK(std::abs(std::remainder(obs[l.theta + i] - pf.va_rad[i], 2.0 * std::numbers::pi)) < 1e-8);
    double pl, ql, dp, dq;
    detail::load_at(net, pf, static_cast<std::size_t>(i), pf.vm_pu[i], pl, ql, dp, dq);
    CHECK(std::abs(obs[l.p_load + i] - pl) < 1e-6);  // MW
  }
  CHECK(std::abs(obs[l.f_coi] - net.base_freq_hz) < 1e-9);
  for (Index k = 0; k < l.n_branch; ++k)
    CHECK(std::abs(obs[l.p_branch + k] - pf.p_from_mw[k]) < 1e-5);
  for (Index g = 0; g < l.n_gen; ++g) CHECK(std::abs(obs[l.p_gen + g] - pf.gen_p_mw[g]) < 1e-5);
  for (Index a = 0; a < l.n_area; ++a) CHECK(std::abs(obs[l.ace + a]) < 1e-3);  // schedule = t0
}

TEST_CASE("Npcc140Plant observation after a load step: each block at its offset") {
  Npcc140Plant p;
  const ObservationLayout l = observation_layout(p.network());
  const Network& net = p.network();
  const Index bus = net.bus_index(29);
  REQUIRE(bus >= 0);
  VecX before, obs;
  p.observe(before);
  p.schedule({0.2, dynamics::EventKind::load_step, bus, 300.0, 0.0});
  const VecX a = p.setpoints();
  for (int k = 0; k < 10; ++k) REQUIRE(p.step(a) == StepStatus::ok);
  p.observe(obs);

  // V, theta: the plant's bus phasors
  for (Index i = 0; i < l.n_bus; ++i) {
    CHECK(obs[l.v + i] == doctest::Approx(std::abs(p.bus_voltages()[i])).epsilon(1e-12));
    CHECK(obs[l.theta + i] == doctest::Approx(std::arg(p.bus_voltages()[i])).epsilon(1e-12));
  }
  // f_coi: moved off 60 Hz, and the value the plant reports
  CHECK(obs[l.f_coi] == doctest::Approx(p.f_coi_hz()).epsilon(1e-15));
  CHECK(obs[l.f_coi] < net.base_freq_hz - 1e-5);
  // P_branch: from-end flows of the observed voltages through each branch's pi model
  for (Index k = 0; k < l.n_branch; ++k)
    CHECK(std::abs(obs[l.p_branch + k] - obs_layout_branch_flow_mw(p, l, obs, k, false)) < 1e-6);
  // P_load: constant admittance; the step added 300 MW at the initial voltage
  const double vm0 = p.power_flow().vm_pu[bus];
  const double g_before = before[l.p_load + bus] / (before[l.v + bus] * before[l.v + bus]);
  const double g_after = obs[l.p_load + bus] / (obs[l.v + bus] * obs[l.v + bus]);
  CHECK((g_after - g_before) * vm0 * vm0 == doctest::Approx(300.0).epsilon(1e-9));
  // P_gen: the units supply loads, shunts and losses (all from the other blocks)
  double load = 0.0, shunt = 0.0, loss = 0.0;
  for (Index i = 0; i < l.n_bus; ++i) {
    load += obs[l.p_load + i];
    shunt += obs[l.v + i] * obs[l.v + i] * net.buses[static_cast<std::size_t>(i)].shunt_g_mw;
  }
  for (Index k = 0; k < l.n_branch; ++k)
    loss += obs_layout_branch_flow_mw(p, l, obs, k, false) +
            obs_layout_branch_flow_mw(p, l, obs, k, true);
  CHECK(std::abs(obs.segment(l.p_gen, l.n_gen).sum() - (load + shunt + loss)) < 1e-4);
  // ACE: the plant's values, and (P_tie - P_tie_sched) - 10 B (f_coi - 60) with f_coi from obs
  const double b = p.config().ace_bias_mw_per_0p1hz;
  for (Index ar = 0; ar < l.n_area; ++ar) {
    CHECK(obs[l.ace + ar] == doctest::Approx(p.ace_mw()[ar]).epsilon(1e-15));
    const double expected = (p.tie_flow_mw()[ar] - p.tie_schedule_mw()[ar]) -
                            10.0 * b * (obs[l.f_coi] - net.base_freq_hz);
    CHECK(std::abs(obs[l.ace + ar] - expected) < 1e-9);
  }
  CHECK(obs[l.ace + p.bus_area()[static_cast<std::size_t>(bus)]] < 0.0);  // the short area
}
