#pragma once
// The one interface every scheme (SPM, GSPM) offers to integrators and to the linear
// analysis: y' = f(t, y) over the flat state of state.hpp.
#include <span>
#include <string>
#include <vector>

#include "spmode/core/state.hpp"

namespace spmode {

// Return codes follow SUNDIALS: 0 success, > 0 recoverable (the integrator may retry
// with a smaller step), < 0 unrecoverable.
// Per-particle quantities a scheme computes on each evaluation, for diagnostics,
// snapshots and the Courant limit. All of length n after the first evaluate().
struct ParticleFields {
  std::vector<double> rho;       // summation density
  std::vector<double> h;         // smoothing length
  std::vector<double> omega;     // grad-h term (1 for fixed h)
  std::vector<double> pressure;  // gas pressure
  std::vector<double> divb;      // (div B)_a, difference operator (docs/method.md §2)
  std::vector<double> divb_err;  // h |div B| / |B|
  std::vector<double> vsig;      // max signal speed over neighbours (Courant limit)
};

// Neighbour-list work of a scheme so far: builds (the first included) and their wall time
// (0 for the tests' brute-force neighbour mode, which is not timed).
struct NeighbourWork {
  std::size_t builds = 0;
  double build_seconds = 0.0;
};

class RightHandSide {
 public:
  virtual ~RightHandSide() = default;
  virtual const StateLayout& layout() const = 0;
  virtual int evaluate(double t, const double* y, double* ydot) = 0;
  // Largest stable explicit step (Courant limit, without the CFL factor: the integrator
  // multiplies by its CFL number) for the state of the last successful evaluate().
  virtual double courant_dt() const = 0;
  // Human-readable reason of the last non-zero return (names the particle and quantity).
  virtual const std::string& last_error() const = 0;
  virtual const ParticleFields& fields() const = 0;
  virtual std::span<const double> masses() const = 0;
  // Schemes without neighbour lists keep the default (none).
  virtual NeighbourWork neighbour_work() const { return {}; }
};

}  // namespace spmode
