// Viscous coupling (seed section 6.4, docs/design.md): nodes of mass m with friction
// Γ against the fluid, m dv/dt = F − Γ (v − u), in place of the no-slip update.
// - the immersed boundary method is its limit Γ → ∞, m → 0, and the coupling
//   approaches it at first order in 1/Γ (eq. 6.19);
// - fluid and nodes together conserve momentum exactly (the nodes' reaction reaches
//   the fluid one step late and is counted while in flight);
// - a heavy, weakly coupled particle relaxes to its drift velocity F/Γ as the
//   implicit scheme says, within the bound that the fluid's own motion sets;
// - too heavy nodes on a stiff coupling are reported as unstable, not stepped on;
// - a particle launched by the host (lbib_mesh_set_velocities) shares exactly its
//   momentum with the fluid and ends moving with it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "capi/handle.hpp"
#include "sim_fixture.hpp"

namespace {

using lbib_test::copy3;
using lbib_test::Sim;
constexpr double kInf = std::numeric_limits<double>::infinity();

// A Skalak capsule with a persistent, uneven host load in a periodic box with a body
// force: every node has a different force, so 1/Γ acts on every one differently.
int32_t capsule_scene(Sim& s) {
  EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_STENCIL, LBIB_STENCIL_PHI2), LBIB_OK);
  const double g[3] = {2e-6, 0, 0};
  EXPECT_EQ(lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, g), LBIB_OK);
  const double c[3] = {9.7, 10.2, 9.9};
  int32_t id = 0;
  EXPECT_EQ(lbib_mesh_add_sphere(s, c, 4.0, 2, &id), LBIB_OK) << lbib_last_error();
  EXPECT_EQ(lbib_mesh_set_int(s, id, LBIB_MESH_MODEL, LBIB_MODEL_SKALAK), LBIB_OK);
  EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_KS, 5e-3), LBIB_OK);
  EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_KALPHA, 5e-2), LBIB_OK);
  int64_t nv = 0;
  lbib_mesh_get_size(s, id, &nv, nullptr);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> d(-2e-4, 2e-4);
  std::vector<double> f(static_cast<size_t>(3 * nv));
  for (auto& v : f) v = d(rng);
  EXPECT_EQ(lbib_mesh_set_forces(s, id, f.data(), 3 * nv), LBIB_OK);
  return id;
}

double max_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0.0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::fabs(a[i] - b[i]));
  return m;
}

// Eq. 6.19 with Γ → ∞ is eq. 6.6: the defaults are the IBM to the bit, set
// explicitly or not, and a finite friction moves the nodes away from the IBM's
// path by O(1/Γ): at most the drift F/Γ summed over the steps, and ten times
// less for ten times the friction.
TEST(ViscousCoupling, NoSlipLimitIsTheImmersedBoundary) {
  const int steps = 60;
  auto run = [&](double friction, bool set) {
    Sim s(20, 20, 20);
    const int32_t id = capsule_scene(s);
    if (set) {
      EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_FRICTION, friction), LBIB_OK)
          << lbib_last_error();
      EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_NODE_MASS, 0.0), LBIB_OK);
    }
    EXPECT_EQ(lbib_sim_step(s, steps), LBIB_OK) << lbib_last_error();
    return std::make_pair(copy3(s, id, lbib_mesh_copy_positions),
                          copy3(s, id, lbib_mesh_copy_forces));
  };
  const auto [ibm, forces] = run(kInf, false);
  const auto [noslip, unused] = run(kInf, true);
  (void)unused;
  ASSERT_EQ(ibm.size(), noslip.size());
  EXPECT_EQ(std::memcmp(ibm.data(), noslip.data(), ibm.size() * sizeof(double)), 0);
  // The largest finite friction runs the update (mobility 1/Γ ≈ 6e-309): the same bits.
  const auto huge = run(std::numeric_limits<double>::max(), true).first;
  EXPECT_EQ(std::memcmp(ibm.data(), huge.data(), ibm.size() * sizeof(double)), 0);
  double fmax = 0.0;
  for (double f : forces) fmax = std::max(fmax, std::fabs(f));
  const double g1 = 1e4, g2 = 1e5;
  const auto x1 = run(g1, true).first;
  const double d1 = max_diff(x1, ibm), d2 = max_diff(run(g2, true).first, ibm);
  // The displacements point along the forces: Σ (x − x_ibm)·F ≈ (steps/Γ) Σ |F|².
  double along = 0.0, f2 = 0.0;
  for (size_t i = 0; i < ibm.size(); ++i) {
    along += (x1[i] - ibm[i]) * forces[i];
    f2 += forces[i] * forces[i];
  }
  EXPECT_GT(along / (steps * f2 / g1), 0.8);
  EXPECT_LT(along / (steps * f2 / g1), 1.1);
  // Each step adds F/Γ to a node's displacement (eq. 6.19); the fluid's answer to
  // the displaced nodes is of higher order. So the largest displacement is the
  // largest force component times steps/Γ, within the change of the forces over the
  // run (the host load is constant; the elastic forces add a few per cent).
  const double drift = steps * fmax / g1;
  EXPECT_GT(d1, 0.8 * drift);
  EXPECT_LT(d1, 1.1 * drift);
  std::printf("no-slip limit: Γ = %g: max displacement %.3g = %.3f steps·F/Γ; Γ = %g: %.3g (ratio %.2f)\n", g1, d1,
              d1 / drift, g2, d2, d1 / d2);
  EXPECT_GT(d1 / d2, 9.0) << d1 << " " << d2;
  EXPECT_LT(d1 / d2, 11.0) << d1 << " " << d2;
}

// Fluid momentum Σ f c (exact under Guo forcing) plus the nodes' momentum m v,
// less the reaction m (v(t) − v(t−1)) that the next step gives the fluid, grows by
// exactly the host forces applied: to round-off, at every step. (Without the
// reaction term the balance misses the nodes' last change of momentum.) Setting
// the same mass again halfway changes nothing; setting it to 0 at step 80 takes
// the nodes' momentum m v(80) out of the system (the host's act) and the fluid
// keeps what it gave them: from then on Σ f c = p0 + n Σ F − m Σ v(80).
TEST(ViscousCoupling, FluidAndNodesConserveMomentum) {
  Sim s(14, 12, 10);
  EXPECT_EQ(lbib_sim_set_real(s, LBIB_OPT_TAU, 0.8), LBIB_OK);
  EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_STENCIL, LBIB_STENCIL_PHI3), LBIB_OK);
  const double xyz[9] = {3.2, 4.1, 5.7, 9.5, 6.0, 2.2, 7.3, 9.9, 8.4};
  const double f[9] = {2e-4, -1e-4, 5e-5, -3e-5, 1.5e-4, 1e-4, 1e-4, 1e-4, -2e-4};
  int32_t id = 0;
  LBIB_ASSERT_OK(lbib_mesh_add(s, xyz, 3, nullptr, 0, &id));
  const double mass = 0.4;
  LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_FRICTION, 1.5));
  LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_NODE_MASS, mass));
  LBIB_ASSERT_OK(lbib_mesh_set_forces(s, id, f, 9));
  double m0 = 0.0, p0[3];
  s.get()->sim.totals(m0, p0);
  const double ftot[3] = {f[0] + f[3] + f[6], f[1] + f[4] + f[7], f[2] + f[5] + f[8]};
  std::vector<double> vprev(9, 0.0);
  double worst = 0.0, in_flight = 0.0, kept[3] = {0, 0, 0};
  for (int n = 1; n <= 100; ++n) {
    if (n == 41) LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_NODE_MASS, mass));
    if (n == 81) LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_NODE_MASS, 0.0));
    LBIB_ASSERT_OK(lbib_sim_step(s, 1));
    const auto v = copy3(s, id, lbib_mesh_copy_velocities);
    double mass_now = 0.0, p[3];
    s.get()->sim.totals(mass_now, p);
    for (int a = 0; a < 3; ++a) {
      double nodes = 0.0, reaction = 0.0;
      for (int i = 0; i < 3; ++i) {
        nodes += mass * v[size_t(3 * i + a)];
        reaction += mass * (v[size_t(3 * i + a)] - vprev[size_t(3 * i + a)]);
      }
      if (n == 80) kept[a] = nodes;
      const double expected = p0[a] + n * ftot[a];
      const double balance = n <= 80 ? p[a] + nodes - reaction : p[a] + kept[a];
      worst = std::max(worst, std::fabs(balance - expected));
      in_flight = std::max(in_flight, std::fabs(reaction));
    }
    vprev = v;
    EXPECT_NEAR(mass_now, m0, 1e-12 * m0);
  }
  std::printf("momentum: balance off by at most %.2e, reaction in flight up to %.2e\n", worst, in_flight);
  // Round-off of the sums over the cells: the populations are stored less their
  // weights (fluid.hpp), so the terms are of the size of the deviations, whose
  // scale is the momentum put in.
  double fabs_sum = 0.0;
  for (double v : f) fabs_sum += std::fabs(v);
  const double tol =
      10.0 * double(14 * 12 * 10) * std::numeric_limits<double>::epsilon() * 100 * fabs_sum;
  EXPECT_LT(worst, tol) << "momentum balance off by " << worst;
  EXPECT_GT(in_flight, 1e4 * worst);  // the in-flight term is large enough to matter
}

// A heavy particle (m = 0.1) weakly coupled (Γ = 0.02) pulled from rest by F in a
// box whose fluid carries −F as a body force. With the fluid at rest the implicit
// scheme gives v(n) = (F/Γ) (1 − (1 + Γ/m)^−n); the error e = v − that obeys
// e(n+1) = (m e(n) + Γ u)/(m + Γ), so |e| never exceeds the largest fluid velocity
// u at the particle, which is at most the self-velocity of a no-slip point under F
// at a lattice node (the largest over positions for φ2: its Σδ² is 1 there).
// F/Γ is 70 times that bound; an explicit drag or a massless particle miss it by
// 5–20 times the bound in the first steps.
TEST(ViscousCoupling, HeavyParticleRelaxesAtTheImplicitRate) {
  const int64_t n = 16;
  const double F = 1e-4, gamma = 0.02, mass = 0.1;
  auto scene = [&](Sim& s, const double* x, int32_t* id) {
    EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_STENCIL, LBIB_STENCIL_PHI2), LBIB_OK);
    const double g[3] = {-F / double(n * n * n), 0, 0};
    EXPECT_EQ(lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, g), LBIB_OK);
    EXPECT_EQ(lbib_mesh_add(s, x, 1, nullptr, 0, id), LBIB_OK);
    const double f[3] = {F, 0, 0};
    EXPECT_EQ(lbib_mesh_set_forces(s, *id, f, 3), LBIB_OK);
  };
  // The bound: the no-slip point at a lattice node, over as many steps.
  const int steps = 120;
  double bound = 0.0;
  {
    Sim s(n, n, n);
    const double x[3] = {8.0, 8.0, 8.0};
    int32_t id = 0;
    scene(s, x, &id);
    for (int k = 0; k < steps; ++k) {
      LBIB_ASSERT_OK(lbib_sim_step(s, 1));
      bound = std::max(bound, std::fabs(copy3(s, id, lbib_mesh_copy_velocities)[0]));
    }
  }
  ASSERT_GT(bound, 0.0);
  ASSERT_LT(bound, 0.05 * F / gamma);
  Sim s(n, n, n);
  const double x[3] = {8.25, 8.5, 8.75};
  int32_t id = 0;
  scene(s, x, &id);
  LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_FRICTION, gamma));
  LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_NODE_MASS, mass));
  double worst = 0.0;
  for (int k = 1; k <= steps; ++k) {
    LBIB_ASSERT_OK(lbib_sim_step(s, 1));
    const auto v = copy3(s, id, lbib_mesh_copy_velocities);
    const double model = F / gamma * (1.0 - std::pow(1.0 + gamma / mass, -k));
    worst = std::max(worst, std::fabs(v[0] - model));
    EXPECT_LE(std::fabs(v[0] - model), bound) << "step " << k;
  }
  std::printf("relaxation: F/Γ = %.3g, largest departure from the implicit rate %.3g, bound %.3g\n", F / gamma,
              worst, bound);
  EXPECT_GT(worst, 0.0);  // the fluid does move the particle
}

// Nodes much heavier than the fluid a stencil holds (ρ/Σδ² = 1 for φ2 at a lattice
// node) on a no-slip coupling: the reaction that reaches the fluid one step late
// overshoots and grows. The step reports it (LBIB_EUNSTABLE, a message that names
// the mass) and returns to the last good state; a tenth of that limit's mass is
// stable.
TEST(ViscousCoupling, TooHeavyNodesAreReportedUnstable) {
  auto run = [](double mass, int steps, std::string* why) {
    Sim s(12, 12, 12);
    EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_STENCIL, LBIB_STENCIL_PHI2), LBIB_OK);
    const double x[3] = {6.0, 6.0, 6.0}, f[3] = {1e-4, 0, 0};
    int32_t id = 0;
    EXPECT_EQ(lbib_mesh_add(s, x, 1, nullptr, 0, &id), LBIB_OK);
    EXPECT_EQ(lbib_mesh_set_forces(s, id, f, 3), LBIB_OK);
    EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_NODE_MASS, mass), LBIB_OK);
    const int32_t st = lbib_sim_step(s, steps);
    if (why) *why = lbib_last_error();
    int64_t step = -1;
    lbib_sim_get_step(s, &step);
    const auto pos = copy3(s, id, lbib_mesh_copy_positions);
    EXPECT_TRUE(std::isfinite(pos[0]) && std::fabs(pos[0] - 6.0) < 1.0);  // no garbage left
    return std::make_pair(st, step);
  };
  EXPECT_EQ(run(0.1, 400, nullptr).first, LBIB_OK);
  std::string why;
  const auto [st, step] = run(10.0, 400, &why);
  EXPECT_EQ(st, LBIB_EUNSTABLE);
  EXPECT_NE(why.find("mass"), std::string::npos) << why;
  EXPECT_EQ(step, 0);  // back to the last good check (the start)
}

// A massive surface: its nodes share the fluid of overlapping stencils, so what the
// lagged reaction limits is the mass per area of the surface, not per node. Measured
// (docs/design.md) for a sphere of radius 4 pushed by a uniform load, φ2, Γ = +inf:
// the largest stable mass per node is 0.88–1.00 with 162 nodes and 0.25–0.27 with
// 642, both ~0.8 ρ Δx per unit area. Asserted with a factor 2 on either side: a
// quarter of that per area (0.2) is stable and four times it (3.2) is reported,
// at both resolutions.
TEST(ViscousCoupling, TheSurfaceMassLimitIsPerArea) {
  auto run = [](int32_t k, double per_area) {
    Sim s(16, 16, 16);
    EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_NUM_THREADS, 1), LBIB_OK);
    const double c[3] = {8.3, 7.9, 8.1};
    int32_t id = 0;
    EXPECT_EQ(lbib_mesh_add_sphere(s, c, 4.0, k, &id), LBIB_OK);
    int64_t nv = 0;
    lbib_mesh_get_size(s, id, &nv, nullptr);
    double area = 0;
    EXPECT_EQ(lbib_mesh_get_real(s, id, LBIB_MESH_AREA, &area), LBIB_OK);
    std::vector<double> f(size_t(3 * nv), 0.0);
    for (int64_t i = 0; i < nv; ++i) f[size_t(3 * i)] = 1e-5;
    EXPECT_EQ(lbib_mesh_set_forces(s, id, f.data(), 3 * nv), LBIB_OK);
    EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_NODE_MASS, per_area * area / double(nv)), LBIB_OK);
    return lbib_sim_step(s, 400);
  };
  for (int32_t k : {2, 3}) {
    EXPECT_EQ(run(k, 0.2), LBIB_OK) << "k = " << k;
    EXPECT_EQ(run(k, 3.2), LBIB_EUNSTABLE) << "k = " << k;
  }
}

// A rollback returns the nodes' velocities and the reaction they owe the fluid to
// the good state: the run that tripped, rolled back and went on ends bit-identical
// to one that never tripped.
TEST(ViscousCoupling, RollbackRestoresTheReaction) {
  auto run = [](bool trip) {
    Sim s(12, 10, 10);
    const double xyz[6] = {3.2, 4.1, 5.7, 8.5, 6.0, 2.2},
                 f[6] = {2e-4, -1e-4, 5e-5, -3e-5, 1.5e-4, 1e-4};
    int32_t id = 0;
    EXPECT_EQ(lbib_mesh_add(s, xyz, 2, nullptr, 0, &id), LBIB_OK);
    EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_FRICTION, 2.0), LBIB_OK);
    EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_NODE_MASS, 0.3), LBIB_OK);
    EXPECT_EQ(lbib_mesh_set_forces(s, id, f, 6), LBIB_OK);
    EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_GUARD_INTERVAL, 6), LBIB_OK);
    EXPECT_EQ(lbib_sim_step(s, 7), LBIB_OK);  // good state at step 6
    if (trip) lbib_test::trip_and_roll_back(s, 6);
    EXPECT_EQ(lbib_sim_step(s, 8), LBIB_OK);
    auto out = copy3(s, id, lbib_mesh_copy_positions);
    const auto v = copy3(s, id, lbib_mesh_copy_velocities);
    out.insert(out.end(), v.begin(), v.end());
    return out;
  };
  EXPECT_EQ(run(true), run(false));
}

// A particle launched into a fluid at rest (lbib_mesh_set_velocities): one heavy
// node (m = 0.5, Γ = 0.5, no force) at v0. In the first step the fluid is still at
// rest, so v(1) = m v0/(m + Γ) exactly (the implicit drag). The host gave the
// system the momentum m v0 and the step conserves it: fluid + m v − (reaction in
// flight) = m v0 at every step. In the periodic box the particle and the fluid end
// moving together at U = m v0/(ρ0 N³ + m): the shear and sound modes of the 8³ box
// decay as exp(−ν k² t), below e^−30 after 400 steps at ν = 1/6, except the
// lattice's period-2 mode. The point impulse excites that one too: u_a alternating
// in sign along a at k_a = π, which flips sign every step; no viscosity damps it (its
// amplitude Σ (−1)^x_a j_a is negated exactly by a step, docs/validation.md), only the
// node's drag (here ~20 % of U, the cells losing ~1e-4 of it a step). So the end state is
// read as the mean of two consecutive steps, which cancels it to within its change
// over one step; the test also checks that the departure does flip.
TEST(ViscousCoupling, LaunchedParticleSharesItsMomentumWithTheFluid) {
  const int64_t n = 8, cells = n * n * n;
  const double mass = 0.5, gamma = 0.5, v0[3] = {0.01, -0.004, 0.002};
  Sim s(n, n, n);
  LBIB_ASSERT_OK(lbib_sim_set_int(s, LBIB_OPT_NUM_THREADS, 1));
  const double x[3] = {3.3, 4.6, 2.8};
  int32_t id = 0;
  LBIB_ASSERT_OK(lbib_mesh_add(s, x, 1, nullptr, 0, &id));
  LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_FRICTION, gamma));
  LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_NODE_MASS, mass));
  LBIB_ASSERT_OK(lbib_mesh_set_velocities(s, id, v0, 3));
  EXPECT_EQ(copy3(s, id, lbib_mesh_copy_velocities), std::vector<double>(v0, v0 + 3));
  std::vector<double> vprev(v0, v0 + 3), u_before(size_t(3 * cells)), u(size_t(3 * cells)), v_before;
  double worst = 0.0;
  const int steps = 400;
  for (int k = 1; k <= steps; ++k) {
    LBIB_ASSERT_OK(lbib_sim_step(s, 1));
    const auto v = copy3(s, id, lbib_mesh_copy_velocities);
    if (k == 1) {
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(v[size_t(a)], mass * v0[a] / (mass + gamma), 1e-17);
    }
    double m_f = 0.0, p[3];
    s.get()->sim.totals(m_f, p);
    for (int a = 0; a < 3; ++a) {
      const double balance = p[a] + mass * v[size_t(a)] - mass * (v[size_t(a)] - vprev[size_t(a)]);
      worst = std::max(worst, std::fabs(balance - mass * v0[a]));
    }
    if (k == steps - 1) {
      LBIB_ASSERT_OK(lbib_sim_copy_field(s, LBIB_FIELD_VELOCITY, u_before.data(), 3 * cells));
      v_before = v;
    }
    vprev = v;
  }
  // (the populations are stored less their weights: round-off of sums of deviations
  // of the size of the momentum put in)
  EXPECT_LT(worst, 100.0 * double(cells) * std::numeric_limits<double>::epsilon() * mass * 0.01);
  LBIB_ASSERT_OK(lbib_sim_copy_field(s, LBIB_FIELD_VELOCITY, u.data(), 3 * cells));
  for (int a = 0; a < 3; ++a) {
    const double U = mass * v0[a] / (double(cells) + mass);
    double alt = 0.0, mean_off = 0.0;
    int64_t at = 0;
    for (int64_t c = 0; c < cells; ++c) {
      const size_t i = size_t(3 * c + a);
      mean_off = std::max(mean_off, std::fabs(0.5 * (u_before[i] + u[i]) - U));
      if (std::fabs(u[i] - U) > alt) alt = std::fabs(u[i] - U), at = c;
    }
    EXPECT_LT((u[size_t(3 * at + a)] - U) * (u_before[size_t(3 * at + a)] - U), 0.0) << "the departure flips";
    EXPECT_LT(mean_off, 0.01 * alt) << "component " << a;
    EXPECT_LT(mean_off, 1e-3 * std::fabs(U)) << "component " << a;
    EXPECT_NEAR(0.5 * (v_before[size_t(a)] + copy3(s, id, lbib_mesh_copy_velocities)[size_t(a)]), U,
                1e-3 * std::fabs(U));
    std::printf("launched particle, u_%d: U = %.6e; one step off by %.2e U, the two-step mean by %.2e U\n", a, U,
                alt / std::fabs(U), mean_off / std::fabs(U));
  }
  std::printf("launched particle: momentum balance off by at most %.2e\n", worst);
}

// lbib_mesh_set_velocities: only for nodes with mass, finite values of the right
// length; a refused call leaves the velocities as they were.
TEST(ViscousCoupling, SetVelocitiesRefusesAndChangesNothing) {
  Sim s(8, 8, 8);
  const double x[6] = {4.0, 4.0, 4.0, 5.0, 4.5, 3.0};
  int32_t id = 0;
  LBIB_ASSERT_OK(lbib_mesh_add(s, x, 2, nullptr, 0, &id));
  const double v[6] = {1e-3, 0, 0, 0, 2e-3, 0};
  LBIB_EXPECT_REFUSED(lbib_mesh_set_velocities(s, id, v, 6), LBIB_EINVAL, "no mass");
  LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_FRICTION, 2.0));
  LBIB_EXPECT_REFUSED(lbib_mesh_set_velocities(s, id, v, 6), LBIB_EINVAL, "NODE_MASS");
  LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_NODE_MASS, 0.1));
  LBIB_ASSERT_OK(lbib_sim_step(s, 2));
  const auto before = copy3(s, id, lbib_mesh_copy_velocities);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double bad[6] = {0, 0, 0, 0, nan, 0};
  LBIB_EXPECT_REFUSED(lbib_mesh_set_velocities(s, id, bad, 6), LBIB_EINVAL, "node 1");
  LBIB_EXPECT_REFUSED(lbib_mesh_set_velocities(s, id, v, 3), LBIB_EINVAL, "length");
  LBIB_EXPECT_REFUSED(lbib_mesh_set_velocities(s, id, nullptr, 6), LBIB_EINVAL, "NULL");
  LBIB_EXPECT_REFUSED(lbib_mesh_set_velocities(s, 77, v, 6), LBIB_EINVAL, "77");
  LBIB_EXPECT_REFUSED(lbib_mesh_set_velocities(nullptr, id, v, 6), LBIB_EINVAL, "NULL");
  EXPECT_EQ(copy3(s, id, lbib_mesh_copy_velocities), before);
  LBIB_ASSERT_OK(lbib_mesh_set_velocities(s, id, v, 6));
  EXPECT_EQ(copy3(s, id, lbib_mesh_copy_velocities), std::vector<double>(v, v + 6));
}

TEST(ViscousCoupling, RefusesBadValuesAndChangesNothing) {
  Sim s(8, 8, 8);
  const double x[3] = {4.0, 4.0, 4.0};
  int32_t id = 0;
  LBIB_ASSERT_OK(lbib_mesh_add(s, x, 1, nullptr, 0, &id));
  double v = 0.0;
  LBIB_ASSERT_OK(lbib_mesh_get_real(s, id, LBIB_MESH_FRICTION, &v));
  EXPECT_EQ(v, kInf);
  LBIB_ASSERT_OK(lbib_mesh_get_real(s, id, LBIB_MESH_NODE_MASS, &v));
  EXPECT_EQ(v, 0.0);
  LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_FRICTION, 3.0));
  LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_NODE_MASS, 0.25));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (double bad : {0.0, -1.0, -kInf, nan, 1e-310}) {
    EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_FRICTION, bad), LBIB_EINVAL) << bad;
    EXPECT_NE(std::string(lbib_last_error()).find("FRICTION"), std::string::npos);
  }
  for (double bad : {-0.5, kInf, nan}) {
    EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_NODE_MASS, bad), LBIB_EINVAL) << bad;
    EXPECT_NE(std::string(lbib_last_error()).find("NODE_MASS"), std::string::npos);
  }
  EXPECT_EQ(lbib_mesh_set_real(s, 99, LBIB_MESH_FRICTION, 1.0), LBIB_EINVAL);
  LBIB_ASSERT_OK(lbib_mesh_get_real(s, id, LBIB_MESH_FRICTION, &v));
  EXPECT_EQ(v, 3.0);
  LBIB_ASSERT_OK(lbib_mesh_get_real(s, id, LBIB_MESH_NODE_MASS, &v));
  EXPECT_EQ(v, 0.25);
  LBIB_ASSERT_OK(lbib_mesh_set_real(s, id, LBIB_MESH_FRICTION, kInf));
  LBIB_ASSERT_OK(lbib_mesh_get_real(s, id, LBIB_MESH_FRICTION, &v));
  EXPECT_EQ(v, kInf);
}

}  // namespace
