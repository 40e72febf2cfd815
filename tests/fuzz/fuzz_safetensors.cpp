// SPDX-License-Identifier: MIT
// libFuzzer target: io::SafetensorsFile::parse, its accessors, and dt::Weights::from_file.
//
// Contract under test: any byte string either yields a fully validated file whose accessors
// stay inside the buffer, or throws gridshield::LoadError / ConfigError. Anything else (a
// crash, a sanitizer report, another exception type, an allocation beyond -rss_limit_mb, a
// hang) is a bug.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "gridshield/core/error.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/io/safetensors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::byte> bytes(size);
  if (size) std::memcpy(bytes.data(), data, size);
  try {
    const auto f = gridshield::io::SafetensorsFile::parse(std::move(bytes), "fuzz.safetensors");
    std::size_t sum = 0;
    for (const auto& name : f.names()) {
      const auto& info = f.info(name);
      const auto b = f.bytes(name);
      // Touch every byte so ASan checks the span really lies inside the buffer.
      for (std::byte x : b) sum += static_cast<std::size_t>(x);
      (void)info.numel();
      try {
        if (info.dtype == gridshield::io::DType::F32) sum += f.to_vector<float>(name).size();
        if (info.dtype == gridshield::io::DType::I64) sum += f.to_vector<std::int64_t>(name).size();
      } catch (const gridshield::LoadError&) {
      }
    }
    for (const auto& kv : f.metadata()) sum += kv.second.size();
    if (f.metadata().count("config")) {
      try {
        (void)gridshield::dt::Weights::from_file(f);
      } catch (const gridshield::LoadError&) {
      } catch (const gridshield::ConfigError&) {
      }
    }
    volatile std::size_t sink = sum;
    (void)sink;
  } catch (const gridshield::LoadError&) {
  }
  return 0;
}
