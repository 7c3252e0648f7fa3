#pragma once
// The registration of an integration method (private): what its file in src/integrators/
// tells the registry (integrator_registry.cpp) about it. Each X(name) of SPMODE_METHOD_LIST
// (include/spmode/integrators/integrator_options.hpp) is defined by detail::name_method().
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "spmode/integrators/integrators.hpp"

namespace spmode::detail {

using IntegratorFactory = std::unique_ptr<Integrator> (*)(const IntegratorOptions& options,
                                                         RightHandSide& rhs, double t0,
                                                         const std::vector<double>& y0);

struct MethodSpec {
  std::string_view description;  // one line
  // The [integrator] keys among table, rtol, atol, cfl, fixed_dt that the method uses with
  // fixed_dt = 0 and with fixed_dt > 0. Without "fixed_dt" in fixed_keys the method has no
  // fixed step, and fixed_dt > 0 is refused.
  std::span<const std::string_view> keys;
  std::span<const std::string_view> fixed_keys;
  IntegratorFactory make;
  // State vectors a run with this method holds at once, the run driver's y and its last
  // good copy included, in units of one ODE state (the memory estimate of a case).
  double (*state_copies)(const IntegratorOptions& options);
  // Checks of the options that only this method has (nullptr: none); throws through
  // bad_option.
  void (*check)(const IntegratorOptions& options) = nullptr;
};

#define SPMODE_METHOD_SPEC(name) const MethodSpec& name##_method();
SPMODE_METHOD_LIST(SPMODE_METHOD_SPEC)
#undef SPMODE_METHOD_SPEC

// Throws std::invalid_argument "integrator option '<key>' = <value>: <rule>".
[[noreturn]] void bad_option(const std::string& key, double value, const std::string& rule);

}  // namespace spmode::detail
