// SPDX-License-Identifier: MIT
// The paper programs' command line: options declared once (name, value or flag, help, default),
// a generated --help, and errors that name the option and the value.
//
//   paper::Cli cli("n1_static", "Static N-1 of the NPCC 140-bus base case ...");
//   cli.out(out, "n1_static_out").option("--top", top, "N", "outages of each kind", 1);
//   if (const auto rc = cli.parse(argc, argv)) return *rc;
//
// The options every program shares are declared by name (out, quick, jobs, model, models,
// physical), so they are spelled and explained the same everywhere.
#pragma once

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace paper {

class Cli {
 public:
  /// `program`: the name in usage and errors; `about`: what the program does (printed by --help
  /// before the options, as given).
  Cli(std::string program, std::string about)
      : program_(std::move(program)), about_(std::move(about)) {}

  /// A string option; its default is the current value of `target` (none shown when empty).
  Cli& option(const std::string& name, std::string& target, const std::string& metavar,
              const std::string& help) {
    return add(name, metavar, help, target, [&target](const std::string& v) {
      target = v;
      return std::string();
    });
  }
  /// An integer option in [lo, hi]; its default is the current value of `target`.
  Cli& option(const std::string& name, int& target, const std::string& metavar,
              const std::string& help, int lo = std::numeric_limits<int>::min(),
              int hi = std::numeric_limits<int>::max()) {
    return add(name, metavar, help, std::to_string(target),
               [&target, name, lo, hi](const std::string& v) {
                 long long x = 0;
                 const auto r = std::from_chars(v.data(), v.data() + v.size(), x);
                 if (v.empty() || r.ec != std::errc() || r.ptr != v.data() + v.size())
                   return name + ": '" + v + "' is not an integer";
                 if (x < lo || x > hi) return name + " must be " + range(lo, hi) + ", got " + v;
                 target = static_cast<int>(x);
                 return std::string();
               });
  }
  /// An unsigned 64-bit option (seeds).
  Cli& option(const std::string& name, std::uint64_t& target, const std::string& metavar,
              const std::string& help) {
    return add(name, metavar, help, std::to_string(target), [&target, name](const std::string& v) {
      std::uint64_t x = 0;
      const auto r = std::from_chars(v.data(), v.data() + v.size(), x);
      if (v.empty() || r.ec != std::errc() || r.ptr != v.data() + v.size())
        return name + ": '" + v + "' is not a non-negative integer";
      target = x;
      return std::string();
    });
  }
  /// A real option; its default is the current value of `target` (%g).
  Cli& option(const std::string& name, double& target, const std::string& metavar,
              const std::string& help) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", target);
    return add(name, metavar, help, b, [&target, name](const std::string& v) {
      char* end = nullptr;
      errno = 0;
      const double x = std::strtod(v.c_str(), &end);
      if (v.empty() || end != v.c_str() + v.size() || errno != 0 || !std::isfinite(x))
        return name + ": '" + v + "' is not a number";
      target = x;
      return std::string();
    });
  }
  /// A flag: sets `target` to true.
  Cli& flag(const std::string& name, bool& target, const std::string& help) {
    Opt o{name, "", help, "", true, [&target](const std::string&) {
            target = true;
            return std::string();
          }};
    opts_.push_back(std::move(o));
    return *this;
  }

  // ---- the options the paper programs share -------------------------------------------------
  /// --out DIR (default `target`).
  Cli& out(std::string& target, const std::string& what = "output folder") {
    return option("--out", target, "DIR", what);
  }
  /// --quick: the reduced run `what` (e.g. "1 episode of 100 steps").
  Cli& quick(bool& target, const std::string& what) { return flag("--quick", target, what); }
  /// --jobs N >= 1 (default: hardware threads).
  Cli& jobs(int& target, const std::string& what) {
    option("--jobs", target, "N", what + "; results do not depend on N", 1);
    opts_.back().def = "hardware threads";
    return *this;
  }
  /// --model FILE: a DT checkpoint (default: the shipped delta model).
  Cli& model(std::string& target) {
    option("--model", target, "FILE", "DT checkpoint");
    opts_.back().def = "the shipped models/dt/delta/model.safetensors";
    return *this;
  }
  /// --models DIR: the folder holding dt/<variant>/ (default: the shipped models folder).
  Cli& models(std::string& target) {
    option("--models", target, "DIR", "folder holding dt/<variant>/model.safetensors");
    opts_.back().def = "the shipped models folder";
    return *this;
  }
  /// --physical: the physical-inertia variant of the external equivalents.
  Cli& physical(bool& target) {
    return flag("--physical", target, "physical-inertia variant of the equivalents");
  }

  /// Text printed by --help after the options (outputs, notes).
  Cli& epilog(std::string text) {
    epilog_ = std::move(text);
    return *this;
  }

  /// @brief Parses argv into the targets. @return nothing when the program should go on; the
  /// exit code otherwise (0 after --help, 2 after an error, which is printed on stderr).
  std::optional<int> parse(int argc, char** argv) {
    for (int i = 1; i < argc; ++i) {
      std::string a = argv[i], value;
      bool has_value = false;
      if (a == "--help" || a == "-h") {
        std::fputs(help().c_str(), stdout);
        return 0;
      }
      if (const auto eq = a.find('='); a.rfind("--", 0) == 0 && eq != std::string::npos) {
        value = a.substr(eq + 1);
        a = a.substr(0, eq);
        has_value = true;
      }
      const auto it =
          std::find_if(opts_.begin(), opts_.end(), [&](const Opt& o) { return o.name == a; });
      if (it == opts_.end())
        return error(
            std::string(a.rfind("--", 0) == 0 ? "unknown option '" : "unknown argument '") + a +
            "' (see --help)");
      if (it->is_flag) {
        if (has_value) return error(a + " takes no value");
      } else if (!has_value) {
        if (i + 1 >= argc) return error(a + " needs a value (" + it->metavar + ")");
        value = argv[++i];
      }
      if (const std::string e = it->set(value); !e.empty()) return error(e);
      it->given = true;
    }
    return std::nullopt;
  }

  /// True when `name` was on the command line.
  bool given(const std::string& name) const {
    for (const auto& o : opts_)
      if (o.name == name) return o.given;
    return false;
  }

  /// Prints "program: message" on stderr. @return 2, the exit code of a usage error.
  int error(const std::string& message) const {
    std::fprintf(stderr, "%s: %s\n", program_.c_str(), message.c_str());
    return 2;
  }

  /// The --help text.
  std::string help() const {
    std::string s = "usage: " + program_ + " [options]\n" + about_ + "\noptions:\n";
    auto line = [&s](std::string head, const std::string& help, const std::string& def) {
      head.resize(std::max<std::size_t>(head.size() + 2, 22), ' ');
      s += head + help + (def.empty() ? "" : " (default " + def + ")") + "\n";
    };
    for (const auto& o : opts_)
      line("  " + o.name + (o.metavar.empty() ? "" : " " + o.metavar), o.help, o.def);
    line("  --help, -h", "this text", "");
    if (!epilog_.empty()) s += epilog_ + (epilog_.back() == '\n' ? "" : "\n");
    return s;
  }

 private:
  struct Opt {
    std::string name, metavar, help, def;
    bool is_flag = false;
    std::function<std::string(const std::string&)> set;  ///< "" or the error
    bool given = false;
  };
  Cli& add(const std::string& name, const std::string& metavar, const std::string& help,
           const std::string& def, std::function<std::string(const std::string&)> set) {
    opts_.push_back(Opt{name, metavar, help, def, false, std::move(set)});
    return *this;
  }
  static std::string range(long long lo, long long hi) {
    if (hi == std::numeric_limits<int>::max()) return ">= " + std::to_string(lo);
    return "in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  }

  std::string program_, about_, epilog_;
  std::vector<Opt> opts_;
};

/// Splits a comma-separated list of numbers ("0.8,0.9,1.0"). @return false when an item is
/// empty, not a finite number or not above `above`; `bad` is then that item.
inline bool number_list(const std::string& list, std::vector<double>& out, std::string& bad,
                        double above = -std::numeric_limits<double>::infinity()) {
  out.clear();
  for (std::size_t b = 0; b <= list.size();) {
    const std::size_t e = std::min(list.find(',', b), list.size());
    const std::string item = list.substr(b, e - b);
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size() || !std::isfinite(v) || !(v > above)) {
      bad = item;
      return false;
    }
    out.push_back(v);
    b = e + 1;
  }
  return true;
}

}  // namespace paper
