// SPDX-License-Identifier: MIT
// data/generator.hpp: randomisation ranges honoured, H_sys hit through the plant's own
// inertia summary, 1 thread == 2 threads bit for bit, rewards consistent with reward(),
// per-episode plant variants, safetensors and HDF5 round trips through the train engineer's
// readers.
#include <doctest/doctest.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "gridshield/data/generator.hpp"
#include "gridshield/dt/train/dataset.hpp"
#ifdef GRIDSHIELD_HAVE_HDF5
#include "gridshield/io/hdf5_dataset_writer.hpp"
#endif

#include "test_tmp.hpp"

using namespace gridshield;

namespace {
data::GeneratorConfig small_cfg() {
  data::GeneratorConfig g;
  g.total_steps = 150;
  g.episode_steps = 50;  // 3 episodes of 5 s
  return g;
}
const data::Dataset& small1() {
  static const data::Dataset d = data::generate(small_cfg(), 1);
  return d;
}
std::string tmp(const char* name) {
  return gridshield::testing::tmp_file(std::string("test_generator_") + name);
}
template <class T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}
}  // namespace

TEST_CASE("plan: every draw inside its docs/dataset.md#episodes range, and the ranges are used") {
  data::GeneratorConfig g;
  g.total_steps = 400 * 300;
  const auto& net = power::npcc140_network();
  const auto eps = data::plan_episodes(g, net);
  REQUIRE(eps.size() == 300);
  auto in = [](double x, data::Range r) { return x >= r.lo && x <= r.hi; };
  double lo[6] = {1e9, 1e9, 1e9, 1e9, 1e9, 1e9}, hi[6] = {-1e9, -1e9, -1e9, -1e9, -1e9, -1e9};
  for (const auto& p : eps) {
    const double v[6] = {p.load_scale, p.h_sys_target_s, p.damping_scale, p.kp, p.ki, p.kd};
    const data::Range r[6] = {g.load_scale, g.h_sys_s, g.damping_scale, g.kp, g.ki, g.kd};
    for (int k = 0; k < 6; ++k) {
      CHECK(in(v[k], r[k]));
      lo[k] = std::min(lo[k], (v[k] - r[k].lo) / (r[k].hi - r[k].lo));
      hi[k] = std::max(hi[k], (v[k] - r[k].lo) / (r[k].hi - r[k].lo));
    }
    CHECK(p.steps == 400);
    CHECK(p.events.size() >= 1);
    CHECK(p.events.size() <= 3);
    for (const auto& e : p.events) {
      CHECK(e.kind == power::dynamics::EventKind::load_step);
      CHECK(std::abs(e.p_mw) >= 50.0 * p.load_scale - 1e-9);
      CHECK(std::abs(e.p_mw) <= 300.0 * p.load_scale + 1e-9);
      CHECK(e.t_s >= 1.0);
      CHECK(e.t_s <= 32.0);
      CHECK(net.buses[static_cast<std::size_t>(e.index)].load_p_mw > 0.0);
    }
  }
  for (int k = 0; k < 6; ++k) {  // 300 uniform draws reach within 2 % of both ends
    CHECK(lo[k] < 0.02);
    CHECK(hi[k] > 0.98);
  }
  // the draw depends on the seed only, not on the total length
  data::GeneratorConfig g2 = g;
  g2.total_steps = 1000;
  const auto eps2 = data::plan_episodes(g2, net);
  REQUIRE(eps2.size() == 3);
  CHECK(eps2[2].steps == 200);
  CHECK(eps2[1].kp == eps[1].kp);
  CHECK(eps2[1].ou_seed == eps[1].ou_seed);
  g2.seed = 31415;
  CHECK(data::plan_episodes(g2, net)[1].kp != eps[1].kp);
  data::GeneratorConfig bad = g;
  bad.kp = {0.9, 0.3};
  CHECK_THROWS_AS(data::plan_episodes(bad, net), ConfigError);
  bad = g;
  bad.total_steps = 0;
  CHECK_THROWS_AS(data::plan_episodes(bad, net), ConfigError);
}

TEST_CASE("plan: physical_fraction draws each episode's plant variant last, leaving the rest") {
  data::GeneratorConfig g;
  g.total_steps = 400 * 300;
  g.behaviour_weight = {1, 1, 0, 1, 0};
  g.max_load_ramps = 2;
  const auto& net = power::npcc140_network();
  const auto base = data::plan_episodes(g, net);
  data::GeneratorConfig gh = g;
  gh.physical_fraction = 0.5;
  const auto half = data::plan_episodes(gh, net);
  REQUIRE(half.size() == base.size());
  int phys = 0;
  for (std::size_t e = 0; e < base.size(); ++e) {
    CHECK_FALSE(base[e].physical_equivalents);
    phys += half[e].physical_equivalents;
    // every other draw is the same with and without the variant draw
    CHECK(half[e].load_scale == base[e].load_scale);
    CHECK(half[e].ou_seed == base[e].ou_seed);
    CHECK(half[e].behaviour == base[e].behaviour);
    CHECK(half[e].behaviour_seed == base[e].behaviour_seed);
    REQUIRE(half[e].ramps.size() == base[e].ramps.size());
    for (std::size_t j = 0; j < base[e].ramps.size(); ++j)
      CHECK(half[e].ramps[j].p_mw == base[e].ramps[j].p_mw);
  }
  // 300 fair draws: 150 +- 3 sigma (8.7)
  CHECK(phys > 124);
  CHECK(phys < 176);
  gh.physical_fraction = 1.0;
  for (const auto& p : data::plan_episodes(gh, net)) CHECK(p.physical_equivalents);
  gh.physical_fraction = 0.0;
  gh.physical_equivalents = true;  // the whole-file switch puts every episode there
  for (const auto& p : data::plan_episodes(gh, net)) CHECK(p.physical_equivalents);
  for (double bad : {-0.1, 1.5, std::nan("")}) {
    gh.physical_fraction = bad;
    CHECK_THROWS_WITH_AS(data::plan_episodes(gh, net), doctest::Contains("physical_fraction"),
                         ConfigError);
  }
}

TEST_CASE("generate: a mixed-variant file runs each episode on its own plant and records it") {
  data::GeneratorConfig g;
  g.total_steps = 120;
  g.episode_steps = 30;  // 4 short episodes
  g.physical_fraction = 0.5;
  // a data seed whose 4 episodes hold both variants (the plan is cheap, no simulation)
  const auto& net = power::npcc140_network();
  for (;; ++g.seed) {
    int n = 0;
    for (const auto& p : data::plan_episodes(g, net)) n += p.physical_equivalents;
    if (n > 0 && n < 4) break;
  }
  const auto d = data::generate(g, 2);
  REQUIRE(d.physical.size() == static_cast<std::size_t>(d.steps));
  for (const auto& p : d.episodes) {
    // the episode's plant is the variant's: its H_sys before the inertia scale says so
    const power::Npcc140Plant plant(data::plant_config(g, p.load_scale, p.physical_equivalents));
    CHECK(p.h_sys_base_s == doctest::Approx(plant.inertia_after().h_sys_genrou_s));
    for (Index t = p.begin; t < p.begin + p.steps_done; ++t)
      CHECK(d.physical[static_cast<std::size_t>(t)] == (p.physical_equivalents ? 1 : 0));
  }
  // the two variants' GENROU inertia differs, so the check above can tell them apart
  CHECK(power::Npcc140Plant(data::plant_config(g, 1.0, true)).inertia_after().h_sys_genrou_s !=
        doctest::Approx(
            power::Npcc140Plant(data::plant_config(g, 1.0, false)).inertia_after().h_sys_genrou_s));
  // the trainer's reader gets the per-step variant; the episode table has it too
  const std::string path = tmp("mixed_variants.safetensors");
  data::write_dataset_safetensors(d, path, data::provenance(g));
  const auto r = dt::train::load_dataset_safetensors(path);
  CHECK(same_bytes(r.physical_equivalents, d.physical));
  const auto f = io::SafetensorsFile::read(path);
  const auto col = f.to_vector<std::uint8_t>("episodes/physical_equivalents");
  REQUIRE(col.size() == d.episodes.size());
  for (std::size_t e = 0; e < col.size(); ++e)
    CHECK(col[e] == (d.episodes[e].physical_equivalents ? 1 : 0));
  CHECK(f.metadata().at("plant.physical_fraction").rfind("0.5 ", 0) == 0);
  std::remove(path.c_str());
}

TEST_CASE("generate: H_sys equals the drawn target (checked by the plant's own summary)") {
  const auto& d = small1();
  REQUIRE(d.episodes.size() == 3);
  const auto& p = d.episodes[1];
  CHECK(p.h_sys_s == doctest::Approx(p.h_sys_target_s).epsilon(1e-12));
  auto cfg = data::plant_config(small_cfg(), p);
  cfg.inertia_scale = p.inertia_scale;  // the configured route must give the same H_sys
  const power::Npcc140Plant plant(cfg);
  CHECK(plant.inertia_after().h_sys_genrou_s == doctest::Approx(p.h_sys_target_s).epsilon(1e-9));
  CHECK(
      p.h_sys_base_s ==
      doctest::Approx(
          power::Npcc140Plant(data::plant_config(small_cfg(), p)).inertia_after().h_sys_genrou_s));
  CHECK(p.h_sys_target_s >= 3.0);
  CHECK(p.h_sys_target_s <= 8.0);
}

TEST_CASE("generate: layout, flags, split and rewards consistent with reward()") {
  const auto& d = small1();
  REQUIRE(d.steps == 150);
  CHECK(d.state_dim == 708);
  CHECK(d.act_dim == 48);
  for (Index t = 0; t < d.steps; ++t) {
    CHECK(d.terminals[t] == 0);
    CHECK(d.timeouts[t] == ((t % 50) == 49 ? 1 : 0));
    CHECK(d.episode_id[t] == t / 50);
    CHECK(d.step_in_episode[t] == t % 50);
    CHECK(d.split[t] == d.episode_split[static_cast<std::size_t>(t / 50)]);
  }
  // 3 episodes: split_80_10_10 gives 2 train, 1 validation, 0 test
  int n[3] = {0, 0, 0};
  for (auto s : d.episode_split) ++n[s];
  CHECK(n[0] == 2);
  CHECK(n[1] == 1);
  CHECK(n[2] == 0);
  // the stored reward is reward(s_t, a_t) of the stored (double) values, to float precision,
  // with the violations of the episode's first observation tolerated
  const auto rm = data::reward_model_for(small_cfg());
  for (Index t : {0, 37, 149}) {
    const VecX o = Eigen::Map<const Eigen::VectorXf>(&d.observations[t * 708], 708).cast<double>();
    const VecX a = Eigen::Map<const Eigen::VectorXf>(&d.actions[t * 48], 48).cast<double>();
    const VecX o0 =
        Eigen::Map<const Eigen::VectorXf>(&d.observations[(t / 50) * 50 * 708], 708).cast<double>();
    data::RewardModel erm = rm;
    data::tolerate_base_case(erm, o0);
    CHECK(d.rewards[t] == doctest::Approx(data::reward(erm, o, a)).epsilon(1e-4));
    // without the tolerance the base case's own voltage violations would dominate
    CHECK(data::reward(rm, o, a) < d.rewards[t]);
    CHECK(d.f_coi_hz[t] == doctest::Approx(o[280]));
  }
  // the data move: load steps and noise give a non-zero frequency excursion and differing actions
  float fdev = 0;
  for (float f : d.f_coi_hz) fdev = std::max(fdev, std::abs(f - 60.0f));
  CHECK(fdev > 1e-4f);
  CHECK(d.actions[10 * 48] != d.actions[11 * 48]);
  for (float r : d.rewards) CHECK(r < 0.0f);
}

TEST_CASE("generate: 1 thread and 2 threads give bit-identical arrays") {
  const auto& a = small1();
  const data::Dataset b = data::generate(small_cfg(), 2);
  CHECK(same_bytes(a.observations, b.observations));
  CHECK(same_bytes(a.actions, b.actions));
  CHECK(same_bytes(a.rewards, b.rewards));
  CHECK(same_bytes(a.terminals, b.terminals));
  CHECK(same_bytes(a.timeouts, b.timeouts));
  CHECK(same_bytes(a.split, b.split));
}

TEST_CASE("safetensors round trip through dt::train::load_dataset_safetensors") {
  const auto& d = small1();
  const std::string path = tmp("test_data_roundtrip.safetensors");
  data::write_dataset_safetensors(d, path, data::provenance(small_cfg()));
  const auto r = dt::train::load_dataset_safetensors(path);
  CHECK(r.steps == d.steps);
  CHECK(r.state_dim == 708);
  CHECK(r.act_dim == 48);
  CHECK(same_bytes(r.observations, d.observations));
  CHECK(same_bytes(r.actions, d.actions));
  CHECK(same_bytes(r.rewards, d.rewards));
  CHECK(same_bytes(r.terminals, d.terminals));
  CHECK(same_bytes(r.timeouts, d.timeouts));
  CHECK(dt::train::split_episodes(r).size() == 3);
  const auto f = io::SafetensorsFile::read(path);
  CHECK(f.to_vector<std::int32_t>("infos/episode_id")[120] == 2);
  CHECK(f.info("episodes/kp").shape == std::vector<std::int64_t>{3});
  std::remove(path.c_str());
}

#ifdef GRIDSHIELD_HAVE_HDF5
TEST_CASE("HDF5 round trip through io::load_dataset_hdf5, with provenance attributes") {
  const auto& d = small1();
  const std::string path = tmp("test_data_roundtrip.h5");
  auto attrs = data::provenance(small_cfg());
  attrs["git_commit"] = "test";
  for (int gz : {0, 1}) {
    io::write_dataset_hdf5(d, path, attrs, gz);
    const auto r = io::load_dataset_hdf5(path);
    CHECK(r.steps == d.steps);
    CHECK(r.state_dim == 708);
    CHECK(same_bytes(r.observations, d.observations));
    CHECK(same_bytes(r.actions, d.actions));
    CHECK(same_bytes(r.rewards, d.rewards));
    CHECK(same_bytes(r.terminals, d.terminals));
    CHECK(same_bytes(r.timeouts, d.timeouts));
    CHECK(same_bytes(r.physical_equivalents, d.physical));  // every step as given here
    CHECK(r.physical_equivalents.size() == static_cast<std::size_t>(d.steps));
    CHECK(dt::train::split_episodes(r).size() == 3);
    CHECK(io::read_hdf5_string_attribute(path, "seed") == "42");
    CHECK(io::read_hdf5_string_attribute(path, "git_commit") == "test");
    CHECK(io::read_hdf5_string_attribute(path, "plant.low_inertia_level") == "0.3");
    CHECK(io::read_hdf5_string_attribute(path, "absent").empty());
  }
  CHECK_THROWS_AS(io::write_dataset_hdf5(d, "/nonexistent-dir/x.h5", attrs), LoadError);
  std::remove(path.c_str());
}
#else
// Built without HDF5: reported as skipped, so the output says this case was not run.
TEST_CASE(
    "HDF5 round trip through io::load_dataset_hdf5, with provenance attributes [not run: built "
    "without HDF5]" *
    doctest::skip()) {
  MESSAGE("built without HDF5 (GRIDSHIELD_HAVE_HDF5 undefined): nothing to test");
}
#endif
