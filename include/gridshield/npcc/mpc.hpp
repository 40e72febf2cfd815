// SPDX-License-Identifier: MIT
// npcc::MpcController: a model-predictive AGC on the linearised sampled NPCC plant
// (docs/controllers.md#mpc).
//
// Model. Inputs are the six area regulation levels v_a (MW above the dispatch at reset, shared
// by the AGC's participation factors α_i within the area), outputs the six areas' ACE with the
// frequency response bias (npcc/frequency_bias.hpp) and Δf_coi. Their step responses
// S_j (7 x 6, j = 0..Nm) come from the sampled plant of npcc/small_signal_loop.hpp
// (x_{k+1} = Φ x_k + Γ P v_k, y = C x): S_j = Σ_{i<j} C Φ^i Γ P, S_0 = 0, computed once for a
// model horizon Nm long enough for them to settle (60 s by default; the open loop's one
// unstable eigenvalue, +0.011 1/s, is not seen from these outputs).
//
// Prediction (dynamic matrix control). Ŷ_j (j = 0..Nm) is the output predicted for step k + j
// with the levels held where they are; it is shifted and updated with S each step by the moves
// actually applied. The measured y_k gives the output disturbance d = y_k − Ŷ_0, assumed
// constant over the horizon: this is what makes the controller offset-free against load steps
// and model error, with no state estimator (the observation carries no machine states).
//
// Optimisation. The decision variables are the levels of M move blocks (block b starts at step
// t_b and holds to the next), z = [v_0; ...; v_{M-1}] (6 M). Over the prediction horizon N
//   J = Σ_{j=1..N} (ACE_jᵀ ACE_j q_ace + Δf_j² q_f) + r Σ_b |v_b − v_{b-1}|²
// with the predictions linear in z. The Hessian is fixed; only the linear term changes per step,
// and the QP has box constraints: every block's levels stay inside the area's capacity (the sum
// of its units' Pmin − base .. Pmax − base), and the first block's move inside the ramp the
// units can make in one step (ramp / max α_i). Ramps of later blocks are not imposed (300 MW
// per unit per 0.1 s is far from binding over a block). Solved by control::BoxQpSolver, warm
// started from the shifted previous solution. The first block's level change goes to the units
// as the incremental AGC's does (control::detail::distribute_increment: shared over the units
// that can still move that way, clipped to limits and ramp); the levels the units reach, or
// what the plant applied (on_applied), feed the prediction.
//
// Topology. The model is the plant linearised where it was when the controller was built (or
// last refreshed). After a trip, `refresh(plant)` re-linearises at the plant's current point
// (allocates; ~0.4 s); `needs_refresh(plant)` tells whether the branch or unit status changed.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "gridshield/control/box_qp.hpp"
#include "gridshield/control/pid_agc.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/npcc/frequency_bias.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/npcc/small_signal_loop.hpp"
#include "gridshield/power/observation_layout.hpp"

namespace gridshield::npcc {

/// Settings of the MPC (docs/controllers.md#mpc).
struct MpcSettings {
  int model_horizon = 600;       ///< Nm, steps of the step responses (60 s)
  int prediction_horizon = 150;  ///< N, steps of the cost (15 s)
  /// Lengths (steps) of the move blocks; their sum must not exceed N. The first is the move
  /// applied now.
  std::vector<int> blocks = {1, 2, 4, 8, 16, 32};
  double q_ace = 1.0;  ///< per (MW)² of each area's ACE per step
  double q_f = 1e6;    ///< per Hz² of Δf_coi per step (0.01 Hz weighs as 10 MW of ACE)
  /// Per (MW)² of each area's level change per block. Chosen on the AGC's reference
  /// disturbances (npcc/tune_agc.hpp; never the protocol's episodes) among 1e-4, 1e-3, 0.01,
  /// 0.1, 1: the ACE integral falls as r does (as given 0.44 / 0.45 / 0.50 / 0.59 / 0.72 of the
  /// tuned AGC's; physical 0.74 / 0.76 / 0.89 / 0.98 / 1.07), with little left below 1e-3.
  double r_move = 1e-3;
  control::BoxQpOptions qp{50, 1e-9};
};

namespace detail {
/// The model part of the MPC (allocating; built at construction and by refresh).
struct MpcModel {
  Index nu = 6, ny = 7, nz = 0;
  MatX s;       ///< step responses, (Nm + 1) ny x nu, block j = S_j
  MatX gt_w;    ///< Gᵀ W, nz x (N ny)
  MatX a_prev;  ///< N ny x nu: the prediction's dependence on v_prev (−A c)
  MatX d_t;  ///< Dᵀ restricted to the v_prev column block (nz x nu): −r Dᵀ c = r d_t v_prev
  MatX h;    ///< QP Hessian, nz x nz
  std::vector<int> starts;  ///< t_b
  std::vector<std::uint8_t> branch_on, unit_on;
};

inline MpcModel build_mpc_model(const power::Npcc140Plant& plant, const control::PidAgcModel& agc,
                                const MpcSettings& st) {
  MpcModel m;
  const Index nu = agc.n_areas, ny = nu + 1, nm = st.model_horizon, n = st.prediction_horizon;
  m.nu = nu;
  m.ny = ny;
  if (nm < 1 || n < 1 || n > nm)
    throw ConfigError("MpcSettings: need 1 <= prediction_horizon <= model_horizon");
  if (st.blocks.empty()) throw ConfigError("MpcSettings.blocks is empty");
  int t = 0;
  for (int b : st.blocks) {
    if (b < 1) throw ConfigError("MpcSettings.blocks: every block must be >= 1 step");
    m.starts.push_back(t);
    t += b;
  }
  if (t > n)
    throw ConfigError("MpcSettings.blocks sum to " + std::to_string(t) +
                      " steps, more than the prediction horizon " + std::to_string(n));
  if (!(st.q_ace >= 0 && st.q_f >= 0 && st.r_move > 0))
    throw ConfigError("MpcSettings: q_ace, q_f must be >= 0 and r_move > 0");
  const Index nb = static_cast<Index>(st.blocks.size());
  m.nz = nb * nu;
  const LinearPlant lp = linearise_plant(plant);
  const SampledPlant sp = sample_plant(lp, agc.dt_s);
  MatX c(ny, lp.a.rows());
  c.topRows(nu) = lp.c_ace;
  if (agc.rebias_mw_per_hz.size() == nu)
    for (Index a = 0; a < nu; ++a) c.row(a) += agc.rebias_mw_per_hz[a] * lp.c_f.row(0);
  c.row(nu) = lp.c_f.row(0);
  MatX p = MatX::Zero(agc.p_min_mw.size(), nu);
  for (Index i = 0; i < p.rows(); ++i)
    p(i, agc.unit_area[static_cast<std::size_t>(i)]) = agc.participation[i];
  const MatX gp = sp.gamma * p;
  m.s = MatX::Zero((nm + 1) * ny, nu);
  MatX x = MatX::Zero(lp.a.rows(), nu);  // response of the state to unit steps of each input
  for (Index j = 1; j <= nm; ++j) {
    x = sp.phi * x + gp;
    m.s.middleRows(j * ny, ny) = c * x;
  }
  auto sj = [&](Index j) { return m.s.middleRows(std::min(j, nm) * ny, ny); };
  // A: prediction of y_{k+j} (j = 1..N) per unit move of block b's level (Δ_b)
  MatX a = MatX::Zero(n * ny, m.nz);
  for (Index j = 1; j <= n; ++j)
    for (Index b = 0; b < nb; ++b) {
      const Index tb = m.starts[static_cast<std::size_t>(b)];
      if (j > tb) a.block((j - 1) * ny, b * nu, ny, nu) = sj(j - tb);
    }
  // Δ = D z − c with D the block difference matrix and c = [v_prev; 0 ...]
  MatX d = MatX::Identity(m.nz, m.nz);
  for (Index b = 1; b < nb; ++b) d.block(b * nu, (b - 1) * nu, nu, nu) = -MatX::Identity(nu, nu);
  const MatX g = a * d;
  VecX w(n * ny);
  for (Index j = 0; j < n; ++j) {
    w.segment(j * ny, nu).setConstant(st.q_ace);
    w[j * ny + nu] = st.q_f;
  }
  m.gt_w = g.transpose() * w.asDiagonal();
  m.a_prev = -a.leftCols(nu);  // −A c: only block 0 of c is non-zero
  m.d_t = d.transpose().leftCols(nu);
  m.h = 2.0 * (m.gt_w * g + st.r_move * d.transpose() * d);
  m.h = 0.5 * (m.h + m.h.transpose());
  m.branch_on = plant.dae().branch_status();
  for (const auto& un : plant.dae().units()) m.unit_on.push_back(un.in_service ? 1 : 0);
  return m;
}
}  // namespace detail

/// @brief The MPC of the file comment as a policy on Npcc140Plant (and a shield can wrap it).
class MpcController {
 public:
  using Observation = VecX;
  using Action = VecX;

  /// @brief Linearises `plant` at its current point and builds the model and the QP.
  /// @param agc the participation factors, limits, offsets and bias to use (e.g.
  ///        `npcc::make_fallback(plant).model()`: the tuned AGC's).
  /// @throws ConfigError on bad settings or a failed linearisation.
  MpcController(const power::Npcc140Plant& plant, control::PidAgcModel agc, MpcSettings st = {})
      : agc_(std::move(agc)),
        st_(std::move(st)),
        m_(detail::build_mpc_model(plant, agc_, st_)),
        qp_(m_.nz, st_.qp) {
    qp_.set_hessian(m_.h);
    allocate();
  }

  /// @brief Re-linearise at the plant's current point (after a topology change). Allocates.
  void refresh(const power::Npcc140Plant& plant) {
    m_ = detail::build_mpc_model(plant, agc_, st_);
    qp_.set_hessian(m_.h);
    allocate();
    // the prediction restarts from the held levels; the disturbance estimate absorbs the rest
    started_ = false;
  }
  /// @brief Whether a branch or unit changed status since the model was built.
  [[nodiscard]] bool needs_refresh(const power::Npcc140Plant& plant) const noexcept {
    const auto& on = plant.dae().branch_status();
    if (on.size() != m_.branch_on.size()) return true;
    for (std::size_t k = 0; k < on.size(); ++k)
      if (on[k] != m_.branch_on[k]) return true;
    const auto& units = plant.dae().units();
    for (std::size_t u = 0; u < units.size() && u < m_.unit_on.size(); ++u)
      if ((units[u].in_service ? 1 : 0) != m_.unit_on[u]) return true;
    return false;
  }

  /// @brief Setpoints (MW) for the observation. noexcept, allocation-free.
  /// @return invalid_observation (out = the last output) on a short or non-finite observation,
  ///         failed when the QP reports invalid input (out = the last output).
  ActStatus act(const VecX& obs, VecX& out) noexcept {
    const Index n = agc_.p_min_mw.size(), nu = m_.nu, ny = m_.ny;
    const bool rebias = agc_.rebias_mw_per_hz.size() == nu;
    if (out.size() != n ||
        obs.size() < std::max({agc_.ace_offset + nu, agc_.p_gen_offset + n, agc_.f_offset + 1}) ||
        !obs.segment(agc_.ace_offset, nu).allFinite() ||
        !obs.segment(agc_.p_gen_offset, n).allFinite() || !std::isfinite(obs[agc_.f_offset])) {
      if (out.size() == n && started_) out = last_out_;
      return ActStatus::invalid_observation;
    }
    if (!started_) {
      base_ = obs.segment(agc_.p_gen_offset, n);
      last_out_ = base_;
      v_prev_.setZero();
      yhat_.setZero();
      z_.setZero();
      cap_lo_.setZero();
      cap_hi_.setZero();
      for (Index i = 0; i < n; ++i) {
        const Index a = agc_.unit_area[static_cast<std::size_t>(i)];
        cap_lo_[a] += agc_.p_min_mw[i] - base_[i];
        cap_hi_[a] += agc_.p_max_mw[i] - base_[i];
      }
      started_ = true;
    }
    // measured outputs and the disturbance estimate
    const double df = obs[agc_.f_offset] - agc_.f0_hz;
    for (Index a = 0; a < nu; ++a) {
      y_[a] = obs[agc_.ace_offset + a] + (rebias ? agc_.rebias_mw_per_hz[a] * df : 0.0);
    }
    y_[nu] = df;
    d_ = y_ - yhat_.head(ny);
    // predicted free response over the horizon with the levels held, plus d
    const Index nn = st_.prediction_horizon;
    for (Index j = 1; j <= nn; ++j) y0_.segment((j - 1) * ny, ny) = yhat_.segment(j * ny, ny) + d_;
    y0_.noalias() += m_.a_prev * v_prev_;
    g_.noalias() = 2.0 * (m_.gt_w * y0_);
    g_.noalias() -= (2.0 * st_.r_move) * (m_.d_t * v_prev_);
    // boxes: capacity for every block, ramp for the first
    const Index nb = static_cast<Index>(st_.blocks.size());
    for (Index b = 0; b < nb; ++b) {
      lo_.segment(b * nu, nu) = cap_lo_;
      hi_.segment(b * nu, nu) = cap_hi_;
    }
    for (Index a = 0; a < nu; ++a) {
      lo_[a] = std::max(lo_[a], v_prev_[a] - ramp_[a]);
      hi_[a] = std::min(hi_[a], v_prev_[a] + ramp_[a]);
      if (lo_[a] > hi_[a]) lo_[a] = hi_[a] = std::clamp(v_prev_[a], cap_lo_[a], cap_hi_[a]);
    }
    // warm start: the previous plan shifted by one block
    for (Index b = 0; b + 1 < nb; ++b) z_.segment(b * nu, nu) = z_.segment((b + 1) * nu, nu);
    last_qp_ = qp_.solve(g_, lo_, hi_, z_);
    if (last_qp_.status == control::BoxQpStatus::invalid_input) {
      out = last_out_;
      return ActStatus::failed;
    }
    // the first block's levels, handed to the units as the incremental AGC does: shared over
    // the units of each area that can still move that way, so that the area's whole capacity
    // is reachable even when some of its units sit at a limit
    dv_ = z_.head(nu) - v_prev_;
    control::detail::distribute_increment(agc_, last_out_, dv_, v_tmp_, out);
    advance(out);
    return ActStatus::ok;
  }

  /// @brief The setpoints the plant really received: corrects the prediction by what the
  /// clips or the shield changed. noexcept, allocation-free.
  void on_applied(const VecX& applied) noexcept {
    if (!started_ || applied.size() != last_out_.size() || !applied.allFinite()) return;
    // the last advance() assumed last_out_; add the difference as a move made at that step
    area_levels(applied, v_tmp_);
    dv_ = v_tmp_ - v_prev_;
    if (dv_.cwiseAbs().maxCoeff() == 0.0) return;
    add_move(dv_, 1);
    v_prev_ = v_tmp_;
    last_out_ = applied;
  }

  /// @brief Start of an episode: the dispatch and the prediction are re-read at the next act.
  void reset() noexcept { started_ = false; }

  [[nodiscard]] const control::BoxQpResult& last_qp() const noexcept { return last_qp_; }
  [[nodiscard]] const MpcSettings& settings() const noexcept { return st_; }
  [[nodiscard]] const detail::MpcModel& model() const noexcept { return m_; }

 private:
  void allocate() {
    const Index n = agc_.p_min_mw.size(), nu = m_.nu, ny = m_.ny;
    const Index nm = st_.model_horizon, nn = st_.prediction_horizon;
    yhat_ = VecX::Zero((nm + 1) * ny);
    y_ = VecX::Zero(ny);
    d_ = VecX::Zero(ny);
    y0_ = VecX::Zero(nn * ny);
    g_ = VecX::Zero(m_.nz);
    lo_ = VecX::Zero(m_.nz);
    hi_ = VecX::Zero(m_.nz);
    z_ = VecX::Zero(m_.nz);
    v_prev_ = VecX::Zero(nu);
    v_tmp_ = VecX::Zero(nu);
    dv_ = VecX::Zero(nu);
    base_ = VecX::Zero(n);
    last_out_ = VecX::Zero(n);
    cap_lo_ = VecX::Zero(nu);
    cap_hi_ = VecX::Zero(nu);
    ramp_ = VecX::Constant(nu, std::numeric_limits<double>::infinity());
    VecX amax = VecX::Zero(nu);
    for (Index i = 0; i < n; ++i)
      amax[agc_.unit_area[static_cast<std::size_t>(i)]] =
          std::max(amax[agc_.unit_area[static_cast<std::size_t>(i)]], agc_.participation[i]);
    for (Index a = 0; a < nu; ++a)
      if (amax[a] > 0) ramp_[a] = agc_.ramp_mw_per_step / amax[a];
  }
  /// v_a = Σ_{i in a} (p_i − base_i).
  void area_levels(const VecX& p, VecX& v) const noexcept {
    v.setZero();
    for (Index i = 0; i < p.size(); ++i)
      v[agc_.unit_area[static_cast<std::size_t>(i)]] += p[i] - base_[i];
  }
  /// Ŷ_j += S_{j + shift} Δ for j = 0..Nm (S beyond Nm held at S_Nm).
  void add_move(const VecX& dv, Index shift) noexcept {
    const Index ny = m_.ny, nm = st_.model_horizon;
    for (Index j = 0; j <= nm; ++j)
      yhat_.segment(j * ny, ny).noalias() += m_.s.middleRows(std::min(j + shift, nm) * ny, ny) * dv;
  }
  /// After `out` is issued: shift Ŷ one step and add the move.
  void advance(const VecX& out) noexcept {
    const Index ny = m_.ny, nm = st_.model_horizon;
    area_levels(out, v_tmp_);
    dv_ = v_tmp_ - v_prev_;
    for (Index j = 0; j < nm; ++j) yhat_.segment(j * ny, ny) = yhat_.segment((j + 1) * ny, ny);
    add_move(dv_, 1);
    v_prev_ = v_tmp_;
    last_out_ = out;
  }

  control::PidAgcModel agc_;
  MpcSettings st_;
  detail::MpcModel m_;
  control::BoxQpSolver qp_;
  control::BoxQpResult last_qp_{};
  VecX yhat_, y_, d_, y0_, g_, lo_, hi_, z_, v_prev_, v_tmp_, dv_, base_, last_out_, cap_lo_,
      cap_hi_, ramp_;
  bool started_ = false;
};

}  // namespace gridshield::npcc
