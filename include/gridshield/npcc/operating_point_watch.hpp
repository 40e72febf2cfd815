// SPDX-License-Identifier: MIT
// When a model linearised at the live plant has gone stale: a change of branch or unit status,
// or load drift (docs/verifiers.md#refresh). The CVU's and the modal screen's refreshers share
// it, so both see the same operating point move.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "gridshield/core/types.hpp"
#include "gridshield/npcc/plant.hpp"

namespace gridshield::npcc {

/// @brief The plant's operating point as a linearisation remembers it: branch and unit status
/// and the loads' active power. Allocates: set-up and between steps only, never the hot path.
class OperatingPointWatch {
 public:
  explicit OperatingPointWatch(const power::Npcc140Plant& plant) { remember(plant); }

  /// @return true after any change of branch or unit status, or when the loads moved by more
  /// than `drift_mw` in all (sum over buses of |ΔP|) since `remember`.
  [[nodiscard]] bool moved(const power::Npcc140Plant& plant, double drift_mw) const {
    if (plant.dae().branch_status() != branch_on_ || unit_on_ != unit_on_from(plant)) return true;
    return (load_mw(plant) - load_mw_).lpNorm<1>() > drift_mw;
  }

  /// Takes the plant's present operating point as the reference.
  void remember(const power::Npcc140Plant& plant) {
    branch_on_ = plant.dae().branch_status();
    unit_on_ = unit_on_from(plant);
    load_mw_ = load_mw(plant);
  }

  /// The loads' conductance at 1 p.u., MW: what load events change (the measured P_load also
  /// moves with the voltage, which is not a change of operating point).
  static VecX load_mw(const power::Npcc140Plant& plant) {
    const auto& y = plant.dae().load_admittance();
    VecX p(static_cast<Index>(y.size()));
    for (std::size_t i = 0; i < y.size(); ++i)
      p[static_cast<Index>(i)] = y[i].real() * plant.network().base_mva;
    const auto& sys = plant.dae();  // constant-power and constant-current parts, if any
    for (Index l = 0; l < sys.n_loads(); ++l)
      p[sys.model().load_bus[static_cast<std::size_t>(l)]] +=
          (sys.load_power_part()[static_cast<std::size_t>(l)].real() +
           sys.load_current_part()[static_cast<std::size_t>(l)].real()) *
          plant.network().base_mva;
    return p;
  }

 private:
  static std::vector<std::uint8_t> unit_on_from(const power::Npcc140Plant& plant) {
    std::vector<std::uint8_t> on;
    for (const auto& u : plant.dae().units()) on.push_back(u.in_service ? 1 : 0);
    return on;
  }

  std::vector<std::uint8_t> branch_on_, unit_on_;
  VecX load_mw_;
};

/// The case's scheduled load, MW: the raw file's loads before load_scale (the denominator of
/// load_level).
inline double scheduled_load_mw(const power::Npcc140Plant& plant) {
  return plant.power_flow().load_p_mw.sum();
}

/// @brief The plant's load level (docs/verifiers.md#load-bands): the loads' demand at 1 p.u.
/// voltage (OperatingPointWatch::load_mw) over the case's scheduled load. About the plant's
/// load_scale, but measured: load events move it, and the CVU's error bands are indexed by it.
inline double load_level(const power::Npcc140Plant& plant) {
  const double scheduled = scheduled_load_mw(plant);
  return scheduled > 0 ? OperatingPointWatch::load_mw(plant).sum() / scheduled : 1.0;
}

}  // namespace gridshield::npcc
