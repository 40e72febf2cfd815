// SPDX-License-Identifier: MIT
// power::Npcc140Plant: the NPCC 140-bus system in the time domain, satisfying gridshield::Plant.
//
// The generic plant of psse_dynamic_plant.hpp on the embedded NPCC case (models/npcc140,
// docs/npcc-data.md) with the case's rules (npcc/rules.hpp: ratings, Pmax, Pmin) and the
// study's fixed sizes: 140 buses, 233 branches, 48 units, 6 areas, a 708-value observation
// (docs/observation.md#layout), and the low-inertia levels 0, 0.15, 0.30 and 0.50 of
// docs/plant.md#low-inertia. Everything else (control interface, observation, events, variants)
// is the generic plant's.
#pragma once

#include <string>
#include <utility>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/npcc/case.hpp"
#include "gridshield/power/io/psse_dyr.hpp"
#include "gridshield/power/io/psse_raw.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/observation_layout.hpp"
#include "gridshield/power/psse_dynamic_plant.hpp"

namespace gridshield::power {

/// Configuration of the NPCC plant (the generic plant's; low_inertia_level one of the study's
/// four levels).
using Npcc140PlantConfig = PsseDynamicPlantConfig;

/// @brief The NPCC 140-bus plant (docs/plant.md). See the file comment.
class Npcc140Plant : public PsseDynamicPlant {
 public:
  static constexpr Index kBuses = 140, kBranches = 233, kUnits = 48, kAreas = 6;
  /// Where each block of the observation starts (the one source of the order; equal to
  /// layout()).
  static constexpr ObservationLayout kLayout =
      observation_layout(kBuses, kBranches, kUnits, kAreas);
  static constexpr Index kObservationDim = kLayout.size;
  static_assert(kObservationDim == 708);

  /// @brief The embedded NPCC case (models/npcc140, docs/npcc-data.md) with `cfg`.
  /// @throws ConfigError / ConvergenceError on bad configuration or a failed initial flow.
  explicit Npcc140Plant(const Npcc140PlantConfig& cfg = {})
      : Npcc140Plant(npcc140_network(), npcc140_raw_case(),
                     parse_dyr(npcc140_dyr_text(), "embedded:models/npcc140/npcc_full.dyr"), cfg) {}

  /// @brief Any network of the NPCC shape (140 buses, 233 branches, 48 units, 6 areas).
  /// @throws ConfigError on another shape or low-inertia level; as PsseDynamicPlant.
  Npcc140Plant(Network net, const RawCase& raw, const DyrCase& dyr, const Npcc140PlantConfig& cfg)
      : PsseDynamicPlant(checked(std::move(net), cfg), raw, dyr, cfg) {}

 private:
  static Network checked(Network net, const Npcc140PlantConfig& cfg) {
    if (net.n_bus() != kBuses || net.n_branch() != kBranches || net.n_gen() != kUnits ||
        static_cast<Index>(net.areas.size()) != kAreas)
      throw ConfigError(net.source +
                        ": Npcc140Plant needs 140 buses, 233 branches, 48 units "
                        "and 6 areas");
    const double lv = cfg.low_inertia_level;
    if (!(lv == 0.0 || lv == 0.15 || lv == 0.30 || lv == 0.50))
      throw ConfigError("Npcc140PlantConfig.low_inertia_level must be 0, 0.15, 0.30 or 0.50");
    return net;
  }
};

}  // namespace gridshield::power
