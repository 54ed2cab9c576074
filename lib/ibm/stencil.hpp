// Discrete delta functions of the immersed boundary method, seed eqs. 6.7–6.11:
// δ(x) = φ(x)φ(y)φ(z) with one of four one-dimensional kernels.
#pragma once

#include <cmath>

namespace lbib::ibm {

enum class Stencil : int { Phi2 = 2, Phi3 = 3, Phi4 = 4, Phi4c = 5 };

// eq. 6.11: linear, support 2.
inline double phi2(double x) {
  const double r = std::fabs(x);
  return r < 1.0 ? 1.0 - r : 0.0;
}

// eq. 6.10: support 3.
inline double phi3(double x) {
  const double r = std::fabs(x);
  if (r <= 0.5) return (1.0 + std::sqrt(1.0 - 3.0 * r * r)) / 3.0;
  if (r < 1.5) return (5.0 - 3.0 * r - std::sqrt(std::fmax(0.0, -2.0 + 6.0 * r - 3.0 * r * r))) / 6.0;
  return 0.0;
}

// eq. 6.8: Peskin's 4-point function.
inline double phi4(double x) {
  const double r = std::fabs(x);
  if (r <= 1.0) return (3.0 - 2.0 * r + std::sqrt(1.0 + 4.0 * r - 4.0 * r * r)) / 8.0;
  if (r < 2.0) return (5.0 - 2.0 * r - std::sqrt(std::fmax(0.0, -7.0 + 12.0 * r - 4.0 * r * r))) / 8.0;
  return 0.0;
}

// eq. 6.9: cosine approximation of φ4.
inline double phi4c(double x) {
  const double r = std::fabs(x);
  return r < 2.0 ? 0.25 * (1.0 + std::cos(M_PI * x / 2.0)) : 0.0;
}

// a·b + c in one rounding where the machine has FMA, in two where it has not: the
// same value wherever the weights are computed. (Left to the compiler's
// contraction, the same expression was fused differently in different inlining
// contexts, so the separable support and node_stencil could differ in the last
// bit.)
inline double mul_add(double a, double b, double c) {
#ifdef __FMA__
  return std::fma(a, b, c);
#else
  return a * b + c;
#endif
}

// sin(πt/2) and cos(πt/2) for t in [0, 1), for the cosine kernel's weights: t is
// folded to u = min(t, 1 − t) in [0, 1/2] (1 − t is exact there), and both are
// Taylor polynomials in u (sin odd to u¹⁷, cos even to u¹⁶; the first terms left
// out are below 1e-19 and 3e-18 at u = 1/2), evaluated by Horner in u². Within a few ulps of
// std::sin and std::cos (tests/unit/test_stencil.cpp), and several times cheaper
// than the two library calls per axis, which were half the cost of φ4c spreading.
namespace detail {
// c[k] = (−1)^⌊k/2⌋ (π/2)^k / k!, in long double and rounded once.
struct HalfPiSeries {
  double c[18];
  constexpr HalfPiSeries() : c{} {
    long double term = 1.0L;
    const long double h = 1.57079632679489661923132169163975144L;
    for (int k = 0; k < 18; ++k) {
      c[k] = static_cast<double>((k / 2) % 2 == 0 ? term : -term);
      term = term * h / static_cast<long double>(k + 1);
    }
  }
};
inline constexpr HalfPiSeries kHalfPi{};
}  // namespace detail

inline void sincos_half_pi(double t, double& s, double& c) {
  const double* k = detail::kHalfPi.c;
  const bool fold = t > 0.5;
  const double u = fold ? 1.0 - t : t, v = u * u;
  double ps = k[17], pc = k[16];
  for (int j = 15; j >= 1; j -= 2) ps = mul_add(ps, v, k[j]);
  for (int j = 14; j >= 0; j -= 2) pc = mul_add(pc, v, k[j]);
  const double sn = ps * u;
  s = fold ? pc : sn;
  c = fold ? sn : pc;
}

// Compile-time description of a kernel: support width, first support index, and
// weights(p, i0, w): w[k] = φ(p − (i0 + k)) for the W support points of p at once.
// All W distances share one fractional offset t, and with it one root or one
// sine/cosine pair (the square roots of eqs. 6.8 and 6.10 are the same for the four
// or three points, and φ4c's cosines at spacing π/2 are ±cos, ±sin of one angle):
// W times fewer roots than W calls of phi(), equal to them to round-off.
template <Stencil S>
struct Kernel;

template <>
struct Kernel<Stencil::Phi2> {
  static constexpr int width = 2;
  static double phi(double x) { return phi2(x); }
  static long first(double p) { return static_cast<long>(std::floor(p)); }
  static void weights(double p, long i0, double* w) {
    const double t = p - static_cast<double>(i0);  // in [0, 1)
    w[0] = 1.0 - t;
    w[1] = t;
  }
};
template <>
struct Kernel<Stencil::Phi3> {
  static constexpr int width = 3;
  static double phi(double x) { return phi3(x); }
  static long first(double p) { return static_cast<long>(std::floor(p + 0.5)) - 1; }
  static void weights(double p, long i0, double* w) {
    const double t = p - static_cast<double>(i0 + 1);  // offset from the middle point, in [-1/2, 1/2)
    const double s = std::sqrt(mul_add(-3.0 * t, t, 1.0));
    w[0] = (mul_add(-3.0, t, 2.0) - s) / 6.0;
    w[1] = (1.0 + s) / 3.0;
    w[2] = (mul_add(3.0, t, 2.0) - s) / 6.0;
  }
};
template <>
struct Kernel<Stencil::Phi4> {
  static constexpr int width = 4;
  static double phi(double x) { return phi4(x); }
  static long first(double p) { return static_cast<long>(std::floor(p)) - 1; }
  static void weights(double p, long i0, double* w) {
    const double t = p - static_cast<double>(i0 + 1);  // in [0, 1)
    const double s = std::sqrt(mul_add(-4.0 * t, t, mul_add(4.0, t, 1.0)));
    const double a = mul_add(-2.0, t, 3.0), b = mul_add(2.0, t, 1.0);
    w[0] = (a - s) / 8.0;
    w[1] = (a + s) / 8.0;
    w[2] = (b + s) / 8.0;
    w[3] = (b - s) / 8.0;
  }
};
template <>
struct Kernel<Stencil::Phi4c> {
  static constexpr int width = 4;
  static double phi(double x) { return phi4c(x); }
  static long first(double p) { return static_cast<long>(std::floor(p)) - 1; }
  static void weights(double p, long i0, double* w) {
    const double t = p - static_cast<double>(i0 + 1);  // in [0, 1)
    double s, c;
    sincos_half_pi(t, s, c);
    w[0] = 0.25 * (1.0 - s);
    w[1] = 0.25 * (1.0 + c);
    w[2] = 0.25 * (1.0 + s);
    w[3] = 0.25 * (1.0 - c);
  }
};

// Run-time value of a kernel (tests, charts).
inline double phi(Stencil s, double x) {
  switch (s) {
    case Stencil::Phi2: return phi2(x);
    case Stencil::Phi3: return phi3(x);
    case Stencil::Phi4: return phi4(x);
    case Stencil::Phi4c: return phi4c(x);
  }
  return 0.0;
}

inline int width(Stencil s) { return s == Stencil::Phi2 ? 2 : (s == Stencil::Phi3 ? 3 : 4); }

}  // namespace lbib::ibm
