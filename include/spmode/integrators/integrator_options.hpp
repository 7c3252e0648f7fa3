#pragma once
// Integrator options shared by case files and the integrators.
#include <array>
#include <string>

#include "spmode/core/state.hpp"

namespace spmode {

enum class Method { erk, cvode, leapfrog, bdf };

struct IntegratorOptions {
  Method method = Method::erk;
  std::string table = "dormand_prince";  // ERK Butcher table name (see integrators.hpp)
  double rtol = 1e-6;
  // Absolute tolerance per block (position, velocity, magnetic, energy) in physical
  // units; the run driver fills them from the scene's scales when the case does not.
  std::array<double, kNumBlocks> atol{1e-8, 1e-8, 1e-8, 1e-8};
  double cfl = 0.3;          // Courant number: dt <= cfl * RightHandSide::courant_dt()
  double fixed_dt = 0.0;     // > 0: fixed step (leapfrog, or ERK without error control)
  long max_steps = 10000000;
  double min_dt = 1e-14;     // step-size collapse below this (relative to t_end) is a blow-up
};

}  // namespace spmode
