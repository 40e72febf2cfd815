// SPDX-License-Identifier: MIT
// GENSAL salient-pole machine: DYR fields and errors, flat start, open-circuit saturation
// against PSS/E's definition of S(1.0) and S(1.2), and trajectories and eigenvalues against
// GENROU reduced to the same salient-pole data (X'q = Xq, no saturation).
#include <doctest/doctest.h>

#include <cmath>
#include <string>

#include "gridshield/power/dynamics/trapezoid.hpp"
#include "gridshield/power/small_signal.hpp"
#include "smib_fixture.hpp"

using namespace gridshield;
using namespace gridshield::power;
using namespace gridshield::power::dynamics;

namespace {

// Salient-pole (hydro) data: T'do T''do T''qo H D Xd Xq X'd X''d Xl S(1.0) S(1.2).
std::string gensal_rec(double s10 = 0.1, double s12 = 0.3) {
  return "1 'GENSAL' 1  5.0 0.05 0.1  3.0 0.0  1.0 0.6 0.3 0.2 0.15 " + std::to_string(s10) + " " +
         std::to_string(s12) + " /\n";
}
const char* const kGensalInfBus = "2 'GENCLS' 1 1.0E9 0.0 /\n";

// GENROU with the same data and X'q = Xq (T'qo = 0.5 s is then irrelevant), no saturation.
const char* const kGenrouAsSalient =
    "1 'GENROU' 1  5.0 0.05 0.5 0.1  3.0 0.0  1.0 0.6 0.3 0.6 0.2 0.15 0.0 0.0 /\n";

double gensal_max_drift(DaeSystem& sys, double t_end, double h) {
  const VecX x0 = sys.x(), y0 = sys.y();
  TrapezoidSolver ts(sys);
  double m = 0.0;
  const int n = static_cast<int>(std::lround(t_end / h));
  for (int k = 0; k < n; ++k) {
    REQUIRE(ts.step(h) == TrapStatus::ok);
    m = std::max({m, (sys.x() - x0).cwiseAbs().maxCoeff(), (sys.y() - y0).cwiseAbs().maxCoeff()});
  }
  return m;
}

}  // namespace

TEST_CASE("parse_dyr reads GENSAL in PSS/E field order") {
  const DyrCase c = parse_dyr(
      "\n 7 'GENSAL' 2 5.1 0.051 0.11 3.2 0.5 1.1 0.61 0.31 0.21 0.16 "
      "0.12 0.33 /\n",
      "s.dyr");
  REQUIRE(c.gensal.size() == 1);
  const GensalParams& p = c.gensal[0];
  CHECK(p.bus == 7);
  CHECK(p.id == "2");
  CHECK(p.line == 2);
  CHECK(p.tdo_p_s == 5.1);
  CHECK(p.tdo_pp_s == 0.051);
  CHECK(p.tqo_pp_s == 0.11);
  CHECK(p.h_s == 3.2);
  CHECK(p.d_pu == 0.5);
  CHECK(p.xd == 1.1);
  CHECK(p.xq == 0.61);
  CHECK(p.xd_p == 0.31);
  CHECK(p.xd_pp == 0.21);
  CHECK(p.xl == 0.16);
  CHECK(p.s10 == 0.12);
  CHECK(p.s12 == 0.33);
}

TEST_CASE("parse_dyr GENSAL errors name the line and the field") {
  CHECK_THROWS_WITH_AS(
      parse_dyr("1 'GENCLS' 1 3 0 /\n7 'GENSAL' 1 5 0.05 0.1 3 0 1 0.6 0.3 0.2 0.15 0.1 /",
                "a.dyr"),
      "[gridshield.load_error] a.dyr:2: GENSAL at bus 7 needs 12 parameters, got 11", LoadError);
  CHECK_THROWS_WITH_AS(
      parse_dyr("7 'GENSAL' 1 5 0.05 0.1 3 0 1 0.6 0.3 0.3 0.15 0.1 0.3 /", "b.dyr"),
      "[gridshield.load_error] b.dyr:1: GENSAL field X''d = 0.3 violates X''d < X'd", LoadError);
  CHECK_THROWS_WITH_AS(
      parse_dyr("7 'GENSAL' 1 5 0.05 0.1 3 0 1 0.6 0.3 0.2 0.2 0.1 0.3 /", "c.dyr"),
      "[gridshield.load_error] c.dyr:1: GENSAL field Xl = 0.2 violates 0 <= Xl < X''d", LoadError);
  CHECK_THROWS_WITH_AS(parse_dyr("7 'GENSAL' 1 5 0.05 0 3 0 1 0.6 0.3 0.2 0.15 0.1 0.3 /", "d.dyr"),
                       "[gridshield.load_error] d.dyr:1: GENSAL field T''qo = 0 violates T''qo > 0",
                       LoadError);
  CHECK_THROWS_WITH_AS(
      parse_dyr("7 'GENSAL' 1 5 0.05 0.1 3 0 1 0.1 0.3 0.2 0.15 0.1 0.3 /", "e.dyr"),
      "[gridshield.load_error] e.dyr:1: GENSAL field Xq = 0.1 violates Xq >= X''d", LoadError);
  CHECK_THROWS_WITH_AS(
      parse_dyr("7 'GENSAL' 1 5 0.05 0.1 3 0 1 0.6 0.3 0.2 0.15 0.3 0.1 /", "f.dyr"),
      "[gridshield.load_error] f.dyr:1: GENSAL field S(1.2) = 0.1 violates S(1.2) >= S(1.0)",
      LoadError);
  CHECK_THROWS_WITH_AS(
      parse_dyr("7 'GENSAL' 1 5 0.05 0.1 0 0 1 0.6 0.3 0.2 0.15 0.1 0.3 /", "g.dyr"),
      "[gridshield.load_error] g.dyr:1: GENSAL field H = 0 violates H > 0", LoadError);
  CHECK_THROWS_WITH_AS(
      parse_dyr("7 'GENSAL' 1 5 0.05 0.1 3 0 0.2 0.6 0.3 0.2 0.15 0.1 0.3 /", "h.dyr"),
      "[gridshield.load_error] h.dyr:1: GENSAL field X'd = 0.3 violates X'd <= Xd", LoadError);
  // an exciter needs a field winding: not on a GENCLS
  CHECK_THROWS_WITH_AS(
      DaeSystem(smib::grid(), parse_dyr("1 'GENCLS' 1 3 0 /\n1 'SEXS' 1 0.1 10 100 0.05 0 4 /\n" +
                                            std::string(kGensalInfBus),
                                        "i.dyr")),
      "[gridshield.config_error] i.dyr:2: SEXS at bus 1 needs a GENROU or GENSAL machine "
      "(GENCLS has no field winding)",
      ConfigError);
  // two machine models for one generator (GENROU records are matched first, so the GENSAL
  // record is the second)
  CHECK_THROWS_WITH_AS(
      DaeSystem(smib::grid(), parse_dyr(gensal_rec() + kGenrouAsSalient + kGensalInfBus, "j.dyr")),
      "[gridshield.config_error] j.dyr:1: second machine model for generator "
      "at bus 1",
      ConfigError);
}

TEST_CASE("GENSAL initialises with every derivative zero and a flat start stays flat for 10 s") {
  DaeSystem sys(smib::grid(), parse_dyr(gensal_rec() + kGensalInfBus));
  const Unit& u = sys.units()[0];
  CHECK(u.kind == MachineKind::gensal);
  CHECK(u.n == kGensalStates + 1);  // + the Pm lag of an ungoverned unit
  CHECK(sys.state_names()[4] == "GENSAL_1_1.psi_pp_q");
  VecX f(sys.n_states());
  DaeSystem::VecC inj(sys.n_gen_bus());
  sys.eval_f(sys.x(), sys.y(), f, inj);
  CHECK(f.cwiseAbs().maxCoeff() < 1e-12);
  // the algebraic solution reproduces the flow: terminal voltage and P (Ra = 0: Pm = P)
  CHECK(std::abs(DaeSystem::vg(sys.y(), 0) - Complex(smib::kV1, 0.0)) < 1e-12);
  CHECK(sys.unit_pm(0, sys.x().data()) == doctest::Approx(smib::kP).epsilon(1e-12));
  // saturation is active at this operating point (E'q above the knee A)
  const GensalConst gc(sys.gensal()[0]);
  CHECK(gc.sat(sys.x()[2]) > 0.0);
  const double drift = gensal_max_drift(sys, 10.0, 1.0 / 60.0);
  MESSAGE("GENSAL flat start, 10 s: max |x - x0|, |y - y0| = " << drift);
  CHECK(drift < 1e-9);
}

TEST_CASE("GENSAL open-circuit field voltage is Vt (1 + S(Vt)) at 1.0 and 1.2 p.u. (PSS/E)") {
  // PSS/E defines S(1.0), S(1.2) as the per-unit rise of field current over the air-gap line
  // on the open-circuit characteristic: at rest on open circuit Efd = XadIfd = Vt (1 + S).
  for (const double vt : {1.0, 1.2}) {
    DaeSystem sys(smib::open_circuit_grid(vt), parse_dyr(gensal_rec(0.1, 0.3)));
    const double s = vt == 1.0 ? 0.1 : 0.3;
    CHECK(sys.units()[0].efd_const == doctest::Approx(vt * (1.0 + s)).epsilon(1e-12));
    CHECK(std::abs(DaeSystem::vg(sys.y(), 0)) == doctest::Approx(vt).epsilon(1e-12));
    CHECK(gensal_max_drift(sys, 2.0, 1.0 / 60.0) < 1e-12);
  }
}

TEST_CASE("GENSAL follows GENROU reduced to the same salient-pole data after a load step") {
  DaeSystem sal(smib::grid(), parse_dyr(gensal_rec(0.0, 0.0) + kGensalInfBus));
  DaeSystem rou(smib::grid(), parse_dyr(std::string(kGenrouAsSalient) + kGensalInfBus));
  const TrapOptions tight{1e-12, 40, 6};
  TrapezoidSolver ts_sal(sal, tight), ts_rou(rou, tight);
  for (DaeSystem* s : {&sal, &rou}) {
    s->add_load(0, 30.0, 15.0);  // 30 MW + 15 Mvar at the machine bus
    s->solve_algebraic(s->x(), s->y_mut());
  }
  ts_sal.restart();
  ts_rou.restart();
  const GenrouConst rc(rou.genrou()[0]);
  const int off_r = rou.units()[0].off, off_s = sal.units()[0].off;
  double err = 0.0, moved = 0.0;
  const double h = 1.0 / 120.0;
  const double delta0 = sal.x()[off_s];
  for (int k = 0; k < 5 * 120; ++k) {
    REQUIRE(ts_sal.step(h) == TrapStatus::ok);
    REQUIRE(ts_rou.step(h) == TrapStatus::ok);
    const double* xs = sal.x().data() + off_s;
    const double* xr = rou.x().data() + off_r;
    double pd, pq;
    genrou_psi_pp(rc, xr, pd, pq);
    CHECK(xr[3] == 0.0);  // E'd stays exactly 0 when X'q = Xq and S = 0
    err = std::max({err, std::abs(xs[0] - xr[0]), std::abs(xs[1] - xr[1]), std::abs(xs[2] - xr[2]),
                    std::abs(xs[3] - xr[4]), std::abs(xs[4] - pq),
                    std::abs(DaeSystem::vg(sal.y(), 0) - DaeSystem::vg(rou.y(), 0))});
    moved = std::max(moved, std::abs(xs[0] - delta0));
  }
  MESSAGE("GENSAL vs reduced GENROU over 5 s: max state difference " << err << ", rotor swing "
                                                                     << moved);
  CHECK(moved > 1e-2);  // the step does disturb the machine
  CHECK(err < 1e-9);
}

TEST_CASE("GENSAL small-signal modes equal those of the reduced GENROU (plus its E'd pole)") {
  DaeSystem sal(smib::grid(), parse_dyr(gensal_rec(0.0, 0.0) + kGensalInfBus));
  DaeSystem rou(smib::grid(), parse_dyr(std::string(kGenrouAsSalient) + kGensalInfBus));
  const auto ms = analyse_small_signal(sal, sal.x(), sal.y());
  const auto mr = analyse_small_signal(rou, rou.x(), rou.y());
  const auto bs = ms.band(), br = mr.band();
  REQUIRE(bs.size() == 1);
  REQUIRE(br.size() == 1);
  const auto ls = ms.modes[bs[0]].lambda, lr = mr.modes[br[0]].lambda;
  MESSAGE("swing mode GENSAL " << ls << ", reduced GENROU " << lr);
  CHECK(std::abs(ls - lr) < 1e-6 * std::abs(lr));
  // every GENSAL eigenvalue is one of GENROU's; GENROU's extra one is E'd's -1/T'qo
  for (const auto& m : ms.modes) {
    double best = 1e300;
    for (const auto& r : mr.modes) best = std::min(best, std::abs(m.lambda - r.lambda));
    CHECK(best < 1e-6 * std::max(1.0, std::abs(m.lambda)));
  }
  bool found_edp = false;
  for (const auto& r : mr.modes) found_edp |= std::abs(r.lambda - (-1.0 / 0.5)) < 1e-6;
  CHECK(found_edp);
}
