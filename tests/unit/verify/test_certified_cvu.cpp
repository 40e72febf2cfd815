// SPDX-License-Identifier: MIT
// Tests of verify::CertifiedCvu on a two-bus toy (docs/verifiers.md#certified-cvu): the normal
// and emergency bands, materiality, the budget across steps and its reset, the to-end flow from
// the measured voltages, the certified error, repairs, bad input and configuration errors.
#include <doctest/doctest.h>

#include <cmath>
#include <complex>

#include "gridshield/concepts/verifier.hpp"
#include "gridshield/verify/certified_cvu.hpp"

using gridshield::ConfigError;
using gridshield::MatX;
using gridshield::Reason;
using gridshield::VecX;
using gridshield::VerdictKind;
using namespace gridshield::verify;

namespace certified_cvu_test {
struct TwoBusPlant {
  using Observation = VecX;
  using Action = VecX;
  VecX sp = VecX::Constant(2, 500.0);
  const VecX& setpoints() const noexcept { return sp; }
  void observe(Observation&) const noexcept {}
  gridshield::StepStatus step(const Action&) noexcept { return gridshield::StepStatus::ok; }
  gridshield::Index action_dim() const noexcept { return 2; }
  gridshield::Index observation_dim() const noexcept { return 7; }
  void clamp_action(Action&) const noexcept {}
};

// Two buses joined by a lossless line x = 0.1 p.u. (100 MVA); unit 0 at bus 0, unit 1 at bus 1.
// Observation: [V0, V1, θ0, θ1, P_from, P_gen0, P_gen1].
CertifiedCvuModel two_bus() {
  CertifiedCvuModel m;
  m.s_from = MatX(1, 2);
  m.s_from << 1.0, -1.0;
  m.s_to = -m.s_from;
  m.s_v = MatX(2, 2);
  m.s_v << 1e-4, 0.0, 0.0, 2e-4;
  const std::complex<double> y(0.0, -10.0);  // 1 / (j 0.1)
  m.branches = {CvuBranch{0, 1, -y, y, true}};
  m.bus_screened = {1, 1};
  m.rate_normal_mw = VecX::Constant(1, 90.0);
  m.rate_emergency_mw = VecX::Constant(1, 100.0);
  m.p_min_mw = VecX::Constant(2, 100.0);
  m.p_max_mw = VecX::Constant(2, 900.0);
  m.p_lo_mw = m.p_min_mw;
  m.p_hi_mw = m.p_max_mw;
  m.ramp_mw_per_step = 50.0;
  m.repair_iterations = 0;  // the screen alone; the repair has its own test
  m.v_offset = 0;
  m.theta_offset = 2;
  m.p_branch_offset = 4;
  m.p_gen_offset = 5;
  return m;
}

/// The measurement with `p_mw` on the line (θ0 from the lossless flow equation) and V1.
VecX obs_with(double p_mw, double v1 = 1.0) {
  VecX o(7);
  const double th = std::asin(p_mw / 100.0 * 0.1 / v1);
  o << 1.0, v1, th, 0.0, p_mw, 500.0, 500.0;
  return o;
}

VecX step_of(const TwoBusPlant& p, double d) {
  VecX a = p.sp;
  a[0] += d;
  a[1] -= d;
  return a;
}
static_assert(gridshield::VerifierFor<CertifiedCvu, TwoBusPlant>);

TEST_CASE("CertifiedCvu: inside the normal band passes; the to-end flow comes from the voltages") {
  CertifiedCvu cvu(two_bus());
  TwoBusPlant p;
  const VecX o = obs_with(50.0);
  VecX a = step_of(p, 5.0);
  const auto v = cvu.check(p, o, a);
  CHECK(v.kind == VerdictKind::pass);
  CHECK(v.margin == doctest::Approx(90.0 - 60.0));  // +5 MW at bus 0, −5 at bus 1: +10 MW
  // lossless line: the to end carries minus the from end (computed from V and θ, not observed)
  CHECK(cvu.data().y[1] == doctest::Approx(-50.0).epsilon(1e-9));
  CHECK(cvu.data().pred[1] == doctest::Approx(-60.0).epsilon(1e-9));
}

TEST_CASE("CertifiedCvu: leaving the emergency band rejects line_overload at the binding end") {
  CertifiedCvu cvu(two_bus());
  TwoBusPlant p;
  VecX a = step_of(p, 30.0);
  const auto v = cvu.check(p, obs_with(50.0), a);
  CHECK(v.kind == VerdictKind::reject);
  CHECK(v.reason == Reason::line_overload);
  CHECK(v.margin == doctest::Approx(100.0 - 110.0));
  CHECK(v.element == 0);
  CHECK(cvu.data().failed_test == CvuTest::emergency);
}

TEST_CASE("CertifiedCvu: an element outside its normal band may worsen by at most tau per step") {
  CertifiedCvu cvu(two_bus());  // tau 1 MW, budget 10 MW
  TwoBusPlant p;
  const VecX o = obs_with(95.0);
  VecX small = step_of(p, 0.3);  // +0.6 MW on the line
  CHECK(cvu.check(p, o, small).kind == VerdictKind::pass);
  VecX big = step_of(p, 1.0);  // +2 MW
  const auto v = cvu.check(p, o, big);
  CHECK(v.kind == VerdictKind::reject);
  CHECK(v.reason == Reason::line_worsening);
  CHECK(cvu.data().failed_test == CvuTest::materiality);
  CHECK(v.margin == doctest::Approx(1.0 - 2.0));
  VecX corrective = step_of(p, -5.0);  // relieves the line: no adverse change
  CHECK(cvu.check(p, o, corrective).kind == VerdictKind::pass);
}

TEST_CASE("CertifiedCvu: the budget holds the settled value to T past where it left N") {
  CertifiedCvuModel m = two_bus();
  m.budget_flow_mw = 1.5;
  CertifiedCvu cvu(m);
  TwoBusPlant p;
  const VecX o = obs_with(95.0);  // outside N (90 MW) since this check: the reference is 95
  VecX a = step_of(p, 0.3);
  REQUIRE(cvu.check(p, o, a).kind == VerdictKind::pass);  // settles at 95.6
  CHECK(cvu.data().ref[0] == doctest::Approx(95.0));
  p.sp = a;  // the plant applies a, the measurement has not moved yet
  VecX b = step_of(p, 0.3);
  REQUIRE(cvu.check(p, o, b).kind == VerdictKind::pass);  // settles at 96.2 <= 95 + 1.5
  p.sp = b;
  VecX c = step_of(p, 0.3);
  const auto v = cvu.check(p, o, c);  // would settle at 96.8 > 96.5
  CHECK(v.kind == VerdictKind::reject);
  CHECK(v.reason == Reason::line_worsening);
  CHECK(cvu.data().failed_test == CvuTest::budget);
  CHECK(v.margin == doctest::Approx(1.5 - 1.8));
  // measured at 96.2 with the generation not yet moved, the setpoints in force would settle at
  // 97.4, past the budget themselves: rejecting c would not keep it, so c is judged by its
  // difference (0.6 MW <= tau) and passes
  const auto w = cvu.check(p, obs_with(96.2), c);
  CHECK(w.kind == VerdictKind::pass);
  CHECK(cvu.data().ref[0] == doctest::Approx(95.0));  // the reference stays where it left N
  // back inside the normal band: the reference is cleared
  VecX e = step_of(p, 0.0);
  CHECK(cvu.check(p, obs_with(80.0), e).kind == VerdictKind::pass);
  CHECK(std::isnan(cvu.data().ref[0]));
}

TEST_CASE("CertifiedCvu: the certified error is kept as a margin") {
  CertifiedCvuModel m = two_bus();
  CertifiedCvu exact(m);
  m.error.flow_c1 = 0.1;  // 1 MW of error per 10 MW of ‖Δ‖₁
  CertifiedCvu certified(m);
  TwoBusPlant p;
  const VecX o = obs_with(50.0);
  VecX a = step_of(p, 19.0);  // 88 MW predicted, ‖Δ‖₁ = 38 MW
  VecX b = a;
  CHECK(exact.check(p, o, a).kind == VerdictKind::pass);
  // 88 + 3.8 > 90: not inside N with the error to spare; the step worsens it by 38 MW > tau
  const auto v = certified.check(p, o, b);
  CHECK(v.kind == VerdictKind::reject);
  CHECK(certified.data().failed_test == CvuTest::materiality);
  CHECK(certified.data().e_flow_mw == doctest::Approx(3.8));
}

// docs/verifiers.md#step-error: the materiality test adds the step's own error, within the
// largest step its model covers; the other tests keep the whole prediction's.
TEST_CASE("CertifiedCvu: the step's error model bounds the materiality test, within its range") {
  CertifiedCvuModel m = two_bus();
  m.error.flow_c1 = 0.5;  // the whole prediction: 0.5 MW per MW of ‖Δ‖₁
  TwoBusPlant p;
  const VecX o = obs_with(95.0);  // outside N, inside E
  VecX a = step_of(p, 0.2);       // +0.4 MW on the line, ‖Δ‖₁ = 0.4 MW
  // bounded by the whole error: adverse 0.4 + 0.2 <= tau passes; +0.7 MW gives 0.7 + 0.35 > tau
  CertifiedCvu whole(m);
  CHECK(whole.check(p, o, a).kind == VerdictKind::pass);
  VecX b = step_of(p, 0.35);  // +0.7 MW, ‖Δ‖₁ = 0.7 MW
  CHECK(whole.check(p, o, b).kind == VerdictKind::reject);
  CHECK(whole.data().failed_test == CvuTest::materiality);
  // the step's own model: 0.7 + 0.05 * 0.7 <= tau passes
  m.separate_step_error = true;
  m.step_error.flow_c1 = 0.05;
  m.step_error_max_mw = 1.0;
  CertifiedCvu step(m);
  CHECK(step.check(p, o, b).kind == VerdictKind::pass);
  CHECK(step.data().e_flow_mw == doctest::Approx(0.35));  // the whole prediction's, unchanged
  // each element takes the smaller of the two bounds: a step model above the whole one changes
  // nothing
  m.step_error.flow_c1 = 0.9;
  CertifiedCvu larger(m);
  CHECK(larger.check(p, o, b).kind == VerdictKind::reject);
  CHECK(larger.check(p, o, a).kind == VerdictKind::pass);
  m.step_error.flow_c1 = 0.05;
  // beyond the step model's range (‖Δ‖₁ = 0.7 MW > 0.5 MW) the whole error bounds the step
  m.step_error_max_mw = 0.5;
  CertifiedCvu narrow(m);
  const auto v = narrow.check(p, o, b);
  CHECK(v.kind == VerdictKind::reject);
  CHECK(narrow.data().failed_test == CvuTest::materiality);
  CHECK(v.margin == doctest::Approx(1.0 - 0.7 - 0.35));
}

TEST_CASE("CertifiedCvu: voltages, both bands, materiality and the side they leave") {
  CertifiedCvu cvu(two_bus());  // tau 1 mp.u.
  TwoBusPlant p;
  const VecX o = obs_with(10.0, 1.055);  // bus 1 above its normal band
  VecX up = p.sp;
  up[1] += 4.0;  // +0.8 mp.u. at bus 1
  CHECK(cvu.check(p, o, up).kind == VerdictKind::pass);
  VecX more = p.sp;
  more[1] += 10.0;  // +2 mp.u.
  auto v = cvu.check(p, o, more);
  CHECK(v.kind == VerdictKind::reject);
  CHECK(v.reason == Reason::voltage_worsening);
  CHECK(v.element == 1);
  CHECK(cvu.data().binding == CvuElement::bus);
  const VecX o2 = obs_with(10.0, 1.098);
  VecX far = p.sp;
  far[1] += 15.0;  // 1.098 + 3 mp.u. > 1.10
  v = cvu.check(p, o2, far);
  CHECK(v.reason == Reason::voltage_high);
  CHECK(cvu.data().failed_test == CvuTest::emergency);
}

TEST_CASE("CertifiedCvu: repairs capacity and ramp; predicts from realised generation") {
  CertifiedCvu cvu(two_bus());
  TwoBusPlant p;
  VecX a = p.sp;
  a[0] = 2000.0;  // capacity 900, ramp 50 → 550
  const auto v = cvu.check(p, obs_with(10.0), a);
  CHECK(v.kind == VerdictKind::repair);
  CHECK(v.reason == Reason::capacity_limit);
  CHECK(a[0] == 550.0);
  // generation still in flight: measured 480 MW while the setpoint is 500 MW
  VecX o = obs_with(10.0);
  o[5] = 480.0;
  VecX hold = p.sp;
  CHECK(cvu.check(p, o, hold).kind == VerdictKind::pass);
  CHECK(cvu.data().d_real[0] == 20.0);
  CHECK(cvu.data().d_step[0] == 20.0);   // the setpoints in force, against measured generation
  CHECK(cvu.data().net_step[0] == 0.0);  // the step itself changes nothing
  CHECK(cvu.data().pred[0] == doctest::Approx(30.0));
}

TEST_CASE("CertifiedCvu: judged against the counterfactual, the marginal harm is what counts") {
  CertifiedCvu cvu(two_bus());  // tau 1 MW
  TwoBusPlant p;
  // the line at 95 MW (outside N = 90); the fallback would push it to 110 MW (outside E = 100)
  const VecX o = obs_with(95.0);
  VecX cf = step_of(p, 7.5);
  // against the setpoints in force the counterfactual itself leaves E: rejected
  VecX a = cf;
  CHECK(cvu.check(p, o, a).reason == Reason::line_overload);
  // against itself it is never rejected: rejecting it would apply it anyway
  a = cf;
  CHECK(cvu.check(p, o, a, cf).kind == VerdictKind::pass);
  // a proposal 0.4 MW better than the counterfactual on the line passes, one 2 MW worse does not
  VecX better = step_of(p, 7.3);
  CHECK(cvu.check(p, o, better, cf).kind == VerdictKind::pass);
  VecX worse = step_of(p, 8.5);
  const auto v = cvu.check(p, o, worse, cf);
  CHECK(v.kind == VerdictKind::reject);
  CHECK(v.reason == Reason::line_worsening);
  CHECK(cvu.data().failed_test == CvuTest::materiality);
  // where the counterfactual stays inside E, the proposal must too
  VecX hold = p.sp;
  VecX over = step_of(p, 7.5);
  CHECK(cvu.check(p, o, over, hold).reason == Reason::line_overload);
}

TEST_CASE("settled_output_change: the imbalance shared by w, units stopping at their limits") {
  // three units, lossless (λ0 = −Σ delta), shares 0.5 / 0.3 / 0.2; unit 0 asked for +30 MW
  const VecX share = (VecX(3) << 0.5, 0.3, 0.2).finished();
  const VecX lambda = VecX::Constant(3, -1.0);
  const VecX p = (VecX(3) << 100.0, 200.0, 300.0).finished();
  VecX lo = VecX::Constant(3, 0.0), hi = VecX::Constant(3, 1000.0);
  const VecX delta = (VecX(3) << 30.0, 0.0, 0.0).finished();
  VecX out(3);
  // no limit reached: out = delta + w λ0, balanced
  REQUIRE(settled_output_change(delta, p, share, lambda, lo, hi, out));
  CHECK(out[0] == doctest::Approx(15.0));
  CHECK(out[1] == doctest::Approx(-9.0));
  CHECK(out[2] == doctest::Approx(-6.0));
  // unit 1 can only go 3 MW down: it stops there, units 0 and 2 take the rest in ratio 5:2
  lo[1] = 197.0;
  REQUIRE(settled_output_change(delta, p, share, lambda, lo, hi, out));
  CHECK(out[1] == doctest::Approx(-3.0));
  CHECK(std::abs(out.sum()) < 1e-6);
  CHECK(out[0] - 30.0 == doctest::Approx(-27.0 * 5.0 / 7.0).epsilon(1e-6));
  CHECK(out[2] == doctest::Approx(-27.0 * 2.0 / 7.0).epsilon(1e-6));
  // the responding units cannot come down far enough: no settled state
  lo = p;
  lo[1] = 225.0;  // unit 1 asked for +30 MW may come back by 5 MW only, unit 2 not at all
  const VecX up = (VecX(3) << 0.0, 30.0, 0.0).finished();
  const VecX share12 = (VecX(3) << 0.0, 0.6, 0.4).finished();
  CHECK_FALSE(settled_output_change(up, p, share12, lambda, lo, hi, out));
  // without shares the change is taken as it is
  REQUIRE(settled_output_change(delta, p, VecX(), lambda, lo, hi, out));
  CHECK(out == delta);
}

TEST_CASE("CertifiedCvu: repair by projection, re-verified, and its refusal") {
  CertifiedCvuModel m = two_bus();
  m.repair_iterations = 6;
  CertifiedCvu cvu(m);
  TwoBusPlant p;
  VecX a = step_of(p, 30.0);  // 110 MW predicted on a 100 MW emergency rating
  auto v = cvu.check(p, obs_with(50.0), a);
  CHECK(v.kind == VerdictKind::repair);
  CHECK(v.reason == Reason::line_overload);
  CHECK(v.element == 0);
  CHECK(v.margin == doctest::Approx(-10.0));
  // first back inside E, which is outside N with a 49.5 MW adverse step (> tau): a second
  // correction brings it inside N
  CHECK(cvu.data().repair_steps == 2);
  CHECK(std::abs(cvu.data().pred[0]) <= 90.0);
  // the least-norm move along [1, -1]: both units give up the same, the result passes as is
  CHECK(a[0] - p.sp[0] == doctest::Approx(-(a[1] - p.sp[1])));
  VecX again = a;
  CHECK(cvu.check(p, obs_with(50.0), again).kind == VerdictKind::pass);
  // a correction that would remove most of the area redispatch is refused: unit 0 alone
  // moves, in an area of its own, and must give back almost all of its step
  m.unit_area = {0, 1};
  CertifiedCvu strict(m);
  VecX b = p.sp;
  b[0] += 49.0;  // 99 MW: inside E, outside N; +49 MW adverse > tau
  const VecX before = b;
  v = strict.check(p, obs_with(50.0), b);
  CHECK(v.kind == VerdictKind::reject);
  CHECK(v.reason == Reason::line_worsening);
  CHECK(b == before);  // restored
  CHECK(strict.data().repair_kept < 0.5);
}

TEST_CASE("CertifiedCvu: repair by shrinking towards the alternative, re-verified") {
  CertifiedCvuModel m = two_bus();  // no corrections: only the shrinking is tried
  m.repair_shrink = 2;              // alpha = 0.707, then 0.5
  CertifiedCvu cvu(m);
  TwoBusPlant p;
  const VecX o = obs_with(95.0);  // outside N (90 MW), inside E (100 MW): tau = 1 MW per step
  VecX a = step_of(p, 0.7);       // +1.4 MW on the line: line_worsening
  const VecX orig = a;
  auto v = cvu.check(p, o, a);
  CHECK(v.kind == VerdictKind::repair);
  CHECK(v.reason == Reason::line_worsening);
  CHECK(cvu.data().repair_alpha == doctest::Approx(std::sqrt(0.5)));  // 0.99 MW <= tau
  CHECK(cvu.data().repair_steps == 1);
  // on the segment to the alternative (here the setpoints in force)
  const VecX want = p.sp + std::sqrt(0.5) * (orig - p.sp);
  CHECK((a - want).cwiseAbs().maxCoeff() < 1e-12);
  VecX again = a;
  CHECK(cvu.check(p, o, again).kind == VerdictKind::pass);
  // a step that still worsens by more than tau at half its size is rejected, the action restored
  VecX big = step_of(p, 1.2);  // 2.4 MW; 1.7 and 1.2 MW shrunk
  const VecX big0 = big;
  v = cvu.check(p, o, big);
  CHECK(v.kind == VerdictKind::reject);
  CHECK(v.reason == Reason::line_worsening);
  CHECK(big == big0);
  CHECK(cvu.data().repair_alpha == 1.0);
  // off by default
  CertifiedCvu off(two_bus());
  VecX b = orig;
  CHECK(off.check(p, o, b).kind == VerdictKind::reject);
  CertifiedCvuModel bad = two_bus();
  bad.repair_shrink = -1;
  CHECK_THROWS_WITH_AS(CertifiedCvu{bad}, doctest::Contains("repair_shrink"), ConfigError);
}

TEST_CASE("CertifiedCvu: bad input and configuration errors") {
  CertifiedCvu cvu(two_bus());
  TwoBusPlant p;
  VecX nan = p.sp;
  nan[0] = std::nan("");
  CHECK(cvu.check(p, obs_with(10.0), nan).reason == Reason::non_finite);
  VecX wrong = VecX::Zero(3);
  CHECK(cvu.check(p, obs_with(10.0), wrong).reason == Reason::wrong_size);
  CertifiedCvuModel bad = two_bus();
  bad.s_to = MatX::Zero(2, 2);
  CHECK_THROWS_WITH_AS(CertifiedCvu{bad}, doctest::Contains("CertifiedCvuModel.s_to must be 1x2"),
                       ConfigError);
  bad = two_bus();
  bad.rate_normal_mw[0] = 120.0;
  CHECK_THROWS_WITH_AS(CertifiedCvu{bad}, doctest::Contains("rate_normal_mw <= rate_emergency_mw"),
                       ConfigError);
  bad = two_bus();
  bad.error.voltage_c2 = -1.0;
  CHECK_THROWS_AS(CertifiedCvu{bad}, ConfigError);
  bad = two_bus();
  bad.separate_step_error = true;
  bad.step_error.flow_rel = std::nan("");
  CHECK_THROWS_WITH_AS(CertifiedCvu{bad}, doctest::Contains("CertifiedCvuModel.step_error"),
                       ConfigError);
  bad = two_bus();
  bad.separate_step_error = true;
  bad.step_error.scale = VecX::Ones(3);
  CHECK_THROWS_WITH_AS(CertifiedCvu{bad}, doctest::Contains("step_error.scale"), ConfigError);
  bad = two_bus();
  bad.separate_step_error = true;
  bad.step_error_max_mw = 0.0;
  CHECK_THROWS_WITH_AS(CertifiedCvu{bad}, doctest::Contains("step_error_max_mw"), ConfigError);
  CertifiedCvuModel other = two_bus();
  other.s_from = MatX::Zero(1, 3);
  CHECK_THROWS_AS(cvu.refresh(other), ConfigError);
}

}  // namespace certified_cvu_test
