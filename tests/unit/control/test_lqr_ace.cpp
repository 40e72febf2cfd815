// SPDX-License-Identifier: MIT
// Tests of the LQR for ACE (control/lqr_ace.hpp, docs/controllers.md#lqr-for-ace): the model's
// structure and its ACE-sum identity, the scaled CARE solve, the closed loop, a two-area toy
// plant whose tie flows must return to schedule, and the controller's limits and errors.
#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>

#include "gridshield/concepts/policy.hpp"
#include "gridshield/control/lqr.hpp"
#include "gridshield/control/lqr_ace.hpp"
#include "gridshield/npcc/plant.hpp"
#include "unit/control/two_area_plant.hpp"

namespace lqr_ace_test {

using gridshield::ActStatus;
using gridshield::ConfigError;
using gridshield::Index;
using gridshield::MatX;
using gridshield::VecX;
namespace ctl = gridshield::control;

/// n units spread over m areas round-robin, a mix of governed and ungoverned units.
ctl::LqrAceParams synthetic_ace_params(int n, int m) {
  ctl::LqrAceParams p;
  p.unit.h_s = VecX::LinSpaced(n, 3.0, 8.0);
  p.unit.d_pu = VecX::LinSpaced(n, 0.0, 2.0);
  p.unit.s_base_mva = VecX::LinSpaced(n, 200.0, 1200.0);
  p.unit.s_rating_mva = p.unit.s_base_mva;
  p.unit.droop_gain_pu = VecX::Constant(n, 20.0);
  for (int i = 0; i < n; i += 3) p.unit.droop_gain_pu[i] = 0.0;
  for (int i = 0; i < n; ++i) p.unit_area.push_back(i % m);
  p.bias_mw_per_0p1hz = VecX::LinSpaced(m, -10.0, -30.0);
  return p;
}

/// The two-area plant of two_area_plant.hpp: observation [f_coi, ACE_0, ACE_1, P_gen_0..3].
using AceToyPlant = control_test::TwoAreaPlant;

/// The LQR-for-ACE model of AceToyPlant: per-unit data on each unit's base, droop and damping
/// converted from MW/Hz, ratings 600 : 300 in area 0 so that its share splits 2 : 1.
ctl::LqrAceParams toy_ace_params() {
  ctl::LqrAceParams p;
  p.unit.h_s = VecX::Constant(4, AceToyPlant::h);
  p.unit.s_base_mva = VecX(4);
  p.unit.d_pu = VecX(4);
  p.unit.droop_gain_pu = VecX(4);
  for (int i = 0; i < 4; ++i) {
    const double s = AceToyPlant::s_unit[i];
    p.unit.s_base_mva[i] = s;
    p.unit.d_pu[i] = AceToyPlant::d_mw_per_hz / 2 * AceToyPlant::f0 / s;
    p.unit.droop_gain_pu[i] = AceToyPlant::droop_mw_per_hz / 2 * AceToyPlant::f0 / s;
  }
  p.unit.s_rating_mva = VecX(4);
  p.unit.s_rating_mva << 600, 300, 500, 500;
  p.unit_area = {0, 0, 1, 1};
  p.bias_mw_per_0p1hz = VecX::Constant(2, -10.0);
  return p;
}

ctl::LqrLimits toy_ace_limits() {
  return ctl::LqrLimits{VecX::Zero(4), VecX::Constant(4, 1000.0), 300.0};
}

/// Componentwise backward error of a CARE solution in the units of x:
///   max_ij |AᵀP + PA − PGP + Q|_ij / (|Aᵀ||P| + |P||A| + |P||G||P| + |Q|)_ij,  G = B R⁻¹ Bᵀ.
/// P spans many decades in these units (p.u. speeds next to MW·s integrals), so a norm-wise
/// residual would be set by rounding in its largest entries; this one asks every entry to be
/// right to a few ulps of the terms it is made of.
double care_componentwise_residual(const ctl::LqrAceModel& md, const MatX& p) {
  const MatX g = md.b * md.r.llt().solve(md.b.transpose());
  const MatX res = md.a.transpose() * p + p * md.a - p * g * p + md.q;
  const MatX pa = p.cwiseAbs(), aa = md.a.cwiseAbs();
  const MatX den = aa.transpose() * pa + pa * aa + pa * g.cwiseAbs() * pa + md.q.cwiseAbs();
  double worst = 0.0;
  for (Index j = 0; j < res.cols(); ++j)
    for (Index i = 0; i < res.rows(); ++i)
      if (den(i, j) > 0) worst = std::max(worst, std::abs(res(i, j)) / den(i, j));
  return worst;
}

}  // namespace lqr_ace_test

static_assert(
    gridshield::PolicyFor<gridshield::control::LqrAceController<lqr_ace_test::AceToyPlant>,
                          lqr_ace_test::AceToyPlant>);
static_assert(
    gridshield::PolicyFor<gridshield::control::LqrAceController<gridshield::power::Npcc140Plant>,
                          gridshield::power::Npcc140Plant>);

TEST_CASE("control::make_lqr_ace_model: structure, swing rows of the LQR, the ACE-sum identity") {
  using namespace lqr_ace_test;
  const int n = 12, m = 3;
  const ctl::LqrAceParams p = synthetic_ace_params(n, m);
  const ctl::LqrAceModel md = ctl::make_lqr_ace_model(p);
  REQUIRE(md.a.rows() == n + m + 1);
  REQUIRE(md.a.cols() == n + m + 1);
  REQUIRE(md.b.rows() == n + m + 1);
  REQUIRE(md.b.cols() == n);
  CHECK(md.n_units == n);
  CHECK(md.n_areas == m);
  const Index w0 = md.omega_offset();
  CHECK(w0 == 1 + m);

  // The Δf filter row and the swing rows are those of control/lqr.hpp's model.
  ctl::LqrPlantParams lp = p.unit;
  lp.bias_mw_per_hz = -10.0 * p.bias_mw_per_0p1hz.sum();
  const ctl::LqrPlantModel lm = ctl::make_lqr_plant_model(lp);
  CHECK(md.a(0, 0) == lm.a(0, 0));
  CHECK((md.a.block(0, w0, 1, n) - lm.a.block(0, 2, 1, n)).norm() == 0.0);
  CHECK(md.a.block(0, 1, 1, m).norm() == 0.0);
  CHECK((md.a.block(w0, w0, n, n) - lm.a.block(2, 2, n, n)).norm() == 0.0);
  CHECK((md.b.bottomRows(n) - lm.b.bottomRows(n)).norm() == 0.0);
  CHECK(md.a.block(w0, 0, n, m + 1).norm() == 0.0);  // speeds depend on no integrator
  CHECK(md.a.col(1).norm() == 0.0);                  // nothing depends on an integrator

  // Each ACE row is −10 B_a Δf plus the closed form of the header:
  //   ΔNI_a = Σ_{j∈a} u_j − W_a Σ_j u_j + 2σ Σ_{i∈a} H_i S_i (Δω_i − ω̄).
  const VecX hs = p.unit.h_s.cwiseProduct(p.unit.s_base_mva);
  const VecX w = hs / hs.sum();
  const double sigma = p.unit.coherency_rate_per_s;
  for (Index a = 0; a < m; ++a) {
    double wa = 0.0, hs_a = 0.0;
    for (Index i = 0; i < n; ++i)
      if (p.unit_area[i] == a) {
        wa += w[i];
        hs_a += hs[i];
      }
    CHECK(md.a(1 + a, 0) == doctest::Approx(-10.0 * p.bias_mw_per_0p1hz[a]));
    for (Index j = 0; j < n; ++j) {
      const bool in = p.unit_area[j] == a;
      INFO("area " << a << ", unit " << j);
      CHECK(md.b(1 + a, j) == doctest::Approx((in ? 1.0 : 0.0) - wa));
      const double coherency = 2.0 * sigma * ((in ? hs[j] : 0.0) - hs_a * w[j]);
      CHECK(md.a(1 + a, w0 + j) == doctest::Approx(coherency).scale(hs.sum()));
    }
  }

  // Σ_a ACE_a = β Δf: the area interchanges cancel (the centre-of-inertia balance), and the
  // sum is control/lqr.hpp's ∫ΣACE row with no tie-sum sensitivity.
  const VecX a_sum = md.a.middleRows(1, m).colwise().sum().transpose();
  const VecX b_sum = md.b.middleRows(1, m).colwise().sum().transpose();
  const double beta = -10.0 * p.bias_mw_per_0p1hz.sum();
  CHECK(a_sum[0] == doctest::Approx(beta));
  CHECK(a_sum[0] == doctest::Approx(lm.a(1, 0)));
  CHECK(a_sum.tail(n + m).cwiseAbs().maxCoeff() < 1e-9 * hs.sum());
  CHECK(b_sum.cwiseAbs().maxCoeff() < 1e-12);
  CHECK(lm.b.row(1).norm() == 0.0);

  // Weights and the momentum scale of the CARE.
  CHECK(md.q(0, 0) == p.q_f);
  CHECK(md.q(2, 2) == p.q_ace_int);
  CHECK(md.q(w0 + 4, w0 + 4) == p.q_omega);
  CHECK(md.r(3, 3) == doctest::Approx(p.r_scale / p.unit.s_rating_mva[3]));
  CHECK((md.q - MatX(md.q.diagonal().asDiagonal())).norm() == 0.0);
  CHECK(md.state_scale[w0 + 2] == doctest::Approx(2.0 * hs[2]));
  CHECK(md.state_scale[0] == doctest::Approx(2.0 * hs.sum() / 60.0));
  CHECK(md.state_scale[1] == 1.0);
  // Defaults documented in the header.
  const ctl::LqrAceParams d;
  CHECK(d.q_f == 100.0);
  CHECK(d.q_ace_int == 100.0);
  CHECK(d.q_omega == 1.0);
  CHECK(d.r_scale == 1e6);
}

TEST_CASE("control::lqr_ace: CARE residual, stable A - BK, rating-proportional gains") {
  using namespace lqr_ace_test;
  const int n = 12, m = 3;
  const ctl::LqrAceParams p = synthetic_ace_params(n, m);
  const ctl::LqrAceModel md = ctl::make_lqr_ace_model(p);
  const ctl::LqrSolution s = ctl::lqr_ace(md);
  MESSAGE("synthetic 12-unit, 3-area LQR for ACE: CARE rel residual (scaled) "
          << s.relative_residual << ", max Re(A - BK) " << s.max_closed_loop_real << " 1/s");
  CHECK(s.relative_residual <= 1e-8);
  REQUIRE(s.k.rows() == n);
  REQUIRE(s.k.cols() == n + m + 1);
  // The CARE in the units of x, entry by entry.
  const double cw = care_componentwise_residual(md, s.p);
  MESSAGE("  componentwise residual in the units of x " << cw);
  CHECK(cw <= 1e-9);
  CHECK((s.k - md.r.llt().solve(md.b.transpose() * s.p)).norm() <= 1e-9 * s.k.norm());
  // A - BK is Hurwitz, computed here rather than taken from the solver.
  Eigen::EigenSolver<MatX> es(md.a - md.b * s.k, false);
  double max_re = -std::numeric_limits<double>::infinity();
  for (Index i = 0; i < es.eigenvalues().size(); ++i)
    max_re = std::max(max_re, es.eigenvalues()[i].real());
  CHECK(max_re < 0.0);
  CHECK(max_re == doctest::Approx(s.max_closed_loop_real).epsilon(1e-6));
  // All units of an area share one column of B and R_ii = c / S_i: gain rows ∝ rating.
  for (Index j = m; j < n; ++j) {
    const Index i = j % m;  // the first unit of the same area
    INFO("unit " << j << " against unit " << i);
    CHECK((s.k.row(j) * p.unit.s_rating_mva[i] - s.k.row(i) * p.unit.s_rating_mva[j]).norm() <=
          1e-9 * s.k.row(j).norm() * p.unit.s_rating_mva[i]);
  }
  // Each area's own units answer its integral: the area's summed gain on z_a is the largest.
  for (Index a = 0; a < m; ++a) {
    VecX by_area = VecX::Zero(m);
    for (Index j = 0; j < n; ++j) by_area[p.unit_area[j]] += s.k(j, 1 + a);
    Index best = 0;
    by_area.maxCoeff(&best);
    CHECK(best == a);
    CHECK(by_area[a] > 0.0);
  }

  // Why the solve is scaled: in the units of x, even the 4-unit toy model defeats the CARE
  // (relative residual 0.04 against the 1e-6 it must reach); scaled, the gain satisfies the
  // CARE of the unscaled model.
  const ctl::LqrAceModel tm = ctl::make_lqr_ace_model(toy_ace_params());
  CHECK_THROWS_AS(ctl::lqr(tm.a, tm.b, tm.q, tm.r), gridshield::ConvergenceError);
  const ctl::LqrSolution ts = ctl::lqr_ace(tm);
  CHECK(care_componentwise_residual(tm, ts.p) <= 1e-9);
}

TEST_CASE("control::LqrAceController returns both areas' ACE to zero (two-area toy plant)") {
  using namespace lqr_ace_test;
  const ctl::LqrAceParams p = toy_ace_params();
  const ctl::LqrSolution s = ctl::lqr_ace(ctl::make_lqr_ace_model(p));
  AceToyPlant plant;
  ctl::LqrAceController<AceToyPlant> c(s.k, p.unit_area, ctl::LqrObservationMap{0, 1, 2, 3},
                                       toy_ace_limits(), 0.1);
  VecX obs, act(4);
  plant.observe(obs);
  REQUIRE(c.act(obs, act) == ActStatus::ok);
  CHECK((act - obs.tail(4)).cwiseAbs().maxCoeff() < 1e-12);  // at rest: the dispatch is held
  plant.load[0] = 90.0;                                      // +90 MW of load in area 0
  double nadir = 60.0, peak_ace1 = 0.0;
  for (int k = 0; k < 3000; ++k) {  // 300 s
    plant.observe(obs);
    nadir = std::min(nadir, obs[0]);
    peak_ace1 = std::max(peak_ace1, std::abs(obs[2]));
    REQUIRE(c.act(obs, act) == ActStatus::ok);
    (void)plant.step(act);
  }
  plant.observe(obs);
  {
    INFO("ACE = " << obs[1] << ", " << obs[2] << " MW; f = " << obs[0] << " Hz; nadir " << nadir
                  << "; peak |ACE_1| " << peak_ace1 << "; setpoints " << act.transpose());
    CHECK(nadir < 59.99);     // the step really disturbed the frequency
    CHECK(peak_ace1 > 10.0);  // and drew on area 1 through the tie
    CHECK(std::abs(obs[1]) < 0.05);
    CHECK(std::abs(obs[2]) < 0.05);
    CHECK(std::abs(obs[0] - 60.0) < 1e-3);
    // Area 0 picks up the 90 MW, 2:1 by rating; area 1's units are back on schedule.
    CHECK(act[0] - 400.0 == doctest::Approx(60.0).epsilon(1e-3));
    CHECK(act[1] - 200.0 == doctest::Approx(30.0).epsilon(1e-3));
    CHECK(std::abs(act[2] - 300.0) < 0.05);
    CHECK(std::abs(act[3] - 300.0) < 0.05);
  }

  // The LQR of control/lqr.hpp on the same plant restores the frequency but, integrating only
  // Σ ACE, leaves the tie off schedule: area 1 keeps carrying part of area 0's load.
  ctl::LqrPlantParams lp = p.unit;
  lp.bias_mw_per_hz = 200.0;
  const ctl::LqrPlantModel lm = ctl::make_lqr_plant_model(lp);
  const ctl::LqrSolution ls = ctl::lqr(lm.a, lm.b, lm.q, lm.r);
  AceToyPlant other;
  ctl::LqrController<AceToyPlant> old(ls.k, ctl::LqrObservationMap{0, 1, 2, 3}, toy_ace_limits(),
                                      0.1);
  other.observe(obs);
  other.load[0] = 90.0;
  for (int k = 0; k < 3000; ++k) {
    other.observe(obs);
    REQUIRE(old.act(obs, act) == ActStatus::ok);
    (void)other.step(act);
  }
  other.observe(obs);
  MESSAGE("toy 90 MW step, after 300 s: LQR for ACE |ACE_1| < 0.05 MW; LQR |ACE_1| = "
          << std::abs(obs[2]) << " MW, area 1 moved by " << act[2] + act[3] - 600.0 << " MW");
  CHECK(std::abs(obs[0] - 60.0) < 1e-3);
  CHECK(std::abs(obs[2]) > 10.0);
}

TEST_CASE("control::LqrAceController: the documented law, rebias, invalid observations, reset") {
  using namespace lqr_ace_test;
  const ctl::LqrAceParams p = toy_ace_params();
  const ctl::LqrSolution s = ctl::lqr_ace(ctl::make_lqr_ace_model(p));
  ctl::LqrAceController<AceToyPlant> c(s.k, p.unit_area, ctl::LqrObservationMap{0, 1, 2, 3},
                                       toy_ace_limits(), 0.1);
  CHECK(c.n_units() == 4);
  CHECK(c.n_areas() == 2);
  VecX obs(7), out(4);
  obs << 59.99, 3.0, -2.0, 400, 200, 300, 300;
  REQUIRE(c.act(obs, out) == ActStatus::ok);
  // x = [f − f0, ACE dt (per area), Δω = (f − f0)/f0 for every unit], u = −K x
  const double df = obs[0] - 60.0;
  VecX x(7);
  x << df, 3.0 * 0.1, -2.0 * 0.1, VecX::Constant(4, df / 60.0);
  CHECK((c.state() - x).norm() < 1e-15);
  CHECK((c.ace_integral_mw_s() - x.segment(1, 2)).norm() < 1e-15);
  const VecX expect = obs.tail(4) - s.k * x;
  CHECK((out - expect).norm() < 1e-9);
  obs[1] = 5.0;
  REQUIRE(c.act(obs, out) == ActStatus::ok);
  CHECK(c.state()[1] == doctest::Approx(3.0 * 0.1 + 5.0 * 0.1));
  CHECK(c.state()[2] == doctest::Approx(-2.0 * 0.1 * 2));

  // Non-finite input: invalid, previous output kept, integrators untouched.
  const VecX keep = out, x_keep = c.state();
  for (const Index bad : {Index{0}, Index{2}, Index{5}}) {
    VecX o = obs;
    o[bad] = std::numeric_limits<double>::quiet_NaN();
    out.setConstant(-1.0);
    CHECK(c.act(o, out) == ActStatus::invalid_observation);
    CHECK(out == keep);
    CHECK(c.state() == x_keep);
  }
  VecX shorter = obs.head(6);
  CHECK(c.act(shorter, out) == ActStatus::invalid_observation);
  VecX wrong_out(3);
  CHECK(c.act(obs, wrong_out) == ActStatus::invalid_observation);

  // reset: integrators zero, base dispatch re-read.
  c.reset();
  obs << 60.0, 0.0, 0.0, 410, 190, 300, 300;
  REQUIRE(c.act(obs, out) == ActStatus::ok);
  CHECK(c.state().norm() == 0.0);
  CHECK((out - obs.tail(4)).norm() == 0.0);

  // Rebias: the integrated error is ACE + rebias (f − f0).
  ctl::LqrAceOptions opt;
  opt.rebias_mw_per_hz = ctl::lqr_ace_rebias(VecX::Constant(2, -30.0), VecX::Constant(2, -10.0));
  CHECK(opt.rebias_mw_per_hz[0] == doctest::Approx(200.0));
  ctl::LqrAceController<AceToyPlant> r(s.k, p.unit_area, ctl::LqrObservationMap{0, 1, 2, 3},
                                       toy_ace_limits(), 0.1, nullptr, opt);
  obs << 59.9, 5.0, 5.0, 400, 200, 300, 300;
  REQUIRE(r.act(obs, out) == ActStatus::ok);
  CHECK(r.state()[1] == doctest::Approx((5.0 - 20.0) * 0.1));
  CHECK(r.state()[2] == doctest::Approx((5.0 - 20.0) * 0.1));
}

TEST_CASE("control::LqrAceController: on_applied tracks the action in force (bumpless)") {
  using namespace lqr_ace_test;
  const ctl::LqrAceParams p = toy_ace_params();
  const ctl::LqrSolution s = ctl::lqr_ace(ctl::make_lqr_ace_model(p));
  ctl::LqrAceController<AceToyPlant> c(s.k, p.unit_area, ctl::LqrObservationMap{0, 1, 2, 3},
                                       toy_ace_limits(), 0.1);
  ctl::LqrAceController<AceToyPlant> twin(s.k, p.unit_area, ctl::LqrObservationMap{0, 1, 2, 3},
                                          toy_ace_limits(), 0.1);
  VecX obs(7), out(4), out2(4);
  obs << 59.99, 3.0, -2.0, 400, 200, 300, 300;
  REQUIRE(c.act(obs, out) == ActStatus::ok);
  REQUIRE(twin.act(obs, out2) == ActStatus::ok);
  // its own output applied: nothing changes (the two stay identical)
  c.on_applied(out);
  twin.on_applied(out2);
  REQUIRE(c.act(obs, out) == ActStatus::ok);
  REQUIRE(twin.act(obs, out2) == ActStatus::ok);
  CHECK((out - out2).norm() == 0.0);
  // something else applied (a fallback's action): the next output continues from it, by the
  // same increment the untracked controller makes from its own last output
  const VecX fallback = (VecX(4) << 395, 205, 300, 300).finished();
  const VecX before = out2;
  c.on_applied(fallback);
  twin.on_applied(out2);
  obs[1] = 4.0;
  REQUIRE(c.act(obs, out) == ActStatus::ok);
  REQUIRE(twin.act(obs, out2) == ActStatus::ok);
  CHECK((out - fallback - (out2 - before)).norm() < 1e-9);
  // bad input is ignored
  VecX nan = fallback;
  nan[0] = std::numeric_limits<double>::quiet_NaN();
  c.on_applied(nan);
  c.on_applied(VecX(3));
  twin.on_applied(out2);
  const VecX b1 = out, b2 = out2;
  REQUIRE(c.act(obs, out) == ActStatus::ok);
  REQUIRE(twin.act(obs, out2) == ActStatus::ok);
  CHECK((out - b1 - (out2 - b2)).norm() < 1e-9);
}

TEST_CASE("control::LqrAceController: capacity and ramp clips, anti-windup per area") {
  using namespace lqr_ace_test;
  const ctl::LqrAceParams p = toy_ace_params();
  const ctl::LqrSolution s = ctl::lqr_ace(ctl::make_lqr_ace_model(p));
  ctl::LqrLimits lim = toy_ace_limits();
  lim.p_max_mw << 400, 200, 1000, 1000;  // area 0 has no headroom up at all
  lim.ramp_mw_per_step = 5.0;
  ctl::LqrAceOptions no_aw;
  no_aw.anti_windup = false;
  ctl::LqrAceController<AceToyPlant> aw(s.k, p.unit_area, ctl::LqrObservationMap{0, 1, 2, 3}, lim,
                                        0.1);
  ctl::LqrAceController<AceToyPlant> plain(s.k, p.unit_area, ctl::LqrObservationMap{0, 1, 2, 3},
                                           lim, 0.1, nullptr, no_aw);
  VecX obs(7), out(4), out_plain(4);
  obs << 60.0, -50.0, 0.0, 400, 200, 300, 300;  // area 0 short of 50 MW
  for (int k = 0; k < 30; ++k) {
    const VecX prev = out;
    REQUIRE(aw.act(obs, out) == ActStatus::ok);
    REQUIRE(plain.act(obs, out_plain) == ActStatus::ok);
    CHECK(out[0] <= 400.0);
    CHECK(out[1] <= 200.0);
    if (k > 0) CHECK((out - prev).cwiseAbs().maxCoeff() <= 5.0 + 1e-9);
  }
  // Area 0 is clipped at its capacity from the first act on: its integrator stopped there
  // (one act of ACE_0 dt), while without anti-windup it kept winding.
  CHECK(aw.ace_integral_mw_s()[0] == doctest::Approx(-5.0));
  CHECK(plain.ace_integral_mw_s()[0] == doctest::Approx(-50.0 * 0.1 * 30));
  CHECK(aw.ace_integral_mw_s()[1] == 0.0);
  // Once the ACE turns (+20 MW), the integral with anti-windup crosses zero within three acts
  // and area 0 comes down; the wound-up one needs 75 acts to unwind and holds it at its limit.
  obs[1] = 20.0;
  for (int k = 0; k < 5; ++k) {
    REQUIRE(aw.act(obs, out) == ActStatus::ok);
    REQUIRE(plain.act(obs, out_plain) == ActStatus::ok);
  }
  CHECK(aw.ace_integral_mw_s()[0] == doctest::Approx(-5.0 + 5 * 20.0 * 0.1));
  CHECK(out[0] < 400.0);
  CHECK(out[1] < 200.0);
  CHECK(out_plain[0] == doctest::Approx(400.0));
  CHECK(out_plain[1] == doctest::Approx(200.0));
}

TEST_CASE("control::make_lqr_ace_model and LqrAceController reject bad dimensions, naming them") {
  using namespace lqr_ace_test;
  const ctl::LqrAceParams good = toy_ace_params();
  ctl::LqrAceParams p = good;
  p.unit_area.pop_back();
  CHECK_THROWS_WITH_AS(ctl::make_lqr_ace_model(p),
                       doctest::Contains("LqrAceParams.unit_area has 3 entries, expected 4"),
                       ConfigError);
  p = good;
  p.unit_area[3] = 2;
  CHECK_THROWS_WITH_AS(ctl::make_lqr_ace_model(p),
                       doctest::Contains("LqrAceParams.unit_area[3] = 2 is out of range"),
                       ConfigError);
  p = good;
  p.unit_area = {0, 0, 0, 0};
  CHECK_THROWS_WITH_AS(ctl::make_lqr_ace_model(p),
                       doctest::Contains("LqrAceParams.unit_area: area 1 has no units"),
                       ConfigError);
  p = good;
  p.bias_mw_per_0p1hz.resize(0);
  CHECK_THROWS_WITH_AS(ctl::make_lqr_ace_model(p),
                       doctest::Contains("LqrAceParams.bias_mw_per_0p1hz is empty"), ConfigError);
  p = good;
  p.bias_mw_per_0p1hz[1] = 5.0;
  CHECK_THROWS_WITH_AS(ctl::make_lqr_ace_model(p),
                       doctest::Contains("LqrAceParams.bias_mw_per_0p1hz must be finite and <= 0"),
                       ConfigError);
  p = good;
  p.unit.d_pu.resize(3);
  CHECK_THROWS_WITH_AS(ctl::make_lqr_ace_model(p),
                       doctest::Contains("LqrPlantParams.d_pu has 3 entries, expected 4"),
                       ConfigError);
  p = good;
  p.unit.tie_sum_sensitivity = VecX::Zero(4);
  CHECK_THROWS_WITH_AS(ctl::make_lqr_ace_model(p),
                       doctest::Contains("LqrAceParams.unit.tie_sum_sensitivity must be empty"),
                       ConfigError);
  p = good;
  p.q_ace_int = -1.0;
  CHECK_THROWS_WITH_AS(ctl::make_lqr_ace_model(p), doctest::Contains("LqrAceParams.q_ace_int"),
                       ConfigError);
  p = good;
  p.r_scale = 0.0;
  CHECK_THROWS_WITH_AS(ctl::make_lqr_ace_model(p), doctest::Contains("LqrAceParams.r_scale"),
                       ConfigError);

  const ctl::LqrObservationMap map{0, 1, 2, 3};
  const MatX k = MatX::Zero(4, 7);
  using C = ctl::LqrAceController<AceToyPlant>;
  CHECK_THROWS_WITH_AS(C(MatX::Zero(4, 6), good.unit_area, map, toy_ace_limits(), 0.1),
                       doctest::Contains("gain is 4x6, expected n x (n + n_areas + 1)"),
                       ConfigError);
  CHECK_THROWS_WITH_AS(C(k, {0, 0, 1}, map, toy_ace_limits(), 0.1),
                       doctest::Contains("LqrAceController.unit_area has 3 entries, expected 4"),
                       ConfigError);
  CHECK_THROWS_WITH_AS(C(k, {0, 0, 1, 7}, map, toy_ace_limits(), 0.1),
                       doctest::Contains("LqrAceController.unit_area[3] = 7 is out of range"),
                       ConfigError);
  ctl::LqrLimits lim = toy_ace_limits();
  lim.p_max_mw.resize(3);
  CHECK_THROWS_WITH_AS(C(k, good.unit_area, map, lim, 0.1),
                       doctest::Contains("limits.p_min_mw and p_max_mw must have 4 entries"),
                       ConfigError);
  CHECK_THROWS_WITH_AS(C(k, good.unit_area, map, toy_ace_limits(), 0.0),
                       doctest::Contains("dt_s must be finite and > 0"), ConfigError);
  ctl::LqrObservationMap bad_map = map;
  bad_map.n_areas = 0;
  CHECK_THROWS_WITH_AS(C(k, good.unit_area, bad_map, toy_ace_limits(), 0.1),
                       doctest::Contains("map.n_areas must be >= 1"), ConfigError);
  ctl::LqrAceOptions opt;
  opt.rebias_mw_per_hz = VecX::Zero(3);
  CHECK_THROWS_WITH_AS(C(k, good.unit_area, map, toy_ace_limits(), 0.1, nullptr, opt),
                       doctest::Contains("options.rebias_mw_per_hz must be empty or have 2"),
                       ConfigError);
  CHECK_THROWS_WITH_AS(ctl::lqr_ace_rebias(VecX::Zero(2), VecX::Zero(3)),
                       doctest::Contains("observed_bias_mw_per_0p1hz has 3 entries, expected 2"),
                       ConfigError);
}
