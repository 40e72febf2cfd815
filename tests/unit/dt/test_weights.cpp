// SPDX-License-Identifier: MIT
// dt::Config and dt::Weights: layout, config JSON, save/load round trip, load errors.
#include <doctest/doctest.h>

#include <string>

#include "gridshield/dt/forward.hpp"
#include "gridshield/dt/weights.hpp"

#include "test_tmp.hpp"

namespace {
namespace dt = gridshield::dt;
namespace io = gridshield::io;
using gridshield::ConfigError;
using gridshield::LoadError;

std::string tmp(const std::string& n) {
  return gridshield::testing::tmp_file("test_dtw_" + n);
}
std::string golden() {
  return std::string(GRIDSHIELD_TEST_DATA_DIR) + "/dt/dt_gelu_tanh_model.safetensors";
}

dt::Config small() {
  dt::Config c;
  c.state_dim = 5;
  c.act_dim = 3;
  c.n_layer = 2;
  c.n_head = 2;
  c.d_model = 16;
  c.context = 4;
  c.max_timestep = 32;
  return c;
}

/// Re-writes the golden model with one tensor replaced (or removed when data is empty).
std::string with_tensor(const std::string& name, io::DType dt, std::vector<std::int64_t> shape,
                        std::vector<std::byte> data, bool remove = false) {
  // A removed tensor is replaced by an unrelated one of the same size, so the loader's
  // up-front "config larger than the file" check passes and the per-tensor check must name it.
  const auto f = io::SafetensorsFile::read(golden());
  io::SafetensorsWriter w;
  for (const auto& n : f.names()) {
    if (n == name) continue;
    const auto& i = f.info(n);
    w.add(n, i.dtype, i.shape, f.bytes(n));
  }
  if (!remove)
    w.add(name, dt, shape, data);
  else
    w.add("unrelated.padding", io::DType::U8, {static_cast<std::int64_t>(f.bytes(name).size())},
          f.bytes(name));
  for (const auto& [k, v] : f.metadata()) w.set_metadata(k, v);
  const std::string p = tmp(name + ".safetensors");
  w.write(p);
  return p;
}
}  // namespace

TEST_CASE("dt::Config paper defaults give about 6 M parameters, 1 M in the timestep table") {
  const dt::Config c;
  dt::Layout L(c);
  CHECK(static_cast<gridshield::Index>(L.total) == c.parameter_count());
  CHECK(c.parameter_count() == 5995056);  // = sum(p.numel()) of tools/dt_model.py DTConfig()
  CHECK(L.find("embed_timestep.weight")->size() == 4096u * 256u);
  CHECK(L.find("blocks.5.attn.c_attn.weight")->shape == std::vector<std::int64_t>{768, 256});
  CHECK(dt::forward_flops(c, 32) == doctest::Approx(0.9758e9).epsilon(1e-3));
}

TEST_CASE("dt::Config JSON round trip and errors name the key") {
  const dt::Config c = small();
  CHECK(dt::Config::from_json(c.to_json()) == c);
  CHECK(c.to_json().rfind(R"({"state_dim":5,"act_dim":3,"n_layer":2,)", 0) == 0);
  CHECK_THROWS_WITH_AS(dt::Config::from_json(R"({"state_dim":5})", "m.st"),
                       "[gridshield.load_error] m.st: config has no key 'act_dim'", LoadError);
  auto j = c.to_json();
  j.replace(j.find("gelu_tanh"), 9, "relu");
  CHECK_THROWS_WITH_AS(
      dt::Config::from_json(j, "m.st"),
      "[gridshield.config_error] m.st: config field 'activation' is 'relu', expected "
      "gelu_tanh or gelu_erf",
      ConfigError);
  dt::Config bad = c;
  bad.d_model = 15;
  CHECK_THROWS_AS(bad.validate(), ConfigError);
  CHECK_THROWS_AS(dt::Config::from_json("{not json", "m.st"), LoadError);
}

TEST_CASE("dt::Weights save/load round trip keeps parameters, norm tensors and outputs") {
  auto w = dt::Weights::random(small(), 7);
  w.set_normalisation(Eigen::VectorXf::Constant(5, 0.5f), Eigen::VectorXf::Constant(5, 2.0f),
                      Eigen::VectorXf::Constant(3, 3.0f));
  w.save(tmp("rt.safetensors"), {{"note", "unit test"}});
  const auto r = dt::Weights::load(tmp("rt.safetensors"));
  CHECK(r.config() == w.config());
  CHECK(std::equal(r.params().begin(), r.params().end(), w.params().begin(), w.params().end()));
  CHECK(r.state_std()[0] == 2.0f);
  CHECK(r.action_scale()[2] == 3.0f);
  CHECK(io::SafetensorsFile::read(tmp("rt.safetensors")).metadata("note") == "unit test");
}

TEST_CASE("dt::Weights::load is all-or-nothing and names the file and tensor") {
  const std::vector<std::byte> four(4 * 32, std::byte{0});
  SUBCASE("missing tensor") {
    const auto p = with_tensor("ln_f.bias", io::DType::F32, {}, {}, /*remove=*/true);
    CHECK_THROWS_WITH_AS(dt::Weights::load(p),
                         ("[gridshield.load_error] " + p + ": missing tensor 'ln_f.bias'").c_str(),
                         LoadError);
  }
  SUBCASE("wrong shape") {
    const auto p = with_tensor("ln_f.bias", io::DType::F32, {16, 2}, four);
    CHECK_THROWS_WITH_AS(
        dt::Weights::load(p),
        ("[gridshield.load_error] " + p + ": tensor 'ln_f.bias' has shape [16, 2], expected [32]")
            .c_str(),
        LoadError);
  }
  SUBCASE("wrong dtype") {
    const auto p = with_tensor("ln_f.bias", io::DType::I32, {32}, four);
    CHECK_THROWS_WITH_AS(
        dt::Weights::load(p),
        ("[gridshield.load_error] " + p + ": tensor 'ln_f.bias' has dtype I32, expected F32")
            .c_str(),
        LoadError);
  }
  SUBCASE("NaN weight") {
    std::vector<float> v(32, 0.0f);
    v[3] = std::numeric_limits<float>::quiet_NaN();
    const auto p =
        with_tensor("ln_f.bias", io::DType::F32, {32},
                    std::vector<std::byte>(reinterpret_cast<const std::byte*>(v.data()),
                                           reinterpret_cast<const std::byte*>(v.data() + 32)));
    CHECK_THROWS_WITH_AS(dt::Weights::load(p),
                         ("[gridshield.load_error] " + p +
                          ": tensor 'ln_f.bias' has a non-finite value at flat index 3")
                             .c_str(),
                         LoadError);
  }
  SUBCASE("non-positive state std") {
    std::vector<float> v(7, 1.0f);
    v[6] = 0.0f;
    const auto p =
        with_tensor("norm.state_std", io::DType::F32, {7},
                    std::vector<std::byte>(reinterpret_cast<const std::byte*>(v.data()),
                                           reinterpret_cast<const std::byte*>(v.data() + 7)));
    CHECK_THROWS_WITH_AS(dt::Weights::load(p),
                         doctest::Contains("'norm.state_std' has value 0.000000 <= 0 at index 6"),
                         LoadError);
  }
  SUBCASE("no config metadata") {
    const auto f = io::SafetensorsFile::read(golden());
    io::SafetensorsWriter w;
    for (const auto& n : f.names()) w.add(n, f.info(n).dtype, f.info(n).shape, f.bytes(n));
    w.write(tmp("nometa.safetensors"));
    CHECK_THROWS_WITH_AS(dt::Weights::load(tmp("nometa.safetensors")),
                         doctest::Contains("__metadata__ has no key 'config'"), LoadError);
  }
}

TEST_CASE("dt::Weights without norm tensors uses the identity normalisation") {
  const auto p = with_tensor("norm.state_mean", io::DType::F32, {}, {}, true);
  const auto w = dt::Weights::load(p);
  CHECK(w.state_mean().isZero());
  CHECK(w.has_state_norm());  // state_std still present in this file
}
