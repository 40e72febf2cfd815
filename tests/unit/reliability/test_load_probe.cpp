// SPDX-License-Identifier: MIT
// The load-time probe refuses models with finite parameters but non-finite outputs, directly
// (dt::load_checked) and through npcc::load_dt_weights, the loader every program uses.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include <Eigen/Core>

#include "gridshield/core/error.hpp"
#include "gridshield/dt/forward.hpp"
#include "gridshield/dt/probe.hpp"
#include "gridshield/dt/weights.hpp"
#include "gridshield/dt/workspace.hpp"
#include "gridshield/npcc/dt_policy.hpp"
#include "gridshield/npcc/plant.hpp"

#include "test_tmp.hpp"

using gridshield::ConfigError;
using gridshield::LoadError;
using gridshield::dt::Config;
using gridshield::dt::ProbeOptions;
using gridshield::dt::Weights;

namespace {
std::string tmp(const std::string& n) {
  return gridshield::testing::tmp_file("test_probe_" + n);
}

Config small_cfg() {
  Config c;
  c.state_dim = 11;
  c.act_dim = 3;
  c.n_layer = 2;
  c.n_head = 2;
  c.d_model = 16;
  c.context = 6;
  c.max_timestep = 50;
  return c;
}

// Sets every weight of the action head to 3e38: finite, but any non-zero input overflows the
// head's products to Inf (and, with no tanh, the output too).
void overflow_head(Weights& w) {
  const auto& head = w.layout().predict_action;
  auto p = w.params_mut();
  for (gridshield::Index i = 0; i < head.out * head.in; ++i)
    p[head.weight + static_cast<std::size_t>(i)] = 3e38f;
  w.repack();
}

// The message of the LoadError load_checked(path) throws ("" if it does not throw).
std::string refusal(const std::string& path) {
  try {
    gridshield::dt::load_checked(path);
  } catch (const LoadError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("probe: random models pass, at the paper size too, and the probe is deterministic") {
  const Weights w = Weights::random(small_cfg(), 7);
  const auto a = gridshield::dt::probe_outputs(w, "small");
  CHECK(a.windows == 5);
  CHECK(a.outputs_checked == 5 * 6 * 3);
  CHECK(std::isfinite(a.max_abs_output));
  CHECK(a.max_abs_output > 0.0);
  CHECK(a.max_abs_output <= 1.0);  // tanh head, unit action scale
  const auto b = gridshield::dt::probe_outputs(w, "small");
  CHECK(b.max_abs_output == a.max_abs_output);

  Config paper;  // defaults: S = 708, A = 48, 6 layers, d_model 256, K = 32
  const std::string path = tmp("paper.safetensors");
  Weights::random(paper, 3).save(path);
  const Weights loaded = gridshield::dt::load_checked(path);
  CHECK(loaded.config().state_dim == 708);
  CHECK(refusal(path).empty());
}

TEST_CASE("probe: a huge but finite LayerNorm gain overflows the network and is refused at load") {
  // ln_f's gain at FLT_MAX: LayerNorm output g * z overflows to Inf wherever |z| > 1 (some |z|
  // exceeds 1 in any non-degenerate row, as mean z^2 ~ 1), and the linear head (no tanh) turns
  // any Inf input into an Inf or NaN output.
  Config c = small_cfg();
  c.action_tanh = false;
  Weights w = Weights::random(c, 11);
  const auto& ln = w.layout().ln_f;
  auto p = w.params_mut();
  for (gridshield::Index i = 0; i < ln.n; ++i)
    p[ln.weight + static_cast<std::size_t>(i)] = std::numeric_limits<float>::max();
  w.repack();
  const std::string path = tmp("ln_gain.safetensors");
  w.save(path);

  // Every parameter is finite, so the plain loader accepts it ...
  const Weights plain = Weights::load(path);
  // ... and the network really does give Inf/NaN (the truth the probe must catch).
  gridshield::dt::Workspace ws(plain);
  Eigen::VectorXf rtg = Eigen::VectorXf::Zero(6), s = Eigen::VectorXf::Zero(6 * 11),
                  act = Eigen::VectorXf::Zero(6 * 3);
  std::int64_t ts[6] = {0, 1, 2, 3, 4, 5};
  const auto out = gridshield::dt::forward(plain, ws, {rtg.data(), s.data(), act.data(), ts, 6});
  CHECK_FALSE(out.allFinite());

  const std::string msg = refusal(path);
  CHECK(msg.find(path) != std::string::npos);
  CHECK(msg.find("not finite") != std::string::npos);
  CHECK(msg.find("mean state") != std::string::npos);  // the first probe window already fails
}

TEST_CASE("probe: head weights that overflow to Inf (no tanh) are refused, naming the file") {
  Config c = small_cfg();
  c.action_tanh = false;
  Weights w = Weights::random(c, 5);
  overflow_head(w);
  const std::string path = tmp("head.safetensors");
  w.save(path);
  CHECK_NOTHROW(Weights::load(path));
  const std::string msg = refusal(path);
  CHECK(msg.find(path) != std::string::npos);
  CHECK(msg.find("window '") != std::string::npos);

  // The same model with ordinary head weights passes: the refusal is about the overflow.
  CHECK(refusal([&] {
          const std::string ok = tmp("head_ok.safetensors");
          Weights::random(c, 5).save(ok);
          return ok;
        }())
            .empty());
}

TEST_CASE("probe: bad options and stale weights are configuration errors") {
  Weights w = Weights::random(small_cfg(), 2);
  ProbeOptions bad;
  bad.random_windows = -1;
  CHECK_THROWS_AS(gridshield::dt::probe_outputs(w, "m", bad), ConfigError);
  bad = {};
  bad.state_sigma = std::nan("");
  CHECK_THROWS_AS(gridshield::dt::probe_outputs(w, "m", bad), ConfigError);
  (void)w.params_mut();
  CHECK_THROWS_AS(gridshield::dt::probe_outputs(w, "m"), ConfigError);
  w.repack();
  ProbeOptions longer;
  longer.context = 12;  // beyond the trained context, as the context ablation runs
  CHECK(gridshield::dt::probe_outputs(w, "m", longer).outputs_checked == 5 * 12 * 3);
  CHECK_THROWS_AS(gridshield::dt::load_checked(tmp("does_not_exist.safetensors")), LoadError);
}

TEST_CASE(
    "probe: npcc::load_dt_weights, the programs' loader, refuses an overflowing NPCC-size model") {
  // NPCC dimensions (708 observations, 48 units) on a small network, head overflowing as above:
  // the dimension check passes, so the refusal can only come from the probe.
  Config c = small_cfg();
  c.state_dim = gridshield::power::Npcc140Plant::kObservationDim;
  c.act_dim = gridshield::power::Npcc140Plant::kUnits;
  c.action_tanh = false;
  Weights w = Weights::random(c, 9);
  const std::string ok = tmp("npcc_ok.safetensors");
  w.save(ok);
  CHECK(gridshield::npcc::load_dt_weights(ok)->config().act_dim == 48);

  overflow_head(w);
  const std::string bad = tmp("npcc_head.safetensors");
  w.save(bad);
  std::string msg;
  try {
    (void)gridshield::npcc::load_dt_weights(bad);
  } catch (const LoadError& e) {
    msg = e.what();
  }
  CHECK(msg.find(bad) != std::string::npos);
  CHECK(msg.find("not finite") != std::string::npos);
}
