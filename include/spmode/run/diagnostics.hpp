#pragma once
// Global diagnostics of a state: energies, momentum and the div B error (docs/method.md §2).
// Code units (mu0 = 1): magnetic energy sum m B^2 / (2 rho).
#include <array>
#include <span>

#include "spmode/core/physics.hpp"
#include "spmode/core/rhs.hpp"
#include "spmode/core/state.hpp"

namespace spmode {

struct GlobalDiagnostics {
  double kinetic = 0, thermal = 0, magnetic = 0;  // thermal: sum m c^2 ln rho (isothermal) or sum m u
  // Cleaning field: sum m (psi/c_h)^2 / (2 rho) (Tricco, Price & Bate 2016); 0 without it.
  double cleaning = 0;
  double total() const { return kinetic + thermal + magnetic + cleaning; }
  std::array<double, 3> momentum{};
  // h |div B| / |B| over the particles (mean: divided by all of them), counting as 0 those
  // whose |B| is below 1e-10 of the largest (unmagnetised: the ratio means nothing there).
  double divb_err_mean = 0, divb_err_max = 0;
  double vmax = 0;
  // rms of each velocity component: motion the initial condition did not have shows here
  // (v_y, v_z growing under a planar pulse along x: a lattice instability, docs/dispersion.md)
  std::array<double, 3> vrms{};
};

// Magnetic field B_a of particle a from the evolved variable (B/rho or B).
std::array<double, 3> magnetic_field(const StateLayout& layout, const PhysicsOptions& physics,
                                     std::span<const double> y, std::span<const double> rho,
                                     std::size_t a);

// How the diagnostics' per-particle sums and maxima combine over the processes of a
// distributed run, each holding part of the particles (docs/parallel.md, "Output").
class DiagnosticsReduction {
 public:
  virtual ~DiagnosticsReduction() = default;
  // In place: each value becomes its maximum over the processes (collective).
  virtual void max_over_ranks(std::span<double> values) const = 0;
  // In place: each value becomes its sum over the processes, the same bits on every
  // process (collective).
  virtual void sum_over_ranks(std::span<double> values) const = 0;
};

// fields must come from an evaluate() of this very state (density, divb_err). With
// `over`, y, masses and fields are this process's particles and the result is that of
// all processes' particles (every process calls it; the same result on each): the sums
// then add the processes' partial sums, so they differ from one process's in the last bits.
GlobalDiagnostics compute_diagnostics(const StateLayout& layout, const PhysicsOptions& physics,
                                      std::span<const double> y, std::span<const double> masses,
                                      const ParticleFields& fields, const DiagnosticsReduction* over = nullptr);

}  // namespace spmode
