#pragma once
// Small, independent 1D finite-volume ideal MHD solver for shock-tube references
// (docs/riemann.md). Code units mu0 = 1 (Heaviside-Lorentz): magnetic pressure B^2/2.
//
// Conservative variables (rho, rho v_x, rho v_y, rho v_z, B_y, B_z, E) on a uniform grid,
// B_x constant. Fluxes: HLLD (Miyoshi & Kusano 2005, JCP 208, 315) for adiabatic gas and
// the isothermal HLLD (Mignone 2007, JCP 225, 1427) for isothermal gas. Second order:
// piecewise-linear reconstruction of the primitive variables with a slope limiter
// (minmod by default, MC optional) and the two-stage SSP Runge-Kutta (Heun) step.
// No code is shared with the SPH schemes, so the reference is independent of them.
#include <string>
#include <vector>

namespace spmode {

struct GridPrimitive {
  double rho = 1.0, vx = 0.0, vy = 0.0, vz = 0.0, by = 0.0, bz = 0.0;
  double p = 1.0;  // gas pressure (isothermal: ignored, P = cs^2 rho)
};

enum class GridBoundary { transmissive, periodic };
enum class GridLimiter { minmod, mc };

struct GridShockTube {
  GridPrimitive left, right;   // states for x < x0 and x >= x0 (cell centres)
  double x0 = 0.0;
  double xmin = -0.5, xmax = 0.5;
  GridBoundary boundary = GridBoundary::transmissive;
  GridLimiter limiter = GridLimiter::minmod;  // MC overshoots strong shocks (RJ1a p +3%)
  double cfl = 0.6;            // Courant number on max(|v_x| + c_f), 0 < cfl <= 0.8
  bool second_order = true;    // false: first-order Godunov (piecewise constant, Euler)
};

// Cell-centred primitive fields (p = cs^2 rho in the isothermal case).
struct GridState {
  std::vector<double> x, rho, vx, vy, vz, by, bz, p;
};

// Evolves the shock tube to t_end on ncells cells. gamma_or_cs is the adiabatic index
// (isothermal = false) or the isothermal sound speed (isothermal = true). Throws
// std::invalid_argument naming the offending parameter for bad input.
GridState solve_shock_tube_grid(const GridShockTube& setup, int ncells, double t_end,
                                bool isothermal, double gamma_or_cs, double bx);

// The same solver from an arbitrary initial profile (x is taken from `initial`, which must
// be uniform on [setup.xmin, setup.xmax]; setup.left/right/x0 are then unused).
GridState evolve_grid_mhd(const GridShockTube& setup, const GridState& initial, double t_end,
                          bool isothermal, double gamma_or_cs, double bx);

// A named standard problem with everything needed to run it.
struct GridProblem {
  GridShockTube setup;
  double t_end = 0.1;
  bool isothermal = false;
  double gamma_or_cs = 2.0;
  double bx = 0.75;
};

// Standard shock tubes in code units (mu0 = 1), all on [-0.5, 0.5] with x0 = 0:
//   "briowu"     Brio & Wu (1988): gamma = 2, B_x = 0.75, L (1, 0; B_y = 1, p = 1),
//                R (0.125, 0; B_y = -1, p = 0.1), t = 0.1.
//   "rj2a"       Ryu & Jones (1995) Fig. 2a, gamma = 5/3, t = 0.2; their Gaussian-unit fields
//                divided by sqrt(4 pi): B_x = 2/sqrt(4pi), L (1.08; 1.2, 0.01, 0.5;
//                B_y = 3.6/sqrt(4pi), B_z = 2/sqrt(4pi); p = 0.95), R (1; 0, 0, 0;
//                B_y = 4/sqrt(4pi), B_z = 2/sqrt(4pi); p = 1).
//   "rj1a"       Ryu & Jones (1995) Fig. 1a, gamma = 5/3, t = 0.08: B_x = B_y = 5/sqrt(4pi)
//                both sides, L (1; v_x = 10; p = 20), R (1; v_x = -10; p = 1).
//   "briowu_iso" isothermal Brio-Wu-like tube: cs = 1, B_x = 0.75, L (1; B_y = 1),
//                R (0.125; B_y = -1), t = 0.1.
// Throws std::invalid_argument listing the names for an unknown one.
GridProblem standard_shock_tube(const std::string& name);

}  // namespace spmode
