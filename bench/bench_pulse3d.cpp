// The 3D Iwasaki pulse of the performance anchor (cases/pulse3d_close_packed.toml:
// close-packed, M4 h = 1.2 dx, beta = 0.1, xi = 0.5, isothermal, fixed h) integrated to t_end with the case's integrator, as
// `spmode run` does but without outputs, for each thread count and skin fraction given:
// particle-RHS evaluations per second (wall and CPU), neighbour-list builds, and the
// time of one rebuild of the RHS's own neighbour list (the fastest of --samples, at the
// final positions) against one RHS evaluation: the run's mean ("one RHS ms"), and the
// fastest of --samples at the final positions, taken in turn with the builds ("fastest
// RHS ms": the same statistic as the build's, measured side by side with it); and the
// fastest build's wrapping and binning ("of which binning ms": serial below 65 536
// particles, the rest runs on the threads).
//
//   bench_pulse3d [--case cases/pulse3d_close_packed.toml] [--threads 1,2] [--skins 0.1]
//                 [--repeats 1] [--samples 5] [--set section.key=value ...]
//
// --samples: how many rebuilds and RHS evaluations the fastest are taken of (5).
// Each (threads, skin) runs --repeats times; the best wall time is reported with its CPU
// time. Peak resident memory (ru_maxrss) of the whole process is printed at the end.
#include <omp.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <exception>
#include <ctime>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench_clock.hpp"
#include "spmode/io/case.hpp"
#include "spmode/integrators/integrators.hpp"
#include "spmode/run/run.hpp"
#include "spmode/setup/scene.hpp"
#include "schemes/spm/spm_rhs.hpp"

using namespace spmode;
using spmode::bench::cpu_now;

namespace {

template <class T>
std::vector<T> parse_list(const char* s) {
  std::vector<T> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(static_cast<T>(std::stod(item)));
  return out;
}

// One wrapper that counts the RHS calls and their time (the integrator sees the SPM RHS).
class TimedRhs : public RightHandSide {
 public:
  explicit TimedRhs(SpmRhs& inner) : inner_(inner) {}
  const StateLayout& layout() const override { return inner_.layout(); }
  int evaluate(double t, const double* y, double* ydot) override {
    const auto t0 = std::chrono::steady_clock::now();
    const int rc = inner_.evaluate(t, y, ydot);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++calls;
    return rc;
  }
  double courant_dt() const override { return inner_.courant_dt(); }
  const std::string& last_error() const override { return inner_.last_error(); }
  const ParticleFields& fields() const override { return inner_.fields(); }
  std::span<const double> masses() const override { return inner_.masses(); }
  double seconds = 0.0;
  long calls = 0;

 private:
  SpmRhs& inner_;
};

}  // namespace

int run_bench(int argc, char** argv) {
  std::string case_path = "cases/pulse3d_close_packed.toml";
  std::vector<int> threads{1, 2};
  std::vector<double> skins{0.1};
  std::vector<std::string> overrides;
  int repeats = 1, samples = 5;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--case") && i + 1 < argc) case_path = argv[++i];
    else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) threads = parse_list<int>(argv[++i]);
    else if (!std::strcmp(argv[i], "--skins") && i + 1 < argc) skins = parse_list<double>(argv[++i]);
    else if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) repeats = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--samples") && i + 1 < argc) samples = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--set") && i + 1 < argc) overrides.push_back(argv[++i]);
    else {
      std::fprintf(stderr, "usage: bench_pulse3d [--case F] [--threads 1,2] [--skins 0.1] [--repeats N] [--samples N] [--set k=v]\n");
      return 2;
    }
  }
  const CaseConfig config = load_case(case_path, overrides);
  std::printf("# bench_pulse3d %s: omp_get_num_procs() = %d\n", case_path.c_str(), omp_get_num_procs());
  std::printf("| threads | skin_fraction | N | steps | RHS evals | list builds | wall s | CPU s | RHS wall s | particle-RHS / s (wall) | particle-RHS / CPU s | pairs / RHS | list pairs / particle | build+search ms | one RHS ms | build / RHS | fastest RHS ms | build / fastest RHS | of which binning ms |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (double skin : skins)
    for (int th : threads) {
      double best_wall = 1e300, best_cpu = 0, best_rhs = 0, build_ms = 0, binning_ms = 0, fastest_rhs_ms = 0;
      long steps = 0, evals = 0;
      std::size_t builds = 0, pairs = 0, listed = 0, n = 0;
      for (int rep = 0; rep < repeats; ++rep) {
        omp_set_num_threads(th);
        Scene scene = build_scene(config);
        scene.setup.skin_fraction = skin;
        auto spm = make_spm(scene.setup, {});
        TimedRhs rhs(*spm);
        std::vector<double> y = scene.y0;
        double t = 0.0;
        n = scene.setup.masses.size();
        const double c0 = cpu_now();
        const auto w0 = std::chrono::steady_clock::now();
        auto integrator = make_integrator(config.integrator, rhs, t, y);
        integrator->advance_to(config.scene.t_end, y, t);
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
        const double cpu = cpu_now() - c0;
        const std::size_t run_builds = spm->counters().neighbour_builds;  // (before the rebuilds below)
        // One rebuild of the RHS's own list (its search, its list order) on the final
        // positions against one RHS evaluation there: the fastest of `samples` rebuilds and
        // RHS evaluations at the same state (its list already built: no rebuild inside),
        // taken in turn so that both see the same machine state; each timed the second
        // time it runs in a row, so that each finds its own data in the caches, as in a
        // run (right after a build an RHS takes longer: the build has filled the caches
        // with its own arrays).
        double bms = std::numeric_limits<double>::infinity(), rms = bms, bin_ms = 0.0;  // (bin_ms: of the fastest build)
        std::vector<double> ydot(y.size());
        for (int k = 0; k < samples; ++k) {
          spm->rebuild_neighbours(y.data());
          const SpmRhs::Rebuild r = spm->rebuild_neighbours(y.data());
          if (1e3 * r.seconds < bms) {
            bms = 1e3 * r.seconds;
            bin_ms = 1e3 * r.binning_seconds;
          }
          for (int twice = 0; twice < 2; ++twice) {
            const auto r0 = std::chrono::steady_clock::now();
            if (spm->evaluate(t, y.data(), ydot.data()) != 0) throw std::runtime_error("RHS failed at t_end");
            if (twice == 1) rms = std::min(rms, 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - r0).count());
          }
        }
        if (wall < best_wall) {
          best_wall = wall;
          best_cpu = cpu;
          best_rhs = rhs.seconds;
          steps = integrator->stats().steps;
          evals = rhs.calls;
          builds = run_builds;
          pairs = spm->counters().force_pairs;
          listed = spm->counters().listed_pairs;
          build_ms = bms;
          binning_ms = bin_ms;
          fastest_rhs_ms = rms;
        }
      }
      const double one_rhs_ms = 1e3 * best_rhs / double(evals);
      std::printf("| %d | %.3g | %zu | %ld | %ld | %zu | %.2f | %.2f | %.2f | %.3g | %.3g | %.3g | %.1f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |\n",
                  th, skin, n, steps, evals, builds, best_wall, best_cpu, best_rhs, double(n) * evals / best_wall,
                  double(n) * evals / best_cpu, double(pairs), double(listed) / double(n), build_ms, one_rhs_ms,
                  build_ms / one_rhs_ms, fastest_rhs_ms, build_ms / fastest_rhs_ms, binning_ms);
      std::fflush(stdout);
    }
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  std::printf("\npeak RSS (ru_maxrss) %ld KiB\n", ru.ru_maxrss);
  return 0;
}

int main(int argc, char** argv) {
  configure_allocator_for_runs();  // as the spmode program does
  try {
    return run_bench(argc, argv);
  } catch (const std::exception& e) {  // a missing or bad case file, say
    std::fprintf(stderr, "bench_pulse3d: %s\n", e.what());
    return 1;
  }
}
