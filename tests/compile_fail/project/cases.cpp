// SPDX-License-Identifier: MIT
// One translation unit, one defect per GRIDSHIELD_CF_CASE_* macro (see ../CMakeLists.txt).
#include <gridshield/shield.hpp>

namespace {
using gridshield::ActStatus;
using Vec = Eigen::VectorXd;

struct Plant {
  using Observation = Vec;
  using Action = Vec;
  void observe(Observation&) const noexcept {}
#if defined(GRIDSHIELD_CF_CASE_throwing_plant)
  gridshield::StepStatus step(const Action&) {
    return gridshield::StepStatus::ok;
  }
#else
  gridshield::StepStatus step(const Action&) noexcept {
    return gridshield::StepStatus::ok;
  }
#endif
  gridshield::Index action_dim() const noexcept {
    return 1;
  }
  gridshield::Index observation_dim() const noexcept {
    return 1;
  }
  void clamp_action(Action&) const noexcept {}
};

struct Policy {
#if defined(GRIDSHIELD_CF_CASE_throwing_act)
  ActStatus act(const Vec&, Vec&) {
    return ActStatus::ok;
  }
#elif defined(GRIDSHIELD_CF_CASE_bool_act)
  bool act(const Vec&, Vec&) noexcept {
    return true;
  }
#else
  ActStatus act(const Vec&, Vec&) noexcept {
    return ActStatus::ok;
  }
#endif
#if !defined(GRIDSHIELD_CF_CASE_no_reset)
  void reset() noexcept {}
#endif
};

struct Fallback {
#if !defined(GRIDSHIELD_CF_CASE_not_fallback)
  static constexpr bool is_fallback = true;
#endif
  ActStatus act(const Vec&, Vec&) noexcept {
    return ActStatus::ok;
  }
  void reset() noexcept {}
};

struct Verifier {
#if !defined(GRIDSHIELD_CF_CASE_nameless_verifier)
  static constexpr const char* name = "v";
#endif
#if defined(GRIDSHIELD_CF_CASE_bool_verifier)
  bool check(const Plant&, const Vec&, Vec&) noexcept {
    return true;
  }
#else
  gridshield::Verdict check(const Plant&, const Vec&, Vec&) noexcept {
    return {};
  }
#endif
};
}  // namespace

int main() {
  Plant plant;
  gridshield::ShieldedController shield(plant, Policy{}, Fallback{}, Verifier{});
  Vec obs = Vec::Zero(1), out = Vec::Zero(1);
  return shield.step(obs, out).step == 0 ? 0 : 1;
}
