// SPDX-License-Identifier: MIT
// The plain constants the generated error models of the certified CVU are written in
// (npcc/cvu_error_model.hpp for the whole prediction, npcc/cvu_step_error_model.hpp for the
// step's, docs/verifiers.md#certified-error and #step-error). Not generated: both files use it.
#pragma once

namespace gridshield::npcc {

/// The constants of e_k = rel sum_u |s_ku| |dP_u| + c1 x + c2 x^2 (x = |dP|_1, MW).
struct CvuErrorConstants {
  double flow_c1;      ///< MW/MW
  double flow_c2;      ///< MW/MW^2
  double voltage_c1;   ///< p.u./MW
  double voltage_c2;   ///< p.u./MW^2
  double flow_rel;     ///< share of sum_u |s_ku| |dP_u| (flows)
  double voltage_rel;  ///< share of sum_u |s_ku| |dP_u| (voltages)
};

/// One load band (docs/verifiers.md#load-bands): the model fitted on the operating
/// points whose load level (npcc::load_level) lay in [level_lo, level_hi].
struct CvuErrorBandConstants {
  double level_lo, level_hi;
  CvuErrorConstants error;  ///< safety factor included
};

}  // namespace gridshield::npcc
