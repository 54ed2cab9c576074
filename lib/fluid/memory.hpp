// Large lattice buffers on transparent huge pages where the OS offers them.
//
// The AA step walks 19 population arrays at once, each in its own 4 KiB page: with
// small pages every stream misses the TLB every 512 doubles and the single-thread
// step stays far below the copy bandwidth (0.45 of the copy roofline at 128³ in
// double, 0.9 with huge pages; docs/performance.md). Linux gives huge pages to an
// anonymous mapping advised with MADV_HUGEPAGE before its pages are first touched
// (the "madvise" THP mode); elsewhere this does nothing.
#pragma once

#include <cstddef>
#include <cstdint>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace lbib::fluid {

// Advise the 2 MiB-aligned part of [p, p + bytes) to use huge pages; call it on a
// fresh allocation before anything is written to it (the contents of that part are
// dropped). A hint only: failure changes nothing.
//
// The pages of that part are released first (MADV_DONTNEED): the allocator may hand
// out memory it recycles, already backed by small pages, and the advice alone does
// not replace those. glibc does so for blocks below its mmap threshold, which rises
// as large blocks are freed: after a host had created and destroyed three
// suspension scenes, the next one held 61 MB of huge pages instead of 94 MB (its
// force field and velocity cache on small pages, the fluid part of its step
// 1.3–1.6× as long); with the release, 98 MB.
inline void advise_huge_pages(void* p, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  const std::uintptr_t huge = std::uintptr_t(2) << 20;
  const std::uintptr_t b = reinterpret_cast<std::uintptr_t>(p);
  const std::uintptr_t lo = (b + huge - 1) & ~(huge - 1), hi = (b + bytes) & ~(huge - 1);
  if (p && hi > lo) {
    (void)madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_DONTNEED);
    (void)madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
  }
#else
  (void)p;
  (void)bytes;
#endif
}

}  // namespace lbib::fluid
