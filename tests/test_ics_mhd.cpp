// The multi-dimensional MHD initial conditions (src/setup/ic_orszag_tang.cpp, ic_rotor.cpp,
// ic_current_loop.cpp, ic_cp_alfven.cpp, ic_blast.cpp; docs/test-problems.md): at small N
// the velocities and fields at the particles are the papers' formulas (written here
// again, independently of the sources), the pressure from u and the summation density is
// the problem's, B from its vector potential has an SPH div B that is small and falls with
// resolution, every case file parses and builds, and the circularly polarised Alfvén wave
// converges at second order in time-dependent runs.
#include <doctest/doctest.h>

#include <cmath>
#include <map>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "spmode/analysis/dispersion.hpp"
#include "spmode/core/scheme.hpp"
#include "spmode/integrators/integrators.hpp"
#include "spmode/io/case.hpp"
#include "spmode/run/diagnostics.hpp"
#include "spmode/setup/scene.hpp"

using namespace spmode;

#ifndef SPMODE_SOURCE_DIR
#define SPMODE_SOURCE_DIR "."
#endif

namespace {

using Vec3 = std::array<double, 3>;
constexpr double kPi = std::numbers::pi;

std::string case_path(const std::string& name) {
  return std::string(SPMODE_SOURCE_DIR) + "/cases/" + name + ".toml";
}

// A built scene evaluated once: positions, v, B and the scheme's fields of the initial
// state. Fixed h, so that the density the scheme computes is the one the scene builder
// gave the energy hook (the same summation, the same bits).
struct Initial {
  Scene scene;
  std::unique_ptr<RightHandSide> rhs;
  std::size_t n = 0;
  int dim = 0;
  Vec3 x(std::size_t a) const {
    Vec3 r{};
    for (int k = 0; k < dim; ++k) r[k] = scene.y0[a * dim + k];
    return r;
  }
  Vec3 v(std::size_t a) const {
    const double* v = scene.y0.data() + scene.layout.offset(Block::velocity);
    return {v[3 * a], v[3 * a + 1], v[3 * a + 2]};
  }
  Vec3 b(std::size_t a) const {
    return magnetic_field(scene.layout, scene.setup.physics, scene.y0, rhs->fields().rho, a);
  }
};

Initial initial_state(const std::string& name, std::vector<std::string> overrides) {
  overrides.emplace_back("physics.fixed_h=true");
  Initial s;
  s.scene = build_scene(load_case(case_path(name), overrides));
  s.rhs = make_rhs(s.scene.setup);
  s.n = s.scene.layout.n;
  s.dim = s.scene.setup.dim;
  std::vector<double> f(s.scene.y0.size());
  REQUIRE(s.rhs->evaluate(0.0, s.scene.y0.data(), f.data()) == 0);
  return s;
}

double max_diff(const Vec3& a, const Vec3& b) {
  return std::max({std::abs(a[0] - b[0]), std::abs(a[1] - b[1]), std::abs(a[2] - b[2])});
}

// Checks every particle's v and B against the formulas and its pressure against P(x):
// v, B are set from closed forms (round-off, 1e-12); P = (gamma - 1) rho u with the very
// density u was made from (round-off).
template <class Formulas>
void check_particles(const Initial& s, Formulas formulas) {
  const auto& fields = s.rhs->fields();
  for (std::size_t a = 0; a < s.n; ++a) {
    CAPTURE(a);
    Vec3 v{}, b{};
    double p = 0;
    formulas(s.x(a), v, b, p);
    REQUIRE(max_diff(s.v(a), v) < 1e-12);
    REQUIRE(max_diff(s.b(a), b) < 1e-12);
    REQUIRE(fields.pressure[a] == doctest::Approx(p).epsilon(1e-12));
  }
}

double mean_divb_err(const Initial& s) {
  double sum = 0;
  for (double e : s.rhs->fields().divb_err) sum += e;
  return sum / static_cast<double>(s.n);
}

}  // namespace

TEST_CASE("orszag_tang: v, B and P at the particles are the standard vortex's") {
  const Initial s = initial_state("orszag_tang", {"scene.n=24"});
  REQUIRE(s.n == 24 * 24);
  const double b0 = 1 / std::sqrt(4 * kPi);  // Gaussian B = 1 in code units (mu0 = 1)
  check_particles(s, [&](const Vec3& x, Vec3& v, Vec3& b, double& p) {
    v = {-std::sin(2 * kPi * x[1]), std::sin(2 * kPi * x[0]), 0};
    b = {-b0 * std::sin(2 * kPi * x[1]), b0 * std::sin(4 * kPi * x[0]), 0};
    p = 5 / (12 * kPi);
  });
  // Uniform density 25/(36 pi): the masses are equal and the summation density is that.
  for (double rho : s.rhs->fields().rho)
    CHECK(rho == doctest::Approx(25 / (36 * kPi)).epsilon(1e-12));
  // The field in Gaussian units, B0 = 1, is the same field (divided by sqrt(4 pi)).
  const Initial g = initial_state(
      "orszag_tang", {"scene.n=24", "physics.units=gaussian", "scene.orszag_tang.b0=1.0"});
  for (std::size_t a = 0; a < s.n; ++a) REQUIRE(max_diff(g.b(a), s.b(a)) < 1e-15);
}

TEST_CASE("rotor: the disc, its taper and the uniform field, with P = 1 everywhere") {
  const Initial s = initial_state("rotor", {"scene.n=40"});
  const double bx = 5 / std::sqrt(4 * kPi);
  int inside = 0, taper = 0;
  check_particles(s, [&](const Vec3& x, Vec3& v, Vec3& b, double& p) {
    const double dx = x[0] - 0.5, dy = x[1] - 0.5, r = std::hypot(dx, dy);
    const double f = r < 0.1 ? 1.0 : r < 0.115 ? (0.115 - r) / 0.015 : 0.0;
    const double omega = r < 0.1 ? 2.0 / 0.1 : f * 2.0 / r;
    inside += r < 0.1;
    taper += r >= 0.1 && r < 0.115;
    v = {-omega * dy, omega * dx, 0};
    b = {bx, 0, 0};
    p = 1.0;
  });
  CHECK(inside > 0);
  CHECK(taper > 0);  // at n = 40 some particles lie in the taper
  // Masses m_a = rho(x_a) V/N on the uniform lattice: 10 : 1 between the disc and outside,
  // the taper's in between (exactly, before the common normalisation).
  const auto m = s.scene.setup.masses;
  const double m_out = m[0];  // the corner particle is outside
  for (std::size_t a = 0; a < s.n; ++a) {
    const Vec3 x = s.x(a);
    const double r = std::hypot(x[0] - 0.5, x[1] - 0.5);
    const double f = r < 0.1 ? 1.0 : r < 0.115 ? (0.115 - r) / 0.015 : 0.0;
    CHECK(m[a] / m_out == doctest::Approx(1 + 9 * f).epsilon(1e-12));
  }
}

TEST_CASE("current_loop: |B| = A0 inside R, zero outside, with the uniform flow") {
  const Initial s = initial_state("current_loop", {"scene.n=32"});
  check_particles(s, [&](const Vec3& x, Vec3& v, Vec3& b, double& p) {
    const double r = std::hypot(x[0], x[1]);
    v = {2, 1, 0};
    // B = curl(A_z z), A_z = 1e-3 (0.3 - r): (dA/dy, -dA/dx) = 1e-3 (-y, x)/r.
    b = r < 0.3 ? Vec3{-1e-3 * x[1] / r, 1e-3 * x[0] / r, 0} : Vec3{0, 0, 0};
    p = 1.0;
  });
}

TEST_CASE("cp_alfven: the oblique wave in 2D and 3D, v_perp = B_perp, |B_perp| = 0.1") {
  for (const char* name : {"cp_alfven", "cp_alfven3d"}) {
    CAPTURE(name);
    const Initial s = initial_state(
        name, {"scene.n=" + std::string(name == std::string("cp_alfven") ? "32" : "16")});
    // k along (1, 2)/sqrt5 (2D, box sqrt5 x sqrt5/2) or (1, 2, 2)/3 (3D, box 3 x 1.5 x 1.5),
    // wavelength 1 in both.
    const bool three = s.dim == 3;
    const Vec3 e1 =
        three ? Vec3{1.0 / 3, 2.0 / 3, 2.0 / 3} : Vec3{1 / std::sqrt(5.0), 2 / std::sqrt(5.0), 0};
    const double s2 = std::hypot(e1[0], e1[1]);
    const Vec3 e2{-e1[1] / s2, e1[0] / s2, 0};  // z x e1, normalised
    const Vec3 e3{e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                  e1[0] * e2[1] - e1[1] * e2[0]};
    check_particles(s, [&](const Vec3& x, Vec3& v, Vec3& b, double& p) {
      const double phi = 2 * kPi * (e1[0] * x[0] + e1[1] * x[1] + e1[2] * x[2]);
      for (int c = 0; c < 3; ++c) {
        const double t = 0.1 * (std::sin(phi) * e2[c] + std::cos(phi) * e3[c]);
        b[c] = e1[c] + t;
        v[c] = t;
      }
      p = 0.1;
    });
  }
}

TEST_CASE("blast: the hot disc (2D) and sphere (3D) in a uniform field") {
  const Initial two = initial_state("blast", {"scene.n=40"});
  const double b = 1 / std::sqrt(2.0);
  int hot = 0;
  check_particles(two, [&](const Vec3& x, Vec3& v, Vec3& bb, double& p) {
    v = {0, 0, 0};
    bb = {b, b, 0};
    p = std::hypot(x[0], x[1]) < 0.1 ? 10.0 : 0.1;
    hot += p > 1;
  });
  CHECK(hot > 0);
  // Close packed: the builder fits the box to whole rows and layers, so the centre is
  // that of the box it made.
  const Initial three = initial_state("blast3d", {"scene.n=16"});
  const auto& box = three.scene.setup;
  Vec3 c{};
  for (int k = 0; k < 3; ++k) c[k] = 0.5 * (box.box_min[k] + box.box_max[k]);
  check_particles(three, [&](const Vec3& x, Vec3& v, Vec3& bb, double& p) {
    v = {0, 0, 0};
    bb = {10 / std::sqrt(2.0), 0, 10 / std::sqrt(2.0)};
    p = std::hypot(x[0] - c[0], x[1] - c[1], x[2] - c[2]) < 0.125 ? 100.0 : 1.0;
  });
}

TEST_CASE("B from the vector potential: the SPH div B is small and falls with resolution") {
  // The oblique wave's field varies along k, across the lattice axes: its SPH
  // h|div B|/|B| is the operator's truncation error, which must be small and fall by
  // well over 2 when n doubles (a field with a real divergence keeps an O(1) value).
  const double coarse = mean_divb_err(initial_state("cp_alfven", {"scene.n=32"}));
  const double fine = mean_divb_err(initial_state("cp_alfven", {"scene.n=64"}));
  MESSAGE("cp_alfven: mean h|div B|/|B| " << coarse << " (n = 32), " << fine << " (n = 64)");
  CHECK(coarse < 1e-5);
  CHECK(fine < coarse / 3);
  // Orszag-Tang's B_x depends on y only and B_y on x only: the lattice's mirror pairs
  // cancel in the SPH divergence, which is zero to round-off at any n.
  CHECK(mean_divb_err(initial_state("orszag_tang", {"scene.n=32"})) < 1e-14);
  // The rotor's and the blast's fields are uniform: zero to round-off as well.
  CHECK(mean_divb_err(initial_state("rotor", {"scene.n=32"})) < 1e-14);
  CHECK(mean_divb_err(initial_state("blast3d", {"scene.n=16"})) < 1e-14);
}

TEST_CASE("every new case file parses and builds, and a wrong scene is refused by name") {
  for (const char* name :
       {"orszag_tang", "orszag_tang_switches", "rotor", "current_loop", "cp_alfven", "cp_alfven3d",
        "blast", "blast3d"}) {
    CAPTURE(name);
    const CaseConfig c = load_case(case_path(name), {"scene.n=16"});
    CHECK(build_scene(c).layout.n > 0);
    // The resolved case reads back to the same text (below its first line, which names
    // the source).
    const auto body = [](const std::string& t) { return t.substr(t.find('\n')); };
    CHECK(body(parse_case(c.resolved_toml(), "resolved.toml").resolved_toml()) ==
          body(c.resolved_toml()));
  }
  CHECK_THROWS_WITH_AS(
      build_scene(load_case(case_path("orszag_tang"), {"scene.n=16", "physics.eos=isothermal"})),
      doctest::Contains("scene.ic = \"orszag_tang\" needs physics.eos = \"adiabatic\""), CaseError);
  CHECK_THROWS_WITH_AS(
      build_scene(
          load_case(case_path("rotor"), {"scene.n=16", "scene.dim=3", "scene.box_min=[0.0,0.0,0.0]",
                                         "scene.box_max=[1.0,1.0,1.0]"})),
      doctest::Contains("scene.ic = \"rotor\" with scene.dim = 3: it is defined for dim 2"),
      CaseError);
  CHECK_THROWS_WITH_AS(
      load_case(case_path("rotor"), {"scene.rotor.r1=0.05"}),
      doctest::Contains("scene.rotor.r1 = 0.05: must be greater than scene.rotor.r0 = 0.1"),
      CaseError);
}

namespace {

// The travelling circularly polarised Alfvén wave of cases/cp_alfven.toml (M6 kernel,
// h = 1.0 dx, variable h, xi = 1/2, no dissipation) after one period t = lambda/v_A = 1,
// in 1D (box [0, 1]: n particles per wavelength) or as the case sets it (2D at atan 2,
// box sqrt5 x sqrt5/2: n/sqrt5 particles per wavelength along k).
struct WaveError {
  double l1 = 0;       // mean |B_perp - B_perp exact| / amplitude
  double rms_amp = 0;  // rms |B_perp| / amplitude (1 without damping)
};

WaveError cp_alfven_error(int dim, int n) {
  static std::map<std::pair<int, int>, WaveError> done;  // each run once per test binary
  if (auto it = done.find({dim, n}); it != done.end()) return it->second;
  std::vector<std::string> overrides{"scene.n=" + std::to_string(n)};
  if (dim == 1)
    overrides.insert(overrides.end(),
                     {"scene.dim=1", "scene.box_min=[0.0]", "scene.box_max=[1.0]"});
  const CaseConfig config = load_case(case_path("cp_alfven"), overrides);
  REQUIRE(!config.physics.fixed_h);
  REQUIRE(config.physics.kernel == KernelKind::quintic);
  REQUIRE(config.physics.hfact == 1.0);
  REQUIRE(!config.physics.viscosity);
  REQUIRE(!config.physics.resistivity);
  Scene scene = build_scene(config);
  auto rhs = make_rhs(scene.setup);
  std::vector<double> y = scene.y0, f(y.size());
  double t = 0;
  auto integrator = make_integrator(config.integrator, *rhs, 0.0, y);
  integrator->advance_to(config.scene.t_end, y, t);
  REQUIRE(t == doctest::Approx(1.0));
  REQUIRE(rhs->evaluate(t, y.data(), f.data()) == 0);
  // e1 = k/|k|, e2 = z x e1 (y in 1D), e3 = e1 x e2; the wave moves at -v_A along e1.
  Vec3 k{};
  for (int j = 0; j < dim; ++j) k[j] = 2 * kPi / config.scene.length(j);
  const double kmag = std::hypot(k[0], k[1], k[2]);
  const Vec3 e1{k[0] / kmag, k[1] / kmag, k[2] / kmag};
  const Vec3 e2 =
      dim == 1 ? Vec3{0, 1, 0}
               : Vec3{-e1[1] / std::hypot(e1[0], e1[1]), e1[0] / std::hypot(e1[0], e1[1]), 0};
  const Vec3 e3{e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                e1[0] * e2[1] - e1[1] * e2[0]};
  const double amp = 0.1, va = 1.0;
  const std::size_t np = scene.layout.n;
  WaveError e;
  for (std::size_t a = 0; a < np; ++a) {
    double x1 = 0;
    for (int j = 0; j < dim; ++j) x1 += e1[j] * (y[a * dim + j] - config.scene.box_min[j]);
    const double phi = kmag * (x1 + va * t);
    const Vec3 b = magnetic_field(scene.layout, scene.setup.physics, y, rhs->fields().rho, a);
    const auto dot = [&](const Vec3& u) { return b[0] * u[0] + b[1] * u[1] + b[2] * u[2]; };
    const double b2 = dot(e2), b3 = dot(e3);
    e.l1 += std::hypot(b2 - amp * std::sin(phi), b3 - amp * std::cos(phi));
    e.rms_amp += b2 * b2 + b3 * b3;
  }
  e.l1 /= amp * static_cast<double>(np);
  e.rms_amp = std::sqrt(e.rms_amp / static_cast<double>(np)) / amp;
  MESSAGE("cp_alfven dim " << dim << ", n = " << n << ": L1(B_perp)/amplitude " << e.l1
                           << ", rms |B_perp|/amplitude " << e.rms_amp);
  done[{dim, n}] = e;
  return e;
}

}  // namespace

TEST_CASE("cp_alfven: L1(B_perp) after one period falls at order >= 1.8 from 32 to 64") {
  // The order: second order in space (the M6 kernel's truncation error); the wave
  // keeps its amplitude (an exact solution, no dissipation, an energy-conserving scheme:
  // the error is a phase lag), to 0.5 %.
  for (int dim : {1, 2}) {
    CAPTURE(dim);
    const WaveError coarse = cp_alfven_error(dim, 32), fine = cp_alfven_error(dim, 64);
    CHECK(std::log2(coarse.l1 / fine.l1) >= 1.8);
    CHECK(std::abs(fine.rms_amp - 1.0) < 5e-3);
  }
}

namespace {

// The L1 of cp_alfven_error predicted by the linear theory (★) (docs/method.md §4) of the
// same operator on the case's lattice: each transverse polarisation travels at its own
// lattice phase speed, so after one period B_perp lags by δ2 (along e2) and δ3 (along e3)
// and the error is the mean over the phase φ of |(sin(φ − δ2) − sin φ, cos(φ − δ3) − cos φ)|.
double cp_alfven_theory_error(const CaseConfig& config, int dim, int n) {
  DispersionSetup setup;
  setup.dim = dim;
  setup.dx = config.scene.length(0) / n;
  setup.physics = config.physics;
  setup.beta = 0.2;  // any finite β: the transverse waves' speeds along B0 do not depend on it
  Eigen::Vector3d k = Eigen::Vector3d::Zero();
  for (int j = 0; j < dim; ++j) k[j] = 2 * kPi / config.scene.length(j);
  setup.b_direction = k.normalized();
  const Medium md = medium_for(setup);
  const DispersionPoint point = lattice_dispersion(setup, k);
  const double va = md.b0.norm() / std::sqrt(md.rho0);
  // e3 = z is the branch labelled alfven; e2 (in the plane, across k) the more transverse
  // of the other two (in 1D they are degenerate).
  const auto transverse = [&](WaveBranch b) {
    return 1 - std::norm(point[b].polarisation.dot(k.normalized().cast<std::complex<double>>()));
  };
  const WaveBranch in_plane =
      transverse(WaveBranch::fast) >= transverse(WaveBranch::slow) ? WaveBranch::fast : WaveBranch::slow;
  const double lag3 = 2 * kPi * (1 - point.phase_velocity(WaveBranch::alfven) / va);
  const double lag2 = 2 * kPi * (1 - point.phase_velocity(in_plane) / va);
  const int samples = 3600;
  double sum = 0;
  for (int i = 0; i < samples; ++i) {
    const double phi = 2 * kPi * i / samples;
    sum += std::hypot(std::sin(phi - lag2) - std::sin(phi), std::cos(phi - lag3) - std::cos(phi));
  }
  return sum / samples;
}

}  // namespace

TEST_CASE("cp_alfven: the error after one period is the linear theory's phase lag") {
  // In 1D the wave moves the particles across the chain only, so the density stays uniform
  // and the wave is the lattice's linear Alfvén wave along B0 at finite amplitude (an exact
  // nonlinear solution): (★) gives ω = |B0·g(k)|/√ρ0 for both polarisations, slower than
  // v_A by |g|/k, whatever β and ξ. The tolerance, 1e-6 of the error, leaves room for the
  // integrator's error (the case's rtol); a change of the operator by one part in 10⁶ of its
  // dispersion error (a kernel's second moment, Ω, a lattice sum) fails it.
  const CaseConfig line = load_case(
      case_path("cp_alfven"), {"scene.dim=1", "scene.box_min=[0.0]", "scene.box_max=[1.0]"});
  // In 2D the in-plane polarisation displaces the particles within the lattice (by
  // A/(2π v_A) = 0.016 wavelengths: 0.46 spacings at n = 64), which the linear theory
  // omits; it must still account for most of the error, and the run may not beat it.
  const CaseConfig plane = load_case(case_path("cp_alfven"), {});
  for (int n : {32, 64}) {
    CAPTURE(n);
    const double measured1 = cp_alfven_error(1, n).l1, theory1 = cp_alfven_theory_error(line, 1, n);
    const double measured2 = cp_alfven_error(2, n).l1, theory2 = cp_alfven_theory_error(plane, 2, n);
    MESSAGE("n = " << n << ": L1 1D " << measured1 << ", theory " << theory1 << " (relative difference "
                   << std::abs(measured1 / theory1 - 1) << "); 2D " << measured2 << ", theory "
                   << theory2 << " (measured / theory " << measured2 / theory2 << ")");
    CHECK(measured1 == doctest::Approx(theory1).epsilon(1e-6));
    CHECK(measured2 >= theory2);
    CHECK(measured2 <= 1.1 * theory2);
  }
}
