// SPDX-License-Identifier: MIT
// Reader and writer for the safetensors format (the weights and window files of
// docs/dt.md#weights-file).
//
// Format: 8-byte little-endian unsigned header size N, then N bytes of JSON, then the data
// section. The JSON maps each tensor name to {"dtype": "F32", "shape": [..],
// "data_offsets": [begin, end]} (byte offsets relative to the data section), plus an optional
// "__metadata__" object whose values are all strings. All multi-byte values are little-endian.
//
// The reader validates everything before it returns: header size against the file size, the
// JSON itself, every dtype, every shape, that end - begin equals numel * dtype size, that no
// offset leaves the data section and that no two tensors overlap. Any failure throws
// gridshield::LoadError naming the file and, where there is one, the tensor; no partially
// read object is ever returned.
#pragma once

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "gridshield/core/error.hpp"

namespace gridshield::io {

static_assert(std::endian::native == std::endian::little,
              "gridshield's safetensors I/O assumes a little-endian host");

/// @brief Element types of the safetensors format (the names are the format's own).
enum class DType : std::uint8_t { F64, F32, F16, BF16, I64, I32, I16, I8, U64, U32, U16, U8, BOOL };

/// The format's name of a dtype ("F32").
constexpr std::string_view to_string(DType t) noexcept {
  switch (t) {
    case DType::F64:
      return "F64";
    case DType::F32:
      return "F32";
    case DType::F16:
      return "F16";
    case DType::BF16:
      return "BF16";
    case DType::I64:
      return "I64";
    case DType::I32:
      return "I32";
    case DType::I16:
      return "I16";
    case DType::I8:
      return "I8";
    case DType::U64:
      return "U64";
    case DType::U32:
      return "U32";
    case DType::U16:
      return "U16";
    case DType::U8:
      return "U8";
    case DType::BOOL:
      return "BOOL";
  }
  return "?";
}

/// Bytes per element.
constexpr std::size_t dtype_size(DType t) noexcept {
  switch (t) {
    case DType::F64:
    case DType::I64:
    case DType::U64:
      return 8;
    case DType::F32:
    case DType::I32:
    case DType::U32:
      return 4;
    case DType::F16:
    case DType::BF16:
    case DType::I16:
    case DType::U16:
      return 2;
    case DType::I8:
    case DType::U8:
    case DType::BOOL:
      return 1;
  }
  return 0;
}

/// Renders a shape as "[3, 4]" for error messages.
inline std::string shape_string(std::span<const std::int64_t> shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(shape[i]);
  }
  return s + "]";
}

/// @brief Where one tensor lives in the data section, and what it is.
struct TensorInfo {
  DType dtype = DType::F32;
  std::vector<std::int64_t> shape;  ///< row-major; empty = scalar
  std::size_t begin = 0;            ///< byte offset into the data section
  std::size_t end = 0;              ///< one past the last byte
  /// Number of elements (1 for a scalar).
  std::int64_t numel() const noexcept {
    std::int64_t n = 1;
    for (auto d : shape) n *= d;
    return n;
  }
};

/// @brief A validated safetensors file held in memory (load time only; throws LoadError).
class SafetensorsFile {
 public:
  /// Largest header accepted (the reference implementation's limit), bytes.
  static constexpr std::uint64_t kMaxHeaderBytes = 100u << 20;

  /// Reads and validates `path` completely.
  static SafetensorsFile read(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw LoadError(path + ": cannot open file");
    in.seekg(0, std::ios::end);
    const std::streamoff size = in.tellg();
    in.seekg(0, std::ios::beg);
    std::vector<std::byte> bytes(static_cast<std::size_t>(size < 0 ? 0 : size));
    if (!bytes.empty() && !in.read(reinterpret_cast<char*>(bytes.data()), size))
      throw LoadError(path + ": read failed");
    return parse(std::move(bytes), path);
  }

  /// Validates an in-memory image; `name` is used in error messages in place of a path.
  static SafetensorsFile parse(std::vector<std::byte> bytes, std::string name) {
    SafetensorsFile f;
    f.path_ = std::move(name);
    f.bytes_ = std::move(bytes);
    f.validate();
    return f;
  }

  const std::string& path() const noexcept { return path_; }
  /// The `__metadata__` map (empty when absent).
  const std::map<std::string, std::string>& metadata() const noexcept { return metadata_; }
  /// Metadata value, or throws LoadError naming the file and key.
  const std::string& metadata(const std::string& key) const {
    auto it = metadata_.find(key);
    if (it == metadata_.end()) throw LoadError(path_ + ": __metadata__ has no key '" + key + "'");
    return it->second;
  }
  bool contains(const std::string& tensor) const { return tensors_.count(tensor) != 0; }
  /// Tensor names in sorted order.
  std::vector<std::string> names() const {
    std::vector<std::string> n;
    n.reserve(tensors_.size());
    for (const auto& kv : tensors_) n.push_back(kv.first);
    return n;
  }
  /// Info of one tensor; throws LoadError "missing tensor" when absent.
  const TensorInfo& info(const std::string& tensor) const {
    auto it = tensors_.find(tensor);
    if (it == tensors_.end()) throw LoadError(path_ + ": missing tensor '" + tensor + "'");
    return it->second;
  }
  /// Raw little-endian bytes of one tensor.
  std::span<const std::byte> bytes(const std::string& tensor) const {
    const TensorInfo& t = info(tensor);
    return {bytes_.data() + data_start_ + t.begin, t.end - t.begin};
  }

  /// Throws unless `tensor` has exactly dtype `dt` and shape `shape`.
  void expect(const std::string& tensor, DType dt, std::span<const std::int64_t> shape) const {
    const TensorInfo& t = info(tensor);
    if (t.dtype != dt)
      throw LoadError(path_ + ": tensor '" + tensor + "' has dtype " +
                      std::string(to_string(t.dtype)) + ", expected " + std::string(to_string(dt)));
    if (!std::equal(t.shape.begin(), t.shape.end(), shape.begin(), shape.end()))
      throw LoadError(path_ + ": tensor '" + tensor + "' has shape " + shape_string(t.shape) +
                      ", expected " + shape_string(shape));
  }
  void expect(const std::string& tensor, DType dt,
              std::initializer_list<std::int64_t> shape) const {
    expect(tensor, dt, std::span<const std::int64_t>(shape.begin(), shape.size()));
  }

  /// Copies an F32 tensor of the given shape into `dst` (dst.size() must equal its numel).
  void copy_f32(const std::string& tensor, std::span<const std::int64_t> shape,
                std::span<float> dst) const {
    expect(tensor, DType::F32, shape);
    auto b = bytes(tensor);
    if (b.size() != dst.size() * sizeof(float))
      throw LoadError(path_ + ": tensor '" + tensor + "' does not fit its destination");
    if (!b.empty()) std::memcpy(dst.data(), b.data(), b.size());
  }

  /// Any tensor of dtype `T` (float = F32, double = F64, int64 = I64, int32 = I32) as a vector.
  template <class T>
  std::vector<T> to_vector(const std::string& tensor) const {
    const TensorInfo& t = info(tensor);
    if (t.dtype != dtype_of<T>())
      throw LoadError(path_ + ": tensor '" + tensor + "' has dtype " +
                      std::string(to_string(t.dtype)) + ", expected " +
                      std::string(to_string(dtype_of<T>())));
    std::vector<T> v(static_cast<std::size_t>(t.numel()));
    auto b = bytes(tensor);
    if (!b.empty()) std::memcpy(v.data(), b.data(), b.size());
    return v;
  }

  template <class T>
  static constexpr DType dtype_of() {
    if constexpr (std::is_same_v<T, float>)
      return DType::F32;
    else if constexpr (std::is_same_v<T, double>)
      return DType::F64;
    else if constexpr (std::is_same_v<T, std::int64_t>)
      return DType::I64;
    else if constexpr (std::is_same_v<T, std::int32_t>)
      return DType::I32;
    else if constexpr (std::is_same_v<T, std::uint8_t>)
      return DType::U8;
    else
      static_assert(sizeof(T) == 0, "unsupported element type");
  }

 private:
  SafetensorsFile() = default;

  [[noreturn]] void fail(const std::string& what) const { throw LoadError(path_ + ": " + what); }
  [[noreturn]] void fail(const std::string& tensor, const std::string& what) const {
    throw LoadError(path_ + ": tensor '" + tensor + "' " + what);
  }

  static bool parse_dtype(const std::string& s, DType& out) {
    static constexpr DType all[] = {DType::F64, DType::F32, DType::F16, DType::BF16, DType::I64,
                                    DType::I32, DType::I16, DType::I8,  DType::U64,  DType::U32,
                                    DType::U16, DType::U8,  DType::BOOL};
    for (DType d : all)
      if (s == to_string(d)) {
        out = d;
        return true;
      }
    return false;
  }

  void validate() {
    if (bytes_.size() < 8)
      fail("truncated: " + std::to_string(bytes_.size()) +
           " bytes, need at least 8 for the header size");
    std::uint64_t n = 0;
    std::memcpy(&n, bytes_.data(), 8);
    if (n > kMaxHeaderBytes)
      fail("header size " + std::to_string(n) + " exceeds the limit of " +
           std::to_string(kMaxHeaderBytes) + " bytes");
    if (n > bytes_.size() - 8)
      fail("header size " + std::to_string(n) + " exceeds the file size " +
           std::to_string(bytes_.size()) + " (truncated file?)");
    data_start_ = 8 + static_cast<std::size_t>(n);
    const std::size_t data_size = bytes_.size() - data_start_;
    const char* h = reinterpret_cast<const char*>(bytes_.data() + 8);
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(h, h + n);
    } catch (const nlohmann::json::exception& e) {
      fail(std::string("bad JSON header: ") + e.what());
    }
    if (!j.is_object()) fail("bad JSON header: not an object");

    std::vector<std::pair<std::size_t, std::string>> by_offset;  // (begin, name)
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string& name = it.key();
      const auto& v = it.value();
      if (name == "__metadata__") {
        if (v.is_null()) continue;
        if (!v.is_object()) fail("__metadata__ is not an object");
        for (auto m = v.begin(); m != v.end(); ++m) {
          if (!m.value().is_string())
            fail("__metadata__ value of '" + m.key() + "' is not a string");
          metadata_[m.key()] = m.value().get<std::string>();
        }
        continue;
      }
      if (!v.is_object()) fail(name, "entry is not an object");
      TensorInfo t;
      if (!v.contains("dtype") || !v["dtype"].is_string()) fail(name, "has no dtype string");
      if (!parse_dtype(v["dtype"].get<std::string>(), t.dtype))
        fail(name, "has unknown dtype '" + v["dtype"].get<std::string>() + "'");
      if (!v.contains("shape") || !v["shape"].is_array()) fail(name, "has no shape array");
      std::uint64_t numel = 1;
      for (const auto& d : v["shape"]) {
        if (!d.is_number_integer() || d.get<std::int64_t>() < 0)
          fail(name, "has an invalid shape entry " + d.dump());
        const auto dim = d.get<std::uint64_t>();
        if (dim != 0 && numel > std::numeric_limits<std::uint64_t>::max() / 16 / dim)
          fail(name, "has a shape too large");
        numel *= dim;
        t.shape.push_back(static_cast<std::int64_t>(dim));
      }
      if (!v.contains("data_offsets") || !v["data_offsets"].is_array() ||
          v["data_offsets"].size() != 2 || !v["data_offsets"][0].is_number_unsigned() ||
          !v["data_offsets"][1].is_number_unsigned())
        fail(name, "has no data_offsets [begin, end]");
      const auto b = v["data_offsets"][0].get<std::uint64_t>();
      const auto e = v["data_offsets"][1].get<std::uint64_t>();
      if (b > e)
        fail(name, "has data_offsets begin " + std::to_string(b) + " > end " + std::to_string(e));
      if (e > data_size)
        fail(name, "has data_offsets end " + std::to_string(e) + " beyond the data section of " +
                       std::to_string(data_size) + " bytes (truncated file?)");
      if (e - b != numel * dtype_size(t.dtype))
        fail(name, "has " + std::to_string(e - b) + " bytes, but shape " + shape_string(t.shape) +
                       " of " + std::string(to_string(t.dtype)) + " needs " +
                       std::to_string(numel * dtype_size(t.dtype)));
      t.begin = static_cast<std::size_t>(b);
      t.end = static_cast<std::size_t>(e);
      if (t.end > t.begin) by_offset.emplace_back(t.begin, name);
      tensors_.emplace(name, std::move(t));
    }
    std::sort(by_offset.begin(), by_offset.end());
    for (std::size_t i = 1; i < by_offset.size(); ++i) {
      const auto& prev = tensors_.at(by_offset[i - 1].second);
      if (by_offset[i].first < prev.end)
        fail(by_offset[i].second, "overlaps tensor '" + by_offset[i - 1].second + "' (bytes " +
                                      std::to_string(by_offset[i].first) + " < " +
                                      std::to_string(prev.end) + ")");
    }
  }

  std::string path_;
  std::vector<std::byte> bytes_;
  std::size_t data_start_ = 0;
  std::map<std::string, TensorInfo> tensors_;
  std::map<std::string, std::string> metadata_;
};

/// @brief Collects tensors and metadata, then writes one safetensors file (sorted names,
/// header padded with spaces to a multiple of 8 bytes as the reference writer does).
class SafetensorsWriter {
 public:
  /// Adds a tensor from raw little-endian bytes; `bytes.size()` must be numel * dtype size.
  void add(const std::string& name, DType dt, std::vector<std::int64_t> shape,
           std::span<const std::byte> bytes) {
    if (name == "__metadata__")
      throw ConfigError("safetensors: '__metadata__' is not a tensor name");
    std::int64_t n = 1;
    for (auto d : shape) {
      if (d < 0) throw ConfigError("safetensors: tensor '" + name + "' has a negative dimension");
      n *= d;
    }
    if (static_cast<std::size_t>(n) * dtype_size(dt) != bytes.size())
      throw ConfigError("safetensors: tensor '" + name + "' shape " + shape_string(shape) +
                        " does not match " + std::to_string(bytes.size()) + " bytes");
    Entry e{dt, std::move(shape), std::vector<std::byte>(bytes.begin(), bytes.end())};
    entries_[name] = std::move(e);
  }
  /// Adds a typed tensor (float -> F32, double -> F64, int64 -> I64, int32 -> I32, uint8 -> U8).
  template <class T>
  void add(const std::string& name, std::vector<std::int64_t> shape, std::span<const T> values) {
    add(name, SafetensorsFile::dtype_of<T>(), std::move(shape), std::as_bytes(values));
  }
  void set_metadata(const std::string& key, const std::string& value) { metadata_[key] = value; }

  /// Writes the file; throws LoadError naming the path when it cannot be written.
  void write(const std::string& path) const {
    nlohmann::json h = nlohmann::json::object();
    if (!metadata_.empty()) h["__metadata__"] = metadata_;
    std::size_t off = 0;
    for (const auto& [name, e] : entries_) {
      h[name] = {{"dtype", std::string(to_string(e.dtype))},
                 {"shape", e.shape},
                 {"data_offsets", {off, off + e.data.size()}}};
      off += e.data.size();
    }
    std::string hs = h.dump();
    hs.append((8 - hs.size() % 8) % 8, ' ');
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    if (!out) throw LoadError(path + ": cannot open for writing");
    const std::uint64_t n = hs.size();
    out.write(reinterpret_cast<const char*>(&n), 8);
    out.write(hs.data(), static_cast<std::streamsize>(hs.size()));
    for (const auto& kv : entries_)
      out.write(reinterpret_cast<const char*>(kv.second.data.data()),
                static_cast<std::streamsize>(kv.second.data.size()));
    if (!out) throw LoadError(path + ": write failed");
  }

 private:
  struct Entry {
    DType dtype;
    std::vector<std::int64_t> shape;
    std::vector<std::byte> data;
  };
  std::map<std::string, Entry> entries_;
  std::map<std::string, std::string> metadata_;
};

}  // namespace gridshield::io
