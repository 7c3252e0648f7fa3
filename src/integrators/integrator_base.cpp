// The state and checks shared by the integrators (integrator_base.hpp).
#include "integrators/integrator_base.hpp"

#include <cmath>

namespace spmode::detail {

IntegratorBase::IntegratorBase(const IntegratorOptions& options, RightHandSide& rhs, double t0,
                               const std::vector<double>& y0, std::string name)
    : options_(options), rhs_(rhs), name_(std::move(name)), last_y_(state_fingerprint(y0)),
      last_t_(t0) {
  call_.rhs = &rhs;
}

void IntegratorBase::check_step_budget(long steps_here, double t, double t_out,
                                       const char* flag) const {
  if (steps_here >= options_.max_steps)
    fail(t, t_out, flag,
         "more than max_steps = " + std::to_string(options_.max_steps) + " steps in one advance_to");
}

void IntegratorBase::check_min_step(double dt, double t, double t_out) const {
  if (std::abs(dt) < min_step(options_, t, t_out))
    fail(t, t_out, "STEP_BELOW_MIN_DT", "step size " + format_time(dt) + " below min_dt");
}

void IntegratorBase::finish_advance(const std::vector<double>& y, double t, Clock::time_point start) {
  stats_.rhs_evals = call_.evals;
  check_finite(rhs_.layout(), y, t, name_);
  last_y_ = state_fingerprint(y);
  last_t_ = t;
  stats_.wall_s += std::chrono::duration<double>(Clock::now() - start).count();
}

}  // namespace spmode::detail
