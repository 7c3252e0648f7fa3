#pragma once
// Scenes: the particles, box and initial state that a case file describes (cases/*.toml,
// docs/case-files.md), ready for make_rhs() and an integrator.
#include <array>
#include <vector>

#include "spmode/io/case.hpp"
#include "spmode/core/scheme.hpp"
#include "spmode/core/state.hpp"

namespace spmode {

struct Scene {
  SchemeSetup setup;       // box, masses, h0, physics
  StateLayout layout;
  std::vector<double> y0;  // initial flat state (state.hpp)
  double dx = 0;           // particle spacing along x (mean, for close packing)
  double h0 = 0;           // hfact * dx
  double p0 = 0;           // background pressure
  std::array<double, 3> b0{};  // background field, code units
};

// Builds the scene of a case. On a uniform periodic lattice the masses are scaled so that
// the SPH summation density equals scene.rho0 (the linear analysis assumes rho0 is the
// lattice's own summation density, docs/method.md §4); shock tubes keep equal masses with the
// spacing set by each side's density. Throws CaseError for a scene that cannot be built.
Scene build_scene(const CaseConfig& config);

// The number of particles build_scene makes for a scene, in double so that no count
// overflows (the memory estimate uses it before building anything).
double scene_particle_count(const SceneConfig& scene);

// The continuum ideal-MHD eigenmode of `mode` for wavevector k (code units): the unit
// displacement direction and the phase speed omega/|k| (docs/method.md §4 with g -> -k, M -> 0).
struct WaveEigenmode {
  std::array<double, 3> displacement{};
  double phase_speed = 0;
};
WaveEigenmode continuum_eigenmode(WaveMode mode, const std::array<double, 3>& k,
                                  const std::array<double, 3>& b0, double cs, double rho0);

}  // namespace spmode
