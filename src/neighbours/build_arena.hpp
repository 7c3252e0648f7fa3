#pragma once
// Memory for arrays that live only within one neighbour build (the cell list's sort and
// padded rows), handed out from one block. On a virtual machine a
// fresh 4 KiB page can cost ~10 us at its first touch (bench_first_touch), and glibc hands
// those arrays out as fresh pages at every build (it maps arrays of 1 MiB and more under
// the spmode program's setting, configure_allocator_for_runs, and trims the freed top of
// its heap). A transparent huge page costs a small part of that per 4 KiB. So a
// block of kArenaMapMin or more is mapped on a 2 MiB boundary, rounded up to 2 MiB, and
// marked for huge pages (madvise MADV_HUGEPAGE; where the system refuses them, 4 KiB pages
// as before). Resident memory: the 2 MiB pages touched, so up to 2 MiB above what is used
// while the arena lives; none once it is released. Pieces that go out of use first can sit
// before a page break and give their pages back early. A block that used one huge page at
// most is kept for the next build (finish()), which then maps and zeroes no page.
// Smaller blocks come from malloc.
// Private to src/neighbours/ (the cell list, cell_lists.cpp).
#include <cstddef>

namespace spmode::detail {

class BuildArena {
 public:
  // Below this many bytes a block comes from malloc (a huge page costs as much as ~8
  // fresh 4 KiB pages, and malloc's small blocks are often pages touched before).
  static constexpr std::size_t kArenaMapMin = std::size_t{64} << 10;
  // A mapped block whose pieces reached no further than this is kept by finish().
  static constexpr std::size_t kKeepBytes = std::size_t{2} << 20;

  BuildArena() = default;
  ~BuildArena() { release(); }
  BuildArena(const BuildArena&) = delete;
  BuildArena& operator=(const BuildArena&) = delete;

  // A fresh block with room for `bytes` of take() (each piece aligned to 64 bytes: count
  // 64 more per piece); the previous block is released, unless finish() kept it and it
  // has that room and `likely` asks for a mapping: then it is reused. `likely` (<= bytes:
  // what will probably be used, where `bytes` is a bound) decides between malloc and a
  // mapping; a mapping has 2 MiB more room, for one page_break(). Throws std::bad_alloc.
  void reserve(std::size_t bytes, std::size_t likely);
  void reserve(std::size_t bytes) { reserve(bytes, bytes); }
  // `count` uninitialised T from the block; throws std::logic_error past its room.
  template <class T>
  T* take(std::size_t count) {
    return static_cast<T*>(take_bytes(count * sizeof(T)));
  }
  // The next piece starts on a 2 MiB boundary where the pieces so far fill at least one
  // 2 MiB page of a mapped block (in the room reserve() adds for it), so that
  // discard_front() can give all their pages back; otherwise nothing changes. Once per
  // reserve().
  void page_break();
  // The pieces taken before the last page_break() are not used again: the pages only they
  // occupy go back to the system (resident memory drops; where nothing was mapped, or no
  // page break was made, nothing happens). Later pieces are unaffected.
  void discard_front() noexcept;
  // The pieces are no longer used (the pointers from take() are then invalid): the block
  // is kept where it is mapped and its pieces reached no further than kKeepBytes (its
  // touched pages stay resident until the next reserve() or release()), else released.
  void finish() noexcept;
  // Gives the block back (the pointers from take() are then invalid).
  void release() noexcept;

 private:
  void* take_bytes(std::size_t bytes);
  char* block_ = nullptr;      // what take() hands out from
  std::size_t room_ = 0, used_ = 0;
  std::size_t front_ = 0;      // bytes before the last page break (a multiple of 2 MiB)
  std::size_t reached_ = 0;    // the most bytes in use since the block was mapped
  bool kept_ = false;          // finish() kept it: reserve() may reuse it
  void* mapping_ = nullptr;    // the whole mapping (mapped blocks), or null (malloc)
  std::size_t mapped_ = 0;
};

}  // namespace spmode::detail
