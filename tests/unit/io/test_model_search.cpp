// SPDX-License-Identifier: MIT
// io::find_models: the places searched, their order, $GRIDSHIELD_MODELS, and the error that
// lists every place when the models are nowhere.
#include <doctest/doctest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "gridshield/io/model_search.hpp"
#include "test_tmp.hpp"

namespace {
namespace io = gridshield::io;
namespace fs = std::filesystem;
using gridshield::LoadError;

const std::string kModel = "dt/delta/model.safetensors";

/// A fresh, empty folder (absolute, so links made in it resolve from anywhere).
fs::path fresh(const std::string& name) {
  return fs::absolute(gridshield::testing::fresh_tmp_subdir("test_model_search_" + name));
}

/// `p` with links resolved, as find_models returns it.
fs::path real(const fs::path& p) {
  return fs::canonical(p);
}

/// A models folder at `dir` holding a (dummy) dt/delta/model.safetensors.
void make_models(const fs::path& dir) {
  fs::create_directories(dir / "dt" / "delta");
  std::ofstream(dir / kModel) << "x";
}
}  // namespace

TEST_CASE("find_models: the environment variable when nothing is beside the program") {
  const fs::path root = fresh("env");
  make_models(root / "elsewhere");
  io::ModelSearch s{root / "prefix" / "bin", root / "no_prefix", (root / "elsewhere").string()};
  CHECK(io::find_models(s, kModel) == real(root / "elsewhere" / kModel));
  CHECK(io::find_models(s) == real(root / "elsewhere"));
}

TEST_CASE("find_models: beside the program first (bin/, bin/paper/, exe_dir/models), then prefix") {
  const fs::path root = fresh("order");
  make_models(root / "env_models");
  make_models(root / "inst" / "share" / "gridshield" / "models");
  io::ModelSearch s{root / "pfx" / "bin" / "paper", root / "inst", (root / "env_models").string()};
  // Nothing beside the program: the install prefix comes before the environment variable.
  CHECK(io::find_models(s, kModel) ==
        real(root / "inst" / "share" / "gridshield" / "models" / kModel));
  // <exe_dir>/models
  make_models(root / "pfx" / "bin" / "paper" / "models");
  CHECK(io::find_models(s, kModel) == real(root / "pfx" / "bin" / "paper" / "models" / kModel));
  // <exe_dir>/../../share/gridshield/models (a program in bin/paper/)
  make_models(root / "pfx" / "share" / "gridshield" / "models");
  CHECK(io::find_models(s, kModel) ==
        real(root / "pfx" / "share" / "gridshield" / "models" / kModel));
  // <exe_dir>/../share/gridshield/models (a program in bin/)
  s.exe_dir = root / "pfx" / "bin";
  CHECK(io::find_models(s, kModel) ==
        real(root / "pfx" / "share" / "gridshield" / "models" / kModel));
  // A folder that exists without the file asked for is passed over.
  fs::create_directories(root / "pfx2" / "share" / "gridshield" / "models");
  s.exe_dir = root / "pfx2" / "bin";
  CHECK(io::find_models(s) == real(root / "pfx2" / "share" / "gridshield" / "models"));
  CHECK(io::find_models(s, kModel) ==
        real(root / "inst" / "share" / "gridshield" / "models" / kModel));
}

TEST_CASE("find_models: a build tree's share/gridshield/models link resolves to its target") {
  const fs::path root = fresh("link");
  make_models(root / "source" / "models");
  fs::create_directories(root / "build" / "share" / "gridshield");
  fs::create_directory_symlink(root / "source" / "models",
                               root / "build" / "share" / "gridshield" / "models");
  const io::ModelSearch s{root / "build" / "bin" / "paper", {}, ""};
  CHECK(io::find_models(s, kModel) == real(root / "source" / "models" / kModel));
}

TEST_CASE("find_models: missing everywhere names every place looked in") {
  const fs::path root = fresh("missing");
  const io::ModelSearch s{root / "bin", root / "usr", ""};
  const std::string share = "/share/gridshield/models";
  const std::string r = root.string();
  CHECK_THROWS_WITH_AS(
      io::find_models(s, kModel),
      ("[gridshield.load_error] no shipped models folder holding dt/delta/model.safetensors "
       "found; looked in:\n  " +
       r + share + "\n  " + fs::path(r).parent_path().string() + share + "\n  " + r +
       "/bin/models\n  " + r + "/usr" + share +
       "\n  $GRIDSHIELD_MODELS (not set)\nset GRIDSHIELD_MODELS to the models folder (the "
       "repository's models/ or <prefix>/share/gridshield/models)")
          .c_str(),
      LoadError);
  // With the variable set (to a folder without the models) it is listed as a place.
  const io::ModelSearch e{{}, {}, r + "/nowhere"};
  CHECK_THROWS_WITH_AS(
      io::find_models(e),
      ("[gridshield.load_error] no shipped models folder found; looked in:\n  " + r +
       "/nowhere\nset GRIDSHIELD_MODELS to the models folder (the repository's "
       "models/ or <prefix>/share/gridshield/models)")
          .c_str(),
      LoadError);
}

TEST_CASE("default_model_search: the program's own folder and $GRIDSHIELD_MODELS") {
  const fs::path root = fresh("default");
  ::setenv("GRIDSHIELD_MODELS", (root / "m").string().c_str(), 1);
  const io::ModelSearch s = io::default_model_search();
  ::unsetenv("GRIDSHIELD_MODELS");
  CHECK(s.env_models == (root / "m").string());
  // exe_dir is the folder that holds this very program.
  REQUIRE_FALSE(s.exe_dir.empty());
  CHECK(s.exe_dir.is_absolute());
  bool holds_self = false;
  for (const auto& e : fs::directory_iterator(s.exe_dir))
    holds_self = holds_self || fs::equivalent(e.path(), "/proc/self/exe");
  CHECK(holds_self);
  CHECK(io::default_model_search().env_models.empty());
}
