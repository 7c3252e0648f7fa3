#pragma once
// The stages of NeighbourList<D>::build and what they share. build() (neighbours.cpp)
// checks the particles and finds their bounds and the search radius, wraps the positions,
// lays the cell grid over them and picks the search; then either the cell list
// (cell_lists.cpp: rows, binning, the search, the transposition of its half lists) or the
// k-d tree (kd_tree_lists.cpp) writes the lists; build() keeps the skin state last.
// Private to src/neighbours/.
#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <ctime>
#include <memory>
#include <nanoflann.hpp>
#include <vector>

#include "neighbours/build_arena.hpp"
#include "neighbours/list_slots.hpp"
#include "neighbours/row_blocks.hpp"
#include "neighbours/simd/neighbour_rows_avx512.hpp"
#include "spmode/core/box.hpp"
#include "spmode/neighbours/neighbours.hpp"

namespace spmode::detail {

// Particle counts from which the searches and the skin check run in parallel.
inline constexpr std::size_t kParallelBuildMin = 2000;
// ... and from which the binning's loops do (bounds, wrap, keys, row sorts): a few ns per
// particle in all, while each parallel region wakes the other thread (with
// OMP_WAIT_POLICY=passive, microseconds), so that below this two threads are slower than one.
inline constexpr std::size_t kParallelBinningMin = 65536;
inline constexpr std::size_t kParallelSkinMin = 20000;
// Particles per call of the AVX-512 binning functions (binning_avx512.hpp): the blocks the
// parallel binning shares out.
inline constexpr std::size_t kBinBlock = 1024;

// The points of the tree: wrapped positions, particle-major (nanoflann dataset adaptor).
template <int D>
struct WrappedCloud {
  std::vector<double> points;
  std::size_t kdtree_get_point_count() const { return points.size() / D; }
  double kdtree_get_pt(std::uint32_t i, std::size_t d) const { return points[i * D + d]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const { return false; }
};

// Per thread, the cell search's buffers: the windows (the rows around the current one);
// for the current particle, the portable loop's coarse test of its candidates (d2: d^2 -
// (range + band)^2, r2: d^2, by candidate), the kept ones (kept: candidate number, pos:
// padded position) and the particle's whole list (full); the AVX-512 search's batch of up
// to kBatch particles: their lists and band candidates (band_q: padded position,
// band_window: window number), and the lists that outgrew their slots.
struct ThreadSearch {
  std::vector<std::uint32_t> overflow_who;  // the AVX-512 search: lists that outgrew their slot
  IndexBuffer overflow;                     // ... one after the other
  bool overflow_full = false;               // more outgrew theirs than the overflow takes
  std::vector<neighbour_rows::Window> slots;
  std::vector<double> d2, r2;
  std::vector<std::uint32_t> pos, kept, full;
  std::vector<std::uint32_t> batch_out[neighbour_rows::kBatch], band_q[neighbour_rows::kBatch],
      band_window[neighbour_rows::kBatch];
};

// The buffers of the searches, kept between builds (NeighbourList<D>::Tree).
template <int D>
struct SearchBuffers {
  using Metric = nanoflann::L2_Simple_Adaptor<double, WrappedCloud<D>, double, std::uint32_t>;
  using Index = nanoflann::KDTreeSingleIndexAdaptor<Metric, WrappedCloud<D>, D, std::uint32_t>;
  static constexpr std::size_t kLeafSize = 16;

  WrappedCloud<D> cloud;          // heap-stable: the index keeps a reference to it
  std::unique_ptr<Index> index;   // constructed at the first non-empty build, then rebuilt
  // Tree order: tree_order[p] is the particle at position p of the tree's point array.
  // After the build the points are stored in that order (leaves contiguous in memory).
  std::vector<std::uint32_t> tree_order;
  std::vector<double> scratch;              // wrapped points in particle order, then reused
  std::vector<double> x_sorted, h_sorted;   // the given x and h in tree order (exact filter)
  std::vector<std::uint32_t> counts;                        // neighbours per particle
  std::vector<std::uint32_t> lower;                         // ... of them below it (cell list)
  std::vector<std::size_t> local_start;                     // where a's list starts in that buffer
  std::vector<IndexBuffer> thread_lists;                    // per-thread (cell list: b > a only)
  std::size_t pairs_hint = 0;  // directed pairs of the last cell-list build
  std::vector<std::vector<std::uint32_t>> thread_candidates;

  // Cell list by rows: particles sorted by (row, bin of x_0) (cell_of, cell_start: keys + 1
  // entries), then by x_0 within a row (sorted_index, sorted_x0). Padded rows (row_start:
  // rows + 1 entries, row_home: first own particle of a row): x_0 with the ghost's image
  // shift, the other wrapped coordinates, h and particle index. The per-particle arrays of
  // these live in one block for the build only (build_arena.hpp): cell_of and
  // sorted_index, a page break, the padded rows (x_0, index; y, z, h or their float twins).
  BuildArena block;
  std::vector<double> sorted_x0;
  std::vector<std::uint32_t> row_order;  // sorted_index of the last build, kept (its scatter's order)
  std::vector<std::size_t> row_start, row_home;
  RowBlocks row_blocks;  // the search's rows shared among its team
  std::vector<std::uint32_t> list_thread;  // which thread's buffer holds a's list (cell list: its upper half)
  std::vector<std::uint32_t> cursor;       // the transposition: per thread, fill position in each list
  std::vector<std::uint32_t> block_start;  // thread t >= 1: a's neighbours below its block
  std::vector<ThreadSearch> thread_cells;
};

// One build's particles and what build() found of them: h_min, h_max, the largest |x| of
// any coordinate, the longest box side, the range support h_max + skin and the search
// radius (that range widened by a few round-offs of the coordinates), the team size.
template <int D>
struct BuildInput {
  const Box<D>& box;
  const double* x;  // n * D, as given (unwrapped allowed)
  const double* h;  // n
  std::size_t n;
  double support, skin;
  double h_min, h_max, coord_max, length_max, range, radius;
  int max_threads;
  bool parallel_binning;  // the binning's loops in parallel (n >= kParallelBinningMin)
};

// The cell grid: in each dimension floor(extent / radius) cells (at least 1) from origin,
// over the box (periodic) or the particles' extent (open).
template <int D>
struct CellGrid {
  std::array<std::size_t, D> cells{};
  std::array<double, D> origin{}, extent{};
  double cell_count = 1.0;
};

// When the search began (the end of the binning or the tree's construction) and when its
// lists' assembly did (the cell list).
struct StageClock {
  std::chrono::steady_clock::time_point search_start, assembly_start;
  std::clock_t search_cpu_start = 0;
  void start_search() {
    search_start = std::chrono::steady_clock::now();
    search_cpu_start = std::clock();
  }
};

// The cell list's lists, from tree.scratch (the wrapped positions) and tree.sorted_x0's
// memory (cell_lists.cpp). slots_known: the slots of the last build fit these particles.
// Returns whether the lists went into slots (the AVX-512 search) rather than packed.
template <int D>
bool build_cell_lists(const BuildInput<D>& in, const CellGrid<D>& grid, SearchBuffers<D>& tree,
                      ListArrays lists, bool slots_known, ListOrder order, NeighbourBuildTimings& timings,
                      StageClock& clock);

// The k-d tree's lists (packed, ascending), from tree.scratch (kd_tree_lists.cpp).
template <int D>
void build_tree_lists(const BuildInput<D>& in, SearchBuffers<D>& tree, ListArrays lists, StageClock& clock);

}  // namespace spmode::detail
