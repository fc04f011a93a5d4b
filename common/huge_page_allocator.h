// std::allocator for big buffers (bit volumes, the sweep's crossings): blocks of 1 MiB and more
// are 2 MiB aligned and advised MADV_HUGEPAGE, so Linux backs them with transparent huge pages
// where it can (fewer page faults on first touch). From 1 MiB on, one huge page costs about what
// the small pages it replaces cost even when half of it is used (figures in docs/engine.md,
// section 7). Smaller blocks use operator new.
// On Linux the big blocks are their own mappings, given back to the system when freed: through
// malloc, glibc's adaptive mmap threshold would serve later ones from its heap, where a
// long-running server's freed job buffers stay resident. Stateless; any instance frees what any
// other allocated. Throws std::bad_alloc.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace voxel {

template <typename T>
struct HugePageAllocator {
  using value_type = T;
  static constexpr size_t kHugePage = size_t(2) << 20;
  static constexpr size_t kThreshold = size_t(1) << 20;

  HugePageAllocator() = default;
  template <typename U>
  HugePageAllocator(const HugePageAllocator<U>&) {}  // NOLINT

  T* allocate(size_t n) {
    if (n > size_t(-1) / sizeof(T) - kHugePage) throw std::bad_alloc();
    const size_t bytes = n * sizeof(T);
    if (bytes < kThreshold) return static_cast<T*>(::operator new(bytes));
    const size_t rounded = Rounded(bytes);
#if defined(__linux__)
    // One huge page more than needed, then the unaligned head and the tail given back.
    void* raw = mmap(nullptr, rounded + kHugePage, PROT_READ | PROT_WRITE,
                     MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw == MAP_FAILED) throw std::bad_alloc();
    const uintptr_t start = reinterpret_cast<uintptr_t>(raw);
    const uintptr_t aligned = (start + kHugePage - 1) / kHugePage * kHugePage;
    if (aligned > start) munmap(raw, aligned - start);
    const size_t tail = start + rounded + kHugePage - (aligned + rounded);
    if (tail > 0) munmap(reinterpret_cast<void*>(aligned + rounded), tail);
    void* p = reinterpret_cast<void*>(aligned);
    madvise(p, rounded, MADV_HUGEPAGE);  // advice only: failure just means small pages
#else
    void* p = std::aligned_alloc(kHugePage, rounded);
    if (!p) throw std::bad_alloc();
#endif
    return static_cast<T*>(p);
  }
  void deallocate(T* p, size_t n) {
    const size_t bytes = n * sizeof(T);
    if (bytes < kThreshold) {
      ::operator delete(p);
      return;
    }
#if defined(__linux__)
    munmap(p, Rounded(bytes));
#else
    std::free(p);
#endif
  }
  static size_t Rounded(size_t bytes) { return (bytes + kHugePage - 1) / kHugePage * kHugePage; }

  template <typename U>
  bool operator==(const HugePageAllocator<U>&) const { return true; }
};

// A vector for buffers of tens of MiB and more (volumes, crossings), on huge pages.
template <typename T>
using BigVector = std::vector<T, HugePageAllocator<T>>;

}  // namespace voxel
