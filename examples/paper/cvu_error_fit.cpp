// SPDX-License-Identifier: MIT
// paper/cvu_error_fit (docs/verifiers.md#certified-error): the certified error of the CVU's
// linear prediction, e(x) = c1 x + c2 x^2 with x = |delta|_1 in MW, measured against two oracles
// and fitted so that it covers every fit sample.
//
//   cvu_error_fit [--out FILE] [--header FILE] [--ac-samples N] [--dae-samples N] [--jobs N] ...
//
// The CVU predicts the settled value of every element as y_meas + s_k delta, with s the
// quasi-static sensitivities at the live state (power/quasi_static.hpp,
// docs/verifiers.md#quasi-static-model) and delta = (proposal, clipped to the capacity, ramp and
// valve box) - measured generation. Two oracles say what the plant really does:
//   (a) AC: the quasi-static model re-solved (quasi_static_solve) for the output change delta,
//       the model's own nonlinearity (many samples, cheap);
//   (b) DAE: two identical plants, one holding its setpoints and one applying the proposal, read
//       after --hold-s; their difference is the plant's own settled response, including what the
//       quasi-static model leaves out (few samples, expensive).
// The bound is fitted on a fixed 70 % of the samples of both and checked on the rest.
// Built without Eigen's vectorisation, so that the output is a function of the command line,
// --jobs included: a vectorised reduction peels the unaligned head of its data, so its rounding
// depends on where the data lie in memory, which differs between worker threads and runs; the
// fit is a maximum over samples, and near the loadability limit one last-bit difference turns an
// oracle's convergence and with it a band's constants (docs/verifiers.md#reproducible).
#define EIGEN_DONT_VECTORIZE

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "format.hpp"
#include "gridshield/npcc/certified_cvu_builder.hpp"
#include "gridshield/npcc/plant.hpp"
#include "gridshield/power/islands.hpp"
#include "gridshield/power/quasi_static.hpp"
#include "gridshield/verify/certified_cvu.hpp"
#include "n1_outages.hpp"
#include "paper_eval.hpp"

using namespace gridshield;

namespace {

constexpr const char* kAbout =
    "  Measures the error of the CVU's linear prediction y_meas + s delta (quasi-static\n"
    "  sensitivities at the live state, delta = clipped proposal - measured generation) and\n"
    "  fits the certified error e_k = rel sum_u |s_ku| |dP_u| + c1 x + c2 x^2, x = |settled "
    "output\n"
    "  change|_1 in MW (--rel fixed, c1, c2 fitted), one set for branch flows (MW, both ends)\n"
    "  and one for bus voltages (p.u.), docs/verifiers.md#certified-error.\n"
    "  Operating points: load_scale --loads, low inertia 0 and 0.3, both equivalents variants,\n"
    "  without and with one N-1 branch outage (tripped at t = 0) that keeps the network\n"
    "  connected, each held --settle-s before sampling (and dropped unless it settles: no\n"
    "  branch flow ranging over more than --max-drift-mw in the last 2 s). Proposals: the\n"
    "  setpoints (or measured generation, --anchor) + a draw with |draw|_1 log-uniform in\n"
    "  [--min-mw, --max-mw], of three kinds (unbalanced normal, balanced normal, aligned with one\n"
    "  element's sensitivity row on its --top-units largest units), clipped to capacity, ramp and\n"
    "  valve limits. Oracles: (a) AC, the quasi-static model re-solved for delta; (b) DAE, a twin\n"
    "  plant applying the proposal against one holding its setpoints,\n"
    "  compared after --hold-s. A fixed --fit-fraction of the samples (seed S) fits c1, c2 >= 0\n"
    "  with c1 x + c2 x^2 >= err on every fit sample, minimising the bound's mean over log-spaced\n"
    "  x in [--min-mw, --max-mw]; both are then multiplied by --safety. Per element k (both ends\n"
    "  of every branch, every bus) the bound is scaled by a_k, the largest ratio of the\n"
    "  element's own residual to that bound over the fit samples (1 where it has fewer than\n"
    "  --min-informative informative samples). The rest is held out, per element too.\n"
    "  Load bands (docs/verifiers.md#load-bands): every operating point's load_scale is its\n"
    "  --loads level + a uniform draw in [-J, J] (--load-jitter), and the same fit runs once\n"
    "  more on each level's points alone, valid for the load levels (npcc::load_level) they had;\n"
    "  the CVU picks the bands at its own level.";

constexpr double kPi = 3.14159265358979323846;
constexpr Index kUnits = power::Npcc140Plant::kUnits;
constexpr auto kL = power::Npcc140Plant::kLayout;

enum Kind : int { unbalanced = 0, balanced = 1, aligned = 2 };
constexpr const char* kKindName[] = {"unbalanced", "balanced", "aligned"};
enum Oracle : int { ac = 0, dae = 1 };
constexpr const char* kOracleName[] = {"ac", "dae"};
// Bins of |delta|_1 for the report; the last one takes everything above its lower edge.
constexpr double kBinEdges[] = {1, 10, 100, 1000, 3000};
constexpr int kBins = 4;

struct Settings {
  std::string out = "models/cvu/error_model.json", header, samples_csv;
  int ac_samples = 6000, dae_samples = 400, jobs = paper::default_jobs(), outages = 20,
      top_units = 6;
  std::uint64_t seed = 20260;
  double safety = 1.25, hold_s = 30.0, settle_s = 30.0, min_mw = 1.0, max_mw = 3000.0,
         fit_fraction = 0.7, max_drift_mw = 50.0, rel = 0.1, average_s = 5.0;
  bool anchor_measured = false;  ///< proposals around measured generation, not the setpoints
  /// What the DAE oracle compares (--dae-error; docs/verifiers.md#dae-claims): the pair's
  /// difference with the whole prediction (pair), with the prediction of the step from the
  /// setpoints the baseline holds (step), or the test plant's change since the sample was drawn
  /// with the whole prediction (now).
  enum class DaeError : int { pair, step, now } dae_error = DaeError::pair;
  /// What the AC oracle compares (--ac-error): the re-solved change against the whole prediction
  /// (whole), or the re-solved step (the proposal's change less the held setpoints') against
  /// the step's prediction (step).
  bool ac_step = false;
  /// The CVU's sensitivities (npcc::CvuSettings::sensitivity) and the oracles that fit the bound.
  npcc::CvuSensitivity sensitivity = npcc::CvuSettings{}.sensitivity;
  bool fit_ac = true, fit_dae = true;
  /// Fit objective: the bound's mean over log-spaced x (absolute) or the mean of bound / x
  /// (relative: as tight in proportion at 5 MW as at 3 GW).
  bool relative_objective = false;
  /// Leave out proposals the CVU rejects on its prediction alone (an element inside its
  /// emergency band now predicted outside it): their error cannot make it accept them.
  bool acceptable_only = false;
  /// Per-element fit (docs/verifiers.md#certified-error): an element needs this many
  /// informative fit samples (its error above --informative-mw / --informative-pu, the
  /// oracles' round-off) for its own scale; otherwise it keeps the pooled (global) bound.
  int min_informative = 50;
  double informative_mw = 1e-6, informative_pu = 1e-9;
  /// a_k at least the own a_j of the elements within this many bus hops (-1: off), and at
  /// least this quantile of the own a_k of its kind (0: off).
  int neighbourhood = -1;
  double floor_quantile = 0.8;
  std::string residuals_file;
  /// Each configuration's load_scale is its --loads level + a uniform draw in [-J, J], so that
  /// the load bands (docs/verifiers.md#load-bands) cover a range of levels, not points.
  double load_jitter = 0.05;
  bool load_bands = true;  ///< also fit one model per --loads level (its band)
};

// ---- random streams ------------------------------------------------------------------------
// Every sample draws from its own stream (seed, oracle, index, purpose), so the samples, the
// fit/held-out split and therefore the result do not depend on --jobs or on the order of work.
std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

struct Rng {
  std::mt19937_64 g;
  Rng(std::uint64_t seed, int oracle, std::size_t i, int purpose)
      : g(splitmix64(splitmix64(splitmix64(seed) ^ static_cast<std::uint64_t>(oracle)) ^
                     (static_cast<std::uint64_t>(i) * 4 + static_cast<std::uint64_t>(purpose)))) {}
  double uniform() { return (static_cast<double>(g() >> 11) + 0.5) * 0x1.0p-53; }
  double normal() {
    return std::sqrt(-2.0 * std::log(uniform())) * std::cos(2.0 * kPi * uniform());
  }
  int below(int n) { return std::min(n - 1, static_cast<int>(uniform() * n)); }
};

// ---- operating points ----------------------------------------------------------------------
struct OpPoint {
  power::Npcc140PlantConfig cfg;
  Index outage = -1;            ///< branch tripped at t = 0, or -1
  int band = 0;                 ///< index into --loads: the level whose jittered scale this is
  double level = std::nan("");  ///< load level when sampled (npcc::load_level)
  std::string label;
  bool valid = false;      ///< settled without a failed step, one energised island
  int limit_rounding = 0;  ///< see View::limit_rounding
};

/// True when removing branch `k` leaves every bus of `net` connected (in-service branches of
/// the power flow): a bridge would island part of the network, which the quasi-static model
/// (one shared imbalance) does not describe.
bool keeps_connected(const power::Network& net, const power::PowerFlowData& pf, Index k) {
  std::vector<std::uint8_t> on = pf.branch_in_service;
  on[static_cast<std::size_t>(k)] = 0;
  power::Islands isl(net);
  power::find_islands(net, on, pf.gen_in_service, isl);
  return isl.n_islands == 1 && std::none_of(isl.island_of_bus.begin(), isl.island_of_bus.end(),
                                            [](int i) { return i < 0; });
}

int control_steps(const power::Npcc140Plant& plant, double seconds) {
  return static_cast<int>(std::lround(seconds / plant.config().control_period_s));
}

VecX branch_flows(const power::Npcc140Plant& plant) {
  VecX obs;
  plant.observe(obs);
  return obs.segment(kL.p_branch, power::Npcc140Plant::kBranches);
}

// Settled means: no branch flow ranges over more than --max-drift-mw in the last kWindowS,
// sampled every control step. A plant that slips poles reports every step as ok but has no
// settled state for the CVU to predict; two snapshots a second apart can miss that when the
// slip (or an undamped swing) has a period near the gap, every step of a longer window cannot.
constexpr double kWindowS = 2.0;

/// Per-branch range of a signal over a window.
struct Range {
  VecX lo, hi;
  void add(const VecX& v) {
    if (lo.size() == 0) {
      lo = hi = v;
      return;
    }
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  [[nodiscard]] double width() const { return lo.size() ? (hi - lo).maxCoeff() : 0.0; }
};

/// Trips the outage at t = 0 and holds the setpoints for `settle_s` (at least one step when an
/// outage must take effect). @return false on a failed step, a split network, or flows that
/// have not settled (kWindowS).
bool settle(power::Npcc140Plant& plant, Index outage, double settle_s, double max_drift_mw) {
  int steps = control_steps(plant, settle_s);
  if (outage >= 0) {
    power::dynamics::Event e;
    e.t_s = 0.0;
    e.kind = power::dynamics::EventKind::branch_trip;
    e.index = outage;
    plant.schedule(e);
    steps = std::max(steps, 1);
  }
  const VecX sp = plant.setpoints();
  const int window_from = steps - control_steps(plant, kWindowS);
  Range r;
  for (int k = 0; k < steps; ++k) {
    if (plant.step(sp) != StepStatus::ok) return false;
    if (k >= window_from) r.add(branch_flows(plant));
  }
  return plant.dae().n_islands() == 1 && plant.dead_buses() == 0 && r.width() <= max_drift_mw;
}

// ---- the CVU's view at the sampling time ---------------------------------------------------
/// One element of the network whose sensitivity row an aligned proposal follows.
struct Element {
  int what;  ///< 0 from end, 1 to end, 2 bus voltage
  Index index;
};

struct View {
  power::QuasiStaticModel m;
  power::QuasiStaticSensitivity s;
  VecX p_meas, sp, lo, hi;  ///< measured generation, setpoints, proposal box (MW)
  VecX pf0, pt0;            ///< branch end flows at the live point (MW)
  /// The units' response to an imbalance as the CVU models it (verify::settled_output_change):
  /// shares, shared imbalance per MW, valve limits (MW) and outputs now (MW).
  VecX share, lambda, resp_lo, resp_hi, p_out;
  std::vector<Element> elements;
  VecX rate_e, vm0;        ///< emergency ratings (MW) and measured voltages (p.u.)
  int limit_rounding = 0;  ///< units whose output lay a rounding error outside a valve limit
};

/// The linear model the CVU would use now, and the box a proposal is clipped to: capacity and
/// valve limits, intersected with the ramp budget around the setpoints in force (the plant's
/// clamp_action); where they do not meet (a setpoint above a valve limit) the unit stays put.
View view_of(const power::Npcc140Plant& plant, const Settings& o) {
  View v;
  npcc::CvuSettings cs;
  cs.sensitivity = o.sensitivity;
  npcc::CvuLinearModel lin = npcc::cvu_linear_model(plant, cs);
  v.m = std::move(lin.qs);
  // A unit whose output lies outside a valve limit, counted for the report as before (the
  // comparison of the first fit; quasi_static_from_dae now widens the limits to the output, so
  // a count above 0 would mean that widening failed).
  for (const auto& q : v.m.units)
    if (q.in_service && (q.p_pu > q.p_hi_pu || q.p_pu < q.p_lo_pu)) ++v.limit_rounding;
  v.s.p_from_mw = std::move(lin.s_from);
  v.s.p_to_mw = std::move(lin.s_to);
  v.s.vm_pu = std::move(lin.s_v);
  v.s.lambda_mw = lin.lambda_mw;
  v.share = std::move(lin.share);
  v.resp_lo = std::move(lin.p_lo_mw);
  v.resp_hi = std::move(lin.p_hi_mw);
  v.lambda = std::move(lin.lambda_mw);
  v.p_out = power::quasi_static_outputs(v.m) * v.m.base_mva;
  VecX obs;
  plant.observe(obs);
  v.p_meas = obs.segment(kL.p_gen, kUnits);
  v.sp = plant.setpoints();
  v.lo.resize(kUnits);
  v.hi.resize(kUnits);
  const double r = plant.ramp_mw_per_step(), base = v.m.base_mva;
  for (Index u = 0; u < kUnits; ++u) {
    const auto& qu = v.m.units[static_cast<std::size_t>(u)];
    const double a = std::max(plant.p_min_mw()[u], qu.p_lo_pu * base);
    const double b = std::min(plant.p_max_mw()[u], qu.p_hi_pu * base);
    v.lo[u] = std::max(a, v.sp[u] - r);
    v.hi[u] = std::min(b, v.sp[u] + r);
    if (!qu.in_service || v.lo[u] > v.hi[u]) v.lo[u] = v.hi[u] = v.sp[u];
  }
  Eigen::VectorXcd vb(v.m.n_bus());
  for (Index i = 0; i < v.m.n_bus(); ++i) vb[i] = std::polar(v.m.vm[i], v.m.va[i]);
  Eigen::VectorXcd sf, st;
  power::quasi_static_branch_flows(v.m, vb, sf, st);
  v.pf0 = sf.real() * base;
  v.pt0 = st.real() * base;
  v.rate_e = verify::screening_ratings_mw(plant.network());
  v.vm0 = obs.segment(kL.v, power::Npcc140Plant::kBuses);
  // aligned proposals follow a row that some unit moves; PV buses' rows are zero
  for (Index k = 0; k < v.m.n_branches(); ++k) {
    if (!v.m.branches[static_cast<std::size_t>(k)].on) continue;
    if (v.s.p_from_mw.row(k).lpNorm<Eigen::Infinity>() > 1e-12) v.elements.push_back({0, k});
    if (v.s.p_to_mw.row(k).lpNorm<Eigen::Infinity>() > 1e-12) v.elements.push_back({1, k});
  }
  for (Index i = 0; i < v.m.n_bus(); ++i)
    if (v.m.live[static_cast<std::size_t>(i)] && v.s.vm_pu.row(i).lpNorm<Eigen::Infinity>() > 1e-15)
      v.elements.push_back({2, i});
  return v;
}

/// One proposal: the setpoints it asks for and the CVU's delta against measured generation.
/// The draw moves the setpoints in force (--anchor setpoints: proposal = setpoints + draw) or the
/// measured generation (--anchor measured). Both are the same at an undisturbed operating point;
/// after an outage measured generation differs from the setpoints by the units' response to the
/// load the outage shed, and the CVU's delta, hence x, includes that difference with the first
/// anchor, not with the second.
struct Draw {
  VecX proposal, delta;
  VecX net;        ///< the units' settled output change the CVU predicts from (MW)
  double x = 0.0;  ///< |net|_1, MW
  bool settles = true;
};

/// Draws a proposal of `kind` with |raw delta|_1 log-uniform in [min, max] and clips it.
Draw draw(const View& v, int kind, Rng& rng, const Settings& o) {
  const double target = o.min_mw * std::pow(o.max_mw / o.min_mw, rng.uniform());
  std::vector<Index> movable;
  for (Index u = 0; u < kUnits; ++u)
    if (v.hi[u] > v.lo[u]) movable.push_back(u);
  VecX d = VecX::Zero(kUnits);
  if (kind == aligned && !v.elements.empty()) {
    // the worst case for one element: move the units that move it most, in its direction
    const Element e =
        v.elements[static_cast<std::size_t>(rng.below(static_cast<int>(v.elements.size())))];
    const MatX& s = e.what == 0 ? v.s.p_from_mw : e.what == 1 ? v.s.p_to_mw : v.s.vm_pu;
    const VecX row = s.row(e.index).transpose();
    std::vector<Index> order = movable;
    std::stable_sort(order.begin(), order.end(),
                     [&](Index a, Index b) { return std::abs(row[a]) > std::abs(row[b]); });
    const int top = 1 + rng.below(std::max(1, o.top_units));
    const double sign = rng.uniform() < 0.5 ? -1.0 : 1.0;
    for (int k = 0; k < std::min<int>(top, static_cast<int>(order.size())); ++k)
      d[order[static_cast<std::size_t>(k)]] = sign * row[order[static_cast<std::size_t>(k)]];
  } else {
    for (Index u : movable) d[u] = rng.normal();
    if (kind == balanced && !movable.empty()) {
      double mean = 0.0;
      for (Index u : movable) mean += d[u];
      mean /= static_cast<double>(movable.size());
      for (Index u : movable) d[u] -= mean;
    }
  }
  const double n1 = d.lpNorm<1>();
  if (n1 > 0) d *= target / n1;
  Draw w;
  w.proposal = ((o.anchor_measured ? v.p_meas : v.sp) + d).cwiseMax(v.lo).cwiseMin(v.hi);
  w.delta = w.proposal - v.p_meas;
  w.net.resize(kUnits);
  w.settles = verify::settled_output_change(w.delta, v.p_out, v.share, v.lambda, v.resp_lo,
                                            v.resp_hi, w.net);
  w.x = w.net.lpNorm<1>();
  return w;
}

// ---- samples and errors --------------------------------------------------------------------
enum Status : int { ok = 0, not_converged = 1, below_min = 2, op_failed = 3, rejected = 4 };

struct Sample {
  int oracle = ac, kind = unbalanced, op = 0, status = ok;
  bool fit = false;
  double x = 0.0, flow_err = 0.0, volt_err = 0.0;  ///< MW, MW, p.u.
  double lambda_mw = 0.0;  ///< AC: the shared imbalance of the solution (diagnostics)
  int clamped = 0;         ///< AC: units the solution holds at a valve limit (diagnostics)
  /// max over elements of err_k - rel sum_u |s_ku| |dP_u| (--rel): what c1 x + c2 x^2 covers
  double flow_res = 0.0, volt_res = 0.0;
  /// Per element (from ends, to ends, buses: 2L + N): err_k - rel sum_u |s_ku| |dP_u| and
  /// err_k; NaN for an element out of service or not energised (the per-element fit).
  std::vector<double> res, err;
  /// Per element: the predicted change s_k net and sum_u |s_ku net_u| (the residuals file).
  std::vector<double> pred, apred;
};

/// False when the CVU rejects the proposal on its prediction alone: an element inside its
/// emergency band now (npcc::CvuSettings' bands, the screening ratings) predicted outside it.
bool predicted_acceptable(const View& v, const Draw& d) {
  const npcc::CvuSettings cs;
  const VecX pf = v.s.p_from_mw * d.net, pt = v.s.p_to_mw * d.net, pv = v.s.vm_pu * d.net;
  for (Index k = 0; k < v.m.n_branches(); ++k) {
    if (!v.m.branches[static_cast<std::size_t>(k)].on) continue;
    const double r = v.rate_e[k];
    if (std::abs(v.pf0[k]) <= r && std::abs(v.pf0[k] + pf[k]) > r) return false;
    if (std::abs(v.pt0[k]) <= r && std::abs(v.pt0[k] + pt[k]) > r) return false;
  }
  for (Index i = 0; i < v.m.n_bus(); ++i) {
    if (!v.m.live[static_cast<std::size_t>(i)]) continue;
    auto inside = [&](double x) { return x >= cs.v_emergency_lo && x <= cs.v_emergency_hi; };
    if (inside(v.vm0[i]) && !inside(v.vm0[i] + pv[i])) return false;
  }
  return true;
}

/// Max |predicted - true| over in-service branch ends (MW) and live buses (p.u.), with the true
/// changes given.
void errors(const View& v, const Draw& d, const VecX& dpf, const VecX& dpt, const VecX& dvm,
            double rel, Sample& s) {
  const VecX pf = v.s.p_from_mw * d.net, pt = v.s.p_to_mw * d.net, pv = v.s.vm_pu * d.net;
  s.flow_err = 0.0;
  s.volt_err = 0.0;
  s.flow_res = 0.0;
  s.volt_res = 0.0;
  const Index l = v.m.n_branches(), nb = v.m.n_bus();
  s.res.assign(static_cast<std::size_t>(2 * l + nb), std::nan(""));
  s.err.assign(s.res.size(), std::nan(""));
  s.pred.assign(s.res.size(), std::nan(""));
  s.apred.assign(s.res.size(), std::nan(""));
  const VecX an = d.net.cwiseAbs();
  const VecX af = v.s.p_from_mw.cwiseAbs() * an, at = v.s.p_to_mw.cwiseAbs() * an,
             av = v.s.vm_pu.cwiseAbs() * an;
  auto add = [rel, &s, &af, &at, &av, l](Index e, double err, double pred, double& worst,
                                         double& res) {
    worst = std::max(worst, err);
    const double base = e < l ? af[e] : e < 2 * l ? at[e - l] : av[e - 2 * l];
    const double r = err - rel * base;
    res = std::max(res, r);
    const auto ei = static_cast<std::size_t>(e);
    s.res[ei] = r;
    s.err[ei] = err;
    s.pred[ei] = pred;
    s.apred[ei] = base;
  };
  for (Index k = 0; k < l; ++k) {
    if (!v.m.branches[static_cast<std::size_t>(k)].on) continue;
    add(k, std::abs(pf[k] - dpf[k]), pf[k], s.flow_err, s.flow_res);
    add(l + k, std::abs(pt[k] - dpt[k]), pt[k], s.flow_err, s.flow_res);
  }
  for (Index i = 0; i < nb; ++i)
    if (v.m.live[static_cast<std::size_t>(i)])
      add(2 * l + i, std::abs(pv[i] - dvm[i]), pv[i], s.volt_err, s.volt_res);
}

/// (a) The quasi-static model re-solved for the change of unit outputs delta: the model is built
/// at the live state, so its outputs are the measured ones and this is its own nonlinearity.
/// (Feeding it proposal - setpoints instead would ask it to reproduce how the plant shared the
/// imbalance an outage left, which its frequency-response weights only approximate; after an
/// outage that alone is several MW at any |delta|_1. What the plant does with a proposal, that
/// difference included, is the DAE oracle's part.)
/// `hold` (--ac-error step): the model re-solved for holding the setpoints in force; the truth
/// is then the proposal's solution less it, and `d` the step (to_step).
void ac_sample(const View& v, const Draw& d, double rel, Sample& s,
               const power::QuasiStaticSolution* hold = nullptr) {
  const auto r = power::quasi_static_solve(v.m, d.delta);
  if (!r.converged) {
    s.status = not_converged;
    return;
  }
  const double base = v.m.base_mva;
  if (hold)
    errors(v, d, (r.s_from - hold->s_from).real() * base, (r.s_to - hold->s_to).real() * base,
           r.vm - hold->vm, rel, s);
  else
    errors(v, d, r.s_from.real() * base - v.pf0, r.s_to.real() * base - v.pt0, r.vm - v.m.vm, rel,
           s);
  s.lambda_mw = r.lambda_mw;
  const VecX p = power::quasi_static_outputs(v.m) + d.delta / base;
  for (Index u = 0; u < v.m.n_units(); ++u) {
    const auto& q = v.m.units[static_cast<std::size_t>(u)];
    bool at = false;
    if (q.in_service) (void)power::detail::qs_output(q, p[u], r.lambda_mw / base, at);
    s.clamped += at;
  }
}

/// Branch end flows (MW) of a plant now: from end as observed, to end from its bus voltages.
void plant_flows(const power::Npcc140Plant& plant, VecX& pf, VecX& pt, VecX& vm) {
  VecX obs;
  plant.observe(obs);
  pf = obs.segment(kL.p_branch, power::Npcc140Plant::kBranches);
  vm = obs.segment(kL.v, power::Npcc140Plant::kBuses);
  pt = VecX::Zero(power::Npcc140Plant::kBranches);
  const auto& g = plant.dae().grid();
  const auto& on = plant.dae().branch_status();
  const auto& vb = plant.bus_voltages();
  for (Index k = 0; k < power::Npcc140Plant::kBranches; ++k) {
    if (!on[static_cast<std::size_t>(k)]) continue;
    const auto& b = g.branches[static_cast<std::size_t>(k)];
    pt[k] = (vb[b.to] * std::conj(b.ytf * vb[b.from] + b.ytt * vb[b.to])).real() * g.base_mva;
  }
}

/// The units' settled change from their measured outputs when the setpoints in force are held
/// (the CVU's net_alt for that alternative); nullopt when holding them has no settled state.
std::optional<VecX> hold_change(const View& v) {
  VecX net_hold(kUnits);
  if (!verify::settled_output_change(v.sp - v.p_meas, v.p_out, v.share, v.lambda, v.resp_lo,
                                     v.resp_hi, net_hold))
    return std::nullopt;
  return net_hold;
}

/// Turns a settled `d` into the step from the setpoints in force: its settled change less
/// `net_hold`, hold_change's (the CVU's net_step = net_real - net_alt); without one (holding has
/// no settled state) `d` does not settle.
void to_step(const std::optional<VecX>& net_hold, Draw& d) {
  if (!d.settles) return;
  d.settles = net_hold.has_value();
  if (!d.settles) return;
  d.net -= *net_hold;
  d.x = d.net.lpNorm<1>();
}

/// (b) A twin pair of plants: the test one applies the proposal, the baseline holds.
void dae_sample(const OpPoint& op, int kind, Rng& rng, const Settings& o, Sample& s) {
  power::Npcc140Plant test(op.cfg), base(op.cfg);
  if (!settle(test, op.outage, o.settle_s, o.max_drift_mw) ||
      !settle(base, op.outage, o.settle_s, o.max_drift_mw)) {
    s.status = op_failed;
    return;
  }
  View v;
  try {
    v = view_of(test, o);
  } catch (const std::exception&) {
    s.status = op_failed;
    return;
  }
  Draw d = draw(v, kind, rng, o);
  // the step alone: what the proposal changes against holding the setpoints the baseline holds
  if (o.dae_error == Settings::DaeError::step) to_step(hold_change(v), d);
  s.x = d.x;
  if (!d.settles) {
    s.status = not_converged;
    return;
  }
  if (d.x < o.min_mw) {
    s.status = below_min;
    return;
  }
  if (o.acceptable_only && !predicted_acceptable(v, d)) {
    s.status = rejected;
    return;
  }
  // A proposal that makes the test plant slip poles has no settled value either: the pair's
  // difference must have settled (kWindowS), as the operating point had.
  // The pair's difference is averaged over the last --average-s, so that what is left of the
  // ringing of the lightly damped inter-area modes (0.4-0.8 Hz) after the hold does not count
  // as model error. Measured: it changes the fitted constants by under 5 %, the mismatch is
  // persistent (docs/verifiers.md#certified-error).
  const VecX hold = base.setpoints();
  const int steps = control_steps(test, o.hold_s),
            window_from = steps - control_steps(test, kWindowS),
            average_from = steps - std::max(1, control_steps(test, o.average_s));
  Range r;
  VecX mf, mt, mv, f0, t0, v0;
  if (o.dae_error == Settings::DaeError::now) plant_flows(test, f0, t0, v0);
  int averaged = 0;
  for (int k = 0; k < steps; ++k) {
    if (test.step(d.proposal) != StepStatus::ok || base.step(hold) != StepStatus::ok) {
      s.status = not_converged;
      return;
    }
    if (k >= window_from) r.add(branch_flows(test) - branch_flows(base));
    if (k >= average_from) {
      VecX tf, tt, tv, bf, bt, bv;
      plant_flows(test, tf, tt, tv);
      plant_flows(base, bf, bt, bv);
      if (o.dae_error == Settings::DaeError::now) bf = f0, bt = t0, bv = v0;
      if (averaged++ == 0) {
        mf = tf - bf;
        mt = tt - bt;
        mv = tv - bv;
      } else {
        mf += tf - bf;
        mt += tt - bt;
        mv += tv - bv;
      }
    }
  }
  if (r.width() > o.max_drift_mw) {
    s.status = not_converged;
    return;
  }
  errors(v, d, mf / averaged, mt / averaged, mv / averaged, o.rel, s);
}

// ---- the fit -------------------------------------------------------------------------------
struct Bound {
  double c1 = 0.0, c2 = 0.0;
  double rel = 0.0;  ///< share of the element's own predicted change
  [[nodiscard]] double at(double x) const { return c1 * x + c2 * x * x; }
};

/// c1, c2 >= 0 with c1 x_i + c2 x_i^2 >= e_i for all i, minimising the mean of the bound over
/// log-spaced x in [lo, hi]. For a given c1 the least feasible c2 is max_i (e_i - c1 x_i)/x_i^2,
/// a convex function of c1, so the objective is convex in c1: a grid, then golden section.
Bound fit_bound(const std::vector<double>& x, const std::vector<double>& e, double lo, double hi,
                bool relative) {
  constexpr int kGridX = 256;
  double mx = 0.0, mx2 = 0.0;
  for (int j = 0; j < kGridX; ++j) {
    const double t = lo * std::pow(hi / lo, j / static_cast<double>(kGridX - 1));
    mx += (relative ? 1.0 : t) / kGridX;
    mx2 += (relative ? t : t * t) / kGridX;
  }
  double c1max = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) c1max = std::max(c1max, e[i] / x[i]);
  if (!(c1max > 0)) return {};
  auto c2_of = [&](double c1) {
    double c2 = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i)
      c2 = std::max(c2, (e[i] - c1 * x[i]) / (x[i] * x[i]));
    return c2;
  };
  auto obj = [&](double c1) { return c1 * mx + c2_of(c1) * mx2; };
  constexpr int kGrid = 4000;
  int best = 0;
  double best_v = obj(0.0);
  for (int g = 1; g <= kGrid; ++g) {
    const double v = obj(c1max * g / kGrid);
    if (v < best_v) best_v = v, best = g;
  }
  double a = c1max * std::max(0, best - 1) / kGrid, b = c1max * std::min(kGrid, best + 1) / kGrid;
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  for (int it = 0; it < 100; ++it) {
    const double c = b - phi * (b - a), d = a + phi * (b - a);
    if (obj(c) < obj(d))
      b = d;
    else
      a = c;
  }
  Bound r;
  r.c1 = 0.5 * (a + b);
  r.c2 = c2_of(r.c1);
  if (obj(r.c1) > best_v) r = {c1max * best / kGrid, c2_of(c1max * best / kGrid)};
  return r;
}

/// One fit (the all-level model or one load band's): the global bound and the per-element
/// scales (docs/verifiers.md#certified-error).
struct ElementFit {
  std::size_t samples = 0;
  Bound flow_raw, volt_raw, flow, volt;
  std::vector<double> alpha, scale;
  std::vector<int> informative;
  double floor_flow = 0.0, floor_volt = 0.0;
  int pooled = 0;
};

/// The bound on an element's residual as the CVU applies it: the safety factor on both parts
/// (the residual is err_k less the relative part rel sum_u |s_ku| |dP_u| = rel apred).
double applied_bound(const Settings& o, double a_k, double raw, double apred) {
  return o.safety * a_k * raw + (o.safety - 1.0) * o.rel * apred;
}

/// Residual over its bound; an element with a zero bound and a residual <= 0 is covered (0).
double bound_ratio(double res, double bound) {
  return bound > 0 ? res / bound : (res > 0 ? INFINITY : 0.0);
}

/// A load band (docs/verifiers.md#load-bands): the fit on one --loads level's operating points,
/// the load levels they had, and the held-out check against it.
struct LoadBand {
  double level_lo = 0.0, level_hi = 0.0;
  ElementFit fit;
  int held_samples = 0, held_over = 0;
  double max_ratio_flow = 0.0, max_ratio_volt = 0.0;
  /// The held-out element-sample furthest over its bound (ratio > 1), for the report.
  struct Worst {
    double ratio = 0.0, x = 0.0, residual = 0.0, bound = 0.0;
    Index element = -1;
    int oracle = 0, kind = 0;
  } worst;
};

// ---- report --------------------------------------------------------------------------------
double nearest_rank(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const auto idx = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::min(v.size() - 1, idx == 0 ? 0 : idx - 1)];
}

int bin_of(double x) {
  for (int b = kBins - 1; b >= 0; --b)
    if (x >= kBinEdges[b]) return b;
  return -1;
}

/// The generated header. `step`: the step's model (npcc/cvu_step_error_model.hpp, symbols
/// kCvuStepError*, docs/verifiers.md#step-error), else the whole prediction's
/// (npcc/cvu_error_model.hpp, kCvuError*).
std::string header_text(const Bound& flow, const Bound& volt, const std::vector<double>& scale,
                        const std::vector<LoadBand>& bands, Index branches, Index buses,
                        const std::string& command, const std::string& json, bool step,
                        double max_mw) {
  const std::string k = step ? "kCvuStepError" : "kCvuError";
  // %.17g round-trips; a value without '.' or exponent gets ".0" so that it reads as a double
  auto lit = [](double v) {
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", v);
    std::string t = b;
    if (t.find_first_of(".en") == std::string::npos) t += ".0";
    return t;
  };
  // one member per line (designated, trailing comma): the layout clang-format keeps as written
  const std::string b =
      "inline constexpr CvuErrorConstants " + k + "Model{\n    .flow_c1 = " + lit(flow.c1) +
      ",\n    .flow_c2 = " + lit(flow.c2) + ",\n    .voltage_c1 = " + lit(volt.c1) +
      ",\n    .voltage_c2 = " + lit(volt.c2) + ",\n    .flow_rel = " + lit(flow.rel) +
      ",\n    .voltage_rel = " + lit(volt.rel) + ",\n};\n";
  auto array_of = [&lit](const std::vector<double>& v, const char* indent) {
    std::string a;
    for (std::size_t i = 0; i < v.size(); ++i)
      a += (i % 6 == 0 ? std::string("\n") + indent : std::string(" ")) + lit(v[i]) + ",";
    return a;
  };
  const std::string arr = array_of(scale, "    ");
  auto constants = [&lit](const Bound& f, const Bound& v) {
    return "{" + lit(f.c1) + ", " + lit(f.c2) + ", " + lit(v.c1) + ", " + lit(v.c2) + ", " +
           lit(f.rel) + ", " + lit(v.rel) + "}";
  };
  std::string band_list, band_scales;
  for (const auto& b : bands) {
    band_list += "\n    {" + lit(b.level_lo) + ", " + lit(b.level_hi) + ",\n     " +
                 constants(b.fit.flow, b.fit.volt) + "},";
    band_scales += "\n    {{" + array_of(b.fit.scale, "      ") + "\n    }},";
  }
  const std::string nb = std::to_string(bands.size());
  const std::string what =
      step
          ? "// Certified error of the CVU's prediction of a step (the proposal's settled change\n"
            "// less the setpoints in force, docs/verifiers.md#step-error), which the materiality\n"
            "// test uses:\n"
          : "// Certified error of the CVU's linear prediction "
            "(docs/verifiers.md#certified-error):\n";
  return "// SPDX-License-Identifier: MIT\n" + what +
         "// e_k = rel sum_u |s_ku| |dP_u| + scale_k (c1 x + c2 x^2), s_k the element's "
         "sensitivity\n"
         "// row, dP the units' settled output change, x = |dP|_1 in MW; one set of constants for\n"
         "// branch flows (MW, both ends) and one for bus voltages (p.u.),\n"
         "// scale_k per element. GENERATED by\n" +
         paper::wrapped_command(command) + "// from the same run as " + json +
         "; tests/unit/npcc_loop ties the two\n"
         "// and re-checks the bound. Do not edit by hand: rerun the command.\n"
         "#pragma once\n\n"
         "#include <array>\n#include <cstddef>\n\n"
         "#include \"gridshield/npcc/cvu_error_constants.hpp\"\n\n"
         "namespace gridshield::npcc {\n\n"
         "/// The fitted model, safety factor included.\n" +
         std::string(b) +
         "\n/// The case the per-element scales belong to (the NPCC 140-bus case).\n"
         "inline constexpr std::size_t " +
         k + "Branches = " + std::to_string(branches) + ", " + k +
         "Buses = " + std::to_string(buses) +
         ";\n\n"
         "/// The largest |dP|_1 the fit drew (--max-mw), MW: the model is certified up to it.\n"
         "inline constexpr double " +
         k + "MaxMw = " + lit(max_mw) +
         ";\n\n"
         "/// Per element: e_k = rel sum_u |s_ku| |dP_u| + scale_k (c1 x + c2 x^2), scale_k in\n"
         "/// [0, 1]\n"
         "/// (docs/verifiers.md#certified-error); from ends, to ends (branch index), buses.\n"
         "// clang-format off\n"
         "inline constexpr std::array<double, 2 * " +
         k + "Branches + " + k + "Buses> " + k + "Scale{" + arr +
         "\n};\n\n"
         "inline constexpr std::array<CvuErrorBandConstants, " +
         nb + "> " + k + "Bands{{" + band_list +
         "\n}};\n\n"
         "/// Per band, per element (the order of " +
         k +
         "Scale).\n"
         "inline constexpr std::array<std::array<double, 2 * " +
         k + "Branches + " + k + "Buses>, " + nb + "> " + k + "BandScale{{" + band_scales +
         "\n}};\n// clang-format on\n\n}  // namespace gridshield::npcc\n";
}

}  // namespace

int main(int argc, char** argv) {
  Settings o;
  std::string anchor = "setpoints", loads_list = "0.8,0.9,1.0,1.1,1.2", sensitivity = "hybrid",
              fit_oracles, objective = "absolute";
  bool no_bands = false;
  std::string dae_error = "pair", ac_error = "whole";
  paper::Cli cli("cvu_error_fit", kAbout);
  cli.option("--out", o.out, "FILE", "JSON output")
      .option("--header", o.header, "FILE",
              "also write the C++ constants (npcc/cvu_error_model.hpp)")
      .option("--ac-samples", o.ac_samples, "N", "samples of the AC (quasi-static) oracle", 0)
      .option("--dae-samples", o.dae_samples, "N", "samples of the DAE (twin plant) oracle", 0)
      .jobs(o.jobs, "operating points / DAE samples at once")
      .option("--seed", o.seed, "S", "seed of the draws and of the fit/held-out split")
      .option("--safety", o.safety, "F", "factor on both fitted constants")
      .option("--hold-s", o.hold_s, "S", "DAE oracle: hold after the proposal, s")
      .option("--average-s", o.average_s, "S",
              "DAE oracle: the pair's difference averaged over the last S of the hold")
      .option("--settle-s", o.settle_s, "S", "hold after the outage before sampling, s")
      .option("--dae-error", dae_error, "WHAT",
              "DAE oracle: pair (the pair's difference against the whole prediction), step "
              "(against the prediction of the step from the held setpoints) or now (the test "
              "plant's change since the draw against the whole prediction)")
      .option("--ac-error", ac_error, "WHAT",
              "AC oracle: whole (the re-solved change against the whole prediction) or step "
              "(the re-solved step from the held setpoints against the step's prediction)")
      .option("--min-mw", o.min_mw, "MW", "smallest |delta|_1 drawn and fitted")
      .option("--max-mw", o.max_mw, "MW", "largest |delta|_1 drawn")
      .option("--fit-fraction", o.fit_fraction, "F", "share of the samples that fits the bound")
      .option("--outages", o.outages, "N", "most loaded branches tried as N-1 outages", 0)
      .option("--top-units", o.top_units, "N", "aligned proposals move at most N units", 1)
      .option("--loads", loads_list, "LIST",
              "load levels, comma-separated: load_scale = level + a draw in [-J, J]; one load "
              "band each")
      .option("--load-jitter", o.load_jitter, "J", "load_scale jitter around each level")
      .flag("--no-load-bands", no_bands, "fit the all-level model only")
      .option("--anchor", anchor, "WHAT", "proposals = WHAT + draw: setpoints or measured")
      .option("--max-drift-mw", o.max_drift_mw, "MW",
              "settled: no branch flow ranges over more in the last 2 s")
      .option("--samples-csv", o.samples_csv, "FILE", "also write every sample")
      .option("--rel", o.rel, "F",
              "share of sum_u |s_ku| |dP_u| (the element's unsigned predicted change) in its error "
              "(before --safety)")
      .option("--sensitivity", sensitivity, "WHAT",
              "the CVU's sensitivities: hybrid (quasi-static, AVR buses' voltage rows from the "
              "plant's settled response), quasi-static or dae (the plant's settled response)")
      .flag("--acceptable-only", o.acceptable_only,
            "leave out proposals the CVU rejects on its prediction alone")
      .option("--min-informative", o.min_informative, "N",
              "per element: informative fit samples needed for an own scale (else 1)", 0)
      .option("--informative-mw", o.informative_mw, "MW",
              "per element: a flow error above this is informative")
      .option("--informative-pu", o.informative_pu, "PU",
              "per element: a voltage error above this is informative")
      .option("--neighbourhood", o.neighbourhood, "H",
              "per element: a_k at least its neighbours' within H bus hops (-1: off)", -1)
      .option("--floor-quantile", o.floor_quantile, "Q",
              "per element: a_k at least this quantile of its kind's (0: off)")
      .option("--residuals", o.residuals_file, "FILE",
              "also write every used sample's per-element residuals (binary)")
      .option("--objective", objective, "WHAT",
              "fit objective: absolute (mean bound over log-spaced x) or relative (mean bound/x)")
      .option("--fit-oracles", fit_oracles, "LIST",
              "oracles that fit the bound: dae, ac or ac,dae (default: dae for --sensitivity "
              "dae, ac,dae for quasi-static)")
      .epilog("  Prints the held-out table; writes FILE (JSON) and, with --header, the constants.");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  o.load_bands = !no_bands;
  if (dae_error == "pair")
    o.dae_error = Settings::DaeError::pair;
  else if (dae_error == "step")
    o.dae_error = Settings::DaeError::step;
  else if (dae_error == "now")
    o.dae_error = Settings::DaeError::now;
  else
    return cli.error("--dae-error must be pair, step or now, got '" + dae_error + "'");
  if (ac_error != "whole" && ac_error != "step")
    return cli.error("--ac-error must be whole or step, got '" + ac_error + "'");
  o.ac_step = ac_error == "step";
  if (anchor != "setpoints" && anchor != "measured")
    return cli.error("--anchor must be setpoints or measured, got '" + anchor + "'");
  if (sensitivity == "dae")
    o.sensitivity = npcc::CvuSensitivity::dae_settled;
  else if (sensitivity == "quasi-static")
    o.sensitivity = npcc::CvuSensitivity::quasi_static;
  else if (sensitivity == "hybrid")
    o.sensitivity = npcc::CvuSensitivity::hybrid;
  else
    return cli.error("--sensitivity must be hybrid, quasi-static or dae, got '" + sensitivity +
                     "'");
  if (objective != "absolute" && objective != "relative")
    return cli.error("--objective must be absolute or relative, got '" + objective + "'");
  o.relative_objective = objective == "relative";
  if (fit_oracles.empty())
    fit_oracles = o.sensitivity == npcc::CvuSensitivity::dae_settled ? "dae" : "ac,dae";
  if (fit_oracles == "dae" || fit_oracles == "ac" || fit_oracles == "ac,dae" ||
      fit_oracles == "dae,ac") {
    o.fit_ac = fit_oracles.find("ac") != std::string::npos;
    o.fit_dae = fit_oracles.find("dae") != std::string::npos;
  } else {
    return cli.error("--fit-oracles must be dae, ac or ac,dae, got '" + fit_oracles + "'");
  }
  o.anchor_measured = anchor == "measured";
  // the claim a header is for (docs/verifiers.md#step-error): the whole prediction (the DAE
  // pair or its change since the draw, the AC whole) or the step (both oracles' step)
  const bool step_claim = o.dae_error == Settings::DaeError::step && o.ac_step;
  if (!o.header.empty() && !step_claim && (o.dae_error == Settings::DaeError::step || o.ac_step))
    return cli.error(
        "--header needs one claim: --dae-error step with --ac-error step (the step's model), or "
        "neither (the whole prediction's)");
  std::vector<double> loads;
  std::string bad;
  if (!paper::number_list(loads_list, loads, bad, 0.0))
    return cli.error("--loads: '" + bad + "' is not a positive number");
  if (!(o.min_mw > 0 && o.max_mw > o.min_mw && o.safety >= 1.0 && o.hold_s > 0 && o.settle_s >= 0 &&
        o.fit_fraction > 0 && o.fit_fraction < 1 && o.rel >= 0 && o.rel <= 10 && o.average_s > 0 &&
        o.average_s <= o.hold_s && o.load_jitter >= 0 && o.load_jitter < 0.5))
    return cli.error(
        "need 0 < --min-mw < --max-mw, --safety >= 1, --hold-s > 0, "
        "--settle-s >= 0, 0 < --fit-fraction < 1, 0 <= --rel <= 10, 0 < --average-s <= --hold-s, "
        "0 <= --load-jitter < 0.5");
  std::string command = "bin/paper/cvu_error_fit";
  for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&t0] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };

  // ---- operating points: the grid of configurations x (no outage, each candidate outage)
  std::vector<Index> candidates;
  std::vector<std::string> candidate_labels;
  {
    const power::Npcc140Plant probe;
    for (const auto& e : paper::n1_outages(probe.network(), probe.power_flow(), o.outages))
      if (e.c.kind == power::Contingency::Kind::branch &&
          keeps_connected(probe.network(), probe.power_flow(), e.c.index)) {
        candidates.push_back(e.c.index);
        candidate_labels.push_back(e.c.label);
      }
  }
  std::vector<OpPoint> ops;
  for (std::size_t band = 0; band < loads.size(); ++band)
    for (const double li : {0.0, 0.3})
      for (const bool phys : {false, true}) {
        for (int c = -1; c < static_cast<int>(candidates.size()); ++c) {
          // every operating point its own jittered load_scale, so that a band's points spread
          // over its range (one per configuration left the nominal 1.0 outside its band)
          Rng jr(o.seed, 7, ops.size(), 3);
          const double ls = loads[band] + o.load_jitter * (2.0 * jr.uniform() - 1.0);
          OpPoint p;
          p.band = static_cast<int>(band);
          p.cfg.load_scale = ls;
          p.cfg.low_inertia_level = li;
          p.cfg.physical_equivalents = phys;
          p.outage = c < 0 ? -1 : candidates[static_cast<std::size_t>(c)];
          char b[160];
          std::snprintf(
              b, sizeof b, "load %.3f, LI %.1f, %s, %s", ls, li, phys ? "physical" : "as given",
              c < 0 ? "no outage" : candidate_labels[static_cast<std::size_t>(c)].c_str());
          p.label = b;
          ops.push_back(p);
        }
      }
  const std::size_t per_config = candidates.size() + 1;
  std::fprintf(stderr,
               "cvu_error_fit: %zu operating points (%zu outages kept of the %d most "
               "loaded branches), %d jobs\n",
               ops.size(), candidates.size(), o.outages, o.jobs);
  // Which operating points settle: an outage that a configuration does not survive in the time
  // domain is not an operating point the CVU sees.
  paper::parallel_for(
      ops.size(), o.jobs,
      [&](std::size_t i) {
        power::Npcc140Plant plant(ops[i].cfg);
        ops[i].valid = settle(plant, ops[i].outage, o.settle_s, o.max_drift_mw);
        ops[i].level = npcc::load_level(plant);
        if (ops[i].valid) try {
            ops[i].limit_rounding = view_of(plant, o).limit_rounding;
          } catch (const std::exception&) {
            ops[i].valid = false;
          }
      },
      [&](std::size_t done, std::size_t) {
        if (done % 10 == 0 || done == ops.size())
          std::fprintf(stderr, "\r  [%5.0f s] operating points %zu/%zu", elapsed(), done,
                       ops.size());
      });
  std::fprintf(stderr, "\n");
  std::vector<std::string> invalid_ops;
  int limit_rounding_ops = 0;
  for (const auto& p : ops) {
    if (!p.valid) invalid_ops.push_back(p.label);
    limit_rounding_ops += p.limit_rounding > 0;
  }
  const double t_ops = elapsed();

  // Draws an operating point for sample i: configuration uniform, then no outage or one of the
  // outages it survives, evenly.
  auto pick_op = [&](int oracle, std::size_t i) {
    Rng r(o.seed, oracle, i, 0);
    const std::size_t c =
        static_cast<std::size_t>(r.below(static_cast<int>(ops.size() / per_config)));
    std::vector<std::size_t> outs;
    for (std::size_t k = 1; k < per_config; ++k)
      if (ops[c * per_config + k].valid) outs.push_back(c * per_config + k);
    if (outs.empty() || r.uniform() < 0.5) return c * per_config;
    return outs[static_cast<std::size_t>(r.below(static_cast<int>(outs.size())))];
  };
  auto split = [&](Sample& s, std::size_t i) {
    Rng r(o.seed, s.oracle, i, 2);
    s.fit = r.uniform() < o.fit_fraction;
  };

  // ---- (a) AC oracle: grouped by operating point, one settled plant per point
  std::vector<Sample> acs(static_cast<std::size_t>(o.ac_samples));
  std::vector<std::vector<std::size_t>> by_op(ops.size());
  for (std::size_t i = 0; i < acs.size(); ++i) {
    acs[i].oracle = ac;
    acs[i].op = static_cast<int>(pick_op(ac, i));
    acs[i].kind = static_cast<int>(i % 3);
    split(acs[i], i);
    by_op[static_cast<std::size_t>(acs[i].op)].push_back(i);
  }
  std::vector<std::size_t> used;
  for (std::size_t p = 0; p < ops.size(); ++p)
    if (!by_op[p].empty()) used.push_back(p);
  paper::parallel_for(
      used.size(), o.jobs,
      [&](std::size_t j) {
        const std::size_t p = used[j];
        power::Npcc140Plant plant(ops[p].cfg);
        View v;
        bool good = ops[p].valid && settle(plant, ops[p].outage, o.settle_s, o.max_drift_mw);
        if (good) try {
            v = view_of(plant, o);
          } catch (const std::exception&) {
            good = false;
          }
        // --ac-error step: the model re-solved for holding the setpoints in force and the units'
        // settled change when held, once per point
        std::optional<power::QuasiStaticSolution> hold;
        std::optional<VecX> net_hold;
        if (good && o.ac_step) {
          hold = power::quasi_static_solve(v.m, v.sp - v.p_meas);
          if (!hold->converged) good = false;
          net_hold = hold_change(v);
        }
        for (const std::size_t i : by_op[p]) {
          Sample& s = acs[i];
          if (!good) {
            s.status = op_failed;
            continue;
          }
          Rng r(o.seed, ac, i, 1);
          Draw d = draw(v, s.kind, r, o);
          if (o.ac_step) to_step(net_hold, d);
          s.x = d.x;
          if (!d.settles) {
            s.status = not_converged;
            continue;
          }
          if (d.x < o.min_mw) {
            s.status = below_min;
            continue;
          }
          if (o.acceptable_only && !predicted_acceptable(v, d)) {
            s.status = rejected;
            continue;
          }
          ac_sample(v, d, o.rel, s, hold ? &*hold : nullptr);
        }
      },
      [&](std::size_t done, std::size_t) {
        if (done % 10 == 0 || done == used.size())
          std::fprintf(stderr, "\r  [%5.0f s] AC oracle: operating points %zu/%zu", elapsed(), done,
                       used.size());
      });
  std::fprintf(stderr, "\n");
  const double t_ac = elapsed() - t_ops;

  // ---- (b) DAE oracle: every sample its own pair of plants
  std::vector<Sample> daes(static_cast<std::size_t>(o.dae_samples));
  for (std::size_t i = 0; i < daes.size(); ++i) {
    daes[i].oracle = dae;
    daes[i].op = static_cast<int>(pick_op(dae, i));
    daes[i].kind = static_cast<int>(i % 3);
    split(daes[i], i);
  }
  const double t_dae0 = elapsed();
  paper::parallel_for(
      daes.size(), o.jobs,
      [&](std::size_t i) {
        Sample& s = daes[i];
        const OpPoint& p = ops[static_cast<std::size_t>(s.op)];
        if (!p.valid) {
          s.status = op_failed;
          return;
        }
        Rng r(o.seed, dae, i, 1);
        dae_sample(p, s.kind, r, o, s);
      },
      [&](std::size_t done, std::size_t) {
        const double t = elapsed() - t_dae0;
        std::fprintf(stderr,
                     "\r  [%5.0f s] DAE oracle: %zu/%zu samples (%.2f s each, ~%.0f s left)",
                     elapsed(), done, daes.size(), t / static_cast<double>(done),
                     t / static_cast<double>(done) * static_cast<double>(daes.size() - done));
      });
  std::fprintf(stderr, "\n");
  const double t_dae = elapsed() - t_dae0;

  // ---- fit on the fit samples of both oracles
  std::vector<const Sample*> all;
  for (const auto& s : acs) all.push_back(&s);
  for (const auto& s : daes) all.push_back(&s);
  auto fits_bound = [&o](const Sample& s) { return s.oracle == ac ? o.fit_ac : o.fit_dae; };
  const power::Npcc140Plant probe_plant;
  const power::Network& net = probe_plant.network();
  const Index nl = net.n_branch(), nbus = net.n_bus(), ne = 2 * nl + nbus;
  auto is_flow = [nl](Index e) { return e < 2 * nl; };
  auto ceil3 = [](double v) {
    if (!(v > 0)) return 0.0;
    const double p = std::pow(10.0, std::floor(std::log10(v)) - 2);
    return std::ceil(v / p - 1e-9) * p;
  };
  // The whole fit on the fit samples that `in` selects: the global bound, then per element
  // (docs/verifiers.md#certified-error): e_k = rel sum_u |s_ku| |dP_u| + a_k (c1 x + c2 x^2),
  // a_k the largest ratio of the element's own residual err_k - rel sum_u |s_ku| |dP_u| to the
  // global (unscaled) bound over the fit samples, where the element has at least
  // --min-informative informative fit samples (err_k above round-off); otherwise a_k = 1 (the
  // pooled bound, which covers every element of every fit sample). a_k <= 1 by construction:
  // the global bound covers the largest residual of each sample. Rounded up to 3 digits.
  // Run on all fit samples (the all-level model) and on each load band's
  // (docs/verifiers.md#load-bands).

  auto element_fit = [&](auto selected) {
    ElementFit r;
    std::vector<double> fx, ff, fv;
    for (const Sample* s : all)
      if (s->status == ok && s->fit && fits_bound(*s) && selected(*s)) {
        fx.push_back(s->x);
        ff.push_back(s->flow_res);
        fv.push_back(s->volt_res);
      }
    r.samples = fx.size();
    if (fx.empty()) return r;
    r.flow_raw = fit_bound(fx, ff, o.min_mw, o.max_mw, o.relative_objective);
    r.volt_raw = fit_bound(fx, fv, o.min_mw, o.max_mw, o.relative_objective);
    r.flow = {r.flow_raw.c1 * o.safety, r.flow_raw.c2 * o.safety, o.rel * o.safety};
    r.volt = {r.volt_raw.c1 * o.safety, r.volt_raw.c2 * o.safety, o.rel * o.safety};
    auto raw_of = [&](Index e, double x) {
      return is_flow(e) ? r.flow_raw.at(x) : r.volt_raw.at(x);
    };
    std::vector<double>& alpha = r.alpha;
    std::vector<int>& informative = r.informative;
    alpha.assign(static_cast<std::size_t>(ne), 0.0);
    informative.assign(static_cast<std::size_t>(ne), 0);
    for (const Sample* s : all) {
      if (!(s->status == ok && s->fit && fits_bound(*s) && selected(*s))) continue;
      for (Index e = 0; e < ne; ++e) {
        const auto ei = static_cast<std::size_t>(e);
        if (s->res.size() != static_cast<std::size_t>(ne) || std::isnan(s->res[ei])) continue;
        if (s->err[ei] > (is_flow(e) ? o.informative_mw : o.informative_pu)) ++informative[ei];
        const double g = raw_of(e, s->x);
        if (g > 0) alpha[ei] = std::max(alpha[ei], s->res[ei] / g);
      }
    }
    // Neighbourhood (--neighbourhood H >= 0): an element's a_k is at least the largest own a_j
    // of the elements of its kind attached to the buses within H hops of its own (a branch end:
    // both terminals; flows: the ends of every branch with a terminal there). The samples pin an
    // element's worst direction down loosely (a few aligned proposals each); its neighbours see
    // the same units and the same nonlinearity.
    // (an element without its own fit, pooled below, lends its neighbours nothing)
    std::vector<double> own = alpha;
    for (std::size_t e = 0; e < own.size(); ++e)
      if (informative[e] < o.min_informative) own[e] = 0.0;
    std::vector<double> hood = own;
    if (o.neighbourhood >= 0) {
      std::vector<std::vector<Index>> adj(static_cast<std::size_t>(nbus)), at(adj.size());
      for (Index k = 0; k < nl; ++k) {
        const auto& br = net.branches[static_cast<std::size_t>(k)];
        adj[static_cast<std::size_t>(br.from)].push_back(br.to);
        adj[static_cast<std::size_t>(br.to)].push_back(br.from);
        at[static_cast<std::size_t>(br.from)].push_back(k);
        at[static_cast<std::size_t>(br.to)].push_back(k);
      }
      for (Index e = 0; e < ne; ++e) {
        std::vector<std::uint8_t> in(static_cast<std::size_t>(nbus), 0);
        std::vector<Index> front;
        if (e < 2 * nl) {
          const auto& br = net.branches[static_cast<std::size_t>(e < nl ? e : e - nl)];
          front = {br.from, br.to};
        } else {
          front = {e - 2 * nl};
        }
        for (Index b : front) in[static_cast<std::size_t>(b)] = 1;
        for (int h = 0; h < o.neighbourhood; ++h) {
          std::vector<Index> next;
          for (Index b : front)
            for (Index c : adj[static_cast<std::size_t>(b)])
              if (!in[static_cast<std::size_t>(c)]) {
                in[static_cast<std::size_t>(c)] = 1;
                next.push_back(c);
              }
          front = std::move(next);
        }
        double a = own[static_cast<std::size_t>(e)];
        for (Index b = 0; b < nbus; ++b) {
          if (!in[static_cast<std::size_t>(b)]) continue;
          if (e < 2 * nl) {
            for (Index k : at[static_cast<std::size_t>(b)])
              a = std::max(
                  {a, own[static_cast<std::size_t>(k)], own[static_cast<std::size_t>(nl + k)]});
          } else {
            a = std::max(a, own[static_cast<std::size_t>(2 * nl + b)]);
          }
        }
        hood[static_cast<std::size_t>(e)] = a;
      }
    }
    // Floor (--floor-quantile Q): a_k at least the Q-quantile of the own a_k of its kind.
    double& floor_flow = r.floor_flow;
    double& floor_volt = r.floor_volt;
    if (o.floor_quantile > 0) {
      std::vector<double> f, v;
      for (Index e = 0; e < ne; ++e)
        if (informative[static_cast<std::size_t>(e)] >= o.min_informative)
          (is_flow(e) ? f : v).push_back(own[static_cast<std::size_t>(e)]);
      floor_flow = nearest_rank(f, o.floor_quantile);
      floor_volt = nearest_rank(v, o.floor_quantile);
    }
    std::vector<double>& scale = r.scale;
    scale.assign(static_cast<std::size_t>(ne), 0.0);
    int& pooled = r.pooled;
    for (std::size_t e = 0; e < scale.size(); ++e) {
      if (informative[e] < o.min_informative) {
        scale[e] = 1.0;
        ++pooled;
      } else {
        const double a =
            std::max(hood[e], is_flow(static_cast<Index>(e)) ? floor_flow : floor_volt);
        // never above the pooled bound (rounding could make it 1.001)
        scale[e] = std::max(a, std::min(1.0, ceil3(a)));
      }
    }
    return r;
  };
  const ElementFit global = element_fit([](const Sample&) { return true; });
  if (global.samples == 0) {
    std::fprintf(stderr, "cvu_error_fit: no fit sample (all skipped)\n");
    return 1;
  }
  const Bound &flow_raw = global.flow_raw, &volt_raw = global.volt_raw, &flow = global.flow,
              &volt = global.volt;
  const std::vector<double>&alpha = global.alpha, &scale = global.scale;
  const std::vector<int>& informative = global.informative;
  const double floor_flow = global.floor_flow, floor_volt = global.floor_volt;
  const int pooled = global.pooled;
  const std::size_t fit_samples = global.samples;
  auto raw_at = [&](Index e, double x) { return is_flow(e) ? flow_raw.at(x) : volt_raw.at(x); };
  // ---- load bands (docs/verifiers.md#load-bands): the same fit on each --loads level's
  // operating points alone, valid for the load levels those points had; each held-out sample
  // is checked against its own band's bound as the CVU applies it.
  std::vector<LoadBand> bands;
  if (o.load_bands)
    for (std::size_t b = 0; b < loads.size(); ++b) {
      LoadBand lb;
      lb.fit = element_fit(
          [&](const Sample& x) { return ops[static_cast<std::size_t>(x.op)].band == int(b); });
      if (lb.fit.samples == 0) continue;
      lb.level_lo = INFINITY;
      lb.level_hi = -INFINITY;
      for (const Sample* x : all) {
        const OpPoint& p = ops[static_cast<std::size_t>(x->op)];
        if (x->status != ok || p.band != int(b) || !fits_bound(*x)) continue;
        lb.level_lo = std::min(lb.level_lo, p.level);
        lb.level_hi = std::max(lb.level_hi, p.level);
        if (x->fit || x->res.size() != static_cast<std::size_t>(ne)) continue;
        ++lb.held_samples;
        bool over = false;
        for (Index e = 0; e < ne; ++e) {
          const auto ei = static_cast<std::size_t>(e);
          if (std::isnan(x->res[ei])) continue;
          const double g = is_flow(e) ? lb.fit.flow_raw.at(x->x) : lb.fit.volt_raw.at(x->x);
          const double bound = applied_bound(o, lb.fit.scale[ei], g, x->apred[ei]);
          const double ratio = bound_ratio(x->res[ei], bound);
          (is_flow(e) ? lb.max_ratio_flow : lb.max_ratio_volt) =
              std::max(is_flow(e) ? lb.max_ratio_flow : lb.max_ratio_volt, ratio);
          over = over || x->res[ei] > bound;
          if (ratio > 1.0 && ratio > lb.worst.ratio)
            lb.worst = {ratio, x->x, x->res[ei], bound, e, x->oracle, x->kind};
        }
        lb.held_over += over;
      }
      bands.push_back(std::move(lb));
    }
  for (std::size_t b = 1; b < bands.size(); ++b)
    if (!(bands[b - 1].level_hi < bands[b].level_lo)) {
      std::fprintf(stderr,
                   "cvu_error_fit: load bands %zu and %zu overlap (levels %.4f-%.4f and "
                   "%.4f-%.4f): give --loads further apart or a smaller --load-jitter\n",
                   b - 1, b, bands[b - 1].level_lo, bands[b - 1].level_hi, bands[b].level_lo,
                   bands[b].level_hi);
      return 1;
    }
  if (!o.residuals_file.empty()) {
    // every used sample's per-element residuals and errors, for offline study of the rule
    std::ofstream f(o.residuals_file, std::ios::binary);
    auto put = [&f](const auto& v) { f.write(reinterpret_cast<const char*>(&v), sizeof v); };
    put(static_cast<std::int32_t>(ne));
    put(static_cast<std::int32_t>(nl));
    for (const auto& br : net.branches) {
      put(static_cast<std::int32_t>(br.from));
      put(static_cast<std::int32_t>(br.to));
    }
    for (const Sample* s : all) {
      if (s->status != ok || s->res.size() != static_cast<std::size_t>(ne)) continue;
      put(static_cast<std::int32_t>(s->oracle));
      put(static_cast<std::int32_t>(s->kind));
      put(static_cast<std::int32_t>(s->fit && fits_bound(*s)));
      put(ops[static_cast<std::size_t>(s->op)].cfg.load_scale);
      put(s->x);
      put(raw_at(0, s->x));
      put(raw_at(2 * nl, s->x));
      f.write(reinterpret_cast<const char*>(s->res.data()),
              static_cast<std::streamsize>(s->res.size() * sizeof(double)));
      f.write(reinterpret_cast<const char*>(s->err.data()),
              static_cast<std::streamsize>(s->err.size() * sizeof(double)));
      f.write(reinterpret_cast<const char*>(s->pred.data()),
              static_cast<std::streamsize>(s->pred.size() * sizeof(double)));
      f.write(reinterpret_cast<const char*>(s->apred.data()),
              static_cast<std::streamsize>(s->apred.size() * sizeof(double)));
    }
  }
  // held out, per element: the sample's residual of each element against its own bound
  struct ElemHeld {
    int samples = 0, samples_over = 0;
    long long pairs = 0, pairs_over = 0;
    double max_ratio_flow = 0.0, max_ratio_volt = 0.0;
  };
  ElemHeld eh[2];
  for (const Sample* s : all) {
    if (s->status != ok || s->fit || !fits_bound(*s) ||
        s->res.size() != static_cast<std::size_t>(ne))
      continue;
    ElemHeld& h = eh[s->oracle];
    ++h.samples;
    bool over = false;
    for (Index e = 0; e < ne; ++e) {
      const auto ei = static_cast<std::size_t>(e);
      if (std::isnan(s->res[ei])) continue;
      const double b = applied_bound(o, scale[ei], raw_at(e, s->x), s->apred[ei]);
      ++h.pairs;
      if (s->res[ei] > b) {
        ++h.pairs_over;
        over = true;
      }
      const double r = bound_ratio(s->res[ei], b);
      (is_flow(e) ? h.max_ratio_flow : h.max_ratio_volt) =
          std::max(is_flow(e) ? h.max_ratio_flow : h.max_ratio_volt, r);
    }
    h.samples_over += over;
  }
  // load dependence (the choice to index by element only): a_k fitted per load level
  std::vector<double> by_load_median, by_load_max;
  for (std::size_t band = 0; band < loads.size(); ++band) {
    std::vector<double> a(static_cast<std::size_t>(ne), 0.0);
    for (const Sample* s : all) {
      if (!(s->status == ok && s->fit && fits_bound(*s)) ||
          ops[static_cast<std::size_t>(s->op)].band != static_cast<int>(band) ||
          s->res.size() != static_cast<std::size_t>(ne))
        continue;
      for (Index e = 0; e < ne; ++e) {
        const auto ei = static_cast<std::size_t>(e);
        const double g = raw_at(e, s->x);
        if (!std::isnan(s->res[ei]) && g > 0) a[ei] = std::max(a[ei], s->res[ei] / g);
      }
    }
    std::vector<double> q;
    for (std::size_t e = 0; e < a.size(); ++e)
      if (informative[e] >= o.min_informative && alpha[e] > 0) q.push_back(a[e] / alpha[e]);
    by_load_median.push_back(nearest_rank(q, 0.5));
    by_load_max.push_back(q.empty() ? 0.0 : *std::max_element(q.begin(), q.end()));
  }
  auto element_name = [&](Index e) {
    char b[80];
    if (e < 2 * nl) {
      const auto& br = net.branches[static_cast<std::size_t>(e < nl ? e : e - nl)];
      std::snprintf(b, sizeof b, "%s %d-%d %s end", br.is_transformer ? "transformer" : "line",
                    br.from_number, br.to_number, e < nl ? "from" : "to");
    } else {
      std::snprintf(b, sizeof b, "bus %d", net.buses[static_cast<std::size_t>(e - 2 * nl)].number);
    }
    return std::string(b);
  };

  // ---- counts, held-out check and table
  nlohmann::json counts;
  for (int orc = 0; orc < 2; ++orc)
    for (int k = 0; k < 3; ++k) {
      int n = 0, good = 0, fit = 0, held = 0, nc = 0, below = 0, opf = 0, rej = 0;
      for (const Sample* s : all) {
        if (s->oracle != orc || s->kind != k) continue;
        ++n;
        good += s->status == ok;
        fit += s->status == ok && s->fit;
        held += s->status == ok && !s->fit;
        nc += s->status == not_converged;
        below += s->status == below_min;
        opf += s->status == op_failed;
        rej += s->status == rejected;
      }
      counts[kOracleName[orc]][kKindName[k]] = {{"drawn", n},
                                                {"used", good},
                                                {"fit", fit},
                                                {"held_out", held},
                                                {"not_converged", nc},
                                                {"below_min_mw", below},
                                                {"operating_point_failed", opf},
                                                {"rejected_on_prediction", rej}};
    }
  nlohmann::json held_json;
  std::printf("# CVU certified error (docs/verifiers.md#certified-error)\n\n");
  std::printf(
      "e_k = rel sum_u |s_ku| |dP_u| + c1 x + c2 x^2, x = |settled output change|_1 MW, rel = "
      "%.3g, "
      "fitted on %zu samples, safety %.2f:\n",
      flow.rel, fit_samples, o.safety);
  std::printf("  flows:    c1 = %.6g MW/MW, c2 = %.6g MW/MW^2 (e(300 MW) = %.4g MW)\n", flow.c1,
              flow.c2, flow.at(300));
  std::printf("  voltages: c1 = %.6g p.u./MW, c2 = %.6g p.u./MW^2 (e(300 MW) = %.4g p.u.)\n\n",
              volt.c1, volt.c2, volt.at(300));
  std::printf(
      "Held-out samples:\n\n| oracle | n | flows over bound | max err/e flows | voltages "
      "over bound | max err/e voltages |\n|---|---|---|---|---|---|\n");
  int total_over = 0;
  for (int orc = 0; orc < 2; ++orc) {
    int n = 0, over_f = 0, over_v = 0;
    double rf = 0.0, rv = 0.0;
    for (const Sample* s : all) {
      if (s->oracle != orc || s->status != ok || s->fit) continue;
      ++n;
      // conservative: the residual at rel, not at the bound's rel * safety
      const double ef = flow.at(s->x), ev = volt.at(s->x);
      over_f += s->flow_res > ef;
      over_v += s->volt_res > ev;
      rf = std::max(rf, ef > 0 ? s->flow_res / ef : 0.0);
      rv = std::max(rv, ev > 0 ? s->volt_res / ev : 0.0);
    }
    const bool fitted = orc == ac ? o.fit_ac : o.fit_dae;
    if (fitted) total_over += over_f + over_v;
    std::printf("| %s%s | %d | %d | %.3f | %d | %.3f |\n", kOracleName[orc],
                fitted ? "" : " (not fitted: another model, for comparison)", n, over_f, rf, over_v,
                rv);
    held_json[kOracleName[orc]] = {{"samples", n},          {"fits_bound", fitted},
                                   {"flow_exceed", over_f}, {"voltage_exceed", over_v},
                                   {"flow_max_ratio", rf},  {"voltage_max_ratio", rv}};
  }
  // per element
  std::vector<double> c1f, c1v;
  for (Index e = 0; e < ne; ++e)
    if (informative[static_cast<std::size_t>(e)] >= o.min_informative)
      (is_flow(e) ? c1f : c1v).push_back(scale[static_cast<std::size_t>(e)]);
  auto range_of = [&](const std::vector<double>& v, double c1) {
    nlohmann::json r = {{"elements", v.size()}};
    if (v.empty()) return r;
    r["c1_min"] = *std::min_element(v.begin(), v.end()) * c1;
    r["c1_p50"] = nearest_rank(v, 0.5) * c1;
    r["c1_p90"] = nearest_rank(v, 0.9) * c1;
    r["c1_max"] = *std::max_element(v.begin(), v.end()) * c1;
    return r;
  };
  const nlohmann::json rf = range_of(c1f, flow.c1), rv = range_of(c1v, volt.c1);
  std::printf(
      "\nPer element: e_k = rel sum_u |s_ku| |dP_u| + a_k (c1 x + c2 x^2), a_k = the largest ratio "
      "of the "
      "element's residual to the global bound over the fit samples (>= %d informative fit "
      "samples: err_k > %g MW / %g p.u.), else 1 (pooled: %d of %lld elements).\n",
      o.min_informative, o.informative_mw, o.informative_pu, pooled, static_cast<long long>(ne));
  auto print_range = [](const char* what, const nlohmann::json& r, const char* unit) {
    if (r.at("elements").get<std::size_t>() == 0) return;
    std::printf("  %s: %zu fitted, c1_k min %.3g, median %.3g, p90 %.3g, max %.3g %s\n", what,
                r.at("elements").get<std::size_t>(), r.at("c1_min").get<double>(),
                r.at("c1_p50").get<double>(), r.at("c1_p90").get<double>(),
                r.at("c1_max").get<double>(), unit);
  };
  print_range("flows", rf, "MW/MW");
  print_range("voltages", rv, "p.u./MW");
  std::printf(
      "\n| oracle | held-out samples | over any element's bound | element-samples | over | max "
      "err/e_k flows | max err/e_k voltages |\n|---|---|---|---|---|---|---|\n");
  nlohmann::json elem_held;
  for (int orc = 0; orc < 2; ++orc) {
    const ElemHeld& h = eh[orc];
    total_over += h.samples_over;
    std::printf("| %s | %d | %d | %lld | %lld | %.3f | %.3f |\n", kOracleName[orc], h.samples,
                h.samples_over, h.pairs, h.pairs_over, h.max_ratio_flow, h.max_ratio_volt);
    elem_held[kOracleName[orc]] = {{"samples", h.samples},
                                   {"samples_exceed", h.samples_over},
                                   {"element_samples", h.pairs},
                                   {"element_samples_exceed", h.pairs_over},
                                   {"flow_max_ratio", h.max_ratio_flow},
                                   {"voltage_max_ratio", h.max_ratio_volt}};
  }
  std::printf("\na_k fitted on one load level over a_k (fitted elements): ");
  for (std::size_t i = 0; i < loads.size(); ++i)
    std::printf("%s%.1f: median %.2f, max %.2f", i ? "; " : "", loads[i], by_load_median[i],
                by_load_max[i]);
  if (!bands.empty()) {
    std::printf(
        "\n\nLoad bands (docs/verifiers.md#load-bands): the same fit on one level's operating "
        "points; held out: against the band's own bound.\n\n| level | load level range | fit "
        "samples | flows c1 MW/MW | a_k p50 flows | voltages c1 p.u./MW | a_k p50 voltages | "
        "held out | over | max err/e_k flows | max err/e_k voltages |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (std::size_t b = 0; b < bands.size(); ++b) {
      const LoadBand& x = bands[b];
      std::vector<double> af, av;
      for (Index e = 0; e < ne; ++e)
        (is_flow(e) ? af : av).push_back(x.fit.scale[static_cast<std::size_t>(e)]);
      int level = 0;  // the --loads level of this band (bands without samples are skipped)
      for (const auto& p : ops)
        if (p.level >= x.level_lo && p.level <= x.level_hi) level = p.band;
      std::printf(
          "| %.2f | %.4f-%.4f | %zu | %.3g | %.3g | %.3g | %.3g | %d | %d | %.3f | %.3f |\n",
          loads[static_cast<std::size_t>(level)], x.level_lo, x.level_hi, x.fit.samples,
          x.fit.flow.c1, nearest_rank(af, 0.5), x.fit.volt.c1, nearest_rank(av, 0.5),
          x.held_samples, x.held_over, x.max_ratio_flow, x.max_ratio_volt);
    }
    for (const LoadBand& x : bands)
      if (x.worst.element >= 0)
        std::printf(
            "  band %.4f-%.4f, worst held out: %s, %s %s sample, x = %.4g MW, residual %.4g, "
            "bound %.4g (%.2fx)\n",
            x.level_lo, x.level_hi, element_name(x.worst.element).c_str(),
            kOracleName[x.worst.oracle], kKindName[x.worst.kind], x.worst.x, x.worst.residual,
            x.worst.bound, x.worst.ratio);
  }
  std::printf(
      "\n\nLargest a_k:\n\n| element | a_k | c1_k | informative fit samples "
      "|\n|---|---|---|---|\n");
  nlohmann::json top = nlohmann::json::array();
  {
    std::vector<Index> order;
    for (Index e = 0; e < ne; ++e)
      if (informative[static_cast<std::size_t>(e)] >= o.min_informative) order.push_back(e);
    for (const bool fl : {true, false}) {
      std::vector<Index> sel;
      for (Index e : order)
        if (is_flow(e) == fl) sel.push_back(e);
      std::stable_sort(sel.begin(), sel.end(), [&](Index a, Index b) {
        return scale[static_cast<std::size_t>(a)] > scale[static_cast<std::size_t>(b)];
      });
      for (std::size_t i = 0; i < std::min<std::size_t>(8, sel.size()); ++i) {
        const auto ei = static_cast<std::size_t>(sel[i]);
        const double c1 = scale[ei] * (fl ? flow.c1 : volt.c1);
        std::printf("| %s | %.3g | %.3g | %d |\n", element_name(sel[i]).c_str(), scale[ei], c1,
                    informative[ei]);
        top.push_back({{"element", element_name(sel[i])},
                       {"scale", scale[ei]},
                       {"c1", c1},
                       {"informative", informative[ei]}});
      }
    }
  }
  std::printf(
      "\nHeld-out error by |delta|_1 (p50 / p99 / max; e = the bound at the bin's upper "
      "edge):\n\n| oracle | kind | |delta|_1 MW | n | flow p50 MW | flow p99 MW | flow max "
      "MW | e flow MW | V p50 p.u. | V p99 p.u. | V max p.u. | e V p.u. |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  nlohmann::json table = nlohmann::json::array();
  for (int orc = 0; orc < 2; ++orc)
    for (int k = 0; k < 3; ++k)
      for (int b = 0; b < kBins; ++b) {
        std::vector<double> ef, ev;
        for (const Sample* s : all)
          if (s->oracle == orc && s->kind == k && s->status == ok && !s->fit && bin_of(s->x) == b) {
            ef.push_back(s->flow_err);
            ev.push_back(s->volt_err);
          }
        const double top = kBinEdges[b + 1];
        if (ef.empty()) {
          std::printf("| %s | %s | %g-%g | 0 | | | | | | | | |\n", kOracleName[orc], kKindName[k],
                      kBinEdges[b], top);
          continue;
        }
        const double f50 = nearest_rank(ef, 0.5), f99 = nearest_rank(ef, 0.99),
                     fmax = *std::max_element(ef.begin(), ef.end());
        const double v50 = nearest_rank(ev, 0.5), v99 = nearest_rank(ev, 0.99),
                     vmax = *std::max_element(ev.begin(), ev.end());
        std::printf(
            "| %s | %s | %g-%g | %zu | %.3g | %.3g | %.3g | %.3g | %.3g | %.3g | %.3g | "
            "%.3g |\n",
            kOracleName[orc], kKindName[k], kBinEdges[b], top, ef.size(), f50, f99, fmax,
            flow.at(top), v50, v99, vmax, volt.at(top));
        table.push_back({{"oracle", kOracleName[orc]},
                         {"kind", kKindName[k]},
                         {"x_lo_mw", kBinEdges[b]},
                         {"x_hi_mw", top},
                         {"samples", ef.size()},
                         {"flow_p50_mw", f50},
                         {"flow_p99_mw", f99},
                         {"flow_max_mw", fmax},
                         {"voltage_p50_pu", v50},
                         {"voltage_p99_pu", v99},
                         {"voltage_max_pu", vmax}});
      }
  // Where the bound comes from: the largest err/x of all used samples per load level and
  // variant, so a reader sees which operating points set c1.
  std::printf(
      "\nLargest err/x over all used samples (fit and held out) by operating point "
      "family:\n\n| load | equivalents | AC flow MW/MW | DAE flow MW/MW | AC V p.u./MW | "
      "DAE V p.u./MW |\n|---|---|---|---|---|---|\n");
  nlohmann::json family = nlohmann::json::array();
  for (std::size_t band = 0; band < loads.size(); ++band)
    for (const bool phys : {false, true}) {
      const double ls = loads[band];
      double r[2][2] = {{0, 0}, {0, 0}};
      for (const Sample* s : all) {
        const auto& p = ops[static_cast<std::size_t>(s->op)];
        if (s->status != ok || p.band != static_cast<int>(band) ||
            p.cfg.physical_equivalents != phys)
          continue;
        r[s->oracle][0] = std::max(r[s->oracle][0], s->flow_err / s->x);
        r[s->oracle][1] = std::max(r[s->oracle][1], s->volt_err / s->x);
      }
      std::printf("| %.1f | %s | %.4g | %.4g | %.4g | %.4g |\n", ls, phys ? "physical" : "as given",
                  r[ac][0], r[dae][0], r[ac][1], r[dae][1]);
      family.push_back({{"load_scale", ls},
                        {"physical_equivalents", phys},
                        {"ac_flow_max_ratio", r[ac][0]},
                        {"dae_flow_max_ratio", r[dae][0]},
                        {"ac_voltage_max_ratio", r[ac][1]},
                        {"dae_voltage_max_ratio", r[dae][1]}});
    }
  int n_nc = 0, n_opf = 0, n_below = 0, n_rej = 0;
  for (const Sample* s : all) {
    n_rej += s->status == rejected;
    n_nc += s->status == not_converged;
    n_opf += s->status == op_failed;
    n_below += s->status == below_min;
  }
  std::printf(
      "\nSkipped: %d samples whose oracle did not converge, %d on an operating point that "
      "did not settle, %d with |delta|_1 < %g MW after clipping. %zu of %zu operating "
      "points did not settle. %d rejected by the CVU on their prediction alone "
      "(--acceptable-only).\n",
      n_nc, n_opf, n_below, o.min_mw, invalid_ops.size(), ops.size(), n_rej);
  std::printf(
      "%d held-out samples exceed the bound. Time: operating points %.0f s, AC oracle "
      "%.0f s, DAE oracle %.0f s (%d jobs), total %.0f s.\n",
      total_over, t_ops, t_ac, t_dae, o.jobs, elapsed());

  nlohmann::json j;
  j["command"] = command;
  j["what"] =
      "Certified error of the CVU's linear prediction (docs/verifiers.md#certified-error): "
      "e(x) = c1 x + c2 x^2, x = |delta|_1 MW, delta = clipped proposal - measured generation; "
      "flows: max over in-service branches and both ends of |predicted - true| active power "
      "change (MW); voltages: max over live buses (p.u.). Constants include the safety factor.";
  j["flow_c1_mw_per_mw"] = flow.c1;
  j["flow_c2_mw_per_mw2"] = flow.c2;
  j["voltage_c1_pu_per_mw"] = volt.c1;
  j["voltage_c2_pu_per_mw2"] = volt.c2;
  j["flow_rel"] = flow.rel;
  j["voltage_rel"] = volt.rel;
  j["safety"] = o.safety;
  j["unscaled"] = {{"flow_c1", flow_raw.c1},
                   {"flow_c2", flow_raw.c2},
                   {"voltage_c1", volt_raw.c1},
                   {"voltage_c2", volt_raw.c2}};
  j["per_element"] = {
      {"rule",
       "e_k = rel sum_u |s_ku| |dP_u| + scale_k (c1 x + c2 x^2); scale_k = max over fit samples of "
       "(err_k - rel sum_u |s_ku| |dP_u|) / (unscaled c1 x + c2 x^2), rounded up to 3 digits, "
       "where the "
       "element has >= min_informative informative fit samples (err_k above informative_mw / "
       "informative_pu), else 1; the global constants above include the safety factor"},
      {"order", "from ends (branch index), to ends (branch index), buses (bus index)"},
      {"branches", nl},
      {"buses", nbus},
      {"min_informative", o.min_informative},
      {"informative_mw", o.informative_mw},
      {"informative_pu", o.informative_pu},
      {"neighbourhood_hops", o.neighbourhood},
      {"floor_quantile", o.floor_quantile},
      {"floor_flow", floor_flow},
      {"floor_voltage", floor_volt},
      {"pooled_elements", pooled},
      {"flow_c1_range", rf},
      {"voltage_c1_range", rv},
      {"held_out", elem_held},
      {"scale_by_load_over_scale_median", by_load_median},
      {"scale_by_load_over_scale_max", by_load_max},
      {"largest", top},
      {"informative_samples", informative},
      {"scale", scale}};
  {
    nlohmann::json jb = nlohmann::json::array();
    for (const auto& b : bands)
      jb.push_back({{"level_lo", b.level_lo},
                    {"level_hi", b.level_hi},
                    {"fit_samples", b.fit.samples},
                    {"flow_c1_mw_per_mw", b.fit.flow.c1},
                    {"flow_c2_mw_per_mw2", b.fit.flow.c2},
                    {"voltage_c1_pu_per_mw", b.fit.volt.c1},
                    {"voltage_c2_pu_per_mw2", b.fit.volt.c2},
                    {"flow_rel", b.fit.flow.rel},
                    {"voltage_rel", b.fit.volt.rel},
                    {"floor_flow", b.fit.floor_flow},
                    {"floor_voltage", b.fit.floor_volt},
                    {"pooled_elements", b.fit.pooled},
                    {"held_out_samples", b.held_samples},
                    {"held_out_samples_exceed", b.held_over},
                    {"held_out_flow_max_ratio", b.max_ratio_flow},
                    {"held_out_voltage_max_ratio", b.max_ratio_volt},
                    {"scale", b.fit.scale}});
    j["load_bands"] = {
        {"rule",
         "the same fit on the operating points of one --loads level (load_scale jittered by "
         "load_jitter); level = npcc::load_level at sampling; the CVU uses the bands that meet "
         "its level +- the refresh drift (docs/verifiers.md#load-bands)"},
        {"load_jitter", o.load_jitter},
        {"bands", jb}};
  }
  j["seed"] = o.seed;
  j["hold_s"] = o.hold_s;
  j["average_s"] = o.average_s;
  j["settle_s"] = o.settle_s;
  j["x_range_mw"] = {o.min_mw, o.max_mw};
  j["fit_fraction"] = o.fit_fraction;
  j["top_units"] = o.top_units;
  j["fit_samples"] = fit_samples;
  j["samples"] = counts;
  j["held_out"] = held_json;
  j["held_out_exceed_total"] = total_over;
  j["held_out_table"] = table;
  j["max_ratio_by_family"] = family;
  j["operating_points"] = {{"load_scale", loads},
                           {"low_inertia_level", {0.0, 0.3}},
                           {"physical_equivalents", {false, true}},
                           {"outages", candidate_labels},
                           {"count", ops.size()},
                           {"not_settled", invalid_ops}};
  j["seconds"] = {{"operating_points", t_ops}, {"ac", t_ac}, {"dae", t_dae}, {"total", elapsed()}};
  j["jobs"] = o.jobs;
  j["max_drift_mw"] = o.max_drift_mw;
  j["anchor"] = anchor;
  j["dae_error"] = dae_error;
  j["ac_error"] = ac_error;
  j["sensitivity"] = sensitivity;
  j["objective"] = objective;
  j["acceptable_only"] = o.acceptable_only;
  j["fit_oracles"] = {{"ac", o.fit_ac}, {"dae", o.fit_dae}};
  j["valve_limit_rounding_operating_points"] = limit_rounding_ops;
  {
    const auto dir = std::filesystem::path(o.out).parent_path();
    if (!dir.empty()) std::filesystem::create_directories(dir);
    std::ofstream f(o.out);
    f << j.dump(2) << "\n";
    if (!f) return cli.error("cannot write " + o.out);
    std::fprintf(stderr, "wrote %s\n", o.out.c_str());
  }
  if (!o.header.empty()) {
    std::ofstream f(o.header);
    f << header_text(flow, volt, scale, bands, nl, nbus, command, o.out, step_claim, o.max_mw);
    if (!f) return cli.error("cannot write " + o.header);
    std::fprintf(stderr, "wrote %s\n", o.header.c_str());
  }
  if (!o.samples_csv.empty()) {
    std::ofstream f(o.samples_csv);
    f << "oracle,kind,operating_point,status,fit,x_mw,flow_err_mw,voltage_err_pu,lambda_mw,"
         "clamped_units";
    f << ",flow_res_mw,voltage_res_pu\n";
    for (const Sample* s : all) {
      char b[300];
      std::snprintf(b, sizeof b, "%s,%s,\"%s\",%d,%d,%.9g,%.9g,%.9g,%.6g,%d\n",
                    kOracleName[s->oracle], kKindName[s->kind],
                    ops[static_cast<std::size_t>(s->op)].label.c_str(), s->status, s->fit ? 1 : 0,
                    s->x, s->flow_err, s->volt_err, s->lambda_mw, s->clamped);
      std::string line = b;
      line.pop_back();
      char t[80];
      std::snprintf(t, sizeof t, ",%.9g,%.9g\n", s->flow_res, s->volt_res);
      f << line << t;
    }
  }
  return 0;
}
