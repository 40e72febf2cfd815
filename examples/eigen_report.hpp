// SPDX-License-Identifier: MIT
// Open-loop eigenvalue report of a PsseDynamicPlant for the programs npcc_eigen and
// gridshield_eigen: every eigenvalue to CSV, the 0.1-2.5 Hz modes and any unstable eigenvalue
// printed with the states behind them, and a plot of the complex plane where gnuplot is installed.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "gridshield/core/error.hpp"
#include "gridshield/power/psse_dynamic_plant.hpp"
#include "gridshield/power/small_signal.hpp"

namespace gridshield::examples {

/// @brief Linearises `plant` at its present operating point (docs/evaluation.md#damping) and
/// writes `dir`/`stem`.csv (real, imag, freq_hz, damping_ratio, then the five most
/// participating states with their normalised factors) and, with gnuplot, `stem`.png titled
/// "`case_name` eigenvalues: `title`".
/// @throws LoadError when the CSV cannot be written.
inline void write_eigen_report(const std::string& dir, const std::string& stem,
                               const std::string& title, const std::string& case_name,
                               const power::PsseDynamicPlant& plant) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = power::analyse_small_signal(plant.dae(), plant.dae().x(), plant.dae().y(), 5);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "\n== " << title << ": " << r.modes.size() << " states, analysed in " << secs
            << " s; H_sys (all) " << plant.inertia_after().h_sys_all_s << " s, (GENROU) "
            << plant.inertia_after().h_sys_genrou_s << " s\n";
  const std::string csv = dir + "/" + stem + ".csv";
  std::ofstream f(csv);
  if (!f) throw LoadError(csv + ": cannot write");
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
  auto describe = [&](const power::Mode& m) {
    std::printf("  %10.5f %+10.5fj  f = %6.4f Hz  zeta = %7.4f  ", m.lambda.real(), m.lambda.imag(),
                m.freq_hz, m.damping_ratio);
    for (std::size_t k = 0; k < std::min<std::size_t>(3, m.participation.size()); ++k)
      std::printf("%s %.3f  ",
                  r.state_names[static_cast<std::size_t>(m.participation[k].first)].c_str(),
                  m.participation[k].second);
    std::printf("\n");
  };
  std::vector<std::size_t> sorted = r.band();
  std::cout << sorted.size()
            << " modes in 0.1-2.5 Hz (one of each conjugate pair), least damped first:\n";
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
      << "set datafile separator ','\nset title '" << case_name << " eigenvalues: " << title
      << "'\n"
      << "set xlabel 'Re (1/s)'\nset ylabel 'Im (rad/s)'\nset grid\nset xrange [-10:1]\n"
      << "set yrange [-20:20]\nset key off\n"
      << "plot '" << csv << "' every ::1 using 1:2 with points pt 2 ps 1.2, "
      << "for [z in '0.05 0.1'] (x<0 ? -x*sqrt(1-z**2)/z : 1/0) with lines dt 2 lc 'gray'\n";
    g.close();
    if (std::system(("gnuplot '" + gp + "'").c_str()) == 0) std::cout << "wrote " << png << "\n";
  }
}

}  // namespace gridshield::examples
