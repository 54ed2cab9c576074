// The coupling of many meshes in one step (lib/sim/coupling.cpp), through the C ABI:
// the parallel spreading by plane ranges and the incremental reset of the force
// field must give the same state as one thread and a full rebuild, bit for bit,
// and the force field must hold exactly what went in (no stale spreading left).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "capi/handle.hpp"
#include "sim_fixture.hpp"

namespace {

using lbib_test::Sim;

struct State {
  std::vector<double> force, velocity, x;
};

// Eight RBCs in a 24 x 24 x 32 box, two of them across the periodic z faces and
// the rest at every height (so that meshes straddle the plane ranges of 2 and 3
// threads), Skalak membranes driven by a body force and a host force on one mesh.
// scene 0: periodic; 1: walls in z; 2: walls in z, a solid plane at x = 2 (the
// supports of the nodes near it are cut and renormalised) and the model forces held
// for 3 steps (LBIB_OPT_MEMBRANE_INTERVAL).
void build(Sim& s, int scene) {
  const bool z_walls = scene >= 1;
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_STENCIL, LBIB_STENCIL_PHI3));
  const double body[3] = {2e-5, -1e-5, 0.5e-5};
  LBIB_ASSERT_OK(lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, body));
  if (z_walls) {
    const double lid[3] = {0.02, 0.0, 0.0};
    LBIB_ASSERT_OK(lbib_sim_set_boundary(s, LBIB_FACE_ZMIN, LBIB_BC_WALL, nullptr));
    LBIB_ASSERT_OK(lbib_sim_set_boundary(s, LBIB_FACE_ZMAX, LBIB_BC_MOVING_WALL, lid));
  }
  const double centres[8][3] = {{6.2, 6.1, z_walls ? 4.0 : 0.3}, {17.9, 6.4, z_walls ? 27.5 : 31.6},
                                {6.3, 17.7, 8.2},                 {18.1, 18.2, 12.4},
                                {11.8, 12.2, 15.9},               {5.9, 12.1, 20.3},
                                {18.3, 11.7, 24.1},               {12.1, 5.8, 26.6}};
  for (int k = 0; k < 8; ++k) {
    int32_t id = 0;
    LBIB_ASSERT_OK(lbib_mesh_add_rbc(s, centres[k], 4.5, 2, &id));
    LBIB_ASSERT_OK(lbib_mesh_set_int(s, id, LBIB_MESH_MODEL, LBIB_MODEL_SKALAK));
    LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_KS, 2e-3));
    LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_KB, 2e-4));
    LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_KV, 0.5));
    if (k == 3) {
      int64_t nv = 0;
      LBIB_ASSERT_OK(lbib_mesh_get_size(s, id, &nv, nullptr));
      std::vector<double> f(static_cast<size_t>(3 * nv));
      for (size_t i = 0; i < f.size(); ++i) f[i] = 1e-5 * std::sin(0.7 * double(i));
      LBIB_ASSERT_OK(lbib_mesh_set_forces(s, id, f.data(), 3 * nv));
    }
  }
  if (scene == 2) {
    std::vector<uint8_t> solid(24 * 24 * 32, 0);
    for (size_t c = 2; c < solid.size(); c += 24) solid[c] = 1;  // x = 2 on every row
    LBIB_ASSERT_OK(lbib_sim_set_solid(s, solid.data(), int64_t(solid.size())));
    LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_MEMBRANE_INTERVAL, 3));
  }
}

// The force and velocity fields and every mesh's positions (in id order).
State collect(const Sim& s) {
  State st;
  st.force = s.field(LBIB_FIELD_FORCE);
  st.velocity = s.field(LBIB_FIELD_VELOCITY);
  int64_t count = 0;
  EXPECT_EQ(lbib_mesh_count(s, &count), LBIB_OK);
  std::vector<int32_t> ids(static_cast<size_t>(count));
  EXPECT_EQ(lbib_mesh_get_ids(s, ids.data(), count), LBIB_OK);
  for (int32_t id : ids) {
    int64_t nv = 0;
    EXPECT_EQ(lbib_mesh_get_size(s, id, &nv, nullptr), LBIB_OK);
    std::vector<double> x(static_cast<size_t>(3 * nv));
    EXPECT_EQ(lbib_mesh_copy_positions(s, id, x.data(), 3 * nv), LBIB_OK);
    st.x.insert(st.x.end(), x.begin(), x.end());
  }
  return st;
}

State run(int threads, int scene, bool rebuild_every_step, int steps) {
  Sim s(24, 24, 32);
  build(s, scene);
  if (::testing::Test::HasFatalFailure()) return State{};
  EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_NUM_THREADS, threads), LBIB_OK);
  const double body[3] = {2e-5, -1e-5, 0.5e-5};
  for (int k = 0; k < steps; ++k) {
    // Setting the body force (to the same value) makes the next step rebuild the
    // whole force field instead of resetting the rows spread into.
    if (rebuild_every_step) {
      EXPECT_EQ(lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, body), LBIB_OK);
    }
    EXPECT_EQ(lbib_sim_step(s, 1), LBIB_OK) << lbib_last_error();
  }
  double balance = 1.0;
  EXPECT_EQ(lbib_sim_get_real(s, LBIB_REPORT_FORCE_BALANCE, &balance), LBIB_OK);
  // Round-off of sums over the box (~1e-16 per term): a stale or missing spread
  // term would show at the size of a node force over the total, ~1e-3.
  EXPECT_LT(balance, 1e-12) << threads << " threads";
  int64_t count = 0;
  EXPECT_EQ(lbib_mesh_count(s, &count), LBIB_OK);
  EXPECT_EQ(count, 8);
  return collect(s);
}

TEST(SuspensionCoupling, ThreadCountGivesBitIdenticalState) {
  for (int walls : {0, 1, 2}) {
    const State one = run(1, walls, false, 25);
    for (int threads : {2, 3}) {
      const State many = run(threads, walls, false, 25);
      EXPECT_EQ(one.force, many.force) << threads << " threads, walls " << walls;
      EXPECT_EQ(one.velocity, many.velocity) << threads << " threads, walls " << walls;
      EXPECT_EQ(one.x, many.x) << threads << " threads, walls " << walls;
    }
  }
}

// Any split of the planes between the threads gives the same bits (what lets the
// split follow the threads' times, lib/sim/slab_balance.hpp): fixed uneven splits,
// slabs of one plane included, changed at every step, against one thread; then the
// balanced default keeps a valid split, and LBIB_OPT_SLAB_BALANCE = 0 the even one.
State run_split(int threads, int scene, const std::vector<std::vector<int64_t>>& splits, int steps) {
  Sim s(24, 24, 32);
  build(s, scene);
  if (::testing::Test::HasFatalFailure()) return State{};
  EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_NUM_THREADS, threads), LBIB_OK);
  lbib::sim::Simulation& sim = s.get()->sim;
  for (int k = 0; k < steps; ++k) {
    const std::vector<int64_t>& cuts = splits[size_t(k) % splits.size()];
    sim.fix_slabs(cuts);
    EXPECT_EQ(lbib_sim_step(s, 1), LBIB_OK) << lbib_last_error();
    EXPECT_EQ(sim.slab_cuts(), cuts) << "step " << k;
  }
  // Every step ran on the split asked for, each plane timed (the coupling forwarded
  // the hook's slab() and timed() to the balance).
  EXPECT_EQ(sim.slab_steps(), steps);
  return collect(s);
}

TEST(SuspensionCoupling, AnySplitOfThePlanesGivesTheSameBits) {
  const std::vector<std::vector<int64_t>> two = {{0, 1, 32}, {0, 31, 32}, {0, 7, 32}, {0, 20, 32}, {0, 16, 32}};
  const std::vector<std::vector<int64_t>> three = {{0, 1, 2, 32}, {0, 30, 31, 32}, {0, 5, 27, 32}, {0, 16, 17, 32}};
  for (int scene : {0, 1, 2}) {
    const State one = run(1, scene, false, 20);
    const State a = run_split(2, scene, two, 20), b = run_split(3, scene, three, 20);
    EXPECT_EQ(one.force, a.force) << "scene " << scene;
    EXPECT_EQ(one.velocity, a.velocity) << "scene " << scene;
    EXPECT_EQ(one.x, a.x) << "scene " << scene;
    EXPECT_EQ(one.force, b.force) << "scene " << scene;
    EXPECT_EQ(one.velocity, b.velocity) << "scene " << scene;
    EXPECT_EQ(one.x, b.x) << "scene " << scene;
  }
}

TEST(SuspensionCoupling, SlabBalanceOption) {
  Sim s(24, 24, 32);
  build(s, 0);
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_NUM_THREADS, 2));
  int64_t on = -1;
  LBIB_ASSERT_OK(lbib_sim_get_int(s, LBIB_OPT_SLAB_BALANCE, &on));
  EXPECT_EQ(on, 1);  // the default
  for (int64_t bad : {-1, 2, 7}) {
    EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_SLAB_BALANCE, bad), LBIB_EINVAL);
    EXPECT_NE(std::string(lbib_last_error()).find("LBIB_OPT_SLAB_BALANCE"), std::string::npos);
    LBIB_ASSERT_OK(lbib_sim_get_int(s, LBIB_OPT_SLAB_BALANCE, &on));
    EXPECT_EQ(on, 1) << "a refused value changed the option";
  }
  const lbib::sim::Simulation& sim = s.get()->sim;
  LBIB_ASSERT_OK(lbib_sim_step(s, 20));
  EXPECT_EQ(sim.slab_steps(), 20);  // each step on the balanced split, every plane timed
  const std::vector<int64_t> c = sim.slab_cuts();
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[0], 0);
  EXPECT_EQ(c[2], 32);
  EXPECT_GE(c[1], 2);  // each slab keeps its minimum
  EXPECT_LE(c[1], 30);
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_SLAB_BALANCE, 0));
  LBIB_ASSERT_OK(lbib_sim_get_int(s, LBIB_OPT_SLAB_BALANCE, &on));
  EXPECT_EQ(on, 0);
  LBIB_ASSERT_OK(lbib_sim_step(s, 5));
  EXPECT_EQ(sim.slab_cuts(), (std::vector<int64_t>{0, 16, 32}));
}

TEST(SuspensionCoupling, IncrementalResetEqualsFullRebuild) {
  for (int walls : {0, 1, 2}) {
    const State inc = run(2, walls, false, 25);
    const State full = run(2, walls, true, 25);
    EXPECT_EQ(inc.force, full.force) << "walls " << walls;
    EXPECT_EQ(inc.x, full.x) << "walls " << walls;
  }
}

// The step's clocks: every part non-negative, the parts within the whole, growing.
TEST(SuspensionCoupling, StepClocksAddUp) {
  Sim s(24, 24, 32);
  build(s, false);
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_GUARD_INTERVAL, 5));
  double before = 0;
  LBIB_ASSERT_OK(lbib_sim_get_real(s, LBIB_REPORT_TIME_STEP, &before));
  EXPECT_EQ(before, 0.0);
  LBIB_ASSERT_OK(lbib_sim_step(s, 10));
  double t[7];
  for (int k = 0; k < 7; ++k) LBIB_ASSERT_OK(lbib_sim_get_real(s, LBIB_REPORT_TIME_STEP + k, &t[k]));
  EXPECT_EQ(LBIB_REPORT_TIME_WAIT, LBIB_REPORT_TIME_STEP + 6);
  double parts = 0;
  for (int k = 1; k < 7; ++k) {
    if (k < 6) {
      EXPECT_GT(t[k], 0.0) << "part " << k;
    } else {
      EXPECT_GE(t[k], 0.0) << "part " << k;  // (the wait is 0 on one thread)
    }
    parts += t[k];
  }
  EXPECT_LE(parts, t[0]);
  EXPECT_GT(parts, 0.5 * t[0]);  // the parts are the step; what is left is loop overhead
  LBIB_ASSERT_OK(lbib_sim_step(s, 1));
  double after = 0;
  LBIB_ASSERT_OK(lbib_sim_get_real(s, LBIB_REPORT_TIME_STEP, &after));
  EXPECT_GT(after, t[0]);
}

// The wait clock takes the threads' wait at the halfway barrier out of the fluid
// part. With a split of 2 planes against 30 (fixed), thread 0 has about 1/15 of
// thread 1's work before the barrier and waits for the rest: averaged over the two
// threads, the wait is nearly half of the time before the barrier, which is most of
// the fluid step (with spreading and interpolation; 26–31 % of fluid + spreading +
// interpolation + wait measured on one and on two cores). Bound: a sixth.
TEST(SuspensionCoupling, WaitClockTakesTheImbalanceOutOfTheFluidPart) {
  auto parts = [](bool skewed) {
    Sim s(24, 24, 32);
    build(s, 0);
    EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_NUM_THREADS, 2), LBIB_OK);
    EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_GUARD_INTERVAL, 0), LBIB_OK);
    if (skewed) s.get()->sim.fix_slabs({0, 2, 32});
    EXPECT_EQ(lbib_sim_step(s, 20), LBIB_OK) << lbib_last_error();
    std::array<double, 7> t{};
    for (int k = 0; k < 7; ++k) EXPECT_EQ(lbib_sim_get_real(s, LBIB_REPORT_TIME_STEP + k, &t[size_t(k)]), LBIB_OK);
    return t;  // step, forces, spread, fluid, interp, guards, wait
  };
  const auto skew = parts(true);
  const double in_step = skew[2] + skew[3] + skew[4] + skew[6];
  EXPECT_GT(skew[6], in_step / 6.0) << "wait " << skew[6] << " of " << in_step;
  EXPECT_GT(skew[3], 0.0);
  // The wait is taken out of the fluid part, not counted twice: the parts stay
  // within the whole.
  EXPECT_LE(skew[1] + skew[2] + skew[3] + skew[4] + skew[5] + skew[6], skew[0]);
}

}  // namespace

namespace {

// Mid-run changes under the incremental reset, and boxes thinner than a stencil:
// a mesh moved by the host, a mesh removed, a mesh added, the stencil changed; the
// state must not depend on the thread count (4 threads on 3 planes included) nor
// on whether the force field is rebuilt every step, and the spread force must
// balance what went in.
void run_with_changes(int64_t nz, int threads, bool rebuild_every_step, State& st) {
  Sim s(20, 20, nz);
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_NUM_THREADS, threads));
  const double body[3] = {1e-5, 2e-6, -3e-6};
  LBIB_ASSERT_OK(lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, body));
  const double z = 0.5 * double(nz);
  const double c1[3] = {5.2, 5.3, z + 0.1}, c2[3] = {14.6, 6.1, z - 0.2}, c3[3] = {10.1, 14.7, z + 0.3};
  int32_t a = 0, b = 0, c = 0;
  LBIB_ASSERT_OK(lbib_mesh_add_sphere(s, c1, 2.5, 2, &a));
  LBIB_ASSERT_OK(lbib_mesh_add_sphere(s, c2, 2.5, 2, &b));
  for (int32_t id : {a, b}) {
    LBIB_ASSERT_OK(lbib_mesh_set_int(s, id, LBIB_MESH_MODEL, LBIB_MODEL_SKALAK));
    LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_KS, 1e-3));
    LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_KV, 0.2));
  }
  auto steps = [&](int k) {
    for (int i = 0; i < k; ++i) {
      if (rebuild_every_step) {
        EXPECT_EQ(lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, body), LBIB_OK);
      }
      EXPECT_EQ(lbib_sim_step(s, 1), LBIB_OK) << lbib_last_error();
    }
  };
  steps(6);
  int64_t nv = 0;
  LBIB_ASSERT_OK(lbib_mesh_get_size(s, a, &nv, nullptr));
  std::vector<double> x(static_cast<size_t>(3 * nv));
  LBIB_ASSERT_OK(lbib_mesh_copy_positions(s, a, x.data(), 3 * nv));
  for (int64_t i = 0; i < nv; ++i) x[size_t(3 * i + 1)] += 1.7;  // the host moves mesh a
  LBIB_ASSERT_OK(lbib_mesh_set_positions(s, a, x.data(), 3 * nv));
  steps(4);
  LBIB_ASSERT_OK(lbib_mesh_remove(s, b));
  steps(4);
  LBIB_ASSERT_OK(lbib_mesh_add_sphere(s, c3, 2.5, 2, &c));
  LBIB_ASSERT_OK(lbib_mesh_set_int(s, c, LBIB_MESH_MODEL, LBIB_MODEL_SKALAK));
  LBIB_ASSERT_OK(lbib_mesh_set_real(s, c, LBIB_MESH_KS, 1e-3));
  steps(4);
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_STENCIL, LBIB_STENCIL_PHI4));
  steps(4);
  double balance = 1.0;
  EXPECT_EQ(lbib_sim_get_real(s, LBIB_REPORT_FORCE_BALANCE, &balance), LBIB_OK);
  EXPECT_LT(balance, 1e-12) << "nz " << nz << ", " << threads << " threads";
  st.force = s.field(LBIB_FIELD_FORCE);
  st.velocity = s.field(LBIB_FIELD_VELOCITY);
  for (int32_t id : {a, c}) {
    LBIB_ASSERT_OK(lbib_mesh_get_size(s, id, &nv, nullptr));
    std::vector<double> y(static_cast<size_t>(3 * nv));
    LBIB_ASSERT_OK(lbib_mesh_copy_positions(s, id, y.data(), 3 * nv));
    st.x.insert(st.x.end(), y.begin(), y.end());
  }
}

TEST(SuspensionCoupling, MidRunChangesAndThinBoxes) {
  for (int64_t nz : {3, 12}) {
    State ref;
    run_with_changes(nz, 1, true, ref);
    ASSERT_FALSE(HasFatalFailure());
    for (int threads : {1, 2, 4}) {
      State inc;
      run_with_changes(nz, threads, false, inc);
      ASSERT_FALSE(HasFatalFailure());
      EXPECT_EQ(ref.force, inc.force) << "nz " << nz << ", " << threads << " threads";
      EXPECT_EQ(ref.velocity, inc.velocity) << "nz " << nz << ", " << threads << " threads";
      EXPECT_EQ(ref.x, inc.x) << "nz " << nz << ", " << threads << " threads";
    }
  }
}

}  // namespace

namespace {

// Many small overlapping clusters of marker points (tethered, with host forces) at
// random heights, a fifth of them across the periodic seam, in thin boxes: slabs
// of one or two planes with 5 and 8 threads, empty slabs, meshes reaching into the
// next slab and wrapping, and the fallback where a support spans the whole axis.
// The run must not depend on the thread count, and the incremental reset must equal
// a rebuild; reversing the order the meshes are added must change the force field
// (so that the comparison sees a change of the order of the terms in a cell).
struct Clusters {
  int64_t nx, ny, nz;
  bool walls;
  int stencil, count, points;
  double zspread;
  bool spheres;
  int interval;
};

State run_clusters(const Clusters& c, int threads, bool rebuild, bool reverse) {
  Sim s(c.nx, c.ny, c.nz);
  EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_STENCIL, c.stencil), LBIB_OK);
  const double body[3] = {1e-5, 2e-6, -3e-6};
  EXPECT_EQ(lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, body), LBIB_OK);
  if (c.walls) {
    const double lid[3] = {0.01, 0.0, 0.0};
    EXPECT_EQ(lbib_sim_set_boundary(s, LBIB_FACE_ZMIN, LBIB_BC_WALL, nullptr), LBIB_OK);
    EXPECT_EQ(lbib_sim_set_boundary(s, LBIB_FACE_ZMAX, LBIB_BC_MOVING_WALL, lid), LBIB_OK);
  }
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<std::vector<double>> xs, fs;
  for (int k = 0; k < c.count; ++k) {
    const double cx = 10 + 4 * uni(gen), cy = 10 + 4 * uni(gen);
    double cz = c.walls ? 1.0 + double(c.nz - 2) * uni(gen) : double(c.nz) * uni(gen) - 0.5;
    if (!c.walls && k % 5 == 0) cz = double(c.nz) - 0.6 + 0.5 * uni(gen);  // across the seam
    std::vector<double> x, f;
    for (int i = 0; i < c.points; ++i) {
      x.push_back(cx + 1.5 * uni(gen));
      x.push_back(cy + 1.5 * uni(gen));
      double z = cz + c.zspread * (uni(gen) - 0.5);
      if (c.walls) z = std::min(std::max(z, 0.2), double(c.nz) - 1.2);
      x.push_back(z);
    }
    for (size_t i = 0; i < x.size(); ++i) f.push_back(1e-4 * (uni(gen) - 0.5));
    xs.push_back(x);
    fs.push_back(f);
  }
  if (reverse) {
    std::reverse(xs.begin(), xs.end());
    std::reverse(fs.begin(), fs.end());
  }
  for (size_t k = 0; k < xs.size(); ++k) {
    int32_t id = 0;
    EXPECT_EQ(lbib_mesh_add(s, xs[k].data(), c.points, nullptr, 0, &id), LBIB_OK) << lbib_last_error();
    EXPECT_EQ(lbib_mesh_set_forces(s, id, fs[k].data(), int64_t(fs[k].size())), LBIB_OK);
    EXPECT_EQ(lbib_mesh_set_int(s, id, LBIB_MESH_MODEL, LBIB_MODEL_TETHER), LBIB_OK);
    EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_K_TETHER, 1e-3), LBIB_OK);
  }
  for (int k = 0; k < (c.spheres ? 3 : 0); ++k) {
    const double centre[3] = {12.0 + k, 12.0, c.walls ? 3.0 + k : 0.3 + 2.0 * k};
    int32_t id = 0;
    EXPECT_EQ(lbib_mesh_add_sphere(s, centre, 2.2, 1, &id), LBIB_OK);
    EXPECT_EQ(lbib_mesh_set_int(s, id, LBIB_MESH_MODEL, LBIB_MODEL_SKALAK), LBIB_OK);
    EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_KS, 1e-3), LBIB_OK);
  }
  EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_MEMBRANE_INTERVAL, c.interval), LBIB_OK);
  EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_NUM_THREADS, threads), LBIB_OK);
  EXPECT_EQ(lbib_sim_set_real(s, LBIB_OPT_GUARD_MAX_NODE_SPEED, 10.0), LBIB_OK);
  for (int k = 0; k < 12; ++k) {
    if (rebuild) {
      EXPECT_EQ(lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, body), LBIB_OK);
    }
    EXPECT_EQ(lbib_sim_step(s, 1), LBIB_OK) << lbib_last_error();
  }
  return collect(s);
}

TEST(SuspensionCoupling, OverlappingClustersInThinSlabs) {
  const Clusters scenes[] = {
      {48, 48, 8, false, LBIB_STENCIL_PHI4, 60, 6, 3.0, false, 1},   // slabs of 1-2 planes at 5, 8 threads
      {64, 64, 5, true, LBIB_STENCIL_PHI3, 60, 4, 2.0, false, 1},    // walls, empty slabs at 8 threads
      {80, 64, 4, false, LBIB_STENCIL_PHI4, 30, 6, 4.0, false, 1},   // support spans the axis: fallback
      {28, 28, 24, false, LBIB_STENCIL_PHI4C, 80, 8, 20.0, true, 3}, // tall clusters, membranes held
  };
  for (const Clusters& c : scenes) {
    SCOPED_TRACE("box " + std::to_string(c.nx) + "x" + std::to_string(c.ny) + "x" + std::to_string(c.nz));
    const State one = run_clusters(c, 1, false, false);
    for (int threads : {2, 5, 8}) {
      const State many = run_clusters(c, threads, false, false);
      EXPECT_EQ(one.force, many.force) << threads << " threads";
      EXPECT_EQ(one.velocity, many.velocity) << threads << " threads";
      EXPECT_EQ(one.x, many.x) << threads << " threads";
    }
    const State full = run_clusters(c, 3, true, false);
    EXPECT_EQ(one.force, full.force) << "rebuild every step";
    EXPECT_EQ(one.x, full.x) << "rebuild every step";
  }
  const State fwd = run_clusters(scenes[0], 1, false, false), rev = run_clusters(scenes[0], 1, false, true);
  EXPECT_NE(fwd.force, rev.force) << "the order of the terms in a cell must show in the comparison";
}

}  // namespace
