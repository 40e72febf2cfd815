// SPDX-License-Identifier: MIT
// The exception hierarchy. Exceptions are thrown only at load and configuration time.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace gridshield {

/// @brief Base of every exception the library throws.
/// @note `what()` starts with a category tag, e.g. `[gridshield.load_error]`, so logs can be
///       grepped and tests can pin messages.
class Error : public std::runtime_error {
 public:
  Error(std::string_view tag, const std::string& message)
      : std::runtime_error("[gridshield." + std::string(tag) + "] " + message) {}
};

/// @brief A file or buffer could not be read: names the file, line, field or tensor.
class LoadError : public Error {
 public:
  explicit LoadError(const std::string& message) : Error("load_error", message) {}
};

/// @brief A value out of range, or components whose dimensions do not fit together.
class ConfigError : public Error {
 public:
  explicit ConfigError(const std::string& message) : Error("config_error", message) {}
};

/// @brief A set-up time solve (initial power flow, Riccati equation...) failed.
class ConvergenceError : public Error {
 public:
  explicit ConvergenceError(const std::string& message) : Error("convergence_error", message) {}
};

}  // namespace gridshield
