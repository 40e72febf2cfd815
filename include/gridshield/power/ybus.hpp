// SPDX-License-Identifier: MIT
// The bus admittance matrix (Ybus) of a Network for a chosen set of in-service branches.
#pragma once

#include <complex>
#include <cstdint>
#include <numbers>
#include <span>
#include <vector>

#include <Eigen/SparseCore>

#include "gridshield/core/config.hpp"
#include "gridshield/power/network.hpp"

namespace gridshield::power {

using Complex = std::complex<double>;
/// Complex sparse matrix (column-major), the type of Ybus.
using SparseMatrixC = Eigen::SparseMatrix<Complex>;

/// @brief The four pi-model admittances of one branch, p.u. on the system base:
///        [I_from; I_to] = [yff yft; ytf ytt] [V_from; V_to] (MATPOWER convention).
struct BranchAdmittance {
  Complex yff, yft, ytf, ytt;
};

/// @brief Pi-model admittances of branch `b` with turns ratio `tap` (∠shift at the from end);
///        the power flow's tap control passes a ratio other than b.tap.
/// @note noexcept, allocation-free.
inline BranchAdmittance branch_admittance(const Branch& b, double tap) noexcept {
  const Complex ys = 1.0 / Complex(b.r_pu, b.x_pu);
  const Complex bc(0.0, 0.5 * b.b_pu);
  const double shift_rad = b.shift_deg * std::numbers::pi / 180.0;
  const Complex t = std::polar(tap, shift_rad);
  BranchAdmittance a;
  a.yff = (ys + bc) / (tap * tap) + Complex(b.g_from_pu, b.b_from_pu);
  a.yft = -ys / std::conj(t);
  a.ytf = -ys / t;
  a.ytt = ys + bc + Complex(b.g_to_pu, b.b_to_pu);
  return a;
}

/// @brief Pi-model admittances of branch `b` (tap∠shift at the from end).
/// @note noexcept, allocation-free.
inline BranchAdmittance branch_admittance(const Branch& b) noexcept {
  return branch_admittance(b, b.tap);
}

/// @brief Builds the sparse complex Ybus (n_bus x n_bus, p.u. on the system base).
/// @param[in] net         the network
/// @param[in] in_service  one flag per branch (nonzero = in service); empty = use each
///                        branch's own in_service flag
/// @return Ybus including bus shunts (fixed/switched) but not loads; every diagonal entry
///         is stored, even where it is zero
inline SparseMatrixC build_ybus(const Network& net, std::span<const std::uint8_t> in_service = {}) {
  GRIDSHIELD_ASSERT(in_service.empty() || in_service.size() == net.branches.size());
  const Index n = net.n_bus();
  std::vector<Eigen::Triplet<Complex>> trip;
  trip.reserve(static_cast<std::size_t>(n + 4 * net.n_branch()));
  for (Index i = 0; i < n; ++i) {
    const Bus& b = net.buses[static_cast<std::size_t>(i)];
    trip.emplace_back(i, i, Complex(b.shunt_g_mw, b.shunt_b_mvar) / net.base_mva);
  }
  for (std::size_t k = 0; k < net.branches.size(); ++k) {
    const Branch& br = net.branches[k];
    const bool on = in_service.empty() ? br.in_service : in_service[k] != 0;
    if (!on) continue;
    const BranchAdmittance a = branch_admittance(br);
    trip.emplace_back(br.from, br.from, a.yff);
    trip.emplace_back(br.from, br.to, a.yft);
    trip.emplace_back(br.to, br.from, a.ytf);
    trip.emplace_back(br.to, br.to, a.ytt);
  }
  SparseMatrixC y(n, n);
  y.setFromTriplets(trip.begin(), trip.end());
  y.makeCompressed();
  return y;
}

/// @brief The branch in-service flags of the network as a mask (1 = in service).
inline std::vector<std::uint8_t> branch_status_mask(const Network& net) {
  std::vector<std::uint8_t> m(net.branches.size());
  for (std::size_t k = 0; k < m.size(); ++k) m[k] = net.branches[k].in_service ? 1 : 0;
  return m;
}

}  // namespace gridshield::power
