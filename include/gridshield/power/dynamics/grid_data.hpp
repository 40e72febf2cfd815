// SPDX-License-Identifier: MIT
// GridData: the electrical snapshot a dynamic simulation starts from (network + solved flow).
//
// The dynamics core does not read RAW files or solve power flows itself; it takes this plain
// description, built from a power::Network and its solved power flow by the plant (see
// npcc/plant.hpp) or by hand in tests (single machine, infinite bus). All admittances and
// powers are per unit on the system base; voltages are complex p.u. phasors.
#pragma once

#include <complex>
#include <string>
#include <vector>

#include "gridshield/core/types.hpp"

namespace gridshield::power::dynamics {

using Complex = std::complex<double>;

/// One branch as its four pi-model admittances (system base), so outages can be stamped out.
struct GridBranch {
  Index from = 0, to = 0;      ///< bus indices
  Complex yff, yft, ytf, ytt;  ///< [I_f; I_t] = [yff yft; ytf ytt][V_f; V_t]
  bool in_service = true;
};

/// One generating unit's electrical data.
struct GridGen {
  Index bus = 0;                  ///< bus index
  int bus_number = 0;             ///< raw bus number
  std::string id;                 ///< machine id
  double mbase_mva = 100.0;       ///< machine base, MVA
  Complex z_source_pu{0.0, 0.2};  ///< ZSORCE (Ra + jX) on MBASE, from the RAW record
  Complex s_pu;                   ///< output at the solved flow, system base (P + jQ)
  bool in_service = true;
};

/// The snapshot.
struct GridData {
  double base_mva = 100.0;         ///< system base, MVA
  double f_hz = 60.0;              ///< nominal frequency
  std::vector<int> bus_number;     ///< raw numbers, one per bus
  std::vector<int> bus_area;       ///< area number per bus
  std::vector<Complex> shunt_pu;   ///< bus shunt admittance (G + jB) at 1 p.u., system base
  std::vector<Complex> load_s_pu;  ///< load consumption at the solved voltage (P + jQ)
  std::vector<Complex> v_pu;       ///< solved bus voltages
  std::vector<GridBranch> branches;
  std::vector<GridGen> gens;
  [[nodiscard]] Index n_bus() const noexcept { return static_cast<Index>(v_pu.size()); }
};

}  // namespace gridshield::power::dynamics
