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
  // An MPI rank's two-stage halo (docs/parallel.md, "Halo"): the density and h of the
  // active particles only; the inactive ones' come from their owners through the
  // SpmHaloHook between the per-particle and the force pass.
  // Needs active flags; not with the resistivity switch (its |grad B| would need a third
  // stage): make_spm throws std::invalid_argument.
  bool two_stage = false;
};

class SpmRhs;

// The exchange between the two stages of a two-stage evaluation (SpmOptions::two_stage).
// begin(): the active particles' derived records are ready (pack_derived); post their
// exchange. finish(): the inactive ones' records are wanted (unpack_derived) before the
// force on the particles that read them. With overlap() the scheme computes the forces of
// the active particles whose listed neighbours are all active between the two calls.
// A non-zero return ends the evaluation with that code.
// max_stress(): with physics.stress_fix = "max_stress", the largest tensile stress over
// every rank's particles, given the active particles' (docs/method.md §2): called once per
// evaluation, after the active particles' state and before begin() (on an MPI rank a
// collective, MPI_Allreduce max); the scheme adds it to the active and the inactive
// particles' isotropic stress alike, as a scheme over all particles does.
class SpmHaloHook {
 public:
  virtual ~SpmHaloHook() = default;
  virtual double max_stress(double active_tensile) = 0;
  virtual int begin(const SpmRhs& scheme) = 0;
  virtual int finish(SpmRhs& scheme) = 0;
  virtual bool overlap() const = 0;
};

// Counters of the last evaluate(), for benchmarks and diagnostics.
struct SpmCounters {
  std::size_t listed_pairs = 0;       // directed neighbour-list entries
  std::size_t force_pairs = 0;        // directed pairs inside the kernel support (force loop)
  std::size_t density_passes = 0;     // neighbour sums per particle summed over particles
  std::size_t neighbour_builds = 0;   // total list builds so far
  int h_rebuild_redos = 0;            // h iterations redone after an h-driven list rebuild
  std::size_t cover_rebuilds = 0;     // two stages: list builds so far for the inactive
                                      // particles' new h from the hook (SphCore::cover_new_h)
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

  // Two-stage evaluation (SpmOptions::two_stage): the hook called between the passes (not
  // owned; nullptr: none), and the per-particle record of what the density pass derives
  // (h, rho, Omega; the scheme derives P, c_f, B, ... of an inactive particle from these
  // and its state row, as its owner does): derived_width() doubles, packed from and
  // unpacked into particle a.
  virtual std::size_t derived_width() const = 0;
  virtual void set_halo_hook(SpmHaloHook* hook) = 0;
  virtual void pack_derived(std::size_t a, double* out) const = 0;
  virtual void unpack_derived(std::size_t a, const double* in) = 0;
};

// make_spm with options, and the SPM class's own interface. Throws std::invalid_argument
// for a bad setup (see validate_setup).
std::unique_ptr<SpmRhs> make_spm(const SchemeSetup& setup, const SpmOptions& options);

}  // namespace spmode
