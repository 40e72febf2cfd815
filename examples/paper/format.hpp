// SPDX-License-Identifier: MIT
// The paper programs' number formatting for Markdown tables: one printf'd number, mean ± std.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>

#include "gridshield/eval/metrics.hpp"

namespace paper {

/// @brief One number through a printf format with one conversion ("%.4f"), as printf writes it
/// (NaN included).
inline std::string fmt(const char* f, double v) {
  char b[96];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

/// @brief "mean ± std" with both through `f`; "n/a" for no samples and for a NaN mean or std.
inline std::string pm(const gridshield::eval::MeanStd& s, const char* f) {
  if (s.n == 0) return "n/a";
  auto one = [&](double v) { return std::isnan(v) ? std::string("n/a") : fmt(f, v); };
  return one(s.mean) + " ± " + one(s.std);
}

/// @brief `command` as C++ comment lines of at most 96 characters ("//  " then words, a
/// continuation indented), so that a generated header passes the format check as written
/// (paper/tune_agc, paper/cvu_error_fit).
inline std::string wrapped_command(const std::string& command) {
  std::string out, line = "//  ";
  std::size_t s = 0;
  while (s < command.size()) {
    std::size_t e = command.find(' ', s);
    if (e == std::string::npos) e = command.size();
    const std::string word = command.substr(s, e - s);
    if (line.size() + 1 + word.size() > 96 && line.size() > 4) {
      out += line + "\n";
      line = "//    ";
    }
    line += " " + word;
    s = e + 1;
  }
  return out + line + "\n";
}

}  // namespace paper
