// SPDX-License-Identifier: MIT
// Files the library writes, read back by readers it did not write: an HDF5 dataset through
// h5py, and safetensors files (a DT weights file and a mixed-dtype file) through a
// numpy + json reader of the format (tests/python/). Skipped, with a message, where no Python
// with the module is found (set GRIDSHIELD_PYTHON to choose the interpreter).
#include <doctest/doctest.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gridshield/data/generator.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/io/safetensors.hpp"
#ifdef GRIDSHIELD_HAVE_HDF5
#include "gridshield/io/hdf5_dataset_writer.hpp"
#endif

#include "test_tmp.hpp"

using namespace gridshield;

namespace {

/// A Python that can import `modules` ("numpy", "numpy, h5py"), or "" when none can.
std::string independent_reader_python(const std::string& modules) {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("GRIDSHIELD_PYTHON"); env != nullptr && *env != '\0')
    candidates.emplace_back(env);
  candidates.emplace_back("python3");
  candidates.emplace_back("/usr/bin/python3");
  for (const auto& py : candidates) {
    const std::string cmd = py + " -c \"import " + modules + "\" > /dev/null 2>&1";
    if (std::system(cmd.c_str()) == 0) return py;
  }
  return {};
}

/// Runs `script` (under tests/python/) with `args`; returns the exit status, output in `log`.
int run_independent_reader(const std::string& py, const std::string& script,
                           const std::string& args, std::string& log) {
  const std::string out = testing::tmp_file(script + ".log");
  const std::string cmd = py + " " + std::string(GRIDSHIELD_SOURCE_DIR) + "/tests/python/" +
                          script + " " + args + " > " + out + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream f(out);
  std::stringstream ss;
  ss << f.rdbuf();
  log = ss.str();
  return rc;
}

void independent_reader_write_json(const std::string& path, const nlohmann::json& j) {
  std::ofstream(path) << j.dump();
}

/// Flat values of `bytes` as JSON numbers, read as `dt`.
nlohmann::json independent_reader_values(io::DType dt, std::span<const std::byte> bytes) {
  nlohmann::json v = nlohmann::json::array();
  auto each = [&]<class T>(T) {
    const std::size_t n = bytes.size() / sizeof(T);
    for (std::size_t i = 0; i < n; ++i) {
      T x;
      std::memcpy(&x, bytes.data() + i * sizeof(T), sizeof(T));
      v.push_back(x);
    }
  };
  switch (dt) {
    case io::DType::F32:
      each(float{});
      break;
    case io::DType::F64:
      each(double{});
      break;
    case io::DType::I32:
      each(std::int32_t{});
      break;
    case io::DType::I64:
      each(std::int64_t{});
      break;
    case io::DType::U8:
      each(std::uint8_t{});
      break;
    case io::DType::U64:
      each(std::uint64_t{});
      break;
    default:
      FAIL("dtype not used by this test");
  }
  return v;
}

/// Three episodes of lengths 3, 2, 4 (S = 3, A = 2), every value distinct and closed-form.
data::Dataset independent_reader_dataset() {
  data::Dataset d;
  d.steps = 9;
  d.state_dim = 3;
  d.act_dim = 2;
  const int lengths[] = {3, 2, 4};
  for (int e = 0, row = 0; e < 3; ++e) {
    data::EpisodeParams p;
    p.index = e;
    p.seed = 100u + static_cast<std::uint64_t>(e);
    p.ou_seed = 0xF000000000000000ull + static_cast<std::uint64_t>(e);  // above 2^63
    p.begin = row;
    p.steps = 5;
    p.steps_done = lengths[e];
    p.terminal = e == 1;
    p.physical_equivalents = e == 1;
    p.load_scale = 1.0 + 0.125 * e;
    p.h_sys_target_s = 3.0 + e;
    p.h_sys_base_s = 27.875;
    p.inertia_scale = p.h_sys_target_s / p.h_sys_base_s;
    p.damping_scale = 0.5 + e;
    p.kp = 0.5;
    p.ki = 0.1 * (e + 1);
    p.kd = 0.05;
    p.events.resize(static_cast<std::size_t>(e));
    p.ramps.resize(static_cast<std::size_t>(2 - e));
    p.behaviour = static_cast<data::BehaviourKind>(2 * e);
    p.exploration_noise = e != 1;
    p.certify_tries = e;
    p.agc_kp = 0.25 * e;
    p.agc_ki = 0.5 + e;
    p.agc_filter_s = 0.125 + e;
    p.episode_return = -1.5 * e;
    p.ace_integral_mw_s = 1000.0 + e;
    p.ace_beta_integral_mw_s = 2000.0 + e;
    d.episodes.push_back(p);
    d.episode_split.push_back(static_cast<std::uint8_t>(e));
    for (int t = 0; t < lengths[e]; ++t, ++row) {
      for (int j = 0; j < 3; ++j) d.observations.push_back(100.0f * row + j + 0.25f);
      for (int j = 0; j < 2; ++j) d.actions.push_back(-10.0f * row - j - 0.5f);
      for (int j = 0; j < 2; ++j) d.reference_actions.push_back(1000.0f + 10.0f * row + j + 0.125f);
      d.rewards.push_back(-0.125f * static_cast<float>(row));
      const bool last = t + 1 == lengths[e];
      d.terminals.push_back(last && p.terminal ? 1 : 0);
      d.timeouts.push_back(last && !p.terminal ? 1 : 0);
      d.episode_id.push_back(e);
      d.step_in_episode.push_back(t);
      d.split.push_back(static_cast<std::uint8_t>(e));
      d.physical.push_back(e == 1 ? 1 : 0);
      d.f_coi_hz.push_back(60.0f - 0.001f * static_cast<float>(row));
      d.reward_freq.push_back(-0.01f * static_cast<float>(row));
      d.reward_ace.push_back(-0.02f * static_cast<float>(row));
      d.reward_cost.push_back(-0.03f * static_cast<float>(row));
      d.reward_psi.push_back(-0.04f * static_cast<float>(row));
    }
  }
  return d;
}

}  // namespace

#ifdef GRIDSHIELD_HAVE_HDF5
TEST_CASE("io::write_dataset_hdf5: h5py reads the datasets, shapes, dtypes and attributes") {
  const std::string py = independent_reader_python("numpy, h5py");
  if (py.empty()) {
    MESSAGE("SKIPPED: no python3 with numpy and h5py (set GRIDSHIELD_PYTHON): not run");
    return;
  }
  const data::Dataset d = independent_reader_dataset();
  const data::EpisodeColumns cols = data::episode_columns(d);
  nlohmann::json expect;
  expect["datasets"] = nlohmann::json::object();
  const auto views = data::array_views(d, cols);
  for (const auto& a : views) {
    const bool is_bool =
        a.name == "terminals" || a.name == "timeouts" || a.name == "episodes/terminal";
    expect["datasets"][a.name] = {{"dtype", is_bool ? "BOOL" : std::string(io::to_string(a.dtype))},
                                  {"shape", a.shape},
                                  {"values", independent_reader_values(a.dtype, a.bytes)}};
  }
  // Spot checks of the expectation itself against the closed form above.
  CHECK(expect["datasets"]["observations"]["shape"] == nlohmann::json::array({9, 3}));
  CHECK(expect["datasets"]["observations"]["values"][3 * 4 + 2].get<double>() == 402.25);
  CHECK(expect["datasets"]["episodes/length"]["values"] == nlohmann::json::array({3, 2, 4}));
  CHECK(expect["datasets"]["infos/reference_action"]["shape"] == nlohmann::json::array({9, 2}));
  CHECK(expect["datasets"]["infos/reference_action"]["values"][2 * 5 + 1].get<double>() ==
        1051.125);
  CHECK(expect["datasets"]["episodes/behaviour"]["values"] == nlohmann::json::array({0, 2, 4}));
  CHECK(expect["datasets"]["infos/physical_equivalents"]["values"] ==
        nlohmann::json::array({0, 0, 0, 1, 1, 0, 0, 0, 0}));
  CHECK(expect["datasets"]["episodes/physical_equivalents"]["values"] ==
        nlohmann::json::array({0, 1, 0}));
  const std::map<std::string, std::string> attrs = {
      {"seed", "42"}, {"git_commit", "independent-reader-test"}, {"note", "π ≈ 3.14159"}};
  expect["attributes"] = attrs;
  for (int gz : {0, 4}) {
    CAPTURE(gz);
    const std::string h5 = testing::tmp_file("independent_" + std::to_string(gz) + ".h5");
    const std::string js = testing::tmp_file("independent_h5_expect.json");
    io::write_dataset_hdf5(d, h5, attrs, gz);
    independent_reader_write_json(js, expect);
    std::string log;
    const int rc = run_independent_reader(py, "check_h5_dataset.py", h5 + " " + js, log);
    INFO(log);
    CHECK(rc == 0);
    CHECK(log.find(std::to_string(views.size()) + " datasets and 3 attributes agree") !=
          std::string::npos);
    CHECK(log.find("infos/reference_action (9, 2) float32 beside actions") != std::string::npos);
  }
}
#else
TEST_CASE("io::write_dataset_hdf5: h5py reads it [not run: built without HDF5]" * doctest::skip()) {
  MESSAGE("built without HDF5 (GRIDSHIELD_HAVE_HDF5 undefined): nothing to test");
}
#endif

TEST_CASE("dt::Weights::save and io::SafetensorsWriter: an independent numpy reader agrees") {
  const std::string py = independent_reader_python("numpy, json");
  if (py.empty()) {
    MESSAGE("SKIPPED: no python3 with numpy (set GRIDSHIELD_PYTHON): not run");
    return;
  }
  SUBCASE("a DT weights file") {
    dt::Config cfg;
    cfg.state_dim = 5;
    cfg.act_dim = 3;
    cfg.n_layer = 1;
    cfg.n_head = 2;
    cfg.d_model = 8;
    cfg.context = 4;
    cfg.max_timestep = 16;
    dt::Weights w = dt::Weights::random(cfg, 11);
    Eigen::VectorXf mean(5), stdev(5), scale(3);
    mean << 1.5f, -2.0f, 0.0f, 60.0f, 1e-3f;
    stdev << 1.0f, 2.0f, 0.5f, 0.01f, 3.0f;
    scale << 300.0f, 150.0f, 0.25f;
    w.set_normalisation(mean, stdev, scale);
    nlohmann::json expect;
    expect["tensors"] = nlohmann::json::object();
    const auto params = w.params();
    for (const auto& e : w.layout().entries) {
      nlohmann::json v = nlohmann::json::array();
      for (std::size_t i = 0; i < e.size(); ++i) v.push_back(params[e.offset + i]);
      expect["tensors"][e.name] = {{"dtype", "F32"}, {"shape", e.shape}, {"values", v}};
    }
    auto vec = [](const Eigen::VectorXf& x) {
      return nlohmann::json{{"dtype", "F32"},
                            {"shape", nlohmann::json::array({x.size()})},
                            {"values", std::vector<float>(x.data(), x.data() + x.size())}};
    };
    // The normalisation tensors under their documented names.
    expect["tensors"]["norm.state_mean"] = vec(mean);
    expect["tensors"]["norm.state_std"] = vec(stdev);
    expect["tensors"]["norm.action_scale"] = vec(scale);
    expect["metadata"] = {{"config", cfg.to_json()}, {"note", "independent reader"}};
    const std::string st = testing::tmp_file("independent_weights.safetensors");
    const std::string js = testing::tmp_file("independent_weights_expect.json");
    w.save(st, {{"note", "independent reader"}});
    independent_reader_write_json(js, expect);
    std::string log;
    const int rc = run_independent_reader(py, "check_safetensors.py", st + " " + js, log);
    INFO(log);
    CHECK(rc == 0);
    CHECK(log.find(std::to_string(w.layout().entries.size() + 3) +
                   " tensors, 2 metadata keys agree") != std::string::npos);
  }
  SUBCASE("mixed dtypes, an empty tensor and a scalar") {
    const std::vector<double> f64 = {1e-300, -2.5, 3.0e300, 0.1};
    const std::vector<float> f32 = {1.5f, -0.0f, 3.25f, 7.0f, 8.0f, 9.0f};
    const std::vector<std::int64_t> i64 = {-7, 1LL << 40, 3};
    const std::vector<std::int32_t> i32 = {-2147483647 - 1, 2147483647};
    const std::vector<std::uint8_t> u8 = {0, 1, 255};
    const std::vector<float> none;
    const std::vector<float> scalar = {42.0f};
    io::SafetensorsWriter wr;
    wr.add<double>("b.f64", {2, 2}, f64);
    wr.add<float>("a.f32", {2, 1, 3}, f32);
    wr.add<std::int64_t>("c.i64", {3}, i64);
    wr.add<std::int32_t>("d.i32", {2}, i32);
    wr.add<std::uint8_t>("e.u8", {3}, u8);
    wr.add<float>("f.empty", {0, 4}, none);
    wr.add<float>("g.scalar", {}, scalar);
    wr.set_metadata("seed", "42");
    nlohmann::json expect;
    expect["tensors"] = {
        {"b.f64", {{"dtype", "F64"}, {"shape", nlohmann::json::array({2, 2})}, {"values", f64}}},
        {"a.f32", {{"dtype", "F32"}, {"shape", nlohmann::json::array({2, 1, 3})}, {"values", f32}}},
        {"c.i64", {{"dtype", "I64"}, {"shape", nlohmann::json::array({3})}, {"values", i64}}},
        {"d.i32", {{"dtype", "I32"}, {"shape", nlohmann::json::array({2})}, {"values", i32}}},
        {"e.u8", {{"dtype", "U8"}, {"shape", nlohmann::json::array({3})}, {"values", u8}}},
        {"f.empty",
         {{"dtype", "F32"},
          {"shape", nlohmann::json::array({0, 4})},
          {"values", nlohmann::json::array()}}},
        {"g.scalar", {{"dtype", "F32"}, {"shape", nlohmann::json::array()}, {"values", scalar}}}};
    expect["metadata"] = {{"seed", "42"}};
    const std::string st = testing::tmp_file("independent_mixed.safetensors");
    const std::string js = testing::tmp_file("independent_mixed_expect.json");
    wr.write(st);
    independent_reader_write_json(js, expect);
    std::string log;
    const int rc = run_independent_reader(py, "check_safetensors.py", st + " " + js, log);
    INFO(log);
    CHECK(rc == 0);
    CHECK(log.find("7 tensors, 1 metadata keys agree") != std::string::npos);
  }
}
