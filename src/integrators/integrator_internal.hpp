#pragma once
// Pieces shared by the integrator implementations (not part of the public API).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include "spmode/integrators/integrators.hpp"

namespace spmode::detail {

// Calls rhs.evaluate, counting it and keeping its return code; an exception thrown by
// the RHS is kept (never propagated through SUNDIALS' C frames) and becomes return -1.
// A negative return is final: later calls return -1 without evaluating (CVODE 6.4's
// fixed-point solver would otherwise retry it as a convergence failure) until
// clear_fatal(); the integrators check `fatal` after every step.
struct RhsCall {
  RightHandSide* rhs = nullptr;
  long evals = 0;
  int last_rc = 0;
  bool fatal = false;
  int failure_rc = 0;        // code of the last non-zero return
  std::string failure;       // rhs->last_error() at that return
  std::exception_ptr exception;
  int operator()(double t, const double* y, double* ydot) noexcept;
  void clear_fatal() { fatal = false; }
  // Rethrows (once) the exception the RHS threw in the last call, if any.
  void rethrow_pending() {
    if (!exception) return;
    std::exception_ptr e = exception;
    exception = nullptr;
    std::rethrow_exception(e);
  }
  // "; RHS failure (<code>): <last_error>" when the RHS reported a failure, else "".
  std::string reason() const;
};

// Checks the caller's arguments of advance_to; returns false when t_out == t (nothing
// to do).
bool check_advance_arguments(const RightHandSide& rhs, double t_out,
                             const std::vector<double>& y, double t);

// Throws IntegrationError naming the block and particle of the first NaN/Inf in y.
void check_finite(const StateLayout& layout, const std::vector<double>& y, double t,
                  const std::string& integrator);

// The text of a SUNDIALS *GetReturnFlagName result, which is malloc'ed for the caller to
// free (the SUNDIALS 6 documentation of CVodeGetReturnFlagName and ERKStepGetReturnFlagName).
inline std::string take_flag_name(char* name) {
  std::string text = name ? name : "(unknown return flag)";
  std::free(name);
  return text;
}

// A step-size collapse threshold: options.min_dt relative to the output time scale.
inline double min_step(const IntegratorOptions& options, double t, double t_out) {
  const double scale = std::max({std::abs(t_out), std::abs(t), std::abs(t_out - t)});
  return options.min_dt * scale;
}

std::string format_time(double t);

// A fixed step above the Courant limit h/v_sig (RightHandSide::courant_dt, no CFL factor)
// is unstable: the reason an integrator with fixed steps stops before taking one.
// `step` is the step about to be taken, `fixed_dt` the option (they differ when the step
// was cut at the output time).
inline std::string courant_limit_reason(double step, double fixed_dt, double limit) {
  return "the fixed step " + format_time(step) +
         (step != fixed_dt ? " (fixed_dt = " + format_time(fixed_dt) + " cut at the output time)" : "") +
         " is above the Courant limit h/v_sig = " + format_time(limit) +
         " (a fixed step must stay below it; fixed_dt = 0 steps by the Courant or error control)";
}

// A 64-bit fingerprint of a state's bits (and its length), so that an integrator can tell
// whether the caller changed y between two advance_to calls without keeping a copy of it
// (72 bytes per particle in 3D MHD). Two different states share a fingerprint with
// probability about 2^-64.
inline std::uint64_t state_fingerprint(const std::vector<double>& y) {
  std::uint64_t h = 0x9E3779B97F4A7C15ull ^ y.size();
  for (double v : y) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    h = (h ^ bits) * 0xFF51AFD7ED558CCDull;  // multiply-xor mixing (MurmurHash3's constant)
    h ^= h >> 29;
  }
  return h;
}

// Throws the IntegrationError every integrator raises when it cannot reach t_out:
// "<name> failed at t = .. (advancing to ..): <flag>[: <why>]<call.reason()>", after
// recording the RHS evaluations made so far in stats.
[[noreturn]] void throw_integration_failure(const std::string& name, double t, double t_out,
                                            const std::string& flag, const std::string& why,
                                            const RhsCall& call, IntegratorStats& stats);

}  // namespace spmode::detail
