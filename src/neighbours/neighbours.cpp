// Neighbour lists: a cell list (default) or a nanoflann k-d tree over wrapped positions,
// the exact pair filter shared with the brute-force twin. See neighbours.hpp for the pair
// criterion and the skin rule (S).
// Comparisons and max() in the vector loops may become selects: no FP traps are enabled.
#pragma GCC optimize("no-trapping-math")
#include "spmode/neighbours/neighbours.hpp"

#include <omp.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <exception>
#include <limits>
#include <memory>
#include <nanoflann.hpp>
#include <stdexcept>
#include <string>
#include <utility>

#include "neighbours/simd/binning_avx512.hpp"
#include "neighbours/build_arena.hpp"
#include "neighbours/simd/neighbour_rows_avx512.hpp"
#include "neighbours/row_blocks.hpp"
#include "neighbours/simd/sort_list_avx512.hpp"

namespace spmode {

namespace {

// Particle counts from which the build searches and the skin check run in parallel.
constexpr std::size_t kParallelBuildMin = 2000;
// ... and from which the binning's loops do (bounds, wrap, keys, row sorts): they took
// ~10-25 ns per particle in all (6-7 on the pulse since Round 10), and with
// OMP_WAIT_POLICY=passive each parallel region wakes the other thread (bench_omp_regions:
// 11-14 us a region on the Zen 5 VM), so that at 10^4 particles two threads took 3x longer
// than one (docs/performance.md, Round 8).
constexpr std::size_t kParallelBinningMin = 65536;
constexpr std::size_t kParallelSkinMin = 20000;
// Particles per call of the AVX-512 binning functions (binning_avx512.hpp): the blocks the
// parallel binning shares out. (Unused without the AVX-512 code.)
[[maybe_unused]] constexpr std::size_t kBinBlock = 1024;
// Bins per search radius in the dimensions >= 1 of the cell list (its rows). 1: 3^(D-1)
// windows per particle; 2 (Round 3) gave 5^(D-1) shorter windows, fewer candidates, but
// more per-window cost, which the AVX-512 search made dominant (docs/performance.md, Round
// 4; Round 10: 2 ran 19 % fewer instructions, but was slower on 2 threads and in the fast state).
constexpr std::size_t kRowSplit = 1;

// |r_ab|^2 at the minimum image, from the positions as given (unwrapped is fine).
template <int D>
double separation_sq(const Box<D>& box, const double* xa, const double* xb) {
  double dx[D];
  for (int d = 0; d < D; ++d) dx[d] = xa[d] - xb[d];
  box.min_image(dx);
  double r2 = 0.0;
  for (int d = 0; d < D; ++d) r2 += dx[d] * dx[d];
  return r2;
}

// The pair criterion |r_ab| < support * max(h_a, h_b) + skin, the one definition both the
// tree and the brute force use.
template <int D>
inline bool is_pair(const Box<D>& box, const double* xa, const double* xb, double ha, double hb,
                    double support, double skin) {
  const double range = support * std::max(ha, hb) + skin;
  return separation_sq<D>(box, xa, xb) < range * range;
}

// The sizes of the arrays: n particles, each with D coordinates and one h.
template <int D>
std::size_t check_sizes(std::span<const double> x, std::span<const double> h, const std::string& w) {
  if (x.size() % D != 0)
    throw std::invalid_argument(w + ": positions have " + std::to_string(x.size()) +
                                " entries, not a multiple of the dimension " + std::to_string(D));
  const std::size_t n = x.size() / D;
  if (h.size() != n)
    throw std::invalid_argument(w + ": " + std::to_string(n) + " particles but " +
                                std::to_string(h.size()) + " smoothing lengths");
  if (n > std::numeric_limits<std::uint32_t>::max())
    throw std::invalid_argument(w + ": " + std::to_string(n) +
                                " particles exceed the 32-bit neighbour index");
  return n;
}

// Every h finite and > 0, every coordinate finite; else throws, naming the first particle.
template <int D>
void check_values(std::span<const double> x, std::span<const double> h, const std::string& w) {
  for (std::size_t a = 0; a < h.size(); ++a) {
    if (!(std::isfinite(h[a]) && h[a] > 0.0))
      throw std::invalid_argument(w + ": particle " + std::to_string(a) +
                                  " has smoothing length h = " + std::to_string(h[a]) +
                                  " (must be finite and > 0)");
    for (int d = 0; d < D; ++d)
      if (!std::isfinite(x[a * D + d]))
        throw std::invalid_argument(w + ": particle " + std::to_string(a) +
                                    " has a non-finite position component x[" +
                                    std::to_string(d) + "]");
  }
}

template <int D>
std::size_t check_particles(std::span<const double> x, std::span<const double> h,
                            const char* where) {
  const std::size_t n = check_sizes<D>(x, h, where);
  check_values<D>(x, h, where);
  return n;
}

// The points of the tree: wrapped positions, particle-major (nanoflann dataset adaptor).
template <int D>
struct WrappedCloud {
  std::vector<double> points;
  std::size_t kdtree_get_point_count() const { return points.size() / D; }
  double kdtree_get_pt(std::uint32_t i, std::size_t d) const { return points[i * D + d]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const { return false; }
};

using detail::IndexBuffer;

// Frees a container's memory (clear() would keep its capacity).
template <class V>
void release(V& v) {
  V().swap(v);
}

// Room for at least `size` entries, growing by a quarter (not std::vector's doubling: the
// buffers hold half of all the lists while the CSR is assembled, so their spare capacity
// counts at the build's memory peak).
void grow(IndexBuffer& buffer, std::size_t size) {
  buffer.reserve(std::max(size, buffer.capacity() + buffer.capacity() / 4 + 1024));
}

// Slots. The AVX-512 cell list sorts (ListOrder::as_found: copies) each list
// (sort_list_avx512.hpp) straight into its slot of indices_, in particle order, so that
// the RHS reads the lists as one stream and no transposition or copy is needed. A layout
// (the first build, a new particle count, or lists grown past what the overflow takes)
// gives each list slot_size(its count) entries: a list changes by a few entries between
// builds. A list that outgrows its slot waits in its thread's overflow buffer;
// settle_slots then grows those slots in place. Slots that
// hold more than the layout's room plus 1/16 of the entries in all are shrunk. So the
// array holds 1/32 of its entries and 2 per list spare, 1/16 more at most before a shrink
// (the pulse: 68 entries in slots of 72, +6 %, 16 B per particle).
constexpr std::size_t slot_size(std::size_t count) { return count + count / 32 + 2; }
constexpr std::uint32_t kOverflowed = 0x80000000u;  // count_ flag during a build: a's list waits

// The first layout (or a new particle count): a slot of slot_size for each count.
void lay_out_slots(std::vector<std::size_t>& slot, const std::vector<std::uint32_t>& count,
                   IndexBuffer& indices) {
  const std::size_t n = count.size();
  slot.resize(n + 1);
  slot[0] = 0;
  for (std::size_t a = 0; a < n; ++a) slot[a + 1] = slot[a] + slot_size(count[a]);
  if (slot[n] > indices.capacity() || indices.capacity() > 2 * slot[n] + 4096) {
    release(indices);  // (not copied: nothing in it is kept; a much larger one given back)
    indices.reserve(slot[n] + slot[n] / 16);
  }
  indices.resize(slot[n]);
}

// The packed layout of the portable search and the k-d tree: each slot exactly its list
// (counts), copied to count. More pairs than the array's memory holds: freed first (a
// resize would hold the old and the new array at once).
void lay_out_packed(std::vector<std::size_t>& slot, std::vector<std::uint32_t>& count,
                    const std::vector<std::uint32_t>& counts, IndexBuffer& indices) {
  const std::size_t n = counts.size();
  slot.assign(n + 1, 0);
  for (std::size_t a = 0; a < n; ++a) {
    slot[a + 1] = slot[a] + counts[a];
    count[a] = counts[a];
  }
  if (slot[n] > indices.capacity()) release(indices);
  indices.resize(slot[n]);
}

// After a search into the slots: a list that outgrew its slot (count flagged, the list in
// its thread's overflow buffer, in the order of overflow_who) gets slot_size, every other
// slot keeps its size, so every slot starts at or after where it did and the lists move
// up from the last down, in place. Then, if the slots hold more than slot_size's room
// plus 1/16 of the entries in all, each shrinks to min(its size, slot_size), so that they
// start at or before where they did and the lists move down from the first up. Returns
// false, and changes nothing, where the grown slots would not fit the array's capacity
// (the caller then lays them out afresh and searches again: a reallocation would hold
// two copies). `moved`: set when a list moved.
template <class Threads>
bool settle_slots(std::vector<std::size_t>& slot, std::vector<std::uint32_t>& count, IndexBuffer& indices,
                  Threads& threads, bool& moved) {
  const std::size_t n = count.size();
  bool waiting = false;
  for (auto& c : threads) waiting |= !c.overflow_who.empty();
  if (waiting) {
    std::vector<std::size_t> fresh(n + 1);
    fresh[0] = 0;
    for (std::size_t a = 0; a < n; ++a) {
      const std::size_t size = slot[a + 1] - slot[a];
      fresh[a + 1] = fresh[a] + ((count[a] & kOverflowed) ? std::max(size, slot_size(count[a] & ~kOverflowed)) : size);
    }
    if (fresh[n] > indices.capacity()) return false;
    indices.resize(fresh[n]);
    for (std::size_t a = n; a-- > 0;)
      if (!(count[a] & kOverflowed) && fresh[a] != slot[a])
        std::memmove(indices.data() + fresh[a], indices.data() + slot[a], count[a] * sizeof(std::uint32_t));
    for (auto& c : threads) {
      const std::uint32_t* from = c.overflow.data();
      for (std::uint32_t a : c.overflow_who) {
        count[a] &= ~kOverflowed;
        std::copy_n(from, count[a], indices.data() + fresh[a]);
        from += count[a];
      }
      release(c.overflow_who);
      release(c.overflow);
    }
    slot.swap(fresh);
    moved = true;
  }
  std::size_t total = 0, fit = 0;
  for (std::size_t a = 0; a < n; ++a) {
    total += count[a];
    fit += slot_size(count[a]);
  }
  if (slot[n] > fit + total / 16) {
    std::size_t at = 0;
    for (std::size_t a = 0; a < n; ++a) {
      const std::size_t size = std::min(slot[a + 1] - slot[a], slot_size(count[a]));
      if (at != slot[a]) std::memmove(indices.data() + at, indices.data() + slot[a], count[a] * sizeof(std::uint32_t));
      slot[a] = at;
      at += size;
    }
    slot[n] = at;
    indices.resize(at);
    moved = true;
  }
  return true;
}

// nanoflann result set that keeps the indices only (the distances are recomputed exactly).
struct IndexCollector {
  double radius_sq;
  std::vector<std::uint32_t>& out;
  void init() {}
  void clear() {}
  std::size_t size() const { return out.size(); }
  bool full() const { return true; }
  double worstDist() const { return radius_sq; }
  bool addPoint(double dist_sq, std::uint32_t index) {
    if (dist_sq < radius_sq) out.push_back(index);
    return true;
  }
};

// Appends to `out` every tree point closer than `radius` to `query`. nanoflann's L2
// metrics take and report SQUARED distances; this is the one place that knows it.
template <class Index>
void append_points_within(const Index& index, const double* query, double radius,
                          std::vector<std::uint32_t>& out) {
  IndexCollector collector{radius * radius, out};
  index.findNeighbors(collector, query, nanoflann::SearchParams(32, 0.0f, false));
}

}  // namespace

template <int D>
struct NeighbourList<D>::Tree {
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
  detail::BuildArena block;
  std::vector<double> sorted_x0;
  std::vector<std::uint32_t> row_order;  // sorted_index of the last build, kept (its scatter's order)
  std::vector<std::size_t> row_start, row_home;
  detail::RowBlocks row_blocks;  // the search's rows shared among its team
  std::vector<std::uint32_t> list_thread;  // which thread's buffer holds a's list (cell list: its upper half)
  std::vector<std::uint32_t> cursor;       // the transposition: per thread, fill position in each list
  std::vector<std::uint32_t> block_start;  // thread t >= 1: a's neighbours below its block
  using Slot = neighbour_rows::Window;
  // Per thread: the rows around the current one; for the current particle, the coarse test
  // of its candidates (d2: d^2 - (range + band)^2, r2: d^2, by candidate), and the kept ones
  // (kept: candidate number, pos: padded position), the particle's whole list (full); the
  // AVX-512 search's batch of up to kBatch particles: their lists and band candidates
  // (band_q: padded position, band_window: window number).
  struct Candidates {
    std::vector<std::uint32_t> overflow_who;  // the AVX-512 search: lists that outgrew their slot
    IndexBuffer overflow;                     // ... one after the other
    bool overflow_full = false;               // more outgrew theirs than the overflow takes
    std::vector<Slot> slots;
    std::vector<double> d2, r2;
    std::vector<std::uint32_t> pos, kept, full;
    std::vector<std::uint32_t> batch_out[neighbour_rows::kBatch], band_q[neighbour_rows::kBatch],
        band_window[neighbour_rows::kBatch];
  };
  std::vector<Candidates> thread_cells;
};

template <int D>
NeighbourList<D>::NeighbourList(const Box<D>& box, double support, double skin)
    : box_(box), support_(support), skin_(skin), tree_(std::make_unique<Tree>()) {
  box_.validate();
  if (!(std::isfinite(support) && support > 0.0))
    throw std::invalid_argument("NeighbourList: support must be finite and > 0, got " +
                                std::to_string(support));
  if (!(std::isfinite(skin) && skin >= 0.0))
    throw std::invalid_argument("NeighbourList: skin must be finite and >= 0, got " +
                                std::to_string(skin));
}

template <int D>
NeighbourList<D>::~NeighbourList() = default;
template <int D>
NeighbourList<D>::NeighbourList(NeighbourList&&) noexcept = default;
template <int D>
NeighbourList<D>& NeighbourList<D>::operator=(NeighbourList&&) noexcept = default;

template <int D>
void NeighbourList<D>::build(std::span<const double> x, std::span<const double> h) {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  const std::clock_t c0 = std::clock();
  const char* const where = "NeighbourList::build";
  const std::size_t n = check_sizes<D>(x, h, where);
  Tree& tree = *tree_;
  // The binning's loops in parallel from kParallelBinningMin particles, the search from
  // kParallelBuildMin.
  const bool parallel_binning = n >= kParallelBinningMin;

  // Search radius: every pair has |r_ab| < support*max(h_a,h_b) + skin <= support*h_max + skin.
  // The search sees wrapped positions, the filter the given ones, so widen the radius by a
  // few round-offs of the coordinates; the exact filter removes the extra candidates.
  // The same pass checks the values (check_values names the first bad one).
  double h_max = 0.0, h_min = std::numeric_limits<double>::infinity(), coord_max = 0.0;
  int bad = 0;
  constexpr double kFiniteMax = std::numeric_limits<double>::max();
  // (AVX-512 in blocks of kBinBlock particles: the same values)
#if SPMODE_HAVE_AVX512_PATH
  if (simd::cpu_has_avx512()) {
#pragma omp parallel for reduction(max : h_max, coord_max) reduction(min : h_min) reduction(| : bad) if (parallel_binning)
    for (std::size_t a0 = 0; a0 < n; a0 += kBinBlock) {
      const neighbour_rows::Bounds b =
          neighbour_rows::bounds_avx512<D>(x.data() + a0 * D, h.data() + a0, std::min(kBinBlock, n - a0));
      h_max = std::max(h_max, b.h_max);
      h_min = std::min(h_min, b.h_min);
      coord_max = std::max(coord_max, b.coord_max);
      bad |= b.bad;
    }
  } else
#endif
  {
#pragma omp parallel for reduction(max : h_max, coord_max) reduction(min : h_min) reduction(| : bad) if (parallel_binning)
    for (std::size_t a = 0; a < n; ++a) {
      bad |= !(h[a] > 0.0 && h[a] <= kFiniteMax);
      h_max = std::max(h_max, h[a]);
      h_min = std::min(h_min, h[a]);
      for (int d = 0; d < D; ++d) {
        const double c = std::abs(x[a * D + d]);
        bad |= !(c <= kFiniteMax);
        coord_max = std::max(coord_max, c);
      }
    }
  }
  if (bad) check_values<D>(x, h, where);  // (throws)
  double length_max = 0.0;
  for (int d = 0; d < D; ++d) length_max = std::max(length_max, box_.length(d));
  const double range = support_ * h_max + skin_;
  const double eps = std::numeric_limits<double>::epsilon();
  const double radius = range * (1.0 + 1e-12) + 64.0 * eps * (coord_max + length_max);
  for (int d = 0; d < D; ++d) {
    if (box_.periodic[d] && !(box_.length(d) > 2.0 * radius))
      throw std::invalid_argument(
          "NeighbourList::build: periodic box length " + std::to_string(box_.length(d)) +
          " in dimension " + std::to_string(d) + " must exceed twice the search radius " +
          std::to_string(range) + " (support * h_max + skin = " + std::to_string(support_) +
          " * " + std::to_string(h_max) + " + " + std::to_string(skin_) + ")");
  }
  // The previous lists are rebuilt below (their memory is reused). Past the checks of the
  // arguments above (which leave the last lists as they were), until the build completes
  // the list reads as unbuilt (size 0, needs_rebuild), also if it throws. The
  // skin state's memory (32 B per particle in 3D) holds the wrapped positions and the
  // cell list's x_0 through the search and then the new skin state: pages already
  // touched, where fresh ones would cost a fault each (docs/performance.md, Rounds 6-7).
  n_ = 0;
  total_pairs_ = 0;
  const bool slots_known = slots_valid_ && slot_.size() == n + 1;  // else the AVX-512 search counts first
  slots_valid_ = false;
  bool built_into_slots = false;  // this build: the AVX-512 search, into the slots
  timings_.searches = 0;
  timings_.lists_moved = false;
  tree.scratch.swap(x0_);
  tree.sorted_x0.swap(h0_);
  const bool parallel = n >= kParallelBuildMin;
  const int max_threads = parallel ? std::max(1, omp_get_max_threads()) : 1;

  // Wrapped positions (with AVX-512 in blocks of 1024 particles, the same bits).
  tree.scratch.resize(n * D);
#if SPMODE_HAVE_AVX512_PATH
  if (simd::cpu_has_avx512()) {
#pragma omp parallel for if (parallel_binning)
    for (std::size_t a0 = 0; a0 < n; a0 += kBinBlock)
      neighbour_rows::wrap_avx512<D>(box_, x.data() + a0 * D, std::min(kBinBlock, n - a0) * D,
                                     tree.scratch.data() + a0 * D);
  } else
#endif
  {
#pragma omp parallel for if (parallel_binning)
    for (std::size_t a = 0; a < n; ++a)
      for (int d = 0; d < D; ++d) tree.scratch[a * D + d] = box_.wrap(x[a * D + d], d);
  }

  // The cell grid: in each dimension floor(extent / radius) cells (at least 1), so a cell
  // is at least one search radius wide and every neighbour lies in the 3^D cells around a
  // particle's own. Periodic: the box; open: the particles' extent.
  std::array<std::size_t, D> cells{};
  std::array<double, D> origin{}, extent{};
  double cell_count = 1.0;
  for (int d = 0; d < D; ++d) {
    if (box_.periodic[d]) {
      origin[d] = box_.lo[d];
      extent[d] = box_.length(d);
    } else {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (std::size_t a = 0; a < n; ++a) {
        lo = std::min(lo, tree.scratch[a * D + d]);
        hi = std::max(hi, tree.scratch[a * D + d]);
      }
      origin[d] = n > 0 ? lo : 0.0;
      extent[d] = n > 0 ? hi - lo : 0.0;
    }
    const double m = std::floor(extent[d] / (radius * (1.0 + 1e-9)));
    cells[d] = m >= 1.0 ? static_cast<std::size_t>(std::min(m, 1e9)) : 1;
    cell_count *= double(cells[d]);
  }
  // More cells than a few per particle: sparse, or an outlier far out in an open dimension.
  const double cell_cap = 4.0 * double(n) + 64.0;
  NeighbourSearch search = search_;
  if (search == NeighbourSearch::automatic)
    search = cell_count <= cell_cap ? NeighbourSearch::cells : NeighbourSearch::kd_tree;
  if (search == NeighbourSearch::cells)
    while (cell_count > cell_cap) {  // forced cells: coarsen (wider cells stay correct)
      cell_count = 1.0;
      for (int d = 0; d < D; ++d) {
        cells[d] = std::max<std::size_t>(1, cells[d] / 2);
        cell_count *= double(cells[d]);
      }
    }
  last_search_ = search;

  count_.resize(n);
  // (each by its own size: a build that threw between these may have left them unequal)
  const std::size_t team_max = static_cast<std::size_t>(max_threads);
  if (tree.thread_lists.size() < team_max) tree.thread_lists.resize(team_max);
  if (tree.thread_candidates.size() < team_max) tree.thread_candidates.resize(team_max);
  if (tree.thread_cells.size() < team_max) tree.thread_cells.resize(team_max);
  const Box<D>& box = box_;
  const double support = support_, skin = skin_;
  std::clock_t c1;
  clock::time_point t1, t_assembly;

  if (search == NeighbourSearch::cells) {
    // Rows. Dimension 0 is continuous: the particles of a row are sorted by x_0. Every other
    // dimension d has fine[d] = kRowSplit * cells[d] bins (one when the extent is below a
    // radius), at least radius / kRowSplit wide; a row is one bin in each of them. Periodic in dimension 0:
    // each row is padded on both sides with its particles within `pad` of the far face,
    // shifted by -+L, so the x-window of any particle is one contiguous range.
    std::array<std::size_t, D> fine{};
    std::array<double, D> width{}, inv_width{};
    for (int d = 0; d < D; ++d) {
      const double m = std::floor(double(kRowSplit) * extent[d] / (radius * (1.0 + 1e-9)));
      fine[d] = std::max<std::size_t>(
          1, std::min<std::size_t>(kRowSplit * cells[d], m >= 1.0 ? static_cast<std::size_t>(std::min(m, 2e9)) : 1));
      width[d] = extent[d] / double(fine[d]);
      inv_width[d] = extent[d] > 0.0 ? double(fine[d]) / extent[d] : 0.0;
    }
    // Dimension 0, continuous within a row, is binned for the sort only: bins of ~2 particles
    // where the particles spread evenly (a radius wide, they held ~16) leave the insertion
    // sort below little to reorder.
    if (extent[0] > 0.0) {
      double rows = 1.0;
      for (int d = 1; d < D; ++d) rows *= double(fine[d]);
      const double m0 = std::min(std::floor(0.5 * double(n) / rows), 2e9);
      if (m0 > double(fine[0])) {
        fine[0] = static_cast<std::size_t>(m0);
        width[0] = extent[0] / double(fine[0]);
        inv_width[0] = double(fine[0]) / extent[0];
      }
    }
    auto key_count = [&] {
      double k = 1.0;
      for (int d = 0; d < D; ++d) k *= double(fine[d]);
      return k;
    };
    // The keys are 32-bit: wider bins (still exact) where a huge sparse grid would overflow.
    for (int d = 0; key_count() > 4e9; d = (d + 1) % D) {
      fine[d] = std::max<std::size_t>(1, fine[d] / 2);
      width[d] = extent[d] / double(fine[d]);
      inv_width[d] = extent[d] > 0.0 ? double(fine[d]) / extent[d] : 0.0;
    }
    std::size_t n_rows = 1;
    for (int d = 1; d < D; ++d) n_rows *= fine[d];
    const std::size_t f0 = fine[0];
    const std::size_t n_keys = n_rows * f0;
    // Counting sort by (row, bin of x_0), stable; then insertion sort of each row by x_0
    // (it only reorders within a bin of ~2 particles).
    // One block for the sort's arrays, the keys' starts and the padded rows (their size is
    // known only once the ghosts are counted: room for the most, 2 per particle in a periodic
    // dimension 0; the room never touched costs no memory). The sort's pages go back before
    // the search.
    const bool wrap0 = box.periodic[0];
    detail::BuildArena& block = tree.block;
    {
      const std::size_t sort_bytes = 2 * (n + n_keys) * sizeof(std::uint32_t) + 4 * 64;
      const std::size_t row_entry = sizeof(double) + sizeof(std::uint32_t) + D * sizeof(double);  // the most
      const std::size_t row_pieces = (n_rows + 8) * row_entry + (D + 3) * 64;
      block.reserve(sort_bytes + (wrap0 ? 3 * n : n) * row_entry + row_pieces,
                    sort_bytes + n * row_entry + row_pieces);
    }
    std::uint32_t* const cell_of = block.take<std::uint32_t>(n);
    std::uint32_t* const order = block.take<std::uint32_t>(n);  // sorted_index
    std::uint32_t* const key_cursor = block.take<std::uint32_t>(n_keys);
    block.page_break();
    std::uint32_t* const cell_start = block.take<std::uint32_t>(n_keys + 1);  // (read by the search)
    std::fill_n(cell_start, n_keys + 1, 0u);
#if SPMODE_HAVE_AVX512_PATH
    if (simd::cpu_has_avx512()) {
#pragma omp parallel for if (parallel_binning)
      for (std::size_t a0 = 0; a0 < n; a0 += kBinBlock)
        neighbour_rows::cell_keys_avx512<D>(tree.scratch.data() + a0 * D, std::min(kBinBlock, n - a0),
                                            origin.data(), inv_width.data(), fine.data(), cell_of + a0);
    } else
#endif
    {
#pragma omp parallel for if (parallel_binning)
      for (std::size_t a = 0; a < n; ++a) {
        std::size_t id = 0;
        for (int d = D - 1; d >= 0; --d) {
          // (clamped in double, then a signed conversion: the unsigned one of the baseline
          // target is a branch, and fine[d] - 1 < 2^32 is exact in double)
          const double f = (tree.scratch[a * D + d] - origin[d]) * inv_width[d];
          const double g = std::min(std::max(f, 0.0), double(fine[d] - 1));
          const std::size_t c = static_cast<std::size_t>(static_cast<std::int64_t>(g));
          id = id * fine[d] + c;
        }
        cell_of[a] = static_cast<std::uint32_t>(id);
      }
    }
    for (std::size_t a = 0; a < n; ++a) ++cell_start[cell_of[a] + 1];
    for (std::size_t c = 0; c < n_keys; ++c) cell_start[c + 1] += cell_start[c];
    std::copy_n(cell_start, n_keys, key_cursor);
    tree.sorted_x0.resize(n);
    // The particles taken in the last build's row order where there is one (a permutation
    // of the same count): particles move little between builds, so each bin then receives
    // its particles nearly sorted by x_0 and the insertion sort below has almost nothing to
    // move (taken in index order, the perturbed particles of a lattice plane, several to a
    // bin, came in random x_0 order). The sort orders by (x_0, index), so the result does not
    // depend on the order taken (docs/performance.md, Round 9).
    const std::uint32_t* const previous = tree.row_order.size() == n ? tree.row_order.data() : nullptr;
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t a = previous ? previous[i] : i;
      const std::size_t p = key_cursor[cell_of[a]]++;
      order[p] = static_cast<std::uint32_t>(a);
      tree.sorted_x0[p] = tree.scratch[a * D];
    }
    double* ox = tree.sorted_x0.data();
    const double slack = 1e-12 * radius + 256.0 * eps * (coord_max + length_max);
    const double pad = radius + 4.0 * slack;
    const double lo0 = box.lo[0], hi0 = box.hi[0], length0 = box.length(0);
    tree.row_start.resize(n_rows + 1);
    tree.row_home.resize(n_rows);
    tree.row_start[0] = 0;
    // Rows in parallel: each sorted and its ghosts counted (row_home: the left ones, row_start
    // [r + 1]: the padded size), then the sizes summed to starts.
#pragma omp parallel for schedule(static) if (parallel_binning && n_rows > 1)
    for (std::size_t r = 0; r < n_rows; ++r) {
      const std::size_t first = cell_start[r * f0], last = cell_start[(r + 1) * f0];
      for (std::size_t p = first + 1; p < last; ++p) {
        const double xp = ox[p];
        const std::uint32_t ip = order[p];
        std::size_t q = p;
        // (x_0, index) above the one moving: one branch, & and | of the three comparisons
        // (the lattices' many equal x_0 made the == branch of || and && unpredictable)
        auto above = [&](std::size_t i) { return (ox[i] > xp) | ((ox[i] == xp) & (order[i] > ip)); };
        for (; q > first && above(q - 1); --q) {
          ox[q] = ox[q - 1];
          order[q] = order[q - 1];
        }
        ox[q] = xp;
        order[q] = ip;
      }
      std::size_t left = 0, right = 0;  // ghosts: the row's end shifted by -L, its start by +L
      if (wrap0) {
        while (left < last - first && ox[last - 1 - left] >= hi0 - pad) ++left;
        while (right < last - first && ox[first + right] < lo0 + pad) ++right;
      }
      tree.row_home[r] = left;
      tree.row_start[r + 1] = left + (last - first) + right + 1;  // + sentinel
    }
    // (the next build's order to take; cleared first: a copy that throws leaves none)
    tree.row_order.clear();
    tree.row_order.assign(order, order + n);
    for (std::size_t r = 0; r < n_rows; ++r) {
      tree.row_home[r] += tree.row_start[r];
      tree.row_start[r + 1] += tree.row_start[r];
    }
    const std::size_t n_padded = tree.row_start[n_rows];

    // Which search runs. The AVX-512 one stores padded positions as 32-bit lanes.
    const double band = 2.0 * (radius - range);  // see "Coarse test" below
    const bool wide = simd::cpu_has_avx512() && n_padded < (std::size_t{1} << 31);
    // The AVX-512 search in float (16 lanes) where its rounding stays small against every
    // range: single_band bounds |d_float - d| for any candidate that can be near. In each
    // dimension the home and candidate coordinates (|.| <= P: the wrapped coordinates, x_0
    // with a ghost's shift of one length), the image shift (one length at most, 2 L allowed
    // for, L = length_max), their sum (<= P + R near a home, R = radius) and the difference
    // (<= R) are each rounded once to float (unit u = 2^-24): at most u (3 P + 2 L + 2 R)
    // <= 3 u M with M = P + L + R, so sqrt(3) * 3 u M over three dimensions; the squares,
    // the sums and the range itself add a few u R. single_band = 32 u M is that with a
    // margin of five. The sure and near tests take band + single_band, and the candidates
    // between are decided exactly, as before.
    // P from the grid's bounds: a periodic dimension's faces, an open one's extent of the
    // particles (its far end lo + (hi - lo) within an ulp of theirs, inside the margin).
    double padded_max = 0.0;
    for (int d = 0; d < D; ++d)
      padded_max = std::max({padded_max, std::abs(origin[d]),
                             box.periodic[d] ? std::abs(box.hi[d]) : std::abs(origin[d] + extent[d])});
    if (wrap0) padded_max += length0;
    // (The bound takes float's relative rounding, so the squares of the distances must stay
    // normal floats: lengths between 1e-15 and 1e15, or the double search runs.)
    const double single_band = 32.0 * std::ldexp(1.0, -24) * (padded_max + length_max + radius);
    const bool single = wide && single_band <= 0.01 * (support * h_min + skin - band) &&
                        support * h_min + skin > 1e-15 && padded_max + length_max + radius < 1e15;

    // The padded rows: x_0 (double: the windows' pointers) and the particle; the other
    // coordinates and h in double, or only in float for the float search (the exact tests
    // then take them from x and h).
    // (Each array's own pointer; the arrays a variant does not use stay null.)
    double* const row_x0 = block.take<double>(n_padded + 8);  // + 8: the AVX-512 slide
    std::fill_n(row_x0 + n_padded, 8, std::numeric_limits<double>::infinity());  // (the rest is written below)
    std::uint32_t* const row_index = block.take<std::uint32_t>(n_padded);
    double *row_h = nullptr, *row_y[2] = {nullptr, nullptr};
    float *row_x0f = nullptr, *row_hf = nullptr, *row_yf[2] = {nullptr, nullptr};
    if (single) {
      row_x0f = block.take<float>(n_padded);
      row_hf = block.take<float>(n_padded);
      for (int d = 1; d < D; ++d) row_yf[d - 1] = block.take<float>(n_padded);
    } else {
      row_h = block.take<double>(n_padded);
      for (int d = 1; d < D; ++d) row_y[d - 1] = block.take<double>(n_padded);
    }
    // Padded position q takes the particle at sorted position p, its x_0 shifted by `shift`
    // (the ghosts: -+L).
    auto put_single = [&](std::size_t q, std::size_t p, double shift) {
      const std::size_t a = order[p];
      const double xq = ox[p] + shift;
      row_x0[q] = xq;
      row_index[q] = static_cast<std::uint32_t>(a);
      row_x0f[q] = static_cast<float>(xq);
      row_hf[q] = static_cast<float>(h[a]);
      for (int d = 1; d < D; ++d) row_yf[d - 1][q] = static_cast<float>(tree.scratch[a * D + d]);
    };
    auto put_double = [&](std::size_t q, std::size_t p, double shift) {
      const std::size_t a = order[p];
      const double xq = ox[p] + shift;
      row_x0[q] = xq;
      row_index[q] = static_cast<std::uint32_t>(a);
      row_h[q] = h[a];
      for (int d = 1; d < D; ++d) row_y[d - 1][q] = tree.scratch[a * D + d];
    };
    // A row: its left ghosts (the row's end shifted by -L), its particles, its right ghosts
    // (its start shifted by +L), then the sentinel.
    auto fill_row = [&](std::size_t r, auto put) {
      const std::size_t first = cell_start[r * f0], last = cell_start[(r + 1) * f0];
      const std::size_t start = tree.row_start[r], home = tree.row_home[r], end = tree.row_start[r + 1] - 1;
      const std::size_t len = last - first, after = home + len;
      for (std::size_t q = start; q < home; ++q) put(q, last - (home - q), -length0);
      for (std::size_t q = home; q < after; ++q) put(q, first + (q - home), 0.0);
      for (std::size_t q = after; q < end; ++q) put(q, first + (q - after), length0);
      row_x0[end] = std::numeric_limits<double>::infinity();  // stops the window pointers
      row_index[end] = 0;
      if (single) {
        row_x0f[end] = std::numeric_limits<float>::infinity();
        row_hf[end] = 0.0f;
        for (int d = 1; d < D; ++d) row_yf[d - 1][end] = 0.0f;
      } else {
        row_h[end] = 0.0;
        for (int d = 1; d < D; ++d) row_y[d - 1][end] = 0.0;
      }
    };
    // The rows are filled by the search's team, at the start of its parallel region (one
    // barrier more there, where a region of their own would wake the other thread), then
    // the sort's arrays go: the search reads the padded rows only. The wrapped positions
    // and the rows' x_0 stay: their memory (the skin state's) then takes the new skin state
    // without fresh pages (as spmode runs, a third of the pulse's build else).
    auto fill_rows_then_release = [&] {
#pragma omp for schedule(static)
      for (std::size_t r = 0; r < n_rows; ++r) {
        if (single) fill_row(r, put_single);
        else fill_row(r, put_double);
      }
#pragma omp single nowait
      block.discard_front();
    };
    bool rows_filled = false;
    t1 = clock::now();
    c1 = std::clock();

    // Coarse test on the wrapped coordinates (image shift of the neighbouring row applied):
    // with band = 2 (radius - range) >= twice the round-off bound between that distance and
    // the exact minimum-image one, d < range_ab - band is surely a pair, d >= range_ab + band
    // surely not, and the few in between get the exact is_pair (accepted only at the image
    // nearest in every periodic dimension, so a pair is never taken twice). The result is
    // exactly is_pair, which is symmetric: the transposition below then gives sorted lists.
    // Every b at a wrapped distance < radius is a candidate: a neighbouring row at least
    // dmin away (bin to bin in dimensions >= 1) is searched in x_0 within
    // sqrt(radius^2 - dmin^2) of x_a, both with `slack` to spare for the binning round-off.
    const double reach2 = (radius + slack) * (radius + slack);
    const std::size_t* row_start = tree.row_start.data();
    const std::size_t* row_home = tree.row_home.data();
    const double* px = row_x0;
    const std::uint32_t* pb = row_index;
    // The float search has no double rows but x_0 (ph null, py and pz alias px): it reads
    // rows.x0f.., and the exact tests take the rest from x and h.
    const double* ph = row_h;
    const double* py = single || D < 2 ? px : row_y[0];
    const double* pz = single || D < 3 ? px : row_y[1];
    // The wrapped coordinate d >= 1 of the particle at padded position q.
    auto wrapped = [&](std::size_t q, int d) {
      return single ? box.wrap(x[std::size_t(pb[q]) * D + d], d) : (d == 1 ? py[q] : pz[q]);
    };
    // Offsets of the neighbouring rows per dimension >= 1: |o| <= reach[d].
    long reach[3] = {0, 0, 0};
    for (int d = 1; d < D; ++d)
      reach[d] = fine[d] == 1 && !box.periodic[d]
                     ? 0
                     : 1 + static_cast<long>(std::floor((radius + slack) / width[d]));
#if SPMODE_HAVE_AVX512_PATH
    // The AVX-512 search's variant for this build (used where `wide`), and its band.
    const double search_band = band + (single ? single_band : 0.0);
    // One h for all (fixed h on a lattice, any scene's start): the AVX-512 search's constant
    // ranges, where the particle itself comes out listed once (a sure pair at d = 0).
    const bool uniform = h_min == h_max && support * h_max + skin - search_band > 0.0;
    using neighbour_rows::LanesF32, neighbour_rows::LanesF64, neighbour_rows::search_batch_avx512;
    const auto search_batch = single ? (uniform ? search_batch_avx512<LanesF32, D, true>
                                                : search_batch_avx512<LanesF32, D, false>)
                                     : (uniform ? search_batch_avx512<LanesF64, D, true>
                                                : search_batch_avx512<LanesF64, D, false>);
#endif
    neighbour_rows::Rows rows{px, py, pz, ph, pb};
    if (single) {
      rows.x0f = row_x0f;
      rows.x1f = D > 1 ? row_yf[0] : rows.x0f;
      rows.x2f = D > 2 ? row_yf[1] : rows.x0f;
      rows.hf = row_hf;
    }
    // Directed pairs to expect: the last build's, or for the first one the count of a
    // uniform distribution over the extent (a clumped one has more: the buffers grow).
    // Each particle's own range support h_a + skin, not the search radius of h_max: a
    // spread of h would make that estimate (h_max / h)^D too large.
    std::size_t expected_pairs = tree.pairs_hint;
    if (expected_pairs == 0 && n > 1) {
      double volume = 1.0;
      for (int d = 0; d < D; ++d) volume *= std::max(extent[d], radius);
      double balls = 0.0;  // sum over a of the volume within a's range
      for (std::size_t a = 0; a < n; ++a) {
        const double r = support * h[a] + skin;
        balls += D == 1 ? 2.0 * r : D == 2 ? M_PI * r * r : 4.0 / 3.0 * M_PI * r * r * r;
      }
      const double pairs = std::min(double(n - 1), balls / volume) * double(n);
      expected_pairs = static_cast<std::size_t>(std::min(pairs, 1e12));
    }
    // Where the lists go. The AVX-512 search sorts (or copies) each into its slot (pass 1),
    // after a pass that only counts them (0) where the slots are not known; the portable
    // search keeps the upper halves for the transposition below.
    const bool into_slots = wide;
    built_into_slots = into_slots;
    [[maybe_unused]] const bool as_found = order_ == ListOrder::as_found;  // (the AVX-512 search's lists unsorted)
    if (!into_slots) {
      tree.counts.assign(n, 0);
      tree.local_start.resize(n);
      tree.list_thread.resize(n);
      tree.lower.resize(n);
      tree.block_start.resize(std::size_t(max_threads - 1) * n);
    }
    int n_team = 1;  // the search's team size: the transposition's blocks are n * u / n_team
    bool lay_out = !slots_known, laid_out = false;
    for (int pass = into_slots && !slots_known ? 0 : 1; pass < 2; ++pass) {
      if (into_slots && pass == 1 && lay_out) {
        lay_out_slots(slot_, count_, indices_);
        laid_out = true;
      }
      // Every thread's overflow empty, also of threads outside this team (settle_slots reads
      // them all; a build that threw may have left some).
      for (auto& c : tree.thread_cells) {
        c.overflow_who.clear();
        c.overflow.clear();
        c.overflow_full = false;
      }
      // Each thread's overflow holds at most ~1/32 of the lists' entries (a growth local to
      // one thread's rows fits); beyond, the slots are laid out afresh from the counts (all
      // known then) and the lists searched again.
      [[maybe_unused]] const std::size_t overflow_budget = slot_.back() / 32 + 1024;
      // The search, one team; an exception (bad_alloc) must not leave the parallel region, so
      // the thread that meets one keeps it, skips its remaining rows, and it is rethrown after.
      std::exception_ptr search_failure;
      ++timings_.searches;
      // (a team smaller than max_threads takes the blocks of the threads it lacks)
      tree.row_blocks.plan(max_threads, n_rows, n, [&](std::size_t r) { return cell_start[r * f0]; });
#pragma omp parallel num_threads(max_threads)
      {
        const int t = omp_get_thread_num();
        const int nt = omp_get_num_threads();
        if (t == 0) n_team = nt;
        if (!rows_filled) fill_rows_then_release();  // (the first pass; every thread alike)
        IndexBuffer& out = tree.thread_lists[t];
        typename Tree::Candidates& cand = tree.thread_cells[t];
        bool failed = false;
        out.clear();
        // Released after every build (they hold the upper half of the lists): reserve this
        // thread's half of the pairs expected (the last build's, or the first build's
        // estimate) with half as much to spare, so that a buffer rarely grows: a growth
        // copies it, and old and new copy both count at the build's memory peak. The spare
        // room is never written, so it is address space only, not resident memory.
        try {
          if (!into_slots) out.reserve(3 * expected_pairs / (4 * std::size_t(nt)) + 1024);
        } catch (...) {
#pragma omp critical
          if (!search_failure) search_failure = std::current_exception();
          failed = true;
        }
        // Rows as row_blocks hands them out (which thread searched a row changes no list); a
        // thread that failed takes no more.
        for (std::size_t r = 0; !failed && tree.row_blocks.take(t, r);) {
          try {
            const std::size_t first = row_home[r];
            const std::size_t home_end = first + (cell_start[(r + 1) * f0] - cell_start[r * f0]);
            if (first == home_end) continue;
            std::size_t coord[3] = {0, 0, 0};
            for (std::size_t rest = r, d = 1; d < std::size_t(D); ++d) {
              coord[d] = rest % fine[d];
              rest /= fine[d];
            }
            // The neighbouring rows: their padded range, image shift, x_0 half-window.
            cand.slots.clear();
            std::size_t total = 0;
            const long o1 = D > 1 ? reach[1] : 0, o2 = D > 2 ? reach[2] : 0;
            for (long k2 = -o2; k2 <= o2; ++k2)
              for (long k1 = -o1; k1 <= o1; ++k1) {
                const long off[3] = {0, k1, k2};
                typename Tree::Slot slot{};
                std::size_t id = 0;
                double dmin2 = 0.0;
                bool skip = false;
                for (int d = D - 1; d >= 1; --d) {
                  long k = static_cast<long>(coord[d]) + off[d];
                  const long m = static_cast<long>(fine[d]);
                  double shift = 0.0;
                  if (k < 0 || k >= m) {
                    if (!box.periodic[d]) { skip = true; break; }
                    const long q = k < 0 ? -((-k + m - 1) / m) : k / m;  // floor(k / m)
                    shift = double(q) * box.length(d);                 // image of the far side
                    k -= q * m;
                  }
                  const long gap = std::abs(off[d]) - 1;
                  if (gap > 0) {
                    const double g = std::max(0.0, double(gap) * width[d] - slack);
                    dmin2 += g * g;
                  }
                  slot.shift[d] = shift;
                  id = id * fine[d] + static_cast<std::size_t>(k);
                }
                if (skip || !(dmin2 < reach2)) continue;
                slot.begin = row_start[id];
                slot.end = row_start[id + 1] - 1;  // the sentinel
                if (slot.begin == slot.end) continue;
                slot.half = std::sqrt(reach2 - dmin2) + slack;
                slot.lo = slot.hi = slot.begin;
                total += slot.end - slot.begin;
                cand.slots.push_back(slot);
              }
            if (!wide && cand.full.size() < total + 8) cand.full.resize(total + 8);  // the portable loop's list
            if (wide) {
              for (int k = 0; k < neighbour_rows::kBatch; ++k)  // (each: a resize may have thrown)
                for (auto* v : {&cand.batch_out[k], &cand.band_q[k], &cand.band_window[k]})
                  if (v->size() < total + 16) v->resize(total + 16);
            } else if (cand.d2.size() < total) {
              cand.d2.resize(total);
              cand.r2.resize(total);
              cand.pos.resize(total);
              cand.kept.resize(total);
            }
            double* cd2 = cand.d2.data();
            double* cr2 = cand.r2.data();
            std::uint32_t* cpos = cand.pos.data();
            std::uint32_t* kept = cand.kept.data();
            typename Tree::Slot* slots = cand.slots.data();
            const std::size_t n_slots = cand.slots.size();
            // The exact criterion for a candidate in the band, at the nearest image only.
            auto band_pair = [&](std::size_t a, const double* xa, double ha, std::size_t q,
                                 const typename Tree::Slot& s) {
              const double cx[3] = {px[q], D > 1 ? wrapped(q, 1) + s.shift[1] : 0.0,
                                    D > 2 ? wrapped(q, 2) + s.shift[2] : 0.0};
              for (int d = 0; d < D; ++d)
                if (box.periodic[d] && !(std::abs(xa[d] - cx[d]) < 0.5 * box.length(d))) return false;
              const std::size_t b = pb[q];
              return is_pair<D>(box, &x[a * D], &x[b * D], ha, h[b], support, skin);
            };
#if SPMODE_HAVE_AVX512_PATH
            neighbour_rows::Home batch[neighbour_rows::kBatch];
            std::size_t batch_size = 0, batch_next = 0;
            // The batch's lists that fit their slots, sorted together once its last one is
            // complete (sort_lists_avx512 interleaves them), or copied (as_found); the
            // particle is each job's `drop`.
            neighbour_rows::SortJob pending[neighbour_rows::kBatch];
            std::size_t n_pending = 0;
#endif
            for (std::size_t p = first; p < home_end; ++p) {
              const std::size_t a = pb[p];
              const double ha = h[a];
              // a's wrapped position (the float search: its d >= 1 only where a band candidate
              // needs the exact test; x[a] would be a cache miss per particle on a large,
              // disordered set).
              const double x0 = px[p], x1 = D > 1 && !single ? py[p] : 0.0, x2 = D > 2 && !single ? pz[p] : 0.0;
              double xa[3] = {x0, x1, x2};
              std::size_t count = 0;  // a's whole list, unsorted, in `full`
              std::size_t self_listed = 0;  // 1: a itself is in `full` (the uniform AVX-512 search)
              std::uint32_t* full = cand.full.data();
#if SPMODE_HAVE_AVX512_PATH
              if (wide) {
                // Up to kBatch consecutive particles of the row per search; the results of the
                // later ones wait in the batch for their turn.
                if (batch_next == batch_size) {
                  batch_size = std::min<std::size_t>(neighbour_rows::kBatch, home_end - p);
                  double xs[neighbour_rows::kBatch][3];
                  for (std::size_t k = 0; k < batch_size; ++k) {
                    xs[k][0] = px[p + k];
                    // (the float search rounds these to float: its rows' values)
                    xs[k][1] = D < 2 ? 0.0 : single ? double(rows.x1f[p + k]) : py[p + k];
                    xs[k][2] = D < 3 ? 0.0 : single ? double(rows.x2f[p + k]) : pz[p + k];
                    // The slot the list goes to, fetched for writing while the search runs:
                    // a stream of slots in row order, not particle order, which the hardware
                    // prefetcher does not follow (the pulse's rebuild 10-15 % faster for it:
                    // docs/performance.md, Round 9).
                    if (into_slots && pass == 1) {
                      // (every 64 bytes from its start, and its last entry: the line a step
                      // past the others may still hold the slot's end)
                      const std::size_t ak = pb[p + k];
                      const std::uint32_t* const slot_begin = indices_.data() + slot_[ak];
                      const std::uint32_t* const slot_end = indices_.data() + slot_[ak + 1];
                      for (const std::uint32_t* c = slot_begin; c < slot_end; c += 16) __builtin_prefetch(c, 1, 3);
                      if (slot_end > slot_begin) __builtin_prefetch(slot_end - 1, 1, 3);
                    }
                    batch[k] = {xs[k], h[pb[p + k]], pb[p + k], cand.batch_out[k].data(), cand.band_q[k].data(),
                                cand.band_window[k].data()};
                  }
                  search_batch(rows, slots, n_slots, batch, batch_size, support, skin, search_band, h_max);
                  batch_next = 0;
                }
                const neighbour_rows::Home* mine = &batch[batch_next++];
                full = mine->out;
                count = mine->count;
                self_listed = uniform ? 1 : 0;
                if (single && mine->n_band > 0)
                  for (int d = 1; d < D; ++d) xa[d] = wrapped(p, d);
                for (std::size_t k = 0; k < mine->n_band; ++k) {
                  const std::size_t q = mine->band_q[k];
                  if (band_pair(a, xa, ha, q, slots[mine->band_window[k]])) full[count++] = pb[q];
                }
              } else
#endif
              {
                // Every window: d^2 - (range + band)^2 and d^2 of its candidates (a vector loop),
                // then the compaction of those within range + band.
                std::size_t n_cand = 0, n_kept = 0;
                for (std::size_t i = 0; i < n_slots; ++i) {
                  typename Tree::Slot& s = slots[i];
                  // Windows move up with x_a (the rows are sorted, a sentinel ends each): two pointers.
                  neighbour_rows::slide(s, px, x0);
                  const std::size_t lo = s.lo, hi = s.hi;
                  s.base = n_cand;
                  const std::size_t len = hi - lo;
                  const double sy = s.shift[1], sz = s.shift[2];
                  const double* cx0 = px + lo;
                  const double* cx1 = py + lo;
                  const double* cx2 = pz + lo;
                  const double* ch = ph + lo;
                  double* od2 = cd2 + n_cand;
                  double* or2 = cr2 + n_cand;
#pragma omp simd
                  for (std::size_t j = 0; j < len; ++j) {
                    double d2 = (x0 - cx0[j]) * (x0 - cx0[j]);
                    if constexpr (D > 1) d2 += (x1 - (cx1[j] + sy)) * (x1 - (cx1[j] + sy));
                    if constexpr (D > 2) d2 += (x2 - (cx2[j] + sz)) * (x2 - (cx2[j] + sz));
                    const double outer = support * std::max(ha, ch[j]) + skin + band;
                    od2[j] = d2 - outer * outer;
                    or2[j] = d2;
                  }
                  // Branch-free compaction, window by window: keep d < range + band.
                  for (std::size_t j = 0; j < len; ++j) {
                    kept[n_kept] = static_cast<std::uint32_t>(n_cand + j);
                    cpos[n_kept] = static_cast<std::uint32_t>(lo + j);
                    n_kept += od2[j] < 0.0;
                  }
                  n_cand += len;
                }
                for (std::size_t k = 0; k < n_kept; ++k) {
                  const std::size_t j = kept[k];
                  const std::size_t q = cpos[k];
                  const std::uint32_t b = pb[q];
                  if (b == a) continue;
                  const double inner = support * std::max(ha, ph[q]) + skin - band;
                  bool take = inner > 0.0 && cr2[j] < inner * inner;
                  if (!take) {  // in the band
                    std::size_t i = n_slots - 1;
                    while (slots[i].base > j) --i;  // the window j came from
                    take = band_pair(a, xa, ha, q, slots[i]);
                  }
                  if (take) full[count++] = b;
                }
              }
              const std::uint32_t a32 = static_cast<std::uint32_t>(a);
#if SPMODE_HAVE_AVX512_PATH
              if (into_slots) {
                // a's list sorted (as_found: copied) into its slot, a itself (where listed)
                // dropped; one that no longer fits waits in the overflow (settle_slots).
                if (pass == 0) {
                  count_[a] = static_cast<std::uint32_t>(count - self_listed);
                  continue;
                }
                if (count <= slot_[a + 1] - slot_[a]) {
                  pending[n_pending++] = {full, count, a32, indices_.data() + slot_[a]};
                } else if (cand.overflow_full || cand.overflow.size() + count > overflow_budget) {
                  cand.overflow_full = true;  // counted only: this pass is repeated
                  count_[a] = static_cast<std::uint32_t>(count - self_listed) | kOverflowed;
                } else {
                  IndexBuffer& wait = cand.overflow;
                  const std::size_t at = wait.size();
                  if (wait.capacity() < at + count) grow(wait, at + count);
                  wait.resize(at + count);
                  const std::size_t kept = as_found ? neighbour_rows::copy_list_avx512(full, count, a32, wait.data() + at)
                                                    : neighbour_rows::sort_list_avx512(full, count, a32, wait.data() + at);
                  wait.resize(at + kept);
                  cand.overflow_who.push_back(a32);
                  count_[a] = static_cast<std::uint32_t>(kept) | kOverflowed;
                }
                if (n_pending > 0 && batch_next == batch_size) {  // (the batch's lists are in `full` until the next search)
                  if (as_found) neighbour_rows::copy_lists_avx512(pending, static_cast<int>(n_pending));
                  else neighbour_rows::sort_lists_avx512(pending, static_cast<int>(n_pending), n);
                  for (std::size_t k = 0; k < n_pending; ++k) count_[pending[k].drop] = static_cast<std::uint32_t>(pending[k].kept);
                  n_pending = 0;
                }
                continue;
              }
#endif
              // Kept for the transposition: how many neighbours lie below a, and below each
              // thread's block; the upper half (b > a) in this thread's buffer. (a itself, where
              // listed, counts in neither half.)
              const std::size_t before = out.size();
              if (out.capacity() < before + count) grow(out, before + count);
              out.resize(before + count);  // uninitialised, within capacity
              std::uint32_t* upper = out.data() + before;
              std::uint32_t below_a = 0;
              std::size_t n_upper = 0;
              for (std::size_t k = 0; k < count; ++k) {
                below_a += full[k] < a32;
                upper[n_upper] = full[k];
                n_upper += full[k] > a32;
              }
              out.resize(before + n_upper);
              for (int u = 1; u < nt; ++u) {
                const std::uint32_t split = static_cast<std::uint32_t>(n * u / nt);
                std::uint32_t below = 0;
                for (std::size_t k = 0; k < count; ++k) below += full[k] < split;
                if (self_listed && a32 < split) --below;
                tree.block_start[std::size_t(u - 1) * n + a] = below;
              }
              tree.local_start[a] = before;
              tree.counts[a] = static_cast<std::uint32_t>(count - self_listed);
              tree.lower[a] = below_a;
              tree.list_thread[a] = static_cast<std::uint32_t>(t);
            }
          } catch (...) {
#pragma omp critical
            if (!search_failure) search_failure = std::current_exception();
            failed = true;
          }
        }
      }
      rows_filled = true;
      if (search_failure) std::rethrow_exception(search_failure);
      if (into_slots && pass == 1) {
        bool settled = true;
        for (const auto& c : tree.thread_cells) settled &= !c.overflow_full;
        if (settled) settled = settle_slots(slot_, count_, indices_, tree.thread_cells, timings_.lists_moved);
        if (!settled) {
          if (laid_out)  // (fresh slots hold every list: a bug)
            throw std::logic_error("NeighbourList::build: lists outgrew freshly laid out slots");
          for (auto& c : tree.thread_cells) {
            release(c.overflow_who);
            release(c.overflow);
          }
          for (std::uint32_t& c : count_) c &= ~kOverflowed;
          lay_out = true;
          --pass;  // pass 1 again, into the new slots
        }
      }
    }
    t_assembly = clock::now();
    {
      // The search's buffers go before the CSR is allocated (the portable search's
      // transposition): the sorted and padded particles, the windows and candidates. The
      // AVX-512 search allocates nothing after them, so it keeps the per-thread ones (their
      // size grows with a row's length, ~N^(1/3), not with N) and the rows' starts: a
      // thread's freed memory is trimmed from its own heap, fresh pages again at the next
      // build (10 faults per build on the pulse's second thread).
      if (!into_slots) {
        for (auto& c : tree.thread_cells) {
          release(c.slots);
          release(c.d2);
          release(c.r2);
          release(c.pos);
          release(c.kept);
          release(c.full);
          for (int k = 0; k < neighbour_rows::kBatch; ++k) {
            release(c.batch_out[k]);
            release(c.band_q[k]);
            release(c.band_window[k]);
          }
        }
        release(tree.row_start);
        release(tree.row_home);
      }
      tree.block.finish();
    }
    if (!into_slots) {
      lay_out_packed(slot_, count_, tree.counts, indices_);
      tree.cursor.resize(std::size_t(n_team) * n);
      // Transposition in two passes over the search's blocks [s_u, s_u+1) of particles,
      // s_u = n u / n_team (any team size takes them in turn: nothing is allocated here);
      // every list comes out sorted, lower part (b < a) then upper (b > a).
      // Pass 1: each a runs up and appends itself to the lower part of each b in its upper
      // half, from where its block starts there: #neighbours of b below min(b, s_u).
      // Pass 2: each b runs up and appends itself to the upper part of each a in its (now
      // complete, sorted) lower part, from #neighbours of a below max(a, s_u).
      // No write leaves its list, and a list whose part did not come out exactly full (an
      // asymmetric pair: a bug) stops the build before pass 2 reads it.
      long long asymmetric = -1;  // such a particle
      const int blocks = n_team;
#pragma omp parallel num_threads(blocks)
      {
        const int team = omp_get_num_threads();
        const std::size_t* off = slot_.data();
        const std::uint32_t* lower = tree.lower.data();
        const std::uint32_t* counts = tree.counts.data();
        auto below_split = [&](std::size_t b, int u) -> std::uint32_t {  // #neighbours of b below s_u
          return u == 0 ? 0 : u == blocks ? counts[b] : tree.block_start[std::size_t(u - 1) * n + b];
        };
        std::uint32_t* indices = indices_.data();
        long long bad = -1;
        for (int u = omp_get_thread_num(); u < blocks; u += team) {
          // Fill positions relative to each list's start (32 bits: a list has < 2^32 entries).
          std::uint32_t* cursor = tree.cursor.data() + std::size_t(u) * n;
          const std::size_t lo = n * u / blocks, hi = n * (u + 1) / blocks;
          for (std::size_t b = 0; b < n; ++b) cursor[b] = lo <= b ? below_split(b, u) : lower[b];
          for (std::size_t a = lo; a < hi; ++a) {
            const std::uint32_t* upper = tree.thread_lists[tree.list_thread[a]].data() + tree.local_start[a];
            const std::size_t n_upper = counts[a] - lower[a];
            for (std::size_t k = 0; k < n_upper; ++k) {
              const std::uint32_t b = upper[k];
              if (cursor[b] < lower[b]) indices[off[b] + cursor[b]++] = static_cast<std::uint32_t>(a);
              else bad = b;
            }
          }
          for (std::size_t b = 0; b < n; ++b)  // each lower part filled exactly up to the next block's
            if (cursor[b] != (hi <= b ? below_split(b, u + 1) : lower[b])) bad = static_cast<long long>(b);
        }
        if (bad >= 0) {
#pragma omp critical
          asymmetric = bad;
        }
#pragma omp barrier
        if (asymmetric < 0)
          for (int u = omp_get_thread_num(); u < blocks; u += team) {
            std::uint32_t* cursor = tree.cursor.data() + std::size_t(u) * n;
            const std::size_t lo = n * u / blocks, hi = n * (u + 1) / blocks;
            for (std::size_t a = 0; a < n; ++a) cursor[a] = lo >= a ? below_split(a, u) : lower[a];
            for (std::size_t b = lo; b < hi; ++b) {
              const std::uint32_t* lower_b = indices + off[b];
              const std::size_t n_lower = lower[b];
              for (std::size_t k = 0; k < n_lower; ++k) {
                const std::uint32_t a = lower_b[k];
                if (cursor[a] < counts[a]) indices[off[a] + cursor[a]++] = static_cast<std::uint32_t>(b);
                else bad = a;
              }
            }
            for (std::size_t a = 0; a < n; ++a)
              if (cursor[a] != (hi >= a ? below_split(a, u + 1) : lower[a])) bad = static_cast<long long>(a);
          }
        if (bad >= 0) {
#pragma omp critical
          asymmetric = bad;
        }
      }
      if (asymmetric >= 0)
        throw std::logic_error("NeighbourList::build: asymmetric pair lists at particle " +
                               std::to_string(asymmetric) + " (a bug: the criterion is symmetric)");
    }
    // Release the transposition's buffers (the upper halves, the cursors and counts):
    // between builds only the lists and the skin state stay.
    for (auto& buffer : tree.thread_lists) release(buffer);
    release(tree.list_thread);
    release(tree.cursor);
    release(tree.block_start);
    release(tree.counts);
    release(tree.lower);
    release(tree.local_start);
  } else {
    // The k-d tree over the wrapped positions.
    tree.counts.assign(n, 0);
    tree.local_start.resize(n);
    tree.cloud.points.assign(tree.scratch.begin(), tree.scratch.end());
    if (n > 0) {
      if (!tree.index)
        tree.index = std::make_unique<typename Tree::Index>(
            D, tree.cloud, nanoflann::KDTreeSingleIndexAdaptorParams(Tree::kLeafSize));
      else
        tree.index->buildIndex();
      // Store the points in the tree's order and make its index map the identity: the nodes
      // keep ranges [left, right) into that map, so they stay valid, and a leaf's points are
      // now contiguous. (Uses nanoflann 1.4's public vAcc; queries then return positions.)
      auto& order = tree.index->vAcc;
      tree.tree_order.assign(order.begin(), order.end());
      tree.scratch.resize(n * D);
      tree.x_sorted.resize(n * D);
      tree.h_sorted.resize(n);
      tree.cloud.points.swap(tree.scratch);  // scratch: particle order
#pragma omp parallel for if (n >= kParallelSkinMin)
      for (std::size_t p = 0; p < n; ++p) {
        const std::size_t a = tree.tree_order[p];
        for (int d = 0; d < D; ++d) {
          tree.cloud.points[p * D + d] = tree.scratch[a * D + d];
          tree.x_sorted[p * D + d] = x[a * D + d];
        }
        tree.h_sorted[p] = h[a];
        order[p] = static_cast<std::uint32_t>(p);
      }
    }
    t1 = clock::now();
    c1 = std::clock();

    // Queries in the tree's point order (neighbouring queries visit the same leaves, which
    // stay in cache); each thread takes one contiguous block of that order. A particle's list
    // depends on nothing but the particle, so the CSR is the same for any thread count.
    const std::uint32_t* query_order = tree.tree_order.data();
    const double* xs = tree.x_sorted.data();
    const double* hs = tree.h_sorted.data();
    const auto& index = tree.index;
    // An exception (bad_alloc) must not leave the parallel region: kept, rethrown after.
    std::exception_ptr query_failure;

#pragma omp parallel num_threads(max_threads)
    {
      const int t = omp_get_thread_num();
      const int nt = omp_get_num_threads();
      const std::size_t begin = n * t / nt, end = n * (t + 1) / nt;
      IndexBuffer& out = tree.thread_lists[t];
      std::vector<std::uint32_t>& candidates = tree.thread_candidates[t];
      out.clear();

      try {
        for (std::size_t position = begin; position < end; ++position) {
          const std::size_t a = query_order[position];
          // Shifts per periodic dimension: a query ball crossing the lo face must also look
          // near hi (query at q + L), one crossing hi near lo (query at q - L). L > 2 radius
          // means at most one of the two per dimension, so at most 2^D query images.
          const double* q = &tree.cloud.points[position * D];
          double shift[D];
          int n_shifted = 0;
          int shifted_dim[D];
          for (int d = 0; d < D; ++d) {
            shift[d] = 0.0;
            if (!box.periodic[d]) continue;
            if (q[d] - box.lo[d] < radius) shift[d] = box.length(d);
            else if (box.hi[d] - q[d] < radius) shift[d] = -box.length(d);
            if (shift[d] != 0.0) shifted_dim[n_shifted++] = d;
          }
          candidates.clear();
          for (int mask = 0; mask < (1 << n_shifted); ++mask) {
            double image[D];
            for (int d = 0; d < D; ++d) image[d] = q[d];
            for (int k = 0; k < n_shifted; ++k)
              if (mask & (1 << k)) image[shifted_dim[k]] += shift[shifted_dim[k]];
            append_points_within(*index, image, radius, candidates);
          }
          // Candidates are tree positions c: exact filter on the given (unwrapped) positions,
          // then back to particle indices, sorted. L > 2 radius: no particle is found twice,
          // but unique() costs nothing and guards the CSR.
          const std::size_t before = out.size();
          for (std::uint32_t c : candidates)
            if (c != position && is_pair<D>(box, &xs[position * D], &xs[std::size_t(c) * D],
                                            hs[position], hs[c], support, skin))
              out.push_back(query_order[c]);
          std::sort(out.begin() + before, out.end());
          out.erase(std::unique(out.begin() + before, out.end()), out.end());
          tree.local_start[a] = before;
          tree.counts[a] = static_cast<std::uint32_t>(out.size() - before);
        }
      } catch (...) {
#pragma omp critical
        if (!query_failure) query_failure = std::current_exception();
      }

#pragma omp barrier
#pragma omp single
      {
        if (!query_failure) try {
            lay_out_packed(slot_, count_, tree.counts, indices_);
          } catch (...) {
            query_failure = std::current_exception();
          }
      }  // implicit barrier
      if (!query_failure)
        for (std::size_t position = begin; position < end; ++position) {
          const std::size_t a = query_order[position];
          const auto first = out.begin() + tree.local_start[a];
          std::copy(first, first + tree.counts[a], indices_.begin() + slot_[a]);
        }
    }
    if (query_failure) std::rethrow_exception(query_failure);

  }

  for (std::size_t a = 0; a < n; ++a) total_pairs_ += count_[a];
  tree.pairs_hint = total_pairs_;
  // (packed lists of the portable search or the k-d tree leave no room: an AVX-512 build
  // after one lays its slots out afresh)
  slots_valid_ = built_into_slots;
  if (x0_.capacity() < x.size()) x0_.swap(tree.scratch);  // (the k-d tree kept it)
  if (h0_.capacity() < h.size()) h0_.swap(tree.sorted_x0);
  release(tree.scratch);
  release(tree.sorted_x0);
  x0_.assign(x.begin(), x.end());
  h0_.assign(h.begin(), h.end());
  n_ = n;
  ++rebuild_count_;
  const auto t2 = clock::now();
  const std::clock_t c2 = std::clock();
  timings_.tree_seconds = std::chrono::duration<double>(t1 - t0).count();
  timings_.query_seconds = std::chrono::duration<double>(t2 - t1).count();
  timings_.assembly_seconds =
      search == NeighbourSearch::cells ? std::chrono::duration<double>(t2 - t_assembly).count() : 0.0;
  timings_.tree_cpu_seconds = double(c1 - c0) / CLOCKS_PER_SEC;
  total_build_seconds_ += std::chrono::duration<double>(t2 - t0).count();
  timings_.query_cpu_seconds = double(c2 - c1) / CLOCKS_PER_SEC;
}

template <int D>
double NeighbourList<D>::skin_used(std::span<const double> x, std::span<const double> h) const {
  if (x.size() != x0_.size() || h.size() != h0_.size())
    throw std::invalid_argument("NeighbourList::skin_used: " + std::to_string(h.size()) +
                                " particles given, the list was built for " +
                                std::to_string(h0_.size()));
  const std::size_t n = h.size();
  double max_move_sq = 0.0, max_dh = 0.0;
  int non_finite = 0;
  const Box<D>& box = box_;
  const double* x0 = x0_.data();
  const double* h0 = h0_.data();
#pragma omp parallel for if (n >= kParallelSkinMin) \
    reduction(max : max_move_sq, max_dh) reduction(| : non_finite)
  for (std::size_t a = 0; a < n; ++a) {
    // Displacement at its minimum image: wrapping across a periodic face is no move.
    const double move_sq = separation_sq<D>(box, &x[a * D], &x0[a * D]);
    const double dh = h[a] - h0[a];
    if (!std::isfinite(move_sq) || !std::isfinite(dh)) non_finite |= 1;
    max_move_sq = std::max(max_move_sq, move_sq);
    max_dh = std::max(max_dh, dh);
  }
  if (non_finite) return std::numeric_limits<double>::infinity();
  return 2.0 * std::sqrt(max_move_sq) + support_ * max_dh;  // left-hand side of (S)
}

template <int D>
bool NeighbourList<D>::needs_rebuild(std::span<const double> x, std::span<const double> h) const {
  // (n_ is 0 after a build that threw, whose x0_ and h0_ may hold anything)
  if (rebuild_count_ == 0 || n_ * D != x.size() || x.size() != x0_.size() || h.size() != h0_.size())
    return true;
  return skin_used(x, h) > skin_;
}

template <int D>
bool NeighbourList<D>::update(std::span<const double> x, std::span<const double> h) {
  if (!needs_rebuild(x, h)) return false;
  build(x, h);
  return true;
}

template <int D>
std::vector<std::vector<std::uint32_t>> brute_force_neighbours(const Box<D>& box,
                                                               std::span<const double> x,
                                                               std::span<const double> h,
                                                               double support, double skin) {
  box.validate();
  const std::size_t n = check_particles<D>(x, h, "brute_force_neighbours");
  std::vector<std::vector<std::uint32_t>> lists(n);
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = 0; b < n; ++b)
      if (b != a && is_pair<D>(box, &x[a * D], &x[b * D], h[a], h[b], support, skin))
        lists[a].push_back(static_cast<std::uint32_t>(b));
  return lists;
}

template class NeighbourList<1>;
template class NeighbourList<2>;
template class NeighbourList<3>;
template std::vector<std::vector<std::uint32_t>> brute_force_neighbours<1>(
    const Box<1>&, std::span<const double>, std::span<const double>, double, double);
template std::vector<std::vector<std::uint32_t>> brute_force_neighbours<2>(
    const Box<2>&, std::span<const double>, std::span<const double>, double, double);
template std::vector<std::vector<std::uint32_t>> brute_force_neighbours<3>(
    const Box<3>&, std::span<const double>, std::span<const double>, double, double);

}  // namespace spmode
