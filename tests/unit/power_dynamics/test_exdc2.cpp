// SPDX-License-Identifier: MIT
// EXDC2 exciter: DYR fields and errors, flat start (with a 17-state GENROU + EXDC2 + IEEEG1
// unit), regulator + exciter step against the closed-form two-lag response, the open-circuit
// closed loop with rate feedback against the exact solution of the linear block diagram, the
// terminal-voltage-proportional regulator limits, and PSS/E's automatic KE.
#include <doctest/doctest.h>

#include <cmath>
#include <complex>
#include <string>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

#include "gridshield/power/dynamics/trapezoid.hpp"
#include "smib_fixture.hpp"

using namespace gridshield;
using namespace gridshield::power;
using namespace gridshield::power::dynamics;

namespace {

// TR KA TA TB TC VRMAX VRMIN KE TE KF TF1 SWITCH E1 SE(E1) E2 SE(E2)
std::string exdc2_rec(double tr, double ka, double ta, double tb, double tc, double vrmax,
                      double vrmin, double ke, double te, double kf, double tf, double e1,
                      double se1, double e2, double se2) {
  std::string s = "1 'EXDC2' 1";
  for (double v : {tr, ka, ta, tb, tc, vrmax, vrmin, ke, te, kf, tf, 0.0, e1, se1, e2, se2})
    s += " " + std::to_string(v);
  return s + " /\n";
}

// Open-circuit GENSAL without saturation: on open circuit (I = 0, dw = 0) its field is exactly
// linear, T'do dE'q/dt = Efd - XadIfd with XadIfd = E'q + K1d (E'q - psi_kd),
// K1d = (Xd-X'd)(X'd-X''d)/(X'd-Xl)^2 (the PSS/E field current), T''do dpsi_kd/dt = E'q - psi_kd,
// Vt = kd1 E'q + kd2 psi_kd.
const char* const kExdc2Machine =
    "1 'GENSAL' 1  6.0 0.05 0.1  3.0 0.0  1.2 0.7 0.3 0.2 0.15 0.0 0.0 /\n";

struct Exdc2Run {
  DaeSystem sys;
  TrapezoidSolver ts;
  Exdc2Run(const std::string& dyr, const gridshield::power::dynamics::GridData& g)
      : sys(g, parse_dyr(dyr)), ts(sys, TrapOptions{1e-12, 40, 6}) {}
  double vt() const { return std::abs(DaeSystem::vg(sys.y(), 0)); }
  double state(int i) const {
    const Unit& u = sys.units()[0];
    return sys.x()[u.off + u.off_exc + i];
  }
};

}  // namespace

TEST_CASE("parse_dyr reads EXDC2 in PSS/E field order, and its errors name line and field") {
  const DyrCase c = parse_dyr(
      "4 'EXDC2' 1 0.01 40 0.05 0.5 0.2 3.5 -3.0 1.0 0.8 0.03 1.0 0 2.4 0.03 3.2 0.5 /", "x.dyr");
  REQUIRE(c.exdc2.size() == 1);
  const Exdc2Params& p = c.exdc2[0];
  CHECK(p.bus == 4);
  CHECK(p.tr_s == 0.01);
  CHECK(p.ka == 40.0);
  CHECK(p.ta_s == 0.05);
  CHECK(p.tb_s == 0.5);
  CHECK(p.tc_s == 0.2);
  CHECK(p.vrmax == 3.5);
  CHECK(p.vrmin == -3.0);
  CHECK(p.ke == 1.0);
  CHECK(p.te_s == 0.8);
  CHECK(p.kf == 0.03);
  CHECK(p.tf_s == 1.0);
  CHECK(p.e1 == 2.4);
  CHECK(p.se1 == 0.03);
  CHECK(p.e2 == 3.2);
  CHECK(p.se2 == 0.5);
  const std::string ok_tail = " 1.0 0.8 0.03 1.0 0 2.4 0.03 3.2 0.5 /";
  CHECK_THROWS_WITH_AS(parse_dyr("4 'EXDC2' 1 0.01 40 0.05 0.5 0.2 0 -3.0" + ok_tail, "a.dyr"),
                       "[gridshield.load_error] a.dyr:1: EXDC2 field VRMAX = 0 violates VRMAX > 0 "
                       "(PSS/E's automatic VRMAX for VRMAX = 0 is not simulated)",
                       LoadError);
  CHECK_THROWS_WITH_AS(parse_dyr("4 'EXDC2' 1 0.01 0 0.05 0.5 0.2 3.5 -3.0" + ok_tail, "b.dyr"),
                       "[gridshield.load_error] b.dyr:1: EXDC2 field KA = 0 violates KA > 0",
                       LoadError);
  CHECK_THROWS_WITH_AS(parse_dyr("4 'EXDC2' 1 0.01 40 0 0.5 0.2 3.5 -3.0" + ok_tail, "c.dyr"),
                       "[gridshield.load_error] c.dyr:1: EXDC2 field TA = 0 violates TA > 0",
                       LoadError);
  CHECK_THROWS_WITH_AS(parse_dyr("4 'EXDC2' 1 0.01 40 0.05 0.5 0.2 3.5 4.0" + ok_tail, "d.dyr"),
                       "[gridshield.load_error] d.dyr:1: EXDC2 field VRMIN = 4 violates "
                       "VRMIN <= VRMAX",
                       LoadError);
  CHECK_THROWS_WITH_AS(parse_dyr("\n\n4 'EXDC2' 1 0.01 40 0.05 0.5 0.2 3.5 -3.0 1 0.8 /", "e.dyr"),
                       "[gridshield.load_error] e.dyr:3: EXDC2 at bus 4 needs 16 parameters, "
                       "got 9",
                       LoadError);
  CHECK_THROWS_WITH_AS(
      parse_dyr("4 'EXDC2' 1 0.01 40 0.05 0.5 0.2 3.5 -3.0 1.0 0.8 0.03 0 0 2.4 0.03 3.2 0.5 /",
                "f.dyr"),
      "[gridshield.load_error] f.dyr:1: EXDC2 field TF1 = 0 violates TF1 > 0", LoadError);
}

TEST_CASE("GENROU + EXDC2 + IEEEG1 (17 states) and GENSAL + EXDC2: flat start stays flat 10 s") {
  const std::string genrou =
      "1 'GENROU' 1 5.7 0.03 0.35 0.05 4.64 0 1.905 1.8075 0.36 0.36 0.2327 0.2027 0.05 0.3 /\n";
  const std::string gensal =
      "1 'GENSAL' 1  5.0 0.05 0.1  3.0 0.0  1.0 0.6 0.3 0.2 0.15 0.1 0.3 /\n";
  const std::string exc =
      exdc2_rec(0.02, 40, 0.05, 0.5, 0.2, 3.5, -3.0, 1.0, 0.8, 0.03, 1.0, 2.4, 0.03, 3.2, 0.5);
  const std::string gov =
      "1 'IEEEG1' 1 0 0 20 0.5 0.1 0.1 0.5 -1.0 1.0 0.0 0.3 0.25 0.0 7.0 0.25 0.0 0.6 0.3 0.0 "
      "0.05 0.2 0.0 /\n";
  for (const std::string& mach : {genrou, gensal}) {
    DaeSystem sys(smib::grid(750.0), parse_dyr(mach + exc + gov + "2 'GENCLS' 1 1.0E9 0.0 /\n"));
    const Unit& u = sys.units()[0];
    CHECK(u.exc_kind == ExciterKind::exdc2);
    CHECK(u.gov_kind == GovernorKind::ieeeg1);
    CHECK(u.governor == -1);  // the TGOV1 index stays -1
    CHECK(u.n == (u.kind == MachineKind::genrou ? 17 : 16));
    CHECK(u.n <= kMaxUnitStates);
    VecX f(sys.n_states());
    DaeSystem::VecC inj(sys.n_gen_bus());
    sys.eval_f(sys.x(), sys.y(), f, inj);
    CHECK(f.cwiseAbs().maxCoeff() < 1e-10);
    // PSS/E initialisation identities: VR = (KE + SE(Efd)) Efd, Vref = Vt + VR/KA, x_f = Efd
    const auto& c = sys.exdc2_const()[0];
    const double* xe = sys.x().data() + u.off + u.off_exc;
    const double efd = xe[c.layout.i_efd];
    CHECK(efd == doctest::Approx(u.efd_const).epsilon(1e-14));
    CHECK(xe[c.layout.i_vr] == doctest::Approx((1.0 + c.layout.se(efd)) * efd).epsilon(1e-14));
    CHECK(u.vref == doctest::Approx(smib::kV1 + xe[c.layout.i_vr] / 40.0).epsilon(1e-14));
    CHECK(xe[c.layout.i_xf] == efd);
    const VecX x0 = sys.x();
    TrapezoidSolver ts(sys);
    double drift = 0.0;
    for (int k = 0; k < 600; ++k) {
      REQUIRE(ts.step(1.0 / 60.0) == TrapStatus::ok);
      drift = std::max(drift, (sys.x() - x0).cwiseAbs().maxCoeff());
    }
    MESSAGE("EXDC2 flat start 10 s, " << u.n << " unit states: max |x - x0| = " << drift);
    CHECK(drift < 1e-9);
  }
}

TEST_CASE("EXDC2 regulator and exciter step matches the closed-form two-lag response") {
  // Open loop, fixed Vt, KF = 0, no saturation, TR = TB = 0: KA/(1 + sTA) then 1/(KE + sTE),
  // Efd(t) = KA dv / KE [1 - (t1 e^{-t/t1} - t2 e^{-t/t2}) / (t1 - t2)], t1 = TA, t2 = TE/KE.
  Exdc2Params p;
  p.ka = 20.0;
  p.ta_s = 0.2;
  p.vrmax = 10.0;
  p.vrmin = -10.0;
  p.ke = 2.0;
  p.te_s = 0.6;
  p.kf = 0.0;
  p.tf_s = 1.0;
  Exdc2Const c(p);
  REQUIRE(c.layout.n_states == 3);
  const double vt = 1.0, dv = 0.05;
  double x[3] = {0.0, 0.0, 0.0};  // at rest with Vref = Vt
  const double h = 1e-3, t1 = p.ta_s, t2 = p.te_s / p.ke;
  double err = 0.0;
  for (int n = 1; n <= 5000; ++n) {  // RK4
    double k1[3], k2[3], k3[3], k4[3], xt[3];
    exdc2_f(c, x, vt, vt + dv, k1);
    for (int i = 0; i < 3; ++i) xt[i] = x[i] + 0.5 * h * k1[i];
    exdc2_f(c, xt, vt, vt + dv, k2);
    for (int i = 0; i < 3; ++i) xt[i] = x[i] + 0.5 * h * k2[i];
    exdc2_f(c, xt, vt, vt + dv, k3);
    for (int i = 0; i < 3; ++i) xt[i] = x[i] + h * k3[i];
    exdc2_f(c, xt, vt, vt + dv, k4);
    for (int i = 0; i < 3; ++i) x[i] += h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    const double t = n * h;
    const double truth =
        p.ka * dv / p.ke * (1.0 - (t1 * std::exp(-t / t1) - t2 * std::exp(-t / t2)) / (t1 - t2));
    err = std::max(err, std::abs(x[c.layout.i_efd] - truth));
  }
  CHECK(err < 1e-10);
}

TEST_CASE("EXDC2 open-circuit Vref step matches the exact solution of the linear block diagram") {
  // States z = [E'q, psi_kd, VR, Efd, x_f]; with TR = TB = 0, no saturation and no limit reached
  // the open-circuit loop is the linear ODE dz/dt = A z + b dv (z relative to the operating
  // point), solved exactly by the eigendecomposition of A.
  const double ka = 40, ta = 0.05, ke = 1.0, te = 0.5, kf = 0.06, tf = 1.0;
  const double tdo = 6.0, tdopp = 0.05, xd = 1.2, xdp = 0.3, xdpp = 0.2, xl = 0.15;
  const double kd1 = (xdpp - xl) / (xdp - xl), kd2 = (xdp - xdpp) / (xdp - xl);
  const double k1d = (xd - xdp) * (xdp - xdpp) / ((xdp - xl) * (xdp - xl));
  Exdc2Run r(std::string(kExdc2Machine) +
                 exdc2_rec(0, ka, ta, 0, 0, 10.0, -10.0, ke, te, kf, tf, 0, 0, 0, 0),
             smib::open_circuit_grid(1.0));
  const double dv = 0.01;
  r.sys.set_unit_voltage_reference(0, r.sys.units()[0].vref + dv);
  r.ts.restart();
  Eigen::Matrix<double, 5, 5> a = Eigen::Matrix<double, 5, 5>::Zero();
  a(0, 0) = -(1 + k1d) / tdo;  // T'do dE'q = Efd - E'q - K1d (E'q - psi_kd)
  a(0, 1) = k1d / tdo;
  a(0, 3) = 1 / tdo;
  a(1, 0) = 1 / tdopp;  // T''do dpsi_kd = E'q - psi_kd
  a(1, 1) = -1 / tdopp;
  // TA dVR = KA (dv - Vt - KF/TF (Efd - x_f)) - VR,  Vt = kd1 E'q + kd2 psi_kd
  a(2, 0) = -ka * kd1 / ta;
  a(2, 1) = -ka * kd2 / ta;
  a(2, 2) = -1 / ta;
  a(2, 3) = -ka * kf / tf / ta;
  a(2, 4) = ka * kf / tf / ta;
  a(3, 2) = 1 / te;  // TE dEfd = VR - KE Efd
  a(3, 3) = -ke / te;
  a(4, 3) = 1 / tf;  // TF dx_f = Efd - x_f
  a(4, 4) = -1 / tf;
  Eigen::Matrix<double, 5, 1> b = Eigen::Matrix<double, 5, 1>::Zero();
  b(2) = ka / ta * dv;
  const Eigen::Matrix<double, 5, 1> z_ss = -a.colPivHouseholderQr().solve(b);
  Eigen::EigenSolver<Eigen::Matrix<double, 5, 5>> es(a);
  const Eigen::Matrix<std::complex<double>, 5, 5> v = es.eigenvectors();
  const Eigen::Matrix<std::complex<double>, 5, 1> c0 =
      v.partialPivLu().solve((-z_ss).cast<std::complex<double>>());
  const double h = 1.0 / 1200.0;
  double err = 0.0, dmax = 0.0;
  for (int n = 1; n <= 4 * 1200; ++n) {
    REQUIRE(r.ts.step(h) == TrapStatus::ok);
    const double t = n * h;
    Eigen::Matrix<std::complex<double>, 5, 1> e;
    for (int i = 0; i < 5; ++i) e(i) = c0(i) * std::exp(es.eigenvalues()(i) * t);
    const Eigen::Matrix<double, 5, 1> z = z_ss + (v * e).real();
    const double vt_truth = 1.0 + kd1 * z(0) + kd2 * z(1);
    err = std::max(err, std::abs(r.vt() - vt_truth));
    err = std::max(err, std::abs(r.state(r.sys.exdc2_const()[0].layout.i_efd) - (1.0 + z(3))));
    dmax = std::max(dmax, std::abs(r.vt() - 1.0));
  }
  MESSAGE("EXDC2 closed loop: max |Vt, Efd - exact linear solution| = " << err << " (Vt moved "
                                                                        << dmax << ")");
  CHECK(dmax > 0.5 * dv);
  CHECK(err < 1e-6);
}

TEST_CASE("EXDC2 regulator limits scale with the terminal voltage (type DC2)") {
  const double vrmax = 1.6;
  Exdc2Run r(std::string(kExdc2Machine) +
                 exdc2_rec(0, 400, 0.02, 0, 0, vrmax, -vrmax, 1.0, 0.5, 0.0, 1.0, 0, 0, 0, 0),
             smib::open_circuit_grid(0.9));
  const int i_vr = r.sys.exdc2_const()[0].layout.i_vr;
  r.sys.set_unit_voltage_reference(0, r.sys.units()[0].vref + 0.3);
  r.ts.restart();
  const double h = 1.0 / 600.0;
  int at_limit = 0;
  double vt_first = 0.0, vt_last = 0.0;
  for (int n = 1; n <= 1200; ++n) {
    REQUIRE(r.ts.step(h) == TrapStatus::ok);
    const double vr = r.state(i_vr);
    CHECK(vr <= vrmax * r.vt() + 1e-12);
    if (std::abs(vr - vrmax * r.vt()) < 1e-12) {
      if (at_limit++ == 0) vt_first = r.vt();
      vt_last = r.vt();
    }
  }
  MESSAGE("EXDC2 at its ceiling: VR = VRMAX Vt for Vt from " << vt_first << " to " << vt_last);
  CHECK(at_limit > 1000);              // the ceiling binds ...
  CHECK(vt_last > vt_first + 0.05);    // ... and rises with the terminal voltage
  CHECK(r.state(i_vr) > 1.0 * vrmax);  // above VRMAX itself once Vt > 1
  CHECK(r.vt() > 1.0);
}

TEST_CASE("EXDC2 with KE = 0 uses PSS/E's automatic KE: VR0 = VRMAX / 10, flat start") {
  const std::string gensal =
      "1 'GENSAL' 1  5.0 0.05 0.1  3.0 0.0  1.0 0.6 0.3 0.2 0.15 0.1 0.3 /\n";
  const double vrmax = 4.0;
  DaeSystem sys(smib::grid(), parse_dyr(gensal +
                                        exdc2_rec(0, 40, 0.05, 0, 0, vrmax, -vrmax, 0.0, 0.8, 0.03,
                                                  1.0, 2.4, 0.03, 3.2, 0.5) +
                                        "2 'GENCLS' 1 1.0E9 0.0 /\n"));
  const Unit& u = sys.units()[0];
  const auto& c = sys.exdc2_const()[0];
  CHECK(c.ke_automatic);
  const double* xe = sys.x().data() + u.off + u.off_exc;
  const double efd = xe[c.layout.i_efd];
  CHECK(xe[c.layout.i_vr] == doctest::Approx(vrmax / 10.0).epsilon(1e-13));
  CHECK(c.eff.ke == doctest::Approx(vrmax / (10.0 * efd) - c.layout.se(efd)).epsilon(1e-13));
  VecX f(sys.n_states());
  DaeSystem::VecC inj(sys.n_gen_bus());
  sys.eval_f(sys.x(), sys.y(), f, inj);
  CHECK(f.cwiseAbs().maxCoeff() < 1e-12);
  // a field voltage <= 0 has no automatic KE: no steady state (DaeSystem throws ConfigError)
  Exdc2Params q;
  q.ka = 40;
  q.ta_s = 0.05;
  q.vrmax = 4.0;
  q.vrmin = -4.0;
  q.te_s = 0.8;
  q.tf_s = 1.0;
  Exdc2Const cq(q);
  double xq[3], vref = 0.0;
  bool widened = false;
  CHECK(cq.ke_automatic);
  CHECK(!exdc2_init(cq, -0.2, 1.0, xq, vref, widened));
  CHECK(exdc2_init(cq, 0.2, 1.0, xq, vref, widened));
  CHECK(xq[cq.layout.i_vr] == doctest::Approx(0.4));
}
