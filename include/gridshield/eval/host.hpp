// SPDX-License-Identifier: MIT
// eval::cpu_model and eval::load_average: what the host was and how busy it was while a timing
// ran. Benchmarks and the paper's computation tables print them beside their numbers, because
// a wall-clock figure from a loaded machine is inflated. Linux /proc only; "unknown" elsewhere.
#pragma once

#include <cstdio>
#include <fstream>
#include <string>

namespace gridshield::eval {

/// The CPU's model name from /proc/cpuinfo ("unknown" elsewhere).
inline std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown";
}

/// The 1/5/15-minute load averages from /proc/loadavg, as "a b c" ("unknown" elsewhere).
inline std::string load_average() {
  std::ifstream in("/proc/loadavg");
  double a = 0, b = 0, c = 0;
  if (!(in >> a >> b >> c)) return "unknown";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f %.2f %.2f", a, b, c);
  return buf;
}

}  // namespace gridshield::eval
