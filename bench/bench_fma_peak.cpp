// The vector-FMA peak of one core, for the roofline estimate in docs/performance.md: 12
// independent chains of fused multiply-adds (enough to cover the FMA latency on every
// port), 8 doubles per AVX-512 instruction (4 with AVX2), 2 flops per lane. Compiled with
// the project's flags; the AVX-512/AVX2 loops are chosen at run time.
//
//   bench_fma_peak [--iters N]
#include <immintrin.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace {

constexpr int kChains = 12;

__attribute__((target("avx512f"))) double run_avx512(long iters, double& checksum) {
  __m512d a[kChains];
  for (int i = 0; i < kChains; ++i) a[i] = _mm512_set1_pd(1.0 + 1e-9 * i);
  const __m512d b = _mm512_set1_pd(0.999999999), c = _mm512_set1_pd(1e-9);
  const auto t0 = std::chrono::steady_clock::now();
  for (long it = 0; it < iters; ++it)
    for (int i = 0; i < kChains; ++i) a[i] = _mm512_fmadd_pd(a[i], b, c);
  const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  checksum = 0;
  alignas(64) double lanes[8];
  for (int i = 0; i < kChains; ++i) {
    _mm512_store_pd(lanes, a[i]);
    for (double x : lanes) checksum += x;
  }
  return double(iters) * kChains * 8 * 2 / t;
}

__attribute__((target("avx2,fma"))) double run_avx2(long iters, double& checksum) {
  __m256d a[kChains];
  for (int i = 0; i < kChains; ++i) a[i] = _mm256_set1_pd(1.0 + 1e-9 * i);
  const __m256d b = _mm256_set1_pd(0.999999999), c = _mm256_set1_pd(1e-9);
  const auto t0 = std::chrono::steady_clock::now();
  for (long it = 0; it < iters; ++it)
    for (int i = 0; i < kChains; ++i) a[i] = _mm256_fmadd_pd(a[i], b, c);
  const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  checksum = 0;
  alignas(32) double lanes[4];
  for (int i = 0; i < kChains; ++i) {
    _mm256_store_pd(lanes, a[i]);
    for (double x : lanes) checksum += x;
  }
  return double(iters) * kChains * 4 * 2 / t;
}

}  // namespace

int main(int argc, char** argv) {
  long iters = 200000000;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--iters") && i + 1 < argc) iters = std::atol(argv[++i]);
    else {
      std::fprintf(stderr, "usage: bench_fma_peak [--iters N]\n");
      return 2;
    }
  }
  double checksum = 0;
  if (__builtin_cpu_supports("avx512f"))
    std::printf("AVX-512 FMA, one core: %.2f GFLOP/s", 1e-9 * run_avx512(iters, checksum));
  else if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))
    std::printf("AVX2 FMA, one core: %.2f GFLOP/s", 1e-9 * run_avx2(iters, checksum));
  else {
    std::printf("no AVX2/FMA on this CPU\n");
    return 0;
  }
  std::printf(" (checksum %g)\n", checksum);
  return 0;
}
