// Conservation laws of the forced lattice Boltzmann step: mass is conserved to
// round-off, and with Guo forcing the total momentum Σ f c changes by exactly the
// total applied force per step (periodic box, so no wall exchanges momentum).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "capi/handle.hpp"
#include "sim_fixture.hpp"

namespace {

using lbib_test::Sim;

struct Totals {
  double mass;
  double p[3];
};

Totals totals(lbib_sim* s) {
  // Through the internals: Σ f and Σ f c are not exposed in the ABI.
  const auto& sim = s->sim;
  Totals t{};
  sim.totals(t.mass, t.p);
  return t;
}

void randomise(Sim& s, int64_t n, std::mt19937& rng) {
  std::uniform_real_distribution<double> du(-0.05, 0.05), dr(0.95, 1.05), df(-1e-3, 1e-3);
  std::vector<double> rho(static_cast<size_t>(n)), u(static_cast<size_t>(3 * n)), f(static_cast<size_t>(3 * n));
  for (auto& v : rho) v = dr(rng);
  for (auto& v : u) v = du(rng);
  for (auto& v : f) v = df(rng);
  ASSERT_EQ(lbib_sim_set_field(s, LBIB_FIELD_DENSITY, rho.data(), n), LBIB_OK);
  ASSERT_EQ(lbib_sim_set_field(s, LBIB_FIELD_VELOCITY, u.data(), 3 * n), LBIB_OK);
  ASSERT_EQ(lbib_sim_set_field(s, LBIB_FIELD_FORCE, f.data(), 3 * n), LBIB_OK);
}

class Conservation : public ::testing::TestWithParam<int> {};

TEST_P(Conservation, MassAndMomentumBalance) {
  const int collision = GetParam();
  const int64_t nx = 7, ny = 6, nz = 5, n = nx * ny * nz;
  Sim s(nx, ny, nz);
  lbib_sim_set_int(s, LBIB_OPT_COLLISION, collision);
  lbib_sim_set_real(s, LBIB_OPT_TAU, 0.7);
  const double body[3] = {2e-4, -1e-4, 3e-4};
  lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, body);
  std::mt19937 rng(42);
  randomise(s, n, rng);
  const auto F = s.field(LBIB_FIELD_FORCE);
  double Ftot[3] = {0, 0, 0};
  for (int64_t c = 0; c < n; ++c)
    for (int a = 0; a < 3; ++a) Ftot[a] += F[static_cast<size_t>(3 * c + a)];
  Totals before = totals(s);
  for (int step = 0; step < 50; ++step) {
    ASSERT_EQ(lbib_sim_step(s, 1), LBIB_OK);
    const Totals after = totals(s);
    EXPECT_NEAR(after.mass, before.mass, 1e-12 * before.mass) << "step " << step;
    for (int a = 0; a < 3; ++a)
      EXPECT_NEAR(after.p[a] - before.p[a], Ftot[a], 1e-12 * before.mass) << "step " << step << " axis " << a;
    before = after;
  }
}

INSTANTIATE_TEST_SUITE_P(Collisions, Conservation, ::testing::Values(LBIB_COLLISION_BGK, LBIB_COLLISION_TRT));

// With walls and a solid obstacle, mass is still conserved by bounce-back.
TEST(Conservation, MassWithWallsAndSolids) {
  const int64_t nx = 8, ny = 7, nz = 6, n = nx * ny * nz;
  for (int precision : {LBIB_PRECISION_DOUBLE, LBIB_PRECISION_FLOAT}) {
    Sim s(nx, ny, nz);
    lbib_sim_set_int(s, LBIB_OPT_PRECISION, precision);
    const double uw[3] = {0.04, 0.0, 0.02};
    ASSERT_EQ(lbib_sim_set_boundary(s, LBIB_FACE_YMIN, LBIB_BC_WALL, nullptr), LBIB_OK);
    ASSERT_EQ(lbib_sim_set_boundary(s, LBIB_FACE_YMAX, LBIB_BC_MOVING_WALL, uw), LBIB_OK);
    ASSERT_EQ(lbib_sim_set_boundary(s, LBIB_FACE_ZMIN, LBIB_BC_WALL, nullptr), LBIB_OK);
    std::vector<uint8_t> mask(static_cast<size_t>(n), 0);
    for (int64_t z = 2; z < 4; ++z)
      for (int64_t y = 2; y < 4; ++y)
        for (int64_t x = 3; x < 5; ++x) mask[static_cast<size_t>(x + nx * (y + ny * z))] = 1;
    ASSERT_EQ(lbib_sim_set_solid(s, mask.data(), n), LBIB_OK);
    std::mt19937 rng(7);
    randomise(s, n, rng);
    const double body[3] = {1e-4, 0, 0};
    lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, body);
    const double m0 = totals(s).mass;
    ASSERT_EQ(lbib_sim_step(s, 200), LBIB_OK);
    const double tol = precision == LBIB_PRECISION_DOUBLE ? 1e-12 : 1e-5;
    EXPECT_NEAR(totals(s).mass, m0, tol * m0) << "precision " << precision;
    // Solid cells read as zero density and velocity.
    const auto rho = s.field(LBIB_FIELD_DENSITY);
    EXPECT_EQ(rho[static_cast<size_t>(3 + nx * (2 + ny * 2))], 0.0);
  }
}

// The mass report sums the populations' deviations from the weights and adds the
// unit densities exactly: a fluid at rest weighs its fluid cells to the bit (a sum
// of 4096 unit densities in double is off by ~4e-9), and a forced one is off by
// the deviations' round-off only: 19 · 4096 terms of ≤ ~1e-4 give < 1e-13.
TEST(Conservation, MassReportIsExactAtRest) {
  Sim s(16, 16, 16);
  LBIB_ASSERT_OK(lbib_sim_step(s, 5));
  double mass = 0;
  LBIB_ASSERT_OK(lbib_sim_get_real(s, LBIB_REPORT_MASS, &mass));
  EXPECT_EQ(mass, 4096.0);
  const double g[3] = {1e-5, -2e-6, 3e-6};
  LBIB_ASSERT_OK(lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, g));
  LBIB_ASSERT_OK(lbib_sim_step(s, 50));
  LBIB_ASSERT_OK(lbib_sim_get_real(s, LBIB_REPORT_MASS, &mass));
  EXPECT_LT(std::fabs(mass - 4096.0), 1e-13);
  double drift = 1;
  LBIB_ASSERT_OK(lbib_sim_get_real(s, LBIB_REPORT_MASS_DRIFT, &drift));
  EXPECT_LT(std::fabs(drift), 1e-16);
}

// Threads change nothing: each cell is computed independently.
TEST(Conservation, ThreadCountGivesBitIdenticalResults) {
  const int64_t n = 32 * 32 * 16;  // large enough for the parallel loop
  std::vector<double> u1, u2;
  for (int threads : {1, 2}) {
    Sim s(32, 32, 16);
    lbib_sim_set_int(s, LBIB_OPT_NUM_THREADS, threads);
    std::mt19937 rng(3);
    randomise(s, n, rng);
    ASSERT_EQ(lbib_sim_step(s, 20), LBIB_OK);
    (threads == 1 ? u1 : u2) = s.field(LBIB_FIELD_VELOCITY);
  }
  EXPECT_EQ(u1, u2);
}

}  // namespace
