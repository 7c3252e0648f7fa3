#pragma once
// The SPM right-hand side's private interface (include/spmode/schemes/spm/spm.hpp is the
// public one): the options, counters and list rebuild that tests and benchmarks use, and
// the class the implementation (spm_impl.hpp) derives from. Reached from src/.
#include <cstddef>
#include <memory>

#include "spmode/core/rhs.hpp"
#include "spmode/core/scheme.hpp"
#include "spmode/schemes/spm/spm.hpp"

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

// make_spm with options, and the SPM class's own interface. Throws std::invalid_argument
// for a bad setup (see validate_setup).
std::unique_ptr<SpmRhs> make_spm(const SchemeSetup& setup, const SpmOptions& options);

}  // namespace spmode
