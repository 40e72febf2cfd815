// SPDX-License-Identifier: MIT
// AuditLog: decision records as JSON lines, through a lock-free ring buffer kept off the hot path.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <limits>
#include <ostream>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "gridshield/core/error.hpp"
#include "gridshield/core/status.hpp"
#include "gridshield/core/types.hpp"
#include "gridshield/shield/decision_record.hpp"

namespace gridshield {

namespace detail {

template <class E, std::size_t N>
E enum_from_string(std::string_view s, const E (&values)[N], const char* field) {
  for (E e : values) {
    if (to_string(e) == s) return e;
  }
  throw LoadError("decision record: field '" + std::string(field) + "' has unknown value '" +
                  std::string(s) + "'");
}

inline const nlohmann::json& json_field(const nlohmann::json& j, const char* key) {
  if (!j.is_object() || !j.contains(key)) {
    throw LoadError("decision record: missing field '" + std::string(key) + "'");
  }
  return j.at(key);
}

/// An integer field: refuses a float (1e300 would be an undefined conversion) or another type.
template <class T>
T integer_field(const nlohmann::json& j, const char* key) {
  const auto& v = json_field(j, key);
  if (!v.is_number_integer()) {
    throw LoadError("decision record: field '" + std::string(key) + "' is not an integer");
  }
  return v.template get<T>();
}

template <class Action>
nlohmann::json vector_to_json(const Action& a) {
  nlohmann::json arr = nlohmann::json::array();
  for (Index i = 0; i < a.size(); ++i) arr.push_back(static_cast<double>(a[i]));  // NaN -> null
  return arr;
}

template <class Action>
void vector_from_json(const nlohmann::json& arr, Action& a, const char* field) {
  if (!arr.is_array()) {
    throw LoadError("decision record: field '" + std::string(field) + "' is not an array");
  }
  const auto n = static_cast<Index>(arr.size());
  if constexpr (Action::SizeAtCompileTime == Eigen::Dynamic) {
    a.resize(n);
  } else if (n != Action::SizeAtCompileTime) {
    throw LoadError("decision record: field '" + std::string(field) + "' has " + std::to_string(n) +
                    " entries, expected " + std::to_string(Action::SizeAtCompileTime));
  }
  for (Index i = 0; i < n; ++i) {
    const auto& v = arr[static_cast<std::size_t>(i)];
    using S = typename Action::Scalar;
    a[i] = v.is_null() ? std::numeric_limits<S>::quiet_NaN() : v.get<S>();
  }
}

}  // namespace detail

/// @brief One decision record as a JSON object (one line of the audit log).
///
/// Layout (keys are stable; the log is meant to be read by scripts):
/// `{"step", "start_ns", "actor", "policy_status", "fallback_status", "fallback_reason",
///   "fallback_reason_code", "rejecting_stage", "held_last_action", "stages_run",
///   "proposal": [...], "final_action": [...],
///   "stages": [{"name", "ran", "verdict", "reason", "reason_code", "margin", "element", "ns"}],
///   "ns": {"policy", "fallback", "total"}}`.
/// Non-finite action entries (a NaN proposal) are written as `null`. Reasons are written both
/// as the library's name and as the numeric code, because user codes all print as "user".
template <class Action, std::size_t N>
nlohmann::json to_json(const DecisionRecord<Action, N>& r) {
  nlohmann::json j;
  j["step"] = r.step;
  j["start_ns"] = r.start_ns;
  j["actor"] = std::string(to_string(r.actor));
  j["policy_status"] = std::string(to_string(r.policy_status));
  j["fallback_status"] = std::string(to_string(r.fallback_status));
  j["fallback_reason"] = std::string(to_string(r.fallback_reason));
  j["fallback_reason_code"] = static_cast<int>(r.fallback_reason);
  j["rejecting_stage"] = r.rejecting_stage;
  j["held_last_action"] = r.held_last_action;
  j["stages_run"] = r.stages_run;
  j["proposal"] = detail::vector_to_json(r.proposal);
  j["final_action"] = detail::vector_to_json(r.final_action);
  nlohmann::json stages = nlohmann::json::array();
  for (std::size_t i = 0; i < N; ++i) {
    const Verdict& v = r.verdicts[i];
    stages.push_back({{"name", r.verifier_names[i] ? r.verifier_names[i] : ""},
                      {"ran", i < r.stages_run},
                      {"verdict", std::string(to_string(v.kind))},
                      {"reason", std::string(to_string(v.reason))},
                      {"reason_code", static_cast<int>(v.reason)},
                      {"margin", v.margin},
                      {"element", v.element},
                      {"ns", r.verifier_ns[i]}});
  }
  j["stages"] = std::move(stages);
  j["ns"] = {{"policy", r.policy_ns}, {"fallback", r.fallback_ns}, {"total", r.total_ns}};
  return j;
}

/// nlohmann's ADL hook, so `nlohmann::json j = record;` works.
template <class Action, std::size_t N>
void to_json(nlohmann::json& j, const DecisionRecord<Action, N>& r) {
  j = to_json(r);
}

/// @brief Reads a record written by `to_json` back into `r` (for analysis tools and tests).
/// `r.verifier_names` is left as it is (names point at static storage); the number of stages
/// must be `N`.
/// @throws LoadError naming the missing or malformed field.
template <class Action, std::size_t N>
void from_json(const nlohmann::json& j, DecisionRecord<Action, N>& r) {
  using detail::json_field;
  static constexpr Actor kActors[] = {Actor::policy, Actor::policy_repaired, Actor::fallback};
  static constexpr ActStatus kStatuses[] = {
      ActStatus::ok,        ActStatus::invalid_observation, ActStatus::non_finite_output,
      ActStatus::not_ready, ActStatus::deadline_exceeded,   ActStatus::failed};
  static constexpr VerdictKind kKinds[] = {VerdictKind::pass, VerdictKind::repair,
                                           VerdictKind::reject};
  try {
    r.step = detail::integer_field<std::int64_t>(j, "step");
    r.start_ns = detail::integer_field<std::int64_t>(j, "start_ns");
    r.actor = detail::enum_from_string(json_field(j, "actor").template get<std::string>(), kActors,
                                       "actor");
    r.policy_status = detail::enum_from_string(
        json_field(j, "policy_status").template get<std::string>(), kStatuses, "policy_status");
    r.fallback_status = detail::enum_from_string(
        json_field(j, "fallback_status").template get<std::string>(), kStatuses, "fallback_status");
    r.fallback_reason = static_cast<Reason>(detail::integer_field<int>(j, "fallback_reason_code"));
    r.rejecting_stage = detail::integer_field<std::int32_t>(j, "rejecting_stage");
    r.held_last_action = json_field(j, "held_last_action").template get<bool>();
    r.stages_run = detail::integer_field<std::uint32_t>(j, "stages_run");
    detail::vector_from_json(json_field(j, "proposal"), r.proposal, "proposal");
    detail::vector_from_json(json_field(j, "final_action"), r.final_action, "final_action");
    const auto& stages = json_field(j, "stages");
    if (!stages.is_array() || stages.size() != N) {
      throw LoadError("decision record: field 'stages' has " +
                      std::to_string(stages.is_array() ? stages.size() : 0) +
                      " entries, expected " + std::to_string(N));
    }
    for (std::size_t i = 0; i < N; ++i) {
      const auto& s = stages[i];
      Verdict& v = r.verdicts[i];
      v.kind = detail::enum_from_string(json_field(s, "verdict").template get<std::string>(),
                                        kKinds, "stages[].verdict");
      v.reason = static_cast<Reason>(detail::integer_field<int>(s, "reason_code"));
      v.margin = json_field(s, "margin").is_null() ? std::numeric_limits<double>::quiet_NaN()
                                                   : json_field(s, "margin").template get<double>();
      v.element = detail::integer_field<std::int32_t>(s, "element");
      r.verifier_ns[i] = detail::integer_field<std::int64_t>(s, "ns");
    }
    const auto& ns = json_field(j, "ns");
    r.policy_ns = detail::integer_field<std::int64_t>(ns, "policy");
    r.fallback_ns = detail::integer_field<std::int64_t>(ns, "fallback");
    r.total_ns = detail::integer_field<std::int64_t>(ns, "total");
  } catch (const nlohmann::json::exception& e) {
    throw LoadError(std::string("decision record: ") + e.what());
  }
}

/// @brief Audit log of decision records as JSON lines, with the formatting off the hot path.
///
/// The control thread calls `push(record)` after each step: a copy into a preallocated slot
/// of a single-producer/single-consumer ring buffer (noexcept, allocation-free, wait-free).
/// When the ring is full the record is dropped and counted (`dropped()`): the control loop
/// never waits for the disk. One consumer formats and writes the records, oldest first, either
/// the caller (`drain(os)`, e.g. between episodes) or a background thread (`start(os)` ...
/// `stop()`), never both at once.
///
/// @tparam Record a `DecisionRecord<Action, N>` (the controller's `Record` type)
template <class Record>
class AuditLog {
 public:
  /// @brief Preallocates `capacity` records with actions of `action_dim` entries.
  /// @throws ConfigError if `capacity == 0` or `action_dim < 1`.
  AuditLog(std::size_t capacity, Index action_dim) {
    if (capacity == 0) throw ConfigError("AuditLog: capacity = 0, expected at least 1");
    if (action_dim < 1) {
      throw ConfigError("AuditLog: action_dim = " + std::to_string(action_dim) +
                        ", expected at least 1");
    }
    slots_.reserve(capacity);
    for (std::size_t i = 0; i < capacity; ++i) slots_.emplace_back(action_dim);
  }
  ~AuditLog() { stop(); }
  AuditLog(const AuditLog&) = delete;
  AuditLog& operator=(const AuditLog&) = delete;

  /// @brief Producer side: copies `r` into the ring.
  /// @return false (and counts a drop) when the ring is full
  /// @note noexcept, allocation-free provided `r` has the action dimension the log was built
  ///       for, wait-free. Call from one thread only.
  bool push(const Record& r) noexcept {
    const std::uint64_t w = write_.load(std::memory_order_relaxed);
    const std::uint64_t rd = read_.load(std::memory_order_acquire);
    if (w - rd >= slots_.size()) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    slots_[w % slots_.size()] = r;
    write_.store(w + 1, std::memory_order_release);
    return true;
  }

  /// @brief Consumer side: writes every queued record to `os` as one JSON line each.
  /// @return the number of records written
  /// @throws ConfigError if a background writer is running (there is one consumer)
  std::size_t drain(std::ostream& os) {
    if (running_.load(std::memory_order_acquire)) {
      throw ConfigError("AuditLog::drain: a background writer is running; call stop() first");
    }
    return drain_impl(os);
  }

  /// @brief Starts a background thread that drains to `os` every `period` until `stop()`.
  /// `os` must outlive the writer. @throws ConfigError if one is already running.
  void start(std::ostream& os, std::chrono::microseconds period = std::chrono::milliseconds(10)) {
    if (running_.exchange(true, std::memory_order_acq_rel)) {
      throw ConfigError("AuditLog::start: a background writer is already running");
    }
    stop_requested_.store(false, std::memory_order_release);
    worker_ = std::thread([this, &os, period] {
      while (!stop_requested_.load(std::memory_order_acquire)) {
        drain_noexcept(os);
        std::this_thread::sleep_for(period);
      }
      drain_noexcept(os);  // whatever was pushed before stop()
    });
  }

  /// @brief Stops the background writer after a final drain (no-op when none runs).
  void stop() {
    if (!running_.load(std::memory_order_acquire)) return;
    stop_requested_.store(true, std::memory_order_release);
    if (worker_.joinable()) worker_.join();
    running_.store(false, std::memory_order_release);
  }

  /// Records accepted by `push`.
  std::uint64_t pushed() const noexcept { return write_.load(std::memory_order_acquire); }
  /// Records refused by `push` because the ring was full.
  std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  /// Records taken off the ring by a consumer (written, or counted in `write_errors`).
  std::uint64_t written() const noexcept { return read_.load(std::memory_order_acquire); }
  /// Records waiting in the ring (a snapshot).
  std::size_t queued() const noexcept { return static_cast<std::size_t>(pushed() - written()); }
  std::size_t capacity() const noexcept { return slots_.size(); }
  /// Records that could not be formatted (skipped and counted rather than thrown).
  std::uint64_t write_errors() const noexcept {
    return write_errors_.load(std::memory_order_relaxed);
  }

 private:
  std::size_t drain_impl(std::ostream& os) {
    std::size_t n = 0;
    std::uint64_t rd = read_.load(std::memory_order_relaxed);
    const std::uint64_t w = write_.load(std::memory_order_acquire);
    for (; rd < w; ++rd) {
      try {
        os << to_json(slots_[rd % slots_.size()]).dump() << '\n';
        ++n;
      } catch (const std::exception&) {
        write_errors_.fetch_add(1, std::memory_order_relaxed);  // e.g. a name that is not UTF-8
      }
      read_.store(rd + 1, std::memory_order_release);  // frees the slot for the producer
    }
    os.flush();
    return n;
  }

  void drain_noexcept(std::ostream& os) noexcept {
    try {
      drain_impl(os);
    } catch (...) {
      write_errors_.fetch_add(1, std::memory_order_relaxed);
    }
  }

  std::vector<Record> slots_;
  alignas(64) std::atomic<std::uint64_t> write_{0};  // next slot the producer fills
  alignas(64) std::atomic<std::uint64_t> read_{0};   // next slot the consumer writes out
  alignas(64) std::atomic<std::uint64_t> dropped_{0};
  std::atomic<std::uint64_t> write_errors_{0};
  std::atomic<bool> running_{false};
  std::atomic<bool> stop_requested_{false};
  std::thread worker_;
};

/// @brief An audit log sized for `controller`'s records.
/// @param[in] capacity ring slots; a full ring drops records (see `AuditLog::push`)
template <class Controller>
AuditLog<typename Controller::Record> make_audit_log(const Controller& controller,
                                                     std::size_t capacity) {
  return AuditLog<typename Controller::Record>(capacity, controller.action_dim());
}

}  // namespace gridshield
