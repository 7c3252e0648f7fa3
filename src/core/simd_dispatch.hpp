#pragma once
// Run-time choice of the AVX-512 code paths (x86-64 with GCC). The build stays portable
// (no -march): the AVX-512 functions carry a function target attribute, SPMODE_TARGET_V4,
// and run only where cpu_has_avx512() says the CPU and OS support x86-64-v4 (AVX-512 F,
// BW, CD, DQ, VL). Used by the SPM pair loops (spm_impl.hpp) and the neighbour search
// (neighbour_rows_avx512.hpp); their speed: docs/performance.md, "One RHS evaluation" and
// "Neighbour lists".
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(SPMODE_NO_AVX512)
#define SPMODE_HAVE_AVX512_PATH 1
#include <immintrin.h>

#include <cstddef>
#include <cstdlib>
#include <string_view>
#define SPMODE_TARGET_V4 __attribute__((target("arch=x86-64-v4")))
#else
#define SPMODE_HAVE_AVX512_PATH 0
#endif

namespace spmode::simd {

#if SPMODE_HAVE_AVX512_PATH
// Does this CPU (and OS) run x86-64-v4 code? The environment variable
// SPMODE_PORTABLE_SIMD=1 says no (the portable loops everywhere: the same bits as on a CPU
// without AVX-512, and how the test suite checks that path on an AVX-512 CPU).
inline bool cpu_has_avx512() {
  static const bool yes = [] {
    const char* portable = std::getenv("SPMODE_PORTABLE_SIMD");
    if (portable && *portable && std::string_view(portable) != "0") return false;
    return bool(__builtin_cpu_supports("x86-64-v4"));
  }();
  return yes;
}

// The live lanes of a block of 8 when `left` entries remain: all 8, or the first `left`.
inline __mmask8 lanes_left(std::size_t left) {
  return left >= 8 ? __mmask8(0xFF) : __mmask8((1u << left) - 1u);
}
// The same for a block of 16, without a branch (BMI2's bzhi, part of x86-64-v4).
SPMODE_TARGET_V4 __attribute__((always_inline)) inline __mmask16 lanes_left16(std::size_t left) {
  return static_cast<__mmask16>(_bzhi_u32(0xFFFFu, static_cast<unsigned>(left < 16 ? left : 16)));
}
#else
inline bool cpu_has_avx512() { return false; }
#endif

}  // namespace spmode::simd
