// Membrane force cost per term, measured through the public C ABI only.
//
// Membrane forces per term: lbib_mesh_eval_forces on one RBC mesh with only
// that term's modulus set (Skalak strain, neo-Hookean strain, bending, volume, area,
// then all of Skalak + bending + volume + area together), best of 40 repetitions of
// `calls` calls, minus the cost of the same call with LBIB_MODEL_NONE (the ABI's
// argument checks and the copy-out of 3·nverts doubles). Printed per node per call,
// which is the per-node cost of that term in each time step.
//
// The step-time split of a whole suspension (fluid, spreading, interpolation,
// membrane) is lbib_bench_suspension's.
//
//   lbib_bench_membrane [calls=32]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "bench_capi.hpp"
#include "lbib/lbib.h"

namespace {

using namespace lbib::bench;

// Seconds per eval_forces call, best of 40 short repetitions (short, so that some of
// them run without being descheduled on a busy machine).
double time_eval(lbib_sim* s, int32_t id, int64_t nv, int calls) {
  std::vector<double> F(static_cast<size_t>(3 * nv));
  check(lbib_mesh_eval_forces(s, id, F.data(), 3 * nv), "eval_forces");
  double best = 1e30;
  for (int rep = 0; rep < 40; ++rep) {
    const double t0 = now();
    for (int c = 0; c < calls; ++c) lbib_mesh_eval_forces(s, id, F.data(), 3 * nv);
    best = std::min(best, (now() - t0) / calls);
  }
  return best;
}

// Returns the cost of the full model per node per call (seconds).
double part1(int subdivisions, int calls) {
  lbib_sim* s = nullptr;
  check(lbib_sim_create(&s, 24, 24, 16), "create");
  const double c[3] = {11.6, 11.3, 7.7};
  int32_t id = 0;
  check(lbib_mesh_add_rbc(s, c, 6.0, subdivisions, &id), "add_rbc");
  int64_t nv = 0, nt = 0;
  lbib_mesh_get_size(s, id, &nv, &nt);
  // A deformed current shape (stretched 2 % along x), so every term is active.
  std::vector<double> x(static_cast<size_t>(3 * nv));
  lbib_mesh_copy_positions(s, id, x.data(), 3 * nv);
  for (int64_t i = 0; i < nv; ++i) x[size_t(3 * i)] = c[0] + 1.02 * (x[size_t(3 * i)] - c[0]);
  check(lbib_mesh_set_positions(s, id, x.data(), 3 * nv), "set_positions");

  struct Term {
    const char* name;
    Moduli m;
  };
  const Term terms[] = {
      {"none (call overhead)", {LBIB_MODEL_NONE, 0, 0, 0, 0, 0}},
      {"strain, Skalak", {LBIB_MODEL_SKALAK, 5e-3, 0.1, 0, 0, 0}},
      {"strain, neo-Hookean", {LBIB_MODEL_NEO_HOOKEAN, 5e-3, 0, 0, 0, 0}},
      {"bending", {LBIB_MODEL_SKALAK, 0, 0, 1e-3, 0, 0}},
      {"volume", {LBIB_MODEL_SKALAK, 0, 0, 0, 1.0, 0}},
      {"area", {LBIB_MODEL_SKALAK, 0, 0, 0, 0, 1.0}},
      {"all (Skalak+bend+vol+area)", kFull},
  };
  std::printf("\nmembrane force per term, RBC with %lld vertices, %lld triangles (lbib_mesh_eval_forces)\n",
              (long long)nv, (long long)nt);
  std::printf("  %-28s %12s %14s\n", "term", "us/call", "ns/node/step");
  double overhead = 0, full = 0;
  for (const Term& t : terms) {
    set_moduli(s, id, t.m);
    const double sec = time_eval(s, id, nv, calls);
    if (t.m.model == LBIB_MODEL_NONE) {
      overhead = sec;
      std::printf("  %-28s %12.2f %14.2f   (argument checks + copy-out, subtracted below)\n", t.name, 1e6 * sec,
                  1e9 * sec / double(nv));
    } else {
      std::printf("  %-28s %12.2f %14.2f\n", t.name, 1e6 * (sec - overhead), 1e9 * (sec - overhead) / double(nv));
    }
    full = (sec - overhead) / double(nv);
  }
  lbib_sim_destroy(s);
  return full;
}

}  // namespace

int main(int argc, char** argv) {
  lbib::bench::numeric_args(argc, argv, "lbib_bench_membrane [calls=32, 1..1e6]", {{1, 1e6}});
  const int calls = argc > 1 ? std::atoi(argv[1]) : 32;
  std::printf("lbib %s membrane force benchmark, one thread\n", lbib_version_string());
  std::printf("Moduli of the full model: Skalak kS = %.0e, kalpha = %.0e, kB = %.0e, kV = %.0e, kA = %.0e\n", kFull.ks,
              kFull.kalpha, kFull.kb, kFull.kv, kFull.ka);
  part1(3, calls);
  part1(5, std::max(1, calls / 16));
  return 0;
}
