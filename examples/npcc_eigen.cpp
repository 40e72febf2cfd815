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
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "gridshield/power/npcc140_plant.hpp"
#include "gridshield/power/small_signal.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace {

void write_case(const std::string& dir, const std::string& stem, const std::string& title,
                const Npcc140Plant& plant) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = analyse_small_signal(plant.dae(), plant.dae().x(), plant.dae().y(), 5);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "\n== " << title << ": " << r.modes.size() << " states, analysed in " << secs
            << " s; H_sys (all) " << plant.inertia_after().h_sys_all_s << " s, (GENROU) "
            << plant.inertia_after().h_sys_genrou_s << " s\n";
  const std::string csv = dir + "/" + stem + ".csv";
  std::ofstream f(csv);
  f << "real,imag,freq_hz,damping_ratio";
  for (int k = 1; k <= 5; ++k) f << ",state" << k << ",pf" << k;
  f << "\n";
  f.precision(10);
  for (const auto& m : r.modes) {
    f << m.lambda.real() << "," << m.lambda.imag() << "," << m.freq_hz << "," << m.damping_ratio;
    for (const auto& [s, p] : m.participation)
      f << "," << r.state_names[static_cast<std::size_t>(s)] << "," << p;
    f << "\n";
  }
  f.close();
  std::cout << "wrote " << csv << "\n";
  auto describe = [&](const Mode& m) {
    std::printf("  %10.5f %+10.5fj  f = %6.4f Hz  zeta = %7.4f  ", m.lambda.real(), m.lambda.imag(),
                m.freq_hz, m.damping_ratio);
    for (std::size_t k = 0; k < std::min<std::size_t>(3, m.participation.size()); ++k)
      std::printf("%s %.3f  ",
                  r.state_names[static_cast<std::size_t>(m.participation[k].first)].c_str(),
                  m.participation[k].second);
    std::printf("\n");
  };
  const auto band = r.band();
  std::cout << band.size()
            << " modes in 0.1-2.5 Hz (one of each conjugate pair), least damped first:\n";
  std::vector<std::size_t> sorted = band;
  std::sort(sorted.begin(), sorted.end(), [&](std::size_t a, std::size_t b) {
    return r.modes[a].damping_ratio < r.modes[b].damping_ratio;
  });
  for (std::size_t k : sorted) describe(r.modes[k]);
  const auto uns = r.unstable(1e-6);
  std::cout << uns.size() << " eigenvalues with real part > 1e-6 1/s\n";
  for (std::size_t k : uns) describe(r.modes[k]);
  std::size_t near_zero = 0;
  for (const auto& m : r.modes) near_zero += std::abs(m.lambda) < 1e-6 ? 1 : 0;
  std::cout << near_zero << " eigenvalues with |lambda| < 1e-6 (angle reference, frozen states)\n";
  if (std::system("command -v gnuplot > /dev/null 2>&1") == 0) {
    const std::string gp = dir + "/" + stem + ".gp", png = dir + "/" + stem + ".png";
    std::ofstream g(gp);
    g << "set terminal pngcairo size 1100,800\nset output '" << png << "'\n"
      << "set datafile separator ','\nset title 'NPCC 140-bus eigenvalues: " << title << "'\n"
      << "set xlabel 'Re (1/s)'\nset ylabel 'Im (rad/s)'\nset grid\nset xrange [-10:1]\n"
      << "set yrange [-20:20]\nset key off\n"
      << "plot '" << csv << "' every ::1 using 1:2 with points pt 2 ps 1.2, "
      << "for [z in '0.05 0.1'] (x<0 ? -x*sqrt(1-z**2)/z : 1/0) with lines dt 2 lc 'gray'\n";
    g.close();
    if (std::system(("gnuplot '" + gp + "'").c_str()) == 0) std::cout << "wrote " << png << "\n";
  }
}

}  // namespace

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
      write_case(out, "eig_base", "base case", base);
    }
    cfg.low_inertia_level = 0.30;
    Npcc140Plant low(cfg);
    std::cout << "\nlow inertia 30 %: " << low.low_inertia_units().size()
              << " units reduced; H_sys (all) " << low.inertia_before().h_sys_all_s << " -> "
              << low.inertia_after().h_sys_all_s << " s, (GENROU) "
              << low.inertia_before().h_sys_genrou_s << " -> " << low.inertia_after().h_sys_genrou_s
              << " s\n";
    write_case(out, "eig_low_inertia", "30 % low inertia", low);
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
  return 0;
}
