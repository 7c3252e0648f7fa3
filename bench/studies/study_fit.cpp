// Frequency and growth-rate fits for the studies (study_fit.hpp).
#include "studies/study_fit.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace spmode {

namespace {

struct LinearFit {
  double a = 0, b = 0, ssr = std::numeric_limits<double>::infinity();
};

// a, b of A = a cos(w t) + b sin(w t) by linear least squares at fixed w.
LinearFit linear_fit(std::span<const double> t, std::span<const double> y, double w) {
  double cc = 0, ss = 0, cs = 0, cy = 0, sy = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double c = std::cos(w * t[i]), s = std::sin(w * t[i]);
    cc += c * c, ss += s * s, cs += c * s, cy += c * y[i], sy += s * y[i];
  }
  LinearFit f;
  const double det = cc * ss - cs * cs;
  if (!(std::abs(det) > 0)) return f;
  f.a = (cy * ss - sy * cs) / det;
  f.b = (sy * cc - cy * cs) / det;
  f.ssr = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double r = y[i] - f.a * std::cos(w * t[i]) - f.b * std::sin(w * t[i]);
    f.ssr += r * r;
  }
  return f;
}

OscillationFit fit_once(std::span<const double> t, std::span<const double> y, double guess) {
  // Coarse scan, log-spaced over [0.3, 3] x guess; the spacing (0.2%) is far below the
  // width of the least-squares minimum for a record of a few periods.
  double best_w = guess;
  LinearFit best;
  for (int i = 0; i <= 1200; ++i) {
    const double w = guess * 0.3 * std::pow(10.0, i / 1200.0);
    const LinearFit f = linear_fit(t, y, w);
    if (f.ssr < best.ssr) best = f, best_w = w;
  }
  // Gauss-Newton on (a, b, w).
  Eigen::Vector3d p(best.a, best.b, best_w);
  const std::size_t n = t.size();
  Eigen::MatrixXd J(n, 3);
  Eigen::VectorXd r(n);
  auto residuals = [&](const Eigen::Vector3d& q) {
    for (std::size_t i = 0; i < n; ++i) {
      const double c = std::cos(q[2] * t[i]), s = std::sin(q[2] * t[i]);
      r[i] = y[i] - q[0] * c - q[1] * s;
      J(i, 0) = c;
      J(i, 1) = s;
      J(i, 2) = t[i] * (-q[0] * s + q[1] * c);
    }
  };
  for (int it = 0; it < 50; ++it) {
    residuals(p);
    const Eigen::Vector3d step = (J.transpose() * J).ldlt().solve(J.transpose() * r);
    p += step;
    if (std::abs(step[2]) < 1e-15 * std::abs(p[2])) break;
  }
  residuals(p);
  const double ssr = r.squaredNorm();
  OscillationFit f;
  f.omega = std::abs(p[2]);
  f.amplitude = std::hypot(p[0], p[1]);
  f.samples = static_cast<int>(n);
  f.rms_residual = std::sqrt(ssr / static_cast<double>(n));
  const Eigen::Matrix3d cov = (J.transpose() * J).inverse() * (ssr / static_cast<double>(n - 3));
  f.omega_err = std::sqrt(std::max(0.0, cov(2, 2)));
  return f;
}

}  // namespace

OscillationFit fit_oscillation(std::span<const double> t, std::span<const double> a,
                               double omega_guess) {
  if (t.size() != a.size() || t.size() < 8 || !(omega_guess > 0))
    throw std::invalid_argument("fit_oscillation: needs >= 8 samples (t, A) of equal length and omega_guess > 0");
  OscillationFit f = fit_once(t, a, omega_guess);
  const std::size_t half = t.size() / 2;
  const OscillationFit first = fit_once(t.subspan(0, half), a.subspan(0, half), f.omega);
  const OscillationFit second = fit_once(t.subspan(half), a.subspan(half), f.omega);
  f.omega_spread = 0.5 * std::abs(first.omega - second.omega);
  return f;
}

OscillationFit fit_damped_oscillation(std::span<const double> t, std::span<const double> y,
                                      double omega_guess) {
  OscillationFit f = fit_oscillation(t, y, omega_guess);
  const std::size_t n = t.size();
  // Start: the undamped fit, gamma from the decay of the amplitude between the halves.
  const LinearFit lin = linear_fit(t, y, f.omega);
  Eigen::Vector4d p(lin.a, lin.b, f.omega, 0.0);
  Eigen::MatrixXd J(n, 4);
  Eigen::VectorXd r(n);
  auto residuals = [&](const Eigen::Vector4d& q) {
    for (std::size_t i = 0; i < n; ++i) {
      const double c = std::cos(q[2] * t[i]), s = std::sin(q[2] * t[i]), e = std::exp(-q[3] * t[i]);
      const double m = e * (q[0] * c + q[1] * s);
      r[i] = y[i] - m;
      J(i, 0) = e * c;
      J(i, 1) = e * s;
      J(i, 2) = e * t[i] * (-q[0] * s + q[1] * c);
      J(i, 3) = -t[i] * m;
    }
  };
  for (int it = 0; it < 100; ++it) {
    residuals(p);
    const Eigen::Vector4d step = (J.transpose() * J).ldlt().solve(J.transpose() * r);
    p += step;
    if (std::abs(step[2]) < 1e-15 * std::abs(p[2]) && std::abs(step[3]) < 1e-15 * std::abs(p[2])) break;
  }
  residuals(p);
  const double ssr = r.squaredNorm();
  f.omega = std::abs(p[2]);
  f.damping = p[3];
  f.amplitude = std::hypot(p[0], p[1]);
  f.rms_residual = std::sqrt(ssr / static_cast<double>(n));
  const Eigen::Matrix4d cov = (J.transpose() * J).inverse() * (ssr / static_cast<double>(n - 4));
  f.omega_err = std::sqrt(std::max(0.0, cov(2, 2)));
  f.damping_err = std::sqrt(std::max(0.0, cov(3, 3)));
  f.omega_spread = 0;  // not computed for the damped fit
  return f;
}

GrowthFit fit_growth(std::span<const double> t, std::span<const double> q, double lo, double hi) {
  GrowthFit g;
  std::size_t start = t.size();
  for (std::size_t i = 0; i < t.size(); ++i)
    if (q[i] >= lo) {
      start = i;
      break;
    }
  std::vector<double> ts, ls;
  for (std::size_t i = start; i < t.size() && q[i] <= hi; ++i)
    if (q[i] >= lo) ts.push_back(t[i]), ls.push_back(std::log(q[i]));
  g.samples = static_cast<int>(ts.size());
  if (ts.size() < 4) return g;
  double mt = 0, ml = 0;
  for (std::size_t i = 0; i < ts.size(); ++i) mt += ts[i], ml += ls[i];
  mt /= ts.size(), ml /= ts.size();
  double stt = 0, stl = 0;
  for (std::size_t i = 0; i < ts.size(); ++i)
    stt += (ts[i] - mt) * (ts[i] - mt), stl += (ts[i] - mt) * (ls[i] - ml);
  if (!(stt > 0)) return g;
  g.found = true;
  g.rate = stl / stt;
  double ssr = 0;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    const double r = ls[i] - ml - g.rate * (ts[i] - mt);
    ssr += r * r;
  }
  g.rate_err = std::sqrt(ssr / (ts.size() - 2) / stt);
  g.t_begin = ts.front();
  g.t_end = ts.back();
  return g;
}

}  // namespace spmode
