// SPDX-License-Identifier: MIT
// Tests of power::compute_dc_ptdf / compute_ac_ptdf: slack conventions, hand case, AC re-solves.
#include <doctest/doctest.h>

#include <Eigen/Dense>

#include "gridshield/npcc/case.hpp"
#include "gridshield/power/powerflow.hpp"
#include "gridshield/power/ptdf.hpp"

using namespace gridshield;
using namespace gridshield::power;

TEST_CASE("power::compute_dc_ptdf equals the textbook B-matrix PTDF on the 4-bus hand case") {
  const Network net = load_network(GRIDSHIELD_TEST_DATA_DIR "/power/case4_v33.raw");
  PtdfData p(net);
  const auto bmask = branch_status_mask(net);
  const std::vector<std::uint8_t> gmask(2, 1);
  REQUIRE(compute_dc_ptdf(net, bmask, gmask, p));
  // hand values, slack bus 1: injection at 4 goes all through 3-4 and splits 0.35 : 0.2 at bus 3
  // between the direct path 3-1 (x 0.2) and the path 3-2-1 (x 0.25 + 0.1)
  const MatX& h = p.h_dc_slack;
  CHECK(h(3, 3) == doctest::Approx(-1.0));
  CHECK(h(1, 3) == doctest::Approx(-0.35 / 0.55));
  CHECK(h(0, 3) == doctest::Approx(-0.2 / 0.55));
  CHECK(h(2, 3) == doctest::Approx(-0.2 / 0.55));
  // injection at 2: direct 2-1 (x 0.1) against 2-3-1 (x 0.45)
  CHECK(h(0, 1) == doctest::Approx(-0.45 / 0.55));
  CHECK(h(2, 1) == doctest::Approx(0.1 / 0.55));
  CHECK(h(1, 1) == doctest::Approx(-0.1 / 0.55));
  CHECK(h.col(0).norm() == 0.0);  // slack column
  // full textbook construction: B = C^T diag(1/x) C, reduced by the slack, PTDF = diag(1/x) C X
  const double x[4] = {0.1, 0.2, 0.25, 0.05 * 1.025};
  const int f[4] = {0, 0, 1, 2}, t[4] = {1, 2, 2, 3};
  Eigen::Matrix4d B = Eigen::Matrix4d::Zero();
  for (int k = 0; k < 4; ++k) {
    B(f[k], f[k]) += 1 / x[k];
    B(t[k], t[k]) += 1 / x[k];
    B(f[k], t[k]) -= 1 / x[k];
    B(t[k], f[k]) -= 1 / x[k];
  }
  Eigen::Matrix4d X = Eigen::Matrix4d::Zero();
  X.bottomRightCorner<3, 3>() = B.bottomRightCorner<3, 3>().inverse();
  for (int k = 0; k < 4; ++k)
    for (int i = 0; i < 4; ++i) CHECK(h(k, i) == doctest::Approx((X(f[k], i) - X(t[k], i)) / x[k]));
}

TEST_CASE(
    "power::PtdfData conventions: A^T 1 = 1, distributed slack H w = 0, single slack column 0") {
  const Network net = npcc140_network();
  PowerFlowData pf(net);
  REQUIRE(solve_power_flow(net, pf).converged);
  PtdfData p(net);
  REQUIRE(compute_ptdf(net, pf, p));
  CHECK(p.a.rows() == 140);
  CHECK(p.a.cols() == 48);
  CHECK((p.a.colwise().sum().array() == 1.0).all());
  CHECK(p.ha_ac.rows() == 233);
  CHECK(p.ha_ac.cols() == 48);
  CHECK(p.bus_weight.sum() == doctest::Approx(1.0));
  CHECK((p.h_dc * p.bus_weight).cwiseAbs().maxCoeff() < 1e-9);
  CHECK((p.h_ac * p.bus_weight).cwiseAbs().maxCoeff() < 1e-9);
  const Index slack = net.bus_index(78);
  CHECK(p.h_dc_slack.col(slack).norm() == 0.0);
  CHECK(p.h_ac_slack.col(slack).norm() == 0.0);
  CHECK((p.ha_ac - p.h_ac * p.a).cwiseAbs().maxCoeff() < 1e-12);
  // AC and DC agree roughly (same network, small angles): a sanity bound, not a tolerance claim
  CHECK((p.h_ac - p.h_dc).cwiseAbs().maxCoeff() < 0.2);
  // voltage sensitivities vanish at voltage-controlled buses
  for (const Generator& g : net.generators) CHECK(p.dv_dp_gen.row(g.bus).norm() < 1e-12);
}

namespace {
// Re-solves the AC flow after moving +delta MW to unit gi and -delta to unit gj.
VecX resolved_flow_change(const Network& net, const PowerFlowData& base, Index gi, Index gj,
                          double delta) {
  PowerFlowData d = base;
  d.gen_p_set_mw[gi] += delta;
  if (gj >= 0) d.gen_p_set_mw[gj] -= delta;
  REQUIRE(solve_power_flow(net, d).converged);
  return d.p_from_mw - base.p_from_mw;
}
Index unit_at(const Network& net, int bus) {
  for (Index g = 0; g < net.n_gen(); ++g)
    if (net.generators[static_cast<std::size_t>(g)].bus_number == bus) return g;
  return -1;
}
}  // namespace

TEST_CASE(
    "power::compute_ac_ptdf predicts a 1 MW redispatch within 1e-3 MW of a re-solved AC flow") {
  const Network net = npcc140_network();
  PowerFlowData pf(net);
  REQUIRE(solve_power_flow(net, pf).converged);
  PtdfData p(net);
  REQUIRE(compute_ptdf(net, pf, p));
  const Index slack_unit = unit_at(net, 78);
  const Index pairs[][2] = {{0, 30}, {5, 40}, {12, 25}, {47, 1}};
  for (const auto& pr : pairs) {
    if (pr[0] == slack_unit || pr[1] == slack_unit) continue;
    const VecX ac = resolved_flow_change(net, pf, pr[0], pr[1], 1.0);
    const VecX pred = p.ha_ac.col(pr[0]) - p.ha_ac.col(pr[1]);
    const double err = (ac - pred).cwiseAbs().maxCoeff();
    MESSAGE("units " << pr[0] << " -> " << pr[1] << ": max |AC PTDF - AC re-solve| = " << err
                     << " MW");
    CHECK(err < 1e-3);
    const double err_dc = (ac - (p.ha_dc.col(pr[0]) - p.ha_dc.col(pr[1]))).cwiseAbs().maxCoeff();
    CHECK(err_dc > err);  // the DC approximation is worse
  }
  // single-slack convention: +1 MW at a unit, the slack bus takes it (and the loss change)
  const VecX ac1 = resolved_flow_change(net, pf, 7, -1, 1.0);
  const Index bus7 = net.generators[7].bus;
  CHECK((ac1 - p.h_ac_slack.col(bus7)).cwiseAbs().maxCoeff() < 1e-3);
}

TEST_CASE("power::compute_ptdf is recomputed after a topology change") {
  const Network net = npcc140_network();
  PowerFlowData pf(net);
  REQUIRE(solve_power_flow(net, pf).converged);
  PtdfData p(net);
  REQUIRE(compute_ptdf(net, pf, p));
  const MatX h_before = p.h_ac;
  const Index tie = net.find_branch(29, 37);
  REQUIRE(tie >= 0);
  pf.branch_in_service[static_cast<std::size_t>(tie)] = 0;
  REQUIRE(solve_power_flow(net, pf).converged);
  REQUIRE(compute_ptdf(net, pf, p));
  CHECK(p.h_ac.row(tie).norm() == 0.0);
  CHECK(p.h_dc.row(tie).norm() == 0.0);
  CHECK((p.h_ac - h_before).cwiseAbs().maxCoeff() > 0.01);
  const VecX ac = resolved_flow_change(net, pf, 0, 30, 1.0);
  CHECK((ac - (p.ha_ac.col(0) - p.ha_ac.col(30))).cwiseAbs().maxCoeff() < 1e-3);
}

TEST_CASE("power::compute_ac_ptdf voltage sensitivities match a re-solved AC flow") {
  const Network net = npcc140_network();
  PowerFlowData pf(net);
  REQUIRE(solve_power_flow(net, pf).converged);
  PtdfData p(net);
  REQUIRE(compute_ptdf(net, pf, p));
  PowerFlowData d = pf;
  d.gen_p_set_mw[0] += 1.0;
  d.gen_p_set_mw[30] -= 1.0;
  REQUIRE(solve_power_flow(net, d).converged);
  const VecX dv = d.vm_pu - pf.vm_pu;
  const VecX pred = p.dv_dp_gen.col(0) - p.dv_dp_gen.col(30);
  CHECK((dv - pred).cwiseAbs().maxCoeff() < 1e-6);
  CHECK(dv.cwiseAbs().maxCoeff() > 1e-5);  // the check is not vacuous
}

TEST_CASE("power::compute_ac_ptdf refuses an unsolved operating point") {
  const Network net = npcc140_network();
  PowerFlowData pf(net);
  PtdfData p(net);
  CHECK_FALSE(compute_ac_ptdf(net, pf, p));
  CHECK_FALSE(p.ac_valid);
}
