// Process CPU time for benchmarks: on a shared machine the 1-thread CPU time is close to
// the undisturbed wall time, while wall time also counts the time other processes held
// the core.
#pragma once

#include <ctime>

namespace spmode::bench {

inline double cpu_now() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

}  // namespace spmode::bench
