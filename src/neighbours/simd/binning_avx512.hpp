#pragma once
// The cell list's binning with AVX-512 (simd_dispatch.hpp), 8 particles or coordinates at
// a time, each with the same result as the portable loop in cell_lists.cpp (tested against
// it): the bounds of the positions and smoothing lengths (the search radius and the values'
// check), the wrapped positions, and each particle's cell key. The portable loops are
// latency-bound there (a chain of scalar max or of dependent conversions per particle).
// Private to src/neighbours/.
#include <cstddef>
#include <algorithm>
#include <cstdint>
#include <limits>

#include "core/simd_dispatch.hpp"
#include "spmode/core/box.hpp"

namespace spmode::neighbour_rows {

#if SPMODE_HAVE_AVX512_PATH
// What the build needs to know of the particles before it bins them: the largest and the
// smallest h, the largest |x| of any coordinate, and whether any value is bad (an h not
// in (0, max double], a coordinate not finite), in which case the others mean nothing.
struct Bounds {
  double h_max = 0.0, h_min = std::numeric_limits<double>::infinity(), coord_max = 0.0;
  bool bad = false;
};

// The Bounds of particles [0, n) (x: n D coordinates). Max and min are exact, so the
// values are those of any order of the particles.
template <int D>
SPMODE_TARGET_V4 Bounds bounds_avx512(const double* x, const double* h, std::size_t n) {
  const __m512d zero = _mm512_setzero_pd(), finite_max = _mm512_set1_pd(std::numeric_limits<double>::max());
  __m512d h_max = zero, h_min = _mm512_set1_pd(std::numeric_limits<double>::infinity());
  __m512d coord_max[D];
  for (int v = 0; v < D; ++v) coord_max[v] = zero;
  __mmask8 bad = 0;
  for (std::size_t a = 0; a < n; a += 8) {
    const __mmask8 live = simd::lanes_left(n - a);
    const __m512d hv = _mm512_maskz_loadu_pd(live, h + a);
    const __mmask8 good = _mm512_mask_cmp_pd_mask(live, hv, zero, _CMP_GT_OQ) &
                          _mm512_mask_cmp_pd_mask(live, hv, finite_max, _CMP_LE_OQ);
    bad |= live & ~good;
    h_max = _mm512_mask_max_pd(h_max, live, h_max, hv);
    h_min = _mm512_mask_min_pd(h_min, live, h_min, hv);
    // The 8 particles' coordinates: D vectors of 8 (one accumulator each: no chain).
    const std::size_t left = D * (n - a);
    for (int v = 0; v < D; ++v) {
      if (left <= 8 * std::size_t(v)) break;
      const __mmask8 in = simd::lanes_left(left - 8 * std::size_t(v));
      const __m512d c = _mm512_abs_pd(_mm512_maskz_loadu_pd(in, x + D * a + 8 * std::size_t(v)));
      bad |= in & ~_mm512_mask_cmp_pd_mask(in, c, finite_max, _CMP_LE_OQ);
      coord_max[v] = _mm512_mask_max_pd(coord_max[v], in, coord_max[v], c);
    }
  }
  // (maskz with all lanes, and the lanes reduced from memory: GCC 12 warns of the plain
  // intrinsics' undefined pass-through)
  __m512d c = coord_max[0];
  for (int v = 1; v < D; ++v) c = _mm512_maskz_max_pd(0xFF, c, coord_max[v]);
  alignas(64) double lanes_max[8], lanes_min[8], lanes_coord[8];
  _mm512_store_pd(lanes_max, h_max);
  _mm512_store_pd(lanes_min, h_min);
  _mm512_store_pd(lanes_coord, c);
  Bounds b;
  for (int k = 0; k < 8; ++k) {
    b.h_max = std::max(b.h_max, lanes_max[k]);
    b.h_min = std::min(b.h_min, lanes_min[k]);
    b.coord_max = std::max(b.coord_max, lanes_coord[k]);
  }
  b.bad = bad != 0;
  return b;
}

// out[i] = box.wrap(x[i], i % D) for i < count (count a multiple of D: whole particles),
// 8 coordinates at a time: the same operations as Box::wrap in the same order (no FMA),
// so the same bits, which the exact band test relies on (it wraps again with Box::wrap;
// tested bit for bit).
template <int D>
SPMODE_TARGET_V4 void wrap_avx512(const Box<D>& box, const double* x, std::size_t count, double* out) {
  // Over 8 D entries the dimensions repeat: vector v's lane k is dimension (8 v + k) % D.
  __m512d lo[D], hi[D], length[D];
  __mmask8 periodic[D];
  for (int v = 0; v < D; ++v) {
    alignas(64) double l[8], u[8], w[8];
    unsigned m = 0;
    for (int k = 0; k < 8; ++k) {
      const int d = (8 * v + k) % D;
      l[k] = box.lo[d];
      u[k] = box.hi[d];
      w[k] = box.length(d);
      if (box.periodic[d]) m |= 1u << k;
    }
    lo[v] = _mm512_load_pd(l);
    hi[v] = _mm512_load_pd(u);
    length[v] = _mm512_load_pd(w);
    periodic[v] = static_cast<__mmask8>(m);
  }
  // The *_round_ forms (in the current rounding mode) are opaque to GCC's contraction of
  // a - b * c into an FMA (C++'s default -ffp-contract=fast), which the plain intrinsics,
  // vector arithmetic to GCC, would get here and Box::wrap, built without FMA, does not.
  // (The tail in masked vectors too: scalar code here could be contracted likewise.)
  constexpr int kRound = _MM_FROUND_CUR_DIRECTION;
  for (std::size_t i = 0; i < count; i += 8 * D)
    for (int v = 0; v < D; ++v) {
      const std::size_t at = i + 8 * std::size_t(v);
      if (at >= count) break;
      const __mmask8 live = simd::lanes_left(count - at);
      const __m512d xv = _mm512_maskz_loadu_pd(live, x + at);
      const __m512d q =
          _mm512_maskz_div_round_pd(0xFF, _mm512_maskz_sub_round_pd(0xFF, xv, lo[v], kRound), length[v], kRound);
      const __m512d f = _mm512_maskz_roundscale_pd(0xFF, q, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
      __m512d w =
          _mm512_maskz_sub_round_pd(0xFF, xv, _mm512_maskz_mul_round_pd(0xFF, length[v], f, kRound), kRound);
      w = _mm512_mask_add_round_pd(w, _mm512_cmp_pd_mask(w, lo[v], _CMP_LT_OQ), w, length[v], kRound);
      w = _mm512_mask_mov_pd(w, _mm512_cmp_pd_mask(w, hi[v], _CMP_GE_OQ), lo[v]);
      _mm512_mask_storeu_pd(out + at, live, _mm512_mask_mov_pd(xv, periodic[v], w));
    }
}

// Lane k of the result: coordinate d of particle k, of 8 particles whose D coordinates
// each lie in v[0..D) one after the other (particle k's at 8 v + lane = k D + d).
template <int D>
SPMODE_TARGET_V4 inline __m512d coordinate_of_8(const __m512d* v, int d) {
  if constexpr (D == 1) {
    return v[0];
  } else if constexpr (D == 2) {
    const __m512i pick = _mm512_setr_epi64(d, d + 2, d + 4, d + 6, d + 8, d + 10, d + 12, d + 14);
    return _mm512_permutex2var_pd(v[0], pick, v[1]);
  } else {
    // From v0 and v1 the entries below 16 (lane k), then v2's above them (8 + entry - 16).
    alignas(64) long long first[8], second[8];
    for (int k = 0; k < 8; ++k) {
      const int entry = 3 * k + d;
      first[k] = entry < 16 ? entry : 0;
      second[k] = entry < 16 ? k : 8 + entry - 16;
    }
    const __m512d low = _mm512_permutex2var_pd(v[0], _mm512_load_si512(first), v[1]);
    return _mm512_permutex2var_pd(low, _mm512_load_si512(second), v[2]);
  }
}

// key[a] for particles [0, n) at the wrapped positions w (n D coordinates): for d from D - 1
// down to 0, id = id * fine[d] + c_d, with c_d = (w_d - origin[d]) * inv_width[d] clamped
// to [0, fine[d] - 1] in double and truncated (cell_lists.cpp's portable loop). The ids stay
// whole numbers below the caller's bound of 2^32, exact in double.
template <int D>
SPMODE_TARGET_V4 void cell_keys_avx512(const double* w, std::size_t n, const double* origin,
                                       const double* inv_width, const std::size_t* fine, std::uint32_t* key) {
  const __m512d zero = _mm512_setzero_pd();
  __m512d lo[D], scale[D], top[D], bins[D];
  for (int d = 0; d < D; ++d) {
    lo[d] = _mm512_set1_pd(origin[d]);
    scale[d] = _mm512_set1_pd(inv_width[d]);
    top[d] = _mm512_set1_pd(double(fine[d] - 1));
    bins[d] = _mm512_set1_pd(double(fine[d]));
  }
  for (std::size_t a = 0; a < n; a += 8) {
    const std::size_t left = D * (n - a);
    __m512d v[D];
    for (int u = 0; u < D; ++u)
      v[u] = left > 8 * std::size_t(u)
                 ? _mm512_maskz_loadu_pd(simd::lanes_left(left - 8 * std::size_t(u)), w + D * a + 8 * std::size_t(u))
                 : zero;
    __m512d id = zero;
    for (int d = D - 1; d >= 0; --d) {
      const __m512d f = _mm512_mul_pd(_mm512_sub_pd(coordinate_of_8<D>(v, d), lo[d]), scale[d]);
      const __m512d c = _mm512_maskz_roundscale_pd(
          0xFF, _mm512_maskz_min_pd(0xFF, _mm512_maskz_max_pd(0xFF, f, zero), top[d]),
          _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC);
      id = _mm512_add_pd(_mm512_mul_pd(id, bins[d]), c);  // (whole numbers: exact, FMA or not)
    }
    _mm256_mask_storeu_epi32(key + a, simd::lanes_left(n - a), _mm512_maskz_cvttpd_epu32(0xFF, id));
  }
}
#endif

}  // namespace spmode::neighbour_rows
