// SPDX-License-Identifier: MIT
// Tests of the power flow's Model/Data split: what PowerFlowModel keeps, what PowerFlowData owns.
#include <doctest/doctest.h>

#include <cmath>
#include <complex>
#include <numbers>

#include "gridshield/npcc/case.hpp"
#include "gridshield/power/powerflow.hpp"
#include "gridshield/power/ptdf.hpp"
#include "gridshield/power/ybus.hpp"

namespace test_powerflow_model {

using gridshield::Index;
using gridshield::power::Network;
using gridshield::power::PowerFlowData;

// Branch 0 (bus 1-2) is a line with a parallel path: its outage keeps one island.
constexpr Index kOutBranch = 0;

// Largest |V - V_raw| (p.u.) over the buses, against the PSS/E solution stored in the raw file.
double raw_vm_error(const Network& net, const PowerFlowData& d) {
  double e = 0.0;
  for (Index i = 0; i < net.n_bus(); ++i)
    e = std::max(e, std::fabs(d.vm_pu[i] - net.buses[static_cast<std::size_t>(i)].vm_pu));
  return e;
}

}  // namespace test_powerflow_model

TEST_CASE("power::PowerFlowModel keeps the full-network Ybus pattern; the data holds its values") {
  using namespace gridshield;
  using namespace gridshield::power;
  using namespace test_powerflow_model;
  const Network net = npcc140_network();
  const PowerFlowModel m(net);
  PowerFlowData d(m);
  const Index nnz = m.ybus_pattern.nonZeros();
  d.branch_in_service[static_cast<std::size_t>(kOutBranch)] = 0;
  PowerFlowOptions o;
  o.flat_start = true;
  REQUIRE(solve_power_flow(m, d, o).converged);
  CHECK(d.result.n_islands == 1);
  // the outage changed values, not the pattern, and the model was not written
  CHECK(d.ybus_g.nonZeros() == nnz);
  CHECK(m.ybus_pattern.nonZeros() == nnz);
  CHECK(m.ybus_pattern.coeffs().cwiseAbs().maxCoeff() == 0.0);
  CHECK(m.jac_pattern.nonZeros() == d.jac.nonZeros());
  // the data's values are the Ybus of the outage state, as the independent builder forms it
  const SparseMatrixC y = build_ybus(net, d.branch_in_service);
  double worst = 0.0;
  for (Index j = 0; j < net.n_bus(); ++j)
    for (Index i = 0; i < net.n_bus(); ++i) {
      const Complex yd(d.ybus_g.coeff(i, j), d.ybus_b.coeff(i, j));
      worst = std::max(worst, std::abs(yd - y.coeff(i, j)));
    }
  CHECK(worst < 1e-12);
  const Index f = net.branches[static_cast<std::size_t>(kOutBranch)].from;
  const Index t = net.branches[static_cast<std::size_t>(kOutBranch)].to;
  CHECK(std::abs(Complex(d.ybus_g.coeff(f, t), d.ybus_b.coeff(f, t))) == 0.0);  // no other path
  CHECK(d.p_from_mw[kOutBranch] == 0.0);
}

TEST_CASE("power::PowerFlowData of one model are independent workspaces") {
  using namespace gridshield;
  using namespace gridshield::power;
  using namespace test_powerflow_model;
  const Network net = npcc140_network();
  const PowerFlowModel m(net);
  PowerFlowData base(m), outage(m);
  outage.branch_in_service[static_cast<std::size_t>(kOutBranch)] = 0;
  outage.load_scale = 1.02;
  PowerFlowOptions o;
  o.flat_start = true;
  o.enforce_q_limits = true;
  // interleaved solves through one model ...
  REQUIRE(solve_power_flow(m, base, o).converged);
  REQUIRE(solve_power_flow(m, outage, o).converged);
  REQUIRE(solve_power_flow(m, base, o).converged);
  // ... give what a workspace of its own gives, to the last bit
  PowerFlowData ref_base(net), ref_outage(net);
  ref_outage.branch_in_service[static_cast<std::size_t>(kOutBranch)] = 0;
  ref_outage.load_scale = 1.02;
  REQUIRE(solve_power_flow(net, ref_base, o).converged);
  REQUIRE(solve_power_flow(net, ref_outage, o).converged);
  CHECK(base.vm_pu == ref_base.vm_pu);
  CHECK(base.va_rad == ref_base.va_rad);
  CHECK(outage.vm_pu == ref_outage.vm_pu);
  CHECK(outage.p_from_mw == ref_outage.p_from_mw);
  CHECK((outage.vm_pu - base.vm_pu).cwiseAbs().maxCoeff() > 1e-4);  // the two states differ
  // and the base case is the raw file's PSS/E solution (docs/plant.md#power-flow)
  CHECK(raw_vm_error(net, base) < 1e-4);
  // sensitivities through the model match those through the owned model
  PtdfData p(net), p_ref(net);
  REQUIRE(compute_ptdf(m, base, p));
  REQUIRE(compute_ptdf(net, ref_base, p_ref));
  CHECK(p.h_ac == p_ref.h_ac);
}

TEST_CASE("power::PowerFlowData(const Network&) owns a model that its copies share") {
  using namespace gridshield;
  using namespace gridshield::power;
  const Network net = npcc140_network();
  PowerFlowData a(net);
  REQUIRE(a.owned_model() != nullptr);
  const PowerFlowData b = a;
  CHECK(b.owned_model() == a.owned_model());
  CHECK(is_compatible(*a.owned_model(), b));
  const PowerFlowModel m(net);
  const PowerFlowData c(m);
  CHECK(c.owned_model() == nullptr);
  CHECK(is_compatible(m, c));
  CHECK(is_compatible(net, c));
  Network small;
  small.source = "small";
  small.buses.resize(3);
  for (std::size_t i = 0; i < 3; ++i) small.buses[i].number = static_cast<int>(i) + 1;
  small.reindex();
  const PowerFlowModel m_small(small);
  CHECK_FALSE(is_compatible(m_small, c));
  CHECK_FALSE(is_compatible(m, PowerFlowData(m_small)));
}

TEST_CASE("power::PowerFlowModel keeps its own copy of the network") {
  using namespace gridshield;
  using namespace gridshield::power;
  Network net = npcc140_network();
  const PowerFlowModel m(net);
  PowerFlowData before(m);
  PowerFlowOptions o;
  o.flat_start = true;
  REQUIRE(solve_power_flow(m, before, o).converged);
  // editing the caller's network afterwards changes nothing the model solves
  for (Bus& b : net.buses) b.shunt_b_mvar += 50.0;
  PowerFlowData after(m);
  REQUIRE(solve_power_flow(m, after, o).converged);
  CHECK(after.vm_pu == before.vm_pu);
  // while a model of the edited network sees the shunts (voltages rise)
  const PowerFlowModel m_edit(net);
  PowerFlowData edited(m_edit);
  REQUIRE(solve_power_flow(m_edit, edited, o).converged);
  CHECK(edited.vm_pu.sum() > before.vm_pu.sum());
}

TEST_CASE("power::PowerFlowModel refuses a network without buses") {
  using namespace gridshield;
  using namespace gridshield::power;
  Network net;
  net.source = "empty.raw";
  CHECK_THROWS_WITH_AS(PowerFlowModel{net},
                       "[gridshield.config_error] empty.raw: power flow needs at least one bus",
                       ConfigError);
}
