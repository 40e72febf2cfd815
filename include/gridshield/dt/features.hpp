// SPDX-License-Identifier: MIT
// dt::CompactFeatures: the `compact` state features of docs/dt.md#compact-features, one function
// for training (dt/train/formulation.hpp) and inference (npcc/dt_policy.hpp).
#pragma once

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "gridshield/core/error.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/power/network.hpp"
#include "gridshield/power/observation_layout.hpp"

namespace gridshield::dt {

/// @brief Where the compact features read the observation (docs/observation.md#layout), and the
///        constants of their differences and integral. Plain data; compact_feature_spec() builds
///        it from a power::Network.
struct CompactFeatureSpec {
  /// One area's observation columns and unit limits.
  struct Area {
    Index ace = -1;                              ///< ACE column, MW
    std::vector<Index> theta;                    ///< angle columns of the area's buses, rad
    std::vector<std::pair<Index, double>> ties;  ///< (P_branch column, +1 from end inside / −1)
    std::vector<Index> p_gen;                    ///< P_gen columns of the area's units, MW
    double p_max_mw = 0, p_min_mw = 0;           ///< Σ of the units' capacity limits, MW
  };
  Index observation_dim = 0;
  Index f_coi = -1;            ///< f_coi column, Hz
  double f0_hz = 60.0;         ///< nominal frequency
  double dt_s = 0.1;           ///< control period: the differences and the integral step
  double integral_tau_s = 30;  ///< leak time constant of ∫ACE, s (0 = plain running sum)
  std::vector<Area> areas;

  /// Features per area (ACE, ΔACE, ∫ACE, Δf_area, net export, headroom up, headroom down).
  static constexpr Index kPerArea = 7;
  /// Global features after the areas (Δf_coi, ROCOF).
  static constexpr Index kGlobal = 2;
  Index size() const noexcept { return kPerArea * static_cast<Index>(areas.size()) + kGlobal; }
  /// Column of area a's feature j (0..kPerArea−1) and of the global feature g (0 = Δf_coi, 1 =
  /// ROCOF) in the feature vector.
  static constexpr Index area_column(Index a, Index j) noexcept { return kPerArea * a + j; }
  Index global_column(Index g) const noexcept {
    return kPerArea * static_cast<Index>(areas.size()) + g;
  }

  /// @throws ConfigError naming the field when a column is outside the observation or a
  ///         constant is not usable.
  void validate() const {
    auto fail = [](const std::string& w) { throw ConfigError("dt::CompactFeatureSpec: " + w); };
    if (observation_dim < 1) fail("observation_dim must be >= 1");
    if (areas.empty()) fail("no areas");
    if (!(dt_s > 0) || !std::isfinite(dt_s)) fail("dt_s must be finite and > 0");
    if (!(integral_tau_s >= 0) || !std::isfinite(integral_tau_s))
      fail("integral_tau_s must be finite and >= 0");
    auto col = [&](Index c, const std::string& what) {
      if (c < 0 || c >= observation_dim)
        fail(what + " column " + std::to_string(c) + " is outside the observation (dim " +
             std::to_string(observation_dim) + ")");
    };
    col(f_coi, "f_coi");
    for (std::size_t a = 0; a < areas.size(); ++a) {
      const auto& ar = areas[a];
      const std::string n = "area " + std::to_string(a) + " ";
      col(ar.ace, n + "ACE");
      for (Index c : ar.theta) col(c, n + "theta");
      for (const auto& [c, s] : ar.ties) col(c, n + "tie");
      for (Index c : ar.p_gen) col(c, n + "P_gen");
    }
  }
};

/// @brief The spec for `net`'s observation (docs/observation.md#layout): per area its ACE, the
///        angles of its buses, the branches with exactly one end in it (+1 when that end is the
///        from end, whose flow the observation carries; −1 otherwise, the to-end flow taken as
///        minus the from-end flow, i.e. losses neglected), its units' P_gen and Σ Pmax / Σ Pmin.
inline CompactFeatureSpec compact_feature_spec(const power::Network& net, double dt_s = 0.1,
                                               double integral_tau_s = 30.0) {
  const auto lay = power::observation_layout(net);
  CompactFeatureSpec s;
  s.observation_dim = lay.size;
  s.f_coi = lay.f_coi;
  s.f0_hz = net.base_freq_hz;
  s.dt_s = dt_s;
  s.integral_tau_s = integral_tau_s;
  s.areas.resize(net.areas.size());
  auto area_of_bus = [&](Index b) {
    return net.area_index(net.buses[static_cast<std::size_t>(b)].area);
  };
  for (std::size_t a = 0; a < net.areas.size(); ++a)
    s.areas[a].ace = lay.ace + static_cast<Index>(a);
  for (Index b = 0; b < net.n_bus(); ++b)
    s.areas[static_cast<std::size_t>(area_of_bus(b))].theta.push_back(lay.theta + b);
  for (Index k = 0; k < net.n_branch(); ++k) {
    const auto& br = net.branches[static_cast<std::size_t>(k)];
    const Index af = area_of_bus(br.from), at = area_of_bus(br.to);
    if (af == at) continue;
    s.areas[static_cast<std::size_t>(af)].ties.emplace_back(lay.p_branch + k, 1.0);
    s.areas[static_cast<std::size_t>(at)].ties.emplace_back(lay.p_branch + k, -1.0);
  }
  for (Index g = 0; g < net.n_gen(); ++g) {
    const auto& gen = net.generators[static_cast<std::size_t>(g)];
    auto& ar = s.areas[static_cast<std::size_t>(area_of_bus(gen.bus))];
    ar.p_gen.push_back(lay.p_gen + g);
    ar.p_max_mw += gen.p_max_mw;
    ar.p_min_mw += gen.p_min_mw;
  }
  s.validate();
  return s;
}

/// @brief The compact features of docs/dt.md#compact-features, computed step by step.
///
/// Per area a, in this order (CompactFeatureSpec::area_column):
///  0. ACE_a, MW (as observed);
///  1. ΔACE_a = ACE_a,t − ACE_a,t−1, MW per step (0 at the first step after reset);
///  2. ∫ACE_a: I_t = ρ I_{t−1} + ACE_a,t dt, ρ = exp(−dt/τ) (ρ = 1 when τ = 0), I = 0 before the
///     first step, MW·s: the integral a PI AGC acts on, with a leak so that it stays bounded
///     over long episodes and forgets the start (τ = 30 s by default);
///  3. Δf_a, Hz: the area's mean bus-angle change per step over 2π dt (θ is in the frame rotating
///     at nominal frequency, docs/observation.md#blocks, so this is the area's frequency
///     deviation; each bus's change wrapped into (−π, π]); f_coi − f0 at the first step;
///  4. net export of the area, MW (Σ ±P_branch over its ties, see compact_feature_spec);
///  5. headroom up Σ (Pmax − P_gen), MW; 6. headroom down Σ (P_gen − Pmin), MW.
/// Then Δf_coi = f_coi − f0 (Hz) and ROCOF = (f_coi,t − f_coi,t−1)/dt (Hz/s, 0 at the first step).
/// The same object serves the dataset (formulation.hpp) and the policy, so training and
/// inference features cannot differ.
class CompactFeatures {
 public:
  CompactFeatures() = default;
  /// @throws ConfigError as CompactFeatureSpec::validate.
  explicit CompactFeatures(CompactFeatureSpec spec) : s_(std::move(spec)) {
    s_.validate();
    const Index na = static_cast<Index>(s_.areas.size());
    prev_ace_ = VecX::Zero(na);
    integral_ = VecX::Zero(na);
    Index nb = 0;
    for (const auto& a : s_.areas) nb += static_cast<Index>(a.theta.size());
    prev_theta_ = VecX::Zero(nb);
    rho_ = s_.integral_tau_s > 0 ? std::exp(-s_.dt_s / s_.integral_tau_s) : 1.0;
  }

  const CompactFeatureSpec& spec() const noexcept { return s_; }
  Index size() const noexcept { return s_.size(); }
  Index observation_dim() const noexcept { return s_.observation_dim; }

  /// Start of an episode: no previous step, integral 0.
  void reset() noexcept {
    started_ = false;
    integral_.setZero();
  }

  /// @brief The features of observation `obs` (dim observation_dim) into `out` (dim size()),
  ///        advancing the differences and the integral.
  /// @return false (nothing changed) when a size is wrong or a value read is not finite.
  /// @note noexcept, allocation-free.
  template <class Obs, class Out>
  bool compute(const Obs& obs, Out& out) noexcept {
    if (obs.size() != s_.observation_dim || out.size() != size()) return false;
    for (const auto& a : s_.areas) {
      if (!std::isfinite(static_cast<double>(obs[a.ace]))) return false;
      for (Index c : a.theta)
        if (!std::isfinite(static_cast<double>(obs[c]))) return false;
      for (const auto& t : a.ties)
        if (!std::isfinite(static_cast<double>(obs[t.first]))) return false;
      for (Index c : a.p_gen)
        if (!std::isfinite(static_cast<double>(obs[c]))) return false;
    }
    const double f = static_cast<double>(obs[s_.f_coi]);
    if (!std::isfinite(f)) return false;
    constexpr double pi = 3.14159265358979323846;
    Index tb = 0;
    for (std::size_t ai = 0; ai < s_.areas.size(); ++ai) {
      const auto& a = s_.areas[ai];
      const Index i = static_cast<Index>(ai);
      const double ace = static_cast<double>(obs[a.ace]);
      integral_[i] = rho_ * integral_[i] + ace * s_.dt_s;
      double dth = 0.0;
      for (Index c : a.theta) {
        const double th = static_cast<double>(obs[c]);
        double d = th - prev_theta_[tb];
        d = std::remainder(d, 2.0 * pi);  // into [−π, π]
        dth += d;
        prev_theta_[tb++] = th;
      }
      const double nth = a.theta.empty() ? 1.0 : static_cast<double>(a.theta.size());
      double tie = 0.0;
      for (const auto& [c, sign] : a.ties) tie += sign * static_cast<double>(obs[c]);
      double pg = 0.0;
      for (Index c : a.p_gen) pg += static_cast<double>(obs[c]);
      out[CompactFeatureSpec::area_column(i, 0)] = ace;
      out[CompactFeatureSpec::area_column(i, 1)] = started_ ? ace - prev_ace_[i] : 0.0;
      out[CompactFeatureSpec::area_column(i, 2)] = integral_[i];
      out[CompactFeatureSpec::area_column(i, 3)] =
          started_ && !a.theta.empty() ? dth / nth / (2.0 * pi * s_.dt_s) : f - s_.f0_hz;
      out[CompactFeatureSpec::area_column(i, 4)] = tie;
      out[CompactFeatureSpec::area_column(i, 5)] = a.p_max_mw - pg;
      out[CompactFeatureSpec::area_column(i, 6)] = pg - a.p_min_mw;
      prev_ace_[i] = ace;
    }
    out[s_.global_column(0)] = f - s_.f0_hz;
    out[s_.global_column(1)] = started_ ? (f - prev_f_) / s_.dt_s : 0.0;
    prev_f_ = f;
    started_ = true;
    return true;
  }

 private:
  CompactFeatureSpec s_;
  VecX prev_ace_, integral_, prev_theta_;
  double prev_f_ = 0.0, rho_ = 1.0;
  bool started_ = false;
};

}  // namespace gridshield::dt
