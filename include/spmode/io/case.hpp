#pragma once
// Case files: the configuration of a run, read from TOML with validation, and the resolved
// (all defaults filled) form stored in every snapshot. Each key is defined once, in the
// case schema (src/io/case_schema.hpp; an initial condition's keys in its own file,
// src/setup/ic_*.cpp), from which the reading, the resolved text and the key tables of
// docs/case-files.md follow.
//
// A bad case gives ONE CaseError whose message names where (file:line, or "--set k=v" for a
// command-line override), the key, the offending value, and what is allowed, e.g.
//   cases/x.toml:12: physics.kernel = "foo": must be one of cubic, quintic, gaussian, wendland2, wendland4
#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "spmode/integrators/integrator_options.hpp"
#include "spmode/core/physics.hpp"
#include "spmode/core/state.hpp"

namespace spmode {

// Limits on hostile or mistaken input (docs/case-files.md, "Limits"): a case file is at
// most kMaxCaseFileBytes (load_case reads at most one byte more, so /dev/zero or an endless
// pipe ends at once); tables, arrays and inline tables nest at most kMaxCaseNesting deep
// (the schema needs 5: scene.shock_tube.left.v[0]); a CaseError message is at most
// kMaxCaseMessageBytes (long values and keys are cut, e.g. "aaaa…" (10485760 characters)).
inline constexpr std::size_t kMaxCaseFileBytes = std::size_t{1} << 20;
inline constexpr int kMaxCaseNesting = 10;
inline constexpr std::size_t kMaxCaseMessageBytes = 1024;

struct CaseError : std::runtime_error {
  // A message longer than kMaxCaseMessageBytes is cut there and ends in kCutMarker (a
  // backstop: the reader shortens values and keys itself, and the tests treat the marker
  // as a failure).
  explicit CaseError(const std::string& message);
  static constexpr std::string_view kCutMarker = " [message cut]";
};

// hcp: hexagonal close packing (AB stacking); fcc: face-centred cubic in the close-packed
// orientation (ABC stacking, Phantom's "closepacked"); in 2D both are the triangular lattice.
enum class Lattice { cubic, hcp, fcc };
enum class WaveMode { slow, alfven, fast };

// Iwasaki pulse: v_x = amplitude * exp(-(x / (width * h0))^2), h0 = hfact * dx.
struct PulseConfig {
  double amplitude = 0.01;  // velocity, code units
  double width = 3.0;       // in units of h0
};

// Linear MHD eigenmode with wavevector k = 2 pi (kx_index/Lx, ky_index/Ly, kz_index/Lz).
struct WaveConfig {
  WaveMode mode = WaveMode::slow;
  int kx_index = 1;          // whole wavelengths in the box along x
  int ky_index = 0;          // along y (dim >= 2 only)
  int kz_index = 0;          // along z (dim == 3 only)
  double amplitude = 1e-4;   // |dv| / v_phase (= |drho|/rho0 for a compressive mode)
  bool standing = false;     // standing wave (sum of +k and -k) instead of travelling
};

// One side of a shock tube. B is in the case's `physics.units` as written; use
// CaseConfig::field_to_code() to convert. Isothermal: p is cs^2 rho (filled in).
struct ShockState {
  double rho = 1.0;
  double p = 1.0;
  std::array<double, 3> v{0.0, 0.0, 0.0};
  std::array<double, 3> B{0.0, 0.0, 0.0};
};

struct ShockTubeConfig {
  ShockState left{1.0, 1.0, {0, 0, 0}, {0, 0, 0}};
  ShockState right{0.125, 0.1, {0, 0, 0}, {0, 0, 0}};
  double x0 = 0.0;  // interface position along x
};

// Random velocity noise, uniform in [-amplitude, amplitude] for each of the `dim`
// components along the box axes. Applies on top of any initial condition when
// amplitude > 0 (ic = "noise" is "uniform" plus this, with amplitude 0.01 by default).
struct NoiseConfig {
  double amplitude = 0.0;  // velocity, code units
  std::uint64_t seed = 1;
};

// Particles from an HDF5 file in the GADGET/GIZMO/SWIFT layout (src/setup/ic_file.cpp,
// docs/case-files.md "[scene.file]").
struct FileIcConfig {
  // As resolved when the case was read: absolute, a relative path taken from the case
  // file's folder (from the working directory for a --set override, or for a case whose
  // source name has no folder).
  std::string path;
};

struct SceneConfig {
  int dim = 1;
  std::array<double, 3> box_min{-2.0, -2.0, -2.0};  // entries beyond dim are unused
  std::array<double, 3> box_max{2.0, 2.0, 2.0};
  std::array<bool, 3> periodic{true, true, true};
  int n = 0;                       // particles along x
  Lattice lattice = Lattice::cubic;
  double rho0 = 1.0;
  double t_end = 0.0;
  // The initial condition by its registered name (src/setup/ic_registry.cpp): "uniform",
  // "pulse", "wave", "shock_tube", "noise", "orszag_tang", "rotor", "current_loop",
  // "cp_alfven", "blast", "file".
  std::string ic = "uniform";
  PulseConfig pulse;
  WaveConfig wave;
  ShockTubeConfig shock_tube;
  NoiseConfig noise;
  FileIcConfig file;
  // Numbers of initial conditions that keep no struct here, by "<ic table>.<key>" (e.g.
  // "rotor.r0"); every key of such an initial condition is filled in (its default or the
  // case's value) when the case is read.
  std::map<std::string, double> parameters;

  // Derived (not keys): dx = Lx / n; counts[d] = round(L_d / dx) (1 beyond dim). For
  // ic = "file": counts = {N, 1, 1} with N the file's particles, dx = (V / N)^(1/dim).
  double dx = 0.0;
  std::array<int, 3> counts{1, 1, 1};

  double length(int d) const { return box_max[d] - box_min[d]; }
  // parameters["<table>.<key>"]; throws std::out_of_range for a key never read.
  double parameter(const std::string& table_key) const { return parameters.at(table_key); }
  std::size_t num_particles() const {
    return static_cast<std::size_t>(counts[0]) * counts[1] * counts[2];
  }
};

// The background magnetic field, which PhysicsOptions does not carry.
struct PhysicsExtra {
  std::optional<double> beta;  // plasma beta 2P/B^2 (code units): sets |B0| from P0
  std::optional<double> b0;    // |B0| as written, in `units`
  std::array<double, 3> b_direction{1.0, 0.0, 0.0};  // as written (not normalised)
  std::optional<double> b_angle;  // radians from x in the x-y plane; overrides b_direction
  Units units = Units::code;
  // Neighbour-list skin as a fraction of the kernel support (SchemeSetup::skin_fraction):
  // lists are reused until a particle has moved half the skin; 0 rebuilds them at every
  // evaluation.
  double skin_fraction = 0.1;

  std::array<double, 3> unit_direction() const;  // normalised direction of B0
};

enum class OutputSchedule { count, interval, times };

struct OutputConfig {
  std::string dir = "out";
  OutputSchedule schedule = OutputSchedule::count;
  int count = 10;                // snapshots at t = t_end * i / count, i = 0..count
  double interval = 0.0;         // snapshots at t = 0, interval, 2 interval, ... <= t_end
  std::vector<double> times;     // explicit, strictly increasing, in [0, t_end]
  std::vector<std::string> fields;  // empty: all fields (names: see snapshot_field_names())
  bool timeseries = true;
  bool snapshots = true;

  std::vector<double> output_times(double t_end) const;
};

// A run on several MPI ranks (docs/parallel.md): its re-partitions mid-run.
struct ParallelConfig {
  bool rebalance = true;
  double rebalance_threshold = 0.1;  // share of the particles outside their rank's Morton range
  bool overlap = false;              // the halo's second stage overlapped with inner forces (SPM)
};

struct CaseConfig {
  SceneConfig scene;
  PhysicsOptions physics;
  PhysicsExtra physics_extra;
  IntegratorOptions integrator;
  // Which integrator.atol entries the case gave; the others were filled by the rule of
  // default_atol() (docs/case-files.md) when the case was loaded.
  std::array<bool, kNumBlocks> atol_given{false, false, false, false, false, false};
  OutputConfig output;
  ParallelConfig parallel;
  std::string source_path;

  // Factor that turns field values as written into code units (mu0 = 1):
  // 1 for units = "code", 1/sqrt(4 pi) for units = "gaussian".
  double field_to_code() const;
  // Background pressure: isothermal cs^2 rho0; adiabatic rho0 cs^2 / gamma (cs is then
  // the adiabatic sound speed).
  double background_pressure() const;
  // Background field B0 in code units: sqrt(2 P0 / beta) or b0 * field_to_code() along
  // unit_direction(); zero when neither beta nor b0 is given.
  std::array<double, 3> background_field() const;

  // The fully resolved case (every default filled) as TOML text; parse_case() of it
  // gives back the same configuration.
  std::string resolved_toml() const;
};

// Names accepted in output.fields (the snapshot's per-particle fields).
const std::vector<std::string>& snapshot_field_names();

// The default absolute tolerances (position, velocity, magnetic, energy) for a case:
// atol_block = rtol * eps * scale_block with c_f = sqrt(cs^2 + vA^2) of the background,
// eps = min(1, v_pert / c_f) the relative size of the initial perturbation, and scales
// dx, c_f, B_scale (= max(|B0|, sqrt(rho0) c_f), divided by rho0 for b_over_rho), c_f^2.
std::array<double, kNumBlocks> default_atol(const CaseConfig& config);

// Overrides are "section.key=value" (value as TOML; bare words are strings), validated
// like the file and reported with "--set section.key=value" as their source; a schedule
// key (output.count, interval, times) replaces the file's schedule. load_case reads at
// most kMaxCaseFileBytes + 1 bytes; every error is a CaseError.
CaseConfig load_case(const std::string& path, const std::vector<std::string>& overrides = {});
CaseConfig parse_case(std::string_view toml_text, const std::string& source_name,
                      const std::vector<std::string>& overrides = {});

// Enum <-> name, as in case files.
std::string_view to_string(Scheme);
std::string_view to_string(KernelKind);
std::string_view to_string(XiPolicy);
std::string_view to_string(Induction);
std::string_view to_string(EosKind);
std::string_view to_string(Units);
std::string_view to_string(StressFix);
std::string_view to_string(ResistivitySignal);
std::string_view to_string(Method);
std::string_view to_string(Lattice);
std::string_view to_string(WaveMode);
std::string_view to_string(OutputSchedule);

}  // namespace spmode
