#pragma once
// Sorting one neighbour list (32-bit particle indices) with AVX-512, for the cell list's
// search: a list of up to 128 entries is sorted in registers by a bitonic network (Batcher,
// 1968): each vector of 16 sorted in place, then sorted runs merged (a run reversed against
// the other, min/max, then the bitonic clean-up). A list of k vectors, k not a power of two,
// is a run of 2^p vectors merged with the sorted rest, that rest padded with all-ones
// vectors only where its clean-up needs a power of two. Longer lists go to std::sort.
// Padding lanes hold 0xFFFFFFFF, which is never a particle index (build() rejects
// 2^32 - 1 particles or more), so they sort last and are not stored. Private to
// src/neighbours.cpp.
#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>

#include "simd_dispatch.hpp"

namespace spmode::neighbour_rows {

#if SPMODE_HAVE_AVX512_PATH
namespace sort_detail {

using V = __m512i;

// The lanes that take the larger of the pair (l, l ^ j) in a step of a bitonic stage of
// width s: ascending blocks (l & s == 0) put the larger value at the upper lane.
constexpr __mmask16 takes_max(int j, int s) {
  unsigned m = 0;
  for (int l = 0; l < 16; ++l)
    if (((l & j) != 0) != ((l & s) != 0)) m |= 1u << l;
  return static_cast<__mmask16>(m);
}

// (maskz with all lanes: GCC 12 warns of the plain intrinsics' undefined pass-through.)
SPMODE_TARGET_V4 inline V min(V a, V b) { return _mm512_maskz_min_epu32(0xFFFF, a, b); }
SPMODE_TARGET_V4 inline V max(V a, V b) { return _mm512_maskz_max_epu32(0xFFFF, a, b); }

// v with lane l replaced by lane l ^ J.
template <int J>
SPMODE_TARGET_V4 inline V partner(V v) {
  if constexpr (J == 1) return _mm512_maskz_shuffle_epi32(0xFFFF, v, _MM_PERM_CDAB);
  else if constexpr (J == 2) return _mm512_maskz_shuffle_epi32(0xFFFF, v, _MM_PERM_BADC);
  else if constexpr (J == 4) return _mm512_maskz_shuffle_i32x4(0xFFFF, v, v, 0xB1);
  else return _mm512_maskz_shuffle_i32x4(0xFFFF, v, v, 0x4E);
}

// One compare-exchange step between lanes l and l ^ J, the larger to the lanes in `upper`.
template <int J>
SPMODE_TARGET_V4 inline V exchange(V v, __mmask16 upper) {
  const V p = partner<J>(v);
  return _mm512_mask_blend_epi32(upper, min(v, p), max(v, p));
}

// A bitonic vector of 16 ascending (the last stage of sort16).
SPMODE_TARGET_V4 inline V clean16(V v) {
  v = exchange<8>(v, takes_max(8, 16));
  v = exchange<4>(v, takes_max(4, 16));
  v = exchange<2>(v, takes_max(2, 16));
  v = exchange<1>(v, takes_max(1, 16));
  return v;
}

// 16 lanes ascending: stages of width 2, 4 and 8 (alternate blocks descending), then 16.
SPMODE_TARGET_V4 inline V sort16(V v) {
  v = exchange<1>(v, takes_max(1, 2));
  v = exchange<2>(v, takes_max(2, 4));
  v = exchange<1>(v, takes_max(1, 4));
  v = exchange<4>(v, takes_max(4, 8));
  v = exchange<2>(v, takes_max(2, 8));
  v = exchange<1>(v, takes_max(1, 8));
  return clean16(v);
}

SPMODE_TARGET_V4 inline V reversed(V v) {
  return _mm512_maskz_permutexvar_epi32(0xFFFF, _mm512_setr_epi32(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0), v);
}

// w[0, Q), Q a power of two, bitonic as one sequence of 16 Q -> ascending.
template <int Q>
SPMODE_TARGET_V4 inline void clean(V* w) {
#pragma GCC unroll 8
  for (int j = Q / 2; j >= 1; j /= 2)
#pragma GCC unroll 8
    for (int i = 0; i < Q; ++i)
      if ((i & j) == 0) {
        const V a = w[i], b = w[i + j];
        w[i] = min(a, b);
        w[i + j] = max(a, b);
      }
#pragma GCC unroll 8
  for (int i = 0; i < Q; ++i) w[i] = clean16(w[i]);
}

// v[0, P) and v[P, P + R) ascending runs, P a power of two, 1 <= R <= P -> v[0, P + R)
// ascending. The second run is read as padded with all-ones vectors to P; reversed against
// the first, min/max give the lower P vectors (bitonic) and the upper ones, which are the
// padding but for the last R; the last Q (a power of two >= R) of those are cleaned.
template <int P, int R>
SPMODE_TARGET_V4 inline void merge_runs(V* v) {
  constexpr int Q = static_cast<int>(std::bit_ceil(static_cast<unsigned>(R)));
  V upper[Q];
#pragma GCC unroll 8
  for (int i = 0; i < Q - R; ++i) upper[i] = _mm512_set1_epi32(-1);
  V back[R];
#pragma GCC unroll 8
  for (int k = 0; k < R; ++k) back[k] = reversed(v[P + R - 1 - k]);
#pragma GCC unroll 8
  for (int k = 0; k < R; ++k) {
    const V a = v[P - R + k];
    v[P - R + k] = min(a, back[k]);
    upper[Q - R + k] = max(a, back[k]);
  }
  clean<P>(v);
  clean<Q>(upper);
#pragma GCC unroll 8
  for (int k = 0; k < R; ++k) v[P + k] = upper[k];
}

// v[0, K) ascending, K >= 1 vectors.
template <int K>
SPMODE_TARGET_V4 inline void sort_vectors(V* v) {
  if constexpr (K == 1) {
    v[0] = sort16(v[0]);
  } else {
    constexpr int P = static_cast<int>(std::bit_floor(static_cast<unsigned>(K)));
    if constexpr (P == K) {
      sort_vectors<K / 2>(v);
      sort_vectors<K / 2>(v + K / 2);
      merge_runs<K / 2, K / 2>(v);
    } else {
      sort_vectors<P>(v);
      sort_vectors<K - P>(v + P);
      merge_runs<P, K - P>(v);
    }
  }
}

SPMODE_TARGET_V4 inline __mmask16 first_lanes(std::size_t left) {
  return left >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << left) - 1u);
}

// K vectors: load src[0, m) with the entries equal to `drop` and the lanes past m as
// all-ones, sort, store the m - dropped smallest to dst.
template <int K>
SPMODE_TARGET_V4 inline std::size_t sort_small(const std::uint32_t* src, std::size_t m, std::uint32_t drop,
                                               std::uint32_t* dst) {
  const V ones = _mm512_set1_epi32(-1), vdrop = _mm512_set1_epi32(static_cast<int>(drop));
  V v[K];
  std::size_t kept = m;
#pragma GCC unroll 8
  for (int i = 0; i < K; ++i) {
    const std::size_t at = 16 * std::size_t(i);
    const __mmask16 live = first_lanes(m > at ? m - at : 0);
    const V x = _mm512_mask_loadu_epi32(ones, live, src + at);
    const __mmask16 dropped = _mm512_mask_cmpeq_epi32_mask(live, x, vdrop);
    kept -= static_cast<std::size_t>(__builtin_popcount(dropped));
    v[i] = _mm512_mask_mov_epi32(x, dropped, ones);
  }
  sort_vectors<K>(v);
#pragma GCC unroll 8
  for (int i = 0; i < K; ++i) {
    const std::size_t at = 16 * std::size_t(i);
    _mm512_mask_storeu_epi32(dst + at, first_lanes(kept > at ? kept - at : 0), v[i]);
  }
  return kept;
}

}  // namespace sort_detail

// The entries of src[0, m) other than `drop`, ascending, to dst (which must not overlap
// src); returns how many. Up to 128 entries in registers, more by std::sort.
SPMODE_TARGET_V4 inline std::size_t sort_list_avx512(const std::uint32_t* src, std::size_t m, std::uint32_t drop,
                                                     std::uint32_t* dst) {
  using namespace sort_detail;
  switch ((m + 15) / 16) {
    case 0: return 0;
    case 1: return sort_small<1>(src, m, drop, dst);
    case 2: return sort_small<2>(src, m, drop, dst);
    case 3: return sort_small<3>(src, m, drop, dst);
    case 4: return sort_small<4>(src, m, drop, dst);
    case 5: return sort_small<5>(src, m, drop, dst);
    case 6: return sort_small<6>(src, m, drop, dst);
    case 7: return sort_small<7>(src, m, drop, dst);
    case 8: return sort_small<8>(src, m, drop, dst);
    default: {
      const std::size_t kept = static_cast<std::size_t>(std::remove_copy(src, src + m, dst, drop) - dst);
      std::sort(dst, dst + kept);
      return kept;
    }
  }
}
#endif

}  // namespace spmode::neighbour_rows
