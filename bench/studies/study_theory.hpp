#pragma once
// Lattice theory (★) numbers the studies compare against (a thin layer over
// dispersion.hpp that keeps Eigen out of the study programs).
#include <complex>
#include <vector>

#include "spmode/core/physics.hpp"

namespace spmode {

// ω dx / c_s of the 1D longitudinal wave along B (k || B0 || x, fixed h, isothermal,
// docs/method.md §4) at k dx; Im ω > 0 is a growth rate (tensile instability).
std::complex<double> longitudinal_lattice_omega(KernelKind kernel, double hfact, double beta,
                                                double xi, double k_dx);

// The same branch from the linearised right-hand side of `physics` (any scheme, e.g. GSPM;
// make_rhs through linearised_dispersion) on a periodic chain of 2 nk particles, at
// k dx = pi m / nk, m = 1..nk: complex ω dx / c_s (Im ω < 0: damping), index m - 1.
std::vector<std::complex<double>> longitudinal_linearised_omegas(const PhysicsOptions& physics, double beta,
                                                                 int nk);

}  // namespace spmode
