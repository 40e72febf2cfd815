// SPDX-License-Identifier: MIT
// npcc_simulate: named disturbance scenarios on the NPCC 140-bus plant -> CSV (+ gnuplot PNG).
//
//   npcc_simulate --scenario line-trip [--h 0.008333] [--out DIR]
//       trips the first branch between buses 1 and 2 at t = 1 s, recloses it at t = 3 s, 10 s.
//   npcc_simulate --scenario load-step --bus 29 --mw 300 [--mvar 0] [--duration 20]
//       steps the load of a bus at t = 1 s, 20 s long.
// Options: --physical (physical-inertia equivalents), --low-inertia 0.30, --h step (s).
// Output: DIR/<scenario>.csv at 0.01 s (linear interpolation between integration steps):
// t, omega_<bus>_<id> for every unit (p.u.), f_coi_hz, v_<bus> for selected buses; and
// DIR/<scenario>.png when gnuplot is installed.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "gridshield/npcc/plant.hpp"
#include "trajectory_csv.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace {

void usage() {
  std::cout
      << "usage: npcc_simulate --scenario line-trip|load-step [options]\n"
         "  --bus B        load-step bus (raw number, default 29)\n"
         "  --mw P         load-step active power, MW (default 300)\n"
         "  --mvar Q       load-step reactive power, Mvar (default 0)\n"
         "  --duration T   simulated time, s (default 10 line-trip, 20 load-step)\n"
         "  --h H          integration step, s, in [1/120, 1/30] dividing 0.1 (default 1/120)\n"
         "  --physical     physical-inertia variant (docs/npcc-data.md#physical-variant)\n"
         "  --low-inertia L  low-inertia level 0, 0.15, 0.30 or 0.50 (docs/plant.md#low-inertia)\n"
         "  --out DIR      output folder (default .)\n";
}

}  // namespace

int main(int argc, char** argv) {
  std::string scenario, out_dir = ".";
  int bus_number = 29;
  double p_mw = 300.0, q_mvar = 0.0, duration = -1.0;
  Npcc140PlantConfig cfg;
  cfg.h_s = 1.0 / 120.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "missing value after " << a << "\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      usage();
      return 0;
    } else if (a == "--scenario")
      scenario = next();
    else if (a == "--bus")
      bus_number = std::stoi(next());
    else if (a == "--mw")
      p_mw = std::stod(next());
    else if (a == "--mvar")
      q_mvar = std::stod(next());
    else if (a == "--duration")
      duration = std::stod(next());
    else if (a == "--h")
      cfg.h_s = std::stod(next());
    else if (a == "--physical")
      cfg.physical_equivalents = true;
    else if (a == "--low-inertia")
      cfg.low_inertia_level = std::stod(next());
    else if (a == "--out")
      out_dir = next();
    else {
      std::cerr << "unknown option " << a << "\n";
      usage();
      return 2;
    }
  }
  if (scenario != "line-trip" && scenario != "load-step") {
    std::cerr << "choose --scenario line-trip or --scenario load-step\n";
    usage();
    return 2;
  }
  if (duration < 0) duration = scenario == "line-trip" ? 10.0 : 20.0;
  try {
    const auto t0 = std::chrono::steady_clock::now();
    Npcc140Plant plant(cfg);
    const auto& net = plant.network();
    std::vector<int> vbuses;
    if (scenario == "line-trip") {
      const Index br = net.find_branch(1, 2);
      if (br < 0) throw ConfigError("no branch between buses 1 and 2");
      plant.schedule({1.0, dynamics::EventKind::branch_trip, br});
      plant.schedule({3.0, dynamics::EventKind::branch_close, br});
      std::cout << "scenario line-trip: branch " << br << " (" << net.branches[br].from_number
                << "-" << net.branches[br].to_number << " ckt '" << net.branches[br].ckt
                << "') trips at 1 s, recloses at 3 s\n";
      vbuses = {1, 2};
    } else {
      const Index b = net.bus_index(bus_number);
      if (b < 0) throw ConfigError("no bus " + std::to_string(bus_number));
      plant.schedule({1.0, dynamics::EventKind::load_step, b, p_mw, q_mvar});
      std::cout << "scenario load-step: +" << p_mw << " MW, +" << q_mvar << " Mvar at bus "
                << bus_number << " at 1 s\n";
      vbuses = {bus_number};
    }
    for (int extra : {21, 29, 37, 78})
      if (std::find(vbuses.begin(), vbuses.end(), extra) == vbuses.end()) vbuses.push_back(extra);
    std::cout << "variant: "
              << (cfg.physical_equivalents ? "physical equivalents" : "data (DYR) inertia")
              << ", low inertia " << cfg.low_inertia_level << ", h = " << cfg.h_s << " s\n";
    // record every integration step
    examples::TrajectoryColumns cols;
    cols.v_buses = vbuses;
    examples::TrajectoryRecorder rec(plant, cols);
    const examples::RunStats run = examples::run_recorded(plant, rec, duration, true);
    // CSV at 0.01 s
    std::filesystem::create_directories(out_dir);
    const std::string csv = out_dir + "/" + scenario + ".csv";
    rec.write_csv(csv, duration, 0.01);
    const double total =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << "steps " << run.steps << ", Newton iterations " << plant.solver_stats().iterations
              << ", Jacobian refreshes " << plant.solver_stats().refreshes << ", failures "
              << run.failed << ", islanded steps " << run.islanded_steps << "\n";
    rec.print_summary();
    examples::print_collapse(plant);
    std::printf(
        "integration: wall %.3f s, CPU %.3f s for %.1f s simulated (%.0fx real time by "
        "wall, %.0fx by CPU); total %.3f s\n",
        run.wall_s, run.cpu_s, duration, duration / run.wall_s, duration / run.cpu_s, total);
    std::cout << "wrote " << csv << "\n";
    if (rec.plot(csv, out_dir + "/" + scenario + ".gp", out_dir + "/" + scenario + ".png",
                 "NPCC 140-bus: " + scenario))
      std::cout << "wrote " << out_dir << "/" << scenario << ".png\n";
    return run.failed ? 1 : 0;
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
}
