// SPDX-License-Identifier: MIT
// Kundur's two-area four-machine case written by hand from the book
// (tests/data/power/cases/kundur_two_area_handmade, PROVENANCE.md there): the power flow from a
// flat start against the book's load flow, the DAE at rest, and the electromechanical modes
// against the book's eigenvalues.
#include <doctest/doctest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "gridshield/power/dynamics/dae.hpp"
#include "gridshield/power/dynamics/trapezoid.hpp"
#include "gridshield/power/io/psse_dyr.hpp"
#include "gridshield/power/io/psse_raw.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/powerflow.hpp"
#include "gridshield/power/psse_dynamic_plant.hpp"
#include "gridshield/power/small_signal.hpp"

namespace test_kundur_two_area {

using namespace gridshield;
using namespace gridshield::power;

const std::string kDir = GRIDSHIELD_TEST_DATA_DIR "/power/cases/kundur_two_area_handmade/";
const std::string kRaw = kDir + "kundur_two_area.raw";
const std::string kDyr = kDir + "kundur_two_area.dyr";

// The case solved from a flat start, with its DAE.
struct KundurCase {
  RawCase raw = read_raw(kRaw);
  Network net = make_network(raw);
  PowerFlowData pf{net};
  KundurCase() {
    PowerFlowOptions o;
    o.flat_start = true;
    const PowerFlowResult& r = solve_power_flow(net, pf, o);
    REQUIRE(r.converged);
  }
  [[nodiscard]] dynamics::DaeSystem dae(const DyrCase& dyr) const {
    return dynamics::DaeSystem(make_grid_data(net, pf, source_impedances(net, raw)), dyr);
  }
  [[nodiscard]] double angle_deg(int bus) const {
    return pf.va_rad[net.bus_index(bus)] * 180.0 / std::numbers::pi;
  }
};

// One generator's published load-flow result.
struct PublishedUnit {
  int bus;
  double p_mw, q_mvar, v_pu, angle_deg;
};

// An electromechanical mode found in the analysis, classified by its shape.
struct KundurMode {
  std::complex<double> lambda;
  double freq_hz = 0.0, zeta = 0.0;
  // phase of each machine's speed in the right eigenvector relative to G1's, degrees
  double phase_g2 = 0.0, phase_g3 = 0.0, phase_g4 = 0.0;
  double share_area1 = 0.0;  // area 1's part of the machines' speed and angle participation
};

// Electromechanical modes (speed and angle participation above half) in 0.1-2.5 Hz, by frequency.
std::vector<KundurMode> kundur_modes(const dynamics::DaeSystem& sys) {
  const Index n = sys.n_states();
  const SmallSignalResult r = analyse_small_signal(sys, sys.x(), sys.y(), static_cast<int>(n));
  Eigen::EigenSolver<MatX> es(r.a, true);
  std::vector<KundurMode> out;
  for (std::size_t k : r.band(0.1, 2.5)) {
    const Mode& m = r.modes[k];
    double mech = 0.0, area1 = 0.0;
    for (const auto& [s, p] : m.participation)
      for (Index u = 0; u < 4; ++u) {
        const auto& un = sys.units()[static_cast<std::size_t>(u)];
        if (s == un.off || s == un.off + 1) {
          mech += p;
          if (u < 2) area1 += p;
        }
      }
    if (mech < 0.5) continue;
    Index best = 0;
    for (Index i = 1; i < n; ++i)
      if (std::abs(es.eigenvalues()[i] - m.lambda) < std::abs(es.eigenvalues()[best] - m.lambda))
        best = i;
    const Eigen::VectorXcd v = es.eigenvectors().col(best);
    auto speed = [&](Index u) { return v[sys.units()[static_cast<std::size_t>(u)].off + 1]; };
    auto phase = [&](Index u) {
      return std::abs(std::arg(speed(u) / speed(0))) * 180.0 / std::numbers::pi;
    };
    out.push_back(
        {m.lambda, m.freq_hz, m.damping_ratio, phase(1), phase(2), phase(3), area1 / mech});
  }
  return out;
}

}  // namespace test_kundur_two_area

TEST_CASE("solve_power_flow on the Kundur two-area case reproduces the book's load flow") {
  using namespace test_kundur_two_area;
  const KundurCase c;
  CHECK(c.net.n_bus() == 11);
  CHECK(c.net.n_branch() == 12);  // 8 line circuits, 4 step-up transformers
  CHECK(c.net.n_gen() == 4);
  CHECK(c.net.areas.size() == 2);
  // Kundur (1994), Example 12.6, the load flow: P, Q, |V| and angle at the generator terminals.
  // G3 is the swing unit at -6.8 deg, as there (its 719 MW is the result that absorbs losses).
  const PublishedUnit book[] = {{1, 700.0, 185.0, 1.03, 20.2},
                                {2, 700.0, 235.0, 1.01, 10.5},
                                {3, 719.0, 176.0, 1.03, -6.8},
                                {4, 700.0, 202.0, 1.01, -17.2}};
  for (const PublishedUnit& b : book) {
    CAPTURE(b.bus);
    const Index g = [&] {
      for (Index k = 0; k < c.net.n_gen(); ++k)
        if (c.net.generators[static_cast<std::size_t>(k)].bus_number == b.bus) return k;
      return Index{-1};
    }();
    REQUIRE(g >= 0);
    const double p = c.pf.gen_p_mw[g], q = c.pf.gen_q_mvar[g];
    const double vm = c.pf.vm_pu[c.net.bus_index(b.bus)], th = c.angle_deg(b.bus);
    MESSAGE("G" << b.bus << ": " << p << " MW, " << q << " Mvar, " << vm << " p.u., " << th
                << " deg (book " << b.p_mw << ", " << b.q_mvar << ", " << b.v_pu << ", "
                << b.angle_deg << ")");
    // The book prints whole MW and Mvar: half a unit is its rounding.
    CHECK(std::abs(p - b.p_mw) <= 0.5);
    CHECK(std::abs(q - b.q_mvar) <= 0.5);
    CHECK(std::abs(vm - b.v_pu) <= 1e-9);
    // Angles are printed to 0.1 deg. G4's published -17.2 deg is not what the published data
    // give: they give -16.99 deg (PROVENANCE.md: an independent reproduction of the case finds
    // the same); which datum of the book's study differs is not known to us.
    CHECK(std::abs(th - b.angle_deg) <= (b.bus == 4 ? 0.25 : 0.1));
  }
  // The same load flow as reproduced independently (PROVENANCE.md, the Modelica reproduction
  // initialised from a PSS/E solution): angles to 1e-3 deg and the reactive powers to 0.05 Mvar.
  const PublishedUnit reproduced[] = {{1, 700.0, 185.0296, 1.03, 20.27066},
                                      {2, 700.0, 234.6113, 1.01, 10.50628},
                                      {3, 719.0941, 176.0262, 1.03, -6.8},
                                      {4, 700.0, 202.0827, 1.01, -16.9921}};
  for (Index g = 0; g < 4; ++g) {
    const PublishedUnit& b = reproduced[g];
    CAPTURE(b.bus);
    CHECK(std::abs(c.pf.gen_p_mw[g] - b.p_mw) <= 0.01);
    CHECK(std::abs(c.pf.gen_q_mvar[g] - b.q_mvar) <= 0.05);
    CHECK(std::abs(c.angle_deg(b.bus) - b.angle_deg) <= 1e-3);
  }
  // Area 1 exports about 400 MW over the two 7-8 circuits (the book's operating condition).
  double tie_mw = 0.0;
  for (Index k = 0; k < c.net.n_branch(); ++k) {
    const Branch& br = c.net.branches[static_cast<std::size_t>(k)];
    if (br.from_number == 7 && br.to_number == 8) tie_mw += c.pf.p_from_mw[k];
  }
  MESSAGE("7-8 flow " << tie_mw << " MW");
  CHECK(std::abs(tie_mw - 400.0) <= 20.0);
}

TEST_CASE("DaeSystem on the Kundur two-area case starts at rest and stays there for 10 s") {
  using namespace test_kundur_two_area;
  const KundurCase c;
  const DyrCase dyr = load_dyr(kDyr);
  CHECK(dyr.genrou.size() == 4);
  CHECK(dyr.sexs.size() == 4);
  CHECK(dyr.tgov1.size() == 4);
  dynamics::DaeSystem sys = c.dae(dyr);
  CHECK(sys.init_notes().empty());  // no limit had to be widened to fit the operating point
  CHECK(sys.n_states() == 4 * (6 + 1 + 2));  // GENROU, SEXS (TB = 0: one state), TGOV1 (T3 > 0)
  VecX f(sys.n_states());
  dynamics::DaeSystem::VecC inj(sys.n_gen_bus());
  sys.eval_f(sys.x(), sys.y(), f, inj);
  MESSAGE("max |dx/dt| at the initial point " << f.cwiseAbs().maxCoeff());
  CHECK(f.cwiseAbs().maxCoeff() < 1e-8);
  dynamics::TrapezoidSolver ts(sys);
  double dw_max = 0.0;
  const VecX x0 = sys.x();
  for (int k = 0; k < 1200; ++k) {  // 10 s at h = 1/120 s
    REQUIRE(ts.step(1.0 / 120.0) == dynamics::TrapStatus::ok);
    for (const auto& un : sys.units()) dw_max = std::max(dw_max, std::abs(sys.x()[un.off + 1]));
  }
  MESSAGE("max |speed - 1| over 10 s " << dw_max << " p.u., max |x - x0| "
                                       << (sys.x() - x0).cwiseAbs().maxCoeff());
  CHECK(dw_max < 1e-12);
  CHECK((sys.x() - x0).cwiseAbs().maxCoeff() < 1e-9);
  // The generic plant reads the same files and starts where the power flow left it.
  PsseDynamicPlant plant(kRaw, kDyr);
  CHECK(plant.n_bus() == 11);
  CHECK(plant.n_unit() == 4);
  CHECK(plant.n_area() == 2);
  CHECK(std::abs(plant.f_coi_hz() - 60.0) < 1e-12);
}

TEST_CASE("analyse_small_signal on the Kundur two-area case finds the book's modes") {
  using namespace test_kundur_two_area;
  const KundurCase c;
  const DyrCase full = load_dyr(kDyr);
  // (a) The book's first set of eigenvalues, Example 12.6 with constant field voltage and
  // constant mechanical power: local mode of area 1 -0.492 +- j6.82 (1.085 Hz, zeta 0.072), of
  // area 2 -0.506 +- j7.02 (1.117 Hz, zeta 0.072), inter-area mode -0.111 +- j3.43 (0.545 Hz,
  // zeta 0.032). The same case here without the SEXS and TGOV1 records (a unit without governor
  // keeps its Pm: the 0.5 s lag to a fixed reference). Frequencies within 2 %: our loads are
  // constant admittances, the book's active loads constant currents; the damping differs more
  // (the same load model, and the book's machine model is not PSS/E's GENROU), so it is only
  // required positive and below 0.15.
  DyrCase bare = full;
  bare.sexs.clear();
  bare.tgov1.clear();
  {
    const dynamics::DaeSystem sys = c.dae(bare);
    const std::vector<KundurMode> modes = kundur_modes(sys);
    REQUIRE(modes.size() == 3);
    for (const KundurMode& m : modes)
      MESSAGE("constant Efd, Pm: " << m.lambda << " f " << m.freq_hz << " Hz zeta " << m.zeta
                                   << " area-1 share " << m.share_area1 << ", phase G2 "
                                   << m.phase_g2 << " G3 " << m.phase_g3 << " G4 " << m.phase_g4);
    const KundurMode& inter = modes[0];
    const KundurMode& local1 = modes[1];
    const KundurMode& local2 = modes[2];
    // shapes: inter-area = area 1 against area 2; local = the two units of one area against
    // each other
    CHECK(inter.phase_g2 < 30.0);
    CHECK(inter.phase_g3 > 135.0);
    CHECK(inter.phase_g4 > 135.0);
    CHECK(local1.share_area1 > 0.9);
    CHECK(local1.phase_g2 > 150.0);
    CHECK(local2.share_area1 < 0.1);
    CHECK(inter.freq_hz == doctest::Approx(0.545).epsilon(0.02));
    CHECK(local1.freq_hz == doctest::Approx(1.085).epsilon(0.02));
    CHECK(local2.freq_hz == doctest::Approx(1.117).epsilon(0.02));
    for (const KundurMode& m : modes) {
      CHECK(m.zeta > 0.0);
      CHECK(m.zeta < 0.15);
    }
  }
  // (b) The committed case (SEXS with the book's KA = 200, TR = 0.01 as K and TE; TGOV1, ours).
  // The book's high-gain thyristor exciter without stabiliser raises the inter-area frequency
  // and takes its damping to about zero (negative in the book); the local modes stay near
  // 1.1-1.2 Hz. Required: the inter-area mode in 0.55-0.70 Hz with |zeta| < 0.02, the local
  // modes in 1.05-1.25 Hz, the same shapes.
  {
    const dynamics::DaeSystem sys = c.dae(full);
    const std::vector<KundurMode> modes = kundur_modes(sys);
    REQUIRE(modes.size() == 3);
    for (const KundurMode& m : modes)
      MESSAGE("SEXS + TGOV1: " << m.lambda << " f " << m.freq_hz << " Hz zeta " << m.zeta
                               << " area-1 share " << m.share_area1 << ", phase G2 " << m.phase_g2
                               << " G3 " << m.phase_g3 << " G4 " << m.phase_g4);
    const KundurMode& inter = modes[0];
    CHECK(inter.phase_g3 > 150.0);
    CHECK(inter.phase_g4 > 150.0);
    CHECK(inter.freq_hz > 0.55);
    CHECK(inter.freq_hz < 0.70);
    CHECK(std::abs(inter.zeta) < 0.02);
    CHECK(modes[1].share_area1 > 0.9);
    CHECK(modes[2].share_area1 < 0.1);
    for (std::size_t k = 1; k < 3; ++k) {
      CHECK(modes[k].freq_hz > 1.05);
      CHECK(modes[k].freq_hz < 1.25);
    }
  }
}
