// A dense red blood cell suspension: what the IBM and the membrane cost next to the
// fluid, measured through the C ABI in one run, against the machine's copy
// bandwidth measured in the same run.
//
// Scene (issue 7): a periodic N³ box (N = 64) filled with Evans–Fung RBCs of radius R
// (8) and 642 vertices, n×n per layer (n = N/2R, rims touching) in layers along z,
// as many layers as give about 30 % volume fraction; alternate layers shifted by
// half a cell. Skalak strain (κS, κα), bending, volume and area, all every step; a
// uniform body force drives the box. TRT, double, τ = 1.
//
// Every figure comes from the library's own clocks (LBIB_REPORT_TIME_*), as the
// difference over `steps` steps after a warm-up, best of `reps` repetitions (the
// parts of one repetition, so that they add up):
//   fluid   collision + streaming + boundaries (reads the force field too)
//   forces  membrane forces and the per-node checks
//   spread  eq. 6.5 and the reset of the cells spread into the step before
//   interp  u on the supports, eq. 6.6, node update
//   wait    the threads waiting for each other halfway through the fluid step (not
//           in fluid, so that fluid is the fluid's own work)
//   IBM share = (forces + spread + interp) / fluid   (issue 7's target: <= 100 %)
// With meshes, spreading and most of the interpolation run inside the fluid step
// (lib/sim/coupling.cpp); the library's clocks move the threads' time there to
// spread and interp, so that fluid is the fluid's own part.
// Then the membrane terms alone (forces part with only that term on, minus the same
// with no model), the reference data shared or one copy per cell, the split of the
// planes between the threads (even or balanced, with the cells filling the box or
// only its lower half), the cost growth with the number of cells and of nodes per
// cell (fitted exponent of the IBM + membrane time), and the guards' cost.
//
//   lbib_bench_suspension [threads=0] [N=64] [R=8] [steps=20] [reps=5]
// threads = 0: the OpenMP default (all cores).
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench_capi.hpp"
#include "bench_common.hpp"
#include "lbib/lbib.h"

namespace {

using namespace lbib::bench;

struct Config {
  int64_t N = 64;
  double R = 8.0;
  int threads = 0;
  int stencil = LBIB_STENCIL_PHI2;
  int subdivisions = 3;
  int layers = -1;  // -1: ~30 % volume fraction
  Moduli moduli = kFull;
  int64_t guard_interval = 100;
  int64_t membrane_interval = 1;  // LBIB_OPT_MEMBRANE_INTERVAL (an option; the target is at 1)
  // Each cell's reference set to its own positions: one copy of the reference data
  // per cell (as for cells of different shapes) instead of one shared by all.
  bool own_reference = false;
  int64_t slab_balance = 1;  // LBIB_OPT_SLAB_BALANCE: planes per thread by measured time (1) or even (0)
  bool lower_half = false;   // only the layers of cells in the lower half of the box (z < N/2)
};

struct Parts {
  double step = 0, forces = 0, spread = 0, fluid = 0, interp = 0, guards = 0, wait = 0;  // seconds per step
  int64_t cells = 0, nodes = 0, lattice = 0;
  double fraction = 0;
  double copies = 0;  // copies of the reference data (Σ 1/LBIB_MESH_REFERENCE_SHARERS)
  // the process's huge pages before the scene was built and while it stepped (the
  // bandwidth test's 512 MB of copy buffers and what the allocator kept of earlier
  // scenes come before; a scene's lattice buffers, ~90 MB at 64³, should all add)
  HugePages before, stepping;
  double ibm() const { return forces + spread + interp; }
};

double report(lbib_sim* s, int key) {
  double v = 0;
  check(lbib_sim_get_real(s, key, &v), "get_real");
  return v;
}

Parts read_times(lbib_sim* s) {
  Parts p;
  p.step = report(s, LBIB_REPORT_TIME_STEP);
  p.forces = report(s, LBIB_REPORT_TIME_FORCES);
  p.spread = report(s, LBIB_REPORT_TIME_SPREAD);
  p.fluid = report(s, LBIB_REPORT_TIME_FLUID);
  p.interp = report(s, LBIB_REPORT_TIME_INTERP);
  p.guards = report(s, LBIB_REPORT_TIME_GUARDS);
  p.wait = report(s, LBIB_REPORT_TIME_WAIT);
  return p;
}

// Per-step difference b − a.
Parts per_step(const Parts& a, const Parts& b, int steps) {
  Parts d;
  d.step = (b.step - a.step) / steps;
  d.forces = (b.forces - a.forces) / steps;
  d.spread = (b.spread - a.spread) / steps;
  d.fluid = (b.fluid - a.fluid) / steps;
  d.interp = (b.interp - a.interp) / steps;
  d.guards = (b.guards - a.guards) / steps;
  d.wait = (b.wait - a.wait) / steps;
  return d;
}

int auto_layers(const Config& c, double cell_volume, int n_side) {
  const double want = 0.30 * double(c.N * c.N * c.N) / (double(n_side * n_side) * cell_volume);
  return std::max(1, int(std::lround(want)));
}

// Builds the scene; returns the simulation.
lbib_sim* build(const Config& c, Parts& info) {
  lbib_sim* s = nullptr;
  check(lbib_sim_create(&s, c.N, c.N, c.N), "create");
  check(lbib_sim_set_int(s, LBIB_OPT_NUM_THREADS, c.threads), "threads");
  check(lbib_sim_set_int(s, LBIB_OPT_STENCIL, c.stencil), "stencil");
  check(lbib_sim_set_int(s, LBIB_OPT_GUARD_INTERVAL, c.guard_interval), "guard interval");
  check(lbib_sim_set_int(s, LBIB_OPT_MEMBRANE_INTERVAL, c.membrane_interval), "membrane interval");
  check(lbib_sim_set_int(s, LBIB_OPT_SLAB_BALANCE, c.slab_balance), "slab balance");
  const double body[3] = {1e-6, 0, 0};
  check(lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, body), "body force");
  const int n_side = std::max(1, int(double(c.N) / (2.0 * c.R)));
  const double dx = double(c.N) / n_side;
  info.lattice = c.N * c.N * c.N;
  if (c.layers == 0) return s;
  // Volume of one cell, from a probe mesh.
  int32_t probe = 0;
  const double mid[3] = {0.5 * double(c.N), 0.5 * double(c.N), 0.5 * double(c.N)};
  check(lbib_mesh_add_rbc(s, mid, c.R, c.subdivisions, &probe), "add_rbc");
  double vol = 0;
  check(lbib_mesh_get_real(s, probe, LBIB_MESH_VOLUME, &vol), "volume");
  check(lbib_mesh_remove(s, probe), "remove");
  const int layers = c.layers > 0 ? c.layers : auto_layers(c, vol, n_side);
  const double dz = double(c.N) / layers;
  std::vector<int32_t> ids;
  // (lower_half: only the layers whose slot lies below z = N/2)
  const int last_layer = c.lower_half ? std::min(layers, int(0.5 * double(c.N) / dz + 1e-9)) : layers;
  for (int l = 0; l < last_layer; ++l)
    for (int j = 0; j < n_side; ++j)
      for (int i = 0; i < n_side; ++i) {
        const double shift = (l % 2) * 0.5 * dx;  // staggered layers
        const double ctr[3] = {dx * (i + 0.5) + shift + 0.13 * ((i + j) % 3),
                               dx * (j + 0.5) + shift - 0.11 * ((i + l) % 2), dz * (l + 0.5) + 0.07 * ((j + l) % 3)};
        int32_t id = 0;
        check(lbib_mesh_add_rbc(s, ctr, c.R, c.subdivisions, &id), "add_rbc");
        int64_t nv = 0;
        check(lbib_mesh_get_size(s, id, &nv, nullptr), "size");
        if (c.own_reference) {
          std::vector<double> x(size_t(3 * nv));
          check(lbib_mesh_copy_positions(s, id, x.data(), 3 * nv), "positions");
          check(lbib_mesh_set_reference(s, id, x.data(), 3 * nv), "reference");
        }
        set_moduli(s, id, c.moduli);
        ids.push_back(id);
        info.nodes += nv;
        ++info.cells;
      }
  info.fraction = double(info.cells) * vol / double(info.lattice);
  for (int32_t id : ids) {
    double sharers = 0;
    check(lbib_mesh_get_real(s, id, LBIB_MESH_REFERENCE_SHARERS, &sharers), "sharers");
    info.copies += 1.0 / sharers;
  }
  return s;
}

// Best repetition (by whole-step time) of `steps` steps after a warm-up of 3.
Parts measure(const Config& c, int steps, int reps) {
  const HugePages before = huge_pages();
  Parts info;
  lbib_sim* s = build(c, info);
  check(lbib_sim_step(s, 3), "warm-up");
  Parts best;
  best.step = 1e30;
  for (int r = 0; r < reps; ++r) {
    const Parts a = read_times(s);
    check(lbib_sim_step(s, steps), "step");
    const Parts d = per_step(a, read_times(s), steps);
    if (d.step < best.step) best = d;
  }
  best.before = before;
  best.stepping = huge_pages();
  lbib_sim_destroy(s);
  best.cells = info.cells;
  best.nodes = info.nodes;
  best.lattice = info.lattice;
  best.fraction = info.fraction;
  best.copies = info.copies;
  return best;
}

// Least-squares slope of log t against log n.
double exponent(const std::vector<double>& n, const std::vector<double>& t) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double k = double(n.size());
  for (size_t i = 0; i < n.size(); ++i) {
    const double x = std::log(n[i]), y = std::log(t[i]);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  return (k * sxy - sx * sy) / (k * sxx - sx * sx);
}

const char* stencil_name(int s) {
  switch (s) {
    case LBIB_STENCIL_PHI2: return "phi2";
    case LBIB_STENCIL_PHI3: return "phi3";
    case LBIB_STENCIL_PHI4: return "phi4";
    default: return "phi4c";
  }
}

}  // namespace

int main(int argc, char** argv) {
  lbib::bench::numeric_args(argc, argv,
                            "lbib_bench_suspension [threads=0 (OpenMP's), 0..1024] [N=64, 16..1024] "
                            "[R=8, 2..64] [steps=20, 1..1e6] [reps=5, 1..1000]",
                            {{0, 1024}, {16, 1024}, {2, 64}, {1, 1e6}, {1, 1000}});
  Config base;
  base.threads = argc > 1 ? std::atoi(argv[1]) : 0;
  base.N = argc > 2 ? std::atoll(argv[2]) : 64;
  base.R = argc > 3 ? std::atof(argv[3]) : 8.0;
  const int steps = argc > 4 ? std::atoi(argv[4]) : 20;
  const int reps = argc > 5 ? std::atoi(argv[5]) : 5;
  const int threads = base.threads > 0 ? base.threads : omp_get_max_threads();
  std::printf("lbib %s suspension benchmark: periodic %lld^3, RBC radius %.1f, threads %d, load %.2f\n",
              lbib_version_string(), (long long)base.N, base.R, threads, load_average());
  std::printf("TRT, double, tau = 1; Skalak kS = %.0e, kalpha = %.0e, kB = %.0e, kV = %.0e, kA = %.0e, every step\n",
              kFull.ks, kFull.kalpha, kFull.kb, kFull.kv, kFull.ka);
  std::printf("best of %d repetitions of %d steps, times from LBIB_REPORT_TIME_*\n\n", reps, steps);

  // Fluid alone (no meshes: no force field), and the copy bandwidth of this run.
  Config fluid_only = base;
  fluid_only.layers = 0;
  // The copy bandwidth is measured before and after every row and the best kept:
  // one measurement taken while another process had a core reads low, and the
  // roofline column would then read above 100 %.
  double bw = copy_bandwidth(threads);
  const Parts pf = measure(fluid_only, steps, reps);
  bw = std::max(bw, copy_bandwidth(threads));
  const double lup = 2.0 * 19.0 * sizeof(double);
  // The step with meshes also reads the force field: 3 doubles per cell more.
  const double lup_field = lup + 3.0 * sizeof(double);
  std::vector<Parts> rows;
  for (int st : {LBIB_STENCIL_PHI2, LBIB_STENCIL_PHI3, LBIB_STENCIL_PHI4, LBIB_STENCIL_PHI4C}) {
    Config c = base;
    c.stencil = st;
    rows.push_back(measure(c, steps, reps));
    bw = std::max(bw, copy_bandwidth(threads));
  }

  std::printf("%-26s %7s %9s %10s %10s %9s %10s\n", "case", "threads", "MLUPS", "bytes/LUP", "copy GB/s",
              "roofline", "IBM share");
  std::printf("%-26s %7d %9.1f %10.0f %10.2f %8.0f%% %10s\n", "periodic box, no meshes", threads,
              double(pf.lattice) / pf.step / 1e6, lup, bw / 1e9, 100.0 * (double(pf.lattice) / pf.fluid) / (bw / lup),
              "-");
  {
    int k = 0;
    for (int st : {LBIB_STENCIL_PHI2, LBIB_STENCIL_PHI3, LBIB_STENCIL_PHI4, LBIB_STENCIL_PHI4C}) {
      const Parts& p = rows[size_t(k++)];
      const std::string name = std::string("suspension ") + stencil_name(st);
      std::printf("%-26s %7d %9.1f %10.0f %10.2f %8.0f%% %9.0f%%\n", name.c_str(), threads,
                  double(p.lattice) / p.step / 1e6, lup_field, bw / 1e9,
                  100.0 * (double(p.lattice) / p.fluid) / (bw / lup_field), 100.0 * p.ibm() / p.fluid);
    }
  }
  const Parts& p2 = rows[0];
  std::printf("\nsuspension: %lld cells, %lld nodes (%.3f per lattice cell), volume fraction %.1f %%; %.0f "
              "shared cop%s of the reference data\n",
              (long long)p2.cells, (long long)p2.nodes, double(p2.nodes) / double(p2.lattice), 100.0 * p2.fraction,
              p2.copies, std::lround(p2.copies) == 1 ? "y" : "ies");
  std::printf("roofline: fluid part against copy bandwidth / bytes per update; IBM share = (forces + spread + "
              "interp) / fluid\n\n");

  std::printf("parts of the step (ms) and per-node costs (ns per node per step, wall time on %d threads)\n", threads);
  std::printf("  %-7s %8s %8s %8s %8s %8s %8s %8s | %10s %10s %10s | %s\n", "stencil", "step", "fluid", "forces",
              "spread", "interp", "guards", "wait", "forces/nd", "spread/nd", "interp/nd",
              "huge pages MB: before -> stepping of anonymous");
  int k = 0;
  for (int st : {LBIB_STENCIL_PHI2, LBIB_STENCIL_PHI3, LBIB_STENCIL_PHI4, LBIB_STENCIL_PHI4C}) {
    const Parts& p = rows[size_t(k++)];
    const double nd = double(p.nodes);
    std::printf("  %-7s %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f | %10.1f %10.1f %10.1f | %.0f -> %.0f of %.0f\n",
                stencil_name(st), 1e3 * p.step, 1e3 * p.fluid, 1e3 * p.forces, 1e3 * p.spread, 1e3 * p.interp,
                1e3 * p.guards, 1e3 * p.wait, 1e9 * p.forces / nd, 1e9 * p.spread / nd, 1e9 * p.interp / nd,
                p.before.huge_mb, p.stepping.huge_mb, p.stepping.anon_mb);
  }

  // Membrane terms: the forces part with one term on, minus the same with none.
  std::printf("\nmembrane terms in the step (phi2): forces part with only that term on, minus no model\n");
  std::printf("  %-22s %10s %12s\n", "term", "ms/step", "ns/node");
  const struct {
    const char* name;
    Moduli m;
  } terms[] = {{"none (node checks)", {LBIB_MODEL_NONE, 0, 0, 0, 0, 0}},
               {"strain (Skalak)", {LBIB_MODEL_SKALAK, kFull.ks, kFull.kalpha, 0, 0, 0}},
               {"bending", {LBIB_MODEL_SKALAK, 0, 0, kFull.kb, 0, 0}},
               {"global (volume+area)", {LBIB_MODEL_SKALAK, 0, 0, 0, kFull.kv, kFull.ka}},
               {"all", kFull}};
  double none = 0;
  for (const auto& t : terms) {
    Config c = base;
    c.moduli = t.m;
    const Parts p = measure(c, steps, reps);
    const double v = t.m.model == LBIB_MODEL_NONE ? p.forces : p.forces - none;
    if (t.m.model == LBIB_MODEL_NONE) none = p.forces;
    std::printf("  %-22s %10.3f %12.1f\n", t.name, 1e3 * v, 1e9 * v / double(p.nodes));
  }

  // Reference data: one copy shared by the cells of one shape (the generators'
  // default) or one per cell. The forces read it every step; shared, it stays in
  // the caches, one per cell, it comes from memory.
  std::printf("\nreference data of the membranes (phi2): one copy for all cells or one per cell\n");
  std::printf("  %-22s %8s %10s %12s %8s\n", "", "copies", "forces ms", "ns/node", "step ms");
  for (const bool own : {false, true}) {
    Config c = base;
    c.own_reference = own;
    const Parts p = measure(c, steps, reps);
    std::printf("  %-22s %8.0f %10.3f %12.1f %8.3f\n", own ? "one per cell" : "shared", p.copies,
                1e3 * p.forces, 1e9 * p.forces / double(p.nodes), 1e3 * p.step);
  }

  // The split of the planes between the threads of a step with meshes (each thread
  // one slab; a barrier halfway): even, or following the threads' measured times
  // (the default). The same bits either way. In the scene the cells fill
  // the box and the split matters only where a core is busier; with the cells in
  // the lower half only, the even split leaves the IBM work to one thread.
  if (threads >= 2) {
    std::printf("\nsplit of the planes between the threads (phi2, option LBIB_OPT_SLAB_BALANCE)\n");
    std::printf("  %-34s %8s %8s %8s %8s %10s\n", "scene, split", "cells", "step ms", "fluid", "wait", "IBM share");
    for (const bool half : {false, true})
      for (const int64_t bal : {0, 1}) {
        Config c = base;
        c.lower_half = half;
        c.slab_balance = bal;
        const Parts p = measure(c, steps, reps);
        const std::string name = std::string(half ? "cells in the lower half" : "the scene above") +
                                 (bal ? ", balanced" : ", even");
        std::printf("  %-34s %8lld %8.3f %8.3f %8.3f %9.0f%%\n", name.c_str(), (long long)p.cells, 1e3 * p.step,
                    1e3 * p.fluid, 1e3 * p.wait, 100.0 * p.ibm() / p.fluid);
      }
  }

  // Cost growth of the IBM + membrane time.
  std::printf("\ncost growth of forces + spread + interp (phi2)\n");
  {
    std::vector<double> n, t, tf, ts, ti;
    // Each part's own exponent too: the membrane forces, spreading and the gather
    // grow with the nodes, but interpolation also computes u on the row blocks the
    // meshes cover, a cost of the volume they occupy (the same for finer meshes of
    // the same cells).
    // (first: the table's first column; size: the fit's abscissa)
    auto row = [&](long long first, double size, const Parts& p) {
      n.push_back(size);
      t.push_back(p.ibm());
      tf.push_back(p.forces);
      ts.push_back(p.spread);
      ti.push_back(p.interp);
      std::printf("  %-10lld %8lld %10.3f %12.1f %8.3f %8.3f %8.3f\n", first, (long long)p.nodes, 1e3 * p.ibm(),
                  1e9 * p.ibm() / double(p.nodes), 1e3 * p.forces, 1e3 * p.spread, 1e3 * p.interp);
    };
    auto fits = [&](const char* what) {
      std::printf("  fitted exponent in the number of %s: %.2f (expected 1.0 +- 0.1); by part: forces %.2f, spread %.2f, "
                  "interp %.2f\n",
                  what, exponent(n, t), exponent(n, tf), exponent(n, ts), exponent(n, ti));
      n.clear();
      t.clear();
      tf.clear();
      ts.clear();
      ti.clear();
    };
    const int full_layers = std::max(1, int(p2.cells / std::max<int64_t>(1, int64_t(std::lround(
                                                                                   std::pow(double(base.N) /
                                                                                                (2.0 * base.R),
                                                                                            2.0))))));
    std::printf("  %-10s %8s %10s %12s %8s %8s %8s   (parts in ms)\n", "cells", "nodes", "ms/step",
                "ns/node", "forces", "spread", "interp");
    for (int layers : {std::max(1, full_layers / 4), std::max(1, full_layers / 2), full_layers}) {
      Config c = base;
      c.layers = layers;
      const Parts p = measure(c, steps, reps);
      row((long long)p.cells, double(p.cells), p);
    }
    fits("cells");
    std::printf("  %-10s %8s %10s %12s %8s %8s %8s   (parts in ms; same cells, finer meshes)\n",
                "vertices", "nodes", "ms/step", "ns/node", "forces", "spread", "interp");
    for (int sub : {2, 3, 4}) {
      Config c = base;
      c.subdivisions = sub;
      c.layers = std::max(1, full_layers / 2);
      const Parts p = measure(c, steps, reps);
      row((long long)(p.nodes / std::max<int64_t>(1, p.cells)), double(p.nodes), p);
    }
    fits("nodes");
  }

  // The documented option of multi-rate membranes (model forces every N steps,
  // held in between; error first order in N - 1, lower stability limit): not
  // part of the target, which holds at N = 1.
  std::printf("\nmulti-rate membranes (option LBIB_OPT_MEMBRANE_INTERVAL; the figures above are at 1)\n");
  std::printf("  %-10s %8s %8s %8s %8s %10s | %s\n", "interval", "step", "fluid", "forces", "IBM", "IBM share",
              "huge pages MB: before -> stepping of anonymous");
  for (int64_t every : {1, 2, 4}) {
    Config c = base;
    c.membrane_interval = every;
    const Parts p = every == 1 ? p2 : measure(c, 4 * ((steps + 3) / 4), reps);
    std::printf("  %-10lld %8.3f %8.3f %8.3f %8.3f %9.0f%% | %.0f -> %.0f of %.0f\n", (long long)every,
                1e3 * p.step, 1e3 * p.fluid, 1e3 * p.forces, 1e3 * p.ibm(), 100.0 * p.ibm() / p.fluid,
                p.before.huge_mb, p.stepping.huge_mb, p.stepping.anon_mb);
  }

  // Guards: the full check every K steps; its cost per check from the guard clock.
  std::printf("\nstability guards: full check (density bounds, Mach, triangles) + rollback copy\n");
  for (const bool with_meshes : {false, true}) {
    Config c = with_meshes ? base : fluid_only;
    c.guard_interval = 10;
    const Parts p = measure(c, 10 * ((steps + 9) / 10), reps);
    const double per_check = 10.0 * p.guards;
    const double step_wo = p.step - p.guards;
    std::printf("  %-22s one check %.3f ms = %.2f steps; at the default interval 100: %.2f %% of a step\n",
                with_meshes ? "suspension phi2" : "periodic box", 1e3 * per_check, per_check / step_wo,
                100.0 * per_check / 100.0 / step_wo);
  }
  return 0;
}
