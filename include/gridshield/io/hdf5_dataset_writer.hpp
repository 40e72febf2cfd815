// SPDX-License-Identifier: MIT
// Optional (gridshield::hdf5): writes a data::Dataset as a D4RL-layout HDF5 file
// (docs/dataset.md#file-layout).
//
// Layout: root datasets observations (N, S) f32, actions (N, A) f32, rewards (N) f32,
// terminals / timeouts (N) as h5py's boolean enum (int8 FALSE = 0, TRUE = 1, so h5py reads
// numpy bool as in D4RL); groups infos/ (per step, N) and episodes/ (per episode, E); every
// provenance entry a variable-length UTF-8 string attribute of the root group. Datasets are
// chunked (256 rows for 2-D, 65536 for 1-D) and optionally gzip-compressed with the shuffle
// filter. Read back with io::load_dataset_hdf5 (io/hdf5_dataset.hpp) or h5py.
// Programs that include this header start with `// gridshield: needs-hdf5`.
#pragma once

#include <hdf5.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "gridshield/core/error.hpp"
#include "gridshield/data/generator.hpp"
#include "gridshield/io/hdf5_dataset.hpp"
#include "gridshield/io/safetensors.hpp"

namespace gridshield::io {

namespace detail {
inline hid_t h5_bool_type() {
  const hid_t t = H5Tenum_create(H5T_NATIVE_INT8);
  const std::int8_t f = 0, tr = 1;
  H5Tenum_insert(t, "FALSE", &f);
  H5Tenum_insert(t, "TRUE", &tr);
  return t;
}
inline hid_t h5_native(DType d) {
  switch (d) {
    case DType::F64:
      return H5Tcopy(H5T_NATIVE_DOUBLE);
    case DType::F32:
      return H5Tcopy(H5T_NATIVE_FLOAT);
    case DType::I64:
      return H5Tcopy(H5T_NATIVE_INT64);
    case DType::I32:
      return H5Tcopy(H5T_NATIVE_INT32);
    case DType::U64:
      return H5Tcopy(H5T_NATIVE_UINT64);
    case DType::U8:
      return H5Tcopy(H5T_NATIVE_UINT8);
    default:
      throw ConfigError("hdf5 writer: unsupported dtype " + std::string(to_string(d)));
  }
}
}  // namespace detail

/// @brief Writes `d` to `path` (replacing it). `gzip_level` 0 = no compression, 1..9 = deflate.
/// Flags named `terminals`, `timeouts` (root) and `episodes/terminal` are written as booleans.
/// @throws LoadError naming the file and dataset when HDF5 refuses.
inline void write_dataset_hdf5(const data::Dataset& d, const std::string& path,
                               const std::map<std::string, std::string>& attrs,
                               int gzip_level = 0) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  detail::H5Handle file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) throw LoadError(path + ": cannot create HDF5 file");
  for (const char* g : {"infos", "episodes"}) {
    detail::H5Handle grp(H5Gcreate2(file.get(), g, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                         H5Gclose);
    if (!grp.ok()) throw LoadError(path + ": cannot create group '" + g + "'");
  }
  const data::EpisodeColumns cols = data::episode_columns(d);
  for (const auto& a : data::array_views(d, cols)) {
    const bool is_bool =
        a.name == "terminals" || a.name == "timeouts" || a.name == "episodes/terminal";
    std::vector<hsize_t> dims(a.shape.begin(), a.shape.end());
    detail::H5Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
                           H5Sclose);
    detail::H5Handle type(is_bool ? detail::h5_bool_type() : detail::h5_native(a.dtype), H5Tclose);
    detail::H5Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    hsize_t total = 1;
    for (auto x : dims) total *= x;
    if (total > 0) {
      std::vector<hsize_t> chunk = dims;
      chunk[0] = std::min<hsize_t>(dims[0], dims.size() > 1 ? 256 : 65536);
      H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
      if (gzip_level > 0) {
        H5Pset_shuffle(dcpl.get());
        H5Pset_deflate(dcpl.get(), static_cast<unsigned>(std::min(gzip_level, 9)));
      }
    }
    detail::H5Handle ds(H5Dcreate2(file.get(), a.name.c_str(), type.get(), space.get(), H5P_DEFAULT,
                                   dcpl.get(), H5P_DEFAULT),
                        H5Dclose);
    if (!ds.ok()) throw LoadError(path + ": cannot create dataset '" + a.name + "'");
    if (total > 0 &&
        H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, a.bytes.data()) < 0)
      throw LoadError(path + ": cannot write dataset '" + a.name + "'");
  }
  detail::H5Handle str(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(str.get(), H5T_VARIABLE);
  H5Tset_cset(str.get(), H5T_CSET_UTF8);
  for (const auto& [k, v] : attrs) {
    detail::H5Handle sp(H5Screate(H5S_SCALAR), H5Sclose);
    detail::H5Handle at(
        H5Acreate2(file.get(), k.c_str(), str.get(), sp.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    const char* c = v.c_str();
    if (!at.ok() || H5Awrite(at.get(), str.get(), &c) < 0)
      throw LoadError(path + ": cannot write attribute '" + k + "'");
  }
  if (H5Fflush(file.get(), H5F_SCOPE_GLOBAL) < 0) throw LoadError(path + ": flush failed");
}

/// @brief Reads one string attribute of the root group ("" when absent).
inline std::string read_hdf5_string_attribute(const std::string& path, const std::string& key) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  detail::H5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) throw LoadError(path + ": cannot open as HDF5");
  if (H5Aexists(file.get(), key.c_str()) <= 0) return {};
  detail::H5Handle at(H5Aopen(file.get(), key.c_str(), H5P_DEFAULT), H5Aclose);
  detail::H5Handle str(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(str.get(), H5T_VARIABLE);
  H5Tset_cset(str.get(), H5T_CSET_UTF8);
  char* c = nullptr;
  if (H5Aread(at.get(), str.get(), &c) < 0 || c == nullptr)
    throw LoadError(path + ": cannot read attribute '" + key + "'");
  std::string s(c);
  H5free_memory(c);
  return s;
}

}  // namespace gridshield::io
