// SPDX-License-Identifier: MIT
// npcc_eigen: open-loop small-signal analysis of the NPCC 140-bus plant
// (docs/evaluation.md#damping).
//
//   npcc_eigen --out DIR [--physical]
// Linearises the DAE at the initial operating point (A = f_x - f_y g_y^{-1} g_x, numerical
// Jacobians) for the base case and for 30 % low inertia, and writes DIR/eig_base.csv and
// DIR/eig_low_inertia.csv (every eigenvalue: real, imag, freq_hz, damping_ratio (fraction),
// then the top participating states with their normalised factors) and a PNG of the complex
// plane per case (gnuplot). Prints the 0.1-2.5 Hz modes and any eigenvalue with a positive real
// part, with the states behind it.
#include <filesystem>
#include <iostream>
#include <string>

#include "eigen_report.hpp"
#include "gridshield/npcc/plant.hpp"

using namespace gridshield;
using namespace gridshield::power;

int main(int argc, char** argv) {
  std::string out = ".";
  Npcc140PlantConfig cfg;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << "usage: npcc_eigen --out DIR [--physical]\n"
                   "  writes eig_base.csv, eig_low_inertia.csv (+ .png) for the open loop\n";
      return 0;
    } else if (a == "--out" && i + 1 < argc) {
      out = argv[++i];
    } else if (a == "--physical") {
      cfg.physical_equivalents = true;
    } else {
      std::cerr << "unknown option " << a << " (try --help)\n";
      return 2;
    }
  }
  try {
    std::filesystem::create_directories(out);
    std::cout << "variant: "
              << (cfg.physical_equivalents ? "physical equivalents" : "data (DYR) inertia") << "\n";
    {
      Npcc140Plant base(cfg);
      examples::write_eigen_report(out, "eig_base", "base case", "NPCC 140-bus", base);
    }
    cfg.low_inertia_level = 0.30;
    Npcc140Plant low(cfg);
    std::cout << "\nlow inertia 30 %: " << low.low_inertia_units().size()
              << " units reduced; H_sys (all) " << low.inertia_before().h_sys_all_s << " -> "
              << low.inertia_after().h_sys_all_s << " s, (GENROU) "
              << low.inertia_before().h_sys_genrou_s << " -> " << low.inertia_after().h_sys_genrou_s
              << " s\n";
    examples::write_eigen_report(out, "eig_low_inertia", "30 % low inertia", "NPCC 140-bus", low);
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
  return 0;
}
