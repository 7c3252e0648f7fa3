// The particle lattices (lattice.hpp).
#include "setup/lattice.hpp"

#include <algorithm>
#include <cmath>

namespace spmode {

std::vector<double> lattice_positions(SceneConfig& scene) {
  const int dim = scene.dim;
  std::vector<double> x;
  if (scene.lattice == Lattice::close_packed) {
    const double dx = scene.dx;
    const double dy = dx * std::sqrt(3.0) / 2.0, dz = dx * std::sqrt(6.0) / 3.0;
    auto even_count = [](double len, double d) {
      return std::max(2, 2 * static_cast<int>(std::lround(len / d / 2.0)));
    };
    scene.counts = {scene.n, even_count(scene.length(1), dy), even_count(scene.length(2), dz)};
    scene.box_max[1] = scene.box_min[1] + scene.counts[1] * dy;
    scene.box_max[2] = scene.box_min[2] + scene.counts[2] * dz;
    for (int k = 0; k < scene.counts[2]; ++k)
      for (int j = 0; j < scene.counts[1]; ++j)
        for (int i = 0; i < scene.counts[0]; ++i) {
          x.push_back(scene.box_min[0] + dx * (i + 0.25 + 0.5 * (j % 2) + 0.5 * (k % 2)));
          x.push_back(scene.box_min[1] + dy * (j + 0.25 + (k % 2) / 3.0));
          x.push_back(scene.box_min[2] + dz * (k + 0.5));
        }
    return x;
  }
  std::array<double, 3> spacing{};
  for (int d = 0; d < 3; ++d) spacing[d] = scene.length(d) / scene.counts[d];
  for (int k = 0; k < scene.counts[2]; ++k)
    for (int j = 0; j < scene.counts[1]; ++j)
      for (int i = 0; i < scene.counts[0]; ++i) {
        const int idx[3] = {i, j, k};
        for (int d = 0; d < dim; ++d) x.push_back(scene.box_min[d] + spacing[d] * (idx[d] + 0.5));
      }
  return x;
}

void place_on_lattice(SceneDraft& d) {
  d.x = lattice_positions(d.scene);
  const std::size_t n = d.count();
  double volume = 1;
  for (int k = 0; k < d.dim; ++k) volume *= d.scene.length(k);
  d.mass = d.scene.rho0 * volume / static_cast<double>(n);
  d.dx = std::pow(volume / static_cast<double>(n), 1.0 / d.dim);
  d.normalise_density = true;
}

double lattice_particle_count(const SceneConfig& s) {
  if (s.lattice == Lattice::close_packed) {
    // Rows dy = dx sqrt(3)/2 and layers dz = dx sqrt(6)/3, rounded to even counts.
    const double dx = s.length(0) / s.n;
    auto even = [](double len, double d) { return std::max(2.0, 2 * std::round(len / d / 2.0)); };
    return s.n * even(s.length(1), dx * std::sqrt(3.0) / 2) * even(s.length(2), dx * std::sqrt(6.0) / 3);
  }
  return static_cast<double>(s.counts[0]) * s.counts[1] * s.counts[2];
}

}  // namespace spmode
