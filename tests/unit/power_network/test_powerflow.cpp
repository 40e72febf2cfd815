// SPDX-License-Identifier: MIT
// Tests of power::solve_power_flow against the raw file's PSS/E-solved voltages and invariants.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

#include "gridshield/npcc/case.hpp"
#include "gridshield/power/powerflow.hpp"
#include "gridshield/power/ybus.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace {
constexpr double kRad2Deg = 180.0 / std::numbers::pi;
// acceptance of docs/plant.md#power-flow: the raw file's solved voltages to 1e-4 p.u. and 0.01
// degrees.
constexpr double kTolVmPu = 1e-4;
constexpr double kTolVaDeg = 0.01;

struct VoltageError {
  double vm = 0.0, va = 0.0;
  int vm_bus = 0, va_bus = 0;
};
VoltageError raw_voltage_error(const Network& net, const PowerFlowData& d) {
  VoltageError e;
  for (Index i = 0; i < net.n_bus(); ++i) {
    const Bus& b = net.buses[static_cast<std::size_t>(i)];
    const double dv = std::fabs(d.vm_pu[i] - b.vm_pu);
    const double da = std::fabs(d.va_rad[i] * kRad2Deg - b.va_deg);
    if (dv > e.vm) {
      e.vm = dv;
      e.vm_bus = b.number;
    }
    if (da > e.va) {
      e.va = da;
      e.va_bus = b.number;
    }
  }
  return e;
}
}  // namespace

TEST_CASE("power::solve_power_flow from a flat start reproduces the raw file's solved voltages") {
  const Network net = npcc140_network();
  PowerFlowData d(net);
  PowerFlowOptions o;
  o.flat_start = true;
  const PowerFlowResult& r = solve_power_flow(net, d, o);
  REQUIRE(r.converged);
  CHECK(r.iterations <= 8);
  CHECK(r.n_islands == 1);
  CHECK(r.n_dead_buses == 0);
  CHECK(!r.used_flat_start);
  const VoltageError e = raw_voltage_error(net, d);
  MESSAGE("max |dV| = " << e.vm << " p.u. at bus " << e.vm_bus << ", max |dtheta| = " << e.va
                        << " deg at bus " << e.va_bus << ", iterations " << r.iterations);
  CHECK(e.vm <= kTolVmPu);
  CHECK(e.va <= kTolVaDeg);
  // quadratic convergence: the last mismatches shrink fast
  REQUIRE(d.mismatch_history.size() >= 3);
  const auto& h = d.mismatch_history;
  CHECK(h.back() < 1e-10);
  CHECK(h[h.size() - 2] < 1e-3 * h[h.size() - 3] + 1e-12);
  // units keep their raw dispatch; the slack unit produces what PSS/E computed (466.019 MW)
  for (Index g = 0; g < net.n_gen(); ++g)
    CHECK(d.gen_p_mw[g] ==
          doctest::Approx(net.generators[static_cast<std::size_t>(g)].p_mw).epsilon(1e-3));
}

TEST_CASE("power::solve_power_flow results satisfy power balance and Kirchhoff at every bus") {
  const Network net = npcc140_network();
  PowerFlowData d(net);
  REQUIRE(solve_power_flow(net, d).converged);
  double gen = 0.0, load = 0.0;
  for (Index g = 0; g < net.n_gen(); ++g) gen += d.gen_p_mw[g];
  for (const Bus& b : net.buses) load += b.load_p_mw;
  CHECK(gen - load == doctest::Approx(d.losses_mw).epsilon(1e-9));
  CHECK(d.losses_mw > 0.0);
  // KCL: generation - load = sum of branch flows leaving the bus (no shunts in this case)
  VecX net_out = VecX::Zero(net.n_bus()), qout = VecX::Zero(net.n_bus());
  for (Index k = 0; k < net.n_branch(); ++k) {
    const Branch& b = net.branches[static_cast<std::size_t>(k)];
    net_out[b.from] += d.p_from_mw[k];
    net_out[b.to] += d.p_to_mw[k];
    qout[b.from] += d.q_from_mvar[k];
    qout[b.to] += d.q_to_mvar[k];
  }
  for (Index g = 0; g < net.n_gen(); ++g) {
    net_out[net.generators[static_cast<std::size_t>(g)].bus] -= d.gen_p_mw[g];
    qout[net.generators[static_cast<std::size_t>(g)].bus] -= d.gen_q_mvar[g];
  }
  for (Index i = 0; i < net.n_bus(); ++i) {
    CHECK(net_out[i] + net.buses[static_cast<std::size_t>(i)].load_p_mw ==
          doctest::Approx(0.0).epsilon(1e-6).scale(1.0));
    CHECK(std::fabs(qout[i] + net.buses[static_cast<std::size_t>(i)].load_q_mvar) < 1e-6);
  }
}

TEST_CASE("power::solve_power_flow matches the complex Ybus of build_ybus") {
  const Network net = npcc140_network();
  PowerFlowData d(net);
  REQUIRE(solve_power_flow(net, d).converged);
  const SparseMatrixC y = build_ybus(net);
  const Eigen::VectorXcd s = d.v.cwiseProduct((y * d.v).conjugate()) * net.base_mva;
  for (Index i = 0; i < net.n_bus(); ++i) {
    double pg = 0.0;
    for (Index g = 0; g < net.n_gen(); ++g)
      if (net.generators[static_cast<std::size_t>(g)].bus == i) pg += d.gen_p_mw[g];
    CHECK(std::fabs(s[i].real() - (pg - net.buses[static_cast<std::size_t>(i)].load_p_mw)) < 1e-6);
  }
  // an outage mask removes exactly that branch's admittances
  std::vector<std::uint8_t> mask = branch_status_mask(net);
  mask[0] = 0;
  const SparseMatrixC y1 = build_ybus(net, mask);
  const BranchAdmittance a = branch_admittance(net.branches[0]);
  const Index f = net.branches[0].from, t = net.branches[0].to;
  CHECK(std::abs(y.coeff(f, t) - y1.coeff(f, t) - a.yft) < 1e-12);
  CHECK(std::abs(y.coeff(f, f) - y1.coeff(f, f) - a.yff) < 1e-12);
}

TEST_CASE("power::solve_power_flow warm start converges at once; bad starts fall back to flat") {
  const Network net = npcc140_network();
  PowerFlowData d(net);
  REQUIRE(solve_power_flow(net, d).converged);
  const PowerFlowResult& r = solve_power_flow(net, d);
  CHECK(r.converged);
  CHECK(r.iterations == 0);
  d.gen_p_set_mw[0] += 50.0;
  CHECK(solve_power_flow(net, d).iterations <= 4);
  d.va_rad.setConstant(3.0);  // a wildly wrong but finite start
  d.vm_pu.setConstant(1.0);
  const PowerFlowResult& r2 = solve_power_flow(net, d);
  CHECK(r2.converged);
  // non-finite inputs are refused with a status, not a crash
  d.gen_p_set_mw[3] = std::nan("");
  CHECK(solve_power_flow(net, d).outcome == PowerFlowOutcome::non_finite);
}

TEST_CASE("power::solve_power_flow solves islands and drops buses without generation") {
  const Network net = npcc140_network();
  PowerFlowData d(net);
  REQUIRE(solve_power_flow(net, d).converged);
  Index slack_gen = -1;
  for (Index g = 0; g < net.n_gen(); ++g)
    if (net.generators[static_cast<std::size_t>(g)].bus_number == 78) slack_gen = g;
  REQUIRE(slack_gen >= 0);
  const double slack_p0 = d.gen_p_mw[slack_gen];
  SUBCASE("step-up transformer of unit 21 trips: two live islands") {
    const Index k = net.find_branch(1, 21);
    REQUIRE(k >= 206);
    d.branch_in_service[static_cast<std::size_t>(k)] = 0;
    const PowerFlowResult& r = solve_power_flow(net, d);
    REQUIRE(r.converged);
    CHECK(r.n_islands == 2);
    CHECK(r.n_live_islands == 2);
    CHECK(r.n_dead_buses == 0);
    CHECK(std::fabs(d.gen_p_mw[0]) < 1e-6);  // the islanded unit carries no load
    CHECK(d.gen_p_mw[slack_gen] - slack_p0 ==
          doctest::Approx(650.0).epsilon(0.05));  // slack picks up
    CHECK(d.p_from_mw[k] == 0.0);
  }
  SUBCASE("a load bus cut off from every generator is dropped, its load reported lost") {
    // find a bus with load, no unit, and every branch tripped
    const Index bus = net.bus_index(3);
    for (Index k = 0; k < net.n_branch(); ++k) {
      const Branch& b = net.branches[static_cast<std::size_t>(k)];
      if (b.from == bus || b.to == bus) d.branch_in_service[static_cast<std::size_t>(k)] = 0;
    }
    const PowerFlowResult& r = solve_power_flow(net, d);
    REQUIRE(r.converged);
    CHECK(r.n_dead_buses == 1);
    CHECK(r.lost_load_mw == doctest::Approx(9.0));
    CHECK(d.vm_pu[bus] == 0.0);
  }
}

TEST_CASE("power::solve_power_flow switches PV buses to PQ at reactive limits when asked") {
  Network net = npcc140_network();
  net.generators[0].q_max_mvar = 100.0;  // raw output 215 Mvar
  PowerFlowData d(net);
  PowerFlowOptions o;
  REQUIRE(solve_power_flow(net, d, o).converged);
  CHECK(d.gen_q_mvar[0] > 200.0);
  o.enforce_q_limits = true;
  const PowerFlowResult& r = solve_power_flow(net, d, o);
  REQUIRE(r.converged);
  CHECK(r.q_limited_gens >= 1);
  CHECK(d.gen_q_mvar[0] == doctest::Approx(100.0));
  CHECK(d.vm_pu[net.generators[0].bus] < net.generators[0].v_set_pu);  // voltage sags
}
