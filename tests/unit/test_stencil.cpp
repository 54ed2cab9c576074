// Discrete delta functions of the IBM (seed section 6.3, eqs. 6.8–6.11):
// the Peskin moment conditions each kernel does and does not satisfy, continuity
// and smoothness, symmetry, support, and the first support index of Kernel<S>.
//
// Facts checked here (derived by hand, see comments at each test):
//   condition                 phi2        phi3       phi4       phi4c
//   sum_j phi(r-j) = 1        exact       exact      exact      exact (!)
//   sum_j (r-j) phi(r-j) = 0  exact       exact      exact      violated, |M| <= 0.0211
//   even sum = odd sum = 1/2  violated    violated   exact      exact
//   sum_j phi(r-j)^2 = C      r^2+(1-r)^2 1/2        3/8        3/8
//   continuous derivative     no          yes        yes        yes
// The cosine kernel phi4c satisfies every condition of phi4 except the first
// moment: with r in [0,1), s = sin(pi r/2), c = cos(pi r/2), its four values are
// (1 - s)/4, (1 + c)/4, (1 + s)/4, (1 - c)/4 at r+1, r, r-1, r-2.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "ibm/stencil.hpp"

namespace {

using lbib::ibm::Kernel;
using lbib::ibm::Stencil;

constexpr Stencil kAll[] = {Stencil::Phi2, Stencil::Phi3, Stencil::Phi4, Stencil::Phi4c};
constexpr double kTol = 1e-14;  // round-off on O(1) sums of a few terms

const char* name(Stencil s) {
  switch (s) {
    case Stencil::Phi2: return "phi2";
    case Stencil::Phi3: return "phi3";
    case Stencil::Phi4: return "phi4";
    case Stencil::Phi4c: return "phi4c";
  }
  return "?";
}

double half_width(Stencil s) { return 0.5 * lbib::ibm::width(s); }

// Offsets r: a uniform grid on [0,1], 1000 random values in [0,1), the points next
// to 0, 1/2 and 1, and shifted copies r + k (the sums below run over a wide
// integer range, so they do not depend on r being reduced).
std::vector<double> offsets() {
  std::vector<double> r;
  for (int k = 0; k <= 200; ++k) r.push_back(k / 200.0);
  std::mt19937_64 gen(12345);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < 1000; ++k) r.push_back(u(gen));
  for (double b : {0.0, 0.5, 1.0}) {
    r.push_back(std::nextafter(b, -1.0));
    r.push_back(std::nextafter(b, 2.0));
  }
  const size_t base = r.size();
  for (size_t k = 0; k < base; k += 7) {
    r.push_back(r[k] - 3.0);
    r.push_back(r[k] + 5.0);
  }
  return r;
}

// Σ_j g(r - j) φ(r - j) over all integers j that can matter (|r - j| < 3).
template <class G>
double lattice_sum(Stencil s, double r, G g) {
  const long j0 = static_cast<long>(std::floor(r)) - 4;
  double sum = 0.0;
  for (long j = j0; j <= j0 + 9; ++j) {
    const double x = r - static_cast<double>(j);
    sum += g(x, j) * lbib::ibm::phi(s, x);
  }
  return sum;
}

double moment0(Stencil s, double r) {
  return lattice_sum(s, r, [](double, long) { return 1.0; });
}
double moment1(Stencil s, double r) {
  return lattice_sum(s, r, [](double x, long) { return x; });
}
double moment2(Stencil s, double r) {
  return lattice_sum(s, r, [](double x, long) { return x * x; });
}
double even_sum(Stencil s, double r) {
  return lattice_sum(s, r, [](double, long j) { return (j % 2 == 0) ? 1.0 : 0.0; });
}
double odd_sum(Stencil s, double r) {
  return lattice_sum(s, r, [](double, long j) { return (j % 2 != 0) ? 1.0 : 0.0; });
}
double square_sum(Stencil s, double r) {
  const long j0 = static_cast<long>(std::floor(r)) - 4;
  double sum = 0.0;
  for (long j = j0; j <= j0 + 9; ++j) {
    const double p = lbib::ibm::phi(s, r - static_cast<double>(j));
    sum += p * p;
  }
  return sum;
}

// First moment of phi4c in closed form, r reduced to [0,1):
// M(r) = r - 1/2 + (cos(pi r/2) - sin(pi r/2))/2. Its extremes are at
// sin(pi r/2) + cos(pi r/2) = 4/pi, i.e. r ≈ 0.2129 and 0.7871, |M| ≈ 0.02110.
double phi4c_moment1(double r) {
  const double f = r - std::floor(r);
  return f - 0.5 + 0.5 * (std::cos(M_PI * f / 2.0) - std::sin(M_PI * f / 2.0));
}
double phi4c_moment1_max() {
  const double t = std::asin(4.0 / M_PI / std::sqrt(2.0)) - M_PI / 4.0;  // = pi r*/2
  return std::fabs(phi4c_moment1(2.0 * t / M_PI));
}

// ---- values ------------------------------------------------------------------

// Independent transcriptions of eqs. 6.8–6.11 in another algebraic form:
// -2 + 6r - 3r^2 = 1 - 3(1 - r)^2, 1 + 4r - 4r^2 = 2 - 4(r - 1/2)^2,
// -7 + 12r - 4r^2 = 2 - 4(r - 3/2)^2.
double ref_phi(Stencil s, double x) {
  const double r = std::fabs(x);
  switch (s) {
    case Stencil::Phi2: return r <= 1.0 ? 1.0 - r : 0.0;
    case Stencil::Phi3:
      if (r <= 0.5) return (1.0 + std::sqrt(1.0 - 3.0 * r * r)) / 3.0;
      if (r <= 1.5) return (5.0 - 3.0 * r - std::sqrt(1.0 - 3.0 * (1.0 - r) * (1.0 - r))) / 6.0;
      return 0.0;
    case Stencil::Phi4:
      if (r <= 1.0) return (3.0 - 2.0 * r + std::sqrt(2.0 - 4.0 * (r - 0.5) * (r - 0.5))) / 8.0;
      if (r <= 2.0) return (5.0 - 2.0 * r - std::sqrt(2.0 - 4.0 * (r - 1.5) * (r - 1.5))) / 8.0;
      return 0.0;
    case Stencil::Phi4c: return r <= 2.0 ? 0.25 * (1.0 + std::cos(M_PI * r / 2.0)) : 0.0;
  }
  return 0.0;
}

TEST(Stencil, ValuesMatchSeedEquations) {
  for (Stencil s : kAll) {
    SCOPED_TRACE(name(s));
    for (int k = -3000; k <= 3000; ++k) {
      const double x = k * 1e-3 + 1.234e-5;
      EXPECT_NEAR(lbib::ibm::phi(s, x), ref_phi(s, x), 1e-15) << "x=" << x;
      EXPECT_GE(lbib::ibm::phi(s, x), 0.0) << "x=" << x;
    }
  }
  // Closed-form values at 0 and at the first breakpoints.
  EXPECT_DOUBLE_EQ(lbib::ibm::phi2(0.0), 1.0);
  EXPECT_DOUBLE_EQ(lbib::ibm::phi2(0.5), 0.5);
  EXPECT_DOUBLE_EQ(lbib::ibm::phi3(0.0), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(lbib::ibm::phi3(0.5), 0.5);
  EXPECT_DOUBLE_EQ(lbib::ibm::phi3(1.0), 1.0 / 6.0);
  EXPECT_DOUBLE_EQ(lbib::ibm::phi4(0.0), 0.5);
  EXPECT_DOUBLE_EQ(lbib::ibm::phi4(0.5), (2.0 + std::sqrt(2.0)) / 8.0);
  EXPECT_DOUBLE_EQ(lbib::ibm::phi4(1.0), 0.25);
  EXPECT_DOUBLE_EQ(lbib::ibm::phi4(1.5), (2.0 - std::sqrt(2.0)) / 8.0);
  EXPECT_DOUBLE_EQ(lbib::ibm::phi4c(0.0), 0.5);
  EXPECT_DOUBLE_EQ(lbib::ibm::phi4c(1.0), 0.25);
}

TEST(Stencil, RuntimeAndKernelAgree) {
  for (int k = -2500; k <= 2500; ++k) {
    const double x = k * 1e-3;
    EXPECT_EQ(lbib::ibm::phi(Stencil::Phi2, x), Kernel<Stencil::Phi2>::phi(x));
    EXPECT_EQ(lbib::ibm::phi(Stencil::Phi3, x), Kernel<Stencil::Phi3>::phi(x));
    EXPECT_EQ(lbib::ibm::phi(Stencil::Phi4, x), Kernel<Stencil::Phi4>::phi(x));
    EXPECT_EQ(lbib::ibm::phi(Stencil::Phi4c, x), Kernel<Stencil::Phi4c>::phi(x));
  }
  EXPECT_EQ(Kernel<Stencil::Phi2>::width, 2);
  EXPECT_EQ(Kernel<Stencil::Phi3>::width, 3);
  EXPECT_EQ(Kernel<Stencil::Phi4>::width, 4);
  EXPECT_EQ(Kernel<Stencil::Phi4c>::width, 4);
  EXPECT_EQ(lbib::ibm::width(Stencil::Phi2), 2);
  EXPECT_EQ(lbib::ibm::width(Stencil::Phi3), 3);
  EXPECT_EQ(lbib::ibm::width(Stencil::Phi4), 4);
  EXPECT_EQ(lbib::ibm::width(Stencil::Phi4c), 4);
}

// Kernel<S>::weights (one root or one sine/cosine per axis) against W calls of
// phi(): the same values to a few ulps, for points all over a cell and far away,
// and zero beyond the support.
template <Stencil S>
void weights_match_phi() {
  using K = Kernel<S>;
  double worst = 0.0;
  for (int k = -3000; k <= 3000; ++k) {
    for (double base : {0.0, 1e3, -7e2}) {
      const double p = base + k * 7.3e-4;
      const long i0 = K::first(p);
      double w[K::width];
      K::weights(p, i0, w);
      for (int j = 0; j < K::width; ++j)
        worst = std::max(worst, std::fabs(w[j] - K::phi(p - static_cast<double>(i0 + j))));
      // The points just outside the support weigh nothing.
      EXPECT_EQ(K::phi(p - static_cast<double>(i0 - 1)), 0.0);
      EXPECT_EQ(K::phi(p - static_cast<double>(i0 + K::width)), 0.0);
    }
  }
  // A few ulps of O(1) values (the positions far from 0 cost their own ulps in p − i).
  EXPECT_LT(worst, 2e-13) << static_cast<int>(S);
}

// The cosine kernel's sine and cosine (polynomials in t, folded at t = 1/2) against
// long-double library values: within 2 ε absolute (2 ulps of 1) over [0, 1) — a
// cosine one term shorter is off by ~1e-15 and fails (a shorter sine, 5e-17, would
// hide in the rounding) — exact at t = 0, continuous across the fold at t = 1/2
// and right at the end of the interval.
TEST(Stencil, HalfPiSineCosineWithinTwoUlps) {
  const long double h = 1.57079632679489661923132169163975144L;
  double worst = 0.0;
  for (int k = 0; k < 200000; ++k) {
    const double t = k / 200000.0 + (k % 7) * 1e-9;
    double s = 0.0, c = 0.0;
    lbib::ibm::sincos_half_pi(t, s, c);
    worst = std::max(worst, static_cast<double>(std::fabs(s - std::sin(h * t))));
    worst = std::max(worst, static_cast<double>(std::fabs(c - std::cos(h * t))));
  }
  EXPECT_LE(worst, 2 * std::numeric_limits<double>::epsilon());
  double s = 1.0, c = 0.0;
  lbib::ibm::sincos_half_pi(0.0, s, c);
  EXPECT_EQ(s, 0.0);
  EXPECT_EQ(c, 1.0);
  double sa, ca, sb, cb;
  lbib::ibm::sincos_half_pi(0.5, sa, ca);
  lbib::ibm::sincos_half_pi(std::nextafter(0.5, 1.0), sb, cb);
  EXPECT_NEAR(sa, ca, 2 * std::numeric_limits<double>::epsilon());
  EXPECT_NEAR(sa, sb, 4 * std::numeric_limits<double>::epsilon());
  lbib::ibm::sincos_half_pi(std::nextafter(1.0, 0.0), s, c);
  EXPECT_NEAR(s, 1.0, std::numeric_limits<double>::epsilon());
  EXPECT_LT(c, 1e-15);
}

TEST(Stencil, WeightsAtOnceMatchPhi) {
  weights_match_phi<Stencil::Phi2>();
  weights_match_phi<Stencil::Phi3>();
  weights_match_phi<Stencil::Phi4>();
  weights_match_phi<Stencil::Phi4c>();
}

// ---- Peskin conditions ---------------------------------------------------------

// Σ_j φ(r - j) = 1 for all four. For phi4c this is exact too: the cosines of the
// four support points are -s, c, s, -c and cancel. (phi4c is sometimes said to
// violate it; it does not — only its first moment is off.)
TEST(Stencil, PartitionOfUnity) {
  const auto rs = offsets();
  for (Stencil s : kAll) {
    SCOPED_TRACE(name(s));
    double worst = 0.0;
    for (double r : rs) worst = std::max(worst, std::fabs(moment0(s, r) - 1.0));
    EXPECT_LT(worst, kTol);
  }
}

// Σ_j (r - j) φ(r - j) = 0: exact for phi2 (linear interpolation), phi3, phi4.
// phi4c violates it by M(r) of the closed form above, at most ≈ 0.0211.
TEST(Stencil, FirstMoment) {
  const auto rs = offsets();
  for (Stencil s : {Stencil::Phi2, Stencil::Phi3, Stencil::Phi4}) {
    SCOPED_TRACE(name(s));
    double worst = 0.0;
    for (double r : rs) worst = std::max(worst, std::fabs(moment1(s, r)));
    EXPECT_LT(worst, kTol);
  }
  double worst = 0.0, worst_formula = 0.0;
  for (double r : rs) {
    const double m = moment1(Stencil::Phi4c, r);
    worst = std::max(worst, std::fabs(m));
    worst_formula = std::max(worst_formula, std::fabs(m - phi4c_moment1(r)));
  }
  const double bound = phi4c_moment1_max();
  EXPECT_NEAR(bound, 0.02110, 5e-5);
  EXPECT_GT(worst, 0.02);               // clearly violated, far above round-off
  EXPECT_LE(worst, bound + kTol);       // and never beyond the known deviation
  EXPECT_LT(worst_formula, kTol);       // and it is exactly the closed form
  // It vanishes at the symmetric offsets r = 0 and r = 1/2.
  EXPECT_NEAR(moment1(Stencil::Phi4c, 0.0), 0.0, kTol);
  EXPECT_NEAR(moment1(Stencil::Phi4c, 0.5), 0.0, kTol);
}

// Σ_{j even} φ(r - j) = Σ_{j odd} φ(r - j) = 1/2: phi4 and phi4c (cos terms c, -c
// on the even points and -s, s on the odd ones). phi3 and phi2 violate it: at r = 0
// the even sum is φ(0) = 2/3 and 1 respectively.
TEST(Stencil, EvenOddCondition) {
  const auto rs = offsets();
  for (Stencil s : {Stencil::Phi4, Stencil::Phi4c}) {
    SCOPED_TRACE(name(s));
    double worst = 0.0;
    for (double r : rs) {
      worst = std::max(worst, std::fabs(even_sum(s, r) - 0.5));
      worst = std::max(worst, std::fabs(odd_sum(s, r) - 0.5));
    }
    EXPECT_LT(worst, kTol);
  }
  EXPECT_NEAR(even_sum(Stencil::Phi3, 0.0), 2.0 / 3.0, kTol);
  EXPECT_NEAR(even_sum(Stencil::Phi2, 0.0), 1.0, kTol);
  for (Stencil s : {Stencil::Phi2, Stencil::Phi3}) {
    SCOPED_TRACE(name(s));
    double worst = 0.0;
    for (double r : rs) worst = std::max(worst, std::fabs(even_sum(s, r) - 0.5));
    EXPECT_GT(worst, 0.1);
  }
}

// Σ_j φ(r - j)^2 = C: phi4 and phi4c 3/8, phi3 1/2 (the third condition its
// construction imposes). phi2 gives (1-r)^2 + r^2, from 1/2 at r = 1/2 to 1 at r = 0.
TEST(Stencil, SumOfSquares) {
  const auto rs = offsets();
  struct Case {
    Stencil s;
    double c;
  };
  for (Case k : {Case{Stencil::Phi3, 0.5}, Case{Stencil::Phi4, 0.375}, Case{Stencil::Phi4c, 0.375}}) {
    SCOPED_TRACE(name(k.s));
    double worst = 0.0;
    for (double r : rs) worst = std::max(worst, std::fabs(square_sum(k.s, r) - k.c));
    EXPECT_LT(worst, kTol);
  }
  double lo = 1e9, hi = -1e9, worst = 0.0;
  for (double r : rs) {
    const double q = square_sum(Stencil::Phi2, r);
    const double f = r - std::floor(r);
    worst = std::max(worst, std::fabs(q - ((1 - f) * (1 - f) + f * f)));
    lo = std::min(lo, q);
    hi = std::max(hi, q);
  }
  EXPECT_LT(worst, kTol);
  EXPECT_NEAR(lo, 0.5, 1e-4);
  EXPECT_NEAR(hi, 1.0, kTol);
}

// Second moment Σ_j (r - j)^2 φ(r - j): none of the four kernels has it constant
// (Peskin's 4-point kernel does not impose it). Check the closed forms where they
// are simple and that it really varies: phi2 gives r(1 - r); phi3 1/3 at r = 0 and
// 1/4 at r = 1/2; phi4 1/2 at r = 0 and 5/4 - 1/√2 at r = 1/2; phi4c the same two
// values as phi4.
TEST(Stencil, SecondMoment) {
  const auto rs = offsets();
  double worst = 0.0;
  for (double r : rs) {
    const double f = r - std::floor(r);
    worst = std::max(worst, std::fabs(moment2(Stencil::Phi2, r) - f * (1 - f)));
  }
  EXPECT_LT(worst, kTol);
  EXPECT_NEAR(moment2(Stencil::Phi3, 0.0), 1.0 / 3.0, kTol);
  EXPECT_NEAR(moment2(Stencil::Phi3, 0.5), 0.25, kTol);
  const double mid = 1.25 - 1.0 / std::sqrt(2.0);
  for (Stencil s : {Stencil::Phi4, Stencil::Phi4c}) {
    SCOPED_TRACE(name(s));
    EXPECT_NEAR(moment2(s, 0.0), 0.5, kTol);
    EXPECT_NEAR(moment2(s, 0.5), mid, kTol);
    EXPECT_NEAR(moment2(s, 1.0), 0.5, kTol);
  }
  // Bounded by the support: 0 <= M2 <= (W/2)^2.
  for (Stencil s : kAll)
    for (double r : rs) {
      const double m2 = moment2(s, r);
      EXPECT_GE(m2, -kTol);
      EXPECT_LE(m2, half_width(s) * half_width(s));
    }
}

// ---- shape ---------------------------------------------------------------------

TEST(Stencil, SymmetricAndCompact) {
  std::mt19937_64 gen(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (Stencil s : kAll) {
    SCOPED_TRACE(name(s));
    for (int k = 0; k < 2000; ++k) {
      const double x = u(gen);
      EXPECT_DOUBLE_EQ(lbib::ibm::phi(s, -x), lbib::ibm::phi(s, x)) << "x=" << x;
      if (std::fabs(x) >= half_width(s)) {
        EXPECT_EQ(lbib::ibm::phi(s, x), 0.0) << "x=" << x;
      } else {
        EXPECT_GT(lbib::ibm::phi(s, x), 0.0) << "x=" << x;
      }
    }
    const double h = half_width(s);
    EXPECT_EQ(lbib::ibm::phi(s, h), 0.0);
    EXPECT_EQ(lbib::ibm::phi(s, -h), 0.0);
    EXPECT_EQ(lbib::ibm::phi(s, std::nextafter(h, 10.0)), 0.0);
    EXPECT_EQ(lbib::ibm::phi(s, h + 1.0), 0.0);
    EXPECT_EQ(lbib::ibm::phi(s, -h - 7.0), 0.0);
    // Just inside the edge the value is small (continuity at ±W/2).
    EXPECT_LT(lbib::ibm::phi(s, h - 1e-7), 1e-6);
  }
}

struct Breaks {
  Stencil s;
  std::vector<double> at;  // internal breakpoints and the support end (|x|)
};
std::vector<Breaks> breakpoints() {
  return {{Stencil::Phi2, {0.0, 1.0}},
          {Stencil::Phi3, {0.0, 0.5, 1.5}},
          {Stencil::Phi4, {0.0, 1.0, 2.0}},
          {Stencil::Phi4c, {0.0, 2.0}}};
}

// Continuity: |φ(b - ε) - φ(b + ε)| <= L·2ε with L = max|φ'| (<= 1 for all four)
// at every breakpoint and support end, both signs.
TEST(Stencil, Continuous) {
  for (const auto& b : breakpoints()) {
    SCOPED_TRACE(name(b.s));
    for (double at : b.at)
      for (double sign : {1.0, -1.0})
        for (double eps : {1e-3, 1e-6, 1e-9}) {
          const double x = sign * at;
          const double jump = std::fabs(lbib::ibm::phi(b.s, x - eps) - lbib::ibm::phi(b.s, x + eps));
          EXPECT_LE(jump, 2.0 * eps * 1.0 + 1e-15) << "b=" << x << " eps=" << eps;
        }
  }
}

// One-sided difference quotients at each breakpoint: for phi3, phi4, phi4c they
// agree to O(h) (continuous first derivative); for phi2 they jump by 2 at 0 and by
// 1 at the support end. Also checks the known slopes: phi3'(1/2) = -1,
// phi4'(1) = -1/2, zero slope at 0 and at the support end.
TEST(Stencil, FirstDerivativeContinuity) {
  const double h = 1e-6;
  auto left = [&](Stencil s, double x) { return (lbib::ibm::phi(s, x) - lbib::ibm::phi(s, x - h)) / h; };
  auto right = [&](Stencil s, double x) { return (lbib::ibm::phi(s, x + h) - lbib::ibm::phi(s, x)) / h; };
  for (const auto& b : breakpoints()) {
    if (b.s == Stencil::Phi2) continue;
    SCOPED_TRACE(name(b.s));
    for (double at : b.at)
      for (double sign : {1.0, -1.0}) {
        const double x = sign * at;
        EXPECT_NEAR(left(b.s, x), right(b.s, x), 1e-4) << "b=" << x;
      }
    // Elsewhere on a fine grid as well (no hidden kinks).
    for (int k = -400; k <= 400; ++k) {
      const double x = k * 0.005 + 3.3e-4;
      EXPECT_NEAR(left(b.s, x), right(b.s, x), 1e-3) << "x=" << x;
    }
  }
  EXPECT_NEAR(left(Stencil::Phi3, 0.5), -1.0, 1e-4);
  EXPECT_NEAR(right(Stencil::Phi3, 0.5), -1.0, 1e-4);
  EXPECT_NEAR(left(Stencil::Phi4, 1.0), -0.5, 1e-4);
  EXPECT_NEAR(right(Stencil::Phi4, 1.0), -0.5, 1e-4);
  EXPECT_NEAR(left(Stencil::Phi4c, 1.0), -M_PI / 8.0, 1e-4);
  EXPECT_NEAR(left(Stencil::Phi3, 1.5), 0.0, 1e-4);
  EXPECT_NEAR(left(Stencil::Phi4, 2.0), 0.0, 1e-4);
  // phi2: kinks.
  EXPECT_NEAR(right(Stencil::Phi2, 0.0) - left(Stencil::Phi2, 0.0), -2.0, 1e-6);
  EXPECT_NEAR(right(Stencil::Phi2, 1.0) - left(Stencil::Phi2, 1.0), 1.0, 1e-6);
}

// ---- Kernel<S>::first ------------------------------------------------------------

template <Stencil S>
void check_first() {
  using K = Kernel<S>;
  constexpr int W = K::width;
  std::vector<double> ps;
  for (int k = -24; k <= 24; ++k) {  // integers and half-integers, and their neighbours
    const double b = 0.5 * k;
    ps.push_back(b);
    ps.push_back(std::nextafter(b, -100.0));
    ps.push_back(std::nextafter(b, 100.0));
    ps.push_back(b + 1e-12);
    ps.push_back(b - 1e-12);
  }
  std::mt19937_64 gen(99);
  std::uniform_real_distribution<double> u(-13.0, 13.0);
  for (int k = 0; k < 2000; ++k) ps.push_back(u(gen));

  for (double p : ps) {
    const long f = K::first(p);
    double inside = 0.0, all = 0.0, outside_max = 0.0;
    int positive = 0;
    const long c = static_cast<long>(std::floor(p));
    for (long j = c - 6; j <= c + 6; ++j) {
      const double w = K::phi(p - static_cast<double>(j));
      all += w;
      if (j >= f && j < f + W) {
        inside += w;
        if (w > 0.0) ++positive;
      } else {
        outside_max = std::max(outside_max, w);
      }
    }
    // Everything with weight lies in [first, first + W): at worst a neighbour of a
    // support end carries a weight of round-off size.
    EXPECT_LE(outside_max, 1e-15) << "p=" << p;
    EXPECT_NEAR(inside, all, 1e-15) << "p=" << p;
    EXPECT_NEAR(inside, 1.0, kTol) << "p=" << p;
    // The window is no wider than needed: at most one end point (at distance
    // exactly W/2) may carry zero weight.
    EXPECT_GE(positive, W - 1) << "p=" << p;
    // The window is centred: p lies within half a cell of its middle.
    EXPECT_LE(std::fabs(p - (static_cast<double>(f) + 0.5 * (W - 1))), 0.5 + 1e-12) << "p=" << p;
  }
  // Generic (non-integer, non-half-integer) offsets use all W points.
  for (double p : {0.3, -0.3, 1.7, -2.2, 7.9, -7.9}) {
    const long f = K::first(p);
    for (int k = 0; k < W; ++k) EXPECT_GT(K::phi(p - static_cast<double>(f + k)), 0.0) << "p=" << p;
  }
}

TEST(Stencil, KernelFirstCoversSupport) {
  {
    SCOPED_TRACE("phi2");
    check_first<Stencil::Phi2>();
  }
  {
    SCOPED_TRACE("phi3");
    check_first<Stencil::Phi3>();
  }
  {
    SCOPED_TRACE("phi4");
    check_first<Stencil::Phi4>();
  }
  {
    SCOPED_TRACE("phi4c");
    check_first<Stencil::Phi4c>();
  }
  // Explicit values.
  EXPECT_EQ(Kernel<Stencil::Phi2>::first(2.0), 2);
  EXPECT_EQ(Kernel<Stencil::Phi2>::first(2.7), 2);
  EXPECT_EQ(Kernel<Stencil::Phi2>::first(-0.2), -1);
  EXPECT_EQ(Kernel<Stencil::Phi3>::first(2.49), 1);
  EXPECT_EQ(Kernel<Stencil::Phi3>::first(2.51), 2);
  EXPECT_EQ(Kernel<Stencil::Phi3>::first(-0.2), -1);
  EXPECT_EQ(Kernel<Stencil::Phi3>::first(-0.7), -2);
  EXPECT_EQ(Kernel<Stencil::Phi4>::first(2.0), 1);
  EXPECT_EQ(Kernel<Stencil::Phi4>::first(2.99), 1);
  EXPECT_EQ(Kernel<Stencil::Phi4>::first(-0.2), -2);
  EXPECT_EQ(Kernel<Stencil::Phi4c>::first(-0.2), -2);
}

}  // namespace
