#pragma once
// Which search NeighbourList::build uses. The library picks it (automatic); choosing one,
// and asking which one ran, are hooks for the tests and benchmarks, kept out of the public
// header. Private to src/neighbours/ (and the tests, which see src/).
#include "spmode/neighbours/neighbours.hpp"

namespace spmode {

// automatic: the cell list, unless the particles' extent in an open dimension would need
// more cells than a few per particle (a far outlier, say), where bins could no longer be a
// search radius wide; then the k-d tree. (Declared opaque in neighbours.hpp.)
enum class NeighbourSearch : int { automatic = 0, cells = 1, kd_tree = 2 };

namespace detail {
struct NeighbourListHooks {
  template <int D>
  static void set_search(NeighbourList<D>& list, NeighbourSearch search) {
    list.search_ = search;
  }
  template <int D>
  static NeighbourSearch last_search(const NeighbourList<D>& list) {
    return list.last_search_;
  }
};
}  // namespace detail

// The search of the list's next builds (default automatic).
template <int D>
void set_search(NeighbourList<D>& list, NeighbourSearch search) {
  detail::NeighbourListHooks::set_search(list, search);
}

// The search the list's last build used (cells or kd_tree).
template <int D>
NeighbourSearch last_search(const NeighbourList<D>& list) {
  return detail::NeighbourListHooks::last_search(list);
}

}  // namespace spmode
