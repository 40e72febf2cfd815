// SPDX-License-Identifier: MIT
// Trajectory recording for the simulation programs (npcc_simulate, gridshield_simulate): every
// integration step of a PsseDynamicPlant into one preallocated table, written as CSV at a fixed
// output interval, summarised, and plotted with gnuplot where it is installed.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/psse_dynamic_plant.hpp"

namespace gridshield::examples {

/// @brief What a recorder keeps per step: unit speeds and f_coi always; rotor angles when asked;
/// the voltage magnitude of the listed buses (raw numbers).
struct TrajectoryColumns {
  bool rotor_angles = false;  ///< delta_<bus>_<id> columns (rad, network frame)
  std::vector<int> v_buses;   ///< v_<bus> columns (p.u.), in this order
};

/// @brief Every integration step of one run, one row per step, in a flat preallocated table
/// (recording does not allocate once reserve() has sized it, so timing the loop times the plant).
class TrajectoryRecorder {
 public:
  /// @throws ConfigError when a listed bus is not in the plant's network.
  TrajectoryRecorder(const power::PsseDynamicPlant& plant, TrajectoryColumns cols)
      : cols_(std::move(cols)) {
    const auto& net = plant.network();
    n_unit_ = plant.n_unit();
    for (int b : cols_.v_buses) {
      const Index i = net.bus_index(b);
      if (i < 0) throw ConfigError(net.source + ": no bus " + std::to_string(b));
      v_index_.push_back(i);
    }
    for (const auto& g : net.generators)
      unit_names_.push_back(std::to_string(g.bus_number) + "_" + g.id);
    width_ = 2 + n_unit_ * (cols_.rotor_angles ? 2 : 1) + static_cast<Index>(v_index_.size());
  }

  /// Room for `rows` steps.
  void reserve(std::size_t rows) { data_.reserve(rows * static_cast<std::size_t>(width_)); }

  /// Appends the plant's present state as one row.
  void record(const power::PsseDynamicPlant& plant) {
    data_.push_back(plant.time_s());
    const VecX& w = plant.unit_speed_pu();
    for (Index u = 0; u < n_unit_; ++u) data_.push_back(w[u]);
    if (cols_.rotor_angles) {
      const auto& sys = plant.dae();
      for (Index u = 0; u < n_unit_; ++u)  // every machine model keeps delta as its first state
        data_.push_back(sys.x()[sys.units()[static_cast<std::size_t>(u)].off]);
    }
    data_.push_back(plant.f_coi_hz());
    for (Index i : v_index_) data_.push_back(std::abs(plant.bus_voltages()[i]));
  }

  [[nodiscard]] std::size_t rows() const noexcept {
    return data_.size() / static_cast<std::size_t>(width_);
  }
  [[nodiscard]] double at(std::size_t row, Index col) const noexcept {
    return data_[row * static_cast<std::size_t>(width_) + static_cast<std::size_t>(col)];
  }
  [[nodiscard]] Index f_col() const noexcept { return 1 + n_unit_ * (cols_.rotor_angles ? 2 : 1); }
  [[nodiscard]] Index n_unit() const noexcept { return n_unit_; }

  /// @brief Writes the rows at every `dt_s` from 0 to `duration_s` (linear interpolation
  /// between integration steps) with the header t, omega_<bus>_<id>..., [delta_<bus>_<id>...,]
  /// f_coi_hz, v_<bus>...
  /// @throws LoadError when the file cannot be written.
  void write_csv(const std::string& path, double duration_s, double dt_s) const {
    std::ofstream f(path);
    if (!f) throw LoadError(path + ": cannot write");
    f << "t";
    for (const auto& n : unit_names_) f << ",omega_" << n;
    if (cols_.rotor_angles)
      for (const auto& n : unit_names_) f << ",delta_" << n;
    f << ",f_coi_hz";
    for (int b : cols_.v_buses) f << ",v_" << b;
    f << "\n";
    f.precision(10);
    std::size_t j = 0;
    const std::size_t n = rows();
    for (long k = 0; k <= std::lround(duration_s / dt_s); ++k) {
      const double t = dt_s * static_cast<double>(k);
      while (j + 1 < n && at(j + 1, 0) < t - 1e-12) ++j;
      if (j + 1 >= n) break;
      const double a = (t - at(j, 0)) / (at(j + 1, 0) - at(j, 0));
      f << t;
      for (Index c = 1; c < width_; ++c) f << "," << (1 - a) * at(j, c) + a * at(j + 1, c);
      f << "\n";
    }
    if (!f) throw LoadError(path + ": write failed");
  }

  /// @brief Prints f_coi's nadir (and when), peak and final value, the speed range and the
  /// lowest recorded bus voltage.
  void print_summary() const {
    double nadir = 1e9, t_nadir = 0, peak = -1e9, wmin = 1e9, wmax = -1e9, vmin = 1e9;
    const Index fc = f_col();
    for (std::size_t r = 0; r < rows(); ++r) {
      if (at(r, fc) < nadir) {
        nadir = at(r, fc);
        t_nadir = at(r, 0);
      }
      peak = std::max(peak, at(r, fc));
      for (Index u = 1; u <= n_unit_; ++u) {
        wmin = std::min(wmin, at(r, u));
        wmax = std::max(wmax, at(r, u));
      }
      for (Index c = fc + 1; c < width_; ++c) vmin = std::min(vmin, at(r, c));
    }
    std::printf("f_coi: nadir %.6f Hz at t = %.3f s, peak %.6f Hz, final %.6f Hz\n", nadir, t_nadir,
                peak, at(rows() - 1, fc));
    std::printf("unit speeds: min %.8f p.u., max %.8f p.u.; min recorded bus voltage %.5f p.u.\n",
                wmin, wmax, vmin);
  }

  /// @brief With gnuplot installed: `png` with every unit speed and f_coi over time from `csv`
  /// (written by write_csv). @return whether the plot was written.
  bool plot(const std::string& csv, const std::string& gp, const std::string& png,
            const std::string& title) const {
    if (std::system("command -v gnuplot > /dev/null 2>&1") != 0) return false;
    std::ofstream g(gp);
    g << "set terminal pngcairo size 1200,900\nset output '" << png << "'\n"
      << "set datafile separator ','\nset multiplot layout 2,1 title '" << title
      << "'\nset xlabel 't (s)'\nset ylabel 'speed (p.u.)'\nset key off\n"
      << "plot for [c=2:" << (1 + n_unit_) << "] '" << csv << "' every ::1 using 1:c with lines\n"
      << "set ylabel 'f_{coi} (Hz)'\nplot '" << csv << "' every ::1 using 1:" << (1 + f_col())
      << " with lines lw 2\nunset multiplot\n";
    g.close();
    return std::system(("gnuplot '" + gp + "'").c_str()) == 0;
  }

 private:
  TrajectoryColumns cols_;
  Index n_unit_ = 0, width_ = 0;
  std::vector<Index> v_index_;
  std::vector<std::string> unit_names_;
  std::vector<double> data_;
};

/// @brief Prints the plant's collapse report (docs/plant.md#collapse), or that there was none.
inline void print_collapse(const power::PsseDynamicPlant& plant) {
  if (plant.collapse().kind == power::dynamics::CollapseKind::none)
    std::cout << "collapse: none (no loss of synchronism, voltage or frequency collapse)\n";
  else
    std::cout << "collapse: " << plant.collapse_report() << "\n";
}

/// What run_recorded() measured.
struct RunStats {
  long steps = 0;          ///< integration steps asked for
  int failed = 0;          ///< 1 when a step did not converge (the run stopped there)
  int islanded_steps = 0;  ///< steps that ended with the network split
  double wall_s = 0.0;     ///< wall time of the loop (integration and recording)
  double cpu_s = 0.0;      ///< CPU time of the same loop
};

/// @brief Integrates `plant` for `duration_s` with advance_one_step(), recording the initial
/// state and every step into `rec`; times the loop. With `progress`, prints the simulated time
/// to stderr every simulated second.
inline RunStats run_recorded(power::PsseDynamicPlant& plant, TrajectoryRecorder& rec,
                             double duration_s, bool progress) {
  RunStats s;
  s.steps = std::lround(duration_s / plant.h_s());
  rec.reserve(static_cast<std::size_t>(s.steps) + 1);
  rec.record(plant);
  const long per_second = std::max(1L, std::lround(1.0 / plant.h_s()));
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  for (long k = 0; k < s.steps; ++k) {
    const StepStatus st = plant.advance_one_step();
    if (st == StepStatus::islanded) ++s.islanded_steps;
    if (st == StepStatus::not_converged) {
      s.failed = 1;
      break;
    }
    rec.record(plant);
    if (progress && (k + 1) % per_second == 0)
      std::cerr << "\r  t = " << plant.time_s() << " s / " << duration_s << " s" << std::flush;
  }
  s.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  s.cpu_s = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  if (progress) std::cerr << "\n";
  return s;
}

}  // namespace gridshield::examples
