// Study 2 (docs/results.md): stability of a uniform strongly magnetised medium (1D,
// B || x) with small random velocity noise. Measured growth rate of v_rms against the
// lattice theory's max_k Im ω, and the stable/unstable map against ξ = (1 − β)/2.
//   build/study_stability [--quick] [--out DIR]
// SPM with M4 (h/dx 1.2, 1.5) and M6 (1.0); GSPM (first order, M4 1.2) on a coarser grid.
// writes DIR/stability.csv (one row per run) and DIR/stability_series.csv (v_rms(t) of
// the M4 h/dx = 1.2, beta = 0.1 runs).
#include <iostream>

#include "spmode/kernels/kernels.hpp"
#include "studies/study_runs.hpp"
#include "study_common.hpp"

using namespace spmode;

int main(int argc, char** argv) {
  const auto args = study::parse_args(argc, argv, "stability");
  const auto t0 = std::chrono::steady_clock::now();
  struct KernelChoice { KernelKind kernel; double hfact; std::string scheme = "spm"; };
  std::vector<KernelChoice> kernels = {{KernelKind::cubic, 1.2}, {KernelKind::cubic, 1.5}, {KernelKind::quintic, 1.0},
                                       {KernelKind::cubic, 1.2, "gspm"}};
  std::vector<double> betas = {1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 0.5, 0.7, 1.0, 2.0, 10.0};
  std::vector<double> xis = {0.0, 0.25, 0.5, 1.0};
  // Run length in sound-crossing times of a particle spacing: 300 at xi = 1/2 (the
  // long bounded runs), 100 otherwise (unstable runs stop at the end of the linear phase).
  double crossings_half = 300, crossings_other = 100;
  if (args.quick) {
    kernels = {{KernelKind::cubic, 1.2}, {KernelKind::cubic, 1.2, "gspm"}};
    betas = {1e-3, 1e-2, 0.1, 0.5, 1.0, 10.0};
    crossings_half = 100, crossings_other = 30;
  }
  study::Csv csv(args.out / "stability.csv",
                 "scheme,kernel,hfact,beta,xi,xi_threshold,growth_theory,k_dx_fastest,growth_measured,growth_err,"
                 "fit_t_begin,fit_t_end,fit_samples,max_growth,unstable_measured,unstable_theory,t_end,t_reached,"
                 "crossings,rhs_evals,wall_s,failed");
  study::Csv series(args.out / "stability_series.csv", "kernel,hfact,beta,xi,t,vrms");
  for (const auto& kc : kernels)
    for (double beta : betas)
      for (double xi : xis) {
        // GSPM (first order, its linearised RHS as the theory) on a coarser beta grid: it costs more.
        if (kc.scheme == "gspm" && !(beta == 1e-3 || beta == 1e-2 || beta == 0.1 || beta == 1.0 || beta == 10.0)) continue;
        StabilitySpec s;
        s.scheme = kc.scheme;
        s.kernel = kc.kernel;
        s.hfact = kc.hfact;
        s.beta = beta;
        s.xi = xi;
        const double crossings = xi == 0.5 ? crossings_half : crossings_other;
        s.crossings = crossings;
        const StabilityResult r = measure_stability(s);
        // The theory calls a case unstable when its growth over the run exceeds the
        // measured threshold (a factor 10 in v_rms); slower growth is invisible here.
        const bool unstable_theory = r.growth_theory * r.t_end > std::log(10.0);
        csv.row(kc.scheme, kernel_name(kc.kernel), kc.hfact, beta, xi, 0.5 * (1 - beta), r.growth_theory, r.k_dx_fastest,
                r.fit.found ? r.fit.rate : 0.0, r.fit.rate_err, r.fit.t_begin, r.fit.t_end, r.fit.samples,
                r.max_growth, r.unstable_measured ? 1 : 0, unstable_theory ? 1 : 0, r.t_end, r.run.t, crossings,
                r.run.stats.rhs_evals, r.run.stats.wall_s, r.run.failed ? 1 : 0);
        if (kc.scheme == "spm" && kc.kernel == KernelKind::cubic && kc.hfact == 1.2 && beta == 0.1)
          for (std::size_t i = 0; i < r.t.size(); ++i) series.row(kernel_name(kc.kernel), kc.hfact, beta, xi, r.t[i], r.vrms[i]);
        std::cout << kc.scheme << " " << kernel_name(kc.kernel) << " h/dx=" << kc.hfact << " beta=" << beta << " xi=" << xi
                  << ": growth measured " << (r.fit.found ? r.fit.rate : 0.0) << " theory " << r.growth_theory
                  << " max growth " << r.max_growth << (r.unstable_measured ? " UNSTABLE" : " stable")
                  << " (t " << r.run.t << "/" << r.t_end << ")\n";
      }
  std::cout << "wrote " << csv.path() << " in " << study::seconds_since(t0) << " s\n";
}
