// SPDX-License-Identifier: MIT
// Shared by every paper program: the protocol subset a reduced run evaluates, the gnuplot
// runner, the named non-zero entries of a per-reason count, where the shipped models are (and
// eval::load_average, printed beside timings).
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "gridshield/core/status.hpp"
#include "gridshield/eval/host.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/io/model_search.hpp"
#include "gridshield/power/network.hpp"

namespace paper {

/// @brief Episodes of the protocol of docs/evaluation.md#protocol for `net`: n = 1 gives
/// random-00; n in [2, 22] the first n - 2 random episodes and both stress episodes (tie trip,
/// extreme step); 22 = all.
inline std::vector<gridshield::eval::EpisodeSpec> protocol_subset(
    const gridshield::power::Network& net, int n,
    std::uint64_t seed = gridshield::eval::ProtocolConfig{}.seed) {
  gridshield::eval::ProtocolConfig cfg;
  cfg.seed = seed;
  const auto all = gridshield::eval::make_protocol(net, cfg);
  if (n <= 1) return {all[0]};
  std::vector<gridshield::eval::EpisodeSpec> eps;
  for (int e = 0; e < n - 2 && e < 20; ++e) eps.push_back(all[static_cast<std::size_t>(e)]);
  eps.push_back(all[20]);
  eps.push_back(all[21]);
  return eps;
}

/// @brief The DT checkpoint to use: `given`, else the shipped model of `variant` (models/dt/
/// VARIANT/model.safetensors, io::find_models; "delta" the paper formulation, "residual" the
/// compact area-residual DT).
/// @throws LoadError listing the places looked in, when `given` is empty and none is found.
inline std::string dt_model_path(const std::string& given, const std::string& variant = "delta") {
  return given.empty()
             ? gridshield::io::find_models("dt/" + variant + "/model.safetensors").string()
             : given;
}

/// @brief The shipped models folder: `given`, else the one io::find_models finds.
/// @throws LoadError listing the places looked in, when `given` is empty and none is found.
inline std::string models_dir(const std::string& given) {
  return given.empty() ? gridshield::io::find_models("dt").parent_path().string() : given;
}

using gridshield::eval::load_average;  // printed beside timings

/// @brief Writes `script` to DIR/STEM.gp and runs gnuplot on it (the script is expected to set
/// its output to DIR/STEM.png). Never fails the program: a missing gnuplot or a failed plot is
/// reported on stderr and returns false.
inline bool gnuplot(const std::string& dir, const std::string& stem, const std::string& script) {
  const std::string gp = dir + "/" + stem + ".gp";
  {
    std::ofstream f(gp);
    f << script;
    if (!f) {
      std::fprintf(stderr, "note: cannot write %s; no plot\n", gp.c_str());
      return false;
    }
  }
  if (std::system("command -v gnuplot > /dev/null 2>&1") != 0) {
    std::fprintf(stderr, "note: gnuplot not found; %s not plotted (script kept)\n", gp.c_str());
    return false;
  }
  if (std::system(("gnuplot '" + gp + "' 2> '" + dir + "/" + stem + ".gp.log'").c_str()) != 0) {
    std::fprintf(stderr, "note: gnuplot failed on %s (see %s.gp.log)\n", gp.c_str(), stem.c_str());
    return false;
  }
  std::fprintf(stderr, "wrote %s/%s.png\n", dir.c_str(), stem.c_str());
  return true;
}

/// @brief The reasons whose count is non-zero, in Reason order, with their names (the
/// per-reason tables of results_table and ablations).
inline std::vector<std::pair<std::string, std::uint64_t>> nonzero_reasons(
    const std::array<std::uint64_t, gridshield::kReasonCount>& counts) {
  std::vector<std::pair<std::string, std::uint64_t>> out;
  for (std::size_t r = 0; r < gridshield::kReasonCount; ++r)
    if (counts[r] != 0)
      out.emplace_back(std::string(gridshield::to_string(static_cast<gridshield::Reason>(r))),
                       counts[r]);
  return out;
}

}  // namespace paper
