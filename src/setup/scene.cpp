// Building the particles and initial state of a case (scene.hpp).
#include "spmode/setup/scene.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "spmode/run/diagnostics.hpp"
#include "spmode/kernels/kernels.hpp"
#include "sph/summation_density.hpp"

namespace spmode {

namespace {

using Vec3 = std::array<double, 3>;

double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Positions of a lattice filling the box, particle-major with `dim` components.
// Cubic: counts[d] cells of the case's spacing. Close packed (3D): hexagonal close packing
// with rows dy = dx sqrt(3)/2 and layers dz = dx sqrt(6)/3; the box is stretched in y and z
// to the nearest even number of rows and layers so the packing is periodic.
std::vector<double> lattice_positions(SceneConfig& scene) {
  const int dim = scene.dim;
  std::vector<double> x;
  if (scene.lattice == Lattice::close_packed) {
    const double dx = scene.dx;
    const double dy = dx * std::sqrt(3.0) / 2.0, dz = dx * std::sqrt(6.0) / 3.0;
    auto even_count = [](double len, double d) {
      return std::max(2, 2 * static_cast<int>(std::lround(len / d / 2.0)));
    };
    scene.counts = {scene.n, even_count(scene.length(1), dy), even_count(scene.length(2), dz)};
    scene.box_max[1] = scene.box_min[1] + scene.counts[1] * dy;
    scene.box_max[2] = scene.box_min[2] + scene.counts[2] * dz;
    for (int k = 0; k < scene.counts[2]; ++k)
      for (int j = 0; j < scene.counts[1]; ++j)
        for (int i = 0; i < scene.counts[0]; ++i) {
          x.push_back(scene.box_min[0] + dx * (i + 0.25 + 0.5 * (j % 2) + 0.5 * (k % 2)));
          x.push_back(scene.box_min[1] + dy * (j + 0.25 + (k % 2) / 3.0));
          x.push_back(scene.box_min[2] + dz * (k + 0.5));
        }
    return x;
  }
  std::array<double, 3> spacing{};
  for (int d = 0; d < 3; ++d) spacing[d] = scene.length(d) / scene.counts[d];
  for (int k = 0; k < scene.counts[2]; ++k)
    for (int j = 0; j < scene.counts[1]; ++j)
      for (int i = 0; i < scene.counts[0]; ++i) {
        const int idx[3] = {i, j, k};
        for (int d = 0; d < dim; ++d) x.push_back(scene.box_min[d] + spacing[d] * (idx[d] + 0.5));
      }
  return x;
}

// 1D two-state tube along x with equal masses: n particles on the left of x0, the right
// spacing set by rho_L dx_L = rho_R dx_R. Other dimensions get the left spacing.
std::vector<double> shock_tube_positions(SceneConfig& scene, double& mass) {
  const auto& st = scene.shock_tube;
  const double dx_left = (st.x0 - scene.box_min[0]) / scene.n;
  const double dx_right = dx_left * st.left.rho / st.right.rho;
  std::vector<double> xs;
  for (double x = scene.box_min[0] + 0.5 * dx_left; x < st.x0; x += dx_left) xs.push_back(x);
  for (double x = st.x0 + 0.5 * dx_right; x < scene.box_max[0]; x += dx_right) xs.push_back(x);
  std::array<int, 3> counts{static_cast<int>(xs.size()), 1, 1};
  for (int d = 1; d < scene.dim; ++d)
    counts[d] = std::max(1, static_cast<int>(std::lround(scene.length(d) / dx_left)));
  scene.counts = counts;
  scene.dx = dx_left;
  double cross = 1.0;
  for (int d = 1; d < scene.dim; ++d) cross *= scene.length(d) / counts[d];
  mass = st.left.rho * dx_left * cross;
  std::vector<double> x;
  for (int k = 0; k < counts[2]; ++k)
    for (int j = 0; j < counts[1]; ++j)
      for (double xi : xs) {
        x.push_back(xi);
        if (scene.dim > 1) x.push_back(scene.box_min[1] + scene.length(1) / counts[1] * (j + 0.5));
        if (scene.dim > 2) x.push_back(scene.box_min[2] + scene.length(2) / counts[2] * (k + 0.5));
      }
  return x;
}

// Summation density of the particles at positions x: the SPH core's density pass
// (sph/summation_density.hpp), no right-hand side.
std::vector<double> summation_density(const SchemeSetup& setup, const std::vector<double>& x) {
  try {
    return sph::summation_density(setup, x);
  } catch (const std::runtime_error& e) {  // (a bad setup throws std::invalid_argument)
    throw CaseError(std::string("building the scene: the density pass failed: ") + e.what());
  }
}

}  // namespace

WaveEigenmode continuum_eigenmode(WaveMode mode, const Vec3& k, const Vec3& b0, double cs,
                                  double rho0) {
  // omega^2 D = cs^2 k k^T D + (1/rho0)[B0^2 k k^T - (B0.k)(k B0^T + B0 k^T) + (B0.k)^2 I] D
  Eigen::Vector3d kv(k[0], k[1], k[2]), bv(b0[0], b0[1], b0[2]);
  const double kb = kv.dot(bv);
  Eigen::Matrix3d A = cs * cs * kv * kv.transpose() +
                      (bv.squaredNorm() * kv * kv.transpose() -
                       kb * (kv * bv.transpose() + bv * kv.transpose()) +
                       kb * kb * Eigen::Matrix3d::Identity()) / rho0;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(A);
  // The Alfven mode is polarised along k x B0 (or any direction normal to k if k || B0,
  // where the z axis is taken); slow and fast are the other two, in order of omega^2.
  Eigen::Vector3d perp = kv.cross(bv);
  if (perp.norm() < 1e-12 * kv.norm() * std::max(bv.norm(), 1e-300)) {
    perp = kv.cross(Eigen::Vector3d::UnitZ());
    if (perp.norm() < 1e-12 * kv.norm()) perp = kv.cross(Eigen::Vector3d::UnitY());
    perp = kv.cross(perp);  // a direction normal to k
  }
  perp.normalize();
  int alfven = 0;
  for (int i = 1; i < 3; ++i)
    if (std::abs(es.eigenvectors().col(i).dot(perp)) >
        std::abs(es.eigenvectors().col(alfven).dot(perp)))
      alfven = i;
  std::vector<int> others;
  for (int i = 0; i < 3; ++i)
    if (i != alfven) others.push_back(i);  // eigenvalues come sorted ascending
  const int pick = mode == WaveMode::alfven ? alfven : mode == WaveMode::slow ? others[0] : others[1];
  Eigen::Vector3d d = es.eigenvectors().col(pick);
  if (mode == WaveMode::alfven) d = perp;  // degenerate pairs: keep the pure polarisation
  if (d.dot(kv) < 0 || (std::abs(d.dot(kv)) < 1e-12 && d.sum() < 0)) d = -d;
  WaveEigenmode m;
  m.displacement = {d[0], d[1], d[2]};
  m.phase_speed = std::sqrt(std::max(0.0, es.eigenvalues()[pick])) / kv.norm();
  return m;
}

Scene build_scene(const CaseConfig& config) {
  SceneConfig scene = config.scene;
  const int dim = scene.dim;
  const PhysicsOptions& physics = config.physics;
  Scene out;
  out.p0 = config.background_pressure();
  out.b0 = config.background_field();

  SchemeSetup& setup = out.setup;
  setup.dim = dim;
  setup.physics = physics;
  setup.skin_fraction = config.physics_extra.skin_fraction;

  std::vector<double> x;
  double mass = 0;
  const bool tube = scene.ic == InitialCondition::shock_tube;
  if (tube) {
    if (scene.shock_tube.x0 <= scene.box_min[0] || scene.shock_tube.x0 >= scene.box_max[0])
      throw CaseError("scene.shock_tube.x0 = " + std::to_string(scene.shock_tube.x0) +
                      ": must lie inside the box along x");
    x = shock_tube_positions(scene, mass);
  } else {
    x = lattice_positions(scene);
  }
  const std::size_t n = x.size() / dim;
  double volume = 1;
  for (int d = 0; d < dim; ++d) volume *= scene.length(d);
  if (!tube) mass = scene.rho0 * volume / static_cast<double>(n);
  out.dx = tube ? scene.dx : std::pow(volume / static_cast<double>(n), 1.0 / dim);
  out.h0 = physics.hfact * out.dx;
  for (int d = 0; d < 3; ++d) {
    setup.box_min[d] = scene.box_min[d];
    setup.box_max[d] = scene.box_max[d];
    setup.periodic[d] = scene.periodic[d];
  }
  setup.masses.assign(n, mass);
  setup.h0.assign(n, out.h0);
  if (tube) {  // h from the local spacing: hfact (m / rho_side)^(1/d)
    for (std::size_t a = 0; a < n; ++a) {
      const double rho = x[a * dim] < scene.shock_tube.x0 ? scene.shock_tube.left.rho
                                                           : scene.shock_tube.right.rho;
      setup.h0[a] = physics.hfact * std::pow(mass / rho, 1.0 / dim);
    }
  }

  // A periodic dimension must hold the kernel support with room to spare (the schemes
  // refuse it otherwise); say which keys to change rather than what the scheme checks.
  const double h_max = *std::max_element(setup.h0.begin(), setup.h0.end());
  const double support = kernel_support(physics.kernel) * h_max;
  for (int d = 0; d < dim; ++d)
    if (scene.periodic[d] && !(scene.length(d) > 2.2 * support))
      throw CaseError("scene.n = " + std::to_string(scene.n) + " with physics.hfact = " +
                      std::to_string(physics.hfact) + " gives h0 up to " + std::to_string(h_max) +
                      ", whose kernel support " + std::to_string(support) +
                      " does not fit the periodic box length " + std::to_string(scene.length(d)) +
                      " in dimension " + std::to_string(d) +
                      " (it must stay below length / 2.2: the support and its neighbour skin on"
                      " both sides); use more particles (scene.n) or a smaller physics.hfact");

  // Uniform periodic lattice: scale masses so the summation density is exactly rho0.
  if (!tube) {
    const auto rho = summation_density(setup, x);
    std::size_t centre = 0;  // the particle nearest the box centre (open boxes have edges)
    double best = 1e300;
    for (std::size_t a = 0; a < n; ++a) {
      double r2 = 0;
      for (int d = 0; d < dim; ++d) {
        const double c = 0.5 * (scene.box_min[d] + scene.box_max[d]);
        r2 += (x[a * dim + d] - c) * (x[a * dim + d] - c);
      }
      if (r2 < best) best = r2, centre = a;
    }
    const double scale = scene.rho0 / rho[centre];
    for (auto& m : setup.masses) m *= scale;
  }

  out.layout = layout_for(setup);
  const StateLayout& layout = out.layout;
  std::vector<double> v(3 * n, 0.0), bfield(3 * n, 0.0);
  for (std::size_t a = 0; a < n; ++a)
    for (int c = 0; c < 3; ++c) bfield[3 * a + c] = out.b0[c];

  // Perturbations of the named initial condition (displacements, velocities, fields).
  const double cs = physics.cs;
  if (scene.ic == InitialCondition::pulse) {
    const double w = scene.pulse.width * out.h0;
    for (std::size_t a = 0; a < n; ++a) {
      const double xa = x[a * dim];
      v[3 * a] = scene.pulse.amplitude * std::exp(-(xa / w) * (xa / w));
    }
  } else if (scene.ic == InitialCondition::wave) {
    const auto& wc = scene.wave;
    const Vec3 k{2 * std::numbers::pi * wc.kx_index / scene.length(0),
                 dim > 1 ? 2 * std::numbers::pi * wc.ky_index / scene.length(1) : 0.0,
                 dim > 2 ? 2 * std::numbers::pi * wc.kz_index / scene.length(2) : 0.0};
    const double kmag = std::sqrt(dot(k, k));
    const auto mode = continuum_eigenmode(wc.mode, k, out.b0, cs, scene.rho0);
    const Vec3& D = mode.displacement;
    // A mode of zero frequency (an Alfven or slow wave with B0 = 0 or B0 normal to k) is
    // no wave: it would be a frozen displacement, not what the case asks for.
    if (!(mode.phase_speed > 1e-12 * (cs + std::sqrt(dot(out.b0, out.b0) / scene.rho0)))) {
      const char* name =
          wc.mode == WaveMode::alfven ? "alfven" : wc.mode == WaveMode::slow ? "slow" : "fast";
      throw CaseError(std::string("scene.wave.mode = \"") + name +
                      "\" has zero frequency for this k and B0 (B0 is zero or normal to k); "
                      "give B0 a component along k or choose another mode");
    }
    const double omega = mode.phase_speed * kmag;
    // Displacement xi = eps D sin(k.x - omega t), eps = amplitude / |k| (so |drho|/rho0 =
    // amplitude for a longitudinal mode); v = d xi/dt = -eps omega D cos(k.x); the field
    // follows from flux freezing: dB = (B0.grad) xi - B0 (div xi). Standing: v = 0.
    const double eps = wc.amplitude / kmag;
    const double kb = dot(k, out.b0), kd = dot(k, D);
    for (std::size_t a = 0; a < n; ++a) {
      Vec3 r{};
      for (int d = 0; d < dim; ++d) r[d] = x[a * dim + d];
      const double phase = dot(k, r);
      for (int d = 0; d < dim; ++d) x[a * dim + d] += eps * D[d] * std::sin(phase);
      for (int c = 0; c < 3; ++c) {
        if (!wc.standing) v[3 * a + c] = -eps * omega * D[c] * std::cos(phase);
        bfield[3 * a + c] += eps * std::cos(phase) * (kb * D[c] - out.b0[c] * kd);
      }
    }
  } else if (tube) {
    const auto& st = scene.shock_tube;
    const double to_code = config.field_to_code();
    for (std::size_t a = 0; a < n; ++a) {
      const ShockState& s = x[a * dim] < st.x0 ? st.left : st.right;
      for (int c = 0; c < 3; ++c) {
        v[3 * a + c] = s.v[c];
        bfield[3 * a + c] = s.B[c] * to_code;
      }
    }
  }
  if (scene.noise.amplitude > 0) {
    std::mt19937_64 rng(scene.noise.seed);
    std::uniform_real_distribution<double> uni(-scene.noise.amplitude, scene.noise.amplitude);
    for (std::size_t a = 0; a < n; ++a)
      for (int d = 0; d < dim; ++d) v[3 * a + d] += uni(rng);
  }

  // The evolved magnetic variable needs the summation density of the final positions.
  const auto rho = summation_density(setup, x);
  out.y0.assign(layout.size(), 0.0);
  std::copy(x.begin(), x.end(), out.y0.begin());
  std::copy(v.begin(), v.end(), out.y0.begin() + static_cast<long>(layout.offset(Block::velocity)));
  double* bvar = out.y0.data() + layout.offset(Block::magnetic);
  for (std::size_t a = 0; a < n; ++a)
    for (int c = 0; c < 3; ++c)
      bvar[3 * a + c] = physics.induction == Induction::b_over_rho ? bfield[3 * a + c] / rho[a]
                                                                   : bfield[3 * a + c];
  if (layout.has_energy) {
    double* u = out.y0.data() + layout.offset(Block::energy);
    const double gm1 = physics.gamma - 1.0;
    for (std::size_t a = 0; a < n; ++a) {
      if (tube) {
        const auto& st = scene.shock_tube;
        const ShockState& s = x[a * dim] < st.x0 ? st.left : st.right;
        u[a] = s.p / (gm1 * s.rho);
      } else {  // isentropic about the background: P = P0 (rho/rho0)^gamma
        u[a] = out.p0 / (gm1 * scene.rho0) * std::pow(rho[a] / scene.rho0, gm1);
      }
    }
  }
  return out;
}

}  // namespace spmode
