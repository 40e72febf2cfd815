// SPDX-License-Identifier: MIT
// io::SafetensorsFile / SafetensorsWriter: round trip and every malformed-file error.
#include <doctest/doctest.h>

#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "gridshield/io/safetensors.hpp"

#include "test_tmp.hpp"

namespace {
namespace io = gridshield::io;
using gridshield::LoadError;

std::string tmp(const std::string& name) {
  return gridshield::testing::tmp_file("test_safetensors_" + name);
}

/// A file image from a header string and a data section.
std::vector<std::byte> image(const std::string& header, std::size_t data_bytes,
                             std::uint64_t declared = ~0ull) {
  std::vector<std::byte> b(8 + header.size() + data_bytes, std::byte{0});
  const std::uint64_t n = declared == ~0ull ? header.size() : declared;
  std::memcpy(b.data(), &n, 8);
  std::memcpy(b.data() + 8, header.data(), header.size());
  return b;
}

std::string load_error(std::vector<std::byte> bytes) {
  try {
    (void)io::SafetensorsFile::parse(std::move(bytes), "bad.safetensors");
  } catch (const LoadError& e) {
    return e.what();
  }
  return "no error";
}
}  // namespace

TEST_CASE("io::SafetensorsWriter and SafetensorsFile round-trip F32, F64, I64 and metadata") {
  io::SafetensorsWriter w;
  const std::vector<float> f = {1.5f, -2.0f, 3.25f, 4.0f, 5.0f, 6.0f};
  const std::vector<double> d = {1e-300, 2.0};
  const std::vector<std::int64_t> i = {-7, 1LL << 40, 3};
  w.add<float>("a.weight", {2, 3}, f);
  w.add<double>("b", {2}, d);
  w.add<std::int64_t>("timesteps", {3}, i);
  w.set_metadata("config", R"({"x":1})");
  w.set_metadata("seed", "42");
  w.write(tmp("roundtrip.safetensors"));

  const auto r = io::SafetensorsFile::read(tmp("roundtrip.safetensors"));
  CHECK(r.names() == std::vector<std::string>{"a.weight", "b", "timesteps"});
  CHECK(r.metadata("config") == R"({"x":1})");
  CHECK(r.metadata("seed") == "42");
  CHECK(r.info("a.weight").shape == std::vector<std::int64_t>{2, 3});
  CHECK(r.to_vector<float>("a.weight") == f);
  CHECK(r.to_vector<double>("b") == d);
  CHECK(r.to_vector<std::int64_t>("timesteps") == i);
  // The header is padded to a multiple of 8 bytes, as the reference writer does.
  std::ifstream in(tmp("roundtrip.safetensors"), std::ios::binary);
  std::uint64_t n = 0;
  in.read(reinterpret_cast<char*>(&n), 8);
  CHECK(n % 8 == 0);
}

TEST_CASE("io::SafetensorsFile rejects truncated files and header sizes beyond the file") {
  CHECK(load_error(std::vector<std::byte>(5)).find("truncated") != std::string::npos);
  const std::string h = R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})";
  CHECK(load_error(image(h, 8, 4096)) ==
        "[gridshield.load_error] bad.safetensors: header size 4096 exceeds the file size " +
            std::to_string(8 + h.size() + 8) + " (truncated file?)");
  CHECK(load_error(image(h, 8, 1ull << 40)).find("exceeds the limit") != std::string::npos);
  // Data section shorter than the offsets claim (file cut after the header).
  CHECK(load_error(image(h, 4)) ==
        "[gridshield.load_error] bad.safetensors: tensor 'a' has data_offsets end 8 beyond the "
        "data section of 4 bytes (truncated file?)");
}

TEST_CASE("io::SafetensorsFile rejects bad JSON, bad entries and bad metadata") {
  CHECK(load_error(image("{\"a\": [", 0)).find("bad JSON header") != std::string::npos);
  CHECK(load_error(image("[1,2]", 0)).find("not an object") != std::string::npos);
  CHECK(load_error(image(R"({"a":{"dtype":"F99","shape":[1],"data_offsets":[0,4]}})", 4))
            .find("tensor 'a' has unknown dtype 'F99'") != std::string::npos);
  CHECK(load_error(image(R"({"a":{"dtype":"F32","shape":[-1],"data_offsets":[0,4]}})", 4))
            .find("tensor 'a' has an invalid shape entry") != std::string::npos);
  CHECK(load_error(image(R"({"a":{"dtype":"F32","shape":[1]}})", 4))
            .find("tensor 'a' has no data_offsets") != std::string::npos);
  CHECK(load_error(image(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,4]}})", 8))
            .find("tensor 'a' has 4 bytes, but shape [2] of F32 needs 8") != std::string::npos);
  CHECK(load_error(image(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[8,4]}})", 8))
            .find("begin 8 > end 4") != std::string::npos);
  CHECK(load_error(image(R"({"__metadata__":{"k":3}})", 0))
            .find("__metadata__ value of 'k' is not a string") != std::string::npos);
}

TEST_CASE("io::SafetensorsFile rejects overlapping tensors") {
  const std::string h = R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                        R"("b":{"dtype":"F32","shape":[2],"data_offsets":[4,12]}})";
  CHECK(load_error(image(h, 12)) ==
        "[gridshield.load_error] bad.safetensors: tensor 'b' overlaps tensor 'a' (bytes 4 < 8)");
}

TEST_CASE("io::SafetensorsFile::expect names the tensor on wrong dtype, wrong shape, missing") {
  io::SafetensorsWriter w;
  const std::vector<float> f(6, 1.0f);
  w.add<float>("x", {2, 3}, f);
  w.write(tmp("expect.safetensors"));
  const auto r = io::SafetensorsFile::read(tmp("expect.safetensors"));
  const std::string p = tmp("expect.safetensors");
  CHECK_THROWS_WITH_AS(
      r.expect("x", io::DType::F64, {2, 3}),
      ("[gridshield.load_error] " + p + ": tensor 'x' has dtype F32, expected F64").c_str(),
      LoadError);
  CHECK_THROWS_WITH_AS(
      r.expect("x", io::DType::F32, {3, 2}),
      ("[gridshield.load_error] " + p + ": tensor 'x' has shape [2, 3], expected [3, 2]").c_str(),
      LoadError);
  CHECK_THROWS_WITH_AS(
      r.info("y"), ("[gridshield.load_error] " + p + ": missing tensor 'y'").c_str(), LoadError);
  CHECK_THROWS_WITH_AS(
      r.to_vector<std::int64_t>("x"),
      ("[gridshield.load_error] " + p + ": tensor 'x' has dtype F32, expected I64").c_str(),
      LoadError);
  CHECK_THROWS_AS(r.metadata("config"), LoadError);
  CHECK_THROWS_AS(io::SafetensorsFile::read(tmp("does_not_exist.safetensors")), LoadError);
}

TEST_CASE("io::SafetensorsFile reads a file written by the PyTorch tool (tests/data/dt)") {
  const auto r = io::SafetensorsFile::read(std::string(GRIDSHIELD_TEST_DATA_DIR) +
                                           "/dt/dt_gelu_tanh_window.safetensors");
  CHECK(r.info("timesteps").dtype == io::DType::I64);
  CHECK(r.info("states").shape == std::vector<std::int64_t>{8, 7});
  CHECK(r.metadata("format_version") == "1");
}
