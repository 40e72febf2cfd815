// SPDX-License-Identifier: MIT
// The dt_infer program (docs/dt.md#dt_infer) on the committed PyTorch goldens: its actions_pred
// matches the reference, and a window of the wrong shape is refused with a message naming the
// tensor.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "gridshield/io/safetensors.hpp"
#include "test_tmp.hpp"

// Whether the build made the example programs this test runs (a compile definition set by the
// build; undefined means yes). When it says yes, a missing program is a failure, not a pass.
#ifndef GRIDSHIELD_HAVE_EXAMPLES
#define GRIDSHIELD_HAVE_EXAMPLES 1
#endif

namespace {
const std::string kBin = std::string(GRIDSHIELD_BINARY_DIR) + "/bin/dt_infer";
const std::string kData = GRIDSHIELD_TEST_DATA_DIR "/dt/";

/// Runs a command, returns its exit status and (through `out`) its stderr+stdout.
int run(const std::string& cmd, std::string& out) {
  const std::string log = gridshield::testing::tmp_file("dt_infer_program.log");
  const int rc = std::system((cmd + " > " + log + " 2>&1").c_str());
  std::ifstream f(log);
  std::stringstream ss;
  ss << f.rdbuf();
  out = ss.str();
  return rc;
}
}  // namespace

#if GRIDSHIELD_HAVE_EXAMPLES
TEST_CASE("dt_infer reproduces the PyTorch reference actions and refuses a wrong window") {
  REQUIRE_MESSAGE(std::filesystem::exists(kBin),
                  kBin << " is missing: build the dt_infer target (this build has examples on)");
  for (const char* act : {"gelu_tanh", "gelu_erf"}) {
    CAPTURE(act);
    const std::string out_path =
        gridshield::testing::tmp_file(std::string("dt_infer_") + act + ".safetensors");
    std::string log;
    const int rc = run(kBin + " --model " + kData + "dt_" + act + "_model.safetensors --input " +
                           kData + "dt_" + act + "_window.safetensors --out " + out_path,
                       log);
    INFO(log);
    REQUIRE(rc == 0);
    const auto got = gridshield::io::SafetensorsFile::read(out_path);
    const auto want =
        gridshield::io::SafetensorsFile::read(kData + "dt_" + act + "_expected.safetensors");
    const auto g = got.to_vector<float>("actions_pred");
    const auto w = want.to_vector<float>("actions_pred");
    REQUIRE(g.size() == w.size());
    double worst = 0.0;
    for (std::size_t i = 0; i < g.size(); ++i)
      worst = std::max(
          worst, std::abs(double(g[i]) - double(w[i])) / std::max(1.0, std::abs(double(w[i]))));
    CHECK(worst <= 1e-5);
  }
  // The model file given as the window: none of the window's tensors, a clear error naming the
  // file and the missing tensor, exit != 0.
  std::string log;
  const int rc = run(kBin + " --model " + kData + "dt_gelu_tanh_model.safetensors --input " +
                         kData + "dt_gelu_tanh_model.safetensors --out /dev/null",
                     log);
  CHECK(rc != 0);
  CHECK(log.find("[gridshield.load_error]") != std::string::npos);
  CHECK(log.find("dt_gelu_tanh_model.safetensors: missing tensor '") != std::string::npos);
}
#else
TEST_CASE("dt_infer reproduces the PyTorch reference actions [not run: built without examples]" *
          doctest::skip()) {
  MESSAGE("GRIDSHIELD_HAVE_EXAMPLES=0: the dt_infer program was not built");
}
#endif
