// SPDX-License-Identifier: MIT
// AuditLog: JSON lines parse with nlohmann and round-trip every field; the ring counts drops.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gridshield/shield/audit_log.hpp"
#include "gridshield/shield/shielded_controller.hpp"
#include "unit/shield/shield_fixtures.hpp"

using namespace gs_test;
using gridshield::Actor;
using gridshield::AuditLog;
using gridshield::ShieldedController;

namespace {
using Shield =
    ShieldedController<ToyPlant, ScriptedPolicy, ScriptedFallback, ClipVerifier, RejectAbove>;
using Record = Shield::Record;

std::vector<std::string> lines_of(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

void check_same(const Record& a, const Record& b) {
  CHECK(a.step == b.step);
  CHECK(a.start_ns == b.start_ns);
  CHECK(a.actor == b.actor);
  CHECK(a.policy_status == b.policy_status);
  CHECK(a.fallback_status == b.fallback_status);
  CHECK(a.fallback_reason == b.fallback_reason);
  CHECK(a.rejecting_stage == b.rejecting_stage);
  CHECK(a.held_last_action == b.held_last_action);
  CHECK(a.stages_run == b.stages_run);
  REQUIRE(a.proposal.size() == b.proposal.size());
  for (Index i = 0; i < a.proposal.size(); ++i) {
    if (std::isnan(a.proposal[i])) {
      CHECK(std::isnan(b.proposal[i]));
    } else {
      CHECK(a.proposal[i] == b.proposal[i]);  // shortest round-trip formatting: exact
    }
  }
  CHECK(a.final_action == b.final_action);
  for (std::size_t i = 0; i < Record::num_verifiers; ++i) {
    CHECK(a.verdicts[i].kind == b.verdicts[i].kind);
    CHECK(a.verdicts[i].reason == b.verdicts[i].reason);
    CHECK(a.verdicts[i].margin == b.verdicts[i].margin);
    CHECK(a.verdicts[i].element == b.verdicts[i].element);
    CHECK(a.verifier_ns[i] == b.verifier_ns[i]);
  }
  CHECK(a.policy_ns == b.policy_ns);
  CHECK(a.fallback_ns == b.fallback_ns);
  CHECK(a.total_ns == b.total_ns);
}
}  // namespace

TEST_CASE("AuditLog writes one JSON line per record that parses and round-trips") {
  ToyPlant plant;
  ScriptedPolicy pi;
  Shield shield(plant, pi, ScriptedFallback{}, ClipVerifier{}, RejectAbove{});
  auto log = gridshield::make_audit_log(shield, 16);
  const Eigen::VectorXd obs = Eigen::VectorXd::Zero(3);
  Eigen::VectorXd out(2);
  std::vector<Record> kept;
  // pass, repair, reject, NaN proposal, policy failure
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Step {
    Eigen::Vector2d value;
    ActStatus status;
    double reject_limit;  // stage 1's threshold this step
  };
  const std::vector<Step> script = {{{0.1, 0.2}, ActStatus::ok, 0.8},
                                    {{0.7, 0.1 / 3.0}, ActStatus::ok, 0.8},
                                    {{0.0, 0.49}, ActStatus::ok, 0.45},
                                    {{nan, 0.0}, ActStatus::ok, 0.8},
                                    {{0.1, 0.1}, ActStatus::failed, 0.8}};
  for (const auto& [value, status, reject_limit] : script) {
    shield.policy().value = value;
    shield.policy().status = status;
    shield.verifier<1>().limit = reject_limit;
    const auto& r = shield.step(obs, out);
    kept.push_back(r);
    CHECK(log.push(r));
  }
  std::ostringstream os;
  CHECK(log.drain(os) == script.size());
  const auto lines = lines_of(os.str());
  REQUIRE(lines.size() == script.size());
  for (std::size_t i = 0; i < lines.size(); ++i) {
    CAPTURE(lines[i]);
    const auto j = nlohmann::json::parse(lines[i]);  // throws (fails the test) if malformed
    Record back(2);
    gridshield::from_json(j, back);
    check_same(kept[i], back);
    CHECK(j["stages"][0]["name"] == "clip");
    CHECK(j["stages"][1]["name"] == "reject_above");
  }
  const auto j1 = nlohmann::json::parse(lines[1]);
  CHECK(j1["actor"] == "policy_repaired");
  CHECK(j1["stages"][0]["verdict"] == "repair");
  CHECK(j1["stages"][0]["reason"] == "capacity_limit");
  CHECK(j1["final_action"][0].get<double>() == 0.5);
  const auto j2 = nlohmann::json::parse(lines[2]);
  CHECK(j2["actor"] == "fallback");
  CHECK(j2["fallback_reason"] == "line_overload");
  CHECK(j2["rejecting_stage"] == 1);
  CHECK(j2["stages"][1]["element"] == 1);
  const auto j3 = nlohmann::json::parse(lines[3]);
  CHECK(j3["proposal"][0].is_null());  // NaN is written as null
  CHECK(j3["fallback_reason"] == "non_finite");
  CHECK(j3["stages"][0]["ran"] == false);
  const auto j4 = nlohmann::json::parse(lines[4]);
  CHECK(j4["policy_status"] == "failed");
  CHECK(j4["fallback_reason"] == "policy_failure");
  CHECK(log.written() == script.size());
  CHECK(log.queued() == 0);
  CHECK(log.dropped() == 0);
  // nlohmann's ADL hook gives the same object.
  const nlohmann::json via_adl = kept[1];
  CHECK(via_adl == j1);
}

TEST_CASE("AuditLog drops and counts records when the ring is full, and recovers after a drain") {
  AuditLog<Record> log(4, 2);
  Record r(2);
  for (int i = 0; i < 6; ++i) {
    r.step = i;
    CHECK(log.push(r) == (i < 4));
  }
  CHECK(log.pushed() == 4);
  CHECK(log.dropped() == 2);
  CHECK(log.queued() == 4);
  std::ostringstream os;
  CHECK(log.drain(os) == 4);
  auto lines = lines_of(os.str());
  REQUIRE(lines.size() == 4);
  for (int i = 0; i < 4; ++i) CHECK(nlohmann::json::parse(lines[i])["step"] == i);  // oldest first
  r.step = 99;
  CHECK(log.push(r));
  std::ostringstream os2;
  CHECK(log.drain(os2) == 1);
  CHECK(nlohmann::json::parse(os2.str())["step"] == 99);
}

TEST_CASE("AuditLog's background writer drains everything pushed before stop()") {
  AuditLog<Record> log(64, 2);
  std::ostringstream os;
  log.start(os, std::chrono::microseconds(200));
  CHECK_THROWS_AS(log.start(os), gridshield::ConfigError);
  CHECK_THROWS_AS(log.drain(os), gridshield::ConfigError);
  Record r(2);
  const int n = 20000;
  std::uint64_t accepted = 0;
  for (int i = 0; i < n; ++i) {
    r.step = i;
    if (log.push(r)) ++accepted;
  }
  log.stop();
  CHECK(log.pushed() == accepted);
  CHECK(log.pushed() + log.dropped() == static_cast<std::uint64_t>(n));
  const auto lines = lines_of(os.str());
  CHECK(lines.size() == accepted);
  // Steps come out in increasing order (drops leave gaps, never reorderings).
  std::int64_t last = -1;
  bool ordered = true;
  for (const auto& line : lines) {
    const auto s = nlohmann::json::parse(line)["step"].get<std::int64_t>();
    ordered = ordered && s > last;
    last = s;
  }
  CHECK(ordered);
  log.stop();  // idempotent
}

TEST_CASE("AuditLog and from_json refuse bad input with a clear error") {
  CHECK_THROWS_WITH_AS((AuditLog<Record>(0, 2)),
                       "[gridshield.config_error] AuditLog: capacity = 0, expected at least 1",
                       gridshield::ConfigError);
  CHECK_THROWS_AS((AuditLog<Record>(4, 0)), gridshield::ConfigError);
  Record r(2);
  nlohmann::json j = r;
  j.erase("actor");
  CHECK_THROWS_WITH_AS(gridshield::from_json(j, r),
                       "[gridshield.load_error] decision record: missing field 'actor'",
                       gridshield::LoadError);
  j = r;
  j["actor"] = "nobody";
  CHECK_THROWS_WITH_AS(gridshield::from_json(j, r),
                       "[gridshield.load_error] decision record: field 'actor' has unknown "
                       "value 'nobody'",
                       gridshield::LoadError);
  j = r;
  j["stages"].erase(0);
  CHECK_THROWS_AS(gridshield::from_json(j, r), gridshield::LoadError);
  j = r;
  j["step"] = "seven";
  CHECK_THROWS_AS(gridshield::from_json(j, r), gridshield::LoadError);
}
