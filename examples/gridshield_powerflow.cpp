// SPDX-License-Identifier: MIT
// gridshield_powerflow: the AC power flow of any PSS/E RAW file (--raw FILE, required): the
// program npcc_powerflow without its built-in NPCC default, same options and outputs
// (docs/psse-raw.md). One implementation, built twice.
#define GRIDSHIELD_POWERFLOW_PROGRAM "gridshield_powerflow"
#define GRIDSHIELD_POWERFLOW_NEEDS_RAW true
#include "npcc_powerflow.cpp"  // NOLINT(bugprone-suspicious-include)
