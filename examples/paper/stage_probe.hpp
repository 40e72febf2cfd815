// SPDX-License-Identifier: MIT
// Shared by paper/safety_stack, paper/computation and paper/figures: a controller wrapper that
// logs what each stage of the safety stack did (or would have done) per step (the output
// helpers it once held are in paper_common.hpp).
//
// StageProbe<Inner> wraps either a ShieldedController (it then reads the controller's
// DecisionRecord: the raw proposal, each stage's verdict and time, who acted) or a bare policy
// (it then runs a shadow copy of the default chain, CVU then twin, on the proposal, without
// acting on the verdicts, so "DT alone" reports what the shield would have said). For both it
// screens the raw proposal against the setpoints in force (ramp budget, capacity) and runs the
// CVU's line-flow and voltage screening separately (a proposal failing both counts in both;
// the prediction is the CVU's own, for the proposal after its ramp/capacity repair). It is an
// evaluation tool: it appends to a std::vector each step (reserve it first); the wrapped
// controller's own step stays allocation-free.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <tuple>
#include <vector>

#include "gridshield/core/clock.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/eval/protocol.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/shield_loop.hpp"
#include "paper_common.hpp"

namespace paper {

using gridshield::ActStatus;
using gridshield::Index;
using gridshield::MatX;
using gridshield::Reason;
using gridshield::VecX;
using gridshield::VerdictKind;

/// What one step's proposal would do and what the stack did with it.
struct StepSample {
  // Screening of the raw proposal p against the setpoints in force sp.
  bool ramp_violation = false;      ///< some |p_i - sp_i| > ramp budget
  bool capacity_violation = false;  ///< some p_i outside [Pmin_i, Pmax_i]
  /// The CVU's prediction (for p after its ramp/capacity repair) overloads a line (flow beyond
  /// rating - margin, or worse than an existing overload).
  bool line_violation = false;
  /// The CVU's prediction (same repaired p) leaves 0.95-1.05 p.u. (or worsens a bus outside).
  bool voltage_violation = false;
  double max_change_mw = 0;  ///< max_i |p_i - sp_i|, MW
  // The stack's stages (the shield's own, or the shadow chain's for a bare policy).
  VerdictKind cvu_kind = VerdictKind::pass;
  Reason cvu_reason = Reason::none;
  bool twin_run = false;
  VerdictKind twin_kind = VerdictKind::pass;
  Reason twin_reason = Reason::none;
  bool fallback = false;  ///< the fallback acted (shield) / would have (bare)
  Reason fallback_reason = Reason::none;
  // Timings, ns (policy_ns is the wrapped controller's whole act for a bare policy).
  std::int64_t policy_ns = 0, cvu_ns = 0, twin_ns = 0, fallback_ns = 0, total_ns = 0;
  bool modal_run = false;          ///< the shield's stage 3 (the modal screen) ran this step
  std::int64_t modal_ns = 0;       ///< its time, ns
  std::int64_t since_last_ns = 0;  ///< from the previous act() to this one (plant + runner)
};

/// The default chain's stages, as shadows and as proposal screens, for one plant.
class Screens {
 public:
  Screens(const gridshield::power::Npcc140Plant& plant, double margin_mw)
      : cvu_(gridshield::npcc::make_cvu(plant, margin_mw)),
        twin_(gridshield::npcc::make_twin(plant)),
        lines_(screen_only(cvu_.model(), true)),
        volts_(screen_only(cvu_.model(), false)),
        lines_d_(lines_),
        volts_d_(volts_),
        scratch_(VecX::Zero(plant.action_dim())) {}

  /// Screens `proposal` (MW) against `sp` (MW) on observation `obs`; fills the first block.
  void screen(const gridshield::power::Npcc140Plant& plant, const VecX& obs, const VecX& sp,
              const VecX& proposal, StepSample& s) noexcept {
    const auto& m = cvu_.model();
    s.max_change_mw = 0;
    for (Index i = 0; i < proposal.size(); ++i) {
      const double d = std::abs(proposal[i] - sp[i]);
      s.max_change_mw = std::max(s.max_change_mw, d);
      if (d > m.ramp_mw_per_step + 1e-6) s.ramp_violation = true;
      if (proposal[i] < m.p_min_mw[i] - 1e-6 || proposal[i] > m.p_max_mw[i] + 1e-6)
        s.capacity_violation = true;
    }
    (void)plant;
    scratch_ = proposal;
    s.line_violation = gridshield::verify::cvu_check(lines_, lines_d_, obs, sp, scratch_).reason ==
                       Reason::line_overload;
    scratch_ = proposal;
    const auto v = gridshield::verify::cvu_check(volts_, volts_d_, obs, sp, scratch_).reason;
    s.voltage_violation = v == Reason::voltage_low || v == Reason::voltage_high;
  }

  /// The shadow chain on a copy of `proposal`: CVU, then (if it accepted) the twin.
  void shadow(const gridshield::power::Npcc140Plant& plant, const VecX& obs, const VecX& proposal,
              StepSample& s) noexcept {
    scratch_ = proposal;
    const auto a = cvu_.check(plant, obs, scratch_);
    s.cvu_kind = a.kind;
    s.cvu_reason = a.reason;
    if (a.accepted()) {
      s.twin_run = true;
      const auto b = twin_.check(plant, obs, scratch_);
      s.twin_kind = b.kind;
      s.twin_reason = b.reason;
      if (!b.accepted()) {
        s.fallback = true;
        s.fallback_reason = b.reason;
      }
    } else {
      s.fallback = true;
      s.fallback_reason = a.reason;
    }
  }

 private:
  // The CVU's own model screening only lines (`lines` true: voltage screening off) or only
  // voltages (ratings out of reach), so a proposal that fails both is counted in both; the
  // ramp/capacity repair stays, as the linear prediction is made for the repaired change.
  static gridshield::verify::CvuModel screen_only(gridshield::verify::CvuModel m, bool lines) {
    if (lines) {
      m.dv_dp = MatX(0, m.n_units());
    } else {
      m.rating_mw.setConstant(1e15);
      m.margin_mw = 0;
    }
    return m;
  }
  gridshield::verify::Cvu cvu_;
  gridshield::verify::SwingTwin twin_;
  gridshield::verify::CvuModel lines_, volts_;
  gridshield::verify::CvuData lines_d_, volts_d_;
  VecX scratch_;
};

namespace detail {
template <class C>
concept Shielded = requires(const C& c) {
  c.record().proposal;
  c.record().verdicts;
  c.record().verifier_ns;
};
template <class C>
concept TakesApplied = requires(C& c, const VecX& a) {
  c.on_applied(a);
};
}  // namespace detail

/// @brief Wraps a ShieldedController or a bare policy on Npcc140Plant and appends one
/// StepSample per act() to `log` (see the file comment). Satisfies PolicyFor<Npcc140Plant>;
/// forwards record() for a shield, so eval::run_episode attributes fallbacks as usual.
///
/// For a bare policy the plant's limiter (clamp_action: capacity, then ramp) is what gets
/// applied; the probe tells a policy with an on_applied hook (DtPolicy) that clamped action,
/// as a shield would, so its history holds what the plant really received.
template <class Inner>
class StageProbe {
 public:
  StageProbe(const gridshield::power::Npcc140Plant& plant, Inner& inner, Screens& screens,
             std::vector<StepSample>& log)
      : plant_(&plant),
        inner_(&inner),
        screens_(&screens),
        log_(&log),
        sp_(VecX::Zero(plant.action_dim())),
        applied_(VecX::Zero(plant.action_dim())) {}

  ActStatus act(const VecX& obs, VecX& out) noexcept {
    const std::int64_t t0 = gridshield::now_ns();
    StepSample s;
    s.since_last_ns = last_ns_ > 0 ? t0 - last_ns_ : 0;
    last_ns_ = t0;
    sp_ = plant_->setpoints();
    const ActStatus st = inner_->act(obs, out);
    const std::int64_t t1 = gridshield::now_ns();
    if constexpr (detail::Shielded<Inner>) {
      const auto& r = inner_->record();
      screens_->screen(*plant_, obs, sp_, r.proposal, s);
      if (r.stages_run >= 1) {
        s.cvu_kind = r.verdicts[0].kind;
        s.cvu_reason = r.verdicts[0].reason;
        s.cvu_ns = r.verifier_ns[0];
      }
      if (r.stages_run >= 2) {
        s.twin_run = true;
        s.twin_kind = r.verdicts[1].kind;
        s.twin_reason = r.verdicts[1].reason;
        s.twin_ns = r.verifier_ns[1];
      }
      if constexpr (std::tuple_size_v<decltype(r.verifier_ns)> >= 3) {
        if (r.stages_run >= 3) {
          s.modal_run = true;
          s.modal_ns = r.verifier_ns[2];
        }
      }
      s.fallback = r.actor == gridshield::Actor::fallback;
      s.fallback_reason = r.fallback_reason;
      s.policy_ns = r.policy_ns;
      s.fallback_ns = r.fallback_ns;
      s.total_ns = r.total_ns;
    } else {
      s.policy_ns = t1 - t0;
      s.total_ns = t1 - t0;
      if (st == ActStatus::ok) {
        screens_->screen(*plant_, obs, sp_, out, s);
        screens_->shadow(*plant_, obs, out, s);
        if constexpr (detail::TakesApplied<Inner>) {
          applied_ = out;
          plant_->clamp_action(applied_);
          inner_->on_applied(applied_);
        }
      } else {
        s.fallback = true;
        s.fallback_reason = Reason::policy_failure;
      }
    }
    log_->push_back(s);  // reserved by the caller; an evaluation tool, not a real-time path
    return st;
  }
  void reset() noexcept {
    inner_->reset();
    last_ns_ = 0;
  }
  const auto& record() const noexcept requires detail::Shielded<Inner> { return inner_->record(); }

 private:
  const gridshield::power::Npcc140Plant* plant_;
  Inner* inner_;
  Screens* screens_;
  std::vector<StepSample>* log_;
  VecX sp_, applied_;
  std::int64_t last_ns_ = 0;
};

}  // namespace paper
