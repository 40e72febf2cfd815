// SPDX-License-Identifier: MIT
// Certified error of the CVU's linear prediction (docs/verifiers.md#certified-error):
// e(x) = c1 x + c2 x^2 with x = |delta|_1 in MW, one pair for line flows and one for voltages.
// placeholder until cvu_error_fit runs: bin/paper/cvu_error_fit replaces this file with the
// fitted constants (GENERATED, tied to models/cvu/error_model.json by tests/unit/npcc_loop).
#pragma once

namespace gridshield::npcc {

/// The constants of e(x) = c1 x + c2 x^2 (x = |delta|_1, MW).
struct CvuErrorConstants {
  double flow_c1;     ///< MW/MW
  double flow_c2;     ///< MW/MW^2
  double voltage_c1;  ///< p.u./MW
  double voltage_c2;  ///< p.u./MW^2
};

/// The fitted model (placeholder: all zero until cvu_error_fit runs).
inline constexpr CvuErrorConstants kCvuErrorModel{0.0, 0.0, 0.0, 0.0};

}  // namespace gridshield::npcc
