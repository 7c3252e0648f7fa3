// Reduced versions of the four studies of docs/results.md (bench/study_*.cpp), with
// assertions that fail if the physics breaks: slow waves against the lattice theory (★),
// the tensile instability at xi = 0, integrator convergence, momentum and energy
// conservation and the -xi B (div B) momentum source.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <numbers>
#include <sstream>
#include <string>

#include "studies/study_runs.hpp"

using namespace spmode;

namespace {

// These runs have 64-256 particles: one OpenMP thread is faster than two on a shared
// machine. Restores the thread count when the test case ends.
struct SingleThread {
  int saved = omp_get_max_threads();
  SingleThread() { omp_set_num_threads(1); }
  ~SingleThread() { omp_set_num_threads(saved); }
};

double norm3(const std::array<double, 3>& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

std::string fmt(double x) {  // full precision (std::to_string would print 1e-8 as 0.000000)
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
}

}  // namespace

TEST_CASE("study 1: measured slow-wave frequencies match the lattice theory") {
  SingleThread one;
  // 1D standing wave along B, M4 h = 1.2 dx, 64 particles, k dx = 2 pi 4/64, four periods.
  // The study measures agreement to ~1e-6 (docs/results.md); 1e-3 leaves room for the
  // nonlinear O(amplitude^2) = 1e-8 terms and the rtol 1e-9 integration, and is still 20x
  // tighter than the ~2% gap between the lattice and the continuum at this k.
  SlowWaveSpec s;
  s.mode = 4;
  s.periods = 4;
  s.beta = 0.1;
  s.xi = 0.5;
  const SlowWaveResult half = measure_slow_wave(s);
  REQUIRE_FALSE(half.run.failed);
  CHECK(std::abs(half.fit.omega / half.omega_theory.real() - 1) < 1e-3);
  // The fit's own 1-sigma error is well below that tolerance (a fit that cannot resolve
  // the frequency would make the comparison meaningless).
  CHECK(half.fit.omega_err < 1e-4 * half.fit.omega);

  // xi = 1/2 is exactly hydrodynamic SPH in 1D: beta = 0.01 gives the same frequency
  // (the magnetic force cancels identically; only integration error is left, 1e-6).
  s.beta = 0.01;
  const SlowWaveResult half_low_beta = measure_slow_wave(s);
  CHECK(std::abs(half_low_beta.fit.omega / half.fit.omega - 1) < 1e-5);

  // xi = 1 at beta = 0.1: the spurious B^2/2 pressure makes the wave too fast; the theory
  // says 1.45 c_s at this k. At least 30% faster than c_s, and on the theory within 1e-3.
  s.beta = 0.1;
  s.xi = 1.0;
  const SlowWaveResult one_r = measure_slow_wave(s);
  const double k = 2 * std::numbers::pi * s.mode;
  CHECK(one_r.fit.omega / k > 1.3);
  CHECK(std::abs(one_r.fit.omega / one_r.omega_theory.real() - 1) < 1e-3);
}

TEST_CASE("study 1: the Iwasaki pulse at xi = 0 and beta = 0.1 blows up, xi = 1/2 does not") {
  SingleThread one;
  // 1D, 200 particles to t = 0.3 (test_run.cpp checks the xi = 1/2 and xi = 1 speeds).
  // xi = 0 is tensile-unstable (theory growth ~ 300 / time unit at this dx): max |v|
  // passes twice the pulse amplitude long before t = 0.3; xi = 1/2 stays below the
  // amplitude (d'Alembert: max |v| <= amplitude).
  PulseSpec p;
  p.n = 200;
  p.t_end = 0.3;
  p.samples = 30;
  p.xi = 0.0;
  const PulseResult zero = measure_pulse_run(p);
  CHECK(zero.blew_up);
  CHECK(zero.blowup_time < 0.3);
  p.xi = 0.5;
  const PulseResult half = measure_pulse_run(p);
  CHECK_FALSE(half.blew_up);
  CHECK(std::abs(half.final.peak_speed - 1.0) < 0.05);  // as test_run.cpp: SPH's own ~2.5% dispersion
}

TEST_CASE("study 2: noise grows at the lattice theory's rate where xi < (1 - beta)/2") {
  SingleThread one;
  // beta = 0.1, M4 h = 1.2 dx, 64 particles, noise 1e-8 c_s.
  StabilitySpec s;
  s.beta = 0.1;
  s.xi = 0.0;
  s.crossings = 30;
  const StabilityResult zero = measure_stability(s);
  CHECK(zero.unstable_measured);
  REQUIRE(zero.fit.found);
  CHECK(zero.growth_theory > 0);
  // The fitted rate of ln v_rms sits a few % below max_k Im omega (neighbouring, slower
  // modes share the window); 10% fails a wrong instability (the xi = 1/4 rate is 33% lower).
  CHECK(std::abs(zero.fit.rate / zero.growth_theory - 1) < 0.1);

  // xi = 1/2 >= (1 - beta)/2: stable. Over 100 sound-crossing times of a particle spacing
  // v_rms never exceeds twice its start (it only trades kinetic for potential energy).
  s.xi = 0.5;
  s.crossings = 100;
  const StabilityResult half = measure_stability(s);
  CHECK_FALSE(half.unstable_measured);
  CHECK(half.max_growth < 2.0);
  CHECK(half.growth_theory == 0.0);
}

TEST_CASE("study 3: time-integration errors fall with the tolerance and the step") {
  SingleThread one;
  SlowWaveSpec wave;  // 64 particles, k dx = 2 pi 4/64, xi = 1/2, beta = 0.1
  const WorkPrecisionProblem p = slow_wave_problem(wave, 1.0);
  const DriveResult ref = integrate_problem(p, {"integrator.table=verner", "integrator.rtol=1e-12"}, 0.0);
  REQUIRE_FALSE(ref.failed);
  // ERK (dormand_prince): each 100x tighter rtol cuts the error at least 10x (measured
  // ~50x; a 5th-order pair under error-per-step control gives error ~ rtol).
  double previous = 1e300;
  for (const double rtol : {1e-4, 1e-6, 1e-8}) {
    const DriveResult r = integrate_problem(p, {"integrator.rtol=" + fmt(rtol)}, 0.0);
    REQUIRE_FALSE(r.failed);
    const double e = state_error(p, r.y, ref.y);
    CAPTURE(rtol);
    CAPTURE(e);
    CHECK(e < previous / 10);
    previous = e;
  }
  // Leapfrog is second order: halving the Courant number cuts the error 3-5x (4 ideal).
  const DriveResult a = integrate_problem(p, {"integrator.method=leapfrog", "integrator.cfl=0.2"});
  const DriveResult b = integrate_problem(p, {"integrator.method=leapfrog", "integrator.cfl=0.1"});
  const double ratio = state_error(p, a.y, ref.y) / state_error(p, b.y, ref.y);
  CAPTURE(ratio);
  CHECK(ratio > 3.0);
  CHECK(ratio < 5.0);
}

TEST_CASE("study 4: momentum to round-off at xi = 0, the -xi B (div B) source at xi > 0") {
  SingleThread one;
  // 2D 16 x 16 noisy medium, beta = 2, B0 at 30 degrees, t = 0.5, 50 samples.
  ConservationSpec s;
  s.t_end = 0.5;
  s.samples = 50;
  s.xi = 0.0;
  s.overrides = {"integrator.method=erk", "integrator.rtol=1e-8"};
  const ConservationResult zero = measure_conservation(s);
  REQUIRE_FALSE(zero.run.failed);
  double p_err = 0, e_err = 0;
  for (const auto& c : zero.samples) {
    std::array<double, 3> dp{};
    for (int k = 0; k < 3; ++k) dp[k] = c.momentum[k] - zero.samples[0].momentum[k];
    p_err = std::max(p_err, norm3(dp) / zero.momentum_scale);
    e_err = std::max(e_err, std::abs(c.energy - zero.samples[0].energy) / zero.kinetic0);
  }
  // Round-off: measured ~3e-15 of sum m |v|; 1e-12 allows for rounding over ~1000 steps.
  CHECK(p_err < 1e-12);
  // Energy to time-integration error: measured ~1e-7 of the kinetic energy at rtol 1e-8.
  CHECK(e_err < 1e-5);

  // Leapfrog with a fixed step: energy error bounded and second order in dt (ratio ~4 when
  // dt halves; 3-5 accepted).
  auto leapfrog_energy_error = [&](double dt) {
    ConservationSpec l = s;
    l.overrides = {"integrator.method=leapfrog", "integrator.fixed_dt=" + fmt(dt)};
    const ConservationResult r = measure_conservation(l);
    double e = 0;
    for (const auto& c : r.samples) e = std::max(e, std::abs(c.energy - r.samples[0].energy) / r.kinetic0);
    return e;
  };
  const double e1 = leapfrog_energy_error(0.01), e2 = leapfrog_energy_error(0.005);
  CAPTURE(e1);
  CAPTURE(e2);
  CHECK(e1 < 0.02);  // a few 1e-3 measured at dt = 0.01
  CHECK(e1 / e2 > 3.0);
  CHECK(e1 / e2 < 5.0);

  // xi = 1: momentum is no longer conserved; the change follows the predicted source.
  s.xi = 1.0;
  const ConservationResult one_r = measure_conservation(s);
  REQUIRE_FALSE(one_r.run.failed);
  double rate_scale = 0, rate_mismatch = 0, change_scale = 0, change_mismatch = 0;
  for (std::size_t i = 0; i < one_r.samples.size(); ++i) {
    const auto& c = one_r.samples[i];
    std::array<double, 3> rd{}, dp{};
    for (int k = 0; k < 3; ++k) {
      rd[k] = c.momentum_rate[k] - c.predicted_momentum_rate[k];
      dp[k] = c.momentum[k] - one_r.samples[0].momentum[k] - c.predicted_momentum_change[k];
    }
    rate_scale = std::max(rate_scale, norm3(c.predicted_momentum_rate));
    rate_mismatch = std::max(rate_mismatch, norm3(rd));
    change_scale = std::max(change_scale, norm3(c.predicted_momentum_change));
    if (i % 2 == 0) change_mismatch = std::max(change_mismatch, norm3(dp));
  }
  // The violation is real: well above round-off (measured ~1e-4 of sum m |v|).
  CHECK(change_scale > 1e-8 * one_r.momentum_scale);
  // Per evaluation, sum_a m_a dv_a/dt equals -sum_a xi m_a B_a D_a with D_a from an
  // independent brute-force pair sum: round-off (measured 1e-10 of the largest rate).
  CHECK(rate_mismatch < 1e-7 * rate_scale);
  // Over time, the measured change matches Simpson's integral of the predicted rate
  // (quadrature error with 50 samples, measured ~1e-4): 1e-2.
  CHECK(change_mismatch < 1e-2 * change_scale);
}
