// Thermal fluctuations (LBIB_OPT_TEMPERATURE, docs/design.md): fluctuating BGK/TRT
// and the Langevin force of the viscous coupling (seed eq. 6.15).
// - equipartition: <ρ u_a²> = kT and <δρ²> = 3 kT ρ over the cells, for BGK and TRT,
//   near τ = 1/2 and far from it, double and float storage, with walls and a solid
//   (the noise of Adhikari
//   et al. 2005 / Dünweg, Schiller and Ladd 2007 makes the linearised lattice
//   fluid's equilibrium exact for every mode, so the bound is the statistics alone);
// - the noise carries no mass and no momentum: both balances hold to round-off;
// - the random numbers are a function of (seed, step, cell): the same bits for any
//   thread count, others for another seed;
// - a node with friction Γ and no mass diffuses with D = kT/Γ (plus the fluid's own
//   motion, a thousand times smaller here); one with mass m holds <m v²> =
//   kT m/(m + Γ/2), its implicit update's value;
// - a temperature too high for the lattice is refused at the next step, before
//   anything is written;
// - bad values and MRT (not supported with noise) are refused and change nothing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <ostream>
#include <string>
#include <vector>

#include "capi/handle.hpp"
#include "sim_fixture.hpp"

namespace {

using lbib_test::kSanitized;
using lbib_test::Sim;

struct Stat {
  double mean = 0.0, err = 0.0;  // mean of the samples and its standard error
};

// Mean and standard error by batch means (batches of `batch` consecutive samples:
// samples closer than that may be correlated; batch = 1 for independent ones).
Stat stat(const std::vector<double>& v, size_t batch = 1) {
  std::vector<double> m;
  for (size_t i = 0; i + batch <= v.size(); i += batch) {
    double s = 0.0;
    for (size_t j = 0; j < batch; ++j) s += v[i + j];
    m.push_back(s / double(batch));
  }
  Stat st;
  for (double x : m) st.mean += x;
  st.mean /= double(m.size());
  double var = 0.0;
  for (double x : m) var += (x - st.mean) * (x - st.mean);
  st.err = std::sqrt(var / double(m.size() - 1) / double(m.size()));
  return st;
}

struct Case {
  const char* name;
  int collision;
  double tau;
  int precision;
  bool walls;  // z walls and a solid block
  int64_t seed;
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

class Equipartition : public ::testing::TestWithParam<Case> {};

// Samples 10 steps apart after 300 steps, each the mean over the fluid cells, the
// error by batch means of 5 samples (50 steps: near τ = 1/2 a quarter of the shear
// modes live longer than 10 steps). Asserted: within 5 standard errors of 1. Each
// case has its own seed.
TEST_P(Equipartition, CellsHoldKT) {
  const Case c = GetParam();
  const int64_t n = 16, cells = n * n * n;
  const double kT = 1e-4;
  Sim s(n, n, n);
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_COLLISION, c.collision));
  LBIB_ASSERT_OK(lbib_sim_set_real(s, LBIB_OPT_TAU, c.tau));
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_PRECISION, c.precision));
  LBIB_ASSERT_OK(lbib_sim_set_real(s, LBIB_OPT_TEMPERATURE, kT));
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_SEED, c.seed));
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_NUM_THREADS, 1));
  std::vector<uint8_t> mask(size_t(cells), 0);
  if (c.walls) {
    LBIB_ASSERT_OK(lbib_sim_set_boundary(s, LBIB_FACE_ZMIN, LBIB_BC_WALL, nullptr));
    LBIB_ASSERT_OK(lbib_sim_set_boundary(s, LBIB_FACE_ZMAX, LBIB_BC_WALL, nullptr));
    for (int64_t z = 5; z < 10; ++z)
      for (int64_t y = 4; y < 9; ++y)
        for (int64_t x = 6; x < 12; ++x) mask[size_t(x + n * (y + n * z))] = 1;
    LBIB_ASSERT_OK(lbib_sim_set_solid(s, mask.data(), cells));
  }
  LBIB_ASSERT_OK(lbib_sim_step(s, 300));
  const int samples = kSanitized ? 30 : 60;
  std::vector<double> ke[3], dr;
  for (int k = 0; k < samples; ++k) {
    LBIB_ASSERT_OK(lbib_sim_step(s, 10));
    const auto rho = s.field(LBIB_FIELD_DENSITY), u = s.field(LBIB_FIELD_VELOCITY);
    double e[3] = {0, 0, 0}, d = 0.0, fluid = 0.0;
    for (int64_t i = 0; i < cells; ++i) {
      if (mask[size_t(i)]) continue;
      fluid += 1.0;
      for (int a = 0; a < 3; ++a)
        e[a] += rho[size_t(i)] * u[size_t(3 * i + a)] * u[size_t(3 * i + a)];
      d += (rho[size_t(i)] - 1.0) * (rho[size_t(i)] - 1.0);
    }
    for (int a = 0; a < 3; ++a) ke[a].push_back(e[a] / fluid / kT);
    dr.push_back(d / fluid / (3.0 * kT));
  }
  for (int a = 0; a < 3; ++a) {
    const Stat st = stat(ke[a], 5);
    std::printf("%s: <rho u_%c^2>/kT = %.4f +- %.4f\n", c.name, "xyz"[a], st.mean, st.err);
    EXPECT_LT(std::fabs(st.mean - 1.0), 5.0 * st.err) << c.name << " axis " << a;
    EXPECT_LT(st.err, 0.01);  // the statistics can tell a 5 % error
  }
  const Stat st = stat(dr, 5);
  std::printf("%s: <drho^2>/(3 kT) = %.4f +- %.4f\n", c.name, st.mean, st.err);
  EXPECT_LT(std::fabs(st.mean - 1.0), 5.0 * st.err) << c.name;
}

INSTANTIATE_TEST_SUITE_P(
    Thermal, Equipartition,
    ::testing::Values(
        Case{"TRT tau 0.8", LBIB_COLLISION_TRT, 0.8, LBIB_PRECISION_DOUBLE, false, 1},
        Case{"BGK tau 1", LBIB_COLLISION_BGK, 1.0, LBIB_PRECISION_DOUBLE, false, 2},
        Case{"TRT tau 0.55", LBIB_COLLISION_TRT, 0.55, LBIB_PRECISION_DOUBLE, false, 3},
        Case{"BGK tau 2", LBIB_COLLISION_BGK, 2.0, LBIB_PRECISION_DOUBLE, false, 4},
        Case{"TRT tau 0.8 float", LBIB_COLLISION_TRT, 0.8, LBIB_PRECISION_FLOAT, false, 5},
        Case{"TRT tau 0.8 walls and a solid", LBIB_COLLISION_TRT, 0.8, LBIB_PRECISION_DOUBLE, true,
             6}),
    [](const ::testing::TestParamInfo<Case>& i) {
      std::string n = i.param.name;
      for (char& ch : n)
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      return n;
    });

// In a periodic box with a body force: the mass stays and Σ f c grows by exactly
// cells · g a step, to the round-off of the sums (19 · cells additions of values
// below 1: about 19 · cells · ε · mass at most).
TEST(Thermal, NoiseCarriesNoMassOrMomentum) {
  const int64_t n = 12, cells = n * n * n;
  Sim s(n, n, n);
  LBIB_ASSERT_OK(lbib_sim_set_real(s, LBIB_OPT_TEMPERATURE, 1e-3));
  const double g[3] = {1e-5, -2e-6, 0.0};
  LBIB_ASSERT_OK(lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, g));
  double m0 = 0.0, p0[3];
  s.get()->sim.totals(m0, p0);
  double worst_m = 0.0, worst_p = 0.0, moved = 0.0;
  for (int k = 1; k <= 50; ++k) {
    LBIB_ASSERT_OK(lbib_sim_step(s, 1));
    double m = 0.0, p[3];
    s.get()->sim.totals(m, p);
    worst_m = std::max(worst_m, std::fabs(m - m0));
    for (int a = 0; a < 3; ++a)
      worst_p = std::max(worst_p, std::fabs(p[a] - p0[a] - k * double(cells) * g[a]));
    if (k == 50) {
      const auto u = s.field(LBIB_FIELD_VELOCITY);
      for (double v : u) moved = std::max(moved, std::fabs(v));
    }
  }
  std::printf("noise: mass off by %.2e, momentum by %.2e; largest |u| %.3g\n", worst_m, worst_p,
              moved);
  const double bound = 19.0 * double(cells) * std::numeric_limits<double>::epsilon() * m0;
  EXPECT_LT(worst_m, bound);
  EXPECT_LT(worst_p, bound);
  EXPECT_GT(moved, 10.0 * 50 * g[0]);  // the noise is there: far above the forced flow
}

// A box with walls and solids (rows in blocks) of 16384 cells (the parallel
// threshold), and with meshes (the coupled step: slabs of planes per thread) — a
// no-slip capsule and massive marker points with friction (their Langevin forces):
// 1 and 2 threads give the same bits; so does the same seed again; another seed
// gives other numbers; temperature 0 is the deterministic step.
TEST(Thermal, NumbersDependOnSeedStepAndCellAlone) {
  auto run = [](int threads, int64_t seed, double kT, bool meshes) {
    Sim s(32, 32, 16);
    EXPECT_EQ(lbib_sim_set_boundary(s, LBIB_FACE_ZMIN, LBIB_BC_WALL, nullptr), LBIB_OK);
    EXPECT_EQ(lbib_sim_set_boundary(s, LBIB_FACE_ZMAX, LBIB_BC_WALL, nullptr), LBIB_OK);
    std::vector<uint8_t> mask(32 * 32 * 16, 0);
    for (int z = 6; z < 10; ++z)
      for (int y = 10; y < 20; ++y)
        for (int x = 12; x < 17; ++x) mask[size_t(x + 32 * (y + 32 * z))] = 1;
    EXPECT_EQ(lbib_sim_set_solid(s, mask.data(), int64_t(mask.size())), LBIB_OK);
    EXPECT_EQ(lbib_sim_set_real(s, LBIB_OPT_TEMPERATURE, kT), LBIB_OK);
    if (seed >= 0) {
      EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_SEED, seed), LBIB_OK);
    }
    EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_NUM_THREADS, threads), LBIB_OK);
    const double g[3] = {1e-6, 0, 0};
    EXPECT_EQ(lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, g), LBIB_OK);
    int32_t cap = 0, pts = 0;
    if (meshes) {
      const double c[3] = {24.0, 20.0, 8.0};
      EXPECT_EQ(lbib_mesh_add_sphere(s, c, 3.0, 1, &cap), LBIB_OK);
      const double x[9] = {4.5, 4.2, 3.3, 20.1, 27.7, 12.6, 9.9, 14.4, 7.5};
      EXPECT_EQ(lbib_mesh_add(s, x, 3, nullptr, 0, &pts), LBIB_OK);
      EXPECT_EQ(lbib_mesh_set_real(s, pts, LBIB_MESH_FRICTION, 0.5), LBIB_OK);
      EXPECT_EQ(lbib_mesh_set_real(s, pts, LBIB_MESH_NODE_MASS, 0.2), LBIB_OK);
    }
    EXPECT_EQ(lbib_sim_step(s, 12), LBIB_OK) << lbib_last_error();
    auto out = s.field(LBIB_FIELD_VELOCITY);
    for (int32_t id : {cap, pts}) {
      if (!id) continue;
      int64_t nv = 0;
      lbib_mesh_get_size(s, id, &nv, nullptr);
      std::vector<double> x(size_t(3 * nv));
      EXPECT_EQ(lbib_mesh_copy_positions(s, id, x.data(), 3 * nv), LBIB_OK);
      out.insert(out.end(), x.begin(), x.end());
    }
    return out;
  };
  for (bool meshes : {false, true}) {
    const auto a1 = run(1, 7, 1e-5, meshes), a2 = run(2, 7, 1e-5, meshes),
               b = run(1, 8, 1e-5, meshes);
    EXPECT_EQ(a1, a2) << (meshes ? "with meshes" : "");
    EXPECT_NE(a1, b);
    EXPECT_EQ(run(2, -1, 1e-5, meshes), run(1, 0, 1e-5, meshes));  // the default seed is 0
    EXPECT_EQ(run(2, 7, 0.0, meshes), run(1, -1, 0.0, meshes));    // kT = 0: no noise at all
    EXPECT_NE(run(1, 7, 0.0, meshes), a1);
  }
}

// 8 marker points spread over a 12³ box, with friction Γ.
int32_t marker_points(Sim& s, double gamma) {
  std::vector<double> x0;
  for (int i = 0; i < 8; ++i)
    for (int a = 0; a < 3; ++a) x0.push_back(1.3 + 1.37 * double((i * 3 + a * 5) % 8));
  int32_t id = 0;
  EXPECT_EQ(lbib_mesh_add(s, x0.data(), 8, nullptr, 0, &id), LBIB_OK);
  EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_FRICTION, gamma), LBIB_OK);
  return id;
}

// Marker points with friction Γ and no mass, in a fluctuating fluid: each step moves
// a node by u + (F_f)/Γ (eq. 6.19), F_f of variance 2 kT Γ: the steps' variance is
// 2 kT/Γ per component, plus the fluid velocity's (about kT Σδ², here 1e-3 of it).
TEST(Thermal, MasslessNodesDiffuseWithKTOverFriction) {
  const int64_t n = 12;
  const double kT = 1e-4, gamma = 0.01;
  Sim s(n, n, n);
  LBIB_ASSERT_OK(lbib_sim_set_real(s, LBIB_OPT_TEMPERATURE, kT));
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_SEED, 3));
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_NUM_THREADS, 1));
  const int32_t id = marker_points(s, gamma);
  // (A step moves a node by ~0.14 per component, above the default node-speed guard
  // of 0.2 per step now and then: that guard is meant for forces, not Brownian steps.)
  LBIB_ASSERT_OK(lbib_sim_set_real(s, LBIB_OPT_GUARD_MAX_NODE_SPEED, 10.0));
  LBIB_ASSERT_OK(lbib_sim_step(s, 100));
  std::vector<double> prev(24), x(24), steps;
  LBIB_ASSERT_OK(lbib_mesh_copy_positions(s, id, prev.data(), 24));
  const int nsteps = kSanitized ? 300 : 1000;
  for (int k = 0; k < nsteps; ++k) {
    LBIB_ASSERT_OK(lbib_sim_step(s, 1));
    LBIB_ASSERT_OK(lbib_mesh_copy_positions(s, id, x.data(), 24));
    for (int i = 0; i < 24; ++i)
      steps.push_back((x[size_t(i)] - prev[size_t(i)]) * (x[size_t(i)] - prev[size_t(i)]));
    prev = x;
  }
  const Stat st = stat(steps);
  const double ratio = st.mean / (2.0 * kT / gamma), err = st.err / (2.0 * kT / gamma);
  std::printf("diffusion: <dx^2>/(2 kT/Gamma) = %.4f +- %.4f\n", ratio, err);
  EXPECT_LT(std::fabs(ratio - 1.0), 5.0 * err + 1e-2);
  EXPECT_LT(err, 0.02);
}

// Nodes of mass m = 1 with Γ = 0.1: the implicit update alone, in a fluid at rest,
// holds <m v²> = kT m/(m + Γ/2) (a first-order error of the time step, the price
// of a diffusion exactly kT/Γ). The fluctuating fluid's share through the drag is
// small at this Γ (2 % of kT with the nodes' own noise off) and comes with the
// fluid's answer to the nodes; what the runs show (seeds 0–5: 0.935–0.961) is the
// update's own value, asserted within 5 standard errors.
TEST(Thermal, MassiveNodesHoldTheUpdatesEquipartition) {
  const int64_t n = 12;
  const double kT = 1e-4, gamma = 0.1, mass = 1.0;
  Sim s(n, n, n);
  LBIB_ASSERT_OK(lbib_sim_set_real(s, LBIB_OPT_TEMPERATURE, kT));
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_NUM_THREADS, 1));
  const int32_t id = marker_points(s, gamma);
  LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_NODE_MASS, mass));
  LBIB_ASSERT_OK(lbib_sim_step(s, 300));
  // Batches of 50 samples 10 steps apart: the velocity forgets itself in m/Γ = 10
  // steps, the batches are independent.
  const int batches = kSanitized ? 8 : 30;
  std::vector<double> v(24), means;
  for (int b = 0; b < batches; ++b) {
    double sum = 0.0;
    for (int k = 0; k < 50; ++k) {
      LBIB_ASSERT_OK(lbib_sim_step(s, 10));
      LBIB_ASSERT_OK(lbib_mesh_copy_velocities(s, id, v.data(), 24));
      for (double c : v) sum += mass * c * c / kT;
    }
    means.push_back(sum / (50.0 * 24.0));
  }
  const Stat st = stat(means);
  const double own = mass / (mass + gamma / 2);
  std::printf("massive nodes: <m v^2>/kT = %.4f +- %.4f (own share %.4f)\n", st.mean, st.err, own);
  EXPECT_LT(std::fabs(st.mean - own), 5.0 * st.err);
  EXPECT_LT(st.err, kSanitized ? 0.03 : 0.015);  // (enough to tell the half variance or no noise)
}

// Too hot for the lattice (kT = 0.1: density fluctuations of √(3 kT) ~ 0.5): a step
// whose noise drives a population out of the kernel's bounds completes, and the
// next call refuses before it writes anything (as for any suspect step), with the
// guards off so that nothing else catches it first; no NaN is ever stepped on.
TEST(Thermal, TooHotIsRefusedBeforeAnythingIsWritten) {
  Sim s(8, 8, 8);
  LBIB_ASSERT_OK(lbib_sim_set_real(s, LBIB_OPT_TEMPERATURE, 0.1));
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_GUARD_INTERVAL, 0));
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_GUARD_ROLLBACK, 0));
  int32_t st = LBIB_OK;
  std::vector<double> before;
  int64_t step_before = 0, step_after = -1;
  for (int k = 0; k < 50 && st == LBIB_OK; ++k) {
    before = s.field(LBIB_FIELD_DENSITY);
    for (double r : before) ASSERT_TRUE(std::isfinite(r)) << "step " << k;
    lbib_sim_get_step(s, &step_before);
    st = lbib_sim_step(s, 1);
  }
  EXPECT_EQ(st, LBIB_EUNSTABLE);
  EXPECT_NE(std::string(lbib_last_error()).find("density"), std::string::npos) << lbib_last_error();
  lbib_sim_get_step(s, &step_after);
  EXPECT_EQ(step_after, step_before);
  EXPECT_EQ(s.field(LBIB_FIELD_DENSITY), before) << "the refused call changed the state";
}

TEST(Thermal, RefusesBadValuesAndMrt) {
  Sim s(8, 8, 8);
  const double nan = std::numeric_limits<double>::quiet_NaN(),
               inf = std::numeric_limits<double>::infinity();
  for (double bad : {-1e-5, nan, inf})
    EXPECT_EQ(lbib_sim_set_real(s, LBIB_OPT_TEMPERATURE, bad), LBIB_EINVAL) << bad;
  EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_SEED, -1), LBIB_EINVAL);
  double kT = -1.0;
  LBIB_ASSERT_OK(lbib_sim_get_real(s, LBIB_OPT_TEMPERATURE, &kT));
  EXPECT_EQ(kT, 0.0);
  // MRT first, then a temperature: refused, the temperature stays 0.
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_COLLISION, LBIB_COLLISION_MRT));
  EXPECT_EQ(lbib_sim_set_real(s, LBIB_OPT_TEMPERATURE, 1e-5), LBIB_ENOTSUP);
  EXPECT_NE(std::string(lbib_last_error()).find("MRT"), std::string::npos);
  LBIB_ASSERT_OK(lbib_sim_get_real(s, LBIB_OPT_TEMPERATURE, &kT));
  EXPECT_EQ(kT, 0.0);
  // A temperature first, then MRT: refused, the collision stays TRT.
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_COLLISION, LBIB_COLLISION_TRT));
  LBIB_ASSERT_OK(lbib_sim_set_real(s, LBIB_OPT_TEMPERATURE, 1e-5));
  EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_COLLISION, LBIB_COLLISION_MRT), LBIB_ENOTSUP);
  int64_t c = -1, seed = -1;
  LBIB_ASSERT_OK(lbib_sim_get_int(s, LBIB_OPT_COLLISION, &c));
  EXPECT_EQ(c, LBIB_COLLISION_TRT);
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_SEED, 12345));
  LBIB_ASSERT_OK(lbib_sim_get_int(s, LBIB_OPT_SEED, &seed));
  EXPECT_EQ(seed, 12345);
  LBIB_ASSERT_OK(lbib_sim_get_real(s, LBIB_OPT_TEMPERATURE, &kT));
  EXPECT_EQ(kT, 1e-5);
}

}  // namespace
