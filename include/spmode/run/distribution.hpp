#pragma once
// What run_case asks of a run spread over several processes (MPI ranks): the split of
// the particles, the right-hand side of this rank's share, the reductions of the outputs'
// diagnostics, the gathers of a snapshot written on rank 0, and the few collective decisions. The MPI implementation is in src/parallel/
// (include/spmode/parallel/mpi_run.hpp, docs/parallel.md); a serial run has none.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "spmode/core/rhs.hpp"
#include "spmode/core/scheme.hpp"
#include "spmode/run/diagnostics.hpp"

namespace spmode {

class RunDistribution : public DiagnosticsReduction {
 public:
  virtual ~RunDistribution() = default;
  virtual int ranks() const = 0;
  // Rank 0: it alone touches the output folder, the time series and the progress line.
  virtual bool root() const = 0;
  // Splits the particles of the global setup among the ranks by their positions (the
  // position block of the global state: n x dim values; every rank passes the same).
  virtual void split(const SchemeSetup& setup, std::span<const double> positions) = 0;
  // This rank's right-hand side after split: its own particles' state (the integrator's),
  // with the halo it needs from the other ranks inside. y: a global state whose positions
  // and this rank's rows are set (the other rows are not read).
  virtual std::unique_ptr<RightHandSide> make_rhs(const SchemeSetup& setup, const std::vector<double>& y) = 0;
  // This rank's entries of a global state-layout vector (a state, a derivative); empty stays empty.
  virtual std::vector<double> local_part(std::span<const double> global) const = 0;
  // The global state-layout vector on rank 0 from every rank's part (empty elsewhere, and
  // where every part is empty).
  virtual std::vector<double> gather(std::span<const double> local) const = 0;
  // A right-hand side on rank 0 holding the global layout, masses and fields of the last
  // evaluate() of the local one (for a snapshot written on rank 0; it cannot evaluate).
  virtual std::unique_ptr<RightHandSide> gather_fields(const RightHandSide& local) const = 0;
  // This rank's particles' global indices, ascending: the order of its state's rows and
  // fields, and their rows in a collectively written snapshot (snapshot_parallel.hpp).
  virtual std::span<const std::size_t> own_particles() const = 0;
  // After split: this rank's share of the rows in index order, [N r / K, N (r + 1) / K)
  // for rank r of K (a restart reads these: restart_load.hpp).
  virtual std::pair<std::size_t, std::size_t> index_order_rows() const = 0;
  // Rows of `w` values, this rank's index_order_rows() in index order, moved to the ranks
  // that own them: returns this rank's own particles' rows, in own_particles() order
  // (collective).
  virtual std::vector<double> from_index_order(std::span<const double> rows, std::size_t w) const = 0;
  // In place: each value becomes the XOR of every rank's (collective; checksums combined).
  virtual void xor_over_ranks(std::span<std::uint32_t> values) const = 0;
  // Whether any rank passes true.
  virtual bool any(bool mine) const = 0;
  // Whether the split has degraded so far that the particles should be split again (the
  // same answer on every rank; it changes only where the halo is rebuilt).
  virtual bool repartition_due() const { return false; }
  // Splits the particles again by their current positions and moves each, with its rows of
  // the state-layout vectors (this rank's state y first, then the integrator's cached
  // derivatives; an empty one stays empty), to its new rank: the vectors are replaced by
  // the new own particles' and make_rhs's right-hand side takes them (collective; at a
  // step boundary, with the integrator made anew after it: docs/parallel.md).
  virtual void repartition(std::span<std::vector<double>* const> vectors) { (void)vectors; }
};

}  // namespace spmode
