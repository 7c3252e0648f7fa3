// Study 4 (docs/results.md): energy and momentum conservation on a 2D periodic noisy
// magnetised medium (16 x 16, M4 h/dx = 1.2, beta = 2, B0 at 30 degrees, noise 0.01 c_s,
// t = 1), for ERK (dormand_prince), CVODE Adams and leapfrog. xi = 0: energy conserved up
// to time-integration error, momentum to round-off. xi > 0: the momentum (and energy)
// change against the integral of the predicted rate -sum_a xi m_a B_a D_a (docs/spm.md (P)).
//   build/study_conservation [--quick] [--out DIR]
// writes DIR/conservation_series.csv (against time), DIR/conservation.csv (errors
// against tolerance) and DIR/conservation_long.csv (xi = 0 energy error over t = 10).
#include <cmath>
#include <iostream>

#include "studies/study_runs.hpp"
#include "study_common.hpp"

using namespace spmode;

namespace {
std::string fmt(double x) {
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
}
double norm3(const std::array<double, 3>& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }
}  // namespace

int main(int argc, char** argv) {
  const auto args = study::parse_args(argc, argv, "conservation");
  const auto t0 = std::chrono::steady_clock::now();
  struct Choice { std::string family; double param; std::vector<std::string> o; };
  std::vector<double> rtols = {1e-4, 1e-6, 1e-8, 1e-10};
  // Leapfrog: fixed steps that divide the sampling interval (every sample time is a step
  // boundary, so a Courant-limited step would be cut short at each sample), plus cfl 0.3.
  std::vector<double> dts = {0.01, 0.005, 0.0025};
  std::vector<double> cfls = {0.3};
  std::vector<double> xis = {0.0, 0.5, 1.0};
  if (args.quick) rtols = {1e-5, 1e-8}, dts = {0.01, 0.005}, xis = {0.0, 1.0};
  std::vector<Choice> choices;
  for (double r : rtols) choices.push_back({"erk", r, {"integrator.method=erk", "integrator.rtol=" + fmt(r)}});
  for (double r : rtols) choices.push_back({"cvode", r, {"integrator.method=cvode", "integrator.rtol=" + fmt(r)}});
  for (double d : dts) choices.push_back({"leapfrog_dt", d, {"integrator.method=leapfrog", "integrator.fixed_dt=" + fmt(d)}});
  for (double c : cfls) choices.push_back({"leapfrog_cfl", c, {"integrator.method=leapfrog", "integrator.cfl=" + fmt(c)}});

  study::Csv series(args.out / "conservation_series.csv",
                    "family,parameter,xi,t,energy_error,momentum_error,dpx,dpy,dpx_predicted,dpy_predicted,"
                    "dE,dE_predicted,rate_mismatch");
  study::Csv summary(args.out / "conservation.csv",
                     "family,parameter,xi,energy_error_final,energy_error_max,momentum_error_max,"
                     "momentum_change_max,momentum_prediction_mismatch,energy_prediction_mismatch,"
                     "rate_mismatch_max,kinetic0,momentum_scale,rhs_evals,wall_s,failed");
  for (double xi : xis)
    for (const auto& c : choices) {
      ConservationSpec s;
      s.xi = xi;
      s.overrides = c.o;
      // xi = 0: 20 samples (interval 0.05, longer than the steps: the integrators choose
      // their own); xi > 0: 100 (Simpson's rule for the predicted change; error ~1e-5).
      s.samples = xi == 0 ? 20 : 100;
      const ConservationResult r = measure_conservation(s);
      const auto& S = r.samples;
      double e_max = 0, p_max = 0, dp_max = 0, p_mis = 0, e_mis = 0, rate_mis = 0, dp_pred_max = 0, de_pred_max = 0;
      double rate_scale = 1e-300;  // the largest predicted rate: rates start at 0 (div B = 0 at t = 0)
      for (const auto& x : S) rate_scale = std::max(rate_scale, norm3(x.predicted_momentum_rate));
      for (std::size_t i = 0; i < S.size(); ++i) {
        std::array<double, 3> dp{}, mis{};
        for (int k = 0; k < 3; ++k) {
          dp[k] = S[i].momentum[k] - S[0].momentum[k];
          mis[k] = dp[k] - S[i].predicted_momentum_change[k];
        }
        std::array<double, 3> rd{};
        for (int k = 0; k < 3; ++k) rd[k] = S[i].momentum_rate[k] - S[i].predicted_momentum_rate[k];
        const double rm = norm3(rd) / rate_scale;
        const double de = S[i].energy - S[0].energy;
        const double eerr = std::abs(de) / r.kinetic0;
        e_max = std::max(e_max, eerr);
        p_max = std::max(p_max, norm3(dp) / r.momentum_scale);
        dp_max = std::max(dp_max, norm3(dp));
        dp_pred_max = std::max(dp_pred_max, norm3(S[i].predicted_momentum_change));
        de_pred_max = std::max(de_pred_max, std::abs(S[i].predicted_energy_change));
        if (i % 2 == 0) {  // Simpson's rule points
          p_mis = std::max(p_mis, norm3(mis));
          e_mis = std::max(e_mis, std::abs(de - S[i].predicted_energy_change));
        }
        if (xi > 0) rate_mis = std::max(rate_mis, rm);
        series.row(c.family, c.param, xi, S[i].t, de / r.kinetic0, norm3(dp) / r.momentum_scale, dp[0], dp[1],
                   S[i].predicted_momentum_change[0], S[i].predicted_momentum_change[1], de,
                   S[i].predicted_energy_change, xi > 0 ? rm : 0.0);
      }
      // Mismatches relative to the size of the predicted change (xi > 0).
      const double p_rel = xi > 0 ? p_mis / std::max(dp_pred_max, 1e-300) : 0.0;
      const double e_rel = xi > 0 ? e_mis / std::max(de_pred_max, 1e-300) : 0.0;
      summary.row(c.family, c.param, xi, std::abs(S.back().energy - S[0].energy) / r.kinetic0, e_max, p_max, dp_max,
                  p_rel, e_rel, rate_mis, r.kinetic0, r.momentum_scale, r.run.stats.rhs_evals, r.run.stats.wall_s,
                  r.run.failed ? 1 : 0);
      std::cout << r.run.integrator << " " << c.param << " xi=" << xi << ": max |dE|/Ekin0 " << e_max
                << ", max |dP|/sum m|v| " << p_max << ", prediction mismatch dP " << p_rel << " dE " << e_rel
                << ", rate mismatch " << rate_mis << (r.run.failed ? " FAILED " + r.run.failure : "") << "\n";
    }
  // Long runs at xi = 0 (t = 10: 10 box and 160 particle-spacing sound-crossing times): ERK's and CVODE's energy
  // error drifts secularly, the fixed-step leapfrog's stays bounded.
  study::Csv long_series(args.out / "conservation_long.csv", "beta,family,parameter,t,energy_error,momentum_error");
  std::vector<Choice> long_choices = {
      {"erk", 1e-6, {"integrator.method=erk", "integrator.rtol=1e-6"}},
      {"cvode", 1e-6, {"integrator.method=cvode", "integrator.rtol=1e-6"}},
      {"leapfrog_fixed_dt", 0.01, {"integrator.method=leapfrog", "integrator.fixed_dt=0.01"}},
      {"leapfrog", 0.3, {"integrator.method=leapfrog", "integrator.cfl=0.3"}}};
  // beta = 2 (MHD) and beta = 1e8 (B ~ 0: isothermal fixed-h SPH is Hamiltonian, and the
  // fixed-step kick-drift-kick is symplectic for it; with B/rho as a state it is not).
  for (const double beta : {2.0, 1e8})
  for (const auto& c : long_choices) {
    ConservationSpec s;
    s.beta = beta;
    s.xi = 0.0;
    s.t_end = args.quick ? 3.0 : 10.0;
    s.samples = 200;
    s.overrides = c.o;
    const ConservationResult r = measure_conservation(s);
    double e_max = 0;
    for (const auto& x : r.samples) {
      std::array<double, 3> dp{};
      for (int k = 0; k < 3; ++k) dp[k] = x.momentum[k] - r.samples[0].momentum[k];
      const double e = (x.energy - r.samples[0].energy) / r.kinetic0;
      e_max = std::max(e_max, std::abs(e));
      long_series.row(beta, c.family, c.param, x.t, e, norm3(dp) / r.momentum_scale);
    }
    std::cout << "long beta=" << beta << " " << r.run.integrator << " " << c.param << ": max |dE|/Ekin0 " << e_max << " over t = "
              << r.run.t << (r.run.failed ? " FAILED " + r.run.failure : "") << "\n";
  }
  std::cout << "wrote " << summary.path() << ", " << long_series.path() << " in " << study::seconds_since(t0) << " s\n";
}
