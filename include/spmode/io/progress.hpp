#pragma once
// A progress line on stderr for long runs: simulated time, percent, steps, dt, ETA.
// On a terminal it rewrites one line; otherwise it prints a log line every `interval_s`.
#include <chrono>
#include <cstdio>
#include <string>

namespace spmode {

class ProgressReporter {
 public:
  ProgressReporter(double t_start, double t_end, bool enabled, double interval_s = 10.0);
  void update(double t, double dt, long steps);  // cheap when nothing is printed
  void finish();                                 // ends the terminal line

 private:
  double t_start_, t_end_;
  bool enabled_, tty_;
  double interval_s_;
  std::chrono::steady_clock::time_point start_, last_print_;
  bool printed_ = false;
};

}  // namespace spmode
