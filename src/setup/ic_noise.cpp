// ic = "noise", and [scene.noise] on top of any initial condition: random velocities,
// uniform in [-amplitude, amplitude] on each of the `dim` axis components
// (initial_condition.hpp). ic = "noise" is "uniform" plus noise of amplitude 0.01 by default.
#include <algorithm>
#include <random>

#include "setup/initial_condition.hpp"

namespace spmode {

namespace {

void perturb(SceneDraft& d) {
  const NoiseConfig& noise = d.scene.noise;
  if (!(noise.amplitude > 0)) return;
  std::mt19937_64 rng(noise.seed);
  std::uniform_real_distribution<double> uni(-noise.amplitude, noise.amplitude);
  for (std::size_t a = 0; a < d.count(); ++a)
    for (int k = 0; k < d.dim; ++k) d.v[3 * a + k] += uni(rng);
}

void scales(const CaseConfig& c, double, double& v_pert, double&) {
  v_pert = std::max(v_pert, c.scene.noise.amplitude);
}

schema::Key amplitude_key() {
  schema::Key k;
  k.name = "amplitude";
  k.doc = {.meaning = "uniform random velocity in [−a, a] on each of the `dim` axis components",
           .allowed = "≥ 0; > 0 with ic = \"noise\"",
           .fallback = "0 (off); 0.01 with ic = \"noise\"",
           .type = "number",
           .used_by = "any ic"};
  k.read = [](Section& s, CaseConfig& c) {
    NoiseConfig& nz = c.scene.noise;
    if (c.scene.ic == "noise")
      nz.amplitude = s.number("amplitude", 0.01, kPositive);
    else
      nz.amplitude = s.number("amplitude", 0.0, kNonNegative);
  };
  k.value = [](const CaseConfig& c) { return casetext::fmt_double(c.scene.noise.amplitude); };
  return k;
}

schema::Table table() {
  return {"scene.noise",
          "(any ic; ic = \"noise\" is \"uniform\" plus noise)",
          {amplitude_key(),
           schema::integer("seed", 0, kIntMax,
                           +[](CaseConfig& c) -> std::uint64_t& { return c.scene.noise.seed; },
                           {.meaning = "random seed", .used_by = "any ic"})},
          nullptr};
}

}  // namespace

const InitialConditionType& ic_noise() {
  static const InitialConditionType type{
      .name = "noise", .table = table(), .on_every_ic = true, .perturb = perturb, .scales = scales};
  return type;
}

}  // namespace spmode
