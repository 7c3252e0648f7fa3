#pragma once
// The cell list's row search for a batch of particles with AVX-512 (simd_dispatch.hpp), 8
// candidates at a time in double or 16 in float: the coarse test of every window and the
// packing of the sure pairs into the particle's list in one pass (vcompress), where the
// portable loop in cell_lists.cpp stores d^2 per candidate, compacts, and tests the kept
// ones again. The decisions are the portable loop's: d^2 against (range_ab -+ band)^2, with
// range_ab = support * max(h_a, h_b) + skin, and the candidates between decided exactly, so
// both give the same lists (FMA contraction moves d^2 by round-off, far inside the band;
// float rounding inside the band the caller widens for it). Private to src/neighbours/.
#include <cstddef>
#include <cstdint>

#include "core/simd_dispatch.hpp"
#include "spmode/core/box.hpp"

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
// wrapped coordinates (unused ones alias x0), h and the particle index; the same rounded
// to float for the single-precision search (null when it does not run).
struct Rows {
  const double* x0;
  const double* x1;
  const double* x2;
  const double* h;
  const std::uint32_t* index;
  const float* x0f = nullptr;
  const float* x1f = nullptr;
  const float* x2f = nullptr;
  const float* hf = nullptr;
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

// Particles per search: the batch of search_batch_avx512 (declared on every platform: the
// search's per-thread buffers are sized by it).
constexpr int kBatch = 4;

#if SPMODE_HAVE_AVX512_PATH
// slide() to [x_lo - half, x_hi + half] with the pointer steps counted 8 at a time (the
// leading lanes below the bound), so a step costs no mispredicted loop exit. The upper
// pointer starts from where it was, not from the new lower one: every entry it passes
// below the lower bound is also below the upper one, so it still ends at or above lo, and
// the two pointer chains are independent (the core runs them side by side). Reads up to
// 8 entries past a row's sentinel: the next row's, or the padding of 8 (+inf) after the
// last row.
SPMODE_TARGET_V4 inline void slide_avx512(Window& s, const double* px, double x_lo, double x_hi) {
  const __m512d wlo = _mm512_set1_pd(x_lo - s.half), whi = _mm512_set1_pd(x_hi + s.half);
  std::size_t lo = s.lo, hi = s.hi;
  for (;;) {
    const unsigned below = _mm512_cmp_pd_mask(_mm512_loadu_pd(px + lo), wlo, _CMP_LT_OQ);
    const unsigned step = static_cast<unsigned>(__builtin_ctz(~below));  // leading lanes below
    lo += step;
    if (step < 8) break;
  }
  for (;;) {
    const unsigned inside = _mm512_cmp_pd_mask(_mm512_loadu_pd(px + hi), whi, _CMP_LE_OQ);
    const unsigned step = static_cast<unsigned>(__builtin_ctz(~inside));
    hi += step;
    if (step < 8) break;
  }
  s.lo = lo;
  s.hi = hi;
}

// A home particle of the search (padded position at x, smoothing length h, index) and
// where its results go: the indices of its sure neighbours in out[0, count), the
// candidates in the band (padded position, window number) in band_q / band_window [0,
// n_band) for the exact test. out, band_q and band_window need room for the windows'
// total length plus 16 (whole vectors are stored).
struct Home {
  const double* x;
  double h;
  std::uint32_t index;
  std::uint32_t* out;
  std::uint32_t* band_q;
  std::uint32_t* band_window;
  std::size_t count = 0, n_band = 0;
};

// The search's lanes: 8 doubles, or 16 floats (twice the candidates per instruction; the
// caller widens the band by the float rounding bound). One kernel below for both.
struct LanesF64 {
  using T = double;
  using V = __m512d;
  using M = __mmask8;
  using I = __m256i;  // 8 particle indices
  static constexpr int kWidth = 8;
  static const T* x0(const Rows& r) { return r.x0; }
  static const T* x1(const Rows& r) { return r.x1; }
  static const T* x2(const Rows& r) { return r.x2; }
  static const T* h(const Rows& r) { return r.h; }
  SPMODE_TARGET_V4 static M live(std::size_t left) { return simd::lanes_left(left); }
  SPMODE_TARGET_V4 static V set1(double v) { return _mm512_set1_pd(v); }
  SPMODE_TARGET_V4 static V load(M m, const T* p) { return _mm512_maskz_loadu_pd(m, p); }
  SPMODE_TARGET_V4 static V add(V a, V b) { return _mm512_add_pd(a, b); }
  SPMODE_TARGET_V4 static V sub(V a, V b) { return _mm512_sub_pd(a, b); }
  SPMODE_TARGET_V4 static V mul(V a, V b) { return _mm512_mul_pd(a, b); }
  SPMODE_TARGET_V4 static V fmadd(V a, V b, V c) { return _mm512_fmadd_pd(a, b, c); }
  // (maskz with all lanes: GCC 12 warns of _mm512_max_pd's undefined pass-through.)
  SPMODE_TARGET_V4 static V max(V a, V b) { return _mm512_maskz_max_pd(0xFF, a, b); }
  SPMODE_TARGET_V4 static M less(M m, V a, V b) { return _mm512_mask_cmp_pd_mask(m, a, b, _CMP_LT_OQ); }
  SPMODE_TARGET_V4 static I load_index(M m, const std::uint32_t* p) { return _mm256_maskz_loadu_epi32(m, p); }
  SPMODE_TARGET_V4 static I set1_index(std::uint32_t v) { return _mm256_set1_epi32(static_cast<int>(v)); }
  SPMODE_TARGET_V4 static I iota_from(std::size_t j) {
    return _mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(j)), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  }
  SPMODE_TARGET_V4 static M not_equal(M m, I a, I b) { return _mm256_mask_cmpneq_epi32_mask(m, a, b); }
  // Stores the selected indices packed at out (a whole vector: out needs kWidth of room).
  SPMODE_TARGET_V4 static void store_packed(std::uint32_t* out, M m, I v) {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out), _mm256_maskz_compress_epi32(m, v));
  }
};

struct LanesF32 {
  using T = float;
  using V = __m512;
  using M = __mmask16;
  using I = __m512i;  // 16 particle indices
  static constexpr int kWidth = 16;
  static const T* x0(const Rows& r) { return r.x0f; }
  static const T* x1(const Rows& r) { return r.x1f; }
  static const T* x2(const Rows& r) { return r.x2f; }
  static const T* h(const Rows& r) { return r.hf; }
  SPMODE_TARGET_V4 static M live(std::size_t left) { return simd::lanes_left16(left); }
  SPMODE_TARGET_V4 static V set1(double v) { return _mm512_set1_ps(static_cast<float>(v)); }
  SPMODE_TARGET_V4 static V load(M m, const T* p) { return _mm512_maskz_loadu_ps(m, p); }
  SPMODE_TARGET_V4 static V add(V a, V b) { return _mm512_add_ps(a, b); }
  SPMODE_TARGET_V4 static V sub(V a, V b) { return _mm512_sub_ps(a, b); }
  SPMODE_TARGET_V4 static V mul(V a, V b) { return _mm512_mul_ps(a, b); }
  SPMODE_TARGET_V4 static V fmadd(V a, V b, V c) { return _mm512_fmadd_ps(a, b, c); }
  SPMODE_TARGET_V4 static V max(V a, V b) { return _mm512_maskz_max_ps(0xFFFF, a, b); }
  SPMODE_TARGET_V4 static M less(M m, V a, V b) { return _mm512_mask_cmp_ps_mask(m, a, b, _CMP_LT_OQ); }
  SPMODE_TARGET_V4 static I load_index(M m, const std::uint32_t* p) { return _mm512_maskz_loadu_epi32(m, p); }
  SPMODE_TARGET_V4 static I set1_index(std::uint32_t v) { return _mm512_set1_epi32(static_cast<int>(v)); }
  SPMODE_TARGET_V4 static I iota_from(std::size_t j) {
    return _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(j)),
                            _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15));
  }
  SPMODE_TARGET_V4 static M not_equal(M m, I a, I b) { return _mm512_mask_cmpneq_epi32_mask(m, a, b); }
  SPMODE_TARGET_V4 static void store_packed(std::uint32_t* out, M m, I v) {
    _mm512_storeu_si512(out, _mm512_maskz_compress_epi32(m, v));
  }
};

// Slides every window over K consecutive home particles of a row (x_0 ascending) and
// tests each block of candidates of the union of their windows against each of them: the
// window's loads and its loop are shared (K = 2 and K = 4 are each faster than half as
// many particles at a time: bench_neighbours). A candidate outside a
// particle's own window is only a candidate more: the distance test decides. rows.x0 needs
// 8 entries (+inf) after the last row. Lanes: LanesF64 or LanesF32 (rows.x0f.. then set).
// Uniform: every particle has the same h (uniform_h), and support * h + skin - band > 0. Then
// (range -+ band)^2 are constants (no h loads, max or products per candidate), and the
// particle itself, at d = 0, is always a sure pair: it is not masked out but listed, and
// the caller drops it (it is the one entry equal to the particle's index).
template <class L, int D, int K, bool Uniform>
SPMODE_TARGET_V4 void search_avx512(const Rows& rows, Window* windows, std::size_t n_windows, Home* home,
                                    double support, double skin, double band, double uniform_h) {
  using V = typename L::V;
  using M = typename L::M;
  using I = typename L::I;
  constexpr int W = L::kWidth;
  const V vsupport = L::set1(support);
  const V outer_add = L::set1(skin + band), inner_add = L::set1(skin - band);
  const V zero = L::set1(0.0);
  const double outer_u = support * uniform_h + skin + band, inner_u = support * uniform_h + skin - band;
  const V outer2_u = L::set1(outer_u * outer_u), inner2_u = L::set1(inner_u * inner_u);
  const typename L::T* const cx0 = L::x0(rows);
  const typename L::T* const cx1 = L::x1(rows);
  const typename L::T* const cx2 = L::x2(rows);
  const typename L::T* const ch0 = L::h(rows);
  const std::uint32_t* const cindex = rows.index;
  // Every window slid first: each is one short chain of dependent loads, and apart they
  // overlap (in the block loop below, each waited for the blocks before it).
  for (std::size_t i = 0; i < n_windows; ++i) slide_avx512(windows[i], rows.x0, home[0].x[0], home[K - 1].x[0]);
  // The particles' constants in locals (registers); each list's end moves up as it fills.
  V hx[K][3], hh[K];
  I hi_index[K];
  std::uint32_t* end[K];
  for (int k = 0; k < K; ++k) {
    for (int d = 0; d < 3; ++d) hx[k][d] = L::set1(d < D ? home[k].x[d] : 0.0);
    hh[k] = L::set1(home[k].h);
    hi_index[k] = L::set1_index(home[k].index);
    end[k] = home[k].out;
    home[k].n_band = 0;
  }
  for (std::size_t i = 0; i < n_windows; ++i) {
    // (the window's bounds in locals: the list stores could alias the Window)
    const std::size_t lo = windows[i].lo, hi = windows[i].hi;
    const V sy = L::set1(windows[i].shift[1]), sz = L::set1(windows[i].shift[2]);
    for (std::size_t j = lo; j < hi; j += W) {
      const M live = L::live(hi - j);
      const V cx = L::load(live, cx0 + j);
      const V cy = D > 1 ? L::add(L::load(live, cx1 + j), sy) : zero;
      const V cz = D > 2 ? L::add(L::load(live, cx2 + j), sz) : zero;
      const V ch = Uniform ? zero : L::load(live, ch0 + j);
      const I idx = L::load_index(live, cindex + j);
      M in_band[K];
      M any_band = 0;
#pragma GCC unroll 4
      for (int k = 0; k < K; ++k) {
        V d = L::sub(hx[k][0], cx);
        V d2 = L::mul(d, d);
        if constexpr (D > 1) {
          d = L::sub(hx[k][1], cy);
          d2 = L::fmadd(d, d, d2);
        }
        if constexpr (D > 2) {
          d = L::sub(hx[k][2], cz);
          d2 = L::fmadd(d, d, d2);
        }
        // (No early exit for a block without candidates: its branch would be unpredictable.)
        M near, sure;
        if constexpr (Uniform) {  // (both from live: sure implies near, inner < outer)
          near = L::less(live, d2, outer2_u);
          sure = L::less(live, d2, inner2_u);
        } else {
          const V hmax = L::max(hh[k], ch);
          const V outer = L::fmadd(vsupport, hmax, outer_add);
          near = L::less(live, d2, L::mul(outer, outer));
          near = L::not_equal(near, idx, hi_index[k]);  // not the particle itself
          const V inner = L::fmadd(vsupport, hmax, inner_add);
          sure = L::less(near, zero, inner);
          sure = L::less(sure, d2, L::mul(inner, inner));
        }
        L::store_packed(end[k], sure, idx);
        end[k] += __builtin_popcount(sure);
        // (kept in a general register: GCC 12 else packs the K ends into one vector, which
        // it spills and reloads at every block)
        asm("" : "+r"(end[k]));
        in_band[k] = near & static_cast<M>(~sure);
        any_band |= in_band[k];
      }
      if (any_band) {  // rare (one block in thousands): the exact test decides these
#pragma GCC unroll 4
        for (int k = 0; k < K; ++k) {
          if (!in_band[k]) continue;
          Home& p = home[k];
          L::store_packed(p.band_q + p.n_band, in_band[k], L::iota_from(j));
          const std::size_t m = static_cast<std::size_t>(__builtin_popcount(in_band[k]));
          for (std::size_t b = 0; b < m; ++b) p.band_window[p.n_band + b] = static_cast<std::uint32_t>(i);
          p.n_band += m;
        }
      }
    }
  }
  for (int k = 0; k < K; ++k) home[k].count = static_cast<std::size_t>(end[k] - home[k].out);
}
// search_avx512 for a batch of 1 to kBatch particles.
template <class L, int D, bool Uniform>
SPMODE_TARGET_V4 void search_batch_avx512(const Rows& rows, Window* windows, std::size_t n_windows, Home* home,
                                          std::size_t k, double support, double skin, double band,
                                          double uniform_h) {
  switch (k) {
    case 4: return search_avx512<L, D, 4, Uniform>(rows, windows, n_windows, home, support, skin, band, uniform_h);
    case 3: return search_avx512<L, D, 3, Uniform>(rows, windows, n_windows, home, support, skin, band, uniform_h);
    case 2: return search_avx512<L, D, 2, Uniform>(rows, windows, n_windows, home, support, skin, band, uniform_h);
    default: return search_avx512<L, D, 1, Uniform>(rows, windows, n_windows, home, support, skin, band, uniform_h);
  }
}
static_assert(kBatch == 4, "search_batch_avx512 dispatches batches of up to 4");

#endif

}  // namespace spmode::neighbour_rows
