// SPDX-License-Identifier: MIT
// Power transfer distribution factors: DC (B-matrix) and AC (power-flow Jacobian) PTDF, the
// participation matrix A and the products H·A and dV/dP_gen that the CVU screens with.
//
// Conventions (every matrix is per MW of injection; flows are the from-end active flow, MW):
//  * single-slack H_slack (n_branch x n_bus): column k = change of branch flows when 1 MW is
//    injected at bus k and withdrawn at the slack bus of k's island. Slack and dropped buses have
//    zero columns.
//  * distributed H (default): 1 MW injected at bus k is withdrawn from all in-service generator
//    buses of k's island in proportion to the units' ratings (p_max_mw): the weights w (n_bus)
//    with sum w = 1 per island. H = H_slack - (H_slack w) 1^T per island, so H w = 0. For a
//    balanced redispatch (sum of deltas 0) both conventions give the same flows.
//  * A (n_bus x n_gen): the unit-to-bus incidence, A(bus(g), g) = 1, so A^T 1 = 1 (a unit's
//    delta enters the network entirely at its bus); H·A (n_branch x n_gen) = flow change per MW
//    of unit setpoint change, with the imbalance taken by the distributed slack.
//  * dv_dp_gen (n_bus x n_gen), p.u. per MW: voltage magnitude change per MW of unit setpoint
//    change (same distributed slack), from the AC Jacobian; zero at voltage-controlled buses.
//
// The DC PTDF ignores resistance, shunts and voltage magnitudes (b = 1/(x·tap), MATPOWER's
// makeBdc); the AC PTDF is the exact linearisation at the operating point held in PowerFlowData.
// Both are recomputed for the branch status held in the data, so an outage changes them.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/SparseCore>
#include <Eigen/SparseLU>

#include "gridshield/core/config.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/islands.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/powerflow.hpp"

namespace gridshield::power {

/// @brief PTDF workspace and results for one Network (sizes fixed at construction).
struct PtdfData {
  PtdfData() = default;
  /// @brief Sizes every matrix for `net` (allocates).
  explicit PtdfData(const Network& net)
      : islands(net),
        bus_weight(VecX::Zero(net.n_bus())),
        a(MatX::Zero(net.n_bus(), net.n_gen())),
        h_dc_slack(MatX::Zero(net.n_branch(), net.n_bus())),
        h_dc(MatX::Zero(net.n_branch(), net.n_bus())),
        h_ac_slack(MatX::Zero(net.n_branch(), net.n_bus())),
        h_ac(MatX::Zero(net.n_branch(), net.n_bus())),
        ha_dc(MatX::Zero(net.n_branch(), net.n_gen())),
        ha_ac(MatX::Zero(net.n_branch(), net.n_gen())),
        dv_dp_bus(MatX::Zero(net.n_bus(), net.n_bus())),
        dv_dp_gen(MatX::Zero(net.n_bus(), net.n_gen())),
        rating_mw(VecX::Zero(net.n_branch())),
        rhs(MatX::Zero(2 * net.n_bus(), net.n_bus())),
        sol(MatX::Zero(2 * net.n_bus(), net.n_bus())),
        rhs_dc(MatX::Zero(net.n_bus(), net.n_bus())),
        sol_dc(MatX::Zero(net.n_bus(), net.n_bus())),
        hw(VecX::Zero(net.n_branch())) {
    for (Index k = 0; k < net.n_branch(); ++k)
      rating_mw[k] = net.branches[static_cast<std::size_t>(k)].rating_mw;
    // B' pattern (DC): every branch (any status) plus diagonals; flow-derivative pattern (AC).
    const Index n = net.n_bus();
    std::vector<Eigen::Triplet<double>> t;
    for (Index i = 0; i < n; ++i) t.emplace_back(i, i, 1.0);
    for (const Branch& b : net.branches) {
      t.emplace_back(b.from, b.to, 1.0);
      t.emplace_back(b.to, b.from, 1.0);
    }
    bdc.resize(n, n);
    bdc.setFromTriplets(t.begin(), t.end());
    bdc.makeCompressed();
    bdc_lu.analyze(bdc);
  }

  Islands islands;  ///< islands of the last build
  VecX bus_weight;  ///< n_bus, distributed-slack weights (sum 1 per live island)
  MatX a;           ///< n_bus x n_gen, unit-to-bus incidence (in-service units only)
  MatX h_dc_slack;  ///< n_branch x n_bus, DC PTDF, single slack per island, MW/MW
  MatX h_dc;        ///< n_branch x n_bus, DC PTDF, distributed slack
  MatX h_ac_slack;  ///< n_branch x n_bus, AC PTDF, single slack
  MatX h_ac;        ///< n_branch x n_bus, AC PTDF, distributed slack
  MatX ha_dc;       ///< n_branch x n_gen, h_dc · A
  MatX ha_ac;       ///< n_branch x n_gen, h_ac · A
  MatX dv_dp_bus;   ///< n_bus x n_bus, dV/dP_inj with distributed slack, p.u./MW
  MatX dv_dp_gen;   ///< n_bus x n_gen, dv_dp_bus · A, p.u./MW
  VecX rating_mw;   ///< n_branch, ratings copied from the network
  bool dc_valid = false;
  bool ac_valid = false;

  // scratch
  Eigen::SparseMatrix<double> bdc;  ///< DC B' with identity rows at slack / dropped buses
  JacobianLu bdc_lu;                ///< no-pivot LU on the fixed B' pattern (SparseLU fallback)
  MatX rhs, sol;                    ///< (2 n_bus) x n_bus, AC right-hand sides and solutions
  MatX rhs_dc, sol_dc;              ///< n_bus x n_bus, DC right-hand sides and solutions
  VecX hw;                          ///< n_branch
};

namespace detail {

/// Distributed-slack weights by unit rating, per island.
inline void ptdf_weights(const Network& net, std::span<const std::uint8_t> gen_on,
                         PtdfData& p) noexcept {
  p.bus_weight.setZero();
  const Islands& isl = p.islands;
  for (std::size_t g = 0; g < net.generators.size(); ++g) {
    const auto i = static_cast<std::size_t>(net.generators[g].bus);
    if (gen_on[g] && isl.live[i])
      p.bus_weight[net.generators[g].bus] += std::max(net.generators[g].p_max_mw, 1e-6);
  }
  for (int k = 0; k < isl.n_islands; ++k) {
    double tot = 0.0;
    for (std::size_t i = 0; i < isl.island_of_bus.size(); ++i)
      if (isl.island_of_bus[i] == k) tot += p.bus_weight[static_cast<Index>(i)];
    if (tot <= 0.0) continue;
    for (std::size_t i = 0; i < isl.island_of_bus.size(); ++i)
      if (isl.island_of_bus[i] == k) p.bus_weight[static_cast<Index>(i)] /= tot;
  }
  p.a.setZero();
  for (std::size_t g = 0; g < net.generators.size(); ++g)
    if (gen_on[g]) p.a(net.generators[g].bus, static_cast<Index>(g)) = 1.0;
}

/// h = h_slack - (h_slack w) 1^T per island (columns of live buses only).
inline void ptdf_distribute(const PtdfData& p, const MatX& h_slack, MatX& h, VecX& hw) noexcept {
  const Islands& isl = p.islands;
  h = h_slack;
  for (int k = 0; k < isl.n_islands; ++k) {
    hw.setZero();
    for (std::size_t i = 0; i < isl.island_of_bus.size(); ++i)
      if (isl.island_of_bus[i] == k && p.bus_weight[static_cast<Index>(i)] != 0.0)
        hw.noalias() += p.bus_weight[static_cast<Index>(i)] * h_slack.col(static_cast<Index>(i));
    for (std::size_t i = 0; i < isl.island_of_bus.size(); ++i)
      if (isl.island_of_bus[i] == k && isl.live[i]) h.col(static_cast<Index>(i)) -= hw;
  }
}

inline void ptdf_times_a(const Network& net, std::span<const std::uint8_t> gen_on, const MatX& h,
                         MatX& ha) noexcept {
  for (std::size_t g = 0; g < net.generators.size(); ++g) {
    if (gen_on[g])
      ha.col(static_cast<Index>(g)) = h.col(net.generators[g].bus);
    else
      ha.col(static_cast<Index>(g)).setZero();
  }
}

}  // namespace detail

/// @brief Builds the DC PTDF (single and distributed), A and H·A for a branch/unit status.
/// @param[in] branch_on n_branch flags, 1 = in service (e.g. PowerFlowData::branch_in_service)
/// @param[in] gen_on    n_gen flags
/// @return false when the B matrix is singular (cannot happen for a valid network)
/// @note noexcept; SparseLU allocates inside factorize.
inline bool compute_dc_ptdf(const Network& net, std::span<const std::uint8_t> branch_on,
                            std::span<const std::uint8_t> gen_on, PtdfData& p) noexcept {
  const Index n = net.n_bus();
  p.dc_valid = false;
  find_islands(net, branch_on, gen_on, p.islands);
  detail::ptdf_weights(net, gen_on, p);
  const Islands& isl = p.islands;
  auto is_ref = [&](Index i) {
    const auto ui = static_cast<std::size_t>(i);
    if (!isl.live[ui]) return true;
    return isl.slack_of_island[static_cast<std::size_t>(isl.island_of_bus[ui])] == i;
  };
  // B' values: rows of reference / dropped buses become identity rows
  double* v = p.bdc.valuePtr();
  std::fill(v, v + p.bdc.nonZeros(), 0.0);
  for (std::size_t k = 0; k < net.branches.size(); ++k) {
    if (!branch_conducts(net, branch_on, k)) continue;
    const Branch& br = net.branches[k];
    const double b = 1.0 / (br.x_pu * br.tap);
    if (!is_ref(br.from)) {
      p.bdc.coeffRef(br.from, br.from) += b;
      p.bdc.coeffRef(br.from, br.to) -= b;
    }
    if (!is_ref(br.to)) {
      p.bdc.coeffRef(br.to, br.to) += b;
      p.bdc.coeffRef(br.to, br.from) -= b;
    }
  }
  for (Index i = 0; i < n; ++i) {
    if (!is_ref(i)) continue;
    p.bdc.coeffRef(i, i) = 1.0;
  }
  // identity rows must not see the other columns of their row
  for (Index j = 0; j < n; ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(p.bdc, j); it; ++it)
      if (is_ref(it.row()) && it.row() != j) it.valueRef() = 0.0;
  if (!p.bdc_lu.factorize(p.bdc)) return false;
  p.rhs_dc.setZero();
  for (Index i = 0; i < n; ++i)
    if (!is_ref(i)) p.rhs_dc(i, i) = 1.0;
  p.sol_dc = p.rhs_dc;
  p.bdc_lu.solve_columns(p.sol_dc);  // theta per unit injection
  for (std::size_t k = 0; k < net.branches.size(); ++k) {
    const auto ik = static_cast<Index>(k);
    if (!branch_conducts(net, branch_on, k) ||
        !isl.live[static_cast<std::size_t>(net.branches[k].from)]) {
      p.h_dc_slack.row(ik).setZero();
      continue;
    }
    const Branch& br = net.branches[k];
    const double b = 1.0 / (br.x_pu * br.tap);
    p.h_dc_slack.row(ik) = b * (p.sol_dc.row(br.from) - p.sol_dc.row(br.to));
  }
  detail::ptdf_distribute(p, p.h_dc_slack, p.h_dc, p.hw);
  detail::ptdf_times_a(net, gen_on, p.h_dc, p.ha_dc);
  p.dc_valid = true;
  return true;
}

/// @brief Builds the AC PTDF, H·A and dV/dP from the Jacobian at the solved operating point.
/// @param[in] m   the power-flow model `pf` was sized for (its Jacobian pattern and positions)
/// @param[in] pf  a PowerFlowData whose last solve converged (its branch status and islands are
/// used)
/// @return false when pf has no converged solution or the Jacobian is singular
/// @note noexcept; refactorises the Jacobian at the solution (SparseLU allocates inside).
inline bool compute_ac_ptdf(const PowerFlowModel& m, PowerFlowData& pf, PtdfData& p) noexcept {
  GRIDSHIELD_ASSERT(is_compatible(m, pf));
  const Network& net = m.net;
  p.ac_valid = false;
  if (!pf.result.converged) return false;
  const Index n = net.n_bus();
  // islands and weights as the power flow saw them
  p.islands.island_of_bus = pf.islands.island_of_bus;
  p.islands.live = pf.islands.live;
  p.islands.slack_of_island = pf.islands.slack_of_island;
  p.islands.n_islands = pf.islands.n_islands;
  p.islands.n_live = pf.islands.n_live;
  p.islands.n_dead_buses = pf.islands.n_dead_buses;
  detail::ptdf_weights(net, pf.gen_in_service, p);
  detail::pf_injections(pf, pf.va_rad, pf.vm_pu);
  detail::pf_jacobian(m, pf, pf.vm_pu);
  if (!pf.lu.factorize(pf.jac)) return false;
  pf.factor_ok = true;
  // J dx = e_i / base for 1 MW at a bus whose P row is a power equation
  p.rhs.setZero();
  for (Index i = 0; i < n; ++i) {
    const BusType t = pf.bus_type[static_cast<std::size_t>(i)];
    if (t == BusType::pv || t == BusType::pq) p.rhs(i, i) = 1.0 / net.base_mva;
  }
  p.sol = p.rhs;
  pf.lu.solve_columns(p.sol);
  const double base = net.base_mva;
  for (std::size_t k = 0; k < net.branches.size(); ++k) {
    const auto ik = static_cast<Index>(k);
    const Branch& br = net.branches[k];
    if (!branch_conducts(net, pf.branch_in_service, k) ||
        pf.bus_type[static_cast<std::size_t>(br.from)] == BusType::isolated) {
      p.h_ac_slack.row(ik).setZero();
      continue;
    }
    // P_f = Gff Vf^2 + Vf Vt (Gft cos θft + Bft sin θft), derivatives w.r.t. θf, θt, Vf, Vt
    const BranchAdmittance& a = pf.branch_y[k];
    const double vf = pf.vm_pu[br.from], vt = pf.vm_pu[br.to];
    const double th = pf.va_rad[br.from] - pf.va_rad[br.to];
    const double c = std::cos(th), s = std::sin(th);
    const double gff = a.yff.real(), gft = a.yft.real(), bft = a.yft.imag();
    const double dth = vf * vt * (-gft * s + bft * c);
    const double dvf = 2.0 * gff * vf + vt * (gft * c + bft * s);
    const double dvt = vf * (gft * c + bft * s);
    p.h_ac_slack.row(ik) = base * (dth * (p.sol.row(br.from) - p.sol.row(br.to)) +
                                   dvf * p.sol.row(n + br.from) + dvt * p.sol.row(n + br.to));
  }
  detail::ptdf_distribute(p, p.h_ac_slack, p.h_ac, p.hw);
  detail::ptdf_times_a(net, pf.gen_in_service, p.h_ac, p.ha_ac);
  // voltage sensitivities (distributed slack): rows n..2n of the solution
  p.dv_dp_bus = p.sol.bottomRows(n);
  for (int k = 0; k < p.islands.n_islands; ++k) {
    auto col = p.rhs.col(0).head(n);  // scratch: the right-hand sides are no longer needed
    col.setZero();
    for (std::size_t i = 0; i < p.islands.island_of_bus.size(); ++i)
      if (p.islands.island_of_bus[i] == k && p.bus_weight[static_cast<Index>(i)] != 0.0)
        col.noalias() +=
            p.bus_weight[static_cast<Index>(i)] * p.sol.col(static_cast<Index>(i)).tail(n);
    for (std::size_t i = 0; i < p.islands.island_of_bus.size(); ++i)
      if (p.islands.island_of_bus[i] == k && p.islands.live[i])
        p.dv_dp_bus.col(static_cast<Index>(i)) -= col;
  }
  detail::ptdf_times_a(net, pf.gen_in_service, p.dv_dp_bus, p.dv_dp_gen);
  p.ac_valid = true;
  return true;
}

/// @brief Convenience for a PowerFlowData built by PowerFlowData(const Network&): the AC PTDF
///        with the model that `pf` owns (`net` is the network it was built from).
inline bool compute_ac_ptdf(const Network& net, PowerFlowData& pf, PtdfData& p) noexcept {
  GRIDSHIELD_ASSERT(pf.owned_model() != nullptr && is_compatible(net, pf));
  (void)net;
  return compute_ac_ptdf(*pf.owned_model(), pf, p);
}

/// @brief Convenience: DC and AC PTDF for the operating point in `pf` (solved, converged).
inline bool compute_ptdf(const PowerFlowModel& m, PowerFlowData& pf, PtdfData& p) noexcept {
  const bool dc = compute_dc_ptdf(m.net, pf.branch_in_service, pf.gen_in_service, p);
  const bool ac = compute_ac_ptdf(m, pf, p);
  return dc && ac;
}

/// @brief As compute_ptdf(const PowerFlowModel&, ...) with the model that `pf` owns
///        (PowerFlowData(const Network&); `net` is the network it was built from).
inline bool compute_ptdf(const Network& net, PowerFlowData& pf, PtdfData& p) noexcept {
  GRIDSHIELD_ASSERT(pf.owned_model() != nullptr && is_compatible(net, pf));
  (void)net;
  return compute_ptdf(*pf.owned_model(), pf, p);
}

}  // namespace gridshield::power
