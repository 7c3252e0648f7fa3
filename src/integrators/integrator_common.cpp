// make_integrator, option checks and the helpers shared by all integrators.
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "integrators/integrator_internal.hpp"
#include "integrators/ode.hpp"

namespace spmode {

const char* method_name(Method m) {
  switch (m) {
    case Method::erk: return "erk";
    case Method::cvode: return "cvode";
    case Method::leapfrog: return "leapfrog";
    case Method::bdf: return "bdf";
  }
  return "?";
}

namespace {

void check_options(const IntegratorOptions& o) {
  auto bad = [](const std::string& key, double value, const std::string& rule) {
    std::ostringstream msg;
    msg << "integrator option '" << key << "' = " << value << ": " << rule;
    throw std::invalid_argument(msg.str());
  };
  if (!(o.rtol > 0.0) || !std::isfinite(o.rtol)) bad("rtol", o.rtol, "must be finite and > 0");
  if (!(o.fixed_dt >= 0.0) || !std::isfinite(o.fixed_dt))
    bad("fixed_dt", o.fixed_dt, "must be finite and >= 0 (0: adaptive / CFL step)");
  if (!(o.cfl >= 0.0) || !std::isfinite(o.cfl)) bad("cfl", o.cfl, "must be finite and >= 0");
  if (o.max_steps <= 0) bad("max_steps", static_cast<double>(o.max_steps), "must be > 0");
  if (!(o.min_dt >= 0.0)) bad("min_dt", o.min_dt, "must be >= 0");
  // An option the method would ignore is an error, not silently dropped.
  if ((o.method == Method::cvode || o.method == Method::bdf) && o.fixed_dt > 0.0)
    bad("fixed_dt", o.fixed_dt,
        std::string(method_name(o.method)) + " has no fixed step (its error control sets every "
        "step): use method = \"erk\" or \"leapfrog\" for fixed steps, or fixed_dt = 0");
  if (o.method == Method::leapfrog && o.fixed_dt == 0.0 && o.cfl == 0.0)
    bad("cfl", o.cfl, "leapfrog needs cfl > 0 or fixed_dt > 0");
}

}  // namespace

std::unique_ptr<Integrator> make_integrator(const IntegratorOptions& options,
                                            RightHandSide& rhs, double t0,
                                            const std::vector<double>& y0) {
  check_options(options);
  if (y0.size() != rhs.layout().size())
    throw std::invalid_argument("make_integrator: state has " + std::to_string(y0.size()) +
                                " values, the RHS layout expects " +
                                std::to_string(rhs.layout().size()));
  switch (options.method) {
    case Method::erk: return detail::make_erk_integrator(options, rhs, t0, y0);
    case Method::cvode:
    case Method::bdf: return detail::make_cvode_integrator(options, rhs, t0, y0);
    case Method::leapfrog: return detail::make_leapfrog_integrator(options, rhs, t0, y0);
  }
  throw std::invalid_argument("make_integrator: unknown method");
}

namespace detail {

int RhsCall::operator()(double t, const double* y, double* ydot) noexcept {
  if (fatal) return -1;
  ++evals;
  try {
    last_rc = rhs->evaluate(t, y, ydot);
  } catch (const std::exception& e) {
    exception = std::current_exception();
    last_rc = -1;
    failure_rc = -1;
    failure = std::string("exception: ") + e.what();
    fatal = true;
    return last_rc;
  } catch (...) {
    exception = std::current_exception();
    last_rc = -1;
  }
  if (last_rc != 0) {
    failure_rc = last_rc;
    failure = rhs->last_error();
  }
  if (last_rc < 0) fatal = true;
  return last_rc;
}

std::string RhsCall::reason() const {
  if (failure_rc == 0) return "";
  std::string r = failure_rc > 0 ? "; last RHS recoverable failure (" : "; RHS failure (";
  r += std::to_string(failure_rc) + "): " + failure;
  return r;
}

bool check_advance_arguments(const RightHandSide& rhs, double t_out,
                             const std::vector<double>& y, double t) {
  if (y.size() != rhs.layout().size())
    throw std::invalid_argument("advance_to: state has " + std::to_string(y.size()) +
                                " values, the RHS layout expects " +
                                std::to_string(rhs.layout().size()));
  if (!std::isfinite(t_out) || t_out < t)
    throw std::invalid_argument("advance_to: t_out = " + format_time(t_out) +
                                " is before the current time t = " + format_time(t));
  return t_out > t;
}

void check_finite(const StateLayout& layout, const std::vector<double>& y, double t,
                  const std::string& integrator) {
  for (int ib = 0; ib < kNumBlocks; ++ib) {
    const auto b = static_cast<Block>(ib);
    const std::size_t w = layout.width(b);
    if (w == 0) continue;
    const auto view = layout.view(y.data(), b);
    for (std::size_t i = 0; i < view.size(); ++i) {
      if (!std::isfinite(view[i])) {
        std::ostringstream msg;
        msg << integrator << ": non-finite " << ode::block_name(b) << " component "
            << i % w << " of particle " << i / w << " (" << view[i] << ") at t = "
            << format_time(t);
        throw IntegrationError(t, "NON_FINITE", msg.str());
      }
    }
  }
}

std::string format_time(double t) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", t);
  return buf;
}

void throw_integration_failure(const std::string& name, double t, double t_out,
                               const std::string& flag, const std::string& why,
                               const RhsCall& call, IntegratorStats& stats) {
  std::ostringstream msg;
  msg << name << " failed at t = " << format_time(t) << " (advancing to " << format_time(t_out)
      << "): " << flag;
  if (!why.empty()) msg << ": " << why;
  msg << call.reason();
  stats.rhs_evals = call.evals;
  throw IntegrationError(t, flag, msg.str());
}

}  // namespace detail
}  // namespace spmode
