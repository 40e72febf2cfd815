// SPDX-License-Identifier: MIT
// Hello shield: a user's toy area plant, an unsafe "learned" policy, a ramp verifier, a PI
// fallback.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <gridshield/shield.hpp>
using namespace gridshield;
using Vec = Eigen::VectorXd;
// One area, per unit: swing 2H dw/dt = Pm - PL - D w; governor Tg dPm/dt = Pref - Pm - w/R.
struct Area {
  using Observation = Vec;  // [df_hz, pm_pu, pref_pu]
  using Action = Vec;       // [pref_pu], the AGC setpoint
  double w = 0, pm = 0, pref = 0, load_pu = 0, ramp_pu = 0.01, cap_pu = 0.2;
  void observe(Observation& o) const noexcept { o << 60.0 * w, pm, pref; }
  StepStatus step(const Action& a) noexcept {  // a 1 s control period in 10 ms Euler steps
    pref = a[0];
    for (int i = 0; i < 100; ++i) {  // H = 5 s, D = 1, R = 0.05, Tg = 0.5 s
      const double dw = (pm - load_pu - w) / 10.0, dpm = (pref - pm - w / 0.05) / 0.5;
      w += 0.01 * dw, pm += 0.01 * dpm;
    }
    return StepStatus::ok;
  }
  Index action_dim() const noexcept { return 1; }
  Index observation_dim() const noexcept { return 3; }
  void clamp_action(Action& a) const noexcept {
    a[0] = std::clamp(std::clamp(a[0], pref - ramp_pu, pref + ramp_pu), -cap_pu, cap_pu);
  }
};
struct Aggressive {  // "learned": too much gain, and for 10 s in every 50 s the wrong sign
  int t = 0;
  ActStatus act(const Vec& o, Vec& a) noexcept {
    return a[0] = o[2] - ((t++ % 50) < 40 ? 2 : -2) * o[0], ActStatus::ok;
  }
  void reset() noexcept { t = 0; }
};
struct RampGuard {  // repairs a small ramp violation, rejects a large one
  static constexpr const char* name = "ramp";
  Verdict check(const Area& p, const Vec&, Vec& a) noexcept {
    const double excess = std::abs(a[0] - p.pref) - p.ramp_pu;
    if (excess <= 0) return Verdict::pass_with(-excess);
    if (excess > 2 * p.ramp_pu) return Verdict::rejected(Reason::ramp_limit, -excess, 0);
    a[0] = std::clamp(a[0], p.pref - p.ramp_pu, p.pref + p.ramp_pu);
    return Verdict::repaired(Reason::ramp_limit, -excess, 0);
  }
};
struct PiAgc {  // deterministic PI on ACE = beta * df (beta = D + 1/R = 21 pu)
  static constexpr bool is_fallback = true;
  double sum = 0;
  ActStatus act(const Vec& o, Vec& a) noexcept {
    return a[0] = -0.05 * 21 * o[0] / 60 - 0.02 * (sum += 21 * o[0] / 60), ActStatus::ok;
  }
  void reset() noexcept { sum = 0; }
};
int main(int argc, char** argv) {
  if (argc > 1 && !std::strcmp(argv[1], "--help"))
    return std::puts("01_hello_shield: 1000 s of a toy area, 0.1 pu load step"), 0;
  Area area;  // the shield keeps a const reference to the plant, and owns the policy, fallback and
              // verifier
  ShieldedController shield(area, Aggressive{}, PiAgc{}, RampGuard{});
  Vec obs(3), u(1);
  for (int k = 0; k < 1000; ++k, (void)area.step(u)) {
    area.load_pu = k >= 10 ? 0.1 : 0.0;
    area.observe(obs);
    const auto& record = shield.step(obs, u);  // u is what the plant receives
    if (k % 250 == 11)
      std::printf("t = %4d s: %s acted (%s)\n", k, to_string(record.actor).data(),
                  to_string(record.fallback_reason).data());
  }
  const auto& c = shield.counters();
  std::printf(
      "steps %llu: policy %llu, repaired %llu, fallback %llu; intervention rate %.3f; final df "
      "%.5f Hz\n",
      (unsigned long long)c.steps, (unsigned long long)c.policy_steps,
      (unsigned long long)c.repaired_steps, (unsigned long long)c.fallback_steps,
      shield.intervention_rate(), 60.0 * area.w);
}
