// Spreading (eq. 6.5) and interpolation (eq. 6.6) between Lagrangian nodes and the
// Eulerian grid. lib/ibm knows grids and point sets, nothing of fluids or membranes.
//
// Periodic axes wrap the support (a node near a face reaches the other side).
// Along a wall axis, support cells beyond the wall are not owned by the fluid, and
// neither are solid cells: their weights are dropped and the remaining weights of
// the node are renormalised to sum to 1. Spreading therefore conserves force
// exactly everywhere, and interpolation stays its adjoint (same weights). A node
// whose support holds no fluid cell at all is "unsupported" and refused.
#pragma once

#include <cstdint>
#include <type_traits>

#include "ibm/stencil.hpp"

// (The support-row paths below need AVX-512F for the 8-lane rows and FMA for the
// fused multiply-adds of the 4- and 2-lane ones: -mavx512f alone does not imply FMA.)
#if defined(__AVX512F__) && defined(__FMA__)
#include <immintrin.h>
#endif

namespace lbib::ibm {

struct Domain {
  int64_t n[3] = {0, 0, 0};
  bool periodic[3] = {true, true, true};
  const uint8_t* solid = nullptr;  // interior mask (nonzero = solid) or nullptr
};

// Support of one node: up to 4x4x4 cells and their weights.
struct NodeStencil {
  int count = 0;
  int64_t cell[64];
  double w[64];
};

// Builds the support of a node at p. Returns false if no fluid cell is in it.
template <Stencil S>
bool node_stencil(const Domain& d, const double p[3], NodeStencil& out) {
  using K = Kernel<S>;
  constexpr int W = K::width;
  int64_t idx[3][W];
  double wt[3][W];
  bool ok[3][W];
  bool all_ok = true;
  for (int a = 0; a < 3; ++a) {
    const long i0 = K::first(p[a]);
    K::weights(p[a], i0, wt[a]);
    for (int k = 0; k < W; ++k) {
      int64_t i = i0 + k;
      if (d.periodic[a]) {
        i %= d.n[a];
        if (i < 0) i += d.n[a];
        ok[a][k] = true;
      } else {
        ok[a][k] = i >= 0 && i < d.n[a];
      }
      all_ok = all_ok && ok[a][k];
      idx[a][k] = i;
    }
  }
  int c = 0;
  double sum = 0.0;
  for (int kz = 0; kz < W; ++kz)
    for (int ky = 0; ky < W; ++ky)
      for (int kx = 0; kx < W; ++kx) {
        if (!all_ok && !(ok[0][kx] && ok[1][ky] && ok[2][kz])) continue;
        const int64_t cell = idx[0][kx] + d.n[0] * (idx[1][ky] + d.n[1] * idx[2][kz]);
        if (d.solid && d.solid[cell]) {
          all_ok = false;
          continue;
        }
        const double w = wt[0][kx] * wt[1][ky] * wt[2][kz];
        if (w == 0.0) continue;
        out.cell[c] = cell;
        out.w[c] = w;
        sum += w;
        ++c;
      }
  out.count = c;
  if (c == 0 || sum <= 0.0) return false;
  if (!all_ok) {
    const double inv = 1.0 / sum;
    for (int k = 0; k < c; ++k) out.w[k] *= inv;
  }
  return true;
}

// Support of a node as three one-dimensional index/weight lists, for a domain
// without solids where all W³ cells are owned by the fluid (no renormalisation):
// the weights of node_stencil, cell (kx, ky, kz) weighing (wx·wy)·wz as there.
template <Stencil S>
struct Separable {
  static constexpr int W = Kernel<S>::width;
  int64_t i[3][W];
  double w[3][W];
};

// Fills s and returns true, or returns false when a support index lies beyond a
// wall or the domain has solids (node_stencil is needed there).
// (Always inlined: as a call it was a tenth of a suspension step, and inlined the
// compiler keeps the weights in registers.)
template <Stencil S>
inline __attribute__((always_inline)) bool separable_stencil(const Domain& d, const double p[3], Separable<S>& s) {
  using K = Kernel<S>;
  constexpr int W = K::width;
  if (d.solid) return false;
  for (int a = 0; a < 3; ++a) {
    const long i0 = K::first(p[a]);
    const int64_t n = d.n[a];
    K::weights(p[a], i0, s.w[a]);
    if (d.periodic[a]) {
      // One division at most per axis (positions are never wrapped, so i0 may lie
      // far outside), then the support's indices wrap by one subtraction.
      int64_t i = i0;
      if (i < 0 || i >= n) {
        i %= n;
        if (i < 0) i += n;
      }
      for (int k = 0; k < W; ++k, ++i) s.i[a][k] = i >= n ? i - n : i;
      if (n < W)
        for (int k = 0; k < W; ++k) s.i[a][k] %= n;
    } else {
      if (i0 < 0 || i0 + W > n) return false;
      for (int k = 0; k < W; ++k) s.i[a][k] = i0 + k;
    }
  }
  return true;
}

// Fetch of a node array (3 doubles per node) that is about to be visited in a
// scattered order: read in the visiting order its lines would each miss on their
// own, one after another; read first as one stream they arrive together. One load
// per line in address order, not software prefetches: the loads train the hardware
// stream prefetcher, which then runs ahead of them (spreading 8 % faster than with
// a prefetch instruction per line, and twice as fast as with neither).
inline void prefetch_nodes(const double* a, int64_t n) {
  double sum = 0.0;
  for (int64_t k = 0; k < 3 * n; k += 8) sum += a[k];
  asm volatile("" : : "x"(sum));  // keeps the loads
}

// Marks of what spreading wrote into (and interpolation will read): per row
// (y + ny·z) a stamp, equal to `stamp` when the row was written this step, and a
// mask of the blocks of 2^shift cells along x written (bit b: cells
// [b·2^shift, (b+1)·2^shift)); the first write of a step clears the old mask.
struct Marks {
  uint64_t* row = nullptr;
  uint64_t* bits = nullptr;
  uint64_t stamp = 0;
  int shift = 3;
  uint64_t bit(int64_t x) const { return uint64_t(1) << (x >> shift); }
  void touch(int64_t row_index, uint64_t mask) const {
    if (row[row_index] != stamp) {
      row[row_index] = stamp;
      bits[row_index] = 0;
    }
    bits[row_index] |= mask;
  }
};

// Smallest shift such that nx cells fit 64 blocks of 2^shift, and at least one
// cache line of doubles per block.
inline int block_shift(int64_t nx) {
  int s = 3;
  while ((int64_t(64) << s) < nx) ++s;
  return s;
}

// eq. 6.5 restricted to the cells of the z planes [z0, z1) (all planes if z1 <= z0:
// callers pass (0, 0) for "all", never an empty range),
// nodes taken in `order` (a permutation of 0..n-1, or nullptr for 0..n-1):
// several threads, each owning a range of planes, spread the same node list without
// sharing a cell, and every cell receives its terms in node order whatever the
// ranges, so the result does not depend on the number of threads. Marks every
// block written. Every node must be supported.
template <Stencil S>
void spread_planes(const Domain& dom, const double* x, const double* F, int64_t n, const int32_t* order,
                   double* field, int64_t z0, int64_t z1, const Marks& mk) {
  constexpr int W = Kernel<S>::width;
  const Domain d = dom;  // a local copy: no store below can alias it
  const bool all = z1 <= z0;
  // The sizes in locals: the marks are uint64_t, which may alias the int64_t sizes
  // of `d`, and every mark written would otherwise reload them.
  const int64_t nx = d.n[0], ny = d.n[1], nz = d.n[2], nxy = nx * ny;
  const bool pz = d.periodic[2];
  auto mine = [&](int64_t z) { return all || (z >= z0 && z < z1); };
  auto add = [&](int64_t cell, double w, const double* f) {
    double* dst = field + 3 * cell;
    for (int c = 0; c < 3; ++c) dst[c] = mul_add(w, f[c], dst[c]);
  };
  Separable<S> s;
  NodeStencil st;
  if (order) {
    prefetch_nodes(x, n);
    prefetch_nodes(F, n);
  }
  for (int64_t k = 0; k < n; ++k) {
    const int64_t i = order ? order[k] : k;
    const double* p = x + 3 * i;
    const double* f = F + 3 * i;
    if (!all) {
      // Cheap rejection of nodes whose support misses the planes of this range (one
      // division only for a node far outside the box: a division per node was a
      // tenth of the spreading).
      int64_t z = Kernel<S>::first(p[2]);
      if (pz && (z < 0 || z >= nz)) {
        z %= nz;
        if (z < 0) z += nz;
      }
      bool any = false;
      for (int k = 0; k < W; ++k, ++z) {
        if (pz && z >= nz) z -= nz;
        any = any || mine(z);
      }
      if (!any) continue;
    }
    if (separable_stencil<S>(d, p, s)) {
      uint64_t xbits = 0;
      for (int kx = 0; kx < W; ++kx) xbits |= mk.bit(s.i[0][kx]);
#if defined(__AVX512F__) && defined(__FMA__)
      if (s.i[0][W - 1] == s.i[0][0] + W - 1) {
        // The W cells of a support row are 3W consecutive values of the field: 4 + 2
        // (φ2), 8 + 1 (φ3) or 8 + 4 (φ4) lanes of fused multiply-adds instead of 3W
        // scalar ones, with the same roundings (w = (w_x·w_y)·w_z per lane, then
        // one fma per value).
        if constexpr (W == 2) {
          const __m256d f4 = _mm256_set_pd(f[0], f[2], f[1], f[0]);
          const __m128d f2 = _mm_set_pd(f[2], f[1]);
          const __m256d wx4 = _mm256_set_pd(s.w[0][1], s.w[0][0], s.w[0][0], s.w[0][0]);
          for (int kz = 0; kz < W; ++kz) {
            if (!mine(s.i[2][kz])) continue;
            for (int ky = 0; ky < W; ++ky) {
              const int64_t row = s.i[1][ky] + ny * s.i[2][kz];
              mk.touch(row, xbits);
              const __m256d wy = _mm256_set1_pd(s.w[1][ky]), wz = _mm256_set1_pd(s.w[2][kz]);
              const __m256d w4 = _mm256_mul_pd(_mm256_mul_pd(wx4, wy), wz);
              const __m128d w2 = _mm_set1_pd(s.w[0][1] * s.w[1][ky] * s.w[2][kz]);
              double* dst = field + 3 * (s.i[0][0] + nx * row);
              _mm256_storeu_pd(dst, _mm256_fmadd_pd(w4, f4, _mm256_loadu_pd(dst)));
              _mm_storeu_pd(dst + 4, _mm_fmadd_pd(w2, f2, _mm_loadu_pd(dst + 4)));
            }
          }
        } else {
          const __m512d f8 = _mm512_set_pd(f[1], f[0], f[2], f[1], f[0], f[2], f[1], f[0]);
          const __m512d wx8 = _mm512_set_pd(s.w[0][2], s.w[0][2], s.w[0][1], s.w[0][1], s.w[0][1], s.w[0][0],
                                            s.w[0][0], s.w[0][0]);
          for (int kz = 0; kz < W; ++kz) {
            if (!mine(s.i[2][kz])) continue;
            for (int ky = 0; ky < W; ++ky) {
              const int64_t row = s.i[1][ky] + ny * s.i[2][kz];
              mk.touch(row, xbits);
              double* dst = field + 3 * (s.i[0][0] + nx * row);
              const __m512d w8 = _mm512_mul_pd(_mm512_mul_pd(wx8, _mm512_set1_pd(s.w[1][ky])), _mm512_set1_pd(s.w[2][kz]));
              _mm512_storeu_pd(dst, _mm512_fmadd_pd(w8, f8, _mm512_loadu_pd(dst)));
              if constexpr (W == 3) {
                dst[8] = mul_add(s.w[0][2] * s.w[1][ky] * s.w[2][kz], f[2], dst[8]);
              } else {
                // lanes 8 .. 11: f2 of cell 2, then cell 3 (loop invariants, hoisted)
                const __m256d f4 = _mm256_set_pd(f[2], f[1], f[0], f[2]);
                const __m256d wx4 = _mm256_set_pd(s.w[0][3], s.w[0][3], s.w[0][3], s.w[0][2]);
                const __m256d w4 =
                    _mm256_mul_pd(_mm256_mul_pd(wx4, _mm256_set1_pd(s.w[1][ky])), _mm256_set1_pd(s.w[2][kz]));
                _mm256_storeu_pd(dst + 8, _mm256_fmadd_pd(w4, f4, _mm256_loadu_pd(dst + 8)));
              }
            }
          }
        }
        continue;
      }
#endif
      for (int kz = 0; kz < W; ++kz) {
        if (!mine(s.i[2][kz])) continue;
        for (int ky = 0; ky < W; ++ky) {
          const int64_t row = s.i[1][ky] + ny * s.i[2][kz];
          mk.touch(row, xbits);
          for (int kx = 0; kx < W; ++kx) add(s.i[0][kx] + nx * row, s.w[0][kx] * s.w[1][ky] * s.w[2][kz], f);
        }
      }
    } else if (node_stencil<S>(d, p, st)) {
      for (int k = 0; k < st.count; ++k)
        if (mine(st.cell[k] / nxy)) {
          add(st.cell[k], st.w[k], f);
          mk.touch(st.cell[k] / nx, mk.bit(st.cell[k] % nx));
        }
    }
  }
}

// Why spreading and interpolation loop over nodes one at a time (not vectorised
// across nodes): the W³ support cells of a node are scattered rows of the field,
// so a vector over nodes needs gathers (and scatters with conflicts for
// spreading). Both were tried for φ2 interpolation on the reference machine (AMD
// Zen 5, AVX-512): eight nodes per vector with AVX-512 gathers ran 1.5× slower
// warm and 1.7× slower from memory than this loop, and the same batch written for
// the auto-vectoriser was not vectorised by GCC 12 ("no vectype" for the batch
// arrays, "control flow" for the periodic wrap) and ran 3–5× slower
// (docs/performance.md). Within a node the support is fully unrolled (W is a
// template constant), the weights are computed once per axis, and with AVX-512
// each support row (W cells, 3W consecutive values) is one or two unmasked vector
// operations: φ2/φ3/φ4 spreading 15/26/42 % faster on the test machine. (A masked
// 3-lane operation per cell instead was 25 % slower than scalar code for φ2
// interpolation. In spreading, the next node's vector loads may overlap a
// store of this node in part, which store forwarding does not serve: the figures
// above include that.)
//
// eq. 6.6 from a velocity field u (AoS, 3 per cell) that holds the velocity at least
// on every support cell of the nodes: U_i = Σ_X u(X) δ(X − x_i), nodes visited in
// `order` (or nullptr: 0..n-1).
template <Stencil S>
void interpolate_field(const Domain& dom, const double* x, int64_t n, const int32_t* order, const double* u,
                       double* U) {
  constexpr int W = Kernel<S>::width;
  const Domain d = dom;  // a local copy: no store below can alias it
  Separable<S> s;
  NodeStencil st;
  if (order) prefetch_nodes(x, n);
  for (int64_t k = 0; k < n; ++k) {
    const int64_t i = order ? order[k] : k;
    const double* p = x + 3 * i;
    double acc[3] = {0.0, 0.0, 0.0};
    if (separable_stencil<S>(d, p, s)) {
#if defined(__AVX512F__) && defined(__FMA__)
      if (s.i[0][W - 1] == s.i[0][0] + W - 1) {
        // A support row's W cells are 3W consecutive values of u: lane-wise fused
        // multiply-adds over the rows (as in spread_planes), then the W partial sums
        // of each component added in x order. The terms are those of the loop below
        // summed in another order: round-off apart, the same value.
        const double* base = u + 3 * s.i[0][0];
        if constexpr (W == 2) {
          const __m256d wx4 = _mm256_set_pd(s.w[0][1], s.w[0][0], s.w[0][0], s.w[0][0]);
          __m256d a4 = _mm256_setzero_pd();
          __m128d a2 = _mm_setzero_pd();
          for (int kz = 0; kz < W; ++kz)
            for (int ky = 0; ky < W; ++ky) {
              const double* v = base + 3 * d.n[0] * (s.i[1][ky] + d.n[1] * s.i[2][kz]);
              const __m256d w4 =
                  _mm256_mul_pd(_mm256_mul_pd(wx4, _mm256_set1_pd(s.w[1][ky])), _mm256_set1_pd(s.w[2][kz]));
              a4 = _mm256_fmadd_pd(w4, _mm256_loadu_pd(v), a4);
              a2 = _mm_fmadd_pd(_mm_set1_pd(s.w[0][1] * s.w[1][ky] * s.w[2][kz]), _mm_loadu_pd(v + 4), a2);
            }
          alignas(32) double r[6];
          _mm256_store_pd(r, a4);
          _mm_store_pd(r + 4, a2);
          acc[0] = r[0] + r[3];
          acc[1] = r[1] + r[4];
          acc[2] = r[2] + r[5];
        } else {
          const __m512d wx8 = _mm512_set_pd(s.w[0][2], s.w[0][2], s.w[0][1], s.w[0][1], s.w[0][1], s.w[0][0],
                                            s.w[0][0], s.w[0][0]);
          __m512d a8 = _mm512_setzero_pd();
          __m256d a4 = _mm256_setzero_pd();
          double a1 = 0.0;
          for (int kz = 0; kz < W; ++kz)
            for (int ky = 0; ky < W; ++ky) {
              const double* v = base + 3 * d.n[0] * (s.i[1][ky] + d.n[1] * s.i[2][kz]);
              const __m512d w8 =
                  _mm512_mul_pd(_mm512_mul_pd(wx8, _mm512_set1_pd(s.w[1][ky])), _mm512_set1_pd(s.w[2][kz]));
              a8 = _mm512_fmadd_pd(w8, _mm512_loadu_pd(v), a8);
              if constexpr (W == 3) {
                a1 = mul_add(s.w[0][2] * s.w[1][ky] * s.w[2][kz], v[8], a1);
              } else {
                const __m256d wx4 = _mm256_set_pd(s.w[0][3], s.w[0][3], s.w[0][3], s.w[0][2]);  // (hoisted)
                const __m256d w4 =
                    _mm256_mul_pd(_mm256_mul_pd(wx4, _mm256_set1_pd(s.w[1][ky])), _mm256_set1_pd(s.w[2][kz]));
                a4 = _mm256_fmadd_pd(w4, _mm256_loadu_pd(v + 8), a4);
              }
            }
          alignas(64) double r[12];
          _mm512_store_pd(r, a8);
          _mm256_store_pd(r + 8, a4);
          if constexpr (W == 3) r[8] = a1;
          // r[3 kx + c]: component c of cell kx's partial sum
          for (int c = 0; c < 3; ++c) {
            double t = r[c];
            for (int kx = 1; kx < W; ++kx) t += r[3 * kx + c];
            acc[c] = t;
          }
        }
        U[3 * i] = acc[0];
        U[3 * i + 1] = acc[1];
        U[3 * i + 2] = acc[2];
        continue;
      }
#endif
      for (int kz = 0; kz < W; ++kz)
        for (int ky = 0; ky < W; ++ky) {
          const int64_t row = s.i[1][ky] + d.n[1] * s.i[2][kz];
          for (int kx = 0; kx < W; ++kx) {
            const double w = s.w[0][kx] * s.w[1][ky] * s.w[2][kz];
            const double* v = u + 3 * (s.i[0][kx] + d.n[0] * row);
            acc[0] += w * v[0];
            acc[1] += w * v[1];
            acc[2] += w * v[2];
          }
        }
    } else if (node_stencil<S>(d, p, st)) {
      for (int k = 0; k < st.count; ++k) {
        const double* v = u + 3 * st.cell[k];
        acc[0] += st.w[k] * v[0];
        acc[1] += st.w[k] * v[1];
        acc[2] += st.w[k] * v[2];
      }
    }
    U[3 * i] = acc[0];
    U[3 * i + 1] = acc[1];
    U[3 * i + 2] = acc[2];
  }
}

// Index of the first node without fluid support, or -1.
template <Stencil S>
int64_t first_unsupported(const Domain& d, const double* x, int64_t n) {
  NodeStencil st;
  for (int64_t i = 0; i < n; ++i)
    if (!node_stencil<S>(d, x + 3 * i, st)) return i;
  return -1;
}

// spread and interpolate below are the plain forms of eqs. 6.5 and 6.6 over
// node_stencil, node by node: the tests' references for spread_planes and
// interpolate_field (which share the general path with them on purpose only in
// node_stencil itself, so that a slip in either loop shows).
//
// eq. 6.5: field[3*cell + a] += Σ_i F_i,a δ(X − x_i). Every node must be supported.
template <Stencil S>
void spread(const Domain& d, const double* x, const double* F, int64_t n, double* field) {
  NodeStencil st;
  for (int64_t i = 0; i < n; ++i) {
    if (!node_stencil<S>(d, x + 3 * i, st)) continue;
    const double* f = F + 3 * i;
    for (int k = 0; k < st.count; ++k) {
      double* dst = field + 3 * st.cell[k];
      for (int c = 0; c < 3; ++c) dst[c] = mul_add(st.w[k], f[c], dst[c]);
    }
  }
}

// eq. 6.6: U_i = Σ_X u(X) δ(X − x_i), with u(cell, out[3]) supplied by the caller.
template <Stencil S, class Velocity>
void interpolate(const Domain& d, const double* x, int64_t n, Velocity&& velocity, double* U) {
  NodeStencil st;
  for (int64_t i = 0; i < n; ++i) {
    double acc[3] = {0.0, 0.0, 0.0};
    if (node_stencil<S>(d, x + 3 * i, st)) {
      for (int k = 0; k < st.count; ++k) {
        double u[3];
        velocity(st.cell[k], u);
        acc[0] += st.w[k] * u[0];
        acc[1] += st.w[k] * u[1];
        acc[2] += st.w[k] * u[2];
      }
    }
    U[3 * i] = acc[0];
    U[3 * i + 1] = acc[1];
    U[3 * i + 2] = acc[2];
  }
}

// Calls fn(std::integral_constant<Stencil, S>{}) with the stencil chosen at run
// time: the one dispatch per call, outside the per-node loops. Use as
//   dispatch(s, [&](auto tag) { constexpr Stencil S = decltype(tag)::value; ... });
template <class Fn>
decltype(auto) dispatch(Stencil s, Fn&& fn) {
  switch (s) {
    case Stencil::Phi3: return fn(std::integral_constant<Stencil, Stencil::Phi3>{});
    case Stencil::Phi4: return fn(std::integral_constant<Stencil, Stencil::Phi4>{});
    case Stencil::Phi4c: return fn(std::integral_constant<Stencil, Stencil::Phi4c>{});
    case Stencil::Phi2:
    default: return fn(std::integral_constant<Stencil, Stencil::Phi2>{});
  }
}

}  // namespace lbib::ibm
