// SPDX-License-Identifier: MIT
// eval::run_episode on the NPCC plant: shapes of the trace and the physics of AGC.
#include <doctest/doctest.h>

#include "gridshield/control/pid_agc.hpp"
#include "gridshield/eval/runner.hpp"
#include "gridshield/npcc/plant.hpp"

using namespace gridshield;

namespace {
/// Holds the dispatch: no secondary control at all (governors only).
struct HoldDispatch {
  ActStatus act(const VecX&, VecX&) noexcept { return ActStatus::ok; }
  void reset() noexcept {}
};
double ace_integral(const eval::EpisodeTrace& tr) {
  double s = 0.0;
  for (int k = 1; k <= tr.steps; ++k) s += tr.ace_mw.row(k).cwiseAbs().sum() * tr.dt_s;
  return s;
}
}  // namespace

static_assert(eval::FrequencyPlant<power::Npcc140Plant>);

TEST_CASE("eval::run_episode records a full trace and PID/AGC removes ACE that governors leave") {
  power::Npcc140Plant probe;
  const auto eps = eval::make_protocol(probe.network());
  const auto& ep = eps[0];  // random-00: two load steps at 6.8 s and 7.8 s

  power::Npcc140Plant p_hold;
  HoldDispatch hold;
  const auto tr_hold = eval::run_episode(p_hold, hold, ep);
  power::Npcc140Plant p_pid;
  control::PidAgc pid(control::pid_agc_model_from_plant(p_pid));
  const auto tr_pid = eval::run_episode(p_pid, pid, ep);

  for (const auto* tr : {&tr_hold, &tr_pid}) {
    CHECK(tr->steps == 400);
    CHECK(tr->f_coi_hz.size() == 401);
    CHECK(tr->ace_mw.rows() == 401);
    CHECK(tr->ace_mw.cols() == 6);
    CHECK(tr->dispatch_mw.rows() == 400);
    CHECK(tr->dispatch_mw.cols() == 48);
    CHECK(tr->plant_failures == 0);
    // Before the first event the system sits at its initial point: ACE ~ 0.
    CHECK(tr->ace_mw.row(10).cwiseAbs().maxCoeff() < 1.0);
  }
  // Holding the dispatch leaves the steady-state ACE of a load step; integral control drives it
  // towards zero, so by the end of the episode the ACE and its integral are markedly smaller.
  CHECK(ace_integral(tr_pid) < 0.6 * ace_integral(tr_hold));
  CHECK(tr_pid.ace_mw.row(400).cwiseAbs().sum() < 0.5 * tr_hold.ace_mw.row(400).cwiseAbs().sum());
  // With the dispatch held, the setpoints never move.
  CHECK((tr_hold.dispatch_mw.row(399) - tr_hold.dispatch_mw.row(0)).cwiseAbs().maxCoeff() == 0.0);
}
