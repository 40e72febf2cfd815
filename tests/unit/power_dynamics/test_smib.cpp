// SPDX-License-Identifier: MIT
// Single machine against an infinite bus: analytic swing frequency and damping, initial
// derivatives, second-order convergence of the trapezoidal rule.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

#include "gridshield/power/dynamics/trapezoid.hpp"
#include "gridshield/power/small_signal.hpp"
#include "smib_fixture.hpp"

using namespace gridshield;
using namespace gridshield::power;
using namespace gridshield::power::dynamics;

namespace {

struct Analytic {
  double wn, zeta, wd;
};

// Linearised classical swing: 2H dDw/dt = -Ks Ddelta - D Dw, ddelta/dt = w0 dw (the torques
// (Pm - D dw)/(1+dw) and Pe/(1+dw) change with the speed alike, so at Pe = Pm only D damps, as
// in PSS/E's GENCLS, docs/plant.md#validation-against-psse).
Analytic analytic(const DaeSystem& sys, double h, double d) {
  const auto& u0 = sys.units()[0];
  const auto& u1 = sys.units()[1];
  const double x_tot = 0.25 + smib::kXLine + smib::kXInf;
  const double d12 = sys.x()[u0.off] - sys.x()[u1.off];
  const double ks = u0.e_mag * u1.e_mag * std::cos(d12) / x_tot;
  const double w0 = 2 * std::numbers::pi * 60;
  const double wn = std::sqrt(w0 * ks / (2 * h));
  const double zeta = d / (2 * h) / (2 * wn);
  return {wn, zeta, wn * std::sqrt(1 - zeta * zeta)};
}

}  // namespace

TEST_CASE("DaeSystem SMIB GENCLS initialises with every derivative zero") {
  DaeSystem sys(smib::grid(), parse_dyr(smib::dyr_gencls(3.5, 2.0)));
  VecX f(sys.n_states());
  DaeSystem::VecC inj(sys.n_gen_bus());
  sys.eval_f(sys.x(), sys.y(), f, inj);
  CHECK(f.cwiseAbs().maxCoeff() < 1e-12);
  VecX g(2 * sys.n_gen_bus());
  sys.eval_g(sys.y(), inj, g);
  CHECK(g.cwiseAbs().maxCoeff() < 1e-12);
  // algebraic solution reproduces the given terminal voltage
  CHECK(std::abs(DaeSystem::vg(sys.y(), 0) - Complex(smib::kV1, 0.0)) < 1e-12);
  // E' = V + jX' I (PSS/E GENCLS initialisation)
  const Complex i = std::conj(Complex(smib::kP, smib::kQ) / Complex(smib::kV1, 0));
  const Complex e = Complex(smib::kV1, 0) + Complex(0, 0.25) * i;
  CHECK(sys.units()[0].e_mag == doctest::Approx(std::abs(e)).epsilon(1e-12));
  CHECK(sys.x()[0] == doctest::Approx(std::arg(e)).epsilon(1e-12));
}

TEST_CASE("small-signal eigenvalues of SMIB GENCLS match the analytic swing mode") {
  const double h = 3.5, d = 2.0;
  DaeSystem sys(smib::grid(), parse_dyr(smib::dyr_gencls(h, d)));
  const Analytic an = analytic(sys, h, d);
  const auto ss = analyse_small_signal(sys, sys.x(), sys.y());
  const auto band = ss.band();
  REQUIRE(band.size() == 1);
  const Mode& m = ss.modes[band[0]];
  CHECK(m.lambda.imag() == doctest::Approx(an.wd).epsilon(1e-4));
  CHECK(m.lambda.real() == doctest::Approx(-an.zeta * an.wn).epsilon(1e-4));
  CHECK(m.damping_ratio == doctest::Approx(an.zeta).epsilon(1e-4));
  // the machine's own states carry the mode
  CHECK(m.participation[0].first <= 1);
  CHECK(m.participation[0].second + m.participation[1].second > 0.9);
}

TEST_CASE("TrapezoidSolver SMIB swing frequency and decay match the analytic solution") {
  const double h = 3.5, d = 2.0;
  DaeSystem sys(smib::grid(), parse_dyr(smib::dyr_gencls(h, d)));
  const Analytic an = analytic(sys, h, d);
  const double delta0 = sys.x()[0];
  sys.x_mut()[0] += 0.01;  // small rotor-angle kick
  sys.solve_algebraic(sys.x(), sys.y_mut());
  TrapezoidSolver ts(sys);
  const double dt = 1.0 / 480.0;
  double t = 0.0, prev = sys.x()[0] - delta0;
  std::vector<double> crossings, peaks;
  double prev2 = prev;
  for (int k = 0; k < 480 * 6; ++k) {
    REQUIRE(ts.step(dt) == TrapStatus::ok);
    t += dt;
    const double cur = sys.x()[0] - delta0 - (sys.x()[2] - sys.x_mut()[2]);
    if (prev > 0 && cur <= 0) crossings.push_back(t - dt * cur / (cur - prev));
    if (k > 1 && prev > prev2 && prev > cur) peaks.push_back(prev);
    prev2 = prev;
    prev = cur;
  }
  REQUIRE(crossings.size() >= 3);
  const double period = (crossings.back() - crossings.front()) / double(crossings.size() - 1);
  CHECK(2 * std::numbers::pi / period == doctest::Approx(an.wd).epsilon(2e-3));
  REQUIRE(peaks.size() >= 3);
  const double decay = std::log(peaks[0] / peaks[1]) / period;
  CHECK(decay == doctest::Approx(an.zeta * an.wn).epsilon(2e-2));
}

TEST_CASE("TrapezoidSolver converges at second order (halving h cuts the error ~4x)") {
  auto run = [](double dt) {
    DaeSystem sys(smib::grid(), parse_dyr(smib::dyr_genrou()));
    sys.x_mut()[0] += 0.05;
    sys.solve_algebraic(sys.x(), sys.y_mut());
    TrapezoidSolver ts(sys, {1e-11, 40, 4});
    const int n = static_cast<int>(std::lround(1.0 / dt));
    for (int k = 0; k < n; ++k) REQUIRE(ts.step(dt) == TrapStatus::ok);
    return VecX(sys.x());
  };
  const VecX ref = run(1.0 / 3840);
  const double e1 = (run(1.0 / 60) - ref).cwiseAbs().maxCoeff();
  const double e2 = (run(1.0 / 120) - ref).cwiseAbs().maxCoeff();
  const double e3 = (run(1.0 / 240) - ref).cwiseAbs().maxCoeff();
  MESSAGE("errors: " << e1 << " " << e2 << " " << e3);
  CHECK(e1 / e2 == doctest::Approx(4.0).epsilon(0.15));
  CHECK(e2 / e3 == doctest::Approx(4.0).epsilon(0.15));
}

TEST_CASE("GENROU + IEEEX1 + TGOV1 initialise with every derivative zero (saturation on)") {
  DaeSystem sys(smib::grid(750.0), parse_dyr(smib::dyr_genrou()));
  VecX f(sys.n_states());
  DaeSystem::VecC inj(sys.n_gen_bus());
  sys.eval_f(sys.x(), sys.y(), f, inj);
  CHECK(f.cwiseAbs().maxCoeff() < 1e-10);
  const auto& u = sys.units()[0];
  CHECK(u.kind == MachineKind::genrou);
  CHECK(u.n == 6 + 5 + 2);
  // PSS/E initialisation identities: Pm = Pe (air gap, Ra = 0) on MBASE, valve = Pm,
  // VR = (KE + SE(Efd)) Efd, Vref = Vt + VR/KA, rate-feedback state = Efd.
  const double pm = sys.unit_pm(0, sys.x().data());
  CHECK(pm == doctest::Approx(smib::kP * 100.0 / 750.0).epsilon(1e-10));
  const double* xu = sys.x().data() + u.off;
  const double efd = xu[u.off_exc + 3];
  const auto& ex = sys.ieeex1()[0];
  Ieeex1Const c(ex);
  CHECK(xu[u.off_exc + 2] == doctest::Approx((ex.ke + c.se(efd)) * efd).epsilon(1e-12));
  CHECK(xu[u.off_exc + 4] == doctest::Approx(efd));
  CHECK(u.vref == doctest::Approx(smib::kV1 + xu[u.off_exc + 2] / ex.ka).epsilon(1e-12));
  // terminal voltage reproduced by the algebraic solution
  CHECK(std::abs(DaeSystem::vg(sys.y(), 0) - Complex(smib::kV1, 0.0)) < 1e-10);
  // saturation active here: Sat(|psi''|) > 0 and still zero derivatives
  GenrouConst gc(sys.genrou()[0]);
  double pd, pq;
  genrou_psi_pp(gc, xu, pd, pq);
  CHECK(gc.sat(std::hypot(pd, pq)) > 0.0);
}

TEST_CASE("PSS/E quadratic saturation passes through its two points") {
  const QuadSat q = QuadSat::fit(1.0, 0.05, 1.2, 0.3);
  CHECK(q(1.0) == doctest::Approx(0.05).epsilon(1e-12));
  CHECK(q(1.2) == doctest::Approx(0.3).epsilon(1e-12));
  CHECK(q(q.a * 0.99) == 0.0);
  const QuadSat e = QuadSat::fit(2.0, 0.0016, 3.0, 1.73);
  CHECK(e(2.0) == doctest::Approx(0.0016).epsilon(1e-10));
  CHECK(e(3.0) == doctest::Approx(1.73).epsilon(1e-10));
  CHECK(QuadSat::fit(1.0, 0.0, 1.2, 0.0)(5.0) == 0.0);
}

TEST_CASE("IEEEX1 bypasses zero TR/TB and its non-windup limiter holds VR") {
  Ieeex1Params p;
  p.ka = 50;
  p.ta_s = 0.06;
  p.vrmax = 1.0;
  p.vrmin = -1.0;
  p.ke = -0.02;
  p.te_s = 0.5;
  p.kf = 0.08;
  p.tf_s = 1.0;
  Ieeex1Const c(p);
  CHECK(c.n_states == 3);
  double x[3] = {1.0, 1.5, 1.5};
  double f[3];
  ieeex1_f(p, c, x, 0.5, 1.0, f);  // large positive error, VR at VRMAX: held
  CHECK(limiter_holds(x[c.i_vr], f[c.i_vr], c.vrmin, c.vrmax));
  ieeex1_f(p, c, x, 0.5, 1.0, f, true);
  CHECK(f[c.i_vr] == 0.0);
  x[0] = 0.5;
  ieeex1_f(p, c, x, 0.5, 1.0, f);
  CHECK(f[c.i_vr] > 0.0);
  CHECK(!limiter_holds(x[c.i_vr], f[c.i_vr], c.vrmin, c.vrmax));
  // negative KE: exciter self-excitation term has the sign of the data
  CHECK(f[c.i_efd] == doctest::Approx((0.5 - (p.ke + c.se(1.5)) * 1.5) / p.te_s));
}

TEST_CASE("TGOV1 valve limit and lead-lag") {
  Tgov1Params p;
  p.r_pu = 0.05;
  p.t1_s = 0.5;
  p.vmax_pu = 1.0;
  p.vmin_pu = 0.3;
  p.t2_s = 2.0;
  p.t3_s = 6.0;
  Tgov1Const c(p);
  double x[2] = {1.0, 0.8}, f[2];
  tgov1_f(p, c, x, 1.2, 0.0, f);
  CHECK(limiter_holds(x[0], f[0], c.vmin, c.vmax));  // at VMAX and pushed up
  tgov1_f(p, c, x, 1.2, 0.02, f);                    // speed high: valve closes
  CHECK(f[0] < 0.0);
  CHECK(tgov1_pm(p, c, x, 0.0) == doctest::Approx(2.0 / 6.0 * 1.0 + (1 - 2.0 / 6.0) * 0.8));
}
