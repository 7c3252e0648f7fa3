// The run driver (run.hpp): outputs at the case's times, blow-up handling, restart.
#include "spmode/run/run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <span>
#include <sstream>
#include <utility>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "spmode/run/memory_estimate.hpp"
#include "spmode/io/output_folder.hpp"
#include "spmode/io/progress.hpp"
#include "spmode/io/snapshot.hpp"
#if defined(SPMODE_PARALLEL_HDF5)
#include "spmode/io/snapshot_parallel.hpp"
#endif
#include "spmode/run/stability_check.hpp"
#include "spmode/io/timeseries.hpp"
#include "run/rebalancing_integrator.hpp"
#include "run/restart_load.hpp"

namespace spmode {

namespace {

const char* block_quantity(Block b) {
  switch (b) {
    case Block::position: return "position";
    case Block::velocity: return "velocity";
    case Block::magnetic: return "magnetic field";
    case Block::energy: return "internal energy";
    case Block::cleaning: return "cleaning field psi/c_h";
    case Block::alpha_visc: return "viscosity switch alpha";
  }
  return "?";
}

std::string position_of(const StateLayout& layout, const std::vector<double>& y, std::size_t a) {
  std::ostringstream s;
  s << "(";
  for (int d = 0; d < layout.dim; ++d) s << (d ? ", " : "") << y[a * layout.dim + d];
  s << ")";
  return s.str();
}

// Everything a snapshot needs from the current state (fields from an evaluate of it).
Snapshot make_snapshot(const CaseConfig& config, const Scene& scene, RightHandSide& rhs,
                       const std::vector<double>& y, double t, const Integrator& integrator,
                       int index) {
  const IntegratorStats& stats = integrator.stats();
  const StateLayout& L = rhs.layout();
  const ParticleFields& f = rhs.fields();
  Snapshot s;
  s.time = t;
  s.dim = L.dim;
  for (int d = 0; d < 3; ++d) {
    s.box_min[d] = scene.setup.box_min[d];
    s.box_size[d] = d < L.dim ? scene.setup.box_max[d] - scene.setup.box_min[d] : 0.0;
    s.periodic[d] = scene.setup.periodic[d];
  }
  const std::size_t n = L.n;
  s.coordinates.assign(3 * n, 0.0);
  for (std::size_t a = 0; a < n; ++a)
    for (int d = 0; d < L.dim; ++d) {
      double x = y[a * L.dim + d];
      if (scene.setup.periodic[d]) {  // wrapped into the box, as viewers expect
        const double lo = scene.setup.box_min[d], len = scene.setup.box_max[d] - lo;
        x = lo + std::fmod(std::fmod(x - lo, len) + len, len);
      }
      s.coordinates[3 * a + d] = x;
    }
  const double* v = y.data() + L.offset(Block::velocity);
  s.velocities.assign(v, v + 3 * n);
  s.masses.assign(rhs.masses().begin(), rhs.masses().end());
  s.smoothing_length = f.h;
  s.density = f.rho;
  s.magnetic_field.resize(3 * n);
  for (std::size_t a = 0; a < n; ++a) {
    const auto b = magnetic_field(L, config.physics, y, f.rho, a);
    for (int c = 0; c < 3; ++c) s.magnetic_field[3 * a + c] = b[c];
  }
  s.pressure = f.pressure;
  s.divb = f.divb;
  s.divb_err = f.divb_err;
  if (L.has_energy) {
    const double* u = y.data() + L.offset(Block::energy);
    s.internal_energy.assign(u, u + n);
  }
  if (L.has_cleaning) {
    const double* psi = y.data() + L.offset(Block::cleaning);
    s.psi.assign(psi, psi + n);
  }
  if (L.has_alpha_visc) {
    const double* alpha = y.data() + L.offset(Block::alpha_visc);
    s.alpha_visc.assign(alpha, alpha + n);
  }
  s.ids.resize(n);
  for (std::size_t a = 0; a < n; ++a) s.ids[a] = a + 1;
  // output.fields: the optional per-particle fields not asked for are left out (the
  // required ones, coordinates, velocities, masses and ids, are always written).
  if (!config.output.fields.empty()) {
    auto wanted = [&](const char* name) {
      return std::find(config.output.fields.begin(), config.output.fields.end(), name) !=
             config.output.fields.end();
    };
    if (!wanted("smoothing_length")) s.smoothing_length.clear();
    if (!wanted("density")) s.density.clear();
    if (!wanted("magnetic_field")) s.magnetic_field.clear();
    if (!wanted("pressure")) s.pressure.clear();
    if (!wanted("divb")) s.divb.clear();
    if (!wanted("divb_err")) s.divb_err.clear();
    if (!wanted("internal_energy")) s.internal_energy.clear();
    if (!wanted("psi")) s.psi.clear();
    if (!wanted("alpha_visc")) s.alpha_visc.clear();
  }
  s.case_toml = config.resolved_toml();
  s.stats = {{"steps", double(stats.steps)},
             {"rhs_evals", double(stats.rhs_evals)},
             {"error_test_failures", double(stats.error_test_failures)},
             {"stability_limited_steps", double(stats.stability_limited_steps)},
             {"accuracy_limited_steps", double(stats.accuracy_limited_steps)},
             {"nonlinear_failures", double(stats.nonlinear_failures)},
             {"wall_s", stats.wall_s},
             {"last_dt", stats.last_dt},
             {"error_estimate", stats.error_estimate},
             {"over_tolerance_steps", double(stats.over_tolerance_steps)},
             {"leapfrog_steps", double(stats.leapfrog_steps)},
             {"output_index", double(index)}};
  // The restart arrays are not copied: write_snapshot takes them from y and the
  // integrator (RestartArrays); here only their scalars.
  s.state_layout = L;
  s.restart_time = t;
  s.restart_dt = stats.last_dt;
  s.restart_step = stats.steps;
  const IntegratorRestartView restart = integrator.restart_view();
  s.restart_courant_dt = restart.courant_dt;
  s.restart_previous_dt = restart.previous_dt;
  return s;
}

// Where a failing run is stuck: the particle with the shortest Courant time h / v_sig in
// the state the integrator reached (or the RHS's own reason if it cannot evaluate it).
std::string describe_limiting_particle(RightHandSide& rhs, const std::vector<double>& y, double t) {
  std::vector<double> ydot(y.size());
  if (rhs.evaluate(t, y.data(), ydot.data()) != 0) return "; at t = " + std::to_string(t) + ": " + rhs.last_error();
  const ParticleFields& f = rhs.fields();
  std::size_t worst = 0;
  double shortest = INFINITY;
  for (std::size_t a = 0; a < f.h.size() && a < f.vsig.size(); ++a)
    if (f.vsig[a] > 0 && f.h[a] / f.vsig[a] < shortest) shortest = f.h[a] / f.vsig[a], worst = a;
  if (!std::isfinite(shortest)) return "";
  std::ostringstream s;
  s << "; at t = " << t << " the shortest Courant time h/v_sig = " << shortest << " is particle "
    << worst << " at " << position_of(rhs.layout(), y, worst) << " (h = " << f.h[worst]
    << ", v_sig = " << f.vsig[worst] << ", rho = " << f.rho[worst] << ")";
  return s.str();
}

// What a run removes from its folder once every check has passed.
struct FolderPlan {
  std::vector<std::string> remove;  // names in the folder
  bool drop_rows = false;           // time-series rows at and after the start time
};

// A fresh run takes an empty folder, or one whose run files it was told to replace
// (--overwrite). A restart continues the folder: its outputs from the restart's first
// index on, last_good.h5 and temporary files go, the earlier snapshots and the file it
// restarts from stay, and the time series loses the rows at and after the restart time.
FolderPlan plan_folder(const std::string& dir, const RunOptions& options, int first_index) {
  const std::vector<std::string> existing = run_files_in(dir);
  FolderPlan plan;
  if (!options.restart_from.empty()) {
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::path from(options.restart_from);
    const bool from_here = fs::equivalent(from.has_parent_path() ? from.parent_path() : fs::path("."), dir, ec);
    for (const auto& name : existing) {
      if (from_here && name == from.filename().string()) continue;
      if (name == "timeseries.csv") continue;
      const int i = snapshot_index(name);
      if (i >= 0 && i < first_index) continue;
      plan.remove.push_back(name);
    }
    plan.drop_rows = true;
    return plan;
  }
  if (existing.empty()) return plan;
  if (!options.overwrite)
    throw OutputFolderError("output folder " + dir + " holds the files of an earlier run (" +
                            describe_run_files(existing) +
                            "): nothing was changed; give --overwrite to replace them, --restart " + dir +
                            "/snap_NNNN.h5 to continue that run, or another --out");
  plan.remove = existing;
  return plan;
}

void remove_run_files(const std::string& dir, const std::vector<std::string>& names, const char* why) {
  if (names.empty()) return;
  std::vector<std::string> removed;
  for (const auto& name : names) {
    std::error_code ec;
    if (std::filesystem::remove(std::filesystem::path(dir) / name, ec)) removed.push_back(name);
    else if (ec)
      throw OutputFolderError("output folder " + dir + ": cannot remove " + name + ": " + ec.message());
  }
  if (!removed.empty())
    std::fprintf(stderr, "spmode: %s: removed %s from %s\n", why, describe_run_files(removed).c_str(),
                 dir.c_str());
}

// The total energy of a healthy run never rises by a large part of its own scale: the
// schemes conserve it (ideal, xi = 0) or dissipate it, and the correction term and the
// integration error change it by a small fraction. A rise beyond kEnergyRiseLimit times
// the scale K + M + |T| (+ m_total c_s^2 for an isothermal gas, whose thermal energy
// sum m c^2 ln rho can be near zero) is a blow-up, whatever integrator took the steps.
constexpr double kEnergyRiseLimit = 0.5;
double energy_scale(const GlobalDiagnostics& d, const CaseConfig& config, double total_mass) {
  double scale = d.kinetic + d.magnetic + d.cleaning + std::abs(d.thermal);
  if (config.physics.eos == EosKind::isothermal) scale += total_mass * config.physics.cs * config.physics.cs;
  return scale;
}

// The time series of the run's folder, where the case asks for one: a fresh run's
// truncated, a restart's appended to after its rows at and after t are dropped.
std::unique_ptr<TimeSeriesWriter> open_timeseries(const CaseConfig& config, const RunOptions& options,
                                                  const std::string& dir, bool drop_rows, double t) {
  if (!config.output.timeseries) return nullptr;
  if (drop_rows)
    if (const int dropped = drop_timeseries_rows_from(dir + "/timeseries.csv", t); dropped > 0)
      std::fprintf(stderr, "spmode: restart: dropped %d time-series row(s) at and after t = %g\n", dropped, t);
  std::vector<std::string> extras{"vmax", "steps", "rhs_evals", "vrms_x", "vrms_y", "vrms_z", "error_estimate"};
  if (config.physics.cleaning) extras.push_back("epsi");  // the cleaning field's energy, in etot
  return std::make_unique<TimeSeriesWriter>(
      dir + "/timeseries.csv", std::move(extras),
      options.restart_from.empty() ? TimeSeriesWriter::Mode::truncate : TimeSeriesWriter::Mode::append);
}

// Where the outputs read the particles: this process's right-hand side and state; in a
// distributed run each rank's own, the diagnostics reduced over the ranks and the
// snapshot written collectively, or (without parallel HDF5) gathered on rank 0 for it
// (docs/parallel.md, "Output").
struct OutputSource {
  RunDistribution* dist = nullptr;

  bool root() const { return !dist || dist->root(); }
  // Evaluates y (every rank) and returns the diagnostics of the whole state (every rank).
  GlobalDiagnostics evaluate(const CaseConfig& config, RightHandSide& rhs, const std::vector<double>& y, double t) {
    {
      std::vector<double> ydot(y.size());  // freed before the snapshot's copies are made
      if (rhs.evaluate(t, y.data(), ydot.data()) != 0)
        throw std::runtime_error("evaluating the output state at t = " + std::to_string(t) + ": " + rhs.last_error());
    }
    return compute_diagnostics(rhs.layout(), config.physics, y, rhs.masses(), rhs.fields(), dist);
  }
  // The snapshot of the state last evaluated, with the integrator's cache.
  void write(const std::string& path, const CaseConfig& config, const Scene& scene, RightHandSide& rhs,
             const std::vector<double>& y, double t, const Integrator& integrator, int index,
             const IntegratorRestartView& cache) {
    if (!dist) {
      write_snapshot(path, make_snapshot(config, scene, rhs, y, t, integrator, index),
                     {y, cache.derivative, cache.previous_derivative});
      return;
    }
#if defined(SPMODE_PARALLEL_HDF5)
    // Every rank writes its own particles into the one file (docs/parallel.md, "Output").
    Snapshot part = make_snapshot(config, scene, rhs, y, t, integrator, index);
    const std::span<const std::size_t> rows = dist->own_particles();
    for (std::size_t k = 0; k < rows.size(); ++k) part.ids[k] = rows[k] + 1;
    write_snapshot_collective(path, std::move(part), {y, cache.derivative, cache.previous_derivative},
                              {rows});
#else
    const std::unique_ptr<RightHandSide> gathered = dist->gather_fields(rhs);
    const std::vector<double> y_global = dist->gather(y);
    const std::vector<double> d = dist->gather(cache.derivative), p = dist->gather(cache.previous_derivative);
    if (root()) write_snapshot(path, make_snapshot(config, scene, *gathered, y_global, t, integrator, index), {y_global, d, p});
#endif
  }
};

// The state of the last output, for a run that fails after it: the output's snapshot when
// it wrote one (a copy of it becomes last_good.h5), else a copy of y in memory (not beside
// the integrator's vectors for the whole run when the snapshot has it).
struct LastGood {
  std::string file;
  std::vector<double> y;
  double t = 0.0;
};

// A run that failed after the output `good`: the last good state goes to last_good.h5 (a
// copy of its snapshot, or a snapshot of the state kept in memory, the state only: the
// integrator's cache belongs to a later state), t back to its time, and a RunError that
// says why, where the run was stuck, and where the last good state is.
[[noreturn]] void fail_run(const std::string& why, const LastGood& good, const std::string& dir,
                           const CaseConfig& config, const Scene& scene, RightHandSide& rhs, std::vector<double>& y,
                           double& t, const Integrator& integrator, int index, OutputSource& out) {
  const std::string where = describe_limiting_particle(rhs, y, t);
  const std::string path = dir + "/last_good.h5";
  t = good.t;
  if (!good.file.empty() && !out.root()) throw RunError(why + where, path);
  if (!good.file.empty()) {
    const std::string tmp = path + ".tmp";
    std::error_code ec;
    std::filesystem::copy_file(good.file, tmp, std::filesystem::copy_options::overwrite_existing, ec);
    if (!ec) std::filesystem::rename(tmp, path, ec);
    if (ec) {
      std::error_code ignored;
      std::filesystem::remove(tmp, ignored);
      throw RunError(why + where + "; the last good state (t = " + std::to_string(good.t) + ") is in " + good.file +
                         " (copying it to " + path + " failed: " + ec.message() + ")",
                     good.file);
    }
  } else {
    y = good.y;
    bool evaluated = true;
    try {
      out.evaluate(config, rhs, y, t);
    } catch (const std::runtime_error&) {
      evaluated = false;
    }
    if (evaluated) out.write(path, config, scene, rhs, y, t, integrator, index - 1, {});
  }
  throw RunError(why + where + "; last good state (t = " + std::to_string(good.t) + ") in " + path, path);
}

// A distributed run's start: the split by the start's positions (every rank built the
// whole scene; a restart's are the snapshot's, and each rank reads only its share of the
// rest: docs/parallel.md, "Restart"), this rank's right-hand side, and y (and a restart's
// cache, in resume) for this rank's particles.
std::unique_ptr<RightHandSide> start_distributed(const CaseConfig& config, const std::string& restart_from,
                                                 const StateLayout& global_layout, const SchemeSetup& setup,
                                                 RunDistribution& dist, std::vector<double>& y, double& t,
                                                 int& index, IntegratorRestart& resume) {
  if (!restart_from.empty())
    resume = load_restart_part(config, restart_from, global_layout, setup, dist, y, t, index);
  else
    dist.split(setup, {y.data(), global_layout.n * static_cast<std::size_t>(global_layout.dim)});
  std::unique_ptr<RightHandSide> rhs = dist.make_rhs(setup, y);
  y = dist.local_part(y);
  return rhs;
}

// Why a step between outputs is a blow-up of the energy (kEnergyRiseLimit), or "" if its
// total energy rose less than that.
std::string energy_blowup(const GlobalDiagnostics& diag, double e_start, double e_scale, const CaseConfig& config,
                          double t_good, double t) {
  if (diag.total() - e_start <= kEnergyRiseLimit * e_scale) return "";
  std::ostringstream why;
  why << "energy blow-up between t = " << t_good << " and t = " << t << ": the total energy rose from " << e_start
      << " to " << diag.total() << ", more than " << kEnergyRiseLimit << " x the run's energy scale " << e_scale
      << " (kinetic + magnetic + |thermal| at the start"
      << (config.physics.eos == EosKind::isothermal ? " + total mass c_s^2" : "") << ")";
  return why.str();
}

}  // namespace

std::optional<std::string> find_non_finite(const StateLayout& layout, const std::vector<double>& y) {
  for (Block b : {Block::position, Block::velocity, Block::magnetic, Block::energy, Block::cleaning,
                  Block::alpha_visc}) {
    const std::size_t w = layout.width(b), off = layout.offset(b);
    for (std::size_t i = 0; i < layout.block_size(b); ++i)
      if (!std::isfinite(y[off + i])) {
        const std::size_t a = i / w;
        std::ostringstream s;
        s << "non-finite " << block_quantity(b) << " component " << i % w << " = " << y[off + i]
          << " at particle " << a << " (position " << position_of(layout, y, a) << ")";
        return s.str();
      }
  }
  return std::nullopt;
}

// A run: the checks that touch no file (the options, the memory, the folder's lock and
// plan, the scene, a restart's snapshot, the start state's evaluation), then the folder's
// old files go, and the outputs follow one by one, each after a check for a blow-up.
RunResult run_case(const CaseConfig& config, const RunOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  const std::string dir = options.out_dir.empty() ? config.output.dir : options.out_dir;
  if (options.overwrite && !options.restart_from.empty())
    throw OutputFolderError("--overwrite and --restart exclude each other: a restart continues "
                            "its folder (and replaces only the outputs after the restart time)");
  // Resources before anything is built: a case that cannot fit is refused with its estimate.
  check_memory_fits(estimate_run_memory(config), options.ignore_memory_limit);
  // The folder's lock next, so that a second run into a busy folder fails at once. It
  // removes nothing: the earlier files are judged once the case has been checked.
  // In a distributed run only rank 0 touches the folder (docs/parallel.md).
  OutputSource out{options.distribution};
  std::optional<OutputFolder> folder;
  if (out.root()) folder.emplace(dir, "spmode run " + config.source_path);
  // A fresh run into a folder of another run's files is refused here, before the build.
  std::optional<FolderPlan> plan;
  if (options.restart_from.empty() && out.root()) plan = plan_folder(dir, options, 0);

  Scene scene = build_scene(config);
  if (options.restart_from.empty() && out.root())
    if (const std::string warning = stability_warning(config); !warning.empty())
      std::fprintf(stderr, "spmode: %s\n", warning.c_str());
  const StateLayout global_layout = layout_for(scene.setup);
  double total_mass = 0.0;
  for (double m : scene.setup.masses) total_mass += m;
  // The scene keeps no copy of the state, nor of the masses and smoothing lengths, which
  // the scheme holds (a serial run's scheme is made first, so they go before a restart's
  // state is read; a distributed run splits the particles of the state it starts from).
  std::unique_ptr<RightHandSide> rhs = out.dist ? nullptr : make_rhs(scene.setup);
  auto release_setup = [&] {
    std::vector<double>().swap(scene.setup.masses);
    std::vector<double>().swap(scene.setup.h0);
  };
  if (!out.dist) release_setup();
  std::vector<double> y = std::move(scene.y0);
  double t = 0;
  int index = 0;
  const auto out_times = config.output.output_times(config.scene.t_end);
  IntegratorRestart resume;
  if (!options.restart_from.empty() && !out.dist) resume = load_restart(config, options.restart_from, global_layout, y, t, index);
  if (out.dist) {
    rhs = start_distributed(config, options.restart_from, global_layout, scene.setup, *out.dist, y, t, index, resume);
    release_setup();
  }
  const StateLayout& L = rhs->layout();

  RunResult result;
  result.particles = global_layout.n;
  result.ranks = out.dist ? out.dist->ranks() : 1;
  // A distributed run's integrator re-partitions the particles at step boundaries.
  RebalancingIntegrator* rebalancing = nullptr;
  std::unique_ptr<Integrator> integrator;
  if (out.dist) {
    auto r = std::make_unique<RebalancingIntegrator>(config.integrator, *rhs, *out.dist, t, y);
    rebalancing = r.get();
    integrator = std::move(r);
  } else {
    integrator = make_integrator(config.integrator, *rhs, t, y);
  }
  integrator->resume(resume);
  result.integrator = integrator->name();

  // The start state must evaluate before a file is touched (a restart state read from a
  // damaged snapshot fails here, not after the later outputs are gone).
  auto evaluate_output = [&]() { return out.evaluate(config, *rhs, y, t); };
  const GlobalDiagnostics start = evaluate_output();

  // Every check passed: the folder's old files go now, and only now.
  std::unique_ptr<TimeSeriesWriter> series;
  if (out.root()) {
    if (!plan) plan = plan_folder(dir, options, index);
    remove_run_files(dir, plan->remove, options.restart_from.empty() ? "--overwrite" : "restart");
    series = open_timeseries(config, options, dir, plan->drop_rows, t);
  }

  ProgressReporter progress(t, config.scene.t_end, options.progress && out.root());
  integrator->set_step_callback([&](double tt, double dt, long steps) { progress.update(tt, dt, steps); });

  // One output's files: the time-series row and, if asked, the snapshot.
  std::string last_snapshot;  // the snapshot of the last output, "" if it wrote none
  auto write_output = [&](const GlobalDiagnostics& diag, bool write_snapshot_file) {
    if (series) {
      const auto& st = integrator->stats();
      TimeSeriesRow row{t, diag.kinetic, diag.thermal, diag.magnetic, diag.total(), diag.momentum[0], diag.momentum[1],
                        diag.momentum[2], diag.divb_err_mean, diag.divb_err_max,
                        {diag.vmax, double(st.steps), double(st.rhs_evals), diag.vrms[0], diag.vrms[1], diag.vrms[2],
                         st.error_estimate}};
      if (config.physics.cleaning) row.extras.push_back(diag.cleaning);
      series->append(row);
    }
    last_snapshot.clear();
    if (write_snapshot_file && config.output.snapshots) {
      const std::string path = snapshot_name(dir, index);
      out.write(path, config, scene, *rhs, y, t, *integrator, index, integrator->restart_view());
      result.snapshots.push_back(path);
      last_snapshot = path;
    }
  };

  std::size_t next = 0;
  while (next < out_times.size() && out_times[next] <= t + 1e-12 * std::abs(config.scene.t_end)) ++next;
  result.initial = start;
  result.final = start;
  if (options.restart_from.empty()) {
    write_output(start, true);
    ++index;
  } else {
    write_output(start, false);
    if (next == out_times.size())
      std::fprintf(stderr, "spmode: restart: %s is at t_end = %g: nothing left to run\n",
                   options.restart_from.c_str(), config.scene.t_end);
  }
  const double e_start = start.total(), e_scale = energy_scale(start, config, total_mass);
  for (; next < out_times.size(); ++next) {
    LastGood good{last_snapshot, {}, t};
    if (good.file.empty()) good.y = y;
    if (rebalancing) rebalancing->carry_along(&good.y);  // this rank's particles change with a re-partition
    auto fail = [&](const std::string& why) {
      progress.finish();
      fail_run(why, good, dir, config, scene, *rhs, y, t, *integrator, index, out);
    };
    try {
      integrator->advance_to(out_times[next], y, t);
    } catch (const IntegrationError& e) {
      fail(std::string("integration failed: ") + e.what());
    }
    auto bad = find_non_finite(L, y);
    if (out.dist && out.dist->any(bad.has_value()) && !bad) bad = "a non-finite value on another rank";
    if (bad) fail("blow-up between t = " + std::to_string(good.t) + " and t = " + std::to_string(t) + ": " + *bad);
    const GlobalDiagnostics diag = evaluate_output();
    if (const std::string why = energy_blowup(diag, e_start, e_scale, config, good.t, t); !why.empty()) fail(why);
    write_output(diag, true);
    result.final = diag;
    ++index;
  }
  if (rebalancing) rebalancing->carry_along(nullptr);
  progress.finish();
  result.t = t;
  result.y = y;
  result.stats = integrator->stats();
  result.stats.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  result.neighbours = rhs->neighbour_work();
  return result;
}

void configure_allocator_for_runs() {
#if defined(__GLIBC__)
  if (!std::getenv("MALLOC_MMAP_THRESHOLD_")) mallopt(M_MMAP_THRESHOLD, 1 << 20);
#endif
}

}  // namespace spmode
