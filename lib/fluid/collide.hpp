// Per-cell collision with Guo forcing (BGK, TRT, MRT), written so that a loop over
// cells around it vectorises: every loop over directions is unrolled at compile
// time and every lattice constant folds, so the body is straight-line arithmetic
// on 19 values. Internal to lib/fluid.
//
// The arithmetic is regrouped against the reference kernel (lib/fluid/reference.cpp):
// pair sums and differences give the moments and the pairs' even and odd parts,
// and the TRT update of a pair is folded into two short polynomials in c·u and c·F
// with per-step and per-weight-class coefficients (see collide()). That is about a
// third fewer operations, which is what the one-core step is limited by; results
// agree with the reference to round-off, not bit for bit
// (tests/unit/test_fluid_kernels.cpp).
#pragma once

#include <type_traits>
#include <utility>

#include "fluid/d3q19.hpp"
#include "fluid/fluid.hpp"

namespace lbib::fluid::kernel {

using namespace d3q19;

template <int I>
using Int = std::integral_constant<int, I>;

template <class Fn, int... I>
inline __attribute__((always_inline)) void unroll_impl(Fn&& fn, std::integer_sequence<int, I...>) {
  (fn(Int<I>{}), ...);
}
// fn(Int<0>{}), ..., fn(Int<N-1>{}): a loop over directions the compiler cannot
// leave rolled (a rolled one keeps lattice constants in memory and blocks the
// vectoriser's if-conversion of the zero-component cases).
template <int N, class Fn>
inline __attribute__((always_inline)) void unroll(Fn&& fn) {
  unroll_impl(fn, std::make_integer_sequence<int, N>{});
}

// c_q · a with the zero components left out, in component order.
template <int q, class Real>
inline __attribute__((always_inline)) Real cdot(Real a0, Real a1, Real a2) {
  Real s = Real(0);
  bool first = true;
  auto add = [&](auto C, Real v) {
    constexpr int c = decltype(C)::value;
    if constexpr (c == 1) {
      s = first ? v : s + v;
      first = false;
    } else if constexpr (c == -1) {
      s = first ? -v : s - v;
      first = false;
    }
  };
  add(Int<cx[q]>{}, a0);
  add(Int<cy[q]>{}, a1);
  add(Int<cz[q]>{}, a2);
  return s;
}

// ---- MRT moment basis (d'Humières et al. 2002), as polynomials of c -------------
// Only the moments whose rate may differ from the TRT rate of their parity are
// needed by the kernel: e, ε, 3πxx, πww (even) and mx, my, mz (odd; the base odd
// rate ω- of the MRT step is s_q, so q needs no correction). The full basis is
// built in reference.cpp.
enum Moment : int { kE = 0, kEps, kPiXX, kPiWW, kMX, kMY, kMZ, kMoments };

constexpr int basis(int k, int q) {
  const int x = cx[q], y = cy[q], z = cz[q], c2 = x * x + y * y + z * z;
  switch (k) {
    case kE: return 19 * c2 - 30;
    case kEps: return (21 * c2 * c2 - 53 * c2 + 24) / 2;
    case kPiXX: return (3 * c2 - 5) * (3 * x * x - c2);
    case kPiWW: return (3 * c2 - 5) * (y * y - z * z);
    case kMX: return (y * y - z * z) * x;
    case kMY: return (z * z - x * x) * y;
    case kMZ: return (x * x - y * y) * z;
    default: return 0;
  }
}
constexpr int norm2(int k) {
  int s = 0;
  for (int q = 0; q < Q; ++q) s += basis(k, q) * basis(k, q);
  return s;
}
constexpr bool even_moment(int k) { return k <= kPiWW; }

// ---- rates ------------------------------------------------------------------------
template <class Real>
struct Coeffs {
  Real wp, wm;  // ω+ and ω- (BGK: equal; MRT: 1/τ and the q rate)
  Real kp, km;  // 1 − ω+/2 and 1 − ω-/2 (Guo's prefactors)
  // The folded TRT update (collide()): 1 − ω+ for the rest population, (1 − ω±)/2
  // for a pair's sum and difference, 9/2 ω+ and 3 ω- (times w ρ), and per weight
  // class (rest, axis, diagonal) 9 w (1 − ω+/2), 3 w (1 − ω+/2), 3 w (1 − ω-/2).
  Real a0, ap, am, p45, s3;
  Real q9[3], k3[3], t3[3];
  // MRT: −(s_k − s_base)/|M_k|² for the moments of `Moment`, base = ω± of its parity.
  Real c[kMoments];
};

inline double trt_odd_rate(const Relaxation& r) { return 1.0 / (0.5 + r.magic / (r.tau - 0.5)); }

template <class Real>
Coeffs<Real> coeffs(const Relaxation& r) {
  const double wp = 1.0 / r.tau;
  double wm = wp;
  if (r.collision == Collision::TRT) wm = trt_odd_rate(r);
  if (r.collision == Collision::MRT) wm = r.mrt.s_q > 0.0 ? r.mrt.s_q : trt_odd_rate(r);
  const double kp = 1.0 - 0.5 * wp, km = 1.0 - 0.5 * wm;
  Coeffs<Real> k{};
  k.wp = Real(wp);
  k.wm = Real(wm);
  k.kp = Real(kp);
  k.km = Real(km);
  k.a0 = Real(1.0 - wp);
  k.ap = Real(0.5 * (1.0 - wp));
  k.am = Real(0.5 * (1.0 - wm));
  k.p45 = Real(4.5 * wp);
  k.s3 = Real(3.0 * wm);
  const double wc[3] = {w[0], w[1], w[7]};
  for (int c = 0; c < 3; ++c) {
    k.q9[c] = Real(9.0 * wc[c] * kp);
    k.k3[c] = Real(3.0 * wc[c] * kp);
    k.t3[c] = Real(3.0 * wc[c] * km);
  }
  const double s[kMoments] = {r.mrt.s_e, r.mrt.s_eps, r.mrt.s_pi, r.mrt.s_pi, r.mrt.s_m, r.mrt.s_m, r.mrt.s_m};
  for (int m = 0; m < kMoments; ++m) {
    const double base = even_moment(m) ? wp : wm;
    k.c[m] = r.collision == Collision::MRT ? Real(-(s[m] - base) / norm2(m)) : Real(0);
  }
  return k;
}

// Weight class of direction q: 0 rest, 1 axis, 2 diagonal.
constexpr int weight_class(int q) { return q == 0 ? 0 : (q <= 6 ? 1 : 2); }

// ---- the collision ------------------------------------------------------------------
// f: the 19 shifted populations of one cell, replaced by their post-collision
// values; F: force density; returns ρ (for the bounce-back of moving walls).
//
// TRT (and BGK, ω- = ω+) on the pairs (a, ā), c = c_a, feq = even ± odd, S = S+ ± S-:
//   even = w (ρ−1) + w ρ (9/2 (c·u)² − 3/2 u²),  odd = 3 w ρ (c·u)
//   S+   = w (9 (c·u)(c·F) − 3 u·F),             S-  = 3 w (c·F)
// (the first term of `even` is the shift by the rest weight, see fluid.hpp), and
//   f+* = f+ − ω+ (f+ − even) + (1 − ω+/2) S+,  f−* likewise with ω-, odd, S-.
// With s = f_a + f_ā = 2 f+, d = f_a − f_ā = 2 f−, B = w(ρ−1) − 3/2 w ρ u² that is
//   f+* = (1−ω+)/2 s + (9/2 ω+ w ρ)(c·u)² + 9 w (1−ω+/2)(c·u)(c·F) + [ω+ B − 3 w (1−ω+/2) u·F]
//   f−* = (1−ω-)/2 d + (3 ω- w ρ)(c·u) + 3 w (1−ω-/2)(c·F)
// where every bracket but the powers of c·u, c·F is the same for all pairs of one
// weight, and f_a* = f+* + f−*, f_ā* = f+* − f−*.
// MRT adds, for each moment k of `Moment` whose rate s_k differs from the TRT rate
// s_b of its parity, −(s_k − s_b)(Δm_k + S_k/2) M_k/|M_k|² with Δm = M(f − feq),
// S = M(Guo source): the moment-space step m* = m − S(m − meq) + (I − S/2) M S_guo
// differs from TRT's only along those rows, which are orthogonal to the others.
template <Collision C, class Real>
inline __attribute__((always_inline)) Real collide(Real* f, Real F0, Real F1, Real F2, const Coeffs<Real>& k) {
  Real s[Q / 2], d[Q / 2];
  unroll<Q / 2>([&](auto P) {
    constexpr int p = decltype(P)::value, a = 2 * p + 1;
    s[p] = f[a] + f[a + 1];
    d[p] = f[a] - f[a + 1];
  });
  Real m = f[0];
  unroll<Q / 2>([&](auto P) { m += s[decltype(P)::value]; });
  const Real rho = Real(1) + m;
  const Real inv = Real(1) / rho;
  // Σ f c = Σ_pairs c_a d_a (the odd-index direction of each pair has c_a).
  auto pair_moment = [&](auto Axis) {
    constexpr int ax = decltype(Axis)::value;
    Real j = Real(0);
    unroll<Q / 2>([&](auto P) {
      constexpr int p = decltype(P)::value, a = 2 * p + 1;
      constexpr int c = ax == 0 ? cx[a] : (ax == 1 ? cy[a] : cz[a]);
      if constexpr (c == 1) j += d[p];
      if constexpr (c == -1) j -= d[p];
    });
    return j;
  };
  const Real u0 = (pair_moment(Int<0>{}) + Real(0.5) * F0) * inv;
  const Real u1 = (pair_moment(Int<1>{}) + Real(0.5) * F1) * inv;
  const Real u2 = (pair_moment(Int<2>{}) + Real(0.5) * F2) * inv;
  const Real usq = u0 * u0 + u1 * u1 + u2 * u2;
  const Real uF = u0 * F0 + u1 * F1 + u2 * F2;
  // Per weight class: w ρ, B, and the brackets of the folded update.
  Real wr[3], B[3], P[3], R[3], S[3];
  unroll<3>([&](auto Cl) {
    constexpr int cl = decltype(Cl)::value;
    constexpr double wc = cl == 0 ? w[0] : (cl == 1 ? w[1] : w[7]);
    wr[cl] = Real(wc) * rho;
    B[cl] = Real(wc) * (rho - Real(1)) - Real(1.5) * wr[cl] * usq;
    P[cl] = k.p45 * wr[cl];
    R[cl] = k.wp * B[cl] - k.k3[cl] * uF;
    S[cl] = k.s3 * wr[cl];
  });
  // The pairs' update and the MRT corrections below are lambdas forced inline: with
  // the MRT body GCC's inliner stopped short in the kernel's tail line (a second copy
  // of the cell update in the same function) and left them as calls there, so that
  // loop was not vectorised ("control flow in loop"): MRT float around a solid ran
  // ~80 % slower per fluid cell than the periodic box, and double MRT could not use
  // the blocked loop at all. (The pairs' update is TRT's too: its kernels came out
  // scheduled a little otherwise, no faster or slower by lbib_bench_ab.)
  Real r0 = Real(0);                    // MRT: non-equilibrium + half source of the rest population
  Real rp[Q / 2] = {}, rm[Q / 2] = {};  // ... of the pairs' even and odd parts
  if constexpr (C == Collision::MRT) r0 = (f[0] - B[0]) - Real(1.5 * w[0]) * uF;
  f[0] = k.a0 * f[0] + R[0];
  unroll<Q / 2>([&](auto Pp) __attribute__((always_inline)) {
    constexpr int p = decltype(Pp)::value, a = 2 * p + 1, b = a + 1, cl = weight_class(a);
    const Real cu = cdot<a>(u0, u1, u2);
    const Real cF = cdot<a>(F0, F1, F2);
    if constexpr (C == Collision::MRT) {
      // (f+ − even) + S+/2 and (f− − odd) + S−/2
      rp[p] = Real(0.5) * s[p] - (Real(4.5) * wr[cl] * cu * cu + B[cl]) +
              Real(0.5 * w[a]) * (Real(9) * cu * cF - Real(3) * uF);
      rm[p] = Real(0.5) * d[p] - Real(3) * wr[cl] * cu + Real(1.5 * w[a]) * cF;
    }
    const Real np = k.ap * s[p] + P[cl] * cu * cu + k.q9[cl] * cu * cF + R[cl];
    const Real nm = k.am * d[p] + S[cl] * cu + k.t3[cl] * cF;
    f[a] = np + nm;
    f[b] = np - nm;
  });
  if constexpr (C == Collision::MRT) {
    // Moment k of r: even k: M_k0 r0 + 2 Σ_p M_ka rp; odd k: 2 Σ_p M_ka rm. Then
    // f += c_k (that) M_k: on the pair's even part for even k, odd part for odd k.
    unroll<kMoments>([&](auto K) __attribute__((always_inline)) {
      constexpr int mk = decltype(K)::value;
      constexpr bool ev = even_moment(mk);
      Real sum = Real(0);
      if constexpr (ev && basis(mk, 0) != 0) sum = Real(basis(mk, 0)) * r0;
      unroll<Q / 2>([&](auto Pp) __attribute__((always_inline)) {
        constexpr int p = decltype(Pp)::value, a = 2 * p + 1;
        constexpr int mka = 2 * basis(mk, a);
        if constexpr (mka != 0) sum += Real(mka) * (ev ? rp[p] : rm[p]);
      });
      const Real amp = k.c[mk] * sum;
      if constexpr (ev && basis(mk, 0) != 0) f[0] += Real(basis(mk, 0)) * amp;
      unroll<Q / 2>([&](auto Pp) __attribute__((always_inline)) {
        constexpr int p = decltype(Pp)::value, a = 2 * p + 1, b = a + 1;
        constexpr int mka = basis(mk, a);
        if constexpr (mka != 0) {
          const Real dd = Real(mka) * amp;
          f[a] += dd;
          if constexpr (ev) f[b] += dd;
          else f[b] -= dd;
        }
      });
    });
  }
  return rho;
}

}  // namespace lbib::fluid::kernel
