// SPDX-License-Identifier: MIT
// power::settled_sensitivity (docs/verifiers.md#settled-sensitivity) against the truth it claims
// to linearise: the NPCC plant itself, two identical plants of which one moves its setpoints,
// held until they settle. The quasi-static model is measured beside it on the same pairs.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "gridshield/npcc/certified_cvu_builder.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/power/quasi_static.hpp"
#include "gridshield/power/settled_sensitivity.hpp"

using namespace gridshield;

namespace settled_sensitivity_test {

constexpr Index kUnits = power::Npcc140Plant::kUnits;
constexpr auto kL = power::Npcc140Plant::kLayout;

int steps_of(const power::Npcc140Plant& p, double s) {
  return static_cast<int>(std::lround(s / p.config().control_period_s));
}

struct Settled {
  VecX dv, dflow;  ///< |V| (p.u.) and from-end flow (MW) differences, test − base
};

/// Both plants held 5 s, then `test` moves its setpoints by `delta` and both are held `hold_s`.
Settled pair_difference(const power::Npcc140PlantConfig& cfg, const VecX& delta, double hold_s) {
  power::Npcc140Plant test(cfg), base(cfg);
  const VecX sp = base.setpoints();
  for (int k = 0; k < steps_of(base, 5.0); ++k) {
    REQUIRE(test.step(sp) == StepStatus::ok);
    REQUIRE(base.step(sp) == StepStatus::ok);
  }
  const VecX moved = sp + delta;
  for (int k = 0; k < steps_of(base, hold_s); ++k) {
    REQUIRE(test.step(moved) == StepStatus::ok);
    REQUIRE(base.step(sp) == StepStatus::ok);
  }
  Settled r;
  VecX ot, ob;
  test.observe(ot);
  base.observe(ob);
  r.dv =
      ot.segment(kL.v, power::Npcc140Plant::kBuses) - ob.segment(kL.v, power::Npcc140Plant::kBuses);
  r.dflow = ot.segment(kL.p_branch, power::Npcc140Plant::kBranches) -
            ob.segment(kL.p_branch, power::Npcc140Plant::kBranches);
  return r;
}

/// Units at `bus` (raw bus number).
bool at_bus(const power::Npcc140Plant& p, Index u, int bus) {
  const auto& un = p.dae().units()[static_cast<std::size_t>(u)];
  return p.dae().grid().gens[static_cast<std::size_t>(un.gen)].bus_number == bus;
}

TEST_CASE("settled sensitivity: a 2 MW redispatch settles where the DAE's linearisation says") {
  power::Npcc140PlantConfig cfg;
  cfg.low_inertia_level = 0.3;
  power::Npcc140Plant plant(cfg);
  const VecX sp = plant.setpoints();
  for (int k = 0; k < steps_of(plant, 5.0); ++k) REQUIRE(plant.step(sp) == StepStatus::ok);
  const power::SettledSensitivity s = power::settled_sensitivity(plant.dae());
  const power::QuasiStaticSensitivity q =
      power::quasi_static_sensitivity(power::quasi_static_from_dae(plant.dae()));
  REQUIRE(s.vm_pu.rows() == power::Npcc140Plant::kBuses);
  REQUIRE(s.p_from_mw.cols() == kUnits);
  // Pairs away from bus 23: its two units' exciters share a slowly unstable differential mode
  // (+0.011 1/s, KE < 0 on both, docs/verifiers.md#settled-sensitivity) that has no settled
  // state to compare with.
  const int pairs[][2] = {{0, 1}, {10, 30}, {12, 13}};
  for (const auto& pr : pairs) {
    REQUIRE_FALSE(at_bus(plant, pr[0], 23));
    REQUIRE_FALSE(at_bus(plant, pr[1], 23));
    VecX d = VecX::Zero(kUnits);
    d[pr[0]] = 2.0;
    d[pr[1]] = -2.0;
    const Settled truth = pair_difference(cfg, d, 60.0);
    const double v_true = truth.dv.lpNorm<Eigen::Infinity>();
    const double f_true = truth.dflow.lpNorm<Eigen::Infinity>();
    const double v_dae = (s.vm_pu * d - truth.dv).lpNorm<Eigen::Infinity>();
    const double v_qs = (q.vm_pu * d - truth.dv).lpNorm<Eigen::Infinity>();
    const double f_dae = (s.p_from_mw * d - truth.dflow).lpNorm<Eigen::Infinity>();
    const double f_qs = (q.p_from_mw * d - truth.dflow).lpNorm<Eigen::Infinity>();
    std::printf(
        "  units %d/%d +-2 MW, held 60 s: max |dV| %.2e p.u., error dae %.2e, quasi-static %.2e; "
        "max |dP| %.3f MW, error dae %.4f, quasi-static %.4f\n",
        pr[0], pr[1], v_true, v_dae, v_qs, f_true, f_dae, f_qs);
    // measured: errors 0.4-3 % of the response (the rest is second order and the slowest modes'
    // remainder after 60 s); the quasi-static model errs 1.5-15x more
    CHECK(v_dae <= 0.05 * v_true);
    CHECK(f_dae <= 0.05 * f_true);
    CHECK(v_dae < v_qs);
    CHECK(f_dae < f_qs);
  }
}

TEST_CASE("settled sensitivity: the units share an imbalance as one frequency, by droop") {
  power::Npcc140Plant plant;
  const power::SettledSensitivity s = power::settled_sensitivity(plant.dae());
  const power::SettledShares sh = power::settled_shares(s);
  const power::QuasiStaticModel qm = power::quasi_static_from_dae(plant.dae());
  // one frequency at a steady state: output_mw − I is rank one (measured 1e-9 MW/MW)
  CHECK(sh.rank_one_residual < 1e-5);
  CHECK(sh.share.sum() == doctest::Approx(1.0).epsilon(1e-12));
  for (Index u = 0; u < kUnits; ++u) {
    CAPTURE(u);
    const auto& un = plant.dae().units()[static_cast<std::size_t>(u)];
    CHECK(s.freq_pu[u] > 0.0);  // a rise of a setpoint raises the frequency
    // the quasi-static model's shares MBASE (1/R + Dt + D) are the plant's where a governor
    // responds (measured within 1.1 %); units without one respond by damping alone and the
    // plant's share is up to 20 % above that estimate (the speed-dependent torque terms)
    if (un.governor >= 0)
      CHECK(sh.share[u] ==
            doctest::Approx(qm.units[static_cast<std::size_t>(u)].weight).epsilon(0.02));
    // the total output moves with the voltage-dependent load and the losses: 1 MW more at one
    // unit settles to 1 + λ MW of generation in all, here between −1.8 and +0.4 MW
    CHECK(sh.lambda_mw[u] > -3.0);
    CHECK(sh.lambda_mw[u] < 0.0);
  }
}

TEST_CASE("settled sensitivity: the CVU's linear model from it, and the hybrid default") {
  power::Npcc140Plant plant;
  npcc::CvuSettings cs;
  CHECK(cs.sensitivity == npcc::CvuSensitivity::hybrid);
  const npcc::CvuLinearModel h = npcc::cvu_linear_model(plant, cs);
  cs.sensitivity = npcc::CvuSensitivity::quasi_static;
  const npcc::CvuLinearModel q = npcc::cvu_linear_model(plant, cs);
  cs.sensitivity = npcc::CvuSensitivity::dae_settled;
  const npcc::CvuLinearModel d = npcc::cvu_linear_model(plant, cs);
  REQUIRE(d.s_v.rows() == q.s_v.rows());
  REQUIRE(d.lambda_mw.size() == kUnits);
  CHECK((d.p_hi_mw.array() == q.p_hi_mw.array()).all());  // ±inf for units without a governor
  CHECK((d.share - q.share).lpNorm<Eigen::Infinity>() < 3e-3);
  CHECK(d.share.sum() == doctest::Approx(1.0));
  // AVR buses move in the plant (IEEEX1 is a proportional regulator): the quasi-static model
  // holds them, the settled sensitivity does not
  Index avr_rows_moving = 0;
  for (Index i = 0; i < q.s_v.rows(); ++i)
    if (q.qs.regulated[static_cast<std::size_t>(i)] &&
        q.s_v.row(i).lpNorm<Eigen::Infinity>() == 0.0 &&
        d.s_v.row(i).lpNorm<Eigen::Infinity>() > 1e-7)
      ++avr_rows_moving;
  CHECK(avr_rows_moving >= 3);
  // the hybrid: the quasi-static model's flows, shares and imbalance, its voltage rows where
  // they move, the settled rows exactly where the quasi-static ones are zero
  CHECK((h.s_from - q.s_from).lpNorm<Eigen::Infinity>() == 0.0);
  CHECK((h.s_to - q.s_to).lpNorm<Eigen::Infinity>() == 0.0);
  CHECK((h.share - q.share).lpNorm<Eigen::Infinity>() == 0.0);
  CHECK((h.lambda_mw - q.lambda_mw).lpNorm<Eigen::Infinity>() == 0.0);
  Index held = 0, differ = 0;
  for (Index i = 0; i < q.s_v.rows(); ++i) {
    const bool zero =
        q.qs.live[static_cast<std::size_t>(i)] && q.s_v.row(i).lpNorm<Eigen::Infinity>() <= 1e-15;
    held += zero ? 1 : 0;
    const VecX want = zero ? VecX(d.s_v.row(i)) : VecX(q.s_v.row(i));
    differ += (VecX(h.s_v.row(i)) - want).lpNorm<Eigen::Infinity>() == 0.0 ? 0 : 1;
  }
  CHECK(held >= avr_rows_moving);
  CHECK(h.settled_rows == held);
  CHECK(differ == 0);
}

}  // namespace settled_sensitivity_test
