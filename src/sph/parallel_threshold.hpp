#pragma once
// When the particle passes of a scheme run on OpenMP threads. Threads only pay when a pass
// has enough work: waking a sleeping (passive) thread and the barrier at the end cost tens
// of microseconds, and a spinning one on a busy core up to a scheduler tick (GSPM on the
// 1D RJ2a tube under load: 6.4 s instead of 0.19 s). Work of one pass ~ listed pairs +
// particles; the threshold is measured (docs/performance.md, "Small N"). The passes are in
// gather form, so serial and threaded runs give the same bits.
#include <cstddef>
#include <vector>

namespace spmode::detail {

inline constexpr std::size_t kParallelWork = 40000;  // ~1 ms of one-core work per pass

// brute: the scheme uses brute_lists (tests); else list (a NeighbourList).
template <class List, class Index>
bool enough_work_for_threads(std::size_t particles, bool brute,
                             const std::vector<std::vector<Index>>& brute_lists, const List& list) {
  std::size_t listed = 0;
  if (brute) {
    for (const auto& l : brute_lists) listed += l.size();
  } else {
    listed = list.total_pairs();
  }
  return particles + listed >= kParallelWork;
}

}  // namespace spmode::detail
