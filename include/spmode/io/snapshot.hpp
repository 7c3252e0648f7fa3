#pragma once
// HDF5 snapshots in the GADGET/GIZMO layout (gas = PartType0), readable by yt, h5py and
// GADGET-style readers, plus what spmode needs to restart exactly. A 3D snapshot is also
// in SWIFT's layout, which yt's SWIFT reader takes (code units, the box per axis;
// tools/spmode_yt.py gives yt the box's offset too: docs/case-files.md, "Snapshots").
//
//   /Header              attributes NumPart_ThisFile (int[6], gas in slot 0), NumPart_Total
//                        (uint[6]), NumPart_Total_HighWord (uint[6]), MassTable (double[6],
//                        zeros: masses are per particle), Time, Redshift (0), BoxSize (1D,
//                        2D: the x length; 3D: double[3], SWIFT's), Code ("SWIFT", 3D
//                        only: the layout's name), NumFilesPerSnapshot (1), Omega0, OmegaLambda (0),
//                        HubbleParam (1), Flag_Sfr, Flag_Cooling, Flag_StellarAge,
//                        Flag_Metals, Flag_Feedback (0), Flag_DoublePrecision (1);
//                        spmode: Dimension (int), BoxSizeVector, BoxMin (double[3]),
//                        Periodic (int[3]), Case (string: the resolved case TOML)
//   /Header/SolverStats  one double attribute per Snapshot::stats entry
//   /Header/RunInfo      one string attribute per Snapshot::string_attrs entry
//   /Units               SWIFT's "Unit length in cgs (U_L)", mass (U_M), time (U_t),
//                        current (U_I), temperature (U_T): all 1 (code units)
//   /RuntimePars         PeriodicBoundariesOn (int: 1 when every axis is periodic);
//                        /Policy "cosmological integration" (0); /Parameters, /HydroScheme,
//                        /SubgridScheme empty (yt's SWIFT reader opens them)
//   /PartType0           Coordinates, Velocities, MagneticField (n x 3), Masses,
//                        ParticleIDs (uint64), SmoothingLength, Density, Pressure, DivB,
//                        DivBError, InternalEnergy, Psi (n: psi/c_h, with cleaning),
//                        AlphaVisc (n: the viscosity switch's alpha); a field left empty
//                        is not written
//   /Restart/State       the flat ODE state (state.hpp layout), attributes Time, Dimension,
//                        NumParticles, HasEnergy, StepSize, StepCount, and HasCleaning,
//                        HasAlphaVisc (each only where it is 1); only when solver_state
//                        is not empty
//   /Restart/Derivative  the integrator's cached derivative (attribute CourantDt), when
//                        restart_derivative is not empty; /Restart/PreviousDerivative
//                        (attribute PreviousDt) the one of the step before, likewise
//
// Checksums: every non-empty dataset is chunked (whole rows, ~1 MiB a chunk) with HDF5's
// Fletcher-32 filter, which HDF5 (and h5py) verify on every read, and has an attribute
// CRC32 (uint32: zlib's crc32 of its values as little-endian bytes). /Header CaseCRC32 is
// the CRC-32 of the Case text; /Restart/State RestartCRC32 that of the restart scalars
// (Time, Dimension, NumParticles, HasEnergy, StepSize, StepCount, then CourantDt and
// PreviousDt where their datasets exist, then HasCleaning where it is 1; src/io/snapshot.cpp has the byte order). Reading
// verifies each that is present, so files without them (other codes') still read.
#include <array>
#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "spmode/core/state.hpp"

namespace spmode {

struct Snapshot {
  double time = 0.0;
  int dim = 1;
  std::array<double, 3> box_size{};
  std::array<double, 3> box_min{};
  std::array<bool, 3> periodic{};

  // Per particle. n = masses.size(); vectors are n*3, row-major, padded with 0 beyond dim
  // (GADGET readers expect 3 columns). coordinates, velocities, masses and ids are
  // required; any other field may be left empty.
  std::vector<double> coordinates;
  std::vector<double> velocities;
  std::vector<double> masses;
  std::vector<double> smoothing_length;
  std::vector<double> density;
  std::vector<double> magnetic_field;  // B (not B/rho), code units, n*3
  std::vector<double> pressure;
  std::vector<double> divb;
  std::vector<double> divb_err;        // h |div B| / |B|
  std::vector<double> internal_energy; // empty for an isothermal EOS
  std::vector<double> psi;             // psi/c_h of divergence cleaning; empty without it
  std::vector<double> alpha_visc;      // the viscosity switch's alpha; empty without it
  std::vector<std::uint64_t> ids;

  std::string case_toml;                           // CaseConfig::resolved_toml()
  std::map<std::string, double> stats;             // solver statistics (steps, rhs calls, ...)
  std::map<std::string, std::string> string_attrs; // free-form run information

  // Exact restart: the raw integrator state and its layout (empty: not written).
  std::vector<double> solver_state;
  StateLayout state_layout;
  double restart_time = 0.0;   // time of solver_state (normally == time)
  double restart_dt = 0.0;     // last step size, 0 if unknown
  long restart_step = 0;       // steps taken so far
  // The integrator's own restart data (IntegratorRestart: the leapfrog's cached
  // derivative and Courant step); empty for integrators that need none.
  std::vector<double> restart_derivative;  // /Restart/Derivative, size of solver_state
  double restart_courant_dt = 0.0;
  std::vector<double> restart_previous_derivative;  // /Restart/PreviousDerivative
  double restart_previous_dt = 0.0;

  std::size_t num_particles() const { return masses.size(); }
};

// Writes `path` atomically: the file is written as "<path>.tmp", synced and renamed; on any
// failure the temporary is removed and std::runtime_error names the path and the step
// ("snapshot PATH: cannot write dataset /PartType0/Coordinates: No space left on device
// (the disk is full)"); files already there are untouched and HDF5 stays usable. Field
// sizes are checked against n first.
void write_snapshot(const std::string& path, const Snapshot& snapshot);

// The restart arrays of a snapshot, borrowed: write_snapshot(path, snapshot, restart)
// writes these in place of the snapshot's solver_state, restart_derivative and
// restart_previous_derivative (which it ignores), so a run writes its state and the
// integrator's cache without copying them (3 state-sized copies at the output's memory
// peak with the leapfrog).
struct RestartArrays {
  std::span<const double> state, derivative, previous_derivative;
};
void write_snapshot(const std::string& path, const Snapshot& snapshot, const RestartArrays& restart);

// Reads a snapshot written by write_snapshot (or a GADGET-style file with the same
// names). Anything else, damaged or hostile, gets one std::runtime_error line "snapshot
// PATH: ..." naming what is wrong: truncated (X of Y bytes), a checksum mismatch (the
// dataset, or metadata), what is missing, a shape or stored size that does not fit; sizes
// are checked before anything is allocated, and HDF5 prints nothing.
Snapshot read_snapshot(const std::string& path);

// The same checks and errors, reading only the header and the restart scalars (time,
// stats, case, state_layout, step sizes): no particle data, solver_state and the
// derivatives stay empty (a distributed restart reads its rows: restart_rows.hpp).
Snapshot read_snapshot_header(const std::string& path);

// dir/snap_NNNN.h5 (index zero-padded to 4 digits; wider indices are written in full).
std::string snapshot_name(const std::string& dir, int index);

}  // namespace spmode
