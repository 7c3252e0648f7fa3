#pragma once
// The cell list's row search for one particle, 8 candidates at a time with AVX-512
// (simd_dispatch.hpp): the coarse test of every window and the packing of the sure pairs
// into the particle's list in one pass (vcompress), where the portable loop in
// neighbours.cpp stores d^2 per candidate, compacts, and tests the kept ones again. The
// decisions are the portable loop's: d^2 against (range_ab -+ band)^2, with
// range_ab = support * max(h_a, h_b) + skin, so both give the same lists (FMA contraction
// moves d^2 by round-off, far inside the band). Private to src/neighbours.cpp.
#include <cstddef>
#include <cstdint>

#include "simd_dispatch.hpp"

namespace spmode::neighbour_rows {

// A neighbouring row of the current one: padded range [begin, end), image shift in
// dimensions >= 1, half-width of the x_0 window, and the window [lo, hi) of the current
// particle (the two pointers move up as the home row is walked in x_0 order); base: the
// portable loop's first candidate number of this window.
struct Window {
  std::size_t begin, end, lo, hi, base;
  double shift[3];
  double half;
};

// The padded rows, structure of arrays: x_0 with the ghost's image shift, the other
// wrapped coordinates (unused ones alias x0), h and the particle index.
struct Rows {
  const double* x0;
  const double* x1;
  const double* x2;
  const double* h;
  const std::uint32_t* index;
};

// Moves window s to [x - half, x + half] (the rows end in a +inf sentinel).
inline void slide(Window& s, const double* px, double x) {
  const double wlo = x - s.half, whi = x + s.half;
  std::size_t lo = s.lo, hi = s.hi;
  while (px[lo] < wlo) ++lo;
  if (hi < lo) hi = lo;
  while (px[hi] <= whi) ++hi;
  s.lo = lo;
  s.hi = hi;
}

#if SPMODE_HAVE_AVX512_PATH
// slide() with the pointer steps counted 8 at a time (the leading lanes below the bound),
// so a step costs no mispredicted loop exit. Reads up to 8 entries past a row's sentinel:
// the next row's, or the padding of 8 (+inf) after the last row.
SPMODE_TARGET_V4 inline void slide_avx512(Window& s, const double* px, double x) {
  const __m512d wlo = _mm512_set1_pd(x - s.half), whi = _mm512_set1_pd(x + s.half);
  std::size_t lo = s.lo;
  for (;;) {
    const unsigned below = _mm512_cmp_pd_mask(_mm512_loadu_pd(px + lo), wlo, _CMP_LT_OQ);
    const unsigned step = static_cast<unsigned>(__builtin_ctz(~below));  // leading lanes below
    lo += step;
    if (step < 8) break;
  }
  std::size_t hi = s.hi < lo ? lo : s.hi;
  for (;;) {
    const unsigned inside = _mm512_cmp_pd_mask(_mm512_loadu_pd(px + hi), whi, _CMP_LE_OQ);
    const unsigned step = static_cast<unsigned>(__builtin_ctz(~inside));
    hi += step;
    if (step < 8) break;
  }
  s.lo = lo;
  s.hi = hi;
}

// Slides every window to particle a (padded position at xa, smoothing length ha), writes
// the indices of its sure neighbours to `out` and returns their count; the candidates in
// the band (padded position, window number) go to band_q / band_window for the exact test,
// n_band of them. `out`, band_q and band_window need room for the windows' total length
// plus 8 (whole vectors are stored); rows.x0 needs 8 entries (+inf) after the last row.
template <int D>
SPMODE_TARGET_V4 std::size_t search_avx512(const Rows& rows, Window* windows, std::size_t n_windows,
                                           const double* xa, double ha, std::uint32_t a, double support,
                                           double skin, double band, std::uint32_t* out,
                                           std::uint32_t* band_q, std::uint32_t* band_window,
                                           std::size_t& n_band) {
  const __m512d x0 = _mm512_set1_pd(xa[0]);
  const __m512d x1 = _mm512_set1_pd(D > 1 ? xa[1] : 0.0);
  const __m512d x2 = _mm512_set1_pd(D > 2 ? xa[2] : 0.0);
  const __m512d vha = _mm512_set1_pd(ha), vsupport = _mm512_set1_pd(support);
  const __m512d outer_add = _mm512_set1_pd(skin + band), inner_add = _mm512_set1_pd(skin - band);
  const __m512d zero = _mm512_setzero_pd();
  const __m256i va = _mm256_set1_epi32(static_cast<int>(a));
  const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  std::size_t count = 0;
  n_band = 0;
  for (std::size_t i = 0; i < n_windows; ++i) {
    Window& s = windows[i];
    slide_avx512(s, rows.x0, xa[0]);
    const __m512d sy = _mm512_set1_pd(s.shift[1]), sz = _mm512_set1_pd(s.shift[2]);
    for (std::size_t j = s.lo; j < s.hi; j += 8) {
      const __mmask8 live = simd::lanes_left(s.hi - j);
      __m512d d = _mm512_sub_pd(x0, _mm512_maskz_loadu_pd(live, rows.x0 + j));
      __m512d d2 = _mm512_mul_pd(d, d);
      if constexpr (D > 1) {
        d = _mm512_sub_pd(x1, _mm512_add_pd(_mm512_maskz_loadu_pd(live, rows.x1 + j), sy));
        d2 = _mm512_fmadd_pd(d, d, d2);
      }
      if constexpr (D > 2) {
        d = _mm512_sub_pd(x2, _mm512_add_pd(_mm512_maskz_loadu_pd(live, rows.x2 + j), sz));
        d2 = _mm512_fmadd_pd(d, d, d2);
      }
      // (maskz with all lanes: GCC 12 warns of _mm512_max_pd's undefined pass-through.)
      const __m512d hmax = _mm512_maskz_max_pd(0xFF, vha, _mm512_maskz_loadu_pd(live, rows.h + j));
      const __m512d outer = _mm512_fmadd_pd(vsupport, hmax, outer_add);
      // (No early exit for a block without candidates: its branch would be unpredictable.)
      __mmask8 near = _mm512_mask_cmp_pd_mask(live, d2, _mm512_mul_pd(outer, outer), _CMP_LT_OQ);
      const __m256i idx = _mm256_maskz_loadu_epi32(near, rows.index + j);
      near = _mm256_mask_cmpneq_epi32_mask(near, idx, va);  // not a itself
      const __m512d inner = _mm512_fmadd_pd(vsupport, hmax, inner_add);
      __mmask8 sure = _mm512_mask_cmp_pd_mask(near, inner, zero, _CMP_GT_OQ);
      sure = _mm512_mask_cmp_pd_mask(sure, d2, _mm512_mul_pd(inner, inner), _CMP_LT_OQ);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + count), _mm256_maskz_compress_epi32(sure, idx));
      count += static_cast<std::size_t>(__builtin_popcount(sure));
      const __mmask8 in_band = near & static_cast<__mmask8>(~sure);
      if (in_band) {
        const __m256i q = _mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(j)), iota);
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(band_q + n_band), _mm256_maskz_compress_epi32(in_band, q));
        const std::size_t k = static_cast<std::size_t>(__builtin_popcount(in_band));
        for (std::size_t m = 0; m < k; ++m) band_window[n_band + m] = static_cast<std::uint32_t>(i);
        n_band += k;
      }
    }
  }
  return count;
}
#endif

}  // namespace spmode::neighbour_rows
