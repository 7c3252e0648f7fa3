// ic = "pulse": the Iwasaki pulse v_x = amplitude exp(-(x / (width h0))^2), h0 = hfact dx,
// on the lattice (initial_condition.hpp).
#include <cmath>

#include "setup/initial_condition.hpp"

namespace spmode {

namespace {

void perturb(SceneDraft& d) {
  const PulseConfig& pulse = d.scene.pulse;
  const double w = pulse.width * d.out.h0;
  for (std::size_t a = 0; a < d.count(); ++a) {
    const double xa = d.x[a * d.dim];
    d.v[3 * a] = pulse.amplitude * std::exp(-(xa / w) * (xa / w));
  }
}

void scales(const CaseConfig& c, double, double& v_pert, double&) {
  v_pert = std::abs(c.scene.pulse.amplitude);
}

schema::Table table() {
  using schema::number;
  return {
      "scene.pulse",
      "(ic = \"pulse\": Iwasaki pulse v_x = amplitude · exp(−(x/(width·h0))²), h0 = hfact·dx)",
      {number("amplitude", kAny, +[](CaseConfig& c) -> double& { return c.scene.pulse.amplitude; },
              {.meaning = "velocity amplitude (code units)", .used_by = "ic = pulse"}),
       number("width", kPositive, +[](CaseConfig& c) -> double& { return c.scene.pulse.width; },
              {.meaning = "width in units of h0", .used_by = "ic = pulse"})},
      nullptr};
}

}  // namespace

const InitialConditionType& ic_pulse() {
  static const InitialConditionType type{
      .name = "pulse", .table = table(), .perturb = perturb, .scales = scales};
  return type;
}

}  // namespace spmode
