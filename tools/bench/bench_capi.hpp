// Helpers of every benchmark (header-only, no OpenMP, C ABI only): a wall clock, a
// status check that stops the program with the library's message, and the RBC
// moduli the benchmarks share.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <utility>
#include <vector>

#include "lbib/lbib.h"

namespace lbib::bench {

inline double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

inline void check(int32_t st, const char* what) {
  if (st != LBIB_OK) {
    std::printf("%s failed: %s\n", what, lbib_last_error());
    std::exit(1);
  }
}

// The positional arguments of a benchmark, each a number in its [lo, hi]; anything
// else (--help, a word, 0 sizes, too many arguments) prints the usage on stderr and
// exits with status 2, instead of running the default case on a misread 0.
inline void numeric_args(int argc, char** argv, const char* usage, const std::vector<std::pair<double, double>>& range) {
  bool ok = argc - 1 <= int(range.size());
  for (int i = 1; ok && i < argc; ++i) {
    char* end = nullptr;
    const double v = std::strtod(argv[i], &end);
    ok = end != argv[i] && *end == '\0' && v >= range[size_t(i - 1)].first && v <= range[size_t(i - 1)].second;
  }
  if (!ok) {
    std::fprintf(stderr, "usage: %s\n", usage);
    std::exit(2);
  }
}

struct Moduli {
  int model;
  double ks, kalpha, kb, kv, ka;
};

// Lattice moduli of an RBC of radius ~4–8 in IBM-LBM blood flow (Krüger-style:
// κS ~ 5e-3 gives Ca ~ 0.1 at R = 8 in moderate shear).
constexpr Moduli kFull{LBIB_MODEL_SKALAK, 5e-3, 0.1, 1e-3, 1.0, 1.0};

inline void set_moduli(lbib_sim* s, int32_t id, const Moduli& m) {
  check(lbib_mesh_set_int(s, id, LBIB_MESH_MODEL, m.model), "set model");
  check(lbib_mesh_set_real(s, id, LBIB_MESH_KS, m.ks), "set ks");
  check(lbib_mesh_set_real(s, id, LBIB_MESH_KALPHA, m.kalpha), "set kalpha");
  check(lbib_mesh_set_real(s, id, LBIB_MESH_KB, m.kb), "set kb");
  check(lbib_mesh_set_real(s, id, LBIB_MESH_KV, m.kv), "set kv");
  check(lbib_mesh_set_real(s, id, LBIB_MESH_KA, m.ka), "set ka");
}

// The median of v (the mean of the two middle values for an even count); v is
// taken by value and sorted.
inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t h = v.size() / 2;
  return v.empty() ? 0.0 : v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

// The solid sphere of the benchmarks' "solids" geometry: radius N/4 at the centre
// of an N³ box (rows through it have two runs), 1 = solid, cell x + N (y + N z).
inline std::vector<uint8_t> sphere_mask(int64_t N) {
  std::vector<uint8_t> mask(size_t(N * N * N), 0);
  const double c = 0.5 * double(N - 1), r = 0.25 * double(N);
  for (int64_t z = 0; z < N; ++z)
    for (int64_t y = 0; y < N; ++y)
      for (int64_t x = 0; x < N; ++x) {
        const double dx = double(x) - c, dy = double(y) - c, dz = double(z) - c;
        mask[size_t(x + N * (y + N * z))] = dx * dx + dy * dy + dz * dz < r * r ? 1 : 0;
      }
  return mask;
}

}  // namespace lbib::bench
