// SPDX-License-Identifier: MIT
// Offline dataset loading (safetensors, HDF5), episodes, splits, normalisation and windows.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "gridshield/dt/train/dataset.hpp"
#include "gridshield/io/safetensors.hpp"
#if defined(GRIDSHIELD_HAVE_HDF5)
#include "gridshield/io/hdf5_dataset.hpp"
#endif

#include "test_tmp.hpp"

namespace dtt = gridshield::dt::train;
namespace io = gridshield::io;

namespace {

std::string tmp_path(const std::string& name) {
  return gridshield::testing::tmp_file("dt_train_dataset_" + name);
}

/// Three episodes of lengths 5, 7, 4 (S = 2, A = 1) with closed-form contents.
struct Toy {
  std::vector<float> obs, act, rew;
  std::vector<std::uint8_t> term, tout;
  Toy() {
    const int lens[3] = {5, 7, 4};
    for (int e = 0; e < 3; ++e)
      for (int t = 0; t < lens[e]; ++t) {
        obs.push_back(static_cast<float>(e));
        obs.push_back(static_cast<float>(t));
        act.push_back(static_cast<float>(t * t));  // deltas 2t − 1
        rew.push_back(-1.0f);
        term.push_back(e == 0 && t == lens[e] - 1);
        tout.push_back(e != 0 && t == lens[e] - 1);
      }
  }
  void write(const std::string& path) const {
    io::SafetensorsWriter w;
    const std::int64_t n = static_cast<std::int64_t>(act.size());
    w.add<float>("observations", {n, 2}, std::span<const float>(obs));
    w.add<float>("actions", {n, 1}, std::span<const float>(act));
    w.add<float>("rewards", {static_cast<std::int64_t>(rew.size())}, std::span<const float>(rew));
    w.add("terminals", io::DType::BOOL, {n}, std::as_bytes(std::span<const std::uint8_t>(term)));
    w.add<std::uint8_t>("timeouts", {n}, std::span<const std::uint8_t>(tout));
    w.write(path);
  }
};

}  // namespace

TEST_CASE("dt::train::load_dataset_safetensors reads the D4RL keys and finds the episodes") {
  Toy toy;
  const auto path = tmp_path("toy.safetensors");
  toy.write(path);
  const auto d = dtt::load_dataset_safetensors(path);
  CHECK(d.steps == 16);
  CHECK(d.state_dim == 2);
  CHECK(d.act_dim == 1);
  const auto eps = dtt::split_episodes(d);
  REQUIRE(eps.size() == 3);
  CHECK(eps[0].length() == 5);
  CHECK(eps[1].length() == 7);
  CHECK(eps[2].length() == 4);
  CHECK(eps[2].end == 16);
}

TEST_CASE("dt::train::load_dataset_safetensors rejects bad files with the tensor named") {
  const auto path = tmp_path("bad.safetensors");
  SUBCASE("missing tensor") {
    io::SafetensorsWriter w;
    const std::vector<float> v(4, 0.f);
    w.add<float>("observations", {2, 2}, std::span<const float>(v));
    w.write(path);
    CHECK_THROWS_WITH_AS(dtt::load_dataset_safetensors(path),
                         doctest::Contains("missing tensor 'actions'"), gridshield::LoadError);
  }
  SUBCASE("NaN observation") {
    Toy toy;
    toy.obs[3] = std::numeric_limits<float>::quiet_NaN();
    toy.write(path);
    CHECK_THROWS_WITH_AS(dtt::load_dataset_safetensors(path),
                         doctest::Contains("'observations' has a non-finite value at flat index 3"),
                         gridshield::LoadError);
  }
  SUBCASE("length mismatch") {
    Toy toy;
    toy.rew.pop_back();
    toy.write(path);
    CHECK_THROWS_WITH_AS(dtt::load_dataset_safetensors(path),
                         doctest::Contains("'rewards' has 15 values, expected 16"),
                         gridshield::LoadError);
  }
}

TEST_CASE("dt::train::split_80_10_10 partitions episodes deterministically") {
  const auto s = dtt::split_80_10_10(50, 42);
  CHECK(s.train.size() == 40);
  CHECK(s.val.size() == 5);
  CHECK(s.test.size() == 5);
  std::vector<int> seen(50, 0);
  for (const auto* part : {&s.train, &s.val, &s.test})
    for (auto e : *part) ++seen[static_cast<std::size_t>(e)];
  for (int c : seen) CHECK(c == 1);
  CHECK(dtt::split_80_10_10(50, 42).val == s.val);
  CHECK(dtt::split_80_10_10(50, 43).val != s.val);
}

TEST_CASE("dt::train::fit_normalisation and WindowData follow the documented formulas") {
  Toy toy;
  const auto path = tmp_path("toy2.safetensors");
  toy.write(path);
  const auto d = dtt::load_dataset_safetensors(path);
  const auto eps = dtt::split_episodes(d);
  const std::vector<gridshield::Index> train = {0, 1};
  const auto z = dtt::fit_normalisation(d, eps, train);
  // state feature 0 is the episode index over 12 steps: 5 zeros and 7 ones
  const double m0 = 7.0 / 12.0;
  CHECK(z.state_mean[0] == doctest::Approx(m0));
  CHECK(z.state_std[0] == doctest::Approx(std::sqrt(m0 - m0 * m0)));
  // deltas 2t−1 for t = 1..4 and t = 1..6: the largest is 11, the scale 1.1 × 11
  const double dstd = 1.1 * 11.0;
  CHECK(z.action_scale[0] == doctest::Approx(dstd));
  CHECK(z.rtg_scale == doctest::Approx(5.0));  // median |episode return| (nearest rank)
  CHECK(z.best_return == doctest::Approx(-5.0));
  CHECK(z.target_return == doctest::Approx(-4.5));  // above the best return

  dtt::NetDims dims;
  dims.state_dim = 2;
  dims.act_dim = 1;
  dims.context = 4;
  dims.max_timestep = 3;  // exercises the clamp
  const dtt::WindowData w(d, dims, z, eps);
  const auto starts = w.windows(eps, {0, 1, 2});
  CHECK(starts.size() == 2 + 4 + 1);  // (5−4+1) + (7−4+1) + (4−4+1)
  dtt::Batch<double> b(dims, 2);
  const gridshield::Index pick[2] = {starts[2], starts[6]};  // episode 1 at t=0; episode 2 at t=0
  w.fill(b, pick, 2);
  CHECK(b.count == 2);
  CHECK(b.rtg[0] == doctest::Approx(-7.0 / 5.0));  // 7 rewards of −1 remain, scale 5
  CHECK(b.rtg[1] == doctest::Approx(-6.0 / 5.0));
  CHECK(b.timesteps[3] == 2);  // t = 3 clamped to max_timestep − 1
  CHECK(b.targets[0] == 0.0);  // first step of an episode: no delta
  CHECK(b.targets[1] == doctest::Approx(1.0 / dstd));
  CHECK(b.actions[2] == doctest::Approx(3.0 / dstd));  // action token = the same delta
  CHECK(b.states[1] == doctest::Approx((0.0 - z.state_mean[1]) / z.state_std[1]));
}

TEST_CASE("dt::train: absolute action mode, the return quantile and terminal episodes") {
  Toy toy;
  const auto path = tmp_path("toy3.safetensors");
  toy.write(path);
  const auto d = dtt::load_dataset_safetensors(path);
  const auto eps = dtt::split_episodes(d);
  // episode 0 ends terminal (its last step has terminals = 1), 1 and 2 end on a timeout
  CHECK(dtt::non_terminal(d, eps, {0, 1, 2}) == std::vector<gridshield::Index>{1, 2});
  dtt::NormalisationOptions o;
  o.mode = gridshield::dt::ActionMode::absolute;
  const std::vector<gridshield::Index> train = {1, 2};
  const auto z = dtt::fit_normalisation(d, eps, train, o);
  // actions t² for t = 0..6 and 0..3: mean 105 / 11, largest deviation at 36
  const double mean = (0 + 1 + 4 + 9 + 16 + 25 + 36 + 0 + 1 + 4 + 9) / 11.0;
  CHECK(z.action_mean[0] == doctest::Approx(mean));
  CHECK(z.action_scale[0] == doctest::Approx(1.1 * (36.0 - mean)));
  CHECK(z.mode == gridshield::dt::ActionMode::absolute);
  dtt::NetDims dims;
  dims.state_dim = 2;
  dims.act_dim = 1;
  dims.context = 4;
  const dtt::WindowData w(d, dims, z, eps);
  dtt::Batch<double> b(dims, 1);
  const gridshield::Index pick[1] = {w.windows(eps, {1})[3]};  // episode 1, t = 3..6
  w.fill(b, pick, 1);
  for (int k = 0; k < 4; ++k) {
    const double a = (3.0 + k) * (3.0 + k);
    CHECK(b.targets[k] == doctest::Approx((a - mean) / z.action_scale[0]));
    CHECK(b.actions[k] == b.targets[k]);
    CHECK(std::abs(b.targets[k]) < 1.0);  // inside the tanh head
  }
  // returns −7 and −4: the 0.5 quantile (nearest rank, the default) is 4, 0.99 takes 7
  CHECK(z.rtg_scale == doctest::Approx(4.0));
  o.rtg_quantile = 0.5;
  CHECK(dtt::fit_normalisation(d, eps, train, o).rtg_scale == doctest::Approx(4.0));
  o.rtg_quantile = 0.99;
  CHECK(dtt::fit_normalisation(d, eps, train, o).rtg_scale == doctest::Approx(7.0));
  o.rtg_quantile = 0.0;
  CHECK_THROWS_AS(dtt::fit_normalisation(d, eps, train, o), gridshield::ConfigError);
}

#if defined(GRIDSHIELD_HAVE_HDF5)
TEST_CASE("io::load_dataset_hdf5 reads the same dataset as the safetensors form") {
  Toy toy;
  const auto h5 = tmp_path("toy.h5");
  {
    const hid_t f = H5Fcreate(h5.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(f >= 0);
    auto put = [&](const char* name, hid_t type, std::vector<hsize_t> dims, const void* data) {
      const hid_t sp = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
      const hid_t ds = H5Dcreate2(f, name, type, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
      H5Dclose(ds);
      H5Sclose(sp);
    };
    // observations stored as double: the reader converts
    std::vector<double> obs(toy.obs.begin(), toy.obs.end());
    put("observations", H5T_NATIVE_DOUBLE, {16, 2}, obs.data());
    put("actions", H5T_NATIVE_FLOAT, {16, 1}, toy.act.data());
    put("rewards", H5T_NATIVE_FLOAT, {16}, toy.rew.data());
    put("terminals", H5T_NATIVE_UINT8, {16}, toy.term.data());
    // timeouts as an h5py-style bool enum {FALSE = 0, TRUE = 1} over int8
    const hid_t en = H5Tenum_create(H5T_NATIVE_INT8);
    std::int8_t v0 = 0, v1 = 1;
    H5Tenum_insert(en, "FALSE", &v0);
    H5Tenum_insert(en, "TRUE", &v1);
    put("timeouts", en, {16}, toy.tout.data());
    H5Tclose(en);
    H5Fclose(f);
  }
  const auto d = io::load_dataset_hdf5(h5);
  CHECK(d.steps == 16);
  CHECK(d.observations == toy.obs);
  CHECK(d.actions == toy.act);
  CHECK(d.terminals == toy.term);
  CHECK(d.timeouts == toy.tout);
  CHECK(dtt::split_episodes(d).size() == 3);
  CHECK_THROWS_WITH_AS(io::load_dataset_hdf5(tmp_path("does_not_exist.h5")),
                       doctest::Contains("cannot open as HDF5"), gridshield::LoadError);
}
#else
// Built without HDF5: reported as skipped, so the output says this case was not run.
TEST_CASE(
    "io::load_dataset_hdf5 reads the same dataset as the safetensors form [not run: built without "
    "HDF5]" *
    doctest::skip()) {
  MESSAGE("built without HDF5 (GRIDSHIELD_HAVE_HDF5 undefined): nothing to test");
}
#endif

TEST_CASE("dt::train::zero_predictor_mse is the mean squared normalised target") {
  Toy toy;
  const auto path = tmp_path("toy4.safetensors");
  toy.write(path);
  const auto d = dtt::load_dataset_safetensors(path);
  const auto eps = dtt::split_episodes(d);
  const auto z = dtt::fit_normalisation(d, eps, {0, 1, 2});
  dtt::NetDims dims;
  dims.state_dim = 2;
  dims.act_dim = 1;
  dims.context = 4;
  const dtt::WindowData w(d, dims, z, eps);
  // episode 2 (t = 0..3, deltas 0, 1, 3, 5) is exactly one window
  const auto win = w.windows(eps, {2});
  REQUIRE(win.size() == 1);
  const double s = z.action_scale[0];
  CHECK(dtt::zero_predictor_mse(w, dims, win) ==
        doctest::Approx((0.0 + 1.0 + 9.0 + 25.0) / (4.0 * s * s)));
}
