// SPDX-License-Identifier: MIT
// IEEEG1 governor: DYR fields and errors, flat start, the speed-step response against the
// inverse Laplace transform of its transfer function, the valve rate limits and the non-windup
// position limit against their closed forms, and the power-unit reference.
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "gridshield/power/dynamics/trapezoid.hpp"
#include "smib_fixture.hpp"

using namespace gridshield;
using namespace gridshield::power;
using namespace gridshield::power::dynamics;

namespace {

// Open-circuit machine with an enormous inertia: a speed step set into it stays (to 1e-11 over
// 10 s), so the governor sees a clean speed step and its Pm is the open-loop response.
const char* const kIeeeg1Machine =
    "1 'GENSAL' 1  5.0 0.05 0.1  1.0E9 0.0  1.0 0.6 0.3 0.2 0.15 0.0 0.0 /\n";

struct Ieeeg1Data {
  double k = 20, t1 = 0.5, t2 = 0.2, t3 = 0.1, uo = 10, uc = -10, pmax = 1, pmin = -1;
  double t4 = 0.3, k1 = 0.3, k2 = 0.0, t5 = 7.0, k3 = 0.3, k4 = 0.1, t6 = 0.6, k5 = 0.15, k6 = 0.1,
         t7 = 0.05, k7 = 0.05, k8 = 0.0;
  std::string rec() const {
    std::string s = "1 'IEEEG1' 1 0 0";
    for (double v :
         {k, t1, t2, t3, uo, uc, pmax, pmin, t4, k1, k2, t5, k3, k4, t6, k5, k6, t7, k7, k8})
      s += " " + std::to_string(v);
    return s + " /\n";
  }
};

struct Ieeeg1Run {
  DaeSystem sys;
  TrapezoidSolver ts;
  Ieeeg1Run(const std::string& dyr, const gridshield::power::dynamics::GridData& g)
      : sys(g, parse_dyr(dyr)), ts(sys, TrapOptions{1e-12, 40, 6}) {}
  void set_speed(double dw) {
    sys.x_mut()[sys.units()[0].off + 1] = dw;
    sys.solve_algebraic(sys.x(), sys.y_mut());
    ts.restart();
  }
  double gv() const {
    const Unit& u = sys.units()[0];
    return sys.x()[u.off + u.off_gov + sys.ieeeg1_const()[0].i_gv];
  }
  double pm() const { return sys.unit_pm(0, sys.x().data()); }
};

// Step response of H(s) = -K (1 + sT2)/(1 + sT1) 1/(1 + sT3) sum_s k_s prod_{j<=s} 1/(1 + sT_j)
// to a speed step d, by residues: y(t) = H(0) d + sum_i d G_i(p_i) / (T_i p_i) e^{p_i t}, with
// p_i = -1/T_i and G_i(s) = H(s) (1 + sT_i) (distinct time constants).
double ieeeg1_step_truth(const Ieeeg1Data& p, double d, double t) {
  const std::array<double, 4> lag = {p.t4, p.t5, p.t6, p.t7};
  const std::array<double, 4> ks = {p.k1 + p.k2, p.k3 + p.k4, p.k5 + p.k6, p.k7 + p.k8};
  // poles: 0 = T1, 1 = T3, 2.. = lags
  const std::vector<double> tp = {p.t1, p.t3, p.t4, p.t5, p.t6, p.t7};
  auto g = [&](double s, int skip) {  // H(s) with the factor of pole `skip` removed (-1: none)
    double sum = 0.0;
    for (int st = 0; st < 4; ++st) {
      bool has_skip = skip == 0 || skip == 1;
      double term = ks[static_cast<std::size_t>(st)];
      for (int j = 0; j <= st; ++j) {
        if (skip == 2 + j) {
          has_skip = true;
          continue;
        }
        term /= 1.0 + s * lag[static_cast<std::size_t>(j)];
      }
      if (skip >= 0 && !has_skip) continue;  // (1 + sT_skip) H_term vanishes at p_skip
      sum += term;
    }
    double front = -p.k * (1.0 + s * p.t2);
    if (skip != 0) front /= 1.0 + s * p.t1;
    if (skip != 1) front /= 1.0 + s * p.t3;
    return front * sum;
  };
  double y = g(0.0, -1) * d;
  for (int i = 0; i < static_cast<int>(tp.size()); ++i) {
    const double ti = tp[static_cast<std::size_t>(i)], pi = -1.0 / ti;
    y += d * g(pi, i) / (ti * pi) * std::exp(pi * t);
  }
  return y;
}

}  // namespace

TEST_CASE("parse_dyr reads IEEEG1 in PSS/E field order, and its errors name line and field") {
  const DyrCase c = parse_dyr(
      "5 'IEEEG1' 1 0 0 20 0.5 0.1 0.15 0.4 -0.6 1.1 0.05 0.3 0.25 0.01 7.0 0.26 0.02 0.6 0.27 "
      "0.03 0.05 0.04 0.05 /",
      "g.dyr");
  REQUIRE(c.ieeeg1.size() == 1);
  const Ieeeg1Params& p = c.ieeeg1[0];
  CHECK(p.bus == 5);
  CHECK(p.jbus == 0);
  CHECK(p.k == 20.0);
  CHECK(p.t1_s == 0.5);
  CHECK(p.t2_s == 0.1);
  CHECK(p.t3_s == 0.15);
  CHECK(p.uo == 0.4);
  CHECK(p.uc == -0.6);
  CHECK(p.pmax == 1.1);
  CHECK(p.pmin == 0.05);
  CHECK(p.t4_s == 0.3);
  CHECK(p.k1 == 0.25);
  CHECK(p.k2 == 0.01);
  CHECK(p.t5_s == 7.0);
  CHECK(p.k3 == 0.26);
  CHECK(p.k4 == 0.02);
  CHECK(p.t6_s == 0.6);
  CHECK(p.k5 == 0.27);
  CHECK(p.k6 == 0.03);
  CHECK(p.t7_s == 0.05);
  CHECK(p.k7 == 0.04);
  CHECK(p.k8 == 0.05);
  const std::string tail = " 0.3 0.25 0 7 0.25 0 0.6 0.3 0 0.05 0.2 0 /";
  CHECK_THROWS_WITH_AS(parse_dyr("5 'IEEEG1' 1 6 1 20 0.5 0.1 0.1 0.5 -1 1 0" + tail, "a.dyr"),
                       "[gridshield.load_error] a.dyr:1: IEEEG1 field JBUS = 6 violates JBUS = 0 "
                       "(a cross-compound low-pressure shaft is not simulated)",
                       LoadError);
  CHECK_THROWS_WITH_AS(parse_dyr("5 'IEEEG1' 1 0 0 20 0.5 0.1 0 0.5 -1 1 0" + tail, "b.dyr"),
                       "[gridshield.load_error] b.dyr:1: IEEEG1 field T3 = 0 violates T3 > 0",
                       LoadError);
  CHECK_THROWS_WITH_AS(parse_dyr("5 'IEEEG1' 1 0 0 20 0.5 0.1 0.1 0 -1 1 0" + tail, "c.dyr"),
                       "[gridshield.load_error] c.dyr:1: IEEEG1 field UO = 0 violates UO > 0",
                       LoadError);
  CHECK_THROWS_WITH_AS(parse_dyr("5 'IEEEG1' 1 0 0 20 0.5 0.1 0.1 0.5 0.1 1 0" + tail, "d.dyr"),
                       "[gridshield.load_error] d.dyr:1: IEEEG1 field UC = 0.1 violates UC < 0",
                       LoadError);
  CHECK_THROWS_WITH_AS(parse_dyr("5 'IEEEG1' 1 0 0 20 0.5 0.1 0.1 0.5 -1 0.2 0.4" + tail, "e.dyr"),
                       "[gridshield.load_error] e.dyr:1: IEEEG1 field PMIN = 0.4 violates "
                       "PMIN <= PMAX",
                       LoadError);
  CHECK_THROWS_WITH_AS(parse_dyr("5 'IEEEG1' 1 0 0 20 0 0.1 0.1 0.5 -1 1 0" + tail, "f.dyr"),
                       "[gridshield.load_error] f.dyr:1: IEEEG1 field T2 = 0.1 violates T2 = 0 "
                       "when T1 = 0 (a pure lead is not realisable)",
                       LoadError);
  CHECK_THROWS_WITH_AS(
      parse_dyr("5 'IEEEG1' 1 0 0 20 0.5 0.1 0.1 0.5 -1 1 0 0.3 0 0 7 0 0 0.6 0 0 0.05 0 0 /",
                "g.dyr"),
      "[gridshield.load_error] g.dyr:1: IEEEG1 field K1..K8 = 0 violates K1 + K2 + ... + K8 > 0 "
      "(the turbine must deliver power)",
      LoadError);
  CHECK_THROWS_WITH_AS(parse_dyr("\n5 'IEEEG1' 1 0 0 20 0.5 0.1 0.1 0.5 -1 1 0 /", "h.dyr"),
                       "[gridshield.load_error] h.dyr:2: IEEEG1 at bus 5 needs 22 parameters, "
                       "got 10",
                       LoadError);
  CHECK_THROWS_WITH_AS(parse_dyr("5 'IEEEG1' 1 0 0 20 0.5 0.1 0.1 0.5 -1 1 0 -0.3 0.25 0 7 0.25 "
                                 "0 0.6 0.3 0 0.05 0.2 0 /",
                                 "i.dyr"),
                       "[gridshield.load_error] i.dyr:1: IEEEG1 field T4 = -0.3 violates >= 0",
                       LoadError);
}

TEST_CASE("IEEEG1 with valid but extreme data is refused at initialisation with its lines") {
  // K1 + ... + K8 = 1e-310 > 0 passes the reader; GV0 = Pm0 / 1e-310 overflows
  const std::string genrou =
      "1 'GENROU' 1 5.7 0.03 0.35 0.05 4.64 0 1.905 1.8075 0.36 0.36 0.2327 0.2027 0.05 0.3 /\n";
  CHECK_THROWS_WITH_AS(
      DaeSystem(smib::grid(),
                parse_dyr(genrou + "1 'IEEEG1' 1 0 0 20 0.5 0.1 0.1 0.5 -1 1 0 0.3 1e-310 0 7 0 0 "
                                   "0.6 0 0 0.05 0 0 /\n2 'GENCLS' 1 1.0E9 0.0 /\n",
                          "k.dyr")),
      "[gridshield.config_error] k.dyr: unit at bus 1 '1' (DYR lines 1, 2): initialisation "
      "gives a non-finite state",
      ConfigError);
}

TEST_CASE("IEEEG1 on GENROU: initialises at rest and a flat start stays flat for 10 s") {
  Ieeeg1Data d;
  d.pmin = 0.0;
  const std::string genrou =
      "1 'GENROU' 1 5.7 0.03 0.35 0.05 4.64 0 1.905 1.8075 0.36 0.36 0.2327 0.2027 0.05 0.3 /\n";
  DaeSystem sys(smib::grid(), parse_dyr(genrou + d.rec() + "2 'GENCLS' 1 1.0E9 0.0 /\n"));
  const Unit& u = sys.units()[0];
  CHECK(u.gov_kind == GovernorKind::ieeeg1);
  CHECK(sys.state_names()[static_cast<std::size_t>(u.off + u.off_gov + 1)] == "GENROU_1_1.gov_GV");
  VecX f(sys.n_states());
  DaeSystem::VecC inj(sys.n_gen_bus());
  sys.eval_f(sys.x(), sys.y(), f, inj);
  CHECK(f.cwiseAbs().maxCoeff() < 1e-10);
  CHECK(sys.unit_pm(0, sys.x().data()) == doctest::Approx(smib::kP).epsilon(1e-10));
  CHECK(u.p_ref == doctest::Approx(smib::kP).epsilon(1e-10));
  CHECK(sys.init_notes().empty());
  const VecX x0 = sys.x();
  TrapezoidSolver ts(sys);
  double drift = 0.0;
  for (int k = 0; k < 600; ++k) {
    REQUIRE(ts.step(1.0 / 60.0) == TrapStatus::ok);
    drift = std::max(drift, (sys.x() - x0).cwiseAbs().maxCoeff());
  }
  MESSAGE("IEEEG1 flat start 10 s: max |x - x0| = " << drift);
  CHECK(drift < 1e-9);
}

TEST_CASE("IEEEG1 speed-step response matches the inverse Laplace transform of its transfer") {
  const Ieeeg1Data d;  // rate limits far away: linear
  Ieeeg1Run r(std::string(kIeeeg1Machine) + d.rec(), smib::open_circuit_grid(1.0));
  REQUIRE(r.sys.ieeeg1_const()[0].n_states == 6);
  CHECK(r.pm() == 0.0);
  const double dw = 1e-3;
  r.set_speed(dw);
  const double h = 1.0 / 1200.0;
  double err = 0.0;
  for (int n = 1; n <= 10 * 1200; ++n) {
    REQUIRE(r.ts.step(h) == TrapStatus::ok);
    err = std::max(err, std::abs(r.pm() - ieeeg1_step_truth(d, dw, n * h)));
  }
  const double final_truth = ieeeg1_step_truth(d, dw, 10.0);
  MESSAGE("IEEEG1 speed step: Pm(10 s) = " << r.pm() << " (transfer function " << final_truth
                                           << ", final value " << -d.k * dw << "), max error "
                                           << err);
  CHECK(std::abs(r.sys.x()[1] - dw) < 1e-10);  // the speed step held
  CHECK(err < 1e-7);                           // of a 0.02 p.u. response
}

TEST_CASE("IEEEG1 valve rate limits UC/UO and its non-windup PMIN limit have closed forms") {
  Ieeeg1Data d;
  d.t1 = 0.0;
  d.t2 = 0.0;
  d.uo = 0.2;
  d.uc = -0.1;
  d.pmin = -0.3;
  Ieeeg1Run r(std::string(kIeeeg1Machine) + d.rec(), smib::open_circuit_grid(1.0));
  r.set_speed(0.05);  // K dw = 1: far beyond what the rate limit lets the valve follow
  const double h = 1.0 / 600.0;
  double err_close = 0.0;
  int n = 0;
  for (n = 1; n * h < 4.0 - 1e-9; ++n) {
    REQUIRE(r.ts.step(h) == TrapStatus::ok);
    const double t = n * h;
    const double truth = std::max(d.uc * t, d.pmin);  // closing at UC, then held at PMIN
    err_close = std::max(err_close, std::abs(r.gv() - truth));
  }
  CHECK(r.gv() == d.pmin);  // held exactly at the limit
  // speed reverses: the valve opens at UO at once (no wind-up below PMIN to unwind)
  r.set_speed(-0.05);
  double err_open = 0.0;
  for (int m = 1; m <= 600; ++m) {
    REQUIRE(r.ts.step(h) == TrapStatus::ok);
    err_open = std::max(err_open, std::abs(r.gv() - (d.pmin + d.uo * m * h)));
  }
  MESSAGE("IEEEG1 limits: max |GV - closed form| closing " << err_close << ", opening "
                                                           << err_open);
  CHECK(err_close < 1e-12);
  CHECK(err_open < 1e-12);
}

TEST_CASE("IEEEG1 reference is in power units: Pm settles at P_ref for K1+...+K8 != 1") {
  Ieeeg1Data d;
  d.k3 = 0.1;  // K1 + ... + K8 = 0.8
  d.t5 = 2.0;
  d.pmin = 0.0;
  d.pmax = 1.5;  // GV = P_ref / 0.8 must fit
  const std::string genrou =
      "1 'GENROU' 1 5.7 0.03 0.35 0.05 4.64 0 1.905 1.8075 0.36 0.36 0.2327 0.2027 0.05 0.3 /\n";
  DaeSystem sys(smib::grid(), parse_dyr(genrou + d.rec() + "2 'GENCLS' 1 1.0E9 0.0 /\n"));
  const auto& c = sys.ieeeg1_const()[0];
  CHECK(c.ksum == doctest::Approx(0.8));
  const Unit& u = sys.units()[0];
  CHECK(sys.x()[u.off + u.off_gov + c.i_gv] == doctest::Approx(smib::kP / 0.8).epsilon(1e-10));
  CHECK(sys.unit_pm(0, sys.x().data()) == doctest::Approx(smib::kP).epsilon(1e-10));
  sys.set_unit_reference(0, smib::kP + 0.05);
  TrapezoidSolver ts(sys);
  for (int k = 0; k < 60 * 60; ++k) REQUIRE(ts.step(1.0 / 60.0) == TrapStatus::ok);
  // against the infinite bus the speed returns to 0, so Pm = K_sum GV = K_sum Po = P_ref
  CHECK(sys.unit_pm(0, sys.x().data()) == doctest::Approx(smib::kP + 0.05).epsilon(1e-6));
}
