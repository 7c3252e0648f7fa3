#pragma once
// How the cell search shares its rows among a team: one contiguous block of rows per
// planned thread, of about equal particle counts. Thread t takes rows from the front of
// its own block, then what is left of the others' from their backs. So a row goes to the
// same thread build after build (its lists' cache lines stay with that core, as the RHS
// reads them), while the rows of a slowed core, or of a thread the team lacks, still get
// taken. Any team of at most `blocks` threads takes every
// row exactly once. Private to src/neighbours/ (the cell search, cell_lists.cpp).
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>

namespace spmode::detail {

class RowBlocks {
 public:
  // Plans `blocks` blocks over rows [0, n_rows): block u starts at the first row whose
  // particles start at or after n u / blocks, with first_particle(r) the number of
  // particles in the rows before r (non-decreasing; first_particle(n_rows) = n).
  // n_rows < 2^32. Before the team starts (not thread-safe).
  template <class FirstParticle>
  void plan(int blocks, std::size_t n_rows, std::size_t n, FirstParticle first_particle) {
    if (blocks != n_blocks_) {
      block_ = std::make_unique<Block[]>(std::size_t(blocks));
      n_blocks_ = blocks;
    }
    std::size_t lo = 0;
    for (int u = 0; u < blocks; ++u) {
      const std::size_t target = n * std::size_t(u + 1) / std::size_t(blocks);
      std::size_t hi = lo;
      while (hi < n_rows && first_particle(hi) < target) ++hi;
      if (u == blocks - 1) hi = n_rows;
      block_[u].span.store((std::uint64_t(lo) << 32) | hi, std::memory_order_relaxed);
      lo = hi;
    }
  }

  // The next row for thread t < blocks: its own block's front, else another's back; false
  // once every row is taken. Each take is one compare-exchange on a (next, end) word: next
  // only rises and end only falls, so no row is taken twice.
  bool take(int t, std::size_t& row) {
    for (int k = 0; k < n_blocks_; ++k) {
      std::atomic<std::uint64_t>& span = block_[(t + k) % n_blocks_].span;
      std::uint64_t s = span.load(std::memory_order_relaxed);
      while (static_cast<std::uint32_t>(s >> 32) < static_cast<std::uint32_t>(s))
        if (span.compare_exchange_weak(s, k == 0 ? s + (std::uint64_t(1) << 32) : s - 1,
                                       std::memory_order_relaxed)) {
          row = k == 0 ? std::size_t(s >> 32) : std::size_t(static_cast<std::uint32_t>(s)) - 1;
          return true;
        }
    }
    return false;
  }

 private:
  struct alignas(64) Block {  // (one cache line each: the threads' own words)
    std::atomic<std::uint64_t> span{0};
  };
  std::unique_ptr<Block[]> block_;
  int n_blocks_ = 0;
};

}  // namespace spmode::detail
