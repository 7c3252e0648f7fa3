#pragma once
// Where the lists of a NeighbourList live: a's list is indices[slot[a], slot[a] + count[a])
// in its slot [slot[a], slot[a + 1]). The layouts and their bookkeeping, shared by the
// build's stages. Private to src/neighbours/.
//
// Slots. The AVX-512 cell list sorts (ListOrder::as_found: copies) each list
// (sort_list_avx512.hpp) straight into its slot, in particle order, so that the RHS reads
// the lists as one stream and no transposition or copy is needed. A layout (the first
// build, a new particle count, or lists grown past what the overflow takes) gives each
// list slot_size(its count) entries: a list changes by a few entries between builds. A
// list that outgrows its slot waits in its thread's overflow buffer; settle_slots then
// grows those slots in place. Slots that hold more than the layout's room plus 1/16 of the
// entries in all are shrunk. So the array holds 1/32 of its entries and 2 per list spare,
// 1/16 more at most before a shrink (the 3D pulse: 68 entries in slots of 72, 16 B per
// particle). The portable search and the k-d tree lay the lists out packed (a slot is
// exactly its list).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "spmode/neighbours/neighbours.hpp"

namespace spmode::detail {

// The list's arrays, NeighbourList's slot_, count_ and indices_, as the stages write them.
struct ListArrays {
  std::vector<std::size_t>& slot;
  std::vector<std::uint32_t>& count;
  IndexBuffer& indices;
};

// Frees a container's memory (clear() would keep its capacity).
template <class V>
void release(V& v) {
  V().swap(v);
}

// Room for at least `size` entries, growing by a quarter (not std::vector's doubling: the
// buffers hold half of all the lists while the CSR is assembled, so their spare capacity
// counts at the build's memory peak).
inline void grow(IndexBuffer& buffer, std::size_t size) {
  buffer.reserve(std::max(size, buffer.capacity() + buffer.capacity() / 4 + 1024));
}

constexpr std::size_t slot_size(std::size_t count) { return count + count / 32 + 2; }
constexpr std::uint32_t kOverflowed = 0x80000000u;  // count flag during a build: a's list waits

// The first layout (or a new particle count): a slot of slot_size for each count.
inline void lay_out_slots(std::vector<std::size_t>& slot, const std::vector<std::uint32_t>& count,
                          IndexBuffer& indices) {
  const std::size_t n = count.size();
  slot.resize(n + 1);
  slot[0] = 0;
  for (std::size_t a = 0; a < n; ++a) slot[a + 1] = slot[a] + slot_size(count[a]);
  if (slot[n] > indices.capacity() || indices.capacity() > 2 * slot[n] + 4096) {
    release(indices);  // (not copied: nothing in it is kept; a much larger one given back)
    indices.reserve(slot[n] + slot[n] / 16);
  }
  indices.resize(slot[n]);
}

// The packed layout of the portable search and the k-d tree: each slot exactly its list
// (counts), copied to count. More pairs than the array's memory holds: freed first (a
// resize would hold the old and the new array at once).
inline void lay_out_packed(std::vector<std::size_t>& slot, std::vector<std::uint32_t>& count,
                           const std::vector<std::uint32_t>& counts, IndexBuffer& indices) {
  const std::size_t n = counts.size();
  slot.assign(n + 1, 0);
  for (std::size_t a = 0; a < n; ++a) {
    slot[a + 1] = slot[a] + counts[a];
    count[a] = counts[a];
  }
  if (slot[n] > indices.capacity()) release(indices);
  indices.resize(slot[n]);
}

// After a search into the slots: a list that outgrew its slot (count flagged, the list in
// its thread's overflow buffer, in the order of overflow_who) gets slot_size, every other
// slot keeps its size, so every slot starts at or after where it did and the lists move
// up from the last down, in place. Then, if the slots hold more than slot_size's room
// plus 1/16 of the entries in all, each shrinks to min(its size, slot_size), so that they
// start at or before where they did and the lists move down from the first up. Returns
// false, and changes nothing, where the grown slots would not fit the array's capacity
// (the caller then lays them out afresh and searches again: a reallocation would hold
// two copies). `moved`: set when a list moved.
template <class Threads>
bool settle_slots(std::vector<std::size_t>& slot, std::vector<std::uint32_t>& count, IndexBuffer& indices,
                  Threads& threads, bool& moved) {
  const std::size_t n = count.size();
  bool waiting = false;
  for (auto& c : threads) waiting |= !c.overflow_who.empty();
  if (waiting) {
    std::vector<std::size_t> fresh(n + 1);
    fresh[0] = 0;
    for (std::size_t a = 0; a < n; ++a) {
      const std::size_t size = slot[a + 1] - slot[a];
      fresh[a + 1] = fresh[a] + ((count[a] & kOverflowed) ? std::max(size, slot_size(count[a] & ~kOverflowed)) : size);
    }
    if (fresh[n] > indices.capacity()) return false;
    indices.resize(fresh[n]);
    for (std::size_t a = n; a-- > 0;)
      if (!(count[a] & kOverflowed) && fresh[a] != slot[a])
        std::memmove(indices.data() + fresh[a], indices.data() + slot[a], count[a] * sizeof(std::uint32_t));
    for (auto& c : threads) {
      const std::uint32_t* from = c.overflow.data();
      for (std::uint32_t a : c.overflow_who) {
        count[a] &= ~kOverflowed;
        std::copy_n(from, count[a], indices.data() + fresh[a]);
        from += count[a];
      }
      release(c.overflow_who);
      release(c.overflow);
    }
    slot.swap(fresh);
    moved = true;
  }
  std::size_t total = 0, fit = 0;
  for (std::size_t a = 0; a < n; ++a) {
    total += count[a];
    fit += slot_size(count[a]);
  }
  if (slot[n] > fit + total / 16) {
    std::size_t at = 0;
    for (std::size_t a = 0; a < n; ++a) {
      const std::size_t size = std::min(slot[a + 1] - slot[a], slot_size(count[a]));
      if (at != slot[a]) std::memmove(indices.data() + at, indices.data() + slot[a], count[a] * sizeof(std::uint32_t));
      slot[a] = at;
      at += size;
    }
    slot[n] = at;
    indices.resize(at);
    moved = true;
  }
  return true;
}

}  // namespace spmode::detail
