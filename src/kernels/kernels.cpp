// Non-inline parts of the SPH kernels: names, runtime dispatch and the Fourier transform
// by piecewise Gauss-Legendre quadrature (see include/spmode/kernels/kernels.hpp).
#include "spmode/kernels/kernels.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace spmode {

namespace {

constexpr int gl_points = 16;  // exact for polynomials of degree 31

struct GaussLegendre {
  std::array<double, gl_points> x{}, w{};  // nodes and weights on [-1, 1]
  GaussLegendre() {
    // Newton iteration on P_n from the Chebyshev-like initial guess (Numerical Recipes gauleg).
    const int n = gl_points;
    for (int i = 0; i < (n + 1) / 2; ++i) {
      double z = std::cos(std::numbers::pi * (i + 0.75) / (n + 0.5)), dp = 0.0;
      for (int it = 0; it < 100; ++it) {
        double p0 = 1.0, p1 = 0.0;
        for (int j = 1; j <= n; ++j) {
          const double p2 = p1;
          p1 = p0;
          p0 = ((2.0 * j - 1.0) * z * p1 - (j - 1.0) * p2) / j;
        }
        dp = n * (z * p0 - p1) / (z * z - 1.0);
        const double dz = p0 / dp;
        z -= dz;
        if (std::abs(dz) < 1e-16) break;
      }
      x[i] = -z;
      x[n - 1 - i] = z;
      w[i] = w[n - 1 - i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
  }
};

const GaussLegendre& gauss_legendre() {
  static const GaussLegendre gl;
  return gl;
}

// The radial factor of the D-dim transform at kappa q, times the volume element in q.
double transform_weight(int dim, double kappa, double q) {
  const double x = kappa * q;
  switch (dim) {
    case 1: return 2.0 * std::cos(x);                                   // ∫_-R^R cos(kx) dx
    case 2: return 2.0 * std::numbers::pi * q * std::cyl_bessel_j(0.0, x);
    default: {
      const double sinc = std::abs(x) < 1e-4 ? 1.0 - x * x / 6.0 : std::sin(x) / x;
      return 4.0 * std::numbers::pi * q * q * sinc;
    }
  }
}

}  // namespace

namespace detail {

double radial_fourier(int dim, double kappa, double sigma, double (*f)(double),
                      const double* joins, std::size_t njoins) {
  if (dim < 1 || dim > 3)
    throw std::invalid_argument("kernel dimension must be 1, 2 or 3, got " + std::to_string(dim));
  kappa = std::abs(kappa);
  const GaussLegendre& gl = gauss_legendre();
  constexpr double max_phase = 2.0, max_length = 0.5;  // per sub-interval (see header)
  double sum = 0.0;
  for (std::size_t p = 0; p + 1 < njoins; ++p) {
    const double a = joins[p], b = joins[p + 1], len = b - a;
    const int nsub = std::max(1, static_cast<int>(std::ceil(
                                     std::max(kappa * len / max_phase, len / max_length))));
    const double sub = len / nsub;
    for (int s = 0; s < nsub; ++s) {
      const double lo = a + s * sub, mid = lo + 0.5 * sub, half = 0.5 * sub;
      double piece = 0.0;
      for (int i = 0; i < gl_points; ++i) {
        const double q = mid + half * gl.x[i];
        piece += gl.w[i] * f(q) * transform_weight(dim, kappa, q);
      }
      sum += half * piece;
    }
  }
  return sigma * sum;
}

}  // namespace detail

std::optional<KernelKind> kernel_from_name(std::string_view name) {
  for (std::size_t i = 0; i < kernel_names().size(); ++i)
    if (kernel_names()[i] == name) return kernel_kinds()[i];
  return std::nullopt;
}

std::string_view kernel_name(KernelKind kind) {
  const auto i = static_cast<std::size_t>(kind);
  if (i < kernel_names().size()) return kernel_names()[i];
  throw std::invalid_argument("kernel_name: unknown KernelKind value " +
                              std::to_string(static_cast<int>(kind)));
}

std::string kernel_name_list() {
  std::string list;
  for (std::string_view name : kernel_names()) list += (list.empty() ? "" : ", ") + std::string(name);
  return list;
}

double kernel_sigma(KernelKind kind, int dim) {
  return with_kernel(kind, dim, [](auto k) { return decltype(k)::sigma; });
}
double kernel_W(KernelKind kind, int dim, double r, double h) {
  return with_kernel(kind, dim, [&](auto k) { return k.W(r, h); });
}
double kernel_dWdr(KernelKind kind, int dim, double r, double h) {
  return with_kernel(kind, dim, [&](auto k) { return k.dWdr(r, h); });
}
double kernel_d2Wdr2(KernelKind kind, int dim, double r, double h) {
  return with_kernel(kind, dim, [&](auto k) { return k.d2Wdr2(r, h); });
}
double kernel_dWdh(KernelKind kind, int dim, double r, double h) {
  return with_kernel(kind, dim, [&](auto k) { return k.dWdh(r, h); });
}
double kernel_fourier(KernelKind kind, int dim, double k, double h) {
  return with_kernel(kind, dim, [&](auto kern) { return kern.fourier(k, h); });
}

}  // namespace spmode
