// SPM right-hand side (docs/method.md §2, docs/spm.md): equilibria, operators against analytic
// derivatives, conservation identities, the exact 1D property, neighbour-list equivalence
// and thread determinism.
#include <doctest/doctest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <numbers>
#include <numeric>

#include "test_spm_support.hpp"

using namespace spmode;
using namespace spm_test;

namespace {

PhysicsOptions base_physics(bool fixed_h, EosKind eos, Induction induction, double xi = 0.5) {
  PhysicsOptions p;
  p.kernel = KernelKind::cubic;
  p.hfact = 1.2;
  p.fixed_h = fixed_h;
  p.eos = eos;
  p.cs = 1.0;
  p.gamma = 5.0 / 3.0;
  p.induction = induction;
  p.xi = xi;
  return p;
}

// Sets the physical field B at every particle (converting to B/rho with the scene's own
// summation density when that is the evolved variable).
void set_field(Scene& s, const std::function<std::array<double, 3>(std::size_t)>& B) {
  std::vector<double> rho(s.n(), 1.0);
  if (s.setup.physics.induction == Induction::b_over_rho) {
    auto rhs = make_spm(s.setup, {});
    evaluate(*rhs, s.y);
    rho = rhs->fields().rho;
  }
  double* b = s.block(Block::magnetic);
  for (std::size_t a = 0; a < s.n(); ++a) {
    const auto Ba = B(a);
    for (int k = 0; k < 3; ++k) b[a * 3 + k] = Ba[k] / rho[a];
  }
}

void set_energy(Scene& s, double u0) {
  if (!s.layout.has_energy) return;
  double* u = s.block(Block::energy);
  for (std::size_t a = 0; a < s.n(); ++a) u[a] = u0;
}

}  // namespace

// 1. A uniform periodic lattice with uniform B and uniform v is an equilibrium: every pair
// term has its mirror image. Tolerance: 1e-12 of (P + B^2)/(rho h), the size of single
// pair terms (sums of ~60 terms of that size cancel to a few ulps each). v_ab = 0 exactly,
// so dB/dt and du/dt must be exactly 0.
TEST_CASE("SPM: uniform lattice with uniform B and v is an exact equilibrium") {
  const std::array<std::array<double, 3>, 4> directions{{{1, 0, 0}, {0, 0, 1}, {0.6, 0.8, 0}, {0.48, -0.6, 0.64}}};
  for (int dim = 1; dim <= 3; ++dim) {
    const int nside = dim == 1 ? 16 : dim == 2 ? 10 : 7;
    for (bool fixed_h : {true, false})
      for (EosKind eos : {EosKind::isothermal, EosKind::adiabatic})
        for (Induction ind : {Induction::b_over_rho, Induction::b})
          for (const auto& dir : directions) {
            CAPTURE(dim); CAPTURE(fixed_h); CAPTURE(static_cast<int>(eos)); CAPTURE(static_cast<int>(ind));
            Scene s = lattice(dim, nside, base_physics(fixed_h, eos, ind, 0.5));
            const double B0 = 0.7;
            set_field(s, [&](std::size_t) { return std::array<double, 3>{B0 * dir[0], B0 * dir[1], B0 * dir[2]}; });
            set_energy(s, 1.3);
            double* v = s.block(Block::velocity);
            for (std::size_t a = 0; a < s.n(); ++a) { v[a * 3] = 0.3; v[a * 3 + 1] = -0.2; v[a * 3 + 2] = 0.1; }
            auto rhs = make_spm(s.setup, {});
            const auto f = evaluate(*rhs, s.y);
            const auto& fl = rhs->fields();
            const double rho = fl.rho[0], h = fl.h[0], P = fl.pressure[0];
            const double scale = (P + B0 * B0) / (rho * h);
            CHECK(max_abs(f.data() + s.layout.offset(Block::velocity), s.n() * 3) <= 1e-12 * scale);
            CHECK(max_abs(f.data() + s.layout.offset(Block::magnetic), s.n() * 3) == 0.0);
            if (s.layout.has_energy) CHECK(max_abs(f.data() + s.layout.offset(Block::energy), s.n()) == 0.0);
            for (std::size_t a = 0; a < s.n(); ++a) {  // dx/dt = v
              for (int d = 0; d < dim; ++d) REQUIRE(f[a * dim + d] == v[a * 3 + d]);
              // uniform density; divB = 0 exactly for uniform B (B_a - B_b = 0)
              REQUIRE(fl.rho[a] == doctest::Approx(rho).epsilon(1e-13));
              REQUIRE(fl.divb[a] == 0.0);
            }
            // Courant: v_ab = 0, so vsig is the fast speed sqrt(c^2 + B^2/rho) everywhere.
            const double c2 = eos == EosKind::isothermal ? 1.0 : (5.0 / 3.0) * (2.0 / 3.0) * 1.3;
            CHECK(rhs->courant_dt() == doctest::Approx(h / std::sqrt(c2 + B0 * B0 / rho)).epsilon(1e-12));
            if (!fixed_h) {  // h = hfact (m/rho)^(1/d) to the iteration tolerance
              const double h_expect = 1.2 * std::pow(s.setup.masses[0] / rho, 1.0 / dim);
              CHECK(h == doctest::Approx(h_expect).epsilon(1e-9));
            }
          }
  }
}

// Other kernels on a 2D lattice with variable h (same equilibrium, same tolerance).
TEST_CASE("SPM: every kernel keeps the 2D lattice in equilibrium") {
  for (KernelKind k : {KernelKind::cubic, KernelKind::quintic, KernelKind::gaussian,
                       KernelKind::wendland2, KernelKind::wendland4}) {
    CAPTURE(static_cast<int>(k));
    PhysicsOptions p = base_physics(false, EosKind::isothermal, Induction::b_over_rho, 1.0);
    p.kernel = k;
    p.hfact = k == KernelKind::cubic ? 1.2 : k == KernelKind::quintic || k == KernelKind::gaussian ? 1.0 : 1.5;
    Scene s = lattice(2, 14, p);
    set_field(s, [](std::size_t) { return std::array<double, 3>{0.5, 0.3, 0.2}; });
    auto rhs = make_spm(s.setup, {});
    const auto f = evaluate(*rhs, s.y);
    const auto& fl = rhs->fields();
    const double scale = (fl.pressure[0] + 0.38) / (fl.rho[0] * fl.h[0]);
    CHECK(max_abs(f.data() + s.layout.offset(Block::velocity), s.n() * 3) <= 1e-12 * scale);
  }
}

// 2. Operators against analytic derivatives of smooth periodic fields (Phantom test_derivs).
// On a lattice a mode sin(kx) is returned as its continuum derivative times
// (a) the lattice normalisation m/(rho Dx^d) = 1/sum_b Dx^d W_ab (SPH's zeroth-moment
//     error, ~1e-2 for M4 at h = 1.2 Dx; divided out here, and itself checked < 2e-2), and
// (b) a smoothing factor close to the kernel's Fourier transform W^(kh) = 1 - O((kh)^2).
// Tolerance 3 (1 - W^(kh)) relative, a few times the kernel's own second-order error; the
// div B and induction errors must also grow with k (second order; the force
// error is smaller still, (1 - W^)^2, so only its bound is checked). At kh = 0.47 the
// quartic terms and the lattice aliasing (W^ at the reciprocal lattice vector 2 pi/Dx)
// already bend the k^2 law, hence the ratio test is "> 2" for a doubling of k (ideal: 4).
TEST_CASE("SPM: div B, induction and pressure force match analytic derivatives") {
  const int nside = 32;
  auto rel_error = [&](int mode) {
    const double k = 2.0 * std::numbers::pi * mode;
    std::array<double, 3> err{};
    double norm = 1.0;  // lattice normalisation, from the first (uniform-mass) scene
    // div B for B_x = B0 sin(kx), B_y = 0.3: (div B) = B0 k cos(kx)
    {
      Scene s = lattice(2, nside, base_physics(true, EosKind::isothermal, Induction::b));
      const double B0 = 0.5;
      const double* x = s.block(Block::position);
      set_field(s, [&](std::size_t a) { return std::array<double, 3>{B0 * std::sin(k * x[a * 2]), 0.3, 0.0}; });
      auto rhs = make_spm(s.setup, {});
      evaluate(*rhs, s.y);
      norm = s.setup.masses[0] / (rhs->fields().rho[0] * std::pow(1.0 / nside, 2));
      double e = 0.0;
      for (std::size_t a = 0; a < s.n(); ++a)
        e = std::max(e, std::abs(rhs->fields().divb[a] / norm - B0 * k * std::cos(k * x[a * 2])));
      err[0] = e / (B0 * k);
    }
    // d(B/rho)/dt for B = (0, B0, 0), v_x = v0 sin(ky): (B/rho).grad v = (B0/rho) v0 k cos(ky) x^
    {
      Scene s = lattice(2, nside, base_physics(true, EosKind::isothermal, Induction::b_over_rho));
      const double B0 = 0.8, v0 = 0.01;
      set_field(s, [&](std::size_t) { return std::array<double, 3>{0.0, B0, 0.0}; });
      const double* x = s.block(Block::position);
      double* v = s.block(Block::velocity);
      for (std::size_t a = 0; a < s.n(); ++a) v[a * 3] = v0 * std::sin(k * x[a * 2 + 1]);
      auto rhs = make_spm(s.setup, {});
      const auto f = evaluate(*rhs, s.y);
      const double* bdot = f.data() + s.layout.offset(Block::magnetic);
      double e = 0.0;
      for (std::size_t a = 0; a < s.n(); ++a) {
        const double rho = rhs->fields().rho[a];
        e = std::max(e, std::abs(bdot[a * 3] / norm - B0 / rho * v0 * k * std::cos(k * x[a * 2 + 1])));
        REQUIRE(std::abs(bdot[a * 3 + 1]) <= 1e-14);  // v_y = 0, div v = 0: B_y/rho stays
      }
      err[1] = e / (B0 * v0 * k);
    }
    // isothermal force for rho = rho0 (1 + eps sin kx) (masses modulated, fixed h):
    // dv/dt = -c^2 d ln rho / dx = -c^2 eps k cos(kx) / (1 + eps sin kx)
    {
      Scene s = lattice(2, nside, base_physics(true, EosKind::isothermal, Induction::b_over_rho));
      const double eps = 0.01;
      const double* x = s.block(Block::position);
      for (std::size_t a = 0; a < s.n(); ++a) s.setup.masses[a] *= 1.0 + eps * std::sin(k * x[a * 2]);
      auto rhs = make_spm(s.setup, {});
      const auto f = evaluate(*rhs, s.y);
      const double* vdot = f.data() + s.layout.offset(Block::velocity);
      double e = 0.0;
      for (std::size_t a = 0; a < s.n(); ++a) {
        const double s_ = std::sin(k * x[a * 2]);
        e = std::max(e, std::abs(vdot[a * 3] / norm + eps * k * std::cos(k * x[a * 2]) / (1.0 + eps * s_)));
        REQUIRE(std::abs(vdot[a * 3 + 1]) <= 1e-12 * eps * k);  // no force across the mode
      }
      err[2] = e / (eps * k);
    }
    CHECK(std::abs(norm - 1.0) < 2e-2);
    return err;
  };
  const double h = 1.2 / nside;
  for (int mode : {1, 2}) {
    const double k = 2.0 * std::numbers::pi * mode;
    const double smoothing = 1.0 - Kernel<KernelKind::cubic, 2>::fourier(k, h);
    const auto err = rel_error(mode);
    CAPTURE(mode); CAPTURE(smoothing); CAPTURE(err[0]); CAPTURE(err[1]); CAPTURE(err[2]);
    CHECK(err[0] <= 3.0 * smoothing);
    CHECK(err[1] <= 3.0 * smoothing);
    CHECK(err[2] <= 3.0 * smoothing);
  }
  const auto e1 = rel_error(1), e2 = rel_error(2);
  for (int i = 0; i < 2; ++i) CHECK(e2[i] > 2.0 * e1[i]);  // second order: error ~ k^2
}

// 3. Momentum. xi = 0, no dissipation: the pair forces are antisymmetric, so the total
// rate sum_a m_a dv_a/dt vanishes to round-off (tolerance 1e-13 of sum_a m_a |dv_a/dt|).
// With xi > 0 the correction adds exactly -sum_a xi_a m_a B_a (div B/rho)_a with the
// symmetric operator, recomputed here by brute force (tolerance 1e-12 of the magnitudes).
TEST_CASE("SPM: momentum conservation and the correction's momentum rate") {
  for (bool fixed_h : {true, false})
    for (Induction ind : {Induction::b_over_rho, Induction::b})
      for (XiPolicy policy : {XiPolicy::constant, XiPolicy::beta_ramp, XiPolicy::bot06}) {
        CAPTURE(fixed_h); CAPTURE(static_cast<int>(ind)); CAPTURE(static_cast<int>(policy));
        for (double xi : {0.0, 0.7}) {
          if (policy != XiPolicy::constant && xi == 0.0) continue;
          CAPTURE(xi);
          PhysicsOptions p = base_physics(fixed_h, EosKind::isothermal, ind, xi);
          p.xi_policy = policy;
          p.cs = 0.6;
          Scene s = lattice(3, 7, p, 0.25, 0.2, 11);
          randomise(s, Block::velocity, 0.3, 12);
          randomise(s, Block::magnetic, 1.0, 13);
          auto rhs = make_spm(s.setup, {});
          const auto f = evaluate(*rhs, s.y);
          const double* vdot = f.data() + s.layout.offset(Block::velocity);
          const auto& fl = rhs->fields();
          std::array<double, 3> total{}, expect{};
          double scale = 0.0;
          const auto div = symmetric_divb_over_rho<3>(s, fl);
          for (std::size_t a = 0; a < s.n(); ++a) {
            const auto B = field(s, fl.rho, a);
            double b2 = B[0] * B[0] + B[1] * B[1] + B[2] * B[2];
            const double xi_a = xi_for(p, fl.pressure[a], b2);
            for (int k = 0; k < 3; ++k) {
              total[k] += s.setup.masses[a] * vdot[a * 3 + k];
              expect[k] -= xi_a * s.setup.masses[a] * B[k] * div[a];
              scale += s.setup.masses[a] * std::abs(vdot[a * 3 + k]);
            }
          }
          if (policy != XiPolicy::constant) {  // beta = 2c^2 rho/B^2 spans the ramp here
            const double top = policy == XiPolicy::beta_ramp ? 1.0 : 0.5;
            int ramp = 0;
            for (std::size_t a = 0; a < s.n(); ++a) {
              const auto B = field(s, fl.rho, a);
              const double xa = xi_for(p, fl.pressure[a], B[0] * B[0] + B[1] * B[1] + B[2] * B[2]);
              ramp += xa > 0.0 && xa < top;
            }
            CHECK(ramp > 0);
          }
          for (int k = 0; k < 3; ++k) {
            CHECK(std::abs(total[k] - expect[k]) <= 1e-13 * scale);
            if (xi > 0.0) CHECK(std::abs(expect[k]) > 1e-6 * scale);  // the check has teeth
          }
        }
      }
}

// 3b. The per-particle policy bot06 (docs/method.md §2): xi_a = max(0, 1 - beta_a/cut)/2
// enters only as -xi_a B_a D_a, so with every other term the same,
// f(bot06) = f(xi = 0) + xi_a (f(xi = 1) - f(xi = 0)) particle by particle (tolerance 1e-12
// of the largest |dv/dt|: round-off of three evaluations). A uniform magnetised lattice
// (beta = 0.1, so xi_a = 0.475 everywhere) is steady (1e-12 of (P + B^2)/(rho h)).
TEST_CASE("SPM: bot06 applies xi_a per particle; a uniform state is steady") {
  for (bool fixed_h : {true, false}) {
    CAPTURE(fixed_h);
    PhysicsOptions p = base_physics(fixed_h, EosKind::isothermal, Induction::b_over_rho, 0.0);
    p.cs = 0.6;
    Scene s = lattice(3, 7, p, 0.25, 0.2, 21);
    randomise(s, Block::velocity, 0.3, 22);
    randomise(s, Block::magnetic, 1.0, 23);
    auto vdot_with = [&](XiPolicy policy, double xi, std::vector<double>* xi_a) {
      Scene t = s;
      t.setup.physics.xi_policy = policy;
      t.setup.physics.xi = xi;
      t.setup.physics.xi_beta_cut = 3.0;  // not the default: the key must reach the scheme
      auto rhs = make_spm(t.setup, {});
      const auto f = evaluate(*rhs, t.y);
      const auto& fl = rhs->fields();
      if (xi_a)
        for (std::size_t a = 0; a < t.n(); ++a) {
          const auto B = field(t, fl.rho, a);
          const double beta = 2.0 * fl.pressure[a] / (B[0] * B[0] + B[1] * B[1] + B[2] * B[2]);
          xi_a->push_back(beta < 3.0 ? 0.5 * (1.0 - beta / 3.0) : 0.0);
        }
      return std::vector<double>(f.begin() + s.layout.offset(Block::velocity),
                                 f.begin() + s.layout.offset(Block::velocity) + 3 * s.n());
    };
    std::vector<double> xi_a;
    const auto f_bot = vdot_with(XiPolicy::bot06, 0.5, &xi_a);
    const auto f0 = vdot_with(XiPolicy::constant, 0.0, nullptr);
    const auto f1 = vdot_with(XiPolicy::constant, 1.0, nullptr);
    double scale = 0.0, worst = 0.0;
    int partial = 0, off = 0;
    for (std::size_t a = 0; a < s.n(); ++a) {
      partial += xi_a[a] > 0.0 && xi_a[a] < 0.5;
      off += xi_a[a] == 0.0;
      for (int k = 0; k < 3; ++k) {
        const std::size_t i = a * 3 + k;
        scale = std::max({scale, std::abs(f0[i]), std::abs(f1[i])});
        worst = std::max(worst, std::abs(f_bot[i] - (f0[i] + xi_a[a] * (f1[i] - f0[i]))));
      }
    }
    CHECK(partial > 0);  // the random field spans the rule: some particles partly corrected,
    CHECK(off > 0);      // some above the cut
    CHECK(worst <= 1e-12 * scale);
  }
  for (int dim = 1; dim <= 3; ++dim) {
    CAPTURE(dim);
    PhysicsOptions p = base_physics(true, EosKind::isothermal, Induction::b_over_rho, 0.0);
    p.xi_policy = XiPolicy::bot06;
    Scene s = lattice(dim, dim == 1 ? 16 : dim == 2 ? 10 : 7, p);
    auto probe = make_spm(s.setup, {});
    evaluate(*probe, s.y);
    const double rho = probe->fields().rho[0];
    const double B0 = std::sqrt(2.0 * rho / 0.1);  // beta = 2 c^2 rho / B0^2 = 0.1
    set_field(s, [&](std::size_t) { return std::array<double, 3>{0.6 * B0, 0.8 * B0, 0.0}; });
    auto rhs = make_spm(s.setup, {});
    const auto f = evaluate(*rhs, s.y);
    const auto& fl = rhs->fields();
    CHECK(xi_for(p, fl.pressure[0], B0 * B0) == doctest::Approx(0.475).epsilon(1e-12));
    const double scale = (fl.pressure[0] + B0 * B0) / (rho * fl.h[0]);
    CHECK(max_abs(f.data() + s.layout.offset(Block::velocity), s.n() * 3) <= 1e-12 * scale);
  }
}

// 4. Energy. xi = 0, no dissipation: dE/dt from f by the chain rule (drho/dt through
// rho(x) and h(rho)) vanishes identically (docs/spm.md). Tolerance 1e-12 of the sum of
// magnitudes of the particle terms (round-off of sums of that size). The chain-rule
// drho/dt itself is checked against a centred difference of rho along v (this is where a
// wrong Omega would show; tolerance 1e-6: O(eps^2) truncation and the 1e-13 h iteration).
TEST_CASE("SPM: dE/dt = 0 for the conservative scheme, isothermal and adiabatic") {
  for (int dim : {2, 3})
    for (bool fixed_h : {true, false})
      for (EosKind eos : {EosKind::isothermal, EosKind::adiabatic})
        for (Induction ind : {Induction::b_over_rho, Induction::b}) {
          CAPTURE(dim); CAPTURE(fixed_h); CAPTURE(static_cast<int>(eos)); CAPTURE(static_cast<int>(ind));
          PhysicsOptions p = base_physics(fixed_h, eos, ind, 0.0);
          p.h_tolerance = 1e-13;
          Scene s = dim == 2 ? lattice(2, 12, p, 0.3, 0.2, 21) : lattice(3, 7, p, 0.25, 0.2, 22);
          randomise(s, Block::velocity, 0.5, 23);
          randomise(s, Block::magnetic, 1.0, 24);
          if (s.layout.has_energy) {
            randomise(s, Block::energy, 0.5, 25);
            double* u = s.block(Block::energy);
            for (std::size_t a = 0; a < s.n(); ++a) u[a] += 1.0;
          }
          auto rhs = make_spm(s.setup, {});
          const auto f = evaluate(*rhs, s.y);
          const Rate r = dim == 2 ? energy_rate<2>(s, *rhs, f) : energy_rate<3>(s, *rhs, f);
          CAPTURE(r.value); CAPTURE(r.scale);
          CHECK(std::abs(r.value) <= 1e-12 * r.scale);

          if (ind == Induction::b) {  // drho/dt check once per configuration
            const std::vector<double> drho = dim == 2 ? density_rate<2>(s, rhs->fields())
                                                      : density_rate<3>(s, rhs->fields());
            const double eps = 1e-4;
            Scene sp = s, sm = s;
            const double* v = s.block(Block::velocity);
            for (std::size_t a = 0; a < s.n(); ++a)
              for (int d = 0; d < dim; ++d) {
                sp.block(Block::position)[a * dim + d] += eps * v[a * 3 + d];
                sm.block(Block::position)[a * dim + d] -= eps * v[a * 3 + d];
              }
            auto rp = make_spm(sp.setup, {}), rm = make_spm(sm.setup, {});
            evaluate(*rp, sp.y);
            evaluate(*rm, sm.y);
            double worst = 0.0, size = max_abs(drho.data(), drho.size());
            for (std::size_t a = 0; a < s.n(); ++a)
              worst = std::max(worst, std::abs((rp->fields().rho[a] - rm->fields().rho[a]) / (2 * eps) - drho[a]));
            CHECK(worst <= 1e-6 * size);
          }
        }
}

// With viscosity and resistivity (adiabatic), the dissipated kinetic and magnetic energy
// goes into u: total E still conserved to round-off (same tolerance as above).
TEST_CASE("SPM: dissipation conserves total energy (adiabatic) and only removes it (isothermal)") {
  for (bool fixed_h : {true, false})
    for (Induction ind : {Induction::b_over_rho, Induction::b})
      for (bool sw : {false, true}) {
        CAPTURE(fixed_h); CAPTURE(static_cast<int>(ind)); CAPTURE(sw);
        PhysicsOptions p = base_physics(fixed_h, EosKind::adiabatic, ind, 0.0);
        p.h_tolerance = 1e-13;
        p.viscosity = p.resistivity = true;
        p.resistivity_switch = sw;
        Scene s = random_mhd_lattice_2d(p, 31);
        set_energy(s, 1.0);
        auto rhs = make_spm(s.setup, {});
        const auto f = evaluate(*rhs, s.y);
        const Rate r = energy_rate<2>(s, *rhs, f);
        CHECK(std::abs(r.value) <= 1e-12 * r.scale);

        PhysicsOptions q = p;  // isothermal: no u to heat, so E must decrease
        q.eos = EosKind::isothermal;
        Scene si = random_mhd_lattice_2d(q, 31);
        auto ri = make_spm(si.setup, {});
        const auto fi = evaluate(*ri, si.y);
        const Rate rate_i = energy_rate<2>(si, *ri, fi);
        CHECK(rate_i.value < -1e-6 * rate_i.scale);
      }
}

// 5. Exact 1D property (docs/method.md §2): B = (B_x, 0, 0) on a perturbed 1D set, P = 0.
// The magnetic + correction force is (1/2 - xi) B_x^2 sum_b m_b [...]: exactly zero for
// xi = 1/2, and for xi = 1 the force of a constant pressure B_x^2/2 (computed by the same
// scheme with B = 0 and an adiabatic u giving P = B_x^2/2). Tolerance 1e-12 of
// B_x^2/(rho h), the size of one pair term. B_x stays uniform: dB/dt = 0 (B form), and
// d(B/rho)/dt = -B_x drho/dt / rho^2 (B/rho form).
TEST_CASE("SPM: exact 1D cancellation at xi = 1/2, constant pressure B^2/2 at xi = 1") {
  const double Bx = 1.3;
  for (bool fixed_h : {true, false})
    for (Induction ind : {Induction::b_over_rho, Induction::b}) {
      CAPTURE(fixed_h); CAPTURE(static_cast<int>(ind));
      auto scene = [&](double xi) {
        PhysicsOptions p = base_physics(fixed_h, EosKind::isothermal, ind, xi);
        p.cs = 0.0;
        Scene s = lattice(1, 40, p, 0.3, 0.3, 41);
        randomise(s, Block::velocity, 0.4, 42);
        double* v = s.block(Block::velocity);
        for (std::size_t a = 0; a < s.n(); ++a) v[a * 3 + 1] = v[a * 3 + 2] = 0.0;
        set_field(s, [&](std::size_t) { return std::array<double, 3>{Bx, 0.0, 0.0}; });
        return s;
      };
      Scene half = scene(0.5), one = scene(1.0);
      auto r_half = make_spm(half.setup, {}), r_one = make_spm(one.setup, {});
      const auto f_half = evaluate(*r_half, half.y);
      const auto f_one = evaluate(*r_one, one.y);
      const auto& fl = r_half->fields();
      const double scale = Bx * Bx / (fl.rho[0] * fl.h[0]);
      CHECK(max_abs(f_half.data() + half.layout.offset(Block::velocity), half.n() * 3) <= 1e-12 * scale);

      // constant pressure B_x^2/2 from an adiabatic gas without field
      PhysicsOptions pg = base_physics(fixed_h, EosKind::adiabatic, ind, 1.0);
      Scene gas = lattice(1, 40, pg, 0.3, 0.3, 41);
      std::copy(one.block(Block::velocity), one.block(Block::velocity) + one.n() * 3, gas.block(Block::velocity));
      for (std::size_t a = 0; a < gas.n(); ++a)
        gas.block(Block::energy)[a] = 0.5 * Bx * Bx / ((pg.gamma - 1.0) * fl.rho[a]);
      auto r_gas = make_spm(gas.setup, {});
      const auto f_gas = evaluate(*r_gas, gas.y);
      for (std::size_t a = 0; a < one.n(); ++a) {
        REQUIRE(r_gas->fields().rho[a] == fl.rho[a]);
        for (int k = 0; k < 3; ++k)
          REQUIRE(std::abs(f_one[one.layout.offset(Block::velocity) + a * 3 + k] -
                           f_gas[gas.layout.offset(Block::velocity) + a * 3 + k]) <= 1e-12 * scale);
      }
      CHECK(max_abs(f_one.data() + one.layout.offset(Block::velocity), one.n() * 3) > 1e-3 * scale);

      // B_x stays uniform
      const double* bdot = f_half.data() + half.layout.offset(Block::magnetic);
      const std::vector<double> drho = density_rate<1>(half, fl);
      for (std::size_t a = 0; a < half.n(); ++a) {
        const double expect = ind == Induction::b ? 0.0 : -Bx * drho[a] / (fl.rho[a] * fl.rho[a]);
        REQUIRE(std::abs(bdot[a * 3] - expect) <= 1e-12 * Bx * 0.4 / fl.h[a]);
        REQUIRE(bdot[a * 3 + 1] == 0.0);
        REQUIRE(bdot[a * 3 + 2] == 0.0);
      }
    }
}

namespace {
Scene full_physics_scene(int dim, bool fixed_h) {
  PhysicsOptions p = base_physics(fixed_h, EosKind::adiabatic, Induction::b, 0.0);
  p.xi_policy = XiPolicy::beta_ramp;
  p.viscosity = p.resistivity = p.resistivity_switch = true;
  Scene s = dim == 2 ? lattice(2, 14, p, 0.3, 0.2, 51) : lattice(3, 8, p, 0.25, 0.2, 52);
  randomise(s, Block::velocity, 0.5, 53);
  randomise(s, Block::magnetic, 1.0, 54);
  set_energy(s, 0.8);
  return s;
}
}  // namespace

// 6. The k-d tree list with a skin gives the same f as brute-force neighbours (only the
// summation order may differ: tolerance 1e-12 of each block's largest entry).
TEST_CASE("SPM: neighbour list and brute-force neighbours give the same f") {
  for (int dim : {2, 3})
    for (bool fixed_h : {true, false}) {
      CAPTURE(dim); CAPTURE(fixed_h);
      Scene s = full_physics_scene(dim, fixed_h);
      auto tree = make_spm(s.setup, {});
      SpmOptions o;
      o.brute_force_neighbours = true;
      auto brute = make_spm(s.setup, o);
      // twice: the second evaluation reuses the list (skin) and the previous h
      std::size_t builds_first = 0;
      for (int pass = 0; pass < 2; ++pass) {
        if (pass == 1) {
          double* x = s.block(Block::position);
          const double* v = s.block(Block::velocity);
          for (std::size_t a = 0; a < s.n(); ++a)
            for (int d = 0; d < dim; ++d) x[a * dim + d] += 0.002 * v[a * 3 + d];
        }
        const auto ft = evaluate(*tree, s.y), fb = evaluate(*brute, s.y);
        for (Block b : {Block::position, Block::velocity, Block::magnetic, Block::energy}) {
          const std::size_t off = s.layout.offset(b), len = s.layout.block_size(b);
          const double scale = max_abs(fb.data() + off, len);
          for (std::size_t i = 0; i < len; ++i) REQUIRE(std::abs(ft[off + i] - fb[off + i]) <= 1e-12 * scale);
        }
        for (std::size_t a = 0; a < s.n(); ++a)
          REQUIRE(tree->fields().h[a] == doctest::Approx(brute->fields().h[a]).epsilon(1e-12));
        if (pass == 0) builds_first = tree->counters().neighbour_builds;
      }
      // the skin covers the small move (variable h: h's drift may use up the skin once)
      CHECK(tree->counters().neighbour_builds <= builds_first + (fixed_h ? 0 : 1));
    }
}

// 6b. The force loop drops the listed pairs beyond the support before the pair physics
// (compaction). The skin only changes which pairs are listed, so f must not depend on it:
// a pair wrongly dropped would change f at O(1). Skins 0, 0.1 and 0.4 of support*mean h;
// tolerance 1e-12 of each block's largest entry (the density sum, a simd reduction over the
// list, may round differently when the list is longer).
TEST_CASE("SPM: f does not depend on the neighbour skin") {
  for (int dim : {2, 3})
    for (bool fixed_h : {true, false}) {
      CAPTURE(dim); CAPTURE(fixed_h);
      Scene s = full_physics_scene(dim, fixed_h);
      std::vector<std::vector<double>> fs;
      for (double skin : {0.0, 0.1, 0.4}) {
        s.setup.skin_fraction = skin;
        auto rhs = make_spm(s.setup, {});
        fs.push_back(evaluate(*rhs, s.y));
        if (skin > 0.0) CHECK(rhs->counters().listed_pairs > rhs->counters().force_pairs);
      }
      for (Block b : {Block::position, Block::velocity, Block::magnetic, Block::energy}) {
        const std::size_t off = s.layout.offset(b), len = s.layout.block_size(b);
        const double scale = max_abs(fs[0].data() + off, len);
        for (std::size_t k = 1; k < fs.size(); ++k)
          for (std::size_t i = 0; i < len; ++i)
            REQUIRE(std::abs(fs[k][off + i] - fs[0][off + i]) <= 1e-12 * scale);
      }
    }
}

// 7. Determinism: gather formulation, fixed summation order: identical bits for 1 and 2
// threads (memcmp of f and of the per-particle fields).
TEST_CASE("SPM: same bits with 1 and 2 OpenMP threads") {
  const int saved = omp_get_max_threads();
  for (bool fixed_h : {true, false}) {
    Scene s = full_physics_scene(3, fixed_h);
    omp_set_num_threads(1);
    auto r1 = make_spm(s.setup, {});
    const auto f1 = evaluate(*r1, s.y);
    omp_set_num_threads(2);
    auto r2 = make_spm(s.setup, {});
    const auto f2 = evaluate(*r2, s.y);
    CHECK(std::memcmp(f1.data(), f2.data(), f1.size() * sizeof(double)) == 0);
    const auto &a = r1->fields(), &b = r2->fields();
    for (auto member : {&ParticleFields::rho, &ParticleFields::h, &ParticleFields::omega,
                        &ParticleFields::divb, &ParticleFields::divb_err, &ParticleFields::vsig})
      CHECK(std::memcmp((a.*member).data(), (b.*member).data(), s.n() * sizeof(double)) == 0);
    CHECK(r1->courant_dt() == r2->courant_dt());
  }
  omp_set_num_threads(saved);
}

// 7a. SchemeSetup::active (an MPI rank's own particles, its ghosts inactive): the active
// particles' derivatives and fields are bitwise those of the evaluation of all (a particle's
// force sums read only its own pairs, in the same order), and the inactive rows are left
// as they were (a 0 derivative would be indistinguishable, hence the sentinel).
TEST_CASE("SPM: active particles get the same bits as in the evaluation of all") {
  for (bool fixed_h : {true, false}) {
    CAPTURE(fixed_h);
    Scene s = full_physics_scene(3, fixed_h);
    auto all = make_spm(s.setup, {});
    const auto f_all = evaluate(*all, s.y);
    SchemeSetup some = s.setup;
    some.active.assign(s.n(), 0);
    for (std::size_t a = 0; a < s.n(); a += 3) some.active[a] = 1;
    auto part = make_spm(some, {});
    const double sentinel = -12345.0;
    std::vector<double> f_part(s.y.size(), sentinel);
    REQUIRE(part->evaluate(0.0, s.y.data(), f_part.data()) == 0);
    for (int b = 0; b < kNumBlocks; ++b) {
      const std::size_t w = s.layout.width(static_cast<Block>(b)), off = s.layout.offset(static_cast<Block>(b));
      for (std::size_t a = 0; a < s.n(); ++a)
        for (std::size_t c = 0; c < w; ++c) {
          const std::size_t i = off + a * w + c;
          if (some.active[a]) REQUIRE(std::memcmp(&f_part[i], &f_all[i], sizeof(double)) == 0);
          else REQUIRE(f_part[i] == sentinel);
        }
    }
    for (std::size_t a = 0; a < s.n(); ++a)
      if (some.active[a]) {
        REQUIRE(part->fields().h[a] == all->fields().h[a]);
        REQUIRE(part->fields().vsig[a] == all->fields().vsig[a]);
        REQUIRE(part->fields().divb[a] == all->fields().divb[a]);
      }
  }
  PhysicsOptions p = base_physics(true, EosKind::isothermal, Induction::b_over_rho);
  Scene s = lattice(1, 16, p);
  s.setup.active.assign(15, 1);
  CHECK_THROWS_WITH_AS(make_rhs(s.setup), doctest::Contains("16 masses but 15 active flags"), std::invalid_argument);
}

namespace {
// The active-particle tests' physics: adiabatic, the B form, the xi ramp, viscosity and
// resistivity.
PhysicsOptions active_test_physics(bool fixed_h) {
  PhysicsOptions p = base_physics(fixed_h, EosKind::adiabatic, Induction::b, 0.0);
  p.xi_policy = XiPolicy::beta_ramp;
  p.viscosity = p.resistivity = true;
  return p;
}
// Their scene: a 40^2 lattice with random v and B (seeds seed + 1, seed + 2), u = 0.8, and
// a skin wide enough that no h outgrows the list.
Scene active_test_scene(const PhysicsOptions& p, unsigned seed) {
  Scene s = lattice(2, 40, p, 0.3, 0.2, seed);
  s.setup.skin_fraction = 0.3;
  randomise(s, Block::velocity, 0.5, seed + 1);
  randomise(s, Block::magnetic, 1.0, seed + 2);
  set_energy(s, 0.8);
  return s;
}
// The scene's setup with the particles at x < x_max active.
SchemeSetup active_below(const Scene& s, double x_max) {
  SchemeSetup some = s.setup;
  some.active.assign(s.n(), 0);
  for (std::size_t a = 0; a < s.n(); ++a) some.active[a] = s.block(Block::position)[2 * a] < x_max ? 1 : 0;
  return some;
}
}  // namespace

// 7b. The ghosts' density work (docs/parallel.md, "Halo"): with active flags SPM computes
// the density, h and particle state only of the particles the active ones' sums read (their
// list neighbours; with the resistivity switch also those's). Active: a slab x < 0.1 of a
// periodic 40^2 lattice, so the reach (support 2h = 0.06 and the skin per hop) leaves
// most particles out. Their rows still get the bits of the evaluation of all, and so does
// the density of every particle computed; the others' rho stays unset (0), and the switch's
// second hop computes more of them. A skin wide enough that no h outgrows the list: a
// rebuild would redo the h iteration from the converged h, in one evaluation and not the
// other, and change the bits within the h tolerance (docs/parallel.md, "Same answers").
TEST_CASE("SPM: active particles' sums are computed from the densities they read only") {
  for (bool fixed_h : {true, false}) {
    std::size_t computed[2] = {0, 0};
    for (bool sw : {false, true}) {
      CAPTURE(fixed_h); CAPTURE(sw);
      PhysicsOptions p = active_test_physics(fixed_h);
      p.resistivity_switch = sw;
      const Scene s = active_test_scene(p, 71);
      auto all = make_spm(s.setup, {});
      const auto f_all = evaluate(*all, s.y);
      const SchemeSetup some = active_below(s, 0.1);
      auto part = make_spm(some, {});
      const auto f_part = evaluate(*part, s.y);
      REQUIRE(all->counters().h_rebuild_redos == 0);
      REQUIRE(part->counters().h_rebuild_redos == 0);
      for (int b = 0; b < kNumBlocks; ++b) {
        const std::size_t w = s.layout.width(static_cast<Block>(b)), off = s.layout.offset(static_cast<Block>(b));
        for (std::size_t a = 0; a < s.n(); ++a)
          for (std::size_t c = 0; c < w && some.active[a]; ++c)
            REQUIRE(std::memcmp(&f_part[off + a * w + c], &f_all[off + a * w + c], sizeof(double)) == 0);
      }
      std::size_t& k = computed[sw ? 1 : 0];
      for (std::size_t a = 0; a < s.n(); ++a) {
        const double rho = part->fields().rho[a];
        if (some.active[a]) REQUIRE(rho != 0.0);
        if (rho == 0.0) continue;
        ++k;
        REQUIRE(std::memcmp(&rho, &all->fields().rho[a], sizeof(double)) == 0);
        REQUIRE(part->fields().h[a] == all->fields().h[a]);
      }
      CHECK(k < s.n() / 2);
      CHECK(part->counters().density_passes < all->counters().density_passes);
    }
    CHECK(computed[0] < computed[1]);  // the switch's second hop
  }
}

// The two-stage evaluation of an MPI rank's halo (docs/parallel.md): the scheme computes
// the active particles' densities and state only, and takes the others' derived records
// from the hook, here those of a scheme over all particles (as their owners would send
// them). The active particles' derivatives must be those of the scheme over all, bit for
// bit, with the hook's overlap (the interior particles' forces first) and without; a
// record altered (rho 0.1 % off) must change them, so the force pass really reads it.
// With max_stress the hook's sigma is the largest of the active particles' and that of
// the other particles (`others`: taken by a two-stage scheme with those active, as the
// other rank would); sigma of the active particles alone must change the answer.
namespace {
struct RecordsFrom final : SpmHaloHook {
  const SpmRhs* owner = nullptr;
  const std::vector<unsigned char>* active = nullptr;
  bool split = false, deliver = true;
  double others = 0.0;  // max_stress: the other particles' largest tensile stress
  int begins = 0, finishes = 0, reductions = 0;
  double sigma = 0.0;   // what max_stress() returned
  double max_stress(double active_tensile) override {
    ++reductions;
    return sigma = std::max(active_tensile, others);
  }
  int begin(const SpmRhs&) override { return ++begins, 0; }
  int finish(SpmRhs& scheme) override {
    ++finishes;
    std::vector<double> rec(scheme.derived_width());
    for (std::size_t a = 0; a < active->size(); ++a) {
      if ((*active)[a]) continue;
      owner->pack_derived(a, rec.data());
      if (!deliver) rec[1] *= 1.001;  // rho
      scheme.unpack_derived(a, rec.data());
    }
    return 0;
  }
  bool overlap() const override { return split; }
};
}  // namespace

namespace {
// Whether the active particles' derivatives in f are those of f_all, bit for bit.
bool same_active_rows(const Scene& s, const std::vector<unsigned char>& active, const std::vector<double>& f,
                      const std::vector<double>& f_all) {
  bool same = true;
  for (int b = 0; b < kNumBlocks; ++b) {
    const std::size_t w = s.layout.width(static_cast<Block>(b)), off = s.layout.offset(static_cast<Block>(b));
    for (std::size_t a = 0; a < s.n(); ++a)
      for (std::size_t c = 0; c < w && active[a]; ++c)
        same = same && std::memcmp(&f[off + a * w + c], &f_all[off + a * w + c], sizeof(double)) == 0;
  }
  return same;
}

// max_stress: the largest tensile stress of the particles that `some` leaves inactive, as
// a two-stage scheme with those active takes it (the argument of its hook's max_stress).
double others_tensile(const Scene& s, const SchemeSetup& some, const SpmRhs& all, const SpmOptions& o) {
  SchemeSetup rest = some;
  for (unsigned char& f : rest.active) f = f ? 0 : 1;
  auto other = make_spm(rest, o);
  RecordsFrom hook;
  hook.owner = &all;
  hook.active = &rest.active;
  hook.others = -std::numeric_limits<double>::infinity();
  other->set_halo_hook(&hook);
  evaluate(*other, s.y);
  return hook.sigma;
}
}  // namespace

TEST_CASE("SPM: two stages with the neighbours' records from outside give the same bits") {
  for (StressFix fix : {StressFix::none, StressFix::max_stress})
    for (bool fixed_h : {true, false})
      for (bool cleaning : {false, true}) {
        CAPTURE(fixed_h); CAPTURE(cleaning); CAPTURE(static_cast<int>(fix));
        PhysicsOptions p = active_test_physics(fixed_h);
        p.cleaning = cleaning;
        p.stress_fix = fix;
        Scene s = active_test_scene(p, 81);
        if (cleaning) randomise(s, Block::cleaning, 0.1, 84);
        auto all = make_spm(s.setup, {});
        const auto f_all = evaluate(*all, s.y);
        const SchemeSetup some = active_below(s, 0.5);
        SpmOptions o;
        o.two_stage = true;
        const bool max_stress = fix == StressFix::max_stress;
        const double others = max_stress ? others_tensile(s, some, *all, o) : 0.0;
        // blocking, overlapped, records altered; max_stress: sigma of the active particles only
        for (int mode = 0; mode < (max_stress ? 4 : 3); ++mode) {
          CAPTURE(mode);
          auto part = make_spm(some, o);
          RecordsFrom hook;
          hook.owner = all.get();
          hook.active = &some.active;
          hook.split = mode == 1;
          hook.deliver = mode != 2;
          hook.others = mode == 3 ? 0.0 : others;
          part->set_halo_hook(&hook);
          const auto f_part = evaluate(*part, s.y);
          REQUIRE(hook.begins == 1);
          REQUIRE(hook.finishes == 1);
          REQUIRE(hook.reductions == (max_stress ? 1 : 0));
          // The scene's random B makes B^2/2 > P somewhere; the largest such stress is
          // among the inactive particles here, or mode 3 would not differ.
          if (max_stress) REQUIRE(hook.sigma > 0.0);
          CHECK(same_active_rows(s, some.active, f_part, f_all) == (mode < 2));
          // Only the active particles' densities are computed (the others' come in).
          CHECK(part->counters().density_passes < all->counters().density_passes);
          CHECK(part->counters().cover_rebuilds == 0);  // the h0 of all: no ghost h outgrows the list
        }
      }
  PhysicsOptions p = base_physics(true, EosKind::adiabatic, Induction::b, 0.0);
  p.resistivity = p.resistivity_switch = true;
  Scene s = lattice(2, 8, p, 0.3, 0.2, 85);
  s.setup.active.assign(s.n(), 1);
  SpmOptions o;
  o.two_stage = true;
  CHECK_THROWS_AS(make_spm(s.setup, o), std::invalid_argument);  // the switch needs a third stage
}

// The rare path of the two stages with variable h (docs/parallel.md, "Halo"): a ghost's new
// h from its owner outgrows the list, built with its earlier h, and the list is rebuilt
// before the forces (SphCore::cover_new_h). Here the inactive particles start from half
// their h (the list then reaches only half as far around them) and get the scheme over
// all's converged h in their records: the rebuild must happen once (cover_rebuilds) and
// the active particles' derivatives be the scheme over all's. Bitwise on the portable
// loops: the kept pairs (inside the support) and their order are the same whatever list
// holds them. The lattice is stretched along x (spacing 1 + A cos 2 pi x), so h grows
// across x = 3/4 into the inactive side: there an active particle's list, reaching
// support h_a + skin, lacks ghosts within their own grown support unless rebuilt. With
// the overlap the interior particles' forces, computed before the rebuild, may lack such a
// ghost too: computed again (two_stage_forces).
TEST_CASE("SPM: two stages, a ghost's new h beyond its list's reach rebuilds it: the same bits") {
  for (bool overlap : {false, true}) {
    CAPTURE(overlap);
    const PhysicsOptions p = active_test_physics(false);
    Scene s = active_test_scene(p, 91);
    constexpr double kStretch = 0.8;  // A: monotone and periodic for A < 1
    double* x = s.block(Block::position);
    for (std::size_t a = 0; a < s.n(); ++a)
      x[2 * a] += kStretch / (2 * std::numbers::pi) * std::sin(2 * std::numbers::pi * x[2 * a]);
    SpmOptions portable;
    portable.portable_force_loop = true;
    {  // h0: the converged h, so no h outgrows a list in the density passes (a thin skin)
      auto first = make_spm(s.setup, portable);
      evaluate(*first, s.y);
      s.setup.h0 = first->fields().h;
    }
    s.setup.skin_fraction = 0.1;
    auto all = make_spm(s.setup, portable);
    const auto f_all = evaluate(*all, s.y);
    REQUIRE(all->counters().h_rebuild_redos == 0);
    SchemeSetup some = active_below(s, 0.75);
    for (std::size_t a = 0; a < s.n(); ++a)
      if (!some.active[a]) some.h0[a] *= 0.5;
    // The same skin length as the scheme over all's (skin_fraction is of the mean h0), as
    // an MPI rank's scheme keeps it: no active particle's h outgrows its list either.
    const auto mean = [](const std::vector<double>& h) { return std::accumulate(h.begin(), h.end(), 0.0) / double(h.size()); };
    some.skin_fraction = s.setup.skin_fraction * mean(s.setup.h0) / mean(some.h0);
    SpmOptions o = portable;
    o.two_stage = true;
    auto part = make_spm(some, o);
    RecordsFrom hook;
    hook.owner = all.get();
    hook.active = &some.active;
    hook.split = overlap;
    part->set_halo_hook(&hook);
    const auto f_part = evaluate(*part, s.y);
    REQUIRE(part->counters().h_rebuild_redos == 0);
    CHECK(part->counters().cover_rebuilds == 1);
    CHECK(part->counters().neighbour_builds == 2);  // the first build and the one for the new h
    CHECK(same_active_rows(s, some.active, f_part, f_all));
    for (std::size_t a = 0; a < s.n(); ++a)
      if (some.active[a]) REQUIRE(part->fields().vsig[a] == all->fields().vsig[a]);
  }
}

// The scenes above are small enough to run serially whatever the thread count; this one
// (12^3 particles, ~1.2e5 listed pairs) is above the threshold, so 2 threads really split
// the passes: still the same bits as 1 thread.
TEST_CASE("SPM: same bits with 1 and 2 OpenMP threads when the passes are threaded") {
  const int saved = omp_get_max_threads();
  for (bool fixed_h : {true, false}) {
    PhysicsOptions p = base_physics(fixed_h, EosKind::adiabatic, Induction::b, 0.0);
    p.xi_policy = XiPolicy::beta_ramp;
    p.viscosity = p.resistivity = p.resistivity_switch = true;
    Scene s = lattice(3, 12, p, 0.25, 0.2, 61);
    randomise(s, Block::velocity, 0.5, 62);
    randomise(s, Block::magnetic, 1.0, 63);
    set_energy(s, 0.8);
    omp_set_num_threads(1);
    auto r1 = make_spm(s.setup, {});
    const auto f1 = evaluate(*r1, s.y);
    omp_set_num_threads(2);
    auto r2 = make_spm(s.setup, {});
    const auto f2 = evaluate(*r2, s.y);
    CHECK(r2->counters().threaded);
    CHECK(std::memcmp(f1.data(), f2.data(), f1.size() * sizeof(double)) == 0);
    const auto &a = r1->fields(), &b = r2->fields();
    for (auto member : {&ParticleFields::rho, &ParticleFields::h, &ParticleFields::omega,
                        &ParticleFields::divb, &ParticleFields::divb_err, &ParticleFields::vsig})
      CHECK(std::memcmp((a.*member).data(), (b.*member).data(), s.n() * sizeof(double)) == 0);
    CHECK(r1->courant_dt() == r2->courant_dt());
  }
  omp_set_num_threads(saved);
}

// 7b. With fixed h, f is a function of the state alone: a list built at other positions
// (reused within its skin) gives the same bits as one built here. Its order and its
// pairs in the skin differ (the AVX-512 cell search orders by x_0 at the build; particles
// cross the skin); the sums run over sorted lists and skip the pairs beyond the support
// (docs/spm.md, determinism). A restarted run relies on it (tests/test_run.cpp). (The
// portable density sum, 2 wide over the whole list, only agrees to round-off.)
TEST_CASE("SPM: fixed h, f depends on the state alone, not on where the list was built") {
  Scene s = full_physics_scene(3, true);
  std::vector<double> moved = s.y;
  std::mt19937_64 rng(71);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double dx = 1.0 / 8;  // full_physics_scene's 3D lattice spacing
  for (std::size_t i = 0; i < s.n() * 3; ++i) moved[i] += 0.04 * dx * u(rng);  // within the skin
  auto built_before = make_spm(s.setup, {}), built_here = make_spm(s.setup, {});
  evaluate(*built_before, s.y);
  const auto f_reused = evaluate(*built_before, moved);
  REQUIRE(built_before->counters().neighbour_builds == 1);  // the list of s.y, reused
  const auto f_fresh = evaluate(*built_here, moved);
  const char* portable_env = std::getenv("SPMODE_PORTABLE_SIMD");
  const bool portable = portable_env && *portable_env && std::string(portable_env) != "0";
  if (!portable) {
    CHECK(std::memcmp(f_reused.data(), f_fresh.data(), f_fresh.size() * sizeof(double)) == 0);
    CHECK(built_before->fields().rho == built_here->fields().rho);
  }
  for (std::size_t i = 0; i < f_fresh.size(); ++i)
    REQUIRE(std::abs(f_reused[i] - f_fresh[i]) <= 1e-12 * (1.0 + std::abs(f_fresh[i])));
}

// 6c. Where the CPU has AVX-512 the density passes and the force loop run their
// vectorised versions (vector compaction, gathers into columns, 8-wide sums with FMA);
// SpmOptions::portable_force_loop forces the SSE2 ones. They differ only by round-off (contraction,
// order of the sums): 1e-12 of each block's largest entry, the same pair counts, and each
// version gives the same bits when evaluated again. (On a CPU without AVX-512 both
// objects run the portable loop and the test compares it with itself; so do particles
// with fewer than 12 listed neighbours, e.g. in 1D, which always take the portable loop.)
TEST_CASE("SPM: the AVX-512 and the portable loops agree to round-off") {
  for (int dim : {1, 2, 3})
    for (bool fixed_h : {true, false}) {
      CAPTURE(dim); CAPTURE(fixed_h);
      Scene s = full_physics_scene(dim, fixed_h);
      SpmOptions portable;
      portable.portable_force_loop = true;
      auto wide = make_spm(s.setup, {}), wide_again = make_spm(s.setup, {}), narrow = make_spm(s.setup, portable);
      const auto fw = evaluate(*wide, s.y), fw2 = evaluate(*wide_again, s.y), fn = evaluate(*narrow, s.y);
      CHECK(std::memcmp(fw.data(), fw2.data(), fw.size() * sizeof(double)) == 0);
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(SPMODE_NO_AVX512)
      // 2D/3D lists are long enough for the vector path (where it is compiled in, as
      // simd_dispatch.hpp decides): it ran, so f rounds differently
      const char* portable_env = std::getenv("SPMODE_PORTABLE_SIMD");  // forces portable
      const bool env_portable = portable_env && *portable_env && std::string(portable_env) != "0";
      if (dim >= 2 && __builtin_cpu_supports("x86-64-v4") && !env_portable)
        CHECK(std::memcmp(fw.data(), fn.data(), fw.size() * sizeof(double)) != 0);
#endif
      for (Block b : {Block::position, Block::velocity, Block::magnetic, Block::energy}) {
        const std::size_t off = s.layout.offset(b), len = s.layout.block_size(b);
        const double scale = max_abs(fn.data() + off, len);
        for (std::size_t i = 0; i < len; ++i) REQUIRE(std::abs(fw[off + i] - fn[off + i]) <= 1e-12 * scale);
      }
      CHECK(wide->counters().force_pairs == narrow->counters().force_pairs);
      CHECK(wide->courant_dt() == doctest::Approx(narrow->courant_dt()).epsilon(1e-12));
      for (std::size_t a = 0; a < s.n(); ++a) {
        REQUIRE(wide->fields().divb[a] == doctest::Approx(narrow->fields().divb[a]).epsilon(1e-9).scale(1e-9));
        REQUIRE(wide->fields().rho[a] == doctest::Approx(narrow->fields().rho[a]).epsilon(1e-12));
        REQUIRE(wide->fields().h[a] == doctest::Approx(narrow->fields().h[a]).epsilon(1e-12));
        REQUIRE(wide->fields().omega[a] == doctest::Approx(narrow->fields().omega[a]).epsilon(1e-12));
      }
    }
}

TEST_CASE("SPM: skipping B, correction and dissipation does not change f when they are zero") {
  // B = 0 takes the hydro loop; xi = 0 drops the correction; these must agree with the
  // general loops (forced here by a field B = 1e-150 that cannot change f at double precision).
  PhysicsOptions p = base_physics(false, EosKind::adiabatic, Induction::b, 0.0);
  Scene s = lattice(2, 12, p, 0.3, 0.2, 61);
  randomise(s, Block::velocity, 0.5, 62);
  set_energy(s, 1.0);
  auto r0 = make_spm(s.setup, {});
  const auto f0 = evaluate(*r0, s.y);
  Scene t = s;
  t.setup.physics.xi = 1.0;
  for (std::size_t a = 0; a < t.n(); ++a) t.block(Block::magnetic)[a * 3] = 1e-150;  // B^2 = 1e-300 > 0
  auto r1 = make_spm(t.setup, {});
  const auto f1 = evaluate(*r1, t.y);
  for (std::size_t i = 0; i < s.layout.offset(Block::magnetic); ++i) REQUIRE(f0[i] == f1[i]);
  for (std::size_t i = s.layout.offset(Block::energy); i < s.layout.size(); ++i) REQUIRE(f0[i] == f1[i]);
}

TEST_CASE("SPM: bad setups and failing h iterations give clear errors") {
  PhysicsOptions p = base_physics(true, EosKind::isothermal, Induction::b_over_rho);
  Scene s = lattice(1, 16, p);
  SchemeSetup bad = s.setup;
  bad.masses[3] = -1.0;
  CHECK_THROWS_WITH_AS(make_rhs(bad), doctest::Contains("particle 3"), std::invalid_argument);
  bad = s.setup;
  bad.physics.scheme = Scheme::gspm;  // make_rhs dispatches on the scheme: GSPM's own check
  bad.physics.induction = Induction::b;
  CHECK_THROWS_WITH_AS(make_rhs(bad), doctest::Contains("induction"), std::invalid_argument);
  bad = s.setup;
  bad.h0.assign(bad.h0.size(), 0.3);  // support 0.6 > half the unit box
  CHECK_THROWS_AS(make_rhs(bad), std::invalid_argument);
  CHECK(layout_for(s.setup).has_energy == false);

  // Variable h with too few particles for the periodic box: h must grow past L/2.
  PhysicsOptions pv = base_physics(false, EosKind::isothermal, Induction::b_over_rho);
  pv.hfact = 5.0;
  Scene sparse = lattice(1, 16, pv);
  sparse.setup.h0.assign(16, 0.05);
  auto rhs = make_rhs(sparse.setup);
  std::vector<double> ydot(sparse.y.size());
  const int rc = rhs->evaluate(0.0, sparse.y.data(), ydot.data());
  CHECK(rc > 0);
  CHECK(rhs->last_error().find("particle 0") != std::string::npos);

  // negative internal energy names the particle
  PhysicsOptions pa = base_physics(true, EosKind::adiabatic, Induction::b_over_rho);
  Scene ad = lattice(1, 16, pa);
  set_energy(ad, 1.0);
  ad.block(Block::energy)[5] = -0.1;
  auto ra = make_rhs(ad.setup);
  CHECK(ra->evaluate(0.0, ad.y.data(), ydot.data()) > 0);
  CHECK(ra->last_error().find("particle 5") != std::string::npos);
}
