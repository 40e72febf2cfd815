// SPDX-License-Identifier: MIT
// verify::Cvu: stage-1 constraint verification (ramp/capacity repair, PTDF flow and voltage
// screening).
#pragma once

#include <algorithm>
#include <cmath>
#include <concepts>
#include <limits>
#include <string>

#include <Eigen/Core>

#include "gridshield/core/config.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/observation_layout.hpp"

namespace gridshield::verify {

/// @brief Constants of the CVU (the Model): sensitivities, ratings, limits, offsets.
///
/// Dimensions: n units, L branches, N buses. All MW quantities in MW, voltages in p.u.
struct CvuModel {
  MatX ha;                  ///< H·A, L×n: ∂P_branch/∂P_gen (MW/MW), from-end flow sign
  VecX rating_mw;           ///< branch ratings (L), > 0
  double margin_mw = 0.0;   ///< PTDF error margin off every rating (docs/verifiers.md#ptdf-margin)
  VecX p_min_mw, p_max_mw;  ///< capacity (n)
  double ramp_mw_per_step = 300.0;
  MatX dv_dp;  ///< ∂|V|/∂P_gen, N×n (p.u./MW); empty (0×n) disables voltage screening
  double v_min_pu = 0.95, v_max_pu = 1.05;
  /// A branch or bus already outside its limit in the measurement (the real NPCC base case
  /// has buses outside 0.95–1.05 p.u.) is rejected only if the proposal makes it worse:
  /// its limit becomes the measured value. false: screen strictly against the limits.
  bool tolerate_existing_violations = true;
  Index v_offset = 0;         ///< observation index of |V| of bus 0 (N consecutive)
  Index p_branch_offset = 0;  ///< observation index of P_branch of branch 0 (L consecutive)
  Index p_gen_offset = 0;     ///< observation index of P_gen of unit 0 (n consecutive)
  [[nodiscard]] Index n_units() const noexcept { return ha.cols(); }
  [[nodiscard]] Index n_branches() const noexcept { return ha.rows(); }
  [[nodiscard]] Index n_buses() const noexcept { return dv_dp.rows(); }
};

/// @brief Validates a CvuModel. @throws ConfigError naming the field.
inline void validate(const CvuModel& m) {
  auto fail = [](const std::string& w) { throw ConfigError("CvuModel." + w); };
  const Index n = m.ha.cols(), l = m.ha.rows();
  if (n == 0 || l == 0) fail("ha is empty");
  if (m.rating_mw.size() != l)
    fail("rating_mw has " + std::to_string(m.rating_mw.size()) + " entries, expected " +
         std::to_string(l) + " (rows of ha)");
  if (m.p_min_mw.size() != n || m.p_max_mw.size() != n)
    fail("p_min_mw / p_max_mw must have " + std::to_string(n) + " entries (columns of ha)");
  if (m.dv_dp.size() != 0 && m.dv_dp.cols() != n)
    fail("dv_dp has " + std::to_string(m.dv_dp.cols()) + " columns, expected " + std::to_string(n));
  if (!m.ha.allFinite() || !m.rating_mw.allFinite() || !m.dv_dp.allFinite() ||
      !m.p_min_mw.allFinite() || !m.p_max_mw.allFinite() || !std::isfinite(m.margin_mw))
    fail("a matrix or limit has a non-finite entry");
  if ((m.rating_mw.array() <= 0).any()) fail("rating_mw must be > 0");
  if ((m.p_min_mw.array() > m.p_max_mw.array()).any()) fail("p_min_mw exceeds p_max_mw");
  if (!(m.margin_mw >= 0)) fail("margin_mw must be >= 0");
  if (!(m.ramp_mw_per_step > 0)) fail("ramp_mw_per_step must be > 0");
  if (!(m.v_min_pu < m.v_max_pu)) fail("v_min_pu must be < v_max_pu");
  if (m.v_offset < 0 || m.p_branch_offset < 0 || m.p_gen_offset < 0)
    fail("observation offsets must be >= 0");
}

/// @brief Workspace of the CVU (the Data), sized once; the last check's details.
struct CvuData {
  VecX delta_mw;                ///< clipped Δa (n), MW
  VecX flow_mw;                 ///< predicted branch flows (L), MW
  VecX v_pu;                    ///< predicted |V| (N), p.u.
  Index binding_branch = -1;    ///< branch with the least headroom
  double line_headroom_mw = 0;  ///< rating − margin − |flow| of that branch, MW (< 0: overload)
  Index binding_bus = -1;       ///< bus closest to (or furthest past) a voltage limit
  double voltage_margin_pu = 0;  ///< distance to the nearest voltage limit, p.u. (< 0: violated)
  Index clipped_units = 0;       ///< units repaired by ramp or capacity
  double max_clip_mw = 0;        ///< largest repair |Δ| removed, MW
  CvuData() = default;
  explicit CvuData(const CvuModel& m)
      : delta_mw(VecX::Zero(m.n_units())),
        flow_mw(VecX::Zero(m.n_branches())),
        v_pu(VecX::Zero(m.n_buses())) {}
};

inline bool is_compatible(const CvuModel& m, const CvuData& d) noexcept {
  return d.delta_mw.size() == m.n_units() && d.flow_mw.size() == m.n_branches() &&
         d.v_pu.size() == m.n_buses();
}

namespace detail {
/// What the capacity/ramp repair of one proposal did.
struct BoxRepair {
  Index clipped_units = 0;
  double max_clip_mw = 0.0;      ///< largest clip, MW
  Index unit = -1;               ///< the unit of the largest clip
  Reason reason = Reason::none;  ///< capacity_limit or ramp_limit for that clip
};
/// Clamps action[i] to [pmin, pmax], then to sp ± ramp (docs/verifiers.md#first-cvu, step 2),
/// records the clip in `r` and returns the repaired value.
inline double box_repair(Eigen::Ref<VecX> action, Index i, double pmin, double pmax, double sp,
                         double ramp, BoxRepair& r) noexcept {
  const double want = action[i];
  const double cap = std::clamp(want, pmin, pmax);
  const double v = std::clamp(cap, sp - ramp, sp + ramp);
  if (v != want) {
    ++r.clipped_units;
    const double clip = std::abs(want - v);
    if (clip > r.max_clip_mw) {
      r.max_clip_mw = clip;
      r.unit = i;
      r.reason = cap != want ? Reason::capacity_limit : Reason::ramp_limit;
    }
    action[i] = v;
  }
  return v;
}
}  // namespace detail

/// @brief Stage-1 check of `action` (setpoints, MW, n) against `setpoints` in force.
///
///  1. non-finite / wrong size → reject (non_finite / wrong_size);
///  2. repair: a_i ← clamp(a_i, Pmin_i, Pmax_i), then clamp(a_i, sp_i ± ramp); Δa = a − sp;
///  3. P_line_new = P_line_meas + H·A Δa; reject line_overload at the branch with the least
///     headroom rating − margin − |P_new| if it is < 0 (margin = headroom, MW); with
///     `tolerate_existing_violations` the allowed flow is max(rating − margin, |P_line_meas|);
///  4. V_new = V_meas + ∂V/∂P Δa; reject voltage_low / voltage_high at the worst bus
///     (margin = distance to the limit, p.u., negative); with `tolerate_existing_violations`
///     the band is widened to include V_meas (a violation may not get worse);
///  5. otherwise repair (ramp_limit or capacity_limit, margin = largest clip MW, element = the
///     unit) if anything was clipped, else pass (margin = least line headroom MW, element =
///     binding branch).
/// @note noexcept, allocation-free (GEMVs into CvuData).
inline Verdict cvu_check(const CvuModel& m, CvuData& d, const Eigen::Ref<const VecX>& obs,
                         const Eigen::Ref<const VecX>& setpoints_mw,
                         Eigen::Ref<VecX> action) noexcept {
  GRIDSHIELD_ASSERT(is_compatible(m, d));
  const Index n = m.n_units(), l = m.n_branches(), nb = m.n_buses();
  if (action.size() != n || setpoints_mw.size() != n ||
      obs.size() < std::max({m.p_branch_offset + l, m.v_offset + nb, m.p_gen_offset + n}))
    return Verdict::rejected(Reason::wrong_size);
  if (!action.allFinite()) return Verdict::rejected(Reason::non_finite);
  detail::BoxRepair box;
  for (Index i = 0; i < n; ++i) {
    const double v = detail::box_repair(action, i, m.p_min_mw[i], m.p_max_mw[i], setpoints_mw[i],
                                        m.ramp_mw_per_step, box);
    d.delta_mw[i] = v - setpoints_mw[i];
  }
  d.clipped_units = box.clipped_units;
  d.max_clip_mw = box.max_clip_mw;
  const Reason repair = box.reason;
  const Index repair_unit = box.unit;
  d.flow_mw.noalias() = m.ha * d.delta_mw;
  d.flow_mw += obs.segment(m.p_branch_offset, l);
  d.binding_branch = -1;
  d.line_headroom_mw = 0.0;
  if (!d.flow_mw.allFinite()) return Verdict::rejected(Reason::non_finite);
  double best = std::numeric_limits<double>::infinity();
  for (Index k = 0; k < l; ++k) {
    double allowed = m.rating_mw[k] - m.margin_mw;
    if (m.tolerate_existing_violations)
      allowed = std::max(allowed, std::abs(obs[m.p_branch_offset + k]));
    const double head = allowed - std::abs(d.flow_mw[k]);
    if (head < best) {
      best = head;
      d.binding_branch = k;
    }
  }
  d.line_headroom_mw = best;
  if (best < 0.0)
    return Verdict::rejected(Reason::line_overload, best,
                             static_cast<std::int32_t>(d.binding_branch));
  d.binding_bus = -1;
  d.voltage_margin_pu = std::numeric_limits<double>::infinity();
  Reason vreason = Reason::none;
  if (nb > 0) {
    d.v_pu.noalias() = m.dv_dp * d.delta_mw;
    d.v_pu += obs.segment(m.v_offset, nb);
    for (Index b = 0; b < nb; ++b) {
      double vlo = m.v_min_pu, vhi = m.v_max_pu;
      if (m.tolerate_existing_violations) {
        vlo = std::min(vlo, obs[m.v_offset + b]);
        vhi = std::max(vhi, obs[m.v_offset + b]);
      }
      const double lo = d.v_pu[b] - vlo, hi = vhi - d.v_pu[b];
      const double mg = std::min(lo, hi);
      if (!(mg >= d.voltage_margin_pu)) {
        d.voltage_margin_pu = mg;
        d.binding_bus = b;
        vreason = lo < hi ? Reason::voltage_low : Reason::voltage_high;
      }
    }
    if (!(d.voltage_margin_pu >= 0.0))
      return Verdict::rejected(vreason, d.voltage_margin_pu,
                               static_cast<std::int32_t>(d.binding_bus));
  }
  if (repair != Reason::none)
    return Verdict::repaired(repair, d.max_clip_mw, static_cast<std::int32_t>(repair_unit));
  return Verdict::pass_with(best, static_cast<std::int32_t>(d.binding_branch));
}

/// @brief A plant the CVU can read: `cp.setpoints()` (noexcept, const Eigen::VectorXd&, MW).
template <class P>
concept CvuPlant = requires(const P& p) {
  { p.setpoints() }
  noexcept->std::convertible_to<const VecX&>;
};

/// @brief The CVU as a verifier (VerifierFor any CvuPlant with Eigen::VectorXd
/// observations and actions); owns its CvuModel and CvuData.
class Cvu {
 public:
  static constexpr const char* name = "cvu";

  /// @throws ConfigError as `validate`.
  explicit Cvu(CvuModel m) : m_(std::move(m)) {
    validate(m_);
    d_ = CvuData(m_);
  }

  /// @brief See `cvu_check`; the reference setpoints are `plant.setpoints()`.
  template <CvuPlant P>
  Verdict check(const P& plant, const VecX& obs, VecX& action) noexcept {
    return cvu_check(m_, d_, obs, plant.setpoints(), action);
  }

  /// @brief After a topology change: new H·A (L×n), ∂V/∂P (N×n) and ratings (L), same
  /// dimensions, copied into the existing storage. Not for the hot path.
  /// @throws ConfigError on a dimension mismatch or non-finite entry (model unchanged).
  void refresh_sensitivities(const Eigen::Ref<const MatX>& ha, const Eigen::Ref<const MatX>& dv_dp,
                             const Eigen::Ref<const VecX>& rating_mw) {
    if (ha.rows() != m_.ha.rows() || ha.cols() != m_.ha.cols() || dv_dp.rows() != m_.dv_dp.rows() ||
        dv_dp.cols() != m_.dv_dp.cols() || rating_mw.size() != m_.rating_mw.size())
      throw ConfigError("Cvu::refresh_sensitivities: dimensions differ from the model's (ha " +
                        std::to_string(m_.ha.rows()) + "x" + std::to_string(m_.ha.cols()) + ")");
    CvuModel next = m_;
    next.ha = ha;
    next.dv_dp = dv_dp;
    next.rating_mw = rating_mw;
    validate(next);
    m_ = std::move(next);
  }

  [[nodiscard]] const CvuModel& model() const noexcept { return m_; }
  [[nodiscard]] const CvuData& data() const noexcept { return d_; }

 private:
  CvuModel m_;
  CvuData d_;
};

}  // namespace gridshield::verify

namespace gridshield::verify {

/// Rating given to an unrated branch (rating 0 in the data), MW: large enough never to bind,
/// so such a branch is not screened.
inline constexpr double kUnratedBranchMw = 1e12;

/// @brief Screening ratings of every branch of `net` (MW, branch order): the data's
/// `rating_mw`, or kUnratedBranchMw where it is 0 (unrated). Shared by the CVU builder and
/// its refresh after a topology change.
template <class Net>
VecX screening_ratings_mw(const Net& net) {
  const auto& br = net.branches;
  VecX r(static_cast<Index>(br.size()));
  for (std::size_t k = 0; k < br.size(); ++k)
    r[static_cast<Index>(k)] = br[k].rating_mw > 0 ? br[k].rating_mw : kUnratedBranchMw;
  return r;
}

/// @brief CvuModel of a plant shaped like power::Npcc140Plant with a PTDF workspace shaped
/// like power::PtdfData (computed by the caller at the current operating point):
/// H·A = `ptdf.ha_ac` (AC sensitivities, L×n), ∂V/∂P = `ptdf.dv_dp_gen` (N×n), ratings =
/// `plant.network().branches[k].rating_mw` (an unrated branch, 0, is not screened: see
/// screening_ratings_mw), capacity and ramp from the plant, offsets of the observation of
/// docs/observation.md#layout (|V| at 0, P_branch at 2·140 + 1, P_gen at 2·140 + 1 + 233).
/// @throws ConfigError as `validate`.
template <class P, class Ptdf>
CvuModel cvu_model_from_plant(const P& plant, const Ptdf& ptdf, double margin_mw) {
  CvuModel m;
  m.ha = ptdf.ha_ac;
  m.dv_dp = ptdf.dv_dp_gen;
  m.rating_mw = screening_ratings_mw(plant.network());
  m.margin_mw = margin_mw;
  m.p_min_mw = plant.p_min_mw();
  m.p_max_mw = plant.p_max_mw();
  m.ramp_mw_per_step = plant.ramp_mw_per_step();
  constexpr auto layout = power::observation_layout(P::kBuses, P::kBranches, P::kUnits, P::kAreas);
  m.v_offset = layout.v;
  m.p_branch_offset = layout.p_branch;
  m.p_gen_offset = layout.p_gen;
  validate(m);
  return m;
}

}  // namespace gridshield::verify
