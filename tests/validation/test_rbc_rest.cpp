// A red blood cell at rest: its reference shape must be an equilibrium of every
// membrane term and of the IBM coupling, a small perturbation must relax back to it,
// and the volume modulus must hold the volume against the IBM membrane's leak.
//
// Cell: lbib_mesh_add_rbc (Evans–Fung shape, axis z) of radius R = 4.5 Δx from the
// 642-vertex icosphere (mean edge 0.58 Δx), Skalak law with lattice moduli of the
// size Krüger-style IBM-LBM blood simulations use at this resolution: κS = 5e-3
// (Gs = κS/3), κα = 0.1 (C = 20), κB = 1e-3 (Helfrich κ/(Gs R²) ≈ 0.03), κV = 1,
// κA = 1; τ = 1, φ2, periodic box 16 × 16 × 10 (images 7 Δx apart), centre off the
// lattice nodes. Times: shear relaxation μR/Gs ≈ 450 steps, bending
// μR³/κ ≈ 1.8e4 steps.
//
// Measured (Release, this machine; the test prints them):
//  - At rest the model forces at the reference shape are 2.6e-16 (round-off), the
//    fluid stays at rest (node speeds 5e-17) and after 1e4 steps no node has moved
//    by one ulp: displacement 0, D and V unchanged to the last bit. So the leak at
//    exact rest is zero, with or without κV; there is nothing to show in 1e4 steps
//    and only the bounds are asserted (far tighter than the 0.05 Δx of the brief).
//  - A smooth perturbation (x, y stretched by 1 ± 0.01 and inflated by 0.2 %: largest
//    node offset 0.054 Δx after removing rigid motion, ΔV/V = +0.59 %) relaxes: after
//    1e4 steps the offset is 0.008 Δx, D is back within 1e-4, and with κV the volume
//    is within 2e-5 of V0 — it leaves through the IBM membrane, which is permeable
//    (see test_coarse_mesh.cpp), pushed by the κV pressure. Without κV the excess
//    volume stays: +0.53 % after 1e4 steps (only the weak global-area term pushes).
// Cost: 3 × 1e4 steps of 642 nodes in 2560 cells; the IBM dominates (≈ 1 µs per
// node and step). 26 s CPU (56 s wall on the shared machine) in Release.
// What this does not show: random node-scale noise is not a good perturbation here.
// Modes shorter than the stencil barely move the fluid and stay frozen (0.05 Δx of
// random noise keeps ≈ 10 % local area strain for 1e4 steps), and their prestress
// drives a steady leak without κV (−0.38 % per 1e4 steps, measured, against −5e-5
// with κV).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <vector>

#include "sim_fixture.hpp"

namespace {

using lbib_test::kSanitized;
using lbib_test::long_validation;
using lbib_test::Sim;
using Mat3 = std::array<std::array<double, 3>, 3>;

// 1e4 steps as the brief asks; under AddressSanitizer at -O1 (12× slower) the runs are
// shortened, which the exact-rest check does not depend on (the state is bit-static)
// and the relaxation has mostly done by 4000 steps (offset 0.0097, ΔV/V 3e-5 with κV).
constexpr int64_t kRestSteps = kSanitized ? 2000 : 10000;
constexpr int64_t kRelaxSteps = kSanitized ? 4000 : 10000;

constexpr double kR = 4.5;
constexpr int64_t kNx = 16, kNy = 16, kNz = 10;
constexpr double kCentre[3] = {7.67, 7.27, 4.61};

// Largest node offset between shapes a and b after the best rigid superposition
// (Kabsch: the rotation is the orthogonal polar factor of Σ (b − b̄)(a − ā)ᵀ,
// computed by Higham's iteration X ← (X + X⁻ᵀ)/2).
double shape_offset(const std::vector<double>& a, const std::vector<double>& b) {
  const size_t n = a.size() / 3;
  double ca[3] = {0, 0, 0}, cb[3] = {0, 0, 0};
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      ca[k] += a[3 * i + k] / double(n);
      cb[k] += b[3 * i + k] / double(n);
    }
  Mat3 X{};
  for (size_t i = 0; i < n; ++i)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) X[r][c] += (b[3 * i + r] - cb[r]) * (a[3 * i + c] - ca[c]);
  for (int it = 0; it < 100; ++it) {
    const double det = X[0][0] * (X[1][1] * X[2][2] - X[1][2] * X[2][1]) -
                       X[0][1] * (X[1][0] * X[2][2] - X[1][2] * X[2][0]) +
                       X[0][2] * (X[1][0] * X[2][1] - X[1][1] * X[2][0]);
    Mat3 invT;  // (X⁻¹)ᵀ = cofactor matrix / det
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        const int r1 = (r + 1) % 3, r2 = (r + 2) % 3, c1 = (c + 1) % 3, c2 = (c + 2) % 3;
        invT[r][c] = (X[r1][c1] * X[r2][c2] - X[r1][c2] * X[r2][c1]) / det;
      }
    double change = 0;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        const double next = 0.5 * (X[r][c] + invT[r][c]);
        change = std::max(change, std::fabs(next - X[r][c]));
        X[r][c] = next;
      }
    if (change < 1e-15) break;
  }
  double worst = 0;
  for (size_t i = 0; i < n; ++i) {
    double d2 = 0;
    for (int r = 0; r < 3; ++r) {
      double p = cb[r];
      for (int c = 0; c < 3; ++c) p += X[r][c] * (a[3 * i + c] - ca[c]);
      d2 += (p - b[3 * i + r]) * (p - b[3 * i + r]);
    }
    worst = std::max(worst, std::sqrt(d2));
  }
  return worst;
}

struct Cell {
  int32_t id = 0;
  int64_t nv = 0;
  std::vector<double> x0;  // reference (initial) positions
  double V0 = 0, D0 = 0;
};

Cell add_cell(lbib_sim* s, bool volume_modulus) {
  Cell c;
  EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_NUM_THREADS, 1), LBIB_OK);
  EXPECT_EQ(lbib_mesh_add_rbc(s, kCentre, kR, 3, &c.id), LBIB_OK) << lbib_last_error();
  EXPECT_EQ(lbib_mesh_set_int(s, c.id, LBIB_MESH_MODEL, LBIB_MODEL_SKALAK), LBIB_OK);
  EXPECT_EQ(lbib_mesh_set_real(s, c.id, LBIB_MESH_KS, 5e-3), LBIB_OK);
  EXPECT_EQ(lbib_mesh_set_real(s, c.id, LBIB_MESH_KALPHA, 0.1), LBIB_OK);
  EXPECT_EQ(lbib_mesh_set_real(s, c.id, LBIB_MESH_KB, 1e-3), LBIB_OK);
  EXPECT_EQ(lbib_mesh_set_real(s, c.id, LBIB_MESH_KV, volume_modulus ? 1.0 : 0.0), LBIB_OK);
  EXPECT_EQ(lbib_mesh_set_real(s, c.id, LBIB_MESH_KA, 1.0), LBIB_OK);
  lbib_mesh_get_size(s, c.id, &c.nv, nullptr);
  c.x0.resize(static_cast<size_t>(3 * c.nv));
  lbib_mesh_copy_positions(s, c.id, c.x0.data(), 3 * c.nv);
  lbib_mesh_get_real(s, c.id, LBIB_MESH_VOLUME, &c.V0);
  lbib_mesh_get_real(s, c.id, LBIB_MESH_TAYLOR_D, &c.D0);
  return c;
}

double max_abs(const std::vector<double>& v) {
  double m = 0;
  for (double q : v) m = std::max(m, std::fabs(q));
  return m;
}

// x → c + diag(1 + ε + δ, 1 − ε + δ, 1 + δ)(x − c)
std::vector<double> stretched(const std::vector<double>& x0, double eps, double delta) {
  std::vector<double> x = x0;
  const double f[3] = {1 + eps + delta, 1 - eps + delta, 1 + delta};
  for (size_t i = 0; i < x.size(); ++i) x[i] = kCentre[i % 3] + f[i % 3] * (x0[i] - kCentre[i % 3]);
  return x;
}

TEST(RbcRest, ReferenceShapeIsAnEquilibrium) {
  Sim s(kNx, kNy, kNz);
  const Cell c = add_cell(s, true);
  // Force scale: the model forces of a 1 % stretch.
  std::vector<double> F(static_cast<size_t>(3 * c.nv));
  LBIB_ASSERT_OK(lbib_mesh_set_positions(s, c.id, stretched(c.x0, 0.01, 0.0).data(), 3 * c.nv));
  LBIB_ASSERT_OK(lbib_mesh_eval_forces(s, c.id, F.data(), 3 * c.nv));
  const double scale = max_abs(F);
  LBIB_ASSERT_OK(lbib_mesh_set_positions(s, c.id, c.x0.data(), 3 * c.nv));
  LBIB_ASSERT_OK(lbib_mesh_eval_forces(s, c.id, F.data(), 3 * c.nv));
  const double rest = max_abs(F);
  std::printf("RBC at rest: max |F| at the reference %.2e (a 1 %% stretch gives %.2e)\n", rest, scale);
  // Every term (strain, bending, volume, area) is stress-free at its reference.
  EXPECT_LT(rest, 1e-10 * scale);

  LBIB_ASSERT_OK(lbib_sim_step(s, kRestSteps));
  std::vector<double> x(c.x0.size());
  LBIB_ASSERT_OK(lbib_mesh_copy_positions(s, c.id, x.data(), 3 * c.nv));
  double disp = 0;
  for (size_t i = 0; i < x.size(); ++i) disp = std::max(disp, std::fabs(x[i] - c.x0[i]));
  double V = 0, D = 0;
  lbib_mesh_get_real(s, c.id, LBIB_MESH_VOLUME, &V);
  lbib_mesh_get_real(s, c.id, LBIB_MESH_TAYLOR_D, &D);
  const double umax = max_abs(s.field(LBIB_FIELD_VELOCITY));
  std::printf("RBC at rest after %lld steps: max node displacement %.2e, D - D0 = %.2e, V/V0 - 1 = %.2e, max |u| %.2e\n",
              (long long)kRestSteps, disp, D - c.D0, V / c.V0 - 1, umax);
  EXPECT_LT(disp, 1e-9);
  EXPECT_LT(std::fabs(D - c.D0), 1e-12);
  EXPECT_LT(std::fabs(V / c.V0 - 1), 1e-12);
  EXPECT_LT(umax, 1e-12);
}

struct Relaxed {
  double offset0, offset, dD, dV0, dV, dV_max_late;
};

Relaxed relax(bool volume_modulus) {
  Sim s(kNx, kNy, kNz);
  const Cell c = add_cell(s, volume_modulus);
  const std::vector<double> xp = stretched(c.x0, 0.01, 0.002);
  EXPECT_EQ(lbib_mesh_set_positions(s, c.id, xp.data(), 3 * c.nv), LBIB_OK) << lbib_last_error();
  Relaxed r{};
  r.offset0 = shape_offset(c.x0, xp);
  double V = 0;
  lbib_mesh_get_real(s, c.id, LBIB_MESH_VOLUME, &V);
  r.dV0 = V / c.V0 - 1;
  for (int chunk = 0; chunk < 10; ++chunk) {
    EXPECT_EQ(lbib_sim_step(s, kRelaxSteps / 10), LBIB_OK) << lbib_last_error();
    lbib_mesh_get_real(s, c.id, LBIB_MESH_VOLUME, &V);
    if (chunk >= 4) r.dV_max_late = std::max(r.dV_max_late, std::fabs(V / c.V0 - 1));  // second half
  }
  std::vector<double> x(c.x0.size());
  lbib_mesh_copy_positions(s, c.id, x.data(), 3 * c.nv);
  r.offset = shape_offset(c.x0, x);
  double D = 0;
  lbib_mesh_get_real(s, c.id, LBIB_MESH_TAYLOR_D, &D);
  r.dD = D - c.D0;
  r.dV = V / c.V0 - 1;
  std::printf("RBC perturbed, kV %s: shape offset %.4f -> %.4f, D - D0 = %.1e, V/V0 - 1 = %+.2e -> %+.2e after %lld steps\n",
              volume_modulus ? "on " : "off", r.offset0, r.offset, r.dD, r.dV0, r.dV, (long long)kRelaxSteps);
  return r;
}

TEST(RbcRest, PerturbationRelaxesAndVolumeModulusHoldsVolume) {
  const Relaxed on = relax(true);
  // The shape returns (to 0.008 Δx of 0.054), D with it.
  EXPECT_LT(on.offset, 0.05);
  EXPECT_LT(on.offset, 0.25 * on.offset0);
  EXPECT_LT(std::fabs(on.dD), 1e-3);
  // κV brings the +0.59 % back: the volume is within 0.1 % of V0 over the second half
  // of the run (from step 5000 on).
  EXPECT_LT(on.dV_max_late, 1e-3);

  // (Without κV the cell stays inflated, so its D stays off too: −2.9e-3 measured.)
  const Relaxed off = relax(false);
  // Without κV the IBM membrane keeps most of the excess volume: the restoring
  // comes from the volume modulus, not from the flow.
  EXPECT_GT(off.dV, 0.5 * off.dV0);
  EXPECT_GT(std::fabs(off.dV), 10.0 * std::fabs(on.dV));
}

}  // namespace
