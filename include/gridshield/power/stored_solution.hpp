// SPDX-License-Identifier: MIT
// Does the solution stored in a RAW file (bus VM/VA) solve the file's own data?
//
// A PSS/E RAW file carries the voltages of the solution it was saved with. When the data were
// edited afterwards, or a converter rounded or reordered them, those voltages no longer solve
// the file's network, and a power flow of the file lands elsewhere. check_stored_solution
// evaluates the power-flow equations of the Network at the stored voltages, with the same
// model as solve_power_flow (same Ybus and ZIP loads), and reports the worst bus mismatch.
// The file specifies P at every bus but its swing (type-3) buses and Q at every bus without a
// regulating unit (type 2 or 3 with a unit in service); type-4 buses are left out. Buses that
// the power flow would drop (islands without generation) are checked too: their stored
// voltages cannot solve their load. See docs/psse-raw.md#stored-solution-check.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <vector>

#include "gridshield/core/types.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/powerflow.hpp"

namespace gridshield::power {

/// Default tolerance of check_stored_solution, MW and Mvar. RAW files print VM with 5 and VA
/// with 4 decimals; that rounding alone leaves mismatches of up to about 1 MW at buses with
/// stiff branches (0.08 MW / 0.42 Mvar on the NPCC case, docs/psse-raw.md). A stored solution
/// whose worst mismatch exceeds 1 MW / 1 Mvar does not solve the data.
inline constexpr double kStoredSolutionToleranceMw = 1.0;

/// @brief Result of check_stored_solution. Bus numbers are raw numbers (0 = no such bus).
struct StoredSolutionCheck {
  double worst_p_mw = 0.0;    ///< max |P mismatch| over buses with P specified (not swing), MW
  int worst_p_bus = 0;        ///< where
  double worst_q_mvar = 0.0;  ///< max |Q mismatch| over buses without a regulating unit, Mvar
  int worst_q_bus = 0;        ///< where
  /// Stored outputs (not part of the verdict): the slack units' PG and the PV units' QG in the
  /// file against what the stored voltages make them.
  double worst_slack_p_mw = 0.0;
  int worst_slack_p_bus = 0;
  double worst_pv_q_mvar = 0.0;
  int worst_pv_q_bus = 0;
  Index n_checked = 0;  ///< buses checked (all but type 4)
  double tolerance_mw = kStoredSolutionToleranceMw;
  bool solves = false;  ///< worst_p_mw and worst_q_mvar within tolerance_mw
};

/// @brief Bus power mismatch of the network's data at its stored voltages (Bus::vm_pu, va_deg).
/// @param[in] net           the network (make_network of a RAW file)
/// @param[in] tolerance_mw  verdict bound for the worst P (MW) and Q (Mvar) mismatch
/// @return the worst mismatches and where they are; `solves` is the verdict
/// @note allocates (builds a PowerFlowModel and its Data); not for the hot path. Mismatch =
/// injection that the
///       stored voltages draw into the network minus the scheduled injection (generation - load).
inline StoredSolutionCheck check_stored_solution(const Network& net,
                                                 double tolerance_mw = kStoredSolutionToleranceMw) {
  StoredSolutionCheck c;
  c.tolerance_mw = tolerance_mw;
  const PowerFlowModel m(net);
  PowerFlowData d(m);
  detail::pf_fill_ybus(m, d);
  VecX va(d.n), vm(d.n);
  for (Index i = 0; i < d.n; ++i) {
    const Bus& b = net.buses[static_cast<std::size_t>(i)];
    vm[i] = b.vm_pu;
    va[i] = b.va_deg * std::numbers::pi / 180.0;
  }
  detail::pf_injections(d, va, vm);
  const double base = net.base_mva;
  VecX pg = VecX::Zero(d.n), qg = VecX::Zero(d.n);
  std::vector<std::uint8_t> regulates(static_cast<std::size_t>(d.n), 0);
  for (std::size_t g = 0; g < net.generators.size(); ++g) {
    if (!d.gen_in_service[g]) continue;
    const Index i = net.generators[g].bus;
    pg[i] += net.generators[g].p_mw;
    qg[i] += net.generators[g].q_mvar;
    const BusType t = net.buses[static_cast<std::size_t>(i)].type;
    if ((t == BusType::pv || t == BusType::slack) && !net.generators[g].fixed_q)
      regulates[static_cast<std::size_t>(i)] = 1;
  }
  auto worse = [&net](double v, Index i, double& worst, int& bus) {
    if (std::fabs(v) > worst) {
      worst = std::fabs(v);
      bus = net.buses[static_cast<std::size_t>(i)].number;
    }
  };
  for (Index i = 0; i < d.n; ++i) {
    const BusType t = net.buses[static_cast<std::size_t>(i)].type;
    if (t == BusType::isolated) continue;
    const bool reg = regulates[static_cast<std::size_t>(i)] != 0;
    ++c.n_checked;
    double pl, ql, dpl, dql;
    detail::load_at(net, d, static_cast<std::size_t>(i), vm[i], pl, ql, dpl, dql);
    const double dp = d.p_calc[i] * base - (pg[i] - pl);
    const double dq = d.q_calc[i] * base - (qg[i] - ql);
    if (reg && t == BusType::slack)
      worse(dp, i, c.worst_slack_p_mw, c.worst_slack_p_bus);
    else
      worse(dp, i, c.worst_p_mw, c.worst_p_bus);
    if (reg)
      worse(dq, i, c.worst_pv_q_mvar, c.worst_pv_q_bus);
    else
      worse(dq, i, c.worst_q_mvar, c.worst_q_bus);
  }
  c.solves = c.worst_p_mw <= tolerance_mw && c.worst_q_mvar <= tolerance_mw;
  return c;
}

}  // namespace gridshield::power
