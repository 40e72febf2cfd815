// SPDX-License-Identifier: MIT
// Optional (gridshield::hdf5): reads a D4RL-layout HDF5 offline dataset into dt::train form.
//
// Programs that include this header start with the first-line comment
// `// gridshield: needs-hdf5` so they link gridshield::hdf5 (Debian's libhdf5-dev).
#pragma once

#include <hdf5.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "gridshield/core/error.hpp"
#include "gridshield/dt/train/dataset.hpp"

namespace gridshield::io {

namespace detail {

/// Closes an HDF5 handle on scope exit (so a throw never leaks one).
class H5Handle {
 public:
  H5Handle(hid_t id, herr_t (*close)(hid_t)) noexcept : id_(id), close_(close) {}
  ~H5Handle() {
    if (id_ >= 0) close_(id_);
  }
  H5Handle(const H5Handle&) = delete;
  H5Handle& operator=(const H5Handle&) = delete;
  hid_t get() const noexcept { return id_; }
  bool ok() const noexcept { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

inline std::vector<hsize_t> h5_shape(const std::string& path, const std::string& name, hid_t ds) {
  H5Handle space(H5Dget_space(ds), H5Sclose);
  if (!space.ok()) throw LoadError(path + ": dataset '" + name + "' has no dataspace");
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) throw LoadError(path + ": dataset '" + name + "' has an invalid rank");
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (rank > 0) H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  return dims;
}

/// Reads a numeric dataset converted to float (HDF5 converts F64/ints on read).
inline std::vector<float> h5_floats(const std::string& path, hid_t file, const std::string& name,
                                    std::vector<hsize_t>& shape) {
  H5Handle ds(H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.ok()) throw LoadError(path + ": missing dataset '" + name + "'");
  shape = h5_shape(path, name, ds.get());
  hsize_t n = 1;
  for (auto d : shape) n *= d;
  std::vector<float> v(static_cast<std::size_t>(n));
  if (n > 0 && H5Dread(ds.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
    throw LoadError(path + ": dataset '" + name + "' cannot be read as float");
  return v;
}

/// Reads a flag dataset (h5py bool = 1-byte enum, or any integer/float type) as 0/1 bytes.
inline std::vector<std::uint8_t> h5_flags(const std::string& path, hid_t file,
                                          const std::string& name) {
  H5Handle ds(H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.ok()) throw LoadError(path + ": missing dataset '" + name + "'");
  const auto shape = h5_shape(path, name, ds.get());
  hsize_t n = 1;
  for (auto d : shape) n *= d;
  H5Handle ftype(H5Dget_type(ds.get()), H5Tclose);
  std::vector<std::uint8_t> out(static_cast<std::size_t>(n));
  if (n == 0) return out;
  const H5T_class_t cls = H5Tget_class(ftype.get());
  if (cls == H5T_ENUM || cls == H5T_INTEGER || cls == H5T_BITFIELD) {
    // read in the file's own native layout (enums do not convert to plain integers)
    H5Handle mtype(H5Tget_native_type(ftype.get(), H5T_DIR_ASCEND), H5Tclose);
    const std::size_t sz = H5Tget_size(mtype.get());
    std::vector<unsigned char> raw(static_cast<std::size_t>(n) * sz);
    if (H5Dread(ds.get(), mtype.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, raw.data()) < 0)
      throw LoadError(path + ": dataset '" + name + "' cannot be read");
    for (std::size_t i = 0; i < out.size(); ++i) {
      bool any = false;
      for (std::size_t b = 0; b < sz; ++b) any = any || raw[i * sz + b] != 0;
      out[i] = any ? 1 : 0;
    }
  } else if (cls == H5T_FLOAT) {
    std::vector<float> v(static_cast<std::size_t>(n));
    if (H5Dread(ds.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
      throw LoadError(path + ": dataset '" + name + "' cannot be read");
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = v[i] != 0.0f;
  } else {
    throw LoadError(path + ": dataset '" + name + "' is not boolean, integer or float");
  }
  return out;
}

/// Fills `d.reference_actions` when the dataset type has that member (the DT's loader may
/// add it; until then load_reference_actions_hdf5 reads the array on its own).
template <class D>
void fill_reference_actions(D& d, std::vector<float>&& ref) {
  if constexpr (requires { d.reference_actions = std::move(ref); })
    d.reference_actions = std::move(ref);
}
template <class D>
void fill_reference_rewards(D& d, std::vector<float>&& ref) {
  if constexpr (requires { d.reference_rewards = std::move(ref); })
    d.reference_rewards = std::move(ref);
}

}  // namespace detail

/// @brief Reads `infos/reference_action` (N, A) of a D4RL-layout HDF5 file: the tuned AGC's
///        setpoints beside every action (docs/dataset.md#file-layout), MW, row-major; empty
///        when the file has none (files written before it was recorded).
/// @param steps, act_dim the N and A it must have (the file's `actions`).
/// @throws LoadError naming the file and dataset on a wrong shape or a non-finite value.
inline std::vector<float> load_reference_actions_hdf5(const std::string& path, Index steps,
                                                      Index act_dim) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  detail::H5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) throw LoadError(path + ": cannot open as HDF5");
  const char* name = "infos/reference_action";
  if (H5Lexists(file.get(), "infos", H5P_DEFAULT) <= 0 ||
      H5Lexists(file.get(), name, H5P_DEFAULT) <= 0)
    return {};
  std::vector<hsize_t> shape;
  std::vector<float> v = detail::h5_floats(path, file.get(), name, shape);
  if (shape.size() != 2 || shape[0] != static_cast<hsize_t>(steps) ||
      shape[1] != static_cast<hsize_t>(act_dim))
    throw LoadError(path + ": dataset '" + name + "' is not [" + std::to_string(steps) + ", " +
                    std::to_string(act_dim) + "] (the shape of 'actions')");
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      throw LoadError(path + ": dataset '" + name + "' has a non-finite value at flat index " +
                      std::to_string(i));
  return v;
}

/// @brief Reads `infos/reference_reward` (N) of a D4RL-layout HDF5 file: the tuned AGC's own
///        reward at every step of the same episode (gen_dataset --reference-rewards,
///        docs/dataset.md#file-layout); empty when the file has none.
/// @throws LoadError naming the file and dataset on a wrong shape or a non-finite value.
inline std::vector<float> load_reference_rewards_hdf5(const std::string& path, Index steps) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  detail::H5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) throw LoadError(path + ": cannot open as HDF5");
  const char* name = "infos/reference_reward";
  if (H5Lexists(file.get(), "infos", H5P_DEFAULT) <= 0 ||
      H5Lexists(file.get(), name, H5P_DEFAULT) <= 0)
    return {};
  std::vector<hsize_t> shape;
  std::vector<float> v = detail::h5_floats(path, file.get(), name, shape);
  if (shape.size() != 1 || shape[0] != static_cast<hsize_t>(steps))
    throw LoadError(path + ": dataset '" + name + "' is not [" + std::to_string(steps) +
                    "] (one per step)");
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      throw LoadError(path + ": dataset '" + name + "' has a non-finite value at flat index " +
                      std::to_string(i));
  return v;
}

/// @brief Reads `observations` (N, S), `actions` (N, A), `rewards` (N), `terminals` (N) and
///        `timeouts` (N) from the root group of a D4RL-layout HDF5 file
///        (docs/dataset.md#file-layout; `infos/...` and attributes are not needed for training and
///        are ignored, except `infos/reference_action`, which fills the result's
///        `reference_actions` when dt::train::OfflineDataset has that member; otherwise read it
///        with load_reference_actions_hdf5; likewise `infos/reference_reward`; and
///        `infos/physical_equivalents`, the plant variant of every step, where the file has it).
/// @throws LoadError naming the file and dataset (missing, wrong rank or length, non-finite).
inline dt::train::OfflineDataset load_dataset_hdf5(const std::string& path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors become LoadError, not stderr noise
  detail::H5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) throw LoadError(path + ": cannot open as HDF5");
  dt::train::OfflineDataset d;
  d.source = path;
  std::vector<hsize_t> so, sa, sr;
  d.observations = detail::h5_floats(path, file.get(), "observations", so);
  d.actions = detail::h5_floats(path, file.get(), "actions", sa);
  d.rewards = detail::h5_floats(path, file.get(), "rewards", sr);
  if (so.size() != 2) throw LoadError(path + ": dataset 'observations' is not [N, S]");
  if (sa.size() != 2 || sa[0] != so[0])
    throw LoadError(path + ": dataset 'actions' is not [" + std::to_string(so[0]) + ", A]");
  d.steps = static_cast<Index>(so[0]);
  d.state_dim = static_cast<Index>(so[1]);
  d.act_dim = static_cast<Index>(sa[1]);
  d.terminals = detail::h5_flags(path, file.get(), "terminals");
  d.timeouts = detail::h5_flags(path, file.get(), "timeouts");
  d.validate();
  detail::fill_reference_actions(d, load_reference_actions_hdf5(path, d.steps, d.act_dim));
  detail::fill_reference_rewards(d, load_reference_rewards_hdf5(path, d.steps));
  if (H5Lexists(file.get(), "infos", H5P_DEFAULT) > 0 &&
      H5Lexists(file.get(), "infos/physical_equivalents", H5P_DEFAULT) > 0) {
    d.physical_equivalents = detail::h5_flags(path, file.get(), "infos/physical_equivalents");
    d.validate();  // its length
  }
  return d;
}

}  // namespace gridshield::io
