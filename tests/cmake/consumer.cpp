// SPDX-License-Identifier: MIT
// A downstream program: one-state plant, a policy, a fallback and a verifier, ten steps.
#include <cstdio>
#include <sstream>

#include <gridshield/shield.hpp>

namespace {
using Vec = Eigen::VectorXd;
struct Plant {
  using Observation = Vec;
  using Action = Vec;
  double x = 1.0;
  void observe(Observation& o) const noexcept { o[0] = x; }
  gridshield::StepStatus step(const Action& a) noexcept {
    x += a[0];
    return gridshield::StepStatus::ok;
  }
  gridshield::Index action_dim() const noexcept { return 1; }
  gridshield::Index observation_dim() const noexcept { return 1; }
  void clamp_action(Action& a) const noexcept {
    a[0] = a[0] > 0.1 ? 0.1 : (a[0] < -0.1 ? -0.1 : a[0]);
  }
};
struct Greedy {  // overshoots: proposes -2x
  gridshield::ActStatus act(const Vec& o, Vec& a) noexcept {
    a[0] = -2.0 * o[0];
    return gridshield::ActStatus::ok;
  }
  void reset() noexcept {}
};
struct Proportional {
  static constexpr bool is_fallback = true;
  gridshield::ActStatus act(const Vec& o, Vec& a) noexcept {
    a[0] = -0.5 * o[0];
    return gridshield::ActStatus::ok;
  }
  void reset() noexcept {}
};
struct StepLimit {
  static constexpr const char* name = "step_limit";
  gridshield::Verdict check(const Plant&, const Vec&, Vec& a) noexcept {
    const double m = 0.5 - (a[0] < 0 ? -a[0] : a[0]);
    return m >= 0 ? gridshield::Verdict::pass_with(m)
                  : gridshield::Verdict::rejected(gridshield::Reason::ramp_limit, m, 0);
  }
};
}  // namespace

int main() {
  Plant plant;
  gridshield::ShieldedController shield(plant, Greedy{}, Proportional{}, StepLimit{});
  auto log = gridshield::make_audit_log(shield, 16);
  Vec obs(1), u(1);
  for (int i = 0; i < 10; ++i) {
    plant.observe(obs);
    (void)log.push(shield.step(obs, u));
    (void)plant.step(u);
  }
  std::ostringstream lines;
  const std::size_t written = log.drain(lines);
  std::printf("gridshield %s consumer: %llu steps, %llu fallback, %zu log lines\n",
              GRIDSHIELD_VERSION_STRING, static_cast<unsigned long long>(shield.counters().steps),
              static_cast<unsigned long long>(shield.counters().fallback_steps), written);
  return shield.counters().steps == 10 && written == 10 ? 0 : 1;
}
