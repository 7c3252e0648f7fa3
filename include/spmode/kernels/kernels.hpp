#pragma once
// SPH smoothing kernels W(r, h) = sigma_D h^-D f(q), q = r/h (METHOD.md §5), in 1, 2, 3 D.
//
//   kind       f(q)                                             support   sigma_1, sigma_2, sigma_3
//   cubic      M4: (2-q)+^3/4 - (1-q)+^3                         2        2/3, 10/(7 pi), 1/pi
//   quintic    M6: (3-q)+^5 - 6(2-q)+^5 + 15(1-q)+^5              3        1/120, 7/(478 pi), 1/(120 pi)
//   gaussian   exp(-q^2) for q < 3, TRUNCATED to 0 for q >= 3    3        see below
//   wendland2  t = q/2: 1D (1-t)^3(1+3t); 2D/3D (1-t)^4(1+4t)   2        5/8, 7/(4 pi), 21/(16 pi)
//   wendland4  1D (1-t)^5(1+5t+8t^2); 2D/3D (1-t)^6(1+6t+35t^2/3)  2    3/4, 9/(4 pi), 495/(256 pi)
//
// (x)+ = max(x, 0).  The Wendland functions are those of Dehnen & Aly (2012, MNRAS 425,
// 1068, Table 1) with their support H set to 2h; their sigma is D&A's constant / 2^D
// (1D: 5/4, 3/2; 2D: 7/pi, 9/pi; 3D: 21/(2 pi), 495/(32 pi)), checked by exact
// symbolic integration and by quadrature in tests/test_kernels.cpp.
//
// Gaussian: truncated at q = 3 (r = 3h), where exp(-9) = 1.234e-4, so W jumps from
// sigma e^-9 h^-D to 0 at r = 3h (documented, deliberate).  sigma is recomputed so that
// the TRUNCATED kernel integrates to exactly 1:
//   1D: 1 / (sqrt(pi) erf 3)                 2D: 1 / (pi (1 - e^-9))
//   3D: 1 / (pi^(3/2) erf 3 - 6 pi e^-9)     [from ∫0^a q^2 e^-q^2 dq = sqrt(pi)/4 erf a - a e^-a^2 / 2]
//
// W is zero for q = r/h >= support (tested exactly).  In floating point, r = support*h
// can give r/h one ulp below support: compact kernels are then ~1e-47 or smaller there,
// the Gaussian still sigma e^-9 h^-D.  Neighbour searches should use r < support*h.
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

#include "spmode/core/physics.hpp"

namespace spmode {

namespace detail {

constexpr double kernel_pi = std::numbers::pi;
constexpr double erf3 = 0.99997790950300141455862722387;      // erf(3)
constexpr double exp_m9 = 1.2340980408667954949763669073e-4;  // exp(-9)

constexpr double pos(double x) { return x > 0.0 ? x : 0.0; }  // (x)+, compiles to maxsd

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

template <KernelKind K, int D>
struct Shape;

struct CubicShape {
  static constexpr double support = 2.0;
  static constexpr std::array<double, 3> joins{0.0, 1.0, 2.0};
  static constexpr double f(double q) {
    const double a = pos(2.0 - q), b = pos(1.0 - q);
    return 0.25 * a * a * a - b * b * b;
  }
  static constexpr double df(double q) {
    const double a = pos(2.0 - q), b = pos(1.0 - q);
    return -0.75 * a * a + 3.0 * b * b;
  }
  static constexpr double d2f(double q) { return 1.5 * pos(2.0 - q) - 6.0 * pos(1.0 - q); }
};
template <> struct Shape<KernelKind::cubic, 1> : CubicShape { static constexpr double sigma = 2.0 / 3.0; };
template <> struct Shape<KernelKind::cubic, 2> : CubicShape { static constexpr double sigma = 10.0 / (7.0 * kernel_pi); };
template <> struct Shape<KernelKind::cubic, 3> : CubicShape { static constexpr double sigma = 1.0 / kernel_pi; };

struct QuinticShape {
  static constexpr double support = 3.0;
  static constexpr std::array<double, 4> joins{0.0, 1.0, 2.0, 3.0};
  static constexpr double f(double q) {
    const double a = pos(3.0 - q), b = pos(2.0 - q), c = pos(1.0 - q);
    const double a2 = a * a, b2 = b * b, c2 = c * c;
    return a2 * a2 * a - 6.0 * b2 * b2 * b + 15.0 * c2 * c2 * c;
  }
  static constexpr double df(double q) {
    const double a = pos(3.0 - q), b = pos(2.0 - q), c = pos(1.0 - q);
    const double a2 = a * a, b2 = b * b, c2 = c * c;
    return -5.0 * a2 * a2 + 30.0 * b2 * b2 - 75.0 * c2 * c2;
  }
  static constexpr double d2f(double q) {
    const double a = pos(3.0 - q), b = pos(2.0 - q), c = pos(1.0 - q);
    return 20.0 * a * a * a - 120.0 * b * b * b + 300.0 * c * c * c;
  }
};
template <> struct Shape<KernelKind::quintic, 1> : QuinticShape { static constexpr double sigma = 1.0 / 120.0; };
template <> struct Shape<KernelKind::quintic, 2> : QuinticShape { static constexpr double sigma = 7.0 / (478.0 * kernel_pi); };
template <> struct Shape<KernelKind::quintic, 3> : QuinticShape { static constexpr double sigma = 1.0 / (120.0 * kernel_pi); };

struct GaussianShape {
  static constexpr double support = 3.0;  // truncation radius in units of h
  static constexpr std::array<double, 2> joins{0.0, 3.0};
  static double f(double q) { return q < support ? std::exp(-q * q) : 0.0; }
  static double df(double q) { return -2.0 * q * f(q); }
  static double d2f(double q) { return (4.0 * q * q - 2.0) * f(q); }
};
template <> struct Shape<KernelKind::gaussian, 1> : GaussianShape {
  static constexpr double sigma = std::numbers::inv_sqrtpi / erf3;
};
template <> struct Shape<KernelKind::gaussian, 2> : GaussianShape {
  static constexpr double sigma = 1.0 / (kernel_pi * (1.0 - exp_m9));
};
template <> struct Shape<KernelKind::gaussian, 3> : GaussianShape {
  static constexpr double sigma =
      1.0 / (kernel_pi / std::numbers::inv_sqrtpi * erf3 - 6.0 * kernel_pi * exp_m9);
};

// Wendland, support 2h, t = q/2 clamped to 1 so that (1 - t) = 0 outside the support.
// d/dq = (1/2) d/dt.
struct Wendland2Shape1D {
  static constexpr double support = 2.0;
  static constexpr std::array<double, 2> joins{0.0, 2.0};
  static constexpr double clamp_t(double q) { return q < 2.0 ? 0.5 * q : 1.0; }
  static constexpr double f(double q) {  // (1-t)^3 (1+3t)
    const double t = clamp_t(q), u = 1.0 - t;
    return u * u * u * (1.0 + 3.0 * t);
  }
  static constexpr double df(double q) {  // -6 t (1-t)^2
    const double t = clamp_t(q), u = 1.0 - t;
    return -6.0 * t * u * u;
  }
  static constexpr double d2f(double q) {  // -3 (1-t)(1-3t)
    const double t = clamp_t(q), u = 1.0 - t;
    return -3.0 * u * (1.0 - 3.0 * t);
  }
};
struct Wendland2Shape {
  static constexpr double support = 2.0;
  static constexpr std::array<double, 2> joins{0.0, 2.0};
  static constexpr double f(double q) {  // (1-t)^4 (1+4t)
    const double t = Wendland2Shape1D::clamp_t(q), u = 1.0 - t, u2 = u * u;
    return u2 * u2 * (1.0 + 4.0 * t);
  }
  static constexpr double df(double q) {  // -10 t (1-t)^3
    const double t = Wendland2Shape1D::clamp_t(q), u = 1.0 - t;
    return -10.0 * t * u * u * u;
  }
  static constexpr double d2f(double q) {  // -5 (1-t)^2 (1-4t)
    const double t = Wendland2Shape1D::clamp_t(q), u = 1.0 - t;
    return -5.0 * u * u * (1.0 - 4.0 * t);
  }
};
struct Wendland4Shape1D {
  static constexpr double support = 2.0;
  static constexpr std::array<double, 2> joins{0.0, 2.0};
  static constexpr double f(double q) {  // (1-t)^5 (1+5t+8t^2)
    const double t = Wendland2Shape1D::clamp_t(q), u = 1.0 - t, u2 = u * u;
    return u2 * u2 * u * (1.0 + t * (5.0 + 8.0 * t));
  }
  static constexpr double df(double q) {  // -7 t (1-t)^4 (1+4t)
    const double t = Wendland2Shape1D::clamp_t(q), u = 1.0 - t, u2 = u * u;
    return -7.0 * t * u2 * u2 * (1.0 + 4.0 * t);
  }
  static constexpr double d2f(double q) {  // -(7/2) (1-t)^3 (1+3t-24t^2)
    const double t = Wendland2Shape1D::clamp_t(q), u = 1.0 - t;
    return -3.5 * u * u * u * (1.0 + t * (3.0 - 24.0 * t));
  }
};
struct Wendland4Shape {
  static constexpr double support = 2.0;
  static constexpr std::array<double, 2> joins{0.0, 2.0};
  static constexpr double f(double q) {  // (1-t)^6 (1+6t+35t^2/3)
    const double t = Wendland2Shape1D::clamp_t(q), u = 1.0 - t, u3 = u * u * u;
    return u3 * u3 * (1.0 + t * (6.0 + (35.0 / 3.0) * t));
  }
  static constexpr double df(double q) {  // -(28/3) t (1-t)^5 (1+5t)
    const double t = Wendland2Shape1D::clamp_t(q), u = 1.0 - t, u2 = u * u;
    return -(28.0 / 3.0) * t * u2 * u2 * u * (1.0 + 5.0 * t);
  }
  static constexpr double d2f(double q) {  // -(14/3) (1-t)^4 (1+4t-35t^2)
    const double t = Wendland2Shape1D::clamp_t(q), u = 1.0 - t, u2 = u * u;
    return -(14.0 / 3.0) * u2 * u2 * (1.0 + t * (4.0 - 35.0 * t));
  }
};
template <> struct Shape<KernelKind::wendland2, 1> : Wendland2Shape1D { static constexpr double sigma = 5.0 / 8.0; };
template <> struct Shape<KernelKind::wendland2, 2> : Wendland2Shape { static constexpr double sigma = 7.0 / (4.0 * kernel_pi); };
template <> struct Shape<KernelKind::wendland2, 3> : Wendland2Shape { static constexpr double sigma = 21.0 / (16.0 * kernel_pi); };
template <> struct Shape<KernelKind::wendland4, 1> : Wendland4Shape1D { static constexpr double sigma = 3.0 / 4.0; };
template <> struct Shape<KernelKind::wendland4, 2> : Wendland4Shape { static constexpr double sigma = 9.0 / (4.0 * kernel_pi); };
template <> struct Shape<KernelKind::wendland4, 3> : Wendland4Shape { static constexpr double sigma = 495.0 / (256.0 * kernel_pi); };

}  // namespace detail

std::optional<KernelKind> kernel_from_name(std::string_view name);  // "cubic", "quintic", ...
std::string_view kernel_name(KernelKind kind);                       // inverse of kernel_from_name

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
  // dW/dh = -sigma h^-(D+1) [D f(q) + q f'(q)]  (METHOD.md §2, grad-h term)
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
// kind, so the per-pair calls inside f are direct and inlinable.
template <int D, class F>
decltype(auto) with_kernel(KernelKind kind, F&& f) {
  switch (kind) {
    case KernelKind::cubic: return f(Kernel<KernelKind::cubic, D>{});
    case KernelKind::quintic: return f(Kernel<KernelKind::quintic, D>{});
    case KernelKind::gaussian: return f(Kernel<KernelKind::gaussian, D>{});
    case KernelKind::wendland2: return f(Kernel<KernelKind::wendland2, D>{});
    case KernelKind::wendland4: return f(Kernel<KernelKind::wendland4, D>{});
  }
  throw std::invalid_argument("with_kernel: unknown KernelKind value " +
                              std::to_string(static_cast<int>(kind)));
}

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

// Support radius in units of h (W == 0 for r >= kernel_support(kind) * h).
constexpr double kernel_support(KernelKind kind) {
  switch (kind) {
    case KernelKind::cubic: return detail::CubicShape::support;
    case KernelKind::quintic: return detail::QuinticShape::support;
    case KernelKind::gaussian: return detail::GaussianShape::support;
    case KernelKind::wendland2: return detail::Wendland2Shape::support;
    case KernelKind::wendland4: return detail::Wendland4Shape::support;
  }
  throw std::invalid_argument("kernel_support: unknown KernelKind value");
}

// Runtime convenience (not for hot loops): dispatch on kind and dim each call.
double kernel_sigma(KernelKind kind, int dim);
double kernel_W(KernelKind kind, int dim, double r, double h);
double kernel_dWdr(KernelKind kind, int dim, double r, double h);
double kernel_d2Wdr2(KernelKind kind, int dim, double r, double h);
double kernel_dWdh(KernelKind kind, int dim, double r, double h);
double kernel_fourier(KernelKind kind, int dim, double k, double h);

}  // namespace spmode
