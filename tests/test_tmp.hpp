// SPDX-License-Identifier: MIT
// Scratch files for tests: one directory per test process, so parallel or repeated runs never
// share a file name. Made on first use, removed with its contents when the process exits.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <random>
#include <stdexcept>
#include <string>
#include <system_error>

#include <unistd.h>

namespace gridshield::testing {

namespace detail {
/// Owns the process's scratch directory and removes it at exit.
class TmpDir {
 public:
  TmpDir() {
    const std::filesystem::path base = std::filesystem::temp_directory_path();
    std::random_device rd;
    const auto ticks =
        static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
    for (int attempt = 0; attempt < 100; ++attempt) {
      const std::uint64_t salt = (static_cast<std::uint64_t>(rd()) << 32) ^ rd() ^ ticks;
      const std::filesystem::path p = base / ("gridshield-test-" + std::to_string(::getpid()) +
                                              "-" + std::to_string(salt % 1000000007ULL));
      std::error_code ec;
      if (std::filesystem::create_directory(p, ec)) {
        path_ = p;
        return;
      }
    }
    throw std::runtime_error("gridshield tests: cannot create a scratch directory under " +
                             base.string());
  }
  ~TmpDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TmpDir(const TmpDir&) = delete;
  TmpDir& operator=(const TmpDir&) = delete;
  [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }

 private:
  std::filesystem::path path_;
};
}  // namespace detail

/// @brief This process's scratch directory (unique: pid and a random salt in its name).
inline const std::filesystem::path& tmp_dir() {
  static const detail::TmpDir dir;
  return dir.path();
}

/// @brief `tmp_dir() / name` as a string; `name` should still say which test uses it.
inline std::string tmp_file(const std::string& name) {
  return (tmp_dir() / name).string();
}

/// @brief A fresh, empty subdirectory of `tmp_dir()` named `stem-<n>` (n counts calls).
inline std::filesystem::path fresh_tmp_subdir(const std::string& stem) {
  static std::atomic<int> counter{0};
  const std::filesystem::path p = tmp_dir() / (stem + "-" + std::to_string(counter++));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

}  // namespace gridshield::testing
