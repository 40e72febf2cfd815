// SPDX-License-Identifier: MIT
// Finds the shipped models folder (share/gridshield/models) of an installed, moved or
// build-tree program: beside the executable, in the install prefix, then in $GRIDSHIELD_MODELS.
//
// The places, in order (ModelSearch names them; default_model_search() fills them in):
//   1. <exe_dir>/../share/gridshield/models     a program in <prefix>/bin (or <build>/bin)
//   2. <exe_dir>/../../share/gridshield/models  a program one folder deeper (<prefix>/bin/paper)
//   3. <exe_dir>/models                          a folder shipped next to the program
//   4. <install_prefix>/share/gridshield/models  the prefix the program was built for
//                                                (GRIDSHIELD_INSTALL_PREFIX, when defined)
//   5. $GRIDSHIELD_MODELS                        the environment variable, when set
// The build tree holds a share/gridshield/models link to the source models/ (examples/
// CMakeLists.txt), so programs run from the build tree find it by rule 1 or 2.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "gridshield/core/error.hpp"

namespace gridshield::io {

/// @brief Where find_models() looks; an empty member is skipped.
struct ModelSearch {
  std::filesystem::path exe_dir;         ///< folder of the running program
  std::filesystem::path install_prefix;  ///< CMAKE_INSTALL_PREFIX the program was built for
  std::string env_models;                ///< value of GRIDSHIELD_MODELS
};

/// @brief Folder of the running program, from /proc/self/exe (Linux); empty where unknown.
inline std::filesystem::path executable_dir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec || exe.empty()) return {};
  return exe.parent_path();
}

/// @brief The search of this program: its own folder, the compile-time install prefix
/// (GRIDSHIELD_INSTALL_PREFIX) and $GRIDSHIELD_MODELS.
inline ModelSearch default_model_search() {
  ModelSearch s;
  s.exe_dir = executable_dir();
#ifdef GRIDSHIELD_INSTALL_PREFIX
  s.install_prefix = GRIDSHIELD_INSTALL_PREFIX;
#endif
  if (const char* e = std::getenv("GRIDSHIELD_MODELS")) s.env_models = e;
  return s;
}

/// @brief The candidate models folders of `s`, in search order.
inline std::vector<std::filesystem::path> model_search_paths(const ModelSearch& s) {
  std::vector<std::filesystem::path> p;
  const std::filesystem::path share = std::filesystem::path("share") / "gridshield" / "models";
  if (!s.exe_dir.empty()) {
    p.push_back((s.exe_dir / ".." / share).lexically_normal());
    p.push_back((s.exe_dir / ".." / ".." / share).lexically_normal());
    p.push_back((s.exe_dir / "models").lexically_normal());
  }
  if (!s.install_prefix.empty()) p.push_back((s.install_prefix / share).lexically_normal());
  if (!s.env_models.empty()) p.push_back(std::filesystem::path(s.env_models));
  return p;
}

/// @brief `<models>/<relative>` for the first models folder of `s` that holds `relative`
///        (`relative` empty: the first models folder that exists), links resolved (canonical).
/// @param[in] relative  a path inside the models folder, e.g. "dt/delta/model.safetensors"
/// @throws LoadError naming `relative` and every place looked in, in order.
inline std::filesystem::path find_models(const ModelSearch& s, const std::string& relative = {}) {
  std::string looked;
  for (const auto& dir : model_search_paths(s)) {
    std::error_code ec;
    const auto p = relative.empty() ? dir : dir / relative;
    if (relative.empty() ? std::filesystem::is_directory(p, ec) : std::filesystem::exists(p, ec)) {
      const auto real = std::filesystem::canonical(p, ec);  // a build tree's link: its target
      return ec ? p : real;
    }
    looked += "\n  " + dir.string();
  }
  if (s.env_models.empty()) looked += "\n  $GRIDSHIELD_MODELS (not set)";
  throw LoadError("no shipped models folder" +
                  (relative.empty() ? std::string() : " holding " + relative) +
                  " found; looked in:" + looked +
                  "\nset GRIDSHIELD_MODELS to the models folder (the repository's models/ or "
                  "<prefix>/share/gridshield/models)");
}

/// @brief find_models() with this program's default_model_search().
/// @throws LoadError naming every place looked in.
inline std::filesystem::path find_models(const std::string& relative = {}) {
  return find_models(default_model_search(), relative);
}

}  // namespace gridshield::io
