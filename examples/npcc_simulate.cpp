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
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "gridshield/power/npcc140_plant.hpp"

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
    const Index nu = Npcc140Plant::kUnits;
    std::vector<double> ts, fs;
    std::vector<VecX> ws, vs;
    auto record = [&]() {
      ts.push_back(plant.time_s());
      fs.push_back(plant.f_coi_hz());
      ws.push_back(plant.unit_speed_pu());
      VecX v(static_cast<Index>(vbuses.size()));
      for (std::size_t k = 0; k < vbuses.size(); ++k)
        v[static_cast<Index>(k)] = std::abs(plant.bus_voltages()[net.bus_index(vbuses[k])]);
      vs.push_back(v);
    };
    record();
    const long n_steps = std::lround(duration / cfg.h_s);
    const auto ts0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    int islanded = 0, failed = 0;
    for (long k = 0; k < n_steps; ++k) {
      const StepStatus st = plant.advance_one_step();
      if (st == StepStatus::islanded) ++islanded;
      if (st == StepStatus::not_converged) {
        ++failed;
        break;
      }
      record();
      if ((k + 1) % std::lround(1.0 / cfg.h_s) == 0)
        std::cerr << "\r  t = " << plant.time_s() << " s / " << duration << " s" << std::flush;
    }
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - ts0).count();
    const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    std::cerr << "\n";
    // CSV at 0.01 s
    std::filesystem::create_directories(out_dir);
    const std::string csv = out_dir + "/" + scenario + ".csv";
    std::ofstream f(csv);
    f << "t";
    for (const auto& g : net.generators) f << ",omega_" << g.bus_number << "_" << g.id;
    f << ",f_coi_hz";
    for (int b : vbuses) f << ",v_" << b;
    f << "\n";
    f.precision(10);
    std::size_t j = 0;
    double nadir = 1e9, t_nadir = 0, peak = -1e9, wmin = 1e9, wmax = -1e9, vmin = 1e9;
    for (long k = 0; k <= std::lround(duration / 0.01); ++k) {
      const double t = 0.01 * static_cast<double>(k);
      while (j + 1 < ts.size() && ts[j + 1] < t - 1e-12) ++j;
      if (j + 1 >= ts.size()) break;
      const double a = (t - ts[j]) / (ts[j + 1] - ts[j]);
      f << t;
      for (Index u = 0; u < nu; ++u) f << "," << (1 - a) * ws[j][u] + a * ws[j + 1][u];
      const double fc = (1 - a) * fs[j] + a * fs[j + 1];
      f << "," << fc;
      for (std::size_t b = 0; b < vbuses.size(); ++b) {
        const double vb =
            (1 - a) * vs[j][static_cast<Index>(b)] + a * vs[j + 1][static_cast<Index>(b)];
        f << "," << vb;
        vmin = std::min(vmin, vb);
      }
      f << "\n";
    }
    for (std::size_t k = 0; k < ts.size(); ++k) {
      if (fs[k] < nadir) {
        nadir = fs[k];
        t_nadir = ts[k];
      }
      peak = std::max(peak, fs[k]);
      wmin = std::min(wmin, ws[k].minCoeff());
      wmax = std::max(wmax, ws[k].maxCoeff());
    }
    f.close();
    const double total =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << "steps " << n_steps << ", Newton iterations " << plant.solver_stats().iterations
              << ", Jacobian refreshes " << plant.solver_stats().refreshes << ", failures "
              << failed << ", islanded steps " << islanded << "\n";
    std::printf("f_coi: nadir %.6f Hz at t = %.3f s, peak %.6f Hz, final %.6f Hz\n", nadir, t_nadir,
                peak, fs.back());
    std::printf("unit speeds: min %.8f p.u., max %.8f p.u.; min selected-bus voltage %.5f p.u.\n",
                wmin, wmax, vmin);
    std::printf(
        "integration: wall %.3f s, CPU %.3f s for %.1f s simulated (%.0fx real time by "
        "wall, %.0fx by CPU); total %.3f s\n",
        wall, cpu, duration, duration / wall, duration / cpu, total);
    std::cout << "wrote " << csv << "\n";
    // plot
    if (std::system("command -v gnuplot > /dev/null 2>&1") == 0) {
      const std::string gp = out_dir + "/" + scenario + ".gp";
      const std::string png = out_dir + "/" + scenario + ".png";
      std::ofstream g(gp);
      g << "set terminal pngcairo size 1200,900\nset output '" << png << "'\n"
        << "set datafile separator ','\nset multiplot layout 2,1 title 'NPCC 140-bus: " << scenario
        << "'\nset xlabel 't (s)'\nset ylabel 'speed (p.u.)'\nset key off\n"
        << "plot for [c=2:" << (1 + nu) << "] '" << csv << "' every ::1 using 1:c with lines\n"
        << "set ylabel 'f_{coi} (Hz)'\nplot '" << csv << "' every ::1 using 1:" << (2 + nu)
        << " with lines lw 2\nunset multiplot\n";
      g.close();
      if (std::system(("gnuplot '" + gp + "'").c_str()) == 0) std::cout << "wrote " << png << "\n";
    }
    return failed ? 1 : 0;
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
}
