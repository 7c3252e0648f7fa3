#pragma once
// SPH smoothing kernels W(r, h) = sigma_D h^-D f(q), q = r/h (docs/method.md §5), in 1, 2, 3 D:
// the kernels of kernel_list.hpp with the shapes f of kernel_shapes.hpp.
//
// Derivatives df, d2f are exact analytic expressions; dW/dh = -sigma h^-(D+1) [D f + q f'].
// Fourier transform (W^(0) = 1): 1D ∫ W cos(kx) dx, 2D 2 pi ∫ W J0(kr) r dr,
// 3D 4 pi ∫ W sin(kr)/(kr) r^2 dr, computed by 16-point Gauss-Legendre on sub-intervals
// of each smooth piece of f, with at most 2 radians of phase (and length <= 0.5 h) per
// sub-interval, so the work grows like kh but the accuracy does not degrade: measured
// |error| <= 1e-14 for every kernel and dimension for kh <= 60 (against Richardson-
// extrapolated Simpson with an independent J0).  Not for hot loops.
//
// Hot loops: use Kernel<K, D> directly (everything inline, constexpr coefficients,
// branch-free piecewise forms via max(x, 0)); with_kernel<D>(kind, f) turns a runtime
// KernelKind into one compile-time instantiation, so there is no virtual call per pair.
#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include "spmode/kernels/kernel_list.hpp"
#include "spmode/kernels/kernel_shapes.hpp"

namespace spmode {

namespace detail {

template <int D>
constexpr double ipow(double x) {
  if constexpr (D == 1) return x;
  else if constexpr (D == 2) return x * x;
  else return x * x * x;
}

// 1D/2D/3D transform of a radial function in q-units, kappa = k h; f is the shape,
// joins the points in [0, support] between which f is smooth (first 0, last support).
double radial_fourier(int dim, double kappa, double sigma, double (*f)(double),
                      const double* joins, std::size_t njoins);

}  // namespace detail

// The case-file names of kernel_list.hpp ("cubic", "quintic", ...), and back.
std::optional<KernelKind> kernel_from_name(std::string_view name);
std::string_view kernel_name(KernelKind kind);  // throws std::invalid_argument for no kernel
// Every name, in list order, joined with ", " (for messages: "cubic, quintic, ...").
std::string kernel_name_list();

template <KernelKind K, int D>
struct Kernel {
  static_assert(D >= 1 && D <= 3, "kernels are defined in 1, 2 and 3 dimensions");
  using shape = detail::Shape<K, D>;

  static constexpr KernelKind kind = K;
  static constexpr int dim = D;
  static constexpr double support = shape::support;  // W == 0 for r >= support * h
  static constexpr double sigma = shape::sigma;      // D-dim normalisation of f
  static constexpr auto joins = shape::joins;        // q where f's pieces meet (0 .. support)

  static constexpr double f(double q) { return shape::f(q); }
  static constexpr double df(double q) { return shape::df(q); }
  static constexpr double d2f(double q) { return shape::d2f(q); }

  static constexpr double W(double r, double h) {
    const double hi = 1.0 / h;
    return sigma * detail::ipow<D>(hi) * f(r * hi);
  }
  static constexpr double dWdr(double r, double h) {
    const double hi = 1.0 / h;
    return sigma * detail::ipow<D>(hi) * hi * df(r * hi);
  }
  static constexpr double d2Wdr2(double r, double h) {
    const double hi = 1.0 / h;
    return sigma * detail::ipow<D>(hi) * hi * hi * d2f(r * hi);
  }
  // dW/dh = -sigma h^-(D+1) [D f(q) + q f'(q)]  (docs/method.md §2, grad-h term)
  static constexpr double dWdh(double r, double h) {
    const double hi = 1.0 / h, q = r * hi;
    return -sigma * detail::ipow<D>(hi) * hi * (D * f(q) + q * df(q));
  }
  static constexpr void W_dWdr(double r, double h, double& w, double& dw) {
    const double hi = 1.0 / h, q = r * hi, norm = sigma * detail::ipow<D>(hi);
    w = norm * f(q);
    dw = norm * hi * df(q);
  }
  // D-dimensional Fourier transform, W^(0) = 1 (see the header comment for accuracy).
  static double fourier(double k, double h) {
    return detail::radial_fourier(D, k * h, sigma, &shape::f, joins.data(), joins.size());
  }
};

// Calls f(Kernel<kind, D>{}) with the kernel chosen at run time: one instantiation per
// kind of kernel_list.hpp, so the per-pair calls inside f are direct and inlinable.
#define SPMODE_KERNEL_CASE(name) \
  case KernelKind::name: return f(Kernel<KernelKind::name, D>{});
template <int D, class F>
constexpr decltype(auto) with_kernel(KernelKind kind, F&& f) {
  switch (kind) { SPMODE_KERNEL_LIST(SPMODE_KERNEL_CASE) }
  throw std::invalid_argument("with_kernel: unknown KernelKind value " +
                              std::to_string(static_cast<int>(kind)));
}
#undef SPMODE_KERNEL_CASE

// Same, with the dimension also chosen at run time (dim must be 1, 2 or 3).
template <class F>
decltype(auto) with_kernel(KernelKind kind, int dim, F&& f) {
  switch (dim) {
    case 1: return with_kernel<1>(kind, f);
    case 2: return with_kernel<2>(kind, f);
    case 3: return with_kernel<3>(kind, f);
  }
  throw std::invalid_argument("kernel dimension must be 1, 2 or 3, got " + std::to_string(dim));
}

// Support radius in units of h (W == 0 for r >= kernel_support(kind) * h; the same in
// every dimension).
constexpr double kernel_support(KernelKind kind) {
  return with_kernel<1>(kind, [](auto k) { return decltype(k)::support; });
}

// Runtime convenience (not for hot loops): dispatch on kind and dim each call.
double kernel_sigma(KernelKind kind, int dim);
double kernel_W(KernelKind kind, int dim, double r, double h);
double kernel_dWdr(KernelKind kind, int dim, double r, double h);
double kernel_d2Wdr2(KernelKind kind, int dim, double r, double h);
double kernel_dWdh(KernelKind kind, int dim, double r, double h);
double kernel_fourier(KernelKind kind, int dim, double k, double h);

}  // namespace spmode
