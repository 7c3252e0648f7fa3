#pragma once
// The particle lattices of scene.lattice (cubic, close_packed), which every initial
// condition without a placement of its own uses.
#include <vector>

#include "setup/initial_condition.hpp"

namespace spmode {

// Positions of a lattice filling the box, particle-major with `dim` components.
// Cubic: counts[d] cells of the case's spacing. Close packed (3D): hexagonal close packing
// with rows dy = dx sqrt(3)/2 and layers dz = dx sqrt(6)/3; the box is stretched in y and z
// to the nearest even number of rows and layers so the packing is periodic.
std::vector<double> lattice_positions(SceneConfig& scene);

// The default placement: the lattice, equal masses rho0 V / N, spacing (V / N)^(1/dim),
// masses later scaled to the summation density rho0.
void place_on_lattice(SceneDraft& draft);

// Particles of the lattice, in double so that no count overflows.
double lattice_particle_count(const SceneConfig& scene);

}  // namespace spmode
