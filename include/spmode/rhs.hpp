#pragma once
// The one interface every scheme (SPM, GSPM) offers to integrators and to the linear
// analysis: y' = f(t, y) over the flat state of state.hpp.
#include <string>

#include "spmode/state.hpp"

namespace spmode {

// Return codes follow SUNDIALS: 0 success, > 0 recoverable (the integrator may retry
// with a smaller step), < 0 unrecoverable.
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
};

}  // namespace spmode
