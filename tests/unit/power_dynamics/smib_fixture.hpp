// SPDX-License-Identifier: MIT
// A two-source test system: a machine at bus 1 feeding an (almost) infinite bus 2 over a line.
#pragma once

#include <complex>
#include <string>

#include "gridshield/power/dynamics/grid_data.hpp"
#include "gridshield/power/io/psse_dyr.hpp"

namespace smib {

using gridshield::power::dynamics::Complex;

/// Line reactance, infinite-bus source reactance, machine output (system base 100 MVA).
inline constexpr double kXLine = 0.3, kXInf = 1e-4, kP = 0.8, kQ = 0.1, kV1 = 1.02;

/// Bus 1 (machine) and bus 2 (infinite bus), solved by hand: line only, no shunts or loads.
inline gridshield::power::dynamics::GridData grid(double mbase1 = 100.0) {
  gridshield::power::dynamics::GridData g;
  g.bus_number = {1, 2};
  g.bus_area = {1, 1};
  g.shunt_pu = {Complex{}, Complex{}};
  g.load_s_pu = {Complex{}, Complex{}};
  // machine injects S = kP + j kQ at V1 = kV1∠0: I = conj(S/V1); V2 = V1 - j x I.
  const Complex v1(kV1, 0.0);
  const Complex i = std::conj(Complex(kP, kQ) / v1);
  const Complex v2 = v1 - Complex(0.0, kXLine) * i;
  g.v_pu = {v1, v2};
  gridshield::power::dynamics::GridBranch b;
  b.from = 0;
  b.to = 1;
  const Complex y = 1.0 / Complex(0.0, kXLine);
  b.yff = y;
  b.yft = -y;
  b.ytf = -y;
  b.ytt = y;
  g.branches = {b};
  gridshield::power::dynamics::GridGen g1;
  g1.bus = 0;
  g1.bus_number = 1;
  g1.id = "1";
  g1.mbase_mva = mbase1;
  g1.z_source_pu = Complex(0.0, 0.25);
  g1.s_pu = Complex(kP, kQ);
  gridshield::power::dynamics::GridGen g2;
  g2.bus = 1;
  g2.bus_number = 2;
  g2.id = "1";
  g2.mbase_mva = 100.0;
  g2.z_source_pu = Complex(0.0, kXInf);
  g2.s_pu = -Complex(kP, kQ) + Complex(0.0, 0.0);  // absorbs the line's output
  g.gens = {g1, g2};
  return g;
}

/// One bus, one machine, no branch and no load: the machine on open circuit at terminal
/// voltage `v_pu` (angle 0), zero output. Its bus voltage is then exactly its source voltage
/// E'', so an exciter test sees the field dynamics alone.
inline gridshield::power::dynamics::GridData open_circuit_grid(double v_pu = 1.0,
                                                               double mbase = 100.0) {
  gridshield::power::dynamics::GridData g;
  g.bus_number = {1};
  g.bus_area = {1};
  g.shunt_pu = {Complex{}};
  g.load_s_pu = {Complex{}};
  g.v_pu = {Complex(v_pu, 0.0)};
  gridshield::power::dynamics::GridGen g1;
  g1.bus = 0;
  g1.bus_number = 1;
  g1.id = "1";
  g1.mbase_mva = mbase;
  g1.z_source_pu = Complex(0.0, 0.25);
  g1.s_pu = Complex{};
  g.gens = {g1};
  return g;
}

/// The SMIB grid with the bus-1 output shared by two machines, ids '1' and '2' (shares
/// `share1` and 1 - `share1` of P and Q).
inline gridshield::power::dynamics::GridData grid_two_units(double share1 = 0.5,
                                                            double mbase = 100.0) {
  auto g = grid(mbase);
  auto g2 = g.gens[0];
  g2.id = "2";
  g2.s_pu = g.gens[0].s_pu * (1.0 - share1);
  g.gens[0].s_pu *= share1;
  g.gens.insert(g.gens.begin() + 1, g2);
  return g;
}

// Two units at bus 1 with every limiter kind that holds (SEXS Efd, EXDC2 VR, IEEEG1 GV) and a
// GENCLS infinite bus at 2, for grid_two_units(): a load step drives them onto their limits.
inline constexpr const char* kLimitedUnitsDyr = R"(
    1 'GENSAL' 1  5.0 0.05 0.1  3.0 0.0  1.0 0.6 0.3 0.2 0.15 0.1 0.3 /
    1 'SEXS'   1  0.1 10.0 100.0 0.05 -4.0 2.0 /
    1 'IEEEG1' 1  0 0  20.0 0.5 0.1 0.1 0.05 -0.1 0.45 0.0
                  0.3 0.25 0.0  7.0 0.25 0.0  0.6 0.3 0.0  0.05 0.2 0.0 /
    1 'GENROU' 2  5.7 0.03 0.35 0.05 4.64 0.0 1.905 1.8075 0.36 0.36 0.2327 0.2027 0.05 0.3 /
    1 'EXDC2'  2  0.02 400.0 0.05 0.5 0.2 1.5 -1.5 1.0 0.8 0.03 1.0 0.0 2.4 0.03 3.2 0.5 /
    1 'IEEEG1' 2  0 0  25.0 0.0 0.0 0.15 0.3 -0.5 1.0 0.0
                  0.25 0.3 0.0  5.0 0.4 0.0  0.0 0.0 0.0  0.0 0.0 0.0 /
    2 'GENCLS' 1  1.0E9 0.0 /
  )";

/// DYR with a GENCLS (H, D) at bus 1 and a huge GENCLS at bus 2 (infinite bus).
inline std::string dyr_gencls(double h, double d) {
  return "1 'GENCLS' 1 " + std::to_string(h) + " " + std::to_string(d) +
         " /\n2 'GENCLS' 1 1.0E9 0.0 /\n";
}

/// DYR with a GENROU + IEEEX1 + TGOV1 at bus 1 (NPCC bus-21 data) and an infinite bus at 2.
inline std::string dyr_genrou() {
  return R"(
     1 'GENROU' 1     5.7000      0.30000E-01  0.35000      0.50000E-01
          4.6400       0.0000       1.9050       1.8075      0.36000
         0.36000      0.23270      0.20270       0.05       0.3    /
     1 'IEEEX1' 1     0.02       50.000      0.60000E-01   0.1
          0.2       1.0000      -1.0000     -0.20000E-01  0.50000
         0.80000E-01   1.0000       0.0000       2.0000      0.16000E-02
          3.0000       1.7300    /
     1 'TGOV1'  1    0.050000  0.50000       1.0000      0.30000
          2.0000       6.0000       0.0000    /
     2 'GENCLS' 1 1.0E9 0.0 /
)";
}

}  // namespace smib
