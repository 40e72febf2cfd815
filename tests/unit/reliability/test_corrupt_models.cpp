// SPDX-License-Identifier: MIT
// Corrupt model files (truncated, bit-flipped, wrong shape/dtype, bad config) are refused clearly.
#include <doctest/doctest.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gridshield/core/error.hpp"
#include "gridshield/dt/policy.hpp"
#include "gridshield/dt/probe.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/io/safetensors.hpp"

using gridshield::ConfigError;
using gridshield::LoadError;
using gridshield::dt::Weights;
using gridshield::io::SafetensorsFile;

namespace {
using Bytes = std::vector<std::byte>;

const std::string kModel = GRIDSHIELD_TEST_DATA_DIR "/dt/dt_gelu_tanh_model.safetensors";

Bytes read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  REQUIRE(in);
  std::vector<char> c((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Bytes b(c.size());
  std::memcpy(b.data(), c.data(), c.size());
  return b;
}

struct Split {
  nlohmann::json header;
  Bytes data;
};
Split split(const Bytes& file) {
  std::uint64_t n = 0;
  std::memcpy(&n, file.data(), 8);
  const char* h = reinterpret_cast<const char*>(file.data() + 8);
  return {nlohmann::json::parse(h, h + n),
          Bytes(file.begin() + 8 + static_cast<long>(n), file.end())};
}
Bytes join(const nlohmann::json& header, const Bytes& data) {
  const std::string h = header.dump();
  Bytes out(8 + h.size() + data.size());
  const std::uint64_t n = h.size();
  std::memcpy(out.data(), &n, 8);
  std::memcpy(out.data() + 8, h.data(), h.size());
  if (!data.empty()) std::memcpy(out.data() + 8 + h.size(), data.data(), data.size());
  return out;
}

// Loads an in-memory model image exactly as Weights::load loads a file.
Weights load(Bytes b, const std::string& name = "corrupt.safetensors") {
  return Weights::from_file(SafetensorsFile::parse(std::move(b), name));
}

// The message of the LoadError/ConfigError that loading `b` throws ("" if it loads).
std::string load_error(Bytes b) {
  try {
    (void)load(std::move(b));
  } catch (const gridshield::Error& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("dt::Weights loads the untouched golden model (the baseline of every case below)") {
  CHECK_NOTHROW(load(read_all(kModel)));
}

TEST_CASE("a truncated model file is refused at every length, naming the file") {
  const Bytes good = read_all(kModel);
  int refused = 0, tried = 0;
  // Every length through the 8-byte size and the start of the header, then strides.
  const auto hdr_end = 8 + static_cast<std::size_t>(split(good).header.dump().size());
  for (std::size_t len = 0; len < good.size(); len += (len < 80             ? 1
                                                       : len < hdr_end + 64 ? 7
                                                                            : 509)) {
    ++tried;
    const std::string msg = load_error(Bytes(good.begin(), good.begin() + static_cast<long>(len)));
    CAPTURE(len);
    CHECK(msg.find("corrupt.safetensors") != std::string::npos);
    refused += msg.empty() ? 0 : 1;
  }
  CHECK(refused == tried);
  CHECK(load_error(Bytes(good.begin(), good.end() - 1)).find("truncated") != std::string::npos);
}

TEST_CASE("a model with a tensor of the wrong shape or dtype is refused with both shapes/dtypes") {
  Split s = split(read_all(kModel));
  const std::string name = "embed_state.weight";
  REQUIRE(s.header.contains(name));
  SUBCASE("shape transposed (same byte count)") {
    auto& shape = s.header[name]["shape"];
    std::swap(shape[0], shape[1]);
    const std::string msg = load_error(join(s.header, s.data));
    CHECK(msg.find("tensor '" + name + "' has shape") != std::string::npos);
    CHECK(msg.find("expected") != std::string::npos);
  }
  SUBCASE("dtype F32 relabelled I32 (same byte count)") {
    s.header[name]["dtype"] = "I32";
    CHECK(load_error(join(s.header, s.data)) ==
          "[gridshield.load_error] corrupt.safetensors: tensor 'embed_state.weight' has dtype "
          "I32, expected F32");
  }
  SUBCASE("dtype relabelled F16 (byte count no longer matches the shape)") {
    s.header[name]["dtype"] = "F16";
    CHECK(load_error(join(s.header, s.data)).find("needs") != std::string::npos);
  }
  SUBCASE("a required tensor missing") {
    s.header.erase(name);
    CHECK(load_error(join(s.header, s.data)).find("missing tensor '" + name + "'") !=
          std::string::npos);
  }
  SUBCASE("an unknown dtype") {
    s.header[name]["dtype"] = "Q4";
    CHECK(load_error(join(s.header, s.data)).find("unknown dtype 'Q4'") != std::string::npos);
  }
}

TEST_CASE("a model with a non-finite weight is refused, naming the tensor and index") {
  Split s = split(read_all(kModel));
  const std::string name = "blocks.0.mlp.c_fc.weight";
  REQUIRE(s.header.contains(name));
  const auto begin = s.header[name]["data_offsets"][0].get<std::size_t>();
  for (float bad :
       {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    Bytes d = s.data;
    std::memcpy(d.data() + begin + 4 * 7, &bad, 4);
    const std::string msg = load_error(join(s.header, d));
    CHECK(msg.find("tensor '" + name + "' has a non-finite value at flat index 7") !=
          std::string::npos);
  }
}

TEST_CASE("bit flips: header flips never crash, and data flips to NaN/Inf are refused") {
  const Bytes good = read_all(kModel);
  std::uint64_t n = 0;
  std::memcpy(&n, good.data(), 8);
  int header_refused = 0, header_loaded = 0;
  // Every bit of the 8-byte size field; in the JSON header, every third byte with one bit
  // (rotating through the 8 positions), so the test stays fast under ASan: about 1300 loads.
  for (std::size_t byte = 0; byte < 8 + n; ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      if (byte >= 8 && (byte % 3 != 0 || bit != static_cast<int>(byte / 3 % 8))) continue;
      Bytes b = good;
      b[byte] ^= static_cast<std::byte>(1u << bit);
      try {
        (void)load(std::move(b));
        ++header_loaded;  // e.g. a flip inside a whitespace pad, or a digit of an unused key
      } catch (const LoadError&) {
        ++header_refused;
      } catch (const ConfigError&) {
        ++header_refused;
      }
    }
  }
  MESSAGE("header bit flips: " << header_refused << " refused, " << header_loaded << " still load");
  CHECK(header_refused > 0);
  // Flipping the top exponent bit of a weight of magnitude >= 2 gives Inf/NaN; of one below
  // 2, a value >= 2^128 is impossible, so the flip yields a finite (wrong) weight that no
  // format check can see: the file format carries no checksum. We check the detectable kind.
  Split s = split(good);
  const std::string name = "predict_action.weight";
  const auto begin = s.header[name]["data_offsets"][0].get<std::size_t>();
  Bytes d = s.data;
  float v;
  std::memcpy(&v, d.data() + begin, 4);
  v = 3.0f;  // exponent 0x80; flipping bits 23..30 of 0x40400000 -> 0x7FC00000 (NaN)
  std::uint32_t u;
  std::memcpy(&u, &v, 4);
  u |= 0x7F800000u;
  std::memcpy(d.data() + begin, &u, 4);
  CHECK(load_error(join(s.header, d)).find("non-finite value at flat index 0") !=
        std::string::npos);
}

TEST_CASE("a model whose config does not fit its tensors is refused before allocating") {
  // Regression (found by fuzz_safetensors): a 150-byte file whose config claimed
  // d_model = 2^40 made Weights::from_file allocate the parameters from the config (and
  // overflow parameter_count) before looking at a single tensor.
  Split s = split(read_all(kModel));
  auto cfg = nlohmann::json::parse(s.header["__metadata__"]["config"].get<std::string>());
  SUBCASE("absurd dimensions are a ConfigError naming the field") {
    for (const char* field : {"d_model", "max_timestep", "n_layer", "state_dim", "context"}) {
      auto c = cfg;
      c[field] = std::int64_t{1} << 40;
      if (std::string(field) == "d_model") c["n_head"] = 1;
      s.header["__metadata__"]["config"] = c.dump();
      const std::string msg = load_error(join(s.header, s.data));
      CAPTURE(field);
      CHECK(msg.find(std::string("config field '") + field +
                     "' is 1099511627776, above the limit") != std::string::npos);
    }
  }
  SUBCASE("a config larger than the file's data is a LoadError saying so") {
    auto c = cfg;
    c["max_timestep"] = 1 << 20;  // within limits, but the file has no such table
    s.header["__metadata__"]["config"] = c.dump();
    const std::string msg = load_error(join(s.header, s.data));
    CHECK(msg.find("but the file's tensor data is only") != std::string::npos);
  }
  SUBCASE("the header alone with a valid big config (the fuzz reproducer) is refused") {
    nlohmann::json h;
    auto c = cfg;
    c["d_model"] = 4096;
    c["n_head"] = 8;
    h["__metadata__"]["config"] = c.dump();
    CHECK(load_error(join(h, {})).find("but the file's tensor data is only 0 bytes") !=
          std::string::npos);
  }
  SUBCASE("config missing or not JSON") {
    s.header["__metadata__"].erase("config");
    CHECK(load_error(join(s.header, s.data)).find("__metadata__ has no key 'config'") !=
          std::string::npos);
    s.header["__metadata__"]["config"] = "{\"state_dim\": 3,";
    CHECK(load_error(join(s.header, s.data)).find("'config' is not valid JSON") !=
          std::string::npos);
  }
}

TEST_CASE(
    "a finite model that overflows on a window loads, the load probe refuses it, and "
    "DtPolicy::act reports it") {
  // Every weight is finite, so Weights::load accepts the file; dt::probe_outputs (issue 9
  // item 7, dt/probe.hpp) refuses it, naming the source; and a policy built from it anyway
  // reports non_finite_output on its first window instead of proposing NaN.
  Split s = split(read_all(kModel));
  const std::string name = "embed_state.weight";
  const auto begin = s.header[name]["data_offsets"][0].get<std::size_t>();
  const auto end = s.header[name]["data_offsets"][1].get<std::size_t>();
  Bytes d = s.data;
  for (std::size_t off = begin; off < end; off += 4) {
    const float big = 3.0e38f;  // finite; products and sums with it overflow to Inf
    std::memcpy(d.data() + off, &big, 4);
  }
  Weights w = load(join(s.header, d));
  // The mean-state window feeds zeros to embed_state (finite there); the zero-observation
  // and random windows do not.
  std::string msg;
  try {
    gridshield::dt::probe_outputs(w, "overflow.safetensors");
  } catch (const LoadError& e) {
    msg = e.what();
  }
  CHECK(msg.find("overflow.safetensors") != std::string::npos);
  CHECK(msg.find("not finite") != std::string::npos);
  CHECK(msg.find("window 'mean state'") == std::string::npos);
  const auto S = w.config().state_dim, A = w.config().act_dim;
  gridshield::dt::DtPolicy policy(std::move(w), gridshield::dt::DtPolicy::Options{});
  Eigen::VectorXd obs = Eigen::VectorXd::Ones(S), out = Eigen::VectorXd::Zero(A);
  CHECK(policy.act(obs, out) == gridshield::ActStatus::non_finite_output);
}
