// The single runs behind the studies (study_runs.hpp, docs/results.md).
#include "studies/study_runs.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "spmode/run/diagnostics.hpp"
#include "spmode/kernels/kernels.hpp"
#include "spmode/core/scheme.hpp"

namespace spmode {

namespace {

constexpr double kPi = std::numbers::pi;

std::string number(double x) {
  std::ostringstream s;
  s.precision(17);
  s << x;
  std::string out = s.str();
  if (out.find_first_of(".eEn") == std::string::npos) out += ".0";  // a TOML float
  return out;
}

std::string output_off() { return "[output]\ncount = 1\nsnapshots = false\ntimeseries = false\n"; }

std::vector<std::string> joined(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// Angular frequency guess from the data alone: sign changes of A over the record.
double zero_crossing_omega(const std::vector<double>& t, const std::vector<double>& a) {
  int changes = 0;
  for (std::size_t i = 1; i < a.size(); ++i)
    if ((a[i - 1] < 0) != (a[i] < 0)) ++changes;
  const double span = t.back() - t.front();
  return changes > 0 ? kPi * changes / span : 2 * kPi / span;
}

}  // namespace

// ---------------------------------------------------------------------------------------

std::vector<double> uniform_times(double t_end, int intervals) {
  std::vector<double> t(static_cast<std::size_t>(intervals) + 1);
  for (int i = 0; i <= intervals; ++i) t[i] = t_end * i / intervals;
  t.back() = t_end;
  return t;
}

CaseConfig study_case(const std::string& toml_text, const std::vector<std::string>& overrides) {
  return parse_case(toml_text, "study.toml", overrides);
}

DriveResult drive_scene(const Scene& scene, const IntegratorOptions& options,
                        const std::vector<double>& times, const SampleObserver& observer) {
  DriveResult r;
  auto rhs = make_rhs(scene.setup);
  r.y = scene.y0;
  r.t = times.front();
  auto integrator = make_integrator(options, *rhs, r.t, r.y);
  r.integrator = integrator->name();
  if (observer && !observer(r.t, r.y)) {
    r.stopped = true;
    return r;
  }
  for (std::size_t i = 1; i < times.size(); ++i) {
    try {
      integrator->advance_to(times[i], r.y, r.t);
    } catch (const IntegrationError& e) {
      r.failed = true;
      r.failure = e.what();
      r.t = e.t;
      break;
    } catch (const std::exception& e) {
      r.failed = true;
      r.failure = e.what();
      break;
    }
    if (observer && !observer(r.t, r.y)) {
      r.stopped = true;
      break;
    }
  }
  r.stats = integrator->stats();
  return r;
}

// ---------------------------------------------------------------------------------------
// 1. Slow waves

std::string slow_wave_toml(const SlowWaveSpec& spec, double t_end) {
  std::ostringstream s;
  s << "[scene]\ndim = 1\nbox_min = [0.0]\nbox_max = [1.0]\nn = " << spec.n
    << "\nt_end = " << number(t_end) << "\nic = \"wave\"\n"
    << "[scene.wave]\nmode = \"slow\"\nkx_index = " << spec.mode
    << "\namplitude = " << number(spec.amplitude) << "\nstanding = true\n"
    << "[physics]\nscheme = \"" << spec.scheme << "\"\ngspm_order = " << spec.gspm_order
    << "\nkernel = \"" << kernel_name(spec.kernel) << "\"\nhfact = " << number(spec.hfact)
    << "\nxi = " << number(spec.xi) << "\nbeta = " << number(spec.beta) << "\ncs = 1.0\n"
    << "[integrator]\nmethod = \"erk\"\ntable = \"dormand_prince\"\nrtol = 1e-9\n" << output_off();
  return s.str();
}

SlowWaveResult measure_slow_wave(const SlowWaveSpec& spec) {
  SlowWaveResult r;
  const double dx = 1.0 / spec.n, k = 2 * kPi * spec.mode;
  r.k_dx = k * dx;
  const bool gspm = spec.scheme == "gspm";
  if (gspm) {
    PhysicsOptions physics;
    physics.scheme = Scheme::gspm;
    physics.kernel = spec.kernel;
    physics.hfact = spec.hfact;
    physics.xi = spec.xi;
    physics.gspm_order = spec.gspm_order;
    r.omega_theory = longitudinal_linearised_omegas(physics, spec.beta, spec.n / 2)[spec.mode - 1] / dx;
  } else {
    r.omega_theory = longitudinal_lattice_omega(spec.kernel, spec.hfact, spec.beta, spec.xi, r.k_dx) / dx;
  }
  r.omega_sound = k;
  const double omega_for_length = r.omega_theory.real() > 0 ? r.omega_theory.real() : r.omega_sound;
  const double t_end = spec.periods * 2 * kPi / omega_for_length;
  const CaseConfig config = study_case(slow_wave_toml(spec, t_end), spec.overrides);
  const Scene scene = build_scene(config);
  const std::size_t n = scene.layout.n;
  std::vector<double> basis(n), x0(n);
  for (std::size_t a = 0; a < n; ++a) {
    x0[a] = (a + 0.5) * dx;  // the lattice site of particle a (scene.cpp order)
    basis[a] = std::sin(k * x0[a]);
  }
  std::vector<double> ts, amp;
  const int intervals = std::max(8, static_cast<int>(std::lround(spec.periods * spec.samples_per_period)));
  r.run = drive_scene(scene, config.integrator, uniform_times(t_end, intervals),
                      [&](double t, const std::vector<double>& y) {
                        double sum = 0;
                        for (std::size_t a = 0; a < n; ++a) sum += (y[a] - x0[a]) * basis[a];
                        ts.push_back(t);
                        amp.push_back(2.0 * sum / static_cast<double>(n));
                        return true;
                      });
  if (ts.size() >= 8)
    r.fit = gspm ? fit_damped_oscillation(ts, amp, zero_crossing_omega(ts, amp))
                 : fit_oscillation(ts, amp, zero_crossing_omega(ts, amp));
  return r;
}

// ---------------------------------------------------------------------------------------
// 1b. Pulse

PulseResult measure_pulse_run(const PulseSpec& spec) {
  PulseResult r;
  std::ostringstream s;
  const bool three = spec.dim == 3;
  s << "[scene]\ndim = " << spec.dim << "\nbox_min = " << (three ? "[-2.0, -1.0, -1.0]" : "[-2.0]")
    << "\nbox_max = " << (three ? "[2.0, 1.0, 1.0]" : "[2.0]") << "\nn = " << spec.n
    << "\nt_end = " << number(spec.t_end) << "\nic = \"pulse\"\n"
    << "[scene.pulse]\namplitude = 0.01\nwidth = 3.0\n"
    << "[physics]\nkernel = \"" << kernel_name(spec.kernel) << "\"\nhfact = " << number(spec.hfact)
    << "\nxi = " << number(spec.xi) << "\nbeta = " << number(spec.beta) << "\ncs = 1.0\n"
    << "[integrator]\nmethod = \"erk\"\ntable = \"dormand_prince\"\nrtol = 1e-6\ncfl = 0.3\n"
    << output_off();
  if (spec.dim != 1 && spec.dim != 3) throw std::invalid_argument("PulseSpec.dim must be 1 or 3");
  const CaseConfig config = study_case(s.str(), spec.overrides);
  const Scene scene = build_scene(config);
  const std::size_t n = scene.layout.n;
  const int dim = spec.dim;
  r.particles = n;
  const double amplitude = 0.01, width = 3.0 * scene.h0;
  // The pulse is planar: in 3D, x and v_x are averaged over each lattice plane (particle
  // a sits in plane a % nx, scene.cpp order) and measured as a 1D profile.
  const std::size_t nx = static_cast<std::size_t>(config.scene.counts[0]);
  const double per_plane = static_cast<double>(n / nx);
  auto measure = [&](double t, const std::vector<double>& y, double& vmax) {
    std::vector<double> x(nx, 0.0), vx(nx, 0.0);
    vmax = 0;
    const double* v = y.data() + scene.layout.offset(Block::velocity);
    for (std::size_t a = 0; a < n; ++a) {
      const std::size_t i = a % nx;
      const double x0 = -2.0 + 4.0 * (i + 0.5) / nx;  // lattice plane: unwrap relative to it
      const double xa = y[a * dim];
      x[i] += x0 + (xa - x0) - 4.0 * std::round((xa - x0) / 4.0);
      vx[i] += v[3 * a];
      vmax = std::max(vmax, std::sqrt(v[3 * a] * v[3 * a] + v[3 * a + 1] * v[3 * a + 1] +
                                      v[3 * a + 2] * v[3 * a + 2]));
    }
    for (std::size_t i = 0; i < nx; ++i) {
      x[i] /= per_plane;
      vx[i] /= per_plane;
      x[i] -= 4.0 * std::floor((x[i] + 2.0) / 4.0);
    }
    return measure_pulse(x, vx, t, 1.0, amplitude, width, -2.0, 2.0);
  };
  r.run = drive_scene(scene, config.integrator, uniform_times(spec.t_end, spec.samples),
                      [&](double t, const std::vector<double>& y) {
                        double vmax = 0;
                        const PulseMeasurement m = measure(t, y, vmax);
                        r.t.push_back(t);
                        r.vmax.push_back(vmax);
                        r.l1.push_back(m.l1_error);
                        if (vmax > 2 * amplitude && !r.blew_up) r.blew_up = true, r.blowup_time = t;
                        return vmax < 10 * amplitude;  // far past linear: stop
                      });
  if (r.run.failed && !r.blew_up) r.blew_up = true, r.blowup_time = r.run.t;
  double vmax = 0;
  r.final = measure(r.run.t, r.run.y, vmax);
  return r;
}

// ---------------------------------------------------------------------------------------
// 2. Stability

StabilityResult measure_stability(const StabilitySpec& spec) {
  StabilityResult r;
  const double dx = 1.0 / spec.n;
  const bool gspm = spec.scheme == "gspm";
  std::vector<std::complex<double>> linearised;
  if (gspm) {
    PhysicsOptions physics;
    physics.scheme = Scheme::gspm;
    physics.kernel = spec.kernel;
    physics.hfact = spec.hfact;
    physics.xi = spec.xi;
    physics.gspm_order = 1;
    linearised = longitudinal_linearised_omegas(physics, spec.beta, spec.n / 2);
  }
  for (int m = 1; m <= spec.n / 2; ++m) {  // the k the periodic box allows
    const double kdx = 2 * kPi * m / spec.n;
    const double g = (gspm ? linearised[m - 1] : longitudinal_lattice_omega(spec.kernel, spec.hfact, spec.beta, spec.xi, kdx)).imag() / dx;
    if (g > r.growth_theory) r.growth_theory = g, r.k_dx_fastest = kdx;
  }
  r.t_end = spec.crossings * dx;
  double interval = dx / 4;
  if (r.growth_theory > 0) interval = std::min(interval, 0.25 / r.growth_theory);
  const int intervals = static_cast<int>(std::min(20000.0, std::ceil(r.t_end / interval)));
  std::ostringstream s;
  s << "[scene]\ndim = 1\nbox_min = [0.0]\nbox_max = [1.0]\nn = " << spec.n
    << "\nt_end = " << number(r.t_end) << "\nic = \"noise\"\n"
    << "[scene.noise]\namplitude = " << number(spec.noise) << "\nseed = 1\n"
    << "[physics]\nscheme = \"" << spec.scheme << "\"\ngspm_order = 1\nkernel = \"" << kernel_name(spec.kernel)
    << "\"\nhfact = " << number(spec.hfact)
    << "\nxi = " << number(spec.xi) << "\nbeta = " << number(spec.beta) << "\ncs = 1.0\n"
    << "[integrator]\nmethod = \"erk\"\ntable = \"dormand_prince\"\nrtol = 1e-7\n" << output_off();
  const CaseConfig config = study_case(s.str(), spec.overrides);
  const Scene scene = build_scene(config);
  const std::size_t n = scene.layout.n;
  r.run = drive_scene(scene, config.integrator, uniform_times(r.t_end, intervals),
                      [&](double t, const std::vector<double>& y) {
                        const double* v = y.data() + scene.layout.offset(Block::velocity);
                        double sum = 0;
                        for (std::size_t i = 0; i < 3 * n; ++i) sum += v[i] * v[i];
                        r.t.push_back(t);
                        r.vrms.push_back(std::sqrt(sum / static_cast<double>(n)));
                        return r.vrms.back() < spec.nonlinear;
                      });
  const double v0 = r.vrms.front();
  for (double v : r.vrms) r.max_growth = std::max(r.max_growth, v / v0);
  r.fit = fit_growth(r.t, r.vrms, 100 * v0, spec.nonlinear / 3);
  r.unstable_measured = r.max_growth > 10 || r.run.failed;
  return r;
}

// ---------------------------------------------------------------------------------------
// 3. Work-precision

WorkPrecisionProblem slow_wave_problem(const SlowWaveSpec& wave, double periods) {
  WorkPrecisionProblem p;
  p.wave = wave;
  const double dx = 1.0 / wave.n, k = 2 * kPi * wave.mode;
  const double omega = longitudinal_lattice_omega(wave.kernel, wave.hfact, wave.beta, wave.xi, k * dx).real() / dx;
  if (!(omega > 0)) throw std::invalid_argument("slow_wave_problem: the lattice theory has no oscillation here");
  p.t_end = periods * 2 * kPi / omega;
  const double eps = wave.amplitude / k;  // displacement amplitude (scene.cpp)
  p.position_scale = eps / std::sqrt(2.0);
  p.velocity_scale = eps * omega / std::sqrt(2.0);
  return p;
}

DriveResult integrate_problem(const WorkPrecisionProblem& p, const std::vector<std::string>& integrator,
                              double cfl) {
  CaseConfig config = study_case(slow_wave_toml(p.wave, p.t_end), joined(p.wave.overrides, integrator));
  if (cfl >= 0) config.integrator.cfl = cfl;
  const Scene scene = build_scene(config);
  return drive_scene(scene, config.integrator, {0.0, p.t_end}, {});
}

double state_error(const WorkPrecisionProblem& p, const std::vector<double>& y,
                   const std::vector<double>& y_ref) {
  const std::size_t n = static_cast<std::size_t>(p.wave.n);
  if (y.size() != y_ref.size() || y.size() < 4 * n) throw std::invalid_argument("state_error: sizes differ");
  double ex = 0, ev = 0;
  for (std::size_t a = 0; a < n; ++a) ex += (y[a] - y_ref[a]) * (y[a] - y_ref[a]);
  for (std::size_t i = n; i < 4 * n; ++i) ev += (y[i] - y_ref[i]) * (y[i] - y_ref[i]);
  return std::max(std::sqrt(ex / n) / p.position_scale, std::sqrt(ev / n) / p.velocity_scale);
}

// ---------------------------------------------------------------------------------------
// 4. Conservation

std::vector<double> symmetric_divergence(const SchemeSetup& setup, const StateLayout& layout,
                                         const std::vector<double>& y, const ParticleFields& fields) {
  if (!setup.physics.fixed_h) throw std::invalid_argument("symmetric_divergence: fixed h only (Omega = 1)");
  const int dim = setup.dim;
  const std::size_t n = layout.n;
  std::vector<std::array<double, 3>> B(n);
  for (std::size_t a = 0; a < n; ++a) B[a] = magnetic_field(layout, setup.physics, y, fields.rho, a);
  std::vector<double> D(n, 0.0);
  for (std::size_t a = 0; a < n; ++a) {
    double sum = 0;
    for (std::size_t b = 0; b < n; ++b) {
      if (b == a) continue;
      double r_ab[3] = {0, 0, 0}, r2 = 0;
      for (int d = 0; d < dim; ++d) {
        double s = y[a * dim + d] - y[b * dim + d];
        if (setup.periodic[d]) {
          const double len = setup.box_max[d] - setup.box_min[d];
          s -= len * std::round(s / len);
        }
        r_ab[d] = s;
        r2 += s * s;
      }
      const double r = std::sqrt(r2);
      if (!(r > 0)) continue;
      const double dWa = kernel_dWdr(setup.physics.kernel, dim, r, fields.h[a]);
      const double dWb = kernel_dWdr(setup.physics.kernel, dim, r, fields.h[b]);
      double Ba_e = 0, Bb_e = 0;
      for (int d = 0; d < dim; ++d) Ba_e += B[a][d] * r_ab[d] / r, Bb_e += B[b][d] * r_ab[d] / r;
      sum += setup.masses[b] * (Ba_e * dWa / (fields.rho[a] * fields.rho[a]) +
                                Bb_e * dWb / (fields.rho[b] * fields.rho[b]));
    }
    D[a] = sum;
  }
  return D;
}

ConservationResult measure_conservation(const ConservationSpec& spec) {
  ConservationResult r;
  std::ostringstream s;
  s << "[scene]\ndim = 2\nbox_min = [0.0, 0.0]\nbox_max = [1.0, 1.0]\nn = " << spec.n
    << "\nt_end = " << number(spec.t_end) << "\nic = \"noise\"\n"
    << "[scene.noise]\namplitude = " << number(spec.noise) << "\nseed = 7\n"
    << "[physics]\nkernel = \"cubic\"\nhfact = 1.2\nxi = " << number(spec.xi)
    << "\nbeta = " << number(spec.beta) << "\nb_angle = " << number(spec.angle) << "\ncs = 1.0\n"
    << "[integrator]\nmethod = \"erk\"\ntable = \"dormand_prince\"\nrtol = 1e-8\n" << output_off();
  const CaseConfig config = study_case(s.str(), spec.overrides);
  const Scene scene = build_scene(config);
  const StateLayout& L = scene.layout;
  auto diag = make_rhs(scene.setup);
  std::vector<double> ydot(L.size());
  const auto masses = scene.setup.masses;
  r.run = drive_scene(scene, config.integrator, uniform_times(spec.t_end, spec.samples),
                      [&](double t, const std::vector<double>& y) {
                        if (diag->evaluate(t, y.data(), ydot.data()) != 0) return false;
                        const ParticleFields& f = diag->fields();
                        const GlobalDiagnostics g = compute_diagnostics(L, scene.setup.physics, y, masses, f);
                        const std::vector<double> D = symmetric_divergence(scene.setup, L, y, f);
                        ConservationSample c;
                        c.t = t;
                        c.energy = g.total();
                        c.momentum = g.momentum;
                        const double* v = y.data() + L.offset(Block::velocity);
                        const double* a = ydot.data() + L.offset(Block::velocity);
                        for (std::size_t p = 0; p < L.n; ++p) {
                          const auto B = magnetic_field(L, scene.setup.physics, y, f.rho, p);
                          const double vb = v[3 * p] * B[0] + v[3 * p + 1] * B[1] + v[3 * p + 2] * B[2];
                          for (int k = 0; k < 3; ++k) {
                            c.momentum_rate[k] += masses[p] * a[3 * p + k];
                            c.predicted_momentum_rate[k] -= spec.xi * masses[p] * B[k] * D[p];  // (P)
                          }
                          c.predicted_energy_rate -= spec.xi * masses[p] * vb * D[p];
                        }
                        if (r.samples.empty()) {
                          r.kinetic0 = g.kinetic;
                          for (std::size_t p = 0; p < L.n; ++p)
                            r.momentum_scale += masses[p] * std::sqrt(v[3 * p] * v[3 * p] + v[3 * p + 1] * v[3 * p + 1] +
                                                                      v[3 * p + 2] * v[3 * p + 2]);
                        }
                        r.samples.push_back(c);
                        return true;
                      });
  // Integrated predictions: Simpson's rule at even samples (uniform spacing), the
  // trapezoid for the last interval at odd ones.
  auto& S = r.samples;
  for (std::size_t i = 1; i < S.size(); ++i) {
    const double h = S[i].t - S[i - 1].t;
    if (i % 2 == 0) {
      for (int k = 0; k < 3; ++k)
        S[i].predicted_momentum_change[k] =
            S[i - 2].predicted_momentum_change[k] +
            h / 3 * (S[i - 2].predicted_momentum_rate[k] + 4 * S[i - 1].predicted_momentum_rate[k] + S[i].predicted_momentum_rate[k]);
      S[i].predicted_energy_change = S[i - 2].predicted_energy_change +
          h / 3 * (S[i - 2].predicted_energy_rate + 4 * S[i - 1].predicted_energy_rate + S[i].predicted_energy_rate);
    } else {
      for (int k = 0; k < 3; ++k)
        S[i].predicted_momentum_change[k] = S[i - 1].predicted_momentum_change[k] +
            0.5 * h * (S[i - 1].predicted_momentum_rate[k] + S[i].predicted_momentum_rate[k]);
      S[i].predicted_energy_change = S[i - 1].predicted_energy_change +
          0.5 * h * (S[i - 1].predicted_energy_rate + S[i].predicted_energy_rate);
    }
  }
  return r;
}

}  // namespace spmode
