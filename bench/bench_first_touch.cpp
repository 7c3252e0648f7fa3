// What a fresh page costs on this machine: a buffer mapped, written once per 4 KiB page and
// unmapped, as glibc does for every array of 1 MiB and more under the spmode program's
// allocator setting (configure_allocator_for_runs) and as the neighbour-list build did
// for its per-build buffers. Also with transparent huge pages asked for (madvise), and
// with the mapping populated up front; and the same buffer from malloc with glibc's
// default settings, which keeps freed memory and so touches no fresh page after the
// first round. The fastest of 20 rounds, microseconds per 4 KiB page.
//
//   build/bench_first_touch [MB]      (default 4)
#include <sys/mman.h>

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdio>
#include <cstdlib>

namespace {

constexpr std::size_t kPage = 4096, kHuge = std::size_t{2} << 20;

// One round: map `bytes` (aligned to 2 MiB inside a larger mapping), optionally madvise or
// populate, write one byte per page, unmap. Seconds.
double mapped_round(std::size_t bytes, bool huge, bool populate) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t length = (bytes + kHuge - 1) / kHuge * kHuge + kHuge;
  void* map = mmap(nullptr, length, PROT_READ | PROT_WRITE,
                   MAP_PRIVATE | MAP_ANONYMOUS | (populate ? MAP_POPULATE : 0), -1, 0);
  if (map == MAP_FAILED) {
    std::perror("mmap");
    std::exit(1);
  }
  char* p = reinterpret_cast<char*>((reinterpret_cast<std::size_t>(map) + kHuge - 1) / kHuge * kHuge);
  if (huge) madvise(p, length - kHuge, MADV_HUGEPAGE);
  for (std::size_t i = 0; i < bytes; i += kPage) p[i] = 1;
  munmap(map, length);
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double malloc_round(std::size_t bytes) {
  const auto t0 = std::chrono::steady_clock::now();
  auto* p = static_cast<volatile char*>(std::malloc(bytes));
  for (std::size_t i = 0; i < bytes; i += kPage) p[i] = 1;
  std::free(const_cast<char*>(p));
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  const double mb = argc > 1 ? std::atof(argv[1]) : 4.0;
  if (!(mb > 0.0 && mb < 1e5)) {
    std::fprintf(stderr, "bench_first_touch: size %s MB must be in (0, 1e5)\n", argv[1]);
    return 2;
  }
  const std::size_t bytes = static_cast<std::size_t>(mb * 1e6);
  const double pages = double(bytes) / double(kPage);
  std::printf("| buffer of %.1f MB, written once per 4 KiB page | us per page |\n|---|---:|\n", mb);
  const char* names[3] = {"mmap, 4 KiB pages (fresh pages every round)", "mmap + madvise(MADV_HUGEPAGE)",
                          "mmap + MAP_POPULATE"};
  for (int mode = 0; mode < 4; ++mode) {
    double best = 1e300;
    for (int round = 0; round < 20; ++round)
      best = std::min(best, mode == 3 ? malloc_round(bytes) : mapped_round(bytes, mode == 1, mode == 2));
    std::printf("| %s | %.3f |\n", mode == 3 ? "malloc, glibc defaults (memory kept after the first round)" : names[mode],
                1e6 * best / pages);
  }
  return 0;
}
