// Neighbour search benchmark: tree build and neighbour queries for 3D random and cubic
// lattice particles in a periodic unit box, about 58 neighbours each (M4 support 2), and
// the 3D pulse's start (13600 close-packed particles, skin 0.1 * 2h, 68 listed; 5 x the
// repeats), as built and with every coordinate jittered by a normal 0.05 dx (a lattice
// after some evolution: "pulse~"), on 1 and 2 OpenMP threads. Prints one table row per
// (distribution, N, threads).
//
//   bench_neighbours [max_n=1e6] [repeats=3] [order=as_found]
//
// order: the lists' ListOrder, as_found (the SPM right-hand side's: no sort) or ascending
// (GSPM's).
//
// The search is the automatic one (the cell list here). "build" is wrapping + binning
// (parallel from 2000 particles), "query" the neighbour search, exact pair filter and the
// lists' assembly ("of which assembly": after the search, the copy of the skin state and,
// on the portable path, the sorted CSR from the search's half lists). Each timing is the minimum over
// `repeats` builds after one warm-up, thread counts interleaved so that load from other
// processes affects both alike; "speedup" is query(1 thread) / query(2 threads) of this run.
// "whole" is the wall time of build() itself: binning, query, the release of the build's
// buffers and the skin state, with its allocations and page faults (the spmode program
// runs with glibc's mmap threshold fixed at 1 MiB, configure_allocator_for_runs in
// run.hpp: run this with MALLOC_MMAP_THRESHOLD_=1048576 for the same allocator).
// "query CPU" is the process CPU time of the query phase (all threads): unlike the wall time
// it does not grow when other processes take the cores, so it shows the work itself.
// "page faults / build": the process's minor faults during the timed builds, per build
// (each first touch of a fresh page, or of a fresh huge page, is one).
#include <omp.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "spmode/core/box.hpp"
#include "spmode/neighbours/neighbours.hpp"

using namespace spmode;

namespace {

constexpr double kSupport = 2.0;     // M4 cubic spline
constexpr double kNeighbours = 58.0;  // target mean neighbour count

struct Particles {
  std::vector<double> x, h;
  Box<3> box = unit_box();
  double skin = 0.0;

  static Box<3> unit_box() {
    Box<3> box;
    box.lo = {0.0, 0.0, 0.0};
    box.hi = {1.0, 1.0, 1.0};
    box.periodic = {true, true, true};
    return box;
  }
};

// The start of cases/pulse3d_close_packed.toml as src/setup/scene.cpp builds it: close-packed
// 34 x 20 x 20 in [-2, 2] x [-1, -1 + 20 dy] x [-1, -1 + 20 dz] (dx = 4/34), periodic,
// h = 1.2 (V/N)^(1/3),
// and bench_pulse3d's skin 0.1 * 2 h: 68 listed neighbours per particle.
Particles pulse_particles() {
  const double dx = 4.0 / 34.0, dy = dx * std::sqrt(3.0) / 2.0, dz = dx * std::sqrt(6.0) / 3.0;
  Particles p;
  p.box.lo = {-2.0, -1.0, -1.0};
  p.box.hi = {2.0, -1.0 + 20 * dy, -1.0 + 20 * dz};
  for (int k = 0; k < 20; ++k)
    for (int j = 0; j < 20; ++j)
      for (int i = 0; i < 34; ++i) {
        p.x.push_back(-2.0 + dx * (i + 0.25 + 0.5 * (j % 2) + 0.5 * (k % 2)));
        p.x.push_back(-1.0 + dy * (j + 0.25 + (k % 2) / 3.0));
        p.x.push_back(-1.0 + dz * (k + 0.5));
      }
  const std::size_t n = p.x.size() / 3;
  const double h = 1.2 * std::cbrt(p.box.volume() / double(n));
  p.h.assign(n, h);
  p.skin = 0.1 * 2.0 * h;
  return p;
}

// p with every coordinate moved by a normal deviate of standard deviation sigma.
Particles jittered(Particles p, double sigma, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, sigma);
  for (double& xi : p.x) xi += normal(rng);
  return p;
}

// Uniform random positions; h from (4/3) pi (support h)^3 N = 58 in the unit box.
Particles random_particles(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Particles p;
  p.x.resize(3 * n);
  for (double& xi : p.x) xi = unit(rng);
  const double h = std::cbrt(3.0 * kNeighbours / (4.0 * M_PI * n)) / kSupport;
  p.h.assign(n, h);
  return p;
}

// Cubic lattice with m = round(N^(1/3)) per side; h = 1.2 dx gives 56 neighbours
// (integer vectors with |v|^2 < 2.4^2: 6 + 12 + 8 + 6 + 24).
Particles lattice_particles(std::size_t n_target) {
  const std::size_t m = static_cast<std::size_t>(std::llround(std::cbrt(double(n_target))));
  const double dx = 1.0 / m;
  Particles p;
  p.x.reserve(3 * m * m * m);
  for (std::size_t i = 0; i < m; ++i)
    for (std::size_t j = 0; j < m; ++j)
      for (std::size_t k = 0; k < m; ++k) {
        p.x.push_back((i + 0.5) * dx);
        p.x.push_back((j + 0.5) * dx);
        p.x.push_back((k + 0.5) * dx);
      }
  p.h.assign(m * m * m, 1.2 * dx);
  return p;
}

struct Timing {
  double build = std::numeric_limits<double>::infinity();
  double query = std::numeric_limits<double>::infinity();
  double query_cpu = std::numeric_limits<double>::infinity();
  double assembly = std::numeric_limits<double>::infinity();
  double whole = std::numeric_limits<double>::infinity();
  double mean_neighbours = 0.0;
  long faults = 0;  // minor page faults in all the timed builds
  int builds = 0;
};

// Minor page faults of the process so far (a fresh page touched is one).
long minor_faults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

void run(const char* name, const Particles& p, int repeats, ListOrder order) {
  const std::size_t n = p.h.size();
  const int thread_counts[2] = {1, 2};
  Timing timing[2];
  NeighbourList<3> list(p.box, kSupport, p.skin);
  list.set_order(order);
  list.build(p.x, p.h);  // warm-up: allocations, page faults
  for (int r = 0; r < repeats; ++r)
    for (int t = 0; t < 2; ++t) {
      omp_set_num_threads(thread_counts[t]);
      const long f0 = minor_faults();
      const auto w0 = std::chrono::steady_clock::now();
      list.build(p.x, p.h);
      timing[t].faults += minor_faults() - f0;
      ++timing[t].builds;
      timing[t].whole = std::min(timing[t].whole,
                                 std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count());
      timing[t].build = std::min(timing[t].build, list.last_timings().tree_seconds);
      timing[t].query = std::min(timing[t].query, list.last_timings().query_seconds);
      timing[t].query_cpu = std::min(timing[t].query_cpu, list.last_timings().query_cpu_seconds);
      timing[t].assembly = std::min(timing[t].assembly, list.last_timings().assembly_seconds);
      timing[t].mean_neighbours = double(list.total_pairs()) / n;
    }
  for (int t = 0; t < 2; ++t)
    std::printf("| %-7s | %8zu | %d | %5.1f | %8.0f | %8.0f | %8.0f | %8.0f | %5.2f | %8.0f | %8.1f |\n", name,
                n, thread_counts[t], timing[t].mean_neighbours, 1e9 * timing[t].build / n,
                1e9 * timing[t].query / n, 1e9 * timing[t].assembly / n, 1e9 * timing[t].query_cpu / n,
                timing[0].query / timing[t].query, 1e9 * timing[t].whole / n,
                double(timing[t].faults) / timing[t].builds);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  const double max_n = argc > 1 ? std::atof(argv[1]) : 1e6;
  const int repeats = argc > 2 ? std::atoi(argv[2]) : 3;
  const std::string order_name = argc > 3 ? argv[3] : "as_found";
  if (order_name != "as_found" && order_name != "ascending") {
    std::fprintf(stderr, "bench_neighbours: order %s: expected as_found or ascending\n", order_name.c_str());
    return 2;
  }
  const ListOrder order = order_name == "as_found" ? ListOrder::as_found : ListOrder::ascending;
  std::printf("# lists %s\n", order_name.c_str());
  std::printf("| particles | N | threads | neighbours | build ns/particle | query ns/particle |"
              " of which assembly | query CPU ns/particle | query speedup | whole ns/particle |"
              " page faults / build |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  const Particles pulse = pulse_particles();
  run("pulse", pulse, 5 * repeats, order);
  run("pulse~", jittered(pulse, 0.05 * 4.0 / 34.0, 7), 5 * repeats, order);
  for (double n : {1e4, 1e5, 1e6}) {
    if (n > max_n) break;
    const int reps = n >= 1e6 ? std::max(1, repeats - 1) : repeats;
    run("random", random_particles(static_cast<std::size_t>(n), 42), reps, order);
    run("lattice", lattice_particles(static_cast<std::size_t>(n)), reps, order);
  }
  return 0;
}
