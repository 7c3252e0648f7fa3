#pragma once
// Standard SPM (METHOD.md §2, docs/spm.md): summation density with fixed or variable h
// (grad-h terms), momentum with the full stress tensor and the Børve–Omang–Trulsen
// correction -xi B (div B), induction in B/rho or B form, isothermal or adiabatic EOS,
// optional Price & Monaghan (2005) artificial viscosity and resistivity.
//
// Implementation: one class template per (kernel, dimension) in src/schemes/spm/spm_impl.hpp, the
// force loop further specialised on whether B, the correction and dissipation are
// present (decided once per evaluation). OpenMP over particles in gather form: each
// particle sums over its own neighbour list and writes only its own outputs, so results
// are bit-identical for any thread count. No allocation inside evaluate() (except when
// the neighbour list is rebuilt, or on the test-only brute-force path).
#include <cstddef>
#include <memory>

#include "spmode/core/rhs.hpp"
#include "spmode/core/scheme.hpp"

namespace spmode {

struct SpmOptions {
  // Test/verification only: find neighbours by the O(N^2) brute_force_neighbours on every
  // evaluation instead of the k-d tree list with a skin.
  bool brute_force_neighbours = false;
  // Test/benchmark only: run the portable (SSE2) density and force loops even where the
  // CPU has AVX-512 (x86-64-v4), whose versions are otherwise taken. The two agree to
  // round-off (FMA contraction, order of the vector sums); each is deterministic.
  bool portable_force_loop = false;
};

// Counters of the last evaluate(), for benchmarks and diagnostics.
struct SpmCounters {
  std::size_t listed_pairs = 0;       // directed neighbour-list entries
  std::size_t force_pairs = 0;        // directed pairs inside the kernel support (force loop)
  std::size_t density_passes = 0;     // neighbour sums per particle summed over particles
  std::size_t neighbour_builds = 0;   // total list builds so far
  int h_rebuild_redos = 0;            // h iterations redone after an h-driven list rebuild
  bool threaded = false;              // the passes ran in OpenMP regions (enough work for it)
};

class SpmRhs : public RightHandSide {
 public:
  virtual const SpmCounters& counters() const = 0;
  // Benchmarks: rebuilds the neighbour list now, at the positions of y and the current h:
  // the build evaluate() makes where the skin is used up (the next evaluate() at y then
  // reuses it). Returns its wall seconds, and those of its binning (wrapping and binning
  // of the cell list, or the k-d tree's construction; 0 for brute force).
  struct Rebuild {
    double seconds = 0.0;
    double binning_seconds = 0.0;
  };
  virtual Rebuild rebuild_neighbours(const double* y) = 0;
};

// Throws std::invalid_argument for a bad setup (see validate_setup).
std::unique_ptr<SpmRhs> make_spm(const SchemeSetup& setup, const SpmOptions& options = {});

// The BOT strength of particle a under a policy (METHOD.md §2): constant -> xi;
// beta_ramp with beta = 2P/B^2 -> 1 (beta < 2), (10 - beta)/8 (2 <= beta < 10), 0 above
// (and 0 for B = 0).
double xi_for(const PhysicsOptions& physics, double pressure, double b_squared);

}  // namespace spmode
