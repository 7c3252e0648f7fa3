// Shock tubes (cases/briowu.toml, cases/briowu_iso.toml) with GSPM and with SPM plus
// artificial dissipation, against the independent 1D grid HLLD reference (grid_mhd.hpp):
// the L1 error of rho, v_x and B_y on [-0.5, 0.5] decreases with resolution and stays
// below stated bounds. Kept small for CI (n = 100 and 200 particles in the left state).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "spmode/io/case.hpp"
#include "spmode/run/diagnostics.hpp"
#include "spmode/analysis/grid_mhd.hpp"
#include "spmode/integrators/integrators.hpp"
#include "spmode/setup/scene.hpp"
#include "spmode/schemes/gspm/gspm.hpp"
#include "spmode/schemes/spm/spm.hpp"

using namespace spmode;

namespace {

struct Errors {
  double rho = 0, vx = 0, by = 0;
  double energy = 0;  // (E(t_end) - E(0)) / E(0), E = sum m (v^2/2 + u + B^2/2rho)
};

double interp(const std::vector<double>& x, const std::vector<double>& q, double xa) {
  const auto it = std::lower_bound(x.begin(), x.end(), xa);
  if (it == x.begin()) return q.front();
  if (it == x.end()) return q.back();
  const std::size_t i = static_cast<std::size_t>(it - x.begin());
  const double w = (xa - x[i - 1]) / (x[i] - x[i - 1]);
  return (1 - w) * q[i - 1] + w * q[i];
}

// Runs the case to t_end with the scheme, returns the L1 errors (1/L) sum |q - q_ref| m/rho
// over the particles in [-0.5, 0.5].
Errors run_tube(const std::string& name, const std::string& scheme, int n, const GridState& ref,
               std::vector<std::string> overrides = {}) {
  overrides.push_back("scene.n=" + std::to_string(n));
  CaseConfig config = load_case(std::string(SPMODE_SOURCE_DIR) + "/cases/" + name + ".toml", overrides);
  const Scheme wanted = scheme == "gspm" ? Scheme::gspm : Scheme::spm;
  config.physics.scheme = Scheme::spm;  // the scene's density pass (same W(h) summation)
  Scene scene = build_scene(config);
  scene.setup.physics.scheme = wanted;
  std::unique_ptr<RightHandSide> rhs;
  if (wanted == Scheme::gspm) rhs = make_gspm(scene.setup);
  else rhs = make_spm(scene.setup);
  std::vector<double> y = scene.y0;
  std::vector<double> f(y.size());
  REQUIRE(rhs->evaluate(0.0, y.data(), f.data()) == 0);
  const double e0 = compute_diagnostics(scene.layout, scene.setup.physics, y, rhs->masses(), rhs->fields()).total();
  double t = 0.0;
  auto integrator = make_integrator(config.integrator, *rhs, 0.0, y);
  integrator->advance_to(config.scene.t_end, y, t);
  REQUIRE(rhs->evaluate(t, y.data(), f.data()) == 0);
  const auto& fl = rhs->fields();
  const auto m = rhs->masses();
  const StateLayout& L = scene.layout;
  Errors e;
  for (std::size_t a = 0; a < L.n; ++a) {
    const double x = y[a];
    if (x < -0.5 || x > 0.5) continue;
    const double w = m[a] / fl.rho[a];
    const double vx = y[L.offset(Block::velocity) + 3 * a];
    const double by = y[L.offset(Block::magnetic) + 3 * a + 1] * fl.rho[a];  // B/rho -> B
    e.rho += w * std::abs(fl.rho[a] - interp(ref.x, ref.rho, x));
    e.vx += w * std::abs(vx - interp(ref.x, ref.vx, x));
    e.by += w * std::abs(by - interp(ref.x, ref.by, x));
  }
  e.energy = compute_diagnostics(L, scene.setup.physics, y, m, fl).total() / e0 - 1.0;
  MESSAGE(name << " " << scheme << " n = " << n << ": L1 rho " << e.rho << ", vx " << e.vx << ", By " << e.by
               << ", energy error " << e.energy);
  return e;
}

// vx_converges = false skips the v_x convergence check (no case needs it since the
// total-energy equation, docs/gspm.md §5: GSPM Brio-Wu v_x used to overshoot behind the
// slow compound wave, L1(v_x) 0.0725 at n = 100 and 0.0738 at n = 200; now 0.118 and
// 0.089 with the former forms, 0.079 and 0.062 with the published induction, 0.089 and
// 0.059 with split_conjugate (the 1D adiabatic default, docs/gspm.md §4), converging).
void check_tube(const std::string& name, const std::string& scheme, const Errors& bound,
                bool vx_converges = true) {
  const GridProblem p = standard_shock_tube(name);
  // 800 cells: its own L1 error (docs/riemann.md, ~1e-3) is well below the SPH errors.
  const GridState ref = solve_shock_tube_grid(p.setup, 800, p.t_end, p.isothermal, p.gamma_or_cs, p.bx);
  const Errors coarse = run_tube(name, scheme, 100, ref);
  const Errors fine = run_tube(name, scheme, 200, ref);
  // Convergence: each error falls when the resolution doubles (observed orders in
  // docs/gspm.md; shocks limit L1 convergence to order <= 1).
  CHECK(fine.rho < coarse.rho);
  if (vx_converges) CHECK(fine.vx < coarse.vx);
  CHECK(fine.by < coarse.by);
  // Bounds at n = 200: the measured values (docs/gspm.md table) x ~1.3.
  CHECK(fine.rho < bound.rho);
  CHECK(fine.vx < bound.vx);
  CHECK(fine.by < bound.by);
}

}  // namespace

TEST_CASE("shock tubes: Brio-Wu converges to the grid reference with GSPM") {
  check_tube("briowu", "gspm", {0.018, 0.076, 0.054});  // split_conjugate (1D adiabatic default)
}
TEST_CASE("shock tubes: Brio-Wu converges to the grid reference with SPM + dissipation") {
  check_tube("briowu", "spm", {0.032, 0.125, 0.08});
}
TEST_CASE("shock tubes: isothermal Brio-Wu converges with GSPM") {
  check_tube("briowu_iso", "gspm", {0.025, 0.13, 0.069});  // split_conservative induction (isothermal default)
}
TEST_CASE("shock tubes: isothermal Brio-Wu converges with SPM + dissipation") {
  check_tube("briowu_iso", "spm", {0.028, 0.09, 0.066});
}

// Total energy (docs/gspm.md §5). With xi = 0 GSPM's energy equation conserves
// E = sum m (v^2/2 + u + B^2/2rho) per RHS evaluation (test_gspm), so on Brio-Wu E changes
// only by the time-integration error (measured 1.1e-7 at n = 100 with the case's rtol 1e-5,
// 3.3e-10 with rtol 1e-7: the shock switch makes the RHS non-smooth; bound 1e-6).
// With the case's xi = 1/2 the correction force does work (not conservative, like SPM's):
// measured +0.78 % at n = 200 (+0.51 % at n = 400; +0.58 % and +0.24 % with the published
// induction); bound 1 %. The old gas-share energy equation lost
// 2.5 % here.
TEST_CASE("shock tubes: GSPM Brio-Wu conserves total energy (xi = 0) and nearly (xi = 1/2)") {
  const GridProblem p = standard_shock_tube("briowu");
  const GridState ref = solve_shock_tube_grid(p.setup, 400, p.t_end, p.isothermal, p.gamma_or_cs, p.bx);
  const Errors zero = run_tube("briowu", "gspm", 100, ref, {"physics.xi=0"});
  CHECK(std::abs(zero.energy) < 1e-6);
  const Errors half = run_tube("briowu", "gspm", 200, ref);
  CHECK(std::abs(half.energy) < 0.01);
}

// RJ1a (strong fast shocks, B_n = B_t; low-beta expansion at the mirrored interface of the
// periodic box): GSPM runs through with the conservative energy equation (no low-beta blend,
// docs/gspm.md §5) and converges. Measured n = 100 / 200 (split_conjugate, the 1D adiabatic
// default): rho 0.063 / 0.035, v_x 0.200 / 0.120, B_y 0.095 / 0.050, energy -0.22 % / -0.19 %
// (the xi = 1/2 correction's work).
// Bounds: the n = 200 values x ~1.3 (docs/gspm.md §7; n = 800 in bench/gspm_shocktube).
TEST_CASE("shock tubes: RJ1a converges to the grid reference with GSPM") {
  check_tube("rj1a", "gspm", {0.045, 0.155, 0.065});
}
