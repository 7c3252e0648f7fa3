// Do the 1D and 2D specialisations of the SPM right-hand side remove the 3D cost? The
// force loop is compiled per dimension (positions of D components, D-component minimum
// image and r^2), so a pair should cost less in 1D and 2D than in 3D. To compare pairs,
// not particles, each dimension gets the same ~58 neighbours inside the support: M4 with
// h/dx = 14.5 in 1D (2 * 2h = 58 dx), 2.15 in 2D (pi (2h)^2 = 58 dx^2), 1.2 in 3D.
// Periodic lattices of about the same N (32768 in 1D, 181^2 in 2D, 32^3 in 3D), 5 %
// jitter, fixed h, isothermal, hydro and MHD with the correction (v, B are 3-vectors in
// every dimension, as 1.5D/2.5D MHD needs). One thread; median of --reps evaluations
// with the list reused (two states 1e-3 dx apart).
//
//   bench_dimensions [--reps N]
//
// Prints a markdown table: dimension, configuration, N, pairs per particle, CPU ns per
// pair and per particle, and the ratio to 3D per pair.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <random>
#include <vector>

#include "bench_clock.hpp"
#include "spmode/core/scheme.hpp"
#include "schemes/spm/spm_rhs.hpp"

using namespace spmode;
using spmode::bench::cpu_now;

namespace {

struct Measured {
  std::size_t n = 0;
  double cpu_seconds = 0.0;  // median per evaluation
  double pairs = 0.0;        // directed force pairs per evaluation
};

Measured measure(int dim, bool magnetic, int reps) {
  const int side = dim == 1 ? 32768 : dim == 2 ? 181 : 32;
  const double hfact = dim == 1 ? 14.5 : dim == 2 ? 2.15 : 1.2;
  SchemeSetup s;
  s.dim = dim;
  for (int d = 0; d < dim; ++d) {
    s.box_min[d] = 0.0;
    s.box_max[d] = 1.0;
    s.periodic[d] = true;
  }
  PhysicsOptions& p = s.physics;
  p.kernel = KernelKind::cubic;
  p.hfact = hfact;
  p.fixed_h = true;
  p.xi = magnetic ? 0.5 : 0.0;
  p.eos = EosKind::isothermal;
  p.cs = 1.0;
  std::size_t n = 1;
  for (int d = 0; d < dim; ++d) n *= side;
  const double dx = 1.0 / side;
  s.masses.assign(n, std::pow(dx, dim));
  s.h0.assign(n, hfact * dx);
  const StateLayout L = layout_for(s);
  std::vector<double> y0(L.size(), 0.0);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double* x = y0.data();
  double* v = x + L.offset(Block::velocity);
  double* b = x + L.offset(Block::magnetic);
  for (std::size_t a = 0; a < n; ++a) {
    std::size_t rest = a;
    for (int d = 0; d < dim; ++d) {
      x[a * dim + d] = (double(rest % side) + 0.5 + 0.05 * u(rng)) * dx;
      rest /= side;
    }
    for (int c = 0; c < 3; ++c) v[3 * a + c] = 0.01 * u(rng);
    if (magnetic) {
      b[3 * a + 0] = 1.0;
      b[3 * a + 1] = 0.5 + 0.01 * u(rng);
      b[3 * a + 2] = 0.2;
    }
  }
  std::vector<double> y1 = y0;
  for (std::size_t i = 0; i < n * dim; ++i) y1[i] += 1e-3 * dx * u(rng);
  auto rhs = make_spm(s, {});
  std::vector<double> ydot(y0.size());
  auto eval = [&](const std::vector<double>& y) {
    if (rhs->evaluate(0.0, y.data(), ydot.data()) != 0) {
      std::fprintf(stderr, "bench_dimensions: evaluate failed: %s\n", rhs->last_error().c_str());
      std::exit(1);
    }
  };
  eval(y0);  // builds the list
  eval(y1);
  std::vector<double> cpu;
  for (int i = 0; i < reps; ++i) {
    const double c0 = cpu_now();
    eval(i % 2 ? y1 : y0);
    cpu.push_back(cpu_now() - c0);
  }
  std::sort(cpu.begin(), cpu.end());
  return {n, cpu[cpu.size() / 2], double(rhs->counters().force_pairs)};
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 7;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--reps") && i + 1 < argc) reps = std::max(1, std::atoi(argv[++i]));
    else {
      std::fprintf(stderr, "usage: bench_dimensions [--reps N]\n");
      return 2;
    }
  }
  omp_set_num_threads(1);
  std::printf("# bench_dimensions: M4, ~58 neighbours in every dimension, fixed h, isothermal, 1 thread\n\n");
  std::printf("| dim | configuration | N | pairs / particle | CPU ns / pair | CPU ns / particle | per pair vs 3D |\n");
  std::printf("|---|---|---:|---:|---:|---:|---:|\n");
  for (bool magnetic : {false, true}) {
    Measured m[3];
    // Interleave the dimensions twice and keep the faster of each: shared-machine noise.
    for (int round = 0; round < 2; ++round)
      for (int dim = 1; dim <= 3; ++dim) {
        const Measured r = measure(dim, magnetic, reps);
        if (round == 0 || r.cpu_seconds < m[dim - 1].cpu_seconds) m[dim - 1] = r;
      }
    const double per_pair_3d = m[2].cpu_seconds / m[2].pairs;
    for (int dim = 1; dim <= 3; ++dim) {
      const Measured& r = m[dim - 1];
      std::printf("| %d | %s | %zu | %.1f | %.1f | %.0f | %.2f |\n", dim,
                  magnetic ? "MHD + correction" : "hydro", r.n, r.pairs / r.n, 1e9 * r.cpu_seconds / r.pairs,
                  1e9 * r.cpu_seconds / r.n, (r.cpu_seconds / r.pairs) / per_pair_3d);
    }
    std::fflush(stdout);
  }
  return 0;
}
