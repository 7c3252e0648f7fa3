#pragma once
// Sorting one neighbour list (32-bit particle indices) with AVX-512, for the cell list's
// search: a list of up to 256 entries is sorted in registers by a bitonic network (Batcher,
// 1968): each vector sorted in place, then sorted runs merged (a run reversed against the
// other, min/max, then the bitonic clean-up). A list of k vectors, k not a power of two,
// is a run of 2^p vectors merged with the sorted rest, that rest padded with all-ones
// vectors only where its clean-up needs a power of two.
//
// Two widths of lane. Where the list's indices span less than 2^16 - 1 (every list below
// 65 535 particles; above, where particles are stored in a spatial order such as a
// lattice's rows, all but those across a periodic face), they are sorted as 16-bit
// offsets from the smallest, 32 to a vector: a 73-entry list is then 3 vectors instead
// of 5. Otherwise 16 32-bit indices to a
// vector, up to 128 entries, std::sort beyond. Padding lanes hold all ones (0xFFFF or
// 0xFFFFFFFF), which no entry takes (an offset is at most 2^16 - 2; build() rejects 2^32 - 1
// particles or more), so they sort last and are not stored. And the unsorted
// counterpart (ListOrder::as_found): the same lists copied in their order, the dropped
// entry left out. Private to src/neighbours/.
#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>

#include "core/simd_dispatch.hpp"

namespace spmode::neighbour_rows {

#if SPMODE_HAVE_AVX512_PATH
namespace sort_detail {

using V = __m512i;

// The network's parts are always inlined: GCC 12 passes and returns a struct of vectors
// (Interleaved::Vec) between out-of-line functions of this target attribute by the ABI of
// the file's own target, which loses all but the lowest 128 bits (found by the sort test
// built with -fno-inline, and under the address sanitizer).
#define SPMODE_SORT_INLINE SPMODE_TARGET_V4 __attribute__((always_inline)) inline

// The lanes (of N) that take the larger of the pair (l, l ^ j) in a step of a bitonic
// stage of width s: ascending blocks (l & s == 0) put the larger value at the upper lane.
template <int N>
constexpr unsigned long long takes_max(int j, int s) {
  unsigned long long m = 0;
  for (int l = 0; l < N; ++l)
    if (((l & j) != 0) != ((l & s) != 0)) m |= 1ull << l;
  return m;
}

// The two lane widths. partner<J>(v): v with lane l replaced by lane l ^ J. (maskz with
// all lanes: GCC 12 warns of the plain intrinsics' undefined pass-through.)
struct Lanes32 {
  static constexpr int kLanes = 16;
  using Mask = __mmask16;
  using Vec = V;
  SPMODE_SORT_INLINE static V ones() { return _mm512_set1_epi32(-1); }
  SPMODE_SORT_INLINE static V min(V a, V b) { return _mm512_maskz_min_epu32(0xFFFF, a, b); }
  SPMODE_SORT_INLINE static V max(V a, V b) { return _mm512_maskz_max_epu32(0xFFFF, a, b); }
  // max(a, b) in the lanes of m, src elsewhere
  SPMODE_SORT_INLINE static V max_into(V src, Mask m, V a, V b) { return _mm512_mask_max_epu32(src, m, a, b); }
  template <int J>
  SPMODE_SORT_INLINE static V partner(V v) {
    if constexpr (J == 1) return _mm512_maskz_shuffle_epi32(0xFFFF, v, _MM_PERM_CDAB);
    else if constexpr (J == 2) return _mm512_maskz_shuffle_epi32(0xFFFF, v, _MM_PERM_BADC);
    else if constexpr (J == 4) return _mm512_maskz_shuffle_i32x4(0xFFFF, v, v, 0xB1);
    else return _mm512_maskz_shuffle_i32x4(0xFFFF, v, v, 0x4E);
  }
  SPMODE_SORT_INLINE static V reversed(V v) {
    return _mm512_maskz_permutexvar_epi32(
        0xFFFF, _mm512_setr_epi32(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0), v);
  }
};

struct Lanes16 {
  static constexpr int kLanes = 32;
  using Mask = __mmask32;
  using Vec = V;
  SPMODE_SORT_INLINE static V ones() { return _mm512_set1_epi32(-1); }
  SPMODE_SORT_INLINE static V min(V a, V b) { return _mm512_maskz_min_epu16(0xFFFFFFFFu, a, b); }
  SPMODE_SORT_INLINE static V max(V a, V b) { return _mm512_maskz_max_epu16(0xFFFFFFFFu, a, b); }
  SPMODE_SORT_INLINE static V max_into(V src, Mask m, V a, V b) { return _mm512_mask_max_epu16(src, m, a, b); }
  template <int J>
  SPMODE_SORT_INLINE static V partner(V v) {
    if constexpr (J == 1) return _mm512_maskz_rol_epi32(0xFFFF, v, 16);  // the halves of each dword
    else if constexpr (J == 2) return _mm512_maskz_shuffle_epi32(0xFFFF, v, _MM_PERM_CDAB);
    else if constexpr (J == 4) return _mm512_maskz_shuffle_epi32(0xFFFF, v, _MM_PERM_BADC);
    else if constexpr (J == 8) return _mm512_maskz_shuffle_i32x4(0xFFFF, v, v, 0xB1);
    else return _mm512_maskz_shuffle_i32x4(0xFFFF, v, v, 0x4E);
  }
  SPMODE_SORT_INLINE static V reversed(V v) {
    return _mm512_maskz_permutexvar_epi16(
        0xFFFFFFFFu,
        _mm512_set_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23,
                         24, 25, 26, 27, 28, 29, 30, 31),
        v);
  }
};

// N lists' vectors side by side: each operation of the network applied to all N, so that
// N independent chains of dependent instructions interleave (the network is bound by its
// chain's latency: one list at a time leaves most of the core idle).
template <class L, int N>
struct Interleaved {
  static constexpr int kLanes = L::kLanes;
  using Mask = typename L::Mask;
  struct Vec {
    V v[N];
  };
  SPMODE_SORT_INLINE static Vec ones() {
    Vec r;
    for (int i = 0; i < N; ++i) r.v[i] = _mm512_set1_epi32(-1);
    return r;
  }
  SPMODE_SORT_INLINE static Vec min(const Vec& a, const Vec& b) {
    Vec r;
    for (int i = 0; i < N; ++i) r.v[i] = L::min(a.v[i], b.v[i]);
    return r;
  }
  SPMODE_SORT_INLINE static Vec max(const Vec& a, const Vec& b) {
    Vec r;
    for (int i = 0; i < N; ++i) r.v[i] = L::max(a.v[i], b.v[i]);
    return r;
  }
  SPMODE_SORT_INLINE static Vec max_into(const Vec& src, Mask m, const Vec& a, const Vec& b) {
    Vec r;
    for (int i = 0; i < N; ++i) r.v[i] = L::max_into(src.v[i], m, a.v[i], b.v[i]);
    return r;
  }
  template <int J>
  SPMODE_SORT_INLINE static Vec partner(const Vec& a) {
    Vec r;
    for (int i = 0; i < N; ++i) r.v[i] = L::template partner<J>(a.v[i]);
    return r;
  }
  SPMODE_SORT_INLINE static Vec reversed(const Vec& a) {
    Vec r;
    for (int i = 0; i < N; ++i) r.v[i] = L::reversed(a.v[i]);
    return r;
  }
};

// One compare-exchange step between lanes l and l ^ J, the larger to the lanes in `upper`
// (the smaller everywhere, then the larger over it in those lanes: three instructions).
template <class L, int J>
SPMODE_SORT_INLINE typename L::Vec exchange(const typename L::Vec& v, typename L::Mask upper) {
  const typename L::Vec p = L::template partner<J>(v);
  return L::max_into(L::min(v, p), upper, v, p);
}

// The steps J, J/2, .., 1 of a bitonic stage of width S.
template <class L, int S, int J>
SPMODE_SORT_INLINE typename L::Vec stage(typename L::Vec v) {
  v = exchange<L, J>(v, static_cast<typename L::Mask>(takes_max<L::kLanes>(J, S)));
  if constexpr (J > 1) return stage<L, S, J / 2>(v);
  else return v;
}

// A bitonic vector ascending (the last stage of sort_vector).
template <class L>
SPMODE_SORT_INLINE typename L::Vec clean_vector(const typename L::Vec& v) {
  return stage<L, L::kLanes, L::kLanes / 2>(v);
}

// The stages of width 2, 4, .., S (below the whole vector, alternate blocks descending).
template <class L, int S>
SPMODE_SORT_INLINE typename L::Vec stages_up_to(typename L::Vec v) {
  if constexpr (S > 2) v = stages_up_to<L, S / 2>(v);
  return stage<L, S, S / 2>(v);
}

// All lanes ascending.
template <class L>
SPMODE_SORT_INLINE typename L::Vec sort_vector(const typename L::Vec& v) {
  return stages_up_to<L, L::kLanes>(v);
}

// w[0, Q), Q a power of two, bitonic as one sequence of Q vectors -> ascending.
template <class L, int Q>
SPMODE_SORT_INLINE void clean(typename L::Vec* w) {
#pragma GCC unroll 8
  for (int j = Q / 2; j >= 1; j /= 2)
#pragma GCC unroll 8
    for (int i = 0; i < Q; ++i)
      if ((i & j) == 0) {
        const typename L::Vec a = w[i], b = w[i + j];
        w[i] = L::min(a, b);
        w[i + j] = L::max(a, b);
      }
#pragma GCC unroll 8
  for (int i = 0; i < Q; ++i) w[i] = clean_vector<L>(w[i]);
}

// v[0, P) and v[P, P + R) ascending runs, P a power of two, 1 <= R <= P -> v[0, P + R)
// ascending. The second run is read as padded with all-ones vectors to P; reversed against
// the first, min/max give the lower P vectors (bitonic) and the upper ones, which are the
// padding but for the last R; the last Q (a power of two >= R) of those are cleaned.
template <class L, int P, int R>
SPMODE_SORT_INLINE void merge_runs(typename L::Vec* v) {
  constexpr int Q = static_cast<int>(std::bit_ceil(static_cast<unsigned>(R)));
  typename L::Vec upper[Q];
#pragma GCC unroll 8
  for (int i = 0; i < Q - R; ++i) upper[i] = L::ones();
  typename L::Vec back[R];
#pragma GCC unroll 8
  for (int k = 0; k < R; ++k) back[k] = L::reversed(v[P + R - 1 - k]);
#pragma GCC unroll 8
  for (int k = 0; k < R; ++k) {
    const typename L::Vec a = v[P - R + k];
    v[P - R + k] = L::min(a, back[k]);
    upper[Q - R + k] = L::max(a, back[k]);
  }
  clean<L, P>(v);
  clean<L, Q>(upper);
#pragma GCC unroll 8
  for (int k = 0; k < R; ++k) v[P + k] = upper[k];
}

// v[0, K) ascending, K >= 1 vectors.
template <class L, int K>
SPMODE_SORT_INLINE void sort_vectors(typename L::Vec* v) {
  if constexpr (K == 1) {
    v[0] = sort_vector<L>(v[0]);
  } else {
    constexpr int P = static_cast<int>(std::bit_floor(static_cast<unsigned>(K)));
    if constexpr (P == K) {
      sort_vectors<L, K / 2>(v);
      sort_vectors<L, K / 2>(v + K / 2);
      merge_runs<L, K / 2, K / 2>(v);
    } else {
      sort_vectors<L, P>(v);
      sort_vectors<L, K - P>(v + P);
      merge_runs<L, P, K - P>(v);
    }
  }
}

using simd::lanes_left16;

// K vectors of 32-bit lanes: load src[0, m) with the entries equal to `drop` and the lanes
// past m as all-ones, sort, store the m - dropped smallest to dst.
template <int K>
SPMODE_TARGET_V4 inline std::size_t sort_small32(const std::uint32_t* src, std::size_t m, std::uint32_t drop,
                                                 std::uint32_t* dst) {
  const V ones = _mm512_set1_epi32(-1), vdrop = _mm512_set1_epi32(static_cast<int>(drop));
  V v[K];
  std::size_t kept = m;
#pragma GCC unroll 8
  for (int i = 0; i < K; ++i) {
    const std::size_t at = 16 * std::size_t(i);
    const __mmask16 live = lanes_left16(m > at ? m - at : 0);
    const V x = _mm512_mask_loadu_epi32(ones, live, src + at);
    const __mmask16 dropped = _mm512_mask_cmpeq_epi32_mask(live, x, vdrop);
    kept -= static_cast<std::size_t>(__builtin_popcount(dropped));
    v[i] = _mm512_mask_mov_epi32(x, dropped, ones);
  }
  sort_vectors<Lanes32, K>(v);
#pragma GCC unroll 8
  for (int i = 0; i < K; ++i) {
    const std::size_t at = 16 * std::size_t(i);
    _mm512_mask_storeu_epi32(dst + at, lanes_left16(kept > at ? kept - at : 0), v[i]);
  }
  return kept;
}

}  // namespace sort_detail

// One list for sort_lists_avx512: its entries src[0, m), the value to drop, where the sorted
// rest goes (dst, not overlapping src), and (out) how many that is.
struct SortJob {
  const std::uint32_t* src;
  std::size_t m;
  std::uint32_t drop;
  std::uint32_t* dst;
  std::size_t kept = 0;
};

namespace sort_detail {

// N lists of K vectors of 16-bit lanes, interleaved: each list's src[0, m) as offsets from
// its `base` (each entry other than `drop` in [base, base + 2^16 - 2]), the dropped entries
// and the lanes past m as 0xFFFF; sorted, the m - dropped smallest stored to dst as base +
// offset.
template <int K, int N>
SPMODE_TARGET_V4 inline void sort_small16(SortJob* const* job, const std::uint32_t* base) {
  using I = Interleaved<Lanes16, N>;
  const V pad = _mm512_set1_epi32(0xFFFF);
  // Packing: the low words of two vectors of dwords, in order (word 2 k of each); unpacking
  // half j of 32 words to dwords: word 16 j + k to the low word of dword k, the high ones zero.
  const V pack = _mm512_set_epi16(62, 60, 58, 56, 54, 52, 50, 48, 46, 44, 42, 40, 38, 36, 34, 32, 30, 28, 26,
                                  24, 22, 20, 18, 16, 14, 12, 10, 8, 6, 4, 2, 0);
  const V unpack[2] = {_mm512_set_epi16(0, 15, 0, 14, 0, 13, 0, 12, 0, 11, 0, 10, 0, 9, 0, 8, 0, 7, 0, 6, 0, 5,
                                        0, 4, 0, 3, 0, 2, 0, 1, 0, 0),
                       _mm512_set_epi16(0, 31, 0, 30, 0, 29, 0, 28, 0, 27, 0, 26, 0, 25, 0, 24, 0, 23, 0, 22,
                                        0, 21, 0, 20, 0, 19, 0, 18, 0, 17, 0, 16)};
  typename I::Vec v[K];
#pragma GCC unroll 4
  for (int n = 0; n < N; ++n) {
    const std::size_t m = job[n]->m;
    const V vdrop = _mm512_set1_epi32(static_cast<int>(job[n]->drop));
    const V vbase = _mm512_set1_epi32(static_cast<int>(base[n]));
    std::size_t kept = m;
#pragma GCC unroll 8
    for (int i = 0; i < K; ++i) {
      V half[2];
      for (int j = 0; j < 2; ++j) {
        const std::size_t at = 32 * std::size_t(i) + 16 * std::size_t(j);
        const __mmask16 live = lanes_left16(m > at ? m - at : 0);
        const V x = _mm512_maskz_loadu_epi32(live, job[n]->src + at);
        const __mmask16 dropped = _mm512_mask_cmpeq_epi32_mask(live, x, vdrop);
        kept -= static_cast<std::size_t>(__builtin_popcount(dropped));
        half[j] = _mm512_mask_sub_epi32(pad, live & static_cast<__mmask16>(~dropped), x, vbase);
      }
      v[i].v[n] = _mm512_permutex2var_epi16(half[0], pack, half[1]);
    }
    job[n]->kept = kept;
  }
  sort_vectors<I, K>(v);
#pragma GCC unroll 4
  for (int n = 0; n < N; ++n) {
    const V vbase = _mm512_set1_epi32(static_cast<int>(base[n]));
    const std::size_t kept = job[n]->kept;
#pragma GCC unroll 8
    for (int i = 0; i < K; ++i)
      for (int j = 0; j < 2; ++j) {
        const std::size_t at = 32 * std::size_t(i) + 16 * std::size_t(j);
        const V index = _mm512_add_epi32(_mm512_maskz_permutexvar_epi16(0x55555555u, unpack[j], v[i].v[n]), vbase);
        _mm512_mask_storeu_epi32(job[n]->dst + at, lanes_left16(kept > at ? kept - at : 0), index);
      }
  }
}

// sort_small16 for 1 to 4 lists of K vectors.
template <int K>
SPMODE_TARGET_V4 inline void sort_group16(SortJob* const* job, const std::uint32_t* base, int n) {
  switch (n) {
    case 4: return sort_small16<K, 4>(job, base);
    case 3: return sort_small16<K, 3>(job, base);
    case 2: return sort_small16<K, 2>(job, base);
    default: return sort_small16<K, 1>(job, base);
  }
}

// The smallest and largest of src[0, m), m >= 1.
SPMODE_TARGET_V4 inline void index_range(const std::uint32_t* src, std::size_t m, std::uint32_t& lo,
                                         std::uint32_t& hi) {
  V vlo = _mm512_set1_epi32(-1), vhi = _mm512_setzero_si512();
  for (std::size_t at = 0; at < m; at += 16) {
    const __mmask16 live = lanes_left16(m - at);
    const V x = _mm512_maskz_loadu_epi32(live, src + at);
    vlo = _mm512_mask_min_epu32(vlo, live, vlo, x);
    vhi = _mm512_mask_max_epu32(vhi, live, vhi, x);
  }
  // (lane l against l ^ 8, 4, 2, 1: every lane then holds the whole minimum or maximum)
  vlo = Lanes32::min(vlo, Lanes32::partner<8>(vlo));
  vhi = Lanes32::max(vhi, Lanes32::partner<8>(vhi));
  vlo = Lanes32::min(vlo, Lanes32::partner<4>(vlo));
  vhi = Lanes32::max(vhi, Lanes32::partner<4>(vhi));
  vlo = Lanes32::min(vlo, Lanes32::partner<2>(vlo));
  vhi = Lanes32::max(vhi, Lanes32::partner<2>(vhi));
  vlo = Lanes32::min(vlo, Lanes32::partner<1>(vlo));
  vhi = Lanes32::max(vhi, Lanes32::partner<1>(vhi));
  lo = static_cast<std::uint32_t>(_mm512_cvtsi512_si32(vlo));
  hi = static_cast<std::uint32_t>(_mm512_cvtsi512_si32(vhi));
}

}  // namespace sort_detail

// The entries of src[0, m) other than `drop`, ascending, to dst (which must not overlap
// src); returns how many. Up to 256 entries in registers where they span less than
// 2^16 - 1 (16-bit lanes), else up to 128 (32-bit lanes); more by std::sort.
SPMODE_TARGET_V4 inline std::size_t sort_list_avx512(const std::uint32_t* src, std::size_t m, std::uint32_t drop,
                                                     std::uint32_t* dst) {
  using namespace sort_detail;
  if (m > 16 && m <= 256) {  // (up to 16, one vector of 32-bit lanes is as cheap)
    std::uint32_t lo, hi;
    index_range(src, m, lo, hi);
    if (hi - lo <= 0xFFFEu) {
      SortJob job{src, m, drop, dst};
      SortJob* const one[1] = {&job};
      switch ((m + 31) / 32) {
        case 1: sort_small16<1, 1>(one, &lo); break;
        case 2: sort_small16<2, 1>(one, &lo); break;
        case 3: sort_small16<3, 1>(one, &lo); break;
        case 4: sort_small16<4, 1>(one, &lo); break;
        case 5: sort_small16<5, 1>(one, &lo); break;
        case 6: sort_small16<6, 1>(one, &lo); break;
        case 7: sort_small16<7, 1>(one, &lo); break;
        default: sort_small16<8, 1>(one, &lo); break;
      }
      return job.kept;
    }
  }
  switch ((m + 15) / 16) {
    case 0: return 0;
    case 1: return sort_small32<1>(src, m, drop, dst);
    case 2: return sort_small32<2>(src, m, drop, dst);
    case 3: return sort_small32<3>(src, m, drop, dst);
    case 4: return sort_small32<4>(src, m, drop, dst);
    case 5: return sort_small32<5>(src, m, drop, dst);
    case 6: return sort_small32<6>(src, m, drop, dst);
    case 7: return sort_small32<7>(src, m, drop, dst);
    case 8: return sort_small32<8>(src, m, drop, dst);
    default: {
      const std::size_t kept = static_cast<std::size_t>(std::remove_copy(src, src + m, dst, drop) - dst);
      std::sort(dst, dst + kept);
      return kept;
    }
  }
}

// The lists of jobs[0, count), count <= 4, each sorted as sort_list_avx512 sorts it (the
// same result); those in 16-bit lanes of 1 to 4 vectors (17 to 128 entries) that need the
// same number of vectors are sorted together, interleaved (the pulse's four lists of a
// search batch: 3 vectors each), the others one by one. index_end: every entry, `drop`
// included, is below it; at most 0xFFFF (fewer particles than that), every list's offsets
// are its entries themselves, and no pass over a list looks for its span.
SPMODE_TARGET_V4 inline void sort_lists_avx512(SortJob* jobs, int count, std::uint64_t index_end) {
  using namespace sort_detail;
  int vectors[4];
  std::uint32_t base[4];
  const bool narrow = index_end <= 0xFFFFu;
  for (int k = 0; k < count; ++k) {
    vectors[k] = 0;  // 0: on its own
    if (jobs[k].m > 16 && jobs[k].m <= 128) {
      std::uint32_t lo = 0, hi = 0;
      if (!narrow) index_range(jobs[k].src, jobs[k].m, lo, hi);
      if (hi - lo <= 0xFFFEu) vectors[k] = static_cast<int>((jobs[k].m + 31) / 32);
      base[k] = lo;
    }
    if (vectors[k] == 0) jobs[k].kept = sort_list_avx512(jobs[k].src, jobs[k].m, jobs[k].drop, jobs[k].dst);
  }
  for (int K = 1; K <= 4; ++K) {
    SortJob* group[4];
    std::uint32_t group_base[4];
    int n = 0;
    for (int k = 0; k < count; ++k)
      if (vectors[k] == K) {
        group[n] = &jobs[k];
        group_base[n++] = base[k];
      }
    if (n == 0) continue;
    switch (K) {
      case 1: sort_group16<1>(group, group_base, n); break;
      case 2: sort_group16<2>(group, group_base, n); break;
      case 3: sort_group16<3>(group, group_base, n); break;
      default: sort_group16<4>(group, group_base, n); break;
    }
  }
}

// The entries of src[0, m) other than `drop`, in their order, to dst (which must not
// overlap src): 16 at a time, compressed, and stored under a mask, so that nothing past
// dst[kept) is written (dst is a list's slot, the next list's follows). Returns kept.
SPMODE_TARGET_V4 inline std::size_t copy_list_avx512(const std::uint32_t* src, std::size_t m, std::uint32_t drop,
                                                     std::uint32_t* dst) {
  const __m512i vdrop = _mm512_set1_epi32(static_cast<int>(drop));
  std::size_t kept = 0;
  for (std::size_t at = 0; at < m; at += 16) {
    const __mmask16 live = sort_detail::lanes_left16(m - at);
    const __m512i x = _mm512_maskz_loadu_epi32(live, src + at);
    const __mmask16 keep = _mm512_mask_cmpneq_epi32_mask(live, x, vdrop);
    const std::size_t k = static_cast<std::size_t>(__builtin_popcount(keep));
    _mm512_mask_storeu_epi32(dst + kept, sort_detail::lanes_left16(k), _mm512_maskz_compress_epi32(keep, x));
    kept += k;
  }
  return kept;
}

// The lists of jobs[0, count) copied so (each job's kept set).
SPMODE_TARGET_V4 inline void copy_lists_avx512(SortJob* jobs, int count) {
  for (int k = 0; k < count; ++k) jobs[k].kept = copy_list_avx512(jobs[k].src, jobs[k].m, jobs[k].drop, jobs[k].dst);
}
#undef SPMODE_SORT_INLINE
#endif

}  // namespace spmode::neighbour_rows
