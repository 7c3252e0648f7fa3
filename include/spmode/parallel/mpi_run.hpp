#pragma once
// A run over MPI ranks (docs/parallel.md): built with SPMODE_MPI (CMake's option, on
// where MPI is found). `mpirun -np K spmode run CASE.toml` splits the particles among K
// ranks; without mpirun (or with K = 1) the run is the serial one.
#include <memory>
#include <string>

#include "spmode/run/distribution.hpp"

namespace spmode::parallel {

// True when a launcher (Open MPI's mpirun, a PMI or PMIx launcher) started this process.
bool launched_by_mpi();

// MPI_Init_thread (funneled: OpenMP threads never call MPI) on construction, MPI_Finalize
// on destruction.
class MpiSession {
 public:
  MpiSession();
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }
  // Waits for every rank (a failed run's ranks, before they exit together).
  void barrier() const;
  // Ends every rank with `code` (an error only some ranks met: no collective is safe).
  [[noreturn]] void abort(int code) const;

 private:
  int rank_ = 0, size_ = 1;
};

// The distribution over MPI_COMM_WORLD; it also makes the integrators' vectors and error
// norms global (SUNDIALS' MPI+X vector) while it lives. It re-partitions the particles
// when more than rebalance_threshold of them lie outside their rank's Morton range at a
// halo rebuild (case keys parallel.rebalance, parallel.rebalance_threshold); 0: never.
// overlap: the halo's second stage (SPM) non-blocking, overlapped with the forces of the
// particles that read no ghost (case key parallel.overlap).
std::unique_ptr<RunDistribution> make_mpi_distribution(double rebalance_threshold, bool overlap);

// One line on the halo exchange of the distribution's right-hand side (collective; rank 0's
// string holds the totals): ranks, exchange stages, overlap, ghosts per owned particle,
// bytes per evaluation, rebuilds, re-partitions, and how the snapshots were written with the
// bytes rank 0 gathered for them.
std::string halo_summary(const RunDistribution& distribution);

}  // namespace spmode::parallel
