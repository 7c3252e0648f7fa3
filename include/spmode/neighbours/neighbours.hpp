#pragma once
// Neighbour lists for symmetric SPH: a cell list (rows of bins at least a search radius
// wide in dimensions 1.., each row sorted along dimension 0; per particle one window along
// dimension 0 in each neighbouring row, 3^(D-1) of them as a rule; periodic images by ghosts along dimension 0
// and shifted rows across it) or a k-d tree (nanoflann, periodic images by shifted queries)
// over the wrapped positions, a Verlet skin so a list can be reused for several
// right-hand-side evaluations, and an O(N^2) brute-force twin for the tests. Both searches
// give the same lists (the exact criterion below decides).
//
// Pair criterion (both the list and the brute force use it, bit for bit):
//   b != a is a neighbour of a  <=>  |r_ab| < support * max(h_a, h_b) + skin,
// with r_ab = x_a - x_b at its minimum image (box.hpp). The relation is symmetric.
//
// Skin rule. A list built at (x0, h0) contains every pair with |r_ab| < support*max(h_a,h_b)
// (no skin) at a later (x, h) as long as
//     2 * max_a |x_a - x0_a|  +  support * max_a max(0, h_a - h0_a)  <=  skin .      (S)
// Proof: write delta = max_a |x_a - x0_a| (minimum image, the torus metric) and
// dh = max_a max(0, h_a - h0_a). By the triangle inequality |r0_ab| <= |r_ab| + 2 delta
// (both particles may move toward each other, hence the 2), and
// max(h_a, h_b) <= max(h0_a, h0_b) + dh. So a pair with |r_ab| < support*max(h_a, h_b) has
// |r0_ab| < support*max(h0_a, h0_b) + support*dh + 2 delta <= support*max(h0_a, h0_b) + skin,
// i.e. it was listed. With h fixed, (S) reads "no particle has moved more than half the
// skin". needs_rebuild() evaluates (S) exactly; skin_used() returns its left-hand side.
//
// Periodic dimensions need box length > 2 * search radius (support * h_max + skin), so a
// particle meets at most one image of another; build() throws std::invalid_argument otherwise.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <utility>
#include <vector>

#include "spmode/core/box.hpp"

namespace spmode {

namespace detail {
// An allocator whose resize() leaves new elements uninitialised: the neighbour arrays are
// written in full right after they are sized, so value-initialisation would only be a
// memset (serial, and the first touch of every page) before the real writes.
template <class T>
struct UninitialisedAllocator : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = UninitialisedAllocator<U>;
  };
  UninitialisedAllocator() = default;
  template <class U>
  UninitialisedAllocator(const UninitialisedAllocator<U>&) noexcept {}
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};
using IndexBuffer = std::vector<std::uint32_t, UninitialisedAllocator<std::uint32_t>>;
}  // namespace detail

// Which search build() uses: the library picks it (automatic: the cell list, or the k-d
// tree for a far outlier); tests and benchmarks choose one through
// src/neighbours/search_choice.hpp, which defines the enumerators.
enum class NeighbourSearch : int;
namespace detail {
struct NeighbourListHooks;
}

// The order of each list. ascending: by particle index. as_found: as the search found
// them, which costs no sort; the AVX-512 cell list then gives its windows' order (the
// neighbouring rows in turn, each by x_0), the portable search and the k-d tree still
// ascending. Either way a list depends only on the positions, h and the search, not on
// the thread count. The SPM right-hand side sums over its lists in any order and takes
// as_found (the sort is a large part of a rebuild); GSPM finds
// the pairs b > a of a sorted list and keeps ascending.
enum class ListOrder { ascending, as_found };

// Split of the last build(): wrapping + binning (cells; the padded rows are filled in the
// search's parallel region, so they count in the query) or tree construction, and the
// neighbour search + list assembly; wall clock, and the process CPU time (all threads,
// std::clock) beside it. assembly_seconds: the part of query_seconds after the cell
// list's search (the portable search's transposition of its half lists into sorted ones,
// and the copy of the skin state; the AVX-512 search sorts (or copies) each list as it
// finds it, so there it is only that copy; 0 for the k-d tree). searches: how often the
// cell list searched (1, or 2 where the AVX-512 search laid its slots out first: a first
// build, a new particle count, lists grown past the room of their slots; 0 for the k-d tree);
// lists_moved: whether lists moved between slots that grew or shrank (list_slots.hpp,
// "Slots").
struct NeighbourBuildTimings {
  int searches = 0;
  bool lists_moved = false;
  double tree_seconds = 0.0;
  double query_seconds = 0.0;
  double assembly_seconds = 0.0;
  double tree_cpu_seconds = 0.0;
  double query_cpu_seconds = 0.0;
};

template <int D>
class NeighbourList {
 public:
  // support: kernel q_max in units of h (2 for the M4 cubic spline); skin >= 0, a length.
  NeighbourList(const Box<D>& box, double support, double skin);
  ~NeighbourList();
  NeighbourList(NeighbourList&&) noexcept;
  NeighbourList& operator=(NeighbourList&&) noexcept;
  NeighbourList(const NeighbourList&) = delete;
  NeighbourList& operator=(const NeighbourList&) = delete;

  // x: n*D particle-major, unwrapped positions allowed; h: n smoothing lengths (> 0).
  // OpenMP-parallel over particles; the result is identical for any thread count.
  void build(std::span<const double> x, std::span<const double> h);
  // True when (S) above is violated (or the particle count changed, or never built).
  bool needs_rebuild(std::span<const double> x, std::span<const double> h) const;
  // Rebuild if needed; true when rebuilt.
  bool update(std::span<const double> x, std::span<const double> h);
  // Left-hand side of (S) for (x, h) against the state of the last build.
  double skin_used(std::span<const double> x, std::span<const double> h) const;

  std::size_t size() const { return n_; }
  // Neighbours of a, a itself excluded: ascending, or as found (set_order).
  std::span<const std::uint32_t> of(std::size_t a) const { return {indices_.data() + slot_[a], count_[a]}; }
  // Directed pairs: each unordered pair {a, b} counts twice (b in of(a), a in of(b)).
  std::size_t total_pairs() const { return total_pairs_; }
  // Number of build() calls so far (the first build included), and their wall time.
  std::size_t rebuild_count() const { return rebuild_count_; }
  double total_build_seconds() const { return total_build_seconds_; }
  const Box<D>& box() const { return box_; }
  double support() const { return support_; }
  double skin() const { return skin_; }
  const NeighbourBuildTimings& last_timings() const { return timings_; }
  // The order of the next builds' lists (default ascending).
  void set_order(ListOrder order) { order_ = order; }
  ListOrder order() const { return order_; }

 private:
  friend struct detail::NeighbourListHooks;  // search_choice.hpp
  struct Tree;  // the search buffers (src/neighbours/build_stages.hpp: nanoflann stays there)
  void keep_skin_state(std::span<const double> x, std::span<const double> h);
  Box<D> box_;
  double support_;
  double skin_;
  std::size_t n_ = 0;
  std::size_t rebuild_count_ = 0;
  double total_build_seconds_ = 0.0;
  std::size_t total_pairs_ = 0;
  // The lists, in particle order: a's is indices_[slot_[a], slot_[a] + count_[a]), in its
  // slot [slot_[a], slot_[a + 1]). The portable cell list and the k-d tree assemble them
  // packed (a slot is its list); the AVX-512 cell list sorts (as_found: copies) each list
  // into its slot where it is found, the slots sized at the last layout with room for a
  // few more (src/neighbours/list_slots.hpp).
  std::vector<std::size_t> slot_{0};
  std::vector<std::uint32_t> count_;
  detail::IndexBuffer indices_;
  bool slots_valid_ = false;  // the last build completed into slots (AVX-512 cells)
  std::vector<double> x0_, h0_;  // state of the last build, for the skin rule
  std::unique_ptr<Tree> tree_;
  NeighbourBuildTimings timings_;
  NeighbourSearch search_{};       // automatic
  NeighbourSearch last_search_{};  // automatic until built
  ListOrder order_ = ListOrder::ascending;
};

// The O(N^2) twin: the same criterion as NeighbourList, one sorted list per particle.
template <int D>
std::vector<std::vector<std::uint32_t>> brute_force_neighbours(const Box<D>& box,
                                                               std::span<const double> x,
                                                               std::span<const double> h,
                                                               double support,
                                                               double skin = 0.0);

extern template class NeighbourList<1>;
extern template class NeighbourList<2>;
extern template class NeighbourList<3>;

}  // namespace spmode
