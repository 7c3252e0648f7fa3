#pragma once
// Reading one table of a case file: where a value came from (file:line or the --set that
// gave it), ranges of numbers, and Section, which reads typed keys, validates them and
// reports every problem as one CaseError naming where, the key, the value and what is
// allowed (docs/case-files.md, "Errors"). The schema (case_schema.hpp) reads through it.
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <toml++/toml.h>

#include "io/case_text.hpp"
#include "spmode/io/case.hpp"

namespace spmode {

// Enum values by their names in case files, in the order messages list them.
template <class E>
using NameTable = std::vector<std::pair<std::string_view, E>>;

template <class E>
std::string_view name_of(const NameTable<E>& table, E value) {
  for (const auto& [name, v] : table)
    if (v == value) return name;
  return "?";
}

struct Context {
  std::string source_name;  // as messages show it (clipped)
  // Dotted paths set (or tables created) by --set, each with its override's text.
  std::map<std::string, std::string> overridden;

  // The override a path or one of its parent tables came from (nullptr: from the file).
  // The longest match wins: a key set by one override in a table another one created.
  const std::string* override_of(const std::string& path) const {
    const std::string* found = nullptr;
    std::size_t found_size = 0;
    for (const auto& [p, text] : overridden)
      if ((path == p || (path.size() > p.size() && path.compare(0, p.size(), p) == 0 &&
                         path[p.size()] == '.')) &&
          (!found || p.size() > found_size)) {
        found = &text;
        found_size = p.size();
      }
    return found;
  }
  bool from_override(const std::string& path) const { return override_of(path) != nullptr; }

  // Where a value came from: "file:line", or "--set section.key=value" for an override.
  std::string where(const std::string& path, const toml::node* node) const {
    if (const std::string* text = override_of(path)) return "--set " + casetext::clip(*text);
    if (node && node->source().begin.line > 0)
      return source_name + ":" + std::to_string(node->source().begin.line);
    return source_name;
  }
  // The same for a value cited in another key's message: "line 12" or "--set ...".
  std::string cite(const std::string& path, const toml::node* node) const {
    if (const std::string* text = override_of(path)) return "--set " + casetext::clip(*text);
    return "line " + std::to_string(node ? node->source().begin.line : 0);
  }
};

struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false, hi_open = false;

  bool contains(double x) const {
    if (!std::isfinite(x)) return false;
    if (lo_open ? !(x > lo) : !(x >= lo)) return false;
    if (hi_open ? !(x < hi) : !(x <= hi)) return false;
    return true;
  }
  std::string describe() const {
    const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
    if (has_lo && has_hi)
      return "must be a number in " + std::string(lo_open ? "(" : "[") + casetext::fmt_bound(lo) +
             ", " + casetext::fmt_bound(hi) + (hi_open ? ")" : "]");
    if (has_lo) return "must be a number " + std::string(lo_open ? "> " : ">= ") + casetext::fmt_bound(lo);
    if (has_hi) return "must be a number " + std::string(hi_open ? "< " : "<= ") + casetext::fmt_bound(hi);
    return "must be a finite number";
  }
};

inline const Range kAny{};
inline const Range kPositive{0.0, std::numeric_limits<double>::infinity(), true, false};
inline const Range kNonNegative{0.0, std::numeric_limits<double>::infinity(), false, false};

class Section {
 public:
  Section(Context& ctx, const toml::table* table, const toml::node* table_node,
          std::string path)
      : ctx_(ctx), table_(table), table_node_(table_node), path_(std::move(path)) {}

  const std::string& path() const { return path_; }
  std::string key_path(std::string_view key) const { return path_ + "." + casetext::fmt_key(key); }

  // The node of a key (nullptr when absent); marks the key as known.
  const toml::node* node(std::string_view key) {
    known_.insert(std::string(key));
    return table_ ? table_->get(key) : nullptr;
  }
  bool has(std::string_view key) { return node(key) != nullptr; }

  std::string where(std::string_view key) {
    return ctx_.where(key_path(key), node(key));
  }
  // Where another key's message cites this key: "line 12" or "--set ...".
  std::string cite(std::string_view key) { return ctx_.cite(key_path(key), node(key)); }
  bool from_override(std::string_view key) const { return ctx_.from_override(key_path(key)); }

  [[noreturn]] void fail(std::string_view key, const std::string& allowed) {
    const toml::node* n = node(key);
    throw CaseError(where(key) + ": " + key_path(key) + " = " + (n ? casetext::repr(*n) : "?") +
                    ": " + allowed);
  }
  [[noreturn]] void missing(std::string_view key, const std::string& allowed) {
    throw CaseError(ctx_.where(path_, table_node_) + ": " + key_path(key) +
                    " is missing: it is required and " + allowed);
  }

  // A sub-table (absent: an empty section).
  Section table(std::string_view key) {
    const toml::node* n = node(key);
    if (n && !n->is_table()) fail(key, "must be a table");
    return Section(ctx_, n ? n->as_table() : nullptr, n, key_path(key));
  }

  std::optional<double> opt_number(std::string_view key, const Range& range) {
    const toml::node* n = node(key);
    if (!n) return std::nullopt;
    double x;
    if (auto f = n->as_floating_point())
      x = f->get();
    else if (auto i = n->as_integer())
      x = static_cast<double>(i->get());
    else
      fail(key, range.describe());
    if (!range.contains(x)) fail(key, range.describe());
    return x;
  }
  double number(std::string_view key, double fallback, const Range& range) {
    return opt_number(key, range).value_or(fallback);
  }
  double required_number(std::string_view key, const Range& range) {
    if (!has(key)) missing(key, range.describe());
    return *opt_number(key, range);
  }

  std::optional<std::int64_t> opt_integer(std::string_view key, std::int64_t lo,
                                          std::int64_t hi, const std::string& allowed) {
    const toml::node* n = node(key);
    if (!n) return std::nullopt;
    auto i = n->as_integer();
    if (!i || i->get() < lo || i->get() > hi) fail(key, allowed);
    return i->get();
  }
  static std::string integer_range(std::int64_t lo, std::int64_t hi) {
    if (hi == std::numeric_limits<std::int64_t>::max())
      return "must be an integer >= " + std::to_string(lo);
    return "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  }
  std::int64_t integer(std::string_view key, std::int64_t fallback, std::int64_t lo,
                       std::int64_t hi) {
    return opt_integer(key, lo, hi, integer_range(lo, hi)).value_or(fallback);
  }

  bool boolean(std::string_view key, bool fallback) {
    const toml::node* n = node(key);
    if (!n) return fallback;
    auto b = n->as_boolean();
    if (!b) fail(key, "must be true or false");
    return b->get();
  }

  std::optional<std::string> opt_string(std::string_view key, const std::string& allowed) {
    const toml::node* n = node(key);
    if (!n) return std::nullopt;
    auto s = n->as_string();
    if (!s) fail(key, allowed);
    return s->get();
  }

  template <class E>
  std::optional<E> opt_enum(std::string_view key, const NameTable<E>& names) {
    auto s = opt_string(key, casetext::one_of(names));
    if (!s) return std::nullopt;
    for (const auto& [name, value] : names)
      if (*s == name) return value;
    fail(key, casetext::one_of(names));
  }
  template <class E>
  E enumeration(std::string_view key, E fallback, const NameTable<E>& names) {
    return opt_enum(key, names).value_or(fallback);
  }

  // An array of exactly `size` numbers, each in `range`.
  std::optional<std::vector<double>> opt_vector(std::string_view key, std::size_t size,
                                                const Range& range) {
    const toml::node* n = node(key);
    if (!n) return std::nullopt;
    const std::string allowed = "must be an array of " + std::to_string(size) +
                                (size == 1 ? " number" : " numbers") +
                                (range.describe() == kAny.describe()
                                     ? ""
                                     : " (each " + range.describe().substr(5) + ")");
    auto arr = n->as_array();
    if (!arr || arr->size() != size) fail(key, allowed);
    std::vector<double> out;
    for (const auto& e : *arr) {
      double x;
      if (auto f = e.as_floating_point())
        x = f->get();
      else if (auto i = e.as_integer())
        x = static_cast<double>(i->get());
      else
        fail(key, allowed);
      if (!range.contains(x)) fail(key, allowed);
      out.push_back(x);
    }
    return out;
  }
  std::array<double, 3> vector3(std::string_view key, std::array<double, 3> fallback) {
    auto v = opt_vector(key, 3, kAny);
    if (!v) return fallback;
    return {(*v)[0], (*v)[1], (*v)[2]};
  }

  // Every key of the table must have been asked for.
  void finish() {
    if (!table_) return;
    for (const auto& [k, v] : *table_) {
      const std::string key(k.str());
      if (known_.count(key)) continue;
      std::string allowed;
      for (const auto& name : known_) allowed += (allowed.empty() ? "" : ", ") + name;
      throw CaseError(ctx_.where(key_path(key), &v) + ": " + key_path(key) + " = " +
                      casetext::repr(v) + ": unknown key; allowed keys in [" + path_ +
                      "]: " + allowed);
    }
  }

 private:
  Context& ctx_;
  const toml::table* table_;
  const toml::node* table_node_;
  std::string path_;
  std::set<std::string> known_;
};

inline constexpr std::int64_t kIntMax = std::numeric_limits<std::int64_t>::max();

}  // namespace spmode
