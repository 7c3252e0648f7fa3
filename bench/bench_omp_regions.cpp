// What an OpenMP parallel region and a barrier cost on this machine with 2 threads: the
// neighbour-list build's small loops (tens of microseconds of work) each were a region.
// With OMP_WAIT_POLICY=passive, as the benchmarks here run, an idle thread sleeps and every
// region or barrier wakes it. The fastest of 5 rounds of 2000 empty regions, and of 2000
// regions of 10 barriers each (less one empty region), microseconds per region / barrier.
//
//   OMP_WAIT_POLICY=passive build/bench_omp_regions
//   build/bench_omp_regions                            (libgomp's default: spin, then sleep)
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

int main() {
  constexpr int kRegions = 2000, kBarriers = 10, kRounds = 5;
  using clock = std::chrono::steady_clock;
  double region = 1e300, with_barriers = 1e300;
  int sink = 0;
  for (int round = 0; round < kRounds; ++round) {
    const auto t0 = clock::now();
    for (int i = 0; i < kRegions; ++i) {
#pragma omp parallel num_threads(2) reduction(+ : sink)
      sink += omp_get_thread_num();
    }
    const auto t1 = clock::now();
    for (int i = 0; i < kRegions; ++i) {
#pragma omp parallel num_threads(2)
      for (int k = 0; k < kBarriers; ++k) {
#pragma omp barrier
      }
    }
    const auto t2 = clock::now();
    region = std::min(region, std::chrono::duration<double, std::micro>(t1 - t0).count() / kRegions);
    with_barriers = std::min(with_barriers, std::chrono::duration<double, std::micro>(t2 - t1).count() / kRegions);
  }
  std::printf("threads 2 (thread-number sum %d): one parallel region %.1f us, one barrier %.1f us\n", sink,
              region, (with_barriers - region) / kBarriers);
  return 0;
}
