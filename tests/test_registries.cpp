// The case schema (src/io/) agrees with the kernel list (kernel_list.hpp), the scheme list
// (scheme_list.hpp) and the method registry (integrators.hpp): every name parses to its
// value and is written back, every scheme builds a right-hand side through make_rhs, and
// the resolved [integrator] section holds exactly the keys the method uses.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "spmode/core/scheme.hpp"
#include "spmode/integrators/integrators.hpp"
#include "spmode/io/case.hpp"
#include "spmode/kernels/kernels.hpp"
#include "spmode/schemes/gspm/gspm.hpp"
#include "schemes/spm/spm_rhs.hpp"
#include "spmode/setup/scene.hpp"

using namespace spmode;

namespace {

const std::string kScene = "[scene]\ndim = 1\nn = 16\nt_end = 1.0\nic = \"uniform\"\n";

// The [integrator] section of `text` (up to the next section).
std::string integrator_section(const std::string& text) {
  const auto start = text.find("[integrator]");
  REQUIRE(start != std::string::npos);
  return text.substr(start, text.find("\n[", start + 1) - start);
}

}  // namespace

TEST_CASE("every kernel of the list is a case-file kernel") {
  for (KernelKind k : kernel_kinds()) {
    const std::string name(kernel_name(k));
    INFO(name);
    CHECK(to_string(k) == name);
    const CaseConfig c = parse_case(kScene + "[physics]\nkernel = \"" + name + "\"\n", "k.toml");
    CHECK(c.physics.kernel == k);
    CHECK(c.resolved_toml().find("kernel = \"" + name + "\"") != std::string::npos);
  }
}

TEST_CASE("every scheme of the list is a case-file scheme that make_rhs builds") {
  REQUIRE(schemes().size() == scheme_names().size());
  for (std::size_t i = 0; i < schemes().size(); ++i) {
    const std::string name(scheme_names()[i]);
    INFO(name);
    CHECK(to_string(schemes()[i]) == name);
    const CaseConfig c = parse_case(kScene + "[physics]\nscheme = \"" + name + "\"\n", "s.toml");
    REQUIRE(c.physics.scheme == schemes()[i]);
    CHECK(c.resolved_toml().find("scheme = \"" + name + "\"") != std::string::npos);
    // The uniform tube is a steady state of every scheme: make_rhs dispatches to it, and
    // its right-hand side at rest is zero to round-off.
    const Scene scene = build_scene(c);
    const auto rhs = make_rhs(scene.setup);
    CHECK((dynamic_cast<SpmRhs*>(rhs.get()) != nullptr) == (schemes()[i] == Scheme::spm));
    CHECK((dynamic_cast<GspmRhs*>(rhs.get()) != nullptr) == (schemes()[i] == Scheme::gspm));
    std::vector<double> ydot(scene.y0.size(), 1.0);
    REQUIRE(rhs->evaluate(0.0, scene.y0.data(), ydot.data()) == 0);
    double largest = 0.0;
    for (double v : ydot) largest = std::max(largest, std::abs(v));
    CHECK(largest < 1e-12);
  }
}

TEST_CASE("every registered method is a case-file method with the keys it uses") {
  for (std::string_view name : method_names()) {
    for (const char* step : {"", "fixed_dt = 0.01\n"}) {
      const Method m = *method_from_name(name);
      if (*step && !method_uses_key(IntegratorOptions{.method = m, .fixed_dt = 0.01}, "fixed_dt"))
        continue;  // no fixed step
      INFO(name << " " << step);
      const CaseConfig c = parse_case(
          kScene + "[integrator]\nmethod = \"" + std::string(name) + "\"\n" + step, "m.toml");
      CHECK(c.integrator.method == m);
      CHECK(to_string(m) == name);
      const std::string section = integrator_section(c.resolved_toml());
      for (const char* key : {"table", "rtol", "atol", "cfl", "fixed_dt", "max_steps", "min_dt"})
        CHECK_MESSAGE((section.find(std::string("\n") + key + " = ") != std::string::npos) ==
                          method_uses_key(c.integrator, key),
                      key);
    }
  }
}
