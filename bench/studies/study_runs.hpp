#pragma once
// The single runs behind the studies of docs/results.md (bench/study_*.cpp loop over
// them and write CSV; tests/test_studies.cpp runs reduced versions with assertions).
// Code units (mu0 = 1), c_s = 1, rho0 = 1 throughout; physics.scheme = spm.
#include <array>
#include <complex>
#include <functional>
#include <string>
#include <vector>

#include "spmode/io/case.hpp"
#include "spmode/integrators/integrators.hpp"
#include "spmode/analysis/pulse_analysis.hpp"
#include "spmode/setup/scene.hpp"
#include "studies/study_fit.hpp"
#include "studies/study_theory.hpp"

namespace spmode {

// ---------------------------------------------------------------------------------------
// Driving a scene

struct DriveResult {
  IntegratorStats stats;
  std::string integrator;
  double t = 0;          // time reached
  bool failed = false;   // the integrator (or RHS) gave up: failure says why
  bool stopped = false;  // the observer asked to stop
  std::string failure;
  std::vector<double> y;  // state at t
};

// Called at every sample time (t = times[0] = 0 first) with the state; false stops the run.
using SampleObserver = std::function<bool(double t, const std::vector<double>& y)>;

// Integrates the scene from t = 0 through the sample times (increasing, times[0] = 0)
// with a fresh RHS and integrator; failures are caught and reported, not thrown.
DriveResult drive_scene(const Scene& scene, const IntegratorOptions& options,
                        const std::vector<double>& times, const SampleObserver& observer);

// 0, t_end/intervals, ..., t_end.
std::vector<double> uniform_times(double t_end, int intervals);

// parse_case of study text with overrides ("section.key=value"); no files are written.
CaseConfig study_case(const std::string& toml_text, const std::vector<std::string>& overrides = {});

// ---------------------------------------------------------------------------------------
// 1. Slow waves along B (k || B0 || x, 1D standing wave)

struct SlowWaveSpec {
  KernelKind kernel = KernelKind::cubic;
  double hfact = 1.2;
  double beta = 0.1;
  double xi = 0.5;
  int n = 64;                 // particles in the unit box; dx = 1/n
  int mode = 4;               // wavelengths in the box: k dx = 2 pi mode / n
  double periods = 4;         // record length in periods of the lattice theory
  int samples_per_period = 32;
  double amplitude = 1e-4;    // drho/rho0
  std::string scheme = "spm"; // or "gspm": theory from the linearised RHS, damped fit
  int gspm_order = 1;         // GSPM: first order (the second's limiter is not differentiable)
  std::vector<std::string> overrides;  // extra case overrides (integrator.*)
};

struct SlowWaveResult {
  double k_dx = 0;
  std::complex<double> omega_theory;  // SPM: lattice theory (★); GSPM: linearised RHS (Im < 0 damping)
  double omega_sound = 0;             // c_s k (the continuum answer)
  OscillationFit fit;                 // of the displacement mode amplitude X(t)
  DriveResult run;
};

// Mode amplitude X(t) = (2/N) sum_a (x_a - x0_a) sin(k x0_a) of the standing wave,
// fitted by X = a cos(omega t) + b sin(omega t) (GSPM: times exp(-gamma t)).
SlowWaveResult measure_slow_wave(const SlowWaveSpec& spec);

// The study's case text: 1D unit box, standing slow wave.
std::string slow_wave_toml(const SlowWaveSpec& spec, double t_end);

// ---------------------------------------------------------------------------------------
// 1b. The Iwasaki pulse (docs/method.md §7)

struct PulseSpec {
  int dim = 1;
  int n = 400;          // particles along x over [-2, 2]
  double xi = 0.5;
  double beta = 0.1;
  double t_end = 0.6;
  KernelKind kernel = KernelKind::cubic;
  double hfact = 1.2;
  int samples = 60;
  std::vector<std::string> overrides;
};

struct PulseResult {
  PulseMeasurement final;        // at the time reached
  std::vector<double> t, vmax, l1;  // per sample: max |v|, L1 error against d'Alembert
  bool blew_up = false;          // max |v| passed 2 x the pulse amplitude, or the run failed
  double blowup_time = 0;        // first such sample (or failure) time
  std::size_t particles = 0;
  DriveResult run;
};
PulseResult measure_pulse_run(const PulseSpec& spec);

// ---------------------------------------------------------------------------------------
// 2. Stability of a uniform magnetised medium with random velocity noise (1D, B || x)

struct StabilitySpec {
  KernelKind kernel = KernelKind::cubic;
  double hfact = 1.2;
  double beta = 0.1;
  double xi = 0.5;
  int n = 64;               // unit box
  double noise = 1e-8;      // velocity noise amplitude (uniform in [-a, a]) / c_s; much less
                            // sinks below the round-off of the B^2 terms that cancel at xi = 1/2
  double crossings = 300;   // t_end = crossings * dx / c_s
  double nonlinear = 1e-3;  // stop once v_rms > this (c_s units): the linear phase is over
  std::string scheme = "spm";  // or "gspm" (first order; theory from the linearised RHS)
  std::vector<std::string> overrides;
};

struct StabilityResult {
  double growth_theory = 0;     // max over the box's k of Im ω: lattice theory (SPM), linearised RHS (GSPM)
  double k_dx_fastest = 0;      // where
  GrowthFit fit;                // of ln v_rms over [100 v_rms0, nonlinear / 3]: late enough
                                // that the fastest mode dominates the noise
  double max_growth = 0;        // max_t v_rms / v_rms(0)
  double t_end = 0;
  bool unstable_measured = false;  // max_growth > 10, or the run failed
  std::vector<double> t, vrms;
  DriveResult run;
};
StabilityResult measure_stability(const StabilitySpec& spec);

// ---------------------------------------------------------------------------------------
// 3. Work-precision: one slow-wave problem, many integrators

struct WorkPrecisionProblem {
  SlowWaveSpec wave;
  double t_end = 0;
  double position_scale = 0, velocity_scale = 0;  // rms of the mode (displacement, velocity)
};
WorkPrecisionProblem slow_wave_problem(const SlowWaveSpec& wave, double periods);
// Integrates the problem with the given integrator overrides to t_end. cfl >= 0 replaces
// integrator.cfl after loading (0: no Courant cap on ERK steps, which a case file cannot say).
DriveResult integrate_problem(const WorkPrecisionProblem& p, const std::vector<std::string>& integrator,
                              double cfl = -1);
// max(rms position error / position_scale, rms velocity error / velocity_scale).
double state_error(const WorkPrecisionProblem& p, const std::vector<double>& y,
                   const std::vector<double>& y_ref);

// ---------------------------------------------------------------------------------------
// 4. Conservation: 2D periodic noisy magnetised medium, B at an angle

struct ConservationSpec {
  int n = 16;                  // n x n particles in the unit square
  double beta = 2.0;           // xi = 0 needs beta >= 1 (tensile, docs/method.md §4); 2 keeps a margin
  double angle = 0.5235987755982988;  // B0 angle from x (30 degrees)
  double xi = 0.0;
  double noise = 0.01;         // velocity noise amplitude / c_s
  double t_end = 1.0;
  int samples = 200;           // even: Simpson's rule for the predicted change
  std::vector<std::string> overrides;  // integrator.*
};

struct ConservationSample {
  double t = 0;
  double energy = 0;
  std::array<double, 3> momentum{};
  std::array<double, 3> momentum_rate{};           // sum_a m_a dv_a/dt of the RHS
  std::array<double, 3> predicted_momentum_rate{}; // -sum_a xi m_a B_a D_a (docs/spm.md (P))
  double predicted_energy_rate = 0;                // -sum_a xi m_a (v_a . B_a) D_a
  std::array<double, 3> predicted_momentum_change{};  // integral of the predicted rate from 0
  double predicted_energy_change = 0;
};

struct ConservationResult {
  std::vector<ConservationSample> samples;
  double kinetic0 = 0;          // initial kinetic energy (the perturbation's energy scale)
  double momentum_scale = 0;    // sum_a m_a |v_a| at t = 0
  DriveResult run;
};
ConservationResult measure_conservation(const ConservationSpec& spec);

// D_a = sum_b m_b [B_a.G^a_ab / (Omega_a rho_a^2) + B_b.G^b_ab / (Omega_b rho_b^2)]
// (docs/spm.md, Correction) by a brute-force pair sum over minimum images, fixed h
// (Omega = 1), rho from fields; independent of the scheme's own loops.
std::vector<double> symmetric_divergence(const SchemeSetup& setup, const StateLayout& layout,
                                         const std::vector<double>& y, const ParticleFields& fields);

}  // namespace spmode
