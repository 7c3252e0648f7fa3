// Lattice theory numbers for the studies (study_theory.hpp).
#include "studies/study_theory.hpp"

#include "spmode/analysis/dispersion.hpp"

namespace spmode {

std::complex<double> longitudinal_lattice_omega(KernelKind kernel, double hfact, double beta,
                                                double xi, double k_dx) {
  DispersionSetup s;
  s.dim = 1;
  s.dx = 1.0;  // so ω comes out in units of c_s / dx
  s.physics.kernel = kernel;
  s.physics.hfact = hfact;
  s.physics.xi = xi;
  s.physics.cs = 1.0;
  s.beta = beta;
  const DispersionPoint p = lattice_dispersion(s, Eigen::Vector3d(k_dx, 0, 0));
  int best = 0;  // the branch polarised along x (k || B0 || x)
  for (int i = 1; i < 3; ++i)
    if (std::abs(p.modes[i].polarisation[0]) > std::abs(p.modes[best].polarisation[0])) best = i;
  return p.modes[best].omega;
}

std::vector<std::complex<double>> longitudinal_linearised_omegas(const PhysicsOptions& physics, double beta,
                                                                 int nk) {
  DispersionSetup s;
  s.dim = 1;
  s.dx = 1.0;
  s.physics = physics;
  s.physics.cs = 1.0;
  s.beta = beta;
  LinearisationOptions o;
  o.nk = nk;
  const auto points = linearised_dispersion(s, o);
  std::vector<std::complex<double>> out;
  for (const auto& p : points) {
    int best = 0;
    for (int i = 1; i < 3; ++i)
      if (std::abs(p.modes[i].polarisation[0]) > std::abs(p.modes[best].polarisation[0])) best = i;
    out.push_back(p.modes[best].omega);
  }
  return out;
}

}  // namespace spmode
