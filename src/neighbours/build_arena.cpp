// One block of memory for a neighbour build's short-lived arrays (see the header).
#include "neighbours/build_arena.hpp"

#include <cstdint>
#include <cstdlib>
#include <new>
#include <stdexcept>
#include <string>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace spmode::detail {

namespace {
constexpr std::size_t kHuge = std::size_t{2} << 20;
constexpr std::size_t round_up(std::size_t v, std::size_t to) { return (v + to - 1) / to * to; }
}  // namespace

void BuildArena::reserve(std::size_t bytes, std::size_t likely) {
  const std::size_t room = round_up(bytes == 0 ? 64 : bytes, 64);
  if (kept_ && likely >= kArenaMapMin && room + kHuge <= mapped_ - kHuge) {
    room_ = room + kHuge;  // (within the rounded mapping, marked for huge pages in full)
    used_ = front_ = reached_ = 0;
    kept_ = false;
    return;
  }
  release();
#if defined(__linux__)
  if (likely >= kArenaMapMin) {
    // Room for a page break; map 2 MiB more than that, rounded, and start at its first 2 MiB
    // boundary.
    const std::size_t length = round_up(room + kHuge, kHuge) + kHuge;
    void* map = mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
    if (map == MAP_FAILED) throw std::bad_alloc();
    char* aligned = reinterpret_cast<char*>(round_up(reinterpret_cast<std::uintptr_t>(map), kHuge));
    madvise(aligned, length - kHuge, MADV_HUGEPAGE);  // (refused where huge pages are off)
    mapping_ = map;
    mapped_ = length;
    block_ = aligned;
    room_ = room + kHuge;
    used_ = front_ = reached_ = 0;
    return;
  }
#endif
  void* p = std::aligned_alloc(64, room);
  if (!p) throw std::bad_alloc();
  block_ = static_cast<char*>(p);
  room_ = room;
  used_ = front_ = 0;
}

void* BuildArena::take_bytes(std::size_t bytes) {
  const std::size_t size = round_up(bytes, 64);
  if (size > room_ - used_)
    throw std::logic_error("BuildArena: " + std::to_string(bytes) + " bytes asked, " +
                           std::to_string(room_ - used_) + " left (reserve() too small)");
  char* p = block_ + used_;
  used_ += size;
  if (used_ > reached_) reached_ = used_;
  return p;
}

void BuildArena::page_break() {
  if (!mapping_ || used_ < kHuge) return;
  const std::size_t next = round_up(used_, kHuge);
  if (next > room_)
    throw std::logic_error("BuildArena: no room for a page break (reserve() too small)");
  used_ = front_ = next;
}

void BuildArena::discard_front() noexcept {
#if defined(__linux__)
  if (mapping_ && front_ > 0) madvise(block_, front_, MADV_DONTNEED);
#endif
}

void BuildArena::finish() noexcept {
  if (mapping_ && reached_ <= kKeepBytes && front_ == 0)
    kept_ = true;
  else
    release();
}

void BuildArena::release() noexcept {
#if defined(__linux__)
  if (mapping_) munmap(mapping_, mapped_);
  else
#endif
    std::free(block_);
  block_ = nullptr;
  mapping_ = nullptr;
  room_ = used_ = mapped_ = front_ = reached_ = 0;
  kept_ = false;
}

}  // namespace spmode::detail
