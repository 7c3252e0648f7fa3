// GSPM right-hand side (docs/method.md §3, docs/gspm.md): equilibrium, conservation, the
// Riemann force at a velocity jump, the V^2 interpolation, options and errors, thread
// determinism, and the linear analysis of the slow wave along B (dispersion.hpp).
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "spmode/analysis/dispersion.hpp"
#include "spmode/kernels/kernels.hpp"
#include "spmode/schemes/gspm/riemann.hpp"
#include "spmode/schemes/gspm/gspm.hpp"
#include "schemes/gspm/gspm_rhs.hpp"
#include "test_spm_support.hpp"

using namespace spmode;
using namespace spm_test;

namespace {

PhysicsOptions gspm_physics(EosKind eos, int order, const char* interp, bool fixed_h = true, double xi = 0.5) {
  PhysicsOptions p;
  p.scheme = Scheme::gspm;
  p.kernel = KernelKind::cubic;
  p.hfact = 1.2;
  p.fixed_h = fixed_h;
  p.eos = eos;
  p.cs = 1.0;
  p.gamma = 5.0 / 3.0;
  p.xi = xi;
  p.gspm_order = order;
  p.gspm_interpolation = interp;
  return p;
}

// B/rho from a physical field with the scene's own summation density (one evaluation).
void set_uniform_field(Scene& s, const std::array<double, 3>& B) {
  auto rhs = make_gspm(s.setup);
  evaluate(*rhs, s.y);
  const auto rho = rhs->fields().rho;
  double* b = s.block(Block::magnetic);
  for (std::size_t a = 0; a < s.n(); ++a)
    for (int k = 0; k < 3; ++k) b[a * 3 + k] = B[k] / rho[a];
}

// The GspmOptions the identities below are checked for: the published default and each
// former form it replaced (docs/gspm.md §2-§5), and the split inductions (§4). Each
// identity must hold for all of them.
std::vector<GspmOptions> variants() {
  std::vector<GspmOptions> v(9);
  v[1].induction = GspmInduction::consistent;
  v[6].induction = GspmInduction::split;
  v[7].induction = GspmInduction::split_conservative;
  v[8].induction = GspmInduction::published;  // v[0]: automatic, 1D: split_conservative or split_conjugate
  v[2].limiter = GspmLimiter::minmod3;
  v[3].shock_switch = false;
  v[4].force_kernel = GspmForceKernel::sqrt2_h;  // Inutsuka's published weight
  v[4].force_omega = false;
  v[5].force_kernel = GspmForceKernel::sqrt2_h;  // the former default
  v.emplace_back().entropy_fallback = true;      // the rotor's option (docs/gspm.md §9)
  v.emplace_back().induction = GspmInduction::split_conjugate;  // v[0] in 1D adiabatic runs
  v.emplace_back().induction = GspmInduction::split_conjugate_flux;
  return v;
}

void set_energy(Scene& s, double u0) {
  if (!s.layout.has_energy) return;
  double* u = s.block(Block::energy);
  for (std::size_t a = 0; a < s.n(); ++a) u[a] = u0;
}


}  // namespace

// 1. A uniform periodic lattice with uniform B and v is an equilibrium: every pair has its
// mirror image and every pair Riemann problem is a uniform state (which returns itself).
// Tolerance 1e-12 of (P + B^2)/(rho h), the size of a single pair term.
TEST_CASE("GSPM: uniform lattice with uniform B and v gives a zero RHS") {
  for (int dim = 1; dim <= 2; ++dim)
    for (EosKind eos : {EosKind::isothermal, EosKind::adiabatic})
      for (int order : {1, 2})
        for (const char* interp : {"point", "linear", "cubic"})
          for (bool fixed_h : {true, false})
            for (std::size_t variant = 0; variant < variants().size(); ++variant) {
            CAPTURE(dim); CAPTURE(static_cast<int>(eos)); CAPTURE(order); CAPTURE(interp); CAPTURE(fixed_h);
            CAPTURE(variant);
            Scene s = lattice(dim, dim == 1 ? 16 : 10, gspm_physics(eos, order, interp, fixed_h));
            const std::array<double, 3> B{0.42, -0.56, 0.3};
            set_energy(s, 1.3);
            set_uniform_field(s, B);
            double* v = s.block(Block::velocity);
            for (std::size_t a = 0; a < s.n(); ++a) { v[a * 3] = 0.3; v[a * 3 + 1] = -0.2; v[a * 3 + 2] = 0.1; }
            auto rhs = make_gspm(s.setup, variants()[variant]);
            const auto f = evaluate(*rhs, s.y);
            const auto& fl = rhs->fields();
            const double scale = (fl.pressure[0] + 0.5) / (fl.rho[0] * fl.h[0]);
            CHECK(max_abs(f.data() + s.layout.offset(Block::velocity), s.n() * 3) <= 1e-12 * scale);
            CHECK(max_abs(f.data() + s.layout.offset(Block::magnetic), s.n() * 3) <= 1e-12 * scale);
            if (s.layout.has_energy)
              CHECK(max_abs(f.data() + s.layout.offset(Block::energy), s.n()) <= 1e-12 * scale);
            CHECK(rhs->courant_dt() > 0.0);
            CHECK(rhs->counters().riemann_solves > 0);
          }
}

// 2. xi = 0: the pair force is antisymmetric (mirror-symmetric Riemann problem, symmetric
// G_ab), so total momentum is conserved; with B = 0 the energy equation (p* v* work)
// conserves total energy sum m (v^2/2 + u). Random particles, velocities, fields.
// Tolerance 1e-10 of sum m |dv/dt| (the Riemann solver's Newton tolerance is 1e-12 on
// ln P*, mirrored solves agree to that level, not bit for bit).
TEST_CASE("GSPM: xi = 0 conserves momentum; B = 0 adiabatic conserves energy") {
  for (int dim = 1; dim <= 2; ++dim)
    for (EosKind eos : {EosKind::isothermal, EosKind::adiabatic})
      for (int order : {1, 2})
        for (const char* interp : {"point", "linear", "cubic"})
          for (bool magnetic : {true, false})
            for (std::size_t variant = 0; variant < variants().size(); ++variant) {
            CAPTURE(dim); CAPTURE(static_cast<int>(eos)); CAPTURE(order); CAPTURE(interp); CAPTURE(magnetic);
            CAPTURE(variant);
            Scene s = lattice(dim, dim == 1 ? 24 : 14, gspm_physics(eos, order, interp, false, 0.0), 0.15, 0.2, 11);
            randomise(s, Block::velocity, 0.3, 5);
            if (magnetic) randomise(s, Block::magnetic, 0.8, 6);
            if (s.layout.has_energy) {
              double* u = s.block(Block::energy);
              for (std::size_t a = 0; a < s.n(); ++a) u[a] = 1.0 + 0.5 * std::sin(7.0 * a);
            }
            auto rhs = make_gspm(s.setup, variants()[variant]);
            const auto f = evaluate(*rhs, s.y);
            const auto m = rhs->masses();
            const double* dv = f.data() + s.layout.offset(Block::velocity);
            const double* v = s.block(Block::velocity);
            double total[3] = {0, 0, 0}, size = 0.0, power = 0.0, power_size = 0.0;
            for (std::size_t a = 0; a < s.n(); ++a)
              for (int k = 0; k < 3; ++k) {
                total[k] += m[a] * dv[a * 3 + k];
                size += m[a] * std::abs(dv[a * 3 + k]);
                power += m[a] * v[a * 3 + k] * dv[a * 3 + k];
                power_size += m[a] * std::abs(v[a * 3 + k] * dv[a * 3 + k]);
              }
            for (int k = 0; k < 3; ++k) CHECK(std::abs(total[k]) <= 1e-10 * size);
            if (!magnetic && s.layout.has_energy) {
              const double* du = f.data() + s.layout.offset(Block::energy);
              for (std::size_t a = 0; a < s.n(); ++a) power += m[a] * du[a];
              CHECK(std::abs(power) <= 1e-10 * power_size);
            }
          }
}

// 2b. Total energy with magnetic fields (adiabatic, xi = 0; docs/gspm.md §5): the energy
// equation is the pair work (T.e_ab)*.(v* - v_a) G_ab minus the magnetic energy change of
// the induction equation, so dE/dt from f by the chain rule,
// E = sum m (v^2/2 + u + B^2/2rho), drho/dt = (1/Omega) sum m v_ab.grad W(h_a) (the SPM
// test helper, independent brute-force pair sum), is the sum over pairs of the
// antisymmetric flux m_a m_b (T.e_ab)*.v* G_ab: zero up to the mirror asymmetry of the
// Newton solves (1e-12 on ln P*), hence the tolerance 1e-10 of the sum of magnitudes of
// the particle terms. The chain-rule drho/dt is checked against a centred difference of
// GSPM's own summation density along v (eps = 1e-5: the O(eps^2 |v/h|^3) truncation is
// ~1e-7 of drho/dt at |v| = 0.4, h = 0.05; tolerance 1e-6).
TEST_CASE("GSPM: adiabatic MHD, xi = 0: dE/dt = 0 per RHS evaluation") {
  for (int dim = 1; dim <= 2; ++dim)
    for (int order : {1, 2})
      for (const char* interp : {"point", "linear", "cubic"})
        for (bool fixed_h : {true, false})
          for (std::size_t variant = 0; variant < variants().size(); ++variant) {
          CAPTURE(dim); CAPTURE(order); CAPTURE(interp); CAPTURE(fixed_h); CAPTURE(variant);
          const GspmOptions opt = variants()[variant];
          PhysicsOptions p = gspm_physics(EosKind::adiabatic, order, interp, fixed_h, 0.0);
          p.h_tolerance = 1e-13;
          Scene s = lattice(dim, dim == 1 ? 24 : 14, p, 0.15, 0.2, 31);
          randomise(s, Block::velocity, 0.4, 32);
          randomise(s, Block::magnetic, 1.0, 33);
          double* u = s.block(Block::energy);
          for (std::size_t a = 0; a < s.n(); ++a) u[a] = 1.0 + 0.5 * std::sin(5.0 * a);
          auto rhs = make_gspm(s.setup, opt);
          const auto f = evaluate(*rhs, s.y);
          const Rate r = dim == 1 ? energy_rate<1>(s, *rhs, f) : energy_rate<2>(s, *rhs, f);
          CAPTURE(r.value); CAPTURE(r.scale);
          CHECK(std::abs(r.value) <= 1e-10 * r.scale);
          // The old gas-share energy equation (P*_gas (v_a - v*).e_ab G) gave |dE/dt| of a
          // few 1e-2 of the scale here: the check above fails for any formulation that
          // leaves the magnetic energy out of the pair flux.
          // xi != 0: the correction force -xi_a B_a sum_b (Bbar.e) G_ab is a per-particle
          // force without a pair partner (it breaks momentum conservation too), and the
          // energy changes by exactly its work: dE/dt = sum m v.(dv/dt(xi) - dv/dt(0)).
          {
            Scene sx = s;
            sx.setup.physics.xi = 0.5;
            auto rx = make_gspm(sx.setup, opt);
            const auto fx = evaluate(*rx, sx.y);
            const Rate rxi = dim == 1 ? energy_rate<1>(sx, *rx, fx) : energy_rate<2>(sx, *rx, fx);
            const double* v = s.block(Block::velocity);
            const double* a0 = f.data() + s.layout.offset(Block::velocity);
            const double* ax = fx.data() + s.layout.offset(Block::velocity);
            double work = 0.0;
            for (std::size_t a = 0; a < s.n(); ++a)
              for (int k = 0; k < 3; ++k) work += s.setup.masses[a] * v[a * 3 + k] * (ax[a * 3 + k] - a0[a * 3 + k]);
            CHECK(std::abs(work) > 1e-6 * rxi.scale);  // the correction does work here
            CHECK(std::abs(rxi.value - work) <= 1e-10 * rxi.scale);
          }
          if (order == 1 && std::string(interp) == "linear") {
            const std::vector<double> drho = dim == 1 ? density_rate<1>(s, rhs->fields())
                                                      : density_rate<2>(s, rhs->fields());
            const double eps = 1e-5;
            Scene sp = s, sm = s;
            const double* v = s.block(Block::velocity);
            for (std::size_t a = 0; a < s.n(); ++a)
              for (int d = 0; d < dim; ++d) {
                sp.block(Block::position)[a * dim + d] += eps * v[a * 3 + d];
                sm.block(Block::position)[a * dim + d] -= eps * v[a * 3 + d];
              }
            auto rp = make_gspm(sp.setup), rm = make_gspm(sm.setup);
            evaluate(*rp, sp.y);
            evaluate(*rm, sm.y);
            double worst = 0.0, size = max_abs(drho.data(), drho.size());
            for (std::size_t a = 0; a < s.n(); ++a)
              worst = std::max(worst, std::abs((rp->fields().rho[a] - rm->fields().rho[a]) / (2 * eps) - drho[a]));
            CHECK(worst <= 1e-6 * size);
          }
        }
}

// The entropy fallback (GspmOptions::entropy_fallback, the case key
// physics.gspm_entropy_fallback; docs/gspm.md §9) replaces a second-order pair solution by
// the first-order one only with an energy equation at second order: on a random adiabatic
// MHD state it changes the second-order RHS (some pair gives a partner a negative entropy
// share there), the case key gives the option's RHS bit for bit, and at first order or
// isothermal it leaves the RHS bit for bit as it is. (Its conservation: the dE/dt and
// momentum identities above run it as one of the variants.)
TEST_CASE("GSPM: the entropy fallback acts at second order with an energy equation only") {
  auto rhs_of = [](EosKind eos, int order, bool option, bool key, double gate = 0.0) {
    PhysicsOptions p = gspm_physics(eos, order, "linear", false, 0.5);
    p.gspm_entropy_fallback = key;
    p.gspm_entropy_fallback_beta = gate;
    Scene s = lattice(2, 12, p, 0.15, 0.2, 41);
    randomise(s, Block::velocity, 0.4, 42);
    randomise(s, Block::magnetic, 1.0, 43);
    if (s.layout.has_energy) {
      double* u = s.block(Block::energy);
      for (std::size_t a = 0; a < s.n(); ++a) u[a] = 0.2 + 0.15 * std::sin(5.0 * a);  // beta ~ 0.2
    }
    GspmOptions o;
    o.entropy_fallback = option;
    auto rhs = make_gspm(s.setup, o);
    return evaluate(*rhs, s.y);
  };
  const auto off = rhs_of(EosKind::adiabatic, 2, false, false);
  const auto on = rhs_of(EosKind::adiabatic, 2, true, false);
  double changed = 0.0;
  for (std::size_t i = 0; i < on.size(); ++i) changed = std::max(changed, std::abs(on[i] - off[i]));
  CHECK(changed > 1e-6 * max_abs(off.data(), off.size()));
  CHECK(rhs_of(EosKind::adiabatic, 2, false, true) == on);
  // The beta gate: here beta = 2P/B^2 >= 0.02 for every particle (P >= 0.03, |B| <= 1.8),
  // so a gate of 1e-3 leaves every pair at second order; one of 1e12 gates none (it would
  // take a |B| below 1e-6); 0.3 gates some pairs, so it gives neither answer.
  CHECK(rhs_of(EosKind::adiabatic, 2, true, false, 1e-3) == off);
  CHECK(rhs_of(EosKind::adiabatic, 2, true, false, 1e12) == on);
  const auto some = rhs_of(EosKind::adiabatic, 2, true, false, 0.3);
  CHECK(some != on);
  CHECK(some != off);
  CHECK(rhs_of(EosKind::adiabatic, 1, true, false) == rhs_of(EosKind::adiabatic, 1, false, false));
  CHECK(rhs_of(EosKind::isothermal, 2, true, false) == rhs_of(EosKind::isothermal, 2, false, false));
}

// 3. A velocity jump in a uniform-pressure isothermal gas (first order, fixed h): every
// pair that straddles the jump sees the two-shock Riemann problem, so the particles near
// the jump on the left feel in total  -(P* - P) S  along x, where S = sum over straddling
// pairs of m_a m_b |G_ab| with G_ab = (2/rho^2) dW(r, s h)/dr, s = 1 (default) or sqrt2
// (Inutsuka's weight; fixed h: Omega = 1) (the uniform P cancels
// against the far side, lattice symmetry). P* from the tested exact solver; S computed here
// from the kernel. Tolerance 1e-9 relative (Newton tolerance and summation order).
TEST_CASE("GSPM: first order at a velocity jump decelerates both sides by the two-shock P*") {
  for (GspmForceKernel kernel : {GspmForceKernel::h, GspmForceKernel::sqrt2_h}) {
  CAPTURE(static_cast<int>(kernel));
  GspmOptions options;
  options.force_kernel = kernel;
  options.force_omega = kernel == GspmForceKernel::h;
  const double width = kernel == GspmForceKernel::h ? 1.0 : std::sqrt(2.0);
  const int n = 64;
  Scene s = lattice(1, n, gspm_physics(EosKind::isothermal, 1, "linear"));
  const double u0 = 0.5;
  double* x = s.block(Block::position);
  double* v = s.block(Block::velocity);
  for (std::size_t a = 0; a < s.n(); ++a) v[a * 3] = x[a] < 0.5 ? u0 : -u0;  // jump at x = 0.5
  auto rhs = make_gspm(s.setup, options);
  const auto f = evaluate(*rhs, s.y);
  const double* dv = f.data() + s.layout.offset(Block::velocity);
  const double rho = rhs->fields().rho[0], h = rhs->fields().h[0], m = rhs->masses()[0];
  const double reach = 2.0 * width * h;
  double left_force = 0.0, right_force = 0.0, S = 0.0;
  for (std::size_t a = 0; a < s.n(); ++a) {
    if (std::abs(x[a] - 0.5) > 2.0 * reach) continue;  // far from the jump: uniform state
    if (x[a] < 0.5) left_force += m * dv[a * 3];
    else right_force += m * dv[a * 3];
    if (x[a] < 0.5)
      for (std::size_t b = 0; b < s.n(); ++b)
        if (x[b] > 0.5) {
          const double r = x[b] - x[a];
          S += m * m * 2.0 / (rho * rho) * std::abs(kernel_dWdr(KernelKind::cubic, 1, r, width * h));
        }
  }
  RiemannSide L, R;
  L.rho = R.rho = rho;
  L.vn = u0;
  R.vn = -u0;
  RiemannOptions opt;
  const double pstar = solve_compressive_riemann(L, R, opt)[0];
  const double P = rho;  // cs = 1
  CHECK(pstar > P);      // colliding streams compress
  CHECK(left_force == doctest::Approx(-(pstar - P) * S).epsilon(1e-9));
  CHECK(right_force == doctest::Approx((pstar - P) * S).epsilon(1e-9));
  // The particles right at the jump decelerate, those far from it feel nothing.
  for (std::size_t a = 0; a < s.n(); ++a) {
    if (std::abs(x[a] - 0.5) < 1.0 / n) CHECK(dv[a * 3] * v[a * 3] < 0.0);
    if (std::abs(x[a] - 0.5) > 2.0 * reach && std::abs(x[a] - 0.5) < 0.5 - 2.0 * reach)
      CHECK(std::abs(dv[a * 3]) <= 1e-12 * (pstar - P) / (rho * h));
  }
  }
}

// 4. V^2 interpolation: uniform V gives V^2 for every kind; the cubic Hermite through a
// linear V (end slopes equal to the chord) reduces to the linear formula; point is V_a^2.
TEST_CASE("GSPM: V^2 interpolation reduces correctly") {
  const double va = 0.8, vb = 1.3, r = 0.11, h = 0.12;
  for (auto kind : {VolumeInterpolation::point, VolumeInterpolation::linear, VolumeInterpolation::cubic})
    CHECK(interpolated_v2(kind, va, va, 0.0, 0.0, r, h) == doctest::Approx(va * va).epsilon(1e-15));
  const double chord = (vb - va) / r;
  CHECK(interpolated_v2(VolumeInterpolation::cubic, va, vb, chord, chord, r, h) ==
        doctest::Approx(interpolated_v2(VolumeInterpolation::linear, va, vb, 0.0, 0.0, r, h)).epsilon(1e-13));
  CHECK(interpolated_v2(VolumeInterpolation::linear, va, vb, 0.0, 0.0, r, h) ==
        doctest::Approx(0.25 * (va + vb) * (va + vb) + chord * chord * h * h / 4.0).epsilon(1e-15));
  CHECK(interpolated_v2(VolumeInterpolation::point, va, vb, 0.0, 0.0, r, h) == va * va);
  // Cubic with wild end slopes stays positive (mean of a square).
  CHECK(interpolated_v2(VolumeInterpolation::cubic, va, vb, -40.0, 55.0, r, h) > 0.0);
}

// 5. Gather form: bit-identical for 1 and 2 threads; brute-force neighbours give the same.
// 44^2 particles: enough work (particles + listed pairs) for the passes to run threaded.
TEST_CASE("GSPM: deterministic across thread counts and neighbour searches") {
  Scene s = lattice(2, 44, gspm_physics(EosKind::adiabatic, 2, "cubic", false, 1.0), 0.15, 0.2, 3);
  randomise(s, Block::velocity, 0.2, 8);
  randomise(s, Block::magnetic, 0.5, 9);
  set_energy(s, 1.1);
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  auto r1 = make_gspm(s.setup);
  const auto f1 = evaluate(*r1, s.y);
  omp_set_num_threads(2);
  auto r2 = make_gspm(s.setup);
  const auto f2 = evaluate(*r2, s.y);
  omp_set_num_threads(threads);
  REQUIRE(r2->counters().threaded);
  CHECK(f1 == f2);
  GspmTestOptions brute;
  brute.brute_force_neighbours = true;
  auto r3 = make_gspm(s.setup, GspmOptions{}, brute);
  const auto f3 = evaluate(*r3, s.y);
  double diff = 0.0, size = 0.0;
  for (std::size_t i = 0; i < f1.size(); ++i) {
    diff = std::max(diff, std::abs(f1[i] - f3[i]));
    size = std::max(size, std::abs(f1[i]));
  }
  double hdiff = 0.0;
  for (std::size_t a = 0; a < s.n(); ++a) hdiff = std::max(hdiff, std::abs(r1->fields().h[a] - r3->fields().h[a]));
  CHECK(hdiff <= 1e-9 * r1->fields().h[0]);
  // Same pairs; the variable-h Newton starts from other h after a rebuild, so h agrees to
  // its tolerance (1e-10 relative) and the RHS to ~1e-9 of its size.
  CHECK(diff <= 1e-8 * size);
}

// 6. Bad options and states give one clear error.
TEST_CASE("GSPM: bad input gives one clear error") {
  Scene s = lattice(1, 16, gspm_physics(EosKind::adiabatic, 2, "linear"));
  s.setup.physics.gspm_order = 3;
  CHECK_THROWS_WITH_AS(make_gspm(s.setup), doctest::Contains("gspm_order"), std::invalid_argument);
  s.setup.physics.gspm_order = 2;
  s.setup.physics.gspm_interpolation = "quadratic";
  CHECK_THROWS_WITH_AS(make_gspm(s.setup), doctest::Contains("gspm_interpolation"), std::invalid_argument);
  s.setup.physics.gspm_interpolation = "linear";
  s.setup.physics.induction = Induction::b;
  CHECK_THROWS_WITH_AS(make_gspm(s.setup), doctest::Contains("induction"), std::invalid_argument);
  s.setup.physics.induction = Induction::b_over_rho;
  set_energy(s, 1.0);
  s.block(Block::energy)[5] = -1.0;
  auto rhs = make_gspm(s.setup);
  std::vector<double> f(s.y.size());
  CHECK(rhs->evaluate(0.0, s.y.data(), f.data()) == 1);
  CHECK(rhs->last_error().find("particle 5") != std::string::npos);
}

// 7. Linear analysis (docs/method.md §4) of first-order GSPM through the Bloch Jacobian of the
// actual RHS: slow (sound) wave along B, isothermal, beta = 0.1, M4 kernel, h = 1.2 dx.
// Findings (docs/gspm.md §6): xi = 1/2 is EXACTLY hydro GSPM (the induction keeps B_x/rho
// on the summation density, the force terms along B cancel); xi = 1 is too fast (the
// spurious B^2/2 pressure) but damped like hydro; xi = 0 keeps SPM's tensile instability
// (Im omega > 0): the Riemann dissipation does not cure it. First order: the limiter of
// second order is not differentiable at a uniform state.
namespace {
std::vector<DispersionPoint> gspm_dispersion(double xi, double beta, GspmForceKernel kernel, int nk,
                                             int order = 1,
                                             GspmInduction induction = GspmInduction::consistent) {
  DispersionSetup d;
  d.dim = 1;
  d.physics = gspm_physics(EosKind::isothermal, order, "linear", true, xi);
  d.beta = beta;
  LinearisationOptions o;
  o.nk = nk;
  const RhsFactory factory = [kernel, induction](const DispersionSetup& setup, const PeriodicLattice& lat, const Medium& md) {
    SchemeSetup s;
    s.dim = setup.dim;
    const auto len = lat.box_length();
    for (int i = 0; i < setup.dim; ++i) {
      s.box_max[i] = len[i];
      s.periodic[i] = true;
    }
    s.masses.assign(lat.size(), md.mass);
    s.h0.assign(lat.size(), md.h);
    s.physics = setup.physics;
    s.skin_fraction = 0.0;
    GspmOptions g;
    g.force_kernel = kernel;
    g.induction = induction;
    return std::unique_ptr<RightHandSide>(make_gspm(s, g));
  };
  return linearised_dispersion(d, o, factory);
}
}  // namespace

TEST_CASE("GSPM: linear slow wave along B: xi = 1/2 is hydro GSPM, xi = 1 too fast, xi = 0 unstable") {
  const int nk = 8;
  const double inf = std::numeric_limits<double>::infinity();
  for (GspmForceKernel kernel : {GspmForceKernel::sqrt2_h, GspmForceKernel::h}) {
    CAPTURE(static_cast<int>(kernel));
    const auto hydro = gspm_dispersion(0.5, inf, kernel, nk);
    const auto half = gspm_dispersion(0.5, 0.1, kernel, nk);
    const auto one = gspm_dispersion(1.0, 0.1, kernel, nk);
    const auto zero = gspm_dispersion(0.0, 0.1, kernel, nk);
    int unstable = 0;
    for (int m = 0; m < nk; ++m) {
      CAPTURE(m);
      const std::complex<double> wh = hydro[m][WaveBranch::fast].omega;  // B0 = 0: sound is "fast"
      const std::complex<double> w5 = half[m][WaveBranch::slow].omega, w1 = one[m][WaveBranch::slow].omega;
      // xi = 1/2 equals hydro GSPM to the finite-difference accuracy of the Jacobian
      // (relative step 1e-4, 4th order: ~1e-8 of |omega|; tolerance 1e-6).
      CHECK(std::abs(w5 - wh) <= 1e-6 * (std::abs(wh) + 1e-3));
      // Damped, never growing (Im omega <= 0 up to the same accuracy: at the zone edge
      // xi = 1 has a zero-frequency mode, |omega| ~ 3e-12, whose Im is the round-off of
      // the density sums; the floor 1e-3 is the one of the check above).
      CHECK(w5.imag() <= 1e-6 * (std::abs(w5) + 1e-3));
      CHECK(w1.imag() <= 1e-6 * (std::abs(w1) + 1e-3));
      // xi = 1: faster than hydro where hydro propagates (the spurious magnetic pressure).
      if (wh.real() > 0.0 && m < nk - 1) CHECK(w1.real() > wh.real());
      if (zero[m][WaveBranch::slow].omega.imag() > 1e-6) ++unstable;
    }
    CHECK(unstable >= nk / 2);  // xi = 0, beta = 0.1: growth over most of the zone
    // Long waves are sound waves, damped by the first-order Riemann dissipation (kdx = pi/8:
    // phase speed within 3% of c_s, damping rate below 20% of the frequency; measured 14%
    // with W(sqrt2 h), 11% with W(h)).
    CHECK(half[0][WaveBranch::slow].omega.real() / half[0].k.x() == doctest::Approx(1.0).epsilon(0.03));
    CHECK(-half[0][WaveBranch::slow].omega.imag() < 0.2 * half[0][WaveBranch::slow].omega.real());
  }
}

// The published induction (Iwasaki & Inutsuka 2011, the default) with the force's weight
// G_ab: B_x/rho no longer follows the W(h) summation density exactly, so xi = 1/2 does not
// reduce the slow wave along B to hydro GSPM (the consistent variant above does). Measured
// at beta = 0.1, kdx = pi/8: phase speed 1.27 c_s (W(sqrt2 h)) and 1.37 c_s (W(h)), damping
// rate 0.29 and 0.24 of Re omega (docs/gspm.md §4). What must still hold: every mode is
// damped (Im omega <= 0, the floor of the test above), and long waves are slow waves
// faster than sound but below the Alfven speed sqrt(20) c_s.
TEST_CASE("GSPM: linear slow wave along B with the published induction: damped, too fast") {
  const int nk = 8;
  for (GspmForceKernel kernel : {GspmForceKernel::sqrt2_h, GspmForceKernel::h}) {
    CAPTURE(static_cast<int>(kernel));
    const auto half = gspm_dispersion(0.5, 0.1, kernel, nk, 1, GspmInduction::published);
    for (int m = 0; m < nk; ++m) {
      CAPTURE(m);
      const std::complex<double> w = half[m][WaveBranch::slow].omega;
      CHECK(w.imag() <= 1e-6 * (std::abs(w) + 1e-3));
    }
    const double speed = half[0][WaveBranch::slow].omega.real() / half[0].k.x();
    CHECK(speed > 1.1);
    CHECK(speed < 1.5);
  }
}

// Inutsuka (2002)'s shock switch: colliding uniform streams (v_x = +2 c_s for x < 1/2,
// -2 c_s beyond) on a uniform periodic lattice. Every pair across the collision approaches
// at 4 c_s > c/3 and takes first-order states; every other pair near it has dq = 0 for all
// quantities, so its limited slope is 0. For the particles within 1/4 of the collision
// (the separating streams at the periodic seam are two kernel supports farther) second
// order with the switch is first order bit for bit; without it the straddling pairs
// reconstruct from the gradients and the RHS differs.
TEST_CASE("GSPM: the shock switch makes colliding streams first order exactly") {
  for (GspmLimiter limiter : {GspmLimiter::iwin, GspmLimiter::minmod3}) {
    CAPTURE(static_cast<int>(limiter));
    Scene s = lattice(1, 32, gspm_physics(EosKind::adiabatic, 1, "linear", true, 0.5));
    set_energy(s, 1.0);
    set_uniform_field(s, {0.5, 0.7, 0.0});
    double* v = s.block(Block::velocity);
    const double* x = s.block(Block::position);
    for (std::size_t a = 0; a < s.n(); ++a) v[a * 3] = x[a] < 0.5 ? 2.0 : -2.0;
    auto rhs_for = [&](int order, bool shock_switch) {
      Scene c = s;
      c.setup.physics.gspm_order = order;
      GspmOptions o;
      o.limiter = limiter;
      o.shock_switch = shock_switch;
      auto rhs = make_gspm(c.setup, o);
      return evaluate(*rhs, c.y);
    };
    const auto first = rhs_for(1, true), with = rhs_for(2, true), without = rhs_for(2, false);
    double same = 0.0, diff = 0.0;
    for (std::size_t a = 0; a < s.n(); ++a) {
      if (std::abs(x[a] - 0.5) > 0.25) continue;
      for (Block b : {Block::velocity, Block::magnetic, Block::energy}) {
        const std::size_t per = b == Block::energy ? 1 : 3, o = s.layout.offset(b) + per * a;
        for (std::size_t k = 0; k < per; ++k) {
          same = std::max(same, std::abs(with[o + k] - first[o + k]));
          diff = std::max(diff, std::abs(without[o + k] - first[o + k]));
        }
      }
    }
    CHECK(same == 0.0);
    CHECK(diff > 1e-3);
  }
}

// The published induction is (B.grad) v / rho with the force's gradient estimate: a shear
// v_y = k x across a uniform B_x on a uniform periodic 1D lattice (first order, fixed h,
// point V^2; all pairs have equal densities and pressures and B_t = 0, so v* is the pair
// mean exactly) gives d(B_y/rho)/dt = (B_x k / rho) S with the lattice normalisation
// S = sum_b (m_b/rho_a) r_ab (-dW(r_ab, s h)/dr) (at eta = 1.2: 1.0206 for s = 1, the
// density's own, 0.9798 for s = sqrt2; 1 in the continuum), and d(B_x/rho)/dt = 0. Tolerance 1e-12 relative (round-off of the sums).
// Particles a kernel support away from the periodic seam of the shear.
TEST_CASE("GSPM: the published induction of a shear flow is (B.grad) v / rho") {
  for (GspmForceKernel kernel : {GspmForceKernel::h, GspmForceKernel::sqrt2_h}) {
  CAPTURE(static_cast<int>(kernel));
  GspmOptions options;
  options.force_kernel = kernel;
  const double width = kernel == GspmForceKernel::h ? 1.0 : std::sqrt(2.0);
  Scene s = lattice(1, 64, gspm_physics(EosKind::isothermal, 1, "point", true, 0.0));
  const double bx = 0.8, k = 0.3;
  set_uniform_field(s, {bx, 0.0, 0.0});
  double* v = s.block(Block::velocity);
  const double* x = s.block(Block::position);
  for (std::size_t a = 0; a < s.n(); ++a) v[a * 3 + 1] = k * x[a];
  auto rhs = make_gspm(s.setup, options);
  const auto f = evaluate(*rhs, s.y);
  const double* bdot = f.data() + s.layout.offset(Block::magnetic);
  const double len = s.setup.box_max[0] - s.setup.box_min[0];
  int checked = 0;
  for (std::size_t a = 0; a < s.n(); ++a) {
    const double h = rhs->fields().h[a], rho = rhs->fields().rho[a];
    if (x[a] - s.setup.box_min[0] < 4.0 * h || s.setup.box_max[0] - x[a] < 4.0 * h) continue;
    double norm = 0.0;
    for (std::size_t b = 0; b < s.n(); ++b) {
      double r = std::abs(x[a] - x[b]);
      r = std::min(r, len - r);
      if (b != a) norm -= s.setup.masses[b] / rho * r * Kernel<KernelKind::cubic, 1>::dWdr(r, width * h);
    }
    CAPTURE(a);
    CHECK(bdot[a * 3 + 1] == doctest::Approx(bx * k / rho * norm).epsilon(1e-12));
    CHECK(std::abs(bdot[a * 3]) <= 1e-12 * bx * k / rho);
    ++checked;
  }
  CHECK(checked > static_cast<int>(s.n()) / 2);
  }
}

// 1D, B_x is constant in ideal MHD. The split inductions' part along the pair axis is SPM's
// operator with the density kernel, so d(B_x/rho)/dt = -(B_x/rho^2) drho/dt with the
// summation density's exact rate (test helper, O(N^2) pair sum): dB_x/dt = rho d(B_x/rho)/dt
// + (B_x/rho) drho/dt = 0 to round-off (1e-12 of the size of either term), for random
// velocities and transverse fields on a jittered lattice, orders 1 and 2, fixed and
// variable h. The published form's v* carries the Riemann solver's pressure-jump term, so
// its B_x moves at a rate of the order of the term itself (measured here: 1.9 and 2.2
// times it; the check asks for 0.1 times), which is what drifted B_x to
// 0.52-1.05 in the isothermal Brio-Wu tube (docs/gspm.md §4, §7).
TEST_CASE("GSPM: the split inductions keep B_x constant in 1D, the published one does not") {
  for (int order : {1, 2})
    for (bool fixed_h : {true, false})
      for (GspmInduction form : {GspmInduction::split, GspmInduction::split_conservative, GspmInduction::split_conjugate,
                                 GspmInduction::split_conjugate_flux, GspmInduction::published}) {
        CAPTURE(order); CAPTURE(fixed_h); CAPTURE(static_cast<int>(form));
        Scene s = lattice(1, 32, gspm_physics(EosKind::isothermal, order, "linear", fixed_h), 0.15, 0.2, 41);
        randomise(s, Block::velocity, 0.5, 42);
        randomise(s, Block::magnetic, 1.0, 43);
        const double bx = 0.75;
        {
          auto probe = make_gspm(s.setup);
          evaluate(*probe, s.y);
          double* b = s.block(Block::magnetic);
          for (std::size_t a = 0; a < s.n(); ++a) b[a * 3] = bx / probe->fields().rho[a];
        }
        GspmOptions options;
        options.induction = form;
        auto rhs = make_gspm(s.setup, options);
        const auto f = evaluate(*rhs, s.y);
        const auto& fl = rhs->fields();
        const std::vector<double> drho = density_rate<1>(s, fl);
        const double* bdot = f.data() + s.layout.offset(Block::magnetic);
        double worst = 0.0, size = 0.0;
        for (std::size_t a = 0; a < s.n(); ++a) {
          const double term = bx / fl.rho[a] * drho[a];
          worst = std::max(worst, std::abs(fl.rho[a] * bdot[a * 3] + term));
          size = std::max(size, std::abs(term));
        }
        CAPTURE(worst); CAPTURE(size);
        if (form == GspmInduction::published) CHECK(worst > 0.1 * size);
        else CHECK(worst <= 1e-12 * size);
      }
}

// The conservative split induction's cross-axis term m_a m_b B_n v*_t g_ab is antisymmetric
// in the pair (B_n = Bbar.e_ab changes sign, v*_t and g_ab do not), so in 1D, where the
// along-axis term acts on B_x only, the transverse magnetic flux sum_a m_a (B_y, B_z)/rho_a is
// conserved per RHS: 1e-12 of sum |m_a d(B_t/rho)_a/dt| (round-off of the pair sums; the
// two Newton solves of a pair agree to 1e-12 on ln P*, which v*_t does not depend on). The
// split form keeps the -v_a term, which is not antisymmetric: its sum is 5e-3 to 1.6e-2 of
// the magnitudes here (the check asks for 1e-3), the jump-condition error that put the
// isothermal Brio-Wu B_y plateaus 4.5 % off at n = 800 and 1600 (docs/gspm.md §7).
TEST_CASE("GSPM: the conservative split induction conserves the transverse flux in 1D") {
  for (int order : {1, 2})
    for (bool fixed_h : {true, false})
      for (GspmInduction form : {GspmInduction::split_conservative, GspmInduction::split,
                                 GspmInduction::split_conjugate_flux, GspmInduction::split_conjugate}) {
        CAPTURE(order); CAPTURE(fixed_h); CAPTURE(static_cast<int>(form));
        Scene s = lattice(1, 32, gspm_physics(EosKind::isothermal, order, "linear", fixed_h), 0.15, 0.2, 51);
        randomise(s, Block::velocity, 0.5, 52);
        randomise(s, Block::magnetic, 1.0, 53);
        GspmOptions options;
        options.induction = form;
        auto rhs = make_gspm(s.setup, options);
        const auto f = evaluate(*rhs, s.y);
        const double* bdot = f.data() + s.layout.offset(Block::magnetic);
        const auto m = rhs->masses();
        for (int k = 1; k < 3; ++k) {
          double total = 0.0, size = 0.0;
          for (std::size_t a = 0; a < s.n(); ++a) {
            total += m[a] * bdot[a * 3 + k];
            size += std::abs(m[a] * bdot[a * 3 + k]);
          }
          CAPTURE(k); CAPTURE(total); CAPTURE(size);
          const bool flux = form == GspmInduction::split_conservative || form == GspmInduction::split_conjugate_flux;
          if (flux) CHECK(std::abs(total) <= 1e-12 * size);
          else CHECK(std::abs(total) > 1e-3 * size);
        }
      }
}

namespace {

// The uniform boost of the two tests below: the RHS of s with the induction form, then with
// V = (0.3, -0.2, 0.1) added to every velocity; the largest change of the block's entries,
// times weight(a, fields) (which makes it dimensionless).
template <class Weight>
double boost_change(Scene s, GspmInduction form, Block block, int per_particle, Weight weight) {
  GspmOptions options;
  options.induction = form;
  auto rhs = make_gspm(s.setup, options);
  const auto f0 = evaluate(*rhs, s.y);
  const std::array<double, 3> V{0.3, -0.2, 0.1};
  double* v = s.block(Block::velocity);
  for (std::size_t a = 0; a < s.n(); ++a)
    for (int k = 0; k < 3; ++k) v[a * 3 + k] += V[k];
  const auto f1 = evaluate(*rhs, s.y);
  const std::size_t off = s.layout.offset(block);
  double change = 0.0;
  for (std::size_t a = 0; a < s.n(); ++a)
    for (int k = 0; k < per_particle; ++k) {
      const std::size_t i = off + a * per_particle + k;
      change = std::max(change, std::abs(f1[i] - f0[i]) * weight(a, rhs->fields()));
    }
  return change;
}

bool flux_form(GspmInduction form) {
  return form == GspmInduction::split_conservative || form == GspmInduction::split_conjugate_flux;
}

}  // namespace

// The price of the conservative split form: its cross-axis term m_b B_n v*_t G_ab is a flux,
// not a difference, so it is not Galilean invariant where sum_b m_b (Bbar.e_ab) G_ab (the
// discrete div B of the force operator) is not zero, as GSPH's momentum sum_b m_b P* G_ab e_ab
// is not exact for a uniform P there. 2D jittered lattice (positions and masses), isothermal,
// uniform B, random v: adding a uniform V leaves the published and split_conjugate rates
// unchanged (1e-12 of |B||V|/(rho h), round-off: v* - v_a and v_a - v_b do not change), while
// the flux forms' rate changes by sum_b m_b (Bbar.e) V_t G_ab; its size in those units is
// printed (docs/gspm.md §4) and asked to exceed 1e-3.
TEST_CASE("GSPM: a uniform boost: published induction invariant, split_conservative not") {
  for (GspmInduction form : {GspmInduction::published, GspmInduction::split_conservative,
                             GspmInduction::split_conjugate, GspmInduction::split_conjugate_flux}) {
    CAPTURE(static_cast<int>(form));
    Scene s = lattice(2, 14, gspm_physics(EosKind::isothermal, 2, "linear", false), 0.15, 0.2, 61);
    const std::array<double, 3> B{0.42, -0.56, 0.3};
    set_uniform_field(s, B);
    randomise(s, Block::velocity, 0.2, 62);
    const double scale = std::sqrt(B[0] * B[0] + B[1] * B[1] + B[2] * B[2]) * std::sqrt(0.14);  // |B||V|
    // max |rho delta d(B/rho)/dt| rho h / (|B||V|)
    const double change = boost_change(s, form, Block::magnetic, 3, [&](std::size_t a, const ParticleFields& fl) {
      return fl.rho[a] * fl.rho[a] * fl.h[a] / scale;
    });
    MESSAGE("induction form " << static_cast<int>(form) << ": boost changes rho d(B/rho)/dt by " << change
                              << " |B||V|/(rho h)");
    if (flux_form(form)) CHECK(change > 1e-3);
    else CHECK(change <= 1e-12);
  }
}

// The same boost, adiabatic, on the thermal rate (docs/gspm.md §4, §5): split_conjugate's u
// takes the remainder stress's work relative to v_a and the cross-axis induction's magnetic
// energy change, sum_b m_b (Bbar.e)(B_t* - B_a,t).(v*_t - v_a,t) g_ab: velocity differences
// only, so a uniform V changes du/dt by round-off (1e-12 of |B|^2 |V|/(rho h)), as for the
// published form. With the flux form across the axis (split_conjugate_flux,
// split_conservative) u takes -B_a,t.V_t sum_b m_b (Bbar.e) g_ab as well, the term that
// drives u < 0 in RJ1a and Brio-Wu (§4); its size in those units is asked to exceed 1e-3.
// 1D and 2D jittered lattices (positions, masses), so that sum_b m_b (Bbar.e) g_ab != 0.
TEST_CASE("GSPM: a uniform boost leaves split_conjugate's thermal rate unchanged") {
  for (int dim = 1; dim <= 2; ++dim)
    for (GspmInduction form : {GspmInduction::split_conjugate, GspmInduction::published,
                               GspmInduction::split_conjugate_flux, GspmInduction::split_conservative}) {
      CAPTURE(dim); CAPTURE(static_cast<int>(form));
      Scene s = lattice(dim, dim == 1 ? 32 : 14, gspm_physics(EosKind::adiabatic, 2, "linear", false, 0.0), 0.15,
                        0.2, 71);
      const std::array<double, 3> B{0.42, -0.56, 0.3};
      set_energy(s, 1.3);
      set_uniform_field(s, B);
      randomise(s, Block::velocity, 0.2, 72);
      const double scale = (B[0] * B[0] + B[1] * B[1] + B[2] * B[2]) * std::sqrt(0.14);  // |B|^2 |V|
      // max |delta du/dt| rho h / (|B|^2 |V|)
      const double change = boost_change(s, form, Block::energy, 1, [&](std::size_t a, const ParticleFields& fl) {
        return fl.rho[a] * fl.h[a] / scale;
      });
      MESSAGE("dim " << dim << ", induction form " << static_cast<int>(form) << ": boost changes du/dt by " << change
                     << " |B|^2|V|/(rho h)");
      if (flux_form(form)) CHECK(change > 1e-3);
      else CHECK(change <= 1e-12);
    }
}
