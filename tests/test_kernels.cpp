// Tests for the SPH kernels (include/spmode/kernels/kernels.hpp, docs/method.md §5): normalisation,
// second moments, analytic derivatives, continuity/support, Fourier transforms, dispatch.
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <span>
#include <set>
#include <string>
#include <vector>

#include "spmode/kernels/kernels.hpp"

using namespace spmode;

namespace {

constexpr double pi = std::numbers::pi;
constexpr std::span<const KernelKind> all_kinds = kernel_kinds();  // the list, in order

// Calls f(Kernel<K, D>{}) for every kernel kind in 1, 2 and 3 D.
template <class F>
void for_each_kernel(F&& f) {
  for (KernelKind k : all_kinds) {
    with_kernel<1>(k, f);
    with_kernel<2>(k, f);
    with_kernel<3>(k, f);
  }
}

// Surface of the unit sphere in D dimensions (1D: the two points ±1).
double unit_sphere(int dim) { return dim == 1 ? 2.0 : dim == 2 ? 2.0 * pi : 4.0 * pi; }

// ---- Reference kernel shapes written independently from docs/method.md §5 / Dehnen & Aly ----

double reference_f(KernelKind kind, int dim, double q) {
  const double t = q / 2.0;
  switch (kind) {
    case KernelKind::cubic:
      if (q < 1.0) return 1.0 - 1.5 * q * q + 0.75 * q * q * q;
      if (q < 2.0) return std::pow(2.0 - q, 3) / 4.0;
      return 0.0;
    case KernelKind::quintic: {
      double f = 0.0;
      if (q < 3.0) f += std::pow(3.0 - q, 5);
      if (q < 2.0) f -= 6.0 * std::pow(2.0 - q, 5);
      if (q < 1.0) f += 15.0 * std::pow(1.0 - q, 5);
      return f;
    }
    case KernelKind::gaussian: return q < 3.0 ? std::exp(-q * q) : 0.0;
    case KernelKind::wendland2:
      if (t >= 1.0) return 0.0;
      return dim == 1 ? std::pow(1 - t, 3) * (1 + 3 * t) : std::pow(1 - t, 4) * (1 + 4 * t);
    case KernelKind::wendland4:
      if (t >= 1.0) return 0.0;
      return dim == 1 ? std::pow(1 - t, 5) * (1 + 5 * t + 8 * t * t)
                      : std::pow(1 - t, 6) * (1 + 6 * t + 35.0 / 3.0 * t * t);
  }
  return NAN;
}

// Beta(a+1, b+1) = a! b! / (a+b+1)! = ∫0^1 t^a (1-t)^b dt, for integers a, b >= 0.
double beta_int(int a, int b) { return std::exp(std::lgamma(a + 1.0) + std::lgamma(b + 1.0) - std::lgamma(a + b + 2.0)); }

// Exact ∫0^R q^n f(q) dq for the reference shapes (no quadrature):
// truncated powers: ∫0^c q^n (c-q)^m dq = c^(n+m+1) B(n+1, m+1);
// Wendland u^a Σ p_i t^i with q = 2t: 2^(n+1) Σ p_i B(n+i+1, a+1);
// Gaussian: I0 = sqrt(pi)/2 erf 3, I1 = (1 - e^-9)/2, In = (n-1)/2 I(n-2) - 3^(n-1) e^-9 / 2.
double exact_moment(KernelKind kind, int dim, int n) {
  auto truncated_powers = [n](std::initializer_list<std::pair<double, double>> terms, int m) {
    double s = 0.0;
    for (auto [coeff, c] : terms) s += coeff * std::pow(c, n + m + 1) * beta_int(n, m);
    return s;
  };
  auto wendland = [n](int a, std::initializer_list<double> p) {
    double s = 0.0;
    int i = 0;
    for (double pi_ : p) s += pi_ * beta_int(n + i++, a);
    return std::pow(2.0, n + 1) * s;
  };
  switch (kind) {
    case KernelKind::cubic: return truncated_powers({{0.25, 2.0}, {-1.0, 1.0}}, 3);
    case KernelKind::quintic: return truncated_powers({{1.0, 3.0}, {-6.0, 2.0}, {15.0, 1.0}}, 5);
    case KernelKind::wendland2: return dim == 1 ? wendland(3, {1.0, 3.0}) : wendland(4, {1.0, 4.0});
    case KernelKind::wendland4:
      return dim == 1 ? wendland(5, {1.0, 5.0, 8.0}) : wendland(6, {1.0, 6.0, 35.0 / 3.0});
    case KernelKind::gaussian: {
      const double a = 3.0, e = std::exp(-a * a);
      double I[5];
      I[0] = std::sqrt(pi) / 2.0 * std::erf(a);
      I[1] = (1.0 - e) / 2.0;
      for (int j = 2; j <= 4; ++j) I[j] = (j - 1) / 2.0 * I[j - 2] - std::pow(a, j - 1) * e / 2.0;
      return I[n];
    }
  }
  return NAN;
}

// ---- Quadratures local to the test (independent of src/kernels/kernels.cpp) ----

// 24-point Gauss-Legendre nodes/weights on [-1, 1] by Newton iteration (Golub-Welsch free).
struct GL24 {
  static constexpr int n = 24;
  double x[n], w[n];
  GL24() {
    for (int i = 0; i < n; ++i) {
      double z = std::cos(pi * (i + 0.75) / (n + 0.5)), dp = 0;
      for (int it = 0; it < 100; ++it) {
        double p0 = 1, p1 = 0;
        for (int j = 1; j <= n; ++j) {
          double p2 = p1;
          p1 = p0;
          p0 = ((2 * j - 1) * z * p1 - (j - 1) * p2) / j;
        }
        dp = n * (z * p0 - p1) / (z * z - 1);
        double dz = p0 / dp;
        z -= dz;
        if (std::abs(dz) < 1e-16) break;
      }
      x[i] = z;
      w[i] = 2 / ((1 - z * z) * dp * dp);
    }
  }
};
const GL24 gl24;

// ∫ g over [a, b] by 24-point Gauss-Legendre on m equal sub-intervals.
template <class G>
double gauss_legendre(G&& g, double a, double b, int m) {
  double s = 0.0, len = (b - a) / m;
  for (int j = 0; j < m; ++j) {
    const double mid = a + (j + 0.5) * len;
    for (int i = 0; i < GL24::n; ++i) s += gl24.w[i] * g(mid + 0.5 * len * gl24.x[i]);
  }
  return 0.5 * len * s;
}

// ∫ g over [a, b] by composite Simpson with 2m intervals. The end points are taken
// one ulp inside, i.e. as the piece's one-sided limits (the truncated Gaussian is 0 AT
// q = 3 but e^-9 just inside).
template <class G>
double simpson(G&& g, double a, double b, int m) {
  const double dx = (b - a) / (2 * m);
  double s = g(std::nextafter(a, b)) + g(std::nextafter(b, a));
  for (int i = 1; i < 2 * m; ++i) s += (i % 2 ? 4.0 : 2.0) * g(a + i * dx);
  return s * dx / 3.0;
}

// ∫ W(r) r^p dV over the support, piecewise between the joins (r = q h), by `rule`.
template <class K, class Rule>
double radial_integral(double h, int power, Rule&& rule) {
  double s = 0.0;
  for (std::size_t j = 0; j + 1 < K::joins.size(); ++j) {
    s += rule([&](double r) { return std::pow(r, K::dim - 1 + power) * K::W(r, h); },
              K::joins[j] * h, K::joins[j + 1] * h);
  }
  return unit_sphere(K::dim) * s;
}

// J0 by its integral representation J0(x) = (1/pi) ∫0^pi cos(x sin θ) dθ, midpoint rule
// (spectrally accurate for a periodic integrand: error ~ J_2n(x), negligible for
// 2n = 400 > x = kr <= 135 used here; 400 points measured ~1e-14 against std::cyl_bessel_j).
double bessel_j0_reference(double x) {
  constexpr int n = 200;
  double s = 0.0;
  for (int i = 0; i < n; ++i) s += std::cos(x * std::sin(pi * (i + 0.5) / n));
  return s / n;
}

// Independent Fourier transform: composite Simpson on each smooth piece.
template <class K>
double fourier_reference(double k, double h, int m) {
  double s = 0.0;
  for (std::size_t j = 0; j + 1 < K::joins.size(); ++j) {
    auto integrand = [&](double r) {
      const double w = K::W(r, h);
      if (K::dim == 1) return 2.0 * w * std::cos(k * r);
      if (K::dim == 2) return 2.0 * pi * r * w * bessel_j0_reference(k * r);
      return 4.0 * pi * r * r * w * (k * r == 0.0 ? 1.0 : std::sin(k * r) / (k * r));
    };
    s += simpson(integrand, K::joins[j] * h, K::joins[j + 1] * h, m);
  }
  return s;
}

template <class K>
std::string label(K) {
  return std::string(kernel_name(K::kind)) + " " + std::to_string(K::dim) + "D";
}

}  // namespace

TEST_CASE("kernel shapes match the docs/method.md §5 / Dehnen & Aly forms pointwise") {
  for_each_kernel([](auto kern) {
    using K = decltype(kern);
    INFO(label(kern));
    CHECK(K::support == kernel_support(K::kind));
    for (double q = 0.0; q <= K::support + 0.5; q += 0.0625) {
      // The branch-free (x)+ forms and the textbook piecewise forms agree to rounding.
      CHECK(K::f(q) == doctest::Approx(reference_f(K::kind, K::dim, q)).epsilon(1e-13).scale(1.0));
    }
  });
}

TEST_CASE("kernels are normalised: ∫ W dV = 1") {
  for_each_kernel([](auto kern) {
    using K = decltype(kern);
    INFO(label(kern));
    // sigma against the exact moment of the reference shape: only rounding (1e-14).
    const double exact = K::sigma * unit_sphere(K::dim) * exact_moment(K::kind, K::dim, K::dim - 1);
    CHECK(std::abs(exact - 1.0) < 1e-14);
    CHECK(kernel_sigma(K::kind, K::dim) == K::sigma);
    // The Gaussian's literal erf(3), exp(-9) (needed for constexpr sigma) vs libm.
    CHECK(std::abs(detail::erf3 / std::erf(3.0) - 1.0) < 1e-15);
    CHECK(std::abs(detail::exp_m9 / std::exp(-9.0) - 1.0) < 1e-15);
    // Quadrature of the library's own W (h = 1.3 checks the h^-D scaling): 24-point GL on
    // 8 sub-intervals per smooth piece is exact for the polynomials and ~1e-16 for the
    // Gaussian, so 1e-10 leaves only rounding; a wrong sigma or coefficient fails it.
    for (double h : {1.0, 1.3}) {
      const double integral = radial_integral<K>(h, 0, [](auto g, double a, double b) {
        return gauss_legendre(g, a, b, 8);
      });
      CHECK(std::abs(integral - 1.0) < 1e-10);
    }
  });
}

TEST_CASE("second moment ∫ r^2 W dV") {
  // M4 in 1D has variance h^2/3: 2 sigma [∫0^1 q^2 (1 - 3q^2/2 + 3q^3/4) dq
  // + ∫1^2 q^2 (2-q)^3/4 dq], evaluated here monomial by monomial.
  {
    const double piece1 = 1.0 / 3.0 - 1.5 / 5.0 + 0.75 / 6.0;  // ∫0^1 q^2 - 3/2 q^4 + 3/4 q^5
    // ∫1^2 q^2 (8 - 12q + 6q^2 - q^3)/4 dq
    auto mono = [](int n) { return (std::pow(2.0, n + 1) - 1.0) / (n + 1); };
    const double piece2 = (8 * mono(2) - 12 * mono(3) + 6 * mono(4) - mono(5)) / 4.0;
    const double variance = 2.0 * (2.0 / 3.0) * (piece1 + piece2);
    CHECK(variance == doctest::Approx(1.0 / 3.0).epsilon(1e-14));
    const double h = 1.3;
    const double quad = radial_integral<Kernel<KernelKind::cubic, 1>>(h, 2, [](auto g, double a, double b) {
      return gauss_legendre(g, a, b, 8);
    });
    CHECK(std::abs(quad - h * h / 3.0) < 1e-12);
  }
  for_each_kernel([](auto kern) {
    using K = decltype(kern);
    INFO(label(kern));
    const double h = 1.3;
    // Exact value from the analytic moment of the reference shape, times h^2.
    const double exact = h * h * K::sigma * unit_sphere(K::dim) * exact_moment(K::kind, K::dim, K::dim + 1);
    const double gl = radial_integral<K>(h, 2, [](auto g, double a, double b) {
      return gauss_legendre(g, a, b, 8);
    });
    // Simpson with 2000 intervals per piece: error ~ L dx^4 max|g''''|/180 < 1e-12 here.
    const double simp = radial_integral<K>(h, 2, [](auto g, double a, double b) {
      return simpson(g, a, b, 1000);
    });
    CHECK(std::isfinite(gl));
    CHECK(gl > 0.0);
    CHECK(std::abs(gl - exact) < 1e-10 * exact);
    CHECK(std::abs(gl - simp) < 1e-10 * exact);
  });
}

TEST_CASE("analytic derivatives agree with central finite differences") {
  // Step eps = 1e-5 (in q; eps*h in r and h). Central differences err by eps^2/6 |g'''|
  // (|f'''| <= ~600 for M6, so <= 1e-8) plus rounding ~1e-16 |g|/eps (<= 1e-9): a
  // tolerance of 1e-7 f(0) is safe and far below any wrong coefficient (O(f(0)) errors).
  // At a join where the third derivative of f jumps (M4 at q = 1, 2; 1D Wendland C2 at
  // q = 2) the second-derivative difference straddling the join errs by eps |jump f'''| / 4
  // (<= 1.5e-5 for |jump| <= 6): tolerance 1e-4 f(0) there.
  for_each_kernel([](auto kern) {
    using K = decltype(kern);
    INFO(label(kern));
    const double eps = 1e-5, h = 1.3, f0 = K::f(0.0);
    const double tol = 1e-7 * f0, tol_join = 1e-4 * f0;
    const double norm = K::sigma / std::pow(h, K::dim);  // W scale at r = 0 is norm f0

    std::vector<std::pair<double, bool>> points;  // (q, straddles a join)
    for (double q = 0.05; q < K::support; q += 0.1) points.push_back({q, false});
    for (double j : K::joins) {
      if (j == 0.0) continue;
      if (K::kind == KernelKind::gaussian && j == K::support) continue;  // the truncation jump
      points.push_back({j - 2 * eps, false});
      points.push_back({j + 2 * eps, false});
      points.push_back({j, true});
    }
    for (auto [q, at_join] : points) {
      INFO("q = " << q);
      const double t2 = at_join ? tol_join : tol;
      const double fd_f = (K::f(q + eps) - K::f(q - eps)) / (2 * eps);
      const double fd_df = (K::df(q + eps) - K::df(q - eps)) / (2 * eps);
      CHECK(std::abs(K::df(q) - fd_f) < tol);
      CHECK(std::abs(K::d2f(q) - fd_df) < t2);

      const double r = q * h, dr = eps * h;
      const double fd_W = (K::W(r + dr, h) - K::W(r - dr, h)) / (2 * dr);
      const double fd_dW = (K::dWdr(r + dr, h) - K::dWdr(r - dr, h)) / (2 * dr);
      CHECK(std::abs(K::dWdr(r, h) - fd_W) < tol * norm / h);
      CHECK(std::abs(K::d2Wdr2(r, h) - fd_dW) < t2 * norm / (h * h));

      const double dh = eps * h;
      const double fd_h = (K::W(r, h + dh) - K::W(r, h - dh)) / (2 * dh);
      CHECK(std::abs(K::dWdh(r, h) - fd_h) < K::dim * tol * norm / h);

      double w = 0, dw = 0;
      K::W_dWdr(r, h, w, dw);
      CHECK(w == K::W(r, h));
      CHECK(dw == K::dWdr(r, h));
    }
    // dW/dh formula checked independently of f' at the origin: -D W(0)/h.
    CHECK(K::dWdh(0.0, h) == doctest::Approx(-K::dim * K::W(0.0, h) / h).epsilon(1e-14));
  });
}

TEST_CASE("continuity at the piece joins and W = 0 at and beyond the support") {
  for_each_kernel([](auto kern) {
    using K = decltype(kern);
    INFO(label(kern));
    // h = 0.5 makes r = q h and r / h exact, so "r >= support h" is exactly "q >= support"
    // (for other h, r = support*h rounded may give q one ulp below support: see the header).
    const double d = 1e-10, h = 0.5;
    // f is C2 (M4, Wendland C2), C4 (M6, Wendland C4) or smooth: f, f', f'' continuous
    // across interior joins: jumps over [q-d, q+d] are ~ 2d |next derivative|
    // (|f'| <= 100, |f''| <= 600, |f'''| <= 600 for M6), i.e. < 1e-7, 1e-7, 1e-6.
    for (std::size_t j = 1; j + 1 < K::joins.size(); ++j) {
      const double q = K::joins[j];
      INFO("join q = " << q);
      CHECK(std::abs(K::f(q + d) - K::f(q - d)) < 1e-7);
      CHECK(std::abs(K::df(q + d) - K::df(q - d)) < 1e-7);
      CHECK(std::abs(K::d2f(q + d) - K::d2f(q - d)) < 1e-6);
    }
    const double R = K::support;
    if constexpr (K::kind == KernelKind::gaussian) {
      // Documented truncation: f jumps from e^-9 to 0 at q = 3.
      CHECK(std::abs(K::f(std::nextafter(R, 0.0)) / std::exp(-9.0) - 1.0) < 1e-13);
    } else {
      // Compact kernels go to zero continuously, with f' and f'' too.
      CHECK(std::abs(K::f(R - d)) < 1e-15);
      CHECK(std::abs(K::df(R - d)) < 1e-12);
      CHECK(std::abs(K::d2f(R - d)) < 1e-8);
    }
    for (double q : {R, R + 1e-12, R + 0.3, 2 * R, 100.0}) {
      INFO("q = " << q);
      CHECK(K::f(q) == 0.0);
      CHECK(K::df(q) == 0.0);
      CHECK(K::d2f(q) == 0.0);
      CHECK(K::W(q * h, h) == 0.0);
      CHECK(K::dWdr(q * h, h) == 0.0);
      CHECK(K::d2Wdr2(q * h, h) == 0.0);
      CHECK(K::dWdh(q * h, h) == 0.0);
    }
    CHECK(K::df(0.0) == 0.0);  // smooth at the origin
    CHECK(K::W(0.0, h) > 0.0);
  });
}

TEST_CASE("Fourier transform: W^(0) = 1 and agreement with independent transforms") {
  for_each_kernel([](auto kern) {
    using K = decltype(kern);
    INFO(label(kern));
    for (double h : {0.5, 1.0, 1.6}) CHECK(std::abs(K::fourier(0.0, h) - 1.0) < 1e-12);
    const double h = 1.2;
    // Simpson with 2m = 6000 intervals per piece: error ~ L dx^4 k^4 |W| / 180 <= 1e-11
    // at kh = 45, so a 1e-10 tolerance (the accuracy the dispersion analysis needs) holds
    // with margin; the library itself measures ~1e-14 against Richardson-extrapolated Simpson.
    for (double kh : {0.5, 2.0, 7.0, 15.0, 30.0, 45.0}) {
      INFO("kh = " << kh);
      const double k = kh / h;
      const double ref = fourier_reference<K>(k, h, 3000);
      CHECK(std::abs(K::fourier(k, h) - ref) < 1e-10);
      CHECK(K::fourier(-k, h) == K::fourier(k, h));  // even in k
      CHECK(kernel_fourier(K::kind, K::dim, k, h) == K::fourier(k, h));
    }
  });
  // 1D B-splines have closed forms: M4 = sinc^4(kh/2), M6 = sinc^6(kh/2) (knot spacing h).
  for (double kh = 0.1; kh <= 60.0; kh += 0.37) {
    const double s = std::sin(kh / 2) / (kh / 2);
    CHECK(std::abs(Kernel<KernelKind::cubic, 1>::fourier(kh, 1.0) - std::pow(s, 4)) < 1e-13);
    CHECK(std::abs(Kernel<KernelKind::quintic, 1>::fourier(kh / 2, 2.0) - std::pow(s, 6)) < 1e-13);
  }
}

TEST_CASE("with_kernel dispatches to the requested kernel at compile time") {
  for (KernelKind kind : all_kinds) {
    INFO(kernel_name(kind));
    CHECK(with_kernel<1>(kind, [](auto k) { return decltype(k)::kind; }) == kind);
    CHECK(with_kernel<3>(kind, [](auto k) { return decltype(k)::dim; }) == 3);
    for (int dim = 1; dim <= 3; ++dim) {
      CHECK(with_kernel(kind, dim, [](auto k) { return decltype(k)::dim; }) == dim);
      CHECK(with_kernel(kind, dim, [](auto k) { return decltype(k)::kind; }) == kind);
    }
    // The runtime helpers agree with the compile-time kernel.
    const double r = 0.9, h = 1.1;
    with_kernel<2>(kind, [&](auto k) {
      CHECK(kernel_W(kind, 2, r, h) == k.W(r, h));
      CHECK(kernel_dWdr(kind, 2, r, h) == k.dWdr(r, h));
      CHECK(kernel_d2Wdr2(kind, 2, r, h) == k.d2Wdr2(r, h));
      CHECK(kernel_dWdh(kind, 2, r, h) == k.dWdh(r, h));
    });
  }
  // Different kernels give different values (the dispatch is not a no-op).
  CHECK(kernel_W(KernelKind::cubic, 3, 0.5, 1.0) != kernel_W(KernelKind::wendland2, 3, 0.5, 1.0));
  CHECK_THROWS_AS(kernel_W(KernelKind::cubic, 4, 0.5, 1.0), std::invalid_argument);
  CHECK_THROWS_AS(kernel_W(static_cast<KernelKind>(99), 2, 0.5, 1.0), std::invalid_argument);
}

TEST_CASE("kernel names round trip and unknown names are rejected") {
  for (KernelKind kind : all_kinds) {
    auto parsed = kernel_from_name(kernel_name(kind));
    REQUIRE(parsed.has_value());
    CHECK(*parsed == kind);
  }
  CHECK(kernel_name(KernelKind::wendland4) == "wendland4");
  CHECK_FALSE(kernel_from_name("foo").has_value());
  CHECK_FALSE(kernel_from_name("").has_value());
  CHECK_FALSE(kernel_from_name("Cubic").has_value());
  CHECK(kernel_support(KernelKind::quintic) == 3.0);
  CHECK(kernel_support(KernelKind::gaussian) == 3.0);
  CHECK_THROWS_AS(kernel_name(static_cast<KernelKind>(99)), std::invalid_argument);
  CHECK_THROWS_AS(kernel_name(static_cast<KernelKind>(-1)), std::invalid_argument);
}

TEST_CASE("the kernel list: enum order, distinct names, the name list for messages") {
  // The enum follows the list: the i-th kind has value i and the i-th name.
  REQUIRE(kernel_kinds().size() == kernel_names().size());
  REQUIRE(kernel_kinds().size() >= 5);
  std::set<std::string_view> distinct;
  std::string joined;
  for (std::size_t i = 0; i < kernel_kinds().size(); ++i) {
    CHECK(static_cast<std::size_t>(kernel_kinds()[i]) == i);
    CHECK(kernel_name(kernel_kinds()[i]) == kernel_names()[i]);
    distinct.insert(kernel_names()[i]);
    joined += (i ? ", " : "") + std::string(kernel_names()[i]);
  }
  CHECK(distinct.size() == kernel_names().size());
  CHECK(kernel_name_list() == joined);
  CHECK(kernel_name_list().rfind("cubic, quintic, gaussian, wendland2, wendland4", 0) == 0);
  // kernel_support is a constant expression.
  static_assert(kernel_support(KernelKind::cubic) == 2.0);
}
