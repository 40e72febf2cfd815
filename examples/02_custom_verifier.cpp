// SPDX-License-Identifier: MIT
// A second, user-written verifier in the chain: it rejects setpoint moves that push frequency
// the wrong way, with a user reason code; the run writes an audit log and a CSV trajectory.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <string_view>

#include <gridshield/shield.hpp>

using namespace gridshield;
using Vec = Eigen::VectorXd;

/// One area, per unit on the area base (the same toy plant as 01_hello_shield):
/// swing 2H dw/dt = Pm - PL - D w, governor Tg dPm/dt = Pref - Pm - w/R; df_hz = 60 w.
struct Area {
  using Observation = Vec;  // [df_hz, pm_pu, pref_pu]
  using Action = Vec;       // [pref_pu]
  double w = 0, pm = 0, pref = 0, load_pu = 0;
  double ramp_pu = 0.01, cap_pu = 0.2;  // per 1 s step; capacity
  void observe(Observation& o) const noexcept { o << 60.0 * w, pm, pref; }
  StepStatus step(const Action& a) noexcept {
    pref = a[0];
    for (int i = 0; i < 100;
         ++i) {  // 1 s in 10 ms Euler steps; H = 5 s, D = 1, R = 0.05, Tg = 0.5 s
      const double dw = (pm - load_pu - w) / 10.0, dpm = (pref - pm - w / 0.05) / 0.5;
      w += 0.01 * dw;
      pm += 0.01 * dpm;
    }
    return StepStatus::ok;
  }
  Index action_dim() const noexcept { return 1; }
  Index observation_dim() const noexcept { return 3; }
  void clamp_action(Action& a) const noexcept {
    a[0] = std::clamp(std::clamp(a[0], pref - ramp_pu, pref + ramp_pu), -cap_pu, cap_pu);
  }
};

/// "Learned" policy with too much gain that, 10 s in every 50 s, gets the sign wrong (with a
/// smaller gain: moves that the ramp stage alone would let through, after a clip).
struct Aggressive {
  int t = 0;
  ActStatus act(const Vec& o, Vec& a) noexcept {
    a[0] = o[2] - ((t++ % 50) < 40 ? 2.0 : -0.5) * o[0];
    return ActStatus::ok;
  }
  void reset() noexcept { t = 0; }
};

/// Stage 1: repairs a small ramp violation, rejects a large one (as in 01_hello_shield).
struct RampGuard {
  static constexpr const char* name = "ramp";
  Verdict check(const Area& p, const Vec&, Vec& a) noexcept {
    const double excess = std::abs(a[0] - p.pref) - p.ramp_pu;
    if (excess <= 0) return Verdict::pass_with(-excess);
    if (excess > 2 * p.ramp_pu) return Verdict::rejected(Reason::ramp_limit, -excess, 0);
    a[0] = std::clamp(a[0], p.pref - p.ramp_pu, p.pref + p.ramp_pu);
    return Verdict::repaired(Reason::ramp_limit, -excess, 0);
  }
};

/// Stage 2 (the new one): when |df| exceeds a dead band, a setpoint move must oppose df
/// (raise generation when frequency is low). A move the wrong way is rejected with a user
/// reason code; margin = how far the move goes the right way, in pu (negative: wrong way).
struct WrongWayGuard {
  static constexpr const char* name = "wrong_way";
  static constexpr Reason wrong_way = static_cast<Reason>(static_cast<int>(Reason::user_first));
  double deadband_hz = 0.02;
  Verdict check(const Area& p, const Vec& obs, Vec& a) noexcept {
    const double df_hz = obs[0];
    if (std::abs(df_hz) <= deadband_hz) return Verdict::pass_with(0.0);
    const double right_way_pu = (a[0] - p.pref) * (df_hz < 0 ? 1.0 : -1.0);
    if (right_way_pu < -1e-9) return Verdict::rejected(wrong_way, right_way_pu, 0);
    return Verdict::pass_with(right_way_pu, 0);
  }
};

/// Deterministic PI fallback on ACE = beta * df, beta = D + 1/R = 21 pu.
struct PiAgc {
  static constexpr bool is_fallback = true;
  double kp = 0.05, ki = 0.02, sum = 0;
  ActStatus act(const Vec& o, Vec& a) noexcept {
    const double ace = 21.0 * o[0] / 60.0;
    sum += ace;
    a[0] = -kp * ace - ki * sum;
    return ActStatus::ok;
  }
  void reset() noexcept { sum = 0; }
};

int main(int argc, char** argv) {
  std::string csv_path = "02_custom_verifier.csv", log_path = "02_custom_verifier.jsonl";
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    if (arg == "--help") {
      std::puts(
          "usage: 02_custom_verifier [--csv PATH] [--log PATH]\n"
          "  1000 s of a toy area with a 0.1 pu load step at t = 10 s, shielded by a ramp\n"
          "  verifier and a wrong-way verifier; prints the counters, writes the trajectory\n"
          "  (CSV) and every decision record (JSON lines).");
      return 0;
    }
    if (arg == "--csv" && i + 1 < argc)
      csv_path = argv[++i];
    else if (arg == "--log" && i + 1 < argc)
      log_path = argv[++i];
    else
      return std::fprintf(stderr, "unknown argument '%s' (try --help)\n", argv[i]), 2;
  }

  Area area;
  // Constrained auto documents what each component is for.
  PolicyFor<Area> auto policy = Aggressive{};
  FallbackFor<Area> auto fallback = PiAgc{};
  VerifierFor<Area> auto ramp = RampGuard{};
  VerifierFor<Area> auto wrong_way = WrongWayGuard{};
  ShieldedController shield(area, policy, fallback, ramp, wrong_way);
  auto log = make_audit_log(shield, 1024);

  std::ofstream csv(csv_path), jsonl(log_path);
  if (!csv || !jsonl)
    return std::fprintf(stderr, "cannot write %s or %s\n", csv_path.c_str(), log_path.c_str()), 1;
  log.start(jsonl);  // a background thread formats the records; push() only copies
  csv << "t_s,df_hz,pref_pu,actor,fallback_reason\n";
  Vec obs(3), u(1);
  double worst_hz = 0;
  for (int k = 0; k < 1000; ++k) {
    area.load_pu = k >= 10 ? 0.1 : 0.0;
    area.observe(obs);
    const auto& r = shield.step(obs, u);
    (void)log.push(r);
    (void)area.step(u);
    worst_hz = std::max(worst_hz, std::abs(60.0 * area.w));
    csv << k + 1 << ',' << 60.0 * area.w << ',' << area.pref << ',' << to_string(r.actor) << ','
        << (r.fallback_reason == WrongWayGuard::wrong_way ? "wrong_way"
                                                          : to_string(r.fallback_reason))
        << '\n';
    if ((k + 1) % 250 == 0) std::printf("... %d / 1000 s\n", k + 1);
  }
  log.stop();

  const auto& c = shield.counters();
  std::printf("steps %llu: policy %llu, repaired %llu, fallback %llu (intervention rate %.3f)\n",
              (unsigned long long)c.steps, (unsigned long long)c.policy_steps,
              (unsigned long long)c.repaired_steps, (unsigned long long)c.fallback_steps,
              shield.intervention_rate());
  const auto names = shield.verifier_names();
  for (std::size_t i = 0; i < names.size(); ++i) {
    std::printf("stage %zu %-10s pass %5llu  repair %5llu  reject %5llu\n", i, names[i],
                (unsigned long long)c.stages[i].pass, (unsigned long long)c.stages[i].repair,
                (unsigned long long)c.stages[i].reject);
  }
  std::printf("fallback reasons: ramp_limit %llu, wrong_way %llu\n",
              (unsigned long long)c.fallbacks(Reason::ramp_limit),
              (unsigned long long)c.fallbacks(WrongWayGuard::wrong_way));
  std::printf("max |df| %.4f Hz, final df %.5f Hz\n", worst_hz, 60.0 * area.w);
  std::printf("wrote %s and %s (%llu records, %llu dropped)\n", csv_path.c_str(), log_path.c_str(),
              (unsigned long long)log.written(), (unsigned long long)log.dropped());
}
