#pragma once
// Text of case files and of their messages: TOML values as the resolved case writes them,
// and values, keys and free text shortened for a one-line CaseError (docs/case-files.md,
// "Limits").
#include <cstddef>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <toml++/toml.h>

namespace spmode::casetext {

// Shortest text that reads back to the same double; "nan", "inf", "-inf"; always with a
// '.' or an exponent, so that TOML reads it as a float.
std::string fmt_double(double x);
// A TOML basic string in double quotes, with escapes.
std::string fmt_string(std::string_view s);
inline std::string fmt_bool(bool b) { return b ? "true" : "false"; }
// A bound in a message ("%.15g").
std::string fmt_bound(double x);

template <class T, class F>
std::string fmt_array(const T& values, std::size_t count, F&& fmt) {
  std::string s = "[";
  for (std::size_t i = 0; i < count; ++i) {
    if (i) s += ", ";
    s += fmt(values[i]);
  }
  return s + "]";
}

// Values and keys in messages are cut after this many bytes of their text.
inline constexpr std::size_t kShownBytes = 60;

// Free text (a file name, an override, a parser's message) for a one-line message: cut
// like a value, control characters shown as '?'.
std::string clip(std::string_view s, std::size_t max = kShownBytes);
// A string value in a message: "abc" or, when long, "abc…" (N characters).
std::string fmt_string_short(std::string_view s);
// A key in a message: bare when TOML allows it bare, else quoted, and cut when long.
std::string fmt_key(std::string_view key);
// A value as a message shows it, cut when long (arrays "[0, 1, ... (N entries)]").
std::string repr(const toml::node& node);

// "must be one of a, b, c" for a list of names, or of (name, value) pairs.
template <class Names>
std::string one_of(const Names& names) {
  std::string s = "must be one of ";
  bool first = true;
  for (const auto& entry : names) {
    if (!first) s += ", ";
    if constexpr (requires { entry.first; })
      s += entry.first;
    else
      s += entry;
    first = false;
  }
  return s;
}

}  // namespace spmode::casetext
