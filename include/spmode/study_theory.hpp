#pragma once
// Lattice theory (★) numbers the studies compare against. Separate from study_runs.hpp
// because dispersion.hpp's struct WaveMode and case.hpp's enum WaveMode share one name.
#include <complex>

#include "spmode/physics.hpp"

namespace spmode {

// ω dx / c_s of the 1D longitudinal wave along B (k || B0 || x, fixed h, isothermal,
// METHOD.md §4) at k dx; Im ω > 0 is a growth rate (tensile instability).
std::complex<double> longitudinal_lattice_omega(KernelKind kernel, double hfact, double beta,
                                                double xi, double k_dx);

}  // namespace spmode
