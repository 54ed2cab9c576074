// Channel flows: force-driven Poiseuille flow between halfway bounce-back walls and
// Couette flow under a moving wall (exact lattice solutions), and Womersley flow
// under an oscillating body force (second-order convergence to the analytic one).
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include "sim_fixture.hpp"

namespace {

using lbib_test::Sim;

// Steps for a start from rest to decay below `tol` of the steady profile: the
// slowest mode of the diffusion problem decays as exp(−ν π² t / H²).
int64_t steps_to_converge(double nu, int64_t H, double tol) {
  return static_cast<int64_t>(std::ceil(std::log(1.0 / tol) * double(H * H) / (nu * M_PI * M_PI))) + 10;
}

struct Channel {
  double max_abs_err;
  double umax;
};

// Walls at y = −1/2 and y = H − 1/2; body force g along x; returns the error of u_x
// against g/(2ν) (y + 1/2)(H − 1/2 − y).
Channel poiseuille(int collision, double tau, int64_t H, int precision, double tol) {
  Sim s(2, H, 1);
  lbib_sim_set_int(s, LBIB_OPT_PRECISION, precision);
  lbib_sim_set_int(s, LBIB_OPT_COLLISION, collision);
  lbib_sim_set_real(s, LBIB_OPT_TAU, tau);
  EXPECT_EQ(lbib_sim_set_boundary(s, LBIB_FACE_YMIN, LBIB_BC_WALL, nullptr), LBIB_OK);
  EXPECT_EQ(lbib_sim_set_boundary(s, LBIB_FACE_YMAX, LBIB_BC_WALL, nullptr), LBIB_OK);
  const double nu = (tau - 0.5) / 3.0;
  const double umax_target = 0.02;
  const double g = umax_target * 8.0 * nu / double(H * H);
  const double body[3] = {g, 0.0, 0.0};
  lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, body);
  EXPECT_EQ(lbib_sim_step(s, steps_to_converge(nu, H, tol)), LBIB_OK) << lbib_last_error();
  const auto u = s.field(LBIB_FIELD_VELOCITY);
  Channel r{0.0, 0.0};
  for (int64_t y = 0; y < H; ++y) {
    const double exact = g / (2.0 * nu) * (double(y) + 0.5) * (double(H) - 0.5 - double(y));
    r.umax = std::max(r.umax, exact);
    for (int64_t x = 0; x < 2; ++x) {
      const size_t c = static_cast<size_t>(x + 2 * y);
      r.max_abs_err = std::max(r.max_abs_err, std::fabs(u[3 * c] - exact));
      r.max_abs_err = std::max(r.max_abs_err, std::fabs(u[3 * c + 1]));
      r.max_abs_err = std::max(r.max_abs_err, std::fabs(u[3 * c + 2]));
    }
  }
  return r;
}

// TRT with Λ = 3/16 puts the halfway bounce-back wall exactly at y = −1/2 for the
// parabola: the steady solution is exact to round-off for any τ.
TEST(Poiseuille, TrtMagicIsExactForEveryTau) {
  for (double tau : {0.55, 0.8, 1.0, 1.7, 3.0}) {
    const Channel r = poiseuille(LBIB_COLLISION_TRT, tau, 12, LBIB_PRECISION_DOUBLE, 1e-14);
    EXPECT_LT(r.max_abs_err, 1e-12 * r.umax) << "tau = " << tau;
  }
}

// BGK's wall location depends on τ: not exact, but second-order convergent.
TEST(Poiseuille, BgkConvergesWithSecondOrder) {
  const double tau = 1.4;
  double err[3];
  const int64_t H[3] = {8, 16, 32};
  for (int k = 0; k < 3; ++k) {
    const Channel r = poiseuille(LBIB_COLLISION_BGK, tau, H[k], LBIB_PRECISION_DOUBLE, 1e-13);
    err[k] = r.max_abs_err / r.umax;
  }
  EXPECT_GT(err[0], 1e-4) << "BGK should not be exact at tau = " << tau;
  for (int k = 0; k < 2; ++k) {
    const double order = std::log2(err[k] / err[k + 1]);
    EXPECT_GT(order, 1.8) << "H " << H[k] << " -> " << H[k + 1];
    EXPECT_LT(order, 2.2) << "H " << H[k] << " -> " << H[k + 1];
  }
}

// Round-off bound of single precision at a steady state: each step adds O(ε) of
// relative error, and the iteration contracts by 1 − νπ²/H² per step, so the fixed
// point carries about ε H²/(νπ²); allow a factor 10 for the constant.
double float_bound(double tau, int64_t H) {
  const double nu = (tau - 0.5) / 3.0;
  return 10.0 * 5.96e-8 * double(H * H) / (nu * M_PI * M_PI);
}

TEST(Poiseuille, FloatStorage) {
  const Channel r = poiseuille(LBIB_COLLISION_TRT, 0.8, 12, LBIB_PRECISION_FLOAT, 1e-8);
  EXPECT_LT(r.max_abs_err, float_bound(0.8, 12) * r.umax);
  EXPECT_GT(r.max_abs_err, 0.0);  // really single precision: not the double result
}

Channel couette(int collision, double tau, int64_t H, int precision) {
  Sim s(1, H, 2);
  lbib_sim_set_int(s, LBIB_OPT_PRECISION, precision);
  lbib_sim_set_int(s, LBIB_OPT_COLLISION, collision);
  lbib_sim_set_real(s, LBIB_OPT_TAU, tau);
  const double U = 0.05;
  const double uw[3] = {U, 0.0, 0.0};
  EXPECT_EQ(lbib_sim_set_boundary(s, LBIB_FACE_YMIN, LBIB_BC_WALL, nullptr), LBIB_OK);
  EXPECT_EQ(lbib_sim_set_boundary(s, LBIB_FACE_YMAX, LBIB_BC_MOVING_WALL, uw), LBIB_OK) << lbib_last_error();
  const double nu = (tau - 0.5) / 3.0;
  EXPECT_EQ(lbib_sim_step(s, steps_to_converge(nu, H, 1e-15)), LBIB_OK);
  const auto u = s.field(LBIB_FIELD_VELOCITY);
  Channel r{0.0, U};
  for (int64_t z = 0; z < 2; ++z)
    for (int64_t y = 0; y < H; ++y) {
      const double exact = U * (double(y) + 0.5) / double(H);
      const size_t c = static_cast<size_t>(y + H * z);
      r.max_abs_err = std::max(r.max_abs_err, std::fabs(u[3 * c] - exact));
      r.max_abs_err = std::max(r.max_abs_err, std::fabs(u[3 * c + 1]) + std::fabs(u[3 * c + 2]));
    }
  return r;
}

TEST(Couette, LinearProfileToRoundOff) {
  for (int coll : {LBIB_COLLISION_BGK, LBIB_COLLISION_TRT})
    for (double tau : {0.6, 1.0, 2.0}) {
      const Channel r = couette(coll, tau, 10, LBIB_PRECISION_DOUBLE);
      EXPECT_LT(r.max_abs_err, 1e-12 * r.umax) << "collision " << coll << " tau " << tau;
    }
}

TEST(Couette, FloatStorage) {
  const Channel r = couette(LBIB_COLLISION_TRT, 1.0, 10, LBIB_PRECISION_FLOAT);
  EXPECT_LT(r.max_abs_err, float_bound(1.0, 10) * r.umax);
  EXPECT_GT(r.max_abs_err, 1e-12 * r.umax);
}

// Womersley flow between the walls at y = −1/2 and y = H − 1/2, driven by the body
// force g(t) = g0 cos(ω t) along x. The periodic state is
//   u(y, t) = Re[ g0/(iω) (1 − cos(k y')/cos(k h)) e^{iωt} ],  k² = −iω/ν,
// with y' = y − (H − 1)/2 and h = H/2. The force set before step n (from t = n to
// n + 1) is the force at t = n, and the velocity after the step is compared at
// t = n + 1. (Set as the force at t = n + 1/2, the error is 16× larger: a phase
// error of ω/2, second order too under diffusive scaling, so the bound on the
// H = 16 error below is what catches it.)
// Returns the largest relative L2 error over 8 phases of the last period, after the
// start from rest has decayed (to 1e−9).
double womersley(int64_t H, double tau, int64_t period) {
  Sim s(1, H, 1);
  lbib_sim_set_int(s, LBIB_OPT_COLLISION, LBIB_COLLISION_TRT);
  lbib_sim_set_real(s, LBIB_OPT_TAU, tau);
  EXPECT_EQ(lbib_sim_set_boundary(s, LBIB_FACE_YMIN, LBIB_BC_WALL, nullptr), LBIB_OK);
  EXPECT_EQ(lbib_sim_set_boundary(s, LBIB_FACE_YMAX, LBIB_BC_WALL, nullptr), LBIB_OK);
  const double nu = (tau - 0.5) / 3.0, w = 2.0 * M_PI / double(period), g0 = 1e-5;
  const std::complex<double> k = std::sqrt(std::complex<double>(0.0, -w / nu));
  const double h = 0.5 * double(H);
  std::vector<std::complex<double>> amp(static_cast<size_t>(H));
  double scale = 0.0;
  for (int64_t y = 0; y < H; ++y) {
    const double yc = double(y) - 0.5 * double(H - 1);
    amp[size_t(y)] = g0 / std::complex<double>(0.0, w) * (1.0 - std::cos(k * yc) / std::cos(k * h));
    scale = std::max(scale, std::abs(amp[size_t(y)]));
  }
  const int64_t settle = (steps_to_converge(nu, H, 1e-9) / period + 1) * period;
  double worst = 0.0;
  for (int64_t n = 0; n < settle + period; ++n) {
    const double body[3] = {g0 * std::cos(w * double(n)), 0.0, 0.0};
    EXPECT_EQ(lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, body), LBIB_OK);
    EXPECT_EQ(lbib_sim_step(s, 1), LBIB_OK) << lbib_last_error();
    if (n < settle || (n - settle) % (period / 8) != 0) continue;
    const auto u = s.field(LBIB_FIELD_VELOCITY);
    const std::complex<double> phase = std::exp(std::complex<double>(0.0, w * double(n + 1)));
    double sum = 0.0;
    for (int64_t y = 0; y < H; ++y) {
      const double e = u[3 * size_t(y)] - std::real(amp[size_t(y)] * phase);
      sum += e * e + u[3 * size_t(y) + 1] * u[3 * size_t(y) + 1];
    }
    worst = std::max(worst, std::sqrt(sum / double(H)) / scale);
  }
  return worst;
}

// Diffusive scaling (the period grows as H², the Womersley number α = h √(ω/ν) = 2.8
// stays): the error falls with second order in space and time together.
// (Under AddressSanitizer H = 16 and 32 only: H = 64 is 40 s of its 48 there.)
TEST(Womersley, ConvergesWithSecondOrder) {
  const int64_t H[3] = {16, 32, 64};
  const int levels = lbib_test::kSanitized && !lbib_test::long_validation() ? 2 : 3;
  double err[3] = {0.0, 0.0, 0.0};
  for (int i = 0; i < levels; ++i) err[i] = womersley(H[i], 0.8, 512 * (H[i] / 16) * (H[i] / 16));
  for (int i = 0; i + 1 < levels; ++i) {
    const double order = std::log2(err[i] / err[i + 1]);
    EXPECT_GT(order, 1.8) << "H " << H[i] << " -> " << H[i + 1] << ": errors " << err[i] << ", "
                          << err[i + 1];
    EXPECT_LT(order, 2.2) << "H " << H[i] << " -> " << H[i + 1];
  }
  // the profile itself, not only the trend: at α = 2.8 the error of H = 16 (8 nodes
  // per half-width) is a few 1e-4 of the amplitude
  EXPECT_LT(err[0], 1e-3);
  for (int i = 0; i < levels; ++i)
    RecordProperty("rel_err_H" + std::to_string(H[i]), std::to_string(err[i]));
}

}  // namespace
