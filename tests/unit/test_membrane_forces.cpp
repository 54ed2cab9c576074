// Membrane forces: exact gradients of the discrete energies, momentum balance,
// rigid-motion invariance, and the continuum strain laws under uniform inflation.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "error.hpp"
#include "membrane/membrane.hpp"

namespace lbib::membrane {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

// A k = 2 icosphere of radius 3 centred off the origin, vertices moved randomly by up
// to 15 % of the mean edge length (the reference), and a current shape obtained from
// it by an anisotropic stretch, a rotation and another random perturbation.
struct Shapes {
  TriMesh ref;
  std::vector<double> cur;
};

Shapes random_shapes(unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double c[3] = {4.0, -2.0, 7.0};
  Shapes s;
  s.ref = icosphere(c, 3.0, 2);
  const double h = 3.0 * 0.3;  // ~ mean edge length of k = 2 at R = 3
  for (double& v : s.ref.x) v += 0.15 * h * u(rng);
  s.cur = s.ref.x;
  const double st[3] = {1.25, 0.85, 1.1};
  const double ang = 0.4, ca = std::cos(ang), sa = std::sin(ang);
  for (size_t i = 0; i < s.cur.size(); i += 3) {
    double p[3];
    for (int k = 0; k < 3; ++k) p[k] = st[k] * (s.ref.x[i + k] - c[k]);
    s.cur[i] = c[0] + ca * p[0] - sa * p[1] + 0.1 * h * u(rng);
    s.cur[i + 1] = c[1] + sa * p[0] + ca * p[1] + 0.1 * h * u(rng);
    s.cur[i + 2] = c[2] + p[2] + 0.1 * h * u(rng);
  }
  return s;
}

struct Case {
  const char* name;
  Moduli m;
};

std::vector<Case> all_cases() {
  std::vector<Case> cs;
  Moduli m;
  m.law = StrainLaw::Skalak;
  m.ks = 0.7;
  cs.push_back({"Skalak ks", m});
  m.ks = 0;
  m.kalpha = 5.0;
  cs.push_back({"Skalak kalpha", m});
  m.ks = 0.7;
  cs.push_back({"Skalak ks+kalpha", m});
  m = Moduli{};
  m.law = StrainLaw::NeoHookean;
  m.ks = 0.7;
  cs.push_back({"neo-Hookean", m});
  m = Moduli{};
  m.kb = 0.3;
  cs.push_back({"bending", m});
  m = Moduli{};
  m.kv = 2.0;
  cs.push_back({"volume", m});
  m = Moduli{};
  m.ka = 1.5;
  cs.push_back({"area", m});
  m = Moduli{StrainLaw::Skalak, 0.7, 5.0, 0.3, 2.0, 1.5};
  cs.push_back({"all terms", m});
  return cs;
}

std::vector<double> forces(const Membrane& mem, const std::vector<double>& x) {
  std::vector<double> F(x.size(), 0.0);
  mem.add_forces(x.data(), F.data());
  return F;
}

// F = −∇E, compared with the central finite difference of E at every coordinate.
TEST(MembraneForces, AreTheExactGradientOfTheEnergy) {
  const Shapes s = random_shapes(12345);
  for (const Case& c : all_cases()) {
    Membrane mem(s.ref);
    mem.set_moduli(c.m);
    const std::vector<double> F = forces(mem, s.cur);
    std::vector<double> x = s.cur;
    double fmax = 0, errmax = 0;
    const double h = 1e-5;  // positions are O(1..10): truncation ~h², round-off ~eps/h
    for (size_t i = 0; i < x.size(); ++i) {
      const double x0 = x[i];
      x[i] = x0 + h;
      const double ep = mem.energies(x.data()).total();
      x[i] = x0 - h;
      const double em = mem.energies(x.data()).total();
      x[i] = x0;
      const double fd = -(ep - em) / (2 * h);
      fmax = std::max(fmax, std::fabs(F[i]));
      errmax = std::max(errmax, std::fabs(F[i] - fd));
    }
    EXPECT_GT(fmax, 1e-3) << c.name << ": the shape must be stressed for the test to mean anything";
    EXPECT_LT(errmax / fmax, 1e-6) << c.name;
  }
}

// Near-folded hinges: a flattened tetrahedron has dihedral angles close to π (the base
// edges) and close to 0 (the side edges); the bending force stays the exact gradient.
TEST(MembraneForces, BendingGradientNearZeroAndPi) {
  TriMesh tet;
  tet.x = {0, 0, 0, 1, 0, 0, 0.5, 0.9, 0, 0.5, 0.3, 0.8};
  tet.tri = {0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2};
  ASSERT_FALSE(validate_surface(tet));
  Membrane mem(tet);
  Moduli m;
  m.kb = 1.0;
  mem.set_moduli(m);
  for (double height : {1e-2, 1e-3}) {
    std::vector<double> x = tet.x;
    x[11] = height;  // apex almost in the base plane
    x[9] = 0.45;
    const std::vector<double> F = forces(mem, x);
    double fmax = 0, errmax = 0;
    const double h = 1e-7;
    for (size_t i = 0; i < x.size(); ++i) {
      const double x0 = x[i];
      x[i] = x0 + h;
      const double ep = mem.energies(x.data()).bending;
      x[i] = x0 - h;
      const double em = mem.energies(x.data()).bending;
      x[i] = x0;
      fmax = std::max(fmax, std::fabs(F[i]));
      errmax = std::max(errmax, std::fabs(F[i] + (ep - em) / (2 * h)));
    }
    EXPECT_GT(fmax, 0.1);
    EXPECT_LT(errmax / fmax, 1e-6) << "height " << height;
  }
}

// Rigid-motion invariance of every term: the internal forces sum to zero force and
// zero torque about any point, to round-off.
TEST(MembraneForces, SumToZeroForceAndTorque) {
  const Shapes s = random_shapes(777);
  for (const Case& c : all_cases()) {
    Membrane mem(s.ref);
    mem.set_moduli(c.m);
    const std::vector<double> F = forces(mem, s.cur);
    double sf[3] = {0, 0, 0}, st[3] = {0, 0, 0}, fabs_sum = 0, tabs_sum = 0;
    for (size_t i = 0; i < F.size(); i += 3) {
      const double* x = &s.cur[i];
      const double* f = &F[i];
      for (int k = 0; k < 3; ++k) sf[k] += f[k];
      st[0] += x[1] * f[2] - x[2] * f[1];
      st[1] += x[2] * f[0] - x[0] * f[2];
      st[2] += x[0] * f[1] - x[1] * f[0];
      const double fn = std::hypot(f[0], f[1], f[2]);
      fabs_sum += fn;
      tabs_sum += fn * std::hypot(x[0], x[1], x[2]);
    }
    for (int k = 0; k < 3; ++k) {
      EXPECT_LT(std::fabs(sf[k]), 1e-13 * fabs_sum) << c.name;
      EXPECT_LT(std::fabs(st[k]), 1e-13 * tabs_sum) << c.name;
    }
  }
}

// The reference shape moved rigidly (rotation about an oblique axis plus translation)
// is stress-free: zero energy and zero force for every term.
TEST(MembraneForces, RigidMotionOfTheReferenceIsForceFree) {
  const Shapes s = random_shapes(99);
  // rotation by 1 rad about (1, 2, 2)/3 (Rodrigues)
  const double n[3] = {1.0 / 3, 2.0 / 3, 2.0 / 3}, th = 1.0;
  const double c = std::cos(th), si = std::sin(th);
  double R[3][3];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R[i][j] = (i == j ? c : 0.0) + (1 - c) * n[i] * n[j];
  R[0][1] -= si * n[2];
  R[0][2] += si * n[1];
  R[1][0] += si * n[2];
  R[1][2] -= si * n[0];
  R[2][0] -= si * n[1];
  R[2][1] += si * n[0];
  std::vector<double> x(s.ref.x.size());
  for (size_t i = 0; i < x.size(); i += 3)
    for (int k = 0; k < 3; ++k)
      x[i + k] = 10.0 * (k + 1) + R[k][0] * s.ref.x[i] + R[k][1] * s.ref.x[i + 1] +
                 R[k][2] * s.ref.x[i + 2];
  for (const Case& cs : all_cases()) {
    Membrane mem(s.ref);
    mem.set_moduli(cs.m);
    // Force scale of the term at a 10 % anisotropic deformation, to give "zero" a
    // meaning (a uniform dilation would leave the dihedral angles unchanged).
    std::vector<double> y = s.ref.x;
    for (size_t i = 0; i < y.size(); ++i) y[i] *= 1.0 + 0.1 * static_cast<double>(i % 3);
    double scale = 0;
    for (double f : forces(mem, y)) scale = std::max(scale, std::fabs(f));
    const double energy_scale = mem.energies(y.data()).total();
    ASSERT_GT(scale, 0.0) << cs.name;
    const Energies e = mem.energies(x.data());
    EXPECT_LT(std::fabs(e.total()), 1e-12 * energy_scale) << cs.name;
    for (double f : forces(mem, x)) EXPECT_LT(std::fabs(f), 1e-10 * scale) << cs.name;
  }
}

// The strain energy of a general deformation, computed independently: each triangle
// rotated into its own plane, F = D D0⁻¹ (2×2), λ1², λ2² the eigenvalues of FᵀF, and
// w from the laws written in λ. Checks the frame-free tr(G0⁻¹G) form of the library.
TEST(MembraneForces, StrainEnergyMatchesPrincipalStretches) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-0.25, 0.25);
  TriMesh tet;
  tet.x = {0, 0, 0, 1, 0, 0, 0.5, 0.9, 0, 0.5, 0.3, 0.8};
  tet.tri = {0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2};
  for (double& v : tet.x) v += u(rng);
  ASSERT_FALSE(validate_surface(tet));
  std::vector<double> x = tet.x;
  for (size_t i = 0; i < x.size(); ++i) x[i] = (1.0 + 0.3 * (i % 3)) * x[i] + u(rng);
  auto local2d = [](const double* a, const double* b, const double* c, double D[2][2]) {
    double e1[3], e2[3];
    for (int k = 0; k < 3; ++k) {
      e1[k] = b[k] - a[k];
      e2[k] = c[k] - a[k];
    }
    const double l1 = std::hypot(e1[0], e1[1], e1[2]);
    const double t[3] = {e1[0] / l1, e1[1] / l1, e1[2] / l1};
    const double p = e2[0] * t[0] + e2[1] * t[1] + e2[2] * t[2];
    const double q = std::hypot(e2[0] - p * t[0], e2[1] - p * t[1], e2[2] - p * t[2]);
    D[0][0] = l1;  // columns: the two edges in the frame (t, in-plane normal to t)
    D[1][0] = 0;
    D[0][1] = p;
    D[1][1] = q;
  };
  const double ks = 0.9, kal = 3.0;
  double e_sk = 0, e_nh = 0;
  for (int t = 0; t < 4; ++t) {
    const int32_t* v = &tet.tri[3 * t];
    double D0[2][2], D[2][2];
    local2d(&tet.x[3 * v[0]], &tet.x[3 * v[1]], &tet.x[3 * v[2]], D0);
    local2d(&x[3 * v[0]], &x[3 * v[1]], &x[3 * v[2]], D);
    const double det0 = D0[0][0] * D0[1][1] - D0[0][1] * D0[1][0];
    const double inv[2][2] = {{D0[1][1] / det0, -D0[0][1] / det0},
                              {-D0[1][0] / det0, D0[0][0] / det0}};
    double F[2][2];
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j) F[i][j] = D[i][0] * inv[0][j] + D[i][1] * inv[1][j];
    // C = FᵀF, eigenvalues λ1², λ2²
    const double c11 = F[0][0] * F[0][0] + F[1][0] * F[1][0];
    const double c12 = F[0][0] * F[0][1] + F[1][0] * F[1][1];
    const double c22 = F[0][1] * F[0][1] + F[1][1] * F[1][1];
    const double mean = 0.5 * (c11 + c22), dev = std::hypot(0.5 * (c11 - c22), c12);
    const double l1s = mean + dev, l2s = mean - dev;
    const double I1 = l1s + l2s - 2, I2 = l1s * l2s - 1;
    const double A0 = 0.5 * det0;
    e_sk += A0 * (ks / 12 * (I1 * I1 + 2 * I1 - 2 * I2) + kal / 12 * I2 * I2);
    e_nh += A0 * (ks / 3 / 2 * (l1s + l2s + 1 / (l1s * l2s) - 3));
  }
  Membrane mem(tet);
  mem.set_moduli(Moduli{StrainLaw::Skalak, ks, kal, 0, 0, 0});
  EXPECT_NEAR(mem.energies(x.data()).strain, e_sk, 1e-12 * e_sk);
  mem.set_moduli(Moduli{StrainLaw::NeoHookean, ks, kal, 0, 0, 0});
  EXPECT_NEAR(mem.energies(x.data()).strain, e_nh, 1e-12 * e_nh);
  EXPECT_GT(e_sk, 0.01);
}

// ---------------------------------------------------------------- uniform inflation
//
// A sphere R0 inflated to R = λR0 stretches every triangle of the (inscribed) mesh by
// λ in every direction, so the discrete energy is exactly A_mesh·w(λ, λ), A_mesh the
// mesh's reference area: its only difference from the continuum 4πR0² w(λ, λ) is the
// area deficit of the inscribed polyhedron, ε_A = 1 − A_mesh/(4πR0²) (0.12 % at
// k = 4, O(h²)).
//
// Pressure: the isotropic tension (force per current length) is T = (1/λ) ∂w/∂λ1 at
// λ1 = λ2 = λ, and Laplace gives P = 2T/R. Virtual work on the discrete energy with
// every vertex on the sphere gives Σ F_i·r̂_i = −A_mesh·2 ∂w/∂λ1 / R0, hence
// Σ|F_i·r̂_i| / (4πR²) = (1 − ε_A)·2T/R: the same bound. With
//   Skalak:      T = κS/3 (λ² − 1) + κα/3 λ² (λ⁴ − 1)
//   neo-Hookean: T = κS/3 (1 − λ⁻⁶)
// (w written in λ1, λ2 and differentiated; the test also checks these against a
// finite difference of w(λ, λ)).
struct Law {
  const char* name;
  Moduli m;
  double (*w)(double ks, double kal, double l1, double l2);
  double (*T)(double ks, double kal, double l);
};

double w_skalak(double ks, double kal, double l1, double l2) {
  const double I1 = l1 * l1 + l2 * l2 - 2, I2 = l1 * l1 * l2 * l2 - 1;
  return ks / 12 * (I1 * I1 + 2 * I1 - 2 * I2) + kal / 12 * I2 * I2;
}
double t_skalak(double ks, double kal, double l) {
  return ks / 3 * (l * l - 1) + kal / 3 * l * l * (std::pow(l, 4) - 1);
}
double w_nh(double ks, double, double l1, double l2) {
  return ks / 6 * (l1 * l1 + l2 * l2 + 1 / (l1 * l1 * l2 * l2) - 3);
}
double t_nh(double ks, double, double l) { return ks / 3 * (1 - std::pow(l, -6)); }

TEST(MembraneInflation, EnergyAndPressureJumpMatchTheContinuumLaws) {
  const double R0 = 5.0, ks = 0.01, kal = 0.5;
  const double c[3] = {20, 21, 22};
  const TriMesh sphere = icosphere(c, R0, 4);
  const double amesh = surface_area(sphere, sphere.x.data());
  const double eps_a = 1 - amesh / (4 * kPi * R0 * R0);
  EXPECT_GT(eps_a, 0.0);
  EXPECT_LT(eps_a, 2e-3);  // k = 4
  const Law laws[] = {
      {"Skalak", Moduli{StrainLaw::Skalak, ks, kal, 0, 0, 0}, w_skalak, t_skalak},
      {"neo-Hookean", Moduli{StrainLaw::NeoHookean, ks, 0, 0, 0, 0}, w_nh, t_nh},
  };
  for (const Law& law : laws) {
    Membrane mem(sphere);
    mem.set_moduli(law.m);
    for (double lam : {1.05, 1.1, 1.2}) {
      // T from a central difference of the continuum w, as a check of the formulas
      const double dl = 1e-6;
      const double t_fd =
          (law.w(ks, kal, lam + dl, lam) - law.w(ks, kal, lam - dl, lam)) / (2 * dl) / lam;
      const double T = law.T(ks, kal, lam);
      ASSERT_NEAR(t_fd, T, 1e-7 * T) << law.name;

      std::vector<double> x = sphere.x;
      for (size_t i = 0; i < x.size(); ++i) x[i] = c[i % 3] + lam * (x[i] - c[i % 3]);
      const double e = mem.energies(x.data()).strain;
      const double e_cont = 4 * kPi * R0 * R0 * law.w(ks, kal, lam, lam);
      EXPECT_NEAR(e, amesh * law.w(ks, kal, lam, lam), 1e-12 * e) << law.name << " λ = " << lam;
      EXPECT_LE(std::fabs(e / e_cont - 1), eps_a + 1e-12) << law.name << " λ = " << lam;

      const std::vector<double> F = forces(mem, x);
      double sum = 0, sum_abs = 0, tangential = 0;
      for (size_t i = 0; i < x.size(); i += 3) {
        double r[3];
        for (int k = 0; k < 3; ++k) r[k] = x[i + k] - c[k];
        const double rn = std::hypot(r[0], r[1], r[2]);
        const double fr = (F[i] * r[0] + F[i + 1] * r[1] + F[i + 2] * r[2]) / rn;
        sum += fr;
        sum_abs += std::fabs(fr);
        tangential =
            std::max(tangential, std::sqrt(std::max(0.0, F[i] * F[i] + F[i + 1] * F[i + 1] +
                                                             F[i + 2] * F[i + 2] - fr * fr)));
      }
      const double R = lam * R0;
      const double p_mesh = sum_abs / (4 * kPi * R * R), p_laplace = 2 * T / R;
      EXPECT_LT(sum, 0.0) << "an inflated membrane pulls inwards";
      EXPECT_NEAR(sum_abs, -sum, 1e-12 * sum_abs) << "every vertex is pulled inwards";
      EXPECT_NEAR(p_mesh / p_laplace, 1 - eps_a, 1e-9) << law.name << " λ = " << lam;
      EXPECT_LT(std::fabs(p_mesh / p_laplace - 1), 2e-3) << law.name << " λ = " << lam;
      RecordProperty(std::string(law.name) + "_lambda_" + std::to_string(lam) + "_pressure_rel_err",
                     std::to_string(p_mesh / p_laplace - 1));
    }
  }
}

// ---------------------------------------------------------------- a plain reference
//
// add_forces written straight from the energies of membrane.hpp, in long double:
// one loop over the triangles (strain, volume, area), one over the edges (bending),
// no blocks, no caches, no fused terms. The library's kernel regroups all of this
// (passes over triangles only, bending from each triangle's side, volume and area
// sharing their cross products, AVX-512 moves); it must agree to round-off.
using LD = long double;
struct V3 {
  LD x, y, z;
};
V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
V3 operator*(LD s, V3 a) { return {s * a.x, s * a.y, s * a.z}; }
LD dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
V3 cross(V3 a, V3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

V3 vertex(const std::vector<double>& x, int32_t i) {
  const size_t k = 3 * static_cast<size_t>(i);
  return {x[k], x[k + 1], x[k + 2]};
}

// Signed dihedral angle of hinge (a, b; c, d) as in the header.
LD dihedral_angle(V3 a, V3 b, V3 c, V3 d) {
  const V3 e = b - a, N1 = cross(e, c - a), N2 = cross(d - a, e);
  const LD L = std::sqrt(dot(e, e)), R = std::sqrt(dot(N1, N1) * dot(N2, N2));
  return std::atan2(dot(cross(N1, N2), e) / (R * L), dot(N1, N2) / R);
}

std::vector<double> plain_forces(const TriMesh& ref, const Moduli& m,
                                 const std::vector<double>& x) {
  const size_t nv = ref.x.size() / 3, nt = ref.tri.size() / 3;
  std::vector<V3> F(nv, V3{0, 0, 0});
  const int32_t* tri = ref.tri.data();
  if (m.law != StrainLaw::None) {
    for (size_t t = 0; t < nt; ++t) {
      const int32_t ia = tri[3 * t], ib = tri[3 * t + 1], ic = tri[3 * t + 2];
      const V3 E1 = vertex(ref.x, ib) - vertex(ref.x, ia),
               E2 = vertex(ref.x, ic) - vertex(ref.x, ia);
      const V3 e1 = vertex(x, ib) - vertex(x, ia), e2 = vertex(x, ic) - vertex(x, ia);
      const LD g11 = dot(E1, E1), g12 = dot(E1, E2), g22 = dot(E2, E2),
               det0 = g11 * g22 - g12 * g12;
      const LD H11 = g22 / det0, H12 = -g12 / det0, H22 = g11 / det0, A0 = std::sqrt(det0) / 2;
      const LD a = dot(e1, e1), b = dot(e1, e2), c = dot(e2, e2);
      const LD I1 = H11 * a + 2 * H12 * b + H22 * c - 2, I2 = (a * c - b * b) / det0 - 1;
      LD w1, w2;  // ∂w/∂I1, ∂w/∂I2
      if (m.law == StrainLaw::Skalak) {
        w1 = m.ks / 12 * (2 * I1 + 2);
        w2 = -m.ks / 6 + m.kalpha / 6 * I2;
      } else {
        w1 = m.ks / 6;
        w2 = -m.ks / 6 / ((1 + I2) * (1 + I2));
      }
      // ∂I1/∂e1 = 2(H11 e1 + H12 e2), ∂I2/∂e1 = 2(c e1 − b e2)/det0, and for e2
      const V3 g1 = A0 * (w1 * (2 * (H11 * e1 + H12 * e2)) + w2 * ((2 / det0) * (c * e1 - b * e2)));
      const V3 g2 = A0 * (w1 * (2 * (H12 * e1 + H22 * e2)) + w2 * ((2 / det0) * (a * e2 - b * e1)));
      F[ia] = F[ia] + g1 + g2;
      F[ib] = F[ib] - g1;
      F[ic] = F[ic] - g2;
    }
  }
  if (m.kv > 0 || m.ka > 0) {
    LD V = 0, A = 0, V0 = 0, A0 = 0;
    for (size_t t = 0; t < nt; ++t) {
      const int32_t ia = tri[3 * t], ib = tri[3 * t + 1], ic = tri[3 * t + 2];
      const V3 a = vertex(x, ia), b = vertex(x, ib), c = vertex(x, ic);
      const V3 ra = vertex(ref.x, ia), rb = vertex(ref.x, ib), rc = vertex(ref.x, ic);
      V += dot(a, cross(b, c)) / 6;
      V0 += dot(ra, cross(rb, rc)) / 6;
      const V3 N = cross(b - a, c - a), N0 = cross(rb - ra, rc - ra);
      A += std::sqrt(dot(N, N)) / 2;
      A0 += std::sqrt(dot(N0, N0)) / 2;
    }
    const LD dv = m.kv * (V - V0) / V0, da = m.ka * (A - A0) / A0;  // dE/dV, dE/dA
    for (size_t t = 0; t < nt; ++t) {
      const int32_t id[3] = {tri[3 * t], tri[3 * t + 1], tri[3 * t + 2]};
      const V3 p[3] = {vertex(x, id[0]), vertex(x, id[1]), vertex(x, id[2])};
      const V3 N = cross(p[1] - p[0], p[2] - p[0]);
      const V3 n = (1 / std::sqrt(dot(N, N))) * N;
      for (int j = 0; j < 3; ++j) {
        const V3 b = p[(j + 1) % 3], c = p[(j + 2) % 3];
        // ∂V/∂x_j = (1/6) x_{j+1} × x_{j+2}, ∂A/∂x_j = (1/2) n̂ × (x_{j+2} − x_{j+1})
        if (m.kv > 0) F[id[j]] = F[id[j]] - (dv / 6) * cross(b, c);
        if (m.ka > 0) F[id[j]] = F[id[j]] - (da / 2) * cross(n, c - b);
      }
    }
  }
  if (m.kb > 0) {
    // each edge once, from the triangle that traverses it a → b with a < b
    std::map<std::pair<int32_t, int32_t>, int32_t> third;  // directed edge → opposite vertex
    for (size_t t = 0; t < nt; ++t)
      for (int k = 0; k < 3; ++k)
        third[{tri[3 * t + k], tri[3 * t + (k + 1) % 3]}] = tri[3 * t + (k + 2) % 3];
    for (const auto& [ab, ic] : third) {
      const auto [ia, ib] = ab;
      if (ia > ib) continue;
      const int32_t id = third.at({ib, ia});
      const LD th0 = dihedral_angle(vertex(ref.x, ia), vertex(ref.x, ib), vertex(ref.x, ic),
                                    vertex(ref.x, id));
      const V3 a = vertex(x, ia), b = vertex(x, ib), c = vertex(x, ic), d = vertex(x, id);
      const LD s = m.kb * std::sin(dihedral_angle(a, b, c, d) - th0);  // dE/dθ
      const V3 e = b - a, u = c - a, w = d - a, N1 = cross(e, u), N2 = cross(w, e);
      const LD L = std::sqrt(dot(e, e)), n1 = dot(N1, N1), n2 = dot(N2, N2);
      // ∂θ/∂x (Bridson et al. 2003)
      const V3 dc = (-L / n1) * N1, dd = (-L / n2) * N2;
      const V3 da = ((L * L - dot(u, e)) / (L * n1)) * N1 + ((L * L - dot(w, e)) / (L * n2)) * N2;
      const V3 db = (dot(u, e) / (L * n1)) * N1 + (dot(w, e) / (L * n2)) * N2;
      F[ia] = F[ia] - s * da;
      F[ib] = F[ib] - s * db;
      F[ic] = F[ic] - s * dc;
      F[id] = F[id] - s * dd;
    }
  }
  std::vector<double> out(3 * nv);
  for (size_t i = 0; i < nv; ++i) {
    out[3 * i] = static_cast<double>(F[i].x);
    out[3 * i + 1] = static_cast<double>(F[i].y);
    out[3 * i + 2] = static_cast<double>(F[i].z);
  }
  return out;
}

// A 642-vertex RBC (the suspension benchmark's mesh) stretched, sheared, rotated and
// perturbed by 5 % of the edge length, so that every term is well away from rest.
Shapes deformed_rbc(unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double c[3] = {11.6, 11.3, 7.7};
  Shapes s;
  s.ref = rbc(c, 6.0, 3);
  const double h = 6.0 * 0.17;  // ~ mean edge length at k = 3
  s.cur = s.ref.x;
  const double ang = 0.7, ca = std::cos(ang), sa = std::sin(ang);
  for (size_t i = 0; i < s.cur.size(); i += 3) {
    const double p[3] = {1.15 * (s.ref.x[i] - c[0]), 0.9 * (s.ref.x[i + 1] - c[1]),
                         s.ref.x[i + 2] - c[2] + 0.2 * (s.ref.x[i] - c[0])};
    s.cur[i] = c[0] + ca * p[0] - sa * p[2] + 0.05 * h * u(rng);
    s.cur[i + 1] = c[1] + p[1] + 0.05 * h * u(rng);
    s.cur[i + 2] = c[2] + sa * p[0] + ca * p[2] + 0.05 * h * u(rng);
  }
  return s;
}

double max_abs(const std::vector<double>& v) {
  double m = 0;
  for (double f : v) m = std::max(m, std::fabs(f));
  return m;
}

void expect_matches_plain(const Shapes& s, const char* mesh) {
  for (const Case& c : all_cases()) {
    Membrane mem(s.ref);
    mem.set_moduli(c.m);
    const std::vector<double> F = forces(mem, s.cur), P = plain_forces(s.ref, c.m, s.cur);
    double err = 0;
    for (size_t i = 0; i < F.size(); ++i) err = std::max(err, std::fabs(F[i] - P[i]));
    const double fmax = max_abs(P);
    EXPECT_GT(fmax, 1e-4) << mesh << ", " << c.name << ": the shape must be stressed";
    EXPECT_LT(err, 1e-12 * fmax) << mesh << ", " << c.name;
    char rel[32];
    std::snprintf(rel, sizeof rel, "%.2e", err / fmax);
    ::testing::Test::RecordProperty(std::string(mesh) + " " + c.name + " rel_err", rel);
  }
}

TEST(MembraneForces, MatchAPlainPerTriangleAndPerEdgeImplementation) {
  expect_matches_plain(deformed_rbc(2024), "RBC 642");
  // 20 triangles: the blocks' ends (not whole groups of 8) take the scalar loops
  Shapes ico;
  const double c[3] = {1.0, -2.0, 0.5};
  ico.ref = icosphere(c, 2.0, 0);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.15, 0.15);
  for (double& v : ico.ref.x) v += u(rng);
  ico.cur = ico.ref.x;
  for (size_t i = 0; i < ico.cur.size(); ++i)
    ico.cur[i] = (1.0 + 0.1 * (i % 3)) * ico.cur[i] + u(rng);
  expect_matches_plain(ico, "icosahedron");
}

// Same bits every call: twice in a row, from another thread (its own scratch), and
// after the scratch served a larger mesh in between.
TEST(MembraneForces, AreBitIdenticalFromCallToCall) {
  const Shapes s = deformed_rbc(99);
  Membrane mem(s.ref);
  mem.set_moduli(Moduli{StrainLaw::Skalak, 0.7, 5.0, 0.3, 2.0, 1.5});
  const std::vector<double> F1 = forces(mem, s.cur), F2 = forces(mem, s.cur);
  std::vector<double> F3;
  std::thread th([&] { F3 = forces(mem, s.cur); });
  th.join();
  const double c[3] = {0, 0, 0};
  const TriMesh big = rbc(c, 6.0, 4);
  Membrane other(big);
  other.set_moduli(Moduli{StrainLaw::NeoHookean, 0.5, 0, 0.2, 1.0, 1.0});
  std::vector<double> y = big.x;
  for (double& v : y) v *= 1.05;
  forces(other, y);
  const std::vector<double> F4 = forces(mem, s.cur);
  const size_t bytes = F1.size() * sizeof(double);
  EXPECT_EQ(std::memcmp(F1.data(), F2.data(), bytes), 0);
  EXPECT_EQ(std::memcmp(F1.data(), F3.data(), bytes), 0);
  EXPECT_EQ(std::memcmp(F1.data(), F4.data(), bytes), 0);
}

// ---------------------------------------------------------------- the API

TEST(Membrane, ZeroModuliDoNoWork) {
  const Shapes s = random_shapes(3);
  Membrane mem(s.ref);
  EXPECT_FALSE(mem.active());
  std::vector<double> F(s.cur.size(), 1.25);
  mem.add_forces(s.cur.data(), F.data());
  for (double f : F) EXPECT_EQ(f, 1.25);
  EXPECT_EQ(mem.energies(s.cur.data()).total(), 0.0);
  // A modulus without its law is ignored.
  mem.set_moduli(Moduli{StrainLaw::None, 1.0, 1.0, 0, 0, 0});
  EXPECT_FALSE(mem.active());
  mem.set_moduli(Moduli{StrainLaw::NeoHookean, 0.0, 1.0, 0, 0, 0});  // κα unused by NH
  EXPECT_FALSE(mem.active());
  mem.add_forces(s.cur.data(), F.data());
  for (double f : F) EXPECT_EQ(f, 1.25);
  mem.set_moduli(Moduli{StrainLaw::None, 0, 0, 1.0, 0, 0});
  EXPECT_TRUE(mem.active());
}

TEST(Membrane, AddForcesAccumulates) {
  const Shapes s = random_shapes(4);
  Membrane mem(s.ref);
  mem.set_moduli(Moduli{StrainLaw::Skalak, 0.7, 5.0, 0.3, 2.0, 1.5});
  const std::vector<double> F = forces(mem, s.cur);
  std::vector<double> G(F.size(), 2.0);
  mem.add_forces(s.cur.data(), G.data());
  double fmax = 0;
  for (double f : F) fmax = std::max(fmax, std::fabs(f));
  for (size_t i = 0; i < F.size(); ++i) EXPECT_NEAR(G[i], F[i] + 2.0, 1e-14 * (fmax + 2.0));
}

TEST(Membrane, SetReferenceChangesTheStressFreeShape) {
  const Shapes s = random_shapes(8);
  Membrane mem(s.ref);
  mem.set_moduli(Moduli{StrainLaw::NeoHookean, 0.7, 0, 0.3, 2.0, 1.5});
  EXPECT_GT(mem.energies(s.cur.data()).total(), 1e-3);
  mem.set_reference(s.cur.data());
  EXPECT_LT(std::fabs(mem.energies(s.cur.data()).total()), 1e-13);
  EXPECT_NEAR(mem.reference_volume(), enclosed_volume(s.ref, s.cur.data()),
              1e-12 * mem.reference_volume());
  std::vector<double> bad = s.cur;
  bad[7] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(mem.set_reference(bad.data()), Error);
  EXPECT_LT(std::fabs(mem.energies(s.cur.data()).total()), 1e-13)
      << "a refused reference changes nothing";
}

// Cells of one type read one copy of the reference data: a membrane made by
// sharing_reference() computes with the other's data, and set_reference() on either
// gives that one a copy of its own (copy on write) and leaves the other alone.
TEST(Membrane, SharedReferenceIsReadNotCopiedAndSetReferenceUnshares) {
  const Shapes s = random_shapes(9);
  const Moduli all{StrainLaw::Skalak, 0.7, 5.0, 0.3, 2.0, 1.5};
  Membrane a(s.ref);
  a.set_moduli(all);
  Membrane b = Membrane::sharing_reference(a);
  EXPECT_TRUE(b.shares_reference_with(a));
  EXPECT_FALSE(b.active()) << "a sharer starts without moduli";
  b.set_moduli(all);
  const std::vector<double> Fa = forces(a, s.cur);
  EXPECT_EQ(forces(b, s.cur), Fa);

  // b's own reference: b computes as a fresh membrane of that reference, a as before
  std::vector<double> ref2 = s.cur;
  for (size_t i = 0; i < ref2.size(); ++i) ref2[i] += 0.02 * std::sin(double(i));
  b.set_reference(ref2.data());
  EXPECT_FALSE(b.shares_reference_with(a));
  Membrane fresh(TriMesh{ref2, s.ref.tri});
  fresh.set_moduli(all);
  EXPECT_EQ(forces(b, s.cur), forces(fresh, s.cur));
  EXPECT_EQ(forces(a, s.cur), Fa) << "set_reference of a sharer changed the other";
  EXPECT_EQ(b.reference_volume(), fresh.reference_volume());

  // set_reference_shared: back to a's data; refused for other triangles
  Membrane c(TriMesh{ref2, s.ref.tri});
  c.set_moduli(all);
  c.set_reference_shared(a);
  EXPECT_TRUE(c.shares_reference_with(a));
  EXPECT_EQ(forces(c, s.cur), Fa);
  TriMesh other = icosphere(std::vector<double>{0, 0, 0}.data(), 3.0, 1);
  Membrane d(other);
  EXPECT_THROW(d.set_reference_shared(a), Error);
  EXPECT_EQ(d.topology().x, other.x) << "a refused set_reference_shared changes nothing";

  // has_reference: bitwise, with the fingerprint as a filter only
  const uint64_t fp = Membrane::fingerprint(s.ref.tri, s.ref.x);
  EXPECT_TRUE(a.has_reference(s.ref.tri, s.ref.x, fp));
  std::vector<double> x1 = s.ref.x;
  x1[5] = std::nextafter(x1[5], 1e300);
  EXPECT_NE(Membrane::fingerprint(s.ref.tri, x1), fp);
  EXPECT_FALSE(a.has_reference(s.ref.tri, x1, Membrane::fingerprint(s.ref.tri, x1)));
  EXPECT_FALSE(a.has_reference(s.ref.tri, x1, fp)) << "a matching fingerprint is not enough";
  std::vector<int32_t> t1 = s.ref.tri;
  std::swap(t1[0], t1[1]);
  EXPECT_FALSE(a.has_reference(t1, s.ref.x, Membrane::fingerprint(t1, s.ref.x)));
  // bits, not values: a reference with +0.0 where the other has −0.0 is another one
  TriMesh zero = s.ref;
  zero.x[3] = 0.0;
  Membrane z(zero);
  std::vector<double> negz = zero.x;
  negz[3] = -0.0;
  ASSERT_TRUE(negz == zero.x) << "equal as values";
  EXPECT_FALSE(z.has_reference(zero.tri, negz, Membrane::fingerprint(zero.tri, negz)));
  EXPECT_FALSE(z.has_reference(zero.tri, negz, Membrane::fingerprint(zero.tri, zero.x)));
  EXPECT_TRUE(z.has_reference(zero.tri, zero.x, Membrane::fingerprint(zero.tri, zero.x)));

  // κV > 0 refuses another's reference of non-positive volume, and changes nothing
  TriMesh inv = s.ref;  // inside out: V0 < 0
  for (size_t t = 0; t < inv.tri.size(); t += 3) std::swap(inv.tri[t + 1], inv.tri[t + 2]);
  Membrane neg(inv);
  ASSERT_LT(neg.reference_volume(), 0.0);
  TriMesh mirrored = inv;  // the same triangles, mirrored: V0 > 0
  for (size_t i = 0; i < mirrored.x.size(); i += 3) mirrored.x[i] = -mirrored.x[i];
  Membrane pos(mirrored);
  pos.set_moduli(Moduli{StrainLaw::None, 0, 0, 0, 2.0, 0});
  const std::vector<double> Fpos = forces(pos, s.cur);
  EXPECT_THROW(pos.set_reference_shared(neg), Error);
  EXPECT_FALSE(pos.shares_reference_with(neg));
  EXPECT_EQ(forces(pos, s.cur), Fpos);
}

TEST(Membrane, RefusesBadModuli) {
  const Shapes s = random_shapes(1);
  Membrane mem(s.ref);
  auto msg = [&](const Moduli& m) {
    try {
      mem.set_moduli(m);
    } catch (const Error& e) {
      EXPECT_EQ(e.status(), LBIB_EINVAL);
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(msg(Moduli{StrainLaw::Skalak, -1, 0, 0, 0, 0}), HasSubstr("ks = -1"));
  EXPECT_THAT(msg(Moduli{StrainLaw::Skalak, 1, nan, 0, 0, 0}), HasSubstr("kalpha = nan"));
  EXPECT_THAT(msg(Moduli{StrainLaw::Skalak, 1, 0, -0.5, 0, 0}), HasSubstr("kb = -0.5"));
  EXPECT_THAT(msg(Moduli{StrainLaw::Skalak, 1, 0, 0, std::numeric_limits<double>::infinity(), 0}),
              HasSubstr("kv = inf"));
  EXPECT_THAT(msg(Moduli{StrainLaw::Skalak, 1, 0, 0, 0, -2}), HasSubstr("ka = -2"));
  EXPECT_THAT(msg(Moduli{static_cast<StrainLaw>(7), 1, 0, 0, 0, 0}),
              HasSubstr("unknown strain law"));
  EXPECT_FALSE(mem.active()) << "a refused set_moduli changes nothing";
  TriMesh points;
  points.x = {0, 0, 0, 1, 1, 1};
  Membrane pm(points);
  EXPECT_THROW(pm.set_moduli(Moduli{StrainLaw::None, 0, 0, 1, 0, 0}), Error);
  pm.set_moduli(Moduli{});
  std::vector<double> F(6, 0.0);
  pm.add_forces(points.x.data(), F.data());
}

TEST(Membrane, RefusesAnOpenReference) {
  TriMesh m = icosphere(std::vector<double>{0, 0, 0}.data(), 1.0, 1);
  m.tri.resize(m.tri.size() - 3);
  try {
    Membrane mem(m);
    FAIL() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.status(), LBIB_EINVAL);
    EXPECT_THAT(e.what(), HasSubstr("not shared by exactly two triangles"));
  }
}

}  // namespace
}  // namespace lbib::membrane
