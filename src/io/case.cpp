// Case files: parsing, validation with one clear error per problem, overrides, defaults,
// and the resolved TOML text. The schema is documented key by key in docs/case-files.md.
#include "spmode/io/case.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <numbers>
#include <set>
#include <sstream>
#include <utility>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <toml++/toml.h>

namespace spmode {

namespace {

template <class E>
using NameTable = std::vector<std::pair<std::string_view, E>>;

const NameTable<Scheme> kSchemes{{"spm", Scheme::spm}, {"gspm", Scheme::gspm}};
const NameTable<KernelKind> kKernels{{"cubic", KernelKind::cubic},
                                     {"quintic", KernelKind::quintic},
                                     {"gaussian", KernelKind::gaussian},
                                     {"wendland2", KernelKind::wendland2},
                                     {"wendland4", KernelKind::wendland4}};
const NameTable<XiPolicy> kXiPolicies{{"constant", XiPolicy::constant},
                                      {"beta_ramp", XiPolicy::beta_ramp}};
const NameTable<Induction> kInductions{{"b_over_rho", Induction::b_over_rho},
                                       {"b", Induction::b}};
const NameTable<EosKind> kEos{{"isothermal", EosKind::isothermal},
                              {"adiabatic", EosKind::adiabatic}};
const NameTable<Units> kUnits{{"code", Units::code}, {"gaussian", Units::gaussian}};
const NameTable<Method> kMethods{{"erk", Method::erk},
                                 {"cvode", Method::cvode},
                                 {"leapfrog", Method::leapfrog},
                                 {"bdf", Method::bdf}};
const NameTable<Lattice> kLattices{{"cubic", Lattice::cubic},
                                   {"close_packed", Lattice::close_packed}};
const NameTable<InitialCondition> kInitialConditions{
    {"uniform", InitialCondition::uniform},
    {"pulse", InitialCondition::pulse},
    {"wave", InitialCondition::wave},
    {"shock_tube", InitialCondition::shock_tube},
    {"noise", InitialCondition::noise}};
const NameTable<WaveMode> kWaveModes{
    {"slow", WaveMode::slow}, {"alfven", WaveMode::alfven}, {"fast", WaveMode::fast}};
const NameTable<OutputSchedule> kSchedules{{"count", OutputSchedule::count},
                                           {"interval", OutputSchedule::interval},
                                           {"times", OutputSchedule::times}};
const std::vector<std::string_view> kInterpolations{"point", "linear", "cubic"};
const std::array<std::string_view, kNumBlocks> kBlockNames{"position", "velocity",
                                                           "magnetic", "energy"};

template <class E>
std::string_view name_of(const NameTable<E>& table, E value) {
  for (const auto& [name, v] : table)
    if (v == value) return name;
  return "?";
}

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

// ---- TOML text output -------------------------------------------------------------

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

std::string fmt_bool(bool b) { return b ? "true" : "false"; }

template <class T, class F>
std::string fmt_array(const T& values, std::size_t count, F&& fmt) {
  std::string s = "[";
  for (std::size_t i = 0; i < count; ++i) {
    if (i) s += ", ";
    s += fmt(values[i]);
  }
  return s + "]";
}

// ---- Short messages -----------------------------------------------------------------

// Values and keys in messages are cut after this many bytes of their text.
constexpr std::size_t kShownBytes = 60;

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

// Free text (a file name, an override, a parser's message) for a one-line message: cut
// like a value, control characters shown as '?'.
std::string clip(std::string_view s, std::size_t max = kShownBytes) {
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
void append_repr(std::string& out, const toml::node& node, std::size_t limit) {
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
    if (const std::string* text = override_of(path)) return "--set " + clip(*text);
    if (node && node->source().begin.line > 0)
      return source_name + ":" + std::to_string(node->source().begin.line);
    return source_name;
  }
  // The same for a value cited in another key's message: "line 12" or "--set ...".
  std::string cite(const std::string& path, const toml::node* node) const {
    if (const std::string* text = override_of(path)) return "--set " + clip(*text);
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
      return "must be a number in " + std::string(lo_open ? "(" : "[") + fmt_bound(lo) +
             ", " + fmt_bound(hi) + (hi_open ? ")" : "]");
    if (has_lo) return "must be a number " + std::string(lo_open ? "> " : ">= ") + fmt_bound(lo);
    if (has_hi) return "must be a number " + std::string(hi_open ? "< " : "<= ") + fmt_bound(hi);
    return "must be a finite number";
  }
};

const Range kAny{};
const Range kPositive{0.0, std::numeric_limits<double>::infinity(), true, false};
const Range kNonNegative{0.0, std::numeric_limits<double>::infinity(), false, false};

class Section {
 public:
  Section(Context& ctx, const toml::table* table, const toml::node* table_node,
          std::string path)
      : ctx_(ctx), table_(table), table_node_(table_node), path_(std::move(path)) {}

  const std::string& path() const { return path_; }
  std::string key_path(std::string_view key) const { return path_ + "." + fmt_key(key); }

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
    throw CaseError(where(key) + ": " + key_path(key) + " = " + (n ? repr(*n) : "?") +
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
    auto s = opt_string(key, one_of(names));
    if (!s) return std::nullopt;
    for (const auto& [name, value] : names)
      if (*s == name) return value;
    fail(key, one_of(names));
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
                      repr(v) + ": unknown key; allowed keys in [" + path_ +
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

// ---- Sections ---------------------------------------------------------------------

constexpr std::int64_t kIntMax = std::numeric_limits<std::int64_t>::max();

void read_physics(Section s, CaseConfig& c) {
  PhysicsOptions& p = c.physics;
  p.scheme = s.enumeration("scheme", p.scheme, kSchemes);
  p.kernel = s.enumeration("kernel", p.kernel, kKernels);
  p.hfact = s.number("hfact", p.hfact, {0.0, 10.0, true, false});
  p.fixed_h = s.boolean("fixed_h", p.fixed_h);
  p.h_tolerance = s.number("h_tolerance", p.h_tolerance, {0.0, 1e-2, true, false});
  p.h_max_iterations = static_cast<int>(s.integer("h_max_iterations", p.h_max_iterations, 1, 10000));
  p.xi_policy = s.enumeration("xi_policy", p.xi_policy, kXiPolicies);
  p.xi = s.number("xi", p.xi, {0.0, 2.0});
  if (p.xi_policy != XiPolicy::constant && s.has("xi"))
    s.fail("xi", "not allowed with physics.xi_policy = \"beta_ramp\" (" +
                     s.cite("xi_policy") + "), which sets xi from beta; remove one of them");
  p.eos = s.enumeration("eos", p.eos, kEos);
  p.cs = s.number("cs", p.cs, kPositive);
  // Pressures and speeds use cs^2, which must neither overflow nor underflow.
  if (!(p.cs * p.cs > 0.0 && std::isfinite(p.cs * p.cs)))
    s.fail("cs", "must be a number > 0 whose square cs^2 = " + fmt_double(p.cs * p.cs) +
                     " is a positive finite number");
  p.gamma = s.number("gamma", p.gamma, {1.0, 10.0, true, false});

  PhysicsExtra& x = c.physics_extra;
  x.beta = s.opt_number("beta", kPositive);
  x.b0 = s.opt_number("b0", kNonNegative);
  if (x.beta && x.b0)
    s.fail("b0", "not allowed together with physics.beta (" + s.cite("beta") +
                     "); give the field by one of them");
  if (auto d = s.opt_vector("b_direction", 3, kAny)) {
    x.b_direction = {(*d)[0], (*d)[1], (*d)[2]};
    const double norm = std::hypot(x.b_direction[0], x.b_direction[1], x.b_direction[2]);
    if (!(norm > 0.0 && std::isfinite(norm)))
      s.fail("b_direction", "must be a non-zero 3-vector of finite length");
  }
  x.b_angle = s.opt_number("b_angle", kAny);
  if (x.b_angle && s.has("b_direction"))
    s.fail("b_angle", "not allowed together with physics.b_direction (" +
                          s.cite("b_direction") + "); give one of them");
  x.units = s.enumeration("units", x.units, kUnits);
  x.skin_fraction = s.number("skin_fraction", x.skin_fraction, {0.0, 1.0});

  p.induction = s.enumeration("induction", p.induction, kInductions);
  p.viscosity = s.boolean("viscosity", p.viscosity);
  p.alpha_visc = s.number("alpha_visc", p.alpha_visc, kNonNegative);
  p.beta_visc = s.number("beta_visc", p.beta_visc, kNonNegative);
  p.resistivity = s.boolean("resistivity", p.resistivity);
  p.alpha_resist = s.number("alpha_resist", p.alpha_resist, kNonNegative);
  p.resistivity_switch = s.boolean("resistivity_switch", p.resistivity_switch);
  p.gspm_order = static_cast<int>(
      s.opt_integer("gspm_order", 1, 2, "must be 1 or 2").value_or(p.gspm_order));
  if (auto interp = s.opt_string("gspm_interpolation", one_of(kInterpolations))) {
    if (std::find(kInterpolations.begin(), kInterpolations.end(), *interp) ==
        kInterpolations.end())
      s.fail("gspm_interpolation", one_of(kInterpolations));
    p.gspm_interpolation = *interp;
  }
  s.finish();
}

void read_shock_state(Section s, ShockState& state, const CaseConfig& c) {
  state.rho = s.number("rho", state.rho, kPositive);
  if (c.physics.eos == EosKind::isothermal) {
    const double p_iso = c.physics.cs * c.physics.cs * state.rho;
    // The resolved case writes p, so it must read back (and the scheme needs it > 0).
    if (!(p_iso > 0.0 && std::isfinite(p_iso)))
      s.fail("rho", "gives the isothermal pressure cs^2 rho = " + fmt_double(p_iso) +
                        ", which is not a positive finite number");
    if (auto p = s.opt_number("p", kPositive)) {
      if (std::abs(*p - p_iso) > 1e-12 * p_iso)
        s.fail("p", "must equal cs^2 rho = " + fmt_bound(p_iso) +
                        " for the isothermal EOS (or be left out)");
    }
    state.p = p_iso;
  } else {
    state.p = s.number("p", state.p, kPositive);
  }
  state.v = s.vector3("v", state.v);
  state.B = s.vector3("B", state.B);
  s.finish();
}

void read_scene(Section s, CaseConfig& c) {
  SceneConfig& sc = c.scene;
  if (!s.has("dim")) s.missing("dim", "must be 1, 2 or 3");
  sc.dim = static_cast<int>(*s.opt_integer("dim", 1, 3, "must be 1, 2 or 3"));
  const auto dim = static_cast<std::size_t>(sc.dim);
  const std::string dim_word = std::to_string(sc.dim);

  if (auto v = s.opt_vector("box_min", dim, kAny))
    std::copy(v->begin(), v->end(), sc.box_min.begin());
  if (auto v = s.opt_vector("box_max", dim, kAny))
    std::copy(v->begin(), v->end(), sc.box_max.begin());
  for (std::size_t d = 0; d < dim; ++d)
    if (!(sc.box_max[d] > sc.box_min[d]))
      s.fail(s.has("box_max") ? "box_max" : "box_min",
             "box_max must exceed box_min = " +
                 fmt_array(sc.box_min, dim, fmt_double) + " in every component");

  if (const toml::node* n = s.node("periodic")) {
    const std::string allowed = "must be true, false, or an array of " + dim_word + " booleans";
    if (auto b = n->as_boolean()) {
      sc.periodic = {b->get(), b->get(), b->get()};
    } else if (auto arr = n->as_array(); arr && arr->size() == dim) {
      for (std::size_t d = 0; d < dim; ++d) {
        auto e = arr->get(d)->as_boolean();
        if (!e) s.fail("periodic", allowed);
        sc.periodic[d] = e->get();
      }
    } else {
      s.fail("periodic", allowed);
    }
  }

  if (!s.has("n")) s.missing("n", Section::integer_range(2, 100000000));
  sc.n = static_cast<int>(s.integer("n", 0, 2, 100000000));
  // Finite corners can still give an infinite length (box_max - box_min overflows), and a
  // tiny box a zero spacing; both would make the particle counts below meaningless.
  const char* box_key = s.has("box_max") ? "box_max" : "box_min";
  for (std::size_t d = 0; d < dim; ++d)
    if (!std::isfinite(sc.length(static_cast<int>(d))))
      s.fail(box_key, "the box length along axis " + std::to_string(d) +
                          " (box_max - box_min) is not a finite number");
  sc.dx = sc.length(0) / sc.n;
  if (!(sc.dx > 0.0))
    s.fail("n", "gives the spacing dx = Lx / n = " + fmt_double(sc.dx) +
                    "; the box is too small for a positive spacing");
  sc.counts = {1, 1, 1};
  sc.counts[0] = sc.n;
  for (std::size_t d = 1; d < dim; ++d) {
    const double count = std::round(sc.length(static_cast<int>(d)) / sc.dx);
    if (count < 1.0)
      s.fail(s.has("box_max") ? "box_max" : "n",
             "the box length along axis " + std::to_string(d) + " is below one spacing dx = " +
                 fmt_double(sc.dx));
    // Checked before the conversion to int, which a larger count would overflow.
    if (!(count <= 1e9))
      s.fail(s.has("box_max") ? "box_max" : "n",
             "gives " + fmt_bound(count) + " particles along axis " + std::to_string(d) +
                 "; at most 1e9 are allowed");
    sc.counts[d] = static_cast<int>(count);
  }
  if (static_cast<double>(sc.counts[0]) * sc.counts[1] * sc.counts[2] > 1e9)
    s.fail("n", "gives " + fmt_double(static_cast<double>(sc.counts[0]) * sc.counts[1] *
                                      sc.counts[2]) +
                    " particles; at most 1e9 are allowed");

  sc.lattice = s.enumeration("lattice", sc.lattice, kLattices);
  if (sc.lattice == Lattice::close_packed && sc.dim != 3)
    s.fail("lattice", "\"close_packed\" is allowed only for dim = 3 (here dim = " + dim_word + ")");
  sc.rho0 = s.number("rho0", sc.rho0, kPositive);
  sc.t_end = s.required_number("t_end", kPositive);
  if (!s.has("ic")) s.missing("ic", one_of(kInitialConditions));
  sc.ic = *s.opt_enum("ic", kInitialConditions);

  {
    Section t = s.table("pulse");
    sc.pulse.amplitude = t.number("amplitude", sc.pulse.amplitude, kAny);
    sc.pulse.width = t.number("width", sc.pulse.width, kPositive);
    t.finish();
  }
  {
    Section t = s.table("wave");
    WaveConfig& w = sc.wave;
    w.mode = t.enumeration("mode", w.mode, kWaveModes);
    const std::array<const char*, 3> keys{"kx_index", "ky_index", "kz_index"};
    std::array<int*, 3> targets{&w.kx_index, &w.ky_index, &w.kz_index};
    for (std::size_t d = 0; d < 3; ++d) {
      const std::int64_t hi = d < dim ? sc.counts[d] / 2 : 0;
      std::string allowed = Section::integer_range(0, hi) +
                            (d < dim ? " (at most half the particles along that axis)"
                                     : " (no axis " + std::to_string(d) +
                                           " for dim = " + dim_word + ")");
      if (auto v = t.opt_integer(keys[d], 0, hi, allowed)) *targets[d] = static_cast<int>(*v);
    }
    if (w.kx_index == 0 && w.ky_index == 0 && w.kz_index == 0)
      t.fail(t.has("kx_index") ? "kx_index" : (t.has("ky_index") ? "ky_index" : "kz_index"),
             "at least one of kx_index, ky_index, kz_index must be positive");
    w.amplitude = t.number("amplitude", w.amplitude, {0.0, 1.0, true, false});
    w.standing = t.boolean("standing", w.standing);
    t.finish();
  }
  {
    Section t = s.table("shock_tube");
    ShockTubeConfig& st = sc.shock_tube;
    st.x0 = 0.5 * (sc.box_min[0] + sc.box_max[0]);
    st.x0 = t.number("x0", st.x0, {sc.box_min[0], sc.box_max[0], true, true});
    read_shock_state(t.table("left"), st.left, c);
    read_shock_state(t.table("right"), st.right, c);
    t.finish();
  }
  {
    Section t = s.table("noise");
    NoiseConfig& nz = sc.noise;
    if (sc.ic == InitialCondition::noise) {
      nz.amplitude = t.number("amplitude", 0.01, kPositive);
    } else {
      nz.amplitude = t.number("amplitude", 0.0, kNonNegative);
    }
    nz.seed = static_cast<std::uint64_t>(t.integer("seed", 1, 0, kIntMax));
    t.finish();
  }
  s.finish();
}

// Which [integrator] keys a method uses: table by ERK alone; rtol and atol by the error
// control (adaptive ERK, CVODE, BDF); cfl by the Courant-capped steps (adaptive ERK, the
// leapfrog without fixed_dt); fixed_dt by ERK and the leapfrog; max_steps and min_dt by all.
bool integrator_uses(const IntegratorOptions& in, std::string_view key) {
  const bool fixed = in.fixed_dt > 0.0;
  if (key == "table") return in.method == Method::erk;
  if (key == "rtol" || key == "atol") return in.method != Method::leapfrog && !(in.method == Method::erk && fixed);
  if (key == "cfl") return (in.method == Method::erk || in.method == Method::leapfrog) && !fixed;
  if (key == "fixed_dt") return in.method == Method::erk || in.method == Method::leapfrog;
  return true;
}

// An [integrator] key the chosen method does not use is an error, not silently ignored.
// One exception: keys from the file that a --set of method or fixed_dt made unused
// (switching the integrator on the command line leaves the file's tuning of the other
// method unused, which is the intent). fixed_dt > 0 with CVODE is the integrator's own
// error (integrator_common.cpp); fixed_dt = 0 there is harmless.
void check_integrator_keys_used(Section& s, const IntegratorOptions& in) {
  const bool fixed = in.fixed_dt > 0.0;
  const std::string method = std::string(to_string(in.method)) + (fixed ? " with fixed_dt > 0" : "");
  const bool switched = s.from_override("method") || s.from_override("fixed_dt");
  for (const char* key : {"table", "rtol", "atol", "cfl"}) {
    if (!s.has(key) || integrator_uses(in, key)) continue;
    if (switched && !s.from_override(key)) continue;
    s.fail(key, "is not used by method = " + method + "; remove it, or choose a method that uses it");
  }
}

void read_integrator(Section s, CaseConfig& c) {
  IntegratorOptions& in = c.integrator;
  in.method = s.enumeration("method", in.method, kMethods);
  if (auto table = s.opt_string("table", "must be a non-empty string (an ERK table name)")) {
    if (table->empty()) s.fail("table", "must be a non-empty string (an ERK table name)");
    in.table = *table;
  }
  in.rtol = s.number("rtol", in.rtol, {0.0, 1.0, true, true});
  {
    Section t = s.table("atol");
    for (int b = 0; b < kNumBlocks; ++b) {
      if (auto v = t.opt_number(kBlockNames[b], kPositive)) {
        in.atol[b] = *v;
        c.atol_given[b] = true;
      }
    }
    t.finish();
  }
  in.cfl = s.number("cfl", in.cfl, {0.0, 1.0, true, false});
  in.fixed_dt = s.number("fixed_dt", in.fixed_dt, kNonNegative);
  in.max_steps = static_cast<long>(s.integer("max_steps", in.max_steps, 1, kIntMax));
  in.min_dt = s.number("min_dt", in.min_dt, {0.0, 1.0, true, true});
  check_integrator_keys_used(s, in);
  s.finish();
}

void read_output(Section s, CaseConfig& c) {
  OutputConfig& o = c.output;
  if (auto dir = s.opt_string("dir", "must be a non-empty string (a directory)")) {
    if (dir->empty()) s.fail("dir", "must be a non-empty string (a directory)");
    o.dir = *dir;
  }
  // The schedule: one of count, interval, times. One given by --set replaces the file's
  // (whose schedule keys are then dropped unread); two in the file, or two by --set, are an
  // error.
  std::vector<const char*> in_file, by_set;
  for (const char* key : {"count", "interval", "times"})
    if (s.has(key)) (s.from_override(key) ? by_set : in_file).push_back(key);
  for (const auto* keys : {&in_file, &by_set})
    if (keys->size() > 1)
      s.fail((*keys)[1], std::string("not allowed together with output.") + (*keys)[0] + " (" +
                             s.cite((*keys)[0]) +
                             "); give one of output.count, output.interval, output.times");
  const char* schedule_key = !by_set.empty() ? by_set[0] : !in_file.empty() ? in_file[0] : "";
  const std::string_view key = schedule_key;
  constexpr int kMaxSnapshots = 1000000;
  if (key == "count") {
    o.count = static_cast<int>(s.integer("count", o.count, 1, kMaxSnapshots));
    o.schedule = OutputSchedule::count;
  } else if (key == "interval") {
    o.interval = *s.opt_number("interval", kPositive);
    // output_times() lists every multiple of the interval up to t_end.
    if (c.scene.t_end / o.interval > kMaxSnapshots)
      s.fail("interval", "gives " + fmt_bound(std::floor(c.scene.t_end / o.interval)) +
                             " snapshots up to t_end = " + fmt_bound(c.scene.t_end) +
                             "; at most " + std::to_string(kMaxSnapshots) + " are allowed");
    o.schedule = OutputSchedule::interval;
  } else if (key == "times") {
    const toml::node* n = s.node("times");
    const std::string allowed = "must be a non-empty array of at most " +
                                std::to_string(kMaxSnapshots) +
                                " strictly increasing numbers in [0, t_end = " +
                                fmt_bound(c.scene.t_end) + "]";
    auto arr = n->as_array();
    if (!arr || arr->empty() || arr->size() > static_cast<std::size_t>(kMaxSnapshots))
      s.fail("times", allowed);
    o.times.clear();
    // A long list is shown cut, so the message names the first bad entry.
    const auto bad_entry = [&](std::size_t i, const toml::node& e) {
      s.fail("times", allowed + " (entry " + std::to_string(i + 1) + " = " + repr(e) +
                          " breaks this)");
    };
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const toml::node& e = *arr->get(i);
      double x = 0.0;
      if (auto f = e.as_floating_point())
        x = f->get();
      else if (auto integer = e.as_integer())
        x = static_cast<double>(integer->get());
      else
        bad_entry(i, e);
      if (!(x >= 0.0 && x <= c.scene.t_end) || (!o.times.empty() && !(x > o.times.back())))
        bad_entry(i, e);
      o.times.push_back(x);
    }
    o.schedule = OutputSchedule::times;
  }
  if (const toml::node* n = s.node("fields")) {
    const auto& names = snapshot_field_names();
    const std::string allowed = "must be an array of field names, each " + one_of(names);
    auto arr = n->as_array();
    if (!arr) s.fail("fields", allowed);
    o.fields.clear();
    for (const auto& e : *arr) {
      auto str = e.as_string();
      if (!str || std::find(names.begin(), names.end(), str->get()) == names.end())
        s.fail("fields", allowed);
      o.fields.push_back(str->get());
    }
  }
  o.timeseries = s.boolean("timeseries", o.timeseries);
  o.snapshots = s.boolean("snapshots", o.snapshots);
  s.finish();
}

// ---- Nesting ------------------------------------------------------------------------

// The 1-based line where `text` (TOML) first nests deeper than `limit`, or 0. Depth counts
// the tables, arrays and inline tables around a value, from `base` for the document's
// root: [a.b] is a table at depth 2, a key x in it and `a.b.x = 1` are at depth 3, the
// entries of x = [[1]] at 4 and 5. It reads the text's structure only (strings, comments,
// headers, keys, brackets), in one pass and without recursion, so it runs before the
// parser: toml++ 3.3 builds dotted keys and headers of any depth and then walks the tree
// recursively (update_region_ends() overflowed the stack at 500 000 levels, which fit in a
// 1 MiB file), and so did our repr() for a message at 20 000 levels. Input that is not
// TOML can be miscounted; the parser then rejects it before it reads past that place.
int line_exceeding_nesting(std::string_view text, int base, int limit) {
  const std::size_t n = text.size();
  std::size_t i = 0;
  int line = 1;
  enum class Mode { statement, key, value } mode = Mode::statement;
  int table_depth = base;  // depth of the table the last [header] opened
  int depth = base;        // key: the depth of the key read; value: of the value to read
  struct Open {
    char bracket;  // '[' or '{'
    int depth;     // depth of the array or inline table
  };
  std::vector<Open> open;

  // Steps over the string at text[i]: "...", '...', """...""" or '''...'''.
  const auto skip_string = [&] {
    const char q = text[i];
    const std::string_view triple = q == '"' ? "\"\"\"" : "'''";
    const bool multi = text.substr(i, 3) == triple;
    i += multi ? 3 : 1;
    while (i < n) {
      const char c = text[i];
      if (c == '\n') {
        if (!multi) return;  // unterminated: the parser stops here
        ++line;
      } else if (c == '\\' && q == '"') {
        if (i + 1 < n && text[i + 1] == '\n') ++line;
        ++i;
      } else if (c == q && !multi) {
        ++i;
        return;
      } else if (c == q && text.substr(i, 3) == triple) {
        i += 3;
        for (int extra = 0; extra < 2 && i < n && text[i] == q; ++extra) ++i;  // """a"""""
        return;
      }
      ++i;
    }
  };

  while (i < n) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      ++i;
      if (open.empty()) mode = Mode::statement;
      continue;
    }
    if (c == '#') {
      while (i < n && text[i] != '\n') ++i;
      continue;
    }
    switch (mode) {
      case Mode::statement:
        if (c == ' ' || c == '\t' || c == '\r') {
          ++i;
        } else if (c == '[') {
          // [a.b] or [[a.b]]: each dotted part a table; an array of tables adds its array.
          ++i;
          const bool array = i < n && text[i] == '[';
          int parts = 1;
          while (i < n && text[i] != ']' && text[i] != '\n') {
            if (text[i] == '"' || text[i] == '\'') {
              skip_string();
            } else {
              parts += text[i] == '.';
              ++i;
            }
          }
          table_depth = base + parts + (array ? 1 : 0);
          if (table_depth > limit) return line;
          mode = Mode::value;  // the rest of the line: the parser allows only a comment
          depth = table_depth;
          if (i < n && text[i] == ']') ++i;
          if (array && i < n && text[i] == ']') ++i;
        } else {
          mode = Mode::key;
          depth = table_depth + 1;
          if (depth > limit) return line;
        }
        break;
      case Mode::key:
        if (c == '"' || c == '\'') {
          skip_string();
          break;
        }
        if (c == '.' && ++depth > limit) return line;
        if (c == '=') mode = Mode::value;
        if (c == '}' && !open.empty()) {  // {} or a trailing comma
          depth = open.back().depth;
          open.pop_back();
          mode = Mode::value;
        }
        ++i;
        break;
      case Mode::value:
        if (c == '"' || c == '\'') {
          skip_string();
          break;
        }
        if (c == '[' || c == '{') {
          open.push_back({c, depth});
          if (++depth > limit) return line;
          if (c == '{') mode = Mode::key;
        } else if ((c == ']' || c == '}') && !open.empty()) {
          depth = open.back().depth;
          open.pop_back();
        } else if (c == ',' && !open.empty()) {
          depth = open.back().depth + 1;
          if (open.back().bracket == '{') mode = Mode::key;
        }
        ++i;
        break;
    }
  }
  return 0;
}

// ---- Overrides --------------------------------------------------------------------

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t");
  return std::string(s.substr(b, e - b + 1));
}

// True when `s` is valid UTF-8 without control characters (tab aside), i.e. text a TOML
// basic string can hold after escaping only quotes and backslashes.
bool plain_text(std::string_view s) {
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x80) {
      if ((c < 0x20 && c != '\t') || c == 0x7f) return false;
      ++i;
      continue;
    }
    // Lead byte: the sequence's length and the smallest code point it may encode.
    const int len = c >= 0xF0 && c <= 0xF4 ? 4 : c >= 0xE0 ? 3 : c >= 0xC2 && c < 0xE0 ? 2 : 0;
    if (len == 0 || i + len > s.size()) return false;
    std::uint32_t cp = c & (0x7F >> len);
    for (int k = 1; k < len; ++k) {
      const auto b = static_cast<unsigned char>(s[i + k]);
      if ((b & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (b & 0x3F);
    }
    if ((len == 3 && cp < 0x800) || (len == 4 && (cp < 0x10000 || cp > 0x10FFFF)) ||
        (cp >= 0xD800 && cp <= 0xDFFF))
      return false;
    i += len;
  }
  return true;
}

void apply_override(toml::table& root, const std::string& text, Context& ctx) {
  const std::string shown = "--set " + clip(text);
  if (text.size() > kMaxCaseFileBytes)
    throw CaseError(shown + ": longer than " + std::to_string(kMaxCaseFileBytes) +
                    " bytes, the limit of a case file");
  const auto eq = text.find('=');
  const std::string key = eq == std::string::npos ? std::string() : trim(text.substr(0, eq));
  const std::string value = eq == std::string::npos ? std::string() : trim(text.substr(eq + 1));
  if (key.empty() || value.empty())
    throw CaseError(shown + ": expected section.key=value, e.g. physics.xi=0.5");

  std::vector<std::string> parts;
  for (std::size_t start = 0;;) {
    const auto dot = key.find('.', start);
    parts.push_back(key.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  for (const auto& part : parts) {
    if (part.empty() || part.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-") != std::string::npos)
      throw CaseError(shown + ": key " + fmt_string_short(key) +
                      " must be dotted names of letters, digits, _ and -");
  }
  if (parts.size() < 2)
    throw CaseError(shown + ": key \"" + key + "\" must name a section and a key, e.g. physics.xi");
  const int depth = static_cast<int>(parts.size());
  if (depth > kMaxCaseNesting)
    throw CaseError(shown + ": key nests " + std::to_string(depth) + " tables deep; at most " +
                    std::to_string(kMaxCaseNesting) + " levels are allowed");

  // The value as TOML; a bare word that is not TOML (spm, wendland2) is a string.
  const std::string document = "v = " + value;
  if (line_exceeding_nesting(document, depth - 1, kMaxCaseNesting) != 0)
    throw CaseError(shown + ": the value nests deeper than " + std::to_string(kMaxCaseNesting) +
                    " levels (arrays, inline tables)");
  toml::table parsed;
  try {
    parsed = toml::parse(document, std::string_view("--set"));
  } catch (const toml::parse_error&) {
    if (value.find_first_of("\"'[]{}=#\n") != std::string::npos)
      throw CaseError(shown + ": value " + clip(value) + " is not a valid TOML value");
    // The resolved case writes the word back as a TOML string, which must read back.
    if (!plain_text(value))
      throw CaseError(shown + ": value " + clip(value) +
                      " is neither TOML nor plain text (control characters or invalid UTF-8)");
    parsed.insert_or_assign("v", value);
  }
  // "1\nother = 2" parses, but is not one value.
  if (parsed.size() != 1 || !parsed.get("v"))
    throw CaseError(shown + ": value " + clip(value) + " is not a single TOML value");

  toml::table* table = &root;
  std::string path;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    path += (i ? "." : "") + parts[i];
    toml::node* next = table->get(parts[i]);
    if (!next) {
      table->insert_or_assign(parts[i], toml::table{});
      next = table->get(parts[i]);
      ctx.overridden.emplace(path, text);
    }
    if (!next->is_table())
      throw CaseError(shown + ": " + path + " is not a table, so " + key + " cannot be set");
    table = next->as_table();
  }
  parsed.get("v")->visit([&](const auto& v) { table->insert_or_assign(parts.back(), v); });
  ctx.overridden.insert_or_assign(key, text);
}

CaseConfig build(const toml::table& root, Context& ctx, const std::string& source_name) {
  CaseConfig c;
  c.source_path = source_name;
  for (const auto& [k, v] : root) {
    const std::string key = fmt_key(k.str());
    if (key != "scene" && key != "physics" && key != "integrator" && key != "output")
      throw CaseError(ctx.where(key, &v) + ": " + key + " = " + repr(v) +
                      ": unknown section; allowed sections: scene, physics, integrator, output");
    if (!v.is_table())
      throw CaseError(ctx.where(key, &v) + ": " + key + " = " + repr(v) + ": must be a table ([" +
                      key + "])");
  }
  auto section = [&](const char* name) {
    const toml::node* n = root.get(name);
    return Section(ctx, n ? n->as_table() : nullptr, n, name);
  };
  if (!root.get("scene"))
    throw CaseError(ctx.source_name + ": [scene] is missing: it is required (with dim, n, t_end, ic)");
  read_physics(section("physics"), c);
  read_scene(section("scene"), c);
  read_integrator(section("integrator"), c);
  read_output(section("output"), c);

  // Derived scales that overflow or underflow (e.g. cs = 1e200, beta = 1e-320) would reach
  // the run as inf or 0, and a resolved case holding them would not read back.
  const auto field = c.background_field();
  if (!std::isfinite(std::hypot(field[0], field[1], field[2]))) {
    Section physics = section("physics");
    const double magnitude = c.physics_extra.beta
                                 ? std::sqrt(2.0 * c.background_pressure() / *c.physics_extra.beta)
                                 : c.physics_extra.b0.value_or(0.0) * c.field_to_code();
    physics.fail(physics.has("beta") ? "beta" : "b0",
                 "gives the background field |B0| = " + fmt_double(magnitude) +
                     ", which is not a finite number");
  }
  const auto defaults = default_atol(c);
  for (int b = 0; b < kNumBlocks; ++b) {
    if (c.atol_given[b]) continue;
    if (!(defaults[b] > 0.0 && std::isfinite(defaults[b])))
      throw CaseError(ctx.source_name + ": integrator.atol." + std::string(kBlockNames[b]) +
                      ": its default (rtol * eps * scale, docs/case-files.md) is " +
                      fmt_double(defaults[b]) +
                      ", not a positive finite number; the case's scales overflow or "
                      "underflow, so give integrator.atol." + std::string(kBlockNames[b]));
    c.integrator.atol[b] = defaults[b];
  }
  return c;
}

}  // namespace

// ---- Public API -------------------------------------------------------------------

std::string_view to_string(Scheme v) { return name_of(kSchemes, v); }
std::string_view to_string(KernelKind v) { return name_of(kKernels, v); }
std::string_view to_string(XiPolicy v) { return name_of(kXiPolicies, v); }
std::string_view to_string(Induction v) { return name_of(kInductions, v); }
std::string_view to_string(EosKind v) { return name_of(kEos, v); }
std::string_view to_string(Units v) { return name_of(kUnits, v); }
std::string_view to_string(Method v) { return name_of(kMethods, v); }
std::string_view to_string(Lattice v) { return name_of(kLattices, v); }
std::string_view to_string(InitialCondition v) { return name_of(kInitialConditions, v); }
std::string_view to_string(WaveMode v) { return name_of(kWaveModes, v); }
std::string_view to_string(OutputSchedule v) { return name_of(kSchedules, v); }

const std::vector<std::string>& snapshot_field_names() {
  static const std::vector<std::string> names{
      "coordinates", "velocities", "masses",   "ids",  "smoothing_length", "density",
      "magnetic_field", "pressure", "divb", "divb_err", "internal_energy"};
  return names;
}

std::array<double, 3> PhysicsExtra::unit_direction() const {
  std::array<double, 3> d = b_direction;
  if (b_angle) d = {std::cos(*b_angle), std::sin(*b_angle), 0.0};
  const double norm = std::hypot(d[0], d[1], d[2]);
  return {d[0] / norm, d[1] / norm, d[2] / norm};
}

std::vector<double> OutputConfig::output_times(double t_end) const {
  std::vector<double> t;
  switch (schedule) {
    case OutputSchedule::count:
      for (int i = 0; i <= count; ++i) t.push_back(t_end * i / count);
      break;
    case OutputSchedule::interval:
      for (long i = 0; i * interval <= t_end * (1.0 + 1e-12); ++i) t.push_back(i * interval);
      break;
    case OutputSchedule::times: t = times; break;
  }
  // A run always reaches t_end and writes its final state there, also when t_end is not a
  // multiple of the interval or beyond the last listed time.
  if (t.empty() || t.back() < t_end * (1.0 - 1e-12)) t.push_back(t_end);
  return t;
}

double CaseConfig::field_to_code() const {
  return physics_extra.units == Units::gaussian ? 1.0 / std::sqrt(4.0 * std::numbers::pi) : 1.0;
}

double CaseConfig::background_pressure() const {
  const double c2 = physics.cs * physics.cs;
  return physics.eos == EosKind::isothermal ? c2 * scene.rho0 : scene.rho0 * c2 / physics.gamma;
}

std::array<double, 3> CaseConfig::background_field() const {
  double magnitude = 0.0;
  if (physics_extra.beta)
    magnitude = std::sqrt(2.0 * background_pressure() / *physics_extra.beta);  // beta = 2P/B^2
  else if (physics_extra.b0)
    magnitude = *physics_extra.b0 * field_to_code();
  const auto d = physics_extra.unit_direction();
  return {magnitude * d[0], magnitude * d[1], magnitude * d[2]};
}

std::array<double, kNumBlocks> default_atol(const CaseConfig& c) {
  const auto b = c.background_field();
  const double b0 = std::hypot(b[0], b[1], b[2]);
  const double rho0 = c.scene.rho0;
  const double cf = std::sqrt(c.physics.cs * c.physics.cs + b0 * b0 / rho0);  // fast speed
  double v_pert = 0.0;
  double b_scale = std::max(b0, std::sqrt(rho0) * cf);
  switch (c.scene.ic) {
    case InitialCondition::uniform: break;
    case InitialCondition::noise: break;
    case InitialCondition::pulse: v_pert = std::abs(c.scene.pulse.amplitude); break;
    case InitialCondition::wave: v_pert = c.scene.wave.amplitude * cf; break;
    case InitialCondition::shock_tube:
      v_pert = cf;
      for (const ShockState* s : {&c.scene.shock_tube.left, &c.scene.shock_tube.right})
        b_scale = std::max(b_scale, std::hypot(s->B[0], s->B[1], s->B[2]) * c.field_to_code());
      break;
  }
  v_pert = std::max(v_pert, c.scene.noise.amplitude);
  const double eps = v_pert > 0.0 ? std::min(1.0, v_pert / cf) : 1.0;
  if (c.physics.induction == Induction::b_over_rho) b_scale /= rho0;
  const double r = c.integrator.rtol * eps;
  return {r * c.scene.dx, r * cf, r * b_scale, r * cf * cf};
}

std::string CaseConfig::resolved_toml() const {
  std::ostringstream o;
  const auto dim = static_cast<std::size_t>(scene.dim);
  const auto arr = [&](const std::array<double, 3>& a, std::size_t n) {
    return fmt_array(a, n, fmt_double);
  };
  // (clip(): a newline in the path would end the comment and put the rest in the TOML)
  o << "# Resolved case (every default filled in) from " << clip(source_path, 4096) << "\n\n";
  o << "[scene]\n";
  o << "dim = " << scene.dim << "\n";
  o << "box_min = " << arr(scene.box_min, dim) << "\n";
  o << "box_max = " << arr(scene.box_max, dim) << "\n";
  o << "periodic = " << fmt_array(scene.periodic, dim, fmt_bool) << "\n";
  o << "n = " << scene.n << "\n";
  o << "lattice = " << fmt_string(to_string(scene.lattice)) << "\n";
  o << "rho0 = " << fmt_double(scene.rho0) << "\n";
  o << "t_end = " << fmt_double(scene.t_end) << "\n";
  o << "ic = " << fmt_string(to_string(scene.ic)) << "\n";
  switch (scene.ic) {
    case InitialCondition::pulse:
      o << "\n[scene.pulse]\namplitude = " << fmt_double(scene.pulse.amplitude)
        << "\nwidth = " << fmt_double(scene.pulse.width) << "\n";
      break;
    case InitialCondition::wave:
      o << "\n[scene.wave]\nmode = " << fmt_string(to_string(scene.wave.mode))
        << "\nkx_index = " << scene.wave.kx_index << "\nky_index = " << scene.wave.ky_index
        << "\nkz_index = " << scene.wave.kz_index
        << "\namplitude = " << fmt_double(scene.wave.amplitude)
        << "\nstanding = " << fmt_bool(scene.wave.standing) << "\n";
      break;
    case InitialCondition::shock_tube: {
      const auto state = [&](const ShockState& s) {
        return "{ rho = " + fmt_double(s.rho) + ", p = " + fmt_double(s.p) +
               ", v = " + arr(s.v, 3) + ", B = " + arr(s.B, 3) + " }";
      };
      o << "\n[scene.shock_tube]\nx0 = " << fmt_double(scene.shock_tube.x0)
        << "\nleft = " << state(scene.shock_tube.left)
        << "\nright = " << state(scene.shock_tube.right) << "\n";
      break;
    }
    case InitialCondition::uniform:
    case InitialCondition::noise: break;
  }
  o << "\n[scene.noise]\namplitude = " << fmt_double(scene.noise.amplitude)
    << "\nseed = " << scene.noise.seed << "\n";

  o << "\n[physics]\n";
  o << "scheme = " << fmt_string(to_string(physics.scheme)) << "\n";
  o << "kernel = " << fmt_string(to_string(physics.kernel)) << "\n";
  o << "hfact = " << fmt_double(physics.hfact) << "\n";
  o << "fixed_h = " << fmt_bool(physics.fixed_h) << "\n";
  o << "h_tolerance = " << fmt_double(physics.h_tolerance) << "\n";
  o << "h_max_iterations = " << physics.h_max_iterations << "\n";
  o << "xi_policy = " << fmt_string(to_string(physics.xi_policy)) << "\n";
  if (physics.xi_policy == XiPolicy::constant) o << "xi = " << fmt_double(physics.xi) << "\n";
  o << "eos = " << fmt_string(to_string(physics.eos)) << "\n";
  o << "cs = " << fmt_double(physics.cs) << "\n";
  o << "gamma = " << fmt_double(physics.gamma) << "\n";
  if (physics_extra.beta) o << "beta = " << fmt_double(*physics_extra.beta) << "\n";
  if (physics_extra.b0) o << "b0 = " << fmt_double(*physics_extra.b0) << "\n";
  if (physics_extra.b_angle)
    o << "b_angle = " << fmt_double(*physics_extra.b_angle) << "\n";
  else
    o << "b_direction = " << arr(physics_extra.b_direction, 3) << "\n";
  o << "units = " << fmt_string(to_string(physics_extra.units)) << "\n";
  o << "skin_fraction = " << fmt_double(physics_extra.skin_fraction) << "\n";
  o << "induction = " << fmt_string(to_string(physics.induction)) << "\n";
  o << "viscosity = " << fmt_bool(physics.viscosity) << "\n";
  o << "alpha_visc = " << fmt_double(physics.alpha_visc) << "\n";
  o << "beta_visc = " << fmt_double(physics.beta_visc) << "\n";
  o << "resistivity = " << fmt_bool(physics.resistivity) << "\n";
  o << "alpha_resist = " << fmt_double(physics.alpha_resist) << "\n";
  o << "resistivity_switch = " << fmt_bool(physics.resistivity_switch) << "\n";
  o << "gspm_order = " << physics.gspm_order << "\n";
  o << "gspm_interpolation = " << fmt_string(physics.gspm_interpolation) << "\n";

  o << "\n[integrator]\n";
  o << "method = " << fmt_string(to_string(integrator.method)) << "\n";
  // Only the keys the method uses (a re-read would refuse the others).
  if (integrator_uses(integrator, "table")) o << "table = " << fmt_string(integrator.table) << "\n";
  if (integrator_uses(integrator, "rtol")) {
    o << "rtol = " << fmt_double(integrator.rtol) << "\n";
    o << "atol = {";
    for (int b = 0; b < kNumBlocks; ++b)
      o << (b ? ", " : " ") << kBlockNames[b] << " = " << fmt_double(integrator.atol[b]);
    o << " }\n";
  }
  if (integrator_uses(integrator, "cfl")) o << "cfl = " << fmt_double(integrator.cfl) << "\n";
  if (integrator_uses(integrator, "fixed_dt")) o << "fixed_dt = " << fmt_double(integrator.fixed_dt) << "\n";
  o << "max_steps = " << integrator.max_steps << "\n";
  o << "min_dt = " << fmt_double(integrator.min_dt) << "\n";

  o << "\n[output]\n";
  o << "dir = " << fmt_string(output.dir) << "\n";
  switch (output.schedule) {
    case OutputSchedule::count: o << "count = " << output.count << "\n"; break;
    case OutputSchedule::interval: o << "interval = " << fmt_double(output.interval) << "\n"; break;
    case OutputSchedule::times:
      o << "times = " << fmt_array(output.times, output.times.size(), fmt_double) << "\n";
      break;
  }
  o << "fields = " << fmt_array(output.fields, output.fields.size(),
                                [](const std::string& s) { return fmt_string(s); })
    << "\n";
  o << "timeseries = " << fmt_bool(output.timeseries) << "\n";
  o << "snapshots = " << fmt_bool(output.snapshots) << "\n";
  return o.str();
}

CaseError::CaseError(const std::string& message)
    : std::runtime_error(message.size() <= kMaxCaseMessageBytes
                             ? message
                             : message.substr(0, kMaxCaseMessageBytes - kCutMarker.size()) +
                                   std::string(kCutMarker)) {}

CaseConfig parse_case(std::string_view toml_text, const std::string& source_name,
                      const std::vector<std::string>& overrides) {
  Context ctx;
  ctx.source_name = clip(source_name, 200);
  if (toml_text.size() > kMaxCaseFileBytes)
    throw CaseError(ctx.source_name + ": larger than " + std::to_string(kMaxCaseFileBytes) +
                    " bytes: not a case file");
  if (const int line = line_exceeding_nesting(toml_text, 0, kMaxCaseNesting))
    throw CaseError(ctx.source_name + ":" + std::to_string(line) + ": nested deeper than " +
                    std::to_string(kMaxCaseNesting) +
                    " levels (tables, dotted keys, arrays, inline tables); a case needs at most 5");
  toml::table root;
  try {
    root = toml::parse(toml_text, std::string_view(source_name));
  } catch (const toml::parse_error& e) {
    throw CaseError(ctx.source_name + ":" + std::to_string(e.source().begin.line) +
                    ": TOML syntax error: " + clip(e.description(), 200));
  }
  for (const auto& text : overrides) apply_override(root, text, ctx);
  return build(root, ctx, source_name);
}

CaseConfig load_case(const std::string& path, const std::vector<std::string>& overrides) {
  const std::string shown = clip(path, 200);
  const auto failed = [&](const std::string& what) {
    return CaseError(shown + ": " + what + " (" + std::strerror(errno) + ")");
  };
  // A FIFO blocks here until it has a writer, as for any reader (cat, shells).
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw failed("cannot open the case file");
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw failed("cannot read the case file");
  if (S_ISDIR(st.st_mode)) throw CaseError(shown + ": is a directory, not a case file");
  // At most one byte more than the limit, so /dev/zero or an endless pipe ends at once.
  std::string text;
  text.resize(kMaxCaseFileBytes + 1);
  std::size_t got = 0;
  while (got < text.size()) {
    const ssize_t r = ::read(fd, text.data() + got, text.size() - got);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) throw failed("cannot read the case file");
    if (r == 0) break;
    got += static_cast<std::size_t>(r);
  }
  if (got > kMaxCaseFileBytes)
    throw CaseError(shown + ": larger than " + std::to_string(kMaxCaseFileBytes) +
                    " bytes: not a case file");
  text.resize(got);
  return parse_case(text, path, overrides);
}

}  // namespace spmode
