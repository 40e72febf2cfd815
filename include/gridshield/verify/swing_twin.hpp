// SPDX-License-Identifier: MIT
// verify::SwingTwin: stage-2 aggregate centre-of-inertia swing screening
// (docs/verifiers.md#swing-twin).
#pragma once

#include <algorithm>
#include <cmath>
#include <concepts>
#include <string>

#include <Eigen/Core>
#include <unsupported/Eigen/MatrixFunctions>

#include "gridshield/core/config.hpp"
#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/observation_layout.hpp"

namespace gridshield::verify {

/// @brief A plant the twin can read: the setpoints now in force, MW, one per unit.
///
/// Requirement: `cp.setpoints()` is noexcept and returns `const Eigen::VectorXd&` (MW, the
/// last applied action). Optional: `cp.rocof_hz_per_s()` (noexcept, double), the measured
/// ROCOF now; without it the twin assumes the frequency is momentarily steady.
template <class P>
concept SwingTwinPlant = requires(const P& p) {
  { p.setpoints() }
  noexcept->std::convertible_to<const VecX&>;
};
namespace detail {
template <class P>
concept ReportsRocof = requires(const P& p) {
  { p.rocof_hz_per_s() }
  noexcept->std::convertible_to<double>;
};
}  // namespace detail

/// @brief Constants of the aggregate swing twin (the Model). Per-unit on s_sys_mva.
///
/// Model (x = Δf/f0, p.u.; g = governor power, p = scheduled power, d = disturbance, p.u.):
///   2 H_sys dx/dt = p + g − d − D_sys x            (per-unit swing: (2H/ω0) dΔω/dt = ΔPm − ΔPe −
///   DΔω) T_gov dg/dt  = −K_gov x − g                    (governors lumped: droop K = Σ S_i/R_i /
///   S) T_set dp/dt  = ΔP_set − p                      (setpoint change through the unit lag)
/// (docs/verifiers.md#swing-twin)
/// discretised exactly (matrix exponential, zero-order hold) at dt_s at construction.
struct SwingModel {
  double f0_hz = 60.0;
  double h_sys_s = 5.0;        ///< capacity-weighted inertia Σ H_i S_i / Σ S_i, s
  double d_sys_pu = 1.0;       ///< aggregate damping, p.u. power / p.u. speed on s_sys_mva
  double s_sys_mva = 1000.0;   ///< system base Σ S_i, MVA
  double gov_gain_pu = 0.0;    ///< lumped droop gain K_gov, p.u./p.u. (0: no governors)
  double t_gov_s = 0.5;        ///< lumped governor/turbine lag, s
  double t_set_s = 0.5;        ///< setpoint → Pm lag, s (docs/plant.md#control-interface)
  double dt_s = 0.01;          ///< twin step, s
  int n_steps = 100;           ///< horizon = n_steps · dt_s (1.0 s)
  double nadir_min_hz = 59.4;  ///< UFLS threshold
  double rocof_max_hz_per_s = 0.5;
  Index f_offset = 0;  ///< observation index of f_coi, Hz
  // derived by make_swing_model
  Eigen::Matrix3d phi = Eigen::Matrix3d::Zero();  ///< z_{k+1} = Φ z_k + Γ [ΔP_set; d]
  Eigen::Matrix<double, 3, 2> gam = Eigen::Matrix<double, 3, 2>::Zero();
};

/// @brief Validates `m` and computes its exact discretisation.
/// @throws ConfigError naming the field (non-positive H, S, dt, lags; n_steps < 1; NaN).
inline SwingModel make_swing_model(SwingModel m) {
  auto fail = [](const std::string& w) { throw ConfigError("SwingModel." + w); };
  if (!(m.f0_hz > 0)) fail("f0_hz must be > 0");
  if (!(m.h_sys_s > 0) || !std::isfinite(m.h_sys_s)) fail("h_sys_s must be > 0");
  if (!(m.d_sys_pu >= 0) || !std::isfinite(m.d_sys_pu)) fail("d_sys_pu must be >= 0");
  if (!(m.s_sys_mva > 0) || !std::isfinite(m.s_sys_mva)) fail("s_sys_mva must be > 0");
  if (!(m.gov_gain_pu >= 0) || !std::isfinite(m.gov_gain_pu)) fail("gov_gain_pu must be >= 0");
  if (!(m.t_gov_s > 0) || !(m.t_set_s > 0)) fail("t_gov_s and t_set_s must be > 0");
  if (!(m.dt_s > 0) || m.n_steps < 1) fail("dt_s must be > 0 and n_steps >= 1");
  if (m.f_offset < 0) fail("f_offset must be >= 0");
  Eigen::Matrix<double, 5, 5> c = Eigen::Matrix<double, 5, 5>::Zero();
  const double h2 = 2.0 * m.h_sys_s;
  c(0, 0) = -m.d_sys_pu / h2;
  c(0, 1) = 1.0 / h2;
  c(0, 2) = 1.0 / h2;
  c(0, 4) = -1.0 / h2;
  c(1, 0) = -m.gov_gain_pu / m.t_gov_s;
  c(1, 1) = -1.0 / m.t_gov_s;
  c(2, 2) = -1.0 / m.t_set_s;
  c(2, 3) = 1.0 / m.t_set_s;
  const Eigen::Matrix<double, 5, 5> e = (c * m.dt_s).exp();
  m.phi = e.topLeftCorner<3, 3>();
  m.gam = e.topRightCorner<3, 2>();
  return m;
}

/// @brief Workspace of the twin (the Data): the last predicted trajectory and its figures.
struct SwingData {
  VecX f_hz;              ///< predicted f over the horizon, n_steps + 1 values (k = 0 now)
  double nadir_hz = 0.0;  ///< min of f_hz
  double max_abs_rocof_hz_per_s = 0.0;  ///< max |f_{k+1} − f_k| / dt
  double dp_set_mw = 0.0;               ///< Σ (proposal − setpoints), MW
  SwingData() = default;
  explicit SwingData(const SwingModel& m) : f_hz(VecX::Zero(m.n_steps + 1)) {}
};

inline bool is_compatible(const SwingModel& m, const SwingData& d) noexcept {
  return d.f_hz.size() == m.n_steps + 1;
}

/// @brief Predicts the frequency over the horizon from f now (Hz), the measured ROCOF now
/// (Hz/s) and a setpoint change (MW, total). Initial state: x0 = (f − f0)/f0, governors at
/// their droop equilibrium g0 = −K x0, p0 = 0 (setpoints in force already realised), and the
/// disturbance d that explains the ROCOF: d = g0 − D x0 − 2H·rocof/f0 (constant over 1 s).
/// @note noexcept, allocation-free.
inline void swing_predict(const SwingModel& m, SwingData& d, double f_now_hz,
                          double rocof_now_hz_per_s, double dp_set_mw) noexcept {
  GRIDSHIELD_ASSERT(is_compatible(m, d));
  const double x0 = (f_now_hz - m.f0_hz) / m.f0_hz;
  const double g0 = -m.gov_gain_pu * x0;
  const double dist = g0 - m.d_sys_pu * x0 - 2.0 * m.h_sys_s * rocof_now_hz_per_s / m.f0_hz;
  Eigen::Vector3d z(x0, g0, 0.0);
  const Eigen::Vector2d u(dp_set_mw / m.s_sys_mva, dist);
  const Eigen::Vector3d forced = m.gam * u;
  d.dp_set_mw = dp_set_mw;
  d.f_hz[0] = f_now_hz;
  double nadir = f_now_hz, rocof = 0.0;
  for (int k = 1; k <= m.n_steps; ++k) {
    z = m.phi * z + forced;
    const double f = m.f0_hz * (1.0 + z[0]);
    d.f_hz[k] = f;
    nadir = std::min(nadir, f);
    rocof = std::max(rocof, std::abs(f - d.f_hz[k - 1]) / m.dt_s);
  }
  d.nadir_hz = nadir;
  d.max_abs_rocof_hz_per_s = rocof;
}

/// @brief Verdict on the last prediction: reject frequency_nadir if nadir < nadir_min_hz
/// (margin = nadir − limit, Hz, negative), else reject rocof if max|ROCOF| > limit (margin =
/// limit − max|ROCOF|, Hz/s, negative), else pass with margin = nadir − limit (Hz).
inline Verdict swing_verdict(const SwingModel& m, const SwingData& d) noexcept {
  const double nadir_margin = d.nadir_hz - m.nadir_min_hz;
  if (!(nadir_margin >= 0.0)) return Verdict::rejected(Reason::frequency_nadir, nadir_margin);
  const double rocof_margin = m.rocof_max_hz_per_s - d.max_abs_rocof_hz_per_s;
  if (!(rocof_margin >= 0.0)) return Verdict::rejected(Reason::rocof, rocof_margin);
  return Verdict::pass_with(nadir_margin);
}

/// @brief The twin as a verifier (VerifierFor any SwingTwinPlant with Eigen::VectorXd
/// observations and actions). Never repairs; the action is left as it came.
class SwingTwin {
 public:
  static constexpr const char* name = "twin";

  /// @throws ConfigError as `make_swing_model`.
  explicit SwingTwin(SwingModel m) : m_(make_swing_model(m)), d_(m_) {}

  /// @brief Screens `action` (MW setpoints): non_finite / wrong_size rejects, then the
  /// prediction of `swing_predict` with f from the observation, ΔP_set = Σ(action −
  /// plant.setpoints()), and the ROCOF from the plant if it reports one (else 0).
  /// @note noexcept, allocation-free.
  template <SwingTwinPlant P>
  Verdict check(const P& plant, const VecX& obs, VecX& action) noexcept {
    const VecX& sp = plant.setpoints();
    if (action.size() != sp.size() || obs.size() <= m_.f_offset)
      return Verdict::rejected(Reason::wrong_size);
    if (!action.allFinite() || !std::isfinite(obs[m_.f_offset]))
      return Verdict::rejected(Reason::non_finite);
    double rocof = 0.0;
    if constexpr (detail::ReportsRocof<P>) rocof = plant.rocof_hz_per_s();
    if (!std::isfinite(rocof)) rocof = 0.0;
    swing_predict(m_, d_, obs[m_.f_offset], rocof, action.sum() - sp.sum());
    return swing_verdict(m_, d_);
  }

  [[nodiscard]] const SwingModel& model() const noexcept { return m_; }
  [[nodiscard]] const SwingData& data() const noexcept { return d_; }

 private:
  SwingModel m_;
  SwingData d_;
};

/// @brief SwingModel of a plant shaped like power::Npcc140Plant, from the live plant:
/// S_i = `unit_rating_mva()`, H_i and D_i on MBASE from `dae().units()` (energy H_i·MBASE_i),
/// TGOV1 droops R_i and valve lags T1 from `dae().tgov1()`:
///   H_sys = Σ H_i MBASE_i / Σ S_i,  D_sys = Σ D_i MBASE_i / Σ S_i,
///   K_gov = Σ_governed MBASE_i / R_i / Σ S_i,  T_gov = Σ (MBASE_i/R_i) T1_i / Σ MBASE_i/R_i.
/// f_offset = 2·140 (observation of docs/observation.md#layout). The loads are constant impedance
/// in the plant, so there is no load-frequency damping beyond D_i.
template <class P>
SwingModel swing_model_from_plant(const P& plant) {
  const auto& units = plant.dae().units();
  const auto& gov = plant.dae().tgov1();
  SwingModel m;
  double hs = 0, ds = 0, s = 0, k = 0, kt = 0;
  for (std::size_t i = 0; i < units.size(); ++i) {
    const auto& u = units[i];
    hs += u.h_s * u.mbase_mva;
    ds += u.d_pu * u.mbase_mva;
    s += plant.unit_rating_mva()[static_cast<Index>(i)];
    if (u.governor >= 0) {
      const auto& g = gov[static_cast<std::size_t>(u.governor)];
      if (g.r_pu > 0) {
        k += u.mbase_mva / g.r_pu;
        kt += u.mbase_mva / g.r_pu * std::max(g.t1_s, 1e-3);
      }
    }
  }
  m.h_sys_s = hs / s;
  m.d_sys_pu = ds / s;
  m.s_sys_mva = s;
  m.gov_gain_pu = k / s;
  m.t_gov_s = k > 0 ? kt / k : 0.5;
  m.f_offset = power::observation_layout(P::kBuses, P::kBranches, P::kUnits, P::kAreas).f_coi;
  return make_swing_model(m);
}

}  // namespace gridshield::verify
