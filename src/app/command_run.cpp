// spmode run / spmode info.
#include <cmath>
#include <numbers>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "commands.hpp"
#include "spmode/io/case.hpp"
#include "spmode/kernels/kernels.hpp"
#include "spmode/run/memory_estimate.hpp"
#include "spmode/run/run.hpp"
#include "spmode/setup/scene.hpp"
#include "spmode/core/scheme.hpp"
#include "spmode/run/stability_check.hpp"
#if defined(SPMODE_MPI)
#include <optional>

#include "spmode/parallel/mpi_run.hpp"
#endif

namespace spmode::app {

namespace {

const char* kRunHelp =
    "usage: spmode run CASE.toml [--set section.key=value]... [--out DIR]\n"
    "                  [--restart SNAP.h5 | --overwrite] [--ignore-memory-limit]\n"
    "                  [--quiet] [--no-progress]\n"
    "Runs the case and writes DIR/snap_NNNN.h5 at the output times and DIR/timeseries.csv.\n"
    "--set overrides a case key (validated like the file), --out overrides output.dir,\n"
    "--restart continues from a snapshot of the same case (its later outputs in DIR are\n"
    "replaced). A DIR holding an earlier run's files is refused unless --overwrite, which\n"
    "removes them (once the case has been checked) and says what it removed; a DIR in use\n"
    "by another run is refused at once. A case whose memory estimate exceeds the free\n"
    "memory is refused unless --ignore-memory-limit. On a blow-up the run stops with a\n"
    "message saying when, where and why, writes DIR/last_good.h5 and exits with 1.\n";

const char* kInfoHelp =
    "usage: spmode info CASE.toml [--set section.key=value]... [--ignore-memory-limit]\n"
    "Prints the resolved case (every default filled) and the estimated cost of a run: its\n"
    "memory from the case alone, then (when that fits the free memory) the particles,\n"
    "neighbours and Courant step of the scene it builds.\n";

struct CaseArgs {
  std::string path, out, restart;
  std::vector<std::string> overrides;
  bool quiet = false, progress = true, help = false, overwrite = false, ignore_memory = false;
};

CaseArgs parse_case_args(int argc, char** argv, bool allow_run_flags) {
  CaseArgs a;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](const char* flag) {
      if (i + 1 >= argc) throw std::invalid_argument(std::string(flag) + " needs a value");
      return std::string(argv[++i]);
    };
    if (arg == "--help" || arg == "-h") a.help = true;
    else if (arg == "--set") a.overrides.push_back(value("--set"));
    else if (arg.rfind("--set=", 0) == 0) a.overrides.push_back(arg.substr(6));
    else if (allow_run_flags && arg == "--out") {
      a.out = value("--out");
      if (a.out.empty()) throw std::invalid_argument("--out needs a non-empty directory");
    }
    else if (allow_run_flags && arg == "--restart") a.restart = value("--restart");
    else if (allow_run_flags && arg == "--overwrite") a.overwrite = true;
    else if (arg == "--ignore-memory-limit") a.ignore_memory = true;
    else if (allow_run_flags && arg == "--quiet") a.quiet = true;
    else if (allow_run_flags && arg == "--no-progress") a.progress = false;
    else if (!arg.empty() && arg[0] == '-') throw std::invalid_argument("unknown option '" + arg + "'");
    else if (a.path.empty()) a.path = arg;
    else throw std::invalid_argument("more than one case file given ('" + a.path + "', '" + arg + "')");
  }
  if (!a.help && a.path.empty()) throw std::invalid_argument("no case file given");
  if (a.overwrite && !a.restart.empty())
    throw std::invalid_argument("--overwrite and --restart exclude each other (a restart replaces "
                                "only the outputs after its snapshot)");
  return a;
}

}  // namespace

void print_stats_line(const RunResult& r) {
  std::printf("stats: particles=%zu steps=%ld rhs_evals=%ld wall_s=%.3f error_test_failures=%ld "
              "stability_limited=%ld accuracy_limited=%ld particle_rhs_per_s=%.4g list_builds=%zu "
              "list_build_s=%.3f error_estimate=%.3g leapfrog_steps=%ld integrator=%s ranks=%d\n",
              r.particles, r.stats.steps, r.stats.rhs_evals, r.stats.wall_s,
              r.stats.error_test_failures, r.stats.stability_limited_steps,
              r.stats.accuracy_limited_steps,
              r.stats.wall_s > 0 ? double(r.particles) * double(r.stats.rhs_evals) / r.stats.wall_s : 0.0,
              r.neighbours.builds, r.neighbours.build_seconds, r.stats.error_estimate, r.stats.leapfrog_steps,
              r.integrator.c_str(), r.ranks);
}

int run_command(int argc, char** argv) {
  CaseArgs args;
  try {
    args = parse_case_args(argc, argv, true);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "spmode run: %s\n%s", e.what(), kRunHelp);
    return 2;
  }
  if (args.help) return std::fputs(kRunHelp, stdout), 0;
  CaseConfig config;
  try {
    config = load_case(args.path, args.overrides);
  } catch (const CaseError& e) {
    std::fprintf(stderr, "spmode run: %s\n", e.what());
    return 1;
  }
  RunOptions options;
  options.out_dir = args.out;
  options.restart_from = args.restart;
  options.progress = args.progress && !args.quiet;
  options.quiet = args.quiet;
  options.overwrite = args.overwrite;
  options.ignore_memory_limit = args.ignore_memory;
#if defined(SPMODE_MPI)
  // Under mpirun with K > 1 ranks: the particles are split (docs/parallel.md); rank 0
  // prints. A failed run (RunError: every rank stops at the same step) ends on every rank
  // together; any other error may have hit one rank only, and ends them all at once.
  std::optional<parallel::MpiSession> mpi;
  if (parallel::launched_by_mpi()) mpi.emplace();
  std::unique_ptr<RunDistribution> distribution;
  if (mpi && mpi->size() > 1)
    distribution =
        parallel::make_mpi_distribution(config.parallel.rebalance ? config.parallel.rebalance_threshold : 0.0,
                                        config.parallel.overlap);
  options.distribution = distribution.get();
  const bool root = !mpi || mpi->rank() == 0;
  // max_stress's sigma is a maximum over all particles, which a rank's scheme (its own
  // particles and ghosts) does not see: SPM's two stages reduce it over the ranks between
  // them; the resistivity switch's one stage cannot, and is refused on every rank alike
  // (docs/parallel.md).
  if (distribution && config.physics.stress_fix == StressFix::max_stress && config.physics.resistivity &&
      config.physics.resistivity_switch) {
    if (root)
      std::fprintf(stderr, "spmode run: physics.stress_fix = \"max_stress\" with physics.resistivity_switch = true "
                           "is not available on %d MPI ranks: its largest tensile stress is taken over all "
                           "particles, which the switch's one-stage halo does not reduce (docs/parallel.md)\n",
                   mpi->size());
    return 1;
  }
#else
  const bool root = true;
#endif
  try {
    const RunResult r = run_case(config, options);
#if defined(SPMODE_MPI)
    if (distribution) {
      const std::string halo = parallel::halo_summary(*distribution);
      if (root) std::printf("%s\n", halo.c_str());
    }
#endif
    if (!root) return 0;
    if (!args.quiet) {
      std::printf("run: t = %.6g reached, %zu snapshots, energy %.10g -> %.10g (relative change %.3e)\n",
                  r.t, r.snapshots.size(), r.initial.total(), r.final.total(),
                  (r.final.total() - r.initial.total()) / std::abs(r.initial.total()));
    }
    print_stats_line(r);
  } catch (const RunError& e) {  // a blow-up
    if (root) std::fprintf(stderr, "spmode run: %s\n", e.what());
#if defined(SPMODE_MPI)
    if (distribution) mpi->barrier();
#endif
    return 1;
  } catch (const std::exception& e) {  // a refused folder, memory, I/O
    std::fprintf(stderr, "spmode run: %s\n", e.what());
#if defined(SPMODE_MPI)
    if (distribution) mpi->abort(1);
#endif
    return 1;
  }
  return 0;
}

int info_command(int argc, char** argv) {
  CaseArgs args;
  try {
    args = parse_case_args(argc, argv, false);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "spmode info: %s\n%s", e.what(), kInfoHelp);
    return 2;
  }
  if (args.help) return std::fputs(kInfoHelp, stdout), 0;
  CaseConfig c;
  try {
    c = load_case(args.path, args.overrides);
  } catch (const CaseError& e) {
    std::fprintf(stderr, "spmode info: %s\n", e.what());
    return 1;
  }
  std::fputs(c.resolved_toml().c_str(), stdout);
  // Memory from the case alone: a scene that would not fit is not built.
  const MemoryEstimate memory = estimate_run_memory(c);
  const auto available = available_memory_bytes();
  std::printf("\n# estimated memory %s (%.4g particles at %s each, plus %s fixed); %s available\n",
              format_bytes(memory.bytes()).c_str(), memory.particles,
              format_bytes(memory.bytes_per_particle).c_str(), format_bytes(memory.fixed_bytes).c_str(),
              available ? format_bytes(*available).c_str() : "unknown");
  try {
    check_memory_fits(memory, args.ignore_memory);
  } catch (const MemoryLimitError& e) {
    std::printf("# spmode run would refuse this case: %s\n# the scene was not built\n", e.what());
    return 0;
  }
  // Cost from the scene the run would build: its particles, the Courant step of its
  // initial state (one RHS evaluation), and the integrator's own option checks.
  Scene scene = build_scene(c);
  auto rhs = make_rhs(scene.setup);
  std::vector<double> ydot(scene.y0.size());
  if (rhs->evaluate(0.0, scene.y0.data(), ydot.data()) != 0)
    throw std::runtime_error("the initial state does not evaluate: " + rhs->last_error());
  make_integrator(c.integrator, *rhs, 0.0, scene.y0);
  if (const std::string warning = stability_warning(c); !warning.empty())
    std::printf("\n# %s\n", warning.c_str());
  const double n = double(scene.layout.n);
  const double R = kernel_support(c.physics.kernel) * c.physics.hfact;  // in spacings
  const int d = c.scene.dim;
  const double ball = d == 1 ? 2 * R : d == 2 ? std::numbers::pi * R * R : 4.0 / 3.0 * std::numbers::pi * R * R * R;
  const double dt = c.integrator.cfl * rhs->courant_dt();
  std::printf("\n# estimated cost\n# particles %.0f (h0 = %.4g), ~%.0f neighbours each, %.3g pair interactions per RHS\n"
              "# initial Courant step %.3g (cfl %.2g): >= %.0f steps to t_end = %g\n",
              n, scene.h0, ball, n * ball, dt, c.integrator.cfl, std::ceil(c.scene.t_end / dt), c.scene.t_end);
  return 0;
}

}  // namespace spmode::app
