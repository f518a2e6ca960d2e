#pragma once

// An allocator for large buffers that only grow, such as a take's per-frame results kept for its end
// (reconstruct::SequenceReconstructor): every block is mapped on its own, aligned to 2 MiB and
// advised as transparent huge pages (madvise MADV_HUGEPAGE; Linux's Documentation/admin-guide/mm/
// transhuge.rst). Memory from malloc is backed one 4 KiB page fault at a time as it is first
// written; on the virtual machine we measure on a fault costs 8–16 µs, and a take of 50 markers
// faulted one page nearly every frame (0.92 a frame: 6–18 % of a fresh reconstruction's time,
// docs/performance.md). A huge page is one fault per 2 MiB (0.2–0.8 µs per 4 KiB of it there).
// Where the kernel gives no huge page (THP off, or no free 2 MiB page) the block is backed page by
// page as before: nothing fails.
//
// Blocks are at least 2 MiB of address space; only the pages written are backed.

#include <cstddef>
#include <cstdint>
#include <new>

#include <sys/mman.h>

namespace glint {

template <typename T>
struct HugePageAllocator {
  using value_type = T;
  static constexpr size_t kHugePage = size_t{2} << 20;

  HugePageAllocator() = default;
  template <typename U>
  HugePageAllocator(const HugePageAllocator<U>&) {}  // rebinding, as std::allocator

  // Bytes mapped for n elements: whole huge pages.
  static size_t MappedBytes(size_t n) { return (n * sizeof(T) + kHugePage - 1) / kHugePage * kHugePage; }

  T* allocate(size_t n) {
    if (n == 0 || n > (static_cast<size_t>(-1) - 2 * kHugePage) / sizeof(T)) throw std::bad_array_new_length();
    const size_t bytes = MappedBytes(n);
    // Map a huge page more than asked, then unmap the ends around the aligned part.
    void* raw = mmap(nullptr, bytes + kHugePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw == MAP_FAILED) throw std::bad_alloc();
    const uintptr_t begin = reinterpret_cast<uintptr_t>(raw);
    const uintptr_t aligned = (begin + kHugePage - 1) & ~(kHugePage - 1);
    if (aligned > begin) munmap(raw, aligned - begin);
    const size_t tail = begin + bytes + kHugePage - (aligned + bytes);
    if (tail > 0) munmap(reinterpret_cast<void*>(aligned + bytes), tail);
    void* p = reinterpret_cast<void*>(aligned);
    madvise(p, bytes, MADV_HUGEPAGE);  // advice only: without it the block is ordinary memory
    return static_cast<T*>(p);
  }

  void deallocate(T* p, size_t n) { munmap(p, MappedBytes(n)); }

  template <typename U>
  bool operator==(const HugePageAllocator<U>&) const {
    return true;
  }
  template <typename U>
  bool operator!=(const HugePageAllocator<U>&) const {
    return false;
  }
};

}  // namespace glint
