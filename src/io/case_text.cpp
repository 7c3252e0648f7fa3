// Text of case files and of their messages (case_text.hpp).
#include "io/case_text.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <toml++/toml.h>

namespace spmode::casetext {

namespace {

std::size_t utf8_characters(std::string_view s) {
  std::size_t n = 0;
  for (char c : s) n += (static_cast<unsigned char>(c) & 0xC0) != 0x80;
  return n;
}

constexpr std::string_view kEllipsis = "\xE2\x80\xA6";  // U+2026, in UTF-8

// `s` cut after about kShownBytes bytes (never inside a UTF-8 sequence), or "" if short.
std::string_view shown_part(std::string_view s) {
  if (s.size() <= kShownBytes) return s;
  std::size_t cut = kShownBytes;
  while (cut > 0 && (static_cast<unsigned char>(s[cut]) & 0xC0) == 0x80) --cut;
  return s.substr(0, cut);
}

}  // namespace

std::string fmt_double(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[40];
  const auto end = std::to_chars(buf, buf + sizeof buf, x).ptr;  // shortest exact round trip
  std::string s(buf, end);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

std::string fmt_string(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {  // TOML forbids them raw
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

// Free text (a file name, an override, a parser's message) for a one-line message: cut
// like a value, control characters shown as '?'.
std::string clip(std::string_view s, std::size_t max) {
  std::string out;
  const std::string_view part = s.size() <= max ? s : shown_part(s.substr(0, max + 1));
  for (char c : part) out += static_cast<unsigned char>(c) < 0x20 || c == 0x7f ? '?' : c;
  if (part.size() < s.size())
    out += std::string(kEllipsis) + " (" + std::to_string(utf8_characters(s)) + " characters)";
  return out;
}

// A string value in a message: "abc" or, when long, "abc…" (N characters).
std::string fmt_string_short(std::string_view s) {
  const std::string_view part = shown_part(s);
  if (part.size() == s.size()) return fmt_string(s);
  return fmt_string(std::string(part) + std::string(kEllipsis)) + " (" +
         std::to_string(utf8_characters(s)) + " characters)";
}

// A key in a message: bare when TOML allows it bare, else quoted (so a key holding dots,
// quotes or newlines reads unambiguously on one line), and cut when long.
std::string fmt_key(std::string_view key) {
  const bool bare =
      !key.empty() &&
      key.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-") ==
          std::string_view::npos;
  if (bare && key.size() <= kShownBytes) return std::string(key);
  return fmt_string_short(key);
}

// A value as the message shows it: strings in double quotes, arrays [a, b], tables
// { key = value, ... }, appended to `out` and cut (", ...") once `out` passes `limit`
// bytes, so a huge array or a long string gives a short message.
static void append_repr(std::string& out, const toml::node& node, std::size_t limit) {
  if (auto s = node.as_string()) {
    out += fmt_string_short(s->get());
  } else if (auto arr = node.as_array()) {
    out += "[";
    for (std::size_t i = 0; i < arr->size(); ++i) {
      if (i) out += ", ";
      if (out.size() > limit) {
        out += "... (" + std::to_string(arr->size()) + " entries)";
        break;
      }
      append_repr(out, *arr->get(i), limit);
    }
    out += "]";
  } else if (auto table = node.as_table()) {
    out += "{";
    bool first = true;
    for (const auto& [k, v] : *table) {
      out += first ? " " : ", ";
      if (out.size() > limit) {
        out += "...";
        break;
      }
      out += fmt_key(k.str()) + " = ";
      append_repr(out, v, limit);
      first = false;
    }
    out += " }";
  } else if (auto f = node.as_floating_point()) {
    out += fmt_double(f->get());
  } else {
    std::ostringstream os;
    node.visit([&](const auto& v) { os << v; });
    out += clip(os.str());
  }
}

std::string repr(const toml::node& node) {
  std::string out;
  append_repr(out, node, kShownBytes);
  return out;
}

std::string fmt_bound(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.15g", x);
  return buf;
}

}  // namespace spmode::casetext
