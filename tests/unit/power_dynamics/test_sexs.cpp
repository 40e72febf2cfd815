// SPDX-License-Identifier: MIT
// SEXS exciter: DYR fields and errors, flat start, the open-circuit Vref step against the
// closed-form second-order response, the non-windup EMAX limit against the first-order field
// response, and the zero-TE static form against the lead-lag's closed form.
#include <doctest/doctest.h>

#include <cmath>
#include <string>

#include "gridshield/power/dynamics/trapezoid.hpp"
#include "smib_fixture.hpp"

using namespace gridshield;
using namespace gridshield::power;
using namespace gridshield::power::dynamics;

namespace {

// Open-circuit machine for the exciter tests: GENSAL without saturation and with X''d so close
// to X'd (and T''do so short) that the damper winding hardly couples (kd2 = 7e-4, K1d = 3e-3):
// Vt = E'q to ~1e-7 of the step, and the field is the single lag 1/(1 + sT'do), T'do = 5 s.
const char* const kSexsMachine =
    "1 'GENSAL' 1  5.0 0.001 0.1  3.0 0.0  1.0 0.6 0.3 0.2999 0.15 0.0 0.0 /\n";

std::string sexs_rec(double ta_tb, double tb, double k, double te, double emin, double emax) {
  return "1 'SEXS' 1 " + std::to_string(ta_tb) + " " + std::to_string(tb) + " " +
         std::to_string(k) + " " + std::to_string(te) + " " + std::to_string(emin) + " " +
         std::to_string(emax) + " /\n";
}

struct SexsRun {
  DaeSystem sys;
  TrapezoidSolver ts;
  explicit SexsRun(const std::string& dyr, const gridshield::power::dynamics::GridData& g)
      : sys(g, parse_dyr(dyr)), ts(sys, TrapOptions{1e-12, 40, 6}) {}
  double vt() const { return std::abs(DaeSystem::vg(sys.y(), 0)); }
  double efd() const {
    const Unit& u = sys.units()[0];
    return sys.x()[u.off + u.off_exc + sys.sexs_const()[0].i_efd];
  }
  void set_vref(double v) {
    sys.set_unit_voltage_reference(0, v);
    ts.restart();
  }
};

}  // namespace

TEST_CASE("parse_dyr reads SEXS in PSS/E field order, and its errors name line and field") {
  const DyrCase c = parse_dyr("3 'SEXS' 1 0.1 10.0 100.0 0.05 -4.0 4.5 /", "s.dyr");
  REQUIRE(c.sexs.size() == 1);
  const SexsParams& p = c.sexs[0];
  CHECK(p.bus == 3);
  CHECK(p.line == 1);
  CHECK(p.ta_tb == 0.1);
  CHECK(p.tb_s == 10.0);
  CHECK(p.k == 100.0);
  CHECK(p.te_s == 0.05);
  CHECK(p.emin == -4.0);
  CHECK(p.emax == 4.5);
  CHECK_THROWS_WITH_AS(parse_dyr("\n3 'SEXS' 1 0.1 10 100 0.05 -4 /", "a.dyr"),
                       "[gridshield.load_error] a.dyr:2: SEXS at bus 3 needs 6 parameters, got 5",
                       LoadError);
  CHECK_THROWS_WITH_AS(parse_dyr("3 'SEXS' 1 0.1 10 0 0.05 -4 4 /", "b.dyr"),
                       "[gridshield.load_error] b.dyr:1: SEXS field K = 0 violates K > 0",
                       LoadError);
  CHECK_THROWS_WITH_AS(parse_dyr("3 'SEXS' 1 0.1 10 100 0.05 4 -4 /", "c.dyr"),
                       "[gridshield.load_error] c.dyr:1: SEXS field EMIN = 4 violates EMIN <= EMAX",
                       LoadError);
  CHECK_THROWS_WITH_AS(parse_dyr("3 'SEXS' 1 0.1 10 100 -0.05 -4 4 /", "d.dyr"),
                       "[gridshield.load_error] d.dyr:1: SEXS field TE = -0.05 violates TE >= 0",
                       LoadError);
  CHECK_THROWS_WITH_AS(parse_dyr("3 'SEXS' 1 -0.1 10 100 0.05 -4 4 /", "e.dyr"),
                       "[gridshield.load_error] e.dyr:1: SEXS field TA/TB = -0.1 violates "
                       "TA/TB >= 0",
                       LoadError);
  CHECK_THROWS_AS(parse_dyr("3 'SEXS' 1 0.1 10x 100 0.05 -4 4 /", "f.dyr"), LoadError);
}

TEST_CASE("SEXS on GENSAL and on GENROU: a flat start stays flat for 10 s") {
  const std::string gensal =
      "1 'GENSAL' 1  5.0 0.05 0.1  3.0 0.0  1.0 0.6 0.3 0.2 0.15 0.1 0.3 /\n";
  const std::string genrou =
      "1 'GENROU' 1 5.7 0.03 0.35 0.05 4.64 0 1.905 1.8075 0.36 0.36 0.2327 0.2027 0.05 0.3 /\n";
  for (const std::string& mach : {gensal, genrou}) {
    SexsRun r(mach + sexs_rec(0.1, 10.0, 100.0, 0.05, -4.0, 5.0) + "2 'GENCLS' 1 1.0E9 0.0 /\n",
              smib::grid());
    const Unit& u = r.sys.units()[0];
    CHECK(u.exc_kind == ExciterKind::sexs);
    CHECK(u.exciter == -1);  // the IEEEX1 index stays -1
    VecX f(r.sys.n_states());
    DaeSystem::VecC inj(r.sys.n_gen_bus());
    r.sys.eval_f(r.sys.x(), r.sys.y(), f, inj);
    CHECK(f.cwiseAbs().maxCoeff() < 1e-10);  // GENROU's initial Newton stops at 1e-13
    // PSS/E initialisation: Efd = the machine's, x_ll = Efd/K, Vref = Vt + Efd/K
    const double efd0 = r.efd();
    CHECK(efd0 == doctest::Approx(u.efd_const).epsilon(1e-14));
    CHECK(u.vref == doctest::Approx(smib::kV1 + efd0 / 100.0).epsilon(1e-14));
    const VecX x0 = r.sys.x();
    double drift = 0.0;
    for (int k = 0; k < 600; ++k) {
      REQUIRE(r.ts.step(1.0 / 60.0) == TrapStatus::ok);
      drift = std::max(drift, (r.sys.x() - x0).cwiseAbs().maxCoeff());
    }
    MESSAGE("SEXS flat start 10 s: max |x - x0| = " << drift);
    CHECK(drift < 1e-9);
  }
}

TEST_CASE("SEXS open-circuit Vref step matches the closed-form second-order response") {
  // TA/TB = 1 (no lead-lag), no limits reached: Vt/Vref = K / ((1 + sTE)(1 + sT'do) + K).
  const double k = 50.0, te = 0.1, tdo = 5.0, dv = 0.01;
  SexsRun r(std::string(kSexsMachine) + sexs_rec(1.0, 1.0, k, te, -10.0, 10.0),
            smib::open_circuit_grid(1.0));
  CHECK(r.vt() == doctest::Approx(1.0).epsilon(1e-14));
  r.set_vref(r.sys.units()[0].vref + dv);
  const double wn = std::sqrt((1.0 + k) / (te * tdo));
  const double zeta = (te + tdo) / (te * tdo) / (2.0 * wn);
  const double wd = wn * std::sqrt(1.0 - zeta * zeta);
  const double h = 1.0 / 1200.0;
  double err = 0.0, peak = 0.0;
  for (int n = 1; n <= 3 * 1200; ++n) {
    REQUIRE(r.ts.step(h) == TrapStatus::ok);
    const double t = n * h;
    const double truth =
        1.0 +
        dv * k / (1.0 + k) *
            (1.0 - std::exp(-zeta * wn * t) *
                       (std::cos(wd * t) + zeta / std::sqrt(1.0 - zeta * zeta) * std::sin(wd * t)));
    err = std::max(err, std::abs(r.vt() - truth));
    peak = std::max(peak, r.vt() - 1.0);
  }
  MESSAGE("SEXS step: zeta " << zeta << ", wn " << wn << " rad/s, overshoot "
                             << peak / (dv * k / (1 + k)) - 1.0 << ", max |Vt - closed form| "
                             << err);
  CHECK(peak > dv * k / (1 + k) * 1.1);  // an underdamped response, not a trivial one
  CHECK(err < 2e-7);                     // of a 0.01 p.u. step
}

TEST_CASE("SEXS Efd holds at EMAX (non-windup), the field then follows its first-order lag") {
  const double emax = 1.5, tdo = 5.0;
  SexsRun r(std::string(kSexsMachine) + sexs_rec(1.0, 1.0, 50.0, 0.1, -1.0, emax),
            smib::open_circuit_grid(1.0));
  r.set_vref(r.sys.units()[0].vref + 0.3);
  const double h = 1.0 / 600.0;
  int n = 0;
  while (r.efd() < emax) {
    REQUIRE(r.ts.step(h) == TrapStatus::ok);
    REQUIRE(++n < 100);  // reaches the ceiling within TE-scale time
  }
  const double t1 = n * h, eq1 = r.sys.x()[2];
  double err = 0.0;
  for (; n * h < 3.0; ++n) {
    REQUIRE(r.ts.step(h) == TrapStatus::ok);
    CHECK(r.efd() == emax);  // held exactly at the limit
    const double truth = emax + (eq1 - emax) * std::exp(-(n + 1) * h / tdo + t1 / tdo);
    err = std::max(err, std::abs(r.sys.x()[2] - truth));
  }
  MESSAGE("SEXS at EMAX: max |E'q - first-order closed form| = " << err);
  CHECK(err < 1e-6);
  // the error reverses: a non-windup limit lets Efd leave EMAX at once
  r.set_vref(0.9);
  REQUIRE(r.ts.step(h) == TrapStatus::ok);
  CHECK(r.efd() < emax - 1e-3);
}

TEST_CASE("SEXS with TE = 0 is the clipped static gain behind the lead-lag's closed form") {
  SexsParams p;
  p.ta_tb = 0.2;
  p.tb_s = 2.0;
  p.k = 10.0;
  p.te_s = 0.0;
  p.emin = -3.0;
  p.emax = 3.0;
  SexsConst c(p);
  REQUIRE(c.n_states == 1);
  CHECK(!c.has_te);
  // lead-lag: x_ll(t) = u (1 - e^{-t/TB}) from rest, Efd = K (TA/TB u + (1 - TA/TB) x_ll)
  const double u = 0.1, vt = 1.0, vref = vt + u;
  double x = 0.0, f1[1], f2[1], f3[1], f4[1];
  const double h = 1e-3;
  double err = 0.0;
  for (int n = 1; n <= 4000; ++n) {  // RK4
    double xt;
    sexs_f(p, c, &x, vt, vref, f1);
    xt = x + 0.5 * h * f1[0];
    sexs_f(p, c, &xt, vt, vref, f2);
    xt = x + 0.5 * h * f2[0];
    sexs_f(p, c, &xt, vt, vref, f3);
    xt = x + h * f3[0];
    sexs_f(p, c, &xt, vt, vref, f4);
    x += h / 6.0 * (f1[0] + 2 * f2[0] + 2 * f3[0] + f4[0]);
    const double t = n * h;
    const double truth = p.k * u * (p.ta_tb + (1.0 - p.ta_tb) * (1.0 - std::exp(-t / p.tb_s)));
    err = std::max(err, std::abs(sexs_efd(p, c, &x, vt, vref) - truth));
  }
  CHECK(err < 1e-12);
  // a large error is clipped to EMAX / EMIN
  CHECK(sexs_efd(p, c, &x, vt, vt + 5.0) == 3.0);
  CHECK(sexs_efd(p, c, &x, vt, vt - 5.0) == -3.0);
  // TB = 0 bypasses the lead-lag: no state at all with TE = 0
  p.tb_s = 0.0;
  CHECK(SexsConst(p).n_states == 0);
  CHECK(sexs_efd(p, SexsConst(p), nullptr, vt, vt + 0.2) == doctest::Approx(2.0));
}
