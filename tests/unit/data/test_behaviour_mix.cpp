// SPDX-License-Identifier: MIT
// data/behaviour_mix.hpp and the generator's mix, ramps and reference actions: the reference
// equals the action when the behaviour is the noise-free tuned AGC, and otherwise is the tuned
// AGC's increment recomputed here from the recorded observations (docs/controllers.md#agc, not
// control::PidAgc); the documented selection rule; random AGC gains certified and inside their
// ranges; ramps as staircases; legacy draws independent of the mix; per-episode outcomes
// recomputed from the stored steps; HDF5 round trip of infos/reference_action and old files.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "gridshield/concepts/policy.hpp"
#include "gridshield/data/behaviour_mix.hpp"
#include "gridshield/data/generator.hpp"
#include "gridshield/npcc/tuned_agc.hpp"
#ifdef GRIDSHIELD_HAVE_HDF5
#include "gridshield/io/hdf5_dataset_writer.hpp"
#endif

#include "test_tmp.hpp"

using namespace gridshield;

static_assert(PolicyFor<data::MixBehaviour, power::Npcc140Plant>);

namespace test_behaviour_mix {
data::GeneratorConfig one_kind(data::BehaviourKind k, double noise, int episodes, int steps) {
  data::GeneratorConfig g;
  g.total_steps = static_cast<Index>(episodes) * steps;
  g.episode_steps = steps;
  g.behaviour_weight = {0, 0, 0, 0, 0};
  g.behaviour_weight[static_cast<std::size_t>(k)] = 1;
  g.noise_probability = {1, noise, noise, noise, noise};
  return g;
}
/// The as-given 30 % entry of npcc/tuned_agc.hpp (the generator's default variant).
const npcc::TunedAgcGains& tuned_30() {
  for (const auto& t : npcc::kTunedAgc)
    if (!t.physical_equivalents && t.low_inertia_level == 0.30) return t;
  FAIL("no as-given 30 % entry");
  return npcc::kTunedAgc[0];
}
}  // namespace test_behaviour_mix

TEST_CASE("data::generate: the reference equals the action when the behaviour is the tuned AGC") {
  using namespace test_behaviour_mix;
  const auto g = one_kind(data::BehaviourKind::tuned_agc, 0.0, 2, 60);
  const data::Dataset d = data::generate(g, 2);
  REQUIRE(d.steps == 120);
  REQUIRE(d.reference_actions.size() == d.actions.size());
  for (const auto& p : d.episodes) {
    CHECK(p.behaviour == data::BehaviourKind::tuned_agc);
    CHECK_FALSE(p.exploration_noise);
    CHECK(p.agc_kp == tuned_30().kp);
    CHECK(p.agc_ki == tuned_30().ki);
    CHECK(p.agc_filter_s == tuned_30().filter_s);
  }
  std::size_t differ = 0;
  for (std::size_t i = 0; i < d.actions.size(); ++i)
    differ += d.actions[i] != d.reference_actions[i];
  CHECK(differ == 0);
  // the AGC acted (the load steps moved it), so the equality is not that of two constants
  float moved = 0;
  for (Index t = 1; t < d.steps; ++t)
    for (Index j = 0; j < 48; ++j)
      moved = std::max(moved, std::abs(d.actions[t * 48 + j] - d.actions[j]));
  CHECK(moved > 1.0f);
  // with exploration noise the action leaves the reference
  const data::Dataset n = data::generate(one_kind(data::BehaviourKind::tuned_agc, 1.0, 1, 60), 1);
  double gap = 0;
  for (std::size_t i = 0; i < n.actions.size(); ++i)
    gap = std::max(gap, static_cast<double>(std::abs(n.actions[i] - n.reference_actions[i])));
  CHECK(n.episodes[0].exploration_noise);
  CHECK(gap > 1.0);
}

TEST_CASE("data::generate: the reference is the tuned AGC's increment on the applied action") {
  // Legacy PID + OU behaviour: the actions differ from the AGC's. Per area a and step t >= 1,
  // docs/controllers.md#agc: e = ACE_a + 10 (B_plant - B_a)(f - 60), filtered
  // ē_t = ē_{t-1} + α (e_t - ē_{t-1}), ē_0 = e_0, α = 1 - exp(-dt / T_f), and
  // Σ_{i in a} (ref_t,i - a_{t-1,i}) = -(kp (ē_t - ē_{t-1}) + ki dt ē_t) where no unit of the
  // area sits at a limit (then the participation shares sum to 1).
  using namespace test_behaviour_mix;
  data::GeneratorConfig g;
  g.total_steps = 80;
  g.episode_steps = 80;
  const data::Dataset d = data::generate(g, 1);
  const auto& p = d.episodes[0];
  REQUIRE(p.behaviour == data::BehaviourKind::pid_ou);
  power::Npcc140Plant plant(data::plant_config(g, p));
  plant.set_inertia_damping_scale(p.inertia_scale, p.damping_scale);
  const VecX beta_bias = npcc::frequency_response_bias_mw_per_0p1hz(plant);
  const auto& tg = tuned_30();
  const double dt = 0.1, alpha = 1.0 - std::exp(-dt / tg.filter_s);
  const Index ace = 702, f = 280;
  std::vector<double> filt(6), prev(6);
  int checked = 0, skipped = 0;
  double worst = 0;
  for (Index t = 0; t < d.steps; ++t) {
    const float* o = &d.observations[t * 708];
    for (Index a = 0; a < 6; ++a) {
      const double e =
          o[ace + a] + 10.0 * (plant.config().ace_bias_mw_per_0p1hz - beta_bias[a]) * (o[f] - 60.0);
      prev[a] = filt[a];
      filt[a] = t == 0 ? e : filt[a] + alpha * (e - filt[a]);
    }
    if (t == 0) continue;
    for (Index a = 0; a < 6; ++a) {
      double sum = 0;
      bool free = true;
      for (Index i = 0; i < 48; ++i) {
        if (plant.unit_area()[static_cast<std::size_t>(i)] != a) continue;
        const double r = d.reference_actions[t * 48 + i], last = d.actions[(t - 1) * 48 + i];
        sum += r - last;
        if (r <= plant.p_min_mw()[i] + 1e-3 || r >= plant.p_max_mw()[i] - 1e-3 ||
            last <= plant.p_min_mw()[i] + 1e-3 || last >= plant.p_max_mw()[i] - 1e-3)
          free = false;
      }
      if (!free) {
        ++skipped;
        continue;
      }
      const double want = -(tg.kp * (filt[a] - prev[a]) + tg.ki * dt * filt[a]);
      worst = std::max(worst, std::abs(sum - want));
      CHECK(sum == doctest::Approx(want).epsilon(1e-3).scale(50.0));
      ++checked;
    }
  }
  INFO("worst |error| " << worst << " MW; areas at a limit skipped " << skipped);
  CHECK(checked > 6 * 70);
  // and the AGC did not simply repeat the action (the PID and the AGC differ)
  double diff = 0;
  for (std::size_t i = 0; i < d.actions.size(); ++i)
    diff = std::max(diff, static_cast<double>(std::abs(d.actions[i] - d.reference_actions[i])));
  CHECK(diff > 1.0);
}

TEST_CASE("data::plan_episodes: the behaviour rule, noise draws and legacy draws unchanged") {
  const auto& net = power::npcc140_network();
  data::GeneratorConfig legacy;
  legacy.total_steps = 400 * 400;
  data::GeneratorConfig mix = legacy;
  mix.behaviour_weight = {0, 1, 1, 2, 0};  // tuned 1/4, random 1/4, lqr 1/2
  mix.noise_probability = {1, 0.5, 0.5, 0.25, 0.5};
  mix.min_load_steps = 2;
  mix.max_load_steps = 2;
  mix.min_load_ramps = 1;
  mix.max_load_ramps = 2;
  const auto a = data::plan_episodes(legacy, net), b = data::plan_episodes(mix, net);
  REQUIRE(a.size() == 400);
  int count[5] = {0, 0, 0, 0, 0}, noisy[5] = {0, 0, 0, 0, 0};
  for (std::size_t e = 0; e < a.size(); ++e) {
    CHECK(a[e].behaviour == data::BehaviourKind::pid_ou);
    CHECK(a[e].exploration_noise);
    CHECK(a[e].ramps.empty());
    // the legacy draws come first, so the mix changes none of them
    CHECK(b[e].kp == a[e].kp);
    CHECK(b[e].ou_seed == a[e].ou_seed);
    CHECK(b[e].damping_scale == a[e].damping_scale);
    const auto k = static_cast<std::size_t>(b[e].behaviour);
    ++count[k];
    noisy[k] += b[e].exploration_noise;
    CHECK(b[e].events.size() == 2);
    CHECK(b[e].ramps.size() >= 1);
    CHECK(b[e].ramps.size() <= 2);
    for (const auto& r : b[e].ramps) {
      CHECK(std::abs(r.p_mw) >= 100.0 * b[e].load_scale - 1e-9);
      CHECK(std::abs(r.p_mw) <= 400.0 * b[e].load_scale + 1e-9);
      CHECK(r.duration_s >= 5.0 - 1e-9);
      CHECK(r.duration_s <= 20.0 + 1e-9);
      CHECK(r.t_s >= 1.0);
      CHECK(r.t_s + r.duration_s <= 32.0 + 0.1);
      CHECK(net.buses[static_cast<std::size_t>(r.bus)].load_p_mw > 0.0);
    }
  }
  // binomial: 400 draws, p = 1/4 has std 8.7, p = 1/2 std 10 (4 std bands)
  CHECK(count[0] == 0);
  CHECK(count[4] == 0);
  CHECK(std::abs(count[1] - 100) < 35);
  CHECK(std::abs(count[2] - 100) < 35);
  CHECK(std::abs(count[3] - 200) < 40);
  CHECK(std::abs(noisy[1] - 0.5 * count[1]) < 4 * std::sqrt(0.25 * count[1]));
  CHECK(std::abs(noisy[3] - 0.25 * count[3]) < 4 * std::sqrt(0.1875 * count[3]));
  // the rule of the file comment on one episode: u < cumulative weight / total
  {
    std::mt19937_64 r(data::episode_seed(mix.seed, 7));
    for (int i = 0; i < 6; ++i) r();                   // six legacy uniforms
    r();                                               // the OU seed
    const int n = data::detail::uniform_int(r, 2, 2);  // load step count
    for (int j = 0; j < n; ++j) {                      // bus, time, sign, size
      r();
      r();
      r();
      r();
    }
    const double u = data::detail::u01(r) * 4.0;
    const int want = u < 1 ? 1 : (u < 2 ? 2 : 3);
    CHECK(static_cast<int>(b[7].behaviour) == want);
  }
}

TEST_CASE("data::ramp_events: a staircase summing to the ramp, inside its window") {
  data::LoadRamp lr;
  lr.bus = 3;
  lr.t_s = 2.0;
  lr.duration_s = 7.2;
  lr.p_mw = 360.0;
  lr.q_mvar = 36.0;
  const auto ev = data::ramp_events(lr, 0.5);
  REQUIRE(ev.size() == 15);  // ceil(7.2 / 0.5)
  double p = 0, q = 0;
  for (std::size_t j = 0; j < ev.size(); ++j) {
    p += ev[j].p_mw;
    q += ev[j].q_mvar;
    CHECK(ev[j].index == 3);
    CHECK(ev[j].t_s >= 2.0);
    CHECK(ev[j].t_s < 9.2);
    if (j) CHECK(ev[j].t_s - ev[j - 1].t_s == doctest::Approx(7.2 / 15));
  }
  CHECK(p == doctest::Approx(360.0));
  CHECK(q == doctest::Approx(36.0));
  lr.duration_s = 0.0;
  CHECK(data::ramp_events(lr, 0.5).size() == 1);
}

TEST_CASE("data::generate: every expert runs; random AGC gains certified and in range") {
  using namespace test_behaviour_mix;
  using K = data::BehaviourKind;
  for (K k : {K::random_agc, K::lqr_ace, K::mpc}) {
    CAPTURE(data::to_string(k));
    auto g = one_kind(k, 0.0, 1, 40);
    g.min_load_ramps = g.max_load_ramps = 1;
    const data::Dataset d = data::generate(g, 1);
    REQUIRE(d.episodes.size() == 1);
    const auto& p = d.episodes[0];
    CHECK_FALSE(p.terminal);
    CHECK(p.steps_done == 40);
    CHECK(p.ramps.size() == 1);
    // outcomes recomputed from the stored steps
    double ret = 0, ace = 0;
    for (Index t = 0; t < d.steps; ++t) {
      ret += d.rewards[t];
      for (Index a = 0; a < 6; ++a) ace += std::abs(d.observations[t * 708 + 702 + a]) * 0.1;
    }
    CHECK(p.episode_return == doctest::Approx(ret).epsilon(1e-5));
    CHECK(p.ace_integral_mw_s == doctest::Approx(ace).epsilon(1e-5));
    CHECK(p.ace_beta_integral_mw_s > 0.0);
    if (k == K::random_agc) {
      const auto& rc = g.random_agc;
      if (p.behaviour == K::random_agc) {
        CHECK(p.certify_tries >= 1);
        CHECK(p.agc_kp >= rc.kp_lo);
        CHECK(p.agc_kp <= rc.kp_hi);
        CHECK(p.agc_ki >= rc.ki_lo);
        CHECK(p.agc_ki <= rc.ki_hi);
        CHECK(p.agc_filter_s >= rc.filter_lo_s);
        CHECK(p.agc_filter_s <= rc.filter_hi_s);
        // the full certificate (npcc::make_fallback) accepts the same gains on the same plant
        power::Npcc140Plant plant(data::plant_config(g, p));
        plant.set_inertia_damping_scale(p.inertia_scale, p.damping_scale);
        npcc::ShieldSettings s;
        s.agc = npcc::tuned_agc_config(plant);
        s.agc->kp = p.agc_kp;
        s.agc->ki = p.agc_ki;
        s.agc->filter_s = p.agc_filter_s;
        CHECK_NOTHROW(npcc::make_fallback(plant, s));
      } else {
        CHECK(p.behaviour == K::tuned_agc);
        CHECK(p.certify_tries == rc.max_tries);
      }
    } else {
      CHECK(p.behaviour == k);
      CHECK(std::isnan(p.agc_kp));
    }
  }
}

TEST_CASE("data::random AGC: a gain range no draw survives falls back to the tuned AGC") {
  using namespace test_behaviour_mix;
  auto g = one_kind(data::BehaviourKind::random_agc, 0.0, 1, 5);
  // kp 1.9..2 on raw-ish ACE (T_f 0.1 s) every step: the paper's lesson, damping taken away
  g.random_agc.kp_lo = 1.9;
  g.random_agc.kp_hi = 2.0;
  g.random_agc.ki_lo = 1.9;
  g.random_agc.ki_hi = 2.0;
  g.random_agc.filter_lo_s = 0.1;
  g.random_agc.filter_hi_s = 0.1;
  g.random_agc.max_tries = 2;
  const data::Dataset d = data::generate(g, 1);
  const auto& p = d.episodes[0];
  INFO("kind " << data::to_string(p.behaviour) << ", tries " << p.certify_tries);
  CHECK(p.behaviour == data::BehaviourKind::tuned_agc);
  CHECK(p.certify_tries == 2);
  CHECK(p.agc_kp == tuned_30().kp);
}

TEST_CASE(
    "[gridshield.config_error] data::GeneratorConfig: bad mix, noise and ramp settings are named") {
  const auto& net = power::npcc140_network();
  data::GeneratorConfig g;
  g.total_steps = 10;
  auto bad = g;
  bad.behaviour_weight = {0, 0, 0, 0, 0};
  CHECK_THROWS_WITH_AS(
      data::plan_episodes(bad, net),
      "[gridshield.config_error] data::GeneratorConfig.behaviour_weight: at least one must be > 0",
      ConfigError);
  bad = g;
  bad.behaviour_weight[3] = -1;
  CHECK_THROWS_WITH_AS(data::plan_episodes(bad, net),
                       "[gridshield.config_error] data::GeneratorConfig.behaviour_weight[lqr_ace] "
                       "must be finite and >= 0",
                       ConfigError);
  bad = g;
  bad.noise_probability[4] = 1.5;
  CHECK_THROWS_WITH_AS(
      data::plan_episodes(bad, net),
      "[gridshield.config_error] data::GeneratorConfig.noise_probability[mpc] must lie in [0, 1]",
      ConfigError);
  bad = g;
  bad.min_load_ramps = 3;
  bad.max_load_ramps = 1;
  CHECK_THROWS_WITH_AS(
      data::plan_episodes(bad, net),
      "[gridshield.config_error] data::GeneratorConfig: need 0 <= min_load_ramps <= max_load_ramps",
      ConfigError);
  bad = g;
  bad.load_ramp_s = {std::nan(""), 3};
  CHECK_THROWS_WITH_AS(
      data::plan_episodes(bad, net),
      "[gridshield.config_error] data::GeneratorConfig.load_ramp_s must be a finite [lo, hi]",
      ConfigError);
  bad = g;
  bad.random_agc.kp_lo = 0;
  CHECK_THROWS_AS(data::plan_episodes(bad, net), ConfigError);
  CHECK(data::behaviour_from_string("mpc") == data::BehaviourKind::mpc);
  CHECK_FALSE(data::behaviour_from_string("pid").has_value());
  CHECK(data::behaviour_code_map() == "0 pid_ou, 1 tuned_agc, 2 random_agc, 3 lqr_ace, 4 mpc");
}

#ifdef GRIDSHIELD_HAVE_HDF5
TEST_CASE("io::load_reference_actions_hdf5: round trip, absent in old files, bad shape named") {
  using namespace test_behaviour_mix;
  data::Dataset d = data::generate(one_kind(data::BehaviourKind::tuned_agc, 1.0, 1, 20), 1);
  const std::string path = testing::tmp_file("test_behaviour_mix_ref.h5");
  io::write_dataset_hdf5(d, path, data::provenance(data::GeneratorConfig{}));
  const auto r = io::load_reference_actions_hdf5(path, d.steps, d.act_dim);
  CHECK(r == d.reference_actions);
  // load_dataset_hdf5 fills the field where dt::train::OfflineDataset has it
  const auto ref_of = [](const auto& x) {
    if constexpr (requires { x.reference_actions; })
      return x.reference_actions;
    else
      return std::vector<float>();
  };
  const auto full = io::load_dataset_hdf5(path);
  const auto has_ref = [](const auto& x) {
    return requires {
      x.reference_actions;
    };
  };
  if (has_ref(full))
    CHECK(ref_of(full) == d.reference_actions);
  else
    MESSAGE("dt::train::OfflineDataset has no reference_actions: load_dataset_hdf5 skips it");
  CHECK(io::read_hdf5_string_attribute(path, "episodes.behaviour_codes") ==
        data::behaviour_code_map());
  CHECK_THROWS_WITH_AS(io::load_reference_actions_hdf5(path, d.steps, 47),
                       ("[gridshield.load_error] " + path +
                        ": dataset 'infos/reference_action' is not [20, 47] (the shape of "
                        "'actions')")
                           .c_str(),
                       LoadError);
  // a file written without it (as before it was recorded) still loads, with none
  d.reference_actions.clear();
  io::write_dataset_hdf5(d, path, {});
  CHECK(io::load_reference_actions_hdf5(path, d.steps, d.act_dim).empty());
  const auto old = io::load_dataset_hdf5(path);
  CHECK(old.steps == 20);
  CHECK(ref_of(old).empty());
  // a non-finite reference is refused, naming it
  d.reference_actions.assign(static_cast<std::size_t>(d.steps * d.act_dim), 1.0f);
  d.reference_actions[5] = std::nanf("");
  io::write_dataset_hdf5(d, path, {});
  CHECK_THROWS_WITH_AS(io::load_reference_actions_hdf5(path, d.steps, d.act_dim),
                       ("[gridshield.load_error] " + path +
                        ": dataset 'infos/reference_action' has a non-finite value at flat "
                        "index 5")
                           .c_str(),
                       LoadError);
  std::remove(path.c_str());
}
#endif
