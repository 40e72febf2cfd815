// SPDX-License-Identifier: MIT
// The one doctest main shared by every test executable.
//
// The paths the tests use (GRIDSHIELD_SOURCE_DIR, GRIDSHIELD_BINARY_DIR, GRIDSHIELD_MODELS_DIR,
// GRIDSHIELD_TEST_DATA_DIR) are relative to the folder of the test executables
// (tests/CMakeLists.txt), so no compile line names the checkout's location and a compiler cache
// filled by one clone serves another. The executable therefore starts in its own folder,
// wherever it is run from.
#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

#include <cstdio>
#include <filesystem>
#include <system_error>

int main(int argc, char** argv) {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) std::filesystem::current_path(exe.parent_path(), ec);
  if (ec) {
    std::fprintf(stderr, "test main: cannot change to the executable's folder: %s\n",
                 ec.message().c_str());
    return 2;
  }
  doctest::Context context(argc, argv);
  return context.run();
}
