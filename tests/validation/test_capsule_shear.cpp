// An initially spherical capsule in simple shear flow between two moving walls,
// against the small-deformation theory of Barthès-Biesel (1980) and Barthès-Biesel &
// Rallison (1981, J. Fluid Mech. 113, 251).
//
// Theory. At leading order in Ca = μ γ̇ a / Gs the membrane surface moves rigidly
// (it rotates with the vorticity), so the outer fluid loads it like a rigid sphere
// in the pure strain E of the flow: traction 5μ E·n (checked symbolically: Stokes
// solution around a sphere, u = E·x (1 − a⁵/r⁵) + x (x·E·x)(5a⁵/2r⁷ − 5a³/2r⁵)),
// while the rigidly rotating inner fluid adds only a pressure. A linear elastic
// spherical membrane with surface shear modulus Gs and area-dilation modulus K
// (tension T = (K − Gs) tr ε P + 2 Gs ε) under this load is displaced along the
// normal by ξ_n = (5μa²/4)(1/K + 3/Gs) n·E·n (normal and tangential balances of
// ∇s·T + 5μ E·n = 0 for an l = 2 load; div Hess f = ∇Δf + f'/a² on the sphere), so
//   D = (5/8)(3 + Gs/K) Ca = (5/4)(2 + νs)/(1 + νs) Ca,   νs = (K − Gs)/(K + Gs),
// independent of the viscosity ratio (the simulation has λ = 1) and with the long
// axis at 45° to the flow. Linearising the laws of lib/membrane (Gs = κS/3):
//   neo-Hookean  K = 3 Gs (νs = 1/2):          D = (25/12) Ca
//   Skalak       K = Gs (1 + 2C), C = κα/κS:    D = (5/4)(2 + 3C)/(1 + 2C) Ca
// (Skalak with C = 1 is the neo-Hookean law at small strain). Written with the
// surface Young modulus Es = 3Gs of an area-incompressible 3D material, the
// neo-Hookean result is the familiar D = (25/4) μγ̇a/Es of Pozrikidis (1995) and
// Ramanujan & Pozrikidis (1998), i.e. D = (25/4) μγ̇a/κS in Krüger's convention;
// with Ca = μγ̇a/Gs as here, the prefactor is 25/12, not 25/4. (Regazzi & Leonetti,
// arXiv 2602.15626, recover the same leading order, independent of λ.)
//
// Set-up (lattice units): walls at z = −1/2 and H − 1/2 moving with ∓U along x,
// periodic x and y, L = H = 7a (confinement 2a/H = 0.286), Re = γ̇a²/ν = 0.1, the
// fluid started in the undisturbed linear shear, capsule at the box centre, icosphere
// with mean edge 0.45–0.6 Δx, φ2 stencil, a tiny bending modulus (κ/(Gs a²) = 1e-3,
// Helfrich κ = (√3/2)κB; its l = 2 correction to D is O(1e-3)). The membrane time
// μa/Gs = Ca/γ̇ is 9.6–11 steps at Ca = 0.01 (the explicit coupling needs ≳ 5).
//
// What is measured, and why the comparison is built this way:
//  - D and the inclination are averaged over a window of strain γ̇t, the same at
//    every resolution: γ̇t ∈ [1, 2] in the default tests (≈ 100 membrane times and
//    10 capsule viscous times a²/ν after the start), a full period γ̇t ∈ [2, 2 + 2π]
//    in the long variant. D is not stationary in the short window: it swings by ±3 %
//    with the tank-treading of the discrete membrane (period ≈ 2π/γ̇) and the box-
//    scale flow still develops (H²/ν = 4.9/γ̇). Both are the same function of γ̇t at
//    every resolution, so equal windows compare equal phases.
//  - The IBM capsule is hydrodynamically larger and softer than its markers (the
//    stencil smears the surface; Krüger, Varnik & Raabe 2011): D/D_theory − 1 shrinks
//    as 1/a. Full-period averages (neo-Hookean): +17.1 % (a = 4), +10.7 % (a = 6),
//    +7.6 % (a = 8), where the 1/a line through a = 4 and 6 predicts +7.5 %; its
//    limit is −2.0 %. The short window gives +21.5 % and +13.7 % at a = 4 and 6, and
//    the 1/a extrapolation D∞ = (a2 D2 − a1 D1)/(a2 − a1) lands at −2.1 %.
//  - At a = 4 the IBM does not resolve the local area dilation that makes D depend on
//    K: Skalak C = 0, C = 4 and neo-Hookean give D/Ca = 2.47–2.60 where theory says
//    2.50, 1.94, 2.08 (the C = 0 / neo-Hookean ratio is 1.01, theory 1.2). The
//    dependence appears with resolution (1.08 at a = 6) and the extrapolation
//    recovers it: D∞(C = 4)/D∞(NH) = 0.913 (theory 0.933, short window),
//    D∞(C = 0)/D∞(NH) = 1.243 (theory 1.200, full period).
//  - Confinement raises D: widening the box from H = 7a to 11a (2a/H = 0.286 → 0.18)
//    lowers the full-period D at a = 4 by 2.2 %; if the effect scales as (a/H)³, as
//    for drops between walls (Shapira & Haber 1990), it is ≈ +3 % at 2a/H = 0.286.
//    Periodic images 7a apart contribute O((a/L)³) ≈ 0.3 %; the neo-Hookean
//    nonlinearity at Ca = 0.01 ≈ −1.5 % (D/Ca drops by 5 % from Ca = 0.01 to 0.04);
//    Re = 0.1 inertia is of the same small order. These bound what is left after
//    the extrapolation (−2 … −4 %).
// Tolerances: 10 % on D∞ (and on D itself at a = 8 in the long variant), 5 % on the
// ratio of two laws, 3° on the inclination at Ca = 0.01 (measured 43.4–43.9°; at
// Ca = 0.04 it is 40.0°).
//
// Cost: the default tests take ≈ 490 M cell updates and 15 M node updates: 36 s CPU
// (72 s wall on the shared 2-core machine) in Release; under AddressSanitizer at -O1
// only the a = 4 test runs (105 s). The converged variant (≈ 4 G cell updates) runs in
// Release (61 s; 19 min with the first coupling) and under ASan only with
// LBIB_LONG_VALIDATION=1.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "sim_fixture.hpp"

namespace {

using lbib_test::kSanitized;
using lbib_test::long_validation;
using lbib_test::Sim;


constexpr double kRe = 0.1;           // γ̇ a² / ν
constexpr double kBending = 1e-3;     // Helfrich κ / (Gs a²)
constexpr double kBoxOverRadius = 7;  // L = H = 7a

struct Case {
  double a;           // marker radius, lattice units
  int subdivisions;   // icosphere level
  double tau;
  int model;          // LBIB_MODEL_NEO_HOOKEAN or LBIB_MODEL_SKALAK
  double C;           // κα / κS (Skalak)
  double Ca;          // μ γ̇ a / Gs
  double window0, window1;  // averaging window in γ̇t
  double box_over_radius = kBoxOverRadius;
};

struct Result {
  double D = 0, inclination = 0;  // window averages (inclination in radians)
  double theory = 0;              // small-deformation D
  double volume_drift = 0;        // V(end)/V(0) − 1
  double edge = 0;                // mean edge / Δx
  int64_t steps = 0, cells = 0;
};

// Barthès-Biesel & Rallison (1981) at leading order, with Gs = κS/3.
double theory_D(int model, double C, double Ca) {
  if (model == LBIB_MODEL_NEO_HOOKEAN) C = 1.0;  // K = 3 Gs, the Skalak law at C = 1
  return 1.25 * (2.0 + 3.0 * C) / (1.0 + 2.0 * C) * Ca;
}

Result run(const Case& c) {
  Result r;
  const int64_t L = static_cast<int64_t>(std::lround(c.box_over_radius * c.a));
  const int64_t H = L;
  Sim s(L, L, H);
  const double nu = (c.tau - 0.5) / 3.0, mu = nu;  // ρ = 1
  const double gd = kRe * nu / (c.a * c.a);
  const double Gs = mu * gd * c.a / c.Ca;
  const double U = 0.5 * gd * double(H);
  // One thread: ctest runs tests side by side, and OpenMP teams on busy cores stall.
  EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_NUM_THREADS, 1), LBIB_OK) << lbib_last_error();
  EXPECT_EQ(lbib_sim_set_real(s, LBIB_OPT_TAU, c.tau), LBIB_OK) << lbib_last_error();
  const double top[3] = {U, 0.0, 0.0}, bottom[3] = {-U, 0.0, 0.0};
  EXPECT_EQ(lbib_sim_set_boundary(s, LBIB_FACE_ZMIN, LBIB_BC_MOVING_WALL, bottom), LBIB_OK) << lbib_last_error();
  EXPECT_EQ(lbib_sim_set_boundary(s, LBIB_FACE_ZMAX, LBIB_BC_MOVING_WALL, top), LBIB_OK) << lbib_last_error();
  // Start in the undisturbed shear u_x = γ̇ (z − zc): only the capsule's disturbance
  // has to develop.
  const double zc = 0.5 * double(H - 1);
  std::vector<double> u(static_cast<size_t>(3 * L * L * H), 0.0);
  for (int64_t z = 0; z < H; ++z)
    for (int64_t i = 0; i < L * L; ++i) u[static_cast<size_t>(3 * (i + L * L * z))] = gd * (double(z) - zc);
  EXPECT_EQ(lbib_sim_set_field(s, LBIB_FIELD_VELOCITY, u.data(), int64_t(u.size())), LBIB_OK) << lbib_last_error();

  const double centre[3] = {0.5 * double(L - 1), 0.5 * double(L - 1), zc};
  int32_t id = 0;
  EXPECT_EQ(lbib_mesh_add_sphere(s, centre, c.a, c.subdivisions, &id), LBIB_OK) << lbib_last_error();
  EXPECT_EQ(lbib_mesh_set_int(s, id, LBIB_MESH_MODEL, c.model), LBIB_OK) << lbib_last_error();
  EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_KS, 3.0 * Gs), LBIB_OK) << lbib_last_error();
  if (c.model == LBIB_MODEL_SKALAK) {
    EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_KALPHA, c.C * 3.0 * Gs), LBIB_OK) << lbib_last_error();
  }
  const double kappa = kBending * Gs * c.a * c.a;
  EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_KB, 2.0 * kappa / std::sqrt(3.0)), LBIB_OK) << lbib_last_error();
  double V0 = 0;
  lbib_mesh_get_real(s, id, LBIB_MESH_VOLUME, &V0);
  lbib_mesh_get_real(s, id, LBIB_MESH_EDGE_MEAN, &r.edge);

  // Sample about every γ̇t = 0.05 inside the window.
  const int64_t first = static_cast<int64_t>(std::ceil(c.window0 / gd));
  const int64_t last = static_cast<int64_t>(std::ceil(c.window1 / gd));
  const int64_t every = std::max<int64_t>(1, static_cast<int64_t>(0.05 / gd));
  if (lbib_sim_step(s, first) != LBIB_OK) {
    ADD_FAILURE() << lbib_last_error();
    return r;
  }
  int n = 0;
  for (int64_t t = first; t <= last; t += every) {
    if (t > first && lbib_sim_step(s, every) != LBIB_OK) {
      ADD_FAILURE() << lbib_last_error();
      return r;
    }
    double D = 0, inc = 0;
    lbib_mesh_get_real(s, id, LBIB_MESH_TAYLOR_D, &D);
    lbib_mesh_get_real(s, id, LBIB_MESH_INCLINATION, &inc);
    r.D += D;
    r.inclination += inc;
    ++n;
  }
  r.D /= n;
  r.inclination /= n;
  double V = 0;
  lbib_mesh_get_real(s, id, LBIB_MESH_VOLUME, &V);
  r.volume_drift = V / V0 - 1.0;
  lbib_sim_get_step(s, &r.steps);
  r.cells = L * L * H;
  r.theory = theory_D(c.model, c.C, c.Ca);
  std::printf(
      "capsule shear %s C=%.0f a=%.0f (%d vertices, edge %.2f) tau=%.1f box %lld^3 Ca=%.3f: "
      "D=%.5f theory %.5f (D/theory %.4f), inclination %.2f deg, dV/V %.1e, %lld steps\n",
      c.model == LBIB_MODEL_NEO_HOOKEAN ? "neo-Hookean" : "Skalak", c.model == LBIB_MODEL_SKALAK ? c.C : 1.0, c.a,
      10 * (1 << (2 * c.subdivisions)) + 2, r.edge, c.tau, (long long)L, c.Ca, r.D, r.theory, r.D / r.theory,
      r.inclination * 180.0 / M_PI, r.volume_drift, (long long)r.steps);
  return r;
}

// First-order (1/a) Richardson extrapolation of D from radii a1 < a2.
double extrapolate(double a1, double D1, double a2, double D2) { return (a2 * D2 - a1 * D1) / (a2 - a1); }

// The two resolutions: a = 4 with 642 markers (τ = 1) and a = 6 with 2562 markers
// (τ = 1.5, which keeps the membrane time at 11 steps and halves the step count;
// at a = 6, τ = 1 gives the same window average to 0.1 %, and at a = 4 τ = 0.8 and 1
// agree to 0.1 %).
Case coarse(int model, double C) { return {4.0, 3, 1.0, model, C, 0.01, 1.0, 2.0}; }
Case fine(int model, double C) { return {6.0, 4, 1.5, model, C, 0.01, 1.0, 2.0}; }

TEST(CapsuleShear, TaylorDeformationConvergesToSmallDeformationTheory) {
  if (kSanitized)
    GTEST_SKIP() << "skipped under AddressSanitizer: the a = 6 runs cost 320 M cell updates (5 min at -O1 here, "
                    "7 s in Release); the Release suite runs this test (CapsuleShear.InclinationAndLinearity covers the "
                    "same code paths at a = 4)";
  const int models[2] = {LBIB_MODEL_NEO_HOOKEAN, LBIB_MODEL_SKALAK};
  const double Cs[2] = {1.0, 4.0};
  double Dinf[2];
  for (int m = 0; m < 2; ++m) {
    const Result r4 = run(coarse(models[m], Cs[m]));
    const Result r6 = run(fine(models[m], Cs[m]));
    const double e4 = r4.D / r4.theory - 1.0, e6 = r6.D / r6.theory - 1.0;
    Dinf[m] = extrapolate(4.0, r4.D, 6.0, r6.D);
    std::printf("capsule shear %s: error %+.1f %% (a = 4), %+.1f %% (a = 6), 1/a-extrapolated D %.5f = %+.1f %% of theory\n",
                m == 0 ? "neo-Hookean" : "Skalak C=4", 100 * e4, 100 * e6, Dinf[m], 100 * (Dinf[m] / r4.theory - 1.0));
    // The IBM capsule is softer than the theory's at both resolutions, less so when
    // better resolved (measured +21.5 → +13.7 % and +32.9 → +20.5 %: close to 1/a).
    EXPECT_GT(e4, 0.0);
    EXPECT_GT(e6, 0.0);
    EXPECT_LT(e6, 0.85 * e4) << "the D error must shrink with resolution";
    EXPECT_LT(std::fabs(Dinf[m] / r4.theory - 1.0), 0.10) << "extrapolated D against Barthès-Biesel & Rallison";
    // Steady shape: the inclination is close to 45° at Ca = 0.01 (measured 43.7°).
    EXPECT_NEAR(r6.inclination, M_PI / 4, 3.0 * M_PI / 180.0);
  }
  // The area modulus: Skalak C = 4 (K = 9 Gs) is stiffer than neo-Hookean (K = 3 Gs);
  // theory 1.944/2.083 = 0.933. Unresolved at a = 4 (the raw ratio is 1.02), it
  // appears in the extrapolation (measured 0.913).
  const double ratio = Dinf[1] / Dinf[0];
  const double ratio_theory = theory_D(LBIB_MODEL_SKALAK, 4.0, 1.0) / theory_D(LBIB_MODEL_NEO_HOOKEAN, 1.0, 1.0);
  std::printf("capsule shear: D(Skalak C=4)/D(neo-Hookean) extrapolated %.4f, theory %.4f\n", ratio, ratio_theory);
  EXPECT_NEAR(ratio / ratio_theory, 1.0, 0.05);
}

// At the coarse resolution: the inclination tends to π/4 as Ca → 0 and decreases with
// Ca; D is nearly linear in Ca (the neo-Hookean law softens: D/Ca drops by ≈ 5 % from
// Ca = 0.01 to 0.04).
TEST(CapsuleShear, InclinationAndLinearity) {
  Case c = coarse(LBIB_MODEL_NEO_HOOKEAN, 1.0);
  const Result r1 = run(c);
  c.Ca = 0.04;
  const Result r4 = run(c);
  EXPECT_NEAR(r1.inclination, M_PI / 4, 3.0 * M_PI / 180.0);
  EXPECT_LT(r4.inclination, r1.inclination - 2.0 * M_PI / 180.0) << "the capsule must align with the flow as Ca grows";
  EXPECT_GT(r4.inclination, 30.0 * M_PI / 180.0);
  const double linearity = (r4.D / 0.04) / (r1.D / 0.01);
  std::printf("capsule shear: (D/Ca)(0.04)/(D/Ca)(0.01) = %.4f\n", linearity);
  EXPECT_LT(linearity, 1.0);
  EXPECT_GT(linearity, 0.85);
  // Without a volume modulus the IBM capsule's volume wanders in the flow (measured
  // +5e-4 at Ca = 0.01 and −1.2e-3 at Ca = 0.04 after γ̇t = 2 at a = 4), far below
  // the deformation scale; the leak proper is test_coarse_mesh.cpp's subject.
  EXPECT_LT(std::fabs(r1.volume_drift), 2e-3);
}

// Converged variant: full tank-treading period averages (γ̇t ∈ [2, 2 + 2π]) at a = 4,
// 6, 8 for the neo-Hookean law (convergence order), Skalak C = 0 (K = Gs, theory +20 %
// over neo-Hookean) and the confinement effect at a = 4 (H = 7a against 11a).
TEST(CapsuleShear, LongConvergedVariant) {
  if (kSanitized && !long_validation())
    GTEST_SKIP() << "long variant (≈ 4 G cell updates: about 1 min in Release, most of an hour under "
                    "AddressSanitizer): the Release suite runs it; LBIB_LONG_VALIDATION=1 runs it here too";
  const double w0 = 2.0, w1 = 2.0 + 2.0 * M_PI;
  const Case nh4{4.0, 3, 1.0, LBIB_MODEL_NEO_HOOKEAN, 1.0, 0.01, w0, w1};
  const Case nh6{6.0, 4, 1.5, LBIB_MODEL_NEO_HOOKEAN, 1.0, 0.01, w0, w1};
  const Case nh8{8.0, 4, 2.0, LBIB_MODEL_NEO_HOOKEAN, 1.0, 0.01, w0, w1};
  const Result r4 = run(nh4), r6 = run(nh6), r8 = run(nh8);
  const double e4 = r4.D / r4.theory - 1, e6 = r6.D / r6.theory - 1, e8 = r8.D / r8.theory - 1;
  // e(a) = e∞ + c/a: the three points must be close to a line in 1/a.
  const double slope = (e4 - e6) / (1.0 / 4 - 1.0 / 6);
  const double e_inf = e6 - slope / 6.0;
  const double predicted8 = e_inf + slope / 8.0;
  std::printf("capsule shear long: errors %+.2f %% %+.2f %% %+.2f %% (a = 4, 6, 8), e_inf %+.2f %%, 1/a predicts %+.2f %% at a = 8\n",
              100 * e4, 100 * e6, 100 * e8, 100 * e_inf, 100 * predicted8);
  EXPECT_LT(e8, e6);
  EXPECT_LT(e6, e4);
  EXPECT_NEAR(e8, predicted8, 0.03);
  EXPECT_LT(std::fabs(e8), 0.10) << "at a = 8 the capsule itself agrees with the theory";
  EXPECT_LT(std::fabs(e_inf), 0.10);
  EXPECT_NEAR(r8.inclination, M_PI / 4, 3.0 * M_PI / 180.0);

  Case wide = nh4;
  wide.box_over_radius = 11.0;
  const Result rw = run(wide);
  std::printf("capsule shear long: confinement 2a/H = 0.286 -> 0.18 changes D by %+.2f %%\n", 100 * (rw.D / r4.D - 1));
  EXPECT_LT(rw.D, r4.D) << "confinement raises D";
  EXPECT_GT(rw.D, 0.93 * r4.D);

  const Case sk4{4.0, 3, 1.0, LBIB_MODEL_SKALAK, 0.0, 0.01, w0, w1};
  const Case sk6{6.0, 4, 1.5, LBIB_MODEL_SKALAK, 0.0, 0.01, w0, w1};
  const Result s4 = run(sk4), s6 = run(sk6);
  const double ratio = extrapolate(4, s4.D, 6, s6.D) / extrapolate(4, r4.D, 6, r6.D);
  const double ratio_theory = theory_D(LBIB_MODEL_SKALAK, 0.0, 1.0) / theory_D(LBIB_MODEL_NEO_HOOKEAN, 1.0, 1.0);
  std::printf("capsule shear long: D(Skalak C=0)/D(neo-Hookean) extrapolated %.4f, theory %.4f\n", ratio, ratio_theory);
  EXPECT_NEAR(ratio / ratio_theory, 1.0, 0.05);
}

}  // namespace
