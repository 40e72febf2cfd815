// SPDX-License-Identifier: MIT
// dt::forward against the PyTorch reference goldens of tests/data/dt (tools/make_dt_reference.py).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "gridshield/dt/forward.hpp"
#include "gridshield/io/safetensors.hpp"

namespace {
using gridshield::dt::RowMatrixXf;
namespace io = gridshield::io;

/// Per element |got - want| <= tol * max(1, |want|): relative above 1, absolute below.
constexpr double kTolF32Fwd = 1e-5;
constexpr const char* kFormatVersion = "1";
constexpr const char* kRegenerate =
    "HINT: regenerate with `/usr/bin/python3 tools/make_dt_reference.py --out tests/data/dt`";

std::string data(const std::string& f) {
  return std::string(GRIDSHIELD_TEST_DATA_DIR) + "/dt/" + f;
}

/// Reports the largest scaled difference and where it is; fails when it exceeds tol.
void check_near(const float* got, const float* want, Eigen::Index rows, Eigen::Index cols,
                double tol, const std::string& label) {
  double worst = 0.0;
  Eigen::Index wr = 0, wc = 0;
  for (Eigen::Index r = 0; r < rows; ++r)
    for (Eigen::Index c = 0; c < cols; ++c) {
      const double g = got[r * cols + c], w = want[r * cols + c];
      const double e = std::isfinite(g) ? std::abs(g - w) / std::max(1.0, std::abs(w)) : 1e30;
      if (e > worst) {
        worst = e;
        wr = r;
        wc = c;
      }
    }
  INFO(label << ": max scaled diff " << worst << " at [" << wr << ", " << wc << "] got "
             << got[wr * cols + wc] << " want " << want[wr * cols + wc] << " (tol " << tol << ")\n"
             << kRegenerate);
  CHECK(worst <= tol);
}

void run_golden(const std::string& act) {
  const auto model_file = io::SafetensorsFile::read(data("dt_" + act + "_model.safetensors"));
  const auto win_file = io::SafetensorsFile::read(data("dt_" + act + "_window.safetensors"));
  const auto exp_file = io::SafetensorsFile::read(data("dt_" + act + "_expected.safetensors"));
  for (const auto* f : {&model_file, &win_file, &exp_file}) {
    INFO(f->path() << " " << kRegenerate);
    REQUIRE(f->metadata().count("format_version"));
    REQUIRE(f->metadata("format_version") == kFormatVersion);
  }
  const auto w = gridshield::dt::Weights::from_file(model_file);
  const auto& c = w.config();
  CHECK(c.activation == (act == "gelu_tanh" ? gridshield::dt::Activation::gelu_tanh
                                            : gridshield::dt::Activation::gelu_erf));
  CHECK(w.has_state_norm());
  CHECK(w.has_action_scale());
  const auto rtg = win_file.to_vector<float>("returns_to_go");
  const auto states = win_file.to_vector<float>("states");
  const auto actions = win_file.to_vector<float>("actions");
  const auto ts = win_file.to_vector<std::int64_t>("timesteps");
  const auto K = static_cast<Eigen::Index>(ts.size());
  REQUIRE(K == c.context);

  gridshield::dt::Workspace ws(w, K, /*record_layers=*/true);
  const auto out =
      gridshield::dt::forward(w, ws, {rtg.data(), states.data(), actions.data(), ts.data(), K});
  const Eigen::Index T = 3 * K, C = c.d_model;
  for (Eigen::Index l = 0; l < c.n_layer + 2; ++l) {
    const auto name = "layer." + std::to_string(l);
    exp_file.expect(name, io::DType::F32, {T, C});
    const auto want = exp_file.to_vector<float>(name);
    RowMatrixXf got = ws.layers[static_cast<std::size_t>(l)].topRows(T);
    check_near(got.data(), want.data(), T, C, kTolF32Fwd, act + " " + name);
  }
  exp_file.expect("actions_pred", io::DType::F32, {K, c.act_dim});
  const auto want = exp_file.to_vector<float>("actions_pred");
  RowMatrixXf got = out;
  check_near(got.data(), want.data(), K, c.act_dim, kTolF32Fwd, act + " actions_pred");
}
}  // namespace

TEST_CASE("dt::forward matches the PyTorch reference (gelu_tanh), every layer and action") {
  run_golden("gelu_tanh");
}

TEST_CASE("dt::forward matches the PyTorch reference (gelu_erf), every layer and action") {
  run_golden("gelu_erf");
}

TEST_CASE("dt::forward on a window at once equals the window fed step by step (causality)") {
  for (const std::string act : {"gelu_tanh", "gelu_erf"}) {
    const auto w = gridshield::dt::Weights::load(data("dt_" + act + "_model.safetensors"));
    const auto win = io::SafetensorsFile::read(data("dt_" + act + "_window.safetensors"));
    const auto rtg = win.to_vector<float>("returns_to_go");
    const auto states = win.to_vector<float>("states");
    auto actions = win.to_vector<float>("actions");
    const auto ts = win.to_vector<std::int64_t>("timesteps");
    const auto K = static_cast<Eigen::Index>(ts.size());
    const auto S = w.config().state_dim, A = w.config().act_dim;
    gridshield::dt::Workspace ws(w, K);
    const RowMatrixXf full =
        gridshield::dt::forward(w, ws, {rtg.data(), states.data(), actions.data(), ts.data(), K});
    for (Eigen::Index k = 1; k <= K; ++k) {
      // Growing context, and the current (unknown) action zeroed as a policy would have it.
      std::vector<float> a(actions.begin(), actions.begin() + k * A);
      std::fill(a.end() - A, a.end(), 0.0f);
      gridshield::dt::Workspace ws_k(w, k);
      const RowMatrixXf part =
          gridshield::dt::forward(w, ws_k, {rtg.data(), states.data(), a.data(), ts.data(), k});
      for (Eigen::Index j = 0; j < k; ++j)
        check_near(part.row(j).data(), full.row(j).data(), 1, A, 1e-6,
                   act + " step " + std::to_string(k) + " action row " + std::to_string(j));
    }
    (void)S;
  }
}

TEST_CASE("dt::forward golden test fails on a perturbed weight (the test can fail)") {
  const auto f = io::SafetensorsFile::read(data("dt_gelu_tanh_model.safetensors"));
  auto w = gridshield::dt::Weights::from_file(f);
  const auto win = io::SafetensorsFile::read(data("dt_gelu_tanh_window.safetensors"));
  const auto rtg = win.to_vector<float>("returns_to_go");
  const auto states = win.to_vector<float>("states");
  const auto actions = win.to_vector<float>("actions");
  const auto ts = win.to_vector<std::int64_t>("timesteps");
  const auto K = static_cast<Eigen::Index>(ts.size());
  gridshield::dt::Workspace ws(w, K);
  const RowMatrixXf before =
      gridshield::dt::forward(w, ws, {rtg.data(), states.data(), actions.data(), ts.data(), K});
  const auto* e = w.layout().find("blocks.1.mlp.c_proj.weight");
  REQUIRE(e != nullptr);
  w.params_mut()[e->offset + 5] += 0.05f;
  w.repack();
  const RowMatrixXf after =
      gridshield::dt::forward(w, ws, {rtg.data(), states.data(), actions.data(), ts.data(), K});
  CHECK((after - before).cwiseAbs().maxCoeff() > 1e-4);
}

TEST_CASE("dt::forward_decision equals the last row of dt::forward, for every context length") {
  for (const std::string act : {"gelu_tanh", "gelu_erf"}) {
    const auto w = gridshield::dt::Weights::load(data("dt_" + act + "_model.safetensors"));
    const auto win = io::SafetensorsFile::read(data("dt_" + act + "_window.safetensors"));
    const auto rtg = win.to_vector<float>("returns_to_go");
    const auto states = win.to_vector<float>("states");
    const auto actions = win.to_vector<float>("actions");
    const auto ts = win.to_vector<std::int64_t>("timesteps");
    const auto K = static_cast<Eigen::Index>(ts.size());
    gridshield::dt::Workspace ws(w, K), ws2(w, K);
    for (Eigen::Index k = 1; k <= K; ++k) {
      const gridshield::dt::Window wk{rtg.data(), states.data(), actions.data(), ts.data(), k};
      const RowMatrixXf full = gridshield::dt::forward(w, ws, wk);
      const Eigen::VectorXf last = gridshield::dt::forward_decision(w, ws2, wk);
      check_near(last.data(), full.row(k - 1).data(), 1, w.config().act_dim, 1e-6,
                 act + " decision K=" + std::to_string(k));
    }
  }
}
