#pragma once
// Memory a run will need, estimated from the case alone (nothing is built), and the
// memory this machine has free: a run that would not fit is refused before it starts.
#include <optional>
#include <stdexcept>
#include <string>

#include "spmode/io/case.hpp"

namespace spmode {

struct MemoryEstimate {
  double particles = 0;           // as the scene will build them
  double bytes_per_particle = 0;  // state, integrator vectors, fields, neighbour lists
  double fixed_bytes = 0;         // program, libraries, runtime
  double bytes() const { return fixed_bytes + particles * bytes_per_particle; }
};

// An upper-bound model of a run's peak resident memory, calibrated against measured peak
// RSS (tests/test_memory_estimate.cpp checks it bounds and stays within 2x of the
// measurement for 1D, 2D and 3D, SPM and GSPM, each integrator).
MemoryEstimate estimate_run_memory(const CaseConfig& config);

// Memory available to this process: MemAvailable of /proc/meminfo, capped by a cgroup
// (v2 memory.max, v1 memory.limit_in_bytes) limit where one is set; nullopt if unknown.
std::optional<double> available_memory_bytes();

struct MemoryLimitError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Throws MemoryLimitError naming the estimate, its particles and the free memory when the
// estimate exceeds the available memory, unless `ignore` (the --ignore-memory-limit flag).
void check_memory_fits(const MemoryEstimate& estimate, bool ignore);

// "1.23 GiB"
std::string format_bytes(double bytes);

}  // namespace spmode
