// CVODE: Adams-Moulton with the fixed-point (optionally Anderson-accelerated) nonlinear
// solver ("cvode"), or BDF with Newton + matrix-free SPGMR, no preconditioner,
// difference-quotient Jv ("bdf"). CVODE retries a step after a positive RHS return.
// No Courant cap: CVODE's own error and convergence control set the step (cfl unused).
#include <chrono>
#include <stdexcept>

#include <cvode/cvode.h>
#include <cvode/cvode_ls.h>
#include <sunlinsol/sunlinsol_spgmr.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include "integrators/integrator_internal.hpp"
#include "integrators/ode.hpp"

namespace spmode {
namespace {

// Anderson acceleration depth of the fixed-point solver (0: plain functional iteration,
// as the classic Adams-PECE codes). IntegratorOptions has no field for it yet.
constexpr int kAndersonDepth = 0;

class CvodeIntegrator final : public Integrator {
 public:
  CvodeIntegrator(const IntegratorOptions& options, RightHandSide& rhs, double t0,
                  const std::vector<double>& y0)
      : options_(options), rhs_(rhs), ctx_(ode::make_context()), last_y_(detail::state_fingerprint(y0)),
        last_t_(t0) {
    bdf_ = options.method == Method::bdf;
    name_ = bdf_ ? "cvode:bdf-spgmr" : "cvode:adams-fixedpoint";
    call_.rhs = &rhs;
    // SUNDIALS copies the tolerances: the vector is freed when the constructor returns.
    const ode::VectorPtr atol = ode::make_block_tolerances(rhs.layout(), options.atol, ctx_.get());
    std::vector<double> y0_copy = y0;  // SUNDIALS copies the initial state; freed on return
    ode::VectorPtr y0v = ode::make_view(y0_copy, ctx_.get());
    mem_.reset(CVodeCreate(bdf_ ? CV_BDF : CV_ADAMS, ctx_.get()));
    if (!mem_) throw std::runtime_error("CVodeCreate failed");
    void* m = mem_.get();
    check(CVodeSetErrHandlerFn(m, &CvodeIntegrator::error_handler, this), "SetErrHandlerFn");
    check(CVodeInit(m, &CvodeIntegrator::rhs_fn, t0, y0v.get()), "Init");
    check(CVodeSetUserData(m, this), "SetUserData");
    check(CVodeSVtolerances(m, options.rtol, atol.get()), "SVtolerances");
    check(CVodeSetMaxNumSteps(m, options.max_steps), "SetMaxNumSteps");
    if (bdf_) {
      linear_solver_.reset(SUNLinSol_SPGMR(y0v.get(), SUN_PREC_NONE, 0, ctx_.get()));
      if (!linear_solver_) throw std::runtime_error("SUNLinSol_SPGMR failed");
      check(CVodeSetLinearSolver(m, linear_solver_.get(), nullptr), "SetLinearSolver");
    } else {
      nonlinear_solver_.reset(SUNNonlinSol_FixedPoint(y0v.get(), kAndersonDepth, ctx_.get()));
      if (!nonlinear_solver_) throw std::runtime_error("SUNNonlinSol_FixedPoint failed");
      check(CVodeSetNonlinearSolver(m, nonlinear_solver_.get()), "SetNonlinearSolver");
    }
  }

  void advance_to(double t_out, std::vector<double>& y, double& t) override {
    if (!detail::check_advance_arguments(rhs_, t_out, y, t)) return;
    const auto wall0 = std::chrono::steady_clock::now();
    ode::VectorPtr yv = ode::make_view(y, ctx_.get());
    void* m = mem_.get();
    if (t != last_t_ || detail::state_fingerprint(y) != last_y_) {
      absorb_counters();
      check(CVodeReInit(m, t, yv.get()), "ReInit");
      prev_ = {};
    }
    check(CVodeSetStopTime(m, t_out), "SetStopTime");
    call_.clear_fatal();
    long steps_here = 0;
    while (true) {
      if (steps_here >= options_.max_steps)
        fail(t, t_out, "CV_TOO_MUCH_WORK",
             "more than max_steps = " + std::to_string(options_.max_steps) +
                 " steps in one advance_to");
      double tret = t;
      sundials_message_.clear();
      const int flag = CVode(m, t_out, yv.get(), &tret, CV_ONE_STEP);
      if (call_.exception) {
        auto e = call_.exception;
        call_.exception = nullptr;
        std::rethrow_exception(e);
      }
      absorb_counters();
      if (flag < 0 && call_.fatal)  // CVODE may report it as a convergence failure
        fail(t, t_out, "RHS_FAILURE",
             std::string("CVODE returned ") + detail::take_flag_name(CVodeGetReturnFlagName(flag)) + ": " +
                 sundials_message_);
      if (flag < 0) fail(t, t_out, detail::take_flag_name(CVodeGetReturnFlagName(flag)), sundials_message_);
      if (call_.fatal) {  // an accepted step after a swallowed negative return
        t = flag == CV_TSTOP_RETURN ? t_out : tret;
        fail(t, t_out, "RHS_FAILURE", "CVODE retried an unrecoverable RHS failure");
      }
      ++steps_here;
      ++stats_.steps;
      CVodeGetLastStep(m, &stats_.last_dt);
      const bool done = flag == CV_TSTOP_RETURN;
      t = done ? t_out : tret;
      if (!done && std::abs(stats_.last_dt) < detail::min_step(options_, t, t_out))
        fail(t, t_out, "STEP_BELOW_MIN_DT",
             "step size " + detail::format_time(stats_.last_dt) + " below min_dt");
      notify_step(t, stats_.last_dt, stats_.steps);
      if (done) break;
    }
    stats_.rhs_evals = call_.evals;
    detail::check_finite(rhs_.layout(), y, t, name_);
    last_y_ = detail::state_fingerprint(y);
    last_t_ = t;
    stats_.wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  }

  const IntegratorStats& stats() const override {
    stats_.rhs_evals = call_.evals;
    return stats_;
  }
  std::string name() const override { return name_; }

 private:
  struct Counters {
    long netf = 0, ncf = 0;
  };

  static int rhs_fn(realtype t, N_Vector y, N_Vector ydot, void* user_data) {
    auto* self = static_cast<CvodeIntegrator*>(user_data);
    return self->call_(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
  }

  static void error_handler(int code, const char*, const char* function, char* msg,
                            void* user_data) {
    if (code == CV_WARNING) return;
    auto* self = static_cast<CvodeIntegrator*>(user_data);
    self->sundials_message_ = std::string(function) + ": " + msg;
  }

  // Counters restart at 0 on CVodeReInit; accumulate their increments.
  void absorb_counters() {
    Counters now;
    CVodeGetNumErrTestFails(mem_.get(), &now.netf);
    CVodeGetNumNonlinSolvConvFails(mem_.get(), &now.ncf);
    stats_.error_test_failures += now.netf - prev_.netf;
    stats_.nonlinear_failures += now.ncf - prev_.ncf;
    prev_ = now;
  }

  void check(int flag, const char* what) const {
    if (flag < 0)
      throw std::runtime_error(name_ + ": CVode" + what + " failed: " +
                               detail::take_flag_name(CVodeGetReturnFlagName(flag)) + " " + sundials_message_);
  }

  [[noreturn]] void fail(double t, double t_out, const std::string& flag,
                         const std::string& why) const {
    detail::throw_integration_failure(name_, t, t_out, flag, why, call_, stats_);
  }

  IntegratorOptions options_;
  RightHandSide& rhs_;
  ode::ContextPtr ctx_;  // first among SUNDIALS objects: destroyed last
  ode::LinearSolverPtr linear_solver_;
  ode::NonlinearSolverPtr nonlinear_solver_;
  ode::MemoryPtr<CVodeFree> mem_;  // destroyed before the solvers it uses
  detail::RhsCall call_;
  mutable IntegratorStats stats_;
  std::string name_;
  std::string sundials_message_;
  std::uint64_t last_y_;  // state_fingerprint of the state the last advance_to returned
  double last_t_;
  bool bdf_ = false;
  Counters prev_;
};

}  // namespace

namespace detail {
std::unique_ptr<Integrator> make_cvode_integrator(const IntegratorOptions& options,
                                                  RightHandSide& rhs, double t0,
                                                  const std::vector<double>& y0) {
  return std::make_unique<CvodeIntegrator>(options, rhs, t0, y0);
}
}  // namespace detail
}  // namespace spmode
