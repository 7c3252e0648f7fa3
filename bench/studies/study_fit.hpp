#pragma once
// Fits used by the studies (bench/study_*.cpp, docs/results.md): the frequency of a
// sampled oscillation and the exponential growth rate of a sampled amplitude.
#include <span>

namespace spmode {

// Least-squares fit of A(t) = a cos(omega t) + b sin(omega t) to samples (t_i, A_i):
// a coarse scan of omega (the linear a, b solved at each), then Gauss-Newton on
// (a, b, omega).
struct OscillationFit {
  double omega = 0;         // angular frequency
  double omega_err = 0;     // formal 1-sigma error: sqrt of the omega entry of s^2 (J^T J)^-1,
                            // s^2 = residual sum of squares / (N - 3)
  double omega_spread = 0;  // |omega(first half) - omega(second half)| / 2: a systematic check
  double amplitude = 0;     // sqrt(a^2 + b^2)
  double rms_residual = 0;  // sqrt(residual sum of squares / N)
  int samples = 0;
  double damping = 0;       // fit_damped_oscillation only: gamma of exp(-gamma t)
  double damping_err = 0;
};
// omega_guess > 0 centres the scan (0.3 to 3 times the guess). Needs >= 8 samples,
// throws std::invalid_argument otherwise.
OscillationFit fit_oscillation(std::span<const double> t, std::span<const double> a,
                               double omega_guess);

// The same with damping: A(t) = exp(-gamma t) (a cos(omega t) + b sin(omega t)), Gauss-Newton
// on (a, b, omega, gamma) from the undamped fit (GSPM's Riemann solver damps waves).
OscillationFit fit_damped_oscillation(std::span<const double> t, std::span<const double> a,
                                      double omega_guess);

// Least-squares line through ln q(t) over the samples with lo <= q <= hi that follow the
// first sample reaching lo (the window of exponential growth): q ~ exp(rate t).
struct GrowthFit {
  bool found = false;  // at least 4 samples in the window
  double rate = 0;     // d ln q / dt
  double rate_err = 0; // formal 1-sigma error of the slope
  double t_begin = 0, t_end = 0;
  int samples = 0;
};
GrowthFit fit_growth(std::span<const double> t, std::span<const double> q, double lo, double hi);

}  // namespace spmode
