// The MPI distribution of a run (include/spmode/parallel/mpi_run.hpp, docs/parallel.md):
// the Morton split, this rank's DistributedRhs, the diagnostics' reductions, and the gathers
// of a snapshot written on rank 0.
#include <mpi.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "parallel/decomposition.hpp"
#include "parallel/gathered_rhs.hpp"
#include "parallel/mpi_distributed_rhs.hpp"
#include "parallel/mpi_repartition.hpp"
#include "parallel/mpi_vector.hpp"
#include "spmode/parallel/mpi_run.hpp"

namespace spmode::parallel {

bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
    if (std::getenv(v)) return true;
  return false;
}

MpiSession::MpiSession() {
#if defined(__GLIBC__)
  // Each halo rebuild makes a new scheme over own + ghosts: glibc would hand its freed
  // arrays back to the kernel (munmap, heap trim) and the next scheme would fault the
  // pages in again. They stay in the heap instead: arrays up to 32 MiB (glibc's largest
  // mmap threshold), and no trimming (docs/parallel.md, "Scaling", has the gain).
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
  int provided = 0;
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}
MpiSession::~MpiSession() { MPI_Finalize(); }
void MpiSession::barrier() const { MPI_Barrier(MPI_COMM_WORLD); }
void MpiSession::abort(int code) const {
  std::fflush(nullptr);
  MPI_Abort(MPI_COMM_WORLD, code);
  std::abort();
}

namespace {

class MpiDistribution final : public RunDistribution {
 public:
  MpiDistribution(double rebalance_threshold, bool overlap) : rebalance_threshold_(rebalance_threshold), overlap_(overlap) {
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
    use_global_vectors(true);
  }
  ~MpiDistribution() override { use_global_vectors(false); }
  int ranks() const override { return size_; }
  bool root() const override { return rank_ == 0; }

  void split(const SchemeSetup& setup, std::span<const double> positions) override {
    global_ = layout_for(setup);
    const std::vector<int> owner = morton_owners(setup, positions, size_);
    ids_.assign(static_cast<std::size_t>(size_), {});
    for (std::size_t a = 0; a < owner.size(); ++a) ids_[static_cast<std::size_t>(owner[a])].push_back(a);
  }

  std::unique_ptr<RightHandSide> make_rhs(const SchemeSetup& setup, const std::vector<double>& y) override {
    if (ids_.empty()) throw std::logic_error("MpiDistribution::make_rhs before split");
    stats_ = std::make_shared<HaloStats>();
    geometry_ = setup;
    geometry_.masses.clear();
    geometry_.h0.clear();
    auto rhs = std::make_unique<DistributedRhs>(comm_, setup, y, ids_[static_cast<std::size_t>(rank_)], stats_, overlap_);
    rhs_ = rhs.get();
    return rhs;
  }

  bool repartition_due() const override {
    return rhs_ && rebalance_threshold_ > 0.0 && rhs_->misplaced_fraction() > rebalance_threshold_;
  }
  void repartition(std::span<std::vector<double>* const> vectors) override {
    parallel::repartition(comm_, geometry_, global_, ids_, *rhs_, vectors, *stats_);
  }

  std::vector<double> local_part(std::span<const double> global) const override {
    if (global.empty()) return {};
    const auto& mine = ids_[static_cast<std::size_t>(rank_)];
    StateLayout L = global_;
    L.n = mine.size();
    std::vector<double> out(L.size());
    for (int bi = 0; bi < kNumBlocks; ++bi) {
      const auto b = static_cast<Block>(bi);
      const std::size_t w = L.width(b);
      for (std::size_t k = 0; k < mine.size(); ++k)
        for (std::size_t c = 0; c < w; ++c) out[L.offset(b) + k * w + c] = global[global_.offset(b) + mine[k] * w + c];
    }
    return out;
  }

  std::vector<double> gather(std::span<const double> local) const override {
    unsigned long any = local.size();
    MPI_Allreduce(MPI_IN_PLACE, &any, 1, MPI_UNSIGNED_LONG, MPI_MAX, comm_);
    if (any == 0) return {};
    std::vector<double> out(root() ? global_.size() : 0);
    StateLayout mine = global_;
    mine.n = ids_[static_cast<std::size_t>(rank_)].size();
    for (int bi = 0; bi < kNumBlocks; ++bi) {
      const auto b = static_cast<Block>(bi);
      const std::size_t w = global_.width(b);
      if (w == 0) continue;
      const std::vector<double> block = gather_rows(local.subspan(mine.offset(b), mine.block_size(b)), w);
      if (root()) std::copy(block.begin(), block.end(), out.begin() + static_cast<std::ptrdiff_t>(global_.offset(b)));
    }
    return out;
  }

  std::unique_ptr<RightHandSide> gather_fields(const RightHandSide& local) const override {
    const ParticleFields& f = local.fields();
    ParticleFields g;
    for (auto [from, to] : {std::pair{&f.rho, &g.rho}, {&f.h, &g.h}, {&f.omega, &g.omega}, {&f.pressure, &g.pressure},
                            {&f.divb, &g.divb}, {&f.divb_err, &g.divb_err}, {&f.vsig, &g.vsig}})
      *to = gather_rows(*from, 1);
    std::vector<double> m = gather_rows(local.masses(), 1);
    if (!root()) return nullptr;
    return std::make_unique<GatheredRhs>(global_, std::move(m), std::move(g), local.courant_dt());
  }

  std::span<const std::size_t> own_particles() const override { return ids_[static_cast<std::size_t>(rank_)]; }

  void max_over_ranks(std::span<double> values) const override {
    MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_DOUBLE, MPI_MAX, comm_);
  }
  // Reduced on rank 0 and broadcast from it, so that every rank holds the same bits (the
  // blow-up check decides from them on every rank alike).
  void sum_over_ranks(std::span<double> values) const override {
    const int n = static_cast<int>(values.size());
    if (root()) MPI_Reduce(MPI_IN_PLACE, values.data(), n, MPI_DOUBLE, MPI_SUM, 0, comm_);
    else MPI_Reduce(values.data(), nullptr, n, MPI_DOUBLE, MPI_SUM, 0, comm_);
    MPI_Bcast(values.data(), n, MPI_DOUBLE, 0, comm_);
  }

  std::pair<std::size_t, std::size_t> index_order_rows() const override { return index_range(rank_); }

  // Both sides' rows are ascending in global index and the index ranges ascend with the
  // rank, so rows grouped by destination (sent) and by source (received) are already in
  // the receiver's own order.
  std::vector<double> from_index_order(std::span<const double> rows, std::size_t w) const override {
    const auto [first, end] = index_order_rows();
    if (rows.size() != (end - first) * w) throw std::logic_error("from_index_order: rows of another size");
    std::vector<int> owner(end - first);
    for (int r = 0; r < size_; ++r)
      for (std::size_t a : ids_[static_cast<std::size_t>(r)])
        if (a >= first && a < end) owner[a - first] = r;
    const auto K = static_cast<std::size_t>(size_);
    std::vector<int> send(K), recv(K), sdispl(K), rdispl(K);
    for (int o : owner) send[static_cast<std::size_t>(o)] += static_cast<int>(w);
    for (std::size_t a : ids_[static_cast<std::size_t>(rank_)]) recv[source_of(a)] += static_cast<int>(w);
    for (std::size_t r = 1; r < K; ++r) {
      sdispl[r] = sdispl[r - 1] + send[r - 1];
      rdispl[r] = rdispl[r - 1] + recv[r - 1];
    }
    std::vector<double> out_buf(rows.size());
    std::vector<int> at = sdispl;
    for (std::size_t k = 0; k < owner.size(); ++k) {
      auto& place = at[static_cast<std::size_t>(owner[k])];
      std::copy_n(rows.data() + k * w, w, out_buf.data() + place);
      place += static_cast<int>(w);
    }
    std::vector<double> mine(ids_[static_cast<std::size_t>(rank_)].size() * w);
    MPI_Alltoallv(out_buf.data(), send.data(), sdispl.data(), MPI_DOUBLE, mine.data(), recv.data(), rdispl.data(),
                  MPI_DOUBLE, comm_);
    return mine;
  }

  void xor_over_ranks(std::span<std::uint32_t> values) const override {
    MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_UINT32_T, MPI_BXOR, comm_);
  }

  bool any(bool mine) const override {
    int v = mine ? 1 : 0;
    MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_INT, MPI_LOR, comm_);
    return v != 0;
  }

  // The halo's counts of the last run (empty before one): kept after its right-hand side is gone.
  const HaloStats& halo_stats() const { return stats_ ? *stats_ : none_; }
  // The bytes rank 0 received from the other ranks in the outputs' gathers so far (0 where
  // every snapshot is written collectively: the diagnostics are reduced).
  double gathered_bytes() const { return gathered_bytes_; }
  MPI_Comm comm() const { return comm_; }

 private:
  // Rank r's rows in index order: [N r / K, N (r + 1) / K).
  std::pair<std::size_t, std::size_t> index_range(int r) const {
    const std::size_t n = global_.n, K = static_cast<std::size_t>(size_), rr = static_cast<std::size_t>(r);
    return {n * rr / K, n * (rr + 1) / K};
  }
  // The rank whose index range holds row a.
  std::size_t source_of(std::size_t a) const {
    std::size_t r = a * static_cast<std::size_t>(size_) / global_.n;  // a first guess, then the exact range
    while (r > 0 && a < index_range(static_cast<int>(r)).first) --r;
    while (a >= index_range(static_cast<int>(r)).second) ++r;
    return r;
  }

  // Per-particle rows of `w` values from every rank, in global particle order on rank 0.
  std::vector<double> gather_rows(std::span<const double> local, std::size_t w) const {
    std::vector<int> counts(static_cast<std::size_t>(size_)), displs(static_cast<std::size_t>(size_));
    int total = 0;
    for (int r = 0; r < size_; ++r) {
      counts[static_cast<std::size_t>(r)] = static_cast<int>(ids_[static_cast<std::size_t>(r)].size() * w);
      displs[static_cast<std::size_t>(r)] = total;
      total += counts[static_cast<std::size_t>(r)];
    }
    std::vector<double> by_rank(root() ? static_cast<std::size_t>(total) : 0);
    const int mine = static_cast<int>(local.size());
    if (mine != counts[static_cast<std::size_t>(rank_)] && mine != 0)
      throw std::logic_error("gather: rank " + std::to_string(rank_) + " holds " + std::to_string(mine) +
                             " values, not " + std::to_string(counts[static_cast<std::size_t>(rank_)]));
    MPI_Gatherv(local.data(), mine, MPI_DOUBLE, by_rank.data(), counts.data(), displs.data(), MPI_DOUBLE, 0, comm_);
    if (!root()) return {};
    gathered_bytes_ += static_cast<double>(total - mine) * sizeof(double);
    std::vector<double> out(global_.n * w);
    for (int r = 0; r < size_; ++r) {
      const auto& ids = ids_[static_cast<std::size_t>(r)];
      const double* src = by_rank.data() + displs[static_cast<std::size_t>(r)];
      for (std::size_t k = 0; k < ids.size(); ++k)
        for (std::size_t c = 0; c < w; ++c) out[ids[k] * w + c] = src[k * w + c];
    }
    return out;
  }

  MPI_Comm comm_ = MPI_COMM_WORLD;
  int rank_ = 0, size_ = 1;
  StateLayout global_;
  std::vector<std::vector<std::size_t>> ids_;  // per rank, its particles' global indices
  SchemeSetup geometry_;             // the run's box (no particles): for a re-split
  DistributedRhs* rhs_ = nullptr;    // make_rhs's, which the run owns
  double rebalance_threshold_ = 0.0;  // 0: no re-partitions
  bool overlap_ = false;              // the halo's second stage overlapped (DistributedRhs)
  std::shared_ptr<HaloStats> stats_;
  HaloStats none_;
  mutable double gathered_bytes_ = 0.0;  // rank 0's: gather_rows
};

}  // namespace

std::unique_ptr<RunDistribution> make_mpi_distribution(double rebalance_threshold, bool overlap) {
  return std::make_unique<MpiDistribution>(rebalance_threshold, overlap);
}

// How a distributed run writes its snapshots (docs/parallel.md, "Output").
#if defined(SPMODE_PARALLEL_HDF5)
constexpr const char* kSnapshotWrite = "collective";
#else
constexpr const char* kSnapshotWrite = "gathered";
#endif

std::string halo_summary(const RunDistribution& distribution) {
  const auto& d = dynamic_cast<const MpiDistribution&>(distribution);
  const HaloStats& s = d.halo_stats();
  // Sums over the ranks: owned, ghosts, rebuilds, bytes; the slowest rank's exchanges and seconds.
  double sums[4] = {double(s.owned), double(s.ghosts), double(s.rebuilds), s.bytes_received};
  double maxes[6] = {double(s.exchanges), s.exchange_seconds, s.rebuild_seconds, s.scheme_seconds, s.sync_seconds,
                     s.repartition_seconds};
  // Re-partitions (every rank makes each): the particles that changed rank and their bytes, summed.
  double moved[2] = {double(s.moved), s.repartition_bytes};
  MPI_Allreduce(MPI_IN_PLACE, sums, 4, MPI_DOUBLE, MPI_SUM, d.comm());
  MPI_Allreduce(MPI_IN_PLACE, maxes, 6, MPI_DOUBLE, MPI_MAX, d.comm());
  MPI_Allreduce(MPI_IN_PLACE, moved, 2, MPI_DOUBLE, MPI_SUM, d.comm());
  std::ostringstream line;
  line << "halo: ranks=" << d.ranks() << " stages=" << s.stages << " overlap=" << (s.overlap ? 1 : 0) << " ghosts=" << sums[1] << " ghost_fraction=" << sums[1] / sums[0]
       << " halo_bytes_per_rhs=" << (maxes[0] > 0 ? sums[3] / maxes[0] : 0.0) << " halo_rebuilds="
       << sums[2] / d.ranks() << " exchange_s=" << maxes[1] << " rebuild_s=" << maxes[2]
       << " scheme_s=" << maxes[3] << " sync_s=" << maxes[4] << " repartitions=" << s.repartitions
       << " moved=" << moved[0] << " repartition_bytes=" << moved[1] << " repartition_s=" << maxes[5]
       << " snapshot_write=" << kSnapshotWrite << " output_gather_bytes=" << d.gathered_bytes();
  return line.str();
}

}  // namespace spmode::parallel
