// Study 3 (docs/results.md): work against precision for every integrator on the 1D
// standing slow wave (M4, h/dx = 1.2, beta = 0.1, xi = 1/2, drho/rho = 1e-2, 512 particles, k dx = 2 pi 32/512,
// two periods). Error: against verner at rtol 1e-13 on the same particles (state_error:
// rms position and velocity error relative to the mode's rms, the larger of the two).
//   build/study_work_precision [--quick] [--out DIR]
// writes DIR/work_precision.csv.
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
}  // namespace

int main(int argc, char** argv) {
  const auto args = study::parse_args(argc, argv, "work_precision");
  const auto t0 = std::chrono::steady_clock::now();
  SlowWaveSpec wave;
  wave.n = 512;
  wave.mode = 32;
  // drho/rho0 = 1%: the displacement (1e-2/k = 5e-5) must stand well above rtol x |x| ~
  // rtol 0.5 of the absolute positions, or the reference itself is no better than ~1e-7.
  wave.amplitude = 1e-2;
  const WorkPrecisionProblem p = slow_wave_problem(wave, 2.0);
  std::vector<double> rtols = {1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10};
  std::vector<double> cfls = {0.025, 0.05, 0.1, 0.2, 0.4, 0.8};
  std::vector<std::string> tables = {"bogacki_shampine", "dormand_prince", "verner", "cash_karp", "fehlberg"};
  if (args.quick) {
    rtols = {1e-4, 1e-6, 1e-8};
    cfls = {0.1, 0.4};
  }
  // ERK with no Courant cap (cfl = 0): the error controller alone picks the step.
  // The reference: verner at rtol 1e-13; its distance to rtol 1e-12 bounds its own error.
  const DriveResult ref = integrate_problem(p, {"integrator.method=erk", "integrator.table=verner", "integrator.rtol=1e-13"}, 0.0);
  const DriveResult ref2 = integrate_problem(p, {"integrator.method=erk", "integrator.table=verner", "integrator.rtol=1e-12"}, 0.0);
  std::cout << "reference verner rtol 1e-13: " << ref.stats.rhs_evals << " RHS evals; rtol 1e-12 differs by "
            << state_error(p, ref.y, ref2.y) << "\n";
  study::Csv csv(args.out / "work_precision.csv", "integrator,family,parameter,error,wall_s,rhs_evals,steps,failed");
  csv.row("reference:verner", "reference", 1e-13, state_error(p, ref.y, ref2.y), ref.stats.wall_s, ref.stats.rhs_evals,
          ref.stats.steps, 0);
  auto record = [&](const std::string& family, double param, const std::vector<std::string>& o, double cfl) {
    const DriveResult r = integrate_problem(p, o, cfl);
    const double err = r.failed ? NAN : state_error(p, r.y, ref.y);
    csv.row(r.integrator, family, param, err, r.stats.wall_s, r.stats.rhs_evals, r.stats.steps, r.failed ? 1 : 0);
    std::cout << r.integrator << " " << param << ": error " << err << " evals " << r.stats.rhs_evals << " wall "
              << r.stats.wall_s << (r.failed ? " FAILED: " + r.failure : "") << "\n";
  };
  for (const auto& table : tables)
    for (double rtol : rtols)
      record("erk", rtol, {"integrator.method=erk", "integrator.table=" + table, "integrator.rtol=" + fmt(rtol)}, 0.0);
  for (const std::string method : {"cvode", "bdf"})
    for (double rtol : rtols)
      record(method, rtol, {"integrator.method=" + method, "integrator.rtol=" + fmt(rtol)}, -1);
  for (double cfl : cfls)
    record("leapfrog", cfl, {"integrator.method=leapfrog", "integrator.cfl=" + fmt(cfl)}, -1);
  std::cout << "wrote " << csv.path() << " in " << study::seconds_since(t0) << " s\n";
}
