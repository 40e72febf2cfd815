// SPDX-License-Identifier: MIT
// dt_infer: runs the raw Decision Transformer on a recorded window (docs/dt.md#dt_infer),
// safetensors in/out.
#include <cmath>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

#include "gridshield/dt/forward.hpp"
#include "gridshield/io/safetensors.hpp"

namespace {
void usage() {
  std::printf(
      "usage: dt_infer --model M.safetensors --input W.safetensors --out O.safetensors\n"
      "Runs the raw network (no normalisation, no policy logic) on one window.\n"
      "  M: weights + __metadata__[\"config\"] (docs/dt.md#tensor-names; nn.Linear layout)\n"
      "  W: returns_to_go [K,1] F32, states [K,S] F32, actions [K,A] F32, timesteps [K] I64\n"
      "  O: actions_pred [K,A] F32, the action head at every state token\n"
      "K may be any length >= 1 (the model's trained context is %s).\n",
      "its config 'context'");
}
}  // namespace

int main(int argc, char** argv) {
  std::string model, input, out;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      usage();
      return 0;
    }
    if ((a == "--model" || a == "--input" || a == "--out") && i + 1 < argc) {
      (a == "--model" ? model : a == "--input" ? input : out) = argv[++i];
    } else {
      std::fprintf(stderr, "dt_infer: unknown or incomplete argument '%s' (see --help)\n",
                   a.c_str());
      return 2;
    }
  }
  if (model.empty() || input.empty() || out.empty()) {
    std::fprintf(stderr, "dt_infer: --model, --input and --out are required (see --help)\n");
    return 2;
  }
  try {
    namespace io = gridshield::io;
    namespace dt = gridshield::dt;
    const dt::Weights w = dt::Weights::load(model);
    const dt::Config& c = w.config();
    const auto f = io::SafetensorsFile::read(input);
    if (!f.contains("timesteps"))
      throw gridshield::LoadError(input + ": missing tensor 'timesteps'");
    const auto& ti = f.info("timesteps");
    if (ti.shape.size() != 1 || ti.shape[0] < 1)
      throw gridshield::LoadError(input + ": tensor 'timesteps' has shape " +
                                  io::shape_string(ti.shape) + ", expected [K] with K >= 1");
    const std::int64_t K = ti.shape[0];
    f.expect("timesteps", io::DType::I64, {K});
    f.expect("returns_to_go", io::DType::F32, {K, 1});
    f.expect("states", io::DType::F32, {K, c.state_dim});
    f.expect("actions", io::DType::F32, {K, c.act_dim});
    const auto rtg = f.to_vector<float>("returns_to_go");
    const auto states = f.to_vector<float>("states");
    const auto actions = f.to_vector<float>("actions");
    const auto ts = f.to_vector<std::int64_t>("timesteps");
    for (std::int64_t k = 0; k < K; ++k)
      if (ts[k] < 0 || ts[k] >= c.max_timestep)
        throw gridshield::LoadError(
            input + ": tensor 'timesteps' has value " + std::to_string(ts[k]) + " at index " +
            std::to_string(k) + ", outside [0, max_timestep = " + std::to_string(c.max_timestep) +
            ")");
    for (const auto* v : {&rtg, &states, &actions})
      for (float x : *v)
        if (!std::isfinite(x))
          throw gridshield::LoadError(input + ": the window contains a non-finite value");
    dt::Workspace ws(w, K);
    const dt::RowMatrixXf pred =
        dt::forward(w, ws, {rtg.data(), states.data(), actions.data(), ts.data(), K});
    io::SafetensorsWriter wr;
    wr.add<float>("actions_pred", {K, c.act_dim},
                  std::span<const float>(pred.data(), static_cast<std::size_t>(pred.size())));
    wr.set_metadata("model", model);
    wr.set_metadata("input", input);
    wr.set_metadata("generator", "dt_infer");
    wr.write(out);
    std::printf("dt_infer: K=%lld, S=%lld, A=%lld -> %s (actions_pred [%lld, %lld], |max| %.6g)\n",
                static_cast<long long>(K), static_cast<long long>(c.state_dim),
                static_cast<long long>(c.act_dim), out.c_str(), static_cast<long long>(K),
                static_cast<long long>(c.act_dim), static_cast<double>(pred.cwiseAbs().maxCoeff()));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dt_infer: %s\n", e.what());
    return 1;
  }
  return 0;
}
