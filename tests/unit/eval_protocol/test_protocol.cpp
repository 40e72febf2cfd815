// SPDX-License-Identifier: MIT
// eval::make_protocol: the schedule of docs/evaluation.md#protocol on the built-in NPCC case.
#include <doctest/doctest.h>

#include "gridshield/eval/protocol.hpp"
#include "gridshield/npcc/case.hpp"

using namespace gridshield;

TEST_CASE("eval::make_protocol builds 20 random and 2 stress episodes deterministically") {
  const power::Network net = power::npcc140_network();
  const auto a = eval::make_protocol(net);
  const auto b = eval::make_protocol(net);
  REQUIRE(a.size() == 22);
  CHECK(eval::describe(net, a) == eval::describe(net, b));
  int stress = 0;
  for (const auto& ep : a) {
    CHECK(ep.steps == 400);
    REQUIRE_FALSE(ep.events.empty());
    for (std::size_t j = 1; j < ep.events.size(); ++j)
      CHECK(ep.events[j - 1].t_s <= ep.events[j].t_s);
    stress += ep.stress;
    if (!ep.stress) {
      CHECK(ep.events.size() <= 3);
      for (const auto& e : ep.events) {
        CHECK(std::abs(e.p_mw) >= 50.0);
        CHECK(std::abs(e.p_mw) <= 300.0);
        CHECK(e.t_s >= 2.0);
        CHECK(e.t_s <= 30.0);
        CHECK(net.buses[static_cast<std::size_t>(e.index)].load_p_mw > 0.0);
      }
    }
  }
  CHECK(stress == 2);
  // The tie trip hits the 29-37 branch and the pulses alternate +-260 MW about the base load.
  const auto& tie = a[20];
  CHECK(tie.name == "tie-trip");
  const auto& br = net.branches[static_cast<std::size_t>(tie.events[0].index)];
  CHECK(((br.from_number == 29 && br.to_number == 37) ||
         (br.from_number == 37 && br.to_number == 29)));
  double level = 0.0;
  for (std::size_t j = 1; j < tie.events.size(); ++j) {
    level += tie.events[j].p_mw;
    CHECK(std::abs(std::abs(level) - 260.0) < 1e-9);
  }
  // A different seed gives a different draw.
  eval::ProtocolConfig other;
  other.seed = 1;
  CHECK(eval::describe(net, eval::make_protocol(net, other)) != eval::describe(net, a));
}

TEST_CASE("eval protocol: load steps carry reactive power at the system's average power factor") {
  const power::Network net = power::npcc140_network();
  double sp = 0.0, sq = 0.0;
  for (const auto& b : net.buses)
    if (b.load_p_mw > 0.0) {
      sp += b.load_p_mw;
      sq += b.load_q_mvar;
    }
  const double ratio = sq / sp;  // computed here from the case, not by the protocol
  REQUIRE(std::abs(ratio) < 0.5);
  CHECK(eval::load_step_q_mvar(net, 100.0) == doctest::Approx(100.0 * ratio));
  CHECK(eval::load_step_q_mvar(net, 100.0, 0.01) == doctest::Approx(1.0));  // the cap
  for (const auto& ep : eval::make_protocol(net))
    for (const auto& e : ep.events) {
      if (e.kind != power::dynamics::EventKind::load_step) continue;
      // never more than 0.5 Mvar per MW (bus 92 carries 10 MW and 320 Mvar: its own power
      // factor would turn -247 MW into -7,894 Mvar)
      CHECK(std::abs(e.q_mvar) <= 0.5 * std::abs(e.p_mw) + 1e-9);
      if (!ep.stress || ep.name == "extreme-step")
        CHECK(e.q_mvar == doctest::Approx(e.p_mw * ratio));
    }
}
