#pragma once
// The shapes of the SPH kernels of kernel_list.hpp: W(r, h) = sigma_D h^-D f(q), q = r/h
// (docs/method.md §5), in 1, 2, 3 D. Kernel<K, D> (kernels.hpp) builds W and its derivatives
// from detail::Shape<K, D>: support, joins (q where the smooth pieces of f meet, from 0
// to support), f, df, d2f (exact analytic derivatives in q) and sigma. A new kernel is one
// Shape specialisation per dimension here and one line in kernel_list.hpp.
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
#include <array>
#include <cmath>
#include <numbers>

#include "spmode/kernels/kernel_list.hpp"

namespace spmode::detail {

constexpr double kernel_pi = std::numbers::pi;
constexpr double erf3 = 0.99997790950300141455862722387;      // erf(3)
constexpr double exp_m9 = 1.2340980408667954949763669073e-4;  // exp(-9)

constexpr double pos(double x) { return x > 0.0 ? x : 0.0; }  // (x)+, compiles to maxsd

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

}  // namespace spmode::detail
