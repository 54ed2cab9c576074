#include "fluid/fluid.hpp"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <limits>
#include <type_traits>
#include <utility>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "bit_runs.hpp"
#include "fluid/collide.hpp"
#include "fluid/d3q19.hpp"
#include "fluid/memory.hpp"
#include "fluid/noise.hpp"
#include "fluid/parallel.hpp"

namespace lbib::fluid {

namespace {

using namespace d3q19;
using kernel::Coeffs;
using kernel::unroll;

// The density test of the step, in the storage precision and summation order of
// the kernel (collide.hpp): catches NaN/inf and collapsed density.
// Both comparisons are evaluated (`&`, not `&&`): see run_cells_impl.
template <class Real>
inline bool bad_density(Real rho) {
  return !((rho > Real(0)) & (rho < Real(1e30)));
}

// Bounds on every stored post-step population that keep every next density in
// [0.1, 1 + 19e28] (ρ = 1 + Σ f~ over 19 incoming values), so that the next step
// cannot meet a bad one: f~_q >= −0.9 w_q and f~_q <= 1e28. NaN fails both.
template <class Real>
inline bool out_of_bounds(Real v, Real lo) {
  return !((v >= lo) & (v <= Real(1e28)));
}

// The same bounds for the 19 post-collision values of a cell, cheaply: the minimum
// of each weight class (rest, 6 axis, 12 diagonal links) against its bound, and the
// sum (whose exact value is the cell's ρ − 1) for NaN/inf and the upper bound: if
// every f~_q >= −0.9 w_q and Σ f~_q <= 1e28, each f~_q <= 1e28 + 1. A NaN that a
// minimum passes over still turns the sum into NaN. About 2 operations per value
// against 5 for a test per value, in the one loop that has to be cheap.
template <class Real>
inline __attribute__((always_inline)) bool cell_out_of_bounds(const Real* f) {
  static_assert(w[1] == w[6] && w[7] == w[18] && w[6] != w[7], "d3q19 order: rest, 6 axis, 12 diagonal");
  auto mn = [](Real a, Real b) { return b < a ? b : a; };
  Real axis = f[1], diag = f[7], sum = f[0];
  kernel::unroll<5>([&](auto I) { axis = mn(axis, f[decltype(I)::value + 2]); });
  kernel::unroll<11>([&](auto I) { diag = mn(diag, f[decltype(I)::value + 8]); });
  kernel::unroll<Q - 1>([&](auto I) { sum += f[decltype(I)::value + 1]; });
  return !((f[0] >= Real(-0.9 * w[0])) & (axis >= Real(-0.9 * w[1])) & (diag >= Real(-0.9 * w[7])) &
           (sum <= Real(1e28)));
}

template <int I, class T>
using Each = T;

// ρ − 1 and j = Σ c f of one cell's 19 shifted populations f (in double), in the
// one order that moments() and the row passes share. By opposite pairs (q, opp q):
// s_k = f_q + f_opp and d_k = f_q − f_opp, then ρ − 1 = f_0 + Σ s_k and each j_a the
// signed sum of the 5 d_k with c_a ≠ 0, as short trees: 39 additions (a sum per
// moment over its links took 45), no zero terms, chains at most 5 deep (a 19-deep
// chain kept the vectorised row pass waiting). In the row pass alone, L2-resident,
// this form is 9–11 % faster than the sums per moment (which kept 7 partial trees
// over the 19 values live and spilled more of them).
// Pair k (1..9) is links 2k − 1 and 2k; the table below holds the c of each pair as
// moment_sums() uses it, checked at compile time against the velocity set.
constexpr bool moment_pairs_match() {
  // coefficient of d_k in j_x, j_y, j_z as written in moment_sums()
  constexpr int jx[10] = {0, 1, 0, 0, 1, 1, 1, 1, 0, 0};
  constexpr int jy[10] = {0, 0, 1, 0, 1, -1, 0, 0, 1, 1};
  constexpr int jz[10] = {0, 0, 0, 1, 0, 0, 1, -1, 1, -1};
  for (int k = 1; k <= 9; ++k) {
    const int q = 2 * k - 1;
    if (opposite(q) != q + 1 || cx[q + 1] != -cx[q] || cy[q + 1] != -cy[q] || cz[q + 1] != -cz[q]) return false;
    if (cx[q] != jx[k] || cy[q] != jy[k] || cz[q] != jz[k]) return false;
  }
  return cx[0] == 0 && cy[0] == 0 && cz[0] == 0;
}
static_assert(moment_pairs_match(), "d3q19 pairs of moment_sums()");
inline __attribute__((always_inline)) void moment_sums(const double* f, double& m, double& j0, double& j1,
                                                       double& j2) {
  const double s1 = f[1] + f[2], d1 = f[1] - f[2];      // ( 1,  0,  0)
  const double s2 = f[3] + f[4], d2 = f[3] - f[4];      // ( 0,  1,  0)
  const double s3 = f[5] + f[6], d3 = f[5] - f[6];      // ( 0,  0,  1)
  const double s4 = f[7] + f[8], d4 = f[7] - f[8];      // ( 1,  1,  0)
  const double s5 = f[9] + f[10], d5 = f[9] - f[10];    // ( 1, -1,  0)
  const double s6 = f[11] + f[12], d6 = f[11] - f[12];  // ( 1,  0,  1)
  const double s7 = f[13] + f[14], d7 = f[13] - f[14];  // ( 1,  0, -1)
  const double s8 = f[15] + f[16], d8 = f[15] - f[16];  // ( 0,  1,  1)
  const double s9 = f[17] + f[18], d9 = f[17] - f[18];  // ( 0,  1, -1)
  m = (((f[0] + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))) + (s8 + s9);
  j0 = ((d1 + d4) + (d5 + d6)) + d7;
  j1 = ((d2 + d4) + (d8 - d5)) + d9;
  j2 = ((d3 + d6) - d7) + (d8 - d9);
}

#if defined(__AVX512F__)
// The last r (0 < r < V) cells of a run as one vector line: dst[0, V) = src[0, r)
// and then copies of src[0] (a copy of a real cell, so that the padding lanes
// compute what lane 0 does and raise no flag of their own); store_tail writes
// back lanes [0, r) only. Masked loads and stores touch nothing beyond r.
inline void load_tail(float* dst, const float* src, int r) {
  _mm512_store_ps(dst, _mm512_mask_loadu_ps(_mm512_set1_ps(src[0]), __mmask16((1u << r) - 1), src));
}
inline void load_tail(double* dst, const double* src, int r) {
  _mm512_store_pd(dst, _mm512_mask_loadu_pd(_mm512_set1_pd(src[0]), __mmask8((1u << r) - 1), src));
}
inline void store_tail(float* dst, const float* src, int r) {
  _mm512_mask_storeu_ps(dst, __mmask16((1u << r) - 1), _mm512_load_ps(src));
}
inline void store_tail(double* dst, const double* src, int r) {
  _mm512_mask_storeu_pd(dst, __mmask8((1u << r) - 1), _mm512_load_pd(src));
}
#endif

// Collision and streaming of the cells [x0, x1) of one row. pp_q + x is where
// population q of cell x is read; its post-collision value q goes to pp_{opp q} + x
// (the AA pattern's slot swap, see fluid.hpp): both parities run this loop, only
// the pointers differ. Iterations touch disjoint slots, which `ivdep` asserts to
// the compiler (it cannot prove the 19 pointers into one array apart).
// Why the loop is written so (checked with -fopt-info-vec; each was "not vectorised"):
// - the 19 pointers are separate parameters, not an array: GCC copies an array of
//   pointers as one aggregate, keeps it in memory and then sees each access as a
//   load through a loop-variant pointer ("no vectype for stmt");
// - `GCC ivdep`, not `omp simd`: OpenMP lowering turns the cell's f[19], whose
//   address the (later inlined) collision takes, into a per-lane "simd array" and
//   the vectoriser then gives up on its stores ("not suitable for scatter store");
//   an OpenMP reduction clause likewise leaves only its combining loop vectorised;
// - the flags are plain `|=` reductions of `&`-combined compares (a short-circuit
//   `&&` would make the second compare conditional, and a floating-point compare
//   may trap, so GCC would not if-convert the body).
template <Collision C, bool HasField, class Real, int... I>
void run_cells_impl(std::integer_sequence<int, I...>, int64_t x0, int64_t x1, int64_t gap,
                    const double* __restrict frow, const Real* bF, const Coeffs<Real>& k,
                    Real* __restrict rho_buf, int& bad, int& suspect, Each<I, Real*>... pp) {
  const Real bF0 = bF[0], bF1 = bF[1], bF2 = bF[2];
  // Flags as wide as Real: with a 32-bit flag GCC sizes the vector by the int (16
  // lanes) and runs the double body as two interleaved vectors, which no longer
  // fit the register file (spills, ~15 % slower).
  using Flag = std::conditional_t<sizeof(Real) == 8, int64_t, int32_t>;
  Flag bad_l = 0, sus_l = 0;
  // The cell update, written once for the loops below: population q of cell x at
  // SLOT(x) (over the pack I), its force from FORCE, its density to RHO. The run's
  // cells use the run's pointers; the tail below, a local copy.
#define LBIB_CELL_AT(x, SLOT, FORCE, RHO)                            \
  {                                                                  \
    Real f[Q] = {SLOT(x)...};                                        \
    Real F0 = bF0, F1 = bF1, F2 = bF2;                               \
    if constexpr (HasField) {                                        \
      F0 = Real(FORCE[3 * (x)]);                                     \
      F1 = Real(FORCE[3 * (x) + 1]);                                 \
      F2 = Real(FORCE[3 * (x) + 2]);                                 \
    }                                                                \
    const Real rho = kernel::collide<C>(f, F0, F1, F2, k);           \
    bad_l |= bad_density(rho);                                       \
    RHO[x] = rho;                                                    \
    sus_l |= cell_out_of_bounds(f);                                  \
    ((SLOT(x) = f[opposite(I)]), ...);                               \
  }
#define LBIB_RUN_SLOT(x) pp[x]
#define LBIB_FLUID_CELL(x) LBIB_CELL_AT(x, LBIB_RUN_SLOT, frow, rho_buf)
  // Blocks of one cache line of each of the 19 streams, and before each
  // block a software prefetch (for writing: the lines are written back) of the line
  // 8 blocks ahead. The hardware prefetchers lose some of 19 concurrent streams as
  // soon as a row does a little scattered work too (the bounce-back of walls normal
  // to x, the ghost copies of periodic row ends): without this one core ran about a
  // third slower there, and 20-35 % slower even in the plain periodic box. Prefetching a
  // whole block of lines at once floods the miss buffers, and a run-time block end
  // costs a vector loop set-up per block: both were slower still
  // (docs/performance.md). The remainder of a run (< one line) is one masked vector
  // line with AVX-512 (below), a scalar loop otherwise. (Every variant, the MRT ones
  // included, since collide()'s MRT loops are forced inline: see there.)
  constexpr int64_t V = 64 / int64_t(sizeof(Real)), ahead = 8 * V;
  {
    int64_t xb = x0;
    for (; xb + V <= x1; xb += V) {
      // (past the run's end, the same distance into the next run: its first 7
      // lines; a next run shorter than that is overshot into solid again, harmless)
      const int64_t at = xb + ahead < x1 ? xb + ahead : xb + ahead + gap;
      ((__builtin_prefetch(pp + at, 1, 3)), ...);
#pragma GCC ivdep
      for (int64_t x = xb; x < xb + V; ++x) LBIB_FLUID_CELL(x)
    }
#if defined(__AVX512F__)
    // The remainder (fewer cells than a line) as one more vector line on a local
    // copy: as a scalar loop each of its cells cost ~6 vector cells in float and
    // ~3 in double (most rows through a solid end their runs so; the solid sphere
    // of lbib_bench_fluid spent 12 % of its float step there). The same cell
    // update as the scalar loop below, to round-off: without a force field GCC compiles
    // the scalar loop's force terms otherwise than the vector lines', and a cell
    // may differ in its last bits (as the vector blocks above always could).
    if (const int r = int(x1 - xb); r > 0) {
      alignas(64) Real tail[Q][V];
      alignas(64) Real rho_t[V];
      alignas(64) double force_t[3 * V];
      ((load_tail(tail[I], pp + xb, r)), ...);
      if constexpr (HasField)
        for (int l = 0; l < V; ++l)
          for (int c = 0; c < 3; ++c) force_t[3 * l + c] = frow[3 * (xb + (l < r ? l : 0)) + c];
#define LBIB_TAIL_SLOT(x) tail[I][x]
#pragma GCC ivdep
      for (int64_t x = 0; x < V; ++x) LBIB_CELL_AT(x, LBIB_TAIL_SLOT, force_t, rho_t)
#undef LBIB_TAIL_SLOT
      ((store_tail(pp + xb, tail[I], r)), ...);
      for (int l = 0; l < r; ++l) rho_buf[xb + l] = rho_t[l];
      xb = x1;
    }
#endif
    // (Without AVX-512 the remainder; with it, no cell is left here. The loop stays
    // compiled there too: in an #else, GCC shaped the kernel otherwise and the
    // float sphere of lbib_bench_fluid ran 5 % slower, lbib_bench_ab.)
    for (int64_t x = xb; x < x1; ++x) LBIB_FLUID_CELL(x)
  }
#undef LBIB_FLUID_CELL
#undef LBIB_RUN_SLOT
#undef LBIB_CELL_AT
  bad |= int(bad_l != 0);
  suspect |= int(sus_l != 0);
}

template <Collision C, bool HasField, class Real, int... I>
inline void run_cells_unpack(std::integer_sequence<int, I...> seq, Real* const* p, int64_t x0, int64_t x1,
                             int64_t gap, const double* frow, const Real* bF, const Coeffs<Real>& k,
                             Real* rho_buf, int& bad, int& suspect) {
  run_cells_impl<C, HasField, Real>(seq, x0, x1, gap, frow, bF, k, rho_buf, bad, suspect, p[I]...);
}

template <Collision C, bool HasField, class Real>
inline void run_cells(Real* const* p, int64_t x0, int64_t x1, int64_t gap, const double* frow, const Real* bF,
                      const Coeffs<Real>& k, Real* rho_buf, int& bad, int& suspect) {
  run_cells_unpack<C, HasField, Real>(std::make_integer_sequence<int, Q>{}, p, x0, x1, gap, frow, bF, k, rho_buf,
                                      bad, suspect);
}

// ---- thermal fluctuations -----------------------------------------------------------
// Fluctuating BGK/TRT (Adhikari et al. 2005; Dünweg, Schiller and Ladd 2007, in the
// form for two rates): the equilibrium fluctuations of the populations about a fluid
// at rest are <δf_i δf_j> = μ ρ w_i δ_ij on the non-conserved subspace, μ = kT/c_s²
// = 3 kT, which gives every cell <ρ u_a²> = kT and <δρ²> = 3 kT ρ. A relaxation by
// 1 − λ of a mode keeps that variance if it adds noise of variance λ (2 − λ) times
// it. The modes of one parity relax alike (BGK: all at 1/τ; TRT: even at λ+ = 1/τ,
// odd at λ−), and the even/odd split is orthogonal in the metric Σ a_i b_i / w_i in
// which the projection onto density and momentum is too. So: 19 independent unit
// numbers g_i, η_i = √w_i g_i, minus their density and momentum
// (η_i − w_i (Σ η + 3 c_i · Σ c η): exactly none of either), and noise_i =
// √(μ λ+(2 − λ+)) η+_i + √(μ λ−(2 − λ−)) η−_i with η± the pair's even and odd parts;
// the cell adds √ρ times that after its collision. The g_i are uniform on
// [−√3, √3) (variance 1; the variance is all the fluctuation-dissipation balance
// needs): noise::unit_pair at the counter (step · cells + cell) · 10 + i/2 of the
// seed's fluid stream, a function of (seed, step, cell, i) alone.
struct ThermalRow {
  uint64_t start = 0;  // the seed's point of the sequence
  uint64_t step = 0, cells = 0;
  double ap = 0.0, am = 0.0;  // √(μ λ(2 − λ)) for the even and the odd modes
};

// (The rates are the collision's own, ω+ and ω- of its coefficients.)
template <class Real>
ThermalRow thermal_row(const Relaxation& r, const Coeffs<Real>& k, uint64_t cells) {
  ThermalRow t;
  const double lp = double(k.wp), lm = double(k.wm), mu = 3.0 * r.kT;
  t.ap = std::sqrt(mu * lp * (2.0 - lp));
  t.am = std::sqrt(mu * lm * (2.0 - lm));
  t.start = noise::stream_start(r.seed, noise::kFluidStream);
  t.step = r.noise_step;
  t.cells = cells;
  return t;
}

// The noise per unit density of cells [cell0, cell0 + n) of one row into
// out[q * stride + x], x in [0, n). Both loops run along the row (vectorised: the
// numbers as 64-bit integer lanes, then the cells' projection on 19 streams).
template <class Real>
void thermal_noise_row(const ThermalRow& t, uint64_t cell0, int64_t n, Real* __restrict out,
                       int64_t stride) {
  // 10 outputs per cell, two numbers each (the last one's second unused).
  constexpr int H = (Q + 1) / 2;
  const uint64_t base = (t.step * t.cells + cell0) * uint64_t(H);
  unroll<H>([&](auto Hc) {
    constexpr int h = decltype(Hc)::value, q0 = 2 * h, q1 = 2 * h + 1;
    const double s0 = std::sqrt(w[q0]);
    Real* __restrict o0 = out + q0 * stride;
#pragma GCC ivdep
    for (int64_t x = 0; x < n; ++x) {
      double a, b;
      noise::unit_pair(t.start, base + uint64_t(x) * uint64_t(H) + h, a, b);
      o0[x] = Real(s0 * a);
      if constexpr (q1 < Q) out[q1 * stride + x] = Real(std::sqrt(w[q1]) * b);
    }
  });
  const Real ap = Real(t.ap), am = Real(t.am);
#pragma GCC ivdep
  for (int64_t x = 0; x < n; ++x) {
    Real e[Q];
    unroll<Q>([&](auto Qc) { e[decltype(Qc)::value] = out[decltype(Qc)::value * stride + x]; });
    Real rn = Real(0), j0 = Real(0), j1 = Real(0), j2 = Real(0);
    unroll<Q>([&](auto Qc) {
      constexpr int q = decltype(Qc)::value;
      rn += e[q];
      j0 += Real(cx[q]) * e[q];
      j1 += Real(cy[q]) * e[q];
      j2 += Real(cz[q]) * e[q];
    });
    // (exactly no density and momentum left: Σ w = 1, Σ w c = 0, Σ w c c = 1/3)
    unroll<Q>([&](auto Qc) {
      constexpr int q = decltype(Qc)::value;
      e[q] -= Real(w[q]) * (rn + Real(3) * kernel::cdot<q>(j0, j1, j2));
    });
    out[x] = ap * e[0];
    unroll<Q / 2>([&](auto Pc) {
      constexpr int a = 2 * decltype(Pc)::value + 1;
      const Real ev = Real(0.5) * (e[a] + e[a + 1]), od = Real(0.5) * (e[a] - e[a + 1]);
      out[a * stride + x] = ap * ev + am * od;
      out[(a + 1) * stride + x] = ap * ev - am * od;
    });
  }
}

// Adds the noise to the post-collision populations of the run [x0, x1) that the
// kernel has stored (slot p[q] + x holds population opposite(q) of cell x), √ρ times
// it with ρ the cell's density (rho). Row Q of `noise` is scratch for the √ρ.
// Returns whether any value left the bounds of out_of_bounds (the kernel tested
// them before the noise): the next step then scans first, as for any step whose
// result is suspect. (Apart from the kernel: inside it, the 19 extra loads kept
// GCC from vectorising the cell loop.)
template <class Real>
int add_thermal_noise(Real* const* p, int64_t x0, int64_t x1, const Real* __restrict rho,
                      Real* noise, int64_t stride) {
  Real* __restrict sr = noise + Q * stride;
  for (int64_t x = x0; x < x1; ++x) sr[x] = std::sqrt(rho[x]);
  int sus = 0;
  for (int q = 0; q < Q; ++q) {
    Real* __restrict d = p[q];
    const Real* __restrict nz = noise + opposite(q) * stride;
    const Real lo = Real(-0.9 * w[q]);  // (w[q] = w[opposite(q)])
    int s = 0;
#pragma GCC ivdep
    for (int64_t x = x0; x < x1; ++x) {
      const Real v = d[x] + sr[x] * nz[x];
      d[x] = v;
      s |= int(out_of_bounds(v, lo));
    }
    sus |= s;
  }
  return sus;
}

}  // namespace

template <class Real>
Fluid<Real>::Fluid(const Grid& grid) : grid_(grid) {
  const auto G = static_cast<size_t>(grid_.ghost_cells());
  solid_.assign(static_cast<size_t>(grid_.cells()), 0);
  f_.reserve(G * Q);
  advise_huge_pages(f_.data(), G * Q * sizeof(Real));
  f_.assign(G * Q, Real(0));
  placed_ = f_.data();
  suspect_ = false;  // rest everywhere
  rebuild_flags();
}

template <class Real>
void Fluid<Real>::set_faces(const std::array<FaceBc, 6>& faces) {
  retire_xwall();  // (the links change)
  faces_ = faces;
  rebuild_flags();
}

template <class Real>
void Fluid<Real>::set_solid(const std::vector<uint8_t>& solid) {
  const auto& gr = grid_;
  retire_xwall();  // (the links change)
  for (int64_t c = 0; c < gr.cells(); ++c) {
    const auto i = static_cast<size_t>(c);
    const bool was_solid = solid_[i] != 0;
    solid_[i] = solid[i] ? 1 : 0;
    if (was_solid && !solid_[i]) {
      // A cell that turns fluid starts at rest with density 1 (f~ = 0). Its slots at
      // this parity belong to it alone (the wall slots of its neighbours are others).
      const int64_t g = cell_to_ghost(c);
      for (int q = 0; q < Q; ++q) pop(g, q) = Real(0);
    }
  }
  suspect_ = true;
  rebuild_flags();
}

template <class Real>
int64_t Fluid<Real>::neighbour(int64_t x, int64_t y, int64_t z, int q) const {
  const auto& gr = grid_;
  int64_t p[3] = {x + cx[q], y + cy[q], z + cz[q]};
  const int64_t n[3] = {gr.nx, gr.ny, gr.nz};
  for (int a = 0; a < 3; ++a)
    if (periodic_[a]) p[a] = p[a] < 0 ? p[a] + n[a] : (p[a] >= n[a] ? p[a] - n[a] : p[a]);
  return gr.gcell(p[0], p[1], p[2]);
}

template <class Real>
int64_t Fluid<Real>::neighbour(int64_t g, int q) const {
  const int64_t gx = grid_.gx(), gy = grid_.gy();
  return neighbour(g % gx - 1, (g / gx) % gy - 1, g / (gx * gy) - 1, q);
}

namespace {
// Rows per block of the step with solids: the kernels of a block run before its links
// (see row_main; 32 rows beat 8 and 16 and equal 64, docs/performance.md).
constexpr int64_t kRowBlock = 32;

// Rank of q among the 5 links with the same c_x ≠ 0 (its place among a row end's xwall_ slots).
constexpr std::array<int, Q> x_rank = [] {
  std::array<int, Q> k{};
  int n[2] = {0, 0};
  for (int q = 0; q < Q; ++q)
    if (cx[q] != 0) k[size_t(q)] = n[cx[q] > 0]++;
  return k;
}();
}  // namespace

template <class Real>
int64_t Fluid<Real>::xwall_slot(int64_t r, int q) {
  return 5 * (2 * r + (cx[q] > 0 ? 1 : 0)) + x_rank[size_t(q)];
}

template <class Real>
int64_t Fluid<Real>::slot(int64_t g, int q) const {
  const int64_t G = grid_.ghost_cells();
  if (parity_ == 0) return q * G + g;
  return opposite(q) * G + neighbour(g, opposite(q));
}

template <class Real>
int64_t Fluid<Real>::row_offset(int parity, int q) const {
  const int64_t G = grid_.ghost_cells();
  // (at parity 1 population q of x is in slot (opp q, x − c_q))
  return parity == 0 ? q * G : opposite(q) * G - grid_.goffset(cx[q], cy[q], cz[q]);
}

template <class Real>
int64_t Fluid<Real>::face_row_slot(int q, int64_t y, int64_t z) const {
  const Grid& gr = grid_;
  auto wrap = [](int64_t v, int64_t len, bool periodic) {
    return !periodic ? v : (v < 0 ? v + len : (v >= len ? v - len : v));
  };
  return opposite(q) * gr.ghost_cells() +
         gr.gcell(0, wrap(y - cy[q], gr.ny, periodic_[1]), wrap(z - cz[q], gr.nz, periodic_[2])) -
         cx[q];
}

template <class Real>
int64_t Fluid<Real>::link_slot(const Link& ln, int64_t grow, int parity) const {
  const int64_t G = grid_.ghost_cells();
  return parity == 0 ? opposite(ln.q) * G + grow + ln.x0 : ln.q * G + ln.nb0;
}

template <class Real>
int64_t Fluid<Real>::xwall_index(int64_t g, int q) const {
  const int o = opposite(q);  // the link of g that would meet the x wall
  if (!xwall_live_ || periodic_[0] || cx[o] == 0) return -1;
  const int64_t gx = grid_.gx(), gy = grid_.gy();
  if (g % gx - 1 != (cx[o] < 0 ? 0 : grid_.nx - 1)) return -1;
  return xwall_slot((g / gx) % gy - 1 + grid_.ny * (g / (gx * gy) - 1), o);
}

template <class Real>
void Fluid<Real>::sync_xwall(bool into_xwall) const {
  const auto& gr = grid_;
  for (int64_t r = 0; r < gr.ny * gr.nz; ++r)
    for (int64_t j = xlink_begin_[size_t(r)]; j < xlink_begin_[size_t(r + 1)]; ++j) {
      const Link& ln = xlinks_[size_t(j)];
      const int64_t at = link_slot(ln, gr.gcell(0, r % gr.ny, r / gr.ny), parity_);
      const auto k = size_t(xwall_slot(r, ln.q));
      if (into_xwall)
        xwall_[k] = f_[size_t(at)];
      else
        f_[size_t(at)] = xwall_[k];
    }
}

template <class Real>
void Fluid<Real>::retire_xwall() {
  if (xwall_live_) sync_xwall(false);
  xwall_live_ = false;
}

template <class Real>
void Fluid<Real>::rebuild_flags() {
  const auto& gr = grid_;
  const int64_t G = gr.ghost_cells();
  for (int a = 0; a < 3; ++a) periodic_[a] = faces_[size_t(2 * a)].kind == BcKind::Periodic;
  flag_.assign(static_cast<size_t>(G), 0);
  fluid_cells_ = 0;
  const int64_t n[3] = {gr.nx, gr.ny, gr.nz};
  auto wrap = [](int64_t v, int64_t len) { return v < 0 ? v + len : (v >= len ? v - len : v); };
  for (int64_t z = -1; z <= gr.nz; ++z)
    for (int64_t y = -1; y <= gr.ny; ++y)
      for (int64_t x = -1; x <= gr.nx; ++x) {
        const int64_t p[3] = {x, y, z};
        const int64_t g = gr.gcell(x, y, z);
        bool wall = false;
        int moving = -1;
        bool ghost = false;
        for (int a = 0; a < 3; ++a) {
          int face = -1;
          if (p[a] < 0) face = 2 * a;
          if (p[a] >= n[a]) face = 2 * a + 1;
          if (face < 0) continue;
          ghost = true;
          if (faces_[face].kind != BcKind::Periodic) {
            wall = true;
            if (faces_[face].kind == BcKind::MovingWall && moving < 0) moving = face;
          }
        }
        uint8_t fl;
        if (wall) {
          fl = static_cast<uint8_t>(moving >= 0 ? 2 + moving : 1);
        } else {
          const int64_t c = gr.cell(wrap(x, gr.nx), wrap(y, gr.ny), wrap(z, gr.nz));
          fl = solid_[static_cast<size_t>(c)] ? 1 : 0;
          if (!ghost && fl == 0) ++fluid_cells_;
        }
        flag_[static_cast<size_t>(g)] = fl;
      }
  // Per row: fluid runs and the links into walls or solids.
  const int64_t rows = gr.ny * gr.nz;
  // A ghost cell of an x wall (x = −1 or nx; with x periodic, neighbours wrap).
  auto x_ghost = [gx = gr.gx()](int64_t g) { return g % gx == 0 || g % gx == gx - 1; };
  run_begin_.assign(static_cast<size_t>(rows + 1), 0);
  link_begin_.assign(static_cast<size_t>(rows + 1), 0);
  xlink_begin_.assign(static_cast<size_t>(rows + 1), 0);
  runs_.clear();
  links_.clear();
  xlinks_.clear();
  for (int64_t r = 0; r < rows; ++r) {
    const int64_t y = r % gr.ny, z = r / gr.ny;
    auto fluid = [&](int64_t x) { return solid_[static_cast<size_t>(gr.cell(x, y, z))] == 0; };
    int64_t x = 0;
    while (x < gr.nx) {
      while (x < gr.nx && !fluid(x)) ++x;
      const int64_t x0 = x;
      while (x < gr.nx && fluid(x)) ++x;
      if (x > x0) runs_.push_back({int32_t(x0), int32_t(x)});
    }
    for (int q = 1; q < Q; ++q) {
      Link open{0, 0, q, 0, 0};
      for (x = 0; x <= gr.nx; ++x) {
        const int64_t nb = x < gr.nx && fluid(x) ? neighbour(x, y, z, q) : -1;
        const int fl = nb >= 0 ? flag_[static_cast<size_t>(nb)] : 0;
        // (a link into an x wall stays single: its value has an xwall_ slot of its own)
        const bool extends = open.x1 > open.x0 && open.x1 == x && fl == open.flag &&
                             nb == open.nb0 + (x - open.x0) && !x_ghost(nb) && !x_ghost(open.nb0);
        if (extends) {
          ++open.x1;
          continue;
        }
        if (open.x1 > open.x0) (x_ghost(open.nb0) ? xlinks_ : links_).push_back(open);
        open = fl ? Link{int32_t(x), int32_t(x + 1), q, fl, nb} : Link{0, 0, q, 0, 0};
      }
    }
    run_begin_[static_cast<size_t>(r + 1)] = int64_t(runs_.size());
    link_begin_[static_cast<size_t>(r + 1)] = int64_t(links_.size());
    xlink_begin_[static_cast<size_t>(r + 1)] = int64_t(xlinks_.size());
  }
  // The x walls' values apart, only where there are x walls (every caller put them
  // back first: nothing is kept in xwall_ here).
  assert(!xwall_live_);
  xwall_.assign(periodic_[0] ? 0 : size_t(10 * rows), Real(0));
}

template <class Real>
double Fluid<Real>::bytes_per_cell() const {
  const double bytes =
      double(f_.size() * sizeof(Real) + flag_.size() + solid_.size() +
             (run_begin_.size() + link_begin_.size() + xlink_begin_.size()) * sizeof(int64_t) +
             runs_.size() * sizeof(Run) + (links_.size() + xlinks_.size()) * sizeof(Link) +
             xwall_.size() * sizeof(Real));
  return bytes / double(grid_.cells());
}

template <class Real>
void Fluid<Real>::init_equilibrium(const double* rho_in, const double* u_in, const double* force) {
  const auto& gr = grid_;
  for (int64_t z = 0; z < gr.nz; ++z)
    for (int64_t y = 0; y < gr.ny; ++y)
      for (int64_t x = 0; x < gr.nx; ++x) {
        const int64_t c = gr.cell(x, y, z);
        if (!is_fluid(c)) continue;
        const int64_t g = gr.gcell(x, y, z);
        double rho, u[3];
        const double zero[3] = {0, 0, 0};
        moments(c, force ? force + 3 * c : zero, rho, u);
        if (rho_in) rho = rho_in[c];
        if (u_in) {
          u[0] = u_in[3 * c];
          u[1] = u_in[3 * c + 1];
          u[2] = u_in[3 * c + 2];
        }
        const double usq = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        for (int q = 0; q < Q; ++q) {
          const double cu = cx[q] * u[0] + cy[q] * u[1] + cz[q] * u[2];
          const double feq = w[q] * rho * (1.0 + 3.0 * cu + 4.5 * cu * cu - 1.5 * usq);
          pop(g, q) = Real(feq - w[q]);
        }
      }
  suspect_ = true;
}

template <class Real>
void Fluid<Real>::moments(int64_t cell, const double F[3], double& rho, double u[3]) const {
  if (!is_fluid(cell)) {
    rho = 0;
    u[0] = u[1] = u[2] = 0;
    return;
  }
  const int64_t g = cell_to_ghost(cell);
  // Moments in double whatever the storage, so that output does not add round-off.
  double fv[Q];
  for (int q = 0; q < Q; ++q) fv[q] = pop(g, q);
  double m, j[3];
  moment_sums(fv, m, j[0], j[1], j[2]);
  rho = 1.0 + m;
  const double ir = 1.0 / rho;  // one division, as the row passes (the same bits)
  for (int a = 0; a < 3; ++a) u[a] = (j[a] + 0.5 * F[a]) * ir;
}

namespace {

// Density and velocity u = (Σ f c + F/2)/ρ of the cells [x0, x1) of a row, population
// q of cell x at pp_q[x]; F (AoS, the row's force field) or, if null, f0 for every
// cell. In double, summed by moment_sums() like moments() (so the values are the same),
// vectorised along x (the 19 pointers as parameters, as in run_cells_impl).
// (HasF, WantRho, WantU are template parameters: a load under a run-time condition is
// not if-converted, "no vectype for stmt", and the loop stays scalar.)
template <class Real, bool HasF, bool WantRho, bool WantU, int... I>
void row_moments_impl(std::integer_sequence<int, I...>, int64_t x0, int64_t x1, const double* __restrict F,
                      const double* f0, double* __restrict rho_out, double* __restrict u,
                      Each<I, const Real*>... pp) {
  const double g0 = f0[0], g1 = f0[1], g2 = f0[2];
#define LBIB_MOMENTS_CELL(x)                                                                 \
  {                                                                                          \
    const double fv[Q] = {double(pp[x])...};                                                 \
    double m, j0, j1, j2;                                                                    \
    moment_sums(fv, m, j0, j1, j2);                                                          \
    const double rho = 1.0 + m;                                                              \
    double F0 = g0, F1 = g1, F2 = g2;                                                        \
    if constexpr (HasF) {                                                                    \
      F0 = F[3 * (x)];                                                                       \
      F1 = F[3 * (x) + 1];                                                                   \
      F2 = F[3 * (x) + 2];                                                                   \
    }                                                                                        \
    if constexpr (WantRho) rho_out[x] = rho;                                                 \
    if constexpr (WantU) {                                                                   \
      const double ir = 1.0 / rho;                                                           \
      u[3 * (x)] = (j0 + 0.5 * F0) * ir;                                                     \
      u[3 * (x) + 1] = (j1 + 0.5 * F1) * ir;                                                 \
      u[3 * (x) + 2] = (j2 + 0.5 * F2) * ir;                                                 \
    }                                                                                        \
  }
  // As in the step: a read prefetch of each stream 8 lines ahead before every line
  // (rows follow each other in every stream, so it runs on into the next row).
  constexpr int64_t V = 64 / int64_t(sizeof(Real)), ahead = 8 * V;
  int64_t xb = x0;
  for (; xb + V <= x1; xb += V) {
    ((__builtin_prefetch(pp + xb + ahead, 0, 3)), ...);
#pragma GCC ivdep
    for (int64_t x = xb; x < xb + V; ++x) LBIB_MOMENTS_CELL(x)
  }
  for (int64_t x = xb; x < x1; ++x) LBIB_MOMENTS_CELL(x)
#undef LBIB_MOMENTS_CELL
}

template <class Real, int... I>
inline void row_moments_unpack(std::integer_sequence<int, I...> seq, const Real* const* p, int64_t x0, int64_t x1,
                               const double* F, const double* f0, double* rho, double* u) {
  const int variant = (F ? 4 : 0) | (rho ? 2 : 0) | (u ? 1 : 0);
  switch (variant) {
    case 1: return row_moments_impl<Real, false, false, true>(seq, x0, x1, F, f0, rho, u, p[I]...);
    case 2: return row_moments_impl<Real, false, true, false>(seq, x0, x1, F, f0, rho, u, p[I]...);
    case 3: return row_moments_impl<Real, false, true, true>(seq, x0, x1, F, f0, rho, u, p[I]...);
    case 5: return row_moments_impl<Real, true, false, true>(seq, x0, x1, F, f0, rho, u, p[I]...);
    case 6: return row_moments_impl<Real, true, true, false>(seq, x0, x1, F, f0, rho, u, p[I]...);
    case 7: return row_moments_impl<Real, true, true, true>(seq, x0, x1, F, f0, rho, u, p[I]...);
    default: return;  // nothing asked for
  }
}

}  // namespace

template <class Real>
void Fluid<Real>::row_moments(int64_t y, int64_t z, const double* F, const double f0[3], double* rho, double* u,
                              int64_t x_lo, int64_t x_hi) const {
  row_moments_at(parity_, y, z, F, f0, rho, u, x_lo, x_hi);
}

template <class Real>
void Fluid<Real>::new_row_moments(int64_t y, int64_t z, const double* F, const double f0[3], double* rho, double* u,
                                  int64_t x_lo, int64_t x_hi) const {
  row_moments_at(parity_ ^ 1, y, z, F, f0, rho, u, x_lo, x_hi);
}

template <class Real>
void Fluid<Real>::row_moments_at(int parity, int64_t y, int64_t z, const double* F, const double f0[3], double* rho,
                                 double* u, int64_t x_lo, int64_t x_hi) const {
  const int64_t span[2] = {x_lo, x_hi < 0 ? grid_.nx : x_hi};
  row_moments_spans(parity, y, z, F, f0, rho, u, span, 1);
}

template <class Real>
void Fluid<Real>::new_row_moments_blocks(int64_t y, int64_t z, const double* F, const double f0[3], double* u,
                                         uint64_t blocks, int shift) const {
  // Runs of set bits as spans of cells (at most 32 runs in 64 bits).
  int64_t span[64];
  int n = 0;
  for_each_bit_run(blocks, [&](int b0, int len) {
    span[2 * n] = int64_t(b0) << shift;
    span[2 * n + 1] = std::min(grid_.nx, int64_t(b0 + len) << shift);
    ++n;
  });
  if (n > 0) row_moments_spans(parity_ ^ 1, y, z, F, f0, nullptr, u, span, n);
}

template <class Real>
void Fluid<Real>::row_moments_spans(int parity, int64_t y, int64_t z, const double* F, const double f0[3],
                                    double* rho, double* u, const int64_t* spans, int nspans) const {
  const auto& gr = grid_;
  const int64_t nx = gr.nx;
  // Population q of cell x of the row is at p[q][x] (at parity 1 unwrapped along x:
  // the periodic end cells are done apart; walls live in the ghost layer). Set up
  // once per row: with the IBM's marked blocks a row has several spans, and the 19
  // wrapped row offsets cost more than a short span's moments.
  // (Away from the y and z faces nothing wraps: one add per pointer, as in the step.)
  const Real* p[Q];
  const int64_t g0 = gr.gcell(0, y, z);
  if (parity == 0 || inner_row(y, z))
    for (int q = 0; q < Q; ++q) p[q] = f_.data() + row_offset(parity, q) + g0;
  else
    for (int q = 0; q < Q; ++q) p[q] = f_.data() + face_row_slot(q, y, z);
  const bool ends = periodic_[0] ? parity == 1 : xwall_live_;
  const int64_t r = y + gr.ny * z;
  // An end cell: at parity 1 with x periodic, the row pointers with the wrapped
  // offset for the links that leave the row; with x walls, pointing at the tail for
  // the populations from the wall (no slot arithmetic per population).
  auto end_cell = [&](int64_t x) {
    const Real* pe[Q];
    if (periodic_[0]) {
      for (int q = 0; q < Q; ++q) {
        const int64_t from = x - cx[q];
        pe[q] = p[q] + (from < 0 ? nx : 0) - (from >= nx ? nx : 0);
      }
      row_moments_unpack<Real>(std::make_integer_sequence<int, Q>{}, pe, x, x + 1, F, f0, rho, u);
      return;
    }
    // With x walls: the cell's values, those from the wall out of xwall_, as cell 0
    // of a one-cell row (the same arithmetic).
    Real v[Q];
    for (int q = 0; q < Q; ++q) {
      const int64_t from = x - cx[q];
      v[q] = from < 0 || from >= nx ? xwall_[size_t(xwall_slot(r, opposite(q)))] : p[q][x];
      pe[q] = v + q;
    }
    row_moments_unpack<Real>(std::make_integer_sequence<int, Q>{}, pe, 0, 1,
                             F ? F + 3 * x : nullptr, f0, rho ? rho + x : nullptr,
                             u ? u + 3 * x : nullptr);
  };
  for (int sp = 0; sp < nspans; ++sp) {
    const int64_t x_lo = spans[2 * sp], x_hi = spans[2 * sp + 1];
    for (int64_t k = run_begin_[size_t(r)]; k < run_begin_[size_t(r + 1)]; ++k) {
      int64_t x0 = std::max<int64_t>(runs_[size_t(k)].x0, x_lo), x1 = std::min<int64_t>(runs_[size_t(k)].x1, x_hi);
      if (x1 <= x0) continue;
      if (ends && x0 == 0) {
        end_cell(0);
        ++x0;
      }
      if (ends && x1 == nx && x1 > x0) {
        end_cell(nx - 1);
        --x1;
      }
      if (x1 > x0) row_moments_unpack<Real>(std::make_integer_sequence<int, Q>{}, p, x0, x1, F, f0, rho, u);
    }
  }
}

template <class Real>
void Fluid<Real>::macroscopic(const double* F, const double f0[3], double* rho, double* u, int threads) const {
  const auto& gr = grid_;
  const int64_t rows = gr.ny * gr.nz, nx = gr.nx;
  const int nthreads = resolve_threads(threads);
  (void)nthreads;
#pragma omp parallel for schedule(static) num_threads(nthreads) if (gr.cells() >= 16384)
  for (int64_t r = 0; r < rows; ++r) {
    double* rr = rho ? rho + r * nx : nullptr;
    double* uu = u ? u + 3 * r * nx : nullptr;
    // Solid cells: zero density and velocity.
    if (run_begin_[size_t(r + 1)] - run_begin_[size_t(r)] != 1 || runs_[size_t(run_begin_[size_t(r)])].x0 != 0 ||
        runs_[size_t(run_begin_[size_t(r)])].x1 != nx) {
      for (int64_t x = 0; x < nx; ++x) {
        if (rr) rr[x] = 0.0;
        if (uu) uu[3 * x] = uu[3 * x + 1] = uu[3 * x + 2] = 0.0;
      }
    }
    row_moments(r % gr.ny, r / gr.ny, F ? F + 3 * r * nx : nullptr, f0, rr, uu);
  }
}

template <class Real>
void Fluid<Real>::totals(double& mass, double momentum[3]) const {
  const auto& gr = grid_;
  // Sums of the stored deviations from the weights (Σ_q w_q = 1 and Σ_q c_q w_q = 0
  // per cell, added exactly at the end): a fluid at rest has mass = its fluid cells to
  // the bit, and the round-off is that of the deviations, not of the unit densities.
  double dev = 0;
  int64_t cells = 0;
  momentum[0] = momentum[1] = momentum[2] = 0;
  for (int64_t z = 0; z < gr.nz; ++z)
    for (int64_t y = 0; y < gr.ny; ++y)
      for (int64_t x = 0; x < gr.nx; ++x) {
        if (!is_fluid(gr.cell(x, y, z))) continue;
        ++cells;
        const int64_t g = gr.gcell(x, y, z);
        for (int q = 0; q < Q; ++q) {
          const double v = double(pop(g, q));
          dev += v;
          momentum[0] += cx[q] * v;
          momentum[1] += cy[q] * v;
          momentum[2] += cz[q] * v;
        }
      }
  mass = double(cells) + dev;
}

template <class Real>
bool Fluid<Real>::all_finite() const {
  const auto& gr = grid_;
  bool ok = true;
  for (int64_t z = 0; z < gr.nz && ok; ++z)
    for (int64_t y = 0; y < gr.ny && ok; ++y)
      for (int64_t x = 0; x < gr.nx; ++x) {
        if (!is_fluid(gr.cell(x, y, z))) continue;
        const int64_t g = gr.gcell(x, y, z);
        for (int q = 0; q < Q; ++q)
          if (!std::isfinite(double(pop(g, q)))) ok = false;
      }
  return ok;
}

// The reference kernel's report: the first fluid cell whose density, summed in
// double, is not finite or not positive.
template <class Real>
int64_t Fluid<Real>::first_bad_cell() const {
  const auto& gr = grid_;
  for (int64_t z = 0; z < gr.nz; ++z)
    for (int64_t y = 0; y < gr.ny; ++y)
      for (int64_t x = 0; x < gr.nx; ++x) {
        const int64_t c = gr.cell(x, y, z);
        if (!is_fluid(c)) continue;
        const int64_t g = gr.gcell(x, y, z);
        double rho = 1.0;
        for (int q = 0; q < Q; ++q) rho += double(pop(g, q));
        if (!(rho > 0.0) || !std::isfinite(rho)) return c;
      }
  return 0;  // the kernel saw one; report the origin if round-off hides it here
}

// The step's density test on the current state, without writing: true if the
// kernel would meet a bad density.
template <class Real>
int64_t Fluid<Real>::scan_densities(int threads) const {
  const auto& gr = grid_;
  const int64_t rows = gr.ny * gr.nz;
  int64_t first = std::numeric_limits<int64_t>::max();
  const int nthreads = resolve_threads(threads);
  (void)nthreads;
#pragma omp parallel for schedule(static) num_threads(nthreads) reduction(min : first) if (gr.cells() >= 16384)
  for (int64_t r = 0; r < rows; ++r) {
    const int64_t y = r % gr.ny, z = r / gr.ny;
    for (int64_t k = run_begin_[size_t(r)]; k < run_begin_[size_t(r + 1)]; ++k)
      for (int64_t x = runs_[size_t(k)].x0; x < runs_[size_t(k)].x1; ++x) {
        const int64_t g = gr.gcell(x, y, z);
        Real m = pop(g, 0);
        for (int q = 1; q < Q; ++q) m += pop(g, q);
        if (bad_density(Real(1) + m)) first = std::min(first, gr.cell(x, y, z));
      }
  }
  return first == std::numeric_limits<int64_t>::max() ? -1 : first;
}

template <class Real>
int64_t Fluid<Real>::step(const Relaxation& relax, const double* force, const double body[3], int threads) {
  return step(relax, force, body, threads, nullptr);
}

template <class Real>
int64_t Fluid<Real>::step(const Relaxation& relax, const double* force, const double body[3], int threads,
                          PlaneHook* hook) {
  if (f_.data() != placed_) {
    // Populations replaced from outside (a checkpoint): move them to huge pages once.
    std::vector<Real> moved;
    moved.reserve(f_.size());
    advise_huge_pages(moved.data(), f_.size() * sizeof(Real));
    moved.assign(f_.begin(), f_.end());
    f_.swap(moved);
    placed_ = f_.data();
  }
  if (!xwall_live_) {
    sync_xwall(true);  // (the natural slots hold them; populations() was written)
    xwall_live_ = true;
  }
  // A state that the last step could not vouch for is checked before it is overwritten.
  if (suspect_) {
    if (scan_densities(threads) >= 0) return first_bad_cell();
    suspect_ = false;
  }
  // The variant is chosen once per step; the loops below are free of dispatch.
  int64_t bad = -1;
  bool sus;
  const bool mrt = relax.collision == Collision::MRT;
  // (Thermal noise is for BGK and TRT; the simulation refuses MRT with a temperature.)
  assert(!(mrt && relax.kT > 0.0));
  if (relax.kT > 0.0 && !mrt)
    sus = force != nullptr
              ? step_impl<Collision::TRT, true, true>(relax, force, body, threads, hook, bad)
              : step_impl<Collision::TRT, false, true>(relax, force, body, threads, hook, bad);
  else if (force != nullptr)
    sus = mrt ? step_impl<Collision::MRT, true, false>(relax, force, body, threads, hook, bad)
              : step_impl<Collision::TRT, true, false>(relax, force, body, threads, hook, bad);
  else
    sus = mrt ? step_impl<Collision::MRT, false, false>(relax, force, body, threads, hook, bad)
              : step_impl<Collision::TRT, false, false>(relax, force, body, threads, hook, bad);
  parity_ ^= 1;
  suspect_ = sus;
  // A bad density here escaped the bounds of the last step (it cannot unless the
  // state was written from outside): the step is done and cannot be taken back.
  return bad;
}

template <class Real>
template <Collision C, bool HasField, bool Thermal>
bool Fluid<Real>::step_impl(const Relaxation& relax, const double* force, const double body[3],
                            int threads, PlaneHook* hook, int64_t& bad_cell) {
  const auto& gr = grid_;
  const int64_t G = gr.ghost_cells();
  const int64_t nx = gr.nx, ny = gr.ny, nz = gr.nz, rows = ny * nz;
  const Coeffs<Real> k = kernel::coeffs<Real>(relax);
  const ThermalRow trow = Thermal ? thermal_row(relax, k, uint64_t(gr.cells())) : ThermalRow{};
  (void)trow;
  Real* const A = f_.data();
  Real* const T = xwall_.data();  // the x walls' values (xwall_live_: step() makes sure)
  const Real bF[3] = {Real(body[0]), Real(body[1]), Real(body[2])};
  // Wall velocities by flag value (0: fluid, 1: resting wall, 2 + face: moving wall).
  Real uw[8][3] = {};
  for (int face = 0; face < 6; ++face)
    for (int a = 0; a < 3; ++a) uw[2 + face][a] = Real(faces_[face].u[a]);
  const int par = parity_;
  const bool px = periodic_[0], py = periodic_[1], pz = periodic_[2];
  auto wrap = [](int64_t v, int64_t len, bool periodic) {
    return !periodic ? v : (v < 0 ? v + len : (v >= len ? v - len : v));
  };
  const int nthreads = resolve_threads(threads);
  (void)nthreads;  // unused without OpenMP
  // Per-link constants of the bounce-back: 6 w_q, the bound of the value it stores,
  // and c_q · u_w by flag (the reference's arithmetic: f − (6 w ρ)(c·u_w)).
  struct {
    Real k6[Q], lo[Q], cuw[8][Q];
  } lk;
  for (int q = 0; q < Q; ++q) {
    lk.k6[q] = Real(6.0 * w[q]);
    lk.lo[q] = Real(-0.9 * w[q]);
    for (int fl = 0; fl < 8; ++fl)
      lk.cuw[fl][q] = Real(cx[q]) * uw[fl][0] + Real(cy[q]) * uw[fl][1] + Real(cz[q]) * uw[fl][2];
  }

  int64_t first_bad = std::numeric_limits<int64_t>::max();
  int suspect = 0;
  // Rows in blocks of kRowBlock with solid cells (see row_main), one by one without.
  const bool defer = fluid_cells_ < gr.cells();
  const int64_t rblk = defer ? kRowBlock : 1, blocks = (rows + rblk - 1) / rblk;
  const int64_t chunk = std::max<int64_t>(1, blocks / (16 * int64_t(nthreads)));
  (void)chunk;  // unused without OpenMP
  // Small blocks run serially: a parallel region costs more than it saves there.
#pragma omp parallel num_threads(nthreads) reduction(min : first_bad) reduction(| : suspect) if (nx * ny * nz >= 16384)
  {
    // The densities of a block of kRowBlock rows (the links and the x walls' copies
    // after the block's kernels read them), nx per row.
    std::vector<Real> rho_blk(static_cast<size_t>(kRowBlock * nx));
    // Thermal: the noise of the run in progress, Q rows of nstride indexed by x, and
    // row Q for the cells' √ρ (lines of whole cache lines).
    constexpr int64_t VL = 64 / int64_t(sizeof(Real));
    const int64_t nstride = Thermal ? (nx + VL - 1) / VL * VL : 0;
    std::vector<Real> noise(static_cast<size_t>(Thermal ? (Q + 1) * nstride : 0), Real(0));
    // Rows in blocks of contiguous rows (the x-runs are the unit-stride SIMD loops),
    // handed out dynamically: on a shared machine a static split waits for the
    // thread whose core is busiest; 16 blocks per thread keep that wait short.
    // The scattered accesses of a row (the slots its bounce-back writes, the images
    // its ghost copies read at parity 1) miss the caches unless fetched ahead: they
    // are prefetched one row early, while the row before runs.
    auto prefetch_row = [&](int64_t r) {
      if (r >= rows) return;
      const int64_t y = r % ny, z = r / ny, grow = gr.gcell(0, y, z);
      for (int64_t j = link_begin_[size_t(r)]; j < link_begin_[size_t(r + 1)]; ++j) {
        const Link& ln = links_[size_t(j)];
        __builtin_prefetch(A + ln.q * G + ln.nb0, 1, 3);
        __builtin_prefetch(A + opposite(ln.q) * G + grow + ln.x0, 1, 3);
      }
      if (par == 1 && px)
        for (int q = 0; q < Q; ++q) {
          if (cx[q] == 0) continue;
          const int64_t xi = cx[q] > 0 ? nx - 1 : 0;  // the image read into the ghost
          __builtin_prefetch(
              A + opposite(q) * G + gr.gcell(xi, wrap(y - cy[q], ny, py), wrap(z - cz[q], nz, pz)), 1, 3);
        }
    };
    // The x walls' values (fluid.hpp): into the slots row r reads, before it runs;
    // after, the bounce-back from the slot its kernel wrote into xwall_ (as the link
    // pass below does it). Apart from the row's code: inlined there, they made the
    // rows of a periodic box 10 % slower.
    // Rows away from the y and z faces (y in [1, ny − 2], z in [1, nz − 2]) have the
    // same x-wall links at each fluid end cell, whatever the row: the 5 with c_x < 0
    // of cell 0 and the 5 with c_x > 0 of cell nx − 1, each into a ghost of its x
    // face alone (flag of that face). Their slots are the row's padded index plus an
    // offset per link and parity, and link j of a row end (in x_rank order) is its
    // xwall_ entry j: the copies there need none of the per-link data of xlinks_
    // (whose reading, by perf, was most of the copies' time).
    // The table is the links of the inner row (1, 1) as rebuild_flags makes them
    // (slots by link_slot, the flag of their ghost), relative to that row.
    struct {
      int q[10];
      int64_t off[10];
      Real cuw[10];
    } xw{};
    if (!px && ny > 2 && nz > 2)
      for (int q = 0; q < Q; ++q) {
        if (cx[q] == 0) continue;
        const int end = cx[q] > 0 ? 1 : 0, j = 5 * end + x_rank[size_t(q)];
        const int64_t x0 = end ? nx - 1 : 0, grow = gr.gcell(0, 1, 1),
                      nb = gr.gcell(x0 + cx[q], 1 + cy[q], 1 + cz[q]);
        const Link ln{int32_t(x0), int32_t(x0 + 1), q, flag_[size_t(nb)], nb};
        xw.q[j] = q;
        xw.off[j] = link_slot(ln, grow, par) - grow;
        xw.cuw[j] = lk.cuw[ln.flag][q];
      }
    auto xwall_in_inner = [&](int64_t r, int64_t grow, bool left, bool right)
        __attribute__((noinline)) {
      const Real* t = T + 10 * r;
      if (left)
        for (int j = 0; j < 5; ++j) A[grow + xw.off[j]] = t[j];
      if (right)
        for (int j = 5; j < 10; ++j) A[grow + xw.off[j]] = t[j];
    };
    auto xwall_out_inner = [&](int64_t r, int64_t grow, bool left, bool right, const Real* rho_buf)
        __attribute__((noinline)) {
      Real* t = T + 10 * r;
      int sus = 0;
      for (int j = left ? 0 : 5; j < (right ? 10 : 5); ++j) {
        const int q = xw.q[j];
        const Real v =
            A[grow + xw.off[j]] - lk.k6[q] * rho_buf[size_t(j < 5 ? 0 : nx - 1)] * xw.cuw[j];
        t[j] = v;
        sus |= out_of_bounds(v, lk.lo[q]);
      }
      suspect |= sus;
    };
    auto xwall_in = [&](int64_t r) __attribute__((noinline)) {
      const int64_t grow = gr.gcell(0, r % ny, r / ny);
      for (int64_t j = xlink_begin_[size_t(r)]; j < xlink_begin_[size_t(r + 1)]; ++j) {
        const Link& ln = xlinks_[size_t(j)];
        A[link_slot(ln, grow, par)] = T[xwall_slot(r, ln.q)];
      }
    };
    auto xwall_out = [&](int64_t r, const Real* rho_buf) __attribute__((noinline)) {
      const int64_t grow = gr.gcell(0, r % ny, r / ny);
      int sus = 0;
      for (int64_t j = xlink_begin_[size_t(r)]; j < xlink_begin_[size_t(r + 1)]; ++j) {
        const Link& ln = xlinks_[size_t(j)];
        const int q = ln.q;
        // (the kernel stored post-collision q of x0 in that same slot)
        const Real from = A[link_slot(ln, grow, par)];
        const Real v = from - lk.k6[q] * rho_buf[size_t(ln.x0)] * lk.cuw[ln.flag][q];
        T[xwall_slot(r, q)] = v;
        sus |= out_of_bounds(v, lk.lo[q]);
      }
      suspect |= sus;
    };
    // The rows' pointers by parity (row_offset; at parity 1 away from the y and z
    // faces, where nothing wraps).
    int64_t off[Q];
    for (int q = 0; q < Q; ++q) off[q] = row_offset(par, q);
    // A row's update in two parts: row_main (its x walls' copies in, its runs through
    // the kernel) and row_after (its links' bounce-back, its x walls' copies out, the
    // scan of a bad density), with solid cells the second after the kernels of its
    // whole block of rows. Each slot either part touches belongs to this row alone
    // (rows run in any order on the threads), so the order of the parts of
    // different rows does not matter. Run between the kernels, the links of solids
    // cost more: a periodic box cut by one solid plane (every row cut once, 10
    // links a row) steps 5–14 % faster with them after the block, the sphere 0–4 %
    // (lbib_bench_ab, docs/performance.md).
    // Whether row r's end cells (x = 0, x = nx − 1) are fluid, from its runs.
    auto fluid_ends = [&](int64_t r) {
      const int64_t rb = run_begin_[size_t(r)], re = run_begin_[size_t(r + 1)];
      return std::pair<bool, bool>{re > rb && runs_[size_t(rb)].x0 == 0,
                                   re > rb && runs_[size_t(re - 1)].x1 == nx};
    };
    auto row_main = [&](int64_t r, Real* rho_buf) -> int {
      const int64_t y = r % ny, z = r / ny;
      prefetch_row(r + 1);
      Real* p[Q];
      const int64_t g0 = gr.gcell(0, y, z);
      const bool inner = inner_row(y, z);
      if (par == 0 || inner) {
        for (int q = 0; q < Q; ++q) p[q] = A + off[q] + g0;
      } else {
        // Population q of x is in slot (opp q, x − c_q).
        for (int q = 0; q < Q; ++q) p[q] = A + face_row_slot(q, y, z);
      }
      const double* frow = HasField ? force + 3 * nx * r : nullptr;
      int bad = 0;
      // At parity 1 the periodic x neighbours of the row's end cells wrap. Rather than
      // running those cells alone (a scalar pass of the loop), their wrapped slots are
      // copied into the ghost slots the unwrapped pointers reach, and back after: 5
      // values per end cell, each slot owned by that cell alone.
      const bool wrap_x = par == 1 && px;
      // (Whether the end cells are fluid, from the row's runs, which the row reads
      // anyway: a load from the solid mask per row was a tenth of the row's own time.
      // The x walls' copies below use them too.)
      const auto [end0, end1] = fluid_ends(r);
      const bool left = wrap_x && end0, right = wrap_x && end1;
      auto ghost_copy = [&](bool in) {
        for (int q = 0; q < Q; ++q) {
          if (cx[q] == 0) continue;
          // Population q of the end cell xe is read at p[q] + xe, unwrapped xe − c_q.
          const int64_t xe = cx[q] > 0 ? 0 : nx - 1;
          if (!(cx[q] > 0 ? left : right)) continue;
          Real* ghost = p[q] + xe;
          Real* image = ghost + (cx[q] > 0 ? nx : -nx);
          if (in)
            *ghost = *image;
          else
            *image = *ghost;
        }
      };
      if (wrap_x) ghost_copy(true);
      if (!px) {
        if (inner)
          xwall_in_inner(r, g0, end0, end1);
        else
          xwall_in(r);
      }
      for (int64_t j = run_begin_[size_t(r)], je = run_begin_[size_t(r + 1)]; j < je; ++j) {
        // (gap: from this run's end to the next run of the row, where the prefetch
        // ahead continues; after the last run it runs on into the next row)
        const int64_t x0 = runs_[size_t(j)].x0, x1 = runs_[size_t(j)].x1;
        const int64_t gap = j + 1 < je ? runs_[size_t(j + 1)].x0 - x1 : 0;
        run_cells<C, HasField>(p, x0, x1, gap, frow, bF, k, rho_buf, bad, suspect);
        if constexpr (Thermal) {
          // (per run: no numbers for solid cells)
          thermal_noise_row(trow, uint64_t(nx * r + x0), x1 - x0, noise.data() + x0, nstride);
          suspect |= add_thermal_noise(p, x0, x1, rho_buf, noise.data(), nstride);
        }
      }
      if (wrap_x) ghost_copy(false);
      return bad;
    };
    auto row_after = [&](int64_t r, const Real* rho_buf, int bad) {
      const int64_t y = r % ny, z = r / ny;
      // Halfway bounce-back on the links into walls and solids: the kernel stored
      // post-collision q of x in the slot the next step does not read; move it (with
      // a moving wall's −2 w ρ (c·u_w)/c_s²) to the one it does.
      const int64_t grow = gr.gcell(0, y, z);
      for (int64_t j = link_begin_[size_t(r)]; j < link_begin_[size_t(r + 1)]; ++j) {
        const Link ln = links_[size_t(j)];
        const int q = ln.q;
        const Real k6 = lk.k6[q], lo = lk.lo[q], cuw = lk.cuw[ln.flag][q];
        Real* wall = A + q * G + ln.nb0;
        Real* nat = A + opposite(q) * G + grow + ln.x0;
        const Real* __restrict from = par == 0 ? nat : wall;
        Real* __restrict to = par == 0 ? wall : nat;
        const Real* __restrict rho = rho_buf + ln.x0;
        const int64_t len = ln.x1 - ln.x0;
        if (len == 1) {
          // The common case at walls normal to x and at solids: no loop set-up.
          const Real v = from[0] - k6 * rho[0] * cuw;
          to[0] = v;
          suspect |= out_of_bounds(v, lo);
          continue;
        }
        int sus = 0;
#pragma GCC ivdep
        for (int64_t i = 0; i < len; ++i) {
          const Real v = from[i] - k6 * rho[i] * cuw;
          to[i] = v;
          sus |= out_of_bounds(v, lo);
        }
        suspect |= sus;
      }
      if (!px) {
        const auto [end0, end1] = fluid_ends(r);
        if (inner_row(y, z))
          xwall_out_inner(r, grow, end0, end1, rho_buf);
        else
          xwall_out(r, rho_buf);
      }
      if (bad) {
        for (int64_t j = run_begin_[size_t(r)]; j < run_begin_[size_t(r + 1)]; ++j)
          for (int64_t x = runs_[size_t(j)].x0; x < runs_[size_t(j)].x1; ++x)
            if (bad_density(rho_buf[size_t(x)])) first_bad = std::min(first_bad, x + nx * r);
      }
    };
    // (Only with solid cells: with walls alone the closed box and the lid ran 2–6 %
    // slower so, lbib_bench_ab.)
    auto rows_block = [&](int64_t r0, int64_t r1) {
      if (!defer) {
        for (int64_t r = r0; r < r1; ++r) row_after(r, rho_blk.data(), row_main(r, rho_blk.data()));
        return;
      }
      int bad[kRowBlock];
      for (int64_t r = r0; r < r1; ++r) bad[r - r0] = row_main(r, rho_blk.data() + (r - r0) * nx);
      for (int64_t r = r0; r < r1; ++r) row_after(r, rho_blk.data() + (r - r0) * nx, bad[r - r0]);
    };
    if (!hook) {
#pragma omp for schedule(dynamic, chunk)
      for (int64_t b = 0; b < blocks; ++b) rows_block(b * rblk, std::min(rows, (b + 1) * rblk));
    } else {
      // One slab of planes per thread, stepped in order; plane z − 1 is final once
      // planes z − 2 … z are stepped (each of its slots is written by one neighbour).
      int nt = 1, t = 0;
#ifdef _OPENMP
      nt = omp_get_num_threads();
      t = omp_get_thread_num();
#endif
      int64_t z0 = 0, z1 = 0;
      hook->slab(t, nt, nz, z0, z1);
      assert(0 <= z0 && z0 <= z1 && z1 <= nz);  // (bounds only; that the slabs tile is the hook's contract)
      if (t == 0) hook->team(nt);
      // Seconds since the last call (one clock read per call).
      auto last = std::chrono::steady_clock::now();
      auto lap = [&last] {
        const auto now = std::chrono::steady_clock::now();
        const double s = std::chrono::duration<double>(now - last).count();
        last = now;
        return s;
      };
      if (z1 > z0) {
        hook->begin(z0, z1);
        hook->began(t, nt, lap());
      }
      for (int64_t z = z0; z < z1; ++z) {
        hook->before(z, z0, z1);
        for (int64_t r = z * ny; r < (z + 1) * ny; r += rblk)
          rows_block(r, std::min((z + 1) * ny, r + rblk));
        if (z - 1 > z0) hook->plane(z - 1, z0, z1);
        hook->timed(t, nt, z, lap());
      }
      lap();  // (an empty slab arrives at once)
#pragma omp barrier
      hook->waited(t, nt, lap());
      if (z1 > z0) hook->plane(z0, z0, z1);
      if (z1 - 1 > z0) hook->plane(z1 - 1, z0, z1);
    }
  }
  bad_cell = first_bad == std::numeric_limits<int64_t>::max() ? -1 : first_bad;
  return suspect != 0;
}

template class Fluid<double>;
template class Fluid<float>;

}  // namespace lbib::fluid
