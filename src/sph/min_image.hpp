#pragma once
// The minimum image of a pair in a box with periodic and open dimensions, for both schemes'
// pair loops: the scalar form, and its AVX-512 twin for 8 listed neighbours at a time.
#include <limits>

#include "core/simd_dispatch.hpp"
#include "spmode/core/box.hpp"

namespace spmode::sph {

// Periods of the box (0 in open dimensions) and half-periods (infinity there). The pair
// loops copy it into a local first, so the compiler sees plain values it may select
// between (a member read inside the conditional would be a conditional load).
template <int D>
struct MinImage {
  double period[D], half[D];

  static MinImage of(const Box<D>& box) {
    MinImage mi;
    for (int d = 0; d < D; ++d) {
      mi.period[d] = box.periodic[d] ? box.length(d) : 0.0;
      mi.half[d] = box.periodic[d] ? 0.5 * box.length(d) : std::numeric_limits<double>::infinity();
    }
    return mi;
  }
};

// dx = x_a - x_b at its minimum image (both wrapped, so one shift suffices); returns r^2.
// Branch-free: open dimensions have period 0 and half-period infinity.
template <int D>
inline double separation(const MinImage<D>& mi, const double* xa, const double* xb, double* dx) {
  double r2 = 0.0;
  for (int d = 0; d < D; ++d) {
    double delta = xa[d] - xb[d];
    delta -= delta > mi.half[d] ? mi.period[d] : 0.0;
    delta += delta < -mi.half[d] ? mi.period[d] : 0.0;
    dx[d] = delta;
    r2 += delta * delta;
  }
  return r2;
}

#if SPMODE_HAVE_AVX512_PATH
// x_a - x_b at the minimum image for 8 listed neighbours (their record offsets `off` in
// doubles from `base`, lanes `live`), each component into dx[d], and returns r^2 (the
// operations of separation(); GCC contracts the r^2 sum into FMAs here).
template <int D>
SPMODE_TARGET_V4 inline __m512d min_image_avx512(const double* base, __m256i off, __mmask8 live,
                                                 const double* xa, const double* period,
                                                 const double* half, __m512d* dx) {
  const __m512d zero = _mm512_setzero_pd();
  __m512d r2 = zero;
  for (int d = 0; d < D; ++d) {
    const __m512d xb = _mm512_mask_i32gather_pd(zero, live, off, base + d, 8);
    const __m512d p = _mm512_set1_pd(period[d]);
    __m512d delta = _mm512_sub_pd(_mm512_set1_pd(xa[d]), xb);
    delta = _mm512_mask_sub_pd(delta, _mm512_cmp_pd_mask(delta, _mm512_set1_pd(half[d]), _CMP_GT_OQ), delta, p);
    delta = _mm512_mask_add_pd(delta, _mm512_cmp_pd_mask(delta, _mm512_set1_pd(-half[d]), _CMP_LT_OQ), delta, p);
    dx[d] = delta;
    r2 = _mm512_add_pd(r2, _mm512_mul_pd(delta, delta));
  }
  return r2;
}
#endif

}  // namespace spmode::sph
