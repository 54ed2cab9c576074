// Helpers shared by the benchmarks: CPU clock, the load average, and the machine's
// streaming copy bandwidth measured in the same run (the roofline of a step).
#pragma once

#include <immintrin.h>
#include <omp.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>

#include "bench_capi.hpp"
#include "fluid/memory.hpp"

namespace lbib::bench {


// CPU seconds of the whole process (all threads).
inline double cpu_now() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// The process's anonymous memory and how much of it is on transparent huge pages,
// in MB (/proc/self/smaps_rollup; -1 where that is not available). The lattice
// buffers are advised to use huge pages (fluid/memory.hpp); on small pages the
// fluid part of a step took 1.3–1.7× as long, so a figure taken without them
// should show itself.
struct HugePages {
  double huge_mb = -1, anon_mb = -1;
};
inline HugePages huge_pages() {
  HugePages h;
  FILE* f = std::fopen("/proc/self/smaps_rollup", "r");
  if (!f) return h;
  char line[256];
  while (std::fgets(line, sizeof line, f)) {
    long kb = 0;
    if (std::sscanf(line, "AnonHugePages: %ld kB", &kb) == 1) h.huge_mb = double(kb) / 1024.0;
    if (std::sscanf(line, "Anonymous: %ld kB", &kb) == 1) h.anon_mb = double(kb) / 1024.0;
  }
  std::fclose(f);
  return h;
}

// Share of [p, p + bytes) on transparent huge pages, from /proc/self/smaps: the
// AnonHugePages of every mapping the range overlaps, counted in proportion to the
// overlap (a mapping's huge pages are not located within it; a buffer that is a
// mapping of its own, as the lattice buffers are, is counted exactly). −1 if the
// file cannot be read. A figure taken on small pages shows itself by this.
inline double huge_page_share(const void* p, size_t bytes) {
  FILE* f = std::fopen("/proc/self/smaps", "r");
  if (!f || bytes == 0) {
    if (f) std::fclose(f);
    return -1.0;
  }
  const auto lo = reinterpret_cast<uintptr_t>(p), hi = lo + bytes;
  char line[512];
  uintptr_t a = 0, b = 0;
  double huge = 0.0;
  while (std::fgets(line, sizeof line, f)) {
    unsigned long x0 = 0, x1 = 0;
    long kb = 0;
    if (std::sscanf(line, "%lx-%lx ", &x0, &x1) == 2) {
      a = x0;
      b = x1;
    } else if (std::sscanf(line, "AnonHugePages: %ld kB", &kb) == 1 && b > lo && a < hi && b > a) {
      const double overlap = double(std::min(b, hi) - std::max(a, lo)) / double(b - a);
      huge += overlap * double(kb) * 1024.0;
    }
  }
  std::fclose(f);
  return std::min(1.0, huge / double(bytes));
}

inline double load_average() {
  double l = -1.0;
  if (FILE* f = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(f, "%lf", &l) != 1) l = -1.0;
    std::fclose(f);
  }
  return l;
}

// Copy bandwidth (bytes read + written per second) over 2 x 256 MiB on huge pages
// like the lattice (fluid/memory.hpp), with non-temporal stores: a plain copy also
// reads every destination line before writing it (write-allocate), 3 transfers
// counted as 2, while the AA step writes only lines it has just read. The streaming
// copy is what the memory can really do with one read and one write stream.
struct CopyBuffers {
  static constexpr size_t n = size_t(32) << 20;  // doubles
  double *a = nullptr, *b = nullptr;
  CopyBuffers() {
    for (double** p : {&a, &b}) {
      *p = static_cast<double*>(std::aligned_alloc(size_t(2) << 20, n * sizeof(double)));
      if (!*p) std::abort();
      lbib::fluid::advise_huge_pages(*p, n * sizeof(double));
    }
#pragma omp parallel for schedule(static)
    for (size_t i = 0; i < n; ++i) {
      a[i] = double(i);
      b[i] = 0.0;
    }
  }
  ~CopyBuffers() {
    std::free(a);
    std::free(b);
  }
};

inline double copy_once(int threads, bool streaming) {
  static CopyBuffers buf;
  const double* __restrict src = buf.a;
  double* __restrict dst = buf.b;
  const size_t n = CopyBuffers::n;
  const double t0 = now();
#pragma omp parallel num_threads(threads)
  {
    const int nt = omp_get_num_threads(), id = omp_get_thread_num();
    const size_t chunk = (n / 8 + size_t(nt) - 1) / size_t(nt) * 8;  // multiples of 64 bytes
    const size_t lo = std::min(n, chunk * size_t(id)), hi = std::min(n, lo + chunk);
#if defined(__AVX512F__)
    if (streaming) {
      for (size_t i = lo; i < hi; i += 8) _mm512_stream_pd(dst + i, _mm512_load_pd(src + i));
    } else {
      for (size_t i = lo; i < hi; i += 8) _mm512_store_pd(dst + i, _mm512_load_pd(src + i));
    }
#else
    (void)streaming;
    for (size_t i = lo; i < hi; ++i) dst[i] = src[i];
#endif
  }
#if defined(__AVX512F__)
  _mm_sfence();
#endif
  const double t = now() - t0;
  if (dst[n / 2] != src[n / 2]) std::printf("copy check failed\n");
  return 2.0 * double(n) * sizeof(double) / t;
}

// Best of 5.
inline double copy_bandwidth(int threads, bool streaming = true) {
  double best = 0.0;
  for (int rep = 0; rep < 5; ++rep) best = std::max(best, copy_once(threads, streaming));
  return best;
}

enum class Geometry { Periodic, Walls, MovingLid, Sphere };
}  // namespace lbib::bench
