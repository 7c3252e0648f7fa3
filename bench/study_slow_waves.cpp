// Study 1 (docs/results.md): slow waves along B, simulation against the lattice theory
// (★), and the Iwasaki pulse against d'Alembert.
//   build/study_slow_waves [--quick] [--out DIR]
// writes DIR/slow_waves.csv (one row per SPM run: measured and theoretical omega),
// DIR/slow_waves_gspm.csv (GSPM: omega and damping against its linearised RHS),
// DIR/pulse.csv (pulse peak speed, amplitude, L1 error, blow-up) and
// DIR/pulse_series.csv (max |v| and L1 error against time).
#include <cmath>
#include <iostream>
#include <numbers>

#include "spmode/kernels/kernels.hpp"
#include "studies/study_runs.hpp"
#include "study_common.hpp"

using namespace spmode;

int main(int argc, char** argv) {
  const auto args = study::parse_args(argc, argv, "slow_waves");
  const auto t0 = std::chrono::steady_clock::now();

  struct KernelChoice { KernelKind kernel; double hfact; };
  std::vector<KernelChoice> kernels = {{KernelKind::cubic, 1.2}, {KernelKind::cubic, 1.5},
                                       {KernelKind::quintic, 1.0}, {KernelKind::quintic, 1.2},
                                       {KernelKind::gaussian, 1.2}, {KernelKind::gaussian, 1.5}};
  // Not Gaussian h = 1.0 dx: its truncation radius 3h is then exactly the third lattice
  // shell, so neighbours cross the jump of the truncated kernel as they oscillate and the
  // RHS is discontinuous (the ERK step collapses; docs/results.md).
  std::vector<int> modes = {2, 4, 8, 12, 16, 24};  // k dx = 2 pi m / 64
  std::vector<double> betas = {0.1, 0.01};
  std::vector<double> xis = {0.5, 1.0};
  if (args.quick) {
    kernels = {{KernelKind::cubic, 1.2}, {KernelKind::quintic, 1.0}};
    modes = {4, 12};
  }
  study::Csv csv(args.out / "slow_waves.csv",
                 "kernel,hfact,beta,xi,n,mode,k_dx,omega_theory,omega_theory_im,omega_sound,omega_measured,"
                 "omega_err,omega_spread,rel_diff,phase_speed_measured,phase_speed_theory,amplitude,"
                 "rms_residual,rhs_evals,wall_s,failed");
  for (const auto& kc : kernels)
    for (double beta : betas)
      for (double xi : xis)
        for (int m : modes) {
          SlowWaveSpec s;
          s.kernel = kc.kernel;
          s.hfact = kc.hfact;
          s.beta = beta;
          s.xi = xi;
          s.n = 64;
          s.mode = m;
          s.periods = 4;
          const SlowWaveResult r = measure_slow_wave(s);
          const double k = 2 * std::numbers::pi * m;
          const double rel = r.fit.omega / r.omega_theory.real() - 1;
          csv.row(kernel_name(kc.kernel), kc.hfact, beta, xi, s.n, m, r.k_dx, r.omega_theory.real(),
                  r.omega_theory.imag(), r.omega_sound, r.fit.omega, r.fit.omega_err, r.fit.omega_spread, rel,
                  r.fit.omega / k, r.omega_theory.real() / k, r.fit.amplitude, r.fit.rms_residual,
                  r.run.stats.rhs_evals, r.run.stats.wall_s, r.run.failed ? 1 : 0);
          std::cout << kernel_name(kc.kernel) << " h/dx=" << kc.hfact << " beta=" << beta << " xi=" << xi
                    << " k dx=" << r.k_dx << ": omega " << r.fit.omega << " +- " << r.fit.omega_err
                    << " theory " << r.omega_theory.real() << " (" << 100 * rel << "%)\n";
        }

  // GSPM (first order, M4 h = 1.2 dx): the theory is its linearised RHS (complex omega,
  // Im < 0 damping), the fit includes exp(-gamma t).
  study::Csv gcsv(args.out / "slow_waves_gspm.csv",
                  "scheme,kernel,hfact,beta,xi,n,mode,k_dx,omega_theory,omega_theory_im,omega_measured,omega_err,"
                  "damping_measured,damping_err,rel_diff,damping_rel_diff,phase_speed_measured,phase_speed_theory,"
                  "rhs_evals,wall_s,failed");
  for (double beta : betas)
    for (double xi : xis)
      for (int m : args.quick ? std::vector<int>{4} : std::vector<int>{2, 4, 8, 12}) {
        SlowWaveSpec s;
        s.scheme = "gspm";
        s.gspm_order = 1;
        s.beta = beta;
        s.xi = xi;
        s.mode = m;
        s.periods = 4;
        const SlowWaveResult r = measure_slow_wave(s);
        const double k = 2 * std::numbers::pi * m;
        const double rel = r.fit.omega / r.omega_theory.real() - 1;
        const double drel = r.fit.damping / -r.omega_theory.imag() - 1;
        gcsv.row("gspm", "cubic", 1.2, beta, xi, s.n, m, r.k_dx, r.omega_theory.real(), r.omega_theory.imag(),
                 r.fit.omega, r.fit.omega_err, r.fit.damping, r.fit.damping_err, rel, drel, r.fit.omega / k,
                 r.omega_theory.real() / k, r.run.stats.rhs_evals, r.run.stats.wall_s, r.run.failed ? 1 : 0);
        std::cout << "gspm beta=" << beta << " xi=" << xi << " k dx=" << r.k_dx << ": omega " << r.fit.omega
                  << " damping " << r.fit.damping << " theory " << r.omega_theory << " (" << 100 * rel << "%, damping "
                  << 100 * drel << "%)\n";
      }

  // The Iwasaki pulse, 1D and 3D, xi in {0, 1/2, 1}; GSPM (default second order) in 1D.
  study::Csv pulse(args.out / "pulse.csv",
                   "scheme,dim,n,particles,xi,beta,t,peak_position,peak_speed,peak_amplitude,l1_error,l1_relative,"
                   "blew_up,blowup_time,rhs_evals,wall_s,failed");
  study::Csv series(args.out / "pulse_series.csv", "scheme,dim,xi,t,vmax,l1_error");
  struct PulseChoice { int dim; int n; std::string scheme = "spm"; };
  std::vector<PulseChoice> pulses = {{1, 400}, {3, args.quick ? 24 : 40}, {1, 400, "gspm"}};
  for (const auto& pc : pulses)
    for (double xi : {0.0, 0.5, 1.0}) {
      PulseSpec p;
      p.dim = pc.dim;
      p.n = pc.n;
      p.xi = xi;
      p.overrides = {"physics.scheme=" + pc.scheme};
      const PulseResult r = measure_pulse_run(p);
      pulse.row(pc.scheme, pc.dim, pc.n, r.particles, xi, p.beta, r.run.t, r.final.peak_position, r.final.peak_speed,
                r.final.peak_amplitude, r.final.l1_error, r.final.l1_relative, r.blew_up ? 1 : 0,
                r.blowup_time, r.run.stats.rhs_evals, r.run.stats.wall_s, r.run.failed ? 1 : 0);
      for (std::size_t i = 0; i < r.t.size(); ++i) series.row(pc.scheme, pc.dim, xi, r.t[i], r.vmax[i], r.l1[i]);
      std::cout << "pulse " << pc.scheme << " " << pc.dim << "D xi=" << xi << ": t=" << r.run.t << " speed " << r.final.peak_speed
                << " amplitude " << r.final.peak_amplitude << " L1 " << r.final.l1_error
                << (r.blew_up ? " BLEW UP at t=" + std::to_string(r.blowup_time) : "") << "\n";
    }
  std::cout << "wrote " << csv.path() << ", " << pulse.path() << ", " << series.path() << " in "
            << study::seconds_since(t0) << " s\n";
}
