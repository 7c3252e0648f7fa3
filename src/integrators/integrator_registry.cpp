// The registry of integration methods: SPMODE_METHOD_LIST (integrator_options.hpp) with
// each method's registration (integrator_registry.hpp), the option checks shared by all
// methods and make_integrator.
#include "integrators/integrator_registry.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace spmode {

namespace {

struct Entry {
  Method method;
  const char* name;
  const detail::MethodSpec& (*spec)();
};

#define SPMODE_METHOD_ENTRY(name) Entry{Method::name, #name, &detail::name##_method},
constexpr std::array kMethods{SPMODE_METHOD_LIST(SPMODE_METHOD_ENTRY)};
#undef SPMODE_METHOD_ENTRY

#define SPMODE_METHOD_NAME(name) std::string_view(#name),
constexpr std::array kMethodNames{SPMODE_METHOD_LIST(SPMODE_METHOD_NAME)};
#undef SPMODE_METHOD_NAME

// The keys that depend on the method (MethodSpec::keys); all others are used by all.
constexpr std::array<std::string_view, 5> kMethodKeys{"table", "rtol", "atol", "cfl", "fixed_dt"};

const Entry* find(Method m) {
  const auto i = static_cast<std::size_t>(m);
  return i < kMethods.size() ? &kMethods[i] : nullptr;
}

bool contains(std::span<const std::string_view> keys, std::string_view key) {
  return std::find(keys.begin(), keys.end(), key) != keys.end();
}

bool has_fixed_step(const detail::MethodSpec& spec) { return contains(spec.fixed_keys, "fixed_dt"); }

// "\"erk\" or \"leapfrog\"": the methods with a fixed step, for messages.
std::string fixed_step_methods() {
  std::vector<std::string> names;
  for (const Entry& e : kMethods)
    if (has_fixed_step(e.spec())) names.push_back(std::string("\"") + e.name + "\"");
  std::string text;
  for (std::size_t i = 0; i < names.size(); ++i)
    text += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
  return text;
}

void check_options(const IntegratorOptions& o, const Entry& entry) {
  using detail::bad_option;
  if (!(o.rtol > 0.0) || !std::isfinite(o.rtol)) bad_option("rtol", o.rtol, "must be finite and > 0");
  if (!(o.fixed_dt >= 0.0) || !std::isfinite(o.fixed_dt))
    bad_option("fixed_dt", o.fixed_dt, "must be finite and >= 0 (0: adaptive / CFL step)");
  if (!(o.cfl >= 0.0) || !std::isfinite(o.cfl)) bad_option("cfl", o.cfl, "must be finite and >= 0");
  if (o.max_steps <= 0) bad_option("max_steps", static_cast<double>(o.max_steps), "must be > 0");
  if (!(o.min_dt >= 0.0)) bad_option("min_dt", o.min_dt, "must be >= 0");
  // An option the method would ignore is an error, not silently dropped.
  const detail::MethodSpec& spec = entry.spec();
  if (o.fixed_dt > 0.0 && !has_fixed_step(spec))
    bad_option("fixed_dt", o.fixed_dt,
               std::string(entry.name) + " has no fixed step (its error control sets every "
               "step): use method = " + fixed_step_methods() + " for fixed steps, or fixed_dt = 0");
  if (spec.check) spec.check(o);
}

}  // namespace

const char* method_name(Method m) {
  const Entry* e = find(m);
  return e ? e->name : "?";
}

std::optional<Method> method_from_name(std::string_view name) {
  for (const Entry& e : kMethods)
    if (name == e.name) return e.method;
  return std::nullopt;
}

std::span<const std::string_view> method_names() { return kMethodNames; }

std::string_view method_description(Method m) {
  const Entry* e = find(m);
  return e ? e->spec().description : std::string_view("?");
}

bool method_uses_key(const IntegratorOptions& options, std::string_view key) {
  const Entry* e = find(options.method);
  if (!e || !contains(kMethodKeys, key)) return true;
  const detail::MethodSpec& spec = e->spec();
  return contains(options.fixed_dt > 0.0 ? spec.fixed_keys : spec.keys, key);
}

double method_state_copies(const IntegratorOptions& options) {
  const Entry* e = find(options.method);
  if (!e) throw std::invalid_argument("method_state_copies: unknown method");
  return e->spec().state_copies(options);
}

std::unique_ptr<Integrator> make_integrator(const IntegratorOptions& options,
                                            RightHandSide& rhs, double t0,
                                            const std::vector<double>& y0) {
  const Entry* entry = find(options.method);
  if (!entry) throw std::invalid_argument("make_integrator: unknown method");
  check_options(options, *entry);
  if (y0.size() != rhs.layout().size())
    throw std::invalid_argument("make_integrator: state has " + std::to_string(y0.size()) +
                                " values, the RHS layout expects " +
                                std::to_string(rhs.layout().size()));
  return entry->spec().make(options, rhs, t0, y0);
}

namespace detail {

void bad_option(const std::string& key, double value, const std::string& rule) {
  std::ostringstream msg;
  msg << "integrator option '" << key << "' = " << value << ": " << rule;
  throw std::invalid_argument(msg.str());
}

}  // namespace detail
}  // namespace spmode
