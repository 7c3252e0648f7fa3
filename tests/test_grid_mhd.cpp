// Tests for the 1D grid MHD reference solver (include/spmode/analysis/grid_mhd.hpp): convergence to
// the exact Sod and isothermal solutions, conservation with periodic boundaries, Brio-Wu
// self-convergence, the B_x-only degenerate HLLD case, bad input.
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "spmode/analysis/grid_mhd.hpp"
#include "spmode/schemes/gspm/riemann.hpp"

using namespace spmode;

namespace {

// Exact Sod density (Toro 2009 §4.5 sampling), left rarefaction + contact + right shock.
// P* and u* come from solve_compressive_riemann (itself checked against Rankine-Hugoniot
// and Toro's Table 4.2 in test_riemann.cpp); the sampling formulas are written here.
double sod_density(double x, double t, double g) {
  const double rl = 1.0, pl = 1.0, rr = 0.125, pr = 0.1;
  RiemannOptions opt;
  opt.isothermal = false;
  opt.gamma = g;
  RiemannSide L, R;
  L.rho = rl; L.p = pl; R.rho = rr; R.p = pr;
  const auto star = solve_compressive_riemann(L, R, opt);
  const double ps = star[0], us = star[1];
  const double al = std::sqrt(g * pl / rl), ar = std::sqrt(g * pr / rr);
  const double s = x / t;
  if (s < us) {
    const double rsl = rl * std::pow(ps / pl, 1.0 / g);
    const double asl = al * std::pow(ps / pl, 0.5 * (g - 1) / g);
    if (s < -al) return rl;
    if (s > us - asl) return rsl;
    // inside the fan
    return rl * std::pow(2.0 / (g + 1) + (g - 1) / ((g + 1) * al) * (-s), 2.0 / (g - 1));
  }
  const double mu = (g - 1) / (g + 1);
  const double shock = ar * std::sqrt((g + 1) / (2 * g) * ps / pr + (g - 1) / (2 * g));
  if (s > shock) return rr;
  return rr * (ps / pr + mu) / (mu * ps / pr + 1.0);
}

GridShockTube sod_setup() {
  GridShockTube s;
  s.left = GridPrimitive{1.0, 0, 0, 0, 0, 0, 1.0};
  s.right = GridPrimitive{0.125, 0, 0, 0, 0, 0, 0.1};
  return s;
}

double l1_density_error_sod(int n, double bx) {
  const double t = 0.15, g = 1.4;
  const GridState s = solve_shock_tube_grid(sod_setup(), n, t, false, g, bx);
  double err = 0.0;
  for (int i = 0; i < n; ++i) err += std::abs(s.rho[i] - sod_density(s.x[i], t, g));
  return err / n;  // dx * sum over a unit domain
}

// Totals of the conservative variables (rho, m, B_y, B_z, E) times dx.
std::array<double, 7> totals(const GridState& s, double gamma, double bx, bool iso) {
  std::array<double, 7> q{};
  const double dx = 1.0 / s.x.size();
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    const double v2 = s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i] + s.vz[i] * s.vz[i];
    const double b2 = bx * bx + s.by[i] * s.by[i] + s.bz[i] * s.bz[i];
    q[0] += dx * s.rho[i];
    q[1] += dx * s.rho[i] * s.vx[i];
    q[2] += dx * s.rho[i] * s.vy[i];
    q[3] += dx * s.rho[i] * s.vz[i];
    q[4] += dx * s.by[i];
    q[5] += dx * s.bz[i];
    q[6] += iso ? 0.0 : dx * (s.p[i] / (gamma - 1) + 0.5 * s.rho[i] * v2 + 0.5 * b2);
  }
  return q;
}

// L1 distance between a grid of n cells and one of 2n cells averaged pairwise onto it.
double l1_restricted(const std::vector<double>& coarse, const std::vector<double>& fine) {
  double d = 0.0;
  for (std::size_t i = 0; i < coarse.size(); ++i)
    d += std::abs(coarse[i] - 0.5 * (fine[2 * i] + fine[2 * i + 1]));
  return d / coarse.size();
}

}  // namespace

TEST_CASE("B = 0: Sod converges to the exact solution at about first order") {
  const double e100 = l1_density_error_sod(100, 0.0);
  const double e200 = l1_density_error_sod(200, 0.0);
  const double e400 = l1_density_error_sod(400, 0.0);
  MESSAGE("Sod L1(rho): N=100 " << e100 << ", 200 " << e200 << ", 400 " << e400
          << ", order " << std::log2(e100 / e400) / 2.0);
  CHECK(e200 < e100);
  CHECK(e400 < e200);
  // Discontinuities limit the L1 order to ~1 (shock) and ~2/3 (smeared contact);
  // demand at least 0.6 over the factor 4 in resolution and a small error at N = 400.
  CHECK(std::log2(e100 / e400) / 2.0 > 0.6);
  CHECK(e400 < 5e-3);
}

TEST_CASE("a field B_x alone does not change a hydrodynamic Riemann problem") {
  // With B_y = B_z = 0 the Lorentz force vanishes in 1D; HLLD passes through its degenerate
  // branches. The density must match the B = 0 run up to the extra numerical dissipation
  // of the larger wave-speed estimates (measured L1 difference 4.8e-5 at N = 200).
  const GridState a = solve_shock_tube_grid(sod_setup(), 200, 0.15, false, 1.4, 0.0);
  const GridState b = solve_shock_tube_grid(sod_setup(), 200, 0.15, false, 1.4, 0.5);
  double diff = 0.0;
  for (std::size_t i = 0; i < a.rho.size(); ++i) diff += std::abs(a.rho[i] - b.rho[i]) / 200;
  MESSAGE("L1 difference B_x = 0.5 vs 0: " << diff);
  // The fast speed estimate with B_x = 0.5 is larger, so HLLD is more diffusive near the
  // rarefaction head; both solutions are within the discretisation error of the exact one.
  CHECK(diff < 0.5 * l1_density_error_sod(200, 0.0));
  for (std::size_t i = 0; i < a.rho.size(); ++i) {
    CHECK(std::abs(b.by[i]) < 1e-14);  // no transverse field is ever generated
    CHECK(std::abs(b.vy[i]) < 1e-14);
  }
}

TEST_CASE("periodic boundaries: mass, momentum, field and energy conserved to round-off") {
  for (const char* name : {"briowu", "rj2a", "briowu_iso"}) {
    GridProblem g = standard_shock_tube(name);
    g.setup.boundary = GridBoundary::periodic;
    const GridState s0 = solve_shock_tube_grid(g.setup, 200, 0.0, g.isothermal, g.gamma_or_cs, g.bx);
    const GridState s1 = solve_shock_tube_grid(g.setup, 200, 0.05, g.isothermal, g.gamma_or_cs, g.bx);
    const auto q0 = totals(s0, g.gamma_or_cs, g.bx, g.isothermal);
    const auto q1 = totals(s1, g.gamma_or_cs, g.bx, g.isothermal);
    for (int k = 0; k < 7; ++k) {
      INFO(name << " component " << k << ": " << q0[k] << " -> " << q1[k]);
      // Fluxes telescope exactly; ~100 steps x 200 cells of round-off plus the
      // primitive/conservative round trip: 1e-12 on O(1) totals.
      CHECK(std::abs(q1[k] - q0[k]) < 1e-12 * (1.0 + std::abs(q0[k])));
    }
  }
}

TEST_CASE("Brio-Wu: self-convergence from 400 to 800 to 1600 cells") {
  const GridProblem g = standard_shock_tube("briowu");
  const GridState s400 = solve_shock_tube_grid(g.setup, 400, g.t_end, false, g.gamma_or_cs, g.bx);
  const GridState s800 = solve_shock_tube_grid(g.setup, 800, g.t_end, false, g.gamma_or_cs, g.bx);
  const GridState s1600 = solve_shock_tube_grid(g.setup, 1600, g.t_end, false, g.gamma_or_cs, g.bx);
  for (auto field : {&GridState::rho, &GridState::vx, &GridState::by}) {
    const double d1 = l1_restricted(s400.*field, s800.*field);
    const double d2 = l1_restricted(s800.*field, s1600.*field);
    MESSAGE("Brio-Wu self-convergence L1: 400-800 " << d1 << ", 800-1600 " << d2
            << " (order " << std::log2(d1 / d2) << ")");
    // Differences must shrink by a clear factor (> 2^0.5) with doubled resolution.
    CHECK(d2 < d1 / std::sqrt(2.0));
  }
  // Bounds of the solution: no overshoot above the left state (1% allowed; every wave
  // lowers rho from 1 except the shocks, whose post-shock values stay below 0.7), the
  // right fast rarefaction lowers rho below 0.125 but nowhere near vacuum (> 0.1),
  // B_y between its initial values.
  for (std::size_t i = 0; i < s1600.rho.size(); ++i) {
    CHECK(s1600.rho[i] > 0.1);
    CHECK(s1600.rho[i] < 1.0 + 0.01);
    CHECK(std::abs(s1600.by[i]) < 1.0 + 0.01);
  }
}

TEST_CASE("isothermal HLLD: plateau of an isothermal shock tube matches the exact solver") {
  // B = 0, cs = 1: rarefaction + shock with one star state (no contact in isothermal gas),
  // rho* = P*/cs^2 from the exact isothermal solver of riemann.hpp.
  GridShockTube s;
  s.left = GridPrimitive{1.0, 0, 0, 0, 0, 0, 1.0};
  s.right = GridPrimitive{0.125, 0, 0, 0, 0, 0, 0.125};
  RiemannOptions opt;
  RiemannSide L, R;
  L.rho = 1.0; R.rho = 0.125;
  const auto star = solve_compressive_riemann(L, R, opt);
  const double t = 0.15;
  const GridState g = solve_shock_tube_grid(s, 800, t, true, 1.0, 0.0);
  // Sample well inside the plateau: between the rarefaction tail u* - c and the shock
  // (speed from j = sqrt(rho_R rho*) cs: s = u_R + cs sqrt(rho*/rho_R)).
  const double tail = (star[1] - 1.0) * t;
  const double shock = std::sqrt(star[0] / 0.125) * t;
  int count = 0;
  for (std::size_t i = 0; i < g.x.size(); ++i) {
    const double x = g.x[i];
    if (x > tail + 0.02 && x < shock - 0.02) {
      ++count;
      CHECK(std::abs(g.rho[i] - star[0]) < 2e-3 * star[0]);  // smooth plateau, 800 cells
      CHECK(std::abs(g.vx[i] - star[1]) < 2e-3);
    }
  }
  CHECK(count > 50);
}

TEST_CASE("standard problems run and bad input gives a clear error") {
  for (const char* name : {"rj1a", "briowu_iso"}) {
    const GridProblem g = standard_shock_tube(name);
    const GridState s = solve_shock_tube_grid(g.setup, 200, g.t_end, g.isothermal, g.gamma_or_cs, g.bx);
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      CHECK(s.rho[i] > 0.0);
      CHECK(std::isfinite(s.p[i]));
    }
  }
  CHECK_THROWS_AS(standard_shock_tube("sod"), std::invalid_argument);
  const GridProblem g = standard_shock_tube("briowu");
  CHECK_THROWS_AS(solve_shock_tube_grid(g.setup, 2, 0.1, false, 2.0, 0.75), std::invalid_argument);
  CHECK_THROWS_AS(solve_shock_tube_grid(g.setup, 100, 0.1, false, 1.0, 0.75), std::invalid_argument);
  GridShockTube bad = g.setup;
  bad.cfl = 1.5;
  CHECK_THROWS_AS(solve_shock_tube_grid(bad, 100, 0.1, false, 2.0, 0.75), std::invalid_argument);
  bad = g.setup;
  bad.left.rho = -1.0;
  CHECK_THROWS_AS(solve_shock_tube_grid(bad, 100, 0.1, false, 2.0, 0.75), std::invalid_argument);
}
