#pragma once
// Measuring the Iwasaki pulse (docs/method.md §7): the right-moving peak and the L1 error
// against the d'Alembert solution v(x, t) = [v0(x - c t) + v0(x + c t)] / 2 (the linear
// answer for an initial velocity pulse v0 with no density perturbation).
#include <vector>

namespace spmode {

struct PulseMeasurement {
  double peak_position = 0;  // of the right-moving peak of v_x (parabolic fit through the max)
  double peak_speed = 0;     // (peak_position - x_start) / t, in the units of x / t
  double peak_amplitude = 0;
  double l1_error = 0;       // mean |v_x - v_exact| over the particles
  double l1_relative = 0;    // l1_error / mean |v_exact|
};

// x: particle x coordinates (wrapped into [box_lo, box_hi)), vx their velocities;
// v0 = amplitude exp(-(x / width)^2) centred on 0; c the sound speed.
PulseMeasurement measure_pulse(const std::vector<double>& x, const std::vector<double>& vx,
                               double t, double c, double amplitude, double width,
                               double box_lo, double box_hi);

}  // namespace spmode
