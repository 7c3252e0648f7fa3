// ic = "wave": a linear MHD eigenmode of the background on the lattice
// (initial_condition.hpp), and the continuum eigenmode it is made of (scene.hpp).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "setup/initial_condition.hpp"

namespace spmode {

namespace {

using Vec3 = std::array<double, 3>;

const NameTable<WaveMode> kWaveModes{
    {"slow", WaveMode::slow}, {"alfven", WaveMode::alfven}, {"fast", WaveMode::fast}};

double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

#define SPMODE_WAVE(member)      \
  +[](CaseConfig & c) -> auto& { \
    return c.scene.wave.member;  \
  }

// kx_index, ky_index, kz_index: at most half the particles along their axis, 0 beyond dim;
// after kz_index, at least one of them positive.
schema::Key index_key(int axis) {
  static const std::array<const char*, 3> kNames{"kx_index", "ky_index", "kz_index"};
  static const std::array<const char*, 3> kMeanings{"whole wavelengths in the box along x",
                                                    "along y", "along z"};
  static const std::array<const char*, 3> kAllowed{
      "[0, counts_x/2]", "[0, counts_y/2]; 0 if dim < 2", "[0, counts_z/2]; 0 if dim < 3"};
  schema::Key k;
  const auto d = static_cast<std::size_t>(axis);
  k.name = kNames[d];
  k.doc = {.meaning = kMeanings[d],
           .allowed = kAllowed[d],
           .fallback = axis == 0 ? "1" : "0",
           .type = "integer",
           .used_by = "ic = wave"};
  k.read = [d](Section& s, CaseConfig& c) {
    WaveConfig& w = c.scene.wave;
    const auto dim = static_cast<std::size_t>(c.scene.dim);
    const std::int64_t hi = d < dim ? c.scene.counts[d] / 2 : 0;
    std::string allowed = Section::integer_range(0, hi) +
                          (d < dim ? " (at most half the particles along that axis)"
                                   : " (no axis " + std::to_string(d) +
                                         " for dim = " + std::to_string(c.scene.dim) + ")");
    std::array<int*, 3> targets{&w.kx_index, &w.ky_index, &w.kz_index};
    if (auto v = s.opt_integer(kNames[d], 0, hi, allowed)) *targets[d] = static_cast<int>(*v);
    if (d == 2 && w.kx_index == 0 && w.ky_index == 0 && w.kz_index == 0)
      s.fail(s.has("kx_index") ? "kx_index" : (s.has("ky_index") ? "ky_index" : "kz_index"),
             "at least one of kx_index, ky_index, kz_index must be positive");
  };
  k.value = [d](const CaseConfig& c) {
    const WaveConfig& w = c.scene.wave;
    return std::to_string(d == 0 ? w.kx_index : d == 1 ? w.ky_index : w.kz_index);
  };
  return k;
}

schema::Table table() {
  using schema::KeyDoc;
  return {
      "scene.wave",
      "(ic = \"wave\": linear MHD eigenmode)",
      {schema::choice("mode", kWaveModes, SPMODE_WAVE(mode),
                      {.meaning = "wave family", .used_by = "ic = wave"}),
       index_key(0), index_key(1), index_key(2),
       schema::number("amplitude", {0.0, 1.0, true, false}, SPMODE_WAVE(amplitude),
                      {.meaning = "relative amplitude δv/v_phase (= δρ/ρ0 for a compressive mode)",
                       .used_by = "ic = wave"}),
       schema::boolean(
           "standing", SPMODE_WAVE(standing),
           {.meaning = "standing wave (±k) instead of travelling", .used_by = "ic = wave"})},
      nullptr};
}

#undef SPMODE_WAVE

// Displacement xi = eps D sin(k.x - omega t), eps = amplitude / |k| (so |drho|/rho0 =
// amplitude for a longitudinal mode); v = d xi/dt = -eps omega D cos(k.x); the field
// follows from flux freezing: dB = (B0.grad) xi - B0 (div xi). Standing: v = 0.
void perturb(SceneDraft& d) {
  const SceneConfig& scene = d.scene;
  const int dim = d.dim;
  const Vec3& b0 = d.out.b0;
  const double cs = d.config.physics.cs;
  const auto& wc = scene.wave;
  const Vec3 k{2 * std::numbers::pi * wc.kx_index / scene.length(0),
               dim > 1 ? 2 * std::numbers::pi * wc.ky_index / scene.length(1) : 0.0,
               dim > 2 ? 2 * std::numbers::pi * wc.kz_index / scene.length(2) : 0.0};
  const double kmag = std::sqrt(dot(k, k));
  const auto mode = continuum_eigenmode(wc.mode, k, b0, cs, scene.rho0);
  const Vec3& D = mode.displacement;
  // A mode of zero frequency (an Alfven or slow wave with B0 = 0 or B0 normal to k) is
  // no wave: it would be a frozen displacement, not what the case asks for.
  if (!(mode.phase_speed > 1e-12 * (cs + std::sqrt(dot(b0, b0) / scene.rho0))))
    throw CaseError(std::string("scene.wave.mode = \"") + std::string(to_string(wc.mode)) +
                    "\" has zero frequency for this k and B0 (B0 is zero or normal to k); "
                    "give B0 a component along k or choose another mode");
  const double omega = mode.phase_speed * kmag;
  const double eps = wc.amplitude / kmag;
  const double kb = dot(k, b0), kd = dot(k, D);
  for (std::size_t a = 0; a < d.count(); ++a) {
    Vec3 r{};
    for (int j = 0; j < dim; ++j) r[j] = d.x[a * dim + j];
    const double phase = dot(k, r);
    for (int j = 0; j < dim; ++j) d.x[a * dim + j] += eps * D[j] * std::sin(phase);
    for (int c = 0; c < 3; ++c) {
      if (!wc.standing) d.v[3 * a + c] = -eps * omega * D[c] * std::cos(phase);
      d.b[3 * a + c] += eps * std::cos(phase) * (kb * D[c] - b0[c] * kd);
    }
  }
}

void scales(const CaseConfig& c, double cf, double& v_pert, double&) {
  v_pert = c.scene.wave.amplitude * cf;
}

}  // namespace

WaveEigenmode continuum_eigenmode(WaveMode mode, const Vec3& k, const Vec3& b0, double cs,
                                  double rho0) {
  // omega^2 D = cs^2 k k^T D + (1/rho0)[B0^2 k k^T - (B0.k)(k B0^T + B0 k^T) + (B0.k)^2 I] D
  Eigen::Vector3d kv(k[0], k[1], k[2]), bv(b0[0], b0[1], b0[2]);
  const double kb = kv.dot(bv);
  Eigen::Matrix3d A =
      cs * cs * kv * kv.transpose() +
      (bv.squaredNorm() * kv * kv.transpose() - kb * (kv * bv.transpose() + bv * kv.transpose()) +
       kb * kb * Eigen::Matrix3d::Identity()) /
          rho0;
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
  const int pick = mode == WaveMode::alfven ? alfven
                   : mode == WaveMode::slow ? others[0]
                                            : others[1];
  Eigen::Vector3d d = es.eigenvectors().col(pick);
  if (mode == WaveMode::alfven) d = perp;  // degenerate pairs: keep the pure polarisation
  if (d.dot(kv) < 0 || (std::abs(d.dot(kv)) < 1e-12 && d.sum() < 0)) d = -d;
  WaveEigenmode m;
  m.displacement = {d[0], d[1], d[2]};
  m.phase_speed = std::sqrt(std::max(0.0, es.eigenvalues()[pick])) / kv.norm();
  return m;
}

const InitialConditionType& ic_wave() {
  static const InitialConditionType type{
      .name = "wave", .table = table(), .perturb = perturb, .scales = scales};
  return type;
}

std::string_view to_string(WaveMode v) { return name_of(kWaveModes, v); }

}  // namespace spmode
