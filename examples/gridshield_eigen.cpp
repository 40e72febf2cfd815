// SPDX-License-Identifier: MIT
// gridshield_eigen: open-loop small-signal analysis of any supported PSS/E case (RAW + DYR), as
// npcc_eigen does for the NPCC case (docs/evaluation.md#damping, docs/plant.md#programs).
//
//   gridshield_eigen --raw FILE --dyr FILE --out DIR [--low-inertia L]
// Linearises the DAE at the initial operating point and writes DIR/eig_base.csv (every
// eigenvalue: real, imag, freq_hz, damping_ratio, then the top participating states with their
// normalised factors) and a PNG of the complex plane (gnuplot); with --low-inertia L also
// DIR/eig_low_inertia.csv for the case with the largest share L of the machines at a tenth of
// their inertia (docs/plant.md#low-inertia). Without --raw and --dyr: the embedded NPCC case.
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "eigen_report.hpp"
#include "gridshield/npcc/case.hpp"
#include "gridshield/power/psse_dynamic_plant.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace {

std::unique_ptr<PsseDynamicPlant> make_plant(const std::string& raw, const std::string& dyr,
                                             const PsseDynamicPlantConfig& cfg) {
  if (raw.empty())
    return std::make_unique<PsseDynamicPlant>(
        npcc140_network(), npcc140_raw_case(),
        parse_dyr(npcc140_dyr_text(), "embedded:models/npcc140/npcc_full.dyr"), cfg);
  return std::make_unique<PsseDynamicPlant>(raw, dyr, cfg);
}

}  // namespace

int main(int argc, char** argv) {
  std::string raw, dyr, out = ".";
  double low = -1.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--help" || a == "-h") {
      std::cout << "usage: gridshield_eigen [--raw FILE --dyr FILE] [--out DIR] [--low-inertia L]\n"
                   "  writes DIR/eig_base.csv (+ .png), with --low-inertia also "
                   "eig_low_inertia.csv,\n"
                   "  for the open loop of the case (default: the embedded NPCC case)\n";
      return 0;
    } else if (a == "--raw" && has_value) {
      raw = argv[++i];
    } else if (a == "--dyr" && has_value) {
      dyr = argv[++i];
    } else if (a == "--out" && has_value) {
      out = argv[++i];
    } else if (a == "--low-inertia" && has_value) {
      low = std::atof(argv[++i]);
    } else {
      std::cerr << "unknown option or missing value: " << a << " (try --help)\n";
      return 2;
    }
  }
  if (raw.empty() != dyr.empty()) {
    std::cerr << "give both --raw and --dyr, or neither (the embedded NPCC case)\n";
    return 2;
  }
  try {
    std::filesystem::create_directories(out);
    const std::string name =
        raw.empty() ? std::string("NPCC 140-bus") : std::filesystem::path(raw).filename().string();
    PsseDynamicPlantConfig cfg;
    {
      const auto base = make_plant(raw, dyr, cfg);
      std::cout << "case " << name << ": " << base->n_bus() << " buses, " << base->n_unit()
                << " units, " << base->dae().n_states() << " states\n";
      examples::write_eigen_report(out, "eig_base", "base case", name, *base);
    }
    if (low >= 0.0) {
      cfg.low_inertia_level = low;
      const auto p = make_plant(raw, dyr, cfg);
      std::cout << "\nlow inertia " << low << ": " << p->low_inertia_units().size()
                << " units reduced; H_sys (all) " << p->inertia_before().h_sys_all_s << " -> "
                << p->inertia_after().h_sys_all_s << " s\n";
      examples::write_eigen_report(out, "eig_low_inertia", "low inertia", name, *p);
    }
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
  return 0;
}
