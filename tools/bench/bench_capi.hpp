// Helpers of every benchmark (header-only, no OpenMP, C ABI only): a wall clock, a
// status check that stops the program with the library's message, and the RBC
// moduli the benchmarks share.
#pragma once

#include <chrono>
#include <cstdio>
#include <cstdlib>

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

}  // namespace lbib::bench
