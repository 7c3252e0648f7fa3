#pragma once
// What every integrator of src/integrators/ keeps and checks alike (private): its options,
// the RHS and the counted call into it, its statistics and name, and the (t, y) it last
// returned, from which it tells whether the caller changed the state between two calls.
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "integrators/integrator_internal.hpp"

namespace spmode::detail {

class IntegratorBase : public Integrator {
 public:
  const IntegratorStats& stats() const override {
    stats_.rhs_evals = call_.evals;
    return stats_;
  }
  std::string name() const override { return name_; }

 protected:
  using Clock = std::chrono::steady_clock;

  IntegratorBase(const IntegratorOptions& options, RightHandSide& rhs, double t0,
                 const std::vector<double>& y0, std::string name);

  // Whether (t, y) differs from what the last advance_to returned (at first: (t0, y0)).
  bool state_changed(double t, const std::vector<double>& y) const {
    return t != last_t_ || state_fingerprint(y) != last_y_;
  }
  // Throws `flag` (the integrator's too-much-work name) once steps_here reached max_steps.
  void check_step_budget(long steps_here, double t, double t_out, const char* flag) const;
  // A step of size dt that did not land on t_out: below min_dt it is a blow-up.
  void check_min_step(double dt, double t, double t_out) const;
  // The end of a successful advance_to at (t, y): counts the RHS evaluations, checks that
  // y is finite, remembers (t, y) and adds the wall time since `start`.
  void finish_advance(const std::vector<double>& y, double t, Clock::time_point start);
  [[noreturn]] void fail(double t, double t_out, const std::string& flag,
                         const std::string& why) const {
    throw_integration_failure(name_, t, t_out, flag, why, call_, stats_);
  }

  IntegratorOptions options_;
  RightHandSide& rhs_;
  RhsCall call_;
  mutable IntegratorStats stats_;
  std::string name_;

 private:
  std::uint64_t last_y_;  // state_fingerprint of the state the last advance_to returned
  double last_t_;
};

}  // namespace spmode::detail
