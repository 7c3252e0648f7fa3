#pragma once
// The right-hand side of one rank's particles (docs/parallel.md, "Halo"): the scheme runs
// on this rank's particles together with the ghosts, copies of the other ranks' particles
// within the halo margin of this rank's box, and only the own particles' derivatives,
// fields and Courant limit are kept (the ghosts are inactive there: SPM skips their
// forces, SchemeSetup::active). SPM (without the resistivity switch) runs in two stages:
// the ghosts' state rows come over, the scheme computes the own particles' densities and
// h, then the ghosts' (h, rho, Omega) come from their owners (SpmHaloHook), from which the
// scheme derives their P, c_f, B, ... before the force pass; the margin is one support. Otherwise
// (GSPM, the switch) one stage: the ghosts' whole state rows, and a margin of 2 or 3
// supports. SPM's max_stress sigma (the largest tensile stress of all particles) is
// reduced over the ranks through the hook; the one-stage path has no such hook and
// refuses it. The ghost set (and with it the scheme over own + ghosts) is rebuilt when the
// particles have moved, or h has grown, so far that the margin might miss one.
#include <mpi.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "parallel/decomposition.hpp"
#include "schemes/spm/spm_rhs.hpp"
#include "spmode/core/rhs.hpp"
#include "spmode/core/scheme.hpp"

namespace spmode::parallel {

// Halo work of one rank so far.
struct HaloStats {
  std::size_t owned = 0, ghosts = 0;  // the current halo
  std::size_t rebuilds = 0, exchanges = 0;
  int stages = 1;                     // exchanges per evaluation: 1 (whole rows) or 2 (SPM)
  bool overlap = false;               // the second stage overlapped with the interior forces
  double bytes_received = 0.0;        // ghost rows (both stages) over all evaluations
  double exchange_seconds = 0.0;      // packing, MPI_Alltoallv (waiting included), unpacking
  double rebuild_seconds = 0.0;       // halo builds with their scheme's construction
  double scheme_seconds = 0.0;        // the scheme's evaluations over own + ghosts
  double sync_seconds = 0.0;          // the evaluations' small reductions (waiting included)
  // Re-partitions (mpi_repartition.hpp): how many, the particles that changed rank, their
  // rows' bytes, and the time (the positions' gather, the split, the migration, the new halo).
  std::size_t repartitions = 0, moved = 0;
  double repartition_bytes = 0.0, repartition_seconds = 0.0;
};

class DistributedRhs final : public RightHandSide, private SpmHaloHook {
 public:
  // global: the whole setup; y: the whole state; ids: this rank's particles (ascending);
  // stats: where the halo's work is counted (shared, so the counts outlive the run's
  // right-hand side for the summary line); overlap: with two stages, the second one's
  // messages non-blocking while the forces of the own particles with only own neighbours
  // are computed (case key parallel.overlap).
  DistributedRhs(MPI_Comm comm, const SchemeSetup& global, const std::vector<double>& y, std::vector<std::size_t> ids,
                 std::shared_ptr<HaloStats> stats, bool overlap = false);
  const StateLayout& layout() const override { return layout_; }
  int evaluate(double t, const double* y, double* ydot) override;
  double courant_dt() const override { return courant_dt_; }
  const std::string& last_error() const override { return error_; }
  const ParticleFields& fields() const override { return fields_; }
  std::span<const double> masses() const override { return masses_; }
  NeighbourWork neighbour_work() const override;

  // The own particles' initial and last h (masses: masses()).
  const std::vector<double>& own_h0() const { return h0_; }
  const std::vector<double>& own_h() const { return h_; }
  // The share of all particles whose Morton key, at the last halo build, lay outside the
  // key range their rank owned at the split (the same on every rank).
  double misplaced_fraction() const { return misplaced_; }
  // A new set of own particles (a re-partition): their global indices (ascending), masses,
  // initial and last h and state y (this layout with n = ids.size()); the halo is rebuilt
  // for them (collective).
  void reassign(std::vector<std::size_t> ids, std::vector<double> masses, std::vector<double> h0,
                std::vector<double> h, const double* y);

 private:
  void set_key_range(const double* y);
  double global_misplaced(const double* y) const;
  void build_halo(const double* y);
  bool halo_covers(const double* y);
  bool covers(double h_max) const;
  double halo_hops() const;
  void exchange(const double* y);
  // The second stage (SpmHaloHook): the own records out, the ghosts' in; before it
  // max_stress's sigma, the largest over the ranks.
  double max_stress(double own_tensile) override;
  int begin(const SpmRhs& scheme) override;
  int finish(SpmRhs& scheme) override;
  bool overlap() const override { return overlap_; }
  void post_records(std::size_t w);
  void wait_records();
  void alltoallv(const double* out, double* in, std::size_t w) const;
  struct Outcome { int code; double h_max, courant_dt; };
  Outcome global_outcome(int rc);
  void keep_own(const double* ydot_inner, double* ydot);
  double local_h_max() const;

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  SchemeSetup setup_;               // the global setup's box and physics (no particles)
  double mean_h0_ = 0.0;            // of the global setup: its neighbour skin
  double support_ = 2.0;
  bool two_stage_ = false;          // SPM without the resistivity switch
  bool overlap_ = false;
  bool stage_two_ran_ = false;      // in this evaluation (a failed scheme skips it)
  bool stress_reduced_ = false;     // max_stress's sigma, in this evaluation (likewise)
  std::vector<std::size_t> ids_;    // own particles' global indices, ascending
  StateLayout layout_;
  std::vector<double> masses_, h0_, h_;  // own: masses, initial and last h
  std::uint64_t key_lo_ = 0, key_hi_ = 0;  // the own Morton keys' range at the split
  double misplaced_ = 0.0;
  // The halo: per peer rank, the own particles it gets and the number of ghosts it sends.
  std::vector<std::vector<std::size_t>> send_;
  std::vector<int> send_counts_, recv_counts_, send_displs_, recv_displs_;
  std::vector<std::size_t> slot_of_own_, slot_of_ghost_;  // places in the scheme's state
  std::vector<double> x_built_;     // own positions at the halo's build
  double moved_ = 0.0;              // the largest displacement since then, over all ranks
  double margin_ = 0.0;
  std::unique_ptr<RightHandSide> inner_;
  std::vector<double> record_out_, record_in_;  // the second stage's records
  std::vector<MPI_Request> requests_;
  StateLayout inner_layout_;
  std::vector<double> inner_y_, inner_ydot_, send_buf_, recv_buf_;
  NeighbourWork past_work_;         // of the schemes of earlier halos
  ParticleFields fields_;
  double courant_dt_ = 0.0;
  std::string error_;
  std::shared_ptr<HaloStats> stats_;
};

}  // namespace spmode::parallel
