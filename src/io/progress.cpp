#include "spmode/io/progress.hpp"

#include <unistd.h>

#include <algorithm>

namespace spmode {

ProgressReporter::ProgressReporter(double t_start, double t_end, bool enabled, double interval_s)
    : t_start_(t_start), t_end_(t_end), enabled_(enabled), tty_(isatty(fileno(stderr)) != 0),
      interval_s_(tty_ ? 0.2 : interval_s), start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

void ProgressReporter::update(double t, double dt, long steps) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (std::chrono::duration<double>(now - last_print_).count() < interval_s_) return;
  last_print_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double frac = std::clamp((t - t_start_) / std::max(t_end_ - t_start_, 1e-300), 0.0, 1.0);
  const double eta = frac > 0 ? elapsed * (1 - frac) / frac : 0.0;
  std::fprintf(stderr, "%st = %.5g / %.5g (%5.1f%%)  steps %ld  dt %.3e  elapsed %.1fs  ETA %.1fs%s",
               tty_ ? "\r" : "", t, t_end_, 100 * frac, steps, dt, elapsed, eta, tty_ ? "  " : "\n");
  std::fflush(stderr);
  printed_ = true;
}

void ProgressReporter::finish() {
  if (enabled_ && tty_ && printed_) std::fputc('\n', stderr);
  printed_ = false;
}

}  // namespace spmode
