// Two builds of liblbib against each other in one process: a change's effect on
// this project's shared VMs, where the same binary runs ~30 % faster or slower from
// one start to the next (docs/performance.md), so that comparing separate runs, or
// even 8 interleaved starts, cannot show a change of a few percent.
//
// Both libraries are loaded with dlopen (RTLD_LOCAL: neither's symbols enter the
// global scope, so each resolves its own; RTLD_DEEPBIND is not used, the ASan
// runtime refuses it), each builds the same scene through the C ABI, and the two are
// stepped in turn, two steps at a time in the order A B B A A B B A ..., so that
// both see the same moments of the machine. The table gives the median of each
// part per step (the "step" row from this program's clock around lbib_sim_step,
// the others from LBIB_REPORT_TIME_*) and the ratio B/A. The simulation created
// second came out a few percent faster in some parts (up to ~6 % in the coupled
// fluid part, not in every run), so the whole measurement runs twice, A created
// first and then B created first, and the last column is the geometric mean of
// the two ratios.
//
//   lbib_bench_ab LIB_A LIB_B [scene=susp, or SCENE_A:SCENE_B] [threads=2] [pairs=40]
//   scenes: box-d, box-f (periodic 128³, double or float populations), walls-d,
//   walls-f (closed box), lid-d, lid-f (the closed box with its z max face moving at
//   0.05 along x), sphere-d, sphere-f (periodic box around a solid sphere of
//   radius 32), plane-d, plane-f (the periodic box with one solid plane x = 64:
//   every row cut once), susp (the φ2 suspension of lbib_bench_suspension, 96 RBCs in 64³);
//   all but susp TRT, or MRT with an m after the precision (box-dm, sphere-fm, ...)
//
// A check of the tool itself: the same library file copied twice gave ratios
// within ~1.5 % (0.985–1.010; the wait apart).
//
// SCENE_A:SCENE_B steps A's scene with LIB_A and B's with LIB_B (give the same
// library twice to compare two scenes: `lbib_bench_ab L L box-f:walls-f 1` is the
// walls' cost over the periodic box, interleaved, which separate rounds of
// lbib_bench_fluid see through this VM's modes); it also prints B/A per fluid cell.
#include <dlfcn.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench_capi.hpp"
#include "lbib/lbib.h"

namespace {

// The C ABI functions the tool calls, each once: (member, symbol).
#define LBIB_AB_FUNCTIONS(X)             \
  X(create, lbib_sim_create)             \
  X(destroy, lbib_sim_destroy)           \
  X(set_int, lbib_sim_set_int)           \
  X(set_vec3, lbib_sim_set_vec3)         \
  X(set_boundary, lbib_sim_set_boundary) \
  X(set_solid, lbib_sim_set_solid)       \
  X(get_real, lbib_sim_get_real)         \
  X(step, lbib_sim_step)                 \
  X(add_rbc, lbib_mesh_add_rbc)          \
  X(mesh_set_int, lbib_mesh_set_int)     \
  X(mesh_set_real, lbib_mesh_set_real)   \
  X(last_error, lbib_last_error)

struct Api {
#define LBIB_AB_MEMBER(member, symbol) decltype(&symbol) member = nullptr;
  LBIB_AB_FUNCTIONS(LBIB_AB_MEMBER)
#undef LBIB_AB_MEMBER
};

template <class F>
void bind(void* h, const char* name, F& f) {
  f = reinterpret_cast<F>(dlsym(h, name));
  if (!f) {
    std::fprintf(stderr, "lbib_bench_ab: %s not found: %s\n", name, dlerror());
    std::exit(1);
  }
}

Api load(const char* path) {
  void* h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
  if (!h) {
    std::fprintf(stderr, "lbib_bench_ab: cannot load %s: %s\n", path, dlerror());
    std::exit(1);
  }
  Api a;
#define LBIB_AB_BIND(member, symbol) bind(h, #symbol, a.member);
  LBIB_AB_FUNCTIONS(LBIB_AB_BIND)
#undef LBIB_AB_BIND
  return a;
}

void ok(const Api& a, int32_t st, const char* what) {
  if (st != LBIB_OK) {
    std::fprintf(stderr, "lbib_bench_ab: %s failed: %s\n", what, a.last_error());
    std::exit(1);
  }
}

bool ends_with(const std::string& s, const char* t) {
  const std::string u(t);
  return s.size() >= u.size() && s.compare(s.size() - u.size(), u.size(), u) == 0;
}

// The solid mask of a scene, or an empty one: the sphere of radius 32, or (plane) one
// solid plane x = N/2 across the periodic box, which cuts every row once at one
// solid cell: the cost of cut rows and their links without the sphere's volume.
std::vector<uint8_t> solid_mask(const std::string& scene, int64_t N) {
  if (scene.rfind("sphere", 0) == 0) return lbib::bench::sphere_mask(N);
  if (scene.rfind("plane", 0) == 0) {
    std::vector<uint8_t> m(size_t(N * N * N), 0);
    for (int64_t r = 0; r < N * N; ++r) m[size_t(r * N + N / 2)] = 1;
    return m;
  }
  return {};
}

lbib_sim* build(const Api& a, const std::string& scene, int threads) {
  const bool susp = scene == "susp";
  const int64_t N = susp ? 64 : 128;
  lbib_sim* s = nullptr;
  ok(a, a.create(&s, N, N, N), "create");
  ok(a, a.set_int(s, LBIB_OPT_NUM_THREADS, threads), "threads");
  if (ends_with(scene, "-f") || ends_with(scene, "-fm"))
    ok(a, a.set_int(s, LBIB_OPT_PRECISION, LBIB_PRECISION_FLOAT), "precision");
  if (ends_with(scene, "m"))
    ok(a, a.set_int(s, LBIB_OPT_COLLISION, LBIB_COLLISION_MRT), "collision");
  const double body[3] = {1e-6, 0.0, 0.0};
  ok(a, a.set_vec3(s, LBIB_OPT_BODY_FORCE, body), "body force");
  if (const std::vector<uint8_t> mask = solid_mask(scene, N); !mask.empty()) {
    ok(a, a.set_solid(s, mask.data(), int64_t(mask.size())), "solid");
  } else if (scene.rfind("walls", 0) == 0 || scene.rfind("lid", 0) == 0) {
    const double u0[3] = {0.0, 0.0, 0.0}, lid[3] = {0.05, 0.0, 0.0};
    for (int f = 0; f < 5; ++f) ok(a, a.set_boundary(s, f, LBIB_BC_WALL, u0), "wall");
    if (scene.rfind("lid", 0) == 0)
      ok(a, a.set_boundary(s, 5, LBIB_BC_MOVING_WALL, lid), "moving lid");
    else
      ok(a, a.set_boundary(s, 5, LBIB_BC_WALL, u0), "wall");
  } else if (susp) {
    // The scene of lbib_bench_suspension: 6 staggered layers of 4 x 4 RBCs.
    ok(a, a.set_int(s, LBIB_OPT_STENCIL, LBIB_STENCIL_PHI2), "stencil");
    const int side = 4, layers = 6;
    const double dx = double(N) / side, dz = double(N) / layers;
    const lbib::bench::Moduli& m = lbib::bench::kFull;
    for (int l = 0; l < layers; ++l)
      for (int j = 0; j < side; ++j)
        for (int i = 0; i < side; ++i) {
          const double shift = (l % 2) * 0.5 * dx;
          const double c[3] = {dx * (i + 0.5) + shift + 0.13 * ((i + j) % 3),
                               dx * (j + 0.5) + shift - 0.11 * ((i + l) % 2), dz * (l + 0.5) + 0.07 * ((j + l) % 3)};
          int32_t id = 0;
          ok(a, a.add_rbc(s, c, 8.0, 3, &id), "add rbc");
          ok(a, a.mesh_set_int(s, id, LBIB_MESH_MODEL, m.model), "model");
          ok(a, a.mesh_set_real(s, id, LBIB_MESH_KS, m.ks), "ks");
          ok(a, a.mesh_set_real(s, id, LBIB_MESH_KALPHA, m.kalpha), "kalpha");
          ok(a, a.mesh_set_real(s, id, LBIB_MESH_KB, m.kb), "kb");
          ok(a, a.mesh_set_real(s, id, LBIB_MESH_KV, m.kv), "kv");
          ok(a, a.mesh_set_real(s, id, LBIB_MESH_KA, m.ka), "ka");
        }
  } else if (scene.rfind("box", 0) != 0) {
    std::fprintf(stderr, "lbib_bench_ab: unknown scene %s\n", scene.c_str());
    std::exit(1);
  }
  ok(a, a.step(s, 4), "warm-up steps");
  return s;
}

constexpr int kParts = 7;
const char* const kNames[kParts] = {"step", "fluid", "forces", "spread", "interp", "wait", "IBM"};

// Median ms per step of each part for the libraries api[0], api[1]; `first` is
// created first.
void measure(const Api* api, int first, const std::string* scene, int threads, int pairs,
             double med[2][kParts]) {
  lbib_sim* s[2] = {nullptr, nullptr};
  s[first] = build(api[first], scene[first], threads);
  s[1 - first] = build(api[1 - first], scene[1 - first], threads);
  const int keys[5] = {LBIB_REPORT_TIME_FLUID, LBIB_REPORT_TIME_FORCES, LBIB_REPORT_TIME_SPREAD, LBIB_REPORT_TIME_INTERP,
                       LBIB_REPORT_TIME_WAIT};
  std::vector<double> t[2][kParts];
  for (int p = 0; p < 2 * pairs; ++p) {
    const int v = (p & 1) ^ ((p >> 1) & 1);  // A B B A A B B A ...
    double before[5], after[5];
    for (int k = 0; k < 5; ++k) ok(api[v], api[v].get_real(s[v], keys[k], &before[k]), "time report");
    const double t0 = lbib::bench::now();
    ok(api[v], api[v].step(s[v], 2), "step");
    const double wall = lbib::bench::now() - t0;
    for (int k = 0; k < 5; ++k) ok(api[v], api[v].get_real(s[v], keys[k], &after[k]), "time report");
    double part[kParts];
    part[0] = wall;
    for (int k = 0; k < 5; ++k) part[k + 1] = after[k] - before[k];
    part[6] = part[2] + part[3] + part[4];
    for (int k = 0; k < kParts; ++k) t[v][k].push_back(part[k] / 2 * 1e3);
  }
  for (int v = 0; v < 2; ++v) {
    for (int k = 0; k < kParts; ++k) med[v][k] = lbib::bench::median(t[v][k]);
    api[v].destroy(s[v]);
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr,
                 "usage: lbib_bench_ab LIB_A LIB_B [scene=susp, or SCENE_A:SCENE_B] [threads=2] "
                 "[pairs=40]\n");
    return 2;
  }
  const std::string arg = argc > 3 ? argv[3] : "susp";
  const size_t colon = arg.find(':');
  const std::string scene[2] = {arg.substr(0, colon),
                                colon == std::string::npos ? arg : arg.substr(colon + 1)};
  if ((scene[0] == "susp") != (scene[1] == "susp")) {
    std::fprintf(stderr, "lbib_bench_ab: susp compares only with susp\n");
    return 2;
  }
  const int threads = argc > 4 ? std::atoi(argv[4]) : 2, pairs = argc > 5 ? std::atoi(argv[5]) : 40;
  if (threads < 1 || pairs < 1) {
    std::fprintf(stderr, "lbib_bench_ab: threads and pairs must be >= 1\n");
    return 2;
  }
  const Api api[2] = {load(argv[1]), load(argv[2])};
  std::printf(
      "lbib_bench_ab: A = %s\n               B = %s\nscene %s, %d threads, %d pairs of 2 steps "
      "each per run\n",
      argv[1], argv[2], arg.c_str(), threads, pairs);
  double med[2][2][kParts];  // [run: A first, B first][library][part]
  measure(api, 0, scene, threads, pairs, med[0]);
  measure(api, 1, scene, threads, pairs, med[1]);
  std::printf("\nmedian ms per step        A first               B first        B/A (geometric mean)\n");
  std::printf("part            A        B      B/A       A        B      B/A\n");
  const int parts = scene[0] == "susp" ? kParts : 2;
  for (int k = 0; k < parts; ++k) {
    // (A part that took no time, as the wait on 1 thread, has no ratio: nan.)
    const double nan = std::nan("");
    const double r0 = med[0][0][k] > 0 ? med[0][1][k] / med[0][0][k] : nan;
    const double r1 = med[1][0][k] > 0 ? med[1][1][k] / med[1][0][k] : nan;
    std::printf("%-8s %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f    %6.3f\n", kNames[k], med[0][0][k], med[0][1][k], r0,
                med[1][0][k], med[1][1][k], r1, std::sqrt(r0 * r1));
  }
  if (scene[0] != scene[1]) {
    // Fluid cells of each scene (the sphere's solid cells take no step).
    double fluid[2];
    for (int v = 0; v < 2; ++v) {
      fluid[v] = 128.0 * 128.0 * 128.0;
      for (const uint8_t m : solid_mask(scene[v], 128)) fluid[v] -= m;
    }
    const double r0 = med[0][1][1] / med[0][0][1], r1 = med[1][1][1] / med[1][0][1];
    std::printf("\nfluid time per fluid cell, B/A: %.3f (A first %.3f, B first %.3f)\n",
                std::sqrt(r0 * r1) * fluid[0] / fluid[1], r0 * fluid[0] / fluid[1],
                r1 * fluid[0] / fluid[1]);
  }
  return 0;
}
