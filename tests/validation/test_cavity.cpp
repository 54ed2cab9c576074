// The lid-driven cavity at Re = 100 against the published reference of Ghia, Ghia &
// Shin (J. Comput. Phys. 48, 387, 1982; their Tables I and II, a 129 × 129
// multigrid solution of the stream-function–vorticity equations).
//
// The cavity lies in the x–z plane: resting walls at x min, x max and z min, the lid
// at z max moving along +x with U; y is periodic and 3 cells thick, so that the flow
// is two-dimensional and every row next to the x walls is stepped both by the rows
// at the y faces and by the inner row, which take different code for the x walls'
// links (lib/fluid/fluid.cpp): the three y slices must agree.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "sim_fixture.hpp"

namespace {

using lbib_test::Sim;

struct Point {
  double s, v;  // position along the centreline (0..1), velocity / U
};
// u along the vertical centreline, bottom to top (Ghia et al., Table I, Re = 100)
const Point kGhiaU[] = {{1.0000, 1.00000},  {0.9766, 0.84123},  {0.9688, 0.78871},
                        {0.9609, 0.73722},  {0.9531, 0.68717},  {0.8516, 0.23151},
                        {0.7344, 0.00332},  {0.6172, -0.13641}, {0.5000, -0.20581},
                        {0.4531, -0.21090}, {0.2813, -0.15662}, {0.1719, -0.10150},
                        {0.1016, -0.06434}, {0.0703, -0.04775}, {0.0625, -0.04192},
                        {0.0547, -0.03717}, {0.0000, 0.00000}};
// the vertical velocity along the horizontal centreline, left to right (Table II)
const Point kGhiaV[] = {{1.0000, 0.00000},  {0.9688, -0.05906}, {0.9609, -0.07391},
                        {0.9531, -0.08864}, {0.9453, -0.10313}, {0.9063, -0.16914},
                        {0.8594, -0.22445}, {0.8047, -0.24533}, {0.5000, 0.05454},
                        {0.2344, 0.17527},  {0.2266, 0.17507},  {0.1563, 0.16077},
                        {0.0938, 0.12317},  {0.0781, 0.10890},  {0.0703, 0.10091},
                        {0.0625, 0.09233},  {0.0000, 0.00000}};

// Linear interpolation of a centreline profile given at the nodes (s = (i + 1/2)/N)
// and at both walls (s = 0, 1: the wall velocities).
double at(const std::vector<double>& node, double lo, double hi, double s) {
  const int64_t n = int64_t(node.size());
  const double p = s * double(n) - 0.5;  // node coordinate
  if (p <= 0.0) return lo + (node[0] - lo) * (s * double(n) / 0.5);
  if (p >= double(n - 1))
    return node[size_t(n - 1)] + (hi - node[size_t(n - 1)]) * ((p - double(n - 1)) / 0.5);
  const int64_t i = int64_t(std::floor(p));
  const double f = p - double(i);
  return (1.0 - f) * node[size_t(i)] + f * node[size_t(i + 1)];
}

struct Cavity {
  double dev_u, dev_v;  // largest |profile − Ghia| / U
  double slices;        // largest difference between the y slices / U
};

Cavity cavity(int64_t N) {
  const double U = 0.1, Re = 100.0, nu = U * double(N) / Re;
  const int64_t ny = 3;
  Sim s(N, ny, N);
  lbib_sim_set_int(s, LBIB_OPT_COLLISION, LBIB_COLLISION_TRT);
  lbib_sim_set_real(s, LBIB_OPT_TAU, 3.0 * nu + 0.5);
  for (int f : {LBIB_FACE_XMIN, LBIB_FACE_XMAX, LBIB_FACE_ZMIN})
    EXPECT_EQ(lbib_sim_set_boundary(s, f, LBIB_BC_WALL, nullptr), LBIB_OK);
  const double lid[3] = {U, 0.0, 0.0};
  EXPECT_EQ(lbib_sim_set_boundary(s, LBIB_FACE_ZMAX, LBIB_BC_MOVING_WALL, lid), LBIB_OK)
      << lbib_last_error();
  // 30 lid passages: the start from rest has settled well below the bounds below
  EXPECT_EQ(lbib_sim_step(s, int64_t(30.0 * double(N) / U)), LBIB_OK) << lbib_last_error();
  const auto u = s.field(LBIB_FIELD_VELOCITY);
  auto vel = [&](int64_t x, int64_t y, int64_t z, int c) {
    return u[size_t(3 * (x + N * (y + ny * z)) + c)];
  };
  Cavity r{0.0, 0.0, 0.0};
  for (int64_t z = 0; z < N; ++z)
    for (int64_t x = 0; x < N; ++x)
      for (int c = 0; c < 3; ++c)
        for (int64_t y = 1; y < ny; ++y)
          r.slices = std::max(r.slices, std::fabs(vel(x, y, z, c) - vel(x, 0, z, c)) / U);
  // N even: the centrelines lie halfway between nodes N/2 − 1 and N/2
  const size_t n = static_cast<size_t>(N);
  std::vector<double> uc(n), vc(n);
  for (int64_t i = 0; i < N; ++i) {
    uc[size_t(i)] = 0.5 * (vel(N / 2 - 1, 1, i, 0) + vel(N / 2, 1, i, 0)) / U;
    vc[size_t(i)] = 0.5 * (vel(i, 1, N / 2 - 1, 2) + vel(i, 1, N / 2, 2)) / U;
  }
  for (const Point& p : kGhiaU) r.dev_u = std::max(r.dev_u, std::fabs(at(uc, 0.0, 1.0, p.s) - p.v));
  for (const Point& p : kGhiaV) r.dev_v = std::max(r.dev_v, std::fabs(at(vc, 0.0, 0.0, p.s) - p.v));
  return r;
}

// Bounds: Ghia's values come from a second-order solution on 129² nodes and differ
// from later spectral solutions at Re = 100 by a few 1e-3 U; ours at N = 64 adds its
// own O(h²) error (about as large: the change from N = 32 is ~6e-3 U) and the
// interpolation between nodes. 1e-2 U holds both at N = 64; at N = 32 the profiles
// are farther off, but still within 2e-2 U (a wrong wall, lid velocity or viscosity
// moves them by 0.05–0.2 U).
// (Under AddressSanitizer N = 32 only, 45 s there: N = 64 takes 3 min more.)
TEST(LidDrivenCavity, Re100MatchesGhiaGhiaShin) {
  const Cavity coarse = cavity(32);
  EXPECT_LT(coarse.dev_u, 2e-2);
  EXPECT_LT(coarse.dev_v, 2e-2);
  // The two-dimensional flow is the same in every y slice (to round-off).
  EXPECT_LT(coarse.slices, 1e-13);
  if (lbib_test::kSanitized && !lbib_test::long_validation()) {
    std::printf(
        "N = 64 left out under AddressSanitizer: the Release suite runs it, LBIB_LONG_VALIDATION=1 "
        "runs it here\n");
    return;
  }
  const Cavity fine = cavity(64);
  EXPECT_LT(fine.dev_u, 1e-2);
  EXPECT_LT(fine.dev_v, 1e-2);
  EXPECT_LT(fine.dev_u + fine.dev_v, coarse.dev_u + coarse.dev_v)
      << "refining moves away from the reference";
  EXPECT_LT(fine.slices, 1e-13);
  RecordProperty("dev_u_N64", std::to_string(fine.dev_u));
  RecordProperty("dev_v_N64", std::to_string(fine.dev_v));
}

}  // namespace
