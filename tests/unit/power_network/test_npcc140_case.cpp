// SPDX-License-Identifier: MIT
// Tests of the built-in NPCC case: embedded text in sync with models/, counts, the §2 rules.
#include <doctest/doctest.h>

#include <fstream>
#include <sstream>

#include "gridshield/npcc/case.hpp"
#include "gridshield/power/powerflow.hpp"

using namespace gridshield;
using namespace gridshield::power;

namespace {
std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  REQUIRE(in.good());
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

TEST_CASE("power::npcc140_raw_text and npcc140_dyr_text equal the files in models/npcc140") {
  // HINT: after editing models/npcc140/*, run `python3 tools/embed_case.py`.
  CHECK(npcc140_raw_text() == slurp(GRIDSHIELD_MODELS_DIR "/npcc140/npcc.raw"));
  CHECK(npcc140_dyr_text() == slurp(GRIDSHIELD_MODELS_DIR "/npcc140/npcc_full.dyr"));
}

TEST_CASE("power::npcc140_network has the dimensions of docs/npcc-data.md#size") {
  const Network net = npcc140_network();
  CHECK(net.n_bus() == 140);
  CHECK(net.n_branch() == 233);
  CHECK(net.n_lines == 206);
  CHECK(net.n_gen() == 48);
  REQUIRE(net.areas.size() == 6);
  const char* names[] = {"NEPOOL", "NYISO", "NYISO2", "IESO", "MISO", "PJM"};
  for (int a = 0; a < 6; ++a) CHECK(net.areas[static_cast<std::size_t>(a)].name == names[a]);
  CHECK(net.source == kNpcc140SourceName);
}

TEST_CASE("power::npcc140 rules give every branch a rating with base loading at most 80 %") {
  const Network net = npcc140_network();
  PowerFlowData d(net);
  REQUIRE(solve_power_flow(net, d).converged);
  int raised = 0;
  for (Index k = 0; k < net.n_branch(); ++k) {
    const Branch& b = net.branches[static_cast<std::size_t>(k)];
    const double cls = npcc140::class_rating_mw(net.buses[static_cast<std::size_t>(b.from)].base_kv,
                                                net.buses[static_cast<std::size_t>(b.to)].base_kv);
    CHECK(cls >= 600.0);
    CHECK(cls <= 1400.0);
    CHECK(b.rating_mw >= cls);
    const double flow = std::max(std::fabs(d.p_from_mw[k]), std::fabs(d.p_to_mw[k]));
    CHECK(flow <= npcc140::kMaxBaseLoading * b.rating_mw + 1e-9);
    if (b.rating_mw > cls) {
      ++raised;
      CHECK(flow > npcc140::kMaxBaseLoading * (b.rating_mw - npcc140::kRatingStepMw) -
                       1e-6);  // minimal raise
    }
  }
  MESSAGE(raised << " of 233 ratings raised above their voltage class");
}

TEST_CASE("power::npcc140 rules give capacities, minimum outputs and costs") {
  const Network net = npcc140_network();
  for (const Generator& g : net.generators) {
    CHECK(g.p_max_mw >= g.mbase_mva);
    CHECK(g.p_max_mw >= npcc140::kPmaxHeadroom * g.p_mw - 1e-9);
    CHECK(g.p_min_mw <= g.p_mw);
    CHECK(g.p_min_mw >= 0.0);
    CHECK(g.cost_beta > 0.0);
    CHECK(g.cost_gamma > 0.0);
  }
  // spot values: unit 21 (MBASE 750, PG 650) and the 2330 MW equivalent at bus 135
  CHECK(net.generators[0].p_max_mw == 750.0);
  CHECK(net.generators[0].p_min_mw == 187.5);
  CHECK(npcc140::unit_pmax_mw(100.0, 2330.0) == 2680.0);
  CHECK(npcc140::unit_cost_class(2680.0).beta_per_mwh == 18.0);
  CHECK(npcc140::unit_cost_class(100.0).beta_per_mwh == 45.0);
}
