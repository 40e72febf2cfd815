// SPDX-License-Identifier: MIT
// Splits the lines of a PSS/E RAW file into fields and reads typed fields of one record.
//
// Every error is a LoadError that names the source, the 1-based line, the section and the
// field (its position and PSS/E name); the field rules are in docs/psse-raw.md.
#pragma once

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "gridshield/core/error.hpp"

namespace gridshield::power::detail {

/// One field of a record line: its text and whether it was present (empty = default).
struct RawField {
  std::string text;
  bool empty = true;
};

inline std::string trim_copy(std::string_view s) {
  std::size_t a = 0, b = s.size();
  while (a < b && (s[a] == ' ' || s[a] == '\t')) ++a;
  while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\t')) --b;
  return std::string(s.substr(a, b - a));
}

/// Splits one record line into fields: commas or blanks separate, quotes ('..' or "..") group,
/// '/' outside quotes starts a comment, two commas in a row give an empty (default) field.
inline std::vector<RawField> split_raw_line(std::string_view s, const std::string& where) {
  std::vector<RawField> out;
  std::size_t i = 0;
  bool expect_field = true;  // true at line start and right after a comma
  while (i < s.size()) {
    const char c = s[i];
    if (c == ' ' || c == '\t') {
      ++i;
      continue;
    }
    if (c == '/') break;
    if (c == ',') {
      if (expect_field) out.push_back(RawField{});
      expect_field = true;
      ++i;
      continue;
    }
    RawField f;
    f.empty = false;
    if (c == '\'' || c == '"') {
      // A doubled quote inside a quoted string stands for the quote itself ('1'' DROP').
      std::string q;
      std::size_t k = i + 1;
      for (;;) {
        const std::size_t close = s.find(c, k);
        if (close == std::string_view::npos)
          throw LoadError(where + ": unterminated quoted string starting at column " +
                          std::to_string(i + 1));
        q.append(s.substr(k, close - k));
        if (close + 1 < s.size() && s[close + 1] == c) {
          q.push_back(c);
          k = close + 2;
          continue;
        }
        i = close + 1;
        break;
      }
      f.text = trim_copy(q);
    } else {
      const std::size_t start = i;
      while (i < s.size() && s[i] != ',' && s[i] != ' ' && s[i] != '\t' && s[i] != '/') ++i;
      f.text = std::string(s.substr(start, i - start));
    }
    out.push_back(std::move(f));
    expect_field = false;
  }
  return out;
}

/// Reads typed fields of one record, naming source, line, section and field on error.
class RawRecord {
 public:
  RawRecord(std::vector<RawField> fields, const std::string& source, int line,
            std::string_view section)
      : f_(std::move(fields)), source_(source), line_(line), section_(section) {}

  [[nodiscard]] std::size_t size() const noexcept { return f_.size(); }
  /// 1-based line of the record in the source.
  [[nodiscard]] int line() const noexcept { return line_; }
  [[nodiscard]] bool has(std::size_t k) const noexcept { return k < f_.size() && !f_[k].empty; }

  [[nodiscard]] std::string where(std::size_t k, std::string_view name) const {
    return source_ + ":" + std::to_string(line_) + ": " + std::string(section_) +
           " record, field " + std::to_string(k + 1) + " (" + std::string(name) + ")";
  }

  [[nodiscard]] double real(std::size_t k, std::string_view name,
                            std::optional<double> def = std::nullopt) const {
    if (!has(k)) {
      if (def) return *def;
      throw_missing(k, name);
    }
    std::string t = f_[k].text;
    for (char& ch : t)
      if (ch == 'D' || ch == 'd') ch = 'E';  // Fortran double-precision exponent
    const char* b = t.data();
    const char* e = t.data() + t.size();
    if (b != e && *b == '+') ++b;
    double v = 0.0;
    const auto r = std::from_chars(b, e, v);
    if (r.ec != std::errc() || r.ptr != e || b == e)
      throw LoadError(where(k, name) + ": not a number: '" + f_[k].text + "'");
    if (!std::isfinite(v)) throw LoadError(where(k, name) + ": not finite: '" + f_[k].text + "'");
    return v;
  }

  [[nodiscard]] int integer(std::size_t k, std::string_view name,
                            std::optional<int> def = std::nullopt) const {
    if (!has(k)) {
      if (def) return *def;
      throw_missing(k, name);
    }
    const std::string& t = f_[k].text;
    const char* b = t.data();
    const char* e = t.data() + t.size();
    if (b != e && *b == '+') ++b;
    int v = 0;
    const auto r = std::from_chars(b, e, v);
    if (r.ec == std::errc() && r.ptr == e && b != e) return v;
    // Some writers print integers as reals ("1.0"): accept exact integral values only.
    const double d = real(k, name);
    if (d != std::floor(d) || std::fabs(d) > 2.0e9)
      throw LoadError(where(k, name) + ": not an integer: '" + t + "'");
    return static_cast<int>(d);
  }

  [[nodiscard]] std::string text(std::size_t k, std::string_view name,
                                 std::optional<std::string> def = std::nullopt) const {
    if (!has(k)) {
      if (def) return *def;
      throw LoadError(where(k, name) + ": missing");
    }
    return f_[k].text;
  }

  [[nodiscard]] int bus_number(std::size_t k, std::string_view name,
                               bool allow_negative = false) const {
    int v = integer(k, name);
    if (allow_negative && v < 0) v = -v;
    if (v < 1 || v > 999997)
      throw LoadError(where(k, name) + ": bus number " + std::to_string(v) + " outside 1..999997");
    return v;
  }

 private:
  [[noreturn]] void throw_missing(std::size_t k, std::string_view name) const {
    throw LoadError(where(k, name) + ": missing (record has " + std::to_string(f_.size()) +
                    " fields)");
  }

  std::vector<RawField> f_;
  const std::string& source_;
  int line_;
  std::string_view section_;
};

/// Line cursor over the text; handles \n, \r\n and \r endings and counts lines from 1.
class RawLines {
 public:
  explicit RawLines(std::string_view text) : text_(text) {}
  bool next(std::string_view& out) {
    if (pos_ >= text_.size()) return false;
    std::size_t e = pos_;
    while (e < text_.size() && text_[e] != '\n' && text_[e] != '\r') ++e;
    out = text_.substr(pos_, e - pos_);
    if (e < text_.size() && text_[e] == '\r' && e + 1 < text_.size() && text_[e + 1] == '\n')
      pos_ = e + 2;
    else
      pos_ = e + 1;
    ++line_;
    return true;
  }
  [[nodiscard]] int line() const noexcept { return line_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  int line_ = 0;
};

/// True for a section terminator ("0 / End of ...") or the end-of-data mark "Q".
inline bool raw_is_terminator(const std::vector<RawField>& f, bool& is_q) {
  is_q = false;
  if (f.empty() || f[0].empty) return false;
  if (f[0].text == "Q" || f[0].text == "q") {
    is_q = true;
    return true;
  }
  return f[0].text == "0" && (f.size() == 1 || f[1].empty);
}

/// Short decimal form of a bound for messages (1000, 0.5, 1e+05).
inline std::string raw_num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

inline std::string rstrip(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.pop_back();
  return s;
}

}  // namespace gridshield::power::detail
